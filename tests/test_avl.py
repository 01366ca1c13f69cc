"""Stability derivatives against AVL (optvl) on the same geometry, thin airfoil, small α.

awevsm runs with ``wake="body"``: AVL's trailing legs run along geometry x. With the
default freestream wake the lateral derivatives pick up the skew of the wake in
sideslip, which AVL does not model (up to 18 % in Clb at α = 5°, docs/stability.md).
"""

import numpy as np
import pytest

import awevsm

pytest.importorskip("optvl")

from avl_geometry import avl_run  # noqa: E402

OPTS = awevsm.SolverOptions(wake="body")
ALPHA = 2.0


def derivs(kite, alpha_deg=ALPHA, airspeed=20.0):
    d = awevsm.stability_derivatives(
        kite, awevsm.State.create(np.deg2rad(alpha_deg), airspeed=airspeed), OPTS
    )
    assert bool(d.converged)
    return d.as_dict()


def rel(a, b):
    return abs(a / b - 1.0)


@pytest.fixture(scope="module")
def tapered_wing():
    return awevsm.parse_kite(
        {
            "reference": {"area": 10.0 * 0.95, "span": 10.0, "chord": 0.95, "point": [0.3, 0.0, 0.0]},
            "surfaces": [
                {
                    "name": "wing",
                    "planform": "tapered",
                    "span": 10.0,
                    "root_chord": 1.3,
                    "tip_chord": 0.6,
                    "panels": 30,
                    "dihedral_deg": 6.0,
                    "sweep_deg": 15.0,
                }
            ],
        }
    )


@pytest.fixture(scope="module")
def tailed_kite():
    # Wing, HT 1 m above the wing plane (out of its wake sheet), VT standing on the HT.
    return awevsm.parse_kite(
        {
            "reference": {"area": 10.0, "span": 10.0, "chord": 1.0, "point": [0.5, 0.0, 0.0]},
            "surfaces": [
                {
                    "name": "wing",
                    "planform": "tapered",
                    "span": 10.0,
                    "root_chord": 1.3,
                    "tip_chord": 0.7,
                    "dihedral_deg": 4.0,
                    "sweep_deg": 5.0,
                    "panels": 60,
                },
                {
                    "name": "ht",
                    "planform": "rectangular",
                    "span": 3.0,
                    "root_chord": 0.6,
                    "origin": [5.0, 0.0, 1.0],
                    "panels": 24,
                },
                {
                    "name": "vt",
                    "planform": "tapered",
                    "span": 1.2,
                    "root_chord": 0.7,
                    "tip_chord": 0.4,
                    "sweep_deg": 20.0,
                    "origin": [4.9, 0.0, 1.0],
                    "vertical": True,
                    "panels": 16,
                },
            ],
        }
    )


def test_tapered_swept_dihedral_wing(tapered_wing):
    d = derivs(tapered_wing)
    a = avl_run(tapered_wing, ALPHA, fine_nspan=24)  # AVL's own converged lattice
    assert rel(d["CLa"], a["CLa"]) < 0.02
    assert rel(d["Cma"], a["Cma"]) < 0.05
    assert rel(d["Clb"], a["Clb"]) < 0.10
    assert rel(d["CYb"], a["CYb"]) < 0.10


def test_isolated_wing_cnb_is_a_near_field_drag_residual(tapered_wing):
    """Documented exception (docs/stability.md): Cnb of a wing alone.

    It is the yawing moment of the antisymmetric part of the *local* induced-drag
    distribution, which depends on where the forces are evaluated (one lifting line
    here, a chordwise lattice in AVL); only its span integral, CDi, is fixed by the
    Trefftz plane. So: CDi agrees closely, Cnb (a few 1e-3) differs by about 15 %, and
    the difference is tiny against any fin's contribution. (The near-field CD of a
    swept single lifting line is itself too low, e = 1.10 here; CDi_ff is right.)
    """
    d = derivs(tapered_wing)
    a = avl_run(tapered_wing, ALPHA, fine_nspan=24)
    r = awevsm.solve(tapered_wing, awevsm.State.create(np.deg2rad(ALPHA), airspeed=20.0), OPTS)
    assert rel(float(r.CDi_ff), a["CDff"]) < 0.01  # the Trefftz-plane integral agrees
    assert np.sign(d["Cnb"]) == np.sign(a["Cnb"])
    assert abs(d["Cnb"] - a["Cnb"]) < 5e-4  # vs Cnb ≈ 0.09 for the tailed kite below
    assert abs(a["Cnb"]) < 0.02 * abs(a["Clb"])


@pytest.mark.slow
def test_wing_with_horizontal_and_vertical_tail(tailed_kite):
    # Matched strips: AVL's spanwise vortices are awevsm's panels. Both codes give
    # vortices seen from another surface a core of 2 strip widths (AVL's VRCOREW), so the
    # fin–tailplane junction is compared like for like.
    d = derivs(tailed_kite)
    a = avl_run(tailed_kite, ALPHA, nchord=8)
    assert rel(d["CLa"], a["CLa"]) < 0.02
    assert rel(d["Cma"], a["Cma"]) < 0.05
    for k in ("Clb", "Cnb", "CYb"):
        assert rel(d[k], a[k]) < 0.10, k
    # Static stability signs.
    assert d["Cma"] < 0 and d["Cnb"] > 0 and d["Clb"] < 0 and d["CYb"] < 0


def test_thesis_table2_dihedral_clb():
    """Elliptic AR 16 wing, dihedral 5°, 7°, 9° (thesis Table 2): Clb vs AVL, monotone."""
    base = awevsm.load_kite("elliptic-ar16")
    clb = []
    for dih in (5.0, 7.0, 9.0):
        k = awevsm.apply_overrides(base, [f"wing.dihedral_deg={dih}"])
        d = derivs(k, airspeed=45.0)
        a = avl_run(k, ALPHA, fine_nspan=24)
        assert rel(d["Clb"], a["Clb"]) < 0.10
        clb.append(d["Clb"])
    assert clb[0] > clb[1] > clb[2] > 0.0 - 1.0  # more dihedral, more negative Clb
    assert clb[0] < 0
