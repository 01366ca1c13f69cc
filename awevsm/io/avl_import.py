"""Read an AVL input file as a kite (``load_kite("plane.avl")``, ``awevsm import-avl``).

The file is Drela & Youngren's AVL geometry format (``avl_doc.txt``): a header (title,
Mach, ``IYsym IZsym Zsym``, ``Sref Cref Bref``, ``Xref Yref Zref``, optional ``CDp``),
then ``SURFACE`` and ``BODY`` blocks. Lines starting with ``#`` or ``!`` are comments;
keywords are matched on their first four characters, case-insensitive; a numeric line is
read up to its first non-number (trailing words are comments, as in AVL); commas
separate numbers too.

Each AVL ``SURFACE`` becomes one explicit awevsm surface (``[[surfaces.sections]]``),
the exception being a ``YDUPLICATE`` surface that cannot be an awevsm mirrored surface
(its duplicate plane is not y = 0, or its root is off that plane): it becomes two
surfaces, the given half and its image (``<name>_left``, sections reversed so that both
halves keep the same lift direction). Sections, in AVL's order:

* ``Xle Yle Zle`` = ``SCALE``·(given) + ``TRANSLATE``, chord = ``Xscale``·chord;
  ``twist_deg`` = ``Ainc`` + ``ANGLE`` (both rotate the section about its leading edge,
  nose up > 0, as awevsm's twist);
* panels: ``Nspan`` of the ``SURFACE`` line, otherwise the sum of the sections'
  ``Nspan`` (each counts the strips up to the next section), doubled for a mirrored
  surface (awevsm counts panels tip to tip); spacing ``"cosine"`` when |Sspace| rounds
  to 1 or 2, else ``"linear"`` — and, when every section carries ``Nspan 1`` (the
  sections are the strip edges, as ``export-avl`` writes them), the spacing whose panel
  edges fall on the sections;
* a surface whose sections run more in z than in y is ``vertical`` (a fin);
* ``COMPONENT``/``INDEX`` → ``component`` (default: the surface's number, as AVL's
  ``LSCOMP(ISURF) = ISURF``, YDUPLICATE images counted as AVL counts them); the image half of a split surface keeps its component.

Airfoils. AVL uses only the camber line of ``NACA``, ``AFILE`` and ``AIRFOIL``
sections; its lift curve is thin-airfoil theory scaled by ``CLAF``. The importer gives
the section the same: a flat camber line and ``CLAF = 1`` are ``"thin"``; otherwise a
polar (:class:`~awevsm.vsm.polars.AirfoilTable`, the project's CSV format when written by
``import-avl``) with thin-airfoil theory of that camber line,

    c_l = 2π·CLAF·(α − α_L0),   α_L0 = (1/π)∫₀^π (dz/dx)(1 − cos θ) dθ,
    c_m,c/4 = (π/4)(A₂ − A₁),   A_n = (2/π)∫₀^π (dz/dx) cos nθ dθ,   c_d = 0,

with x = (1 − cos θ)/2. An ``AFILE`` that cannot be read is a flat plate, with a warning
(AVL does the same). A viscous polar (``airfoil = "naca2412"``, an XFOIL file) can be put
in the kite file by hand afterwards.

Controls. Consecutive sections carrying a ``CONTROL`` of one name become one awevsm
``[[controls]]`` entry on that surface: ``span`` from the first to the last such
section (fraction of the surface's arc length from the root), ``chord_fraction =
1 − Xhinge`` (0.99 for an all-moving surface, ``Xhinge`` 0), ``kind = "antisymmetric"``
for ``SgnDup`` −1, ``model = "delta_cl"``. AVL's gain and deflection unit (degrees) are
written as a comment: awevsm's input is the ΔC_L, about ``2πτ·gain·δ_deg·π/180``.
A name used on several surfaces gets the surface name appended. Leading-edge devices
(``Xhinge`` < 0) are skipped.

Skipped with a :func:`warnings.warn` that names the line: ``BODY`` blocks, ``NOWAKE``,
``NOLOAD``, ``NOALBE``, ``CDCL``, ``DESIGN``, ``IZsym`` ≠ 0, Mach ≠ 0 (awevsm is
incompressible) and a non-zero ``CDp`` (profile drag belongs in the polars). A line
that cannot be read is an :class:`~awevsm.errors.InputError` naming its line number.
"""

