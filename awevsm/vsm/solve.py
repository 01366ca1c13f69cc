"""One aerodynamic analysis: geometry → vortex system → Γ solve → loads.

:func:`solve` is the public entry point. It is jitted once per kite *structure* and
solver options; kite parameters and the state are traced arrays, so a new α, a new span
or a new batch under ``vmap`` reuses the compiled code. :func:`solve_shared` solves a
batch on one vortex system; :func:`state_jacobian` is the compiled Jacobian of a solve
with respect to its state vector.
"""

from __future__ import annotations

import contextlib
import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from awevsm import _compile, _flat, _implicit
from awevsm._tracing import is_traced
from awevsm.errors import InputError
from awevsm.memory import check_memory
from awevsm.status import Status
from awevsm.vsm.circulation import (
    GammaProblem,
    SolverOptions,
    chord_solve_batch,
    jacobian,
    solve_gamma,
)
from awevsm.vsm.geometry import Kite, reference_values
from awevsm.vsm.geometry_cache import cached_geometry, known_geometry
from awevsm.vsm.induction import VortexSystem, assemble_induction
from awevsm.vsm.loads import loads_from_gamma
from awevsm.vsm.problem import point_data, point_problem, prepare_solve, problem_static, shared_problem
from awevsm.vsm.result import Result, pack, unpack
from awevsm.vsm.state import State

__all__ = [
    "STATE_VECTOR",
    "check_inputs",
    "known_geometry",
    "reference_inverse",
    "solve",
    "solve_cache_size",
    "solve_jitted",
    "solve_packed",
    "solve_program",
    "solve_shared",
    "state_at",
    "state_vector",
    "state_jacobian",
    "state_jacobian_program",
]


@partial(jax.jit, static_argnames=("options",))
def solve_jitted(kite: Kite, state: State, options: SolverOptions, gamma0=None, geometry=None) -> Result:
    """The solve as one jitted function of traced inputs, returning a traced :class:`Result`.

    What :func:`solve` runs inside ``jit``/``vmap`` and what the analyses build on.
    ``geometry``: None (built here), a kite's cached ``(panels, fixed)`` or its
    :class:`~awevsm.vsm.induction.VortexSystem` (:func:`known_geometry`).
    """
    if isinstance(geometry, VortexSystem):
        return _solve_on(geometry, kite, state, options, gamma0)
    panels, fixed = (None, None) if geometry is None else geometry
    panels, ref, problem, aic_ac, wake_ac = prepare_solve(kite, state, options, panels, fixed=fixed)
    static = problem_static(kite, options)
    gamma, status = solve_gamma(static, problem, gamma0)
    return loads_from_gamma(
        kite, state, options, static, panels, ref, problem, aic_ac, gamma, status, wake_ac=wake_ac
    )


def solve_cache_size() -> int:
    """How many programs :func:`solve_jitted` has compiled so far (one per kite
    structure, options and input shapes): a new α, span or batch reuses one."""
    return solve_jitted._cache_size()


def _solve_on(system: VortexSystem, kite: Kite, state: State, options: SolverOptions, gamma0=None) -> Result:
    """Newton on a known vortex system (the wake along x): the induction matrices, the
    self-term and the Trefftz matrix are not rebuilt, and one product of
    ``system.matrices`` gives the loads' induced velocities and the Trefftz drag."""
    static = problem_static(kite, options)
    problem = point_problem(kite, state, system.panels, system.ref, system.cp, system.aic)
    gamma, status = solve_gamma(static, problem, gamma0)
    return loads_from_gamma(
        kite, state, options, static, system.panels, system.ref, problem, system.aic_ac, gamma, status,
        stacked=system.matrices,
    )  # fmt: skip


@partial(jax.jit, static_argnames=("options",))
def solve_packed(kite: Kite, state: State, options: SolverOptions, gamma0=None, geometry=None) -> jax.Array:
    """:func:`solve_jitted`'s Result packed into one buffer (:func:`awevsm.vsm.result.pack`)."""
    return pack(solve_jitted(kite, state, options, gamma0, geometry))


def _solve_flat_impl(buffers, state: State, gamma0, options: SolverOptions, layout) -> jax.Array:
    """:func:`solve_packed` on a kite and its cached geometry held as a few buffers
    (:func:`cached_geometry`, ``awevsm._flat``): fewer arguments, each of which a
    compiled call pays for."""
    kite, geometry = _flat.unpack(buffers, layout)
    return pack(solve_jitted(kite, state, options, gamma0, geometry))


#: The concrete solve's program, in tiers (``awevsm._compile``).
solve_program = _compile.Program(_solve_flat_impl, ("options", "layout"), name="awevsm.solve")


