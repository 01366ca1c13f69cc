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

A program's first two calls are timed (compile and run, then run alone). It moves up
once it has run enough to have paid for its optimised compilation (ski rental): after
``R · t_compile / t_run`` calls, R = 4 from the measured ratios of compile time
(optimised ≈ 2.7 × quick) and run time (optimised ≈ 0.3 × quick); from then on every
signature of that program compiles optimised. A notebook cell or a command-line call
never waits for the optimised compile; a loop of thousands of solves gets it early.
Moving up traces the function again.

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
own source: a later process loads it without tracing. A file that fails to load, or
whose executable fails at its first call, is deleted and the program compiled again
(noted in this module's debug log).

Only a program XLA compiled in this process is stored. One that JAX's persistent cache
gave (another process or checkout compiled it first, and this store had no file for it
yet) serializes without its machine code on XLA:CPU: a later process would load it and
fail at its first run (``NOT_FOUND: Function …_kernel not found``). Such a program is
not stored; later processes get it from JAX's cache as this one did.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import math
import os
import pickle
import tempfile
import time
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
    from awevsm.errors import InputError

    if policy not in _POLICIES:
        raise InputError("policy", policy, " or ".join(f'"{p}"' for p in _POLICIES))
    old, _policy = _policy, policy
    return old


def compile_policy() -> str:
    """The current policy of :func:`set_compile_policy`."""
    return _policy


_store: Path | None = None
_lapack_ready = False
_log = logging.getLogger(__name__)
#: Programs JAX's persistent compilation cache has given this process so far.
_persistent_cache_hits = 0
_listening = False


def _count_cache_hit(event: str, **kwargs) -> None:
    global _persistent_cache_hits
    if event == "/jax/compilation_cache/cache_hits":
        _persistent_cache_hits += 1


def set_executable_store(path: str | os.PathLike | None) -> Path | None:
    """Keep compiled programs as serialized executables in ``path`` (None: off);
    returns the previous directory. See the module docstring."""
    global _store, _listening
    old, _store = _store, (None if path is None else Path(path))
    if _store is not None and not _listening:
        jax.monitoring.register_event_listener(_count_cache_hit)
        _listening = True
    return old


@functools.cache
def _source_hash() -> str:
    """awevsm's own source and the jax/jaxlib versions: a program compiled by other
    code is never loaded."""
    import jaxlib

    h = hashlib.sha256(f"{jax.__version__} {jaxlib.__version__}".encode())
    root = Path(__file__).parent
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode())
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


@functools.cache
def _cpu() -> bool:
    # The options name XLA:CPU's emitters and LLVM; other backends compile as JAX does.
    return jax.default_backend() == "cpu"


def _leaf_key(x):
    return (np.shape(x), getattr(x, "dtype", type(x)))


