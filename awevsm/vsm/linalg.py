"""Dense linear solves of the Γ problem: LAPACK's LU, or Gaussian elimination in plain
``jax.lax`` ops (``SolverOptions.linear_solve``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl

if TYPE_CHECKING:
    from awevsm.vsm.circulation import SolverOptions

__all__ = ["gauss_lu_factor", "gauss_lu_solve", "linear_solve", "lu_factor", "lu_solve"]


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


def lu_factor(options: SolverOptions, J):
    """The LU factorisation of J (n, n) by ``options.linear_solve``."""
    if options.linear_solve == "gauss":
        return gauss_lu_factor(J)
    return jsl.lu_factor(J)


def lu_solve(options: SolverOptions, lu, b):
    """Solve ``J x = b`` from :func:`lu_factor`'s factorisation."""
    if options.linear_solve == "gauss":
        return gauss_lu_solve(lu, b)
    return jsl.lu_solve(lu, b)


def linear_solve(options: SolverOptions, J, b):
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
