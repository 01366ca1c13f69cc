"""One aerodynamic analysis: geometry → vortex system → Γ solve → loads.

:func:`solve` is the public entry point. It is jitted once per kite *structure* and
solver options; kite parameters and the state are traced arrays, so a new α, a new span
or a new batch under ``vmap`` reuses the compiled code.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import functools
import itertools
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from awevsm import _compile, _flat, _implicit
from awevsm._math import atan2, cross3, dot3
from awevsm.errors import InputError
from awevsm.memory import check_memory
from awevsm.vsm import polars as _polars
from awevsm.vsm import vortex
from awevsm.vsm import wake as _wake
from awevsm.vsm.circulation import (
    BATCHED,
    SolverOptions,
    Status,
    _Static,
    chord_solve_batch,
    induced,
    jacobian,
    solve_gamma,
)
from awevsm.vsm.geometry import (
    Kite,
    Panels,
    airfoil_blend,
    build_panels,
    control_matrix,
    edge_component,
    edge_left,
    panel_component,
    polar_control_problems,
    reference_values,
)
from awevsm.vsm.loads import coefficients, panel_forces, rotation_cm
from awevsm.vsm.parasitic import parasitic_loads
from awevsm.vsm.state import State

__all__ = ["Result", "VortexSystem", "solve", "prepare_theta", "known_geometry", "vortex_system"]


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Result:
    """Outcome of one solve. Coefficients are 0-d arrays; distributions are (N,).

    :func:`solve` and :func:`awevsm.solve_frozen` called on concrete inputs return
    read-only NumPy arrays, views of one host buffer (:func:`pack`); called inside
    ``jit``, ``vmap``, ``grad`` or ``jacfwd``, traced jax arrays.

    Attributes:
        CL, CD, CY: lift, drag, side-force coefficients (stability/wind axes, CY body y).
        Cl, Cm, Cn: body-axis roll, pitch, yaw moment coefficients about the reference
            point (AVL sign conventions). ``Cl_s``, ``Cn_s`` in stability axes.
        CDi_ff: induced drag from the Trefftz plane (far wake). CD is the near-field
            drag (Kutta–Joukowski at the aerodynamic centres plus profile drag); for
            swept lifting lines the near-field induced part is too low (see
            docs/solver.md), and CDi_ff is the one to use for induced drag.
        force, moment: total force [N] and moment [N m] in geometry axes.
        gamma: circulation Γ per panel [m²/s].
        alpha_eff: effective angle at each control point [rad].
        cl: section lift coefficient per panel (polar plus ΔC_L).
        ac: aerodynamic centres (N, 3) [m].
        status: convergence status of the Γ solve.
        CD_parasitic: the drag of the kite's ``[[parasitic]]`` items alone
            (``awevsm.vsm.parasitic``), along V̂∞ (0 without items). CL … Cn_s, force and
            moment include those items; CD minus CD_parasitic is the wing's VSM drag
            (Kutta–Joukowski, section drag and any surface ``cd0``).
    """

    CL: jax.Array
    CD: jax.Array
    CY: jax.Array
    Cl: jax.Array
    Cm: jax.Array
    Cn: jax.Array
    Cl_s: jax.Array
    Cn_s: jax.Array
    CDi_ff: jax.Array
    force: jax.Array
    moment: jax.Array
    gamma: jax.Array
    alpha_eff: jax.Array
    cl: jax.Array
    ac: jax.Array
    status: Status
    CD_parasitic: jax.Array

    @property
    def converged(self):
        return self.status.converged

    @property
    def residual(self):
        return self.status.residual

    @property
    def iterations(self):
        return self.status.iterations

    def __getattr__(self, name):
        # Called only for attributes not set: the fields of a Result from ``unpack``,
        # which holds a packed host buffer and makes each field when first read.
        buffer = self.__dict__.get("_buffer")
        if buffer is None or name not in _FIELDS:
            raise AttributeError(f"'Result' object has no attribute {name!r}")
        value = _host_field(buffer, name)
        object.__setattr__(self, name, value)
        return value

    def coefficients(self) -> dict:
        """The six coefficients as a dict of arrays."""
        return {k: getattr(self, k) for k in ("CL", "CD", "CY", "Cl", "Cm", "Cn")}


_SCALARS = ("CL", "CD", "CY", "Cl", "Cm", "Cn", "Cl_s", "Cn_s", "CDi_ff")
_FIELDS = frozenset(f.name for f in dataclasses.fields(Result))


def pack(result: Result) -> jax.Array:
    """A :class:`Result` as one float64 vector of length 19 + 6N.

    Layout: the nine coefficients in ``_SCALARS`` order, converged (1.0/0.0), residual,
    iterations, ``force`` (3), ``moment`` (3), ``gamma``, ``alpha_eff``, ``cl`` (N
    each), ``ac`` (N × 3, row-major), ``CD_parasitic`` (last, so that the rows before
    it keep their places). A compiled call pays for every output buffer
    it returns, about 3 µs each for a 31-panel solve, which is 50 µs for a Result's 18
    (docs/solver.md, Performance), so the eager entry points return this one buffer.
    """
    s = result.status
    head = jnp.stack([
        *(getattr(result, k) for k in _SCALARS),
        s.converged.astype(jnp.float64), s.residual, s.iterations.astype(jnp.float64),
    ])  # fmt: skip
    parts = (
        head, result.force, result.moment, result.gamma, result.alpha_eff, result.cl, result.ac.ravel(),
        result.CD_parasitic[None],
    )  # fmt: skip
    return jnp.concatenate(parts)


def unpack(packed) -> Result:
    """The :class:`Result` held in ``pack``'s vector.

    A traced vector (inside ``jit``, ``vmap``, ``grad`` …) gives traced fields. A
    concrete one gives a Result whose fields are read-only NumPy views of its buffer
    (zero-copy on the CPU), each made when first read (``Result.__getattr__``): a jax
    array per field would cost a dispatch per field, and even the views cost 15–25 µs
    for all 18 right after a solve, more than reading the few a caller needs.
    """
    if isinstance(packed, jax.core.Tracer):
        n = (packed.shape[-1] - 19) // 6
        f = [packed[..., i] for i in range(12)]
        f[9], f[11] = f[9] != 0, f[11].astype(jnp.int32)
        f += [packed[..., sl] for sl in _layout(n)]
        f[-1] = f[-1].reshape(*packed.shape[:-1], n, 3)
        return Result(*f[:9], *f[12:], status=Status(*f[9:12]), CD_parasitic=packed[..., -1])
    r = object.__new__(Result)
    object.__setattr__(r, "_buffer", np.asarray(packed))
    return r


def _host_field(a: np.ndarray, name: str):
    """Field ``name`` of the Result packed in the host array ``a``."""
    i = _SCALAR_INDEX.get(name)
    if i is not None:
        return a[i, ...]
    if name == "status":
        converged, iterations = np.asarray(a[9] != 0), np.asarray(a[11], dtype=np.int32)
        converged.flags.writeable = iterations.flags.writeable = False  # as the views are
        return Status(converged, a[10, ...], iterations)
    if name == "CD_parasitic":
        return a[-1, ...]
    n = (a.shape[0] - 19) // 6
    k = _ARRAY_FIELDS.index(name)
    v = a[_layout(n)[k]]
    return v.reshape(n, 3) if name == "ac" else v


_SCALAR_INDEX = {k: i for i, k in enumerate(_SCALARS)}
_ARRAY_FIELDS = ("force", "moment", "gamma", "alpha_eff", "cl", "ac")


@functools.cache
def _layout(n: int) -> tuple[slice, ...]:
    """The slices of ``force``, ``moment``, ``gamma``, ``alpha_eff``, ``cl``, ``ac``."""
    ends = (12, 15, 18, 18 + n, 18 + 2 * n, 18 + 3 * n, 18 + 6 * n)  # CD_parasitic after
    return tuple(slice(a, b) for a, b in itertools.pairwise(ends))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class VortexSystem:
    """The state-independent vortex system of a kite with the wake along body x
    (``wake="body"``): arrays, a pytree.

    Attributes:
        panels: the panels (:func:`awevsm.build_panels`).
        ref: reference values (area, span, chord, point).
        cp: control points (N, 3) [m].
        matrices: (7N, N), the matrices that multiply Γ, stacked so that one product
            gives every induced quantity of a solve: the induction matrix at the
            control points (three components, with the VSM self-term), at the
            aerodynamic centres (three), and the Trefftz-plane drag matrix
            (``vortex.trefftz_matrix``). Read them as :attr:`aic`, :attr:`aic_ac`
            and :attr:`q_ff`.
    """

    panels: Panels
    ref: dict
    cp: jax.Array
    matrices: jax.Array

    def _block(self, k):
        n = self.matrices.shape[-1]
        return self.matrices[k * n : (k + 1) * n]

    @property
    def aic(self) -> tuple:
        """Induction matrix at the control points, three (N, N) components."""
        return tuple(self._block(k) for k in range(3))

    @property
    def aic_ac(self) -> tuple:
        """Induction matrix at the aerodynamic centres, three (N, N) components."""
        return tuple(self._block(k) for k in range(3, 6))

    @property
    def q_ff(self) -> jax.Array:
        """Trefftz-plane drag matrix (N, N): D_ff = −½ Γ·Q Γ."""
        return self._block(6)


def _check_body(options: SolverOptions):
    if options.wake != "body":
        raise InputError(
            "options.wake",
            options.wake,
            '"body": only with the legs along x is the vortex system independent of the state',
        )


def vortex_system(kite: Kite, options: SolverOptions, panels: Panels | None = None) -> VortexSystem:
    """The :class:`VortexSystem` of ``kite`` (``options.wake`` must be ``"body"``)."""
    _check_body(options)
    panels, ref, cp, aic, aic_ac = _vortex_system(kite, None, options, panels)
    q_ff = _trefftz_matrix(kite, panels, None, options)
    return VortexSystem(panels, ref, cp, jnp.concatenate([*aic, *aic_ac, q_ff], axis=0))


def _aic(points, kite: Kite, panels: Panels, state: State, options: SolverOptions, on_ac=False):
    """Induction matrix ``(AIC_x, AIC_y, AIC_z)``, each (M, N), at one point per row.

    ``on_ac``: True when the points are the panels' aerodynamic centres, or a static
    (M, N) mask of the (point, panel) pairs where the point lies on the panel's bound
    vortex (see ``vortex.induction_components``).
    """
    spec = kite.spec
    surf = panel_component(spec)
    return vortex.induction_components(
        points, panels, _wake_dir(state, options), options.core, options.filaments, edge_left(spec),
        point_surface=_point_surface(surf, points.shape[0]), panel_surface=surf,
        edge_surface=edge_component(spec), core_cross=options.core_cross, skip_own_bound=on_ac,
    )  # fmt: skip


def _aic_fixed(points, kite: Kite, panels: Panels, options: SolverOptions, on_ac=False):
    """The wake-direction-independent parts of :func:`_aic` (``vortex.induction_fixed``)."""
    spec = kite.spec
    surf = panel_component(spec)
    return vortex.induction_fixed(
        points, panels, options.core, options.filaments, edge_left(spec),
        point_surface=_point_surface(surf, points.shape[0]), panel_surface=surf,
        edge_surface=edge_component(spec), core_cross=options.core_cross, skip_own_bound=on_ac,
    )  # fmt: skip


def _point_surface(surf: np.ndarray, m: int) -> np.ndarray:
    return surf if m == surf.shape[0] else np.concatenate([surf] * (m // surf.shape[0]))


def _induction_points(panels: Panels, options: SolverOptions, cp, with_ac: bool):
    """The points of :func:`_induction` and their ``on_ac`` mask: the control points,
    and (VSM, ``with_ac``) the aerodynamic centres after them, one kernel over 2N
    points (LLT: the control points are the aerodynamic centres)."""
    if options.model == "LLT":
        return cp, True
    if not with_ac:
        return cp, False
    n = panels.n
    own = np.zeros((2 * n, n), dtype=bool)
    own[n:] = np.eye(n, dtype=bool)
    return jnp.concatenate([cp, panels.ac]), own


def _induction_fixed(kite: Kite, panels: Panels, options: SolverOptions, cp, with_ac: bool):
    """:func:`_aic_fixed` at the points of :func:`_induction`."""
    points, on_ac = _induction_points(panels, options, cp, with_ac)
    return _aic_fixed(points, kite, panels, options, on_ac)


def _induction(
    kite: Kite, panels: Panels, state: State, options: SolverOptions, cp, with_ac: bool, fixed=None
):
    """The induction matrices at the control points and (``with_ac``) at the
    aerodynamic centres: from their fixed parts where given (:func:`known_geometry`),
    else in one pass (``vortex.induction_components``)."""
    if fixed is None:
        points, on_ac = _induction_points(panels, options, cp, with_ac)
        aic = _aic(points, kite, panels, state, options, on_ac)
    else:
        aic = vortex.induction_from_fixed(fixed, _wake_dir(state, options), edge_left(kite.spec))
    if options.model == "LLT":
        return aic, aic
    if not with_ac:
        return aic, None
    n = panels.n
    return tuple(a[:n] for a in aic), tuple(a[n:] for a in aic)


def _self_term(aic, panels: Panels):
    """The VSM self-term added to the control points' matrix: the 2-D polar already
    holds the bound vortex's own 2-D downwash at 3/4 c."""
    self_2d = panels.z_hat / (jnp.pi * panels.chord)[:, None]
    # jnp.eye, not a NumPy constant: XLA fuses the iota into the sums (and their
    # jacfwd tangents); an (N, N) literal measured 14 % slower jacfwd at 200 panels.
    eye = jnp.eye(panels.n)
    return tuple(a + eye * self_2d[:, k][:, None] for k, a in enumerate(aic))


