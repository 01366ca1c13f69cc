"""The state-independent geometry of concrete kites, built once and reused.

A point-by-point solve would rebuild the same panels and the same wake-independent
parts of its induction matrices at every call; :func:`known_geometry` keeps them in a
small cache keyed on the identity of the kite's spec and parameter arrays.
"""

from __future__ import annotations

import collections
import dataclasses

import jax
import numpy as np

from awevsm import _compile, _flat
from awevsm.vsm.circulation import SolverOptions
from awevsm.vsm.geometry import Kite, build_panels
from awevsm.vsm.induction import fixed_induction, vortex_system

__all__ = ["cached_geometry", "clear_geometry_cache", "known_geometry", "own_buffer"]


def _geometry_impl(kite: Kite, options: SolverOptions):
    panels = build_panels(kite)
    if options.wake == "body":
        return vortex_system(kite, options, panels)
    return panels, fixed_induction(kite, panels, options, panels.control_points(options.model), True)


#: It runs once per kite: it stays quick (``awevsm._compile``).
_geometry = _compile.Program(_geometry_impl, ("options",), quick_only=True, name="awevsm.vsm.geometry")


def _host_geometry(kite: Kite, options: SolverOptions):
    """``(panels, fixed)`` of a concrete kite with the wake along V∞, built in NumPy on
    the host by the same formulas as :func:`_geometry_impl`: run once per kite, a
    compiled program would cost its compilation for each new structure and give
    nothing back. Placed on the device once, as the program's output would be."""
    params = {s.name: {k: np.asarray(v) for k, v in kite.params[s.name].items()} for s in kite.spec.surfaces}
    host = dataclasses.replace(kite, params=params)
    panels = build_panels(host, xp=np)
    fixed = fixed_induction(host, panels, options, panels.control_points(options.model), True, xp=np)
    with jax.core.eval_context():  # a concrete kite inside someone's trace: still concrete arrays
        return jax.device_put((panels, fixed))


#: The state-independent geometry of the concrete kites solved last,
#: ``(id(spec), options, ids of the params' leaves) → (spec, leaves, geometry)``. Spec
#: and leaves are kept, so their ids cannot be reused while cached.
_GEOMETRY_CACHE: collections.OrderedDict = collections.OrderedDict()


_GEOMETRY_CACHE_SIZE = 8


_GEOMETRY_CACHE_BYTES = 256 * 2**20


def known_geometry(kite: Kite, options: SolverOptions):
    """``(panels, fixed)`` of a concrete kite, built once (with ``wake="body"`` its
    whole :class:`VortexSystem`); None for a traced kite.

    A point-by-point solve rebuilds the same geometry at every call: the panels, and
    the parts of the induction matrices that do not depend on the wake direction (the
    bound vortices, the legs to the trailing edge and the point-to-origin vectors of
    the semi-infinite filaments, ``vortex.induction_fixed``), most of the kernel's
    work. They depend only on ``kite.spec``, ``kite.params`` and the options. When
    every leaf of ``params`` is a concrete jax array (immutable), they come from a
    small cache keyed on the identity of the spec and of those arrays, and the solve
    takes them as an input; only the semi-infinite filaments along V∞ are built per
    call. With the wake along body x nothing depends on the state, and the cache holds
    the whole vortex system, Trefftz matrix included (:func:`vortex_system`). A kite
    that is traced (``grad`` or ``vmap`` with respect to its parameters)
    or holds other leaves (NumPy arrays, which can change in place) gets None: its
    geometry is built inside the solve, which gives the same numbers to rounding.
    """
    entry = cached_geometry(kite, options)
    return None if entry is None else entry[0]


def own_buffer(path: str) -> bool:
    """The panel arrays the Newton loop carries (x̂, ẑ, chord) and the output copies
    (the aerodynamic centres) keep their own buffers (``awevsm._flat.pack``): four
    fewer copy kernels per call."""
    return path.endswith((".x_hat", ".z_hat", ".chord", ".ac"))


def cached_geometry(kite: Kite, options: SolverOptions):
    """``(geometry, flat)`` of a concrete kite, or None (:func:`known_geometry`).
    ``flat`` is ``(buffers, layout)``: the kite and its geometry as a few buffers
    (``awevsm._flat``), the arguments of :func:`solve_program`."""
    # The reference values are leaves too: the moments and the rates' scaling use them.
    leaves = jax.tree_util.tree_leaves((kite.params, kite.reference))
    key = (id(kite.spec), options, *map(id, leaves))
    hit = _GEOMETRY_CACHE.get(key)
    if hit is not None:
        _GEOMETRY_CACHE.move_to_end(key)
        return hit[2]
    if not all(isinstance(x, jax.Array) and not isinstance(x, jax.core.Tracer) for x in leaves):
        return None
    geometry = _geometry(kite, options=options) if options.wake == "body" else _host_geometry(kite, options)
    arrays = jax.tree_util.tree_leaves(geometry)
    if any(isinstance(x, jax.core.Tracer) for x in arrays):
        return None  # a concrete kite inside someone's jit: the arrays belong to that trace
    flat = _flat.pack((kite, geometry), alone=own_buffer)
    entry = (geometry, flat)
    nbytes = sum(x.nbytes for x in arrays) + (0 if flat is None else sum(b.nbytes for b in flat[0]))
    _GEOMETRY_CACHE[key] = (kite.spec, leaves, entry, nbytes)
    while len(_GEOMETRY_CACHE) > 1 and (
        len(_GEOMETRY_CACHE) > _GEOMETRY_CACHE_SIZE
        or sum(v[3] for v in _GEOMETRY_CACHE.values()) > _GEOMETRY_CACHE_BYTES
    ):
        _GEOMETRY_CACHE.popitem(last=False)
    return entry


def clear_geometry_cache() -> None:
    """Forget every cached geometry (:func:`known_geometry`)."""
    _GEOMETRY_CACHE.clear()
