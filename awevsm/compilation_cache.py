"""JAX's persistent compilation cache, for processes that start often.

Compiling a solve takes seconds (benchmarks/results/first_call.md), and a new Python
process compiles again: every ``awevsm`` command, every notebook kernel
restart. JAX can keep the compiled programs on disk and load them instead; the cache
key covers the program, the JAX and XLA versions, the flags and the device, so a
changed kite structure, option or awevsm version compiles afresh and never reuses a
stale program.

Beside it awevsm keeps its own top-level programs as serialized executables
(:func:`executable_store`, ``awevsm._compile``), which a later process loads without
tracing them again: JAX's cache is consulted only after a program is traced and
lowered, which for a warm command-line call is most of its time.

The library never turns the cache on by itself (it is process-wide JAX
configuration); :func:`enable_compilation_cache` does, and the command line calls it.

Where the cache lives, in order:

1. JAX's own setting, when it is already set (``JAX_COMPILATION_CACHE_DIR`` or
   ``jax.config.update("jax_compilation_cache_dir", …)``): it is kept as it is.
2. The ``path`` argument.
3. The environment variable ``AWEVSM_CACHE_DIR``; the values ``""``, ``0``, ``off``,
   ``no``, ``false`` and ``none`` turn the cache off.
4. ``$XDG_CACHE_HOME/awevsm/jax``, by default ``~/.cache/awevsm/jax``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import jax

from awevsm import _compile

__all__ = ["enable_compilation_cache", "default_cache_dir", "executable_store", "MAX_SIZE_BYTES"]

#: Size limit of a cache this module sets up; JAX evicts the least recently used
#: programs beyond it (one program is 0.1 – 1 MB).
MAX_SIZE_BYTES = 1 << 30

_OFF = ("", "0", "off", "no", "false", "none")


def default_cache_dir(environ: Mapping[str, str] | None = None) -> Path | None:
    """The cache directory that ``AWEVSM_CACHE_DIR`` and ``XDG_CACHE_HOME`` name, or
    None when ``AWEVSM_CACHE_DIR`` turns the cache off (see the module docstring)."""
    env = os.environ if environ is None else environ
    own = env.get("AWEVSM_CACHE_DIR")
    if own is not None:
        return None if own.strip().lower() in _OFF else Path(own).expanduser()
    base = env.get("XDG_CACHE_HOME") or str(Path("~").expanduser() / ".cache")
    return Path(base) / "awevsm" / "jax"


def enable_compilation_cache(path: str | os.PathLike | None = None) -> Path | None:
    """Turn on JAX's persistent compilation cache; returns its directory, or None.

    Call it once, before the first solve of a process. It keeps a cache directory that
    JAX already has, and otherwise uses ``path`` or :func:`default_cache_dir`; it
    returns None, and changes nothing, when the cache is turned off or the directory
    cannot be created. Programs that compile in under a second are not stored (JAX's
    default threshold); a cache set up here is limited to :data:`MAX_SIZE_BYTES`.
    """
    current = jax.config.jax_compilation_cache_dir
    if current:
        _compile.set_executable_store(executable_store(current))
        return Path(current)
    target = Path(path).expanduser() if path is not None else default_cache_dir()
    if target is None:
        return None
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    if not os.access(target, os.W_OK):
        return None
    jax.config.update("jax_compilation_cache_dir", str(target))
    if jax.config.jax_compilation_cache_max_size < 0:
        jax.config.update("jax_compilation_cache_max_size", MAX_SIZE_BYTES)
    _compile.set_executable_store(executable_store(target))
    return target


def executable_store(cache_dir: str | os.PathLike) -> Path:
    """Where awevsm keeps its serialized executables beside JAX's cache directory
    (``awevsm._compile``): ``<cache_dir>-executables``."""
    p = Path(cache_dir)
    return p.with_name(p.name + "-executables")
