"""How one solve scales with the panel count: building the induction matrix vs the solve.

For N = 20 … 800 panels (the brief asks for 20 … 400; 600 and 800 show where the LU
takes over) (rectangular AR 10 wing, flat sections, α = 5°, V = 20 m/s,
default options: VSM, 5 filaments, wake along V∞) this times, as separate jitted
functions on materialised inputs:

* ``prepare_problem``: geometry, local wind and the induction matrix at the control
  points (``awevsm.vsm.problem.prepare_problem``): O(N²) Biot–Savart kernels;
* ``solve_gamma``: the damped Newton iteration on that input
  (``awevsm.vsm.circulation.solve_gamma``): per step an O(N²) Jacobian and an O(N³) LU solve;
* ``one LU solve``: ``jnp.linalg.solve`` of the N × N Newton matrix, the O(N³) part;
* the full ``awevsm.solve`` (which also builds the induction matrix at the aerodynamic
  centres and computes loads and the Trefftz drag).

Each time is the median of repeated calls (about 0.4 s of calls per point, at least 5),
each call at a fresh α. Writes ``benchmarks/results/scaling.png`` (log–log, with N² and
N³ guides) and ``scaling.md`` (the table).

Usage::

    python benchmarks/bench_scaling.py [--panels 20,30,50,75,100,150,200,300,400,600,800] [--write]
"""

from __future__ import annotations

import os

# One BLAS thread, set before numpy/scipy load OpenBLAS. jaxlib's LU (and numpy's, which
# AeroSandbox uses) call OpenBLAS, whose threaded getrf for N ≳ 128 slowed down 100× or
# more on this shared 2-core machine (threads spinning against other processes):
# measured 0.35 ms → 120 ms for one 150 × 150 LU. Override with OPENBLAS_NUM_THREADS.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import datetime
import platform
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import jaxlib
import numpy as np

# Steady state: awevsm's own programs compiled optimised from their first call
# (awevsm._compile); bench_first_call.py measures the default tiers.
os.environ.setdefault("AWEVSM_COMPILE", "optimised")

import awevsm
from awevsm.vsm.circulation import jacobian, solve_gamma
from awevsm.vsm.problem import prepare_problem, problem_static

V, ALPHA_DEG = 20.0, 5.0
OPTIONS = awevsm.SolverOptions()


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def make_kite(n):
    s = {"name": "wing", "planform": "rectangular", "span": 10.0, "root_chord": 1.0, "panels": n}
    return awevsm.parse_kite({"surfaces": [s]})


def state(alpha_deg):
    return awevsm.State(
        alpha=np.float64(np.deg2rad(alpha_deg)), beta=np.float64(0.0), airspeed=np.float64(V),
        rho=np.float64(1.225), rates=np.zeros(3), controls=np.zeros(0),
    )  # fmt: skip


def timed(fn, make_args, budget=0.4, min_reps=5, max_reps=200):
    jax.block_until_ready(fn(*make_args(0)))  # compile
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*make_args(1)))
    one = time.perf_counter() - t0
    reps = int(np.clip(budget / max(one, 1e-6), min_reps, max_reps))
    ts = []
    for i in range(reps):
        args = make_args(i + 2)
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), reps


