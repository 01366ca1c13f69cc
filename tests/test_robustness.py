"""Bad input and failed writes (issue #21): each case asserts the exact behaviour —
the exception type, the field, the value and the range it names, exit status 2 on
the command line with a one-line message, no file left behind."""

import contextlib
import math
import os
import resource
import signal
from pathlib import Path

import numpy as np
import pytest

import awevsm
from awevsm.analyses.lut import Table
from awevsm.cli import app as cli
from awevsm.io.avl_export import write_avl
from awevsm.io.outputs import write_atomic
from awevsm.io.polar_files import read_polar_csv, read_xfoil_polar
from awevsm.memory import estimate_bytes

KITE = "rectangular-ar10"
ALPHA = math.radians(5.0)


def run(capsys, *argv):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code, err, *words):
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("awevsm: error: ") and "invalid " in lines[0], err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def write_kite(tmp_path, text, name="k.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def rect(**kw):
    s = {"name": "wing", "planform": "rectangular", "span": 10.0, "root_chord": 1.0, "panels": 8}
    s.update(kw)
    return {"surfaces": [s]}


def explicit(le, mirror=True, vertical=False, name="fin", panels=6, chord=1.0):
    return {
        "name": name, "panels": panels, "mirror": mirror, "vertical": vertical,
        "sections": [{"leading_edge": list(p), "chord": chord} for p in le],
    }  # fmt: skip


# ----------------------------------------------------------------- kite files


def test_non_utf8_kite_file(tmp_path, capsys):
    p = tmp_path / "latin1.toml"
    p.write_bytes('name = "kite"\ndescription = "Flügel"\n'.encode("latin-1"))
    with pytest.raises(awevsm.InputError) as e:
        awevsm.load_kite(p)
    assert e.value.field == "kite"
    assert e.value.expected == "a UTF-8 text file (byte 0xfc on line 2 is not UTF-8)"
    code, _, err = run(capsys, "solve", p, "--alpha", "5")
    one_line_error(code, err, "UTF-8", "line 2")


def test_utf8_bom_is_read(tmp_path):
    text = (awevsm.io.kitefile.resources.files("awevsm.io.data.kites") / f"{KITE}.toml").read_text()
    plain = awevsm.load_kite(write_kite(tmp_path, text, "plain.toml"))
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + text.encode())
    bom = awevsm.load_kite(p)
    assert bom.spec.surfaces == plain.spec.surfaces
    for k, v in plain.params["wing"].items():
        np.testing.assert_array_equal(bom.params["wing"][k], v)


def test_integer_beyond_float_range(tmp_path, capsys):
    p = write_kite(tmp_path, '[[surfaces]]\nname = "w"\nplanform = "rectangular"\npanels = 4\n'
                   f"root_chord = 1\nspan = 1{'0' * 400}\n")  # fmt: skip
    with pytest.raises(awevsm.InputError) as e:
        awevsm.load_kite(p)
    assert e.value.field == "surfaces[0].span"
    assert e.value.value == "an integer of 401 digits"
    code, _, err = run(capsys, "solve", p, "--alpha", "5")
    one_line_error(code, err, "surfaces[0].span", "401 digits")


@pytest.mark.parametrize("vertical", [True, False])
def test_mirrored_surface_on_the_symmetry_plane(vertical):
    data = {"surfaces": [explicit([(0, 0, 0), (0, 0, 2)], mirror=True, vertical=vertical)]}
    with pytest.raises(awevsm.InputError) as e:
        awevsm.parse_kite(data)
    assert e.value.field == "surfaces[0].mirror"
    assert "y > 0 for every section but the first" in e.value.expected
    # The same fin, not mirrored, is a valid vertical surface with finite coefficients.
    ok = awevsm.parse_kite({"surfaces": [explicit([(0, 0, 0), (0, 0, 2)], mirror=False, vertical=True)]})
    r = awevsm.solve(ok, awevsm.State.create(0.0, math.radians(5.0), 20.0))
    assert np.isfinite(r.CY) and r.CY != 0
    # Its reference area is the fin's own (2 m × 1 m), counted once.
    assert float(awevsm.reference_values(ok)["area"]) == pytest.approx(2.0, rel=1e-12)