@dataclasses.dataclass(frozen=True)
class _PointsWake:
    """``wake.WakeProvider`` of the one-pass kernel: ``f = (points, panels)``."""

    left: tuple
    n_edges: int
    core: float
    filaments: int
    core_cross: float
    point_surface: tuple
    edge_surface: tuple

    def origins(self, f):
        points, panels = f
        return vortex.semi_origins(
            points, panels, self.core, self.filaments, np.asarray(self.point_surface),
            np.asarray(self.edge_surface), self.core_cross,
        )  # fmt: skip


@dataclasses.dataclass(frozen=True)
class _FixedWake:
    """``wake.WakeProvider`` of the cached parts (``vortex.induction_fixed``):
    ``f`` is ``(r, u, d2_edge)`` at the rows of one set of points."""

    left: tuple
    n_edges: int

    def origins(self, f):
        return f


def _fixed_origins(fixed, rows: slice):
    _, (r, u), d2 = fixed
    return tuple(x[rows] for x in r), tuple(x[rows] for x in u), d2 if d2.shape[0] == 1 else d2[rows]


def _wakes(kite: Kite, panels: Panels, state: State, options: SolverOptions, cp, fixed=None):
    """``(wake_cp, wake_ac)``: the :class:`awevsm.vsm.wake.Wake` of the control points and
    of the aerodynamic centres with the wake along V∞; ``(None, None)`` with the wake
    along x, where nothing depends on the state."""
    if options.wake == "body":
        return None, None
    spec = kite.spec
    left = tuple(int(i) for i in edge_left(spec))
    n_edges = panels.edges.shape[0]
    w = _wake_dir(state, options)
    n = panels.n
    if options.model == "LLT":  # the control points are the aerodynamic centres
        points = ((slice(0, n), cp),)
    else:
        points = ((slice(0, n), cp), (slice(n, 2 * n), panels.ac))
    if fixed is not None:
        out = [_wake.Wake(_FixedWake(left, n_edges), _fixed_origins(fixed, rows), w) for rows, _ in points]
    else:
        surf = tuple(int(i) for i in panel_component(spec))
        provider = _PointsWake(
            left, n_edges, options.core, options.filaments, options.core_cross, surf,
            tuple(int(i) for i in edge_component(spec)),
        )  # fmt: skip
        out = [_wake.Wake(provider, (p, panels), w) for _, p in points]
    return out[0], out[-1]