#: Order of the state vector x of :func:`state_jacobian`: α, β, V, ρ, p̂, q̂, r̂, then
#: the kite's controls.
STATE_VECTOR = ("alpha", "beta", "airspeed", "rho", "p", "q", "r")


def state_at(x) -> State:
    """The :class:`State` of a state vector (:data:`STATE_VECTOR`)."""
    return State(alpha=x[0], beta=x[1], airspeed=x[2], rho=x[3], rates=x[4:7], controls=x[7:])


def state_vector(xp, st: State):
    """The state vector (:data:`STATE_VECTOR`, then the controls) of ``st``, in namespace
    ``xp``: the inverse of :func:`state_at`."""
    return xp.concatenate([xp.stack([st.alpha, st.beta, st.airspeed, st.rho]), st.rates, st.controls])


def _state_jacobian_impl(buffers, x, options: SolverOptions, layout):
    """``(pack(result), ∂pack/∂x, [S_ref, b_ref, c_ref, x_ref])`` at the state vector x
    (:data:`STATE_VECTOR`), by ``jax.jacfwd`` through the implicit solve."""
    kite, geometry = _flat.unpack(buffers, layout)

    def f(x):
        p = pack(solve_jitted.__wrapped__(kite, state_at(x), options, None, geometry))
        return p, p

    J, value = jax.jacfwd(f, has_aux=True)(x)
    ref = reference_values(kite, geometry[0] if isinstance(geometry, tuple) else geometry.panels)
    return value, J, jnp.stack([ref["area"], ref["span"], ref["chord"], ref["point"][0]])


#: One program for every first derivative of a concrete solve w.r.t. its state:
#: :func:`awevsm.stability_derivatives`, and ``jax.grad``/``jax.jacfwd`` of
#: :func:`solve` outside ``jit`` (:func:`_solve_ad`).
state_jacobian_program = _compile.Program(
    _state_jacobian_impl, ("options", "layout"), name="awevsm.state_jacobian"
)


def _host_state_vector(kite: Kite, state: State):
    """The state vector (:data:`STATE_VECTOR`) of a concrete state with scalar fields,
    controls filled with zeros when empty; None for any other state."""
    n_c = len(kite.spec.control_names)
    try:
        head = [np.asarray(getattr(state, k), dtype=float) for k in ("alpha", "beta", "airspeed", "rho")]
        rates, controls = np.asarray(state.rates, dtype=float), np.asarray(state.controls, dtype=float)
    except (TypeError, jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError):
        return None
    if any(h.shape != () for h in head) or rates.shape != (3,) or controls.shape not in ((0,), (n_c,)):
        return None
    return np.concatenate([np.stack(head), rates, controls if controls.size else np.zeros(n_c)])


def state_jacobian(kite: Kite, state: State, options: SolverOptions = SolverOptions()):
    """``(packed, J, ref)`` of :func:`_state_jacobian_impl` for a concrete kite and state
    (NumPy arrays), or None where that program does not apply (a traced or NumPy-leaved
    kite, a batched state)."""
    x = _host_state_vector(kite, state)
    known = None if x is None else cached_geometry(kite, options)
    if known is None:
        return None
    buffers, layout = known[1]
    return tuple(np.asarray(a) for a in state_jacobian_program(buffers, x, options=options, layout=layout))


def _tangent_parts(tangents: State) -> tuple:
    """The state tangent's fields in :data:`STATE_VECTOR` order, None for a symbolic zero
    or an empty control tangent (the controls then enter at zero)."""
    parts = []
    for k in ("alpha", "beta", "airspeed", "rho", "rates", "controls"):
        t = getattr(tangents, k)
        parts.append(None if _implicit.is_zero(t) or np.shape(t) == (0,) else t)
    return tuple(parts)


@partial(jax.custom_jvp, nondiff_argnums=(3,))
def _solve_ad(kite: Kite, state: State, gamma0, options: SolverOptions) -> Result:
    """:func:`solve_packed`'s Result, with a derivative rule that, for concrete primals
    (``jax.grad`` or ``jax.jacfwd`` of :func:`solve` called outside ``jit``), takes the
    tangent from the compiled state Jacobian (:data:`state_jacobian_program`, shared with
    :func:`awevsm.stability_derivatives`) instead of compiling the differentiated
    solve: the primal comes back on the host and the tangent is J·dx in one small
    compiled program (:func:`_jacobian_times`), linear in dx, so reverse mode
    transposes it. Otherwise (traced primals, a moving kite) the rule is the plain JVP
    of the solve. Γ's guess has no effect on the root: its tangent is ignored, as in
    the solve's own rule."""
    return unpack(solve_packed(kite, state, options, gamma0))


