"""Thesis validation case: elliptic wing, AR 16, against the analytic lifting line."""


import jax
import numpy as np
import pytest
from conftest import host_panels, thesis_states, wing

import awevsm

AR = 16.0


def analytic(alpha):
    cl = 2 * np.pi * alpha / (1 + 2 / AR)
    return cl, cl**2 / (np.pi * AR)


def with_panels(kite, n):
    return kite.with_panels(n)


def errors(kite, options):
    out = []
    for st in thesis_states():
        r = awevsm.solve(kite, st, options)
        assert bool(r.converged) and float(r.residual) <= 1e-12
        cl_a, cd_a = analytic(float(st.alpha))
        e = float(r.CL) ** 2 / (np.pi * AR * float(r.CD))
        out.append((float(r.CL) / cl_a - 1, float(r.CD) / cd_a - 1, e - 1))
    return np.abs(np.array(out)).max(axis=0)


def test_builtin_is_ar16(elliptic16):
    ref = awevsm.reference_values(elliptic16)
    panels = host_panels(elliptic16)
    area = float(np.sum(panels.chord * panels.width))
    assert float(ref["span"]) ** 2 / float(ref["area"]) == pytest.approx(16.0)
    assert area == pytest.approx(16.0, rel=2e-3)  # midpoint-rule area of the ellipse
    assert panels.n == 31


def test_default_reference_values_on_the_host_equal_the_traced_ones():
    """A concrete first surface's defaults come from NumPy on the host, a traced one's
    from the traced panels: the same numbers, and the traced ones differentiate (a
    tapered, swept wing of projected span b and dihedral Γ, its panels' widths along the
    surface: S = b(c_r + c_t)/(2 cos Γ) exactly)."""
    kite = wing("tapered", span=8.0, root_chord=1.2, tip_chord=0.6, sweep_deg=15.0, dihedral_deg=6.0, panels=12, spacing="linear")
    assert not kite.reference  # every value a default
    host = awevsm.reference_values(kite)
    traced = jax.jit(lambda k: awevsm.reference_values(k))(kite)
    for k in ("area", "span", "chord", "point"):
        assert isinstance(host[k], jax.Array)
        np.testing.assert_allclose(host[k], traced[k], rtol=1e-14, atol=0)
    assert float(host["span"]) == pytest.approx(8.0, rel=1e-12)
    cos = np.cos(np.radians(6.0))
    assert float(host["area"]) == pytest.approx(8.0 * 0.9 / cos, rel=1e-12)
    d_area = jax.jit(jax.grad(lambda s: awevsm.reference_values(kite.replace(**{"wing.span": s}))["area"]))(8.0)
    assert float(d_area) == pytest.approx(0.9 / cos, rel=1e-12)


def test_llt_matches_analytic_lifting_line(elliptic16):
    # Classical LLT: control points on the bound vortex, straight legs along V∞.
    err_cl, err_cd, _ = errors(elliptic16, awevsm.SolverOptions(model="LLT", filaments=3))
    assert err_cl < 2e-3
    assert err_cd < 1e-2


def test_vsm_oswald_efficiency_and_lift(elliptic16):
    err_cl, _, err_e = errors(elliptic16, awevsm.SolverOptions(model="VSM"))
    assert err_e < 1e-2
    assert err_cl < 3e-2


def test_llt_error_shrinks_with_sections(elliptic16):
    # At the thesis' first point (w = 4 m/s, α = 5.1°) the discretisation error
    # dominates. At α = 12.5° the nonlinear solve (atan2 for α, |U|² in the
    # circulation) sits O(α²) ≈ 5e-4 above the linear analytic result, so the error
    # there stops shrinking below 31 sections; that offset is inside the 0.2 % bound.
    opts = awevsm.SolverOptions(model="LLT", filaments=3)
    st = awevsm.State.from_velocity([45.0, 0.0, 4.0])
    cl_a, cd_a = analytic(float(st.alpha))
    errs = []
    for n in (11, 31, 61):
        r = awevsm.solve(with_panels(elliptic16, n), st, opts)
        errs.append(abs(float(r.CL) / cl_a - 1) + abs(float(r.CD) / cd_a - 1))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-4


def test_vsm_converges_with_sections(elliptic16):
    # The VSM converges to its own limit (≈1.8 % below the lifting line: the 3/4-chord
    # condition is a lifting-surface correction); measure against 121 sections.
    opts = awevsm.SolverOptions(model="VSM")
    st = awevsm.State.from_velocity([45.0, 0.0, 7.0])
    fine = awevsm.solve(with_panels(elliptic16, 121), st, opts)
    errs = []
    for n in (11, 31, 61):
        r = awevsm.solve(with_panels(elliptic16, n), st, opts)
        errs.append(abs(float(r.CL) / float(fine.CL) - 1) + abs(float(r.CD) / float(fine.CD) - 1))
    assert errs[0] > errs[1] > errs[2]


def test_elliptic_circulation_is_elliptic(elliptic16):
    r = awevsm.solve(
        elliptic16, awevsm.State.create(0.1, airspeed=30.0), awevsm.SolverOptions(model="LLT", filaments=3)
    )
    y = np.asarray(r.ac[:, 1])
    g = np.asarray(r.gamma)
    shape = g / g.max()
    ellipse = np.sqrt(1 - (2 * y / 16.0) ** 2)
    assert np.max(np.abs(shape - ellipse)) < 5e-3
    # Constant downwash: α_eff is uniform along the span.
    a = np.asarray(r.alpha_eff)
    assert np.ptp(a) < 1e-3 * np.mean(a)
