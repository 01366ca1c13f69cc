"""Whether an entry point is called inside a JAX transformation.

Concrete calls take NumPy on the host or awevsm's compiled programs in tiers
(``awevsm._compile``); a call with any traced argument (inside ``jit``, ``grad``,
``vmap`` …) traces the plain jax.numpy path instead.
"""

from __future__ import annotations

import jax

__all__ = ["is_traced"]


def is_traced(*trees) -> bool:
    """Whether any leaf of ``trees`` is a JAX tracer."""
    return any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(trees))
