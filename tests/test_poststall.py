"""Through stall with real polars: convergence or flags, CL_max, sweep direction, 2-D limit."""

import jax.numpy as jnp
import numpy as np
import pytest
from conftest import wing

import awevsm
from awevsm.analyses.continuation import sweep_alpha
from awevsm.vsm import polars
from awevsm.vsm.circulation import residual, residual_scale
from awevsm.vsm.problem import prepare_problem, problem_static

ALPHAS = np.deg2rad(np.arange(0.0, 25.01, 1.0))
STATE = awevsm.State.create(0.0, airspeed=20.0)
OPTS = awevsm.SolverOptions()


@pytest.fixture(scope="module")
def ar8():
    # Rectangular AR 8 wing, NACA 2412 (2-D stall at 18.25°, c_l,max 1.66).
    return wing(span=8.0, root_chord=1.0, panels=16, airfoil="naca2412")


@pytest.fixture(scope="module")
def sweeps(ar8):
    return sweep_alpha(ar8, ALPHAS, OPTS, state=STATE), sweep_alpha(ar8, ALPHAS[::-1], OPTS, state=STATE)


def _independent_residual(kite, alpha, gamma):
    """Scaled residual ‖F(Γ)‖∞/(V c) recomputed from scratch for a returned Γ."""
    st = awevsm.State.create(alpha, airspeed=20.0)
    _, _, theta = prepare_problem(kite, st, OPTS)
    f = residual(problem_static(kite, OPTS), gamma, theta)
    return float(jnp.max(jnp.abs(f)) / residual_scale(theta))


@pytest.mark.slow
def test_every_point_converged_or_flagged(ar8, sweeps):
    for sw in sweeps:
        for a, r in zip(sw.alpha, sw.results, strict=True):
            res = _independent_residual(ar8, a, r.gamma)
            assert res == pytest.approx(float(r.residual), rel=1e-3, abs=1e-14)
            if bool(r.converged):
                assert res <= 1e-10
            else:
                assert res > OPTS.tol
        # With continuation every point of this sweep converges.
        assert np.all(sw.converged), list(zip(np.rad2deg(sw.alpha), sw.start, strict=True))


@pytest.mark.slow
def test_fold_is_flagged_not_silently_wrong(ar8, sweeps):
    # Warm-starting 25° from the attached-type solution at 24° finds no root (the branch
    # folds between 24° and 25°): the solve says so instead of returning a wrong Γ.
    up, _ = sweeps
    g24 = up.results[24].gamma
    r = awevsm.solve(ar8, awevsm.State.create(ALPHAS[25], airspeed=20.0), OPTS, g24)
    assert not bool(r.converged)
    assert float(r.residual) > 1e-4
    assert _independent_residual(ar8, ALPHAS[25], r.gamma) > 1e-4
    # The sweep recovered by restarting from Γ = 0: a jump to the stalled branch.
    assert up.start[25] == "restart" and bool(up.converged[25])


def test_cl_has_a_maximum(sweeps):
    up, _ = sweeps
    cl = up.CL
    i = int(np.argmax(cl))
    assert 0 < i < cl.size - 1
    assert np.all(np.diff(cl[: i + 1]) > 0)
    assert cl[-1] < cl[i] - 0.1
    # The 3-D wing stalls later and lower than its section (induced angle).
    assert np.deg2rad(18.25) < ALPHAS[i] and cl[i] < 1.66


def test_sweep_direction_agrees_up_to_stall_then_documented_hysteresis(sweeps):
    up, down = sweeps
    cu, cd = up.CL, down.CL[::-1]
    i_max = int(np.argmax(cu))
    # Identical (to Newton's tolerance) through CL_max …
    np.testing.assert_allclose(cu[: i_max + 1], cd[: i_max + 1], rtol=0, atol=1e-9)
    # … a hysteresis loop between CL_max and the fold (docs/polars.md, "Post-stall"),
    # where the down sweep stays on a branch with stall cells: at most 5 % apart …
    loop = np.flatnonzero(np.abs(cu - cd) > 1e-9)
    assert loop.size > 0 and loop.min() > i_max
    assert np.max(np.abs(cu - cd) / cu) < 0.05
    # … and one branch again past the fold.
    assert abs(cu[-1] - cd[-1]) < 1e-9


def test_warm_start_cuts_iterations_and_cold_sweep_matches_solve(ar8, sweeps):
    up, _ = sweeps
    cold = sweep_alpha(ar8, ALPHAS[[5, 12, 18]], OPTS, warm_start=False, state=STATE)
    assert cold.start == ("cold",) * 3
    for a, r in zip(cold.alpha, cold.results, strict=True):
        ref = awevsm.solve(ar8, awevsm.State.create(a, airspeed=20.0), OPTS)
        assert float(r.CL) == float(ref.CL)
    assert up.start[0] == "cold" and set(up.start[1:25]) == {"warm"}
    assert np.sum(up.iterations[[5, 12, 18]]) < np.sum(cold.iterations)  # continuation saves iterations
    st = up.stacked()
    assert st.CL.shape == (26,) and st.gamma.shape == (26, 16)
    with pytest.raises(awevsm.InputError, match="alphas"):
        sweep_alpha(ar8, [], OPTS)


@pytest.fixture(scope="module")
def long_wing():
    return wing(span=1000.0, root_chord=1.0, panels=40, airfoil="naca2412")


LONG_ALPHAS = np.deg2rad([4.0, 12.0, 16.0, 18.25, 20.0, 22.0, 25.0])


@pytest.mark.slow  # ~11 s; the fast 2-D limit is tests/test_physics.py
def test_2d_limit_with_real_polars_through_stall(long_wing):
    """AR 1000: mid-span c_l is the 2-D polar, stall included, within 0.2 % (measured
    ≤ 0.11 %). The total CL differs from the 2-D c_l(α) by the finite-span induced
    angle ᾱ_i ≈ 0.03–0.08° (largest near the tips): CL ≈ c_l(α − α_i), so CL < c_l(α)
    while the slope is positive and CL > c_l(α) post-stall, where it is negative."""
    sw = sweep_alpha(long_wing, LONG_ALPHAS, OPTS, state=STATE)
    assert np.all(sw.converged)
    p = awevsm.build_panels(long_wing)
    mid = int(np.argmin(np.abs(np.asarray(p.ac[:, 1]))))
    w = np.asarray(p.width)
    cl2d = np.asarray(
        polars.evaluate(long_wing.polars, np.zeros(LONG_ALPHAS.size, int), jnp.asarray(LONG_ALPHAS))[0]
    )
    for i, r in enumerate(sw.results):
        assert float(r.cl[mid]) == pytest.approx(cl2d[i], rel=2e-3)
        assert float(r.CL) == pytest.approx(cl2d[i], rel=1e-2)
        # the CL is the span average of the sections' c_l at their effective angles
        assert float(r.CL) == pytest.approx(np.sum(np.asarray(r.cl) * w) / np.sum(w), rel=2e-3)
    deficit = 1 - sw.CL / cl2d
    assert np.all(deficit[:3] > 1e-3)  # attached: finite-span loss ≈ 0.2–0.5 %
    assert np.all(deficit[-2:] < -1e-3)  # well past stall: CL above c_l(α)
