"""Design optimisation timings (issue 33): one evaluation of the design functions with
their Jacobian against one trim in the same run, the megawes study's convergence time
after compilation, and its first call.

    python benchmarks/bench_optimise.py [--reps 10] [--out benchmarks/results/optimise.md]

The study: megawes at 12 m/s, 8 variables (wing span and chord, HT and VT area, the tails'
arm, the attachment's x, pitch, reel-out), tension ≤ design load, stall ≥ 2°, controls ≤
their range, static margin ≥ 0.02, Cn_β ≥ 0 (docs/design.md). The first call is a fresh
process's: trims, stall angles, the design program's compilation and the search.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

import awevsm
from awevsm.design import optimise, program, setup

VARIABLES = [
    "wing.span",
    "wing.chord",
    "ht.area",
    "vt.area",
    "tails.arm",
    "attachment.x",
    "pitch",
    "reel_out",
]
CONSTRAINTS = ["tension<=design", "stall>=2", "controls<=1", "static_margin>=0.02", "cn_beta>=0"]
W = 12.0


#: The designs measured for the first call (issue 33, "its first call: <= 15 s"), written below
#: the generated tables. Measured on this machine (two cores shared with other jobs) with
#: one-off A/B scripts: the old and the new design program traced and compiled in one
#: process in both orders, or alternating fresh processes of this benchmark's ``--phases``
#: against a ``git archive`` of the previous commit on ``PYTHONPATH``.
NOTES = """
## The first call: what it is made of, and the designs measured

Before this work (commit 8ede6ea; load about 1-2): the study's first call 25.8 s, of which the design
program's first evaluation 13.6 s (trace 6.9 s + XLA compile 9.5 s measured alone, 3.97 MB of StableHLO), the
setup 8.3 s (the start's trims and their programs 4.2 s, the designed-kite program 1.5 s, eager evaluations of
the polars for the control range 1.9 s and of the geometry about 1 s), the search about 4-9 s (15 to 32
evaluations: SLSQP's path changes with the trim programs' rounding, which depends on when they move up a
compile tier). Pieces of the program alone (quick tier, load 1.6): the VSM's aerodynamics with their Jacobian
in the trim unknowns and the variables 2.2 s trace + 4.4 s compile (1.69 MB); the stability derivatives
(a 2-tangent jacfwd in alpha, beta nested in the outer jacfwd: second derivatives through the VSM) 5.1 + 5.2 s
(2.49 MB); the program without the stability rows 1.7 + 6.8 s (2.27 MB).

