"""The control range: the largest ΔC_L (or deflection) each trim control may use.

Kite files give no control range, so it follows from a deflection limit: MegAWES'
elevator and rudder travel ±19° (awegroup/MegAWES ``Src/Common/initAllSimParams_DE2019.m``,
/work/shared/design/dynamics-notes.md §2), applied to every control. A ``delta_cl``
control's section Δc_l at that deflection is ``τ c_lα δ_max`` (thin-airfoil theory) with
the plain-flap effectiveness of its ``chord_fraction`` c_f/c (Glauert:
``τ = 1 − (θ_f − sin θ_f)/π``, ``cos θ_f = 2 c_f/c − 1``; τ = 1 for an all-moving surface)
and c_lα the bare section's lift slope at α = 0 averaged over the control's surface; a
``polar`` control's limit is δ_max itself [rad].
"""

from __future__ import annotations

import numpy as np

from awevsm.design.stall import bare_slopes, stall_grid
from awevsm.errors import InputError
from awevsm.vsm.geometry import Kite, surface_slices

__all__ = ["DEFLECTION_LIMIT_DEG", "flap_effectiveness", "control_limits"]

#: The deflection limit of every control [deg] (MegAWES' elevator and rudder).
DEFLECTION_LIMIT_DEG = 19.0


def flap_effectiveness(chord_fraction: float) -> float:
    """Glauert's plain-flap effectiveness τ = ∂α_0/∂δ of the flap chord fraction c_f/c."""
    c = float(chord_fraction)
    if not 0.0 < c <= 1.0:
        raise InputError("chord_fraction", c, "in (0, 1]")
    th = np.arccos(2.0 * c - 1.0)
    return float(1.0 - (th - np.sin(th)) / np.pi)


def control_limits(kite: Kite, controls, options, deflection_deg: float = DEFLECTION_LIMIT_DEG,
                   given: dict | None = None) -> np.ndarray:  # fmt: skip
    """The limit of each of ``controls`` (names; the trim's three), as the module
    docstring derives it from ``deflection_deg``; ``given`` ``{name: limit}`` overrides."""
    given = dict(given or {})
    unknown = set(given) - set(controls)
    if unknown:
        raise InputError("control_limits", sorted(unknown), f"names of the trim controls {list(controls)}")
    specs = {c.name: c for c in kite.spec.controls}
    # The slope at α = 0: the first point of the stall search's grid, whose compiled
    # program the stall angles use too (evaluating the polars eagerly took ~2 s of tiny
    # compilations on a first call).
    slope = bare_slopes(kite, options, stall_grid())[0]
    slices = surface_slices(kite.spec)
    out = []
    for name in controls:
        if name in given:
            v = float(given[name])
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"control_limits.{name}", v, "a positive number")
            out.append(v)
            continue
        c = specs[name]
        d = np.radians(deflection_deg)
        if c.model == "polar":
            out.append(d)
        else:
            out.append(flap_effectiveness(c.chord_fraction) * float(np.mean(slope[slices[c.surface]])) * d)
    return np.asarray(out)
