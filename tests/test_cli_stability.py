"""CLI: derivatives, downwash, moments; and stability-derivative API checks."""

import json

import numpy as np
import pytest

import awevsm
from awevsm.cli.app import main


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.slow
def test_derivatives_json_uses_avl_names(capsys):
    rc, out, _ = run(
        capsys, "derivatives", "elliptic-ar16-tails", "--alpha", "4", "--airspeed", "30", "--json"
    )
    assert rc == 0
    doc = json.loads(out)
    d = doc["derivatives"]
    for k in ("CLa", "CYb", "Clb", "Cnb", "Cma", "Clp", "Cmq", "Cnr"):
        assert k in d
    # Matches the library, and the stable-kite signs.
    lib = awevsm.stability_derivatives(
        awevsm.load_kite("elliptic-ar16-tails"), awevsm.State.create(np.deg2rad(4.0), airspeed=30.0)
    ).as_dict()
    assert d["Cma"] == pytest.approx(lib["Cma"], rel=1e-12)
    assert d["Cma"] < 0 < d["Cnb"] and d["Clp"] < 0 and d["Cmq"] < 0 and d["Cnr"] < 0
    assert doc["static_margin"] == pytest.approx(-d["Cma"] / d["CLa"], rel=1e-12)


@pytest.mark.slow
def test_neutral_point_is_where_cma_vanishes():
    # AVL's Xnp = x_ref − c Cma/CLa neglects the α-derivatives of the chordwise force
    # (CL sin α, CD cos α) times the arm: exact only as α → 0. At α = 0.5° the moment
    # slope about Xnp is below 1 % of that about the reference point.
    k = awevsm.load_kite("elliptic-ar16-ht")
    st = awevsm.State.create(np.deg2rad(0.5), airspeed=30.0)
    d = awevsm.stability_derivatives(k, st)
    k_np = k.replace(**{"reference.point": np.array([float(d.Xnp), 0.0, 0.0])})
    cma_np = awevsm.stability_derivatives(k_np, st).as_dict()["Cma"]
    assert abs(cma_np) < 0.01 * abs(d.as_dict()["Cma"])


@pytest.mark.slow  # ~11 s: its own downwash programs; the API is tested in test_downwash.py
def test_downwash_command(capsys, tmp_path):
    png = tmp_path / "dw.png"
    rc, out, _ = run(
        capsys,
        "downwash",
        "elliptic-ar16",
        "--alpha",
        "5",
        "--x",
        "2:30:4",
        "--surfaces",
        "wing",
        "--json",
        "--plot",
        str(png),
    )
    assert rc == 0
    pts = json.loads(out)["points"]
    assert len(pts) == 4 and all(p["eps_deg"] > 0 for p in pts)
    assert png.stat().st_size > 10_000


def test_downwash_bad_range(capsys):
    rc, _, err = run(capsys, "downwash", "elliptic-ar16", "--alpha", "5", "--x", "2:30")
    assert rc == 2 and "--x" in err


@pytest.mark.slow
def test_moments_with_and_without_tail(capsys, tmp_path):
    png = tmp_path / "m.png"
    rc, out, _ = run(
        capsys,
        "moments",
        "elliptic-ar16-ht",
        "--alpha",
        "0:6:2",
        "--airspeed",
        "30",
        "--json",
        "--plot",
        str(png),
    )
    assert rc == 0
    pts = json.loads(out)["points"]
    # The tail adds a nose-down moment that grows with α (thesis §3.4).
    dcm = [p["Cm_with"] - p["Cm_without"] for p in pts]
    assert abs(dcm[0]) < 1e-12 and all(np.diff(dcm) < 0)
    assert png.stat().st_size > 10_000


@pytest.mark.slow
def test_set_override_changes_dihedral_effect(capsys):
    rc, out, _ = run(
        capsys,
        "derivatives",
        "elliptic-ar16-dihedral",
        "--alpha",
        "3",
        "--json",
        "--set",
        "wing.dihedral_deg=9",
    )
    rc2, out2, _ = run(capsys, "derivatives", "elliptic-ar16-dihedral", "--alpha", "3", "--json")
    assert rc == rc2 == 0
    assert json.loads(out)["derivatives"]["Clb"] < json.loads(out2)["derivatives"]["Clb"] < 0
