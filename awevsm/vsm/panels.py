"""Panels: the discretisation of a kite's surfaces into lifting-line panels.

Panel edges sit at stations ``t_k`` along the span, spaced ``"cosine"``
(clustered at the ends; for a mirrored surface ``t_k = −cos(πk/N)`` over the whole
span) or ``"linear"``. Panel-wise quantities (chord, twist, aerodynamic centre) are
evaluated at the cosine midpoints ``t_{k+½}`` (Phillips & Snyder 2000), which makes the
elliptic wing converge fast. Sections are streamwise (chords along x); twist rotates the
chord about the leading edge, nose up positive, as in AVL. A mirrored surface whose
first section is off the centreline (``SurfaceSpec.gap``) is two strips, one per half,
each spaced on its own; surfaces of one ``component`` see each other's vortices
without the cross-surface core.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Literal

import jax
import jax.numpy as jnp
import numpy as np

from awevsm._math import dot3
from awevsm._tracing import is_traced
from awevsm._xla import materialize

if TYPE_CHECKING:
    from awevsm.vsm.geometry import Kite, SurfaceSpec

__all__ = [
    "Panels",
    "build_panels",
    "explicit_sections",
    "parametric_sections",
    "surface_ends",
    "surface_panels",
    "surface_sections",
]

_EPS2 = 1e-30


def _norm(v, xp=jnp):
    """|v| over a trailing axis of 3 (safe at zero), elementwise: no reduction kernel."""
    return xp.sqrt(dot3(v, v) + _EPS2)


def _unit(v, xp=jnp):
    return v * (1.0 / _norm(v, xp))[..., None]


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Panels:
    """Lifting-line panels of a whole kite, concatenated over surfaces. Shapes (N, ...).

    ``A → B`` is the bound vortex on the quarter-chord line; ``A_te``/``B_te`` the
    trailing-edge points behind A and B (5-filament legs). ``ac`` is the aerodynamic
    centre (quarter chord, panel station), ``x_hat, y_hat, z_hat`` the section frame
    (chordwise LE→TE including twist, spanwise ⟂ x, normal), ``width`` the span of
    the panel projected normal to x, ``chord`` the section chord. ``edges`` and
    ``edges_te`` (E, 3) are the panel edges (quarter chord and trailing edge) of every
    surface, N_s + 1 per unbroken strip (two strips on a surface with a root gap),
    shared by neighbouring horseshoes; ``edge_chord`` is
    the mean chord and ``edge_width`` the mean width of the panels that meet at an edge
    (the core length scales of the trailing filaments shed there).
    """

    A: jax.Array
    B: jax.Array
    A_te: jax.Array
    B_te: jax.Array
    ac: jax.Array
    x_hat: jax.Array
    y_hat: jax.Array
    z_hat: jax.Array
    chord: jax.Array
    width: jax.Array
    edges: jax.Array
    edges_te: jax.Array
    edge_chord: jax.Array
    edge_width: jax.Array

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def control_points(self, model: Literal["VSM", "LLT"]) -> jax.Array:
        """Three-quarter chord (``"VSM"``) or quarter chord (``"LLT"``) points."""
        if model == "LLT":
            return self.ac
        return self.ac + 0.5 * self.chord[:, None] * self.x_hat


def parametric_sections(spec: SurfaceSpec, p: dict, t: np.ndarray, xp=jnp):
    """Sections of a parametric surface: leading edge (n, 3), chord (n,), twist (n,) at
    the static stations t (n,) ∈ [−1, 1]; ``xp``: ``numpy`` for concrete parameters on
    the host (no eager XLA dispatch)."""
    eta = np.abs(t)
    sign = np.sign(t) if spec.mirror else np.ones_like(t)
    half = p["span"] / 2 if spec.mirror else p["span"]
    c_root = p["root_chord"]
    if spec.planform == "elliptic":
        chord = c_root * xp.asarray(np.sqrt(np.clip(1 - eta**2, 0.0, None)))
    elif spec.planform == "rectangular":
        chord = c_root * xp.ones_like(xp.asarray(eta))
    else:
        chord = c_root + (p["tip_chord"] - c_root) * eta
    s = eta * half  # spanwise distance, projected
    x_qc = c_root / 4 + s * xp.tan(p["sweep"])
    x_le = x_qc - chord / 4
    if spec.vertical:
        y = xp.zeros_like(s) - s * xp.tan(p["dihedral"])
        z = s
    else:
        y = sign * s
        z = s * xp.tan(p["dihedral"])
    le = p["origin"] + xp.stack([x_le, y, z], axis=-1)
    twist = p["incidence"] + p["twist"] * eta
    return le, chord, twist


def explicit_sections(spec: SurfaceSpec, p: dict, t: np.ndarray, xp=jnp):
    """Sections of an explicit surface: leading edge (n, 3), chord (n,), twist (n,),
    interpolated piecewise-linearly between the given sections at the static stations
    t (n,)."""
    s = np.asarray(spec.section_s)
    src = np.asarray(spec.section_src)
    flip = np.where(np.asarray(spec.section_flip), -1.0, 1.0)
    le = p["leading_edge"][src] * xp.asarray(np.stack([np.ones_like(flip), flip, np.ones_like(flip)], -1))
    chord = p["chord"][src]
    twist = p["twist"][src]
    i = np.clip(np.searchsorted(s, t, side="right") - 1, 0, s.size - 2)
    w = np.clip((t - s[i]) / (s[i + 1] - s[i]), 0.0, 1.0)

    def lerp(v):
        wv = w.reshape((-1,) + (1,) * (v.ndim - 1))
        return (1 - wv) * v[i] + wv * v[i + 1]

    return lerp(le), lerp(chord), lerp(twist)


def surface_sections(spec: SurfaceSpec):
    """The section function of ``spec``: :func:`parametric_sections` or
    :func:`explicit_sections`, both ``(spec, p, t, xp=jnp) → (le, chord, twist)``."""
    return parametric_sections if spec.kind == "parametric" else explicit_sections


def surface_panels(spec: SurfaceSpec, p: dict, xp=jnp) -> dict:
    """The panel arrays of one surface (the fields of :class:`Panels`, a mapping),
    from its parameters ``p`` in namespace ``xp``."""
    edge_t, mid_t = spec.stations()
    runs = spec.runs()
    if len(runs) == 1:
        return _strip_panels(spec, p, edge_t, mid_t, xp)
    # A root gap: each half is its own strip of horseshoes (edges of its own).
    parts, e = [], 0
    for a, b in runs:
        parts.append(_strip_panels(spec, p, edge_t[e : e + b - a + 1], mid_t[a:b], xp))
        e += b - a + 1
    return {k: xp.concatenate([q[k] for q in parts], axis=0) for k in parts[0]}


def _strip_panels(spec: SurfaceSpec, p: dict, edge_t: np.ndarray, mid_t: np.ndarray, xp=jnp):
    """Panels of one unbroken strip, edges at the stations edge_t (static)."""
    sections = surface_sections(spec)
    le_e, c_e, th_e = sections(spec, p, edge_t, xp=xp)
    le_m, c_m, th_m = sections(spec, p, mid_t, xp=xp)

    ex = np.array([1.0, 0.0, 0.0])
    # Spanwise direction of each panel, projected normal to x (streamwise sections).
    d_le = le_e[1:] - le_e[:-1]
    span_vec = xp.stack([xp.zeros_like(d_le[:, 0]), d_le[:, 1], d_le[:, 2]], axis=-1)
    width = _norm(span_vec, xp)
    c_pad = xp.concatenate([c_m[:1], c_m, c_m[-1:]])
    edge_chord = 0.5 * (c_pad[:-1] + c_pad[1:])
    w_pad = xp.concatenate([width[:1], width, width[-1:]])
    edge_width = 0.5 * (w_pad[:-1] + w_pad[1:])
    y_hat = span_vec * (1.0 / width)[:, None]
    n_mid = xp.stack([xp.zeros_like(y_hat[:, 0]), -y_hat[:, 2], y_hat[:, 1]], axis=-1)  # x̂ × ŷ
    # Edge normals: mean of the adjacent panels' normals (ends: their only panel).
    n_pad = xp.concatenate([n_mid[:1], n_mid, n_mid[-1:]], axis=0)
    n_edge = _unit(n_pad[:-1] + n_pad[1:], xp)

    def chord_dir(theta, n):
        return xp.cos(theta)[:, None] * ex - xp.sin(theta)[:, None] * n

    cd_e = chord_dir(th_e, n_edge)
    qc_e = le_e + 0.25 * c_e[:, None] * cd_e
    te_e = le_e + c_e[:, None] * cd_e
    x_hat = chord_dir(th_m, n_mid)
    z_hat = xp.sin(th_m)[:, None] * ex + xp.cos(th_m)[:, None] * n_mid
    # The aerodynamic centre lies on the panel's own bound vortex, at the fraction of
    # the panel where its station sits: a panel that spans a dihedral kink (the root
    # panel of an odd panel count) is straight from A to B, and a point off that line
    # would see its own bound vortex.
    frac = xp.asarray((mid_t - edge_t[:-1]) / (edge_t[1:] - edge_t[:-1]))[:, None]
    ac = (1 - frac) * qc_e[:-1] + frac * qc_e[1:]
    return dict(
        A=qc_e[:-1], B=qc_e[1:], A_te=te_e[:-1], B_te=te_e[1:], ac=ac,
        x_hat=x_hat, y_hat=y_hat, z_hat=z_hat, chord=c_m, width=width,
        edges=qc_e, edges_te=te_e, edge_chord=edge_chord, edge_width=edge_width,
    )  # fmt: skip


def surface_ends(spec: SurfaceSpec, p: dict) -> list[tuple[np.ndarray, float]]:
    """Leading edge (3,) and chord of the end sections of each unbroken strip of a
    surface (host NumPy, for static checks on concrete parameters)."""
    edge_t, _ = spec.stations()
    sections = surface_sections(spec)
    p = {k: np.asarray(v) for k, v in p.items()}
    out, e = [], 0
    for a, b in spec.runs():
        t = np.array([edge_t[e], edge_t[e + b - a]])
        le, chord, _ = sections(spec, p, t, xp=np)
        out += [(np.asarray(le[k]), float(chord[k])) for k in (0, 1)]
        e += b - a + 1
    return out


def build_panels(kite: Kite, xp=None) -> Panels:
    """Discretise every surface of ``kite`` and concatenate the panels.

    Pure and jittable; differentiable in all of ``kite.params``. ``xp=None``: when no
    surface parameter is a tracer, built in NumPy on the host and returned as jax
    arrays (concrete, also inside a trace), else traced in ``jax.numpy``; ``xp=numpy``
    returns the NumPy arrays. Both give the same numbers to rounding (the same
    operations).
    """
    params = [kite.params[s.name] for s in kite.spec.surfaces]
    if xp is None:
        if is_traced(params):
            xp = jnp
        else:
            # Op by op in jnp, outside jit each operation dispatches alone and compiles
            # on first use (over a hundred small programs the first time).
            host = build_panels(kite, np)
            with jax.core.eval_context():
                return jax.device_put(host)
    if xp is np:
        params = [{k: np.asarray(v) for k, v in p.items()} for p in params]
    parts = [surface_panels(s, p, xp) for s, p in zip(kite.spec.surfaces, params, strict=True)]
    panels = Panels(**{k: xp.concatenate([p[k] for p in parts], axis=0) for k in parts[0]})
    if xp is np:
        return panels
    # Fused into their (M, N) consumers, XLA would evaluate the stations' sin/cos once
    # per matrix entry (awevsm._xla).
    return materialize(panels)
