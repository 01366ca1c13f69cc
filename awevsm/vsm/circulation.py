"""The circulation solve: residual, damped Newton, fixed-point fallback, implicit AD.

At control point j the relative velocity is ``U_j = V_j + Σ_i AIC[j,i] Γ_i`` and the
effective angle ``α_j = atan2(U_j·ẑ_j, U_j·x̂_j)``. The residual (Kutta–Joukowski
against the section polar, the seed's eq. 1, as in the Delft VSM) is

    F_j(Γ) = Γ_j − ½ |U_j × ŷ_j|² / |V_j × ŷ_j| · c_j · (c_l(α_j) + Δc_l,j).

Its Jacobian has the closed form ``J = I − G·AIC`` with the 3-vector
``G_j = ∂(target_j)/∂U_j`` — O(N²) to build instead of N residual JVPs.

Newton's step is damped by a backtracking line search on ‖F‖², evaluated for six step
lengths at once (vectorised, no inner loop). When no step length decreases ‖F‖²
(post-stall, negative-slope polars) a relaxed fixed-point step ``Γ ← Γ − ω F(Γ)`` is
taken instead. The iteration stops when the scaled residual
``‖F‖∞ / (V_max c_max)`` is at most ``tol`` or after ``max_iter`` iterations; the
status is returned, never a silent NaN.

The root is differentiated implicitly with a ``custom_jvp``:
``dΓ = −J⁻¹ ∂F/∂θ·dθ`` with one LU factorisation of the closed-form J. The rule is
linear in the tangents, so JAX transposes it for reverse mode: ``jax.jacfwd`` and
``jax.grad`` both work, and the iterations are never unrolled.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from awevsm._implicit import jvp_nonzero
from awevsm._math import atan2, dot3, matvec3
from awevsm.errors import InputError
from awevsm.vsm import polars as _polars
from awevsm.vsm import wake as _wake

__all__ = ["SolverOptions", "Status", "residual", "jacobian", "induced", "solve_gamma", "chord_solve_batch"]


@dataclasses.dataclass(frozen=True)
class SolverOptions:
    """Method and numerical options (static: changing one recompiles).

    Attributes:
        model: ``"VSM"`` (control points at 3/4 chord, 2-D self-term removed) or
            ``"LLT"`` (control points on the quarter-chord bound vortex).
        filaments: 3 or 5 filaments per horseshoe.
        wake: ``"body"`` (trailing legs along geometry x, as AVL: the induction
            matrix does not depend on α, β) or ``"freestream"`` (along V∞).
        core: vortex core radius as a fraction of the panel chord.
        core_cross: extra core radius, in strip widths of the shedding panel, for
            filaments seen from another surface (AVL's default for different
            components, 2.0). 0 turns it off.
        tol: convergence tolerance on the scaled residual ‖F‖∞ / (V c).
        max_iter: iteration limit.
        relax: relaxation factor ω of the fixed-point fallback.
        linear_solve: how the Newton step and the implicit-derivative tangent solve
            ``J x = b``: ``"lu"`` (LAPACK through ``jnp.linalg.solve`` and
            ``jax.scipy.linalg.lu_factor``, the default) or ``"gauss"`` (Gaussian
            elimination with partial pivoting in plain ``jax.lax`` ops, no LAPACK
            custom call). A batch sharded over several CPU devices can deadlock inside
            the batched LAPACK LU (its kernel waits on the intra-op thread pool that
            the other devices' programs occupy); ``"gauss"`` avoids it. It picks the
            same pivots and agrees with ``"lu"`` to rounding (about 1e-15 relative),
            but it is slower on one device (docs/scale.md).
    """

    model: str = "VSM"
    filaments: int = 5
    wake: str = "freestream"
    core: float = 1e-3
    core_cross: float = 2.0
    tol: float = 1e-12
    max_iter: int = 60
    relax: float = 0.1
    linear_solve: str = "lu"

    def __post_init__(self):
        if self.model not in ("VSM", "LLT"):
            raise InputError("model", self.model, '"VSM" or "LLT"')
        if self.filaments not in (3, 5):
            raise InputError("filaments", self.filaments, "3 or 5")
        if self.wake not in ("body", "freestream"):
            raise InputError("wake", self.wake, '"body" or "freestream"')
        if not (0.0 <= self.core < 1.0):
            raise InputError("core", self.core, "0 ≤ core < 1 (fraction of chord)")
        if not (0.0 <= self.core_cross <= 10.0):
            raise InputError("core_cross", self.core_cross, "0 ≤ core_cross ≤ 10 (strip widths)")
        if not (0.0 < self.tol < 1e-2):
            raise InputError("tol", self.tol, "0 < tol < 1e-2")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise InputError("max_iter", self.max_iter, "an integer ≥ 1")
        if not (0.0 < self.relax <= 1.0):
            raise InputError("relax", self.relax, "0 < relax ≤ 1")
        if self.linear_solve not in ("lu", "gauss"):
            raise InputError("linear_solve", self.linear_solve, '"lu" or "gauss"')


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Status:
    """Convergence status of a solve: flag, scaled residual ‖F‖∞/(V c), iterations."""

    converged: jax.Array
    residual: jax.Array
    iterations: jax.Array


@dataclasses.dataclass(frozen=True)
class _Static:
    """Hashable static data of the Γ problem (polar indices, options).

    ``airfoil_index`` holds one airfoil index per panel, or an index pair per panel
    with ``airfoil_weight`` the spanwise blend weights (``geometry.airfoil_blend``).
    """

    airfoil_index: tuple
    options: SolverOptions
    airfoil_weight: tuple[float, ...] = ()

    @property
    def index(self) -> np.ndarray:
        return np.asarray(self.airfoil_index, dtype=int)

    @property
    def weight(self) -> np.ndarray | None:
        return np.asarray(self.airfoil_weight, dtype=float) if self.airfoil_weight else None


def _target(static: _Static, U, theta):
    """Γ that the polar asks for at relative velocities U (N,3), its U-gradient, α."""
    x_hat, z_hat, chord, v_perp = theta["x_hat"], theta["z_hat"], theta["chord"], theta["v_perp"]
    ux = dot3(U, x_hat)
    uz = dot3(U, z_hat)
    alpha = atan2(uz, ux)
    delta = theta.get("delta")  # flap deflection per panel (polar controls), or None
    cl, dcl = _polars.lift_and_slope(theta["polars"], static.index, alpha, delta, static.weight)
    cl = cl + theta["delta_cl"]
    u2 = ux * ux + uz * uz
    k = chord / v_perp
    target = 0.5 * k * u2 * cl
    grad = k[:, None] * (
        (ux * cl)[:, None] * x_hat
        + (uz * cl)[:, None] * z_hat
        + (0.5 * dcl)[:, None] * (ux[:, None] * z_hat - uz[:, None] * x_hat)
    )
    return target, grad, alpha


def induced(aic, gamma):
    """Σ_i AIC[:, i] Γ_i (M, 3) from the component layout ``aic = (AIC_x, AIC_y, AIC_z)``,
    each (M, N); ``gamma`` may carry trailing columns, (N, K) → (M, 3, K)."""
    return matvec3(aic, gamma)


def _velocity(gamma, theta):
    # With the wake along V∞, theta["wake"] carries the AIC's dependence on the wake
    # direction so that derivatives do not form ∂AIC/∂ŵ (awevsm.vsm.wake).
    wake = theta.get("wake")
    if wake is None:
        return theta["v_cp"] + induced(theta["aic"], gamma)
    return theta["v_cp"] + _wake.induced(wake, theta["aic"], gamma)


def residual(static: _Static, gamma, theta):
    """F(Γ) (N,)."""
    target, _, _ = _target(static, _velocity(gamma, theta), theta)
    return gamma - target


def jacobian(static: _Static, gamma, theta):
    """Closed-form ∂F/∂Γ = I − G·AIC (N, N)."""
    _, grad, _ = _target(static, _velocity(gamma, theta), theta)
    return _jacobian_from_grad(grad, theta["aic"])


def _jacobian_from_grad(grad, aic):
    n = grad.shape[0]
    # A NumPy identity is a compile-time constant; jnp.eye is computed at run time.
    return np.eye(n) - (grad[:, 0:1] * aic[0] + grad[:, 1:2] * aic[1] + grad[:, 2:3] * aic[2])


_STEPS = np.array([1.0, 0.5, 0.25, 0.1, 0.03, 0.01])


def gauss_lu_factor(A):
    """LU factorisation with partial pivoting of A (n, n) in plain ``jax.lax`` ops.

    Returns ``(lu, perm)``: ``lu`` packs the unit lower factor (below the diagonal) and
    the upper factor; ``perm`` (n,) is the row order, ``A[perm] = L U``. The pivot of
    column k is the first largest |entry| on or below the diagonal (LAPACK's choice).
    One ``fori_loop`` over the columns, each step an O(n²) masked update; no LAPACK
    custom call, so it is safe in programs sharded over several CPU devices.
    """
    n = A.shape[-1]
    idx = jnp.arange(n)

    def step(k, carry):
        M, perm = carry
        col = jax.lax.dynamic_index_in_dim(M, k, axis=1, keepdims=False)
        p = jnp.argmax(jnp.where(idx >= k, jnp.abs(col), -1.0))
        rk = jax.lax.dynamic_index_in_dim(M, k, axis=0, keepdims=False)
        rp = M[p]
        M = jnp.where((idx == k)[:, None], rp[None, :], jnp.where((idx == p)[:, None], rk[None, :], M))
        perm = jnp.where(idx == k, perm[p], jnp.where(idx == p, perm[k], perm))
        below = idx > k
        col = jnp.where(idx == p, rk[k], jnp.where(idx == k, rp[k], col))  # column k after the swap
        lk = jnp.where(below, col / rp[k], 0.0)
        uk = jnp.where(idx > k, rp, 0.0)
        M = jnp.where(below[:, None] & (idx == k)[None, :], lk[:, None], M - lk[:, None] * uk[None, :])
        return M, perm

    return jax.lax.fori_loop(0, n, step, (A, idx))


def gauss_lu_solve(lu_perm, b):
    """Solve ``A x = b`` (b (n,)) from :func:`gauss_lu_factor`'s ``(lu, perm)``."""
    lu, perm = lu_perm
    n = lu.shape[-1]
    idx = jnp.arange(n)

    def forward(k, y):  # unit lower triangle, column by column
        lk = jax.lax.dynamic_index_in_dim(lu, k, axis=1, keepdims=False)
        return y - jnp.where(idx > k, lk, 0.0) * y[k]

    def backward(i, y):  # upper triangle, last column first
        k = n - 1 - i
        uk = jax.lax.dynamic_index_in_dim(lu, k, axis=1, keepdims=False)
        xk = y[k] / uk[k]
        return jnp.where(idx == k, xk, jnp.where(idx < k, y - uk * xk, y))

    y = jax.lax.fori_loop(0, n, forward, b[perm])
    return jax.lax.fori_loop(0, n, backward, y)


def _lu_factor(options: SolverOptions, J):
    if options.linear_solve == "gauss":
        return gauss_lu_factor(J)
    return jsl.lu_factor(J)


def _lu_solve(options: SolverOptions, lu, b):
    if options.linear_solve == "gauss":
        return gauss_lu_solve(lu, b)
    return jsl.lu_solve(lu, b)


def _linear_solve(options: SolverOptions, J, b):
    """x = J⁻¹ b for one right-hand side b (n,).

    LAPACK factorises the augmented matrix [J | b]: P [J | b] = L [U | c] with
    c = L⁻¹ P b, so x = U⁻¹ c is one triangular solve. ``jnp.linalg.solve`` also needs
    the permutation P, which XLA:CPU builds from the pivots in a loop of n steps.
    """
    if options.linear_solve == "gauss":
        return gauss_lu_solve(gauss_lu_factor(J), b)
    n = J.shape[-1]
    lu = jax.lax.linalg.lu(jnp.concatenate([J, b[:, None]], axis=1))[0]
    return jsl.solve_triangular(lu[:, :n], lu[:, n], lower=False)


def _scale(theta):
    vmax = jnp.max(jnp.sqrt(jnp.sum(theta["v_cp"] ** 2, -1)))
    return vmax * jnp.max(theta["chord"])


def _newton(static: _Static, theta, gamma0):
    opts = static.options
    scale = _scale(theta)
    aic = theta["aic"]
    n = aic[0].shape[1]
    # One (3N, N) block for the products in the loop: three (N, N) operands would each
    # be copied to the product's layout every iteration.
    aic_cat = jnp.concatenate(aic, axis=0)
    # The velocity is linear in Γ, U(Γ + t s) = U(Γ) + t AIC s: the line search and the
    # fallback cost one product AIC [s, F] per iteration, not one per trial point.
    target = jax.vmap(lambda U: _target(static, U, theta)[:2])

    def cond(carry):
        g, f, U, G, k, done = carry
        return jnp.logical_and(k < opts.max_iter, jnp.logical_not(done))

    def damped(g, f, U, step, w, phi0):
        # Five damped Newton steps, then the fallback Γ − ω F(Γ) as the sixth trial.
        t = _STEPS[1:]
        cand = g[None, :] + jnp.concatenate([t[:, None] * step[None, :], -opts.relax * f[None, :]])
        Uc = U[None] + jnp.concatenate([t[:, None, None] * w[None, :, :, 0], -opts.relax * w[None, :, :, 1]])
        tc, Gc = target(Uc)
        fc = cand - tc
        phi = jnp.sum(fc[:-1] * fc[:-1], axis=-1)
        phi = jnp.where(jnp.isfinite(phi), phi, jnp.inf)
        ok = phi <= (1.0 - 1e-4 * t) * phi0
        pick = jnp.where(jnp.any(ok), jnp.argmax(ok), t.shape[0])
        return cand[pick], fc[pick], Uc[pick], Gc[pick]

    def body(carry):
        g, f, U, G, k, _ = carry
        step = _linear_solve(opts, _jacobian_from_grad(G, aic), -f)
        w = jnp.transpose((aic_cat @ jnp.stack([step, f], axis=1)).reshape(3, n, 2), (1, 0, 2))  # (N, 3, 2)
        # The full Newton step first; the damped trials only where it fails the Armijo
        # test, which in attached flow is rare.
        g1, U1 = g + step, U + w[:, :, 0]
        t1, G1, _ = _target(static, U1, theta)
        f1 = g1 - t1
        phi0 = jnp.sum(f * f)
        phi1 = jnp.sum(f1 * f1)
        full = jnp.logical_and(jnp.isfinite(phi1), phi1 <= (1.0 - 1e-4) * phi0)
        g_new, f_new, U_new, G_new = jax.lax.cond(
            full, lambda: (g1, f1, U1, G1), lambda: damped(g, f, U, step, w, phi0)
        )
        res = jnp.max(jnp.abs(f_new)) / scale
        done = jnp.logical_or(res <= opts.tol, jnp.logical_not(jnp.all(jnp.isfinite(f_new))))
        return g_new, f_new, U_new, G_new, k + 1, done

    if gamma0 is None:  # a cold start, Γ = 0: U = V (XLA would compute AIC·0)
        gamma0, U0 = jnp.zeros(n), theta["v_cp"]
    else:
        U0 = theta["v_cp"] + (aic_cat @ gamma0).reshape(3, n).T
    t0, G0, _ = _target(static, U0, theta)
    f0 = gamma0 - t0
    done0 = jnp.max(jnp.abs(f0)) / scale <= opts.tol
    g, f, _, _, k, _ = jax.lax.while_loop(cond, body, (gamma0, f0, U0, G0, jnp.asarray(0), done0))
    res = jnp.max(jnp.abs(f)) / scale
    conv = jnp.logical_and(res <= opts.tol, jnp.all(jnp.isfinite(g)))
    # Floats only, so that the custom_jvp can give them plain zero tangents.
    return g, jnp.stack([conv.astype(g.dtype), res, k.astype(g.dtype)])


def _newton_unless_converged(static: _Static, theta, gamma0, known):
    """Newton from ``gamma0``, unless ``known = [converged, residual]`` says that
    ``gamma0`` already is a root (a chord iteration found it): then no kernel of the
    iteration runs, not even the residual and Jacobian it would start from."""
    done = jnp.stack([jnp.ones_like(known[1]), known[1], jnp.zeros_like(known[1])])
    return jax.lax.cond(known[0] > 0.5, lambda: (gamma0, done), lambda: _newton(static, theta, gamma0))


@partial(jax.custom_jvp, nondiff_argnums=(0,))
def _root(static: _Static, theta, gamma0, known):
    """Γ solving F(Γ) = 0 from ``gamma0``; ``known``: None, or the [converged, residual]
    of ``gamma0`` (see :func:`solve_gamma`)."""
    if known is None:
        return _newton(static, theta, gamma0)
    return _newton_unless_converged(static, theta, gamma0, known)


def _root_jvp(static, primals, tangents):
    theta, gamma0, known = primals
    dtheta = tangents[0]
    gamma, aux = _root(static, theta, gamma0, known)
    # Symbolic zeros: the entries of theta that do not move (the geometry, in a
    # derivative with respect to the state) are held constant in ∂F/∂θ·dθ.
    dF = jvp_nonzero(lambda th: residual(static, gamma, th), theta, dtheta)
    if dF is None:
        return (gamma, aux), (jnp.zeros_like(gamma), jnp.zeros_like(aux))
    lu = _lu_factor(static.options, jacobian(static, gamma, theta))
    dgamma = -_lu_solve(static.options, lu, dF)
    return (gamma, aux), (dgamma, jnp.zeros_like(aux))


_root.defjvp(_root_jvp, symbolic_zeros=True)


#: Entries of the Γ problem that differ between operating points on one vortex system.
BATCHED = ("v_cp", "v_perp", "delta_cl", "delta")

#: Iteration limit of :func:`chord_solve_batch`.
CHORD_MAX_ITER = 40


def chord_solve_batch(static: _Static, theta: dict, j_inv, gamma0=None):
    """Solve F_b(Γ_b) = 0 for a batch b = 1…B that shares one induction matrix.

    ``theta`` is as in :func:`solve_gamma`, but its :data:`BATCHED` entries carry a
    leading batch axis (B, …). The chord iteration ``Γ_b ← Γ_b − J_ref⁻¹ F_b(Γ_b)``
    uses one inverse Jacobian ``j_inv`` (N, N) for every point and step, so a step is
    four (N, N)·(N, B) matrix products for the whole batch, instead of one LU
    factorisation per point and step, and no LAPACK call (safe on several CPU
    devices). The inverse only preconditions: the root is F_b = 0 whatever its
    accuracy. The iteration converges linearly, with the rate ρ(I − J_ref⁻¹ J_b): fast
    for points whose flow is close to the reference point's (the Jacobian is
    dimensionless and does not depend on the airspeed), slowly or not at all far from
    it (past stall). A point stops when its scaled residual is below ``tol``/100 (so
    that it lands on Newton's root to rounding), or below ``tol`` and no longer
    shrinking, or when it grows, stalls above ``tol`` or turns non-finite (reported as
    not converged, never as a NaN). Returns ``(gamma (B, N), Status)`` with per-point
    fields. Values only (no implicit-derivative rule): differentiate
    :func:`solve_gamma`.
    """
    opts = static.options
    aic = theta["aic"]
    axes = {k: (0 if k in BATCHED else None) for k in theta}
    target = jax.vmap(lambda U, th: _target(static, U, th)[0], in_axes=(0, axes))
    scale = jax.vmap(_scale, in_axes=(axes,))(theta)
    b, n = theta["v_cp"].shape[:2]
    g0 = jnp.zeros((b, n)) if gamma0 is None else jnp.broadcast_to(gamma0, (b, n))
    tol_stop = max(opts.tol * 1e-2, 1e-15)

    # One (3N, N) product per step, with the operands in their natural layout: three
    # products g Aₖᵀ would transpose a matrix each, every step.
    aic_cat = jnp.concatenate(aic, axis=0)

    def residual_b(g):
        U = theta["v_cp"] + jnp.transpose((aic_cat @ g.T).reshape(3, n, b), (2, 1, 0))
        f = g - target(U, theta)
        return f, jnp.max(jnp.abs(f), axis=-1) / scale

    def cond(c):
        return jnp.logical_and(c[4] < CHORD_MAX_ITER, jnp.any(c[3]))

    def body(c):
        g, f, res, active, k, it = c
        g1 = jnp.where(active[:, None], g - (j_inv @ f.T).T, g)
        f1, res1 = residual_b(g1)
        ok = jnp.isfinite(res1) & (res1 < 10.0 * res + 1e-300)
        # A point that fails keeps its last iterate; one that converged stops moving.
        g1 = jnp.where(ok[:, None], g1, g)
        f1 = jnp.where(ok[:, None], f1, f)
        res1 = jnp.where(ok, res1, res)
        slow = res1 > 0.5 * res
        # Slower than halving per step above tol: leave it to Newton (awevsm.sweep).
        hopeless = slow & (res1 > opts.tol) & (k >= 3)
        still = active & ok & (res1 > tol_stop) & ~slow & ~hopeless
        still = still | (active & ok & (res1 > opts.tol) & ~hopeless)
        return g1, f1, res1, still, k + 1, it + active.astype(it.dtype)

    f0, res0 = residual_b(g0)
    active0 = res0 > tol_stop
    g, f, res, _, _, it = jax.lax.while_loop(
        cond, body, (g0, f0, res0, active0, jnp.asarray(0), jnp.zeros(b, dtype=jnp.int32))
    )
    conv = (res <= opts.tol) & jnp.all(jnp.isfinite(g), axis=-1)
    return g, Status(conv, res, it)


def solve_gamma(static: _Static, theta: dict, gamma0=None, known: Status | None = None):
    """Solve F(Γ) = 0. Returns ``(gamma, Status)``; differentiable in ``theta``.

    ``known``: the status of ``gamma0`` from another method on the same residual
    (``chord_solve_batch``); where it says converged, Newton is skipped and that status
    (with 0 iterations) returned. The derivative rule is the same either way.

    ``theta`` holds ``v_cp`` (N,3) local freestream at the control points, ``aic``
    the induction matrix as three (N, N) components ``(AIC_x, AIC_y, AIC_z)``
    (``vortex.induction_components``), ``x_hat``, ``z_hat`` (N,3), ``chord`` (N,), ``v_perp`` = |V_j × ŷ_j| (N,),
    ``delta_cl`` (N,), ``polars`` and optionally ``delta`` (N,), the flap deflection
    [rad] fed to the δ-polars.
    """
    k = None
    if known is not None:
        if gamma0 is None:
            raise ValueError("solve_gamma: `known` describes gamma0, so gamma0 must be given")
        k = jax.lax.stop_gradient(
            jnp.stack([jnp.asarray(known.converged, float), jnp.asarray(known.residual, float)])
        )
    gamma, aux = _root(static, theta, None if gamma0 is None else jax.lax.stop_gradient(gamma0), k)
    aux = jax.lax.stop_gradient(aux)
    return gamma, Status(aux[0] > 0.5, aux[1], aux[2].astype(jnp.int32))