def test_surface_in_xz_plane_without_vertical():
    data = {"surfaces": [explicit([(0, 0, 0), (0, 0, 2)], mirror=False, vertical=False)]}
    with pytest.raises(awevsm.InputError) as e:
        awevsm.parse_kite(data)
    assert e.value.field == "surfaces[0]"
    assert "default reference span (its extent along y) is 0" in e.value.expected
    # Given a reference span, the same surface is accepted.
    data["reference"] = {"span": 2.0}
    assert awevsm.parse_kite(data).spec.surfaces[0].vertical is False


@pytest.mark.parametrize("name", ["reference", "mass", "tether", "my.wing", "a=b"])
def test_surface_names_that_clash_with_override_keys(name):
    with pytest.raises(awevsm.InputError) as e:
        awevsm.parse_kite(rect(name=name))
    assert e.value.field == "surfaces[0].name"
    assert e.value.value == name
    assert "a name without '.'" in e.value.expected


def test_folded_and_coincident_surfaces():
    folded = explicit([(0, 0, 0), (0, 5, 0), (0, 2, 0.1)], mirror=False, name="wing")
    with pytest.raises(awevsm.InputError) as e:
        awevsm.parse_kite({"surfaces": [folded]})
    assert e.value.field == "surfaces[0].sections.leading_edge"
    assert "fold back" in e.value.expected
    # A 90° winglet is not a fold.
    winglet = explicit([(0, 0, 0), (0, 5, 0), (0, 5, 1)], mirror=True, name="wing")
    awevsm.parse_kite({"surfaces": [winglet]})
    twice = rect()
    twice["surfaces"].append(dict(twice["surfaces"][0], name="copy"))
    with pytest.raises(awevsm.InputError) as e:
        awevsm.parse_kite(twice)
    assert e.value.field == "surfaces[1].name"
    assert "does not coincide with surfaces[0]" in e.value.expected
    twice["surfaces"][1]["origin"] = [5.0, 0.0, 0.0]  # a tandem wing is fine
    assert len(awevsm.parse_kite(twice).spec.surfaces) == 2


@pytest.mark.parametrize(
    "key, value, expected",
    [
        ("span", 1e300, "a finite number in [0.001, 100000] m"),
        ("span", 1e-9, "a finite number in [0.001, 100000] m"),
        ("root_chord", 0.0, "a finite number in [0.001, 100000] m"),
        ("dihedral_deg", 61.0, "a finite number in [-60, 60] deg"),
        ("sweep_deg", -70.5, "a finite number in [-70, 70] deg"),
        ("origin", [0.0, 0.0, 1e6], "finite numbers in [-100000, 100000] m"),
    ],
)
def test_file_ranges(key, value, expected):
    with pytest.raises(awevsm.InputError) as e:
        awevsm.parse_kite(rect(**{key: value}))
    assert e.value.field == f"surfaces[0].{key}"
    assert e.value.expected == expected


def _wing(scale):
    return awevsm.parse_kite(rect(span=10.0 * scale, root_chord=1.0 * scale, panels=12, dihedral_deg=5.0))


def test_length_bounds_keep_coefficients_scale_invariant():
    """Coefficients are dimensionless: the wing scaled to the ends of the allowed
    lengths (chord 1e-3 m, span 1e-2 m; span 1e5 m) gives the CL and CD of span 10 m."""
    st = awevsm.State.create(ALPHA, 0.0, 20.0)
    r0 = awevsm.solve(_wing(1.0), st)
    for s in (1e-3, 1e4):
        r = awevsm.solve(_wing(s), st)
        assert r.converged
        assert float(r.CL) == pytest.approx(float(r0.CL), rel=1e-12)
        assert float(r.CD) == pytest.approx(float(r0.CD), rel=1e-12)


# ---------------------------------------------------------------- polar files


POLAR = "alpha_deg,cl,cd,cm\n-5,-0.3,0.01,0\n0,0.2,0.008,-0.05\n5,0.7,0.01,-0.05\n10,1.1,0.02,-0.05\n"


def test_polar_alpha_inf_and_beyond_180():
    with pytest.raises(awevsm.InputError) as e:
        read_polar_csv(POLAR.replace("10,1.1", "inf,1.1"), name="p")
    assert e.value.field == "p: line 5, alpha_deg" and e.value.value == math.inf
    for a in ("200", "-200"):
        with pytest.raises(awevsm.InputError) as e:
            read_polar_csv(POLAR.replace("10,1.1", f"{a},1.1"), name="p")
        assert e.value.field == "p.alpha_deg"
        assert e.value.value == pytest.approx(float(a))
        assert e.value.expected == "finite angles of attack in [-180, 180] deg"