@jax.jit
def _jacobian_product(J, parts):
    """``(J·t, the status's part)``: the tangent Result less its status, and the
    residual's tangent, t the state tangent from :func:`_tangent_parts` (one compiled
    program, so that eager AD dispatches one operation, and its transpose one). Every
    output depends on t: an output that did not (the status's ``float0`` zeros) would be
    a known value under ``jax.grad``'s partial evaluation, computed by a program of its
    own (:func:`_jacobian_times` adds them outside); so are the zeros of the parts without a
    tangent, NumPy constants here for that reason."""
    n_c = J.shape[1] - 7
    sizes = (1, 1, 1, 1, 3, n_c)
    t = jnp.concatenate(
        [
            np.zeros(n, J.dtype) if p is None else jnp.reshape(p, (n,)).astype(J.dtype)
            for p, n in zip(parts, sizes, strict=True)
        ]
    )
    r = unpack(J @ t)
    return dataclasses.replace(r, status=None), r.status.residual


def _jacobian_times(J, parts) -> Result:
    """The tangent Result J·t (:func:`_jacobian_product`); the status has no tangent
    (``float0`` zeros) but its residual's."""
    r, residual = _jacobian_product(J, parts)
    zero = np.zeros((), dtype=jax.dtypes.float0)
    return dataclasses.replace(r, status=Status(zero, residual, zero, zero))


#: Binds to JAX's eager trace whatever the ambient one (``jax.core.eval_context``).
_eval_context = getattr(jax.core, "eval_context", contextlib.nullcontext)


def _solve_ad_jvp(options, primals, tangents):
    kite, state, gamma0 = primals
    dkite, dstate, _ = tangents
    kite_still = all(
        _implicit.is_zero(t) for t in jax.tree_util.tree_leaves(dkite, is_leaf=_implicit.is_zero)
    )
    concrete = not is_traced(kite, state, gamma0)
    fast = None
    if kite_still and concrete and gamma0 is None:
        # The primals are concrete, but JAX binds by the ambient trace (linearize's under
        # jax.grad): there the Jacobian's program would be partially evaluated, traced
        # and compiled a second time.
        with _eval_context():
            fast = state_jacobian(kite, state, options)
    if fast is not None:
        value, J, _ = fast
        return unpack(value), _jacobian_times(J, _tangent_parts(dstate))
    out = unpack(solve_packed(kite, state, options, gamma0))
    dout = _implicit.jvp_nonzero(
        lambda a: unpack(solve_packed(a[0], a[1], options, gamma0)), (kite, state), (dkite, dstate)
    )
    if dout is None:
        dout = jax.tree_util.tree_map(_zero_tangent, out)
    return out, dout


def _zero_tangent(x):
    x = jnp.asarray(x)
    return (
        jnp.zeros(x.shape, x.dtype)
        if jnp.issubdtype(x.dtype, jnp.floating)
        else np.zeros(x.shape, jax.dtypes.float0)
    )


_solve_ad.defjvp(_solve_ad_jvp, symbolic_zeros=True)


@partial(jax.jit, static_argnames=("options",))
def reference_inverse(kite: Kite, state: State, options: SolverOptions):
    """Inverse of the Γ Jacobian at the solution of one reference point, (N, N).

    :func:`solve_shared` preconditions every point of a batch with it.
    """
    panels, ref, problem, _, _ = prepare_solve(kite, state, options, with_ac=False)
    static = problem_static(kite, options)
    gamma, _ = solve_gamma(static, problem)
    return jnp.linalg.inv(jacobian(static, jax.lax.stop_gradient(gamma), problem))


@partial(jax.jit, static_argnames=("options",))
def solve_shared(kite: Kite, states: State, j_inv, options: SolverOptions, gamma0=None) -> Result:
    """Solve a batch of states (leaves with one leading batch axis) that share one
    vortex system: ``options.wake == "body"``, one kite.

    The induction matrices are built once; the Γ problems of all points are solved
    together by a chord iteration with one shared inverse Jacobian ``j_inv``
    (:func:`reference_inverse`): each step is a few matrix–matrix products over the
    whole batch instead of one LU factorisation per point and step
    (``circulation.chord_solve_batch``). Points whose problem is too far from the
    reference to converge are reported as such in ``status``; :func:`awevsm.sweep`
    re-solves them with :func:`solve`. Values only: differentiate :func:`solve`.
    """
    if options.wake != "body":
        raise InputError("options.wake", options.wake, '"body" (a vortex system shared by the batch)')
    first = jax.tree_util.tree_map(lambda x: x[0], states)
    panels, ref, cp, aic, aic_ac = assemble_induction(kite, first, options)
    static = problem_static(kite, options)
    data = jax.vmap(lambda s: point_data(kite, s, panels, ref, cp))(states)
    problem = GammaProblem(**shared_problem(kite, panels, aic), **data)
    gamma, status = chord_solve_batch(static, problem, j_inv, gamma0)
    return jax.vmap(
        lambda s, pr, g, st: loads_from_gamma(kite, s, options, static, panels, ref, pr, aic_ac, g, st),
        in_axes=(0, GammaProblem.batch_axes(), 0, 0),
    )(states, problem, gamma, status)


