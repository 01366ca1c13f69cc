"""The simulator's equations: one right-hand side for tethered and free flight
(``docs/simulation.md``).

**Ground frame G** (inertial): origin at the ground station, ``x_G`` downwind, ``z_G``
up (the ground frame of :mod:`awevsm.flight.balance`). Gravity is ``(0, 0, −g)``; the
wind blows along ``x_G``. In the thesis' form (no gravity, the wind along the circle
axis) the same frame is used with g = 0 and the circle axis along ``x_G``; there is no
ground then, so ground contact is not checked.

**State** ``y``: the CG's position ``p`` (3) and velocity ``v`` (3) in G, the attitude
quaternion ``q`` (4, scalar first, body → G; body axes x forward, y right, z down),
the body rates ``ω`` (3); with a winch the tether's unstretched length ``L`` and the
reel-out speed ``v_r``; with the dynamic tether the particles' positions and
velocities (3N each, G).

**Equations** (Newton–Euler, shared with the flight-dynamics model through
:func:`awevsm.flight.rigid_body.newton_euler`):

    ṗ = v,   m v̇ = C (F_aero,B) + F_tether + m g,   q̇ = ½ q ⊗ (0, ω),
    I ω̇ + ω × I ω = M_aero + r_att × Cᵀ F_tether,

with ``C = C(q/|q|)``. The aerodynamics are those of the VSM (or a table) in the
apparent wind ``w(t, p) − v`` at the CG, with the body rates and the controls.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from awevsm.flight.balance import GEOMETRY_TO_BODY
from awevsm.flight.rigid_body import air_data, newton_euler, quaternion_dcm, quaternion_rates
from awevsm.flight.tether import LumpedOptions, TetherProperties, lumped_tether, simple_tether
from awevsm.vsm.circulation import SolverOptions
from awevsm.vsm.geometry import reference_values
from awevsm.vsm.solve import solve_jitted
from awevsm.vsm.state import State

__all__ = [
    "Config",
    "evaluate",
    "rhs",
    "wind_at",
    "rotating_state",
    "from_rotating_state",
    "rotating_rhs",
    "rodrigues",
    "STOP_REASONS",
]

_D = GEOMETRY_TO_BODY

#: Why a run stops; index = the code a run carries.
STOP_REASONS = ("completed", "ground_contact", "slack_tether", "aero_failed", "tether_failed", "nonfinite")


@dataclasses.dataclass(frozen=True)
class Config:
    """Static choices of a simulation (hashable: changing one recompiles).

    tether: ``"simple"``, ``"lumped"`` (quasi-static), ``"dynamic"`` or ``"none"``;
    tether_drag: the simple line's drag; particles: the dynamic tether's N;
    winch: ``"fixed"``, ``"prescribed"`` or ``"force"``; controller: ``"frozen"``,
    ``"lqr"`` or ``"user"``; wind: ``"uniform"``, ``"log"``, ``"power"`` or ``"user"``;
    aero: ``"vsm"`` or ``"lut"``; ground: check ground contact; refresh: the RK4 steps
    between refreshes of the chord solve's inverse Jacobian (0: the start's throughout).
    """

    tether: str = "simple"
    tether_drag: bool = True
    particles: int = 15
    winch: str = "fixed"
    controller: str = "frozen"
    wind: str = "uniform"
    aero: str = "vsm"
    gamma_solve: str = "newton"
    chord_steps: int = 2
    refresh: int = 8
    solver: SolverOptions = SolverOptions()
    lumped: LumpedOptions = LumpedOptions()
    ground: bool = True
    user_controller: Callable | None = None
    user_wind: Callable | None = None
    user_reel_out: Callable | None = None
    lut_table: object = None
    progress: bool = False

    @property
    def n_state(self) -> int:
        return (
            13 + (2 if self.winch != "fixed" else 0) + (6 * self.particles if self.tether == "dynamic" else 0)
        )


def rodrigues(axis, angle):
    """Rotation matrix (3, 3) by ``angle`` about the unit ``axis``."""
    k = jnp.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return jnp.eye(3) + jnp.sin(angle) * k + (1.0 - jnp.cos(angle)) * (k @ k)


# ----------------------------------------------------------------------------- wind


def wind_at(cfg: Config, P: dict, t, x):
    """The wind velocity (3,) in G at time ``t`` and position ``x`` (3,).

    ``uniform``: W x̂_G; ``log``: W ln(z/z0)/ln(z_ref/z0); ``power``: W (z/z_ref)^a
    (z clipped at z0 or 1 m); plus a step ``ΔW`` at ``t_step`` and a 1−cos gust of
    amplitude ``A`` from ``t_gust`` over ``T_gust``: ``½ A (1 − cos(2π (t − t_g)/T_g))``;
    ``user``: ``P``'s function of (t, x) alone."""
    w = P["wind"]
    if cfg.wind == "user":
        return jnp.asarray(cfg.user_wind(t, x), dtype=float)
    speed = w["W"]
    if cfg.wind == "log":
        z = jnp.maximum(x[2], 2.0 * w["z0"])
        speed = speed * jnp.log(z / w["z0"]) / jnp.log(w["z_ref"] / w["z0"])
    elif cfg.wind == "power":
        z = jnp.maximum(x[2], 1.0)
        speed = speed * (z / w["z_ref"]) ** w["exponent"]
    speed = speed + w["step"] * (t >= w["t_step"])
    tau = (t - w["t_gust"]) / w["T_gust"]
    inside = (tau >= 0.0) & (tau <= 1.0)
    speed = speed + jnp.where(inside, 0.5 * w["gust"] * (1.0 - jnp.cos(2 * jnp.pi * tau)), 0.0)
    return jnp.stack([speed, 0.0 * speed, 0.0 * speed])