def _wake_dir(state: State, options: SolverOptions):
    if options.wake == "body":
        return jnp.array([1.0, 0.0, 0.0])
    return state.velocity / state.airspeed


def _local_wind(points, state: State, ref):
    omega = state.omega(ref["span"], ref["chord"])
    return state.velocity[None, :] - cross3(omega[None, :], points - ref["point"][None, :])


def _control_vector(kite: Kite, state: State):
    """``state.controls`` checked against the kite's controls; empty means all zero."""
    names = kite.spec.control_names
    u = jnp.asarray(state.controls, dtype=float)
    if u.shape == (len(names),):
        return u
    if u.shape == (0,):
        return jnp.zeros(len(names))
    raise InputError(
        "controls",
        tuple(u.shape),
        f"{len(names)} values in the kite's control order {list(names)}" if names else
        "no control inputs (the kite has no [[controls]])",
    )  # fmt: skip


def _thin_flap(chord_fraction: np.ndarray):
    """Thin-airfoil plain flap: (τ, k_m) with Δc_l = 2π τ δ and Δc_m,c/4 = k_m δ.

    Hinge at x/c = 1 − E, cos θ_h = 2E − 1: τ = 1 − (θ_h − sin θ_h)/π and
    k_m = −½ sin θ_h (1 − cos θ_h) (e.g. E = 0.25: τ = 0.609, k_m = −0.650).
    """
    th = np.arccos(2 * np.asarray(chord_fraction, float) - 1)
    return 1 - (th - np.sin(th)) / np.pi, -0.5 * np.sin(th) * (1 - np.cos(th))


