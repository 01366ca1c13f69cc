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

import jax
import jax.numpy as jnp
import numpy as np

from awevsm._tracing import is_traced
from awevsm.status import Status
from awevsm.vsm.circulation import SolverOptions
from awevsm.vsm.geometry import Kite, reference_values
from awevsm.vsm.geometry_cache import known_geometry
from awevsm.vsm.result import unpack
from awevsm.vsm.solve import solve_jitted, state_jacobian
from awevsm.vsm.state import State

__all__ = ["Derivatives", "stability_derivatives", "STABILITY_OUTPUTS", "BODY_OUTPUTS", "INPUTS"]

STABILITY_OUTPUTS = ("CL", "CD", "CY", "Cl", "Cm", "Cn")
BODY_OUTPUTS = ("CX", "CY", "CZ", "Cl", "Cm", "Cn")
INPUTS = ("a", "b", "p", "q", "r")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Derivatives:
    """Jacobians of the coefficients. ``stability`` and ``body`` are (6, 5 + n_c) arrays.

    Rows: :data:`STABILITY_OUTPUTS` / :data:`BODY_OUTPUTS`; columns: α, β, p̂, q̂, r̂, then
    each control in the kite's order. Use :meth:`as_dict` for AVL names. ``status`` is
    the :class:`~awevsm.status.Status` of the Γ solve at the state.
    """

    stability: jax.Array
    body: jax.Array
    coefficients: dict
    Xnp: jax.Array
    static_margin: jax.Array
    status: Status
    controls: tuple[str, ...] = dataclasses.field(default=(), metadata=dict(static=True))

    @property
    def converged(self):
        """Whether the Γ solve at the state converged (``status.converged``)."""
        return self.status.converged

    def as_dict(self, axes: str = "stability") -> dict[str, float]:
        """``{"CLa": …, "Cnb": …, "CLd_elevator": …}`` as Python floats."""
        J = self.stability if axes == "stability" else self.body
        rows = STABILITY_OUTPUTS if axes == "stability" else BODY_OUTPUTS
        cols = INPUTS + tuple(f"d_{c}" for c in self.controls)
        return {f"{o}{i}": float(J[r, c]) for r, o in enumerate(rows) for c, i in enumerate(cols)}


def _with(state: State, x, n_controls: int):
    """``state`` at x = (α, β, p̂, q̂, r̂ (body axes), controls)."""
    return dataclasses.replace(state, alpha=x[0], beta=x[1], rates=x[2:5], controls=x[5 : 5 + n_controls])


#: Rows of the one Jacobian of :func:`_derivatives`: the stability-axis outputs, then
#: the body-axis ones not among them.
_ROWS = ("CL", "CD", "CY", "Cl_s", "Cm", "Cn_s", "CX", "CZ", "Cl", "Cn")
_S = [_ROWS.index(k) for k in ("CL", "CD", "CY", "Cl_s", "Cm", "Cn_s")]
_B = [_ROWS.index(k) for k in ("CX", "CY", "CZ", "Cl", "Cm", "Cn")]


def _stability_axes(J, alpha, rates, xp=jnp):
    """Columns w.r.t. (α, β, p̂′, q̂, r̂′, controls), stability-axis rates held fixed as α
    varies, from the columns ``J`` w.r.t. the body rates: with p̂ = p̂′cos α − r̂′sin α
    and r̂ = p̂′sin α + r̂′cos α, ∂p̂/∂α = −r̂ and ∂r̂/∂α = p̂, so

        ∂/∂α|′ = ∂/∂α − r̂ ∂/∂p̂ + p̂ ∂/∂r̂,  ∂/∂p̂′ = cos α ∂/∂p̂ + sin α ∂/∂r̂,
        ∂/∂r̂′ = −sin α ∂/∂p̂ + cos α ∂/∂r̂.
    """
    ca, sa = xp.cos(alpha), xp.sin(alpha)
    jp, jr = J[:, 2], J[:, 4]
    cols = [J[:, 0] - rates[2] * jp + rates[0] * jr, J[:, 1], ca * jp + sa * jr, J[:, 3], -sa * jp + ca * jr]
    return xp.concatenate([xp.stack(cols, axis=1), J[:, 5:]], axis=1)