from __future__ import annotations

import dataclasses
import math
import re
import warnings
from pathlib import Path

import numpy as np

from awevsm.errors import InputError

__all__ = [
    "AvlFile", "read_avl", "kite_data", "load_avl", "kite_toml", "import_avl", "thin_airfoil_coefficients",
]  # fmt: skip

_NUM = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?$")
_TOL = 1e-9


# ------------------------------------------------------------------------ the file


@dataclasses.dataclass
class Section:
    line: int
    le: np.ndarray  # (3,) as given (before SCALE/TRANSLATE)
    chord: float
    ainc: float  # deg
    nspan: int | None = None
    sspace: float | None = None
    camber: tuple | None = None  # (x, z) camber line, x in [0, 1]; None: flat
    airfoil_note: str = ""
    claf: float = 1.0
    controls: list = dataclasses.field(default_factory=list)  # (name, gain, xhinge, sgndup, line)


@dataclasses.dataclass
class Surface:
    line: int
    name: str
    nchord: int
    cspace: float
    nspan: int | None
    sspace: float | None
    component: int | None = None
    ydup: float | None = None
    scale: np.ndarray = dataclasses.field(default_factory=lambda: np.ones(3))
    translate: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    angle: float = 0.0
    sections: list = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class AvlFile:
    """An AVL file as read (AVL's units and degrees, nothing converted)."""

    path: str
    title: str
    mach: float
    iysym: int
    izsym: int
    zsym: float
    sref: float
    cref: float
    bref: float
    xref: np.ndarray
    cdp: float
    surfaces: list


class _Lines:
    """Non-comment lines with their 1-based line numbers."""

    def __init__(self, text: str, source: str):
        self.items = []
        for n, raw in enumerate(text.splitlines(), 1):
            s = raw.strip()
            if s and s[0] not in "#!":
                self.items.append((n, s))
        self.i = 0
        self.source = source

    def peek(self):
        return self.items[self.i] if self.i < len(self.items) else (None, None)

    def next(self, what: str):
        if self.i >= len(self.items):
            last = self.items[-1][0] if self.items else 0
            raise InputError(f"line {last + 1}", "end of file", what, self.source)
        self.i += 1
        return self.items[self.i - 1]

    def numbers(self, what: str, need: int, most: int | None = None, line=None):
        n, s = line if line is not None else self.next(what)
        vals = _leading_numbers(s)
        if len(vals) < need:
            raise InputError(f"line {n}", s, what, self.source)
        return n, vals[: most or len(vals)]


def _leading_numbers(s: str) -> list[float]:
    out = []
    for tok in s.replace(",", " ").split():
        if not _NUM.match(tok):
            break
        out.append(float(tok.replace("d", "e").replace("D", "e")))
    return out


def _kw(s: str) -> str:
    return s.split()[0][:4].upper()


_SURFACE_KW = {"COMP", "INDE", "YDUP", "SCAL", "TRAN", "ANGL", "NOWA", "NOAL", "NOLO", "SECT", "CDCL", "HING"}
_SECTION_KW = {"NACA", "AFIL", "AIRF", "CONT", "CLAF", "CDCL", "DESI"}


def _warn(source: str, line: int, msg: str):
    warnings.warn(f"{source}: line {line}: {msg}", stacklevel=4)