def control_effects(kite: Kite, state: State):
    """Per-panel effect of ``state.controls``: ``(Δc_l, Δc_m, δ)``, each (N,) or None.

    ``model = "delta_cl"`` controls add their input (times the gain and coverage of
    :func:`awevsm.vsm.geometry.control_matrix`) to the section c_l. ``model = "polar"``
    controls set the flap deflection δ [rad] fed to the δ-polars; on thin airfoils
    (which have no δ-polar) thin-airfoil flap theory gives Δc_l and Δc_m instead.
    δ is None when the kite has no polar controls, Δc_m when no thin airfoil has one.
    """
    spec = kite.spec
    n = spec.n_panels
    u = _control_vector(kite, state)
    dcl = jnp.zeros(n) + 0.0 * jnp.sum(state.controls)
    if not spec.controls:
        return dcl, None, None
    B = control_matrix(spec)
    polar = np.array([c.model == "polar" for c in spec.controls])
    dcl = dcl + jnp.asarray(B * ~polar) @ u
    if not polar.any():
        return dcl, None, None
    Bd = B * polar
    problems = polar_control_problems(spec, kite.polars)
    if problems:
        c, foil = problems[0]
        raise InputError(
            f"controls[{c}].model", "polar",
            f'"delta_cl", or airfoils with δ-polars (a delta_deg column) on its panels ({foil!r} has none)',
        )  # fmt: skip
    idx, w = airfoil_blend(spec)
    thin = kite.polars.thin
    delta = jnp.asarray(Bd) @ u
    thin_w = (1 - w) * thin[idx[:, 0]] + w * thin[idx[:, 1]]
    if not thin_w.any():
        return dcl, None, delta
    tau, k_m = _thin_flap([c.chord_fraction for c in spec.controls])
    dcl = dcl + jnp.asarray(thin_w[:, None] * Bd * 2 * np.pi * tau[None, :]) @ u
    dcm = jnp.asarray(thin_w[:, None] * Bd * k_m[None, :]) @ u
    return dcl, dcm, delta


def _delta_cl(kite: Kite, state: State, n: int):
    """Δc_l per panel from the controls (see :func:`control_effects`)."""
    return control_effects(kite, state)[0]


def _static(kite: Kite, options: SolverOptions) -> _Static:
    """The solver's static data: airfoil indices (pairs and weights when blended)."""
    idx, w = airfoil_blend(kite.spec)
    if np.all(idx[:, 0] == idx[:, 1]):
        return _Static(tuple(int(i) for i in idx[:, 0]), options)
    return _Static(tuple((int(a), int(b)) for a, b in idx), options, tuple(float(x) for x in w))


def prepare_theta(kite: Kite, state: State, options: SolverOptions, panels: Panels | None = None):
    """Everything the Γ residual needs, as a differentiable pytree.

    Returns ``(panels, ref, theta)``; ``theta["aic"]`` is the induction matrix at the
    control points as three (N, N) components (``solver.solve_gamma``).
    """
    return _prepare(kite, state, options, panels, with_ac=False)[:3]


def _prepare(kite: Kite, state: State, options: SolverOptions, panels=None, with_ac=True, fixed=None):
    """``(panels, ref, theta, aic_ac, wake_ac)``; with the wake along V∞, ``theta["wake"]``
    and ``wake_ac`` carry the matrices' dependence on the wake direction (:func:`_wakes`)."""
    panels, ref, cp, aic, aic_ac = _vortex_system(kite, state, options, panels, with_ac, fixed)
    theta = _point_theta(kite, state, panels, ref, cp, aic)
    wake_cp, wake_ac = _wakes(kite, panels, state, options, cp, fixed)
    if wake_cp is not None:
        theta["wake"] = wake_cp
    return panels, ref, theta, aic_ac, wake_ac


def _vortex_system(kite: Kite, state: State, options: SolverOptions, panels=None, with_ac=True, fixed=None):
    """Geometry and induction matrices; ``state`` enters only through the wake direction.

    ``panels`` and ``fixed`` (:func:`_induction_fixed`) are built here unless given."""
    panels = build_panels(kite) if panels is None else panels
    ref = reference_values(kite, panels)
    cp = panels.control_points(options.model)
    aic, aic_ac = _induction(kite, panels, state, options, cp, with_ac, fixed)
    if options.model == "VSM":
        aic = _self_term(aic, panels)
    return panels, ref, cp, aic, aic_ac


def _point_theta(kite: Kite, state: State, panels: Panels, ref, cp, aic):
    """The Γ problem of one operating point on a given vortex system."""
    return {**_shared_theta(kite, panels, aic), **_point_data(kite, state, panels, ref, cp)}


def _shared_theta(kite: Kite, panels: Panels, aic):
    """The entries of the Γ problem that do not depend on the state."""
    return dict(aic=aic, x_hat=panels.x_hat, z_hat=panels.z_hat, chord=panels.chord, polars=kite.polars)


def _point_data(kite: Kite, state: State, panels: Panels, ref, cp):
    """The entries of the Γ problem that depend on the state (``solver.BATCHED``)."""
    v_cp = _local_wind(cp, state, ref)
    v_perp = jnp.sqrt(dot3(v_cp, panels.x_hat) ** 2 + dot3(v_cp, panels.z_hat) ** 2 + 1e-30)
    dcl, _, delta = control_effects(kite, state)
    out = dict(v_cp=v_cp, v_perp=v_perp, delta_cl=dcl)
    if delta is not None:
        out["delta"] = delta
    return out


