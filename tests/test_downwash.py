"""Downwash of the elliptic AR 16 wing along the symmetry plane (thesis Fig. 4)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import awevsm
from awevsm.analyses import downwash as dw
from awevsm.vsm import vortex

AR, B = 16.0, 16.0


@pytest.fixture(scope="module")
def case():
    k = awevsm.load_kite("elliptic-ar16")
    cr = float(k.params["wing"]["root_chord"])
    st = awevsm.State.create(np.deg2rad(5.0), airspeed=45.0)
    opts = awevsm.SolverOptions(wake="body")  # wake plane z = 0
    xs = cr * np.array([0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 40.0, 150.0])
    pts = np.stack([cr / 4 + xs, 0 * xs, 0 * xs], 1)
    eps = np.asarray(dw.downwash_angle(k, st, pts, options=opts))
    CL = float(awevsm.solve(k, st, opts).CL)
    return dict(
        kite=k,
        state=st,
        opts=opts,
        xs=xs,
        eps=eps,
        CL=CL,
        cr=cr,
        ref=dw.rolled_up_downwash(xs, 0 * xs, CL, AR, B),
    )


def test_closed_form_is_a_rolled_up_horseshoe():
    # One horseshoe with legs at ±κ_b b/2 and Γ = V b CL/(2 κ_b AR), built from the
    # library's kernels, reproduces the closed form.
    kb, V, CL = np.pi / 4, 1.0, 0.5
    G = V * B * CL / (2 * kb * AR)
    c = lambda v: tuple(jnp.asarray(v, float)[..., i] for i in range(3))  # noqa: E731
    A, Bp, d = [0.0, -kb * B / 2, 0.0], [0.0, kb * B / 2, 0.0], [1.0, 0.0, 0.0]
    for x, y in ((2.0, 0.0), (7.0, 0.4), (30.0, -0.3)):
        P = [x, 0.0, y]
        u = [
            G * (s + b - a)
            for s, b, a in zip(
                vortex.segment(c(P), c(A), c(Bp), 0.0),
                vortex.semi_infinite(c(P), c(Bp), c(d), 0.0),
                vortex.semi_infinite(c(P), c(A), c(d), 0.0),
                strict=True,
            )
        ]
        assert float(-u[2] / V) == pytest.approx(float(dw.rolled_up_downwash(x, y, CL, AR, B)), rel=1e-10)


def test_near_wing_agrees_with_rolled_up_estimate(case):
    near = case["xs"] <= 1.0 * case["cr"] + 1e-12
    np.testing.assert_array_less(np.abs(case["eps"][near] / case["ref"][near] - 1), 0.10)


def test_far_wake_is_the_flat_wake_value(case):
    """Why the VSM differs from 2 chords on: its wake is flat, not rolled up.

    The distributed trailing vortices of an elliptic wing give far downstream
    ε → 2 CL/(π AR) (twice the lifting-line downwash); the rolled-up pair at ±(π/4)(b/2)
    gives 16 CL/(π³ AR). The ratio π²/8 = 1.234 is approached from below: +12 % at 2
    chords, +16 % at 3, +24 % far away (docs/stability.md).
    """
    eps, ref, CL = case["eps"], case["ref"], case["CL"]
    assert eps[-1] == pytest.approx(2 * CL / (np.pi * AR), rel=0.02)
    assert eps[-1] / ref[-1] == pytest.approx(np.pi**2 / 8, rel=0.02)
    ratio = eps / ref
    assert np.all(np.diff(ratio) > 0)  # the gap opens monotonically with distance
    assert ratio[3] > 1.10  # 2 chords


@pytest.mark.slow
def test_downwash_gradient_by_autodiff(case):
    k, opts = case["kite"], case["opts"]
    P = jnp.array([[case["cr"] / 4 + 5 * case["cr"], 0.0, 0.0]])

    def eps(a):
        st = awevsm.State(alpha=a, airspeed=jnp.asarray(45.0))
        return dw.downwash_angle(k, st, P, options=opts)[0]

    a0 = np.deg2rad(5.0)
    g = float(jax.grad(eps)(a0))
    h = 1e-5
    fd = (float(eps(a0 + h)) - float(eps(a0 - h))) / (2 * h)
    assert g == pytest.approx(fd, rel=1e-6)
    # Lifting-line scale: dε/dα ≈ (2..2.5) CLα/(π AR) this close behind the wing.
    assert 0.25 < g < 0.45


@pytest.mark.slow
def test_surface_subset(case):
    k = awevsm.load_kite("elliptic-ar16-tails")
    st = awevsm.State.create(np.deg2rad(4.0), airspeed=30.0)
    P = np.array([[8.0, 0.0, 0.8]])
    u_all, _ = dw.induced_velocity(k, st, P)
    u_wing, _ = dw.induced_velocity(k, st, P, surfaces="wing")
    u_tail, _ = dw.induced_velocity(k, st, P, surfaces=("ht", "vt"))
    np.testing.assert_allclose(np.asarray(u_all), np.asarray(u_wing + u_tail), rtol=1e-12, atol=1e-14)
    with pytest.raises(awevsm.InputError, match="surfaces"):
        dw.induced_velocity(k, st, P, surfaces="canard")
