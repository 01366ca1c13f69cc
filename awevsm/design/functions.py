"""The objective and the constraints of a trimmed design, as one pure, differentiable
function of the trims' unknowns X and the design variables z.

:func:`design_functions` applies the variables (:mod:`awevsm.design.variables`) and the
mass model (:mod:`awevsm.design.mass`) to the starting kite and conditions, evaluates the
trim balance at each azimuth's unknowns (its residual R, zero at the trims) and returns

* the traction power [W], the mean over the azimuths (:mod:`awevsm.design.power`);
* the scaled constraint rows g ≤ 0 (:mod:`awevsm.design.constraints`);
* R, the stacked scaled trim residuals (6 per azimuth);
* ``aux``: the quantities behind them in their units (tension [N], design load [N],
  α_eff [rad], controls, the stability derivatives, Loyd's bound [W] …) for reports.

Differentiated with the implicit-function rule in :mod:`awevsm.design.program`.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from awevsm.design.mass import MassModel, apply_mass_model
from awevsm.design.power import loyd_power
from awevsm.design.stability import closed_loop_abscissa
from awevsm.design.tether_strength import design_load
from awevsm.design.variables import Variable, apply_variables
from awevsm.flight.balance import trim_breakdown
from awevsm.flight.dynamics import linearise_through_vsm
from awevsm.flight.problem import TrimOptions, effective_problem
from awevsm.vsm.geometry import build_panels, reference_values, surface_slices
from awevsm.vsm.solve import solve as vsm_solve

__all__ = ["DesignProblem", "design_point", "design_functions", "linear_conditions", "problem_data"]


@dataclasses.dataclass(frozen=True)
class DesignProblem:
    """The static structure of a design problem (hashable: one compiled program each).

    Attributes:
        variables: the design variables.
        constraints: ``((name, sense, bound, scale), ...)`` with every bound resolved to
            a number, except the tension's ``"design"`` (the line's design load).
        options: the trim options.
        azimuths: the azimuths [rad] the design is trimmed at (one in the thesis' form).
        mass_model: the calibrated mass model, or None (the mass stays).
        n_panels: the kite's panels (the stall rows; their stall angles, the controls'
            ranges and the closed loop's weights are the program's data, not its
            structure: :func:`design_functions`).
        strength, safety_factor: the design-load rule.
    """

    variables: tuple[Variable, ...]
    constraints: tuple
    options: TrimOptions
    azimuths: tuple
    mass_model: MassModel | None
    n_panels: int
    strength: float
    safety_factor: float

    @property
    def closed_loop(self) -> bool:
        """Whether the design carries the closed-loop constraint: its trims are then the
        azimuths' and one more, at v_r = 0 (the last block of X)."""
        return any(c[0] == "closed_loop" for c in self.constraints)

    @property
    def kite_structure(self) -> DesignProblem:
        """The part of the structure the designed kite depends on (the variables and the
        mass model): the designed-kite program's key, so that other constraints reuse it."""
        return dataclasses.replace(self, constraints=(), options=TrimOptions(), azimuths=(), n_panels=0,
                                   strength=0.0, safety_factor=0.0)  # fmt: skip

    @property
    def n_blocks(self) -> int:
        """The trims of the design: one per azimuth, and the v_r = 0 trim of ``closed_loop``."""
        return len(self.azimuths) + int(self.closed_loop)

    @property
    def n_rows(self) -> dict:
        """The number of rows of each constraint."""
        n_az, n_p = len(self.azimuths), self.n_panels
        rows = {"tension": n_az, "stall": 2 * n_p * n_az, "controls": 6 * n_az}
        return {c[0]: rows.get(c[0], 1) for c in self.constraints}


def problem_data(stall_min, stall_max, control_limits, weights=()) -> dict:
    """The data argument of :func:`design_functions` (float64 NumPy arrays)."""
    f = lambda a: np.asarray(a, dtype=float).reshape(-1)  # noqa: E731
    return {"stall_min": f(stall_min), "stall_max": f(stall_max), "control_limits": f(control_limits),
            "weights": f(weights)}  # fmt: skip


def linear_conditions(cond, prob: DesignProblem):
    """The conditions of the closed-loop constraint's trim: the first azimuth, v_r = 0."""
    return cond.replace(azimuth=prob.azimuths[0], reel_out=0.0)


def design_point(kite0, cond0, z, prob: DesignProblem):
    """The kite and conditions of the design ``z`` (physical units): the variables, then
    the mass model calibrated on ``kite0``."""
    kite, cond = apply_variables(kite0, cond0, prob.variables, z)
    return apply_mass_model(prob.mass_model, kite, kite0), cond


def _aero_with_stability(solver, out: dict):
    """``aero(kite_cg, state) → Result`` for :func:`~awevsm.flight.balance.trim_breakdown`:
    the VSM solve, which also puts CL_α, Cm_α, Cl_β, Cn_β (stability axes, about the CG)
    at that state into ``out``: one solve gives the aerodynamics and, by a 2-tangent
    ``jax.jacfwd`` in (α, β), the stability derivatives (the design program then holds one
    VSM solve at the first azimuth, not two)."""

    def aero(kite_cg, st):
        def coeffs(ab):
            r = vsm_solve(kite_cg, dataclasses.replace(st, alpha=ab[0], beta=ab[1]), solver)
            return jnp.stack([r.CL, r.Cm, r.Cl_s, r.Cn_s]), r

        J, r = jax.jacfwd(coeffs, has_aux=True)(jnp.stack([st.alpha, st.beta]))
        out.update(CLa=J[0, 0], Cma=J[1, 0], Clb=J[2, 1], Cnb=J[3, 1])
        return r

    return aero


