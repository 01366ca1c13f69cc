"""Each panel's stall angles from its section polar, for the stall-margin constraint.

For every panel the bare section's c_l(α) (no control deflection: a ``delta_cl`` control
shifts c_l but leaves the stall where the bare section has it, docs/trim.md §7) is
scanned from 0 upward and downward in steps of 0.05°; the first angle where its lift
slope ∂c_l/∂α changes sign is that side's stall (c_l,max above, c_l,min below), linear in
the slope between grid points, as :func:`awevsm.vsm.sections.section_report` finds the
nearest extremum. A polar without an extremum within ±35° gets ±35°. Host-side, once per
kite structure: the stall angles are constants of a design's program (the sections do not
change with the planform).
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from awevsm.vsm.geometry import Kite
from awevsm.vsm.polars import lift_and_slope
from awevsm.vsm.problem import problem_static

__all__ = ["stall_angles", "STALL_SEARCH_DEG"]

#: The stall is searched for within ±this [deg].
STALL_SEARCH_DEG = 35.0
_STEP_DEG = 0.05


def stall_angles(kite: Kite, options) -> tuple[np.ndarray, np.ndarray]:
    """``(alpha_min, alpha_max)`` (N,) [rad]: each panel's negative and positive stall
    angle (``options`` a :class:`~awevsm.vsm.circulation.SolverOptions`, for the polar
    blending)."""
    n = kite.spec.n_panels
    grid = stall_grid()

    def slopes(a):
        return bare_slopes(kite, options, a)

    out = []
    for sign in (1.0, -1.0):
        s = slopes(sign * grid)  # (G, N)
        pos = s > 0.0
        ch = pos[:-1] != pos[1:]
        first = np.where(ch.any(axis=0), np.argmax(ch, axis=0), -1)
        ang = np.full(n, sign * np.radians(STALL_SEARCH_DEG))
        for j in range(n):
            k = first[j]
            if k >= 0:
                w = s[k, j] / (s[k, j] - s[k + 1, j])
                ang[j] = sign * (grid[k] + w * (grid[k + 1] - grid[k]))
        out.append(ang)
    return out[1], out[0]


def stall_grid() -> np.ndarray:
    """The angles [rad] of the stall search, from 0 up (its first point is α = 0)."""
    return np.radians(np.arange(0.0, STALL_SEARCH_DEG + 1e-9, _STEP_DEG))


def bare_slopes(kite: Kite, options, alphas) -> np.ndarray:
    """∂c_l/∂α (G, N) of every panel's bare section at each of ``alphas`` [rad] (G,), one
    compiled program per grid size (the stall search's, :func:`stall_grid`, serves the
    control range's slope at α = 0 too)."""
    static = problem_static(kite, options)
    return np.asarray(
        _slopes(kite.polars, jnp.asarray(alphas), _hashable(static.index), _hashable(static.weight),
                kite.spec.n_panels)
    )  # fmt: skip


@partial(jax.jit, static_argnames=("index", "weight", "n"))
def _slopes(polars, grid, index, weight, n):
    """∂c_l/∂α (G, N) of every panel's bare section at each angle of ``grid``."""
    index = np.asarray(index)
    weight = None if weight is None else np.asarray(weight)
    return jax.vmap(lambda t: lift_and_slope(polars, index, jnp.full(n, t), None, weight)[1])(grid)


def _hashable(a):
    """A static index or weight array as nested tuples (None stays)."""
    if a is None:
        return None
    a = np.asarray(a)
    return tuple(tuple(r) for r in a.tolist()) if a.ndim == 2 else tuple(a.tolist())
