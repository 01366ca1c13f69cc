"""Airfoil polar tables shipped with awevsm (installed as ``awevsm._polars``).

The files are plain CSV (see docs/polars.md); this module only makes them package data.
"""
