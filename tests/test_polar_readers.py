"""Polar files, readers, (α, δ) interpolation and spanwise airfoil blending."""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import awevsm
from awevsm.io import polar_files
from awevsm.vsm import polars
from awevsm.vsm.geometry import airfoil_blend

ROOT = Path(__file__).resolve().parents[1]
XFOIL_SAMPLE = ROOT / "polars" / "xfoil_sample.txt"


@pytest.fixture(scope="module")
def naca2412():
    t = polar_files.load_airfoil("naca2412")
    return t, polars.PolarSet.build([t])


# ------------------------------------------------------------------ shipped files


@pytest.mark.parametrize("name", ["naca0012", "naca2412", "naca4415"])
def test_shipped_polars_load_with_delta_rows(name):
    t = polar_files.load_airfoil(name)
    assert t.delta == 0.0 and t.has_delta
    np.testing.assert_allclose(np.rad2deg(t.deltas), np.arange(-20.0, 20.1, 5.0), atol=1e-12)
    for r in t.rows():
        assert r.alpha.size == 115
        assert np.rad2deg(r.alpha[0]) == pytest.approx(-20.0) and np.rad2deg(r.alpha[-1]) == pytest.approx(
            25.0
        )
    # Trailing edge down adds lift: c_l(α = 0) increases with δ.
    cl0 = [float(np.interp(0.0, r.alpha, r.cl)) for r in t.rows()]
    assert np.all(np.diff(cl0) > 0)
    assert name in polar_files.available_airfoils()


def test_csv_reader_selects_rows_and_checks_columns():
    text = "# c\nalpha_deg,delta_deg,cl,cd,cm\n0,0,0.1,0.01,0\n1,0,0.2,0.01,0\n0,5,0.4,0.02,-0.1\n1,5,0.5,0.02,-0.1\n"
    t = polar_files.read_polar_csv(text, name="x")
    assert t.delta == 0.0 and len(t.flapped) == 1
    np.testing.assert_allclose(t.cl, [0.1, 0.2])
    t5 = polar_files.read_polar_csv(text, name="x", delta_deg=5.0)
    assert t5.delta == pytest.approx(np.deg2rad(5.0))
    np.testing.assert_allclose(t5.cl, [0.4, 0.5])
    with pytest.raises(awevsm.InputError, match="delta_deg"):
        polar_files.read_polar_csv(text, name="x", delta_deg=3.0)
    with pytest.raises(awevsm.InputError, match="δ = 0"):
        polar_files.read_polar_csv(text.replace(",0,0.", ",2,0."), name="x")
    with pytest.raises(awevsm.InputError, match="repeated"):
        polar_files.read_polar_csv("alpha_deg,cl,cd,cm\n0,0,0,0\n0,0.1,0,0\n", name="x")
    with pytest.raises(awevsm.InputError, match="columns"):
        polar_files.read_polar_csv("alpha,CL\n0,0\n1,0.1\n")


# ------------------------------------------------------------------ interpolation


def test_table_points_reproduced_exactly_in_alpha_and_delta(naca2412):
    t, ps = naca2412
    for r in t.rows():
        n = r.alpha.size
        cl, cd, cm = polars.evaluate(ps, np.zeros(n, int), jnp.asarray(r.alpha), jnp.full(n, r.delta))
        np.testing.assert_allclose(np.asarray(cl), r.cl, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(cd), r.cd, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(cm), r.cm, rtol=0, atol=1e-12)


def test_delta_zero_equals_plain_evaluation(naca2412):
    _, ps = naca2412
    a = jnp.linspace(-np.pi, np.pi, 301)
    plain = polars.evaluate(ps, np.zeros(301, int), a)
    zero = polars.evaluate(ps, np.zeros(301, int), a, jnp.zeros(301))
    for p, z in zip(plain, zero, strict=True):
        np.testing.assert_allclose(np.asarray(p), np.asarray(z), rtol=0, atol=1e-15)


def _fn(ps, k):
    def f(a, d):
        return jnp.stack(polars.evaluate(ps, np.zeros(1, int), a[None], d[None]))[k, 0]

    return f


