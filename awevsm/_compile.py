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

**Executables on disk.** JAX's persistent compilation cache still traces and lowers a
program before it can look it up, which is most of a warm command-line call.
:func:`set_executable_store` (called by :func:`awevsm.enable_compilation_cache`, so by
the command line) keeps each compiled program as a serialized executable, keyed by the
program's name, its static arguments, the structure, shapes and dtypes of its other
arguments, the tier, the backend, the jax and jaxlib versions and a hash of awevsm's
own source: a later process loads it without tracing. A file that fails to load is
compiled again and replaced.
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import pickle
import tempfile
import time
from collections import OrderedDict
from pathlib import Path

import jax
import numpy as np

__all__ = ["QUICK", "OPTIMISED", "Program", "set_compile_policy", "compile_policy", "set_executable_store"]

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


_store: Path | None = None
_lapack_ready = False


def set_executable_store(path: str | os.PathLike | None) -> Path | None:
    """Keep compiled programs as serialized executables in ``path`` (None: off);
    returns the previous directory. See the module docstring."""
    global _store
    old, _store = _store, (None if path is None else Path(path))
    return old


@functools.cache
def _source_hash() -> str:
    """awevsm's own source and the jax/jaxlib versions: a program compiled by other
    code is never loaded."""
    import jaxlib

    h = hashlib.sha256(f"{jax.__version__} {jaxlib.__version__}".encode())
    for f in sorted(Path(__file__).parent.glob("*.py")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def _store_path(name: str, key, tier: str) -> Path:
    tree, avals, static = key
    dev = jax.devices()[0]
    text = repr((name, tier, str(tree), avals, static, dev.platform, dev.device_kind, _source_hash()))
    return _store / f"{name}-{hashlib.sha256(text.encode()).hexdigest()[:32]}.bin"


def _register_lapack():
    """An executable that calls LAPACK (LU) needs jaxlib's LAPACK kernels registered in
    this process before it is loaded (it crashes otherwise); lowering a small LU
    registers them, as tracing the program would have."""
    global _lapack_ready
    if not _lapack_ready:
        jax.jit(jax.lax.linalg.lu).lower(np.eye(2))
        _lapack_ready = True


def _load(path: Path):
    try:
        payload = path.read_bytes()
    except OSError:
        return None
    try:
        from jax.experimental import serialize_executable

        _register_lapack()
        return serialize_executable.deserialize_and_load(*pickle.loads(payload))
    except Exception:  # a damaged or incompatible file: compile again
        try:
            path.unlink()
        except OSError:
            pass
        return None


def _save(path: Path, compiled) -> None:
    try:
        from jax.experimental import serialize_executable

        payload = pickle.dumps(serialize_executable.serialize(compiled))
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
        os.replace(tmp, path)
        _evict(path.parent)
    except Exception:  # a store that cannot be written is no store
        try:
            os.unlink(tmp)
        except (OSError, UnboundLocalError):
            pass


#: Size limit of the executable store; the least recently written files go first.
STORE_MAX_BYTES = 1 << 30


def _evict(folder: Path) -> None:
    files = sorted(folder.glob("*.bin"), key=lambda f: f.stat().st_mtime)
    total = sum(f.stat().st_size for f in files)
    for f in files[:-1]:
        if total <= STORE_MAX_BYTES:
            break
        total -= f.stat().st_size
        f.unlink(missing_ok=True)


def _cpu() -> bool:
    # The options name XLA:CPU's emitters and LLVM; other backends compile as JAX does.
    return jax.default_backend() == "cpu"


def _leaf_key(x):
    return (np.shape(x), getattr(x, "dtype", type(x)))


class _Entry:
    __slots__ = ("compiled", "lowered", "calls", "threshold", "tier", "static")

    def __init__(self, compiled, lowered, threshold, tier, static=None):
        self.compiled, self.lowered, self.threshold, self.tier = compiled, lowered, threshold, tier
        self.static = static  # to lower again: an executable loaded from the store has no lowering
        self.calls = 1


class Program:
    """A jitted function called on concrete arguments through tiered AOT executables.

    ``jitted`` is a ``jax.jit`` function; ``static`` names its static arguments, which
    are passed as keywords, and every other argument is positional (the executable's
    signature is fixed by the first call). ``quick_only``: a program that runs once per
    input (a geometry), which never moves up.
    """

    def __init__(self, jitted, quick_only: bool = False, name: str | None = None):
        self.jitted = jitted
        self.quick_only = quick_only
        self.name = name or getattr(jitted, "__name__", "program")
        self._entries: OrderedDict = OrderedDict()

    def __call__(self, *args, **static):
        leaves, tree = jax.tree_util.tree_flatten(args)
        key = (tree, tuple(map(_leaf_key, leaves)), tuple(sorted(static.items())))
        entry = self._entries.get(key)
        if entry is None:
            return self._first(key, args, static)
        entry.calls += 1
        if (
            entry.tier == "quick"
            and _policy != "quick"
            and (entry.calls > entry.threshold or _policy == "optimised")
        ):
            lowered = entry.lowered if entry.lowered is not None else self.jitted.lower(*args, **entry.static)
            entry.compiled = lowered.compile(OPTIMISED)
            entry.lowered, entry.tier = None, "optimised"
        return entry.compiled(*args)

    def _first(self, key, args, static):
        path = None
        if _store is not None and _cpu():
            tier = "optimised" if _policy == "optimised" and not self.quick_only else "quick"
            path = _store_path(self.name, key, tier)
            compiled = _load(path)
            if compiled is not None:
                # Loaded, not compiled: there is no compile time to rate, so it keeps
                # its tier unless the policy asks for more (it is lowered again then).
                self._keep(key, _Entry(compiled, None, math.inf, tier, static))
                return compiled(*args)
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
                entry = _Entry(
                    compiled, lowered, TIER_UP_RATIO * (t1 - t0) / max(t2 - t1, 1e-6), "quick", static
                )
            self._keep(key, entry)
            if path is not None:
                _save(path, compiled)
            return out
        self._keep(key, entry)
        if path is not None:
            _save(path, entry.compiled)
        return entry.compiled(*args)

    def _keep(self, key, entry):
        self._entries[key] = entry
        while len(self._entries) > _MAX_ENTRIES:
            self._entries.popitem(last=False)

    def tier(self, *args, **static) -> str | None:
        """The tier of a signature already compiled (``"quick"``, ``"optimised"``, or
        ``"default"`` off the CPU), else None."""
        leaves, tree = jax.tree_util.tree_flatten(args)
        entry = self._entries.get((tree, tuple(map(_leaf_key, leaves)), tuple(sorted(static.items()))))
        return None if entry is None else entry.tier
