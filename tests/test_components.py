"""Surface components (AVL's COMPONENT) and mirrored surfaces with a root gap.

The cross-surface core (``SolverOptions.core_cross``) applies only between different
components: abutting surfaces of one component act as one surface, and a stab and a fin
of one component make the stab an end plate, as in AVL. A mirrored surface whose first
section is off the centreline is two separate halves.
"""

import jax
import numpy as np
import pytest

import awevsm
from awevsm.errors import InputError
from awevsm.io.avl_export import avl_text

OPTS = awevsm.SolverOptions(wake="body")
ALPHA = 2.0
REF = {"area": 10.0, "span": 10.0, "chord": 1.0}


def rel(a, b):
    return abs(a / b - 1.0)


def avl():
    pytest.importorskip("optvl")
    from awevsm.validation import avl as _avl

    return _avl


def derivs(kite):
    d = awevsm.stability_derivatives(kite, awevsm.State.create(np.deg2rad(ALPHA), airspeed=20.0), OPTS)
    assert bool(d.converged)
    return d.as_dict()


def sec(x, y, z, c):
    return {"leading_edge": [x, y, z], "chord": c}


def chord(y):
    return 1.3 - 0.6 * abs(y) / 5.0  # a tapered wing, span 10


def piece(name, ys, panels, **kw):
    return {"name": name, "mirror": False, "panels": panels, "sections": [sec(0, y, 0, chord(y)) for y in ys], **kw}


@pytest.fixture(scope="module")
def split_wings():
    whole = {"name": "wing", "panels": 40, "sections": [sec(0, 0, 0, chord(0)), sec(0, 5, 0, chord(5))]}
    two = [piece("left", [-5, 0], 20), piece("right", [0, 5], 20)]
    four = [piece("lo", [-5, -2.5], 10), piece("li", [-2.5, 0], 10), piece("ri", [0, 2.5], 10),
            piece("ro", [2.5, 5], 10)]  # fmt: skip
    apart = [piece("left", [-5, 0], 20, component=1), piece("right", [0, 5], 20, component=2)]
    return {
        n: awevsm.parse_kite({"reference": REF, "surfaces": s})
        for n, s in (("one", [whole]), ("two", two), ("four", four), ("apart", apart))
    }


def test_abutting_surfaces_default_to_one_component(split_wings):
    assert list(split_wings["two"].spec.components()) == [0, 0]
    assert list(split_wings["four"].spec.components()) == [0, 0, 0, 0]
    assert list(split_wings["apart"].spec.components()) == [0, 1]


def _solve_all(kites, names):
    st = awevsm.State.create(np.deg2rad(5.0), airspeed=20.0)
    return {n: awevsm.solve(kites[n], st, OPTS) for n in names}


def test_wing_in_one_or_two_surfaces(split_wings):
    r = _solve_all(split_wings, ("one", "two"))
    assert rel(float(r["two"].CL), float(r["one"].CL)) < 0.002  # 0.02 %
    assert rel(float(r["two"].CDi_ff), float(r["one"].CDi_ff)) < 0.005  # 0.05 %


@pytest.mark.slow
def test_wing_in_four_surfaces_and_in_two_components(split_wings):
    r = _solve_all(split_wings, ("one", "four", "apart"))
    assert rel(float(r["four"].CL), float(r["one"].CL)) < 0.002  # 0.02 %
    assert rel(float(r["four"].CDi_ff), float(r["one"].CDi_ff)) < 0.005  # 0.04 %
    # In two components the cores of the root vortices no longer cancel: lift is lost.
    assert float(r["apart"].CL) < 0.9 * float(r["one"].CL)
    assert float(r["apart"].CDi_ff) > 1.05 * float(r["one"].CDi_ff)


HT = {"name": "ht", "planform": "rectangular", "span": 3.0, "root_chord": 0.6, "panels": 24}
VT = {
    "name": "vt", "planform": "tapered", "span": 1.2, "root_chord": 0.6, "tip_chord": 0.4,
    "sweep_deg": 20.0, "vertical": True, "panels": 16,
}  # fmt: skip
TAIL_REF = {"area": 1.8, "span": 3.0, "chord": 0.6, "point": [-2.0, 0.0, 0.0]}


