"""State.create: host leaves, the caller's arrays left alone, same solves, derivatives."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import awevsm

KITE = {
    "surfaces": [{"name": "wing", "planform": "rectangular", "span": 10.0, "root_chord": 1.0, "panels": 8}]
}


@pytest.fixture(scope="module")
def kite():
    return awevsm.parse_kite(KITE)


def test_create_makes_host_leaves_and_copies_caller_arrays():
    rates = np.array([0.01, 0.02, 0.03])
    st = awevsm.State.create(0.1, airspeed=20.0, rates=rates)
    assert all(isinstance(x, (np.ndarray, np.float64)) for x in jax.tree_util.tree_leaves(st))
    assert st.rates is not rates and rates.flags.writeable  # the caller's array: not aliased, not frozen
    with pytest.raises(ValueError):
        st.rates[0] = 1.0  # the state's own copy is read-only
    rates[0] = 9.0
    assert st.rates[0] == 0.01


def test_host_state_solves_like_a_jax_state(kite):
    """The same operating point given as host leaves and as jax arrays: one compiled
    program sees the same values, so every coefficient and Γ agree to the last bit."""
    host = awevsm.State.create(0.08, 0.02, 20.0, 1.2, (0.01, -0.02, 0.03))
    dev = awevsm.State(*(jnp.asarray(x) for x in jax.tree_util.tree_leaves(host)))
    a, b = awevsm.solve(kite, host), awevsm.solve(kite, dev)
    for f in ("CL", "CD", "CY", "Cl", "Cm", "Cn", "gamma"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_create_is_differentiable(kite):
    """Traced inputs take the jnp path: dCL/dα through State.create equals a central
    difference of solves."""

    def cl(a):
        return awevsm.solve(kite, awevsm.State.create(a, airspeed=20.0)).CL

    g = jax.grad(cl)(0.08)
    h = 1e-5
    fd = (float(cl(0.08 + h)) - float(cl(0.08 - h))) / (2 * h)
    assert abs(float(g) - fd) <= 1e-6 * abs(fd)
    assert abs(float(g) - 2 * np.pi / (1 + 2 / 10.0)) < 0.25 * float(g)  # near the lifting-line slope


def test_from_velocity_host_and_traced():
    """α = atan2(w_z, w_x), β = asin(−w_y/V), V = |w| on the host; the same through a
    trace, and dα/dw_z = w_x / (w_x² + w_z²) by autodiff."""
    w = np.array([45.0, -3.0, 7.0])
    st = awevsm.State.from_velocity(w)
    V = np.linalg.norm(w)
    assert isinstance(st.alpha, np.float64)
    assert float(st.alpha) == pytest.approx(np.arctan2(7.0, 45.0), abs=1e-15)
    assert float(st.beta) == pytest.approx(np.arcsin(3.0 / V), abs=1e-15)
    assert float(st.airspeed) == pytest.approx(V, rel=1e-15)
    traced = jax.jit(lambda v: awevsm.State.from_velocity(v).alpha)(jnp.asarray(w))
    assert float(traced) == pytest.approx(float(st.alpha), abs=1e-15)
    g = jax.grad(lambda z: awevsm.State.from_velocity(jnp.array([45.0, -3.0, z])).alpha)(7.0)
    assert float(g) == pytest.approx(45.0 / (45.0**2 + 7.0**2), rel=1e-12)
