"""vmap over states equals a loop, and nothing recompiles per point."""

import jax
import jax.numpy as jnp
import numpy as np
from conftest import wing

import awevsm
from awevsm.vsm.solve import solve_cache_size

KITE = wing(panels=16, dihedral_deg=3.0)


def states(alphas, beta=0.02):
    n = alphas.shape[0]
    return awevsm.State(
        alpha=jnp.asarray(alphas), beta=jnp.full(n, beta), airspeed=jnp.full(n, 20.0),
        rho=jnp.full(n, 1.225), rates=jnp.zeros((n, 3)), controls=jnp.zeros((n, 0)),
    )  # fmt: skip


def test_vmap_equals_loop_without_recompiling():
    alphas = np.deg2rad(np.linspace(-4.0, 12.0, 64))
    batched = jax.jit(jax.vmap(lambda s: awevsm.solve(KITE, s)))(states(alphas))
    awevsm.solve(KITE, awevsm.State.create(0.0, 0.02, 20.0))
    before = solve_cache_size()
    loop = [awevsm.solve(KITE, awevsm.State.create(float(a), 0.02, 20.0)) for a in alphas]
    assert solve_cache_size() == before  # 64 new angles, no new compilation
    for c in ("CL", "CD", "CY", "Cl", "Cm", "Cn"):
        np.testing.assert_allclose(
            np.asarray(getattr(batched, c)), [float(getattr(r, c)) for r in loop], rtol=1e-12, atol=1e-15
        )
    assert bool(jnp.all(batched.status.converged))


def test_new_geometry_values_do_not_recompile():
    awevsm.solve(KITE, awevsm.State.create(0.05, airspeed=20.0))
    before = solve_cache_size()
    for span in (8.0, 9.0, 11.0):
        awevsm.solve(KITE.replace(**{"wing.span": span}), awevsm.State.create(0.05, airspeed=20.0))
    assert solve_cache_size() == before
