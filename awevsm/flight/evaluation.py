"""The trim residual and its Jacobians at a point, for the host Levenberg–Marquardt loop.

:func:`host_evaluation` gives ``evaluate(x) → (x, ∂r/∂x, ∂r/∂p, terms)`` for concrete
inputs from compiled programs (``awevsm._compile``): the aerodynamics from the VSM's
state-Jacobian program, which :func:`awevsm.stability_derivatives` and eager AD of
:func:`awevsm.solve` share, and the rest of the balance from a program without the VSM
in it, chained by the chain rule.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from awevsm import _compile
from awevsm.flight.balance import kinematics, result_terms, trim_breakdown
from awevsm.flight.guess import default_guess
from awevsm.flight.parameters import GEOMETRY_PARAMETERS, apply_parameters
from awevsm.flight.problem import TrimOptions, kite_about_cg
from awevsm.vsm import solve as _aero
from awevsm.vsm.solve import state_vector, unpack

__all__ = ["host_evaluation", "linear_aero"]


def _evaluate_impl(kite, conditions, x, p, options, tail):
    """``(x, ∂r/∂x, ∂r/∂p, summary)`` at the unknowns x (6,), NaN: the default guess,
    with ``p`` a dict of :data:`SENSITIVITY_PARAMETERS` values applied to the kite and
    conditions ({} for none): the residual, its ``jax.jacfwd`` through the VSM and the
    balance's terms in one program; the guess runs only when asked for (``lax.cond``).
    The host loop uses it for parameters that move the geometry
    (:func:`_host_evaluation`)."""
    guess = jax.lax.cond(jnp.any(jnp.isnan(x)), lambda: default_guess(kite, conditions, options), lambda: x)
    x = jnp.where(jnp.isnan(x), guess, x)

    def r(x, p):
        k, c = apply_parameters(kite, conditions, p, tail)
        b = trim_breakdown(k, c, x, options)
        return b["r"], result_terms(b, options)

    (Jx, Jp), summary = jax.jacfwd(r, argnums=(0, 1), has_aux=True)(x, p)
    return x, Jx, Jp, summary


#: The host loop's one program, in tiers (``awevsm._compile``).
_evaluate = _compile.Program(_evaluate_impl, ("options", "tail"), name="awevsm.trim")


def _trim_state_impl(kite, conditions, x, p, options, tail):
    """The VSM state vector at the unknowns x (6,), with ``p`` applied."""
    k, c = apply_parameters(kite, conditions, p, tail)
    return state_vector(jnp, kinematics(k, c, x, options)["state"])


_trim_state = _compile.Program(
    _trim_state_impl, ("options", "tail"), quick_only=True, name="awevsm.trim_state"
)


def _balance_impl(kite, conditions, x, p, a0, j_a, s0, options, tail):
    """``(∂r/∂x, ∂r/∂p, summary)`` at the unknowns x, with the aerodynamics given as
    their value ``a0`` (``awevsm.vsm.solve.pack``) and state Jacobian ``j_a`` at the state
    vector ``s0`` of x: the balance sees ``a0 + j_a (s − s0)``, exact in value and first
    derivative at x, so ``jax.jacfwd`` gives the chain rule ∂r/∂x = r_x + r_A j_a s_x
    without the VSM in the program."""

    aero = linear_aero(a0, j_a, s0)

    def r(x, p):
        k, c = apply_parameters(kite, conditions, p, tail)
        b = trim_breakdown(k, c, x, options, aero=aero)
        return b["r"], result_terms(b, options)

    (Jx, Jp), summary = jax.jacfwd(r, argnums=(0, 1), has_aux=True)(x, p)
    return Jx, Jp, summary


def linear_aero(a0, j_a, s0):
    """``aero(kite_cg, state) → Result``: the aerodynamics ``a0 + j_a (s − s0)`` of the
    state vector s, with ``a0`` the packed result (``awevsm.vsm.solve.pack``) and ``j_a``
    its state Jacobian at ``s0``: exact in value and first derivative at s0, so
    ``jax.jacfwd`` of what uses it is the chain rule, with no VSM in the program."""

    def aero(kite_cg, st):
        return unpack(a0 + j_a @ (state_vector(jnp, st) - s0))

    return aero


_balance = _compile.Program(_balance_impl, ("options", "tail"), name="awevsm.trim_balance")


def host_evaluation(kite, conditions, options: TrimOptions, p: dict, tail: str):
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

    if GEOMETRY_PARAMETERS & set(p):
        return full
    p = {n: jax.device_put(np.asarray(v, dtype=float)) for n, v in p.items()}
    k_p, c_p = apply_parameters(kite, conditions, p, tail)
    kite_cg = kite_about_cg(k_p)
    if _aero.known_geometry(kite_cg, options.solver) is None:  # e.g. NumPy leaves
        return full

    def aero_at(s):
        return _aero.state_jacobian(kite_cg, _aero.state_at(s), options.solver)

    def clcd(_, st):
        a, _, ref = aero_at(state_vector(np, st))
        res = unpack(a)
        return float(res.CL), float(res.CD), float(ref[0])

    def evaluate(x):
        if np.any(np.isnan(x)):
            x = np.where(np.isnan(x), default_guess(k_p, c_p, options, clcd=clcd), x)
        s0 = np.asarray(_trim_state(kite, conditions, x, p, options=options, tail=tail))
        a0, j_a, _ = aero_at(s0)
        Jx, Jp, summary = _balance(kite, conditions, x, p, a0, j_a, s0, options=options, tail=tail)
        return x, np.asarray(Jx), jax.device_get(Jp), jax.device_get(summary)

    return evaluate