def _derivatives_impl(kite: Kite, state: State, geometry, options: SolverOptions) -> Derivatives:
    n_c = state.controls.shape[0]
    x0 = jnp.concatenate([jnp.stack([state.alpha, state.beta]), state.rates, state.controls])
    ref = reference_values(kite)

    def outputs(x):
        r = solve_jitted(kite, _with(state, x, n_c), options, geometry=geometry)
        q_s = 0.5 * state.rho * state.airspeed**2 * ref["area"]
        cx, cz = -r.force[0] / q_s, -r.force[2] / q_s
        return jnp.stack([r.CL, r.CD, r.CY, r.Cl_s, r.Cm, r.Cn_s, cx, cz, r.Cl, r.Cn]), r

    # One forward-mode Jacobian w.r.t. the body rates gives both axes' derivatives: the
    # stability-axis columns are its columns combined (_stability_axes).
    J, res = jax.jacfwd(outputs, has_aux=True)(x0)
    J_s = _stability_axes(J[jnp.asarray(_S)], state.alpha, state.rates)
    J_b = J[jnp.asarray(_B)]
    cla, cma = J_s[0, 0], J_s[4, 0]
    sm = -cma / cla
    xnp = ref["point"][0] + sm * ref["chord"]
    coef = {k: getattr(res, k) for k in ("CL", "CD", "CY", "Cl", "Cm", "Cn", "Cl_s", "Cn_s")}
    return Derivatives(J_s, J_b, coef, xnp, sm, res.status)


_derivatives = jax.jit(_derivatives_impl, static_argnames=("options",))

#: Rows of the packed result (``result.pack``) for :data:`_ROWS` but CX, CZ, and the
#: columns of the state vector (``solve.STATE_VECTOR``) for (α, β, p̂, q̂, r̂, controls).
_PACKED = {"CL": 0, "CD": 1, "CY": 2, "Cl": 3, "Cm": 4, "Cn": 5, "Cl_s": 6, "Cn_s": 7}
_FX, _FZ = 12, 14


def _from_state_jacobian(packed, J, ref, state: State) -> Derivatives:
    """:class:`Derivatives` from the packed result, its Jacobian w.r.t. the state
    vector and the reference values (``solve.state_jacobian``), on the host."""
    cols = [0, 1, 4, 5, 6, *range(7, J.shape[1])]
    q_s = 0.5 * float(state.rho) * float(state.airspeed) ** 2 * ref[0]
    Jc = J[:, cols]
    rows = {k: Jc[i] for k, i in _PACKED.items()}
    rows["CX"], rows["CZ"] = -Jc[_FX] / q_s, -Jc[_FZ] / q_s
    J_s = _stability_axes(
        np.stack([rows[k] for k in _ROWS[:6]]), float(state.alpha), np.asarray(state.rates, float), np
    )
    J_b = np.stack([rows[k] for k in ("CX", "CY", "CZ", "Cl", "Cm", "Cn")])
    sm = -J_s[4, 0] / J_s[0, 0]
    coef = {k: packed[i] for k, i in _PACKED.items()}
    return Derivatives(J_s, J_b, coef, ref[3] + sm * ref[2], sm, unpack(packed).status)


def stability_derivatives(kite: Kite, state: State, options: SolverOptions = SolverOptions()) -> Derivatives:
    """All derivatives of the six coefficients w.r.t. (α, β, p̂, q̂, r̂, controls).

    Forward-mode AD (``jax.jacfwd``) through the implicit solve: one LU factorisation at
    the solution serves every input direction, and one Jacobian w.r.t. the body rates
    gives both axes (the stability-axis rate columns are its columns rotated). Exact to
    rounding. The derivatives are taken at the state as given: its ``rates`` are body
    rates, and the stability-axis rates p̂′, r̂′ are those rates in stability axes. Jitted once per kite
    structure and options. On a concrete kite and state the panels and the
    wake-independent parts of the induction matrices come from the cache of
    :func:`awevsm.solve` (``geometry_cache.known_geometry``).
    """
    from awevsm.vsm.solve import check_inputs

    traced = is_traced(kite, state)
    check_inputs(kite, state, options, concrete=not traced)
    names = tuple(getattr(kite, "controls", ()))
    if state.controls.shape[-1] != len(names):
        if state.controls.shape[-1] != 0:
            from awevsm.errors import InputError

            raise InputError(
                "controls", state.controls.shape[-1], f"{len(names)} values, one per control {list(names)}"
            )
        # controls at neutral; NumPy zeros: an eager jnp.zeros compiles a program of its own
        state = dataclasses.replace(state, controls=np.zeros(len(names)))
    fast = state_jacobian(kite, state, options)
    if fast is not None:  # concrete: the solve's state Jacobian, shared with jax.grad of solve
        d = _from_state_jacobian(*fast, state)
    else:
        d = _derivatives(kite, state, None if traced else known_geometry(kite, options), options=options)
    return dataclasses.replace(d, controls=tuple(names))