| design | measured | kept |
|---|---|---|
| the first azimuth's VSM solve gives both the aerodynamics and, by the nested jacfwd, the stability derivatives (the program held two solves there) | trace + compile 15.8 -> 13.4 s (first position in each order), StableHLO 3.97 -> 3.45 MB; values and Jacobian equal to 8e-15 | yes |
| the design program compiled in a background thread while the start is trimmed (XLA releases the GIL) | a fresh process's first call at load 3: setup 10.5 s, then 6.5-7.5 s waiting for the program (it overlaps only where a core is free) | yes |
| the control range's lift slope from the stall search's compiled program instead of eager polar evaluations | control_limits 1.91 -> 0.02 s | yes |
| stop SLSQP at the first iterate where the KKT conditions hold | the study 32 -> 14 evaluations (the 18 after the optimum changed the power in its tenth digit) | yes |
| the search's trims capped at 12 Levenberg-Marquardt iterations (warm starts converge in <= 6) | the 9 failed trims of the study 5.84 -> 2.13 s; the study after compilation 8.2 -> 4.7 s | yes |
| both design programs compiled ahead from the moment the structure is known (stall angles, control ranges and LQR weights made the program's data) | first call 23.1 -> 19.3 s and 26.8 -> 21.7 s in two alternating A/B pairs (load 2.7-3.2) | yes |

Considered, not built: the trim's shared state-Jacobian program gives the stability derivatives' values but
not their derivatives in the design (second derivatives in the geometry and the state), which need a
forward-over-forward pass through the VSM in any form; the derivatives in the variables that move the
geometry need a VSM pass with geometry tangents, which no existing program has. vmap / lax.map over
azimuths: the study has one azimuth (the thesis' form). Splitting the program into parts compiled in
parallel threads: the machine's two cores are shared with other jobs (load 2-5 during these measurements),
so the parts would compete with the main thread's trims; not measured.

The closed-loop constraint (opt-in) roughly doubles the design program (its v_r = 0 trim block and the
linearisation's nested jacfwd through the VSM: the third row of the table above) and adds about 20 s to the
first call; after compilation its study takes an extra trim per evaluation.

**Target not met.** The study's first call in a fresh process with an empty cache (the issue's definition) is
above 15 s on this shared two-core machine (about 21-22 s in the tables above, at the load stated; 50.4 s was
recorded before this work at load 5-6, 25.8 s at load 1-2). The narrower "first evaluation" is not met either:
it ends after setup + wait, about 20 s into the call. With the executable store warm (the second command) the
study takes 8 s. The evaluation/trim ratio and the study after compilation are met.
"""


def _study_bounds(kite):
    span0 = float(np.asarray(kite.params["wing"]["leading_edge"])[-1, 1] * 2)
    chord0 = float(np.asarray(kite.params["wing"]["chord"])[0])
    return {
        "wing.span": (0.7 * span0, 1.6 * span0),
        "wing.chord": (0.7 * chord0, 1.6 * chord0),
    }  # as notebook 06


def _phases(constraints):
    """In this (fresh) process: the study's first call with its phases (setup: the start's
    trims and their programs; the wait for the design program's background compilation;
    the search), then the same study again; printed as one JSON line."""
    import json
    import threading

    from awevsm.design import optimise as _opt_mod  # noqa: F401

    O = sys.modules["awevsm.design.optimise"]
    ph = {"join": 0.0}
    setup_ = O.setup

    def timed_setup(*args, **kw):
        t = time.perf_counter()
        out = setup_(*args, **kw)
        ph["setup"] = time.perf_counter() - t
        return out

    join_ = threading.Thread.join

    def timed_join(self, *args, **kw):
        t = time.perf_counter()
        join_(self, *args, **kw)
        ph["join"] += time.perf_counter() - t

    O.setup, threading.Thread.join = timed_setup, timed_join
    kite = awevsm.load_kite("megawes")
    cond = awevsm.TrimConditions.create(kite, wind=W, reel_out=W / 3)
    t0 = time.perf_counter()
    r = optimise(kite, cond, variables=VARIABLES, constraints=constraints, bounds=_study_bounds(kite))
    first = time.perf_counter() - t0
    O.setup, threading.Thread.join = setup_, join_
    t0 = time.perf_counter()
    r2 = optimise(kite, cond, variables=VARIABLES, constraints=constraints, bounds=_study_bounds(kite))
    again = time.perf_counter() - t0
    print(json.dumps(dict(first=first, again=again, setup=ph.get("setup"), join=ph["join"],
                          evaluations=[r.evaluations, r2.evaluations], iterations=[r.status.iterations, r2.status.iterations],
                          reason=r.status.reason, objective=r.objective,
                          constraints={k: v["value"] for k, v in r.constraints.items()})))  # fmt: skip


def _anatomy(constraint_sets):
    """Trace (lower) and XLA compile times of the design program, in the quick tier, for
    each constraint set (a fresh function object each, so nothing is shared), and its
    StableHLO size."""
    import jax

    from awevsm import _compile

    kite = awevsm.load_kite("megawes")
    cond = awevsm.TrimConditions.create(kite, wind=W, reel_out=W / 3)
    out = []
    for name, cons in constraint_sets:
        d = setup(kite, cond, VARIABLES, cons, bounds=_study_bounds(kite))
        for t in d.ahead or ():
            if t is not None:
                t.join()

        def impl(*args, prob):
            return program.value_and_jacobian(*args, prob)

        f = jax.jit(impl, static_argnames=("prob",), compiler_options=_compile.QUICK)
        t0 = time.perf_counter()
        low = f.lower(kite, cond, d.X, d.z0, d.data, prob=d.prob)
        t_low = time.perf_counter() - t0
        t0 = time.perf_counter()
        low.compile()
        out.append((name, t_low, time.perf_counter() - t0, len(low.as_text()) / 1e6))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--out", default=None)
    ap.add_argument("--phases", default=None, help=argparse.SUPPRESS)  # internal: a fresh process's study
    a = ap.parse_args()
    if a.phases is not None:
        _phases(a.phases.split(";"))
        return
    import json

    load = os.getloadavg()
    kite = awevsm.load_kite("megawes")
    cond = awevsm.TrimConditions.create(kite, wind=W, reel_out=W / 3)
    bounds = _study_bounds(kite)
    span0, chord0 = bounds["wing.span"][0] / 0.7, bounds["wing.chord"][0] / 0.7

    t0 = time.perf_counter()
    r = optimise(kite, cond, variables=VARIABLES, constraints=CONSTRAINTS, bounds=bounds)
    t_first = time.perf_counter() - t0
    n_compiled = program.compiled_count()

    t0 = time.perf_counter()
    r2 = optimise(kite, cond, variables=VARIABLES, constraints=CONSTRAINTS, bounds=bounds)
    t_study = time.perf_counter() - t0

    d = setup(kite, cond, VARIABLES, CONSTRAINTS, bounds=bounds)
    z = d.z0
    X = d.X
    kd, cd = d.point(z)
    t_eval, t_trim = [], []
    for i in range(a.reps):
        zi = z * (1 + 1e-4 * (i + 1))
        kd, cd = d.point(zi)
        t0 = time.perf_counter()
        tr = awevsm.trim(kd, cd, d.prob.options, guess=X[0])
        t_trim.append(time.perf_counter() - t0)
        Xi = np.asarray(tr.x)[None]
        t0 = time.perf_counter()
        out = program.evaluate(kite, cond, Xi, zi, d.data, prob=d.prob)
        np.asarray(out[1])
        t_eval.append(time.perf_counter() - t0)
    te, tt = np.median(t_eval), np.median(t_trim)
    n_after = program.compiled_count()  # before the anatomy below compiles other structures
    # The command line twice in fresh processes sharing an empty on-disk cache
    # (AWEVSM_CACHE_DIR): the first compiles and stores the programs, the second loads them.
    cli = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "AWEVSM_CACHE_DIR": cache}
        cmd = [sys.executable, "-m", "awevsm.cli", "optimise", "megawes", "--vary", ",".join(VARIABLES),
               "--bounds", f"wing.span={0.7 * span0}:{1.6 * span0},wing.chord={0.7 * chord0}:{1.6 * chord0}", "--wind", str(W), "--reel-out", str(W / 3),
               "--json"]  # fmt: skip
        for c in CONSTRAINTS:
            cmd += ["--constraint", c]
        for _ in range(2):
            t0 = time.perf_counter()
            p = subprocess.run(cmd, capture_output=True, text=True, env=env)
            cli.append((time.perf_counter() - t0, p.returncode))
    # Fresh processes: the study's first call in phases, without and with the closed loop.
    fresh = {}
    for key, cons in (("study", CONSTRAINTS), ("closed", CONSTRAINTS + ["closed_loop<=0"])):
        p = subprocess.run(
            [sys.executable, __file__, "--phases", ";".join(cons)], capture_output=True, text=True
        )
        try:
            fresh[key] = json.loads(p.stdout.strip().splitlines()[-1])
        except (IndexError, ValueError):
            fresh[key] = {"error": (p.stderr or p.stdout)[-300:]}
    anatomy = _anatomy([
        ("the study's constraints", CONSTRAINTS),
        ("without the stability rows", CONSTRAINTS[:3]),
        ("the study's and closed_loop<=0", CONSTRAINTS + ["closed_loop<=0"]),
    ])  # fmt: skip
    load_end = os.getloadavg()
    lines = [
        "# Design optimisation timings (benchmarks/bench_optimise.py)",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {platform.system()}, {os.cpu_count()} cores shared "
        f"with other jobs (load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} at the start, "
        f"{load_end[0]:.2f} / {load_end[1]:.2f} / {load_end[2]:.2f} at the end); jax {__import__('jax').__version__}; "
        f"compile policy {awevsm.compile_policy()}; megawes at {W:g} m/s, {len(VARIABLES)} variables, "
        f"constraints {', '.join(CONSTRAINTS)}.",
        "",
        "| quantity | value | target |",
        "|---|---:|---:|",
        f"| one evaluation + Jacobian (median of {a.reps}) | {te * 1e3:.1f} ms | |",
        f"| one trim, warm-started (median of {a.reps}) | {tt * 1e3:.1f} ms | |",
        f"| evaluation / trim | {te / tt:.2f} | ≤ 5 |",
        f"| study, after compilation | {t_study:.1f} s ({r2.status.iterations} iterations, {r2.evaluations} evaluations) | ≤ 60 s |",
        f"| study, first call (this process: compilation included) | {t_first:.1f} s | ≤ 15 s |",
        f"| `awevsm optimise` (the study), a fresh process, empty cache | {cli[0][0]:.1f} s (exit {cli[0][1]}) | |",
        f"| the same command again, the cache warm | {cli[1][0]:.1f} s (exit {cli[1][1]}) | |",
        f"| compiled design programs after both runs | {n_after} (after the first: {n_compiled}) | no growth |",
        f"| power start → optimum | {r.objective_start / 1e6:.3f} → {r.objective / 1e6:.3f} MW (Loyd {r.loyd_bound / 1e6:.3f}) | |",
        f"| status | {r.status.reason}, KKT stationarity {r.kkt['stationarity']:.1e} | |",
        "",
        "The study's first call in a fresh process, in phases (`--phases`: setup = the start's trims, the stall",
        "angles and the designed-kite program with their first compilations; wait = the time the first evaluation",
        "waited for the design program's compilation in its background thread, which started with the setup):",
        "",
        "| constraints | first call | setup | wait | the same study again | evaluations (first, again) | status |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for key, label in (("study", "the study's"), ("closed", "the study's and `closed_loop<=0`")):
        f = fresh[key]
        if "error" in f:
            lines.append(f"| {label} | failed: {f['error']!r} | | | | | |")
            continue
        lines.append(
            f"| {label} | {f['first']:.1f} s | {f['setup']:.1f} s | {f['join']:.1f} s | {f['again']:.1f} s | "
            f"{f['evaluations'][0]}, {f['evaluations'][1]} | {f['reason']}; P {f['objective'] / 1e6:.3f} MW |"
        )
    lines += [
        "",
        "The design program alone (quick tier, a fresh function object each: nothing shared but the trims'",
        "programs), its trace (`jit(...).lower`) and its XLA compilation:",
        "",
        "| design program | trace | compile | StableHLO |",
        "|---|---:|---:|---:|",
    ]
    lines += [f"| {n} | {tl:.1f} s | {tc:.1f} s | {mb:.2f} MB |" for n, tl, tc, mb in anatomy]
    lines.append(NOTES)
    text = "\n".join(lines)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()