@pytest.mark.slow
@pytest.mark.parametrize("component", [None, "tail"])
def test_stab_and_fin_in_one_or_two_components_against_avl(component):
    """AVL (optvl), matched strips: CYb, Cnb within 10 % in both cases (2 components:
    −5.9 %, −5.5 %; one: +2.1 %, +1.7 %); one component makes the stab an end plate."""
    pytest.importorskip("optvl")
    from avl_geometry import avl_run

    surfs = [dict(HT), dict(VT)]
    if component:
        for s in surfs:
            s["component"] = component
    k = awevsm.parse_kite({"reference": TAIL_REF, "surfaces": surfs})
    assert len(set(k.spec.components())) == (1 if component else 2)
    d, a = derivs(k), avl_run(k, ALPHA, nchord=8)
    for q in ("CYb", "Cnb"):
        assert rel(d[q], a[q]) < 0.10, (q, d[q], a[q])
    # Fin effectiveness, one component against two: AVL 1.24, awevsm 1.34.
    assert (abs(a["CYb"]) > 1.15) if component else (abs(a["CYb"]) < 1.0)
    assert (abs(d["CYb"]) > 1.15) if component else (abs(d["CYb"]) < 1.0)


def test_component_in_the_avl_file():
    k = awevsm.parse_kite(
        {"reference": TAIL_REF, "surfaces": [dict(HT, component="tail"), dict(VT, component="tail")]}
    )
    text = avl_text(k)
    assert text.count("COMPONENT\n1\n") == 2
    k2 = awevsm.parse_kite({"reference": TAIL_REF, "surfaces": [dict(HT), dict(VT)]})
    assert "COMPONENT\n1\n" in avl_text(k2) and "COMPONENT\n2\n" in avl_text(k2)


@pytest.mark.parametrize("bad", [-1, True, "", 1.5])
def test_bad_component_is_an_input_error(bad):
    with pytest.raises(InputError) as e:
        awevsm.parse_kite({"surfaces": [dict(HT, component=bad)]})
    assert "surfaces[0].component" in str(e.value)
    assert "an integer ≥ 0 or a non-empty name" in str(e.value)


# ------------------------------------------------------------------- mirror gaps

GAP = 0.5


@pytest.fixture(scope="module")
def gap_wing():
    wing = {"name": "wing", "panels": 40, "sections": [sec(0, GAP, 0, 1.0), sec(0, 5.0, 0, 1.0)]}
    return awevsm.parse_kite({"reference": {"area": 9.0, "span": 10.0, "chord": 1.0,
                                            "point": [0.25, 0.0, 0.0]}, "surfaces": [wing]})  # fmt: skip


def test_root_gap_stays_open(gap_wing):
    """Two halves of 20 panels, each with its own root edge at |y| = 0.5; no panel
    bridges the centreline, and the halves mirror exactly."""
    s = gap_wing.spec.surfaces[0]
    assert s.gap and s.n_edges == 42
    p = jax.jit(awevsm.build_panels)(gap_wing)  # one program, not one per jnp operation
    y = np.concatenate([np.asarray(p.A)[:, 1], np.asarray(p.B)[:, 1]])
    assert np.min(np.abs(y)) == pytest.approx(GAP, abs=1e-12)
    np.testing.assert_allclose(np.asarray(p.ac)[::-1, 1], -np.asarray(p.ac)[:, 1], atol=1e-14)
    r = awevsm.solve(gap_wing, awevsm.State.create(np.deg2rad(4.0), airspeed=20.0), OPTS)
    np.testing.assert_allclose(r.gamma[::-1], r.gamma, rtol=1e-10)
    # A free root end sheds its own vortex: Γ falls towards the gap as towards the tip.
    assert r.gamma[19] < 0.8 * r.gamma[15]


