"""Control over XLA's fusion of intermediate arrays (CPU).

XLA fuses an elementwise producer into each of its consumers and, where a consumer
broadcasts it (a (E,) panel-edge array into an (M, E) influence matrix), evaluates the
producer once per consumer element. For the panel geometry, whose stations need sin
and cos (scalar libm calls on CPU), that made ``sincos`` 29 % of a 100-panel solve.
``jax.lax.optimization_barrier`` does not prevent it: XLA's CPU pipeline removes
barriers (``cse_barrier_expander``) before fusion. A matrix product is never fused
into its consumers, so :func:`materialize` passes the arrays through one product
with the identity. Each output element is one product by 1.0 plus additions of exact
zeros, so finite values are unchanged (−0.0 becomes +0.0), and every rule of
``jax.numpy`` (``jvp``, transposition, ``vmap``) applies. A non-finite value would
spread to the other entries of its row of four (0·∞ = NaN); the panels it is used
for are finite by validation.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["materialize"]

_WIDTH = 4  # columns of the identity product


def materialize(tree):
    """``tree`` unchanged in value, its floating-point leaves computed once.

    All float leaves (any shapes, one dtype) go through one (L/4, 4) × (4, 4) identity
    product, so the cost is one small matrix kernel whatever the number of leaves.
    """
    leaves, treedef = jax.tree_util.tree_flatten(tree)
    idx = [i for i, x in enumerate(leaves) if jnp.issubdtype(jnp.result_type(x), jnp.floating) and jnp.size(x) > 0]
    if not idx:
        return tree
    flat = [jnp.ravel(leaves[i]) for i in idx]
    sizes = [f.shape[0] for f in flat]
    total = sum(sizes)
    pad = (-total) % _WIDTH
    v = jnp.concatenate(flat + ([jnp.zeros(pad, flat[0].dtype)] if pad else []))
    # A NumPy identity is an HLO constant; jnp.eye would be computed (one more kernel).
    v = jnp.dot(v.reshape(-1, _WIDTH), np.eye(_WIDTH, dtype=v.dtype), precision=jax.lax.Precision.HIGHEST).reshape(-1)
    out = list(leaves)
    for i, start, size in zip(idx, np.cumsum([0] + sizes[:-1]), sizes, strict=True):
        out[i] = v[start : start + size].reshape(jnp.shape(leaves[i]))
    return jax.tree_util.tree_unflatten(treedef, out)
