"""Generalised trim of a kite on a steady circle (the thesis' §4), with the VSM.

The equations, frames and the default initial guess are written out in
``docs/trim.md``; this docstring is the short version.

**Frames.**

* Rotating frame R, origin at the kite's centre of gravity (CG), turning with the kite
  at Ω = U0/R0 about the circle axis: ``x_R`` along the CG's flight velocity, ``y_R``
  radially outward (from the circle axis to the CG), ``z_R = x_R × y_R`` along the
  circle axis, pointing to the ground station's side (the kite's "down"). The kite
  turns left: the circle centre lies on its left wing side, ω = −Ω ẑ_R.
* Body frame B (flight mechanics: x forward, y right, z down) = R pitched by the
  prescribed pitch angle θ about ``y_R`` (nose up positive):
  ``x_B = cos θ x_R − sin θ z_R``, ``z_B = sin θ x_R + cos θ z_R``. No roll, no yaw
  relative to R (the thesis' "rotation matrix with just the pitch angle").
* awevsm geometry axes K (x aft, y right, z up): ``v_B = diag(−1, 1, −1) v_K``.
* Ground frame G (gravity form): x_G downwind, z_G up. The circle axis
  ``a = −ẑ_R = (cos β_e, 0, sin β_e)`` has the elevation β_e; the CG sits at azimuth φ
  on the circle (φ = 0: the top).

**Unknowns** (six): ``U0`` the CG's speed along the circle [m/s] (Ω = U0/R0; it is the
airspeed when there is no wind), ``R0`` the circle radius [m], ``ε_t`` the tether
deformation (end-to-end distance / unstretched length − 1), and the ΔC_L inputs of
the elevator, ailerons and rudder (the kite's ``delta_cl`` controls).

**Equations** (six): forces in R and moments about the CG in B,

    F_aero + F_tether + F_centrifugal + F_gravity = 0,
    M_aero + r_att × F_tether − ω × (I ω) = 0,

with the aerodynamic terms from the VSM (``awevsm.solve`` about the CG, with the
rotation as body rates p̂ = p b/2V, q̂ = q c/2V, r̂ = r b/2V), ``F_centrifugal =
m U0²/R0 ŷ_R`` and the tether from the attachment point to the ground station on the
circle axis. ``gravity=False`` is the thesis' form: no gravity, no mean elevation (the
wind blows along the circle axis). ``gravity=True`` keeps gravity, the elevation β_e
and the azimuth φ (a quasi-steady snapshot at that point of the circle).

**Solver.** Levenberg–Marquardt (:func:`levenberg_marquardt`, jaxopt's algorithm
with one residual-and-Jacobian evaluation per iteration) with the Jacobian from
``jax.jacfwd`` through the VSM, on unknowns scaled by the initial guess, until the
scaled residual ‖r‖∞ ≤ ``tol``. The root has a ``jax.custom_jvp`` rule with an exact
LU tangent solve, so trim sensitivities come from the implicit function theorem in
forward (``jax.jacfwd``) and reverse (``jax.grad``) mode.
"""

from __future__ import annotations

import collections
import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from awevsm import _compile
from awevsm._implicit import root_tangent
from awevsm.checks import RANGES
from awevsm.errors import InputError
from awevsm.flight.tether import LumpedOptions, TetherProperties, lumped_tether, simple_tether
from awevsm.memory import check_memory
from awevsm.vsm import solve as _aero
from awevsm.vsm.circulation import SolverOptions
from awevsm.vsm.geometry import Kite, reference_values
from awevsm.vsm.solve import solve as _vsm_solve
from awevsm.vsm.solve import unpack
from awevsm.vsm.state import State

__all__ = [
    "TrimConditions",
    "TrimOptions",
    "TrimResult",
    "UNKNOWNS",
    "mass_properties",
    "trim",
    "trim_residual",
    "trim_breakdown",
    "initial_guess",
    "trim_sensitivities",
    "levenberg_marquardt",
    "host_levenberg_marquardt",
    "linear_stability",
    "Stability",
    "scale_surface_area",
    "residual_jacobian",
    "parameter_value",
    "SENSITIVITY_PARAMETERS",
    "STABILITY_STATES",
    "validation_case",
]

#: Names of the six unknowns, in the order of ``TrimResult.x``.
UNKNOWNS = ("U0", "R0", "eps_t", "elevator", "aileron", "rudder")

G0 = 9.80665
_D = np.array([-1.0, 1.0, -1.0])  # geometry axes K ↔ body axes B (diagonal)


# --------------------------------------------------------------------- inputs


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class TrimConditions:
    """Operating point of the trim (arrays: differentiable pytree leaves).

    Attributes:
        pitch: prescribed pitch angle θ of the body relative to the rotating frame
            (rotation about y_R, nose up positive) [rad].
        wind: wind speed W [m/s], uniform. Along the circle axis in the thesis' form;
            horizontal (x_G) in the gravity form.
        rho: air density [kg/m³].
        tether: the line (:class:`~awevsm.flight.tether.TetherProperties`); its ``length`` is
            the unstretched length L0.
        g: gravitational acceleration [m/s²] (gravity form only).
        elevation: circle-axis elevation β_e [rad] (gravity form only).
        azimuth: position φ of the CG on the circle, 0 at the top [rad] (gravity form).
    """

    pitch: jax.Array
    wind: jax.Array
    rho: jax.Array
    tether: TetherProperties
    g: jax.Array
    elevation: jax.Array
    azimuth: jax.Array

    @staticmethod
    def create(
        kite: Kite | None = None,
        pitch: float | None = None,
        wind: float = 15.0,
        rho: float = 1.225,
        tether: TetherProperties | dict | None = None,
        g: float = G0,
        elevation: float = 0.4696,
        azimuth: float = 0.0,
    ) -> TrimConditions:
        """Checked constructor. The tether line defaults to the kite's ``[tether]``
        table (``length``, ``EA``, ``diameter``, ``mass_per_length``, ``cd``); keys
        given in ``tether`` (a dict) override it. Defaults: θ the kite file's
        ``[trim] pitch_deg`` (0 without it), W = 15 m/s, ρ = 1.225, β_e = 0.4696 rad
        (26.9°, MegAWES' ``circle_simInput.yaml``)."""
        if pitch is None:
            pitch = 0.0 if kite is None or kite.spec.trim_pitch is None else kite.spec.trim_pitch
        checks = (
            ("pitch", pitch, None), ("wind", wind, "a finite number ≥ 0 m/s"),
            ("rho", rho, f"a finite number in {RANGES['state']['rho'].text(False)}"),
            ("g", g, "a finite number ≥ 0 m/s²"),
            ("elevation", elevation, "a finite number in [-π/2, π/2] rad (±90°)"),
            ("azimuth", azimuth, "a finite number [rad]"),
        )  # fmt: skip
        for name, v, expected in checks:
            if isinstance(v, jax.core.Tracer):
                continue
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise InputError(name, v, expected or "a finite number") from None
            rho_rng = RANGES["state"]["rho"]
            bad = (
                not np.isfinite(v)
                or (name in ("wind", "g") and v < 0)
                or (name == "rho" and not rho_rng.lo <= v <= rho_rng.hi)
                or (name == "elevation" and abs(v) > np.pi / 2)
            )
            if bad:
                raise InputError(name, v, expected or "a finite number")
        if not isinstance(pitch, jax.core.Tracer) and abs(float(pitch)) > np.pi / 3:
            raise InputError("pitch", float(pitch), "|θ| ≤ 60° (radians in the Python API)")
        if not isinstance(tether, TetherProperties):
            line = dict(kite.params.get("tether", {})) if kite is not None else {}
            line.pop("attachment", None)
            line = {k: float(v) for k, v in line.items()}
            line.update(tether or {})
            missing = {"length", "EA", "diameter", "mass_per_length"} - set(line)
            if missing:
                raise InputError(
                    "tether", sorted(missing),
                    "the line properties in the kite file's [tether] table or in tether={...}",
                )  # fmt: skip
            tether = TetherProperties.create(**line)
        f = lambda x: jnp.asarray(x, dtype=float)  # noqa: E731
        return TrimConditions(f(pitch), f(wind), f(rho), tether, f(g), f(elevation), f(azimuth))

    def replace(self, **kw) -> TrimConditions:
        """A copy with fields replaced (``tether_length=…`` etc. set the line's fields)."""
        line = {k[7:]: v for k, v in kw.items() if k.startswith("tether_")}
        kw = {k: jnp.asarray(v, dtype=float) for k, v in kw.items() if not k.startswith("tether_")}
        if line:
            kw["tether"] = self.tether.replace(**line)
        return dataclasses.replace(self, **kw)


