"""The integrators of ``awevsm.simulate`` (``docs/simulation.md``): fixed-step RK4 in a
``lax.scan`` with Γ carried from stage to stage, and ``diffrax.diffeqsolve`` (RK4 as a
Butcher tableau, Tsit5, Dopri5 with a PID step-size controller, Kvaerno5); the stop
codes of a run's events. ``run_program`` is the jittable run that ``simulate`` compiles
(vmap, grad and shard it)."""

from __future__ import annotations

import dataclasses
from typing import ClassVar  # noqa: F401 - the diffrax RK4's string annotations need it here

import jax
import jax.numpy as jnp
import numpy as np

from awevsm.simulation.model import Config, chord_preconditioner, evaluate

__all__ = ["run_program", "progress_sink"]


def _alive(cfg, y, d):
    """The stop code (0: go on) from the state and the diagnostics at it."""
    code = jnp.asarray(0)
    code = jnp.where(~jnp.all(jnp.isfinite(y)), 5, code)
    code = jnp.where((code == 0) & ~d["tether_ok"], 4, code)
    code = jnp.where((code == 0) & ~d["aero_ok"], 3, code)
    if cfg.tether == "simple":
        code = jnp.where((code == 0) & ~d["strain_ok"], 2, code)
    if cfg.ground:
        code = jnp.where((code == 0) & (y[2] < 0.0), 1, code)
    return code


def _rk4_run(cfg: Config, P, y0, carry0, dt, n_save, every, n_live=None):
    """Fixed-step RK4 in a lax.scan: ``n_save`` saved points, ``every`` steps apart;
    with ``n_live`` (an integer array, ≤ n_save) only the first ``n_live`` are computed
    and the rest are zeros (one program for every run no longer than ``n_save``)."""

    # The chord solve's inverse Jacobian is refreshed every cfg.refresh steps at the
    # step's start (a cond on the step count, which vmap leaves a cond: the count is
    # the same for every run of a batch), so that the chord steps keep contracting as
    # fast as at the start wherever the flight goes.
    refresh = cfg.gamma_solve == "chord" and cfg.aero == "vsm" and cfg.refresh > 0

    def f(t, y, c, P=P):
        return evaluate(cfg, P, t, y, c)

    # The four stages in a loop of their own, so that the program holds the
    # right-hand side (and the VSM) once, not four times: a quarter of the compile.
    a = jnp.asarray([0.0, 0.5, 0.5, 1.0])
    b = jnp.asarray([1.0, 2.0, 2.0, 1.0]) / 6.0

    # Γ's warm start for the stages half a step ahead (the second and the fourth) is
    # extrapolated along Γ's rate over the last step, (Γ(t) − Γ(t − dt))/dt: the
    # residual at the start of their chord steps falls from O(dt) to O(dt²).
    predict = cfg.aero == "vsm"
    shift = jnp.asarray([0.0, 0.5, 0.0, 0.5])

    def one_step(state, _):
        t, y, c, code, i, j_inv, g_prev = state
        gdot = (c["gamma"] - g_prev) / dt if predict else None
        Pi = P
        if refresh:
            j_inv = jax.lax.cond(
                (i % cfg.refresh == 0) & (i > 0),
                lambda: chord_preconditioner(cfg, P, t, y, c["gamma"], j_inv),
                lambda: j_inv,
            )
            Pi = dict(P, geometry=dataclasses.replace(P["geometry"], j_inv=j_inv))

        def stage(c, x):
            t, y, k, acc, cc = c
            ai, bi, si = x
            if predict:
                cc = dict(cc, gamma=cc["gamma"] + (si * dt) * gdot)
            kn, cn, d = f(t + ai * dt, y + ai * dt * k, cc, Pi)
            return (t, y, kn, acc + bi * kn, cn), d

        z = jnp.zeros_like(y)
        (_, _, _, acc, c4), ds = jax.lax.scan(stage, (t, y, z, z, c), (a, b, shift))
        d = jax.tree_util.tree_map(lambda v: v[0], ds)
        y1 = y + dt * acc
        stop = _alive(cfg, y, d)
        code = jnp.where(code == 0, stop, code)
        ok = code == 0
        y1 = jnp.where(ok, y1, y)
        c4 = jax.tree_util.tree_map(lambda u, v: jnp.where(ok, u, v), c4, c)
        t1 = jnp.where(ok, t + dt, t)
        return (t1, y1, c4, code, i + 1, j_inv, c["gamma"]), (t, y, d)

    # Reverse mode keeps only each step's carry and recomputes the step in the backward
    # pass (a checkpointed adjoint); a run that is not differentiated is unchanged.
    step = jax.checkpoint(one_step, prevent_cse=False)

    def block(state):
        state, (ts, ys, ds) = jax.lax.scan(step, state, None, length=every)
        if cfg.progress:
            jax.debug.callback(_report, state[0])
        first = jax.tree_util.tree_map(lambda a: a[0], (ts, ys, ds))
        return state, (*first, state[2]["gamma"], state[3])

    j0 = P["geometry"].j_inv if refresh else jnp.zeros(())
    init = (jnp.asarray(0.0), y0, carry0, jnp.asarray(0), jnp.asarray(0), j0, carry0["gamma"])
    if n_live is None:
        return jax.lax.scan(lambda s, _: block(s), init, None, length=n_save)

    shape = jax.eval_shape(block, init)[1]

    def idle(state):
        return state, jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype), shape)

    # The count is the same for every run of a batch: under vmap this stays a cond.
    return jax.lax.scan(lambda s, k: jax.lax.cond(k < n_live, block, idle, s), init, jnp.arange(n_save))


