"""Data shipped with awevsm: ``kites/`` (built-in kite files) and ``polars/`` (airfoil polars,
the top-level ``polars/`` folder of the source tree)."""