@dataclasses.dataclass(frozen=True)
class TrimOptions:
    """Static options of the trim (changing one recompiles).

    Attributes:
        tether: ``"simple"`` (straight elastic line) or ``"lumped"`` (MegAWES'
            quasi-static lumped-mass tether).
        gravity: False: the thesis' form (no gravity, no mean elevation); True: with
            gravity, the elevation and the azimuth of :class:`TrimConditions`.
        tether_drag: the simple tether carries the aerodynamic drag of the straight line
            (moment balance about the ground station; the quarter rule). The lumped
            tether always has drag (set ``cd = 0`` to remove it).
        solver: the VSM's :class:`~awevsm.vsm.circulation.SolverOptions` (``model="VSM"``).
        controls: the kite's control names used as the elevator, aileron and rudder
            unknowns; any other control is held at 0.
        tol: convergence tolerance on the scaled residual ‖r‖∞ (forces / q S,
            moments / q S b or q S c).
        max_iter: Levenberg–Marquardt iteration limit.
        lumped: :class:`~awevsm.flight.tether.LumpedOptions`.
    """

    tether: str = "simple"
    gravity: bool = False
    tether_drag: bool = True
    solver: SolverOptions = SolverOptions()
    controls: tuple[str, str, str] = ("elevator", "aileron", "rudder")
    tol: float = 1e-10
    max_iter: int = 30
    lumped: LumpedOptions = LumpedOptions()

    def __post_init__(self):
        if self.tether not in ("simple", "lumped"):
            raise InputError("tether", self.tether, '"simple" or "lumped"')
        if not isinstance(self.gravity, bool):
            raise InputError("gravity", self.gravity, "True or False")
        if len(self.controls) != 3:
            raise InputError("controls", self.controls, "three names: elevator, aileron, rudder")
        if not (0.0 < self.tol < 1e-3):
            raise InputError("tol", self.tol, "0 < tol < 1e-3")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise InputError("max_iter", self.max_iter, "an integer ≥ 1")


def mass_properties(kite: Kite) -> dict:
    """The kite's ``[mass]`` table and attachment point as arrays.

    Returns ``mass`` [kg], ``cg`` (3,) geometry axes [m], ``inertia`` (3, 3) about the
    CG in body axes (x forward, y right, z down) [kg m²] built from ``Ixx, Iyy, Izz``
    and the products ``Ixy, Ixz, Iyz`` (``I = [[Ixx, −Ixy, −Ixz], …]``), and
    ``attachment`` (3,) geometry axes [m].
    """
    m = kite.params.get("mass")
    if m is None:
        raise InputError("mass", None, f"a [mass] table in the kite file ({kite.name!r} has none)")
    t = kite.params.get("tether")
    if t is None or "attachment" not in t:
        raise InputError(
            "tether.attachment", None, f"a [tether] table with attachment ({kite.name!r} has none)"
        )
    ii, pp = m["inertia"], m["inertia_products"]
    xp = jnp if _traced(ii, pp) else np  # concrete: NumPy, no eager XLA dispatch
    ii, pp = xp.asarray(ii, dtype=float), xp.asarray(pp, dtype=float)
    ix, iy, iz = ii[0], ii[1], ii[2]
    pxy, pxz, pyz = pp[0], pp[1], pp[2]
    inertia = xp.stack([xp.stack([ix, -pxy, -pxz]), xp.stack([-pxy, iy, -pyz]), xp.stack([-pxz, -pyz, iz])])
    return dict(mass=m["mass"], cg=m["cg"], inertia=inertia, attachment=t["attachment"])


def _control_indices(kite: Kite, options: TrimOptions) -> tuple[int, int, int]:
    names = kite.controls
    out = []
    for role, name in zip(("elevator", "aileron", "rudder"), options.controls, strict=True):
        if name not in names:
            raise InputError(
                f"controls ({role})", name,
                f"one of the kite's controls {list(names)} (add [[controls]] with model \"delta_cl\")",
            )  # fmt: skip
        out.append(names.index(name))
    for i in out:
        if kite.spec.controls[i].model != "delta_cl":
            raise InputError(
                f"controls[{i}].model", kite.spec.controls[i].model, '"delta_cl" for a trim control'
            )
    return tuple(out)


# --------------------------------------------------------------------- results


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class TrimResult:
    """Outcome of :func:`trim`. Scalars are 0-d arrays.

    Attributes:
        x: the six unknowns (:data:`UNKNOWNS`): U0 [m/s], R0 [m], ε_t [-], ΔC_L of
            elevator, ailerons, rudder.
        converged: scaled residual ≤ tol, aerodynamics and tether converged.
        residual: scaled residual ‖r‖∞; ``residual_vector`` (6,) the residual.
        iterations: Levenberg–Marquardt iterations.
        forces: rotating-frame forces [N], (3,) each: ``aero``, ``tether``,
            ``centrifugal``, ``gravity``, ``total``.
        moments: moments about the CG in body axes [N m]: ``aero``, ``tether``,
            ``inertial`` (−ω × Iω), ``total``.
        alpha, beta, airspeed: the apparent wind at the CG [rad, rad, m/s].
        omega: Ω = U0/R0 [rad/s]; ``rates`` (p̂, q̂, r̂) as given to the VSM.
        controls: the full control vector given to the VSM (kite order).
        coefficients: CL, CD, CY, Cl, Cm, Cn about the CG.
        ground_distance: distance of the circle plane from the ground station along
            the axis [m]; ``tether_tension`` |F| at the kite [N].
        tether_positions: lumped tether: kite, particles, ground station relative to
            the CG, rotating frame [m]; simple: the two ends.
        aero_converged, tether_converged: the inner solves at the trim.
        guess: the initial guess used.
    """

    x: jax.Array
    converged: jax.Array
    residual: jax.Array
    residual_vector: jax.Array
    iterations: jax.Array
    forces: dict
    moments: dict
    alpha: jax.Array
    beta: jax.Array
    airspeed: jax.Array
    omega: jax.Array
    rates: jax.Array
    controls: jax.Array
    coefficients: dict
    ground_distance: jax.Array
    tether_tension: jax.Array
    tether_positions: jax.Array
    aero_converged: jax.Array
    tether_converged: jax.Array
    guess: jax.Array

    @property
    def U0(self):
        return self.x[0]

    @property
    def R0(self):
        return self.x[1]

    @property
    def eps_t(self):
        return self.x[2]

    def unknowns(self) -> dict[str, float]:
        """The six unknowns as Python floats, by name."""
        return {k: float(v) for k, v in zip(UNKNOWNS, np.asarray(self.x), strict=True)}


# --------------------------------------------------------------------- physics


def _frames(conditions: TrimConditions, xp=jnp):
    """Rotation R←B (columns: body axes in R), wind and gravity in R.

    General form; the thesis' form is the same with g = 0 and β_e = 0 (the wind then
    blows along the circle axis, (0, 0, −W) in R, for any azimuth). ``xp``: ``numpy``
    for concrete conditions on the host.
    """
    th = conditions.pitch
    c, s = xp.cos(th), xp.sin(th)
    z = 0.0 * th
    C = xp.stack([xp.stack([c, z, s]), xp.stack([z, z + 1, z]), xp.stack([-s, z, c])])
    be, ph = conditions.elevation, conditions.azimuth
    cb, sb, cp, sp = xp.cos(be), xp.sin(be), xp.cos(ph), xp.sin(ph)
    wind = conditions.wind * xp.stack([sb * sp, -sb * cp, -cb])
    grav = conditions.g * xp.stack([cb * sp, -cb * cp, sb])
    return C, wind, grav


