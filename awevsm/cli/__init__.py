"""The ``awevsm`` command line (the only part of awevsm that prints)."""

from awevsm.cli.app import main

__all__ = ["main"]
