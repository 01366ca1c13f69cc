"""Sweeps with continuation: warm starts, sub-steps and restarts through stall.

:func:`sweep_alpha` solves a sequence of angles of attack in the order given, starting
each point's Newton iteration from the previous point's circulation (``gamma0`` of
:func:`awevsm.solve`). Near and beyond stall this keeps the solution on one branch and
cuts the iteration count; when a warm start fails (the branch folds, see
``docs/polars.md`` "Post-stall") the step is retried in smaller sub-steps and finally
from Γ = 0. Every point keeps its own convergence status, so a point that still does
not converge is reported, never silently replaced.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from awevsm.errors import InputError
from awevsm.status import Status
from awevsm.vsm.circulation import SolverOptions
from awevsm.vsm.geometry import Kite
from awevsm.vsm.result import Result
from awevsm.vsm.solve import solve
from awevsm.vsm.state import State

__all__ = ["Sweep", "sweep_alpha"]

_RAMP_STEP = np.deg2rad(1.0)


@dataclasses.dataclass(frozen=True)
class Sweep:
    """Results of :func:`sweep_alpha`, one entry per angle, in the order given.

    Attributes:
        alpha: (n,) angles of attack [rad].
        results: the :class:`~awevsm.vsm.solve.Result` of each point.
        start: how each point was reached: ``"cold"`` (from Γ = 0), ``"warm"`` (from the
            previous point's Γ), ``"substeps"`` (warm, through intermediate angles),
            ``"restart"`` (the warm start failed and Γ = 0 converged: the sweep jumped
            to another solution branch), ``"ramp"`` (the first point, reached from
            α = 0 in 1° warm-started steps because Γ = 0 failed) or ``"failed"`` (nothing converged; the
            result with the smallest residual is kept and flagged).
        status: the points' :class:`~awevsm.status.Status`, fields of shape (n,).
    """

    alpha: np.ndarray
    results: tuple[Result, ...]
    start: tuple[str, ...]
    status: Status | None = None

    def __post_init__(self):
        if self.status is None:
            object.__setattr__(self, "status", _stacked_status(self.results))

    def _stack(self, name):
        return np.array([np.asarray(getattr(r, name)) for r in self.results])

    @property
    def converged(self) -> np.ndarray:
        return self._stack("converged").astype(bool)

    @property
    def residual(self) -> np.ndarray:
        return self._stack("residual")

    def __getattr__(self, name):
        # CL, CD, CY, Cl, Cm, Cn, Cl_s, Cn_s, iterations … as (n,) numpy arrays.
        if name.startswith("_") or name in ("alpha", "results", "start", "status"):
            raise AttributeError(name)
        if name in {f.name for f in dataclasses.fields(Result)} or name == "iterations":
            return self._stack(name)
        raise AttributeError(name)

    def stacked(self) -> Result:
        """One :class:`~awevsm.vsm.solve.Result` whose arrays have a leading sweep axis."""
        return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *self.results)


def _stacked_status(results) -> Status:
    """The statuses of ``results`` as one :class:`Status` with fields of shape (n,)."""
    return Status(
        *(
            np.array([np.asarray(getattr(r.status, f.name)) for r in results])
            for f in dataclasses.fields(Status)
        )
    )


def _solve_at(kite, state, options, alpha, gamma0):
    """``gamma0`` None is the cold start Γ = 0 (the same program as a plain solve)."""
    traced = isinstance(alpha, jax.core.Tracer)
    st = dataclasses.replace(state, alpha=jnp.asarray(alpha, dtype=float) if traced else np.float64(alpha))
    return solve(kite, st, options, gamma0)


def sweep_alpha(
    kite: Kite,
    alphas,
    options: SolverOptions = SolverOptions(),
    warm_start: bool = True,
    state: State | None = None,
    max_substeps: int = 8,
    gamma0=None,
) -> Sweep:
    """Solve ``kite`` at each angle of attack in ``alphas`` [rad], in the order given.

    Args:
        kite: the kite.
        alphas: sequence of angles of attack [rad]; sweep up with increasing values,
            down with decreasing ones.
        options: solver options (one compilation serves the whole sweep).
        warm_start: start each point from the previous converged point's Γ
            (continuation). ``False`` starts every point from Γ = 0, as
            :func:`awevsm.solve` does by default.
        state: the other flight-state values (β, airspeed, ρ, rates, controls); its α is
            replaced. Default ``State.create(0.0)``.
        max_substeps: when a warm start fails, the step from the last converged angle
            is split into 2, 4, … up to this many sub-steps before a restart from Γ = 0.
        gamma0: optional initial Γ (N,) of the first point (default Γ = 0). If the
            first point does not converge from it, it is approached from α = 0 in 1°
            steps.

    Returns:
        a :class:`Sweep`; ``sweep.converged`` tells which points converged.
    """
    alphas = np.atleast_1d(np.asarray(alphas, dtype=float))
    if alphas.ndim != 1 or alphas.size == 0 or not np.all(np.isfinite(alphas)):
        raise InputError("alphas", alphas.tolist(), "a non-empty sequence of finite angles [rad]")
    if not (isinstance(max_substeps, int) and max_substeps >= 1):
        raise InputError("max_substeps", max_substeps, "an integer ≥ 1")
    state = State.create(0.0) if state is None else state
    n = kite.spec.n_panels
    zeros = None  # a cold start
    g_prev = None if gamma0 is None else np.asarray(gamma0, dtype=float)
    if g_prev is not None and g_prev.shape != (n,):
        raise InputError("gamma0", tuple(g_prev.shape), f"shape ({n},)")
    a_prev = None  # angle of the last converged point
    results, starts = [], []
    for a in alphas:
        if not warm_start:
            r, how = _solve_at(kite, state, options, a, zeros), "cold"
        elif a_prev is None:  # nothing converged yet: the initial guess
            r = _solve_at(kite, state, options, a, g_prev)
            how = "cold" if gamma0 is None else "warm"
            if not bool(r.converged) and abs(a) > _RAMP_STEP:
                # Ramp up from attached flow (α = 0) in small warm-started steps.
                ramp = sweep_alpha(
                    kite, np.linspace(0.0, a, int(np.ceil(abs(a) / _RAMP_STEP)) + 1), options,
                    True, state, max_substeps,
                )  # fmt: skip
                if bool(ramp.results[-1].converged):
                    r, how = ramp.results[-1], "ramp"
        else:
            r, how = _solve_at(kite, state, options, a, g_prev), "warm"
            first = r
            m = 2
            while not bool(r.converged) and m <= max_substeps:
                g, how = g_prev, "substeps"
                for a_sub in a_prev + (a - a_prev) * np.arange(1, m + 1) / m:
                    r = _solve_at(kite, state, options, a_sub, g)
                    if not bool(r.converged):
                        break
                    g = r.gamma
                m *= 2
            if not bool(r.converged):
                r, how = _solve_at(kite, state, options, a, zeros), "restart"
            if not bool(r.converged):
                # Keep the better of the two attempts made at this very angle.
                res = lambda t: np.nan_to_num(float(t.residual), nan=np.inf)  # noqa: E731
                r, how = min((first, r), key=res), "failed"
        if bool(r.converged):
            g_prev, a_prev = r.gamma, a
        results.append(r)
        starts.append(how)
    return Sweep(alpha=alphas, results=tuple(results), start=tuple(starts))
