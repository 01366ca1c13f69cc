"""``awevsm.simulate``: a flight simulation with the VSM in the loop (``docs/simulation.md``).

The whole run is one compiled program. Two integrators:

* ``"rk4"`` (default): classical fixed-step Runge–Kutta 4 in a ``lax.scan``, the
  circulation Γ carried from stage to stage and step to step as the warm start of the
  next Γ solve (never differentiated: the solve's implicit rule gives the exact
  derivative whatever the start);
* ``"diffrax-rk4"``, ``"tsit5"``, ``"dopri5"``, ``"kvaerno5"``: ``diffrax.diffeqsolve``
  (fixed step, or adaptive with a PID step-size controller). Γ travels inside diffrax's
  state as ``dΓ/dt = (Γ* − Γ)/h₀`` (Γ* the stage's solve, h₀ the step), so that at the
  fixed step a stage's Γ is the average of the previous stages' solutions; the error
  norm ignores it.

A run ends early on an event, with its reason in ``Trajectory.status``: ground contact
(z_G < 0, with gravity), a slack simple tether (|p| < L), a Γ solve that failed, a
lumped tether that did not converge, or a non-finite state.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from awevsm.errors import InputError
from awevsm.flight.free_flight import FlightTrimResult
from awevsm.flight.problem import (
    TrimOptions,
    TrimResult,
    kite_about_cg,
    mass_properties,
    rigid_mass_properties,
)
from awevsm.simulation.integrate import progress_sink, run_program
from awevsm.simulation.model import Config, evaluate, kite_reference
from awevsm.simulation.start import Start, from_flight_trim, from_state, from_trim
from awevsm.simulation.trajectory import Trajectory
from awevsm.vsm.circulation import SolverOptions
from awevsm.vsm.geometry import Kite
from awevsm.vsm.geometry_cache import known_geometry

__all__ = ["simulate", "setup", "run_program", "MEGAWES_WINCH", "DEFAULT_LIMITS"]

#: MegAWES' winch (awegroup/MegAWES Src/Common/initAllSimParams_DE2019.m, dynamics-notes §2):
#: drum radius [m], inertia [kg m²], friction [N m s/rad], limits [m/s², m/s], traction set-point [N].
MEGAWES_WINCH = dict(radius=0.4, inertia=32.0, friction=10.0, a_max=5.0, v_max=25.0, force_set=1.37659e6)

#: Control saturation when the kite file gives no range (kite files have none yet): ΔC_L ±1
#: (about the largest a plain flap gives); a deflection ±19°
#: (MegAWES' elevator and rudder, initAllSimParams_DE2019.m).
DEFAULT_LIMITS = dict(delta_cl=1.0, polar=np.deg2rad(19.0))

_WIND_KEYS = ("W", "z_ref", "z0", "exponent", "step", "t_step", "gust", "t_gust", "T_gust")


def _wind(wind, shear, gust, step, start: Start):
    """(kind, params, user function)."""
    if callable(wind):
        return "user", {k: 0.0 for k in _WIND_KEYS}, wind
    W = start.wind if wind is None else wind
    try:
        W = float(W)
    except (TypeError, ValueError):
        raise InputError("wind", wind, "a wind speed [m/s] or a function (t, position) → (3,)") from None
    if not (np.isfinite(W) and 0.0 <= W <= 60.0):
        raise InputError("wind", W, "a wind speed in [0, 60] m/s")
    p = dict(
        W=W, z_ref=100.0, z0=0.1, exponent=1.0 / 7.0, step=0.0, t_step=1e30, gust=0.0, t_gust=1e30, T_gust=1.0
    )
    kind = "uniform"
    if shear:
        shear = dict(shear)
        kind = shear.pop("law", "log")
        if kind not in ("log", "power"):
            raise InputError("shear.law", kind, '"log" or "power"')
        for k, v in shear.items():
            if k not in ("z_ref", "z0", "exponent"):
                raise InputError(f"shear.{k}", v, "z_ref, z0 or exponent")
            p[k] = float(v)
        if not (p["z_ref"] > 0 and p["z0"] > 0):
            raise InputError("shear", shear, "z_ref > 0 and z0 > 0 [m]")
    if step:
        p["step"], p["t_step"] = float(step["dW"]), float(step["t"])
    if gust:
        p["gust"], p["t_gust"], p["T_gust"] = (
            float(gust["amplitude"]),
            float(gust["t"]),
            float(gust["duration"]),
        )
        if not p["T_gust"] > 0:
            raise InputError("gust.duration", p["T_gust"], "> 0 s")
    return kind, p, None


def _limits(kite: Kite, limits):
    lo, hi = [], []
    for c in kite.spec.controls:
        lim = DEFAULT_LIMITS[c.model] if limits is None or c.name not in limits else limits[c.name]
        lim = (-lim, lim) if np.ndim(lim) == 0 else tuple(lim)
        lo.append(float(lim[0]))
        hi.append(float(lim[1]))
    return np.asarray(lo), np.asarray(hi)


def setup(
    kite: Kite,
    start,
    *,
    conditions=None,
    trim_options: TrimOptions = TrimOptions(),
    aero="vsm",
    tether=None,
    winch=None,
    wind=None,
    shear=None,
    gust=None,
    step=None,
    controller="default",
    limits=None,
    solver: SolverOptions | None = None,
    particles: int = 15,
    tether_damping: float | None = None,
    altitude: float = 1000.0,
    gamma_solve: str = "default",
    chord_steps: int = 2,
):
    """``(Config, P, y0, carry0, Start)``: the static choices, the parameters (a pytree:
    differentiate or vmap over it) and the initial state of a run."""
    if not isinstance(kite, Kite):
        raise InputError("kite", type(kite).__name__, "an awevsm Kite")
    if isinstance(start, TrimResult):
        st = from_trim(kite, conditions, start, trim_options)
    elif isinstance(start, FlightTrimResult):
        st = from_flight_trim(kite, start, altitude)
    elif isinstance(start, dict):
        st = from_state(kite, start, wind=0.0 if wind is None or callable(wind) else float(wind))
    elif isinstance(start, Start):
        st = start
    else:
        raise InputError("start", type(start).__name__, "a TrimResult, a FlightTrimResult or a state dict")
    if tether is None:
        tether = st.tether if st.kind != "state" else ("simple" if st.line is not None else "none")
    if tether not in ("simple", "lumped", "dynamic", "none"):
        raise InputError("tether", tether, '"simple", "lumped", "dynamic" or "none"')
    if tether != "none" and st.line is None:
        raise InputError("tether", tether, '"none" (the start has no tether line)')
    if aero not in ("vsm", "lut", "none") and not hasattr(aero, "axes"):
        raise InputError("aero", aero, '"vsm", "lut", "none" or a Table of awevsm lut')
    # Winch.
    winch_kind, winch_p, reel_fn = "fixed", dict(MEGAWES_WINCH), None
    if winch is not None:
        if winch == "force" or (isinstance(winch, dict) and winch.get("kind") == "force"):
            winch_kind = "force"
            if isinstance(winch, dict):
                winch_p.update({k: float(v) for k, v in winch.items() if k != "kind"})
        elif callable(winch):
            winch_kind, reel_fn = "prescribed", winch
        else:
            try:
                vr = float(winch)
            except (TypeError, ValueError):
                raise InputError(
                    "winch", winch, 'a reel-out speed [m/s], a function v_r(t) or "force"'
                ) from None
            if not (np.isfinite(vr) and abs(vr) <= 25.0):
                raise InputError("winch", vr, "a reel-out speed in [-25, 25] m/s")
            winch_kind = "prescribed"
            winch_p["v_r"] = vr
        if tether == "none":
            raise InputError("winch", winch, "None in free flight (no tether)")
    # Controller.
    if controller == "default":
        controller = "lqr" if st.kind == "trim" else None
    K = np.zeros((len(kite.controls), 12))
    user_ctl = None
    if controller is None or controller == "none":
        ctl_kind = "frozen"
    elif controller == "lqr":
        if st.kind != "trim":
            raise InputError("controller", "lqr", "None or a callable (the LQR needs a tethered trim start)")
        from awevsm.flight.control import lqr
        from awevsm.flight.dynamics import linear_stability

        c0 = conditions.replace(reel_out=0.0) if st.reel_out else conditions
        K = np.asarray(lqr(linear_stability(kite, c0, start, trim_options)).K, float)
        ctl_kind = "lqr"
    elif hasattr(controller, "K"):
        K, ctl_kind = np.asarray(controller.K, float), "lqr"
    elif callable(controller):
        ctl_kind, user_ctl = "user", controller
    else:
        raise InputError("controller", controller, '"lqr", None or a callable u(t, state)')
    wind_kind, wind_p, user_wind = _wind(wind, shear, gust, step, st)
    lo, hi = _limits(kite, limits)
    bad = np.flatnonzero((st.controls < lo - 1e-12) | (st.controls > hi + 1e-12))
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"controls[{kite.controls[i]!r}]", float(st.controls[i]),
            f"within the saturation [{lo[i]:g}, {hi[i]:g}] at the start (widen limits=)",
        )  # fmt: skip
    if solver is None:
        solver = trim_options.solver if st.kind == "trim" else SolverOptions()
    kite_cg = kite_about_cg(kite)
    mp = mass_properties(kite) if tether != "none" else rigid_mass_properties(kite)
    D = np.array([-1.0, 1.0, -1.0])
    r_att = (
        D * (np.asarray(mp["attachment"], float) - np.asarray(mp["cg"], float))
        if tether != "none"
        else np.zeros(3)
    )
    cfg = Config(
        tether=tether, tether_drag=st.tether_drag, particles=particles, winch=winch_kind, controller=ctl_kind,
        wind=wind_kind, aero=aero if aero in ("vsm", "none") else "lut", solver=solver, lumped=trim_options.lumped,
        ground=bool(st.gravity and np.any(st.g != 0)), user_controller=user_ctl, user_wind=user_wind,
        user_reel_out=reel_fn,
    )  # fmt: skip
    f = lambda x: jnp.asarray(np.asarray(x, dtype=float))  # noqa: E731
    frame = st.frame or dict(
        C_GR0=np.eye(3),
        C0=np.eye(3),
        axis=np.array([1.0, 0, 0]),
        Omega=0.0,
        p0=np.zeros(3),
        e_t0=np.zeros(3),
        v_r=0.0,
    )
    line = st.line
    if line is not None and tether == "simple" and not st.tether_drag:
        line = line.replace(cd=0.0)
    P = dict(
        kite=kite_cg, geometry=known_geometry(kite_cg, solver), kite_ref=kite_reference(kite_cg),
        mass=f(mp["mass"]), inertia=f(mp["inertia"]), inertia_inv=f(np.linalg.inv(np.asarray(mp["inertia"], float))), r_att=f(r_att), rho=f(st.rho), g=f(st.g),
        thrust=f(st.thrust), line=line, wind={k: f(v) for k, v in wind_p.items()},
        control=dict(u0=f(st.controls), K=f(K), lo=f(lo), hi=f(hi)),
        frame={k: f(frame[k]) for k in ("C_GR0", "C0", "axis", "Omega", "p0", "e_t0", "v_r")},
        winch={k: f(v) for k, v in winch_p.items()},
        tether_damping=f(0.0 if tether_damping is None else tether_damping),
    )  # fmt: skip
    y0 = np.asarray(st.y0, float)
    if winch_kind != "fixed":
        v_r0 = float(reel_fn(0.0)) if reel_fn is not None else winch_p.get("v_r", st.reel_out)
        y0 = np.concatenate([y0, [float(line.length), v_r0]])
    if tether == "dynamic":
        y0 = np.concatenate([y0, _dynamic_start(P, cfg, y0, particles, line)])
        if tether_damping is None:
            # A damping of about 5 % of critical for the segments' axial mode.
            ls = float(line.length) / (particles + 1)
            m = float(line.mass_per_length) * ls
            P["tether_damping"] = f(0.1 * np.sqrt(float(line.EA) / ls * m) * ls)
    if cfg.aero == "vsm" and solver.wake == "body" and gamma_solve in ("default", "chord"):
        # The frozen vortex system and its inverse Jacobian at the start (fast_solve).
        from awevsm.analyses.frozen import freeze
        from awevsm.simulation.lut import start_state

        P["geometry"] = freeze(kite_cg, solver, reference=start_state(kite_cg, st, solver))
        cfg = dataclasses.replace(cfg, gamma_solve="chord", chord_steps=chord_steps)
    elif gamma_solve == "chord":
        raise InputError(
            "gamma_solve", gamma_solve, '"newton" unless solver.wake is "body" (a frozen system)'
        )
    if cfg.aero == "lut":
        from awevsm.simulation.lut import lut_model

        P["lut"] = lut_model(kite_cg, aero, st, solver)
    n = kite.spec.n_panels
    carry0 = dict(gamma=jnp.zeros(n) if st.gamma is None else f(st.gamma), tension=jnp.zeros(3))
    if cfg.tether == "lumped":
        carry0["tension"] = _lumped_guess(P, cfg, y0)
    return cfg, P, jnp.asarray(y0), carry0, st


def _lumped_guess(P, cfg, y0):
    from awevsm.flight.rigid_body import quaternion_dcm
    from awevsm.flight.tether import initial_tension

    C = np.asarray(quaternion_dcm(jnp.asarray(y0[6:10])))
    p_att = y0[0:3] + C @ np.asarray(P["r_att"])
    return initial_tension(jnp.asarray(p_att), P["line"], P["g"])


def _initial_gamma(cfg, P, y0, carry0):
    """Γ at the start, from Γ = 0 (the first solve of the run is the only cold one)."""
    _, carry, _ = jax.jit(evaluate, static_argnums=0)(cfg, P, 0.0, jnp.asarray(y0), carry0)
    return jax.lax.stop_gradient(carry["gamma"])


def _dynamic_start(P, cfg, y0, n, line):
    """The dynamic tether's particles at the start: on the straight line to the
    attachment point, at rest in the frame that turns with the kite (v = ω × x)."""
    from awevsm.flight.rigid_body import quaternion_dcm

    C = np.asarray(quaternion_dcm(jnp.asarray(y0[6:10])))
    p_att = y0[0:3] + C @ np.asarray(P["r_att"])
    v_att = y0[3:6] + C @ np.cross(y0[10:13], np.asarray(P["r_att"]))
    om = np.cross(p_att, v_att) / np.dot(p_att, p_att)
    s = np.arange(1, n + 1) / (n + 1)
    X = s[:, None] * p_att[None]
    V = np.cross(om[None], X)
    return np.concatenate([X.reshape(-1), V.reshape(-1)])


_run_jit = jax.jit(run_program, static_argnames=("cfg", "n_save", "every", "method"))


def simulate(
    kite: Kite,
    start,
    duration: float,
    *,
    dt: float | None = None,
    aero="vsm",
    tether=None,
    winch=None,
    wind=None,
    controller="default",
    conditions=None,
    trim_options: TrimOptions = TrimOptions(),
    shear: dict | None = None,
    gust: dict | None = None,
    step: dict | None = None,
    limits: dict | None = None,
    solver: SolverOptions | None = None,
    save_every: int = 1,
    method: str = "rk4",
    rtol: float = 1e-6,
    atol: float = 1e-6,
    particles: int = 15,
    altitude: float = 1000.0,
    gamma_solve: str = "default",
    chord_steps: int = 2,
    progress=None,
) -> Trajectory:
    """Fly ``kite`` from ``start`` for ``duration`` seconds.

    Args:
        start: a :class:`~awevsm.flight.problem.TrimResult` (give its ``conditions`` and
            ``trim_options``; the run starts on the circle), a
            :class:`~awevsm.flight.free_flight.FlightTrimResult` (free flight at
            ``altitude``) or a state dict (:func:`awevsm.simulation.start.from_state`).
        dt: the time step [s] (default 0.01; the adaptive methods' first step).
        aero: ``"vsm"`` (the VSM at every evaluation), ``"lut"`` (a table built on the
            fly about the start) or a :class:`~awevsm.analyses.lut.Table`.
        tether: ``"simple"``, ``"lumped"``, ``"dynamic"`` or ``"none"`` (default: the
            trim's, ``"none"`` in free flight).
        winch: None (fixed length), a reel-out speed [m/s], a function v_r(t) or
            ``"force"`` (MegAWES' winch, :data:`MEGAWES_WINCH`; a dict overrides).
        wind: a speed [m/s] along x_G (default: the trim's) or a JAX function
            ``(t, position) → (3,)``; ``shear`` ``{"law": "log"|"power", "z_ref", "z0",
            "exponent"}``, ``step`` ``{"t", "dW"}``, ``gust`` ``{"t", "duration",
            "amplitude"}`` (1−cos).
        controller: ``"default"`` (the LQR about a tethered trim, else frozen), ``"lqr"``,
            None (frozen at the start's controls), an :class:`~awevsm.flight.control.LQR`
            or a callable ``u(t, y) → controls`` (y the state vector); saturated at
            ``limits`` (``{name: bound or (lo, hi)}``, default :data:`DEFAULT_LIMITS`).
        method: ``"rk4"`` (lax.scan) or a diffrax method (``"diffrax-rk4"``,
            ``"tsit5"``, ``"dopri5"``, ``"kvaerno5"``; ``rtol``, ``atol`` for the adaptive).
        save_every: keep every n-th step.
        progress: None or a callable of the simulated time [s], called at every saved
            instant while the compiled run goes on (the CLI's progress bar).
        gamma_solve: ``"default"`` (with ``solver.wake == "body"`` the warm chord steps
            on a frozen vortex system, :mod:`awevsm.simulation.fast_solve`, else
            Newton warm-started), ``"chord"`` or ``"newton"``; ``chord_steps`` per
            evaluation before the residual check.
    """
    dt = 0.01 if dt is None else float(dt)
    if not (np.isfinite(dt) and 0 < dt <= 1.0):
        raise InputError("dt", dt, "a time step in (0, 1] s")
    try:
        duration = float(duration)
    except (TypeError, ValueError):
        raise InputError("duration", duration, "a duration [s]") from None
    if not (np.isfinite(duration) and 0 < duration <= 1e5):
        raise InputError("duration", duration, "a duration in (0, 1e5] s")
    if method not in ("rk4", "diffrax-rk4", "tsit5", "dopri5", "kvaerno5"):
        raise InputError("method", method, '"rk4", "diffrax-rk4", "tsit5", "dopri5" or "kvaerno5"')
    if not (isinstance(save_every, int) and save_every >= 1):
        raise InputError("save_every", save_every, "an integer ≥ 1")
    cfg, P, y0, carry0, st = setup(
        kite, start, conditions=conditions, trim_options=trim_options, aero=aero, tether=tether, winch=winch,
        wind=wind, shear=shear, gust=gust, step=step, controller=controller, limits=limits, solver=solver,
        particles=particles, altitude=altitude, gamma_solve=gamma_solve, chord_steps=chord_steps,
    )  # fmt: skip
    if progress is not None:
        cfg = dataclasses.replace(cfg, progress=True)
        progress_sink[0] = progress
    n_steps = max(int(round(duration / dt)), 1)
    n_save = n_steps // save_every + 1
    if method == "rk4":
        # One program per power of two of saved points: runs of other lengths reuse it
        # (the blocks past n_save are not computed; their zeros are cut off here).
        n_max = max(64, 1 << (n_save - 1).bit_length())
        out = jax.device_get(
            _run_jit(cfg, P, y0, carry0, dt, n_save=n_max, every=save_every, n_live=jnp.asarray(n_save))
        )
        out = {k: v if k.startswith("final") else jax.tree_util.tree_map(lambda a: a[:n_save], v)
               for k, v in out.items()}  # fmt: skip
    else:
        out = jax.device_get(
            _run_jit(
                cfg, P, y0, carry0, dt, n_save=n_save, every=save_every, method=method, rtol=rtol, atol=atol
            )
        )
    return Trajectory.from_run(out, cfg, st, kite)