def _zero(v):
    """0 like v: NumPy for a concrete value (an eager jnp product compiles a program)."""
    return v * 0.0 if isinstance(v, jax.core.Tracer) else np.zeros_like(np.asarray(v, dtype=float))


def _effective(conditions: TrimConditions, options: TrimOptions):
    """Fold the static flags into the conditions, so that one compiled program serves
    all forms: the thesis' form is the general form with g = 0 and β_e = 0, and the
    simple tether without drag is the one with C_D,t = 0."""
    if not options.gravity:
        conditions = dataclasses.replace(
            conditions, g=_zero(conditions.g), elevation=_zero(conditions.elevation)
        )
        options = dataclasses.replace(options, gravity=True)
    if options.tether == "simple" and not options.tether_drag:
        # The straight line's drag vanishes with its drag coefficient.
        conditions = dataclasses.replace(conditions, tether=conditions.tether.replace(cd=0.0))
        options = dataclasses.replace(options, tether_drag=True)
    return conditions, options


def _state(kite_ref, conditions, C, wind_R, omega_R, U0, controls):
    """VSM state from the apparent wind at the CG and the rotation."""
    v_air_R = wind_R - jnp.stack([U0, 0.0 * U0, 0.0 * U0])
    v_air_K = _D * (C.T @ v_air_R)
    V = jnp.sqrt(jnp.sum(v_air_K**2))
    alpha = jnp.arctan2(v_air_K[2], v_air_K[0])
    beta = jnp.arctan2(-v_air_K[1], jnp.sqrt(v_air_K[0] ** 2 + v_air_K[2] ** 2))
    w_B = C.T @ omega_R
    ref = reference_values(kite_ref)
    rates = jnp.stack([w_B[0] * ref["span"], w_B[1] * ref["chord"], w_B[2] * ref["span"]]) / (2 * V)
    return State(alpha=alpha, beta=beta, airspeed=V, rho=conditions.rho, rates=rates, controls=controls), ref


def _full_controls(kite: Kite, u, idx):
    return jnp.zeros(len(kite.controls)).at[jnp.asarray(idx)].set(u)


def _kinematics(kite: Kite, conditions: TrimConditions, x, options: TrimOptions):
    """The kite about its CG (``kite_cg``) and its VSM state at the unknowns ``x``, with
    the frames and rates they come from: the part of the balance before the
    aerodynamics (conditions and options already :func:`_effective`)."""
    idx = _control_indices(kite, options)
    mp = mass_properties(kite)
    U0 = x[0]
    u = _full_controls(kite, x[3:6], idx)
    C, wind_R, grav_R = _frames(conditions)
    Omega = U0 / x[1]
    omega_R = jnp.stack([0.0 * Omega, 0.0 * Omega, -Omega])
    kite_cg = kite.replace(**{"reference.point": mp["cg"]})
    state, ref = _state(kite_cg, conditions, C, wind_R, omega_R, U0, u)
    return dict(
        mp=mp, u=u, C=C, wind_R=wind_R, grav_R=grav_R, Omega=Omega, omega_R=omega_R,
        kite_cg=kite_cg, state=state, ref=ref,
    )  # fmt: skip


def trim_breakdown(
    kite: Kite, conditions: TrimConditions, x, options: TrimOptions = TrimOptions(), aero=None
) -> dict:
    """All terms of the balance at the unknowns ``x`` (6,), unscaled, plus the scaled
    residual ``"r"`` (6,). Forces in the rotating frame, moments in body axes about
    the CG. Pure and differentiable; :func:`trim_residual` returns ``"r"``.

    ``aero(kite_cg, state) → Result`` gives the aerodynamics about the CG (default: the
    VSM solve with ``options.solver``)."""
    conditions, options = _effective(conditions, options)
    kin = _kinematics(kite, conditions, x, options)
    mp, u, C, wind_R, grav_R = kin["mp"], kin["u"], kin["C"], kin["wind_R"], kin["grav_R"]
    m, cg, inertia, att = mp["mass"], mp["cg"], mp["inertia"], mp["attachment"]
    U0, R0, eps = x[0], x[1], x[2]
    Omega, omega_R, state, ref = kin["Omega"], kin["omega_R"], kin["state"], kin["ref"]

    # Aerodynamics about the CG.
    if aero is None:
        res = _vsm_solve(kin["kite_cg"], state, options.solver)
    else:
        res = aero(kin["kite_cg"], state)
    f_aero = C @ (_D * res.force)
    m_aero = _D * res.moment

    # Tether: attachment point, ground station on the circle axis.
    line = conditions.tether
    r_att_B = _D * (att - cg)
    a_R = C @ r_att_B
    L_t = line.length * (1.0 + eps)
    arg = L_t**2 - a_R[0] ** 2 - (R0 + a_R[1]) ** 2
    arg = jnp.maximum(arg, (1e-2 * L_t) ** 2)  # keeps a wild iterate finite
    d_c = a_R[2] + jnp.sqrt(arg)
    ground = jnp.stack([0.0 * R0, -R0, d_c])
    p_kite = a_R - ground
    if options.tether == "simple":
        f_teth = simple_tether(p_kite, line, omega_R, wind_R, conditions.rho, drag=options.tether_drag)
        t_conv = jnp.asarray(True)
        t_pos = jnp.stack([a_R, ground])
    else:
        lt = lumped_tether(p_kite, line, omega_R, wind_R, grav_R, conditions.rho, options.lumped)
        f_teth = lt.force
        t_conv = lt.converged
        t_pos = lt.positions + ground[None, :]
    m_teth = jnp.cross(r_att_B, C.T @ f_teth)

    f_cf = jnp.stack([0.0 * U0, m * U0**2 / R0, 0.0 * U0])
    f_grav = m * grav_R
    w_B = C.T @ omega_R
    m_in = -jnp.cross(w_B, inertia @ w_B)

    f_tot = f_aero + f_teth + f_cf + f_grav
    m_tot = m_aero + m_teth + m_in
    q = 0.5 * conditions.rho * state.airspeed**2
    qs = q * ref["area"]
    r = jnp.concatenate([f_tot / qs, m_tot / (qs * jnp.stack([ref["span"], ref["chord"], ref["span"]]))])
    r = jnp.where(jnp.isfinite(r), r, 1e6)  # never NaN (LM masks branches by products)
    return dict(
        r=r, forces=dict(aero=f_aero, tether=f_teth, centrifugal=f_cf, gravity=f_grav, total=f_tot),
        moments=dict(aero=m_aero, tether=m_teth, inertial=m_in, total=m_tot),
        state=state, omega=Omega, controls=u, aero=res, ground_distance=d_c,
        tether_tension=jnp.sqrt(jnp.sum(f_teth**2)), tether_positions=t_pos, tether_converged=t_conv,
    )  # fmt: skip


def trim_residual(kite: Kite, conditions: TrimConditions, x, options: TrimOptions = TrimOptions()):
    """Scaled residual (6,) of the trim equations at the unknowns ``x`` (6,):
    rotating-frame forces / (q S), body moments / (q S b), (q S c), (q S b), with
    q = ½ρV² at the CG's airspeed."""
    return trim_breakdown(kite, conditions, x, options)["r"]


# --------------------------------------------------------------------- guess


