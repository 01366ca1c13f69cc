"""Dynamic stability of a design: the LQR closed loop's largest real part, as a
differentiable constraint of the search (``closed_loop<=bound``) and as a check at the
optimum.

**The constraint** (:func:`closed_loop_abscissa`): the design trimmed with the tether's
length fixed (v_r = 0, which :func:`awevsm.linear_stability` needs: its linearised
dynamics hold the line's length; an extra trim block of the design program), A and B by
``jax.jacfwd`` through the VSM (:func:`awevsm.flight.dynamics.linearise_through_vsm`), the
LQR gain K = R⁻¹BᵀP of the stabilising solution P of the continuous algebraic Riccati
equation AᵀP + PA − PBR⁻¹BᵀP + Q = 0 (:func:`care`), and the largest real part of the
eigenvalues of A − BK. Q and R are Bryson's weights (:func:`awevsm.flight.control.bryson_weights`)
of the starting design's model, held fixed during the search, so that the constraint is
one smooth function of the design.

* :func:`care`: SciPy's ``solve_continuous_are`` on the host (``jax.pure_callback``) with
  a ``jax.custom_jvp`` from the implicit function theorem: differentiating the Riccati
  equation, the tangent dP solves the closed-loop Lyapunov equation
  A_clᵀ dP + dP A_cl = −(dAᵀP + P dA − P dB K − Kᵀ dBᵀ P + Kᵀ dR K + dQ), A_cl = A − BK,
  here by one Kronecker linear solve of size n² (n = 12: 144 unknowns; the Kronecker
  matrix I⊗A_clᵀ + A_clᵀ⊗I is the same in either vec convention).
* The eigenvalues by ``jnp.linalg.eigvals`` (LAPACK's geev on the CPU; JAX differentiates
  the eigenvalues of a nonsymmetric matrix by the first-order perturbation formula
  with its eigenvectors), and their **exact** maximum real part: differentiable where the
  largest real part belongs to one real eigenvalue or one complex pair (both members of
  a pair have the same real part and derivative); where two modes cross, the constraint
  has a kink and SLSQP sees the derivative of one of them.

A Riccati equation without a stabilising solution (a mode the controls cannot reach)
gives NaN, which the search treats as a point that does not trim (it backtracks).

**The check at the optimum** (:func:`closed_loop_check`): the same with
:func:`awevsm.lqr`'s own weights at the optimum's trim, and the open loop's largest real
part beside it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from awevsm.errors import InputError
from awevsm.flight.control import bryson_weights, lqr
from awevsm.flight.dynamics import linear_stability
from awevsm.flight.problem import TrimConditions, TrimOptions
from awevsm.flight.solve import trim
from awevsm.vsm.geometry import Kite

__all__ = ["closed_loop_check", "care", "closed_loop_abscissa", "lqr_weights"]


def _care_host(A, B, Q, R):
    from scipy.linalg import solve_continuous_are

    try:
        P = solve_continuous_are(np.asarray(A), np.asarray(B), np.asarray(Q), np.asarray(R))
    except (np.linalg.LinAlgError, ValueError):
        return np.full(np.shape(A), np.nan)
    return 0.5 * (P + P.T)


@jax.custom_jvp
def care(A, B, Q, R):
    """The stabilising solution P (n, n) of AᵀP + PA − PBR⁻¹BᵀP + Q = 0 (NaN where SciPy
    finds none), differentiable in A, B, Q and R (module docstring)."""
    shape = jax.ShapeDtypeStruct(jnp.shape(A), jnp.result_type(A, B, Q, R))
    return jax.pure_callback(_care_host, shape, A, B, Q, R, vmap_method="sequential")


@care.defjvp
def _care_jvp(primals, tangents):
    A, B, Q, R = primals
    dA, dB, dQ, dR = tangents
    P = care(A, B, Q, R)
    K = jnp.linalg.solve(R, B.T @ P)
    A_cl = A - B @ K
    rhs = -(dA.T @ P + P @ dA - P @ dB @ K - K.T @ dB.T @ P + K.T @ dR @ K + dQ)
    n = A.shape[0]
    eye = jnp.eye(n)
    L = jnp.kron(A_cl.T, eye) + jnp.kron(eye, A_cl.T)
    dP = jnp.linalg.solve(L, rhs.reshape(-1)).reshape(n, n)
    return P, 0.5 * (dP + dP.T)


def closed_loop_abscissa(A, B, Q, R):
    """The largest real part [1/s] of the eigenvalues of A − BK, K = R⁻¹BᵀP the LQR gain
    of :func:`care` (the exact maximum: module docstring)."""
    P = care(A, B, Q, R)
    K = jnp.linalg.solve(R, B.T @ P)
    return jnp.max(jnp.real(jnp.linalg.eigvals(A - B @ K)))


def lqr_weights(kite: Kite, conditions: TrimConditions, result, options: TrimOptions):
    """Bryson's (Q, R) diagonals of the design's linear model at the trim
    ``result`` with v_r = 0, the weights :func:`closed_loop_abscissa` uses in a search."""
    model = linear_stability(kite, conditions, result, options)
    Q, R = bryson_weights(model)
    return np.diag(Q).astype(float), np.diag(R).astype(float)


def closed_loop_check(kite: Kite, conditions: TrimConditions, options: TrimOptions = TrimOptions(),
                      bound: float = 0.0, guess=None) -> dict:  # fmt: skip
    """``{"open_loop", "closed_loop" (largest real parts [1/s], closed None where the LQR
    is refused), "bound", "passed", "reason", "trim"}`` of the design at ``conditions``
    with v_r = 0, by :func:`awevsm.lqr` with its default weights at this trim."""
    cond = conditions.replace(reel_out=0.0)
    r = trim(kite, cond, options, guess=guess)
    if not bool(r.converged):
        return {"open_loop": None, "closed_loop": None, "bound": bound, "passed": False,
                "reason": "the trim with v_r = 0 did not converge", "trim": r}  # fmt: skip
    model = linear_stability(kite, cond, r, options)
    ol = float(np.max(np.real(model.eigenvalues)))
    try:
        cl = float(np.max(np.real(lqr(model).closed_loop.eigenvalues)))
        reason = "LQR closed loop (Bryson weights)"
    except InputError as exc:
        cl, reason = None, f"LQR refused ({exc}); open loop reported"
    worst = ol if cl is None else cl
    return {"open_loop": ol, "closed_loop": cl, "bound": bound, "passed": bool(worst <= bound),
            "reason": reason, "trim": r}  # fmt: skip
