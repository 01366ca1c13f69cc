"""One compiled program per design structure: the design functions and their exact
Jacobians in the design variables, through the trims by the implicit function theorem.

With the trims' residual R(X, z) = 0 (one 6-block per azimuth, solved on the host by
:func:`awevsm.trim`) and the functions f(X, z) (:func:`~awevsm.design.functions.design_functions`),

    df/dz = ∂f/∂z − Σ_i ∂f/∂X_i (∂R_i/∂X_i)⁻¹ ∂R_i/∂z,

all partial derivatives by one ``jax.jacfwd`` through the VSM (6 n_az + n_z tangents; the
stability derivatives are a nested 2-tangent ``jax.jacfwd`` of the first azimuth's own VSM
solve, so that azimuth's aerodynamics and their (α, β) derivatives come from one solve), the
6×6 blocks by LU. :func:`compile_ahead` compiles the program in a background thread while
the start is trimmed. The
program is ``jax.jit``-compiled with the :class:`~awevsm.design.functions.DesignProblem`
static: a new design of the same structure (other values of the variables, the bounds,
the starting point's numbers) reuses it; :func:`compiled_count` says how many exist.
"""

from __future__ import annotations

import threading

import jax
import jax.numpy as jnp
import numpy as np

from awevsm import _compile
from awevsm.design.functions import DesignProblem, design_functions, design_point

__all__ = ["evaluate", "value_and_jacobian", "design_kite", "compiled_count", "compile_ahead"]


def value_and_jacobian(kite0, cond0, X, z, data, prob: DesignProblem):
    """``(values, jacobian, residual, aux)`` (``data``: the problem's numbers,
    :func:`~awevsm.design.functions.problem_data`): ``values`` = (power [W], g rows...) at the
    trims' exact roots (to second order in their residual),
    ``jacobian`` their total derivative (m, n_z) in z (physical units), ``residual`` the
    stacked trim residual at X (zero at the trims), ``aux`` as the design functions'."""
    n_b = X.shape[0]  # the trims: one per azimuth (and the closed loop's v_r = 0)

    def F(X, z):
        power, g, R, aux = design_functions(kite0, cond0, X, z, prob, data)
        return jnp.concatenate([power[None], g, R]), (power, g, R, aux)

    (JX, Jz), (power, g, R, aux) = jax.jacfwd(F, argnums=(0, 1), has_aux=True)(X, z)
    m = 1 + g.shape[0]
    total = Jz[:m]
    values = jnp.concatenate([power[None], g])
    for i in range(n_b):
        rows = slice(m + 6 * i, m + 6 * i + 6)
        lu = jax.scipy.linalg.lu_factor(JX[rows, i, :])
        total = total - JX[:m, i, :] @ jax.scipy.linalg.lu_solve(lu, Jz[rows])
        # The values at the exact root, to first order: the host trims stop at ‖R‖∞ ≤ tol,
        # and the Newton step −(∂R/∂X)⁻¹ R moves f by ∂f/∂X·ΔX, which leaves an error
        # O(‖R‖²); without it the values carry the trims' tolerance as noise (1e-10
        # relative), more than the last steps of the search change them.
        values = values - JX[:m, i, :] @ jax.scipy.linalg.lu_solve(lu, R[6 * i : 6 * i + 6])
    return values, total, R, aux


#: The design's value-and-Jacobian program (``awevsm._compile``), kept in the quick tier:
#: compiled at XLA's default level it took 76 s against the quick tier's 48 s here (loaded machine), to
#: save ~0.14 s an evaluation, which a search of tens of evaluations never pays back; and
#: a first call served by a compilation cache would otherwise set a low tier-up threshold
#: and recompile in the middle of a search.
evaluate = _compile.Program(value_and_jacobian, ("prob",), quick_only=True, name="awevsm.design")


def compile_ahead(
    kite0, cond0, n_z: int, data: dict, prob: DesignProblem
) -> tuple[threading.Thread, threading.Thread]:
    """Start compiling the design programs for this structure in background threads (XLA
    releases the GIL while it compiles), so that they overlap the host work before the
    first evaluation (the start's variable values, stall angles and trims, with their own
    programs' compilations): ``(design_kite's thread, evaluate's thread)``; join each
    before the first call of its program. Only shapes matter: ``n_z`` variables, ``data``
    (:func:`~awevsm.design.functions.problem_data`, NaN allowed). A failure there is
    ignored: the call then compiles (and raises) as it would have."""
    X = np.full((prob.n_blocks, 6), np.nan)
    z = np.full(n_z, np.nan)

    def run(program, *args):
        try:
            program.compile_ahead(*args, prob=prob.kite_structure if program is design_kite else prob)
        except Exception:  # noqa: BLE001 - the first call reports it
            pass

    threads = (
        threading.Thread(target=run, args=(design_kite, kite0, cond0, z), daemon=True,
                         name="awevsm.design.compile_ahead.kite"),
        threading.Thread(target=run, args=(evaluate, kite0, cond0, X, z, data), daemon=True,
                         name="awevsm.design.compile_ahead"),
    )  # fmt: skip
    for t in threads:
        t.start()
    return threads


def _design_kite_impl(kite0, cond0, z, prob: DesignProblem):
    return design_point(kite0, cond0, z, prob)


#: The kite and conditions of the design ``z`` (compiled; concrete outputs).
design_kite = _compile.Program(_design_kite_impl, ("prob",), quick_only=True, name="awevsm.design_kite")


def compiled_count() -> int:
    """How many compiled variants of the design programs exist in this process (one
    per design structure and tier)."""
    return sum(f._cache_size() for f in (evaluate._quick, evaluate._optimised, evaluate.jitted,
                                          design_kite._quick, design_kite._optimised, design_kite.jitted))  # fmt: skip
