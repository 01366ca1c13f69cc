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

import jax
import jax.numpy as jnp
import numpy as np

from .errors import InputError

__all__ = ["State"]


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
    rates: jax.Array = dataclasses.field(default_factory=lambda: jnp.zeros(3))
    controls: jax.Array = dataclasses.field(default_factory=lambda: jnp.zeros(0))

    @staticmethod
    def create(alpha, beta=0.0, airspeed=1.0, rho=1.225, rates=(0.0, 0.0, 0.0), controls=()):
        """Build a state from Python numbers, checking them (raises :class:`InputError`)."""
        for name, v in (("alpha", alpha), ("beta", beta), ("airspeed", airspeed), ("rho", rho)):
            if not isinstance(v, jax.core.Tracer) and not np.all(np.isfinite(np.asarray(v, float))):
                raise InputError(name, v, "a finite number")
        if not isinstance(airspeed, jax.core.Tracer) and np.any(np.asarray(airspeed) <= 0):
            raise InputError("airspeed", airspeed, "V > 0 m/s")
        if not isinstance(rho, jax.core.Tracer) and np.any(np.asarray(rho) <= 0):
            raise InputError("rho", rho, "ρ > 0 kg/m³")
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
        v = jnp.asarray(v_apparent, dtype=float)
        speed = jnp.sqrt(jnp.sum(v * v))
        beta = jnp.arcsin(-v[1] / speed)
        alpha = jnp.arctan2(v[2], v[0])
        return State.create(alpha, beta, speed, rho, rates, controls)

    @property
    def velocity(self) -> jax.Array:
        """Apparent wind vector V∞ in geometry axes, (3,)."""
        ca, sa = jnp.cos(self.alpha), jnp.sin(self.alpha)
        cb, sb = jnp.cos(self.beta), jnp.sin(self.beta)
        return self.airspeed * jnp.stack([ca * cb, -sb, sa * cb])

    def omega(self, span, chord) -> jax.Array:
        """Rotation vector in geometry axes [rad/s] from the non-dimensional rates."""
        p, q, r = self.rates[0], self.rates[1], self.rates[2]
        two_v = 2 * self.airspeed
        return jnp.stack([-p * two_v / span, q * two_v / chord, -r * two_v / span])