def _guess(kite: Kite, conditions: TrimConditions, options: TrimOptions, clcd=None):
    """The documented default initial guess (docs/trim.md, "Initial guess").

    Steady straight flight at the prescribed pitch, controls 0, no rotation: the
    inflow angle γ = atan(W/U0) solves tan γ = C_D,tot/C_L at α = θ + γ (5 fixed-point
    steps from γ = 0.1), with C_D,tot the kite's C_D plus the quarter-rule tether drag
    ``C_D,t d L0 / (4 S)``; U0 = W/tan γ. The tether takes the aerodynamic force along
    the axis, ``F_ax = q S (C_L cos γ + C_D sin γ)``, and the centrifugal force
    (minus gravity's radial part) radially: ``T R0 / L0 = m U0²/R0``,
    ``T sqrt(1 − (R0/L0)²) = F_ax``, solved by 5 fixed-point steps; ε_t = T/EA.
    The same guess serves both tether models and both forms (gravity's axial and radial
    parts enter F_ax and the radial balance).

    ``clcd(kite_cg, state) → (C_L, C_D, S_ref)``: the aerodynamics, given for concrete
    inputs, which then run on the host in NumPy (default: the VSM solve, traced, one
    copy in a ``fori_loop``).
    """
    conditions, options = _effective(conditions, options)
    host = clcd is not None
    xp = np if host else jnp
    mp = mass_properties(kite)
    m = mp["mass"]
    if host:  # NumPy throughout: an eager jnp operation compiles a program
        conditions, m = jax.tree_util.tree_map(np.asarray, conditions), np.asarray(m)
        kite_cg = _about_cg(kite)
    else:
        kite_cg = kite.replace(**{"reference.point": mp["cg"]})
    line = conditions.tether
    th, rho = conditions.pitch, conditions.rho
    _, wind_R, grav_R = _frames(conditions, xp)
    w_ax = xp.maximum(-wind_R[2], 1e-3)  # wind component through the circle

    def aero(gamma):
        st = State(alpha=th + gamma, beta=0.0 * th, airspeed=xp.asarray(50.0), rho=rho)
        if host:
            return clcd(kite_cg, st)
        r = _vsm_solve(kite_cg, st, options.solver)
        return r.CL, r.CD, reference_values(kite_cg)["area"]

    def step(_, carry):
        gamma, _, _, _ = carry
        cl, cd, area = aero(gamma)
        cd_t = line.cd * line.diameter * line.length / (4 * area)
        gamma = xp.clip(xp.arctan2(cd + cd_t, xp.maximum(cl, 0.05)), 0.01, 1.2)
        return gamma, cl, cd + cd_t, area

    L = line.length

    def rstep(_, carry):
        R0, T = carry
        R0 = xp.sqrt(xp.maximum(m * U0**2 + m * grav_R[1] * R0, 1e-6) * L / T)
        R0 = xp.minimum(R0, 0.9 * L)
        T = f_ax / xp.sqrt(1 - (R0 / L) ** 2)
        return R0, T

    loop = _host_loop if host else jax.lax.fori_loop
    # One VSM solve per step (a single copy in the compiled program).
    zero = 0.0 * th
    gamma, cl, cd_tot, area = loop(0, 5, step, (xp.asarray(0.1) + zero, zero, zero, zero + 1.0))
    U0 = w_ax / xp.tan(gamma)
    q = 0.5 * rho * (U0**2 + w_ax**2)
    f_ax = q * area * (xp.maximum(cl, 0.05) * xp.cos(gamma) + cd_tot * xp.sin(gamma))
    f_ax = f_ax - m * grav_R[2]
    R0, T = loop(0, 5, rstep, (0.2 * L, f_ax))
    x0 = xp.stack([U0, R0, T / line.EA, zero * U0, zero * U0, zero * U0])
    return x0 if host else jax.lax.stop_gradient(x0)


def _host_loop(lower, upper, body, carry):
    for i in range(lower, upper):
        carry = body(i, carry)
    return carry


def initial_guess(kite: Kite, conditions: TrimConditions, options: TrimOptions = TrimOptions()):
    """The default initial guess (6,) of :func:`trim` (see :func:`_guess`)."""
    _control_indices(kite, options)
    conditions, options = _effective(conditions, options)
    return _guess_jit(kite, conditions, options)


_guess_jit = jax.jit(_guess, static_argnames=("options",))


# --------------------------------------------------------------------- solve


_SCALE_FLOOR = np.array([1.0, 1.0, 1e-6, 0.1, 0.1, 0.1])


def _scale(x0):
    """The unknowns' scales: |x0| with a floor, 0.1 for the controls' ΔC_L."""
    if isinstance(x0, np.ndarray):  # the host loop
        return np.concatenate([np.maximum(np.abs(x0[:3]), _SCALE_FLOOR[:3]), _SCALE_FLOOR[3:]])
    s = jnp.abs(x0)
    return jax.lax.stop_gradient(jnp.maximum(s, _SCALE_FLOOR).at[3:].set(0.1))


#: Levenberg–Marquardt's initial damping μ₀ = τ · max diag(JᵀJ): small, so that near
#: the root the step is Gauss–Newton's and converges quadratically.
_LM_TAU = 1e-8
_LM_FACTOR_MAX = 2.0**32


def levenberg_marquardt(fun, z0, max_iter: int, tol: float):
    """Solve ``fun(z) = 0`` (n residuals, n unknowns) by Levenberg–Marquardt.

    Madsen & Nielsen's damping update (Introduction to Optimization and Data Fitting,
    2010, §6.2, as jaxopt's ``LevenbergMarquardt`` does it): the step δ solves
    (JᵀJ + μI) δ = −Jᵀr by LU; with the gain ratio ρ = (‖r‖² − ‖r(z+δ)‖²) /
    (δᵀ(μδ − Jᵀr)) a step with ρ > 0 is taken and μ ← μ max(1/3, 1 − (2ρ − 1)³),
    ν ← 2; otherwise μ ← μν, ν ← 2ν.

    Every iteration evaluates r and J = ∂r/∂z (``jax.jacfwd``, whose primal is r) once,
    at the trial point, the first at ``z0``; the trial is then kept or dropped. So the
    compiled program holds one copy of ``fun`` and its Jacobian (jaxopt's init and
    update hold two of each and a third residual). It stops when ‖r‖∞ ≤ ``tol`` at the
    kept point, or after ``max_iter`` steps.

    Returns ``(z, [‖r‖∞, steps])`` (floats).
    """
    n = z0.shape[0]

    def r_and_r(y):
        r = fun(y)
        return r, r

    rj = jax.jacfwd(r_and_r, has_aux=True)  # (J, r) from one trace of fun

    def cond(c):
        return _lm_continue(jnp, c, max_iter, tol)

    def body(c):
        Jt, rt = rj(c[5])
        return _lm_update(jnp, c, rt, Jt)[0]

    zeros = jnp.zeros(n)
    init = (z0, zeros, jnp.zeros((n, n)), jnp.asarray(0.0), jnp.asarray(2.0), z0, jnp.asarray(0))
    z, r, _, _, _, _, k = jax.lax.while_loop(cond, body, init)
    return z, jnp.stack([jnp.max(jnp.abs(r)), (k - 1).astype(float)])


def _lm_continue(xp, c, max_iter, tol):
    """Whether :func:`levenberg_marquardt` evaluates another trial point."""
    r, k = c[1], c[6]
    return (k <= max_iter) & ((k == 0) | (xp.max(xp.abs(r)) > tol))


def _lm_update(xp, c, rt, Jt):
    """One Levenberg–Marquardt update from the state ``c = (z, r, J, μ, ν, trial, k)``
    and the residual ``rt`` and Jacobian ``Jt`` at the trial point; returns the next
    state and whether the trial was kept. ``xp`` is ``jax.numpy`` (the traced loop) or
    ``numpy`` (:func:`_host_lm`): the same arithmetic on the host."""
    z, r, J, mu, nu, trial, k = c
    n = z.shape[0]
    g = J.T @ r
    step = trial - z
    first = k == 0
    # The first evaluation has no step to rate; 1 keeps its ratio finite (debug_nans).
    den = xp.where(first, 1.0, 0.5 * step @ (mu * step - g))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        gain = 0.5 * (xp.sum(r * r) - xp.sum(rt * rt)) / den
    keep = first | (xp.isfinite(gain) & (gain > 0.0) & xp.all(xp.isfinite(rt)))
    z, r, J = (xp.where(keep, new, old) for new, old in ((trial, z), (rt, r), (Jt, J)))
    jtj = J.T @ J
    mu = xp.where(
        first,
        _LM_TAU * xp.max(xp.diag(jtj)),
        xp.where(
            keep,
            mu * xp.maximum(1.0 / 3.0, 1.0 - (2.0 * gain - 1.0) ** 3),
            xp.minimum(mu * nu, _LM_FACTOR_MAX),
        ),
    )
    nu = xp.where(keep, 2.0, xp.minimum(2.0 * nu, _LM_FACTOR_MAX))
    trial = z - xp.linalg.solve(jtj + mu * xp.eye(n), J.T @ r)
    return (z, r, J, mu, nu, trial, k + 1), keep


