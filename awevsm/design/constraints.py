"""Design constraints: their names, senses, bounds and units.

Each constraint compares a quantity q of the trimmed design with a bound b and is
written, scaled, as ``g = (q − b)/s ≤ 0`` (for ``<=``) or ``g = (b − q)/s ≤ 0`` (for
``>=``), with the scale s below; vector constraints (one row per azimuth, panel or
control) report their worst row. Give them as ``"name<=bound"`` / ``"name>=bound"``
strings (the CLI's ``--constraint``) or :class:`Constraint` objects.

==================  =====  ==================  ==========================================================
name                sense  default bound       quantity [unit] (scale s)
==================  =====  ==================  ==========================================================
``tension``         <=     ``design``          the tether force at the kite [N] against the line's design
                                               load (:mod:`awevsm.design.tether_strength`) or a number [N]
                                               (s = the bound), every azimuth
``stall``           >=     2                   the margin [deg] of every panel's α_eff to its section's
                                               stall angles (:mod:`awevsm.design.stall`), both sides (s = 5°)
``controls``        <=     1                   each trim control's \\|ΔC_L\\| as a fraction of its range
                                               (:mod:`awevsm.design.controls`) (s = 1)
``static_margin``   >=     0.02                −Cm_α/CL_α about the CG, stability axes (s = 0.05)
``cn_beta``         >=     0                   Cn_β [1/rad], stability axes (s = 0.05)
``cl_beta``         <=     0                   Cl_β [1/rad], stability axes (s = 0.05)
``span``            <=     1.3 × start         the first surface's span [m] (s = the bound)
``aspect_ratio``    <=     1.3 × start         its aspect ratio b²/S (s = the bound)
``tail_volume``     >=     0.8 × start         S_t l_t/(S c_ref) of the second surface, l_t between the
                                               surfaces' area centroids of the aerodynamic centres (s = b)
``closed_loop``     <=     0                   the LQR closed loop's largest real part [1/s] at the design's
                                               trim with v_r = 0 (:mod:`awevsm.design.stability`;
                                               s = 0.1 /s); opt-in: it adds a trim and a second-order
                                               linearisation through the VSM to the design program
==================  =====  ==================  ==========================================================

The stability derivatives are those of the trim's state at the first azimuth (the VSM about
the CG, the rates of the circle). ``closed_loop`` is the dynamic stability with the flight
dynamics' LQR (Bryson's weights of the starting design, held fixed in the search);
:func:`awevsm.design.stability.closed_loop_check` repeats the check at an optimum.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np

from awevsm.errors import InputError

__all__ = ["Constraint", "CONSTRAINTS", "parse_constraints", "DEFAULT_CONSTRAINTS"]

#: name → (sense, default bound or None where it depends on the start, scale or None).
CONSTRAINTS = {
    "tension": ("<=", "design", None),
    "stall": (">=", 2.0, 5.0),
    "controls": ("<=", 1.0, 1.0),
    "static_margin": (">=", 0.02, 0.05),
    "cn_beta": (">=", 0.0, 0.05),
    "cl_beta": ("<=", 0.0, 0.05),
    "span": ("<=", None, None),
    "aspect_ratio": ("<=", None, None),
    "tail_volume": (">=", None, None),
    "closed_loop": ("<=", 0.0, 0.1),
}

#: The constraints :func:`awevsm.optimise` applies unless told otherwise.
DEFAULT_CONSTRAINTS = ("tension<=design", "stall>=2", "controls<=1", "static_margin>=0.02", "cn_beta>=0")


@dataclasses.dataclass(frozen=True)
class Constraint:
    """``name``, ``sense`` (``"<="`` or ``">="``) and ``bound`` (a number, or
    ``"design"`` for the tension, or None for the default)."""

    name: str
    sense: str
    bound: object = None

    @property
    def text(self) -> str:
        return f"{self.name}{self.sense}{self.bound}"


_RE = re.compile(r"^\s*([a-z_]+)\s*(<=|>=)\s*(\S*)\s*$")


def _parse_one(c) -> Constraint:
    if isinstance(c, Constraint):
        name, sense, bound = c.name, c.sense, c.bound
    elif isinstance(c, str):
        m = _RE.match(c)
        if not m:
            raise InputError(
                "constraint", c, f"name<=bound or name>=bound with a name in {list(CONSTRAINTS)}"
            )
        name, sense, bound = m.group(1), m.group(2), m.group(3) or None
    else:
        raise InputError("constraint", c, "a string such as 'tension<=design' or a Constraint")
    if name not in CONSTRAINTS:
        raise InputError("constraint", name, f"one of {list(CONSTRAINTS)}")
    want = CONSTRAINTS[name][0]
    if sense != want:
        raise InputError(f"constraint {name}", sense, f"'{want}' ({name}{want}bound)")
    if bound is None or bound == "":
        bound = CONSTRAINTS[name][1]
    elif name == "tension" and bound == "design":
        pass
    else:
        try:
            bound = float(bound)
        except (TypeError, ValueError):
            raise InputError(
                f"constraint {name}", bound, "a number" + (" or 'design'" if name == "tension" else "")
            ) from None
        if not np.isfinite(bound):
            raise InputError(f"constraint {name}", bound, "a finite number")
        if name in ("tension", "span", "aspect_ratio", "tail_volume", "controls") and bound <= 0:
            raise InputError(f"constraint {name}", bound, "a positive number")
        if name == "stall" and bound < 0:
            raise InputError("constraint stall", bound, "a margin ≥ 0 deg")
    return Constraint(name, sense, bound)


def parse_constraints(constraints) -> tuple[Constraint, ...]:
    """The :class:`Constraint` of each entry (strings or objects), each name once."""
    if isinstance(constraints, (str, Constraint)):
        constraints = [constraints]
    out = tuple(_parse_one(c) for c in constraints)
    names = [c.name for c in out]
    if len(set(names)) != len(names):
        raise InputError("constraints", names, "each constraint name once")
    return out