@partial(jax.jit, static_argnames=("options",))
def _solve(kite: Kite, state: State, options: SolverOptions, gamma0=None, geometry=None) -> Result:
    if isinstance(geometry, VortexSystem):
        return _solve_on(geometry, kite, state, options, gamma0)
    panels, fixed = (None, None) if geometry is None else geometry
    panels, ref, theta, aic_ac, wake_ac = _prepare(kite, state, options, panels, fixed=fixed)
    static = _static(kite, options)
    gamma, status = solve_gamma(static, theta, gamma0)
    return _loads(kite, state, options, static, panels, ref, theta, aic_ac, gamma, status, wake_ac=wake_ac)


def _solve_on(system: VortexSystem, kite: Kite, state: State, options: SolverOptions, gamma0=None) -> Result:
    """Newton on a known vortex system (the wake along x): the induction matrices, the
    self-term and the Trefftz matrix are not rebuilt, and one product of
    ``system.matrices`` gives the loads' induced velocities and the Trefftz drag."""
    static = _static(kite, options)
    theta = _point_theta(kite, state, system.panels, system.ref, system.cp, system.aic)
    gamma, status = solve_gamma(static, theta, gamma0)
    return _loads(
        kite, state, options, static, system.panels, system.ref, theta, system.aic_ac, gamma, status,
        stacked=system.matrices,
    )  # fmt: skip


@partial(jax.jit, static_argnames=("options",))
def _solve_packed(kite: Kite, state: State, options: SolverOptions, gamma0=None, geometry=None) -> jax.Array:
    return pack(_solve(kite, state, options, gamma0, geometry))


def _solve_flat_impl(buffers, state: State, gamma0, options: SolverOptions, layout) -> jax.Array:
    """:func:`_solve_packed` on a kite and its cached geometry held as a few buffers
    (:func:`_known`, ``awevsm._flat``): at 31 panels, 41 arrays become 11 buffers (17
    arguments with the state's six, against 47)."""
    kite, geometry = _flat.unpack(buffers, layout)
    return pack(_solve(kite, state, options, gamma0, geometry))


#: The concrete solve's program, in tiers (``awevsm._compile``).
_solve_flat = _compile.Program(_solve_flat_impl, ("options", "layout"), name="awevsm.solve")

#: Order of the state vector x of :func:`state_jacobian`: α, β, V, ρ, p̂, q̂, r̂, then
#: the kite's controls.
STATE_VECTOR = ("alpha", "beta", "airspeed", "rho", "p", "q", "r")


def state_at(x) -> State:
    """The :class:`State` of a state vector (:data:`STATE_VECTOR`)."""
    return State(alpha=x[0], beta=x[1], airspeed=x[2], rho=x[3], rates=x[4:7], controls=x[7:])


def _state_jacobian_impl(buffers, x, options: SolverOptions, layout):
    """``(pack(result), ∂pack/∂x, [S_ref, b_ref, c_ref, x_ref])`` at the state vector x
    (:data:`STATE_VECTOR`), by ``jax.jacfwd`` through the implicit solve."""
    kite, geometry = _flat.unpack(buffers, layout)

    def f(x):
        p = pack(_solve.__wrapped__(kite, state_at(x), options, None, geometry))
        return p, p

    J, value = jax.jacfwd(f, has_aux=True)(x)
    ref = reference_values(kite, geometry[0] if isinstance(geometry, tuple) else geometry.panels)
    return value, J, jnp.stack([ref["area"], ref["span"], ref["chord"], ref["point"][0]])


#: One program for every first derivative of a concrete solve w.r.t. its state:
#: :func:`awevsm.stability_derivatives`, and ``jax.grad``/``jax.jacfwd`` of
#: :func:`solve` outside ``jit`` (:func:`_solve_ad`).
_state_jacobian = _compile.Program(_state_jacobian_impl, ("options", "layout"), name="awevsm.state_jacobian")


def _host_state_vector(kite: Kite, state: State):
    """The state vector (:data:`STATE_VECTOR`) of a concrete state with scalar fields,
    controls filled with zeros when empty; None for any other state."""
    n_c = len(kite.spec.control_names)
    try:
        head = [np.asarray(getattr(state, k), dtype=float) for k in ("alpha", "beta", "airspeed", "rho")]
        rates, controls = np.asarray(state.rates, dtype=float), np.asarray(state.controls, dtype=float)
    except (TypeError, jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError):
        return None
    if any(h.shape != () for h in head) or rates.shape != (3,) or controls.shape not in ((0,), (n_c,)):
        return None
    return np.concatenate([np.stack(head), rates, controls if controls.size else np.zeros(n_c)])


def state_jacobian(kite: Kite, state: State, options: SolverOptions = SolverOptions()):
    """``(packed, J, ref)`` of :func:`_state_jacobian_impl` for a concrete kite and state
    (NumPy arrays), or None where that program does not apply (a traced or NumPy-leaved
    kite, a batched state)."""
    x = _host_state_vector(kite, state)
    known = None if x is None else _known(kite, options)
    if known is None:
        return None
    buffers, layout = known[1]
    return tuple(np.asarray(a) for a in _state_jacobian(buffers, x, options=options, layout=layout))


def _tangent_parts(tangents: State) -> tuple:
    """The state tangent's fields in :data:`STATE_VECTOR` order, None for a symbolic zero
    or an empty control tangent (the controls then enter at zero)."""
    parts = []
    for k in ("alpha", "beta", "airspeed", "rho", "rates", "controls"):
        t = getattr(tangents, k)
        parts.append(None if _implicit.is_zero(t) or np.shape(t) == (0,) else t)
    return tuple(parts)


