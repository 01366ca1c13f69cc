"""2-D limit, symmetry and method options."""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest
from conftest import wing

import awevsm


@pytest.fixture(scope="module")
def long_wing():
    # AR 1000: the VSM's 2-D self-term must give back the section polar.
    return wing(span=1000.0, root_chord=1.0, panels=40, airfoil="naca2412")


@pytest.mark.parametrize("alpha_deg", [1.0, 2.0])
def test_2d_limit_reproduces_polar(long_wing, alpha_deg):
    # Mid-span c_l is within 0.12 % of the polar. The total CL is lower by the
    # finite-span loss of a rectangular wing, ≈ a₀(1+τ)/(πAR) ≈ 0.45 % at AR 1000
    # (the LLT mode gives the same 0.44 %; it falls to 0.13 % at AR 4000).
    a = np.deg2rad(alpha_deg)
    r = awevsm.solve(long_wing, awevsm.State.create(a, airspeed=20.0), awevsm.SolverOptions(model="VSM"))
    assert bool(r.converged)
    cl2d = float(awevsm.vsm.polars.evaluate(long_wing.polars, np.array([0]), jnp.array([a]))[0][0])
    mid = int(np.argmin(np.abs(np.asarray(r.ac[:, 1]))))
    assert float(r.cl[mid]) == pytest.approx(cl2d, rel=5e-3)
    assert float(r.CL) == pytest.approx(cl2d, rel=5e-3)


def test_2d_limit_deficit_is_finite_span_loss():
    # The CL deficit is the lifting-line loss of the finite span: it shrinks ≈ 3.5× from
    # AR 1000 to AR 4000 (∝ ln(AR)/AR for a rectangular wing) while mid-span c_l → 2-D.
    a = np.deg2rad(4.0)
    deficits = []
    for span in (1000.0, 4000.0):
        r = awevsm.solve(wing(span=span, root_chord=1.0, panels=40), awevsm.State.create(a, airspeed=20.0))
        deficits.append(1 - float(r.CL) / (2 * np.pi * a))
    assert 0.0 < deficits[1] < deficits[0] / 3


def test_2d_limit_thin_airfoil():
    k = wing(span=1000.0, root_chord=1.0, panels=40)
    a = np.deg2rad(4.0)
    r = awevsm.solve(k, awevsm.State.create(a, airspeed=20.0))
    assert float(r.CL) == pytest.approx(2 * np.pi * a, rel=5e-3)
    mid = int(np.argmin(np.abs(np.asarray(r.ac[:, 1]))))
    assert float(r.cl[mid]) == pytest.approx(2 * np.pi * a, rel=5e-3)


@pytest.mark.slow
def test_vsm_without_self_term_would_fail_2d_limit():
    # Shows the self-term matters: without it the 3/4-chord point sees the bound
    # vortex's own 2-D downwash Γ/(πc) and c_l collapses (c_l = 2π(α − c_l/2π)).
    k = wing(span=1000.0, root_chord=1.0, panels=40)
    a = np.deg2rad(4.0)
    st = awevsm.State.create(a, airspeed=20.0)
    opts = awevsm.SolverOptions(model="VSM")
    from awevsm.vsm.circulation import GammaStatic, solve_gamma
    from awevsm.vsm.geometry import airfoil_index
    from awevsm.vsm.problem import prepare_problem

    _, _, problem = prepare_problem(k, st, opts)
    panels = awevsm.build_panels(k)
    self_2d = panels.z_hat / (jnp.pi * panels.chord)[:, None]
    aic = tuple(a - jnp.eye(panels.n) * self_2d[:, k][:, None] for k, a in enumerate(problem.aic))
    problem = dataclasses.replace(problem, aic=aic)
    g, status = solve_gamma(GammaStatic(tuple(airfoil_index(k.spec)), opts), problem)
    cl_mid = 2 * float(g[20]) / (20.0 * 1.0)
    assert cl_mid == pytest.approx(np.pi * a, rel=2e-2)  # half the 2-D value