def tail_volume(kite):
    panels = build_panels(kite)
    ref = reference_values(kite, panels)
    sl = list(surface_slices(kite.spec).values())
    a = [panels.chord[s] * panels.width[s] for s in sl[:2]]
    x = [jnp.sum(ai * panels.ac[s, 0]) / jnp.sum(ai) for ai, s in zip(a, sl[:2], strict=True)]
    return jnp.sum(a[1]) * (x[1] - x[0]) / (ref["area"] * ref["chord"])


def first_span_area(kite):
    panels = build_panels(kite)
    s = next(iter(surface_slices(kite.spec).values()))
    return jnp.sum(panels.width[s]), jnp.sum(panels.chord[s] * panels.width[s])


def design_functions(kite0, cond0, X, z, prob: DesignProblem, data: dict):
    """``(power [W], g (rows ≤ 0), R (6 n_blocks), aux)`` of the design ``z`` at the
    unknowns ``X`` (n_blocks, 6) (module docstring). ``data`` (:func:`problem_data`):
    ``stall_min``, ``stall_max`` (N,) each panel's stall angles [rad], ``control_limits``
    (3,) each trim control's range (ΔC_L or rad), ``weights`` the diagonals of the closed
    loop's LQR weights Q (12) and R (the controls), concatenated
    (:func:`~awevsm.design.stability.lqr_weights`; empty without ``closed_loop``)."""
    weights = data["weights"]
    kite, cond = design_point(kite0, cond0, z, prob)
    opts = prob.options
    need = {c[0] for c in prob.constraints}
    st: dict = {}
    P, R, T, alpha, u, breakdowns = [], [], [], [], [], []
    for i, phi in enumerate(prob.azimuths):
        c_eff, o_eff = effective_problem(cond.replace(azimuth=phi), opts)
        stab = i == 0 and bool(need & {"static_margin", "cn_beta", "cl_beta"})
        b = trim_breakdown(
            kite, c_eff, X[i], o_eff, aero=_aero_with_stability(o_eff.solver, st) if stab else None
        )
        breakdowns.append((c_eff, o_eff, b))
        R.append(b["r"])
        P.append(c_eff.tether.EA * X[i][2] * c_eff.reel_out)
        T.append(b["tether_tension"])
        alpha.append(b["aero"].alpha_eff)
        u.append(X[i][3:6])
    power = jnp.mean(jnp.stack(P))
    T, alpha, u = jnp.stack(T), jnp.stack(alpha), jnp.stack(u)
    F_design = design_load(cond.tether.diameter, prob.strength, prob.safety_factor)
    c0, o0, b0 = breakdowns[0]
    aero = b0["aero"]
    ref = reference_values(kite)
    aux = dict(
        power=power, power_azimuth=jnp.stack(P), tension=T, design_load=F_design, alpha_eff=alpha,
        controls=u, CL=aero.CL, CD=aero.CD,
        loyd_bound=loyd_power(cond.rho, ref["area"], aero.CL, aero.CD, cond.wind),
        mass=kite.params["mass"]["mass"], cg=kite.params["mass"]["cg"],
    )  # fmt: skip
    if st:
        aux.update(st, static_margin=-st["Cma"] / st["CLa"])
    if prob.closed_loop:
        c_lin, o_lin = effective_problem(linear_conditions(cond, prob), opts)
        x_lin = X[len(prob.azimuths)]
        R.append(trim_breakdown(kite, c_lin, x_lin, o_lin)["r"])
        A, B, _ = linearise_through_vsm(kite, c_lin, o_lin, x_lin)
        n_s = A.shape[0]
        aux["closed_loop"] = closed_loop_abscissa(A, B, jnp.diag(weights[:n_s]), jnp.diag(weights[n_s:]))
    if need & {"span", "aspect_ratio"}:
        b_w, S_w = first_span_area(kite)
        aux.update(span=b_w, aspect_ratio=b_w**2 / S_w)
    if "tail_volume" in need:
        aux["tail_volume"] = tail_volume(kite)

    lim = jnp.asarray(data["control_limits"])
    smin, smax = jnp.asarray(data["stall_min"]), jnp.asarray(data["stall_max"])
    rows, quantities = [], {}
    for name, sense, bound, scale in prob.constraints:
        if name == "tension":
            bd = F_design if bound == "design" else bound
            g = (T - bd) / bd
            quantities[name] = (jnp.max(T), bd)
        elif name == "stall":
            m = jnp.radians(bound)
            margin = jnp.minimum(smax[None, :] - alpha, alpha - smin[None, :])  # (n_az, N) [rad]
            g = jnp.concatenate([(alpha - smax + m).ravel(), (smin + m - alpha).ravel()]) / jnp.radians(scale)
            quantities[name] = (jnp.degrees(jnp.min(margin)), bound)
        elif name == "controls":
            frac = u / lim[None, :]
            g = jnp.concatenate([frac.ravel(), -frac.ravel()]) / bound - 1.0
            quantities[name] = (jnp.max(jnp.abs(frac)), bound)
        else:
            q = aux[{"cn_beta": "Cnb", "cl_beta": "Clb"}.get(name, name)]
            g = ((q - bound) if sense == "<=" else (bound - q)) / scale
            quantities[name] = (q, bound)
        rows.append(jnp.atleast_1d(g))
    g = jnp.concatenate(rows) if rows else jnp.zeros(0)
    aux["quantities"] = quantities
    return power, g, jnp.concatenate(R), aux
