"""Airfoil polar tables shipped with awevsm (the package ``awevsm.io.data.polars``; the
top-level ``polars/`` of the source tree is a link to this folder).

The files are plain CSV (see docs/polars.md), read by :mod:`awevsm.io.polar_files`; this
module only makes them package data. ``sections/`` holds the coordinates that
``tools/generate_polars.py`` makes some of the tables from.
"""