@pytest.mark.parametrize("coef", [0, 1, 2])
def test_interpolation_is_c1_in_alpha_and_delta(naca2412, coef):
    # One-sided AD derivatives agree across every α node (at on- and off-node δ) and
    # across every δ node (at several α), including the ends of the δ range.
    t, ps = naca2412
    f = _fn(ps, coef)
    grad = jax.jit(jax.vmap(jax.grad(f, argnums=(0, 1))))
    h = 1e-9
    scale = {0: 6.0, 1: 0.5, 2: 1.0}[coef]
    # across α nodes (table and flat-plate extension)
    nodes = np.asarray(ps.alpha[0, 0])
    nodes = nodes[(nodes > -np.pi) & (nodes < np.pi)]
    for d in np.deg2rad([0.0, 3.0, 12.5, 20.0, 24.0]):
        dd = jnp.full(nodes.size, d)
        (la, ld), (ra, rd) = grad(jnp.asarray(nodes - h), dd), grad(jnp.asarray(nodes + h), dd)
        assert np.max(np.abs(np.asarray(la - ra))) < 1e-5 * scale
        assert np.max(np.abs(np.asarray(ld - rd))) < 1e-5 * scale
    # across δ nodes, at α on and off the table nodes, pre- and post-stall
    dn = t.deltas
    for a in np.deg2rad([-7.3, 0.0, 4.0, 14.1, 18.25, 23.7, 40.0]):
        aa = jnp.full(dn.size, a)
        (la, ld), (ra, rd) = grad(aa, jnp.asarray(dn - h)), grad(aa, jnp.asarray(dn + h))
        assert np.max(np.abs(np.asarray(la - ra))) < 1e-5 * scale
        assert np.max(np.abs(np.asarray(ld - rd))) < 1e-5 * scale


@pytest.mark.slow
def test_delta_extrapolation_is_linear_and_not_clamped(naca2412):
    t, ps = naca2412
    f = _fn(ps, 0)
    a = jnp.asarray(np.deg2rad(4.0))
    d_end = t.deltas[-1]
    slope = float(jax.grad(f, argnums=1)(a, jnp.asarray(d_end)))
    assert slope > 0.5  # flap still effective at 20°
    for extra in np.deg2rad([1.0, 5.0, 10.0]):
        v = float(f(a, jnp.asarray(d_end + extra)))
        assert v == pytest.approx(float(f(a, jnp.asarray(d_end))) + slope * extra, rel=1e-12)
        assert float(jax.grad(f, argnums=1)(a, jnp.asarray(d_end + extra))) == pytest.approx(slope, rel=1e-12)
    lo = t.deltas[0]
    s_lo = float(jax.grad(f, argnums=1)(a, jnp.asarray(lo)))
    assert float(f(a, jnp.asarray(lo - 0.1))) == pytest.approx(float(f(a, jnp.asarray(lo))) - 0.1 * s_lo)
    # between rows the δ-interpolant follows the data (5° rows, mid-way point).
    mid = float(f(a, jnp.asarray(np.deg2rad(2.5))))
    r0, r5 = t.rows()[4], t.rows()[5]
    lin = 0.5 * (np.interp(float(a), r0.alpha, r0.cl) + np.interp(float(a), r5.alpha, r5.cl))
    assert mid == pytest.approx(lin, abs=0.02)


def test_thin_airfoil_and_tables_without_delta_ignore_delta():
    plain = polar_files.read_polar_csv("alpha_deg,cl,cd,cm\n-5,-0.5,0.01,0\n0,0,0.01,0\n5,0.5,0.01,0\n", name="p")
    ps = polars.PolarSet.build(["thin", plain])
    a = jnp.array([0.05, 0.05])
    base = polars.evaluate(ps, np.array([0, 1]), a)
    flapped = polars.evaluate(ps, np.array([0, 1]), a, jnp.array([0.2, 0.2]))
    for b, f in zip(base, flapped, strict=True):
        np.testing.assert_array_equal(np.asarray(b), np.asarray(f))
    assert list(ps.has_delta) == [False, False]


def test_blended_evaluation_is_linear_in_weight():
    ps = polars.PolarSet.build([polar_files.load_airfoil("naca2412"), polar_files.load_airfoil("naca0012")])
    a = jnp.deg2rad(jnp.array([3.0, 3.0, 3.0, 16.0]))
    w = np.array([0.0, 0.3, 1.0, 0.6])
    idx = np.array([[0, 1]] * 4)
    got = polars.evaluate(ps, idx, a, weight=w)
    f0 = polars.evaluate(ps, np.zeros(4, int), a)
    f1 = polars.evaluate(ps, np.ones(4, int), a)
    for g, x, y in zip(got, f0, f1, strict=True):
        np.testing.assert_allclose(np.asarray(g), (1 - w) * np.asarray(x) + w * np.asarray(y), rtol=1e-14)


