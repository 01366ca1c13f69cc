"""Compiled programs for concrete top-level calls: quick to compile first, optimised when hot.

A user meets the compiler before anything else: most of a first call is XLA compiling
the program (benchmarks/results/first_call.md). XLA:CPU spends most of that time in
LLVM's optimisation of the generated code. awevsm's public entry points therefore
compile a program for concrete inputs in two tiers, as a JIT compiler of a language
runtime does:

* **quick** (:data:`QUICK`): LLVM at optimisation level 0 and XLA's classic loop
  emitters (``xla_cpu_use_fusion_emitters=false``, which compile about 40 % faster than
  the newer fusion emitters and run as fast here). A quick program runs 2–4× slower.
* **optimised** (:data:`OPTIMISED`): the classic emitters at XLA's default
  optimisation level.

The first call of a signature (the static arguments and the shapes and dtypes of the
arrays) compiles the quick program, and times that compilation and its first run. The
program moves up once it has run enough to have paid for its optimised compilation
(ski rental): after ``R · t_compile / t_run`` calls, R = 4 from the measured ratios of
compile time (optimised ≈ 2.7 × quick) and run time (optimised ≈ 0.3 × quick). A
notebook cell or a command-line call never waits for the optimised compile; a loop of
thousands of solves gets it early. The lowered program is kept until then, so moving
up does not trace again.

:func:`set_compile_policy` (or ``AWEVSM_COMPILE=auto|quick|optimised`` in the
environment, read at import) fixes the tier: ``"optimised"`` for benchmarks of steady
state, ``"quick"`` for test suites that compile many programs once each. The two tiers'
results agree to rounding (≤ 1e-14 relative here: only the contraction of products into
fused multiply–adds differs; XLA uses no fast-math at either level), so a value may
change in its last bits when its program moves up.

Inside a transformation (``jit``, ``vmap``, ``grad`` …) the entry points trace the plain
jitted function instead: compile options belong to a top-level program only, and the
caller's program compiles with the caller's options.
"""

from __future__ import annotations

import math
import os
import time
from collections import OrderedDict

import jax
import numpy as np

__all__ = ["QUICK", "OPTIMISED", "Program", "set_compile_policy", "compile_policy"]

QUICK = {"xla_cpu_use_fusion_emitters": False, "xla_backend_optimization_level": 0}
OPTIMISED = {"xla_cpu_use_fusion_emitters": False}
#: Calls a quick program makes per (its compile time / its first run time) before it
#: moves up; see the module docstring.
TIER_UP_RATIO = 4.0
_POLICIES = ("auto", "quick", "optimised")
_MAX_ENTRIES = 64


def _policy_from_env() -> str:
    value = os.environ.get("AWEVSM_COMPILE", "auto").strip().lower() or "auto"
    return value if value in _POLICIES else "auto"


_policy = _policy_from_env()


def set_compile_policy(policy: str) -> str:
    """Set how awevsm compiles its top-level programs; returns the previous policy.

    ``"auto"`` (default): quick first, optimised when hot (module docstring);
    ``"quick"``: never move up; ``"optimised"``: compile optimised at once. Programs
    already compiled keep their tier until they next move up.
    """
    global _policy
    from .errors import InputError

    if policy not in _POLICIES:
        raise InputError("policy", policy, " or ".join(f'"{p}"' for p in _POLICIES))
    old, _policy = _policy, policy
    return old


def compile_policy() -> str:
    """The current policy of :func:`set_compile_policy`."""
    return _policy


def _cpu() -> bool:
    # The options name XLA:CPU's emitters and LLVM; other backends compile as JAX does.
    return jax.default_backend() == "cpu"


def _leaf_key(x):
    return (np.shape(x), getattr(x, "dtype", type(x)))


class _Entry:
    __slots__ = ("compiled", "lowered", "calls", "threshold", "tier")

    def __init__(self, compiled, lowered, threshold, tier):
        self.compiled, self.lowered, self.threshold, self.tier = compiled, lowered, threshold, tier
        self.calls = 1


class Program:
    """A jitted function called on concrete arguments through tiered AOT executables.

    ``jitted`` is a ``jax.jit`` function; ``static`` names its static arguments, which
    are passed as keywords, and every other argument is positional (the executable's
    signature is fixed by the first call). ``quick_only``: a program that runs once per
    input (a geometry), which never moves up.
    """

    def __init__(self, jitted, quick_only: bool = False):
        self.jitted = jitted
        self.quick_only = quick_only
        self._entries: OrderedDict = OrderedDict()

    def __call__(self, *args, **static):
        leaves, tree = jax.tree_util.tree_flatten(args)
        key = (tree, tuple(map(_leaf_key, leaves)), tuple(sorted(static.items())))
        entry = self._entries.get(key)
        if entry is None:
            return self._first(key, args, static)
        entry.calls += 1
        if (
            entry.lowered is not None
            and _policy != "quick"
            and (entry.calls > entry.threshold or _policy == "optimised")
        ):
            entry.compiled = entry.lowered.compile(OPTIMISED)
            entry.lowered, entry.tier = None, "optimised"
        return entry.compiled(*args)

    def _first(self, key, args, static):
        lowered = self.jitted.lower(*args, **static)
        if not _cpu():
            entry = _Entry(lowered.compile(), None, math.inf, "default")
        elif _policy == "optimised" and not self.quick_only:
            entry = _Entry(lowered.compile(OPTIMISED), None, math.inf, "optimised")
        else:
            t0 = time.perf_counter()
            compiled = lowered.compile(QUICK)
            t1 = time.perf_counter()
            out = jax.block_until_ready(compiled(*args))
            t2 = time.perf_counter()
            if self.quick_only:
                entry = _Entry(compiled, None, math.inf, "quick")
            else:
                entry = _Entry(compiled, lowered, TIER_UP_RATIO * (t1 - t0) / max(t2 - t1, 1e-6), "quick")
            self._store(key, entry)
            return out
        self._store(key, entry)
        return entry.compiled(*args)

    def _store(self, key, entry):
        self._entries[key] = entry
        while len(self._entries) > _MAX_ENTRIES:
            self._entries.popitem(last=False)

    def tier(self, *args, **static) -> str | None:
        """The tier of a signature already compiled (``"quick"``, ``"optimised"``, or
        ``"default"`` off the CPU), else None."""
        leaves, tree = jax.tree_util.tree_flatten(args)
        entry = self._entries.get((tree, tuple(map(_leaf_key, leaves)), tuple(sorted(static.items()))))
        return None if entry is None else entry.tier
