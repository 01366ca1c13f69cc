"""Batched sweeps: many states and kite designs in one call, in chunks, on all devices.

:func:`sweep` solves a whole batch of operating points with ``jax.vmap`` over
:func:`awevsm.solve`. The batch is a :class:`~awevsm.vsm.state.State` whose leaves carry
leading batch axes (any of α, β, V, ρ, rates, controls may vary; the others are
broadcast), optionally with kite parameters that vary too (design sweeps,
``params={"wing.span": spans}``, applied with :meth:`Kite.replace` inside the vmapped
function). :func:`grid` builds the outer product of 1-D lists.

* **Chunks.** The flattened batch runs in chunks of ``chunk`` points; the last chunk is
  padded (with copies of its last point) so that one compiled program serves the whole
  sweep and memory stays bounded by the chunk, not by the batch.
* **Devices.** Each chunk is split over the devices along a 1-D mesh
  (``jax.sharding.Mesh(devices, ("batch",))``, ``NamedSharding(mesh, P("batch"))``); the
  kite is replicated. With several processes (``jax.distributed.initialize``) the mesh
  spans the devices of all of them; see ``docs/scale.md``. A point's result does not
  depend on how the batch was chunked or sharded.
* **Continuation.** ``warm_start=True`` solves the batch slice by slice along its first
  axis (put α first, as :func:`grid` does), each slice starting from the previous
  slice's converged Γ, point by point; a point that fails from the warm start is
  retried from Γ = 0 (a jump to another branch, as in
  :func:`awevsm.analyses.continuation.sweep_alpha`), and the better of the two is kept.

The library never prints: pass ``progress`` (a callable taking the number of points
just finished) to drive a progress bar. Non-convergence is reported per point in
``result.status``, never raised.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable, Mapping
from functools import partial

import jax
import numpy as np

from awevsm import _compile
from awevsm.analyses.batch import batch_shape, broadcast_states, grid
from awevsm.checks import check_param, param_group
from awevsm.errors import InputError
from awevsm.memory import max_batch
from awevsm.vsm.circulation import SolverOptions
from awevsm.vsm.geometry import Kite
from awevsm.vsm.result import Result
from awevsm.vsm.solve import reference_inverse, solve, solve_jitted, solve_shared
from awevsm.vsm.state import State

__all__ = [
    "sweep",
    "solve_batch",
    "sweep_program",
    "grid",
    "broadcast_states",
    "batch_shape",
    "resolve_devices",
    "DISTRIBUTIONS",
    "METHODS",
]

#: Result fields with one value per panel (dropped with ``distributions=False``).
DISTRIBUTIONS = ("gamma", "alpha_eff", "cl", "ac")
_REF_SHAPES = {"area": (), "span": (), "chord": (), "point": (3,)}


# ----------------------------------------------------------------------- devices


def resolve_devices(devices=None) -> list:
    """The devices a sweep runs on: ``None`` all devices (of all processes when
    ``jax.distributed`` is initialised), an int N the first N, or a list of devices."""
    avail = jax.devices()
    if devices is None:
        return list(avail)
    if isinstance(devices, (int, np.integer)) and not isinstance(devices, bool):
        if not 1 <= int(devices) <= len(avail):
            raise InputError("devices", devices, f"an integer in [1, {len(avail)}] (devices available)")
        return list(avail[: int(devices)])
    devs = list(devices)
    if not devs or not all(isinstance(d, jax.Device) for d in devs):
        raise InputError("devices", devices, "None, a device count or a list of jax devices")
    return devs


def _effective_options(options: SolverOptions, devs: list) -> SolverOptions:
    """On several CPU devices the batched LAPACK LU can deadlock: use ``"gauss"``."""
    if len(devs) > 1 and options.linear_solve == "lu" and any(d.platform == "cpu" for d in devs):
        return dataclasses.replace(options, linear_solve="gauss")
    return options


# ----------------------------------------------------------------------- solving


def solve_batch(kite: Kite, states: State, params: dict, gamma0, options: SolverOptions) -> Result:
    """``jax.vmap`` of :func:`~awevsm.vsm.solve.solve_jitted` over a flat batch of
    ``states`` (one leading axis), kite parameters ``params`` (``{"surface.param":
    (B, …)}``, applied with :meth:`Kite.replace`) and guesses ``gamma0`` (B, N) or None."""

    def one(state, p, g0):
        return solve_jitted(kite.replace(**p) if p else kite, state, options, g0)

    return jax.vmap(one)(states, params, gamma0)


#: The program of one chunk of a concrete sweep, in tiers (``awevsm._compile``).
sweep_program = _compile.Program(solve_batch, ("options",), name="awevsm.sweep")

#: Batches of at most this many points on one device are solved point by point with
#: :func:`awevsm.solve`'s program instead of a batched one: compiling the batched
#: program costs as much as solving some thousand points one by one, and the
#: single-point program is usually compiled already (benchmarks/bench_first_call.py).
LOOP_POINTS = 256


@partial(jax.jit, static_argnames=("options", "mesh"))
def _solve_chunk_sharded(kite, states, params, gamma0, options: SolverOptions, mesh) -> Result:
    """Each device runs exactly the single-device program on its share of the chunk
    (``shard_map``), so a point's result does not depend on the device count."""
    from jax.sharding import PartitionSpec as P

    body = partial(solve_batch, options=options)
    return jax.shard_map(
        body,
        mesh=mesh,
        in_specs=(P(), P("batch"), P("batch"), P("batch")),
        out_specs=P("batch"),
        check_vma=False,
    )(kite, states, params, gamma0)