# ------------------------------------------------------------- the rotating frame


def rotating_state(y, t, R):
    """The 12 rotating-frame states of :data:`awevsm.flight.dynamics.STABILITY_STATES`
    (δr, δv, δΘ, δω relative to the trim's circle) of the ground-frame state ``y`` at
    time ``t``; ``R`` the trim's frame data (:func:`awevsm.simulation.start.trim_frame`).
    The frame R(t) turns at Ω about the circle axis through the ground station."""
    rot = rodrigues(R["axis"], R["Omega"] * t)
    C_GR = rot @ R["C_GR0"]
    p, v, q, w = y[0:3], y[3:6], y[6:10], y[10:13]
    om_G = R["Omega"] * R["axis"]
    # With reel-out the reference moves out along the tether at v_r (the trim's
    # quasi-steady kinematics): the CG at rot (p0 + v_r t e_t0).
    e_t = rot @ R["e_t0"]
    dr = C_GR.T @ (p - rot @ (R["p0"] + R["v_r"] * t * R["e_t0"]))
    dv = C_GR.T @ (v - jnp.cross(om_G, p) - R["v_r"] * e_t)
    C_GB = quaternion_dcm(q / jnp.sqrt(jnp.sum(q * q)))
    pert = R["C0"].T @ (C_GR.T @ C_GB)
    theta = -jnp.arcsin(jnp.clip(pert[2, 0], -1.0, 1.0))
    ang = jnp.stack([jnp.arctan2(pert[2, 1], pert[2, 2]), theta, jnp.arctan2(pert[1, 0], pert[0, 0])])
    dw = w - C_GB.T @ om_G
    return jnp.concatenate([dr, dv, ang, dw])


def from_rotating_state(s, R):
    """The ground-frame state (13,) at t = 0 of the 12 rotating-frame states ``s``
    (the inverse of :func:`rotating_state` at t = 0)."""
    from awevsm.flight.rigid_body import dcm_quaternion, euler_dcm

    C_GR = R["C_GR0"]
    dr, dv, ang, dw = s[0:3], s[3:6], s[6:9], s[9:12]
    p = R["p0"] + C_GR @ dr
    om_G = R["Omega"] * R["axis"]
    v = C_GR @ dv + jnp.cross(om_G, p) + R["v_r"] * R["e_t0"]
    C_GB = C_GR @ R["C0"] @ euler_dcm(ang[0], ang[1], ang[2])
    w = C_GB.T @ om_G + dw
    return jnp.concatenate([p, v, dcm_quaternion(C_GB), w])


def rotating_rhs(cfg: Config, P: dict, s, carry):
    """ds/dt of the 12 rotating-frame states at t = 0: the simulator's right-hand side
    carried to the states of :func:`awevsm.flight.dynamics.rigid_rhs` (the chain rule
    through :func:`rotating_state`, ∂/∂t included)."""
    y = from_rotating_state(s, P["frame"])
    ydot = rhs(cfg, P, 0.0, y, carry)
    return jax.jvp(lambda y, t: rotating_state(y, t, P["frame"]), (y, 0.0), (ydot, 1.0))[1]


