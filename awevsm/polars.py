"""Airfoil polars: section coefficients c_l, c_d, c_m as smooth functions of α.

Two kinds of airfoil exist:

* ``"thin"`` – thin-airfoil theory, ``c_l = 2π α``, ``c_d = c_m = 0``, for every α
  (the analytic reference used in validation).
* tables read from CSV files (see ``docs/polars.md``): columns ``alpha_deg, cl, cd, cm``
  and optionally ``delta_deg`` (flap deflection; only the ``δ = 0`` rows are used by the
  solver core for now).

Interpolation is a cubic Hermite spline whose node slopes are the second-order,
non-uniform finite differences of the data (``numpy.gradient``). It passes through every
table point exactly and is C¹ in α. Outside the measured range the table is extended, at
load time, with flat-plate anchor points every 10° out to ±180° (``c_l = sin 2α``,
``c_d = c_d0 + 2 sin²α``, ``c_m = −½ sinα |sinα|``); the spline through them is C¹ across
the junction, and α is wrapped into [−π, π), so there is no clamping anywhere and the
gradient never silently vanishes.

All airfoils used by a kite are stacked into one :class:`PolarSet` (padded tables), so
the evaluation of every panel's polar is one vectorised gather, with no Python loop.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from importlib import resources
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from .errors import InputError

__all__ = [
    "AirfoilTable",
    "PolarSet",
    "THIN",
    "available_airfoils",
    "load_airfoil",
    "read_polar_csv",
]

THIN = "thin"
_PAD = 1.0e3  # padding abscissa, far outside the wrapped range [-π, π)


@dataclasses.dataclass(frozen=True)
class AirfoilTable:
    """One airfoil's tabulated polar (numpy arrays, radians)."""

    name: str
    alpha: np.ndarray  # (M,) strictly increasing, rad
    cl: np.ndarray
    cd: np.ndarray
    cm: np.ndarray
    source: str = ""

    def __post_init__(self):
        a = np.asarray(self.alpha, dtype=float)
        if a.ndim != 1 or a.size < 2:
            raise InputError(f"{self.name}.alpha", a.size, "at least two α points")
        if not np.all(np.diff(a) > 0):
            raise InputError(f"{self.name}.alpha", "not increasing", "strictly increasing α")
        for field in ("cl", "cd", "cm"):
            v = np.asarray(getattr(self, field), dtype=float)
            if v.shape != a.shape:
                raise InputError(f"{self.name}.{field}", v.shape, f"shape {a.shape}")
            if not np.all(np.isfinite(v)):
                raise InputError(f"{self.name}.{field}", "non-finite", "finite numbers")


def _extend_flat_plate(t: AirfoilTable) -> tuple[np.ndarray, ...]:
    """Table extended with flat-plate anchors to exactly [-π, π]."""
    a, cl, cd, cm = (np.asarray(x, float) for x in (t.alpha, t.cl, t.cd, t.cm))
    cd0 = float(np.min(cd))
    step = np.deg2rad(10.0)

    def plate(x):
        return np.sin(2 * x), cd0 + 2 * np.sin(x) ** 2, -0.5 * np.sin(x) * np.abs(np.sin(x))

    hi = np.arange(a[-1] + step, np.pi, step)
    lo = np.arange(a[0] - step, -np.pi, -step)[::-1]
    ext = np.concatenate([[-np.pi], lo, hi, [np.pi]])
    ext = ext[(ext < a[0]) | (ext > a[-1])]
    pcl, pcd, pcm = plate(ext)
    alpha = np.concatenate([ext[ext < a[0]], a, ext[ext > a[-1]]])
    order = np.argsort(alpha)
    cat = lambda x, y: np.concatenate([y[ext < a[0]], x, y[ext > a[-1]]])[order]  # noqa: E731
    return alpha[order], cat(cl, pcl), cat(cd, pcd), cat(cm, pcm)


def _slopes(x: np.ndarray, y: np.ndarray, periodic: bool) -> np.ndarray:
    m = np.gradient(y, x, edge_order=2 if x.size > 2 else 1)
    if periodic and x.size > 3:
        # ±π are the same point: use one centred slope across the seam.
        h0, h1 = x[1] - x[0], x[-1] - x[-2]
        s = ((y[1] - y[0]) / h0 * h1 + (y[-1] - y[-2]) / h1 * h0) / (h0 + h1)
        m[0] = m[-1] = s
    return m


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PolarSet:
    """The airfoils of one kite, stacked and padded: arrays of shape (K, M).

    ``alpha`` rows are increasing and padded with large abscissae. Evaluated by
    :func:`evaluate`, which takes each panel's airfoil index and blend weight.
    """

    alpha: jax.Array
    cl: jax.Array
    cd: jax.Array
    cm: jax.Array
    dcl: jax.Array
    dcd: jax.Array
    dcm: jax.Array
    names: tuple[str, ...] = dataclasses.field(metadata=dict(static=True), default=())

    @property
    def thin(self) -> np.ndarray:
        return np.array([n == THIN for n in self.names], dtype=bool)

    @staticmethod
    def build(tables: list[AirfoilTable | str]) -> PolarSet:
        rows = []
        for t in tables:
            if isinstance(t, str):  # thin airfoil: a dummy row, never evaluated
                x = np.array([-np.pi, np.pi])
                z = np.zeros(2)
                rows.append((x, z, z, z))
            else:
                rows.append(_extend_flat_plate(t))
        M = max(r[0].size for r in rows)
        out = {k: np.zeros((len(rows), M)) for k in ("alpha", "cl", "cd", "cm", "dcl", "dcd", "dcm")}
        for k, (x, cl, cd, cm) in enumerate(rows):
            n = x.size
            pad = _PAD + np.arange(M - n)
            out["alpha"][k] = np.concatenate([x, pad])
            for name, y in (("cl", cl), ("cd", cd), ("cm", cm)):
                out[name][k] = np.concatenate([y, np.full(M - n, y[-1])])
                out["d" + name][k] = np.concatenate([_slopes(x, y, True), np.zeros(M - n)])
        names = tuple(t if isinstance(t, str) else t.name for t in tables)
        return PolarSet(**{k: jnp.asarray(v) for k, v in out.items()}, names=names)