class Program:
    """A function compiled for concrete top-level calls in tiers.

    ``fun`` is a plain function; ``static_argnames`` name its static arguments, which
    are passed as keywords, every other argument positionally. :attr:`jitted` is the
    plain ``jax.jit`` of ``fun``, for use inside other traces. ``quick_only``: a program
    that runs once per input (a geometry) and never moves up.

    Calls go through two ``jax.jit`` objects that differ only in their compile options,
    so that a steady-state call is JAX's own C++ dispatch. The tier is the program's:
    the first two calls are timed (compile and run, then run alone) to set the number
    of calls after which every later call uses the optimised tier; a new signature then
    compiles optimised at once.
    """

    def __init__(self, fun, static_argnames=(), quick_only: bool = False, name: str | None = None):
        self.name = name or getattr(fun, "__name__", "program")
        self.quick_only = quick_only
        kw = dict(static_argnames=static_argnames)
        self.jitted = jax.jit(fun, **kw)
        self._quick = jax.jit(fun, **kw, compiler_options=QUICK)
        self._optimised = jax.jit(fun, **kw, compiler_options=OPTIMISED)
        self._calls = 0
        self._threshold = math.inf
        self._t_first = None
        self._moved_up = False
        self._seen: set = set()  # signatures looked up in the executable store
        self._loaded: dict = {}  # signature → executable loaded from the store
        self._unproven: dict = {}  # signature → file of a loaded executable not yet run

    def __call__(self, *args, **static):
        if self._moved_up and _store is None:  # a hot program's steady state: the least Python
            return self._optimised(*args, **static)
        if not _cpu():
            return self.jitted(*args, **static)
        key = None
        if _store is not None:
            key = self._key(args, static)
            loaded = self._from_store(key)
            if loaded is not None and key not in self._unproven:
                return loaded(*args)
            if loaded is not None and (out := self._first_run(key, loaded, args)) is not None:
                return out
        hits = _persistent_cache_hits
        self._calls += 1
        if not self._moved_up and not self.quick_only and _policy != "quick":
            if _policy == "optimised" or self._calls > self._threshold:
                self._moved_up = True
        f = self._optimised if self._moved_up else self._quick
        if self._calls > 2 or self._moved_up or self.quick_only or _policy != "auto":
            out = f(*args, **static)
        else:
            t0 = time.perf_counter()
            try:
                out = jax.block_until_ready(f(*args, **static))
            except BaseException:
                # A call that raised (an InputError while tracing, say) is not one of the
                # two timed calls: the next call is timed as the first again.
                self._calls -= 1
                raise
            dt = time.perf_counter() - t0
            if self._calls == 1:
                self._t_first = dt
            else:  # compile ≈ first call − second call; run ≈ second call
                self._threshold = TIER_UP_RATIO * max(self._t_first - dt, 0.0) / max(dt, 1e-6)
        if key is not None:
            self._save(f, key, args, static, hits)
        return out

    def _key(self, args, static):
        leaves, tree = jax.tree_util.tree_flatten(args)
        return (tree, tuple(map(_leaf_key, leaves)), tuple(sorted(static.items())))

    def _tier_name(self) -> str:
        # Under the "optimised" policy the first call already compiles optimised, so
        # that is the tier its stored file has.
        if self._moved_up or (_policy == "optimised" and not self.quick_only):
            return "optimised"
        return "quick"

    def _from_store(self, key):
        loaded = self._loaded.get(key)
        if loaded is None and key not in self._seen:
            self._seen.add(key)
            path = _store_path(self.name, key, self._tier_name())
            loaded = _load(path)
            if loaded is not None:
                self._loaded[key] = loaded
                self._unproven[key] = path
        return loaded

    def _first_run(self, key, loaded, args):
        """The first call of an executable loaded from the store, run to completion:
        one that fails (it loads, but lacks the code of a kernel, say) is dropped with
        its file, and None returned, so that the caller compiles the program."""
        path = self._unproven.pop(key)
        try:
            return jax.block_until_ready(loaded(*args))
        except jax.errors.JaxRuntimeError as e:
            _log.debug("stored executable %s failed at its first call (%s): compiling it again", path, e)
            del self._loaded[key]
            path.unlink(missing_ok=True)
            return None

    def _save(self, f, key, args, static, hits):
        tier = self._tier_name()
        if ("saved", tier, key) in self._seen:
            return
        self._seen.add(("saved", tier, key))
        # The jit call compiled this program; lowering again and compiling hit JAX's
        # caches, and give the executable to serialize.
        compiled = f.lower(*args, **static).compile()
        if _persistent_cache_hits != hits:  # not compiled here: no machine code to store
            _log.debug("%s came from JAX's persistent cache: not stored", self.name)
            return
        _save(_store_path(self.name, key, tier), compiled)

    def compile_ahead(self, *args, **static) -> None:
        """Compile the program the next call with these arguments' signature would use
        (or load it from the executable store), without calling it: a later call finds
        it in JAX's caches and only traces. Meant for a background thread (XLA releases
        the GIL while it compiles) while the caller does other work; counts no call."""
        if _store is not None and _cpu() and self._from_store(self._key(args, static)) is not None:
            return
        f = (
            self.jitted
            if not _cpu()
            else (self._optimised if self._tier_name() == "optimised" else self._quick)
        )
        f.lower(*args, **static).compile()

    def tier(self) -> str:
        """``"quick"`` or ``"optimised"``: the tier of the next call's program."""
        return self._tier_name()

    def cache_size(self) -> int:
        """Programs compiled so far (both tiers)."""
        return self._quick._cache_size() + self._optimised._cache_size()
