"""Control surfaces: kite-file parsing, masks, signs, and derivatives (AD vs FD, AVL)."""

import copy
import os
import tempfile

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import host_panels

import awevsm
from awevsm.io.polar_files import read_polar_csv
from awevsm.vsm import polars
from awevsm.vsm.geometry import control_matrix

# A small wing + horizontal tail + fin, reference point at the wing's quarter chord.
KITE = {
    "name": "control-test",
    "reference": {"area": 8.0, "span": 8.0, "chord": 1.0, "point": [0.25, 0.0, 0.0]},
    "surfaces": [
        {"name": "wing", "planform": "rectangular", "span": 8.0, "root_chord": 1.0, "panels": 12,
         "airfoil": "naca2412"},
        {"name": "ht", "planform": "rectangular", "span": 3.0, "root_chord": 0.6, "panels": 6,
         "origin": [4.0, 0.0, 0.3], "airfoil": "naca0012"},
        {"name": "fin", "planform": "rectangular", "span": 1.2, "root_chord": 0.7, "panels": 4,
         "vertical": True, "origin": [3.9, 0.0, 0.0], "airfoil": "naca0012"},
    ],
    "controls": [
        {"name": "elevator", "surface": "ht"},
        {"name": "aileron", "surface": "wing", "kind": "antisymmetric", "span": [0.6, 1.0]},
        {"name": "rudder", "surface": "fin"},
        {"name": "flap", "surface": "wing", "span": [0.0, 0.5], "model": "polar"},
    ],
}  # fmt: skip
ALPHA = np.deg2rad(4.0)
V = 20.0
COEFS = ("CL", "CD", "CY", "Cl", "Cm", "Cn")


@pytest.fixture(scope="module")
def kite():
    return awevsm.parse_kite(KITE)


def _coefs(kite, u, options=awevsm.SolverOptions()):
    st = awevsm.State(alpha=jnp.asarray(ALPHA), airspeed=jnp.asarray(V), controls=u)
    r = awevsm.solve(kite, st, options)
    return jnp.stack([getattr(r, c) for c in COEFS])


@pytest.fixture(scope="module")
def derivatives(kite):
    u0 = jnp.array([0.0, 0.0, 0.0, 0.03])  # flap at 1.7°, between δ-polar rows
    J = np.asarray(jax.jacfwd(lambda u: _coefs(kite, u))(u0))
    # Concrete solves: the library's compiled solve of this kite, no program of the test's.
    h, e, un = 1e-5, np.eye(4), np.asarray(u0)
    fd = np.stack(
        [
            (np.asarray(_coefs(kite, un + h * e[i])) - np.asarray(_coefs(kite, un - h * e[i]))) / (2 * h)
            for i in range(4)
        ],
        1,
    )
    return {c: dict(zip(kite.controls, J[i], strict=True)) for i, c in enumerate(COEFS)}, J, fd


def test_controls_are_named_in_file_order(kite):
    assert kite.controls == ("elevator", "aileron", "rudder", "flap")
    assert awevsm.parse_kite({"surfaces": KITE["surfaces"]}).controls == ()


def test_control_matrix_masks_and_gains(kite):
    B = control_matrix(kite.spec)
    assert B.shape == (22, 4)
    wing, ht, fin = slice(0, 12), slice(12, 18), slice(18, 22)
    np.testing.assert_array_equal(B[ht, 0], 1.0)
    assert np.all(B[wing, 0] == 0) and np.all(B[fin, 0] == 0)
    # aileron: η ∈ [0.6, 1], +1 on the right (y > 0), −1 on the left, partial panels cut
    y = np.asarray(host_panels(kite).ac[wing, 1])
    a = B[wing, 1]
    assert np.all(a[y > 0] >= 0) and np.all(a[y < 0] <= 0)
    np.testing.assert_allclose(a, -a[::-1], atol=1e-15)
    assert np.all(a[np.abs(y) > 0.7 * 4.0] == np.sign(y[np.abs(y) > 0.7 * 4.0]))
    assert np.all(a[np.abs(y) < 0.5 * 4.0] == 0)
    assert 0 < np.max(np.abs(a[(np.abs(y) > 0.5 * 4) & (np.abs(y) < 0.7 * 4)])) <= 1
    # rudder on the fin: gain −1 (section c_l points to −y; positive rudder = TE left)
    np.testing.assert_array_equal(B[fin, 2], -1.0)
    # flap: inboard half of the semispan, both sides alike
    f = B[wing, 3]
    np.testing.assert_allclose(f, f[::-1], atol=1e-15)
    assert np.all(f[np.abs(y) < 0.4 * 4] == 1) and np.all(f[np.abs(y) > 0.6 * 4] == 0)
    # covered fraction × panel width = the control's share of the span
    w = np.asarray(host_panels(kite).width[wing])
    assert np.sum(np.abs(a) * w) == pytest.approx(2 * 0.4 * 4.0, rel=1e-12)
    assert np.sum(f * w) == pytest.approx(2 * 0.5 * 4.0, rel=1e-12)