@partial(jax.custom_jvp, nondiff_argnums=(2,))
def _root(kite, conditions, options, x0):
    """``(x, [‖r‖∞, steps])``: r(x) = 0 solved by :func:`levenberg_marquardt` on the
    unknowns scaled by the guess. Differentiated implicitly (:func:`_root_jvp`)."""
    s = _scale(x0)
    z, aux = levenberg_marquardt(
        lambda z: trim_residual(kite, conditions, z * s, options), x0 / s, options.max_iter, options.tol
    )
    return z * s, aux


def _root_jvp(options, primals, tangents):
    """Implicit function theorem at the root: J_z dz = −∂r/∂(kite, conditions)·d(kite,
    conditions), with J_z = ∂r/∂z in the scaled unknowns (better conditioned than in
    x), by LU; dx = s dz. The guess has no effect on the root, so its tangent is
    ignored. A ``custom_jvp`` rather than ``jax.lax.custom_root``: that traces the
    tangent solve, a ``jax.jacfwd`` of the whole residual, in every primal trace too
    (lowering 9.0–9.8 → 5.4–6.4 s on the test kite, docs/trim.md); this rule is traced
    only when differentiated.
    Linear in the tangents, so ``jax.grad`` transposes it."""
    kite, conditions, x0 = primals
    x, aux = _root(kite, conditions, options, x0)
    s = _scale(x0)
    dz = root_tangent(
        lambda z, k, c: trim_residual(k, c, z * s, options), x / s, (kite, conditions), tangents[:2]
    )
    return (x, aux), (jnp.zeros_like(x) if dz is None else s * dz, jnp.zeros_like(aux))


_root.defjvp(_root_jvp, symbolic_zeros=True)


def _summary(b: dict) -> dict:
    """The terms of :func:`trim_breakdown` that a :class:`TrimResult` holds."""
    res, st = b["aero"], b["state"]
    return dict(
        r=b["r"], forces=b["forces"], moments=b["moments"], alpha=st.alpha, beta=st.beta,
        airspeed=st.airspeed, omega=b["omega"], rates=st.rates, controls=b["controls"],
        coefficients=res.coefficients(), ground_distance=b["ground_distance"],
        tether_tension=b["tether_tension"], tether_positions=b["tether_positions"],
        aero_converged=res.status.converged, tether_converged=b["tether_converged"],
    )  # fmt: skip


def _result(xp, x, summary: dict, steps, x0, options: TrimOptions) -> TrimResult:
    """The :class:`TrimResult` at the root ``x`` from its :func:`_summary`; ``xp`` is
    ``jax.numpy`` (traced) or ``numpy`` (the host loop)."""
    resid = xp.max(xp.abs(summary["r"]))
    converged = (
        (resid <= options.tol)
        & summary["aero_converged"]
        & summary["tether_converged"]
        & xp.all(xp.isfinite(x))
    )
    rest = {k: v for k, v in summary.items() if k != "r"}
    return TrimResult(
        x=x, converged=converged, residual=resid, residual_vector=summary["r"],
        iterations=xp.asarray(steps).astype(xp.int32), guess=x0, **rest,
    )  # fmt: skip


@partial(jax.jit, static_argnames=("options",))
def _trim(kite, conditions, options, x0):
    x0 = jnp.where(jnp.isnan(x0), _guess(kite, conditions, options), x0)
    x, aux = _root(kite, conditions, options, x0)
    aux = jax.lax.stop_gradient(aux)
    return _result(jnp, x, _summary(trim_breakdown(kite, conditions, x, options)), aux[1], x0, options)


def _evaluate_impl(kite, conditions, x, p, options, tail):
    """``(x, ∂r/∂x, ∂r/∂p, summary)`` at the unknowns x (6,), NaN: the default guess,
    with ``p`` a dict of :data:`SENSITIVITY_PARAMETERS` values applied to the kite and
    conditions ({} for none): the residual, its ``jax.jacfwd`` through the VSM and the
    balance's terms in one program; the guess runs only when asked for (``lax.cond``).
    The host loop uses it for parameters that move the geometry
    (:func:`_host_evaluation`)."""
    guess = jax.lax.cond(jnp.any(jnp.isnan(x)), lambda: _guess(kite, conditions, options), lambda: x)
    x = jnp.where(jnp.isnan(x), guess, x)

    def r(x, p):
        k, c = kite, conditions
        for n, v in p.items():
            k, c = _apply(k, c, n, v, tail)
        b = trim_breakdown(k, c, x, options)
        return b["r"], _summary(b)

    (Jx, Jp), summary = jax.jacfwd(r, argnums=(0, 1), has_aux=True)(x, p)
    return x, Jx, Jp, summary


#: The host loop's one program, in tiers (``awevsm._compile``).
_evaluate = _compile.Program(_evaluate_impl, ("options", "tail"), name="awevsm.flight.trim")


#: Parameters that move the kite's geometry, hence its aerodynamics beyond the state's.
_GEOMETRY_PARAMETERS = frozenset({"tail_area"})


def _state_vector(xp, st: State):
    """A state's :data:`awevsm.vsm.solve.STATE_VECTOR` (α, β, V, ρ, p̂, q̂, r̂, controls)."""
    return xp.concatenate([xp.stack([st.alpha, st.beta, st.airspeed, st.rho]), st.rates, st.controls])


def _applied(kite, conditions, p: dict, tail: str):
    for n, v in p.items():
        kite, conditions = _apply(kite, conditions, n, v, tail)
    return kite, conditions


def _trim_state_impl(kite, conditions, x, p, options, tail):
    """The VSM state vector at the unknowns x (6,), with ``p`` applied."""
    k, c = _applied(kite, conditions, p, tail)
    return _state_vector(jnp, _kinematics(k, c, x, options)["state"])


_trim_state = _compile.Program(
    _trim_state_impl, ("options", "tail"), quick_only=True, name="awevsm.trim_state"
)


def _balance_impl(kite, conditions, x, p, a0, j_a, s0, options, tail):
    """``(∂r/∂x, ∂r/∂p, summary)`` at the unknowns x, with the aerodynamics given as
    their value ``a0`` (``awevsm.vsm.solve.pack``) and state Jacobian ``j_a`` at the state
    vector ``s0`` of x: the balance sees ``a0 + j_a (s − s0)``, exact in value and first
    derivative at x, so ``jax.jacfwd`` gives the chain rule ∂r/∂x = r_x + r_A j_a s_x
    without the VSM in the program."""

    def aero(kite_cg, st):
        return unpack(a0 + j_a @ (_state_vector(jnp, st) - s0))

    def r(x, p):
        k, c = _applied(kite, conditions, p, tail)
        b = trim_breakdown(k, c, x, options, aero=aero)
        return b["r"], _summary(b)

    (Jx, Jp), summary = jax.jacfwd(r, argnums=(0, 1), has_aux=True)(x, p)
    return Jx, Jp, summary


_balance = _compile.Program(_balance_impl, ("options", "tail"), name="awevsm.trim_balance")


#: Concrete kites about their CG, by ``(id(spec), ids of the leaves)`` → (kite, kite_cg):
#: the same leaves keep the VSM's geometry cache (keyed on them) hit from trim to trim.
_CG_KITES: collections.OrderedDict = collections.OrderedDict()


