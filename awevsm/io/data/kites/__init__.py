"""Built-in kite definitions (TOML files), addressed by name."""