@pytest.fixture(scope="module")
def swept_dihedral():
    return wing(
        "tapered",
        span=8.0,
        root_chord=1.2,
        tip_chord=0.6,
        panels=16,
        dihedral_deg=6.0,
        sweep_deg=15.0,
        twist_deg=-2.0,
    )


@pytest.mark.parametrize("model", ["VSM", "LLT"])
def test_symmetry_at_zero_sideslip(swept_dihedral, model):
    r = awevsm.solve(
        swept_dihedral, awevsm.State.create(0.1, airspeed=25.0), awevsm.SolverOptions(model=model)
    )
    for c in (r.CY, r.Cl, r.Cn):
        assert abs(float(c)) < 1e-12
    g = np.asarray(r.gamma)
    np.testing.assert_allclose(g, g[::-1], rtol=1e-11, atol=1e-13)


def test_sideslip_flips_lateral_coefficients(swept_dihedral):
    opts = awevsm.SolverOptions()
    p = awevsm.solve(swept_dihedral, awevsm.State.create(0.1, 0.08, 25.0), opts)
    m = awevsm.solve(swept_dihedral, awevsm.State.create(0.1, -0.08, 25.0), opts)
    for c in ("CY", "Cl", "Cn"):
        assert float(getattr(p, c)) == pytest.approx(-float(getattr(m, c)), rel=1e-11, abs=1e-14)
        assert abs(float(getattr(p, c))) > 1e-5
    for c in ("CL", "CD", "Cm"):
        assert float(getattr(p, c)) == pytest.approx(float(getattr(m, c)), rel=1e-11)
    # Positive dihedral is laterally stable: Cl < 0 for wind from the right.
    assert float(p.Cl) < 0


def test_method_options_give_documented_differences(elliptic16):
    """Measured on the thesis wing at α = 8.9° (w = 7 m/s), see docs/solver.md."""
    st = awevsm.State.from_velocity([45.0, 0.0, 7.0])
    res = {
        (m, f): awevsm.solve(elliptic16, st, awevsm.SolverOptions(model=m, filaments=f))
        for m in ("VSM", "LLT")
        for f in (3, 5)
    }
    cl = {k: float(v.CL) for k, v in res.items()}
    # VSM (3/4-chord condition) lifts ≈1.5–2 % less than LLT: a lifting-surface effect.
    for f in (3, 5):
        assert 0.01 < 1 - cl[("VSM", f)] / cl[("LLT", f)] < 0.03
    # 5 filaments bind the first leg to the chord line: a small (0.05–0.5 %) change.
    for m in ("VSM", "LLT"):
        d = abs(cl[(m, 5)] / cl[(m, 3)] - 1)
        assert 2e-4 < d < 5e-3


def test_body_wake_vs_freestream_wake(elliptic16):
    # Legs along body x (AVL) vs along V∞: equal at α → 0, ≈1 % apart at 12.5°.
    small = awevsm.State.from_velocity([45.0, 0.0, 0.3])
    big = awevsm.State.from_velocity([45.0, 0.0, 10.0])
    o_b = awevsm.SolverOptions(model="LLT", filaments=3, wake="body")
    o_f = awevsm.SolverOptions(model="LLT", filaments=3, wake="freestream")
    d_small = abs(
        float(awevsm.solve(elliptic16, small, o_b).CL) / float(awevsm.solve(elliptic16, small, o_f).CL) - 1
    )
    d_big = abs(
        float(awevsm.solve(elliptic16, big, o_b).CL) / float(awevsm.solve(elliptic16, big, o_f).CL) - 1
    )
    assert d_small < 1e-4
    assert 3e-3 < d_big < 3e-2


def test_forces_scale_with_dynamic_pressure():
    k = wing(panels=12)
    r1 = awevsm.solve(k, awevsm.State.create(0.05, airspeed=10.0, rho=1.0))
    r2 = awevsm.solve(k, awevsm.State.create(0.05, airspeed=30.0, rho=0.5))
    assert float(r1.CL) == pytest.approx(float(r2.CL), rel=1e-12)
    np.testing.assert_allclose(np.asarray(r2.force), np.asarray(r1.force) * 4.5, rtol=1e-11)