@partial(jax.jit, static_argnames=("options", "mesh"))
def _chord_chunk_sharded(kite, states, gamma0, j_inv, options: SolverOptions, mesh) -> Result:
    """:func:`awevsm.vsm.solve.solve_shared` on each device's share of the chunk."""
    from jax.sharding import PartitionSpec as P

    def body(k, s, g, m):
        return solve_shared(k, s, m, options, g)

    return jax.shard_map(
        body,
        mesh=mesh,
        in_specs=(P(), P("batch"), P("batch"), P()),
        out_specs=P("batch"),
        check_vma=False,
    )(kite, states, gamma0, j_inv)


#: Ways :func:`sweep` solves the Γ problems of a batch.
METHODS = ("auto", "newton", "chord")


def _resolve_method(method: str, options: SolverOptions, params: Mapping) -> str:
    if method not in METHODS:
        raise InputError("method", method, " or ".join(f'"{m}"' for m in METHODS))
    shared = options.wake == "body" and not params
    if method == "chord" and not shared:
        why = "a design sweep (params)" if params else f'wake "{options.wake}"'
        raise InputError(
            "method", "chord", f'"newton" or "auto" for {why}: the chord iteration needs one vortex '
            'system for the whole batch (wake="body", no params)',
        )  # fmt: skip
    if method == "auto":
        return "chord" if shared else "newton"
    return method


def _param_shape(kite: Kite, key: str) -> tuple[int, ...]:
    surf, _, p = key.partition(".")
    if surf == "reference":
        if p in kite.reference:
            return tuple(np.shape(kite.reference[p]))
        if p in _REF_SHAPES:
            return _REF_SHAPES[p]
        raise InputError(f"params[{key!r}]", key, f"reference.{{{', '.join(_REF_SHAPES)}}}")
    if surf not in kite.params or p not in kite.params[surf]:
        known = [f"{s}.{q}" for s, d in kite.params.items() for q in d]
        raise InputError(f"params[{key!r}]", key, f"one of {known} or reference.*")
    return tuple(np.shape(kite.params[surf][p]))


