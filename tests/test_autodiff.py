"""Derivatives through the implicit Γ solve against central finite differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import wing

import awevsm

OPTS = awevsm.SolverOptions(tol=1e-15, max_iter=40)
BASE = wing("tapered", span=10.0, root_chord=1.2, tip_chord=0.7, panels=14, dihedral_deg=5.0, sweep_deg=10.0)
X0 = jnp.array([0.08, 0.05, 10.0, 1.2, np.deg2rad(5.0)])  # α, β, span, root chord, dihedral
NAMES = ("alpha", "beta", "span", "root_chord", "dihedral")


def coeffs(x, rates=(0.0, 0.0, 0.0)):
    a, b, span, chord, dih = x
    k = BASE.replace(**{"wing.span": span, "wing.root_chord": chord, "wing.dihedral": dih})
    st = awevsm.State(
        alpha=a,
        beta=b,
        airspeed=jnp.asarray(20.0),
        rho=jnp.asarray(1.225),
        rates=jnp.asarray(rates),
        controls=jnp.zeros(0),
    )
    r = awevsm.solve(k, st, OPTS)
    return jnp.stack([r.CL, r.CD, r.Cl, r.CY, r.Cm, r.Cn])


def central_fd(f, x, h=1e-4):
    cols = []
    for i in range(x.shape[0]):
        e = jnp.zeros_like(x).at[i].set(h * max(1.0, abs(float(x[i]))))
        cols.append((f(x + e) - f(x - e)) / (2 * e[i]))
    return np.stack(cols, axis=-1)


def assert_close_rowwise(J, Jfd, rtol=1e-6):
    # Relative to each output's largest sensitivity, so that structurally tiny entries
    # (e.g. ∂CL/∂β at small β) are compared at the output's scale.
    scale = np.max(np.abs(Jfd), axis=-1, keepdims=True)
    np.testing.assert_array_less(
        np.abs(np.asarray(J) - Jfd), np.broadcast_to(rtol * scale + 1e-14, Jfd.shape)
    )


@pytest.mark.parametrize("rates", [(0.0, 0.0, 0.0), (0.06, -0.04, 0.05)])
def test_jacfwd_matches_central_differences(rates):
    f = lambda x: coeffs(x, rates)  # noqa: E731
    J = jax.jacfwd(f)(X0)
    assert np.all(np.isfinite(np.asarray(J)))
    assert_close_rowwise(J, central_fd(f, X0))


def test_grad_matches_jacfwd_and_fd():
    J = jax.jacfwd(lambda x: coeffs(x, (0.02, 0.03, -0.02)))(X0)
    for row, name in ((0, "CL"), (1, "CD"), (2, "Cl")):
        g = jax.grad(lambda x: coeffs(x, (0.02, 0.03, -0.02))[row])(X0)  # noqa: B023
        np.testing.assert_allclose(np.asarray(g), np.asarray(J[row]), rtol=1e-9, atol=1e-13, err_msg=name)
    fd = central_fd(lambda x: coeffs(x, (0.02, 0.03, -0.02))[0], X0)
    np.testing.assert_allclose(
        np.asarray(jax.grad(lambda x: coeffs(x, (0.02, 0.03, -0.02))[0])(X0)), fd, rtol=1e-6
    )


def test_rate_derivatives_match_fd():
    # d/d(p̂, q̂, r̂) at nonzero rates: the rotation enters the local wind at every point.
    def f(rates):
        return coeffs(X0, rates)

    r0 = jnp.array([0.05, 0.03, -0.04])
    J = jax.jacfwd(f)(r0)
    assert_close_rowwise(J, central_fd(f, r0, h=1e-4))
    # Roll damping and pitch damping have the physical signs.
    assert float(J[2, 0]) < 0  # Clp
    assert float(J[4, 1]) < 0  # Cmq (reference point at the origin, the root LE)


def test_no_nan_gradient_at_zero_sideslip_and_zero_rates():
    g = jax.grad(lambda x: coeffs(x)[2])(X0.at[1].set(0.0))
    assert np.all(np.isfinite(np.asarray(g)))
