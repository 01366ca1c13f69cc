"""Speed of ``awevsm.simulate`` (issue 32's performance table) and what a Γ solve costs.

megawes (46 panels) on its circle (the thesis' form, wake along body x), the LQR on,
after compilation, one process. Prints Markdown:

* the time step: a closed-loop lap at dt against the same lap at dt/4 (the largest dt
  whose lap stays within 1e-4 of R0 is the one timed);
* the table: VSM in the loop with the simple and the quasi-static lumped tether, the
  LUT in the same run, a vmapped batch of 64 runs (different winds), the first call,
  and the Γ solve's designs (warm Newton, the chord loop of awevsm.freeze, the fixed
  chord steps of awevsm.simulation.fast_solve) per evaluation;
* the integrator: plain lax.scan RK4 against diffrax's RK4 (compile and run).

Usage::

    python benchmarks/bench_simulate.py [--write] [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import awevsm
from awevsm.simulation import setup
from awevsm.simulation.simulate import run_program

_run = jax.jit(run_program, static_argnames=("cfg", "n_save", "every", "method"))


def _timed(f, reps=3):
    ts = []
    out = None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = jax.block_until_ready(f())
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def run_case(cfg, P, y0, c0, dt, T, method="rk4"):
    n = int(round(T / dt))
    t0 = time.perf_counter()
    out = jax.block_until_ready(_run(cfg, P, y0, c0, dt, n_save=n + 1, every=1, method=method))
    first = time.perf_counter() - t0
    t, out = _timed(lambda: _run(cfg, P, y0, c0, dt, n_save=n + 1, every=1, method=method))
    return dict(first=first, run=t, speed=T / t, out=out)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    lines = []

    def out(s=""):
        print(s, flush=True)
        lines.append(s)

    kite = awevsm.load_kite("megawes")
    cond = awevsm.TrimConditions.create(kite)
    opts = awevsm.TrimOptions(solver=awevsm.SolverOptions(wake="body"))
    opts_l = dataclasses.replace(opts, tether="lumped")
    t0 = time.perf_counter()
    tr = awevsm.trim(kite, cond, opts)
    t_trim = time.perf_counter() - t0
    lap = 2 * np.pi / float(tr.omega)
    out("# awevsm.simulate: speed (issue 32)")
    out()
    out(f"megawes, {kite.spec.n_panels} panels, thesis' form, W = {float(cond.wind):g} m/s, wake along body x; "
        f"lap {lap:.2f} s, R0 = {float(tr.x[1]):.1f} m; jax {jax.__version__}, "
        f"{os.cpu_count()} CPU cores (shared), `python benchmarks/bench_simulate.py`.")  # fmt: skip
    out(f"Load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (other sessions share "
        "them: the timings are upper bounds).")  # fmt: skip
    out()
    # ----- time step
    out("## Time step: a closed-loop lap at dt against dt/4")
    out()
    out("| dt [s] | max ‖Δp‖ over the lap / R0 |")
    out("|---:|---:|")
    cfg, P, y0, c0, _ = setup(kite, tr, conditions=cond, trim_options=opts)
    R0 = float(tr.x[1])
    chosen = 0.01
    for dt in (0.05, 0.25) if a.quick else (0.01, 0.02, 0.05, 0.1, 0.2, 0.25):
        n = int(round(lap / dt))
        o1 = _run(cfg, P, y0, c0, dt, n_save=n + 1, every=1)
        o4 = _run(cfg, P, y0, c0, dt / 4, n_save=n + 1, every=4)
        err = (
            float(np.max(np.linalg.norm(np.asarray(o1["y"])[:, :3] - np.asarray(o4["y"])[:, :3], axis=1)))
            / R0
        )
        out(f"| {dt:g} | {err:.1e} |")
        if err <= 1e-4:
            chosen = dt
    out()
    out(f"Timed at dt = {chosen:g} s, the largest step whose lap is within 1e-4 R0 of the lap at dt/4 "
        "(the issue's condition), and at 0.05 s for comparison (RK4, four evaluations per step).")  # fmt: skip
    out()
    T = 10.0 if a.quick else 30.0
    cfg_l, P_l, y0_l, c0_l, _ = setup(
        kite, awevsm.trim(kite, cond, opts_l), conditions=cond, trim_options=opts_l
    )
    t0 = time.perf_counter()
    cfg_t, P_t, y0_t, c0_t, _ = setup(kite, tr, conditions=cond, trim_options=opts, aero="lut")
    t_lut_build = time.perf_counter() - t0
    Ws = jnp.linspace(13.0, 17.0, 64)
    tables = {}
    for dt_t in sorted({chosen, 0.05}, reverse=True):
        rows = []
        simple = run_case(cfg, P, y0, c0, dt_t, T)
        rows.append(("VSM in the loop, simple tether", simple, "≥ 100 ×"))
        lumped = run_case(cfg_l, P_l, y0_l, c0_l, dt_t, T)
        rows.append(("VSM in the loop, quasi-static lumped tether", lumped, "≥ 50 ×"))
        lut = run_case(cfg_t, P_t, y0_t, c0_t, dt_t, T)
        rows.append(("LUT aerodynamics, simple tether", lut, "VSM ≤ 5 × LUT"))
        # The host's speed drifts by up to 2 × within a run (other machines share its
        # cores): the VSM and LUT runs are timed again in turns, best of each kept.
        n = int(round(T / dt_t))
        for _ in range(4):
            for case, (c_, p_, y_, k_) in ((simple, (cfg, P, y0, c0)), (lut, (cfg_t, P_t, y0_t, c0_t))):
                t_, _ = _timed(
                    lambda c_=c_, p_=p_, y_=y_, k_=k_, d_=dt_t, n_=n: _run(
                        c_, p_, y_, k_, d_, n_save=n_ + 1, every=1
                    ),
                    reps=1,
                )
                if t_ < case["run"]:
                    case.update(run=t_, speed=T / t_)
        n = int(round(T / dt_t))

        def batch(Ws, dt_t=dt_t, n=n):
            return jax.vmap(
                lambda W: run_program(cfg, dict(P, wind=dict(P["wind"], W=W)), y0, c0, dt_t, n + 1, 1)["y"][
                    -1
                ]
            )(Ws)

        bj = jax.jit(batch)
        t0 = time.perf_counter()
        jax.block_until_ready(bj(Ws))
        b_first = time.perf_counter() - t0
        b_t, _ = _timed(lambda bj=bj: bj(Ws), reps=2)
        tables[dt_t] = (rows, simple, lumped, lut, b_t, b_first)
    out("## The table")
    out()
    out(f"| measure | result at dt = {chosen:g} s | at dt = 0.05 s | target |")
    out("|---|---:|---:|---|")
    cols = [tables[chosen], tables[0.05]]
    for k, (name, _, target) in enumerate(cols[0][0]):
        cells = [
            f"{c[0][k][1]['speed']:.0f} × real time ({c[0][k][1]['run'] / (4 * T / d) * 1e6:.0f} µs per evaluation)"
            for c, d in zip(cols, (chosen, 0.05), strict=True)
        ]
        out(f"| {name} | {cells[0]} | {cells[1]} | {target} |")
    ratio = [c[1]["run"] / c[3]["run"] for c in cols]
    out(f"| VSM run / LUT run (same process) | {ratio[0]:.2f} × | {ratio[1]:.2f} × | ≤ 5 × |")
    agg = [64 * T / c[4] for c in cols]
    out(f"| vmapped batch of 64 runs (winds 13–17 m/s) | {agg[0]:.0f} × real time in aggregate | {agg[1]:.0f} × | ≥ 2 000 × |")  # fmt: skip
    first = [c[1]["first"] for c in cols]
    out(f"| first call of a run (trace + compile + run, simple tether) | {first[0]:.1f} s | {first[1]:.1f} s | ≤ 10 s |")  # fmt: skip
    simple, lumped, b_first = tables[chosen][1], tables[chosen][2], tables[chosen][5]
    import subprocess

    cmd = ["awevsm", "simulate", "megawes", "--duration", "60", "--json"]
    subprocess.run(cmd, capture_output=True, check=False)  # fills the persistent compilation cache
    walls = []
    for _ in range(2):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        walls.append(time.perf_counter() - t0)
    out(f"| warm `awevsm simulate megawes --duration 60` (whole process, its default dt 0.05 s) | {min(walls):.1f} s | | ≤ 5 s |")  # fmt: skip
    out()
    out(f"Trim {t_trim:.1f} s; LUT built on the fly in {t_lut_build:.1f} s (27 × 13 α, β solves); "
        f"batch compile {b_first:.1f} s; lumped first call {lumped['first']:.1f} s.")  # fmt: skip
    out()
    # ----- the Γ solve's designs
    out(f"## The Γ solve per evaluation (a 10 s run at dt = {chosen:g} s, simple tether)")
    out()
    out(
        "| design | µs per evaluation | × real time | Γ iterations per evaluation (after the first) | max scaled residual |"
    )
    out("|---|---:|---:|---:|---:|")
    opts_n = awevsm.TrimOptions(solver=awevsm.SolverOptions())
    designs = [
        ("Newton warm-started, wake along V∞ (vortex system rebuilt per call)",
         setup(kite, awevsm.trim(kite, cond, opts_n), conditions=cond, trim_options=opts_n)),
        ("Newton warm-started, wake along x (cached vortex system)",
         setup(kite, tr, conditions=cond, trim_options=opts, gamma_solve="newton")),
        ("chord loop of awevsm.freeze, warm-started (then Newton)", None),
        ("fast_solve: 1 chord step, then Newton where needed",
         setup(kite, tr, conditions=cond, trim_options=opts, chord_steps=1)),
        ("fast_solve: 2 chord steps, then Newton where needed (default)", (cfg, P, y0, c0, None)),
        ("fast_solve: 3 chord steps, then Newton where needed",
         setup(kite, tr, conditions=cond, trim_options=opts, chord_steps=3)),
    ]  # fmt: skip
    for name, s in designs:
        if s is None:
            c_, P_, y_, k_, _ = setup(kite, tr, conditions=cond, trim_options=opts)
            s = (dataclasses.replace(c_, gamma_solve="chord-loop"), P_, y_, k_, None)
        c_, P_, y_, k_, _ = s
        r = run_case(c_, P_, y_, k_, chosen, 10.0)
        gs = np.asarray(r["out"]["diag"]["gamma_status"])
        out(
            f"| {name} | {r['run'] / (4 * 10.0 / chosen) * 1e6:.0f} | {r['speed']:.0f} | {np.mean(gs[1:, 2]):.1f} | {np.max(gs[:, 1]):.1e} |"
        )
    out()
    # ----- integrators
    out(f"## Integrator: lax.scan RK4 against diffrax (simple tether, 10 s at dt = {chosen:g} s)")
    out()
    out("| integrator | first call [s] | run [s] | × real time |")
    out("|---|---:|---:|---:|")
    for m in ("rk4", "diffrax-rk4"):
        r = run_case(cfg, P, y0, c0, chosen, 10.0, method=m)
        out(f"| {m} | {r['first']:.1f} | {r['run']:.3f} | {r['speed']:.0f} |")
    out()
    # ----- reverse mode through a 60 s run
    out("## Reverse mode through a 60 s run (checkpointed scan)")
    out()
    cond_r = awevsm.TrimConditions.create(kite, reel_out=1.0)
    tr_r = awevsm.trim(kite, cond_r, opts)
    cfg_r, P_r, y_r, c_r, _ = setup(kite, tr_r, conditions=cond_r, trim_options=opts, winch=1.0)
    n60 = int(round(60.0 / chosen))

    def mean_power(W):
        o = run_program(cfg_r, dict(P_r, wind=dict(P_r["wind"], W=W)), y_r, c_r, chosen, n60 + 1, 1)
        return jnp.mean(o["diag"]["power"])

    t0 = time.perf_counter()
    compiled = jax.jit(jax.grad(mean_power)).lower(15.0).compile()
    t_c = time.perf_counter() - t0
    mem = compiled.memory_analysis()
    t_g, g = _timed(lambda: compiled(15.0), reps=2)
    out(f"d(mean power over 60 s)/dW = {float(g):.6e} W/(m/s) at v_r = 1 m/s: compile {t_c:.1f} s, run {t_g:.2f} s, "
        f"XLA temporary memory {mem.temp_size_in_bytes / 1e6:.1f} MB (target: within 2 GB).")  # fmt: skip
    out()
    if a.write:
        from pathlib import Path

        Path(__file__).parent.joinpath("results", "simulate.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