class _Runner:
    """Runs flat inputs (leading axis n) through the compiled chunk, padded, sharded."""

    def __init__(self, kite, options, chunk, devs, progress, j_inv=None):
        self.options = _effective_options(options, devs)
        self.j_inv = j_inv  # chord iteration when given; Newton otherwise
        self.devs = devs
        nd = len(devs)
        # At least 2 points per device: XLA compiles a batch of one differently (the
        # batch axis is dropped), which changes results in the last bits.
        self.chunk = max(2, int(math.ceil(chunk / nd))) * nd
        self.progress = progress
        self.multi = nd > 1 or jax.process_count() > 1
        if self.multi:
            from jax.sharding import Mesh, NamedSharding
            from jax.sharding import PartitionSpec as P

            mesh = Mesh(np.array(devs), ("batch",))
            self.mesh = mesh
            self.batch_sharding = NamedSharding(mesh, P("batch"))
            replicated = NamedSharding(mesh, P())
            self.kite = jax.tree_util.tree_map(lambda x: _global(np.asarray(x), replicated), kite)
        else:
            self.kite = jax.device_put(kite, devs[0])

    def _put(self, tree):
        if self.multi:
            return jax.tree_util.tree_map(lambda x: _global(x, self.batch_sharding), tree)
        return jax.device_put(tree, self.devs[0])

    def _get(self, tree):
        if jax.process_count() > 1:
            from jax.experimental import multihost_utils

            return jax.tree_util.tree_map(
                lambda x: np.asarray(multihost_utils.process_allgather(x, tiled=True)), tree
            )
        return jax.device_get(tree)

    def chunk_for(self, n: int) -> int:
        """Points per compiled call for a batch of n: the chunk, or n rounded up to the
        device count when smaller."""
        nd = len(self.devs)
        return min(self.chunk, max(2, int(math.ceil(n / nd))) * nd)

    def run(
        self, flat: dict, keep: Callable[[Result], Result], c: int | None = None, report: bool = True
    ) -> Result:
        """``flat`` = dict(states=State, params=dict, gamma0=array|None), leaves (n, ...);
        ``report``: call the progress callback (not for the continuation's retries).

        With the chord iteration, the points it does not converge are solved again with
        Newton from the same start (one more compiled program, built only if needed).
        """
        n = flat["states"].alpha.shape[0]
        c = self.chunk_for(n) if c is None else c
        if self.j_inv is None and not self.multi and n <= LOOP_POINTS:
            return self._loop(flat, keep, report, c)
        parts = []
        for lo in range(0, n, c):
            m = min(c, n - lo)
            take = np.minimum(np.arange(lo, lo + c), lo + m - 1)  # pad with the last point
            piece = jax.tree_util.tree_map(lambda x, take=take: np.ascontiguousarray(x[take]), flat)
            piece = self._put(piece)
            if self.j_inv is not None:
                if self.multi:
                    out = _chord_chunk_sharded(
                        self.kite, piece["states"], piece["gamma0"], self.j_inv, self.options, self.mesh
                    )
                else:
                    out = solve_shared(self.kite, piece["states"], self.j_inv, self.options, piece["gamma0"])
            elif self.multi:
                out = _solve_chunk_sharded(
                    self.kite, piece["states"], piece["params"], piece["gamma0"], self.options, self.mesh
                )
            else:
                out = sweep_program(
                    self.kite, piece["states"], piece["params"], piece["gamma0"], options=self.options
                )
            out = self._get(keep(out))
            parts.append(jax.tree_util.tree_map(lambda x, m=m: np.asarray(x)[:m], out))
            if report and self.progress is not None:
                self.progress(m)
        out = (
            parts[0]
            if len(parts) == 1
            else jax.tree_util.tree_map(lambda *x: np.concatenate(x, axis=0), *parts)
        )
        if self.j_inv is not None:
            bad = np.flatnonzero(~np.asarray(out.status.converged))
            if bad.size:
                again = self._newton().run(_pick(flat, bad), keep, c, report=False)
                out = _put_at(jax.tree_util.tree_map(np.array, out), bad, again)
        return out

    def _loop(self, flat: dict, keep: Callable[[Result], Result], report: bool, c: int) -> Result:
        """The points of ``flat`` one by one through :func:`awevsm.solve` (its compiled
        program and geometry cache); the same result as the batched program. Progress
        is reported every ``c`` points, as the batched path does per chunk."""
        n = flat["states"].alpha.shape[0]
        params = jax.tree_util.tree_map(
            jax.numpy.asarray, flat["params"]
        )  # concrete jax leaves: cached geometry
        out = []
        for i in range(n):
            state = _pick(flat["states"], i)
            kite = self.kite.replace(**_pick(params, i)) if params else self.kite
            g0 = None if flat["gamma0"] is None else flat["gamma0"][i]
            g0 = None if g0 is not None and not np.any(g0) else g0  # Γ = 0 is the cold start
            r = keep(solve(kite, state, self.options, g0))
            out.append(jax.tree_util.tree_map(np.asarray, r))
            if report and self.progress is not None and ((i + 1) % c == 0 or i + 1 == n):
                self.progress((i + 1) % c or c)
        return jax.tree_util.tree_map(lambda *x: np.stack(x), *out)

    def _newton(self) -> _Runner:
        twin = copy.copy(self)
        twin.j_inv = None
        return twin


