"""One aerodynamic analysis: geometry → vortex system → Γ solve → loads.

:func:`solve` is the public entry point. It is jitted once per kite *structure* and
solver options; kite parameters and the state are traced arrays, so a new α, a new span
or a new batch under ``vmap`` reuses the compiled code.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp

from . import polars as _polars
from . import vortex
from .geometry import Kite, Panels, airfoil_index, build_panels, edge_left, reference_values
from .loads import coefficients, panel_forces
from .solver import SolverOptions, Status, _Static, solve_gamma
from .state import State

__all__ = ["Result", "solve", "prepare_theta"]


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Result:
    """Outcome of one solve. Coefficients are 0-d arrays; distributions are (N,).

    Attributes:
        CL, CD, CY: lift, drag, side-force coefficients (stability/wind axes, CY body y).
        Cl, Cm, Cn: body-axis roll, pitch, yaw moment coefficients about the reference
            point (AVL sign conventions). ``Cl_s``, ``Cn_s`` in stability axes.
        force, moment: total force [N] and moment [N m] in geometry axes.
        gamma: circulation Γ per panel [m²/s].
        alpha_eff: effective angle at each control point [rad].
        cl: section lift coefficient per panel (polar plus ΔC_L).
        ac: aerodynamic centres (N, 3) [m].
        status: convergence status of the Γ solve.
    """

    CL: jax.Array
    CD: jax.Array
    CY: jax.Array
    Cl: jax.Array
    Cm: jax.Array
    Cn: jax.Array
    Cl_s: jax.Array
    Cn_s: jax.Array
    force: jax.Array
    moment: jax.Array
    gamma: jax.Array
    alpha_eff: jax.Array
    cl: jax.Array
    ac: jax.Array
    status: Status

    @property
    def converged(self):
        return self.status.converged

    @property
    def residual(self):
        return self.status.residual

    @property
    def iterations(self):
        return self.status.iterations

    def coefficients(self) -> dict:
        """The six coefficients as a dict of arrays."""
        return {k: getattr(self, k) for k in ("CL", "CD", "CY", "Cl", "Cm", "Cn")}


def _wake_dir(state: State, options: SolverOptions):
    if options.wake == "body":
        return jnp.array([1.0, 0.0, 0.0])
    return state.velocity / state.airspeed


def _local_wind(points, state: State, ref):
    omega = state.omega(ref["span"], ref["chord"])
    return state.velocity[None, :] - jnp.cross(omega[None, :], points - ref["point"][None, :])


def _delta_cl(kite: Kite, state: State, n: int):
    # Control surfaces (ΔC_L offsets) are added with the control-surface work.
    return jnp.zeros(n) + 0.0 * jnp.sum(state.controls)


def prepare_theta(kite: Kite, state: State, options: SolverOptions, panels: Panels | None = None):
    """Everything the Γ residual needs, as a differentiable pytree."""
    panels = build_panels(kite) if panels is None else panels
    ref = reference_values(kite, panels)
    cp = panels.control_points(options.model)
    d = _wake_dir(state, options)
    aic = vortex.induction_matrix(cp, panels, d, options.core, options.filaments, edge_left(kite.spec))
    if options.model == "VSM":
        # The 2-D polar already holds the bound vortex's own 2-D downwash at 3/4 c.
        self_2d = panels.z_hat / (jnp.pi * panels.chord)[:, None]
        aic = aic + jnp.eye(panels.n)[:, :, None] * self_2d[None, :, :]
    v_cp = _local_wind(cp, state, ref)
    v_perp = jnp.sqrt(jnp.sum(v_cp * panels.x_hat, -1) ** 2 + jnp.sum(v_cp * panels.z_hat, -1) ** 2 + 1e-30)
    theta = dict(
        v_cp=v_cp, aic=aic, x_hat=panels.x_hat, z_hat=panels.z_hat, chord=panels.chord,
        v_perp=v_perp, delta_cl=_delta_cl(kite, state, panels.n), polars=kite.polars,
    )  # fmt: skip
    return panels, ref, theta


@partial(jax.jit, static_argnames=("options",))
def _solve(kite: Kite, state: State, options: SolverOptions, gamma0=None) -> Result:
    panels, ref, theta = prepare_theta(kite, state, options)
    static = _Static(tuple(int(i) for i in airfoil_index(kite.spec)), options)
    gamma, status = solve_gamma(static, theta, gamma0)

    u_cp = theta["v_cp"] + jnp.einsum("jik,i->jk", theta["aic"], gamma)
    alpha_cp = jnp.arctan2(jnp.sum(u_cp * panels.z_hat, -1), jnp.sum(u_cp * panels.x_hat, -1))
    cl, cd, cm = _polars.evaluate(kite.polars, static.index, alpha_cp)
    cl = cl + theta["delta_cl"]

    d = _wake_dir(state, options)
    aic_ac = vortex.induction_matrix(
        panels.ac, panels, d, options.core, options.filaments, edge_left(kite.spec)
    )
    u_ac = _local_wind(panels.ac, state, ref) + jnp.einsum("jik,i->jk", aic_ac, gamma)
    f, m_sec = panel_forces(panels, gamma, u_ac, u_cp, cd, cm, state.rho)
    force = jnp.sum(f, axis=0)
    moment = jnp.sum(jnp.cross(panels.ac - ref["point"][None, :], f) + m_sec, axis=0)
    q_inf = 0.5 * state.rho * state.airspeed**2
    coef = coefficients(force, moment, state.alpha, state.beta, q_inf, ref)
    return Result(
        **coef, force=force, moment=moment, gamma=gamma, alpha_eff=alpha_cp, cl=cl,
        ac=panels.ac, status=status,
    )  # fmt: skip


def solve(kite: Kite, state: State, options: SolverOptions = SolverOptions(), gamma0=None) -> Result:
    """Solve the circulation and loads of ``kite`` at ``state``.

    Pure and jitted (compiled once per kite structure and ``options``), and it works
    under ``jax.vmap``, ``jax.grad`` and ``jax.jacfwd`` with respect to both the kite
    parameters and the state. ``gamma0`` is an optional initial guess (N,) [m²/s]
    (warm start); the default starts from Γ = 0, whose first Newton step is the
    linearised (thin-airfoil) solution.

    Non-convergence is reported in ``result.status``, never raised.
    """
    return _solve(kite, state, options, gamma0)