@partial(jax.custom_jvp, nondiff_argnums=(3,))
def _solve_ad(kite: Kite, state: State, gamma0, options: SolverOptions) -> Result:
    """:func:`_solve_packed`'s Result, with a derivative rule that, for concrete primals
    (``jax.grad`` or ``jax.jacfwd`` of :func:`solve` called outside ``jit``), takes the
    tangent from the compiled state Jacobian (:data:`_state_jacobian`, shared with
    :func:`awevsm.stability_derivatives`) instead of compiling the differentiated
    solve: the primal comes back on the host and the tangent is J·dx in one small
    compiled program (:func:`_jacobian_times`), linear in dx, so reverse mode
    transposes it. Otherwise (traced primals, a moving kite) the rule is the plain JVP
    of the solve. Γ's guess has no effect on the root: its tangent is ignored, as in
    the solve's own rule."""
    return unpack(_solve_packed(kite, state, options, gamma0))


@jax.jit
def _jacobian_times(J, parts) -> Result:
    """The tangent Result J·t, t the state tangent from :func:`_tangent_parts` (one
    compiled program, so that eager AD dispatches one operation, and its transpose one);
    the status has no tangent (``float0`` zeros)."""
    n_c = J.shape[1] - 7
    sizes = (1, 1, 1, 1, 3, n_c)
    t = jnp.concatenate(
        [
            jnp.zeros(n) if p is None else jnp.reshape(p, (n,)).astype(J.dtype)
            for p, n in zip(parts, sizes, strict=True)
        ]
    )
    r = unpack(J @ t)
    zero = np.zeros((), dtype=jax.dtypes.float0)
    return dataclasses.replace(r, status=Status(zero, r.status.residual, zero))


#: Binds to JAX's eager trace whatever the ambient one (``jax.core.eval_context``).
_eval_context = getattr(jax.core, "eval_context", contextlib.nullcontext)


def _solve_ad_jvp(options, primals, tangents):
    kite, state, gamma0 = primals
    dkite, dstate, _ = tangents
    kite_still = all(
        _implicit.is_zero(t) for t in jax.tree_util.tree_leaves(dkite, is_leaf=_implicit.is_zero)
    )
    concrete = not any(
        isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves((kite, state, gamma0))
    )
    fast = None
    if kite_still and concrete and gamma0 is None:
        # The primals are concrete, but JAX binds by the ambient trace (linearize's under
        # jax.grad): there the Jacobian's program would be partially evaluated, traced
        # and compiled a second time.
        with _eval_context():
            fast = state_jacobian(kite, state, options)
    if fast is not None:
        value, J, _ = fast
        return unpack(value), _jacobian_times(J, _tangent_parts(dstate))
    out = unpack(_solve_packed(kite, state, options, gamma0))
    dout = _implicit.jvp_nonzero(
        lambda a: unpack(_solve_packed(a[0], a[1], options, gamma0)), (kite, state), (dkite, dstate)
    )
    if dout is None:
        dout = jax.tree_util.tree_map(_zero_tangent, out)
    return out, dout


def _zero_tangent(x):
    x = jnp.asarray(x)
    return (
        jnp.zeros(x.shape, x.dtype)
        if jnp.issubdtype(x.dtype, jnp.floating)
        else np.zeros(x.shape, jax.dtypes.float0)
    )


_solve_ad.defjvp(_solve_ad_jvp, symbolic_zeros=True)


def _geometry_impl(kite: Kite, options: SolverOptions):
    panels = build_panels(kite)
    if options.wake == "body":
        return vortex_system(kite, options, panels)
    return panels, _induction_fixed(kite, panels, options, panels.control_points(options.model), True)


#: It runs once per kite: it stays quick (``awevsm._compile``).
_geometry = _compile.Program(_geometry_impl, ("options",), quick_only=True, name="awevsm.vsm.geometry")


#: The state-independent geometry of the concrete kites solved last,
#: ``(id(spec), options, ids of the params' leaves) → (spec, leaves, geometry)``. Spec
#: and leaves are kept, so their ids cannot be reused while cached.
_GEOMETRY_CACHE: collections.OrderedDict = collections.OrderedDict()
_GEOMETRY_CACHE_SIZE = 8
_GEOMETRY_CACHE_BYTES = 256 * 2**20


def known_geometry(kite: Kite, options: SolverOptions):
    """``(panels, fixed)`` of a concrete kite, built once (with ``wake="body"`` its
    whole :class:`VortexSystem`); None for a traced kite.

    A point-by-point solve rebuilds the same geometry at every call: the panels, and
    the parts of the induction matrices that do not depend on the wake direction (the
    bound vortices, the legs to the trailing edge and the point-to-origin vectors of
    the semi-infinite filaments, ``vortex.induction_fixed``), most of the kernel's
    work. They depend only on ``kite.spec``, ``kite.params`` and the options. When
    every leaf of ``params`` is a concrete jax array (immutable), they come from a
    small cache keyed on the identity of the spec and of those arrays, and the solve
    takes them as an input; only the semi-infinite filaments along V∞ are built per
    call. With the wake along body x nothing depends on the state, and the cache holds
    the whole vortex system, Trefftz matrix included (:func:`vortex_system`). A kite
    that is traced (``grad`` or ``vmap`` with respect to its parameters)
    or holds other leaves (NumPy arrays, which can change in place) gets None: its
    geometry is built inside the solve, which gives the same numbers to rounding.
    """
    entry = _known(kite, options)
    return None if entry is None else entry[0]


def _own_buffer(path: str) -> bool:
    """The panel arrays the Newton loop carries (x̂, ẑ, chord) and the output copies
    (the aerodynamic centres) keep their own buffers (``awevsm._flat.pack``): four
    fewer copy kernels per call."""
    return path.endswith((".x_hat", ".z_hat", ".chord", ".ac"))