# ------------------------------------------------------------------ XFOIL / XFLR5


def test_xfoil_reader_on_sample():
    t = polar_files.read_xfoil_polar(XFOIL_SAMPLE)
    assert t.name == "xfoil_sample"
    assert t.alpha.size == 31
    assert np.rad2deg(t.alpha[0]) == pytest.approx(-5.0) and np.rad2deg(t.alpha[-1]) == pytest.approx(10.0)
    i = int(np.argmin(np.abs(t.alpha - np.deg2rad(5.0))))
    assert (t.cl[i], t.cd[i], t.cm[i]) == (0.5446, 0.00858, 0.0050)
    assert "NACA 0012" in t.source and "Re" in t.source
    # It interpolates its own points exactly and extends them to the flat plate.
    ps = polars.PolarSet.build([t])
    cl, cd, cm = polars.evaluate(ps, np.zeros(t.alpha.size, int), jnp.asarray(t.alpha))
    np.testing.assert_allclose(np.asarray(cl), t.cl, atol=1e-12)
    np.testing.assert_allclose(np.asarray(cm), t.cm, atol=1e-12)
    # flat-plate anchors every 10° beyond the last point (10°): 20°, 30°, 40°, …
    c40 = polars.evaluate(ps, np.zeros(1, int), jnp.deg2rad(jnp.array([40.0])))[0]
    assert float(c40[0]) == pytest.approx(np.sin(np.deg2rad(80.0)), abs=1e-12)


XFLR5 = """xflr5 v6.47

 Calculated polar for: NACA 4412

 1 1 Reynolds number fixed          Mach number fixed

 xtrf =   1.000 (top)        1.000 (bottom)
 Mach =   0.000     Re =     0.500 e 6     Ncrit =   9.000

  alpha     CL        CD       CDp       Cm    Top Xtr Bot Xtr   Cpmin    Chinge    XCp
 ------- -------- --------- --------- -------- ------- ------- -------- --------- ---------
  2.000   0.7000   0.00700   0.00200  -0.1000  0.6000  1.0000  -1.0000   0.0000   0.3000
  0.000   0.5000   0.00650   0.00180  -0.1050  0.7000  1.0000  -0.9000   0.0000   0.3200
  1.000   0.6000   0.00670   0.00190  -0.1020  0.6500  1.0000  -0.9500   0.0000   0.3100
  1.000   0.6100   0.00680   0.00190  -0.1020  0.6500  1.0000  -0.9500   0.0000   0.3100
"""


def test_xflr5_export_sorted_last_duplicate_wins():
    t = polar_files.read_xfoil_polar(XFLR5, name="n4412", delta_deg=5.0)
    np.testing.assert_allclose(np.rad2deg(t.alpha), [0.0, 1.0, 2.0])
    np.testing.assert_allclose(t.cl, [0.5, 0.61, 0.7])
    np.testing.assert_allclose(t.cm, [-0.105, -0.102, -0.1])
    assert t.delta == pytest.approx(np.deg2rad(5.0))
    assert "NACA 4412" in t.source


def test_xfoil_reader_errors():
    with pytest.raises(awevsm.InputError, match="header"):
        polar_files.read_xfoil_polar("just\ntext\n", name="bad")
    with pytest.raises(awevsm.InputError, match="columns"):
        polar_files.read_xfoil_polar("alpha CL CD\n0 0 0\n1 0.1 0\n", name="bad")
    with pytest.raises(awevsm.InputError, match="rows"):
        polar_files.read_xfoil_polar("alpha CL CD CM\n----\n0 0 0 0\n", name="bad")


def test_flap_table_from_single_delta_polars():
    base = polar_files.read_xfoil_polar(XFLR5, name="n4412")
    up = polar_files.read_xfoil_polar(XFLR5.replace("0.7000", "0.9000"), name="n4412", delta_deg=5.0)
    t = polars.flap_table([up, base])
    assert t.delta == 0.0 and t.has_delta
    np.testing.assert_allclose(np.rad2deg(t.deltas), [0.0, 5.0])
    with pytest.raises(awevsm.InputError, match="δ = 0"):
        polars.flap_table([up])


def _wing(airfoil, panels=6):
    return {
        "name": "w",
        "planform": "rectangular",
        "span": 6.0,
        "root_chord": 1.0,
        "panels": panels,
        "airfoil": airfoil,
    }


