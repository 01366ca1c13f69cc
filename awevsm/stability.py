"""Stability and control derivatives by forward-mode AD through the implicit Γ solve.

Names follow AVL: ``CLa`` = ∂CL/∂α, ``Cnb`` = ∂Cn/∂β, ``Clp`` = ∂Cl/∂p̂, ``Cmq`` = ∂Cm/∂q̂ …,
per radian and per unit non-dimensional rate. Control derivatives are named
``CLd_<control>``.

* **Stability axes** (AVL's "stability-axis derivatives"): outputs CL, CD, CY, Cl′, Cm,
  Cn′ (``Cl_s``, ``Cn_s``); the rates are stability-axis rates p̂′, q̂, r̂′, held
  fixed while α varies, i.e. body rates ``p̂ = p̂′cos α − r̂′ sin α``,
  ``r̂ = p̂′ sin α + r̂′ cos α``.
* **Body axes**: outputs CX, CY, CZ, Cl, Cm, Cn (x forward, z down), inputs α, β and the
  body rates p̂, q̂, r̂.

Neutral point ``Xnp = x_ref − c_ref Cma/CLa`` (stability axes, as AVL) and static margin
``(Xnp − x_ref)/c_ref = −Cma/CLa`` about the moment reference point.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp

from .aero import _solve, known_geometry
from .geometry import Kite, reference_values
from .solver import SolverOptions
from .state import State

__all__ = ["Derivatives", "stability_derivatives", "STABILITY_OUTPUTS", "BODY_OUTPUTS", "INPUTS"]

STABILITY_OUTPUTS = ("CL", "CD", "CY", "Cl", "Cm", "Cn")
BODY_OUTPUTS = ("CX", "CY", "CZ", "Cl", "Cm", "Cn")
INPUTS = ("a", "b", "p", "q", "r")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Derivatives:
    """Jacobians of the coefficients. ``stability`` and ``body`` are (6, 5 + n_c) arrays.

    Rows: :data:`STABILITY_OUTPUTS` / :data:`BODY_OUTPUTS`; columns: α, β, p̂, q̂, r̂, then
    each control in the kite's order. Use :meth:`as_dict` for AVL names.
    """

    stability: jax.Array
    body: jax.Array
    coefficients: dict
    Xnp: jax.Array
    static_margin: jax.Array
    converged: jax.Array
    controls: tuple[str, ...] = dataclasses.field(default=(), metadata=dict(static=True))

    def as_dict(self, axes: str = "stability") -> dict[str, float]:
        """``{"CLa": …, "Cnb": …, "CLd_elevator": …}`` as Python floats."""
        J = self.stability if axes == "stability" else self.body
        rows = STABILITY_OUTPUTS if axes == "stability" else BODY_OUTPUTS
        cols = INPUTS + tuple(f"d_{c}" for c in self.controls)
        return {f"{o}{i}": float(J[r, c]) for r, o in enumerate(rows) for c, i in enumerate(cols)}


def _with(state: State, x, n_controls: int, stability_rates: bool):
    a, b = x[0], x[1]
    p, q, r = x[2], x[3], x[4]
    if stability_rates:
        ca, sa = jnp.cos(a), jnp.sin(a)
        p, r = p * ca - r * sa, p * sa + r * ca
    controls = x[5 : 5 + n_controls]
    return dataclasses.replace(state, alpha=a, beta=b, rates=jnp.stack([p, q, r]), controls=controls)


@partial(jax.jit, static_argnames=("options",))
def _derivatives(kite: Kite, state: State, options: SolverOptions, geometry=None) -> Derivatives:
    n_c = state.controls.shape[0]
    x0 = jnp.concatenate([jnp.stack([state.alpha, state.beta]), state.rates, state.controls])

    def stab(x):
        r = _solve(kite, _with(state, x, n_c, True), options, geometry=geometry)
        return jnp.stack([r.CL, r.CD, r.CY, r.Cl_s, r.Cm, r.Cn_s]), r

    def body(x):
        r = _solve(kite, _with(state, x, n_c, False), options, geometry=geometry)
        q_s = 0.5 * state.rho * state.airspeed**2 * ref["area"]
        return jnp.stack([-r.force[0] / q_s, r.CY, -r.force[2] / q_s, r.Cl, r.Cm, r.Cn])

    ref = reference_values(kite)
    # Stability-axis rates equal body rates at the point itself (only their α-derivative
    # differs), so one primal solve serves both Jacobians' values.
    J_s, res = jax.jacfwd(stab, has_aux=True)(x0)
    J_b = jax.jacfwd(body)(x0)
    cla, cma = J_s[0, 0], J_s[4, 0]
    sm = -cma / cla
    xnp = ref["point"][0] + sm * ref["chord"]
    coef = {k: getattr(res, k) for k in ("CL", "CD", "CY", "Cl", "Cm", "Cn", "Cl_s", "Cn_s")}
    return Derivatives(J_s, J_b, coef, xnp, sm, res.status.converged)


def stability_derivatives(kite: Kite, state: State, options: SolverOptions = SolverOptions()) -> Derivatives:
    """All derivatives of the six coefficients w.r.t. (α, β, p̂, q̂, r̂, controls).

    Forward-mode AD (``jax.jacfwd``) through the implicit solve: one LU factorisation at
    the solution serves every input direction. Exact to rounding. Jitted once per kite
    structure and options. On a concrete kite and state the panels and the
    wake-independent parts of the induction matrices come from the cache of
    :func:`awevsm.solve` (``aero.known_geometry``): 4–19 % faster at 31–200 panels.
    """
    names = tuple(getattr(kite, "controls", ()))
    if state.controls.shape[-1] != len(names):
        if state.controls.shape[-1] != 0:
            from .errors import InputError

            raise InputError("controls", state.controls.shape[-1], f"{len(names)} values, one per control {list(names)}")
        state = dataclasses.replace(state, controls=jnp.zeros(len(names)))  # controls at neutral
    traced = any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(state))
    d = _derivatives(kite, state, options, None if traced else known_geometry(kite, options))
    return dataclasses.replace(d, controls=tuple(names))