def test_delta_cl_model_adds_to_section_cl(kite):
    u = jnp.array([0.1, 0.05, 0.02, 0.0])
    r = awevsm.solve(kite, awevsm.State.create(ALPHA, airspeed=V, controls=u))
    assert bool(r.converged)
    from awevsm.vsm.problem import problem_static

    st = problem_static(kite, awevsm.SolverOptions())
    cl0 = polars.evaluate(kite.polars, st.index, r.alpha_eff, None, st.weight)[0]
    np.testing.assert_allclose(np.asarray(r.cl - cl0), control_matrix(kite.spec) @ np.asarray(u), atol=1e-13)


@pytest.mark.slow  # ~8 s; delta polars stay fast in tests/test_polar_readers.py
def test_polar_model_feeds_delta_polars(kite):
    d = np.deg2rad(8.0)
    r = awevsm.solve(kite, awevsm.State.create(ALPHA, airspeed=V, controls=[0.0, 0.0, 0.0, d]))
    assert bool(r.converged)
    B = control_matrix(kite.spec)[:, 3]
    cl = polars.evaluate(kite.polars, np.asarray([0] * 12 + [1] * 10), r.alpha_eff, jnp.asarray(B * d))[0]
    np.testing.assert_allclose(np.asarray(r.cl), np.asarray(cl), rtol=1e-13)
    r0 = awevsm.solve(kite, awevsm.State.create(ALPHA, airspeed=V))
    assert float(r.CL) > float(r0.CL) + 0.1


def test_empty_controls_mean_zero_and_wrong_length_is_an_error(kite):
    r0 = awevsm.solve(kite, awevsm.State.create(ALPHA, airspeed=V))
    rz = awevsm.solve(kite, awevsm.State.create(ALPHA, airspeed=V, controls=[0.0] * 4))
    assert float(r0.CL) == float(rz.CL)
    with pytest.raises(awevsm.InputError, match="controls"):
        awevsm.solve(kite, awevsm.State.create(ALPHA, airspeed=V, controls=[0.1, 0.2]))
    plain = awevsm.parse_kite({"surfaces": KITE["surfaces"][:1]})
    with pytest.raises(awevsm.InputError, match="no control inputs"):
        awevsm.solve(plain, awevsm.State.create(ALPHA, airspeed=V, controls=[0.1]))


def test_control_derivatives_match_central_differences(derivatives):
    _, J, fd = derivatives
    err = np.abs(J - fd)
    assert np.all(err <= 1e-6 * np.abs(J) + 1e-9), np.max(err / (np.abs(J) + 1e-9))
    big = np.abs(J) > 1e-4  # the entries that matter agree to 1e-6 relative
    assert np.max(err[big] / np.abs(J[big])) < 1e-6


def test_control_derivative_signs(derivatives):
    d, _, _ = derivatives
    # Elevator (ΔC_L on a tail behind the reference point): more lift, nose down.
    assert d["CL"]["elevator"] > 0 and d["Cm"]["elevator"] < 0
    # Aileron, positive = right trailing edge down: right wing up, rolls left.
    assert d["Cl"]["aileron"] < 0
    assert abs(d["CL"]["aileron"]) < 1e-12 and abs(d["Cm"]["aileron"]) < 1e-12
    # Rudder, positive = trailing edge left: side force to the right, nose left.
    assert d["CY"]["rudder"] > 0 and d["Cn"]["rudder"] < 0
    assert abs(d["CL"]["rudder"]) < 1e-12
    # Symmetric controls give no lateral force or moment.
    for c in ("elevator", "flap"):
        assert abs(d["CY"][c]) < 1e-12 and abs(d["Cl"][c]) < 1e-12 and abs(d["Cn"][c]) < 1e-12
    # Flap (δ-polar of NACA 2412): more lift and a nose-down section moment.
    assert d["CL"]["flap"] > 1.0


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda c: c[0].update(hinge=0.7), r"controls\[0\]\.hinge"),
        (lambda c: c[0].pop("surface"), r"controls\[0\]\.surface"),
        (lambda c: c[0].update(surface="tail"), r"controls\[0\]\.surface"),
        (lambda c: c[1].update(kind="differential"), r"controls\[1\]\.kind"),
        (lambda c: c[2].update(kind="antisymmetric"), r"controls\[2\]\.kind"),
        (lambda c: c[1].update(span=[0.8, 0.6]), r"controls\[1\]\.span"),
        (lambda c: c[1].update(span=[0.5, 1.2]), r"controls\[1\]\.span"),
        (lambda c: c[1].update(span=0.5), r"controls\[1\]\.span"),
        (lambda c: c[3].update(chord_fraction=1.0), r"controls\[3\]\.chord_fraction"),
        (lambda c: c[3].update(model="camber"), r"controls\[3\]\.model"),
        (lambda c: c[3].update(name="elevator"), r"controls\[3\]\.name"),
        (lambda c: c[0].pop("name"), r"controls\[0\]\.name"),
        (lambda c: c.append("rudder"), r"controls\[4\]"),
    ],
)
def test_invalid_controls_name_the_field(edit, field):
    data = copy.deepcopy(KITE)
    edit(data["controls"])
    with pytest.raises(awevsm.InputError, match=field):
        awevsm.parse_kite(data)


