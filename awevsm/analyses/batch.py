"""Batches of flight states: grids of operating points and their common batch shape.

A batch is a :class:`~awevsm.vsm.state.State` whose leaves carry leading batch axes
(scalars ``shape``, rates ``shape + (3,)``, controls ``shape + (n_c,)``).
:func:`grid` builds the outer product of 1-D lists; :func:`awevsm.sweep` solves it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from awevsm.errors import InputError
from awevsm.vsm.geometry import Kite
from awevsm.vsm.state import State

__all__ = ["batch_shape", "broadcast_states", "grid"]

_SCALARS = ("alpha", "beta", "airspeed", "rho")


def batch_shape(states: State) -> tuple[int, ...]:
    """The common batch shape of ``states``' leaves (scalars (...), rates (..., 3),
    controls (..., n_c)). Raises :class:`InputError` when they do not broadcast."""
    shapes = [np.shape(getattr(states, f)) for f in _SCALARS]
    rates, controls = np.shape(states.rates), np.shape(states.controls)
    if len(rates) < 1 or rates[-1] != 3:
        raise InputError("rates", rates, "shape (..., 3): p̂, q̂, r̂ per point")
    if len(controls) < 1:
        raise InputError("controls", controls, "shape (..., n_controls)")
    try:
        return tuple(np.broadcast_shapes(*shapes, rates[:-1], controls[:-1]))
    except ValueError:
        named = dict(zip(_SCALARS, shapes, strict=True), rates=rates, controls=controls)
        raise InputError("states", named, "leaves whose batch axes broadcast together") from None


def broadcast_states(states: State, shape: Sequence[int] | None = None) -> State:
    """``states`` with every leaf broadcast to the batch ``shape`` (default: their common
    batch shape), as NumPy float64 arrays: scalars ``shape``, rates ``shape + (3,)``,
    controls ``shape + (n_c,)``."""
    shape = batch_shape(states) if shape is None else tuple(shape)
    out = {f: np.broadcast_to(np.asarray(getattr(states, f), float), shape) for f in _SCALARS}
    rates = np.asarray(states.rates, float)
    controls = np.asarray(states.controls, float)
    out["rates"] = np.broadcast_to(rates, shape + rates.shape[-1:])
    out["controls"] = np.broadcast_to(controls, shape + controls.shape[-1:])
    return State(**out)


def _axis(name: str, value, positive: bool = False) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.ndim > 1 or v.size == 0:
        raise InputError(name, v.tolist(), "a number or a non-empty 1-D list")
    if not np.all(np.isfinite(v)):
        raise InputError(name, v.tolist(), "finite numbers")
    if positive and np.any(v <= 0):
        raise InputError(name, v.tolist(), "values > 0")
    return v


def grid(
    kite: Kite | None = None,
    *,
    alpha=0.0,
    beta=0.0,
    airspeed=1.0,
    rho=1.225,
    p=0.0,
    q=0.0,
    r=0.0,
    controls=None,
) -> State:
    """The outer product of 1-D lists as a batched :class:`State` (SI, radians).

    Each argument is a number (held fixed) or a 1-D list (a grid axis). The batch axes
    follow the argument order ``alpha, beta, airspeed, rho, p, q, r``, then the
    controls in the kite's order; fixed values add no axis. ``p, q, r`` are the
    non-dimensional rates. ``controls`` is ``None`` (all zero), a vector with one value
    per control, or a dict ``{name: number or list}`` (needs ``kite``; unnamed
    controls are zero).

    Example: ``grid(alpha=np.deg2rad([0, 2, 4]), beta=np.deg2rad([-5, 0, 5]),
    airspeed=20.0)`` has batch shape (3, 3), α along the first axis.
    """
    values = {
        "alpha": _axis("alpha", alpha),
        "beta": _axis("beta", beta),
        "airspeed": _axis("airspeed", airspeed, positive=True),
        "rho": _axis("rho", rho, positive=True),
        "p": _axis("p", p),
        "q": _axis("q", q),
        "r": _axis("r", r),
    }
    if controls is None:
        ctl = []
    elif isinstance(controls, Mapping):
        if kite is None:
            raise InputError("controls", dict(controls), "a vector, or a dict together with the kite")
        unknown = [k for k in controls if k not in kite.controls]
        if unknown:
            raise InputError(
                f"controls[{unknown[0]!r}]", controls[unknown[0]], f"one of {list(kite.controls)}"
            )
        ctl = [_axis(f"controls[{n!r}]", controls.get(n, 0.0)) for n in kite.controls]
    else:
        vec = np.asarray(controls, float)
        if vec.ndim != 1 or not np.all(np.isfinite(vec)):
            raise InputError("controls", vec.tolist(), "one finite value per control, or a dict of lists")
        ctl = [np.asarray(x) for x in vec]
    if kite is not None and ctl and len(ctl) != len(kite.controls):
        raise InputError(
            "controls", len(ctl), f"{len(kite.controls)} values in the order {list(kite.controls)}"
        )
    all_vals = list(values.values()) + ctl
    axes = [v for v in all_vals if v.ndim == 1]
    mesh = np.meshgrid(*axes, indexing="ij") if axes else []
    it = iter(mesh)
    full = [next(it) if v.ndim == 1 else v for v in all_vals]
    shape = tuple(len(a) for a in axes)
    full = [np.broadcast_to(v, shape) for v in full]
    a, b, v, rh, pp, qq, rr = full[:7]
    ctl_full = full[7:]
    rates = np.stack([pp, qq, rr], axis=-1)
    ctl_arr = np.stack(ctl_full, axis=-1) if ctl_full else np.zeros(shape + (0,))
    return State(alpha=a, beta=b, airspeed=v, rho=rh, rates=rates, controls=ctl_arr)