def _diffrax_rk4():
    """The classical RK4 as a diffrax explicit Runge–Kutta method (diffrax has none)."""
    import diffrax

    global _RK4
    if _RK4 is None:
        tableau = diffrax.ButcherTableau(
            c=np.array([0.5, 0.5, 1.0]), b_sol=np.array([1.0, 2.0, 2.0, 1.0]) / 6.0, b_error=np.zeros(4),
            a_lower=(np.array([0.5]), np.array([0.0, 0.5]), np.array([0.0, 0.0, 1.0])),
        )  # fmt: skip
        _TABLEAU[0] = tableau

        class RK4(diffrax.AbstractERK):
            tableau: ClassVar[diffrax.ButcherTableau] = _TABLEAU[0]
            interpolation_cls: ClassVar = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

            def order(self, terms):
                return 4

        _RK4 = RK4
    return _RK4


_RK4 = None
_TABLEAU = [None]


def _diffrax_run(cfg: Config, P, y0, carry0, dt, n_save, every, method, rtol, atol):
    import diffrax

    t1 = dt * every * (n_save - 1)
    h0 = jnp.asarray(dt)

    def vf(t, Y, args):
        y, c = Y
        ydot, c_new, _ = evaluate(cfg, P, t, y, c)
        cdot = jax.tree_util.tree_map(lambda a, b: (jax.lax.stop_gradient(a) - b) / h0, c_new, c)
        return ydot, cdot

    solver = {"diffrax-rk4": _diffrax_rk4()(), "tsit5": diffrax.Tsit5(), "dopri5": diffrax.Dopri5()}.get(
        method
    )
    if method == "kvaerno5":
        solver = diffrax.Kvaerno5()
    if method in ("diffrax-rk4",):
        controller = diffrax.ConstantStepSize()
    else:
        controller = diffrax.PIDController(
            rtol=rtol, atol=atol, pcoeff=0.0 if method == "kvaerno5" else 0.3,
            icoeff=1.0 if method == "kvaerno5" else 0.4,
            norm=lambda e: jnp.sqrt(jnp.mean(e[0] ** 2)),  # the state's RMS; Γ's warm start left out
        )  # fmt: skip

    def event(t, Y, args, **kw):
        y = Y[0]
        bad = ~jnp.all(jnp.isfinite(y))
        if cfg.ground:
            bad = bad | (y[2] < 0.0)
        return bad

    ts = jnp.linspace(0.0, t1, n_save)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vf), solver, 0.0, t1, dt, (y0, carry0), saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=controller, max_steps=int(40 * every * n_save + 1000),
        event=diffrax.Event(event), adjoint=diffrax.RecursiveCheckpointAdjoint(),
        throw=False,
    )  # fmt: skip
    ys, cs = sol.ys
    ds = jax.vmap(lambda t, y, c: evaluate(cfg, P, t, y, c)[2])(ts, ys, cs)
    stats = sol.stats
    return ts, ys, ds, cs["gamma"], sol.result, stats


def run_program(cfg, P, y0, carry0, dt, n_save, every, method="rk4", rtol=1e-6, atol=1e-6, n_live=None):
    """The run's arrays (jittable; ``cfg``, ``n_save``, ``every``, ``method`` static).
    ``n_live`` (RK4 only; an integer, traced or not): compute only the first ``n_live``
    of the ``n_save`` saved points, the rest being zeros, so that runs of different
    lengths share the program of their common ``n_save``."""
    if method == "rk4":
        final, (ts, ys, ds, gs, codes) = _rk4_run(cfg, P, y0, carry0, dt, n_save, every, n_live)
        return dict(t=ts, y=ys, diag=ds, gamma=gs, code=codes, final_t=final[0], final_y=final[1])
    ts, ys, ds, gs, result, stats = _diffrax_run(cfg, P, y0, carry0, dt, n_save, every, method, rtol, atol)
    codes = jax.vmap(lambda y, d: _alive(cfg, y, d))(ys, ds)
    return dict(t=ts, y=ys, diag=ds, gamma=gs, code=codes, final_t=ts[-1], final_y=ys[-1],
                steps=stats["num_steps"], result=result._value if hasattr(result, "_value") else 0)  # fmt: skip


#: Where a run's progress goes (simulate's ``progress``), read by the compiled program's
#: callback: the program is the same whatever the sink.
progress_sink = [None]


def _report(t):
    if progress_sink[0] is not None:
        progress_sink[0](t)
