"""The first-order (KKT) conditions of a design search: the Lagrange multipliers of the
active set and the stationarity residual.

At a point u of the scaled variables (∈ [0, 1]) the active set is the constraint rows
within ``active_tol`` of their bound and the variables at a bound; its multipliers are
those that best satisfy stationarity, ∇f + Σ λ_i ∇g_i − μ_lo + μ_hi = 0 with λ, μ ≥ 0, by
non-negative least squares (``scipy.optimize.nnls``); the residual's largest component is
the stationarity that :func:`awevsm.optimise` checks (at the end, and at every iterate
when it stops at the first that satisfies the conditions).
"""

from __future__ import annotations

import numpy as np

from awevsm.design.functions import DesignProblem

__all__ = ["constraint_rows", "multipliers"]


def constraint_rows(prob: DesignProblem) -> dict:
    """The row slice of each constraint in g."""
    out, i = {}, 0
    for name, n in prob.n_rows.items():
        out[name] = slice(i, i + n)
        i += n
    return out


def multipliers(grad_f, G, g, u, active_tol, bound_tol=1e-7):
    """``(λ (rows of g), μ_lo {variable: μ}, μ_hi, stationarity)``: the multipliers of the
    active set (module docstring) at the scaled variables ``u`` ∈ [0, 1], with ∇f
    ``grad_f`` (n,), the constraints' Jacobian ``G`` (m, n) and values ``g`` (m,)."""
    from scipy.optimize import nnls

    act = np.flatnonzero(g >= -active_tol)
    at_lo = np.flatnonzero(u <= bound_tol)
    at_hi = np.flatnonzero(u >= 1 - bound_tol)
    n = len(u)
    cols = [G[act].T] if len(act) else []
    cols += [-np.eye(n)[:, at_lo], np.eye(n)[:, at_hi]]
    A = np.concatenate(cols, axis=1) if cols else np.zeros((n, 0))
    if A.shape[1] == 0:
        lam = np.zeros(0)
        res = float(np.max(np.abs(grad_f)))
    else:
        lam, _ = nnls(A, -grad_f)
        res = float(np.max(np.abs(grad_f + A @ lam)))
    full = np.zeros(len(g))
    full[act] = lam[: len(act)]
    mu_lo = dict(zip(at_lo.tolist(), lam[len(act) : len(act) + len(at_lo)], strict=True))
    mu_hi = dict(zip(at_hi.tolist(), lam[len(act) + len(at_lo) :], strict=True))
    return full, mu_lo, mu_hi, res