def read_avl(path) -> AvlFile:
    """Parse the AVL file at ``path`` (see the module docstring). Geometry is as given:
    ``SCALE``/``TRANSLATE``/``ANGLE`` are stored per surface, applied by :func:`kite_data`."""
    path = Path(path)
    if not path.is_file():
        raise InputError("FILE.avl", str(path), "an existing AVL file")
    try:
        text = path.read_text(errors="replace")
    except OSError as exc:
        raise InputError("FILE.avl", str(path), f"a readable file ({exc.strerror})") from None
    src = str(path)
    L = _Lines(text, src)
    _, title = L.next("a title line")
    _, (mach,) = L.numbers("Mach (a number)", 1, 1)
    n, v = L.numbers("IYsym IZsym Zsym (three numbers)", 3, 3)
    iysym, izsym, zsym = int(v[0]), int(v[1]), v[2]
    n, (sref, cref, bref) = L.numbers("Sref Cref Bref (three numbers)", 3, 3)
    for k, val in (("Sref", sref), ("Cref", cref), ("Bref", bref)):
        if not val > 0:
            raise InputError(f"line {n} ({k})", val, "a number > 0", src)
    _, xref = L.numbers("Xref Yref Zref (three numbers)", 3, 3)
    cdp = 0.0
    n, s = L.peek()
    if s is not None and _leading_numbers(s):
        _, (cdp,) = L.numbers("CDp", 1, 1)
        if cdp != 0.0:
            _warn(src, n, f"CDp = {cdp:g} not imported (profile drag belongs in the polars)")
    if mach != 0.0:
        _warn(src, 2, f"Mach {mach:g} ignored: awevsm is incompressible (Mach 0)")
    if izsym != 0:
        _warn(src, n, f"IZsym = {izsym} (ground/ceiling image) not modelled")
    if iysym not in (0, 1):
        raise InputError("IYsym", iysym, "0 or 1 (antisymmetric flow, −1, is not modelled)", src)

    surfaces: list[Surface] = []
    base = path.parent
    while True:
        n, s = L.peek()
        if s is None:
            break
        kw = _kw(s)
        if kw == "SURF":
            L.next("SURFACE")
            # AVL numbers a YDUPLICATE image as a surface of its own (SDUPL): a
            # surface's default component is that number.
            number = 1 + sum(1 if sf.ydup is None else 2 for sf in surfaces)
            surfaces.append(_read_surface(L, n, base, number))
        elif kw == "BODY":
            L.next("BODY")
            _warn(src, n, "BODY skipped: awevsm models lifting surfaces only")
            L.next("a body name")
            L.numbers("Nbody Bspace", 1)
            while True:
                n2, s2 = L.peek()
                if s2 is None or _kw(s2) in ("SURF", "BODY"):
                    break
                L.next("")
                if _kw(s2) in ("TRAN", "SCAL", "BFIL", "YDUP"):
                    L.next(f"the data line of {s2.split()[0]}")
        else:
            raise InputError(f"line {n}", s, "SURFACE or BODY", src)
    if not surfaces:
        raise InputError("FILE.avl", src, "at least one SURFACE", src)
    if iysym == 1:
        for sf in surfaces:
            if sf.ydup is None:
                sf.ydup = 0.0
    return AvlFile(
        src, title, mach, iysym, izsym, zsym, sref, cref, bref, np.asarray(xref, float), cdp, surfaces
    )


def _read_surface(L: _Lines, line: int, base: Path, number: int) -> Surface:
    src = L.source
    _, name = L.next("a surface name")
    n, v = L.numbers("Nchord Cspace [Nspan Sspace]", 2)
    nspan = int(v[2]) if len(v) >= 3 else None
    sf = Surface(line, name.strip(), int(v[0]), v[1], nspan, v[3] if len(v) >= 4 else None)
    if sf.nchord < 1 or (nspan is not None and nspan < 1):
        raise InputError(f"line {n}", v, "Nchord ≥ 1 and Nspan ≥ 1", src)
    while True:
        n, s = L.peek()
        if s is None or _kw(s) in ("SURF", "BODY"):
            break
        kw = _kw(s)
        L.next("")
        if kw in ("COMP", "INDE"):
            _, (c,) = L.numbers("a component number", 1, 1)
            sf.component = int(c)
        elif kw == "YDUP":
            _, (sf.ydup,) = L.numbers("Ydupl (a number)", 1, 1)
        elif kw == "SCAL":
            _, vv = L.numbers("Xscale Yscale Zscale", 3, 3)
            sf.scale = np.asarray(vv)
        elif kw == "TRAN":
            _, vv = L.numbers("dX dY dZ", 3, 3)
            sf.translate = np.asarray(vv)
        elif kw == "ANGL":
            _, (sf.angle,) = L.numbers("dAinc (a number, degrees)", 1, 1)
        elif kw in ("NOWA", "NOAL", "NOLO"):
            _warn(src, n, f"{s.split()[0]} on surface {sf.name!r} not modelled (ignored)")
        elif kw == "CDCL":
            _skip_cdcl(L, src, n)
        elif kw == "HING":
            L.next("the data line of HINGE")
            _warn(src, n, "HINGE not imported")
        elif kw == "SECT":
            n_data, vv = L.numbers("Xle Yle Zle Chord Ainc [Nspan Sspace]", 5)
            sec = Section(
                n, np.asarray(vv[:3]), vv[3], vv[4],
                int(vv[5]) if len(vv) >= 6 else None, vv[6] if len(vv) >= 7 else None,
            )  # fmt: skip
            if not sec.chord > 0:
                raise InputError(f"line {n_data} (Chord)", sec.chord, "a chord > 0", src)
            sf.sections.append(sec)
        elif kw in _SECTION_KW:
            if not sf.sections:
                raise InputError(f"line {n}", s, "SECTION before section keywords", src)
            _read_section_keyword(L, kw, n, s, sf.sections[-1], base)
        else:
            raise InputError(f"line {n}", s, "an AVL surface or section keyword", src)
    if len(sf.sections) < 2:
        raise InputError(f"line {line}", sf.name, "a SURFACE with at least two SECTIONs", src)
    if sf.component is None:
        sf.component = number
    return sf