def test_polar_control_needs_delta_polars():
    plain = read_polar_csv("alpha_deg,cl,cd,cm\n-10,-1,0.01,0\n0,0,0.01,0\n10,1,0.01,0\n", name="p")
    data = copy.deepcopy(KITE)
    data["surfaces"][1]["airfoil"] = "plain"
    data["controls"][0]["model"] = "polar"
    with pytest.raises(awevsm.InputError, match=r"controls\[0\]\.model"):
        awevsm.parse_kite(data, airfoils={"plain": plain})


def test_controls_in_a_toml_file(tmp_path):
    toml = """
[[surfaces]]
name = "wing"
planform = "rectangular"
span = 6.0
root_chord = 1.0
panels = 8

[[controls]]
name = "aileron"
surface = "wing"
kind = "antisymmetric"
span = [0.5, 1.0]
chord_fraction = 0.3
model = "polar"
"""
    (tmp_path / "k.toml").write_text(toml)
    k = awevsm.load_kite(tmp_path / "k.toml")
    assert k.controls == ("aileron",)
    c = k.spec.controls[0]
    assert (c.kind, c.span, c.chord_fraction, c.model) == ("antisymmetric", (0.5, 1.0), 0.3, "polar")


# ----------------------------------------------------------------- against AVL

AVL_GEOMETRY = """controls
0.0
0 0 0.0
8.0 1.0 8.0
0.25 0.0 0.0
0.0
SURFACE
wing
8 1.0 12 1.0
YDUPLICATE
0.0
SECTION
0 0 0 1.0 0
SECTION
0 2.4 0 1.0 0
CONTROL
aileron 1.0 0.7 0 0 0 -1
SECTION
0 4.0 0 1.0 0
CONTROL
aileron 1.0 0.7 0 0 0 -1
SURFACE
ht
8 1.0 6 1.0
YDUPLICATE
0.0
SECTION
4.0 0 0.3 0.6 0
CONTROL
elevator 1.0 0.7 0 0 0 1
SECTION
4.0 1.5 0.3 0.6 0
CONTROL
elevator 1.0 0.7 0 0 0 1
SURFACE
fin
8 1.0 4 1.0
SECTION
3.9 0 0 0.7 0
CONTROL
rudder 1.0 0.7 0 0 0 1
SECTION
3.9 0 1.2 0.7 0
CONTROL
rudder 1.0 0.7 0 0 0 1
"""


def test_thin_airfoil_flap_derivatives_against_avl():
    """Thin airfoils, model = "polar" (thin-airfoil flap theory, 30 % chord flaps) vs
    AVL's control derivatives (hinge at 70 % chord). Same magnitudes within 8 %;
    the rudder has the opposite sign: AVL's positive rudder on a fin whose sections
    run upward is trailing edge right (docs/conventions.md)."""
    optvl = pytest.importorskip("optvl")
    from avl_reference import AVL_LOCK, fortran_stdout_to_devnull

    data = copy.deepcopy(KITE)
    for s, n in zip(data["surfaces"], (24, 12, 8), strict=True):
        s["airfoil"], s["panels"] = "thin", n
    data["controls"] = [
        {"name": "aileron", "surface": "wing", "kind": "antisymmetric", "span": [0.6, 1.0],
         "model": "polar", "chord_fraction": 0.3},
        {"name": "elevator", "surface": "ht", "model": "polar", "chord_fraction": 0.3},
        {"name": "rudder", "surface": "fin", "model": "polar", "chord_fraction": 0.3},
    ]  # fmt: skip
    k = awevsm.parse_kite(data)
    opts = awevsm.SolverOptions(wake="body")

    def coefs(u):
        r = awevsm.solve(k, awevsm.State(alpha=jnp.asarray(ALPHA), airspeed=jnp.asarray(V), controls=u), opts)
        return jnp.stack([r.CL, r.CY, r.Cl_s, r.Cm, r.Cn_s])

    ours = np.asarray(jax.jacfwd(coefs)(jnp.zeros(3))) * np.pi / 180  # per degree, as AVL
    with tempfile.TemporaryDirectory() as d, AVL_LOCK, fortran_stdout_to_devnull(True):
        path = os.path.join(d, "controls.avl")
        with open(path, "w") as f:
            f.write(AVL_GEOMETRY)
        s = optvl.OVLSolver(geo_file=path)
        s.set_variable("alpha", float(np.rad2deg(ALPHA)))
        s.execute_run()
        avl = s.get_control_stab_derivs()
    pairs = [
        (0, "elevator", "CL", 1), (3, "elevator", "Cm", 1), (2, "aileron", "Cl'", 1),
        (4, "aileron", "Cn'", 1), (1, "rudder", "CY", -1), (4, "rudder", "Cn'", -1),
    ]  # fmt: skip
    col = {"aileron": 0, "elevator": 1, "rudder": 2}
    for row, ctl, key, sign in pairs:
        ref = sign * avl[f"d{key}/d{ctl}"]
        assert ours[row, col[ctl]] == pytest.approx(ref, rel=0.08), (ctl, key)