def test_odd_panels_on_a_gapped_surface_is_an_input_error():
    with pytest.raises(InputError) as e:
        awevsm.parse_kite({"surfaces": [{"name": "w", "panels": 21, "sections": [sec(0, 0.5, 0, 1), sec(0, 5, 0, 1)]}]})
    assert "surfaces[0].panels" in str(e.value) and "an even number" in str(e.value)


@pytest.mark.slow
def test_root_gap_wing_against_avl(gap_wing):
    """AVL: YDUPLICATE 0 of a wing from y = 0.5, its own fine lattice. Bridged across
    the gap (as before), CL was 36 % above AVL here."""
    a = avl().avl_derivatives(
        [dict(name="wing", nchord=12, nspan=24, sspace=1.0, yduplicate=0.0,
              sections=[dict(xle=0, yle=GAP, zle=0, chord=1.0), dict(xle=0, yle=5.0, zle=0, chord=1.0)])],
        9.0, 1.0, 10.0, [0.25, 0.0, 0.0], ALPHA,
    )  # fmt: skip
    r = awevsm.solve(gap_wing, awevsm.State.create(np.deg2rad(ALPHA), airspeed=20.0), OPTS)
    d = derivs(gap_wing)
    assert rel(float(r.CL), a["CL"]) < 0.02  # 1.1 %
    assert rel(float(r.CDi_ff), a["CDff"]) < 0.04  # 2.4 %
    assert rel(d["CLa"], a["CLa"]) < 0.02  # 1.2 %
    assert rel(d["Clp"], a["Clp"]) < 0.02  # 1.1 %


@pytest.mark.slow
def test_twin_fins_against_avl():
    """Mirrored fins at y = ±1.5 on a rectangular wing's wake plane: two fins, not a U."""
    fins = {"name": "fins", "vertical": True, "mirror": True, "panels": 16,
            "sections": [sec(4.0, 1.5, 0.0, 0.6), sec(4.2, 1.5, 1.0, 0.4)]}  # fmt: skip
    wing = {"name": "wing", "planform": "rectangular", "span": 10.0, "root_chord": 1.0, "panels": 40}
    ref = {**REF, "point": [0.5, 0.0, 0.0]}
    k = awevsm.parse_kite({"reference": ref, "surfaces": [wing, fins]})
    p = awevsm.build_panels(k)
    assert np.all(np.abs(np.asarray(p.ac)[40:, 1]) == pytest.approx(1.5))  # no panel across y = 0
    surfs = [
        dict(name="wing", nchord=8, nspan=20, sspace=1.0, yduplicate=0.0,
             sections=[dict(xle=0, yle=0, zle=0, chord=1.0), dict(xle=0, yle=5, zle=0, chord=1.0)]),
        dict(name="fins", nchord=8, nspan=8, sspace=1.0, yduplicate=0.0,
             sections=[dict(xle=4.0, yle=1.5, zle=0, chord=0.6), dict(xle=4.2, yle=1.5, zle=1.0, chord=0.4)]),
    ]  # fmt: skip
    a = avl().avl_derivatives(surfs, 10.0, 1.0, 10.0, [0.5, 0.0, 0.0], ALPHA)
    d = derivs(k)
    for q in ("CYb", "Cnb", "Clb", "Cnr"):  # −1.8, −1.1, −2.9, −1.8 %
        assert rel(d[q], a[q]) < 0.05, (q, d[q], a[q])


def test_gapped_surface_exports_its_right_half_from_the_gap(gap_wing):
    """AVL's YDUPLICATE of the half from y = 0.5 is the same two halves."""
    text = avl_text(gap_wing)
    assert "YDUPLICATE\n0\n" in text
    secs = [ln.split() for ln in text.splitlines() if ln and ln[0].isdigit() and len(ln.split()) == 7]
    y = [float(s[1]) for s in secs]
    assert min(y) == pytest.approx(GAP, abs=1e-12) and max(y) == pytest.approx(5.0)
    assert len(y) == 21  # the right half's 20 panels, one strip each