def check_inputs(kite, state, options, gamma0=None, concrete: bool = True) -> None:
    """Types always; with ``concrete``, on the host: one operating point (scalar
    angles, speed, density; three rates), ``gamma0`` of shape (N,) and finite, and the
    memory bound (:mod:`awevsm.memory`). Raises :class:`InputError`."""
    if not isinstance(kite, Kite):
        raise InputError(
            "kite", type(kite).__name__, "an awevsm Kite (awevsm.load_kite or awevsm.parse_kite)"
        )
    if not isinstance(state, State):
        raise InputError("state", type(state).__name__, "an awevsm.State (awevsm.State.create)")
    if not isinstance(options, SolverOptions):
        raise InputError("options", type(options).__name__, "an awevsm.SolverOptions")
    if not concrete:
        return
    # Attribute reads, not np.ndim/np.shape: this runs on every solve.
    for name in ("alpha", "beta", "airspeed", "rho"):
        x = getattr(state, name)
        if getattr(x, "ndim", 0) != 0 or isinstance(x, (list, tuple)):
            raise InputError(
                f"state.{name}", np.shape(x),
                "a single operating point, shape () (awevsm.sweep or jax.vmap solve a batch)",
            )  # fmt: skip
    if getattr(state.rates, "shape", None) != (3,):
        raise InputError("state.rates", np.shape(state.rates), "shape (3,): one operating point")
    n = kite.spec.n_panels
    if gamma0 is not None:
        try:
            g = np.asarray(gamma0, dtype=float)
        except (TypeError, ValueError):
            raise InputError("gamma0", type(gamma0).__name__, f"an array of {n} numbers [m²/s]") from None
        if g.shape != (n,):
            raise InputError("gamma0", g.shape, f"shape ({n},): one circulation per panel [m²/s]")
        if not np.all(np.isfinite(g)):
            raise InputError("gamma0", "non-finite values", f"{n} finite circulations [m²/s]")
    check_memory(n, 1)


def solve(kite: Kite, state: State, options: SolverOptions = SolverOptions(), gamma0=None) -> Result:
    """Solve the circulation and loads of ``kite`` at ``state``.

    Pure and jitted (compiled once per kite structure and ``options``), and it works
    under ``jax.vmap``, ``jax.grad`` and ``jax.jacfwd`` with respect to both the kite
    parameters and the state. ``gamma0`` is an optional initial guess (N,) [m²/s]
    (warm start); the default starts from Γ = 0, whose first Newton step is the
    linearised (thin-airfoil) solution.

    Non-convergence is reported in ``result.status``, never raised.

    Called on concrete inputs, outside any transformation, the fields are read-only
    NumPy arrays on the host (views of one buffer: see :func:`pack`); inside ``jit``,
    ``vmap``, ``grad`` or ``jacfwd`` they are traced jax arrays. A concrete kite's
    panels and the state-independent parts of its induction matrices are built once and
    reused by later concrete calls on the same kite and options (:func:`known_geometry`).
    """
    # Under a transformation of the state the one-pass kernel differentiates faster
    # than the cached parts.
    traced = is_traced(state, gamma0)
    check_inputs(kite, state, options, None if traced else gamma0, concrete=not traced)
    n_c = len(kite.spec.control_names)
    if not traced and n_c and np.shape(state.controls) == (0,):
        # Empty controls mean zero (vsm.controls): one program for both, so that they
        # give the same result to the last bit, not two programs' roundings.
        state = dataclasses.replace(state, controls=np.zeros(n_c))
    geometry, flat = (None, None) if traced else (cached_geometry(kite, options) or (None, None))
    if flat is None:
        if traced:
            return _solve_ad(kite, state, gamma0, options)
        return unpack(solve_packed(kite, state, options, gamma0, geometry))
    buffers, layout = flat
    return unpack(solve_program(buffers, state, gamma0, options=options, layout=layout))