def test_polar_nan_alpha_named_as_such():
    with pytest.raises(awevsm.InputError) as e:
        read_polar_csv(POLAR.replace("0,0.2", "nan,0.2"), name="p")
    assert e.value.field == "p: line 3, alpha_deg"
    assert e.value.expected == "a finite angle of attack [deg]"


def test_polar_short_row_has_a_line_number():
    with pytest.raises(awevsm.InputError) as e:
        read_polar_csv("# note\n" + POLAR.replace("5,0.7,0.01,-0.05", "5,0.7"), name="p")
    assert e.value.field == "p: line 5"
    assert e.value.value == "5,0.7"
    assert e.value.expected == "4 columns (alpha_deg, cl, cd, cm)"


def test_polar_negative_cd():
    with pytest.raises(awevsm.InputError) as e:
        read_polar_csv(POLAR.replace("0.2,0.008", "0.2,-0.008"), name="p")
    assert e.value.field == "p.cd" and e.value.value == -0.008
    assert e.value.expected == "a drag coefficient ≥ 0 (at α = 0 deg)"


def test_empty_and_one_line_polar_files(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    one = tmp_path / "one.csv"
    one.write_text("alpha_deg,cl,cd,cm")  # no newline: text, not a file name
    for p, inner in ((empty, "empty.csv: file = 'empty'"), (one, "one.csv: rows = 0")):
        with pytest.raises(awevsm.InputError) as e:
            awevsm.parse_kite(rect(airfoil=str(p)))
        assert e.value.field == "surfaces[0].airfoil"
        assert inner in e.value.expected
    with pytest.raises(awevsm.InputError) as e:
        read_polar_csv("")
    assert e.value.field == "table: file" and e.value.value == "empty"


def test_xfoil_overflow_field_mid_table(tmp_path, capsys):
    sample = (Path(awevsm.__file__).parent.parent / "polars" / "xfoil_sample.txt").read_text()
    lines = sample.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("------")) + 1
    rows = [i for i in range(start, len(lines)) if lines[i].strip()]
    full = read_xfoil_polar(sample, name="x")
    assert full.alpha.size == len(rows)
    i = rows[len(rows) // 2]
    toks = lines[i].split()
    toks[2] = "******"
    lines[i] = "  ".join(toks)
    with pytest.raises(awevsm.InputError) as e:
        read_xfoil_polar("\n".join(lines), name="x")
    assert e.value.field == f"x: line {i + 1}"
    assert "'***' marks an overflowed field" in e.value.expected
    p = tmp_path / "bad.pol"
    p.write_text("\n".join(lines))
    k = write_kite(tmp_path, f'[[surfaces]]\nname = "w"\nplanform = "rectangular"\npanels = 4\n'
                   f'span = 8\nroot_chord = 1\nairfoil = "{p.name}"\n')  # fmt: skip
    code, out, err = run(capsys, "solve", k, "--alpha", "5")
    assert out == ""
    one_line_error(code, err, "surfaces[0].airfoil", f"line {i + 1}")


# ----------------------------------------------------- overrides and replace


@pytest.mark.parametrize(
    "item, field, expected",
    [
        ("wing.span=1,2", "--set wing.span", "one number"),
        ("reference.point=1,2", "--set reference.point", "3 comma-separated numbers (shape (3,))"),
        ("reference.point=1", "--set reference.point", "3 comma-separated numbers (shape (3,))"),
        ("wing.origin=1,2,3,4", "--set wing.origin", "3 comma-separated numbers (shape (3,))"),
        ("wing.origin=1", "--set wing.origin", "3 comma-separated numbers (shape (3,))"),
        ("wing.dihedral_deg=90", "--set wing.dihedral_deg", "a finite number in [-60, 60] deg"),
        ("wing.tip_chord=-1", "--set wing.tip_chord", "a finite number in [0, 100000] m"),
        ("wing.sweep_deg=89.99", "--set wing.sweep_deg", "a finite number in [-70, 70] deg"),
        ("wing.span=-3", "--set wing.span", "a finite number in [0.001, 100000] m"),
    ],
)
def test_set_shapes_and_ranges(item, field, expected, capsys):
    k = awevsm.load_kite(KITE)
    with pytest.raises(awevsm.InputError) as e:
        awevsm.apply_overrides(k, [item])
    assert (e.value.field, e.value.expected) == (field, expected)
    code, out, err = run(capsys, "solve", KITE, "--alpha", "5", "--set", item)
    assert out == ""
    one_line_error(code, err, field, expected)


@pytest.mark.parametrize(
    "item, field, expected",
    [
        ("mass.cg=1,2", "--set mass.cg", "3 comma-separated numbers (shape (3,))"),
        ("tether.cd=-1", "--set tether.cd", "a finite number in [0, 10]"),
        ("tether.diameter=-0.01", "--set tether.diameter", "a finite number in [0, 1] m"),
    ],
)
def test_set_mass_and_tether(item, field, expected):
    with pytest.raises(awevsm.InputError) as e:
        awevsm.apply_overrides(awevsm.load_kite("megawes"), [item])
    assert (e.value.field, e.value.expected) == (field, expected)


def test_replace_and_sweep_apply_the_same_checks():
    k = awevsm.load_kite(KITE)
    with pytest.raises(awevsm.InputError) as e:
        k.replace(**{"reference.aera": 1.0})
    assert e.value.field == "reference.aera"
    with pytest.raises(awevsm.InputError) as e:
        k.replace(**{"wing.span": -1.0})
    assert (e.value.field, e.value.value) == ("wing.span", -1.0)
    assert e.value.expected == "a finite number in [0.001, 100000] m"
    with pytest.raises(awevsm.InputError) as e:
        k.replace(**{"wing.dihedral": math.radians(90)})
    assert e.value.expected == "a finite number in [-1.0472, 1.0472] rad (±60°)"
    with pytest.raises(awevsm.InputError) as e:
        k.replace(**{"wing.origin": 1.0})
    assert (e.value.field, e.value.expected) == ("wing.origin", "three numbers [x, y, z] (shape (3,))")
    states = awevsm.State(alpha=np.array([0.0, 0.05]), airspeed=20.0)
    with pytest.raises(awevsm.InputError) as e:
        awevsm.sweep(k, states, params={"wing.span": np.array([10.0, -1.0])})
    assert e.value.field == "params['wing.span']"
    assert e.value.expected == "finite numbers in [0.001, 100000] m"


def test_traced_replace_is_not_checked():
    """Inside a transformation there is no value to check (documented): a negative
    span passes through and the result is whatever the maths gives."""
    import jax

    k = awevsm.load_kite(KITE)
    st = awevsm.State.create(ALPHA, 0.0, 20.0)
    cl = jax.jit(lambda s: awevsm.solve(k.replace(**{"wing.span": s}), st).CL)
    assert np.isfinite(float(cl(10.0)))
    cl(-10.0)  # no InputError under jit


# ------------------------------------------------------ solve, state, trim


def test_state_airspeed_and_rho_ranges(capsys):
    for v in (1e-300, 1e300):
        with pytest.raises(awevsm.InputError) as e:
            awevsm.State.create(0.0, 0.0, v)
        assert (e.value.field, e.value.expected) == ("airspeed", "V in [0.001, 100000] m/s")
        code, _, err = run(capsys, "solve", KITE, "--alpha", "5", "--airspeed", repr(v))
        one_line_error(code, err, "airspeed", "[0.001, 100000] m/s")
    with pytest.raises(awevsm.InputError) as e:
        awevsm.State.create(0.0, 0.0, 20.0, rho=0.0)
    assert e.value.expected == "ρ in [1e-06, 10000] kg/m³"


def test_airspeed_bounds_keep_coefficients():
    k = awevsm.load_kite(KITE)
    r0 = awevsm.solve(k, awevsm.State.create(ALPHA, 0.0, 20.0))
    for v in (1e-3, 1e5):
        r = awevsm.solve(k, awevsm.State.create(ALPHA, 0.0, v))
        assert float(r.CL) == pytest.approx(float(r0.CL), rel=1e-12)


def test_solve_rejects_wrong_types_and_shapes():
    k = awevsm.load_kite(KITE)
    st = awevsm.State.create(ALPHA, 0.0, 20.0)
    cases = [
        (("rectangular-ar10", st), {}, "kite", "str"),
        ((k, awevsm.State(alpha=np.zeros(3), airspeed=20.0)), {}, "state.alpha", (3,)),
        ((k, st), {"gamma0": np.zeros(5)}, "gamma0", (5,)),
        ((k, st), {"gamma0": np.full(30, np.nan)}, "gamma0", "non-finite values"),
        ((k, 0.1), {}, "state", "float"),
    ]
    for args, kw, field, value in cases:
        with pytest.raises(awevsm.InputError) as e:
            awevsm.solve(*args, **kw)
        assert (e.value.field, e.value.value) == (field, value)
    with pytest.raises(awevsm.InputError) as e:
        awevsm.stability_derivatives("megawes", st)
    assert (e.value.field, e.value.value) == ("kite", "str")
    with pytest.raises(awevsm.InputError) as e:
        awevsm.stability_derivatives(k, awevsm.State(alpha=np.zeros(2), airspeed=20.0))
    assert e.value.field == "state.alpha"


def test_trim_conditions_checks():
    import awevsm.flight as T

    k = awevsm.load_kite("megawes")
    with pytest.raises(awevsm.InputError) as e:
        T.TrimConditions.create(k, rho=0.0)
    assert e.value.expected == "a finite number in [1e-06, 10000] kg/m³"
    with pytest.raises(awevsm.InputError) as e:
        T.TrimConditions.create(k, elevation=100.0)
    assert (e.value.field, e.value.value) == ("elevation", 100.0)
    cond = T.TrimConditions.create(k)
    with pytest.raises(awevsm.InputError) as e:
        T.trim(k, cond, guess=np.full(6, np.nan))
    assert e.value.field == "guess"
    assert "guess=None for the default guess" in e.value.expected


# ------------------------------------------------------------- memory bound


def test_memory_estimate_refuses_before_compiling(tmp_path, monkeypatch, capsys):
    big = {"surfaces": [dict(rect(panels=2000)["surfaces"][0], name=n, origin=[5.0 * i, 0.0, 0.0])
                        for i, n in enumerate(("a", "b", "c"))]}  # fmt: skip
    kite = awevsm.parse_kite(big)
    assert kite.spec.n_panels == 6000
    monkeypatch.setenv("AWEVSM_MAX_MEMORY_GB", "12")
    with pytest.raises(awevsm.InputError) as e:
        awevsm.solve(kite, awevsm.State.create(ALPHA, 0.0, 20.0))
    assert (e.value.field, e.value.value) == ("panels", 6000)
    need = estimate_bytes(6000, 1) / 2**30
    assert need == pytest.approx((256 * 2**20 + 8 * 6000**2 * 82) / 2**30)
    assert f"6000 panels need about {need:.3g} GiB" in e.value.expected
    assert "the limit is 12 GiB" in e.value.expected and "AWEVSM_MAX_MEMORY_GB" in e.value.expected
    toml = "".join(
        f'[[surfaces]]\nname = "{n}"\nplanform = "rectangular"\nspan = 10\nroot_chord = 1\npanels = 2000\n'
        f"origin = [{5 * i}, 0, 0]\n"
        for i, n in enumerate("abc")
    )
    p = write_kite(tmp_path, toml)
    code, out, err = run(capsys, "solve", p, "--alpha", "5")
    assert out == ""
    one_line_error(code, err, "panels = 6000", "the limit is 12 GiB")
    monkeypatch.setenv("AWEVSM_MAX_MEMORY_GB", "zero")
    with pytest.raises(awevsm.InputError) as e:
        awevsm.solve(kite, awevsm.State.create(ALPHA, 0.0, 20.0))
    assert e.value.field == "AWEVSM_MAX_MEMORY_GB"


def test_memory_bound_chunks_a_sweep(monkeypatch):
    """A limit that fits 3 points of the 30-panel kite: the sweep runs in chunks of
    3 and gives the same numbers as one chunk."""
    k = awevsm.load_kite(KITE)
    n = k.spec.n_panels
    states = awevsm.State(alpha=np.deg2rad(np.arange(7.0)), airspeed=20.0)
    ref = awevsm.sweep(k, states, chunk=7)
    limit = estimate_bytes(n, 3.5) / 2**30
    monkeypatch.setenv("AWEVSM_MAX_MEMORY_GB", repr(limit))
    assert awevsm.memory.max_batch(n, 256) == 3
    calls = []
    r = awevsm.sweep(k, states, chunk=256, progress=calls.append)
    assert calls == [3, 3, 1]
    np.testing.assert_allclose(r.CL, ref.CL, rtol=1e-13, atol=0)
    monkeypatch.setenv("AWEVSM_MAX_MEMORY_GB", repr(estimate_bytes(n, 0) / 2**30))
    with pytest.raises(awevsm.InputError) as e:
        awevsm.sweep(k, states)
    assert e.value.field == "panels"


# ---------------------------------------------------------- output files


@contextlib.contextmanager
def file_size_limit(nbytes):
    """Writes past ``nbytes`` fail with EFBIG, as on a full disk."""
    old = resource.getrlimit(resource.RLIMIT_FSIZE)
    handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, old[1]))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old)
        signal.signal(signal.SIGXFSZ, handler)


