"""Vortex system: Biot–Savart kernels, horseshoes and the induction matrix.

Every kernel returns the velocity induced per unit circulation (Γ = 1) and is written
for broadcasting: points of shape (M, 1, 3) against filaments of shape (1, N, 3) give
(M, N, 3) with no Python loop.

Core model (smooth, no branches). With ``r1 = P − A``, ``r2 = P − B``, ``r0 = B − A``
and a core radius δ, a straight segment induces

    u = 1/4π · (r1 × r2) / (|r1 × r2|² + δ²|r0|²) · r0 · (r1/|r1| − r2/|r2|),

which is Biot–Savart with the distance h to the filament replaced by √(h² + δ²)
(a Rankine-like core of the Scully/van Garrel kind). A semi-infinite filament from A
along the unit vector d induces

    u = 1/4π · (d × r1) / (|d × r1|² + δ²) · (1 + d · r1/|r1|).

Norms are "safe" (√(x + 10⁻³⁰)), so the velocity and its gradient stay finite, and
zero, on a filament and at zero distance. δ is ``core × chord`` of the horseshoe's panel.

Horseshoe (``filaments=3``): ∞ → A → B → ∞ with legs along the wake direction d.
``filaments=5``: ∞ → A_te → A → B → B_te → ∞, the first/last legs bound to the
trailing edge and the semi-infinite ones leaving from it.
"""

from __future__ import annotations

import jax.numpy as jnp

from .geometry import Panels

__all__ = ["segment", "semi_infinite", "horseshoe", "induction_matrix", "induced_velocity"]

_FOUR_PI = 4.0 * jnp.pi
_EPS2 = 1e-30


def _dot(a, b):
    return jnp.sum(a * b, axis=-1)


def _safe_norm(v):
    return jnp.sqrt(_dot(v, v) + _EPS2)


def segment(P, A, B, delta):
    """Velocity at P per unit Γ of the straight filament A → B with core δ."""
    r1, r2, r0 = P - A, P - B, B - A
    cross = jnp.cross(r1, r2)
    den = _dot(cross, cross) + (delta * delta) * _dot(r0, r0) + _EPS2
    fac = _dot(r0, r1 / _safe_norm(r1)[..., None] - r2 / _safe_norm(r2)[..., None])
    return cross * (fac / (_FOUR_PI * den))[..., None]


def semi_infinite(P, A, d, delta):
    """Velocity at P per unit Γ of the filament from A to infinity along unit d."""
    r1 = P - A
    cross = jnp.cross(d, r1)
    den = _dot(cross, cross) + delta * delta + _EPS2
    fac = 1.0 + _dot(d, r1) / _safe_norm(r1)
    return cross * (fac / (_FOUR_PI * den))[..., None]


def horseshoe(P, A, B, A_te, B_te, d, delta, filaments: int = 5):
    """Velocity at P per unit Γ of the horseshoe(s) A → B (broadcasting)."""
    if filaments == 3:
        return segment(P, A, B, delta) + semi_infinite(P, B, d, delta) - semi_infinite(P, A, d, delta)
    if filaments == 5:
        return (
            segment(P, A, B, delta)
            + segment(P, B, B_te, delta)
            + semi_infinite(P, B_te, d, delta)
            - semi_infinite(P, A_te, d, delta)
            + segment(P, A_te, A, delta)
        )
    raise ValueError(f"filaments must be 3 or 5, got {filaments!r}")


def induction_matrix(points, panels: Panels, wake_dir, core: float, filaments: int = 5):
    """AIC[j, i, :]: velocity at ``points[j]`` per unit Γ on horseshoe i. (M, N, 3)."""
    P = points[:, None, :]
    d = jnp.broadcast_to(wake_dir, (1, panels.n, 3))
    delta = (core * panels.chord)[None, :]
    e = lambda x: x[None, :, :]  # noqa: E731
    return horseshoe(P, e(panels.A), e(panels.B), e(panels.A_te), e(panels.B_te), d, delta, filaments)


def induced_velocity(points, panels: Panels, gamma, wake_dir, core: float, filaments: int = 5):
    """Velocity induced at arbitrary points (M, 3) by circulations ``gamma`` (N,)."""
    aic = induction_matrix(jnp.atleast_2d(points), panels, wake_dir, core, filaments)
    return jnp.einsum("mik,i->mk", aic, gamma)
