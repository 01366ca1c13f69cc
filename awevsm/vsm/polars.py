"""Airfoil polars: section coefficients c_l, c_d, c_m as smooth functions of (α, δ).

Two kinds of airfoil exist:

* ``"thin"`` – thin-airfoil theory, ``c_l = 2π α``, ``c_d = c_m = 0``, for every α
  (the analytic reference used in validation). Thin airfoils have no δ-polars; a
  ``model = "polar"`` control on a thin airfoil uses thin-airfoil flap theory instead
  (``awevsm.vsm.solve``: ``Δc_l = 2π τ δ``, ``Δc_m = −½ sin θ_h (1 − cos θ_h) δ``).
* tables: read from the project's CSV files (columns ``alpha_deg, cl, cd, cm`` and
  optionally ``delta_deg``, the flap deflection) or from XFOIL/XFLR5 polar files by
  :mod:`awevsm.io.polar_files` (``read_polar_csv``, ``read_xfoil_polar``,
  ``load_airfoil``, ``available_airfoils``). See
  ``docs/polars.md``.

Interpolation (``docs/polars.md``):

* in α, each δ row is a cubic Hermite spline whose node slopes are the second-order,
  non-uniform finite differences of the data (``numpy.gradient``). Outside the measured
  range the row is extended, at load time, with flat-plate anchor points every 10° out
  to ±180° (``c_l = sin 2α``, ``c_d = c_d0 + 2 sin²α``, ``c_m = −½ sinα |sinα|``) and α
  is wrapped into [−π, π): no clamping anywhere, the gradient never silently vanishes;
* in δ, a cubic Hermite across the rows, whose node slopes are the same finite
  differences taken across the rows (at the evaluation α). The result reproduces every
  table point (α_i, δ_j) exactly and is C¹ in (α, δ) jointly. Beyond the first and
  last δ row the surface is extrapolated linearly in δ with the end slope (C¹, never
  clamped).

All airfoils used by a kite are stacked into one :class:`PolarSet` (padded tables), so
the evaluation of every panel's polar is one vectorised gather, with no Python loop;
a panel may blend two airfoils linearly (spanwise blending, ``weight``).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from awevsm.errors import InputError

__all__ = [
    "AirfoilTable",
    "PolarSet",
    "THIN",
    "evaluate",
    "flap_table",
    "lift_and_slope",
    "segment",
]

THIN = "thin"
_PAD = 1.0e3  # padding abscissa, far outside the wrapped range [-π, π)
_DPAD = 1.0e3  # padding δ node, far outside any physical deflection [rad]


@dataclasses.dataclass(frozen=True)
class AirfoilTable:
    """One airfoil's tabulated polar (numpy arrays, radians).

    ``alpha, cl, cd, cm`` are the row at flap deflection ``delta`` (rad, positive
    trailing edge down; 0 for a plain polar). ``flapped`` holds the rows at the other
    deflections, each an :class:`AirfoilTable` with its own ``delta`` and no
    ``flapped`` of its own; together they form the δ-polar. Build one from single-δ
    tables with :func:`flap_table`.
    """

    name: str
    alpha: np.ndarray  # (M,) strictly increasing, rad
    cl: np.ndarray
    cd: np.ndarray
    cm: np.ndarray
    source: str = ""
    delta: float = 0.0
    flapped: tuple = ()

    def __post_init__(self):
        a = np.asarray(self.alpha, dtype=float)
        if a.ndim != 1 or a.size < 2:
            raise InputError(f"{self.name}.alpha", a.size, "at least two α points")
        bad = ~np.isfinite(a) | (np.abs(a) > np.pi)
        if bad.any():
            shown = float(np.rad2deg(a[bad][0]))
            raise InputError(f"{self.name}.alpha_deg", shown, "finite angles of attack in [-180, 180] deg")
        if not np.all(np.diff(a) > 0):
            raise InputError(f"{self.name}.alpha", "not increasing", "strictly increasing α")
        for field in ("cl", "cd", "cm"):
            v = np.asarray(getattr(self, field), dtype=float)
            if v.shape != a.shape:
                raise InputError(f"{self.name}.{field}", v.shape, f"shape {a.shape}")
            if not np.all(np.isfinite(v)):
                raise InputError(f"{self.name}.{field}", "non-finite", "finite numbers")
        cd = np.asarray(self.cd, dtype=float)
        if np.any(cd < 0):
            i = int(np.flatnonzero(cd < 0)[0])
            raise InputError(
                f"{self.name}.cd", float(cd[i]), f"a drag coefficient ≥ 0 (at α = {np.rad2deg(a[i]):g} deg)"
            )
        if not np.isfinite(self.delta):
            raise InputError(f"{self.name}.delta", self.delta, "a finite flap deflection")
        deltas = [float(self.delta)]
        for t in self.flapped:
            if not isinstance(t, AirfoilTable) or t.flapped:
                raise InputError(f"{self.name}.flapped", type(t).__name__, "single-δ AirfoilTables")
            deltas.append(float(t.delta))
        if len(set(deltas)) != len(deltas):
            raise InputError(f"{self.name}.delta", sorted(np.rad2deg(deltas)), "distinct flap deflections")

    def rows(self) -> tuple[AirfoilTable, ...]:
        """All δ rows (this one and ``flapped``), sorted by δ."""
        return tuple(sorted((self, *self.flapped), key=lambda t: t.delta))

    @property
    def deltas(self) -> np.ndarray:
        """The flap deflections of the rows [rad], increasing."""
        return np.array([t.delta for t in self.rows()])

    @property
    def has_delta(self) -> bool:
        """True if the table holds more than one flap deflection (a δ-polar)."""
        return bool(self.flapped)


def flap_table(tables, name: str | None = None) -> AirfoilTable:
    """Combine single-δ tables (each with its ``delta`` set) into one δ-polar.

    One of them must be at δ = 0; it becomes the base row. Use it, for example, with
    XFOIL polars run at several flap deflections:
    ``flap_table([read_xfoil_polar(p, delta_deg=d) for d, p in files])``.
    """
    tables = list(tables)
    zero = [t for t in tables if t.delta == 0.0]
    if len(zero) != 1:
        raise InputError(
            "flap_table", [float(np.rad2deg(t.delta)) for t in tables], "exactly one row at δ = 0"
        )
    base = zero[0]
    others = tuple(dataclasses.replace(t, flapped=()) for t in tables if t is not base)
    return dataclasses.replace(base, name=name or base.name, flapped=others)


def _extend_flat_plate(t: AirfoilTable) -> tuple[np.ndarray, ...]:
    """Table extended with flat-plate anchors to exactly [-π, π]."""
    a, cl, cd, cm = (np.asarray(x, float) for x in (t.alpha, t.cl, t.cd, t.cm))  # in [-π, π]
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


def _gradient_weights(x: np.ndarray) -> np.ndarray:
    """(D, D) matrix W with ``W @ f = numpy.gradient(f, x)`` (second order)."""
    n = x.size
    if n == 1:
        return np.zeros((1, 1))
    eye = np.eye(n)
    return np.stack([np.gradient(eye[:, k], x, edge_order=2 if n > 2 else 1) for k in range(n)], axis=1)


_FIELDS = ("cl", "cd", "cm")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PolarSet:
    """The airfoils of one kite, stacked and padded: arrays of shape (K, D, M).

    K airfoils, D flap-deflection rows (the most of any airfoil), M α points. ``alpha``
    rows are increasing and padded with large abscissae; ``delta`` (K, D) holds each
    airfoil's δ nodes [rad], padded with large values; ``wdelta`` (K, D, D) the
    finite-difference weights of the δ slopes. ``n_delta`` and ``zero_row`` (static)
    are each airfoil's row count and the index of its δ = 0 row. ``bucket`` (K, D, B+1)
    and ``window`` (static) find a row's α segment in O(1) (:func:`_bucket_counts`);
    they are derived from ``alpha`` by :meth:`build`. Evaluated by :func:`evaluate`.
    """

    alpha: jax.Array
    cl: jax.Array
    cd: jax.Array
    cm: jax.Array
    dcl: jax.Array
    dcd: jax.Array
    dcm: jax.Array
    delta: jax.Array
    wdelta: jax.Array
    bucket: jax.Array | None = None
    names: tuple[str, ...] = dataclasses.field(metadata=dict(static=True), default=())
    n_delta: tuple[int, ...] = dataclasses.field(metadata=dict(static=True), default=())
    zero_row: tuple[int, ...] = dataclasses.field(metadata=dict(static=True), default=())
    window: int = dataclasses.field(metadata=dict(static=True), default=0)

    @property
    def thin(self) -> np.ndarray:
        return np.array([n == THIN for n in self.names], dtype=bool)

    @property
    def has_delta(self) -> np.ndarray:
        """(K,) True where the airfoil has a δ-polar (more than one δ row)."""
        return np.asarray(self.n_delta) > 1

    @staticmethod
    def build(tables: list[AirfoilTable | str]) -> PolarSet:
        airfoils = []  # per airfoil: list of (x, cl, cd, cm) rows, δ nodes, zero row
        for t in tables:
            if isinstance(t, str):  # thin airfoil: a dummy row, never evaluated
                x = np.array([-np.pi, np.pi])
                z = np.zeros(2)
                airfoils.append(([(x, z, z, z)], np.zeros(1), 0))
                continue
            rows = t.rows()
            deltas = np.array([r.delta for r in rows])
            zero = np.flatnonzero(deltas == 0.0)
            if zero.size != 1:
                raise InputError(f"{t.name}: delta_deg", np.rad2deg(deltas).tolist(), "a row at δ = 0")
            airfoils.append(([_extend_flat_plate(r) for r in rows], deltas, int(zero[0])))
        K = len(airfoils)
        D = max(len(a[0]) for a in airfoils)
        M = max(r[0].size for a in airfoils for r in a[0])
        out = {k: np.zeros((K, D, M)) for k in ("alpha", *_FIELDS, *("d" + f for f in _FIELDS))}
        delta = np.zeros((K, D))
        wdelta = np.zeros((K, D, D))
        for k, (rows, deltas, _) in enumerate(airfoils):
            n = len(rows)
            for j in range(D):
                x, *ys = rows[min(j, n - 1)]  # padded rows repeat the last one (finite)
                m = x.size
                out["alpha"][k, j] = np.concatenate([x, _PAD + np.arange(M - m)])
                for name, y in zip(_FIELDS, ys, strict=True):
                    out[name][k, j] = np.concatenate([y, np.full(M - m, y[-1])])
                    out["d" + name][k, j] = np.concatenate([_slopes(x, y, True), np.zeros(M - m)])
            delta[k] = np.concatenate([deltas, _DPAD + np.arange(D - n)])
            wdelta[k, :n, :n] = _gradient_weights(deltas)
        names = tuple(t if isinstance(t, str) else t.name for t in tables)
        bucket, window = _bucket_counts(out["alpha"])
        return PolarSet(
            **{k: jax.device_put(v) for k, v in out.items()},  # device_put compiles nothing
            delta=jax.device_put(delta),
            wdelta=jax.device_put(wdelta),
            bucket=jax.device_put(bucket),
            window=window,
            names=names,
            n_delta=tuple(len(a[0]) for a in airfoils),
            zero_row=tuple(a[2] for a in airfoils),
        )


#: Uniform buckets over the wrapped range [-π, π) that :func:`segment` looks α up in,
#: and the margin [rad] by which a bucket's node window overlaps its neighbours' (far
#: above the rounding of the bucket index, far below any node spacing that matters).
_BUCKETS = 2048
_MARGIN = 1e-9


def _bucket_counts(alpha: np.ndarray, buckets: int = _BUCKETS):
    """``(counts (K, D, B+1), window)`` for the α rows ``alpha`` (K, D, M).

    With the interior nodes ``x = alpha[..., 1:-1]`` and the bucket edges
    ``e_b = −π + 2π b / B``, ``counts[..., b] = #{x ≤ e_b − margin}`` and ``window`` is the
    most nodes any bucket holds in ``(e_b − margin, e_{b+1} + margin]``. For α in bucket
    b, ``#{x ≤ α}`` is then ``counts[b]`` plus the count among the ``window`` nodes after
    it: the segment index of a search over the whole row, from a handful of gathers."""
    x = alpha[..., 1:-1]
    edges = -np.pi + 2 * np.pi * np.arange(buckets + 1) / buckets
    counts = np.sum(x[..., None, :] <= (edges - _MARGIN)[:, None], axis=-1)
    upper = np.sum(x[..., None, :] <= (edges + _MARGIN)[:, None], axis=-1)
    window = int(max(1, np.max(upper[..., 1:] - counts[..., :-1])))
    # Stored as floats (exact integers): the kite's arrays are packed as one float64
    # pytree (awevsm._flat).
    return counts.astype(np.float64), window


def segment(polars: PolarSet, index, rows, xt, a):
    """The segment index ``#{x ≤ a}`` of the interior nodes ``x = xt[..., 1:-1]`` of the
    rows ``(index, rows)`` (static, broadcasting to ``a``'s shape), a in [-π, π)."""
    if polars.bucket is None:  # a set built elsewhere: the full search
        return jnp.sum(xt[..., 1:-1] <= a[..., None], axis=-1)
    nb = polars.bucket.shape[-1] - 1
    b = jnp.clip(jnp.floor((a + np.pi) * (nb / (2 * np.pi))).astype(jnp.int32), 0, nb - 1)
    start = polars.bucket[index, rows, b].astype(jnp.int32)
    # The window's nodes, read from xt itself (interior node k is xt[k + 1]); indices
    # past the row end are clipped to its last node, π or a padding abscissa, which no
    # a < π reaches: they count nothing.
    last = xt.shape[-1] - 1
    k = jnp.minimum(start[..., None] + np.arange(1, polars.window + 1, dtype=np.int32), last)
    cand = jnp.take_along_axis(xt, k, axis=-1)
    return start + jnp.sum(cand <= a[..., None], axis=-1, dtype=jnp.int32)


def _hermite_basis(t, slope: bool):
    """Cubic Hermite basis (h00, h10, h01, h11) at t, or its t-derivative."""
    t2 = t * t
    if slope:
        return 6 * t2 - 6 * t, 3 * t2 - 4 * t + 1, -6 * t2 + 6 * t, 3 * t2 - 2 * t
    t3 = t2 * t
    return 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + t, -2 * t3 + 3 * t2, t3 - t2


def _combine(basis, h, y0, m0, y1, m1):
    """Σ basis × (y0, h m0, y1, h m1); the basis terms (...) broadcast over a trailing field axis."""
    b00, b10, b01, b11 = (b[..., None] for b in basis)
    h = h[..., None]
    return b00 * y0 + b10 * h * m0 + b01 * y1 + b11 * h * m1


def _interp_alpha(tab, a, nf: int, slope: bool, i=None):
    """C¹ cubic Hermite in α of packed table rows.

    ``tab`` (..., M, 1 + 2 nf) holds per node [α, y_1 … y_nf, m_1 … m_nf] (values and
    node slopes), rows increasing in α; ``a`` (...). The segment is the one that
    ``searchsorted(α, a, "right") − 1`` clipped to [0, M − 2] names, found as the count
    of interior nodes ≤ a: elementwise, no search loop. Returns the values (..., nf) and,
    with ``slope``, their α-derivatives (..., nf) from the differentiated basis.
    """
    xt = tab[..., 0]
    if i is None:
        i = jnp.sum(xt[..., 1:-1] <= a[..., None], axis=-1)
    seg = jnp.take_along_axis(tab, jnp.stack([i, i + 1], axis=-1)[..., None], axis=-2)  # (..., 2, 1 + 2 nf)
    x0, x1 = seg[..., 0, 0], seg[..., 1, 0]
    h = x1 - x0
    t = (a - x0) / h
    ends = (seg[..., 0, 1 : 1 + nf], seg[..., 0, 1 + nf :], seg[..., 1, 1 : 1 + nf], seg[..., 1, 1 + nf :])
    value = _combine(_hermite_basis(t, False), h, *ends)
    if not slope:
        return value, None
    return value, _combine(_hermite_basis(t, True), h, *ends) / h[..., None]


def _interp_delta(d, nodes, n, W, f):
    """Cubic Hermite in δ through the row values f (..., D, F) at the nodes (..., D),
    node slopes the finite differences W @ f (W (..., D, D)).

    Linear extrapolation with the end slopes outside [nodes[0], nodes[n−1]]; for a
    single row (n = 1) the value does not depend on δ. ``d`` and ``n`` are (...).
    """
    m = jnp.einsum("...ij,...jf->...if", W, f)
    nmax = jnp.maximum(n - 2, 0)
    j = jnp.clip(jnp.sum(nodes <= d[..., None], axis=-1) - 1, 0, nmax)
    pick = lambda a, k: jnp.take_along_axis(a, k[..., None, None], axis=-2)[..., 0, :]  # noqa: E731
    node = lambda k: jnp.take_along_axis(nodes, k[..., None], axis=-1)[..., 0]  # noqa: E731
    x0, x1 = node(j), node(j + 1)
    h = x1 - x0
    herm = _combine(
        _hermite_basis((d - x0) / h, False), h, pick(f, j), pick(m, j), pick(f, j + 1), pick(m, j + 1)
    )
    last = jnp.maximum(n - 1, 0)
    first = jnp.zeros_like(last)
    lo = pick(f, first) + pick(m, first) * (d - nodes[..., 0])[..., None]
    hi = pick(f, last) + pick(m, last) * (d - node(last))[..., None]
    out = jnp.where((d < nodes[..., 0])[..., None], lo, jnp.where((d > node(last))[..., None], hi, herm))
    return jnp.where((n > 1)[..., None], out, f[..., 0, :])


def _table(polars: PolarSet, index, rows, fields):
    """Packed rows [α, values, slopes] of ``fields``, (..., M, 1 + 2 F), at static indices."""
    cols = ("alpha", *fields, *("d" + f for f in fields))
    # One gather of the stacked fields: a gather per field costs a dozen ops each.
    return jnp.stack([getattr(polars, c) for c in cols], axis=-1)[index, rows]


def _evaluate_column(polars: PolarSet, index: np.ndarray, wrapped, delta, fields, slope: bool):
    """``fields`` of airfoil ``index[i]`` at (wrapped α_i, δ_i), before thin handling:
    values (N, F) and, with ``slope``, their α-derivatives (N, F) (else None)."""
    nf = len(fields)
    n_delta = np.asarray(polars.n_delta, dtype=int)[index]
    if delta is None or not np.any(n_delta > 1):
        rows = np.asarray(polars.zero_row, dtype=int)[index]
        tab = _table(polars, index, rows, fields)
        return _interp_alpha(tab, wrapped, nf, slope, segment(polars, index, rows, tab[..., 0], wrapped))
    D = polars.alpha.shape[1]
    rows = np.arange(D)[None, :]
    tab = _table(polars, index[:, None], rows, fields)  # (N, D, M, 1 + 2F)
    i = segment(
        polars, index[:, None], rows, tab[..., 0], jnp.broadcast_to(wrapped[:, None], (len(index), D))
    )
    f, df = _interp_alpha(tab, wrapped[:, None], nf, slope, i)  # (N, D, F)
    if slope:
        f = jnp.concatenate([f, df], axis=-1)  # the δ interpolation is linear in the rows
    out = _interp_delta(delta, polars.delta[index], jnp.asarray(n_delta), polars.wdelta[index], f)
    return (out[:, :nf], out[:, nf:]) if slope else (out, None)


def _evaluate(polars: PolarSet, index, alpha, delta, weight, fields, slope: bool):
    """The fields of :func:`evaluate` (N, F) and, with ``slope``, their α-derivatives."""
    index = np.asarray(index, dtype=int)
    cols = index[:, None] if index.ndim == 1 else index
    if cols.shape[1] == 2 and weight is None:
        raise ValueError("evaluate: two airfoil columns need a blend weight")
    thin_value = jnp.stack(
        [2 * jnp.pi * alpha if f == "cl" else jnp.zeros_like(alpha) for f in fields], axis=-1
    )
    thin_slope = jnp.asarray([2 * np.pi if f == "cl" else 0.0 for f in fields])
    wrapped = jnp.mod(alpha + jnp.pi, 2 * jnp.pi) - jnp.pi
    results = []
    for c in range(cols.shape[1]):
        idx = cols[:, c]
        thin = polars.thin[idx]
        if thin.all():  # no table to interpolate
            results.append((thin_value, jnp.broadcast_to(thin_slope, thin_value.shape) if slope else None))
            continue
        v, dv = _evaluate_column(polars, idx, wrapped, delta, fields, slope)
        if thin.any():
            th = jnp.asarray(thin)[:, None]
            v = jnp.where(th, thin_value, v)
            dv = jnp.where(th, thin_slope, dv) if slope else None
        results.append((v, dv))
    if len(results) == 1:
        return results[0]
    w = jnp.asarray(np.asarray(weight, dtype=float))[:, None]
    (a, da), (b, db) = results
    return (1 - w) * a + w * b, ((1 - w) * da + w * db) if slope else None


def evaluate(polars: PolarSet, index, alpha: jax.Array, delta=None, weight=None):
    """Section coefficients at each panel.

    Args:
        polars: the kite's stacked airfoils.
        index: (N,) or (N, 2) static integer airfoil index per panel; with two columns
            the result is blended linearly, ``(1 − w) f[index[:, 0]] + w f[index[:, 1]]``.
        alpha: (N,) effective angles of attack [rad].
        delta: optional (N,) flap deflection [rad], positive trailing edge down, fed to
            the δ-polars. ``None`` (default) evaluates the δ = 0 rows only. Airfoils
            without a δ-polar (and thin airfoils) ignore δ.
        weight: (N,) static blend weights w ∈ [0, 1], required with two index columns.

    Returns:
        ``(cl, cd, cm)``, each (N,).
    """
    v, _ = _evaluate(polars, index, alpha, delta, weight, _FIELDS, False)
    return v[:, 0], v[:, 1], v[:, 2]


def lift_and_slope(polars: PolarSet, index, alpha: jax.Array, delta=None, weight=None):
    """``(c_l, ∂c_l/∂α)`` at each panel, each (N,): :func:`evaluate`'s c_l and the
    α-derivative of the same interpolant in closed form (the Newton Jacobian's slope),
    in one pass. Arguments as :func:`evaluate`."""
    v, dv = _evaluate(polars, index, alpha, delta, weight, ("cl",), True)
    return v[:, 0], dv[:, 0]
