"""Property tests over random valid kites (hypothesis, 200 examples per property).

Every example has the same panel counts and surface kinds, so each property compiles
its programs once and the examples only change the parameter arrays (no recompile per
example). The examples are derandomised: the suite sees the same 200 kites each run.
Measured on the project's 2-core machine (quick compile tier): symmetry 8 s, mirror
13 s; surface order 28 s and gradients 57 s (their compiles), marked slow.
"""

import dataclasses
import math

import jax
import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import awevsm  # noqa: E402

N = 200
SETTINGS = settings(
    max_examples=N, deadline=None, derandomize=True, database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)  # fmt: skip


def u(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


# A wing, a horizontal tail and a fin on the symmetry plane: the parameters of a
# conventional kite, inside the kite file's ranges.
KITE = st.fixed_dictionaries(
    {
        "wing.span": u(4.0, 40.0),
        "wing.root_chord": u(0.5, 3.0),
        "taper": u(0.2, 1.0),
        "wing.dihedral": u(-0.17, 0.17),
        "wing.sweep": u(-0.35, 0.5),
        "wing.twist": u(-0.09, 0.09),
        "wing.incidence": u(-0.09, 0.09),
        "ht.span": u(1.0, 8.0),
        "ht.root_chord": u(0.3, 1.5),
        "tail_arm": u(3.0, 12.0),
        "vt.span": u(0.5, 3.0),
        "vt.root_chord": u(0.3, 1.5),
    }
)


@pytest.fixture(scope="module")
def conventional():
    return awevsm.parse_kite(
        {
            "name": "random",
            "surfaces": [
                {"name": "wing", "planform": "tapered", "span": 10.0, "root_chord": 1.0, "tip_chord": 0.5, "panels": 12},
                {"name": "ht", "planform": "rectangular", "span": 3.0, "root_chord": 0.8, "panels": 6,
                 "origin": [6.0, 0.0, 0.0]},
                {"name": "vt", "planform": "rectangular", "span": 1.5, "root_chord": 0.8, "panels": 4,
                 "vertical": True, "origin": [6.0, 0.0, 0.0]},
            ],
        }
    )  # fmt: skip


def _apply(kite, p):
    kw = {k: v for k, v in p.items() if "." in k}
    kw["wing.tip_chord"] = p["wing.root_chord"] * p["taper"]
    kw["ht.origin"] = np.array([p["tail_arm"], 0.0, 0.0])
    kw["vt.origin"] = np.array([p["tail_arm"], 0.0, 0.0])
    return kite.replace(**kw)


@SETTINGS
@given(p=KITE, alpha=u(-0.07, 0.17), speed=u(5.0, 60.0))
def test_symmetric_kite_at_zero_sideslip(conventional, p, alpha, speed):
    """β = 0, no roll or yaw rate: no side force, rolling or yawing moment, and a
    mirror-symmetric circulation on the mirrored surfaces (the panel stations are
    exactly antisymmetric, so to rounding)."""
    kite = _apply(conventional, p)
    r = awevsm.solve(kite, awevsm.State.create(alpha, 0.0, speed, rates=(0.0, 0.01, 0.0)))
    assert r.converged
    for c in ("CY", "Cl", "Cn"):
        assert abs(float(getattr(r, c))) <= 1e-12, (c, float(getattr(r, c)))
    g = np.asarray(r.gamma)
    for name in ("wing", "ht"):
        s = awevsm.vsm.geometry.surface_slices(kite.spec)[name]
        np.testing.assert_allclose(g[s], g[s][::-1], rtol=0, atol=1e-12 * np.max(np.abs(g)))


# The spanwise stations of explicit sections are static (part of the kite's structure),
# so the segment lengths keep one ratio (second = 1.5 × first) and only the first
# length, the second's direction, and x, chords and twists vary: one compile.
SECTIONS = st.fixed_dictionaries(
    {
        "x1": u(-0.5, 1.0), "y1": u(2.0, 6.0), "phi": u(-0.7, 1.0), "x2": u(-0.5, 2.0),
        "c0": u(0.5, 2.0), "c1": u(0.3, 2.0), "c2": u(0.1, 1.5),
        "t0": u(-5.0, 5.0), "t1": u(-5.0, 5.0), "t2": u(-5.0, 5.0),
    }
)  # fmt: skip
REF = {"area": 10.0, "span": 12.0, "chord": 1.0, "point": [0.3, 0.0, 0.0]}
M = 6  # panels per half


def _sections(q, flip=False):
    l2 = 1.5 * q["y1"]  # root panels (≤ 2.5 y1 / 6 wide) lie in the flat first segment
    tip = (q["x2"], q["y1"] + l2 * math.cos(q["phi"]), l2 * math.sin(q["phi"]))
    pts = [(0.0, 0.0, 0.0), (q["x1"], q["y1"], 0.0), tip]
    sec = [
        {"leading_edge": [x, -y if flip else y, z], "chord": q[f"c{i}"], "twist_deg": q[f"t{i}"]}
        for i, (x, y, z) in enumerate(pts)
    ]
    return sec[::-1] if flip else sec


@SETTINGS
@given(
    q=SECTIONS,
    alpha=u(-0.07, 0.17),
    beta=u(-0.1, 0.1),
    rates=st.tuples(u(-0.02, 0.02), u(-0.02, 0.02), u(-0.02, 0.02)),
)
def test_mirrored_surface_equals_its_explicit_halves(q, alpha, beta, rates):
    """A mirrored explicit surface and its two halves given as separate surfaces are
    the same vortex system, at any α, β and rates: linear spacing puts the same panel
    edges on both, the root panels lie in a flat root segment (at a dihedral kink the
    mirrored surface's shared root edge takes the mean normal of its two panels, each
    half its own panel's), and ``core_cross = 0`` (the extra core is for filaments of other surfaces:
    between two surfaces it is a deliberate modelling difference)."""
    full = awevsm.parse_kite(
        {"name": "m", "reference": REF,
         "surfaces": [{"name": "w", "panels": 2 * M, "spacing": "linear", "sections": _sections(q)}]}
    )  # fmt: skip
    halves = awevsm.parse_kite(
        {"name": "h", "reference": REF,
         "surfaces": [{"name": "l", "panels": M, "spacing": "linear", "mirror": False, "sections": _sections(q, True)},
                      {"name": "r", "panels": M, "spacing": "linear", "mirror": False, "sections": _sections(q)}]}
    )  # fmt: skip
    opts = awevsm.SolverOptions(core_cross=0.0)
    state = awevsm.State.create(alpha, beta, 20.0, rates=rates)
    a, b = awevsm.solve(full, state, opts), awevsm.solve(halves, state, opts)
    assert a.converged and b.converged
    for c in ("CL", "CD", "CY", "Cl", "Cm", "Cn"):
        assert float(getattr(a, c)) == pytest.approx(float(getattr(b, c)), rel=1e-10, abs=1e-12), c
    np.testing.assert_allclose(a.gamma, b.gamma, rtol=1e-10, atol=1e-12)


@pytest.mark.slow
@SETTINGS
@given(p=KITE, alpha=u(-0.07, 0.17), beta=u(-0.1, 0.1))
def test_surface_order_does_not_matter(conventional, p, alpha, beta):
    """The same three surfaces listed in the reverse order (reference values given,
    so the defaults from the first surface play no part) give the same coefficients."""
    kite = _apply(conventional, p)
    kite = kite.replace(**{f"reference.{k}": v for k, v in awevsm.reference_values(kite).items()})
    spec = kite.spec
    rev = type(kite)(
        params=kite.params, reference=kite.reference, polars=kite.polars,
        spec=type(spec)(name=spec.name, surfaces=spec.surfaces[::-1], controls=spec.controls),
    )  # fmt: skip
    state = awevsm.State.create(alpha, beta, 20.0)
    a, b = awevsm.solve(kite, state), awevsm.solve(rev, state)
    for c in ("CL", "CD", "CY", "Cl", "Cm", "Cn"):
        assert float(getattr(a, c)) == pytest.approx(float(getattr(b, c)), rel=1e-10, abs=1e-12), c


@jax.jit
def _grad_cl(kite, alpha):
    """∂CL/∂(kite parameters, α): one program for every example (same structure)."""

    def cl(params, a):
        k = dataclasses.replace(kite, params=params)
        return awevsm.solve(k, awevsm.State.create(a, 0.0, 20.0)).CL

    return jax.grad(cl, argnums=(0, 1))(kite.params, alpha)


@pytest.mark.slow
@SETTINGS
@given(p=KITE, alpha=u(-0.07, 0.17))
def test_gradients_are_finite(conventional, p, alpha):
    """∂CL/∂(α, every surface parameter) through the implicit Γ solve: finite, and
    the lift slope and ∂CL/∂(wing incidence) positive (thin airfoils: no stall)."""
    kite = _apply(conventional, p)
    dp, da = _grad_cl(kite, alpha)
    assert float(da) > 0 and float(dp["wing"]["incidence"]) > 0
    for leaf in jax.tree_util.tree_leaves(dp):
        assert np.all(np.isfinite(np.asarray(leaf)))