def _global(x: np.ndarray, sharding):
    """A global jax.Array with this (full, host-side) value; works across processes."""
    x = np.asarray(x)
    return jax.make_array_from_callback(x.shape, sharding, lambda idx: x[idx])


def _pick(tree, idx):
    return jax.tree_util.tree_map(lambda x: x[idx], tree)


def _put_at(dst, idx, src):
    def f(d, s):
        d[idx] = s
        return d

    return jax.tree_util.tree_map(f, dst, src)


def sweep(
    kite: Kite,
    states: State,
    options: SolverOptions = SolverOptions(),
    *,
    params: Mapping[str, object] | None = None,
    chunk: int = 256,
    devices=None,
    warm_start: bool = False,
    gamma0=None,
    distributions: bool = True,
    progress: Callable[[int], None] | None = None,
    method: str = "auto",
) -> Result:
    """Solve ``kite`` at every point of a batch. Returns a :class:`Result` of NumPy arrays
    with the batch shape in front (``r.CL.shape == batch``, ``r.gamma.shape == batch + (N,)``).

    Args:
        kite: the kite (one structure; its parameters may vary through ``params``).
        states: a :class:`State` whose leaves have leading batch axes (e.g. from
            :func:`grid`); leaves broadcast together (:func:`broadcast_states`).
        options: solver options. On several CPU devices ``linear_solve="lu"`` is
            replaced by ``"gauss"`` (the LAPACK LU deadlocks there, docs/scale.md).
        params: optional design sweep ``{"surface.param": values}`` in SI/radians
            (keys as :meth:`Kite.replace`); each value is the parameter's own shape
            with batch axes in front, broadcast against the states' batch.
        chunk: points per compiled call (bounds memory); rounded up to a multiple of
            the device count, at least 2 per device (a batch of one compiles to a
            different program whose results differ in the last bits). The last chunk
            is padded, so one program serves all.
        devices: ``None`` (all devices), a count, or a list of devices; the batch of
            each chunk is split over them.
        warm_start: continuation along the first batch axis (see the module docs).
        gamma0: optional initial Γ, (N,) or batch + (N,); with ``warm_start`` the
            start of the first slice.
        distributions: keep the per-panel fields (``gamma``, ``alpha_eff``, ``cl``,
            ``ac``); ``False`` sets them to None and saves host memory on big sweeps.
        progress: called with the number of points finished after every chunk.
        method: how the Γ problems are solved. ``"newton"``: each point by
            :func:`awevsm.solve` (damped Newton, one LU factorisation per point and
            step). ``"chord"``: all points on one vortex system (``wake="body"``, no
            ``params``) by a chord iteration with one inverse Jacobian, that of the
            batch's median state (:func:`awevsm.vsm.solve.solve_shared`), about ten times
            faster on CPU; the points it does not converge (far past stall) are solved
            again by Newton. ``"auto"`` (default): ``"chord"`` where it applies.

    The result is the same, point by point, for any ``chunk`` and ``devices`` and equals
    a loop over :func:`awevsm.solve` (tests/test_sweep.py; docs/scale.md says to which
    bit). The chord iteration stops at a scaled residual of ``tol``/100 where Newton
    overshoots to rounding, so with it Γ agrees with :func:`awevsm.solve` to about
    1e-12 relative and the coefficients to about 1e-13. ``sweep`` runs a host loop over chunks: it is not itself traceable; use
    ``jax.vmap(awevsm.solve)`` inside differentiated code.
    """
    if not isinstance(kite, Kite):
        raise InputError("kite", type(kite).__name__, "an awevsm Kite (awevsm.load_kite)")
    if not isinstance(options, SolverOptions):
        raise InputError("options", type(options).__name__, "an awevsm.SolverOptions")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise InputError("chunk", chunk, "an integer ≥ 1")
    devs = resolve_devices(devices)
    n_panels = kite.spec.n_panels
    chunk = max_batch(n_panels, chunk)  # smaller chunks where the memory bound asks

    shapes = [batch_shape(states)]
    pvals: dict[str, np.ndarray] = {}
    pshapes: dict[str, tuple[int, ...]] = {}
    for key, value in (params or {}).items():
        ps = _param_shape(kite, key)
        v = np.asarray(value, dtype=float)
        if v.ndim < len(ps) or (ps and v.shape[v.ndim - len(ps) :] != ps):
            raise InputError(f"params[{key!r}]", v.shape, f"shape batch + {ps}")
        if not np.all(np.isfinite(v)):
            raise InputError(f"params[{key!r}]", "non-finite values", "finite numbers")
        surf, _, p = key.partition(".")
        group = param_group(kite, surf)
        check_param(f"params[{key!r}]", group, p, v, shape=ps, batched=True)
        pvals[key], pshapes[key] = v, ps
        shapes.append(v.shape[: v.ndim - len(ps)])
    g0 = None
    if gamma0 is not None:
        g0 = np.asarray(gamma0, dtype=float)
        if g0.ndim < 1 or g0.shape[-1] != n_panels:
            raise InputError("gamma0", g0.shape, f"shape (..., {n_panels})")
        shapes.append(g0.shape[:-1])
    try:
        shape = tuple(np.broadcast_shapes(*shapes))
    except ValueError:
        raise InputError(
            "params", [tuple(s) for s in shapes], "batch shapes that broadcast together"
        ) from None
    n = math.prod(shape)
    if n == 0:
        raise InputError("states", shape, "a non-empty batch")
    if warm_start and not shape:
        raise InputError("warm_start", True, "a batch with at least one axis to continue along")

    st = broadcast_states(states, shape)
    flat_states = jax.tree_util.tree_map(lambda x: x.reshape((n,) + x.shape[len(shape) :]), st)
    flat_params = {
        k: np.broadcast_to(v, shape + pshapes[k]).reshape((n,) + pshapes[k]) for k, v in pvals.items()
    }
    flat_g0 = None if g0 is None else np.broadcast_to(g0, shape + (n_panels,)).reshape(n, n_panels)

    j_inv = None
    if _resolve_method(method, options, pvals) == "chord":
        # The reference: the batch's median state, field by field (of a grid, its centre).
        ref = jax.tree_util.tree_map(lambda x: jax.numpy.asarray(np.median(x, axis=0)), flat_states)
        j_inv = np.asarray(reference_inverse(kite, ref, _effective_options(options, devs)))
    runner = _Runner(kite, options, chunk, devs, progress, j_inv)

    def keep(r: Result) -> Result:
        if distributions:
            return r
        return dataclasses.replace(r, **{k: None for k in DISTRIBUTIONS if k != "gamma"})

    def finish(r: Result) -> Result:
        if not distributions:
            r = dataclasses.replace(r, gamma=None)
        return jax.tree_util.tree_map(lambda x: x.reshape(shape + x.shape[1:]), r)

    flat = dict(states=flat_states, params=flat_params, gamma0=flat_g0)
    if not warm_start:
        return finish(runner.run(flat, keep))

    # Continuation along axis 0: slice i is the contiguous block [i m, (i + 1) m).
    m = n // shape[0]
    c = runner.chunk_for(m)  # one compiled shape for the slices and the retries
    g_prev = np.zeros((m, n_panels)) if flat_g0 is None else flat_g0[:m].copy()
    parts = []
    for i in range(shape[0]):
        block = slice(i * m, (i + 1) * m)
        sub = dict(states=_pick(flat_states, block), params=_pick(flat_params, block), gamma0=g_prev)
        r = runner.run(sub, keep, c)
        warm = i > 0 or flat_g0 is not None  # the first slice starts cold unless gamma0
        bad = np.flatnonzero(~np.asarray(r.status.converged)) if warm else np.array([], int)
        if bad.size:
            retry = dict(
                states=_pick(sub["states"], bad), params=_pick(sub["params"], bad), gamma0=np.zeros((bad.size, n_panels))
            )  # fmt: skip
            cold = runner.run(retry, keep, c, report=False)
            res_w = np.nan_to_num(np.asarray(r.status.residual)[bad], nan=np.inf)
            res_c = np.nan_to_num(np.asarray(cold.status.residual), nan=np.inf)
            use = np.asarray(cold.status.converged) | (res_c < res_w)
            if use.any():
                r = _put_at(jax.tree_util.tree_map(np.array, r), bad[use], _pick(cold, np.flatnonzero(use)))
        conv = np.asarray(r.status.converged)
        g_prev = np.where(conv[:, None], np.asarray(r.gamma), g_prev)
        parts.append(r)
    out = jax.tree_util.tree_map(lambda *x: np.concatenate(x, axis=0), *parts)
    return finish(out)