# ----------------------------------------------------------------------- controls


def controls(cfg: Config, P: dict, t, y):
    """The controls (n,) at ``t``: frozen, the LQR ``u0 − K δs`` or the user's law,
    saturated at ``P["limits"]``."""
    c = P["control"]
    if cfg.controller == "lqr":
        u = c["u0"] - c["K"] @ rotating_state(y, t, P["frame"])
    elif cfg.controller == "user":
        u = jnp.asarray(cfg.user_controller(t, y), dtype=float)
    else:
        u = c["u0"]
    return jnp.clip(u, c["lo"], c["hi"])


# ---------------------------------------------------------------------- tethers


def _norm(x):
    return jnp.sqrt(jnp.sum(x * x, -1) + 1e-30)


def _line_omega(p_att, v_att, w_G):
    """The straight line's rotation about the ground station: its normal part from the
    attachment point's motion, ``p × v / |p|²``, its part along the line the kite's
    (``w_G``, the body's angular velocity in G). On the trim's circle it is the
    circle's rotation, as in the trim's tether."""
    e = p_att / _norm(p_att)
    return jnp.cross(p_att, v_att) / jnp.sum(p_att * p_att) + jnp.dot(w_G, e) * e


def dynamic_tether(P, cfg: Config, t, p_att, v_att, X, V):
    """The dynamic lumped-mass tether: particles ``X``, ``V`` (N, 3) between the ground
    station (node 0) and the attachment point (node N+1), N + 1 spring–damper segments
    of unstretched length ``L/(N+1)``, tension ``max(0, EA ε + c_d ε̇)`` (no
    compression: slack allowed), the normal drag ``½ ρ d C_D l |u_n| u_n`` of every
    segment (mean velocity of its ends relative to the wind at its midpoint) shared
    equally by its two ends, gravity on each particle of mass ``ρ_t l``. Returns
    (accelerations (N, 3), force on the kite (3,), ground tension (3,))."""
    line = P["line"]
    L = P["L"]
    n = X.shape[0]
    ls = L / (n + 1)
    nodes = jnp.concatenate([jnp.zeros((1, 3)), X, p_att[None]], 0)
    vel = jnp.concatenate([jnp.zeros((1, 3)), V, v_att[None]], 0)
    d = nodes[1:] - nodes[:-1]
    dl = _norm(d)
    e = d / dl[:, None]
    dv = vel[1:] - vel[:-1]
    eps = dl / ls - 1.0
    eps_dot = jnp.sum(dv * e, -1) / ls
    tension = jnp.where(eps > 0.0, jnp.maximum(line.EA * eps + P["tether_damping"] * eps_dot, 0.0), 0.0)
    T = tension[:, None] * e  # along each segment, pulling its lower node up
    mid = 0.5 * (nodes[1:] + nodes[:-1])
    wind = jax.vmap(lambda x: wind_at(cfg, P, t, x))(mid)
    u = 0.5 * (vel[1:] + vel[:-1]) - wind
    un = u - jnp.sum(u * e, -1, keepdims=True) * e
    drag = -0.5 * P["rho"] * line.diameter * line.cd * dl[:, None] * _norm(un)[:, None] * un
    m = line.mass_per_length * ls
    f = T[1:] - T[:-1] + 0.5 * (drag[1:] + drag[:-1]) + m * P["g"][None]
    acc = f / m
    # Half of the top segment rides with the kite (its weight and drag), as in the
    # quasi-static tether (awevsm.flight.tether, fix (c)).
    force_kite = -T[-1] + 0.5 * drag[-1] + 0.5 * m * P["g"]
    return acc, force_kite, T[0]


