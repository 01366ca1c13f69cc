"""Control surfaces: the per-panel effect of the control inputs on the sections.

``delta_cl`` controls add to the section c_l; ``polar`` controls set the flap
deflection δ fed to the δ-polars, or, on thin airfoils, thin-airfoil plain-flap theory
gives Δc_l and Δc_m,c/4 (Glauert).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from awevsm.errors import InputError
from awevsm.vsm.geometry import Kite, airfoil_blend, control_matrix, polar_control_problems
from awevsm.vsm.state import State

__all__ = ["control_effects"]


def _control_vector(kite: Kite, state: State):
    """``state.controls`` checked against the kite's controls; empty means all zero."""
    names = kite.spec.control_names
    u = jnp.asarray(state.controls, dtype=float)
    if u.shape == (len(names),):
        return u
    if u.shape == (0,):
        return jnp.zeros(len(names))
    raise InputError(
        "controls",
        tuple(u.shape),
        f"{len(names)} values in the kite's control order {list(names)}" if names else
        "no control inputs (the kite has no [[controls]])",
    )  # fmt: skip


def _thin_flap(chord_fraction: np.ndarray):
    """Thin-airfoil plain flap: (τ, k_m) with Δc_l = 2π τ δ and Δc_m,c/4 = k_m δ.

    Hinge at x/c = 1 − E, cos θ_h = 2E − 1: τ = 1 − (θ_h − sin θ_h)/π and
    k_m = −½ sin θ_h (1 − cos θ_h) (e.g. E = 0.25: τ = 0.609, k_m = −0.650).
    """
    th = np.arccos(2 * np.asarray(chord_fraction, float) - 1)
    return 1 - (th - np.sin(th)) / np.pi, -0.5 * np.sin(th) * (1 - np.cos(th))


def control_effects(kite: Kite, state: State):
    """Per-panel effect of ``state.controls``: ``(Δc_l, Δc_m, δ)``, each (N,) or None.

    ``model = "delta_cl"`` controls add their input (times the gain and coverage of
    :func:`awevsm.vsm.geometry.control_matrix`) to the section c_l. ``model = "polar"``
    controls set the flap deflection δ [rad] fed to the δ-polars; on thin airfoils
    (which have no δ-polar) thin-airfoil flap theory gives Δc_l and Δc_m instead.
    δ is None when the kite has no polar controls, Δc_m when no thin airfoil has one.
    """
    spec = kite.spec
    n = spec.n_panels
    u = _control_vector(kite, state)
    dcl = jnp.zeros(n) + 0.0 * jnp.sum(state.controls)
    if not spec.controls:
        return dcl, None, None
    B = control_matrix(spec)
    polar = np.array([c.model == "polar" for c in spec.controls])
    dcl = dcl + jnp.asarray(B * ~polar) @ u
    if not polar.any():
        return dcl, None, None
    Bd = B * polar
    problems = polar_control_problems(spec, kite.polars)
    if problems:
        c, foil = problems[0]
        raise InputError(
            f"controls[{c}].model", "polar",
            f'"delta_cl", or airfoils with δ-polars (a delta_deg column) on its panels ({foil!r} has none)',
        )  # fmt: skip
    idx, w = airfoil_blend(spec)
    thin = kite.polars.thin
    delta = jnp.asarray(Bd) @ u
    thin_w = (1 - w) * thin[idx[:, 0]] + w * thin[idx[:, 1]]
    if not thin_w.any():
        return dcl, None, delta
    tau, k_m = _thin_flap([c.chord_fraction for c in spec.controls])
    dcl = dcl + jnp.asarray(thin_w[:, None] * Bd * 2 * np.pi * tau[None, :]) @ u
    dcm = jnp.asarray(thin_w[:, None] * Bd * k_m[None, :]) @ u
    return dcl, dcm, delta
