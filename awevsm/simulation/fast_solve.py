"""The simulator's Γ solve: warm chord steps on a frozen vortex system.

With the trailing legs along body x (``SolverOptions(wake="body")``) nothing of the
induction depends on the flight state, so :func:`awevsm.freeze` builds the vortex
system and the inverse Γ Jacobian ``J_ref⁻¹`` once, at the start. Each evaluation then
takes a fixed number of chord steps ``Γ ← Γ − J_ref⁻¹ F(Γ)`` from the previous
evaluation's Γ (no factorisation: each step is one residual and one matrix–vector
product), checks the residual, takes up to :data:`EXTRA_STEPS` more chord steps where
it is above the tolerance, and runs the damped Newton method of
:mod:`awevsm.vsm.circulation` only where they did not reach it either (a loop of zero
or one trip, which also holds under ``vmap``). Newton at an evaluation costs a
factorisation; under ``vmap`` one item that needs it makes the whole batch pay for it,
so the extra chord steps are what keeps a batch of runs that start away from the
reference state (other winds) off Newton.

The root is differentiated by the solve's implicit rule, ``dΓ = −J⁻¹ ∂F/∂θ·dθ`` with
the exact Jacobian at the root: neither the warm start nor ``J_ref⁻¹`` is
differentiated, and the derivative does not depend on how the root was reached.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from awevsm._implicit import jvp_nonzero
from awevsm.status import Status
from awevsm.vsm.circulation import (
    control_point_velocity,
    jacobian,
    jacobian_from_grad,
    newton,
    polar_target,
    residual_scale,
    unless_none,
)
from awevsm.vsm.linalg import lu_factor, lu_solve
from awevsm.vsm.loads import loads_from_gamma
from awevsm.vsm.problem import point_problem, problem_static

__all__ = ["chord_solve", "inverse_jacobian", "EXTRA_STEPS"]

#: Chord steps allowed after the fixed ones before Newton takes over.
EXTRA_STEPS = 6


@partial(jax.custom_jvp, nondiff_argnums=(0, 1))
def _chord_root(static, n_iter, problem, gamma0, j_inv):
    opts = static.options
    aic = problem.aic
    n = aic[0].shape[1]
    aic_cat = jnp.concatenate(aic, axis=0)

    def F(g):
        U = problem.v_cp + (aic_cat @ g).reshape(3, n).T
        return g - polar_target(static, U, problem)[0]

    scale = residual_scale(problem)

    def step(g, f):
        g = g - j_inv @ f
        return g, F(g)

    def converged(g, f):
        return (jnp.max(jnp.abs(f)) / scale <= opts.tol) & jnp.all(jnp.isfinite(g))

    g = gamma0
    f = F(g)
    for _ in range(n_iter):
        g, f = step(g, f)

    # Up to EXTRA_STEPS more where the fixed steps fell short (a start far from the
    # reference state contracts more slowly): a loop of no trip where they did not,
    # and under vmap one that runs only while an item of the batch still needs it.
    def more(c):
        g, f, k = c
        return (k < n_iter + EXTRA_STEPS) & ~converged(g, f)

    def body(c):
        g, f, k = c
        return (*step(g, f), k + 1)

    g, f, k = jax.lax.while_loop(more, body, (g, f, jnp.asarray(n_iter)))
    res = jnp.max(jnp.abs(f)) / scale
    ok = converged(g, f)
    done = (g, jnp.stack([ok.astype(g.dtype), res, k.astype(g.dtype)]))
    return unless_none(~ok, lambda g: newton(static, problem, g), (g,), done)


def _chord_root_jvp(static, n_iter, primals, tangents):
    problem, gamma0, j_inv = primals
    gamma, aux = _chord_root(static, n_iter, problem, gamma0, j_inv)

    def minus_target(pr):
        target, grad, _ = polar_target(static, control_point_velocity(gamma, pr), pr)
        return -target, grad

    out = jvp_nonzero(minus_target, problem, tangents[0], has_aux=True)
    if out is None:
        return (gamma, aux), (jnp.zeros_like(gamma), jnp.zeros_like(aux))
    dF, grad = out
    lu = lu_factor(static.options, jacobian_from_grad(grad, problem.aic))
    return (gamma, aux), (-lu_solve(static.options, lu, dF), jnp.zeros_like(aux))


_chord_root.defjvp(_chord_root_jvp, symbolic_zeros=True)


def chord_solve(kite, state, options, gamma0, system, n_iter: int = 2):
    """:func:`awevsm.solve`'s Result on the frozen ``system`` (:func:`awevsm.freeze`),
    warm-started from ``gamma0`` with ``n_iter`` chord steps (Newton where they fall
    short). Its status counts the chord steps plus Newton's."""
    static = problem_static(kite, options)
    problem = point_problem(kite, state, system.panels, system.ref, system.cp, system.aic)
    gamma, aux = _chord_root(
        static, n_iter, problem, jax.lax.stop_gradient(gamma0), jax.lax.stop_gradient(system.j_inv)
    )
    aux = jax.lax.stop_gradient(aux)
    status = Status.create(aux[0] > 0.5, aux[1], aux[2].astype(jnp.int32), options.max_iter)
    return loads_from_gamma(
        kite, state, options, static, system.panels, system.ref, problem, system.aic_ac, gamma, status,
        stacked=system.matrices,
    )  # fmt: skip


def inverse_jacobian(kite, state, options, gamma, system, j_inv):
    """An update of the chord preconditioner ``j_inv`` (N, N) towards J⁻¹ of the Γ
    residual at ``gamma`` and ``state`` on the frozen ``system`` (not differentiated).

    Two Newton–Schulz steps: with ``R = I − J j_inv``, ``X₁ = j_inv (I + R)`` and
    ``X₂ = X₁ (I + R²)`` leave the residual ``I − J X₂ = R⁴``: four (N × N) products, no
    factorisation (a LAPACK solve in this
    place ran at a hundredth of its speed, and none may appear in programs sharded over
    CPU devices). Where ``R`` is not a contraction (max row sum ≥ ½) ``j_inv`` is kept,
    and the chord steps fall back to Newton as before."""
    static = problem_static(kite, options)
    problem = point_problem(kite, state, system.panels, system.ref, system.cp, system.aic)
    J = jacobian(static, jax.lax.stop_gradient(gamma), jax.lax.stop_gradient(problem))
    j_inv = jax.lax.stop_gradient(j_inv)
    R = np.eye(J.shape[0]) - J @ j_inv
    x1 = j_inv + j_inv @ R
    new = x1 + x1 @ (R @ R)
    ok = jnp.max(jnp.sum(jnp.abs(R), axis=1)) < 0.5
    return jax.lax.stop_gradient(jnp.where(ok & jnp.all(jnp.isfinite(new)), new, j_inv))