def _about_cg(kite: Kite) -> Kite:
    """The concrete ``kite`` with its reference point at the CG, the same object for the
    same kite (a new ``replace`` makes new leaves, and the geometry would be rebuilt)."""
    key = (id(kite.spec), *map(id, jax.tree_util.tree_leaves((kite.params, kite.reference))))
    hit = _CG_KITES.get(key)
    if hit is not None:
        _CG_KITES.move_to_end(key)
        return hit[1]
    kite_cg = kite.replace(**{"reference.point": mass_properties(kite)["cg"]})
    _CG_KITES[key] = (kite, kite_cg)  # the kite is kept: its ids cannot be reused
    while len(_CG_KITES) > 8:
        _CG_KITES.popitem(last=False)
    return kite_cg


def _host_evaluation(kite, conditions, options: TrimOptions, p: dict, tail: str):
    """``evaluate(x) → (x, ∂r/∂x, ∂r/∂p, summary)`` (NumPy) for concrete inputs, x NaN:
    the default guess. The aerodynamics come from the state-Jacobian program that
    :func:`awevsm.stability_derivatives` and eager AD of :func:`awevsm.solve` share
    (``awevsm.vsm.solve.state_jacobian``), the rest from :func:`_balance`, which has no VSM
    in it; the guess runs on the host. Parameters that move the geometry
    (``tail_area``) take the one program that differentiates the VSM in them
    (:data:`_evaluate`)."""

    def full(x):
        x, Jx, Jp, summary = _evaluate(kite, conditions, x, p, options=options, tail=tail)
        return np.asarray(x), np.asarray(Jx), jax.device_get(Jp), jax.device_get(summary)

    if _GEOMETRY_PARAMETERS & set(p):
        return full
    p = {n: jax.device_put(np.asarray(v, dtype=float)) for n, v in p.items()}
    k_p, c_p = _applied(kite, conditions, p, tail)
    kite_cg = _about_cg(k_p)
    if _aero.known_geometry(kite_cg, options.solver) is None:  # e.g. NumPy leaves
        return full

    def aero_at(s):
        return _aero.state_jacobian(kite_cg, _aero.state_at(s), options.solver)

    def clcd(_, st):
        a, _, ref = aero_at(_state_vector(np, st))
        res = unpack(a)
        return float(res.CL), float(res.CD), float(ref[0])

    def evaluate(x):
        if np.any(np.isnan(x)):
            x = np.where(np.isnan(x), _guess(k_p, c_p, options, clcd=clcd), x)
        s0 = np.asarray(_trim_state(kite, conditions, x, p, options=options, tail=tail))
        a0, j_a, _ = aero_at(s0)
        Jx, Jp, summary = _balance(kite, conditions, x, p, a0, j_a, s0, options=options, tail=tail)
        return x, np.asarray(Jx), jax.device_get(Jp), jax.device_get(summary)

    return evaluate


def host_levenberg_marquardt(evaluate, z0, max_iter: int, tol: float):
    """:func:`levenberg_marquardt` run on the host: ``evaluate(z)`` returns
    ``(r, J, extra)`` as NumPy arrays (r and ∂r/∂z at z, and anything else computed
    there); the updates are :func:`_lm_update` in NumPy, so the iterates are the traced
    loop's to rounding. Returns ``(z, [‖r‖∞, steps], extra)``, ``extra`` at the kept
    point. ``z0`` may be given as ``(z0, (r, J, extra))`` when its evaluation is known."""
    if isinstance(z0, tuple):
        z0, trial = z0
    else:
        trial = evaluate(z0)
    n = z0.shape[0]
    c = (z0, np.zeros(n), np.zeros((n, n)), 0.0, 2.0, z0, 0)
    kept = trial
    while _lm_continue(np, c, max_iter, tol):
        if c[6] > 0:
            trial = evaluate(c[5])
        try:
            c, keep = _lm_update(np, c, trial[0], trial[1])
        except np.linalg.LinAlgError:  # a singular step: the traced loop's would be NaN
            break
        if keep:
            kept = trial
    return c[0], np.array([np.max(np.abs(c[1])), float(c[6] - 1)]), kept[2]


def _host_lm(kite, conditions, options: TrimOptions, x0, p: dict, tail: str = "ht"):
    """The trim for concrete inputs: :func:`host_levenberg_marquardt` around one
    evaluation (:func:`_host_evaluation`) per iteration, on the unknowns scaled as
    :func:`_root` scales them. Returns ``(result, ∂r/∂x, ∂r/∂p)`` at the root: the
    same evaluation, with ``p``, gives trim sensitivities."""

    evaluate_x = _host_evaluation(kite, conditions, options, p, tail)

    x_start, Jx, Jp, summary = evaluate_x(np.asarray(x0, dtype=float))
    s = _scale(x_start)

    def evaluate(z):
        _, Jx, Jp, summary = evaluate_x(z * s)
        return summary["r"], Jx * s[None, :], (Jx, Jp, summary)

    start = (x_start / s, (summary["r"], Jx * s[None, :], (Jx, Jp, summary)))
    z, aux, (Jx, Jp, summary) = host_levenberg_marquardt(evaluate, start, options.max_iter, options.tol)
    return _result(np, z * s, summary, aux[1], x_start, options), Jx, Jp


def trim(
    kite: Kite, conditions: TrimConditions, options: TrimOptions = TrimOptions(), guess=None
) -> TrimResult:
    """Trim ``kite`` on a steady circle at ``conditions`` (see the module docstring).

    ``guess``: initial unknowns (6,) (default: :func:`initial_guess`). Jitted once per
    kite structure and ``options``; differentiable w.r.t. the kite's parameters and
    the conditions by implicit differentiation of the trim root (``jax.jacfwd``,
    ``jax.grad``). Non-convergence is reported in ``result.converged``, never raised.
    """
    _control_indices(kite, options)
    mass_properties(kite)
    check_memory(kite.spec.n_panels, 1)
    traced = _traced(kite, conditions, guess)
    xp = jnp if traced else np  # concrete: NumPy, no eager XLA dispatch
    x0 = xp.full(6, np.nan) if guess is None else xp.asarray(guess, dtype=float)
    if x0.shape != (6,):
        raise InputError("guess", tuple(x0.shape), "six values " + ", ".join(UNKNOWNS))
    if guess is not None and not traced and not np.all(np.isfinite(x0)):
        raise InputError(
            "guess", np.asarray(x0).tolist(),
            f"six finite values {', '.join(UNKNOWNS)} (guess=None for the default guess)",
        )  # fmt: skip
    if traced:
        return _trim(kite, *_effective(conditions, options), x0)
    return _host_lm(kite, *_effective(conditions, options), x0, {})[0]


def _traced(*trees) -> bool:
    return any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(trees))


# --------------------------------------------------------------------- sensitivities


def scale_surface_area(kite: Kite, surface: str, area_ratio) -> Kite:
    """The kite with ``surface``'s area scaled by ``area_ratio`` at constant aspect
    ratio and planform (span and chords × √ratio). Differentiable in ``area_ratio``."""
    if surface not in kite.params or surface in ("mass", "tether"):
        raise InputError("surface", surface, f"one of {[s.name for s in kite.spec.surfaces]}")
    k = jnp.sqrt(jnp.asarray(area_ratio, dtype=float))
    p = kite.params[surface]
    keys = ("span", "root_chord", "tip_chord") if "span" in p else ("chord",)
    kw = {f"{surface}.{q}": p[q] * k for q in keys}
    if "leading_edge" in p:  # explicit surface: scale the sections about the root
        le = p["leading_edge"]
        kw[f"{surface}.leading_edge"] = le[:1] + (le - le[:1]) * k
    return kite.replace(**kw)


#: Parameters understood by :func:`trim_sensitivities`.
SENSITIVITY_PARAMETERS = ("wind", "pitch", "mass", "attachment", "tail_area", "tether_length", "rho")