def _skip_cdcl(L: _Lines, src: str, n: int):
    """CDCL (a surface's or a section's profile-drag polar): read and skipped."""
    L.numbers("CL1 CD1 CL2 CD2 CL3 CD3", 6)
    _warn(src, n, "CDCL (profile drag polar) not imported: put drag in the polars")


def _read_section_keyword(L: _Lines, kw: str, n: int, s: str, sec: Section, base: Path):
    src = L.source
    if kw == "NACA":
        n2, s2 = L.next("the four NACA digits")
        d = s2.split()[0]
        if not re.fullmatch(r"\d{4}", d):
            raise InputError(f"line {n2}", s2, "four NACA digits, e.g. 2412", src)
        m, p = int(d[0]) / 100.0, int(d[1]) / 10.0
        sec.camber = _naca4_camber(m, p) if m > 0 and p > 0 else None
        sec.airfoil_note = f"NACA {d}"
    elif kw == "AFIL":
        n2, s2 = L.next("an airfoil file name")
        # As AVL: the name in double quotes (it may hold blanks), else up to the first blank.
        name = s2.split('"')[1] if s2.count('"') >= 2 else s2.split()[0]
        f = Path(name)
        f = f if f.is_absolute() else base / f
        sec.airfoil_note = f"AFILE {name}"
        try:
            sec.camber = _camber_from_coordinates(_read_coordinates(f.read_text().splitlines()))
        except (OSError, ValueError) as exc:
            _warn(src, n2, f"airfoil file {name!r} not read ({exc}): flat plate, as AVL")
            sec.camber = None
    elif kw == "AIRF":
        rows = []
        while True:
            n2, s2 = L.peek()
            vals = _leading_numbers(s2) if s2 is not None else []
            if len(vals) < 2:
                break
            L.next("")
            rows.append(vals[:2])
        try:
            sec.camber = _camber_from_coordinates(np.asarray(rows, float))
        except ValueError as exc:
            raise InputError(f"line {n}", s, f"AIRFOIL followed by x y coordinates ({exc})", src) from None
        sec.airfoil_note = "AIRFOIL (inline coordinates)"
    elif kw == "CLAF":
        _, (sec.claf,) = L.numbers("CLaf (a number)", 1, 1)
        if not sec.claf > 0:
            raise InputError(f"line {n + 1} (CLAF)", sec.claf, "a number > 0", src)
    elif kw == "CDCL":
        _skip_cdcl(L, src, n)
    elif kw == "DESI":
        L.next("the data line of DESIGN")
        _warn(src, n, "DESIGN variable not imported")
    elif kw == "CONT":
        n2, s2 = L.next("name gain Xhinge XYZhvec SgnDup")
        parts = s2.split()
        vals = _leading_numbers(" ".join(parts[1:])) if len(parts) > 1 else []
        if len(vals) < 2:
            raise InputError(f"line {n2}", s2, "CONTROL data: name gain Xhinge XYZhvec SgnDup", src)
        sgndup = vals[5] if len(vals) >= 6 else 1.0
        sec.controls.append((parts[0], vals[0], vals[1], sgndup, n2))


def _read_coordinates(lines: list[str]) -> np.ndarray:
    rows = [v[:2] for v in (_leading_numbers(s) for s in lines) if len(v) >= 2]
    return np.asarray(rows, float)


# ---------------------------------------------------------------- thin-airfoil polar


