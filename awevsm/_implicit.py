"""Helpers for implicit-derivative (``custom_jvp``) rules with symbolic zeros."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.custom_derivatives import SymbolicZero

__all__ = ["is_zero", "jvp_nonzero", "root_tangent"]


def is_zero(t) -> bool:
    return isinstance(t, SymbolicZero)


def jvp_nonzero(fn, primals, tangents, has_aux: bool = False):
    """Tangent of ``fn(primals)`` along ``tangents``, a pytree like ``primals`` whose
    leaves may be ``SymbolicZero`` (a ``custom_jvp`` rule with ``symbolic_zeros``):
    those leaves are held constant, so nothing is computed for them downstream. None
    when every leaf is zero. ``has_aux``: ``fn`` returns ``(out, aux)``, and the result
    is ``(tangent of out, aux)``, aux a primal value computed in the same pass."""
    p_leaves, treedef = jax.tree_util.tree_flatten(primals)
    t_leaves = treedef.flatten_up_to(tangents)
    live = [i for i, t in enumerate(t_leaves) if not is_zero(t)]
    if not live:
        return None

    def of_live(*xs):
        leaves = list(p_leaves)
        for i, x in zip(live, xs, strict=True):
            leaves[i] = x
        return fn(jax.tree_util.tree_unflatten(treedef, leaves))

    out = jax.jvp(of_live, [p_leaves[i] for i in live], [t_leaves[i] for i in live], has_aux=has_aux)
    return (out[1], out[2]) if has_aux else out[1]


def root_tangent(residual, x, args, tangents):
    """dx = −(∂r/∂x)⁻¹ ∂r/∂args·dargs at a root x of ``residual(x, *args)`` (n
    equations in n unknowns): the dense Jacobian by ``jax.jacfwd``, solved by LU.
    ``tangents`` match ``args`` and may be ``SymbolicZero``; None when all are. Linear
    in the tangents, so reverse mode transposes it."""
    dr = jvp_nonzero(lambda a: residual(x, *a), tuple(args), tuple(tangents))
    if dr is None:
        return None
    J = jax.jacfwd(lambda u: residual(u, *args))(x)
    return -jnp.linalg.solve(J, dr)
