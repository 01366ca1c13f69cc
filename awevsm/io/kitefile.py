"""Kite files (TOML, read with :mod:`tomllib`) and the built-in kites.

The format is documented in ``docs/kite-format.md``. Units are SI; angles are in
degrees in files (``*_deg`` keys) and radians in the Python API. Unknown keys, wrong
types and values out of range raise :class:`~awevsm.errors.InputError` naming the field.
The file is only read, never written.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from importlib import resources
from pathlib import Path

import jax
import numpy as np

from awevsm.checks import RANGES, check_geometry, check_param, check_sections, param_group
from awevsm.errors import InputError
from awevsm.vsm.geometry import (
    CONTROL_KINDS,
    CONTROL_MODELS,
    PLANFORMS,
    ControlSpec,
    Kite,
    KiteSpec,
    SurfaceSpec,
    polar_control_problems,
    surface_ends,
)
from awevsm.vsm.parasitic import ParasiticSpec
from awevsm.vsm.polars import THIN, AirfoilTable, PolarSet, load_airfoil


def _device(x) -> jax.Array:
    """A float64 jax array of a host value: ``jax.device_put`` of a NumPy array, which
    compiles nothing (``jnp.asarray`` compiles a conversion program on first use)."""
    return jax.device_put(np.asarray(x, dtype=float))


__all__ = ["load_kite", "parse_kite", "builtin_kites", "apply_overrides"]

_TOP_KEYS = {
    "name", "description", "notes", "reference", "surfaces", "controls", "mass", "tether", "parasitic",
    "trim",
}  # fmt: skip
_TRIM_KEYS = {"pitch_deg"}
_PARASITIC_KEYS = {"name", "cda", "cd", "area", "point", "alpha_deg", "factor"}
_MASS_KEYS = {"mass", "cg", "inertia", "inertia_products"}
_TETHER_KEYS = {"attachment", "length", "EA", "diameter", "mass_per_length", "cd"}
_CONTROL_KEYS = {"name", "surface", "kind", "span", "chord_fraction", "model"}
_REF_KEYS = {"area", "span", "chord", "point"}
_COMMON = {"name", "panels", "spacing", "mirror", "airfoil", "vertical", "component", "cd0"}
_PARAM_KEYS = _COMMON | {
    "planform", "span", "root_chord", "tip_chord", "dihedral_deg", "sweep_deg",
    "twist_deg", "incidence_deg", "origin",
}  # fmt: skip
_EXPL_KEYS = _COMMON | {"sections"}
_SECTION_KEYS = {"leading_edge", "chord", "twist_deg", "airfoil"}


def builtin_kites() -> list[str]:
    """Names of the kites shipped with awevsm."""
    d = resources.files("awevsm.io.data.kites")
    return sorted(p.name[:-5] for p in d.iterdir() if p.name.endswith(".toml"))


def _check_keys(table: dict, allowed: set, where: str, src: str):
    for k in table:
        if k not in allowed:
            raise InputError(f"{where}{k}", table[k], f"a known key: {sorted(allowed)}", src)


def _number(table, key, where, src, default=None, lo=None, hi=None, lo_open=False, hi_open=False):
    if key not in table:
        if default is None:
            raise InputError(f"{where}{key}", None, "a value (required)", src)
        return float(default)
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{where}{key}", v, "a number", src)
    try:
        v = float(v)
    except OverflowError:  # a TOML integer beyond float range
        raise InputError(
            f"{where}{key}", f"an integer of {len(str(v))} digits", "a finite number", src
        ) from None
    rng = f"{'(' if lo_open else '['}{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}{')' if hi_open else ']'}"
    if not math.isfinite(v):
        raise InputError(f"{where}{key}", v, f"a finite number in {rng}", src)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise InputError(f"{where}{key}", v, f"a number in {rng}", src)
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise InputError(f"{where}{key}", v, f"a number in {rng}", src)
    return v


def _vector(table, key, where, src, default=None):
    if key not in table:
        if default is None:
            raise InputError(f"{where}{key}", None, "three numbers [x, y, z] (required)", src)
        return np.asarray(default, float)
    v = table[key]
    if (
        not isinstance(v, list)
        or len(v) != 3
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        or not all(_finite(x) for x in v)
    ):
        raise InputError(f"{where}{key}", v, "three finite numbers [x, y, z] in m", src)
    return np.asarray(v, float)


def _finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except OverflowError:
        return False


def _param(table, key, where, src, group, name=None, default=None, vector=False):
    """A number (``vector``: three) read from ``table[key]``, range-checked against
    :data:`awevsm.checks.RANGES` (``*_deg`` keys in degrees), in SI units / degrees."""
    v = (_vector if vector else _number)(table, key, where, src, default)
    return check_param(f"{where}{key}", group, name or key, v, degrees=key.endswith("_deg"), source=src)


#: Names that would clash with the override keys (``reference.area``, ``mass.cg``).
RESERVED_NAMES = ("reference", "mass", "tether")


def _choice(table, key, where, src, choices, default):
    v = table.get(key, default)
    if v not in choices:
        raise InputError(f"{where}{key}", v, f"one of {list(choices)}", src)
    return v


def _boolean(table, key, where, src, default):
    v = table.get(key, default)
    if not isinstance(v, bool):
        raise InputError(f"{where}{key}", v, "true or false", src)
    return v


def _panels(table, where, src):
    v = table.get("panels", None)
    if v is None:
        raise InputError(f"{where}panels", None, "an integer ≥ 1 (required)", src)
    if isinstance(v, bool) or not isinstance(v, int) or v < 1 or v > 2000:
        raise InputError(f"{where}panels", v, "an integer in [1, 2000]", src)
    return v


def _string(table, key, where, src, default):
    v = table.get(key, default)
    if not isinstance(v, str) or not v:
        raise InputError(f"{where}{key}", v, "a non-empty string", src)
    return v


def _parse_surface(s: dict, i: int, src: str, base: Path | None, tables: dict):
    where = f"surfaces[{i}]."
    if not isinstance(s, dict):
        raise InputError(f"surfaces[{i}]", s, "a table", src)
    explicit = "sections" in s
    _check_keys(s, _EXPL_KEYS if explicit else _PARAM_KEYS, where, src)
    name = _string(s, "name", where, src, f"surface{i}")
    if name in RESERVED_NAMES or any(c in name for c in ".=,"):
        raise InputError(
            f"{where}name", name,
            f"a name without '.', '=' or ',' and not one of {list(RESERVED_NAMES)} (override keys "
            "are surface.parameter)",
            src,
        )  # fmt: skip
    panels = _panels(s, where, src)
    spacing = _choice(s, "spacing", where, src, ("cosine", "linear"), "cosine")
    vertical = _boolean(s, "vertical", where, src, False)
    mirror = _boolean(s, "mirror", where, src, not vertical)
    airfoil = _string(s, "airfoil", where, src, "thin")

    def resolve(a, field):
        if a not in tables:
            tables[a] = load_airfoil(a, base, field=field)
        return a

    if not explicit:
        if "planform" not in s:
            raise InputError(
                f"{where}planform", None, f"one of {list(PLANFORMS)} or [[surfaces.sections]]", src
            )
        planform = _choice(s, "planform", where, src, PLANFORMS, None)
        if vertical and mirror:
            raise InputError(f"{where}mirror", True, "false for a vertical surface", src)
        span = _param(s, "span", where, src, "surface")
        root = _param(s, "root_chord", where, src, "surface")
        if planform == "tapered":
            tip = _param(s, "tip_chord", where, src, "surface")
        else:
            if "tip_chord" in s:
                raise InputError(
                    f"{where}tip_chord",
                    s["tip_chord"],
                    f'absent for planform "{planform}" (use "tapered")',
                    src,
                )
            tip = root if planform == "rectangular" else 0.0
        dihedral = _param(s, "dihedral_deg", where, src, "surface", "dihedral", 0.0)
        sweep = _param(s, "sweep_deg", where, src, "surface", "sweep", 0.0)
        twist = _param(s, "twist_deg", where, src, "surface", "twist", 0.0)
        incidence = _param(s, "incidence_deg", where, src, "surface", "incidence", 0.0)
        origin = _param(s, "origin", where, src, "surface", default=(0.0, 0.0, 0.0), vector=True)
        spec = SurfaceSpec(
            name=name, kind="parametric", panels=panels, spacing=spacing, mirror=mirror,
            vertical=vertical, planform=planform,
            airfoils=(resolve(airfoil, f"{where}airfoil"),),
        )  # fmt: skip
        f = _device  # noqa: E731
        params = dict(
            span=f(span), root_chord=f(root), tip_chord=f(tip), dihedral=f(np.deg2rad(dihedral)),
            sweep=f(np.deg2rad(sweep)), twist=f(np.deg2rad(twist)),
            incidence=f(np.deg2rad(incidence)), origin=f(origin),
        )  # fmt: skip
        _surface_cd0(s, where, src, params)
        return spec, params

    secs = s["sections"]
    if not isinstance(secs, list) or len(secs) < 2:
        raise InputError(
            f"{where}sections",
            secs if not isinstance(secs, list) else len(secs),
            "at least two [[surfaces.sections]]",
            src,
        )
    le, chord, twist, foils = [], [], [], []
    for j, sec in enumerate(secs):
        w = f"{where}sections[{j}]."
        if not isinstance(sec, dict):
            raise InputError(f"{where}sections[{j}]", sec, "a table", src)
        _check_keys(sec, _SECTION_KEYS, w, src)
        le.append(_param(sec, "leading_edge", w, src, "surface", vector=True))
        chord.append(_param(sec, "chord", w, src, "surface"))
        twist.append(np.deg2rad(_param(sec, "twist_deg", w, src, "surface", "twist", 0.0)))
        foils.append(resolve(_string(sec, "airfoil", w, src, airfoil), f"{w}airfoil"))
    le = np.asarray(le)
    n = len(secs)
    check_sections(where, le, mirror, src)
    if mirror:
        start = 1 if abs(le[0, 1]) < 1e-12 else 0
        # Off the centreline the two halves stay apart (each with its root vortex),
        # panelled alike: an even count.
        if start == 0 and panels % 2:
            raise InputError(
                f"{where}panels", panels,
                f"an even number (the first section is at y = {le[0, 1]:g}, off the centreline: "
                "the mirrored halves are separate and get half the panels each)",
                src,
            )  # fmt: skip
        src_idx = list(range(n - 1, start - 1, -1)) + list(range(n))
        flip = [True] * (n - start) + [False] * n
    else:
        src_idx, flip = list(range(n)), [False] * n
    full = le[src_idx] * np.where(np.asarray(flip)[:, None], [1, -1, 1], [1, 1, 1])
    dist = np.linalg.norm(np.diff(full[:, 1:], axis=0), axis=1)
    if np.any(dist <= 1e-9):
        raise InputError(
            f"{where}sections.leading_edge",
            le.tolist(),
            "sections at distinct spanwise (y, z) positions",
            src,
        )
    s_full = np.concatenate([[0.0], np.cumsum(dist)]) / np.sum(dist)
    # The stations are static (part of the compiled structure): rounded, kites whose
    # sections differ only by rounding (0.3 vs 0.30000000000000004) share one program.
    s_full = np.round(s_full, 12)
    spec = SurfaceSpec(
        name=name, kind="explicit", panels=panels, spacing=spacing, mirror=mirror,
        vertical=vertical, airfoils=tuple(foils), section_s=tuple(float(x) for x in s_full),
        section_src=tuple(src_idx), section_flip=tuple(flip), gap=bool(mirror and start == 0),
    )  # fmt: skip
    params = dict(leading_edge=_device(le), chord=_device(chord), twist=_device(twist))
    _surface_cd0(s, where, src, params)
    return spec, params


def _surface_cd0(s: dict, where: str, src: str, params: dict):
    """``cd0``: a section drag coefficient added on the whole surface (skin friction
    or roughness its polar misses); stored only when given."""
    if "cd0" in s:
        params["cd0"] = _device(_number(s, "cd0", where, src, lo=0.0, hi=1.0))


def _parse_trim(data: dict, src: str) -> float | None:
    """``[trim]``: the kite's default trim pitch θ [rad] (``pitch_deg`` in the file), the
    pitch at which :meth:`awevsm.TrimConditions.create` and ``awevsm trim`` trim it
    unless told otherwise; None without the table (θ = 0)."""
    t = data.get("trim")
    if t is None:
        return None
    if not isinstance(t, dict):
        raise InputError("trim", t, "a table", src)
    _check_keys(t, _TRIM_KEYS, "trim.", src)
    if "pitch_deg" not in t:
        return None
    rng = RANGES["trim"]["pitch"]
    return float(
        np.deg2rad(_number(t, "pitch_deg", "trim.", src, lo=np.rad2deg(rng.lo), hi=np.rad2deg(rng.hi)))
    )


def _parse_parasitic(data: dict, params: dict, src: str) -> tuple[ParasiticSpec, ...]:
    """``[[parasitic]]`` items (``awevsm.vsm.parasitic``): ``params[name]`` holds their
    numbers (``cda`` or ``cd`` and ``area``, ``point``, and with a table ``alpha`` [rad]
    and ``factor``)."""
    out = []
    for where, t, name in _named_tables(data.get("parasitic", []), "parasitic", _PARASITIC_KEYS, src):
        if name in params or name in RESERVED_NAMES:
            raise InputError(f"{where}name", name, "a name not used by a surface, item or table", src)
        p = {}
        if "cda" in t:
            if "cd" in t or "area" in t:
                raise InputError(f"{where}cda", t["cda"], "either cda, or cd with area (not both)", src)
            given = "cda"
            p["cda"] = _number(t, "cda", where, src, lo=0.0)
        elif "cd" in t or "area" in t:
            given = "cd"
            p["cd"] = _number(t, "cd", where, src, lo=0.0)
            p["area"] = _number(t, "area", where, src, lo=0.0, lo_open=True)
        else:
            raise InputError(
                f"{where}cda", None, "a drag area C_D·A [m²] ≥ 0, or cd with area (required)", src
            )
        p["point"] = _vector(t, "point", where, src)
        tabulated = "alpha_deg" in t or "factor" in t
        if tabulated:
            a, f = t.get("alpha_deg"), t.get("factor")
            ok = lambda v: (  # noqa: E731
                isinstance(v, list) and len(v) >= 2
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
                and all(math.isfinite(float(x)) for x in v)
            )  # fmt: skip
            if not ok(a):
                raise InputError(f"{where}alpha_deg", a, "two or more finite angles [deg] (with factor)", src)
            a = np.asarray(a, float)
            if np.any(np.diff(a) <= 0) or np.any(np.abs(a) > 180):
                raise InputError(f"{where}alpha_deg", a.tolist(), "increasing angles in [-180, 180] deg", src)
            if not ok(f) or len(f) != len(a):
                raise InputError(f"{where}factor", f, f"{len(a)} finite factors, one per alpha_deg", src)
            f = np.asarray(f, float)
            if np.any(f < 0):
                raise InputError(f"{where}factor", f.tolist(), "factors ≥ 0", src)
            p["alpha"], p["factor"] = np.deg2rad(a), f
        params[name] = {k: _device(v) for k, v in p.items()}
        out.append(ParasiticSpec(name=name, given=given, tabulated=tabulated))
    return tuple(out)


def _named_tables(tables, key: str, allowed: set, src: str):
    """``(where, table, name)`` of each table of an array of tables ``[[key]]``, its keys
    checked and its ``name`` required."""
    if not isinstance(tables, list):
        raise InputError(key, tables, f"an array of [[{key}]] tables", src)
    for i, t in enumerate(tables):
        where = f"{key}[{i}]."
        if not isinstance(t, dict):
            raise InputError(f"{key}[{i}]", t, "a table", src)
        _check_keys(t, allowed, where, src)
        if "name" not in t:
            raise InputError(f"{where}name", None, "a non-empty string (required)", src)
        yield where, t, _string(t, "name", where, src, None)


def _parse_controls(data: dict, specs: list[SurfaceSpec], src: str) -> tuple[ControlSpec, ...]:
    controls = data.get("controls", [])
    by_name = {s.name: s for s in specs}
    out: list[ControlSpec] = []
    for where, c, name in _named_tables(controls, "controls", _CONTROL_KEYS, src):
        if name in (o.name for o in out):
            raise InputError(f"{where}name", name, "a name not used by another control", src)
        if "surface" not in c:
            raise InputError(f"{where}surface", None, f"one of {list(by_name)} (required)", src)
        surface = c["surface"]
        if surface not in by_name:
            raise InputError(f"{where}surface", surface, f"one of {list(by_name)}", src)
        surf = by_name[surface]
        kind = _choice(c, "kind", where, src, CONTROL_KINDS, "symmetric")
        if kind == "antisymmetric" and not surf.mirror:
            raise InputError(f"{where}kind", kind, f'"symmetric" (surface {surface!r} is not mirrored)', src)
        span = c.get("span", [0.0, 1.0])
        if (
            not isinstance(span, list)
            or len(span) != 2
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in span)
            or not (0.0 <= float(span[0]) < float(span[1]) <= 1.0)
        ):
            raise InputError(f"{where}span", span, "[eta0, eta1] with 0 ≤ eta0 < eta1 ≤ 1", src)
        chord_fraction = _number(c, "chord_fraction", where, src, 0.25, 0.0, 1.0, lo_open=True, hi_open=True)
        model = _choice(c, "model", where, src, CONTROL_MODELS, "delta_cl")
        out.append(
            ControlSpec(
                name=name,
                surface=surface,
                kind=kind,
                span=(float(span[0]), float(span[1])),
                chord_fraction=chord_fraction,
                model=model,
            )  # fmt: skip
        )
    return tuple(out)


def _parse_mass_tether(data: dict, params: dict, source: str):
    """``[mass]`` and ``[tether]`` (docs/trim.md): stored as ``params["mass"]`` and
    ``params["tether"]`` (differentiable, overridable as ``mass.mass`` etc.)."""
    for table, keys in (("mass", _MASS_KEYS), ("tether", _TETHER_KEYS)):
        if table not in data:
            continue
        t = data[table]
        if not isinstance(t, dict):
            raise InputError(table, t, "a table", source)
        _check_keys(t, keys, f"{table}.", source)
        if table in params:
            raise InputError(
                f"[{table}]",
                "a surface of that name",
                f"no surface named {table!r} when [{table}] is given",
                source,
            )
        out = {}
        w = f"{table}."
        if table == "mass":
            out["mass"] = _param(t, "mass", w, source, "mass")
            out["cg"] = _param(t, "cg", w, source, "mass", vector=True)
            out["inertia"] = _param(t, "inertia", w, source, "mass", vector=True)
            out["inertia_products"] = _param(
                t, "inertia_products", w, source, "mass", default=(0.0, 0.0, 0.0), vector=True
            )
        else:
            out["attachment"] = _param(t, "attachment", w, source, "tether", vector=True)
            for k in ("length", "EA", "diameter", "mass_per_length", "cd"):
                if k in t:
                    out[k] = _param(t, k, w, source, "tether")
        params[table] = {k: _device(v) for k, v in out.items()}


def _components(tables: list, specs: list[SurfaceSpec], params: dict, src: str) -> list[int]:
    """Component number of each surface (docs/kite-format.md, Components).

    Surfaces with the same ``component`` value (an integer ≥ 0 or a name) form one
    component. A surface without the key joins the surfaces without it whose free ends
    it abuts (an end section of each, root or tip, with the same leading edge, to 1e-6
    of the larger chord), so a wing given in pieces is one lifting body; otherwise it is
    a component of its own, as in AVL.
    """
    labels = []
    for i, t in enumerate(tables):
        v = t.get("component")
        ok = (
            v is None
            or (isinstance(v, int) and not isinstance(v, bool) and v >= 0)
            or (isinstance(v, str) and v)
        )
        if not ok:
            raise InputError(f"surfaces[{i}].component", v, "an integer ≥ 0 or a non-empty name", src)
        labels.append(v)
    n = len(specs)
    group = list(range(n))  # union–find over the surfaces without a component key

    def root(i):
        while group[i] != i:
            i = group[i]
        return i

    ends = [surface_ends(sp, params[sp.name]) for sp in specs]
    for i in range(n):
        for j in range(i + 1, n):
            if labels[i] is None and labels[j] is None and _abut(ends[i], ends[j]):
                group[root(j)] = root(i)
    ids: dict = {}
    out = []
    for i in range(n):
        key = ("given", labels[i]) if labels[i] is not None else ("auto", root(i))
        out.append(ids.setdefault(key, len(ids)))
    return out


def _abut(a, b) -> bool:
    for le_a, c_a in a:
        for le_b, c_b in b:
            tol = 1e-6 * max(c_a, c_b)
            if np.all(np.abs(le_a - le_b) <= tol):
                return True
    return False


def parse_kite(
    data: dict, source: str = "<dict>", base: Path | None = None, airfoils: dict | None = None
) -> Kite:
    """Build a :class:`Kite` from the parsed TOML table.

    ``airfoils`` optionally maps airfoil names used in ``data`` to
    :class:`~awevsm.vsm.polars.AirfoilTable` objects built in Python (e.g. with
    :func:`~awevsm.vsm.polars.flap_table`); they take precedence over shipped polars and
    files.
    """
    _check_keys(data, _TOP_KEYS, "", source)
    surfaces = data.get("surfaces")
    if not isinstance(surfaces, list) or not surfaces:
        raise InputError("surfaces", surfaces, "at least one [[surfaces]] table", source)
    tables: dict = {}
    for key, table in (airfoils or {}).items():
        if table != THIN and not isinstance(table, AirfoilTable):
            raise InputError(f"airfoils[{key!r}]", type(table).__name__, 'an AirfoilTable or "thin"', source)
        tables[key] = table if table == THIN else dataclasses.replace(table, name=key)
    specs, params = [], {}
    for i, s in enumerate(surfaces):
        spec, p = _parse_surface(s, i, source, base, tables)
        if spec.name in params:
            raise InputError(f"surfaces[{i}].name", spec.name, "a name not used by another surface", source)
        specs.append(spec)
        params[spec.name] = p
    comps = _components(surfaces, specs, params, source)
    specs = [dataclasses.replace(sp, component=c) for sp, c in zip(specs, comps, strict=True)]
    ref_in = data.get("reference", {})
    if not isinstance(ref_in, dict):
        raise InputError("reference", ref_in, "a table", source)
    _check_keys(ref_in, _REF_KEYS, "reference.", source)
    ref = {}
    for k in ("area", "span", "chord"):
        if k in ref_in:
            ref[k] = _device(_param(ref_in, k, "reference.", source, "reference"))
    if "point" in ref_in:
        ref["point"] = _device(_param(ref_in, "point", "reference.", source, "reference", vector=True))
    name = data.get("name", Path(source).stem if source != "<dict>" else "kite")
    if not isinstance(name, str):
        raise InputError("name", name, "a string", source)
    controls = _parse_controls(data, specs, source)
    _parse_mass_tether(data, params, source)
    parasitic = _parse_parasitic(data, params, source)
    spec = KiteSpec(
        name=name, surfaces=tuple(specs), controls=controls, parasitic=parasitic,
        trim_pitch=_parse_trim(data, source),
    )  # fmt: skip
    polars = PolarSet.build([tables[a] for a in spec.airfoil_names])
    problems = polar_control_problems(spec, polars)
    if problems:
        c, foil = problems[0]
        raise InputError(
            f"controls[{c}].model", "polar",
            f'"delta_cl", or airfoils with δ-polars (a delta_deg column) on its panels ({foil!r} has none)',
            source,
        )  # fmt: skip
    kite = Kite(params=params, reference=ref, polars=polars, spec=spec, source=source)
    check_geometry(kite, source)
    return kite


def _read_kite_text(p: Path) -> str:
    """The file's text: UTF-8, with or without a byte-order mark (TOML is UTF-8)."""
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise InputError("kite", str(p), f"a readable file ({exc.strerror})") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise InputError(
            "kite", str(p), f"a UTF-8 text file (byte {raw[exc.start]:#04x} on line {line} is not UTF-8)"
        ) from None