def _table():
    axes = {"alpha_deg": np.arange(40.0), "beta_deg": np.array([0.0])}
    data = {c: np.full((40, 1), 0.123456789) for c in awevsm.analyses.lut.COEFFICIENTS}
    data.update(converged=np.ones((40, 1)), residual=np.zeros((40, 1)))
    return Table(axes=axes, data=data, meta={"kite": "k"})


@pytest.mark.parametrize("suffix", [".csv", ".yaml"])
def test_failed_table_write_leaves_nothing(tmp_path, suffix):
    t = _table()
    out = tmp_path / f"lut{suffix}"
    with file_size_limit(200), pytest.raises(awevsm.InputError) as e:
        t.write(out)
    assert e.value.field == "table file"
    assert e.value.expected == "a writable path (File too large)"
    assert list(tmp_path.iterdir()) == []
    t.write(out)  # and a retry writes the whole table
    assert out.read_text() == (t.to_csv() if suffix == ".csv" else t.to_yaml())


def test_failed_avl_export_leaves_nothing(tmp_path, capsys):
    k = awevsm.load_kite(KITE)
    out = tmp_path / "k.avl"
    with file_size_limit(100), pytest.raises(awevsm.InputError) as e:
        write_avl(k, out)
    assert e.value.field == "FILE"
    assert list(tmp_path.iterdir()) == []
    write_avl(k, out)  # no --force needed: nothing was left behind
    assert out.read_text().startswith(awevsm.io.avl_export.avl_text(k).splitlines()[0])


