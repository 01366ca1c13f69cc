"""awevsm: a differentiable Vortex Step Method for fixed-wing airborne-wind-energy kites.

Importing awevsm enables JAX's 64-bit mode (``jax_enable_x64``): every array the
library creates is float64, which the implicit differentiation and the 1e-10 Γ residual
rely on. Set it yourself before creating arrays if you import jax first; arrays created
as float32 before the import stay float32.

Data flow: geometry (``load_kite``, ``build_panels``) → vortex system → Γ solve →
loads (``solve``) → stability / trim.
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from awevsm._compile import compile_policy, set_compile_policy  # noqa: E402
from awevsm.analyses.batch import grid  # noqa: E402
from awevsm.analyses.continuation import Sweep, sweep_alpha  # noqa: E402
from awevsm.analyses.derivatives import Derivatives, stability_derivatives  # noqa: E402
from awevsm.analyses.frozen import FrozenSystem, freeze, solve_frozen  # noqa: E402
from awevsm.analyses.sweep import sweep  # noqa: E402  (the function shadows the module name)
from awevsm.compilation_cache import enable_compilation_cache  # noqa: E402
from awevsm.errors import InputError  # noqa: E402

# Flight: the circular-flight trim, its sensitivities and linear stability.
from awevsm.flight import LinearStability as LinearStability  # noqa: E402
from awevsm.flight import TrimConditions as TrimConditions  # noqa: E402
from awevsm.flight import TrimOptions as TrimOptions  # noqa: E402
from awevsm.flight import TrimResult as TrimResult  # noqa: E402
from awevsm.flight import linear_stability as linear_stability  # noqa: E402
from awevsm.flight import trim as trim  # noqa: E402  (the function; the package is awevsm.flight)
from awevsm.flight import trim_sensitivities as trim_sensitivities  # noqa: E402
from awevsm.io.kitefile import apply_overrides, builtin_kites, load_kite, parse_kite  # noqa: E402
from awevsm.status import Status  # noqa: E402
from awevsm.vsm.circulation import SolverOptions  # noqa: E402
from awevsm.vsm.geometry import Kite, Panels, build_panels, reference_values  # noqa: E402
from awevsm.vsm.result import Result  # noqa: E402
from awevsm.vsm.solve import solve  # noqa: E402
from awevsm.vsm.state import State  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "InputError",
    "Kite",
    "Panels",
    "Derivatives",
    "FrozenSystem",
    "Result",
    "SolverOptions",
    "State",
    "Status",
    "Sweep",
    "apply_overrides",
    "build_panels",
    "builtin_kites",
    "compile_policy",
    "set_compile_policy",
    "enable_compilation_cache",
    "load_kite",
    "parse_kite",
    "reference_values",
    "solve",
    "freeze",
    "solve_frozen",
    "stability_derivatives",
    "sweep_alpha",
    "grid",
    "sweep",
    # flight
    "TrimConditions",
    "TrimOptions",
    "TrimResult",
    "trim",
    "trim_sensitivities",
    "linear_stability",
    "LinearStability",
]
