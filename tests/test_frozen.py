"""awevsm.analyses.frozen: a vortex system built once gives awevsm.solve's results and derivatives.

Kept fast: the 12-panel dihedral wing of test_sweep and the small tails kite of the
test suite, one compiled shape each.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import wing

import awevsm
from awevsm.analyses.frozen import freeze, solve_frozen

BODY = awevsm.SolverOptions(wake="body")
KITE = wing(panels=12, dihedral_deg=3.0)
STALL = wing(span=8.0, root_chord=1.0, panels=16, airfoil="naca2412")
COEFFS = ("CL", "CD", "CY", "Cl", "Cm", "Cn", "CDi_ff")


@pytest.fixture(scope="module")
def system():
    return freeze(KITE, BODY)


@pytest.mark.parametrize(
    "alpha_deg, beta_deg, rates",
    [
        (0.0, 0.0, (0, 0, 0)),
        (5.7, 3.0, (0.01, 0.02, -0.01)),
        (-3.0, -6.0, (0.0, -0.03, 0.02)),
        (11.0, 0.0, (0, 0, 0)),
    ],
)
def test_frozen_equals_solve(system, alpha_deg, beta_deg, rates):
    st = awevsm.State.create(np.deg2rad(alpha_deg), np.deg2rad(beta_deg), 23.0, 1.1, rates)
    r = solve_frozen(system, KITE, st, BODY)
    ref = awevsm.solve(KITE, st, BODY)
    assert bool(r.converged) and bool(ref.converged)
    for c in COEFFS:
        # The chord steps stop at tol/100 (Newton is then skipped): the same root.
        np.testing.assert_allclose(
            float(getattr(r, c)), float(getattr(ref, c)), rtol=1e-11, atol=1e-14, err_msg=c
        )
    np.testing.assert_allclose(r.gamma, ref.gamma, rtol=1e-10, atol=1e-13)


@pytest.mark.slow
def test_frozen_matrices_are_the_solve_matrices(system):
    # FrozenSystem.matrices stacks [AIC_cp (3 components), AIC_ac (3), Q_ff]; its block
    # views must be the matrices awevsm.solve builds for the same kite and options.
    from awevsm.vsm.induction import assemble_induction, kite_trefftz_matrix

    ref = awevsm.State.create(0.0873, airspeed=1.0)
    panels, _, _, aic, aic_ac = assemble_induction(KITE, ref, BODY)
    n = KITE.spec.n_panels
    assert system.matrices.shape == (7 * n, n)
    # Built here outside jit, they differ from the jitted build by rounding (~1e-17).
    pairs = list(zip(system.aic + system.aic_ac, aic + aic_ac, strict=True))
    pairs.append((system.q_ff, kite_trefftz_matrix(KITE, panels, ref, BODY)))
    for got, want in pairs:
        want = np.asarray(want)
        np.testing.assert_allclose(np.asarray(got), want, rtol=1e-12, atol=1e-13 * np.abs(want).max())


def test_frozen_skips_newton_where_the_chord_converged(system):
    # Attached flow near the reference state: the chord iteration lands on the root and
    # Newton does not run; its status is the chord's (converged, far below tol).
    st = awevsm.State.create(np.deg2rad(4.0), airspeed=23.0, rho=1.1)
    r = solve_frozen(system, KITE, st, BODY)
    assert bool(r.converged) and float(r.residual) <= BODY.tol * 1e-2
    assert 1 <= int(r.iterations) < 40


@pytest.mark.slow
def test_frozen_past_stall_falls_back_to_newton():
    # Reference at 5°; at 22° the section slope is negative and the chord iteration
    # with the attached-flow Jacobian cannot converge: Newton finishes from its iterate.
    system = freeze(STALL, BODY)
    st = awevsm.State.create(np.deg2rad(22.0), airspeed=20.0)
    r = solve_frozen(system, STALL, st, BODY)
    ref = awevsm.solve(STALL, st, BODY)
    assert bool(r.converged) and bool(ref.converged)
    np.testing.assert_allclose(float(r.CL), float(ref.CL), rtol=1e-9)
    # On its own the chord iteration with this reference does not converge there.
    from awevsm.vsm.solve import solve_shared

    batch = jax.tree_util.tree_map(lambda x: jax.numpy.asarray(x)[None], st)
    assert not bool(solve_shared(STALL, batch, system.j_inv, BODY).status.converged[0])


@pytest.mark.slow
def test_frozen_derivatives_match_solve(system):
    def coefs(f, x):
        s = awevsm.State(alpha=x[0], beta=x[1], airspeed=23.0, rho=1.1, rates=x[2:5])
        r = f(s)
        return jax.numpy.stack([getattr(r, c) for c in COEFFS])

    x = jax.numpy.array([0.1, 0.05, 0.01, -0.02, 0.03])
    frozen = jax.jacfwd(lambda x: coefs(lambda s: solve_frozen(system, KITE, s, BODY), x))(x)
    ref = jax.jacfwd(lambda x: coefs(lambda s: awevsm.solve(KITE, s, BODY), x))(x)
    np.testing.assert_allclose(frozen, ref, rtol=1e-9, atol=1e-12)
    g = jax.grad(lambda a: solve_frozen(system, KITE, awevsm.State(alpha=a, airspeed=23.0), BODY).CL)(0.1)
    h = 1e-6
    fd = [
        float(solve_frozen(system, KITE, awevsm.State(alpha=a, airspeed=23.0), BODY).CL)
        for a in (0.1 - h, 0.1 + h)
    ]
    assert float(g) == pytest.approx((fd[1] - fd[0]) / (2 * h), rel=1e-6)


def test_frozen_vmaps_over_states(system):
    alphas = np.deg2rad(np.linspace(-2.0, 8.0, 6))
    states = awevsm.State(alpha=alphas, beta=np.zeros(6), airspeed=np.full(6, 23.0), rho=np.full(6, 1.1),
                          rates=np.zeros((6, 3)), controls=np.zeros((6, 0)))  # fmt: skip
    batch = jax.vmap(lambda s: solve_frozen(system, KITE, s, BODY))(states)
    for i, a in enumerate(alphas):
        one = awevsm.solve(KITE, awevsm.State.create(a, airspeed=23.0, rho=1.1), BODY)
        np.testing.assert_allclose(float(batch.CL[i]), float(one.CL), rtol=1e-11, atol=1e-14)


def test_frozen_inside_jit_with_any_argument_traced(system):
    """Concrete calls take the tiered program (awevsm._compile), calls inside a trace
    its plain jit, whichever argument carries the tracer: only the kite, only the rates,
    only the system."""
    st = awevsm.State.create(0.05, 0.02, 23.0, 1.1, (0.01, 0.0, 0.0))
    ref = float(solve_frozen(system, KITE, st, BODY).CL)
    by_kite = jax.jit(lambda k: solve_frozen(system, k, st, BODY).CL)(KITE)
    by_rates = jax.jit(lambda p: solve_frozen(system, KITE, dataclasses.replace(st, rates=jnp.stack([p, 0.0, 0.0])), BODY).CL)(0.01)
    by_system = jax.jit(lambda s: solve_frozen(s, KITE, st, BODY).CL)(system)
    for got in (by_kite, by_rates, by_system):
        assert float(got) == pytest.approx(ref, rel=1e-12)


def test_frozen_needs_the_wake_along_x():
    with pytest.raises(awevsm.InputError, match="wake"):
        freeze(KITE, awevsm.SolverOptions())
    with pytest.raises(awevsm.InputError, match="wake"):
        solve_frozen(freeze(KITE, BODY), KITE, awevsm.State.create(0.1), awevsm.SolverOptions())