def _known(kite: Kite, options: SolverOptions):
    """``(geometry, flat)`` of a concrete kite, or None (:func:`known_geometry`).
    ``flat`` is ``(buffers, layout)``: the kite and its geometry as a few buffers
    (``awevsm._flat``), the arguments of :func:`_solve_flat`."""
    # The reference values are leaves too: the moments and the rates' scaling use them.
    leaves = jax.tree_util.tree_leaves((kite.params, kite.reference))
    key = (id(kite.spec), options, *map(id, leaves))
    hit = _GEOMETRY_CACHE.get(key)
    if hit is not None:
        _GEOMETRY_CACHE.move_to_end(key)
        return hit[2]
    if not all(isinstance(x, jax.Array) and not isinstance(x, jax.core.Tracer) for x in leaves):
        return None
    geometry = _geometry(kite, options=options)
    arrays = jax.tree_util.tree_leaves(geometry)
    if any(isinstance(x, jax.core.Tracer) for x in arrays):
        return None  # a concrete kite inside someone's jit: the arrays belong to that trace
    flat = _flat.pack((kite, geometry), alone=_own_buffer)
    entry = (geometry, flat)
    nbytes = sum(x.nbytes for x in arrays) + (0 if flat is None else sum(b.nbytes for b in flat[0]))
    _GEOMETRY_CACHE[key] = (kite.spec, leaves, entry, nbytes)
    while len(_GEOMETRY_CACHE) > 1 and (
        len(_GEOMETRY_CACHE) > _GEOMETRY_CACHE_SIZE
        or sum(v[3] for v in _GEOMETRY_CACHE.values()) > _GEOMETRY_CACHE_BYTES
    ):
        _GEOMETRY_CACHE.popitem(last=False)
    return entry


def _loads(
    kite, state, options, static, panels, ref, theta, aic_ac, gamma, status, stacked=None, wake_ac=None
) -> Result:
    """Section and total loads, coefficients and the far-field drag from a solved Γ.

    ``stacked`` (7N, N): the induction matrices at the control points and at the
    aerodynamic centres and the Trefftz drag matrix in one block
    (:attr:`VortexSystem.matrices`), for one product instead of seven. ``wake_ac`` and
    ``theta["wake"]``: see :func:`_prepare`.
    """
    if stacked is None:
        wake_cp = theta.get("wake")
        w_cp = (
            induced(theta["aic"], gamma) if wake_cp is None else _wake.induced(wake_cp, theta["aic"], gamma)
        )
        w_ac = induced(aic_ac, gamma) if wake_ac is None else _wake.induced(wake_ac, aic_ac, gamma)
        q_gamma = None
    else:
        n = gamma.shape[0]
        w = stacked @ gamma
        w_cp, w_ac, q_gamma = w[: 3 * n].reshape(3, n).T, w[3 * n : 6 * n].reshape(3, n).T, w[6 * n :]
    u_cp = theta["v_cp"] + w_cp
    alpha_cp = atan2(dot3(u_cp, panels.z_hat), dot3(u_cp, panels.x_hat))
    cl, cd, cm = _polars.evaluate(kite.polars, static.index, alpha_cp, theta.get("delta"), static.weight)
    cl = cl + theta["delta_cl"]
    _, dcm, _ = control_effects(kite, state)
    if dcm is not None:
        cm = cm + dcm

    # LLT: the control points are the aerodynamic centres (and no self-term was added).
    cd0 = _surface_cd0(kite)
    if cd0 is not None:
        cd = cd + cd0
    u_ac = _local_wind(panels.ac, state, ref) + w_ac
    # The rotation's chordwise normalwash gradient: its lift is the control point's,
    # its quarter-chord moment is added here (loads.rotation_cm; LLT too).
    cm = cm + rotation_cm(panels, state.omega(ref["span"], ref["chord"]), u_cp)
    f, m_sec = panel_forces(panels, gamma, u_ac, u_cp, cd, cm, state.rho)
    force = jnp.sum(f, axis=0)
    moment = jnp.sum(cross3(panels.ac - ref["point"][None, :], f) + m_sec, axis=0)
    q_inf = 0.5 * state.rho * state.airspeed**2
    items = parasitic_loads(kite.spec.parasitic, kite.params, state, ref)
    if items is None:
        cd_parasitic = jnp.zeros_like(q_inf)
    else:
        force, moment = force + items[0], moment + items[1]
        cd_parasitic = coefficients(items[0], items[1], state.alpha, state.beta, q_inf, ref)["CD"]
    coef = coefficients(force, moment, state.alpha, state.beta, q_inf, ref)
    if q_gamma is None:
        d_ff = vortex.trefftz_drag(
            panels, gamma, _wake_dir(state, options), edge_left(kite.spec), options.core,
            edge_component(kite.spec), panel_component(kite.spec), options.core_cross,
        )  # fmt: skip
    else:
        d_ff = -0.5 * jnp.sum(gamma * q_gamma)
    cdi_ff = state.rho * d_ff / (q_inf * ref["area"])
    return Result(
        **coef, CDi_ff=cdi_ff, force=force, moment=moment, gamma=gamma, alpha_eff=alpha_cp, cl=cl,
        ac=panels.ac, status=status, CD_parasitic=cd_parasitic,
    )  # fmt: skip


def _surface_cd0(kite: Kite):
    """(N,) the surfaces' ``cd0`` (skin friction a polar misses) per panel, or None when
    no surface has one."""
    surfaces = kite.spec.surfaces
    if not any("cd0" in kite.params[s.name] for s in surfaces):
        return None
    return jnp.concatenate([
        jnp.broadcast_to(kite.params[s.name].get("cd0", 0.0), (s.panels,)) for s in surfaces
    ])  # fmt: skip


def _trefftz_matrix(kite, panels, state, options):
    return vortex.trefftz_matrix(
        panels, _wake_dir(state, options), edge_left(kite.spec), options.core,
        edge_component(kite.spec), panel_component(kite.spec), options.core_cross,
    )  # fmt: skip


