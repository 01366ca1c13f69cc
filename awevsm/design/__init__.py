"""Design optimisation of the trimmed kite (docs/design.md): the traction power on the
circle under the tether's load, the stall margin, the control range and stability, with
exact gradients through the trim.

Modules, one concept each: :mod:`~awevsm.design.variables` (names, values, bounds),
:mod:`~awevsm.design.mass` (the mass model), :mod:`~awevsm.design.power` (traction power,
Loyd's bound), :mod:`~awevsm.design.tether_strength` (the design load),
:mod:`~awevsm.design.stall` (the sections' stall angles), :mod:`~awevsm.design.controls`
(the control range), :mod:`~awevsm.design.constraints` (names, bounds, scales),
:mod:`~awevsm.design.functions` (objective and constraints of a design),
:mod:`~awevsm.design.program` (the compiled value-and-Jacobian program),
:mod:`~awevsm.design.stability` (the closed-loop constraint and check),
:mod:`~awevsm.design.kkt` (multipliers and stationarity),
:mod:`~awevsm.design.optimise` (``awevsm.optimise``), :mod:`~awevsm.design.kitefile`
(the optimal kite as a kite file).
"""

from awevsm.design.constraints import CONSTRAINTS, DEFAULT_CONSTRAINTS, Constraint, parse_constraints
from awevsm.design.mass import MassModel, mass_model
from awevsm.design.optimise import DesignResult, DesignStatus, optimise, setup
from awevsm.design.power import LOYD_REEL_OUT_FACTOR, loyd_power, traction_power
from awevsm.design.tether_strength import design_load

__all__ = [
    "optimise",
    "setup",
    "DesignResult",
    "DesignStatus",
    "Constraint",
    "CONSTRAINTS",
    "DEFAULT_CONSTRAINTS",
    "parse_constraints",
    "MassModel",
    "mass_model",
    "traction_power",
    "loyd_power",
    "LOYD_REEL_OUT_FACTOR",
    "design_load",
]