def tether_force(cfg: Config, P: dict, carry, t, y, p_att, v_att, w_G):
    """(force on the kite (3,), tension vector at the ground (3,), new carry, ok,
    extra state derivative)."""
    line = P["line"].replace(length=P["L"]) if cfg.winch != "fixed" else P["line"]
    if cfg.tether == "simple":
        wind = wind_at(cfg, P, t, 0.5 * p_att)
        om = _line_omega(p_att, v_att, w_G)
        f = simple_tether(p_att, line, om, wind, P["rho"], drag=cfg.tether_drag)
        e = p_att / _norm(p_att)
        ground = line.EA * (_norm(p_att) / line.length - 1.0) * e  # a massless line
        return f, ground, carry, jnp.asarray(True), None
    if cfg.tether == "lumped":
        wind = wind_at(cfg, P, t, 0.5 * p_att)
        if cfg.winch != "fixed":  # the line's material reels out radially (as in the trim)
            wind = wind - y[14] * p_att / _norm(p_att)
        om = _line_omega(p_att, v_att, w_G)
        lt = lumped_tether(p_att, line, om, wind, P["g"], P["rho"], cfg.lumped, guess=carry["tension"])
        return lt.force, lt.ground_tension, dict(carry, tension=lt.ground_tension), lt.converged, None
    if cfg.tether == "dynamic":
        n = cfg.particles
        k = y.shape[0] - 6 * n
        X = y[k : k + 3 * n].reshape(n, 3)
        V = y[k + 3 * n :].reshape(n, 3)
        Pl = dict(P, L=line.length, line=line)
        acc, f, tg = dynamic_tether(Pl, cfg, t, p_att, v_att, X, V)
        return f, tg, carry, jnp.asarray(True), jnp.concatenate([V.reshape(-1), acc.reshape(-1)])
    z = jnp.zeros(3)
    return z, z, carry, jnp.asarray(True), None


# ------------------------------------------------------------------ aerodynamics


def aerodynamics(cfg: Config, P: dict, st: State, gamma0):
    """(force (3,), moment (3,) in geometry axes about the CG, Γ (N,), [converged,
    residual, iterations]). ``gamma0``: the warm start (not differentiated)."""
    if cfg.aero == "none":  # no aerodynamics (the pendulum check)
        z = jnp.zeros(3)
        return z, z, gamma0, jnp.stack([1.0, 0.0, 0.0])
    if cfg.aero == "lut":
        from awevsm.simulation.lut import lut_loads

        f, m = lut_loads(P["lut"], P["kite_ref"], st)
        return f, m, gamma0, jnp.stack([1.0, 0.0, 0.0])
    if cfg.gamma_solve == "chord":
        from awevsm.simulation.fast_solve import chord_solve

        res = chord_solve(P["kite"], st, cfg.solver, gamma0, P["geometry"], cfg.chord_steps)
    elif cfg.gamma_solve == "chord-loop":
        res = _solve_chord(P["kite"], st, cfg.solver, gamma0, P["geometry"])
    else:
        res = solve_jitted(P["kite"], st, cfg.solver, jax.lax.stop_gradient(gamma0), P["geometry"])
    s = res.status
    stat = jnp.stack([s.converged.astype(float), s.residual, s.iterations.astype(float)])
    return res.force, res.moment, res.gamma, stat


def _solve_chord(kite, st: State, options: SolverOptions, gamma0, system):
    """The Γ solve on a frozen vortex system (``awevsm.freeze``, the wake along body x:
    nothing of the induction depends on the state), warm-started from ``gamma0``
    (``awevsm.analyses.frozen.frozen_gamma_solve``)."""
    from awevsm.analyses.frozen import frozen_gamma_solve

    return frozen_gamma_solve(system, kite, st, options, gamma0)


# ------------------------------------------------------------------------- rhs


def flight_state(cfg: Config, P: dict, t, y):
    """``(State, q/|q|, C_GB)``: the VSM's state (α, β, V in the apparent wind at the CG,
    the normalised rates, the controls) at ``(t, y)``."""
    p, v, q, w = y[0:3], y[3:6], y[6:10], y[10:13]
    qn = q / jnp.sqrt(jnp.sum(q * q))
    C = quaternion_dcm(qn)
    wind = wind_at(cfg, P, t, p)
    V, alpha, beta = air_data(C.T @ (v - wind))
    ref = P["kite_ref"]
    rates = jnp.stack([w[0] * ref["span"], w[1] * ref["chord"], w[2] * ref["span"]]) / (2 * V)
    u = controls(cfg, P, t, y)
    return State(alpha=alpha, beta=beta, airspeed=V, rho=P["rho"], rates=rates, controls=u), qn, C


def chord_preconditioner(cfg: Config, P: dict, t, y, gamma, j_inv):
    """The chord solve's preconditioner ``j_inv`` (N, N) refreshed towards the inverse
    Γ Jacobian at ``(t, y)`` and ``gamma`` (:func:`~awevsm.simulation.fast_solve.inverse_jacobian`;
    not differentiated)."""
    from awevsm.simulation.fast_solve import inverse_jacobian

    st, _, _ = flight_state(cfg, P, t, y)
    return inverse_jacobian(P["kite"], st, cfg.solver, gamma, P["geometry"], j_inv)