def _hermite(x, xt, yt, mt):
    """C¹ cubic Hermite interpolation at scalar x of one table row."""
    i = jnp.clip(jnp.searchsorted(xt, x, side="right") - 1, 0, xt.shape[0] - 2)
    x0, x1 = xt[i], xt[i + 1]
    h = x1 - x0
    t = (x - x0) / h
    t2, t3 = t * t, t * t * t
    return (
        (2 * t3 - 3 * t2 + 1) * yt[i]
        + (t3 - 2 * t2 + t) * h * mt[i]
        + (-2 * t3 + 3 * t2) * yt[i + 1]
        + (t3 - t2) * h * mt[i + 1]
    )


def evaluate(polars: PolarSet, index: np.ndarray, alpha: jax.Array):
    """Section coefficients at each panel.

    Args:
        polars: the kite's stacked airfoils.
        index: (N,) or (N, 2) static integer airfoil index per panel; with two
            columns the result is blended with ``weight``.
        alpha: (N,) effective angles of attack [rad].

    Returns:
        ``(cl, cd, cm)``, each (N,).
    """
    index = np.asarray(index)
    thin = polars.thin[index]
    wrapped = jnp.mod(alpha + jnp.pi, 2 * jnp.pi) - jnp.pi

    def row(k, a):
        return tuple(
            _hermite(a, polars.alpha[k], getattr(polars, f)[k], getattr(polars, "d" + f)[k])
            for f in ("cl", "cd", "cm")
        )

    cl, cd, cm = jax.vmap(row)(jnp.asarray(index), wrapped)
    if thin.any():
        th = jnp.asarray(thin)
        cl = jnp.where(th, 2 * jnp.pi * alpha, cl)
        cd = jnp.where(th, 0.0, cd)
        cm = jnp.where(th, 0.0, cm)
    return cl, cd, cm


# --------------------------------------------------------------------------- files


def read_polar_csv(text_or_path, name: str | None = None, delta_deg: float = 0.0) -> AirfoilTable:
    """Read the project's CSV polar format (``docs/polars.md``).

    Lines starting with ``#`` are provenance comments. The header row names the
    columns ``alpha_deg, cl, cd, cm`` and optionally ``delta_deg``; with a δ column
    the rows at ``delta_deg`` are returned.
    """
    if isinstance(text_or_path, Path) or (isinstance(text_or_path, str) and "\n" not in text_or_path):
        path = Path(text_or_path)
        if not path.is_file():
            raise InputError("airfoil", str(path), "an existing polar file")
        text = path.read_text()
        name = name or path.stem
    else:
        text = text_or_path
        name = name or "table"
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.DictReader(io.StringIO("\n".join(lines)))
    need = {"alpha_deg", "cl", "cd", "cm"}
    cols = set(reader.fieldnames or [])
    if not need <= cols:
        raise InputError(f"{name}: columns", sorted(cols), f"at least {sorted(need)}")
    rows = list(reader)
    try:
        data = {k: np.array([float(r[k]) for r in rows]) for k in cols}
    except ValueError as exc:
        raise InputError(f"{name}: value", str(exc), "numbers in every column") from None
    if "delta_deg" in data:
        sel = np.isclose(data["delta_deg"], delta_deg)
        if not sel.any():
            raise InputError(f"{name}: delta_deg", delta_deg, "a δ present in the table")
        data = {k: v[sel] for k, v in data.items()}
    order = np.argsort(data["alpha_deg"])
    return AirfoilTable(
        name=name,
        alpha=np.deg2rad(data["alpha_deg"][order]),
        cl=data["cl"][order],
        cd=data["cd"][order],
        cm=data["cm"][order],
        source=name,
    )


def _builtin_dir():
    # Installed: polars/ is the package awevsm._polars. From a source checkout that
    # was not installed, fall back to the folder itself.
    try:
        return resources.files("awevsm._polars")
    except ModuleNotFoundError:
        return resources.files("awevsm").joinpath("..", "polars")


def available_airfoils() -> list[str]:
    """Names of the polars shipped with awevsm (plus ``"thin"``)."""
    names = [p.name[:-4] for p in _builtin_dir().iterdir() if p.name.endswith(".csv")]
    return [THIN] + sorted(names)


def load_airfoil(name: str, base: Path | None = None, field: str = "airfoil") -> AirfoilTable | str:
    """Resolve an airfoil name: ``"thin"``, a shipped polar, or a CSV path.

    A relative path is taken relative to ``base`` (the kite file's folder).
    """
    if name == THIN:
        return THIN
    if name.endswith(".csv") or "/" in name:
        p = Path(name)
        if not p.is_absolute() and base is not None:
            p = base / p
        if not p.is_file():
            raise InputError(field, name, "a polar file that exists")
        return read_polar_csv(p)
    f = _builtin_dir() / f"{name}.csv"
    if not f.is_file():
        raise InputError(field, name, f"one of {available_airfoils()} or a path to a .csv polar")
    return read_polar_csv(f.read_text(), name=name)
