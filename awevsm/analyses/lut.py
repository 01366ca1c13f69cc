"""Aerodynamic look-up tables: build, write (CSV, YAML), read back, interpolate.

A :class:`Table` holds the whole-kite coefficients on a rectangular grid of α, β and
any number of control inputs, solved with :func:`awevsm.sweep` (α is the first axis,
so ``warm_start`` continues along α). Angles are in **degrees** in tables and files,
as in MegAWES; a control's axis is its input in table units: degrees for a
``model = "polar"`` control (key ``delta_<name>_deg``), the ΔC_L itself for a
``model = "delta_cl"`` control (key ``delta_<name>``).

Files (write by :meth:`Table.write`, read by :func:`read_table`; the format follows the
suffix):

* ``.csv``: one row per grid point, columns ``alpha_deg, beta_deg, <control axes>,
  CL, CD, CY, Cl, Cm, Cn, CDi_ff, converged, residual``; α varies fastest, then β,
  then the controls in order. Comment lines (``#``) above the header hold the
  conditions (kite, model, airspeed …).
* ``.yaml`` / ``.yml``: the layout of MegAWES' ``Lib/MegAWESkite.yaml`` ``aero`` block
  (docs/scale.md): under ``aero:``, every axis and every coefficient is a list of rows
  written ``- [v0, v1, …]``; an axis is one row, a coefficient has one row per
  combination of the other axes (β slowest … last control fastest), each row running
  over α. With one β and no controls this is exactly MegAWES' 1 × n_α layout.
  ``axes`` and ``shape`` say how to reshape. Written by hand (no YAML library
  needed); any YAML reader loads it.

Values are written with ``repr`` (shortest round-trip form), so reading a file back
gives the same float64 numbers; :meth:`Table.interpolate` is multilinear and returns
the stored value exactly at grid points.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from awevsm.analyses.sweep import sweep
from awevsm.errors import InputError
from awevsm.io.outputs import write_atomic
from awevsm.vsm.circulation import SolverOptions
from awevsm.vsm.geometry import Kite
from awevsm.vsm.state import State

__all__ = ["Table", "COEFFICIENTS", "build_table", "read_table", "control_axis_name"]

#: Coefficients stored in a table, in file order.
COEFFICIENTS = ("CL", "CD", "CY", "Cl", "Cm", "Cn", "CDi_ff")
_STATUS = ("converged", "residual")
_META_KEYS = ("kite", "model", "filaments", "wake", "airspeed", "rho", "rates", "awevsm")


def control_axis_name(kite: Kite, name: str) -> str:
    """Table axis key of control ``name``: ``delta_<name>_deg`` (polar) or ``delta_<name>``."""
    ctl = {c.name: c for c in kite.spec.controls}[name]
    return f"delta_{name}_deg" if ctl.model == "polar" else f"delta_{name}"


@dataclasses.dataclass
class Table:
    """Coefficients on a grid. ``axes`` maps axis key → 1-D values (in order:
    ``alpha_deg``, ``beta_deg``, then controls); ``data`` maps ``CL`` … ``CDi_ff``,
    ``converged`` (1/0) and ``residual`` → arrays of shape :attr:`shape`; ``meta`` holds
    the conditions (kite, model, airspeed [m/s], rho [kg/m³], rates …)."""

    axes: dict[str, np.ndarray]
    data: dict[str, np.ndarray]
    meta: dict = dataclasses.field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.axes.values())

    # ------------------------------------------------------------------ output

    def write(self, path) -> Path:
        """Write to ``path``; the suffix picks the format (``.csv``, ``.yaml``, ``.yml``)."""
        path = Path(path)
        fmt = format_of(path)
        text = self.to_csv() if fmt == "csv" else self.to_yaml()
        return write_atomic(path, text, "table file")

    def to_csv(self) -> str:
        buf = io.StringIO()
        for k, v in self.meta.items():
            buf.write(f"# {k}: {json.dumps(v)}\n")
        w = csv.writer(buf, lineterminator="\n")
        keys = list(self.axes)
        cols = [*keys, *COEFFICIENTS, *_STATUS]
        w.writerow(cols)
        # α fastest: iterate the other axes in C order, α innermost.
        grids = np.meshgrid(*self.axes.values(), indexing="ij")
        order = list(range(1, len(keys))) + [0]
        perm = lambda x: np.transpose(x, order).reshape(-1)  # noqa: E731
        columns = [perm(g) for g in grids] + [perm(self.data[c]) for c in (*COEFFICIENTS, *_STATUS)]
        for row in zip(*columns, strict=True):
            w.writerow(
                [_num(x, int_ok=(c == "converged"), yaml=False) for c, x in zip(cols, row, strict=True)]
            )
        return buf.getvalue()

    def to_yaml(self) -> str:
        keys = list(self.axes)
        lines = [
            "# awevsm aerodynamic look-up table. Layout as MegAWES' Lib/MegAWESkite.yaml (aero block):",
            "# every entry under aero is a list of rows; a coefficient has one row per combination of",
            f"# {', '.join(keys[1:]) or '(no other axes)'} (last fastest), each row over alpha_deg.",
            "# Angles in degrees; coefficients as in docs/conventions.md (AVL's axes).",
        ]
        for k, v in self.meta.items():
            lines.append(f"{k}: {_yaml_scalar(v)}")
        lines.append(f"axes: {_yaml_scalar(keys)}")
        lines.append(f"shape: [{', '.join(str(s) for s in self.shape)}]")
        lines.append("aero:")
        for k, v in self.axes.items():
            lines += [f"    {k}:", f"    - [{', '.join(_num(x) for x in v)}]"]
        order = list(range(1, len(keys))) + [0]
        n_alpha = self.shape[0]
        for c in (*COEFFICIENTS, *_STATUS):
            rows = np.transpose(self.data[c], order).reshape(-1, n_alpha)
            lines.append(f"    {c}:")
            for row in rows:
                lines.append(f"    - [{', '.join(_num(x, int_ok=(c == 'converged')) for x in row)}]")
        return "\n".join(lines) + "\n"

    # ------------------------------------------------------------ interpolation

    def interpolate(self, name: str, bounds: str = "error", **point) -> float:
        """Multilinear interpolation of ``name`` (``"CL"`` …) at ``point`` (axis keys,
        table units, e.g. ``alpha_deg=3.5, beta_deg=0``; an axis of one value may be
        left out). At grid points the stored value is returned exactly. Outside the
        table: ``bounds="error"`` raises :class:`InputError`, ``"clamp"`` holds the edge
        values (MegAWES' tables saturate likewise)."""
        if name not in self.data:
            raise InputError("name", name, f"one of {list(self.data)}")
        unknown = [k for k in point if k not in self.axes]
        if unknown:
            raise InputError(unknown[0], point[unknown[0]], f"an axis of the table: {list(self.axes)}")
        values = self.data[name].astype(float)
        for key, grid in self.axes.items():
            if key not in point:
                if len(grid) != 1:
                    raise InputError(key, None, f"a value (the table has {len(grid)} points on this axis)")
                x = float(grid[0])
            else:
                x = float(point[key])
            values = _interp_axis(values, np.asarray(grid, float), x, key, bounds)
        return float(values)


def _interp_axis(values: np.ndarray, grid: np.ndarray, x: float, key: str, bounds: str) -> np.ndarray:
    """Linear interpolation along axis 0 of ``values`` at x (exact at nodes)."""
    lo, hi = grid[0], grid[-1]
    if not (lo <= x <= hi):
        if bounds != "clamp":
            raise InputError(key, x, f"a value in [{lo:g}, {hi:g}] (or bounds='clamp')")
        x = min(max(x, lo), hi)
    if len(grid) == 1:
        return values[0]
    hits = np.flatnonzero(grid == x)
    if hits.size:
        return values[hits[0]]
    i = int(np.clip(np.searchsorted(grid, x) - 1, 0, len(grid) - 2))
    t = (x - grid[i]) / (grid[i + 1] - grid[i])
    return values[i] + t * (values[i + 1] - values[i])


# ----------------------------------------------------------------------- building


def _axis_values(name: str, values) -> np.ndarray:
    v = np.atleast_1d(np.asarray(values, dtype=float))
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
        raise InputError(name, np.asarray(values).tolist(), "a non-empty list of finite numbers")
    if v.size > 1 and not np.all(np.diff(v) > 0):
        raise InputError(name, v.tolist(), "strictly increasing values (a table axis)")
    return v


def build_table(
    kite: Kite,
    alpha_deg,
    beta_deg=(0.0,),
    controls: Mapping[str, Sequence[float]] | None = None,
    *,
    airspeed: float = 20.0,
    rho: float = 1.225,
    rates=(0.0, 0.0, 0.0),
    options: SolverOptions = SolverOptions(),
    warm_start: bool = False,
    chunk: int = 256,
    devices=None,
    progress: Callable[[int], None] | None = None,
) -> Table:
    """Solve ``kite`` on the grid α × β × controls and return the :class:`Table`.

    ``alpha_deg``, ``beta_deg``: strictly increasing angles [deg]. ``controls``:
    ``{name: values}`` in table units (degrees for ``model = "polar"`` controls, ΔC_L
    for ``"delta_cl"`` ones); controls left out are zero. The other arguments are as in
    :func:`awevsm.sweep` (``warm_start`` continues along α).
    """
    a = _axis_values("alpha_deg", alpha_deg)
    b = _axis_values("beta_deg", beta_deg)
    controls = dict(controls or {})
    specs = {c.name: c for c in kite.spec.controls}
    for name in controls:
        if name not in specs:
            raise InputError(
                f"controls[{name!r}]",
                name,
                f"one of {list(specs)}" if specs else "no controls (the kite has none)",
            )
    axes = {"alpha_deg": a, "beta_deg": b}
    ctl_axes = []
    for name in kite.controls:  # kite order
        if name in controls:
            key = control_axis_name(kite, name)
            axes[key] = _axis_values(key, controls[name])
            ctl_axes.append(name)
    rates = np.asarray(rates, dtype=float)
    State.create(0.0, 0.0, airspeed, rho, rates)  # validates airspeed, rho, rates
    mesh = np.meshgrid(*axes.values(), indexing="ij")
    shape = mesh[0].shape
    ctl = np.zeros(shape + (len(kite.controls),))
    for j, name in enumerate(kite.controls):
        if name in ctl_axes:
            v = mesh[2 + ctl_axes.index(name)]
            ctl[..., j] = np.deg2rad(v) if specs[name].model == "polar" else v
    states = State(
        alpha=np.deg2rad(mesh[0]), beta=np.deg2rad(mesh[1]), airspeed=np.full(shape, float(airspeed)),
        rho=np.full(shape, float(rho)), rates=np.broadcast_to(rates, shape + (3,)), controls=ctl,
    )  # fmt: skip
    r = sweep(
        kite, states, options, chunk=chunk, devices=devices, warm_start=warm_start,
        distributions=False, progress=progress,
    )  # fmt: skip
    data = {c: np.asarray(getattr(r, c), float) for c in COEFFICIENTS}
    data["converged"] = np.asarray(r.status.converged).astype(int)
    data["residual"] = np.asarray(r.status.residual, float)
    from awevsm import __version__

    meta = dict(
        kite=kite.name, model=options.model, filaments=options.filaments, wake=options.wake,
        airspeed=float(airspeed), rho=float(rho), rates=[float(x) for x in rates], awevsm=__version__,
    )  # fmt: skip
    return Table(axes=axes, data=data, meta=meta)


# ------------------------------------------------------------------------ reading


def read_table(path) -> Table:
    """Read a table written by :meth:`Table.write` (the suffix picks the format)."""
    path = Path(path)
    fmt = format_of(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError("table", str(path), f"a readable file ({exc})") from None
    return _read_csv(text, str(path)) if fmt == "csv" else _read_yaml(text, str(path))


def format_of(path: Path) -> str:
    """The table format of ``path`` from its suffix: ``"csv"`` or ``"yaml"``; any other
    suffix is an :class:`InputError` (so a CLI checks its ``--out`` paths up front)."""
    suf = path.suffix.lower()
    if suf == ".csv":
        return "csv"
    if suf in (".yaml", ".yml"):
        return "yaml"
    raise InputError("table file", str(path), "a path ending in .csv, .yaml or .yml")


def _read_csv(text: str, src: str) -> Table:
    meta, body = {}, []
    for line in text.splitlines():
        if line.startswith("#"):
            k, _, v = line[1:].partition(":")
            meta[k.strip()] = json.loads(v)
        elif line.strip():
            body.append(line)
    rows = list(csv.reader(body))
    if not rows:
        raise InputError("table", src, "a CSV table with a header row")
    header, values = rows[0], np.array([[float(x) for x in r] for r in rows[1:]], dtype=float)
    n_axes = header.index(COEFFICIENTS[0])
    keys = header[:n_axes]
    axes = {k: np.unique(values[:, i]) for i, k in enumerate(keys)}
    shape = tuple(len(v) for v in axes.values())
    if values.shape[0] != math.prod(shape):
        raise InputError("table", src, f"{math.prod(shape)} rows for the grid {shape}")
    # Rows run α fastest, then the other axes in C order.
    moved = (*shape[1:], shape[0])
    inverse = [len(shape) - 1] + list(range(len(shape) - 1))
    data = {}
    for j, c in enumerate(header[n_axes:], start=n_axes):
        arr = np.transpose(values[:, j].reshape(moved), inverse)
        data[c] = arr.astype(int) if c == "converged" else arr
    return Table(axes=axes, data=data, meta=meta)


def _read_yaml(text: str, src: str) -> Table:
    """Reader for the subset of YAML that :meth:`Table.to_yaml` writes."""
    meta: dict = {}
    aero: dict[str, list] = {}
    current = None
    in_aero = False
    for raw in text.splitlines():
        line = raw.split(" #")[0].rstrip() if not raw.lstrip().startswith("- [") else raw.rstrip()
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        indent = len(line) - len(line.lstrip())
        s = line.strip()
        if indent == 0:
            in_aero = s == "aero:"
            if not in_aero:
                k, _, v = s.partition(":")
                meta[k.strip()] = _yaml_value(v.strip())
            continue
        if not in_aero:
            raise InputError("table", src, f"the awevsm YAML layout (unexpected line {raw!r})")
        if s.startswith("- "):
            if current is None:
                raise InputError("table", src, f"a key before the row {raw[:40]!r}")
            aero[current].append(_yaml_value(s[2:].strip()))
        else:
            current = s.rstrip(":").strip()
            aero[current] = []
    keys = meta.pop("axes", None)
    shape = meta.pop("shape", None)
    if not keys or not shape:
        raise InputError("table", src, "the keys 'axes' and 'shape'")
    axes = {k: np.asarray(aero[k][0], float) for k in keys}
    order = (*shape[1:], shape[0])
    inverse = [len(shape) - 1] + list(range(len(shape) - 1))
    data = {}
    for c, rows in aero.items():
        if c in axes:
            continue
        arr = np.transpose(np.asarray(rows, float).reshape(order), inverse)
        data[c] = arr.astype(int) if c == "converged" else arr
    return Table(axes=axes, data=data, meta=meta)


# ------------------------------------------------------------------- formatting


def _num(x, int_ok: bool = False, yaml: bool = True) -> str:
    """Shortest round-trip text of x (−0.0 written as 0.0); YAML spells non-finite values
    .nan, .inf, -.inf."""
    x = float(x) + 0.0
    if int_ok and x in (0.0, 1.0):
        return str(int(x))
    if not yaml:
        return repr(x)  # 'nan', 'inf', '-inf' read back with float()
    if math.isnan(x):
        return ".nan"
    if math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    return repr(x)


def _yaml_scalar(v) -> str:
    if isinstance(v, str):
        return json.dumps(v)  # a double-quoted YAML string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_yaml_scalar(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return _num(v)


def _yaml_value(s: str):
    if not s:
        return None
    t = s.replace("-.inf", '"-inf"').replace(".inf", '"inf"').replace(".nan", '"nan"')
    try:
        v = json.loads(t)
    except json.JSONDecodeError:
        return s
    return _floats(v)


def _floats(v):
    if isinstance(v, list):
        return [_floats(x) for x in v]
    if v in ("inf", "-inf", "nan"):
        return float(v)
    return v
