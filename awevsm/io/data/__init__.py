"""Data shipped with awevsm: ``kites/`` (built-in kite files) and ``polars/`` (airfoil polars,
linked from the top-level ``polars/`` of the source tree)."""