def load_kite(kite: str | Path) -> Kite:
    """Load a kite by built-in name (see :func:`builtin_kites`), from a TOML path or from
    an AVL input file (``*.avl``, :mod:`awevsm.io.avl_import`)."""
    text, source, base = None, str(kite), None
    p = Path(kite)
    if p.suffix.lower() == ".avl":
        from awevsm.io.avl_import import load_avl

        return load_avl(p)
    if p.suffix == ".toml" or p.is_file():
        if not p.is_file():
            raise InputError("kite", str(kite), "an existing .toml file or a built-in kite name", None)
        text, base = _read_kite_text(p), p.parent
    else:
        f = resources.files("awevsm.io.data.kites") / f"{kite}.toml"
        if not f.is_file():
            raise InputError("kite", str(kite), f"a .toml path or one of {builtin_kites()}", None)
        text = f.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("TOML", str(exc), "a valid TOML document", source) from None
    return parse_kite(data, source=source, base=base)


_DEG_PARAMS = {
    "alpha_deg": "alpha",
    "dihedral_deg": "dihedral",
    "sweep_deg": "sweep",
    "twist_deg": "twist",
    "incidence_deg": "incidence",
}


_FILE_NAMES = {
    "alpha": "alpha_deg",
    "dihedral": "dihedral_deg",
    "sweep": "sweep_deg",
    "twist": "twist_deg",
    "incidence": "incidence_deg",
}