def bench(n):
    kite = make_kite(n)
    static = problem_static(kite, OPTIONS)
    build = jax.jit(lambda k, s: prepare_problem(k, s, OPTIONS)[2])
    newton = jax.jit(lambda th: solve_gamma(static, th))
    lu = jax.jit(lambda J, b: jnp.linalg.solve(J, b))
    full = jax.jit(lambda k, s: awevsm.solve(k, s, OPTIONS).CL)

    thetas = {}

    def theta(i):
        if i not in thetas:
            thetas.clear()
            thetas[i] = jax.block_until_ready(build(kite, state(ALPHA_DEG + 1e-3 * i)))
        return thetas[i]

    th0 = theta(0)
    J = jax.block_until_ready(jacobian(static, jnp.zeros(n), th0))
    b = jnp.ones(n)
    t_build, r_build = timed(build, lambda i: (kite, state(ALPHA_DEG + 1e-3 * i)))
    t_newton, r_newton = timed(newton, lambda i: (theta(i),))
    t_lu, _ = timed(lu, lambda i: (J + 1e-9 * i * jnp.eye(n), b))
    t_full, _ = timed(full, lambda i: (kite, state(ALPHA_DEG + 1e-3 * i)))
    iters = int(solve_gamma(static, th0)[1].iterations)
    return dict(
        n=n, build=t_build, newton=t_newton, lu=t_lu, full=t_full, iters=iters, reps=min(r_build, r_newton)
    )


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n = np.array([r["n"] for r in rows], float)
    get = lambda k: np.array([r[k] for r in rows]) * 1e3  # noqa: E731
    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.loglog(n, get("full"), "o-", color="k", label="full solve (awevsm.solve)")
    ax.loglog(n, get("build"), "s-", color="C0", label="induction matrix at control points (prepare_problem)")
    ax.loglog(n, get("newton"), "^-", color="C3", label="Newton iteration (solve_gamma)")
    ax.loglog(n, get("lu"), "v--", color="C1", label="one LU solve of the N×N Newton matrix")
    mid = int(np.argmin(np.abs(n - 100)))
    for k, style, lab, curve, i in ((2, ":", "∝ N²", "build", mid), (3, "-.", "∝ N³", "lu", len(n) - 1)):
        ax.loglog(n, get(curve)[i] * (n / n[i]) ** k, style, color="0.6", lw=1, label=lab)
    for r in rows:
        if r["iters"] != 3:
            ax.annotate(f"{r['iters']} it.", (r["n"], r["newton"] * 1e3), textcoords="offset points", xytext=(4, -10),
                        fontsize=7, color="C3")  # fmt: skip
    ax.set_xticks(n)
    ax.set_xticklabels([str(int(x)) for x in n], fontsize=7)
    ax.minorticks_off()
    cross = [r["n"] for r in rows if r["newton"] > r["build"]]
    if cross:
        ax.axvline(cross[0], color="C3", lw=0.8, alpha=0.5)
        ax.text(
            cross[0],
            ax.get_ylim()[0] * 1.5,
            f"  Newton > matrix build from N = {cross[0]}",
            color="C3",
            fontsize=8,
        )
    ax.set_xlabel("spanwise panels N")
    ax.set_ylabel("time per call [ms]")
    ax.set_title("awevsm: time of one solve vs panel count (VSM, 5 filaments, wake along V∞)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.savefig(path, dpi=130)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--panels", default="20,30,50,75,100,150,200,300,400,600,800")
    ap.add_argument(
        "--write", action="store_true", help="write benchmarks/results/scaling.png and scaling.md"
    )
    args = ap.parse_args(argv)
    load0, t0 = os.getloadavg(), time.perf_counter()
    jax.block_until_ready(jax.jit(lambda x: x + 1)(jnp.zeros(2)))
    rows = []
    for n in (int(x) for x in args.panels.split(",")):
        log(f"{n} panels ...")
        rows.append(bench(n))
    cpu = next(
        (
            ln.split(":", 1)[1].strip()
            for ln in Path("/proc/cpuinfo").read_text().splitlines()
            if ln.startswith("model name")
        ),
        "unknown",
    )
    lines = [
        "# awevsm: time of one solve against the panel count",
        "",
        f"- date: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}",
        f"- CPU: {cpu}; {os.cpu_count()} cores; python {platform.python_version()}; jax {jax.__version__}, "
        f"jaxlib {jaxlib.__version__} (cpu, float64)",
        f"- command: `python benchmarks/bench_scaling.py {' '.join(sys.argv[1:])}`; "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')} (see the script's header)",
        f"- case: rectangular wing, span 10 m, chord 1 m, flat sections, α ≈ {ALPHA_DEG:g}°, V = {V:g} m/s; {OPTIONS}",
        "- load average (1/5/15 min) at start: " + " / ".join(f"{x:.2f}" for x in load0)
        + ", at end: " + " / ".join(f"{x:.2f}" for x in os.getloadavg()) + " (shared machine)",
        "- medians of repeated jitted calls on materialised inputs, each call at a fresh α; figure: `scaling.png`",
        "",
        "| N | prepare_problem [ms] | solve_gamma [ms] | Newton iterations | one LU solve [ms] | full solve [ms] "
        "| Newton / matrix build | rest of the solve [ms] |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]  # fmt: skip
    for r in rows:
        rest = r["full"] - r["build"] - r["newton"]
        lines.append(
            f"| {r['n']} | {r['build'] * 1e3:.3f} | {r['newton'] * 1e3:.3f} | {r['iters']} | {r['lu'] * 1e3:.3f} "
            f"| {r['full'] * 1e3:.3f} | {r['newton'] / r['build']:.2f} | {rest * 1e3:.3f} |"
        )
    cross = [r["n"] for r in rows if r["newton"] > r["build"]]
    lines += [
        "",
        "*rest of the solve* = full − prepare_problem − solve_gamma: the induction matrix at the aerodynamic centres, "
        "the loads and the Trefftz-plane drag (another O(N²) build), plus fusion differences between the pieces.",
        "",
        (
            f"The Newton iteration costs more than building the induction matrix from N = {cross[0]} on."
            if cross
            else "Building the induction matrix costs more than the Newton iteration at every N measured."
        ),
        f"Total benchmark time: {time.perf_counter() - t0:.0f} s.",
    ]
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.write:
        out = Path(__file__).resolve().parent / "results"
        out.mkdir(parents=True, exist_ok=True)
        (out / "scaling.md").write_text(text)
        plot(rows, out / "scaling.png")
        log(f"wrote {out / 'scaling.md'} and {out / 'scaling.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