def evaluate(cfg: Config, P: dict, t, y, carry):
    """``(ẏ, new carry, diagnostics)`` at ``(t, y)``; ``carry`` holds the warm starts
    (``gamma``, and the lumped tether's ``tension``)."""
    m, inertia, r_att = P["mass"], P["inertia"], P["r_att"]
    p, v, w = y[0:3], y[3:6], y[10:13]
    st, qn, C = flight_state(cfg, P, t, y)
    V, alpha, beta, u = st.airspeed, st.alpha, st.beta, st.controls
    f_k, m_k, gamma, astat = aerodynamics(cfg, P, st, carry["gamma"])
    F_B = _D * f_k + P["thrust"]
    M_B = _D * m_k
    # Tether at the attachment point.
    Pt = P
    if cfg.winch != "fixed":
        Pt = dict(P, L=y[13])
    r_att_G = C @ r_att
    p_att = p + r_att_G
    w_G = C @ w
    v_att = v + jnp.cross(w_G, r_att_G)
    f_t, t_ground, carry_t, t_ok, extra = tether_force(cfg, Pt, carry, t, y, p_att, v_att, w_G)
    F_B = F_B + C.T @ f_t
    M_B = M_B + jnp.cross(r_att, C.T @ f_t)
    v_B = C.T @ v
    vdot_B, w_dot = newton_euler(m, inertia, v_B, w, F_B, M_B, inertia_inv=P["inertia_inv"])
    v_dot = C @ (vdot_B + jnp.cross(w, v_B)) + P["g"]
    q_dot = quaternion_rates(qn, w)
    parts = [v, v_dot, q_dot, w_dot]
    tension = _norm(t_ground)
    reel = jnp.asarray(0.0)
    if cfg.winch != "fixed":
        reel = y[14]
        if cfg.winch == "prescribed":
            if cfg.user_reel_out is None:  # a constant speed
                vr_dot = 0.0 * reel
            else:
                vr_dot = jax.jvp(cfg.user_reel_out, (t,), (jnp.ones_like(t),))[1]
        else:
            wp = P["winch"]
            # Drum: J ω̇ = r T − τ_g − c_f ω, ω = v_r / r; the traction law τ_g = r T_set.
            vr_dot = (
                wp["radius"]
                / wp["inertia"]
                * (wp["radius"] * (tension - wp["force_set"]) - wp["friction"] * reel / wp["radius"])
            )
            vr_dot = jnp.clip(vr_dot, -wp["a_max"], wp["a_max"])
            vr_dot = jnp.where((reel >= wp["v_max"]) & (vr_dot > 0), 0.0, vr_dot)
            vr_dot = jnp.where((reel <= -wp["v_max"]) & (vr_dot < 0), 0.0, vr_dot)
        parts += [jnp.stack([reel, vr_dot])]
    if extra is not None:
        parts.append(extra)
    ydot = jnp.concatenate(parts)
    strain_ok = jnp.asarray(True)
    if cfg.tether == "simple":
        L = Pt["L"] if cfg.winch != "fixed" else P["line"].length
        strain_ok = _norm(p_att) > L
    diag = dict(
        airspeed=V, alpha=alpha, beta=beta, controls=u, force=C @ (_D * f_k), moment=_D * m_k,
        tether_force=f_t, tension=tension, reel_out=reel, power=tension * reel, gamma_status=astat,
        aero_ok=astat[0] > 0.5, tether_ok=t_ok, strain_ok=strain_ok,
    )  # fmt: skip
    return ydot, dict(carry_t, gamma=gamma), diag


def rhs(cfg: Config, P: dict, t, y, carry):
    """ẏ at ``(t, y)`` with the warm starts ``carry``."""
    return evaluate(cfg, P, t, y, carry)[0]


def kite_reference(kite_cg) -> dict:
    ref = reference_values(kite_cg)
    return {k: jnp.asarray(ref[k], dtype=float) for k in ("span", "chord", "area")}


def tether_props(line: TetherProperties) -> TetherProperties:
    return line


def as_array(x):
    return jnp.asarray(np.asarray(x, dtype=float))