def _apply(kite, conditions, name, value, tail="ht"):
    if name == "wind":
        return kite, conditions.replace(wind=value)
    if name == "pitch":
        return kite, conditions.replace(pitch=value)
    if name == "rho":
        return kite, conditions.replace(rho=value)
    if name == "tether_length":
        return kite, conditions.replace(tether_length=value)
    if name == "mass":
        return kite.replace(**{"mass.mass": value}), conditions
    if name == "attachment":
        return kite.replace(**{"tether.attachment": value}), conditions
    if name == "tail_area":
        return scale_surface_area(kite, tail, value / _surface_area(kite, tail)), conditions
    raise InputError("parameter", name, f"one of {list(SENSITIVITY_PARAMETERS)}")


def _surface_area(kite, name):
    from awevsm.vsm.geometry import build_panels, surface_slices

    panels = build_panels(kite)
    sl = surface_slices(kite.spec)[name]
    return jax.lax.stop_gradient(jnp.sum(panels.chord[sl] * panels.width[sl]))


def parameter_value(kite: Kite, conditions: TrimConditions, name: str, tail: str = "ht"):
    """Current value of a :data:`SENSITIVITY_PARAMETERS` entry (SI, radians)."""
    if name in ("wind", "pitch", "rho"):
        return getattr(conditions, name)
    if name == "tether_length":
        return conditions.tether.length
    if name == "mass":
        return kite.params["mass"]["mass"]
    if name == "attachment":
        return kite.params["tether"]["attachment"]
    if name == "tail_area":
        return _surface_area(kite, tail)
    raise InputError("parameter", name, f"one of {list(SENSITIVITY_PARAMETERS)}")


def trim_sensitivities(
    kite: Kite,
    conditions: TrimConditions,
    options: TrimOptions = TrimOptions(),
    parameters=("wind", "pitch", "mass", "attachment", "tail_area"),
    tail: str = "ht",
) -> dict:
    """Derivatives of the trim unknowns (:data:`UNKNOWNS`) w.r.t. design and operating
    parameters, by implicit differentiation of the trim root: with the residual r(x, p),
    ``dx/dp = −(∂r/∂x)⁻¹ ∂r/∂p`` at the trim, both Jacobians by ``jax.jacfwd`` through
    the VSM (exact LU). The same derivatives come out of ``jax.jacfwd``/``jax.grad`` of
    :func:`trim` itself (its root has this rule as its ``custom_jvp``); this function avoids
    compiling the Levenberg–Marquardt loop a second time.

    ``parameters``: names from :data:`SENSITIVITY_PARAMETERS`: ``wind`` [m/s],
    ``pitch`` [rad], ``mass`` [kg], ``attachment`` (3,) geometry axes [m],
    ``tail_area`` (area of surface ``tail`` [m²] at constant aspect ratio),
    ``tether_length`` [m], ``rho``. Returns ``{name: array (6,) or (6, 3)}``,
    ``"trim"``: the :class:`TrimResult` at the point, and ``"jacobian"``: ∂r/∂x (6, 6)
    of the scaled residual there.
    """
    for n in parameters:
        if n not in SENSITIVITY_PARAMETERS:
            raise InputError("parameter", n, f"one of {list(SENSITIVITY_PARAMETERS)}")
    _control_indices(kite, options)
    mass_properties(kite)
    p0 = {n: parameter_value(kite, conditions, n, tail) for n in parameters}
    if _traced(kite, conditions, p0):
        base = trim(kite, conditions, options)
        Jx, _, dx, _ = _ift(kite, *_effective(conditions, options), base.x, p0, tail)
        return {**dx, "trim": base, "jacobian": Jx}
    # Concrete: the host loop's program carries ∂r/∂p too, so one program gives the
    # trim and its sensitivities (the same formula as _ift, at the same root).
    base, Jx, Jp = _host_lm(kite, *_effective(conditions, options), np.full(6, np.nan), p0, tail)
    dx = {n: -np.linalg.solve(Jx, J.reshape(6, -1)).reshape(J.shape) for n, J in Jp.items()}
    return {**dx, "trim": base, "jacobian": Jx}


def residual_jacobian(kite: Kite, conditions: TrimConditions, x, options: TrimOptions = TrimOptions()):
    """∂r/∂x (6, 6) of the scaled residual at the unknowns ``x`` (``jax.jacfwd``
    through the VSM and the tether)."""
    _control_indices(kite, options)
    if _traced(kite, conditions, x):
        x = jnp.asarray(x, dtype=float)
        return _ift(kite, *_effective(conditions, options), x, {}, "ht")[0]
    c_eff, o_eff = _effective(conditions, options)
    return _host_evaluation(kite, c_eff, o_eff, {}, "ht")(np.asarray(x, dtype=float))[1]


@partial(jax.jit, static_argnames=("options", "tail"))
def _ift(kite, conditions, options, x, p0, tail):
    """∂r/∂x (6, 6), ∂r/∂p, dx/dp = −(∂r/∂x)⁻¹ ∂r/∂p (at a root x) and r(x)."""

    def r(x, p):
        k, c = kite, conditions
        for n, v in p.items():
            k, c = _apply(k, c, n, v, tail)
        return trim_residual(k, c, x, options)

    Jx, Jp = jax.jacfwd(r, argnums=(0, 1))(x, p0)
    lu = jax.scipy.linalg.lu_factor(Jx)
    dx = {n: -jax.scipy.linalg.lu_solve(lu, J.reshape(6, -1)).reshape(J.shape) for n, J in Jp.items()}
    return Jx, Jp, dx, r(x, p0)


# --------------------------------------------------------------------- stability


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Stability:
    """Linearised dynamics about a trim (see :func:`linear_stability`).

    Attributes:
        A: (12, 12) state matrix of ``ds/dt = A s``; the state is
            :data:`STABILITY_STATES`.
        eigenvalues: (12,) complex eigenvalues of A [1/s].
        rhs_at_trim: ds/dt at the trim (≈ 0: the trim is an equilibrium).
    """

    A: jax.Array
    eigenvalues: jax.Array
    rhs_at_trim: jax.Array


#: State of the linearised rigid-body model, in the rotating frame.
STABILITY_STATES = ("x", "y", "z", "u", "v", "w", "phi", "theta", "psi", "p", "q", "r")


