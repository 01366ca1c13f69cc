"""Kite → AVL conversion lives in the package (awevsm.validation.avl_geometry)."""

from awevsm.validation.avl_geometry import avl_run, avl_surfaces  # noqa: F401
