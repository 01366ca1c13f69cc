"""Surfaces that touch or sit in another's wake stay regular and smooth.

The thesis' VSM failed to trim with the vertical tail. The cause, reproduced here with
the cross-surface core switched off (``core_cross=0``): a control point of one surface
lying on, or next to, a filament of another — the fin's root trailing leg runs through
the tailplane's centre control point when the HT has an odd panel count, and the
wing's trailing legs pass the HT's control points as it crosses the wake plane. The
induced velocity then scales as 1/distance and the solution jumps with discretisation
details. awevsm gives filaments seen from another surface AVL's core of two strip
widths (``SolverOptions.core_cross = 2``), and panels meet on shared edges.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import host_panels

import awevsm

KITE = awevsm.load_kite("elliptic-ar16-tails")
STATE = awevsm.State.create(np.deg2rad(4.0), 0.05, 30.0)
SMOOTH = awevsm.SolverOptions(wake="body")


def coeffs(kite, opts, z=0.8, y=0.0):
    k = kite.replace(**{"ht.origin": jnp.stack([5.0, 0.0, z]), "vt.origin": jnp.stack([5.0, y, z])})
    r = awevsm.solve(k, STATE, opts)
    return jnp.stack([r.CL, r.Cm, r.Cn, r.CY])


def with_ht_panels(n):
    return KITE.with_panels({"ht": n})


@pytest.mark.parametrize("core_cross,expect_regular", [(0.0, False), (2.0, True)])
def test_fin_root_on_tailplane_control_point(core_cross, expect_regular):
    # HT with 13 panels: its centre control point lies on the fin's root filaments.
    opts = awevsm.SolverOptions(wake="body", core_cross=core_cross)
    k = with_ht_panels(13)
    on = np.asarray(coeffs(k, opts, y=0.0))
    off = np.asarray(coeffs(k, opts, y=1e-3))  # move the fin 1 mm
    change = abs(off[3] / on[3] - 1)  # side force
    if expect_regular:
        assert change < 1e-3
    else:
        assert change > 1e-2


@pytest.mark.slow
def test_results_independent_of_junction_parity():
    # Even HT panel count (fin root on a panel edge) vs odd (on a control point).
    a = np.asarray(coeffs(with_ht_panels(12), SMOOTH))
    b = np.asarray(coeffs(with_ht_panels(13), SMOOTH))
    np.testing.assert_allclose(a, b, rtol=0.03)


def _derivative_samples(fun, lo, hi, n):
    xs = jnp.linspace(lo, hi, n)
    return np.asarray(jax.vmap(jax.jacfwd(fun))(xs))


def _assert_smooth(fun, lo, hi):
    # A C¹ function's sampled derivative changes by O(h) per step: halving the step
    # halves the largest step-to-step change. A spike or a kink does not shrink.
    # Measured for the fin sweep: ratio 1.85–2.0 with the cross-surface core, 1.02
    # (a spike at every tailplane control point) with core_cross = 0.
    # The 21-point grid is every other point of the 41-point one: one vmapped program.
    fine = _derivative_samples(fun, lo, hi, 41)
    coarse = fine[::2]
    assert np.all(np.isfinite(coarse)) and np.all(np.isfinite(fine))
    jc = np.max(np.abs(np.diff(coarse, axis=0)), axis=0)
    jf = np.max(np.abs(np.diff(fine, axis=0)), axis=0)
    for name, c, f in zip(("CL", "Cm", "Cn"), jc, jf, strict=False):
        assert c / f > 1.5, name  # the largest step shrinks with the sampling: no spike


@pytest.mark.slow
def test_smooth_as_tailplane_crosses_wing_wake_plane():
    _assert_smooth(lambda z: coeffs(KITE, SMOOTH, z=z)[:3], -0.3, 0.3)


@pytest.mark.slow
def test_smooth_as_fin_root_moves_across_tailplane():
    _assert_smooth(lambda y: coeffs(KITE, SMOOTH, y=y)[:3], -0.4, 0.4)


@pytest.mark.slow
def test_tails_kite_ad_matches_fd_with_rotation():
    st = awevsm.State.create(np.deg2rad(4.0), 0.03, 30.0, rates=(0.04, -0.02, 0.03))
    opts = awevsm.SolverOptions(tol=1e-15, max_iter=40)

    def f(x):
        s = dataclasses.replace(st, alpha=x[0], beta=x[1], rates=x[2:5])
        r = awevsm.solve(KITE, s, opts)
        return jnp.stack([r.CL, r.CD, r.CY, r.Cl, r.Cm, r.Cn])

    x0 = jnp.concatenate([jnp.stack([st.alpha, st.beta]), st.rates])
    J = np.asarray(jax.jacfwd(f)(x0))
    h = 1e-4
    fd = np.stack([(f(x0.at[i].add(h)) - f(x0.at[i].add(-h))) / (2 * h) for i in range(5)], -1)
    scale = np.max(np.abs(fd), axis=-1, keepdims=True)
    assert np.max(np.abs(J - fd) / scale) < 1e-6


def test_kite_with_panels_int_sequence_and_mapping():
    names = [s.name for s in KITE.spec.surfaces]
    counts = lambda k: [s.panels for s in k.spec.surfaces]  # noqa: E731
    assert counts(KITE.with_panels(6)) == [6] * len(names)
    assert counts(KITE.with_panels([8, 4, 2])) == [8, 4, 2]
    mapped = KITE.with_panels({"ht": 5})
    assert counts(mapped) == [
        5 if n == "ht" else s.panels for n, s in zip(names, KITE.spec.surfaces, strict=True)
    ]
    assert mapped.params is KITE.params and mapped.reference is KITE.reference  # only the structure changes
    assert (
        mapped.spec.n_panels == sum(counts(mapped)) and host_panels(mapped).n == mapped.spec.n_panels
    )
    for bad in ({"nope": 4}, [4, 4], 0, {"ht": 2.5}):
        with pytest.raises(awevsm.InputError):
            KITE.with_panels(bad)