def test_kite_file_reads_xfoil_and_csv_paths(tmp_path):
    (tmp_path / "foils").mkdir()
    (tmp_path / "foils" / "n0012.txt").write_text(XFOIL_SAMPLE.read_text())
    (tmp_path / "mine.csv").write_text("alpha_deg,cl,cd,cm\n-5,-0.5,0.01,0\n0,0,0.01,0\n5,0.5,0.01,0\n")
    toml = (
        '[[surfaces]]\nname = "w"\nplanform = "rectangular"\nspan = 6.0\nroot_chord = 1.0\n'
        'panels = 6\nairfoil = "foils/n0012.txt"\n'
        '[[surfaces]]\nname = "t"\nplanform = "rectangular"\nspan = 2.0\nroot_chord = 0.5\n'
        'panels = 4\norigin = [3.0, 0.0, 0.0]\nairfoil = "mine.csv"\n'
    )
    (tmp_path / "k.toml").write_text(toml)
    k = awevsm.load_kite(tmp_path / "k.toml")
    assert k.polars.names == ("foils/n0012.txt", "mine.csv")
    r = awevsm.solve(k, awevsm.State.create(np.deg2rad(4.0), airspeed=15.0))
    assert bool(r.converged) and 0.2 < float(r.CL) < 0.45
    with pytest.raises(awevsm.InputError, match=r"surfaces\[0\]\.airfoil"):
        awevsm.parse_kite({"surfaces": [_wing("missing.txt")]}, base=tmp_path)
    (tmp_path / "bad.dat").write_text("nothing useful\n")
    with pytest.raises(awevsm.InputError, match=r"surfaces\[0\]\.airfoil"):
        awevsm.parse_kite({"surfaces": [_wing("bad.dat")]}, base=tmp_path)


def test_parse_kite_accepts_python_airfoils():
    t = polar_files.read_xfoil_polar(XFOIL_SAMPLE)
    k = awevsm.parse_kite({"surfaces": [_wing("myfoil")]}, airfoils={"myfoil": t})
    assert k.polars.names == ("myfoil",)


# ------------------------------------------------------------------ spanwise blending


@pytest.mark.slow
def test_spanwise_blending_between_sections():
    # A mirrored explicit wing, NACA 2412 at the root, NACA 0012 at the tip.
    k = awevsm.parse_kite(
        {
            "surfaces": [
                {
                    "name": "w",
                    "panels": 12,
                    "spacing": "linear",
                    "sections": [
                        {"leading_edge": [0.0, 0.0, 0.0], "chord": 1.0, "airfoil": "naca2412"},
                        {"leading_edge": [0.0, 4.0, 0.0], "chord": 1.0, "airfoil": "naca0012"},
                    ],
                }
            ]
        }
    )
    idx, w = airfoil_blend(k.spec)
    names = k.spec.airfoil_names
    assert names == ("naca2412", "naca0012")
    # linear spacing: panel mid-stations at |y| = 1/3, 1, … , 11/3 m → w = |y|/4
    y = np.abs(np.asarray(awevsm.build_panels(k).ac[:, 1]))
    np.testing.assert_allclose(w[6:], y[6:] / 4.0, rtol=1e-12)
    assert np.all(idx[6:] == [0, 1]) and np.all(idx[:6] == [1, 0])  # left half runs tip → root
    np.testing.assert_allclose(w[:6], 1 - y[:6] / 4.0, rtol=1e-12)
    r = awevsm.solve(k, awevsm.State.create(np.deg2rad(5.0), airspeed=20.0))
    assert bool(r.converged)
    cl_a = polars.evaluate(k.polars, np.zeros(12, int), r.alpha_eff)[0]
    cl_b = polars.evaluate(k.polars, np.ones(12, int), r.alpha_eff)[0]
    blend = (1 - w) * np.where(idx[:, 0] == 0, cl_a, cl_b) + w * np.where(idx[:, 1] == 0, cl_a, cl_b)
    np.testing.assert_allclose(np.asarray(r.cl), blend, rtol=1e-12)
    g = np.asarray(r.gamma)
    np.testing.assert_allclose(g, g[::-1], rtol=1e-10)


def test_single_airfoil_explicit_surface_has_no_blend():
    sec = lambda y: {"leading_edge": [0.0, y, 0.0], "chord": 1.0}  # noqa: E731
    k = awevsm.parse_kite(
        {"surfaces": [{"name": "w", "panels": 6, "airfoil": "naca2412", "sections": [sec(0.0), sec(3.0)]}]}
    )
    idx, w = airfoil_blend(k.spec)
    assert np.all(idx == 0) and np.all(w == 0.0)
