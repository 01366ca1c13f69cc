"""Bad input: each gives an InputError that names the field."""

import math

import numpy as np
import pytest

import awevsm


def surf(**kw):
    s = {"name": "wing", "planform": "rectangular", "span": 10.0, "root_chord": 1.0, "panels": 8}
    s.update(kw)
    return {"surfaces": [s]}


@pytest.mark.parametrize(
    "data,field",
    [
        (surf(root_chord=math.nan), "root_chord"),
        (surf(root_chord=-1.0), "root_chord"),
        (surf(root_chord=0.0), "root_chord"),
        (surf(span=math.nan), "span"),
        (surf(span=-2.0), "span"),
        (surf(span=0.0), "span"),
        (surf(panels=0), "panels"),
        (surf(panels=-3), "panels"),
        (surf(panels=2.5), "panels"),
        (surf(airfoil="naca9999x"), "airfoil"),
        (surf(wingspan=3.0), "wingspan"),
        (surf(planform="delta"), "planform"),
        (surf(dihedral_deg=95.0), "dihedral_deg"),
        (surf(spacing="random"), "spacing"),
        ({"surfaces": []}, "surfaces"),
        ({"surfaces": surf()["surfaces"], "colour": "red"}, "colour"),
        ({"surfaces": surf()["surfaces"], "reference": {"area": -1.0}}, "reference.area"),
    ],
)
def test_bad_kite_fields(data, field):
    with pytest.raises(awevsm.InputError) as e:
        awevsm.parse_kite(data)
    assert field in e.value.field
    assert field in str(e.value)


def test_explicit_section_chord_must_be_positive():
    data = {
        "surfaces": [
            {
                "name": "w",
                "panels": 4,
                "sections": [
                    {"leading_edge": [0, 0, 0], "chord": 1.0},
                    {"leading_edge": [0, 5, 0], "chord": -0.5},
                ],
            }
        ]
    }
    with pytest.raises(awevsm.InputError, match=r"sections\[1\]\.chord"):
        awevsm.parse_kite(data)


def test_malformed_toml(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[[surfaces]\nname = 'x'\n")
    with pytest.raises(awevsm.InputError) as e:
        awevsm.load_kite(p)
    assert e.value.field == "TOML"
    assert "bad.toml" in str(e.value)


def test_unknown_kite_name():
    with pytest.raises(awevsm.InputError, match="kite"):
        awevsm.load_kite("no-such-kite")


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(alpha=0.1, airspeed=0.0), "airspeed"),
        (dict(alpha=0.1, airspeed=-5.0), "airspeed"),
        (dict(alpha=math.nan), "alpha"),
        (dict(alpha=0.1, rho=0.0), "rho"),
        (dict(alpha=0.1, rates=(0.0, math.nan, 0.0)), "rates"),
        (dict(alpha=0.1, rates=(0.0, 0.0)), "rates"),
        (dict(alpha="five"), "alpha"),
        (dict(alpha=np.array([0.1, np.nan])), "alpha"),
        (dict(alpha=0.1, airspeed=np.array([10.0, 0.0])), "airspeed"),
        (dict(alpha=0.1, controls=np.array([0.0, np.inf])), "controls"),
        (dict(alpha=0.1, controls=0.5), "controls"),
    ],
)
def test_bad_state(kw, field):
    with pytest.raises(awevsm.InputError) as e:
        awevsm.State.create(**kw)
    assert e.value.field == field


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(model="VLM"), "model"),
        (dict(filaments=4), "filaments"),
        (dict(core=-0.1), "core"),
        (dict(wake="x"), "wake"),
    ],
)
def test_bad_options(kw, field):
    with pytest.raises(awevsm.InputError) as e:
        awevsm.SolverOptions(**kw)
    assert e.value.field == field


def test_overrides_checked():
    k = awevsm.parse_kite(surf())
    assert float(
        awevsm.apply_overrides(k, ["wing.dihedral_deg=5"]).params["wing"]["dihedral"]
    ) == pytest.approx(math.radians(5))
    with pytest.raises(awevsm.InputError, match="wing.dihedral_deg"):
        awevsm.apply_overrides(k, ["wing.dihedral=5"])
    with pytest.raises(awevsm.InputError, match="wing.span"):
        awevsm.apply_overrides(k, ["wing.span=-1"])


def test_user_file_is_not_modified(tmp_path):
    p = tmp_path / "k.toml"
    text = 'name = "k"\n[[surfaces]]\nname = "wing"\nplanform = "rectangular"\nspan = 6.0\nroot_chord = 1.0\npanels = 6\n'
    p.write_text(text)
    before = p.stat().st_mtime_ns
    awevsm.solve(awevsm.load_kite(p), awevsm.State.create(0.05, airspeed=10.0))
    assert p.read_text() == text and p.stat().st_mtime_ns == before


@pytest.mark.parametrize("v", [[0.0, 0.0, 0.0], [45.0, 0.0], [np.nan, 0.0, 1.0]])
def test_bad_apparent_velocity(v):
    with pytest.raises(awevsm.InputError) as e:
        awevsm.State.from_velocity(v)
    assert e.value.field == "v_apparent"