def test_write_atomic_keeps_the_old_file_and_its_mode(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("old")
    os.chmod(p, 0o640)

    def fail(tmp):
        Path(tmp).write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(awevsm.InputError) as e:
        write_atomic(p, fail, "x")
    assert e.value.expected == "a writable path (No space left on device)"
    assert p.read_text() == "old" and sorted(tmp_path.iterdir()) == [p]
    write_atomic(p, "new")
    assert p.read_text() == "new" and (p.stat().st_mode & 0o777) == 0o640
    q = write_atomic(tmp_path / "b.txt", "x")
    umask = os.umask(0)
    os.umask(umask)
    assert q.stat().st_mode & 0o777 == 0o666 & ~umask


@pytest.mark.parametrize("out", ["/proc/awevsm-report", "/proc", "FILE/sub"])
def test_validate_unwritable_folder_before_any_case(tmp_path, capsys, out):
    if out.startswith("FILE"):
        f = tmp_path / "file.txt"
        f.write_text("x")
        out = out.replace("FILE", str(f))
    code, stdout, err = run(capsys, "validate", "--quick", "--case", "elliptic", "--out", out)
    assert stdout == ""
    assert "validate: elliptic" not in err  # refused before the first case
    one_line_error(code, err, "--out", out)


def test_output_paths_checked_before_any_work(tmp_path, capsys):
    first = tmp_path / "a.csv"
    code, out, err = run(capsys, "lut", KITE, "--alpha", "0", "--out", first, "--out", "/proc/x/b.csv")
    one_line_error(code, err, "--out", "/proc/x/b.csv")
    assert not first.exists() and out == ""
    code, out, err = run(capsys, "lut", KITE, "--alpha", "0", "--out", "/proc/t.csv")
    one_line_error(code, err, "--out", "a writable folder")
    code, out, err = run(capsys, "sweep", KITE, "--alpha", "0,5", "--plot", "/proc/p.png")
    one_line_error(code, err, "--plot", "a writable folder")
    assert out == ""  # the table would be printed after the solve
    code, out, err = run(capsys, "sweep", KITE, "--alpha", "0,5", "--plot", tmp_path / "p.xyz")
    one_line_error(code, err, "--plot", ".png")
    code, out, err = run(capsys, "trim", "megawes", "--plot", "/proc/t.png")
    one_line_error(code, err, "--plot", "a writable folder")
    assert out == ""
