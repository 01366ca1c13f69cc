"""Shared helpers. Kites are built from dicts in the kite-file schema."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
# The CLI turns on JAX's persistent compilation cache; tests that call it (in process or
# as subprocesses) must not write to the user's ~/.cache, nor depend on what is there.
os.environ["AWEVSM_CACHE_DIR"] = "off"
# The suite is compile-bound: most of its time is XLA compiling hundreds of small
# programs, once each. LLVM's optimisation level 0 for XLA:CPU's generated code
# compiles them about 30 % faster. XLA does not use fast-math at any level; roundings
# differ where instructions are contracted into FMAs differently (measured ≤ 1e-14
# relative in Γ, CL, CD and the (α, β) Jacobian of elliptic-ar16), far below every
# tolerance here. The benchmarks measure at XLA's defaults, and `awevsm validate` (run
# by CI before the tests) checks the published numbers at them too.
# AWEVSM_TEST_XLA_DEFAULTS=1 runs the tests at XLA's defaults.
TEST_XLA_FLAG = "--xla_backend_optimization_level=0"
# The library's own top-level programs (awevsm._compile): the quick tier only. The
# suite compiles hundreds of programs and runs each a few times; tests/test_compile.py
# checks the move to the optimised tier and that both tiers agree.
if not os.environ.get("AWEVSM_TEST_XLA_DEFAULTS"):
    os.environ.setdefault("AWEVSM_COMPILE", "quick")
if not os.environ.get("AWEVSM_TEST_XLA_DEFAULTS") and TEST_XLA_FLAG not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {TEST_XLA_FLAG}".strip()

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import awevsm  # noqa: E402  (enables float64 before any array is made)

# One JAX persistent compilation cache for a whole test run (.ci/run names a fresh
# folder): xdist's workers compile each program they meet, and the slow suite meets many
# of the fast suite's programs; with the cache a program compiles once per run. Every
# program is stored, whatever its compile time (most take well under JAX's 1 s default).
# Unset: no persistent cache, each process compiles everything. The tests of the cache
# itself turn it off around them (test_compilation_cache.no_jax_cache).
TEST_JAX_CACHE = os.environ.get("AWEVSM_TEST_JAX_CACHE", "").strip()
if TEST_JAX_CACHE:
    import jax  # noqa: E402

    jax.config.update("jax_compilation_cache_dir", TEST_JAX_CACHE)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)


def wing(planform="rectangular", span=10.0, root_chord=1.0, panels=20, **kw):
    """A one-surface kite from keyword arguments in file units (degrees)."""
    s = {"name": "wing", "planform": planform, "span": span, "root_chord": root_chord, "panels": panels}
    s.update(kw)
    return awevsm.parse_kite({"surfaces": [s]})


def thesis_states():
    """Thesis §3.2: kite airspeed x-component 45 m/s, wind z-component −4 … −10 m/s."""
    return [awevsm.State.from_velocity([45.0, 0.0, float(w)]) for w in range(4, 11)]


@pytest.fixture(scope="session")
def elliptic16():
    return awevsm.load_kite("elliptic-ar16")


def rel(a, b):
    return float(np.abs(np.asarray(a) / np.asarray(b) - 1.0))


@pytest.fixture(autouse=True)
def _no_executable_store_after_the_test():
    """An in-process CLI call turns on awevsm's executable store beside a JAX cache
    that is already set (awevsm.enable_compilation_cache), as it does for a user; with
    the shared test cache (TEST_JAX_CACHE) it would stay on for every later test of the
    worker, which would then differ from a run without the cache."""
    yield
    if TEST_JAX_CACHE:
        from awevsm import _compile

        _compile.set_executable_store(None)


def host_panels(kite):
    """The panels of ``kite`` as NumPy arrays (``build_panels(…, xp=np)``), as a
    concrete kite's solve builds them (awevsm.vsm.geometry_cache), for tests that read
    the geometry. tests/test_result.py checks the NumPy build against the traced one."""
    import dataclasses

    import jax

    params = jax.tree_util.tree_map(np.asarray, kite.params)
    return awevsm.build_panels(dataclasses.replace(kite, params=params), xp=np)
