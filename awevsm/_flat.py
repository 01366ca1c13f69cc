"""A pytree of arrays of one dtype held as a few buffers: few arguments of a compiled call.

A jitted call pays for every leaf of its arguments: the C++ dispatch flattens the
pytrees, checks each leaf's type, shape and placement, and hands each buffer to the
executable, a cost that grows with the number of leaves and is a noticeable share of
a small solve (benchmarks/results/solver_performance_log.md). The arrays that stay the same between calls are therefore concatenated once, and the compiled function
takes them apart again with static slices, which XLA fuses into their consumers.

Leaves are grouped by their trailing dimensions and stacked along the first, so each
leaf is a block of whole rows of its buffer and the consumers' index arithmetic stays
that of the original array (a single raveled buffer, whose slices are reshaped inside
the fused loops, measured 7 % slower at 100 panels in two A/B runs). Leaves that XLA
would have to copy out of a buffer get one of their own (``alone`` in :func:`pack`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["Layout", "pack", "unpack"]


def _key(shape, alone: bool, k: int):
    trailing = tuple(shape[1:]) if len(shape) else ()
    return (trailing, k) if alone else (trailing, None)


def _rows(shape) -> int:
    return int(shape[0]) if len(shape) else 1


@dataclasses.dataclass(frozen=True, eq=False)
class Layout:
    """Where each leaf of a pytree sits in its buffers: a static argument of ``jit``.

    ``groups`` are the trailing dimensions of each buffer (and, for a leaf marked
    ``alone``, its index); leaf k is rows
    ``start[k] : start[k] + rows`` of buffer ``group[k]``. Two layouts are equal when
    their tree structures (aux data included) and leaf shapes are, so kites of one
    structure share one compiled program. The hash is computed once: ``jit`` hashes
    its static arguments at every call.
    """

    treedef: jax.tree_util.PyTreeDef
    shapes: tuple[tuple[int, ...], ...]
    alone: tuple[bool, ...]
    groups: tuple = dataclasses.field(init=False, compare=False)
    _keys: tuple = dataclasses.field(init=False, repr=False, compare=False)
    _hash: int = dataclasses.field(init=False, repr=False, compare=False)

    def __post_init__(self):
        keys = tuple(_key(s, a, k) for k, (s, a) in enumerate(zip(self.shapes, self.alone, strict=True)))
        object.__setattr__(self, "_keys", keys)
        object.__setattr__(self, "groups", tuple(dict.fromkeys(keys)))
        object.__setattr__(self, "_hash", hash((self.treedef, self.shapes, self.alone)))

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other) -> bool:
        if self is other:
            return True
        return (
            isinstance(other, Layout)
            and self._hash == other._hash
            and self.shapes == other.shapes
            and self.alone == other.alone
            and self.treedef == other.treedef
        )

    def slots(self):
        """``(group index, first row, rows)`` of each leaf, in ``tree_flatten`` order."""
        index = {g: i for i, g in enumerate(self.groups)}
        used = [0] * len(self.groups)
        out = []
        for s, key in zip(self.shapes, self._keys, strict=True):
            g, n = index[key], _rows(s)
            out.append((g, used[g], n))
            used[g] += n
        return out


def pack(tree, alone=lambda path: False) -> tuple[tuple[jax.Array, ...], Layout] | None:
    """``(buffers, layout)`` of ``tree``: its leaves stacked by trailing dimensions,
    in ``tree_flatten`` order. None unless every leaf is a float64 array (a mixed
    tree would need buffers per dtype; none of awevsm's has one).

    The leaves must be concrete (they are copied on the host). ``alone(path)`` (a
    ``jax.tree_util.keystr`` path) marks leaves that get a buffer of their own. A row
    block of a buffer is an array XLA has to copy where it needs
    a buffer of its own: an operand carried through a ``while`` loop, or an output.
    A whole argument it can use as it is.
    """
    flat, treedef = jax.tree_util.tree_flatten_with_path(tree)
    leaves = [x for _, x in flat]
    if not leaves or any(jnp.result_type(x) != jnp.float64 for x in leaves):
        return None
    shapes = tuple(tuple(int(d) for d in np.shape(x)) for x in leaves)
    layout = Layout(treedef, shapes, tuple(bool(alone(jax.tree_util.keystr(p))) for p, _ in flat))
    # On the host, in NumPy: eager jnp reshapes and concatenations would each compile a
    # small program on first use.
    parts = [[] for _ in layout.groups]
    for x, (g, _, n) in zip(leaves, layout.slots(), strict=True):
        parts[g].append(np.reshape(np.asarray(x), (n, *layout.groups[g][0])))
    return tuple(jax.device_put(np.concatenate(p)) for p in parts), layout


def unpack(buffers, layout: Layout):
    """The pytree :func:`pack` made ``buffers`` from, as row blocks of them (inside
    ``jit``: static slices, fused by XLA into their consumers)."""
    leaves = []
    for s, (g, a, n) in zip(layout.shapes, layout.slots(), strict=True):
        b = buffers[g]
        block = jax.lax.slice_in_dim(b, a, a + n, axis=0)
        leaves.append(block.reshape(s) if block.shape != s else block)
    return jax.tree_util.tree_unflatten(layout.treedef, leaves)
