"""Levenberg–Marquardt for square systems, traced (``lax.while_loop``) and on the host
(NumPy): the same updates, so the two give the same iterates to rounding."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["levenberg_marquardt", "host_levenberg_marquardt"]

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
    ``numpy`` (:func:`host_levenberg_marquardt`): the same arithmetic on the host."""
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
