"""Kite → AVL conversion lives in the package (awevsm._avl_geometry)."""

from awevsm._avl_geometry import avl_run, avl_surfaces  # noqa: F401