# --------------------------------------------------------- batches on one vortex system


@partial(jax.jit, static_argnames=("options",))
def reference_inverse(kite: Kite, state: State, options: SolverOptions):
    """Inverse of the Γ Jacobian at the solution of one reference point, (N, N).

    :func:`solve_shared` preconditions every point of a batch with it.
    """
    panels, ref, theta, _, _ = _prepare(kite, state, options, with_ac=False)
    static = _static(kite, options)
    gamma, _ = solve_gamma(static, theta)
    return jnp.linalg.inv(jacobian(static, jax.lax.stop_gradient(gamma), theta))


@partial(jax.jit, static_argnames=("options",))
def solve_shared(kite: Kite, states: State, j_inv, options: SolverOptions, gamma0=None) -> Result:
    """Solve a batch of states (leaves with one leading batch axis) that share one
    vortex system: ``options.wake == "body"``, one kite.

    The induction matrices are built once; the Γ problems of all points are solved
    together by a chord iteration with one shared inverse Jacobian ``j_inv``
    (:func:`reference_inverse`): each step is a few matrix–matrix products over the
    whole batch instead of one LU factorisation per point and step
    (``solver.chord_solve_batch``). Points whose problem is too far from the
    reference to converge are reported as such in ``status``; :func:`awevsm.sweep`
    re-solves them with :func:`solve`. Values only: differentiate :func:`solve`.
    """
    if options.wake != "body":
        raise InputError("options.wake", options.wake, '"body" (a vortex system shared by the batch)')
    first = jax.tree_util.tree_map(lambda x: x[0], states)
    panels, ref, cp, aic, aic_ac = _vortex_system(kite, first, options)
    static = _static(kite, options)
    theta = {
        **_shared_theta(kite, panels, aic),
        **jax.vmap(lambda s: _point_data(kite, s, panels, ref, cp))(states),
    }
    gamma, status = chord_solve_batch(static, theta, j_inv, gamma0)
    return jax.vmap(
        lambda s, th, g, st: _loads(kite, s, options, static, panels, ref, th, aic_ac, g, st),
        in_axes=(0, {k: (0 if k in BATCHED else None) for k in theta}, 0, 0),
    )(states, theta, gamma, status)


def check_inputs(kite, state, options, gamma0=None, concrete: bool = True) -> None:
    """Types always; with ``concrete``, on the host: one operating point (scalar
    angles, speed, density; three rates), ``gamma0`` of shape (N,) and finite, and the
    memory bound (:mod:`awevsm.memory`). Raises :class:`InputError`."""
    if not isinstance(kite, Kite):
        raise InputError(
            "kite", type(kite).__name__, "an awevsm Kite (awevsm.load_kite or awevsm.parse_kite)"
        )
    if not isinstance(state, State):
        raise InputError("state", type(state).__name__, "an awevsm.State (awevsm.State.create)")
    if not isinstance(options, SolverOptions):
        raise InputError("options", type(options).__name__, "an awevsm.SolverOptions")
    if not concrete:
        return
    # Attribute reads: np.ndim/np.shape cost about a µs each, on every solve.
    for name in ("alpha", "beta", "airspeed", "rho"):
        x = getattr(state, name)
        if getattr(x, "ndim", 0) != 0 or isinstance(x, (list, tuple)):
            raise InputError(
                f"state.{name}", np.shape(x),
                "a single operating point, shape () (awevsm.sweep or jax.vmap solve a batch)",
            )  # fmt: skip
    if getattr(state.rates, "shape", None) != (3,):
        raise InputError("state.rates", np.shape(state.rates), "shape (3,): one operating point")
    n = kite.spec.n_panels
    if gamma0 is not None:
        try:
            g = np.asarray(gamma0, dtype=float)
        except (TypeError, ValueError):
            raise InputError("gamma0", type(gamma0).__name__, f"an array of {n} numbers [m²/s]") from None
        if g.shape != (n,):
            raise InputError("gamma0", g.shape, f"shape ({n},): one circulation per panel [m²/s]")
        if not np.all(np.isfinite(g)):
            raise InputError("gamma0", "non-finite values", f"{n} finite circulations [m²/s]")
    check_memory(n, 1)


def solve(kite: Kite, state: State, options: SolverOptions = SolverOptions(), gamma0=None) -> Result:
    """Solve the circulation and loads of ``kite`` at ``state``.

    Pure and jitted (compiled once per kite structure and ``options``), and it works
    under ``jax.vmap``, ``jax.grad`` and ``jax.jacfwd`` with respect to both the kite
    parameters and the state. ``gamma0`` is an optional initial guess (N,) [m²/s]
    (warm start); the default starts from Γ = 0, whose first Newton step is the
    linearised (thin-airfoil) solution.

    Non-convergence is reported in ``result.status``, never raised.

    Called on concrete inputs, outside any transformation, the fields are read-only
    NumPy arrays on the host (views of one buffer: see :func:`pack`); inside ``jit``,
    ``vmap``, ``grad`` or ``jacfwd`` they are traced jax arrays. A concrete kite's
    panels and the state-independent parts of its induction matrices are built once and
    reused by later concrete calls on the same kite and options (:func:`known_geometry`).
    """
    # Under a transformation of the state the one-pass kernel is faster: jax.jacfwd
    # through the cached parts measured 15–17 % slower at 200 panels.
    traced = any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves((state, gamma0)))
    check_inputs(kite, state, options, None if traced else gamma0, concrete=not traced)
    geometry, flat = (None, None) if traced else (_known(kite, options) or (None, None))
    if flat is None:
        if traced:
            return _solve_ad(kite, state, gamma0, options)
        return unpack(_solve_packed(kite, state, options, gamma0, geometry))
    buffers, layout = flat
    return unpack(_solve_flat(buffers, state, gamma0, options=options, layout=layout))