def _rigid_rhs(kite, conditions, options, xt, s):
    """Rigid-body equations of motion in the rotating frame R (docs/trim.md, §7).

    ``s`` = (δr (3) CG displacement in R [m], δv (3) CG velocity relative to R [m/s],
    δΘ (3) roll, pitch, yaw perturbation angles of the body (3-2-1 Euler angles, on top
    of the trim pitch) [rad], δω (3) body rates relative to the trim rotation, body
    axes [rad/s]). Frame R rotates at ω = −Ω ẑ_R about the circle axis, which passes
    at −R0 ŷ_R from the trim CG; the ground station is fixed in R. Quasi-steady VSM
    aerodynamics; the tether as in the trim (the lumped tether quasi-statically).
    """
    idx = _control_indices(kite, options)
    mp = mass_properties(kite)
    m, cg, inertia, att = mp["mass"], mp["cg"], mp["inertia"], mp["attachment"]
    U0, R0, eps = xt[0], xt[1], xt[2]
    u = _full_controls(kite, xt[3:6], idx)
    C0, wind_R, grav_R = _frames(conditions)
    Omega = U0 / R0
    om_R = jnp.stack([0.0, 0.0, -Omega])
    dr, dv, ang, dw = s[0:3], s[3:6], s[6:9], s[9:12]
    ph, th, ps = ang[0], ang[1], ang[2]
    cph, sph, cth, sth, cps, sps = (
        jnp.cos(ph),
        jnp.sin(ph),
        jnp.cos(th),
        jnp.sin(th),
        jnp.cos(ps),
        jnp.sin(ps),
    )
    # Perturbation rotation (3-2-1) from the trim body axes to the perturbed body axes.
    Rz = jnp.array([[cps, -sps, 0.0], [sps, cps, 0.0], [0.0, 0.0, 1.0]])
    Ry = jnp.array([[cth, 0.0, sth], [0.0, 1.0, 0.0], [-sth, 0.0, cth]])
    Rx = jnp.array([[1.0, 0.0, 0.0], [0.0, cph, -sph], [0.0, sph, cph]])
    C = C0 @ (Rz @ Ry @ Rx)  # R ← perturbed B
    # Kinematics: position of the CG relative to the circle axis point, velocity.
    r_axis = jnp.stack([dr[0], R0 + dr[1], dr[2]])
    v_in = dv + jnp.cross(om_R, r_axis)  # inertial velocity of the CG, R components
    w_B = C.T @ om_R + dw  # total body angular velocity
    # Aerodynamics.
    kite_cg = kite.replace(**{"reference.point": cg})
    v_air_R = wind_R - v_in
    v_air_K = _D * (C.T @ v_air_R)
    V = jnp.sqrt(jnp.sum(v_air_K**2))
    alpha = jnp.arctan2(v_air_K[2], v_air_K[0])
    beta = jnp.arctan2(-v_air_K[1], jnp.sqrt(v_air_K[0] ** 2 + v_air_K[2] ** 2))
    ref = reference_values(kite_cg)
    rates = jnp.stack([w_B[0] * ref["span"], w_B[1] * ref["chord"], w_B[2] * ref["span"]]) / (2 * V)
    st = State(alpha=alpha, beta=beta, airspeed=V, rho=conditions.rho, rates=rates, controls=u)
    res = _vsm_solve(kite_cg, st, options.solver)
    f_aero = C @ (_D * res.force)
    m_aero = _D * res.moment
    # Tether: ground station fixed in R (from the trim geometry).
    line = conditions.tether
    a0 = C0 @ (_D * (att - cg))
    L_t = line.length * (1.0 + eps)
    d_c = a0[2] + jnp.sqrt(L_t**2 - a0[0] ** 2 - (R0 + a0[1]) ** 2)
    ground = jnp.stack([0.0, -R0, d_c])
    r_att_B = _D * (att - cg)
    p_kite = dr + C @ r_att_B - ground
    # Velocity of the attachment point (for the tether's drag).
    if options.tether == "simple":
        f_teth = simple_tether(p_kite, line, om_R, wind_R, conditions.rho, drag=options.tether_drag)
    else:
        f_teth = lumped_tether(p_kite, line, om_R, wind_R, grav_R, conditions.rho, options.lumped).force
    m_teth = jnp.cross(r_att_B, C.T @ f_teth)
    f_grav = m * grav_R
    # Translational: m (a_rel + 2 ω × v_rel + ω × (ω × r)) = F.
    F = f_aero + f_teth + f_grav
    a_rel = F / m - 2 * jnp.cross(om_R, dv) - jnp.cross(om_R, jnp.cross(om_R, r_axis))
    # Rotational (body axes): I ẇ + w × I w = M, and ẇ = ẇ_rel + d/dt(C.T ω_R).
    M = m_aero + m_teth
    w_dot = jnp.linalg.solve(inertia, M - jnp.cross(w_B, inertia @ w_B))
    # d/dt (C.T ω_R) in body axes = −w_rel × (C.T ω_R) (ω_R constant in R).
    dw_dot = w_dot + jnp.cross(dw, C.T @ om_R)
    # Euler-angle rates from the relative body rates (3-2-1).
    ang_dot = jnp.stack([
        dw[0] + (dw[1] * sph + dw[2] * cph) * jnp.tan(th),
        dw[1] * cph - dw[2] * sph,
        (dw[1] * sph + dw[2] * cph) / cth,
    ])  # fmt: skip
    return jnp.concatenate([dv, a_rel, ang_dot, dw_dot])


def linear_stability(
    kite: Kite, conditions: TrimConditions, result: TrimResult, options: TrimOptions = TrimOptions()
):
    """Linearise the rigid-body motion about a trim: ``A = ∂f/∂s`` by ``jax.jacfwd``
    through the VSM, and its eigenvalues (numpy). Controls are held at their trim
    values, the tether's ground station fixed in the rotating frame, the
    aerodynamics quasi-steady. Returns :class:`Stability`."""
    _control_indices(kite, options)
    A, rhs0 = _linearise(kite, *_effective(conditions, options), result.x)
    A = np.asarray(A)
    return Stability(A=A, eigenvalues=np.linalg.eigvals(A), rhs_at_trim=np.asarray(rhs0))


@partial(jax.jit, static_argnames=("options",))
def _linearise(kite, conditions, options, xt):
    f = lambda s: _rigid_rhs(kite, conditions, options, xt, s)  # noqa: E731
    s0 = jnp.zeros(12)
    return jax.jacfwd(f)(s0), f(s0)


# --------------------------------------------------------------------- validation


def _with_panels(kite: Kite, panels) -> Kite:
    surfs = tuple(dataclasses.replace(s, panels=p) for s, p in zip(kite.spec.surfaces, panels, strict=True))
    return dataclasses.replace(kite, spec=dataclasses.replace(kite.spec, surfaces=surfs))


def validation_case(quick: bool = False):
    """The ``awevsm validate`` case ``"trim"``: MegAWES trimmed with both tethers
    (thesis §4, Table 3). Checks: each trim converges from the default guess to a
    scaled residual ≤ 1e-9 in ≤ 15 iterations, the thesis' signs hold, and the tether
    force components of the two models agree within 20 %. ``quick``: wing 16, HT 8,
    VT 4 panels (the test suite's kite, so its compiled trims are reused)."""
    from awevsm.io.kitefile import load_kite
    from awevsm.plots import trim_figure
    from awevsm.validation.megawes_table import TRIM_PITCH_DEG
    from awevsm.validation.report import Case

    kite = load_kite("megawes")
    if quick:
        kite = _with_panels(kite, (16, 8, 4))
    cond = TrimConditions.create(kite, pitch=np.radians(TRIM_PITCH_DEG))
    rows, res = [], {}
    for tether in ("simple", "lumped"):
        r = trim(kite, cond, TrimOptions(tether=tether))
        res[tether] = r
        f = np.asarray(r.forces["tether"]) / 1e3
        ok = bool(r.converged) and float(r.residual) <= 1e-9 and int(r.iterations) <= 15
        fa, fc = np.asarray(r.forces["aero"]), np.asarray(r.forces["centrifugal"])
        ok = bool(ok and fa[2] < 0 and f[1] < 0 < fc[1])
        rows.append(
            [tether, float(f[0]), float(f[1]), float(f[2]), float(np.linalg.norm(f)), float(r.x[0]),
             float(r.x[1]), int(r.iterations), f"{float(r.residual):.1e}", ok]
        )  # fmt: skip
    fs, fl = np.asarray(res["simple"].forces["tether"]), np.asarray(res["lumped"].forces["tether"])
    big = np.abs(fs) > 1e-6 * np.linalg.norm(fs)
    worst = float(np.max(np.abs(fl[big] / fs[big] - 1)))
    rows.append(["lumped vs simple: largest component difference", "", "", "", "", "", "", "", f"{100 * worst:.2f} %", bool(worst <= 0.2)])  # fmt: skip
    fig = trim_figure(res["simple"], f"MegAWES ({kite.spec.n_panels} panels), simple tether")
    return Case(
        "trim", "Circular-flight trim (thesis §4, Table 3)", all(r[-1] for r in rows),
        "converged, residual ≤ 1e-9, ≤ 15 iterations, the thesis' signs; tether forces within 20 %",
        ["tether", "F_Tx [kN]", "F_Ty [kN]", "F_Tz [kN]", "|F_T| [kN]", "U0 [m/s]", "R0 [m]", "iterations",
         "residual", "verdict"],
        rows, fig,
        f"MegAWES, W = 15 m/s, pitch {TRIM_PITCH_DEG:g}°, the thesis' form (no gravity), VSM aerodynamics; forces in the "
        "rotating frame (x flight direction, y outward, z along the axis to the ground station). "
        "docs/trim.md.",
    )  # fmt: skip
