"""A vortex system built once, for many solves of one kite (simulators, control loops).

With the trailing legs along body x (``SolverOptions(wake="body")``, AVL's model) the
induction matrices depend on the geometry only. :func:`freeze` builds them once,
together with the inverse Γ Jacobian at a reference state; :func:`solve_frozen` then
solves a new operating point without rebuilding anything:

1. a chord iteration with the stored inverse Jacobian (a few matrix–vector products,
   no factorisation), then
2. the damped Newton method of :func:`awevsm.solve`, started from that Γ, where the
   chord iteration did not converge (far from the reference, past stall). Where it did
   (it stops at tol/100), Newton is skipped: a ``lax.cond`` inside the root, whose
   implicit derivative rule is the same either way.

The result is :func:`awevsm.solve`'s: the same root (coefficients to ~1e-13), the same
status, and derivatives with respect to the state by the same implicit rule
(``jax.grad``/``jax.jacfwd`` work). Derivatives with respect to the geometry need the
vortex system rebuilt: differentiate :func:`awevsm.solve` for those.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax

from awevsm.vsm.circulation import SolverOptions, chord_solve_batch, solve_gamma
from awevsm.vsm.geometry import Kite
from awevsm.vsm.induction import VortexSystem, check_body_wake, vortex_system
from awevsm.vsm.loads import loads_from_gamma
from awevsm.vsm.problem import point_problem, problem_static
from awevsm.vsm.result import Result, pack, unpack
from awevsm.vsm.solve import reference_inverse
from awevsm.vsm.state import State

__all__ = ["FrozenSystem", "freeze", "solve_frozen"]


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class FrozenSystem(VortexSystem):
    """A :class:`awevsm.vsm.solve.VortexSystem` (``panels``, ``ref``, ``cp``, ``matrices``
    and their blocks ``aic``, ``aic_ac``, ``q_ff``) and the inverse Γ Jacobian at the
    reference state, ``j_inv`` (N, N), which preconditions the chord iteration."""

    j_inv: jax.Array


def freeze(kite: Kite, options: SolverOptions = SolverOptions(wake="body"), reference: State | None = None):
    """Build the vortex system of ``kite`` once (``options.wake`` must be ``"body"``).

    ``reference``: the state whose Γ Jacobian preconditions later solves (default α =
    5°, V = 1 m/s; the Jacobian does not depend on the airspeed). Solves converge in
    the fewest steps near it.
    """
    check_body_wake(options)
    if reference is None:
        reference = State.create(alpha=0.0873, airspeed=1.0)
    return _freeze(kite, reference, options)


@partial(jax.jit, static_argnames=("options",))
def _freeze(kite: Kite, reference: State, options: SolverOptions) -> FrozenSystem:
    v = vortex_system(kite, options)
    return FrozenSystem(v.panels, v.ref, v.cp, v.matrices, reference_inverse(kite, reference, options))


def solve_frozen(
    system: FrozenSystem, kite: Kite, state: State, options: SolverOptions = SolverOptions(wake="body")
) -> Result:
    """Solve ``kite`` at ``state`` on a vortex system from :func:`freeze` (same kite and
    options). Jitted; works under ``jax.vmap``, ``jax.grad`` and ``jax.jacfwd`` in the
    state. Concrete results are NumPy arrays, as for :func:`awevsm.solve`."""
    check_body_wake(options)
    return unpack(_solve_frozen_packed(system, kite, state, options))


@partial(jax.jit, static_argnames=("options",))
def _solve_frozen_packed(system: FrozenSystem, kite: Kite, state: State, options: SolverOptions) -> jax.Array:
    return pack(_solve_frozen(system, kite, state, options))


@partial(jax.jit, static_argnames=("options",))
def _solve_frozen(system: FrozenSystem, kite: Kite, state: State, options: SolverOptions) -> Result:
    static = problem_static(kite, options)
    problem = point_problem(kite, state, system.panels, system.ref, system.cp, system.aic)
    one = problem.with_batch_axis()
    g_chord, chord = chord_solve_batch(static, jax.lax.stop_gradient(one), system.j_inv)
    chord_one = jax.tree_util.tree_map(lambda x: x[0], chord)
    gamma, status = solve_gamma(static, problem, jax.lax.stop_gradient(g_chord[0]), known=chord_one)
    # Iterations: the chord steps plus the Newton steps after them (0 when converged).
    status = dataclasses.replace(status, iterations=status.iterations + chord.iterations[0])
    # The contiguous blocks of system.matrices are free slices; one product gives the
    # loads' induced velocities and the Trefftz drag (seven products otherwise).
    return loads_from_gamma(
        kite, state, options, static, system.panels, system.ref, problem, system.aic_ac, gamma, status,
        stacked=system.matrices,
    )  # fmt: skip