def _naca4_camber(m: float, p: float, n: int = 401):
    x = 0.5 * (1 - np.cos(np.linspace(0, np.pi, n)))
    z = np.where(x < p, m / p**2 * (2 * p * x - x**2), m / (1 - p) ** 2 * ((1 - 2 * p) + 2 * p * x - x**2))
    return x, z


def _camber_from_coordinates(xy: np.ndarray):
    """Camber line of an airfoil given as x y points (Selig order: TE → upper → LE →
    lower → TE, or Lednicer's two halves); None if it is flat."""
    if xy.ndim != 2 or xy.shape[0] < 5:
        raise ValueError("fewer than 5 coordinate points")
    x = xy[:, 0]
    i = int(np.argmin(x))
    x0, c = x[i], np.max(x) - x[i]
    if not c > 0:
        raise ValueError("zero chord")
    up, lo = xy[: i + 1][::-1], xy[i:]
    xs = 0.5 * (1 - np.cos(np.linspace(0, np.pi, 201)))

    def along(h):
        h = h[np.argsort(h[:, 0], kind="stable")]
        return np.interp(xs, (h[:, 0] - x0) / c, h[:, 1] / c)

    camber = 0.5 * (along(up) + along(lo))
    camber -= camber[0] + (camber[-1] - camber[0]) * xs  # chord line from LE to TE
    if np.max(np.abs(camber)) < 1e-6:
        return None
    return xs, camber


def thin_airfoil_coefficients(camber) -> tuple[float, float]:
    """(α_L0 [rad], c_m,c/4) of thin-airfoil theory for a camber line (x, z), x ∈ [0, 1]."""
    if camber is None:
        return 0.0, 0.0
    x, z = (np.asarray(v, float) for v in camber)
    th = np.linspace(0.0, np.pi, 2001)
    xt = 0.5 * (1 - np.cos(th))
    slope = np.interp(xt, 0.5 * (x[1:] + x[:-1]), np.diff(z) / np.diff(x))
    a_l0 = np.trapezoid(slope * (1 - np.cos(th)), th) / np.pi
    A1 = 2 / np.pi * np.trapezoid(slope * np.cos(th), th)
    A2 = 2 / np.pi * np.trapezoid(slope * np.cos(2 * th), th)
    return float(a_l0), float(np.pi / 4 * (A2 - A1))


def _polar_csv(name: str, note: str, a_l0: float, cm: float, claf: float) -> str:
    alpha = np.arange(-30.0, 30.0 + 1e-9, 1.0)
    cl = 2 * np.pi * claf * (np.deg2rad(alpha) - a_l0)
    rows = "\n".join(f"{a:.1f},{c:.10g},0.0,{cm:.10g}" for a, c in zip(alpha, cl, strict=True))
    return (
        f"# airfoil: {name} (thin-airfoil theory of the camber line of {note})\n"
        f"# tool: awevsm import-avl; alpha_L0 = {math.degrees(a_l0):.6g} deg, cm_c/4 = {cm:.6g}, "
        f"CLAF = {claf:g}\n# Re: inviscid\nalpha_deg,cl,cd,cm\n{rows}\n"
    )


# -------------------------------------------------------------------- to a kite


def _cosine_edges(n: int, mirrored_half: bool) -> np.ndarray:
    """awevsm's cosine panel edges on [0, 1] of a half (mirrored) or whole surface."""
    k = np.arange(n + 1)
    return np.sin(0.5 * np.pi * k / n) if mirrored_half else 0.5 * (1 - np.cos(np.pi * k / n))


