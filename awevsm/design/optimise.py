"""``awevsm.optimise``: the trimmed kite's design for the most traction power under
constraints, by SciPy's SLSQP fed the exact Jacobians of :mod:`awevsm.design.program`.

**The loop.** The variables are scaled to [0, 1] by their bounds. Each new point z: the
designed kite and conditions (one compiled program), a trim at every azimuth on the host
(:func:`awevsm.trim`, warm-started from the last converged trims), then one evaluation of
the design functions with their Jacobian (one compiled program per design structure).
SLSQP asks for the objective and the constraints, then their Jacobians, at the same z:
both come from that one evaluation, cached by z.

**Failed trims** are not fatal. A trim that does not converge at z is retried along the
segment from the last converged design (t = ½, ¾, …, up to :data:`CONTINUATION_STEPS`
steps, each warm-started from the last); if z still does not trim, the evaluation
returns the last converged point's values with the objective raised by
:data:`FAIL_PENALTY` × |objective| and the constraints violated by 1, so SLSQP's line
search backtracks; the history records the point (``failed_trim``).

SLSQP stops at the first iterate where the KKT conditions below hold (``stop_at_kkt``), or
when the objective changes by less than ``tol``; where the stationarity is then still above
``kkt_tol`` it is restarted from its last point (:data:`RESTARTS` times at most).

**Multipliers and KKT.** At the end the Lagrange multipliers are those of the active set
(constraint rows within ``active_tol`` of their bound, variables at a bound) that best
satisfy stationarity, ∇f + Σ λ_i ∇g_i − μ_lo + μ_hi = 0, λ, μ ≥ 0, by non-negative least
squares (``scipy.optimize.nnls``); ``kkt`` reports the stationarity residual (scaled
variables, objective scaled by the start's power), the largest violation and the
complementarity.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from awevsm.design import program
from awevsm.design.constraints import CONSTRAINTS, DEFAULT_CONSTRAINTS, parse_constraints
from awevsm.design.controls import control_limits as _control_limits
from awevsm.design.functions import DesignProblem, linear_conditions, problem_data
from awevsm.design.kkt import constraint_rows, multipliers
from awevsm.design.mass import MassModel, mass_model
from awevsm.design.stability import lqr_weights
from awevsm.design.stall import stall_angles
from awevsm.design.tether_strength import SAFETY_FACTOR, ULTIMATE_STRENGTH
from awevsm.design.variables import default_bounds, parse_variables, variable_value
from awevsm.errors import InputError
from awevsm.flight.problem import TrimConditions, TrimOptions, TrimResult
from awevsm.flight.solve import trim
from awevsm.vsm.geometry import Kite

__all__ = ["optimise", "DesignResult", "DesignStatus", "setup", "Design"]

#: Continuation steps toward a point whose trim failed.
CONTINUATION_STEPS = 4
#: SLSQP restarts from its last point while the KKT stationarity is above its tolerance
#: (its quasi-Newton Hessian can stall the last steps of a search).
RESTARTS = 3
#: The objective's penalty at a point that does not trim, relative to its size.
FAIL_PENALTY = 1.0
#: The largest scaled constraint violation at which a search stops on the KKT check.
KKT_STOP_FEASIBILITY = 1e-9
#: The Levenberg–Marquardt iteration limit of the search's trims: warm-started, they
#: converge in at most 5–6 iterations; one that has not by this many is taken as failed
#: (and continued from the last good design) instead of running to the trim's own
#: limit (30), which made the failed trims 70 % of the megawes study's search time.
SEARCH_TRIM_ITERATIONS = 12


@dataclasses.dataclass(frozen=True)
class DesignStatus:
    """``converged`` (SLSQP's success and the KKT check), ``iterations``, ``reason``
    (SLSQP's message, or why the KKT check failed)."""

    converged: bool
    iterations: int
    reason: str


@dataclasses.dataclass(frozen=True)
class DesignResult:
    """The result of :func:`optimise`.

    Attributes:
        variables: ``{name: optimal value}`` (SI, radians); ``start``: the initial values.
        bounds: ``{name: (lower, upper)}``.
        kite, conditions: the kite and trim conditions with the optimal values.
        trims: the :class:`~awevsm.TrimResult` at each azimuth there; ``trim`` the first.
        objective, objective_start: the traction power at the optimum and the start [W].
        loyd_bound: Loyd's crosswind bound for the optimal kite at its trim and wind [W].
        constraints: ``{name: {"value", "bound", "multiplier", "active", "per_unit"}}``:
            the quantity's worst value and its bound (units as in
            :mod:`awevsm.design.constraints`), the Lagrange multiplier (the sum over the
            constraint's rows, for the scaled problem), whether a row is active, and
            ``per_unit``, dP*/d(bound) [W per bound unit] from the multiplier.
        bound_multipliers: ``{name: μ}`` of the variables at a bound (scaled problem).
        status: :class:`DesignStatus`.
        kkt: ``{"stationarity", "feasibility", "complementarity"}`` at the optimum.
        history: one dict per SLSQP iteration: ``objective`` [W], ``violation`` (largest
            scaled g > 0), ``step`` (scaled step norm), ``failed_trims``; and one per point
            that did not trim (``failed_trim``: True, ``z``).
        evaluations: the number of design evaluations; ``seconds``: the wall time.
        compiled: compiled design programs after the run (:func:`~awevsm.design.program.compiled_count`).
    """

    variables: dict
    start: dict
    bounds: dict
    kite: Kite
    conditions: TrimConditions
    trims: tuple
    objective: float
    objective_start: float
    loyd_bound: float
    constraints: dict
    bound_multipliers: dict
    status: DesignStatus
    kkt: dict
    history: list
    evaluations: int
    seconds: float
    compiled: int

    @property
    def trim(self) -> TrimResult:
        return self.trims[0]


@dataclasses.dataclass
class Design:
    """A design problem set up for evaluation (:func:`setup`): the problem's static
    structure, the starting kite and conditions, the bounds and a trim cache."""

    prob: DesignProblem
    kite: Kite
    conditions: TrimConditions
    z0: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    X: np.ndarray  # the last converged trims' unknowns (n_az, 6)
    z_good: np.ndarray
    n_eval: int = 0
    ahead: list = None  # the design programs' compilations in the background (program.compile_ahead)
    data: dict = None  # the design program's data (functions.problem_data)

    @property
    def names(self):
        return [v.name for v in self.prob.variables]

    @property
    def trim_options(self) -> TrimOptions:
        """The options of the design's host trims: the problem's, with at most
        :data:`SEARCH_TRIM_ITERATIONS` iterations."""
        o = self.prob.options
        return dataclasses.replace(o, max_iter=min(o.max_iter, SEARCH_TRIM_ITERATIONS))

    def _wait(self, i):
        if self.ahead is not None and self.ahead[i] is not None:
            self.ahead[i].join()
            self.ahead[i] = None

    def point(self, z):
        """The kite and conditions of the design z (physical)."""
        self._wait(0)
        return program.design_kite(
            self.kite, self.conditions, np.asarray(z, dtype=float), prob=self.prob.kite_structure
        )

    def trims(self, z, X=None):
        """The trims of design z at every azimuth from the unknowns X (default: the last
        converged), or None if one fails."""
        X = self.X if X is None else X
        kite, cond = self.point(z)
        out = []
        conds = [cond.replace(azimuth=phi) for phi in self.prob.azimuths]
        if self.prob.closed_loop:
            conds.append(linear_conditions(cond, self.prob))
        opts = self.trim_options
        for i, c in enumerate(conds):
            r = trim(kite, c, opts, guess=X[i])
            if not bool(r.converged):
                return None
            out.append(r)
        return out

    def trims_by_continuation(self, z):
        """:meth:`trims` at z, else along the segment from the last converged design."""
        r = self.trims(z)
        if r is not None or self.z_good is None:
            return r, 0
        z_a, X = self.z_good, self.X
        t_done, t = 0.0, 0.5
        for k in range(1, CONTINUATION_STEPS + 1):
            z_t = z_a + t * (z - z_a)
            rt = self.trims(z_t, X)
            if rt is not None:
                X = np.stack([np.asarray(q.x) for q in rt])
                t_done = t
                if t == 1.0:
                    return rt, k
                t = 1.0
            else:
                t = 0.5 * (t_done + t)
        return None, CONTINUATION_STEPS

    def evaluate(self, z):
        """``(values, jacobian, aux, trims)`` at z, or None where z does not trim."""
        self.n_eval += 1
        r, _ = self.trims_by_continuation(z)
        if r is None:
            return None
        X = np.stack([np.asarray(q.x) for q in r])
        self._wait(1)
        vals, J, R, aux = program.evaluate(
            self.kite, self.conditions, X, np.asarray(z, float), self.data, prob=self.prob
        )
        if not (np.all(np.isfinite(vals)) and np.all(np.isfinite(J))):
            return None  # e.g. a Riccati equation without a stabilising solution
        self.X, self.z_good = X, np.asarray(z, float).copy()
        return np.asarray(vals), np.asarray(J), aux, r


def _resolve_constraints(cons, kite, cond, z0, variables, opts):
    """``(name, sense, bound, scale)`` with the start-dependent bounds resolved."""
    out = []
    start = None
    for c in cons:
        bound, scale = c.bound, CONSTRAINTS[c.name][2]
        if bound is None:  # span, aspect_ratio, tail_volume: from the start
            if start is None:
                start = _start_geometry(kite)
            bound = (1.3 if c.sense == "<=" else 0.8) * start[c.name]
        if scale is None:
            scale = "bound" if bound == "design" else abs(float(bound))
        out.append((c.name, c.sense, bound if bound == "design" else float(bound),
                    None if scale == "bound" else float(scale)))  # fmt: skip
    return tuple(out)


def _start_geometry(kite):
    from awevsm.design.functions import first_span_area, tail_volume

    b, S = first_span_area(kite)
    return {"span": float(b), "aspect_ratio": float(b**2 / S), "tail_volume": float(tail_volume(kite))}


def setup(kite: Kite, conditions: TrimConditions, variables, constraints=DEFAULT_CONSTRAINTS,
          options: TrimOptions = TrimOptions(), bounds: dict | None = None, mass="default",
          azimuths: int = 4, control_limits: dict | None = None, deflection_deg: float = 19.0,
          strength: float = ULTIMATE_STRENGTH, safety_factor: float = SAFETY_FACTOR) -> Design:  # fmt: skip
    """The :class:`Design` of ``kite`` at ``conditions`` (arguments as :func:`optimise`);
    trims the start."""
    if not isinstance(kite, Kite):
        raise InputError("kite", type(kite).__name__, "a Kite")
    if not isinstance(conditions, TrimConditions):
        raise InputError("conditions", type(conditions).__name__, "a TrimConditions")
    if not isinstance(options, TrimOptions):
        raise InputError("options", type(options).__name__, "a TrimOptions")
    vs = parse_variables(kite, variables)
    cons = parse_constraints(constraints)
    z0 = np.array([float(variable_value(kite, conditions, v)) for v in vs])
    bounds = dict(bounds or {})
    unknown = set(bounds) - {v.name for v in vs}
    if unknown:
        raise InputError("bounds", sorted(unknown), f"names of the variables {[v.name for v in vs]}")
    lo, hi = np.empty(len(vs)), np.empty(len(vs))
    for i, v in enumerate(vs):
        b = bounds.get(v.name, default_bounds(kite, conditions, v, z0[i]))
        try:
            lo[i], hi[i] = (float(b[0]), float(b[1]))
        except (TypeError, ValueError, IndexError):
            raise InputError(f"bounds.{v.name}", b, "(lower, upper)") from None
        if not (np.isfinite(lo[i]) and np.isfinite(hi[i]) and lo[i] < hi[i]):
            raise InputError(f"bounds.{v.name}", b, "finite lower < upper")
        if not lo[i] <= z0[i] <= hi[i]:
            raise InputError(f"bounds.{v.name}", b, f"bounds around the start {z0[i]:g}")
    if any(v.kind == "reel_out" for v in vs) and lo[[v.kind == "reel_out" for v in vs]][0] < 0:
        raise InputError("bounds.reel_out", tuple(lo), "a reel-out ≥ 0 m/s")
    if mass == "default":
        mm = mass_model(kite)
    elif mass is None or isinstance(mass, MassModel):
        mm = mass
    else:
        raise InputError("mass", mass, "'default', None or a MassModel")
    if azimuths < 1 or int(azimuths) != azimuths:
        raise InputError("azimuths", azimuths, "a whole number ≥ 1")
    az = tuple(2 * np.pi * i / azimuths for i in range(int(azimuths))) if options.gravity else (
        float(conditions.azimuth),)  # fmt: skip
    prob = DesignProblem(
        variables=vs, constraints=_resolve_constraints(cons, kite, conditions, z0, vs, options), options=options,
        azimuths=az, mass_model=mm, n_panels=kite.spec.n_panels, strength=float(strength),
        safety_factor=float(safety_factor),
    )  # fmt: skip
    # The design programs compile in the background while the stall angles and the control
    # range are found and the start is trimmed (their first calls wait for them).
    N, n_w = kite.spec.n_panels, (12 + len(kite.controls) if prob.closed_loop else 0)
    shapes = problem_data(np.full(N, np.nan), np.full(N, np.nan), np.full(len(options.controls), np.nan),
                          np.full(n_w, np.nan))  # fmt: skip
    ahead = program.compile_ahead(kite, conditions, len(vs), shapes, prob)
    smin, smax = stall_angles(kite, options.solver)
    lim = _control_limits(kite, options.controls, options.solver, deflection_deg, control_limits)
    d = Design(prob, kite, conditions, z0, lo, hi, X=np.full((prob.n_blocks, 6), np.nan), z_good=None,
               ahead=list(ahead), data=problem_data(smin, smax, lim))  # fmt: skip
    X = []
    kd, cd = d.point(z0)
    for phi in az:
        guess = None if not X else X[-1]
        r = trim(kd, cd.replace(azimuth=phi), d.trim_options, guess=guess)
        if not bool(r.converged):  # the start, from the default guess: the trim's own limit
            r = trim(kd, cd.replace(azimuth=phi), options, guess=guess)
        if not bool(r.converged):
            raise InputError(
                "kite",
                kite.name,
                f"a starting design that trims (the trim at azimuth {phi:.3f} rad did not converge: {r.status.reason_name})",
            )
        X.append(np.asarray(r.x))
    if prob.closed_loop:
        c_lin = linear_conditions(cd, prob)
        r = trim(kd, c_lin, d.trim_options, guess=X[0])
        if not bool(r.converged):
            r = trim(kd, c_lin, options)
        if not bool(r.converged):
            raise InputError(
                "constraint closed_loop", kite.name,
                f"a starting design that trims with v_r = 0 (its trim did not converge: {r.status.reason_name})",
            )  # fmt: skip
        X.append(np.asarray(r.x))
        q, rr = lqr_weights(kd, c_lin, r, options)
        d.data = problem_data(smin, smax, lim, np.concatenate([q, rr]))
    d.X = np.stack(X)
    return d


def optimise(
    kite: Kite,
    conditions: TrimConditions,
    variables=("pitch", "reel_out"),
    objective: str = "power",
    constraints=DEFAULT_CONSTRAINTS,
    options: TrimOptions = TrimOptions(),
    bounds: dict | None = None,
    mass="default",
    azimuths: int = 4,
    control_limits: dict | None = None,
    start: dict | None = None,
    max_iter: int = 100,
    tol: float = 1e-12,
    active_tol: float = 1e-6,
    kkt_tol: float = 1e-6,
    stop_at_kkt: bool = True,
) -> DesignResult:
    """The design of ``kite`` with the most traction power at ``conditions`` under
    ``constraints`` (module docstring; docs/design.md).

    Args:
        variables: design variable names (:mod:`awevsm.design.variables`), a sequence or
            one comma-separated string.
        objective: ``"power"``, the traction power T_ground v_r [W] (the mean over
            ``azimuths`` azimuths when ``options.gravity``).
        constraints: ``"name<=bound"`` strings (:mod:`awevsm.design.constraints`).
        bounds: ``{name: (lower, upper)}`` overriding :func:`~awevsm.design.variables.default_bounds`.
        mass: ``"default"`` (:func:`~awevsm.design.mass.mass_model` calibrated on ``kite``),
            a :class:`~awevsm.design.mass.MassModel`, or None (the mass stays).
        control_limits: ``{control: limit}`` overriding :mod:`awevsm.design.controls`.
        start: ``{name: value}``: start the search here instead of at the kite's values
            (a warm start, e.g. a neighbouring wind's optimum).
        max_iter, tol: SLSQP's iteration limit and tolerance (on the scaled objective).
        active_tol: a scaled constraint row within this of its bound is active.
        kkt_tol: the largest stationarity residual of a converged result.
        stop_at_kkt: stop SLSQP at the first iterate where the KKT conditions hold
            (stationarity and complementarity ≤ ``kkt_tol``, every scaled constraint
            within :data:`KKT_STOP_FEASIBILITY`); False: run SLSQP to its own ``tol``.
    """
    if objective != "power":
        raise InputError("objective", objective, "'power'")
    from scipy.optimize import minimize

    t0 = time.perf_counter()
    d = setup(kite, conditions, variables, constraints, options, bounds, mass, azimuths, control_limits)
    names = d.names
    span = d.hi - d.lo
    first = d.evaluate(d.z0)
    if first is None:
        raise InputError("kite", kite.name, "a starting design that trims")
    P0 = float(first[0][0])
    p_ref = abs(P0) if abs(P0) > 1.0 else 1e3
    z_start = d.z0.copy()
    if start:
        unknown = set(start) - set(names)
        if unknown:
            raise InputError("start", sorted(unknown), f"names of the variables {names}")
        for n, v in start.items():
            z_start[names.index(n)] = float(v)
        z_start = np.clip(z_start, d.lo, d.hi)
    cache: dict = {}
    history: list = []
    last = {"vals": first[0], "J": first[1]}

    def at(u):
        key = np.asarray(u, float).tobytes()
        if key not in cache:
            z = d.lo + np.clip(u, 0.0, 1.0) * span
            out = d.evaluate(z)
            if out is None:
                history.append({"failed_trim": True, "z": dict(zip(names, z.tolist(), strict=True))})
                v = last["vals"].copy()
                v[0] = v[0] - FAIL_PENALTY * abs(v[0]) - p_ref
                v[1:] = np.maximum(v[1:], 0.0) + 1.0
                cache[key] = (v, last["J"], True)
            else:
                last["vals"], last["J"] = out[0], out[1]
                cache[key] = (out[0], out[1], False)
        return cache[key]

    def f(u):
        return -at(u)[0][0] / p_ref

    def df(u):
        return -at(u)[1][0] * span / p_ref

    def c(u):
        return -at(u)[0][1:]

    def dc(u):
        return -at(u)[1][1:] * span[None, :]

    prev = {"u": (z_start - d.lo) / span}

    stopped = {"kkt": False}

    def callback(u):
        v, Jv, failed = at(u)
        history.append({
            "objective": float(v[0]), "violation": float(max(0.0, np.max(v[1:], initial=0.0))),
            "step": float(np.linalg.norm(u - prev["u"])),
            "failed_trims": sum(1 for h in history if h.get("failed_trim")),
        })  # fmt: skip
        prev["u"] = np.asarray(u, float).copy()
        if failed or not stop_at_kkt:
            return
        # Stop once the first-order conditions hold (the check at the end, made at every
        # iterate): SLSQP would go on until its objective stops changing by ``tol``, which
        # in the megawes study took as many evaluations again after the optimum was
        # reached (the last ones changing the power in its tenth digit).
        g_u = v[1:]
        lam_u, _, _, stat_u = multipliers(-Jv[0] * span / p_ref, Jv[1:] * span[None, :], g_u,
                                           np.clip(u, 0.0, 1.0), active_tol)  # fmt: skip
        feas_u = max(0.0, float(np.max(g_u, initial=0.0)))
        if (
            stat_u <= kkt_tol
            and feas_u <= KKT_STOP_FEASIBILITY
            and np.max(np.abs(lam_u * g_u), initial=0.0) <= kkt_tol
        ):
            stopped["kkt"] = True
            raise StopIteration

    u0 = (z_start - d.lo) / span
    cons = [{"type": "ineq", "fun": c, "jac": dc}] if len(first[0]) > 1 else []
    nit = 0
    for _ in range(1 + RESTARTS):
        res = minimize(f, u0, jac=df, bounds=[(0.0, 1.0)] * len(u0), constraints=cons, method="SLSQP",
                       callback=callback, options={"maxiter": max_iter - nit, "ftol": tol})  # fmt: skip
        nit += int(res.nit)
        u = np.clip(res.x, 0.0, 1.0)
        z = d.lo + u * span
        out = d.evaluate(z)
        if out is None:
            raise InputError("kite", kite.name, "an optimum that trims (the last point did not)")
        vals, J, aux, trims = out
        g = vals[1:]
        grad_f = -J[0] * span / p_ref
        G = J[1:] * span[None, :]
        lam, mu_lo, mu_hi, stat = multipliers(grad_f, G, g, u, active_tol)
        if stopped["kkt"] or stat <= kkt_tol or nit >= max_iter or not (res.success or int(res.status) == 8):
            break
        u0 = u  # restart: SLSQP's quasi-Newton Hessian starts again from the identity
    feas = float(max(0.0, np.max(g, initial=0.0)))
    comp = float(np.max(np.abs(lam * g), initial=0.0))
    kkt = {"stationarity": stat, "feasibility": feas, "complementarity": comp}
    rows = constraint_rows(d.prob)
    qty = {k: (np.asarray(a), np.asarray(b)) for k, (a, b) in aux["quantities"].items()}
    report = {}
    for name, sense, _bound, scale in d.prob.constraints:
        sl = rows[name]
        lm = float(np.sum(lam[sl]))
        q, b = qty[name]
        s = float(b) if scale is None or name == "controls" else scale  # controls: g = q/b − 1
        # dP*/d(bound): g = ±(q − b)/s, relaxing the bound by δ moves g by ∓δ/s.
        per_unit = lm * p_ref / s * (1.0 if sense == "<=" else -1.0)
        if name == "stall":
            per_unit = -lm * p_ref / np.radians(scale) * np.radians(1.0)  # per degree of margin
        report[name] = {
            "value": float(q), "bound": float(b), "multiplier": lm,
            "active": bool(np.any(g[sl] >= -active_tol)), "per_unit": float(per_unit),
        }  # fmt: skip
    bm = {names[i]: float(m) for i, m in {**mu_lo, **mu_hi}.items()}
    # SLSQP's "positive directional derivative in line search" (status 8) is how it stops
    # at an optimum it cannot improve on within its tolerance: the KKT check decides.
    slsqp_ok = bool(res.success) or int(res.status) == 8 or stopped["kkt"]
    ok = slsqp_ok and stat <= kkt_tol and feas <= active_tol
    if ok and stopped["kkt"]:
        reason = f"converged (KKT holds at iteration {nit}; SLSQP stopped there)"
    elif ok:
        reason = "converged" if res.success else f"converged (KKT holds; SLSQP: {res.message})"
    elif not slsqp_ok:
        reason = str(res.message)
    elif stat > kkt_tol:
        reason = f"KKT stationarity {stat:.2e} > {kkt_tol:g}"
    else:
        reason = f"infeasible by {feas:.2e}"
    kd, cd = d.point(z)
    return DesignResult(
        variables=dict(zip(names, z.tolist(), strict=True)), start=dict(zip(names, d.z0.tolist(), strict=True)),
        bounds={n: (float(a), float(b)) for n, a, b in zip(names, d.lo, d.hi, strict=True)},
        kite=kd, conditions=cd, trims=tuple(trims[: len(d.prob.azimuths)]), objective=float(vals[0]), objective_start=P0,
        loyd_bound=float(aux["loyd_bound"]), constraints=report, bound_multipliers=bm,
        status=DesignStatus(ok, nit, reason), kkt=kkt, history=history, evaluations=d.n_eval,
        seconds=time.perf_counter() - t0, compiled=program.compiled_count(),
    )  # fmt: skip