def _override_target(kite: Kite, key: str):
    """``(surface, parameter, group, shape, degrees)`` of an override key in file units."""
    surf, _, p = key.partition(".")
    deg = p in _DEG_PARAMS
    q = _DEG_PARAMS.get(p, p)
    if surf == "reference":
        return surf, q, "reference", (3,) if q == "point" else (), False
    group = param_group(kite, surf)
    return surf, q, group, tuple(np.shape(kite.params[surf][q])), deg


def apply_overrides(kite: Kite, overrides: list[str]) -> Kite:
    """Apply ``surface.key=value`` overrides given in file units (``*_deg`` in degrees).

    Keys are the kite-file names, e.g. ``wing.dihedral_deg=5``, ``ht.origin=6,0,0.5``
    or ``reference.area=12``. Each value must have the parameter's shape (a comma list
    for a vector, row by row for explicit sections' arrays) and is range-checked as in
    a kite file (:func:`awevsm.checks.check_param`), then applied with
    :meth:`Kite.replace`.
    """
    known = [f"{sn}.{_FILE_NAMES.get(q, q)}" for sn, d in kite.params.items() for q in d]
    known += [f"reference.{q}" for q in sorted(_REF_KEYS)]
    kw = {}
    for item in overrides:
        key, eq, val = item.partition("=")
        key = key.strip()
        if not eq:
            raise InputError("--set", item, "key=value, e.g. wing.dihedral_deg=5")
        if key not in known:
            raise InputError("--set", key, f"one of {known}")
        surf, p, group, shape, deg = _override_target(kite, key)
        try:
            value = np.array([float(x) for x in val.strip("[] ").split(",")], dtype=float)
        except ValueError:
            raise InputError(f"--set {key}", val, "a number or a comma list of numbers") from None
        n = int(np.prod(shape))
        if value.size != n:
            what = "one number" if shape == () else f"{n} comma-separated numbers (shape {shape})"
            raise InputError(f"--set {key}", val, what)
        value = value.reshape(shape)
        value = check_param(f"--set {key}", group, p, value, shape=shape, degrees=deg)
        kw[f"{surf}.{p}"] = np.deg2rad(value) if deg else value
    return kite.replace(**kw)
