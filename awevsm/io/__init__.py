"""Files in and out: kite files (TOML), AVL import and export, atomic output writes, and the
data shipped with the package (built-in kites, airfoil polars)."""