def _arc(le: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(np.diff(le[:, 1:], axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(d)])
    return s / s[-1] if s[-1] > 0 else s


def _spacing(
    sf: Surface, secs: list[Section], s_half: np.ndarray, mirrored: bool, source: str
) -> tuple[int, str]:
    """(panels per half, spacing) of a surface (see the module docstring)."""
    if sf.nspan is not None:
        n, sp = sf.nspan, sf.sspace if sf.sspace is not None else 1.0
    else:
        counts = [sec.nspan for sec in sf.sections[:-1]]  # file order: Nspan runs to the next
        if any(c is None for c in counts):
            raise InputError(
                f"line {sf.line}",
                sf.name,
                "Nspan on the SURFACE line or on every SECTION but the last",
                source,
            )
        n = int(sum(counts))
        sp = sf.sections[0].sspace if sf.sections[0].sspace is not None else 1.0
        if all(c == 1 for c in counts) and len(counts) >= 2:
            if np.allclose(s_half, _cosine_edges(n, mirrored), atol=1e-6):
                return n, "cosine"
            if np.allclose(s_half, np.linspace(0, 1, n + 1), atol=1e-6):
                return n, "linear"
    return n, "cosine" if round(abs(sp)) in (1, 2) else "linear"


def kite_data(avl: AvlFile) -> tuple[dict, dict, dict]:
    """The kite table (as :func:`~awevsm.io.kitefile.parse_kite` takes it), the polar CSV
    texts it refers to (file name → text) and per-surface notes (name → comment lines)."""
    used_names: dict[str, int] = {}
    polars: dict[str, str] = {}
    notes: dict[str, list[str]] = {}
    surfaces, controls = [], []
    control_names: dict[str, int] = {}
    for sf in avl.surfaces:
        secs = list(sf.sections)
        le = np.array([sf.scale * s.le + sf.translate for s in secs])
        chord = np.array([sf.scale[0] * s.chord for s in secs])
        twist = np.array([s.ainc + sf.angle for s in secs])
        for s, t in zip(secs, twist, strict=True):
            if not -30.0 <= t <= 30.0:
                raise InputError(
                    f"line {s.line} (Ainc + ANGLE)", float(t), "an incidence in [-30, 30] deg", avl.path
                )
        foils = [_airfoil(s, polars) for s in secs]
        halves = []
        if sf.ydup is None:
            halves.append((sf.name, le, chord, twist, foils, secs, False, ""))
        else:
            y = le[:, 1] - sf.ydup
            if np.all(y <= _TOL) and np.any(y < -_TOL):
                le, y = le * [1, -1, 1] + [0, 2 * sf.ydup, 0], -y  # the given half on the left: use its image
            order = np.argsort(y, kind="stable")
            mirrorable = (
                abs(sf.ydup) <= _TOL and abs(y[order[0]]) <= 1e-9 and np.all(np.diff(y[order]) > 1e-9)
            )
            if mirrorable:
                o = list(order)
                halves.append(
                    (
                        sf.name,
                        le[o],
                        chord[o],
                        twist[o],
                        [foils[i] for i in o],
                        [secs[i] for i in o],
                        True,
                        "",
                    )
                )
            else:
                img = le * [1, -1, 1] + [0, 2 * sf.ydup, 0]
                halves.append((sf.name, le, chord, twist, foils, secs, False, ""))
                halves.append(
                    (
                        f"{sf.name}_left",
                        img[::-1],
                        chord[::-1],
                        twist[::-1],
                        foils[::-1],
                        secs[::-1],
                        False,
                        sf.name,
                    )
                )
        for name, le_h, ch_h, tw_h, fo_h, sec_h, mirror, image_of in halves:
            base = re.sub(r"\s+", "_", name.strip()) or "surface"
            k = used_names.get(base, 0)
            used_names[base] = k + 1
            sname = base if k == 0 else f"{base}_{k + 1}"
            s_arc = _arc(le_h)
            n, spacing = _spacing(sf, sec_h, s_arc, mirror, avl.path)
            if n < 1 or 2 * n > 2000:
                raise InputError(
                    f"line {sf.line} (Nspan)", n, "a panel count in [1, 1000] per half", avl.path
                )
            dyz = np.abs(le_h[-1, 1:] - le_h[0, 1:])
            vertical = (not mirror) and dyz[1] > dyz[0]
            surf = {
                "name": sname,
                "panels": 2 * n if mirror else n,
                "spacing": spacing,
                "mirror": bool(mirror),
                "vertical": bool(vertical),
                "component": int(sf.component),
                "sections": [
                    {"leading_edge": [float(v) for v in le_h[j]], "chord": float(ch_h[j]),
                     "twist_deg": float(tw_h[j]), "airfoil": fo_h[j]}
                    for j in range(len(sec_h))
                ],
            }  # fmt: skip
            surfaces.append(surf)
            notes[sname] = [f"AVL SURFACE {sf.name!r} (line {sf.line}), Nchord {sf.nchord}"] + (
                [f"mirror image of {image_of!r} about y = {sf.ydup:g} (YDUPLICATE)"] if image_of else []
            )
            notes[sname] += sorted({f"{s.airfoil_note}" for s in sec_h if s.airfoil_note})
            controls += _controls(
                sname, sec_h, s_arc, mirror, control_names, avl.path, bool(image_of), sf.ydup is not None
            )
    data = {
        "name": Path(avl.path).stem,
        "description": f"{avl.title.strip()} (imported from {Path(avl.path).name})",
        "reference": {
            "area": float(avl.sref), "chord": float(avl.cref), "span": float(avl.bref),
            "point": [float(v) for v in avl.xref],
        },
        "surfaces": surfaces,
    }  # fmt: skip
    if controls:
        data["controls"] = controls
    return data, polars, notes


def _airfoil(sec: Section, polars: dict) -> str:
    a_l0, cm = thin_airfoil_coefficients(sec.camber)
    if sec.camber is None and abs(sec.claf - 1.0) <= 1e-12:
        return "thin"
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", sec.airfoil_note.split()[-1] if sec.airfoil_note else "flat")
    stem = re.sub(r"\.dat$", "", stem, flags=re.IGNORECASE)
    if sec.airfoil_note.startswith("NACA"):
        stem = "naca" + stem
    name = f"{stem}_thin" + (f"_claf{sec.claf:g}" if sec.claf != 1.0 else "")
    polars.setdefault(f"{name}.csv", _polar_csv(name, sec.airfoil_note or "a flat plate", a_l0, cm, sec.claf))
    return f"{name}.csv"


def _controls(sname, secs, s_arc, mirror, used: dict, source, is_image, duplicated) -> list[dict]:
    """The [[controls]] entries of one awevsm surface (see the module docstring)."""
    by_name: dict[str, list] = {}
    for j, sec in enumerate(secs):
        for name, gain, xh, sgn, line in sec.controls:
            by_name.setdefault(name, []).append((j, gain, xh, sgn, line))
    out = []
    for name, hits in by_name.items():
        idx = [h[0] for h in hits]
        line = hits[0][4]
        if len(idx) < 2:
            _warn(source, line, f"control {name!r} on one section only of {sname!r}: no span, skipped")
            continue
        if idx != list(range(idx[0], idx[-1] + 1)):
            _warn(
                source,
                line,
                f"control {name!r} on non-consecutive sections of {sname!r}: its whole range is used",
            )
        xh = hits[0][2]
        if xh < 0:
            _warn(source, line, f"control {name!r}: leading-edge device (Xhinge {xh:g} < 0) skipped")
            continue
        s0, s1 = sorted((float(s_arc[idx[0]]), float(s_arc[idx[-1]])))
        antisym = hits[0][3] < 0
        if antisym and not mirror:
            antisym = False
        if hits[0][3] < 0 and duplicated and not mirror:
            _warn(
                source, line,
                f"control {name!r} (SgnDup −1) on {sname!r}, which is not one mirrored awevsm surface: "
                "imported as symmetric" + ("; its input acts with the opposite sign to AVL's duplicate" if is_image else ""),
            )  # fmt: skip
        cname = name if name not in used else f"{name}_{sname}"
        if name in used:
            _warn(source, line, f"control {name!r} also on another surface: imported as {cname!r}")
        used.setdefault(name, 0)
        used[name] += 1
        cf = 1.0 - xh if xh > 0 else 0.99
        out.append(
            {
                "name": cname, "surface": sname, "kind": "antisymmetric" if antisym else "symmetric",
                "span": [max(0.0, s0), min(1.0, s1)], "chord_fraction": float(min(max(cf, 0.01), 0.99)),
                "model": "delta_cl", "_avl": f"AVL CONTROL {name} (line {line}): gain {hits[0][1]:g}, "
                f"Xhinge {xh:g}, SgnDup {hits[0][3]:g}; AVL's variable is δ [deg]",
            }
        )  # fmt: skip
    return out


def _strip_private(data: dict) -> dict:
    out = dict(data)
    if "controls" in out:
        out["controls"] = [{k: v for k, v in c.items() if not k.startswith("_")} for c in out["controls"]]
    return out


def load_avl(path):
    """The :class:`~awevsm.vsm.geometry.Kite` of an AVL file (warnings for what is skipped)."""
    from awevsm.io.kitefile import parse_kite
    from awevsm.vsm.polars import read_polar_csv

    avl = read_avl(path)
    data, polars, _ = kite_data(avl)
    tables = {name: read_polar_csv(text, name=name) for name, text in polars.items()}
    return parse_kite(_strip_private(data), source=str(path), base=Path(path).parent, airfoils=tables)


# ------------------------------------------------------------------ the TOML file


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _toml_num(x: float) -> str:
    r = repr(float(x))
    return r if ("." in r or "e" in r or "inf" in r or "nan" in r) else r + ".0"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return _toml_num(v)
    if isinstance(v, str):
        return _toml_str(v)
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def kite_toml(avl: AvlFile, polar_dir: str = "") -> tuple[str, dict]:
    """The kite file text of ``avl`` and its polar files (relative path → CSV text)."""
    data, polars, notes = kite_data(avl)
    pref = f"{polar_dir}/" if polar_dir else ""
    lines = [
        f"# Imported by awevsm import-avl from {Path(avl.path).name} (AVL: {avl.title.strip()}).",
        "# Edit freely; docs/kite-format.md describes the keys. Sections are AVL's, after SCALE,",
        "# TRANSLATE and ANGLE. Cambered sections use thin-airfoil polars of their camber line",
        '# (what AVL uses); replace them with viscous polars (e.g. airfoil = "naca2412") if wanted.',
        f"name = {_toml_str(data['name'])}",
        f"description = {_toml_str(data['description'])}",
        "",
        "[reference]                       # AVL's Sref, Cref, Bref, Xref Yref Zref",
    ]
    for k in ("area", "chord", "span", "point"):
        lines.append(f"{k} = {_toml_value(data['reference'][k])}")
    for surf in data["surfaces"]:
        lines += [""] + [f"# {t}" for t in notes[surf["name"]]] + ["[[surfaces]]"]
        for k in ("name", "panels", "spacing", "mirror", "vertical", "component"):
            lines.append(f"{k} = {_toml_value(surf[k])}")
        for sec in surf["sections"]:
            foil = sec["airfoil"] if sec["airfoil"] == "thin" else pref + sec["airfoil"]
            lines += [
                "[[surfaces.sections]]",
                f"leading_edge = {_toml_value(sec['leading_edge'])}",
                f"chord = {_toml_num(sec['chord'])}",
                f"twist_deg = {_toml_num(sec['twist_deg'])}",
                f"airfoil = {_toml_str(foil)}",
            ]
    for c in data.get("controls", []):
        lines += ["", f"# {c['_avl']}", "[[controls]]"]
        for k in ("name", "surface", "kind", "span", "chord_fraction", "model"):
            lines.append(f"{k} = {_toml_value(c[k])}")
    return "\n".join(lines) + "\n", {pref + k: v for k, v in polars.items()}


def import_avl(path, out=None, force: bool = False) -> tuple[Path, list[Path]]:
    """Write the kite file of the AVL file ``path`` to ``out`` (default: same folder and
    stem, ``.toml``) and its polar CSV files to ``<out stem>_polars/``. Existing files
    are an :class:`InputError` unless ``force``. Returns (kite file, polar files)."""
    avl = read_avl(path)
    out = Path(out) if out is not None else Path(path).with_suffix(".toml")
    if out.suffix != ".toml":
        raise InputError("--out", str(out), "a path ending in .toml")
    pdir = f"{out.stem}_polars"
    text, polars = kite_toml(avl, pdir)
    targets = [out] + [out.parent / rel for rel in polars]
    if Path(path).resolve() in [t.resolve() for t in targets]:
        raise InputError("--out", str(out), "a path other than the AVL file")
    for t in targets:
        if t.exists() and (t.is_dir() or not force):
            raise InputError("--out", str(t), "a file that does not exist yet (use --force to overwrite)")
    # Check the kite loads before writing anything.
    import tomllib

    from awevsm.io.kitefile import parse_kite
    from awevsm.vsm.polars import read_polar_csv

    tables = {Path(rel).as_posix(): read_polar_csv(t, name=Path(rel).as_posix()) for rel, t in polars.items()}
    parse_kite(tomllib.loads(text), source=str(out), base=out.parent, airfoils=tables)
    try:
        if polars:
            (out.parent / pdir).mkdir(parents=True, exist_ok=True)
        for rel, t in polars.items():
            (out.parent / rel).write_text(t)
        out.write_text(text)
    except OSError as exc:
        raise InputError("--out", str(out), f"a writable path ({exc.strerror})") from None
    return out, [out.parent / rel for rel in polars]
