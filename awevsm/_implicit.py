"""Helpers for implicit-derivative (``custom_jvp``) rules with symbolic zeros."""

from __future__ import annotations

import jax
from jax.custom_derivatives import SymbolicZero

__all__ = ["is_zero", "jvp_nonzero"]


def is_zero(t) -> bool:
    return isinstance(t, SymbolicZero)


def jvp_nonzero(fn, primals, tangents):
    """Tangent of ``fn(primals)`` along ``tangents``, a pytree like ``primals`` whose
    leaves may be ``SymbolicZero`` (a ``custom_jvp`` rule with ``symbolic_zeros``):
    those leaves are held constant, so nothing is computed for them downstream. None
    when every leaf is zero."""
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

    return jax.jvp(of_live, [p_leaves[i] for i in live], [t_leaves[i] for i in live])[1]
