"""A memory bound: estimate what a solve or a batch of solves will need, refuse above
a limit before anything is compiled.

The Γ solve of an N-panel kite holds dense (N, N) arrays: the induction matrix as
three components per filament set, the Newton Jacobian and its LU factors, and the
fused temporaries of their assembly, plus XLA's compile-time buffers, which also grow
with N². Measured peak resident memory of a 5-filament solve (rectangular wing,
this project's machine, ``ru_maxrss`` above the imported library): N = 400: 185 MiB,
800: 459 MiB, 1600: 1464 MiB, about 75 · 8 N² bytes at N = 1600; a vmapped batch adds
about 0.6 · 8 N² bytes per point (N = 400, 8 → 32 points: +19 MiB; N = 1600, 1 → 8
points: +87 MiB); the N-independent part (a fit through N = 800 and 1600) is about
124 MiB. The estimate is ``256 MiB + 8 N² (80 + 2 B)`` bytes for a batch of B points,
above every one of those measurements (benchmarks/results/memory.md).

The limit is ``AWEVSM_MAX_MEMORY_GB`` (GiB) if set, else 75 % of the machine's
physical memory; a single solve estimated at ≤ 512 MiB (N ≤ 639) is never refused.
:func:`awevsm.sweep` splits a batch into chunks that fit; a single point that does
not fit is an :class:`~awevsm.errors.InputError` naming the panel
count, the estimate and the limit.
"""

from __future__ import annotations

import functools
import os

from awevsm.errors import InputError

__all__ = ["estimate_bytes", "memory_limit", "check_memory", "max_batch"]

_FIXED = 80.0  # (N, N) float64 arrays held once per compiled solve
_PER_POINT = 2.0  # (N, N) float64 arrays per point of a vmapped batch
_ENV = "AWEVSM_MAX_MEMORY_GB"
_GIB = 2.0**30
_BASE = 256 * 2.0**20  # bytes held whatever N (compile buffers, the library's own)
#: Estimates up to this [bytes] are never refused (N ≤ 639 for one point): a smaller
#: limit would be about what importing JAX takes.
_NEVER_REFUSED = 512 * 2.0**20


def estimate_bytes(n_panels: int, batch: int = 1) -> float:
    """Peak memory [bytes] of solving ``batch`` points of an ``n_panels`` kite at once."""
    return _BASE + 8.0 * n_panels * n_panels * (_FIXED + _PER_POINT * batch)


def memory_limit() -> float:
    """The limit [bytes]: ``AWEVSM_MAX_MEMORY_GB`` or 75 % of physical memory."""
    text = os.environ.get(_ENV)
    if text:
        try:
            gb = float(text)
        except ValueError:
            gb = float("nan")
        if not gb > 0 or gb == float("inf"):
            raise InputError(_ENV, text, "a memory limit in GiB > 0, e.g. 16")
        return gb * _GIB
    return _default_limit()


@functools.cache
def _default_limit() -> float:
    try:
        return 0.75 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 8.0 * _GIB


def _refuse(n_panels: int, batch: int, limit: float):
    need = estimate_bytes(n_panels, batch) / _GIB
    raise InputError(
        "panels", n_panels,
        f"a kite whose solve fits the memory limit: {n_panels} panels need about {need:.3g} GiB "
        f"(256 MiB + 8 N² (80 + 2 B) bytes, B = {batch}), the limit is {limit / _GIB:.3g} GiB; use fewer "
        f"panels or raise the limit with {_ENV}",
    )  # fmt: skip


def check_memory(n_panels: int, batch: int = 1) -> None:
    """Raise :class:`InputError` if ``batch`` points of ``n_panels`` exceed the limit."""
    need = estimate_bytes(n_panels, batch)
    if need <= _NEVER_REFUSED:
        return  # the common case, without reading the environment
    limit = memory_limit()
    if need > limit:
        _refuse(n_panels, batch, limit)


def max_batch(n_panels: int, wanted: int) -> int:
    """The largest batch ≤ ``wanted`` within the limit (≥ 1); refuses if even one
    point does not fit."""
    limit = memory_limit()
    if estimate_bytes(n_panels, 1) > limit:
        _refuse(n_panels, 1, limit)
    fit = int(((limit - _BASE) / (8.0 * n_panels * n_panels) - _FIXED) // _PER_POINT)
    return max(1, min(wanted, fit))
