"""The flight state seen by the kite: apparent wind, air density, body rates.

Conventions (AVL): the apparent wind in geometry axes is
``V∞ = V (cos α cos β, −sin β, sin α cos β)``; positive β is wind from the right.
Rates are non-dimensional body rates ``p̂ = p b/2V``, ``q̂ = q c/2V``, ``r̂ = r b/2V`` with
p, q, r about the standard body axes (x forward, y right, z down): positive p rolls the
right wing down, positive q pitches nose up, positive r yaws nose right. A point at r
then sees the local wind ``V∞ − ω × (r − r_ref)`` with ω = (−p, q, −r) in geometry axes.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from awevsm._math import cross3
from awevsm._tracing import is_traced
from awevsm.checks import RANGES
from awevsm.errors import InputError

__all__ = ["State", "local_wind"]


def _read_only(x: np.ndarray) -> np.ndarray:
    x.flags.writeable = False
    return x


# Read-only, so one instance can be every default State's leaf.
_ZEROS3, _ZEROS0 = _read_only(np.zeros(3)), _read_only(np.zeros(0))


def _host_leaf(name: str, value, expected: str = "a finite number") -> np.ndarray | np.float64:
    """``value`` checked finite, as a ``np.float64`` scalar (immutable; a compiled call
    takes one faster than a 0-d array) or a read-only float64 array of its own (a copy:
    a caller's array is never made read-only)."""
    if type(value) is float or type(value) is int:  # the common case, without NumPy's reductions
        if not math.isfinite(value):
            raise InputError(name, value, expected)
        return np.float64(value)
    if type(value) is tuple and len(value) == 3 and value == (0.0, 0.0, 0.0):
        return _ZEROS3  # the default rates
    if type(value) is tuple and not value:
        return _ZEROS0  # the default controls
    try:
        x = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(name, value, expected) from None
    if not np.all(np.isfinite(x)):
        raise InputError(name, value if x.ndim == 0 else x.tolist(), expected)
    return x[()] if x.ndim == 0 else _read_only(x)


def _in_range(name: str, x, given) -> None:
    """``x`` (finite, host) within ``checks.RANGES["state"][name]``."""
    rng = RANGES["state"][name]
    if (x < rng.lo).any() or (x > rng.hi).any():
        sym = "V" if name == "airspeed" else "ρ"
        raise InputError(name, given, f"{sym} in {rng.text(False)}")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class State:
    """Operating point. All fields are arrays (pytree leaves), so states can be
    batched with ``vmap`` and differentiated.

    Attributes:
        alpha: angle of attack [rad].
        beta: sideslip angle [rad].
        airspeed: apparent wind speed V [m/s], > 0.
        rho: air density [kg/m³], > 0.
        rates: (3,) non-dimensional body rates (p̂, q̂, r̂).
        controls: (n_controls,) control inputs, in the kite's control order
            (``kite.controls``): a ΔC_L for ``model = "delta_cl"`` controls, a flap
            deflection [rad] for ``model = "polar"`` ones. Empty means all zero.
            Signs: ``docs/conventions.md``, "Controls".
    """

    alpha: jax.Array
    beta: jax.Array = 0.0
    airspeed: jax.Array = 1.0
    rho: jax.Array = 1.225
    rates: jax.Array = dataclasses.field(default_factory=lambda: _ZEROS3)
    controls: jax.Array = dataclasses.field(default_factory=lambda: _ZEROS0)

    @staticmethod
    def create(alpha, beta=0.0, airspeed=1.0, rho=1.225, rates=(0.0, 0.0, 0.0), controls=()):
        """Build a state from Python numbers, checking them (raises :class:`InputError`).

        Concrete inputs give NumPy leaves (``np.float64`` scalars, read-only float64
        arrays), made and checked on the host; ``jnp.asarray`` would dispatch a small
        XLA program per leaf, more than a solve costs. Traced inputs (inside ``jit``,
        ``vmap``, ``grad``) give traced leaves.
        """
        values = (alpha, beta, airspeed, rho, rates, controls)
        if is_traced(values):
            return State._create_traced(*values)
        a, b, v, r = (
            _host_leaf(n, x) for n, x in zip(("alpha", "beta", "airspeed", "rho"), values[:4], strict=True)
        )
        _in_range("airspeed", v, airspeed)
        _in_range("rho", r, rho)
        rates = _host_leaf("rates", rates, "finite numbers")
        if rates.shape[-1:] != (3,):
            raise InputError("rates", rates.tolist(), "three values p̂, q̂, r̂")
        controls = _host_leaf("controls", controls, "finite numbers")
        if controls.ndim < 1:
            raise InputError("controls", controls.tolist(), "a sequence, one value per control")
        return State(a, b, v, r, rates, controls)

    @staticmethod
    def _create_traced(alpha, beta, airspeed, rho, rates, controls):
        for name, v in (("alpha", alpha), ("beta", beta), ("airspeed", airspeed), ("rho", rho)):
            if not isinstance(v, jax.core.Tracer) and not np.all(np.isfinite(np.asarray(v, float))):
                raise InputError(name, v, "a finite number")
        if not isinstance(airspeed, jax.core.Tracer):
            _in_range("airspeed", np.asarray(airspeed, float), airspeed)
        if not isinstance(rho, jax.core.Tracer):
            _in_range("rho", np.asarray(rho, float), rho)
        rates = jnp.asarray(rates, dtype=float)
        if rates.shape[-1:] != (3,):
            raise InputError("rates", rates.tolist(), "three values p̂, q̂, r̂")
        if not isinstance(rates, jax.core.Tracer) and not np.all(np.isfinite(np.asarray(rates))):
            raise InputError("rates", np.asarray(rates).tolist(), "finite numbers")
        controls = jnp.asarray(controls, dtype=float)
        if controls.ndim < 1:
            raise InputError("controls", np.asarray(controls).tolist(), "a sequence, one value per control")
        if not isinstance(controls, jax.core.Tracer) and not np.all(np.isfinite(np.asarray(controls))):
            raise InputError("controls", np.asarray(controls).tolist(), "finite numbers")
        f = lambda x: jnp.asarray(x, dtype=float)  # noqa: E731
        return State(f(alpha), f(beta), f(airspeed), f(rho), rates, controls)

    @staticmethod
    def from_velocity(v_apparent, rho=1.225, rates=(0.0, 0.0, 0.0), controls=()):
        """State from the apparent-wind vector in geometry axes [m/s].

        For the thesis' elliptic-wing case (kite airspeed 45 m/s along the flight path,
        a vertical wind w) the vector is ``(45, 0, |w|)``.
        """
        # NumPy for concrete input, as in create: eager jnp would dispatch per operation.
        xp = jnp if is_traced(v_apparent) else np
        v = xp.asarray(v_apparent, dtype=float)
        if v.shape != (3,):
            raise InputError("v_apparent", np.shape(v), "three components (x, y, z) in m/s")
        speed = xp.sqrt(xp.sum(v * v))
        if xp is np and not (np.isfinite(speed) and speed > 0):
            raise InputError("v_apparent", v.tolist(), "a finite, non-zero velocity [m/s]")
        beta = xp.arcsin(-v[1] / speed)
        alpha = xp.arctan2(v[2], v[0])
        return State.create(alpha, beta, speed, rho, rates, controls)

    @property
    def velocity(self) -> jax.Array:
        """Apparent wind vector V∞ in geometry axes, (3,)."""
        ca, sa = jnp.cos(self.alpha), jnp.sin(self.alpha)
        cb, sb = jnp.cos(self.beta), jnp.sin(self.beta)
        return self.airspeed * jnp.stack([ca * cb, -sb, sa * cb])

    def omega(self, span, chord) -> jax.Array:
        """Rotation vector in geometry axes [rad/s] from the non-dimensional rates."""
        # (−p·2V)/b as (p·2V)/(−b): the same rounding, and three products in one.
        return self.rates * (2 * self.airspeed) / jnp.stack([-span, chord, -span])


def local_wind(points, state: State, ref, omega=None, velocity=None):
    """The local relative wind (M, 3) at points (M, 3) [m]: V∞ − ω × (r − r_ref), with
    ω the body rates scaled by the reference span and chord (:meth:`State.omega`).
    ``omega``, ``velocity``: ω and V∞ where the caller has them (each costs a few
    operations more in every derivative program that computes it again)."""
    omega = state.omega(ref["span"], ref["chord"]) if omega is None else omega
    velocity = state.velocity if velocity is None else velocity
    return velocity[None, :] - cross3(omega[None, :], points - ref["point"][None, :])
