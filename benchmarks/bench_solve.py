"""Timing benchmark of one VSM solve (``awevsm.solve``) and its ``jax.jacfwd``.

Prints a Markdown table: for each panel count the first-call (trace + compile) time,
the median time of one solve after compilation, the Newton iterations, the median time
of the jitted ``jax.jacfwd`` of the six coefficients with respect to (α, β, p̂, q̂, r̂)
and, measured in the same run, a naive jitted Newton prototype (BASELINE) that solves
the same residual with the Jacobian from ``jax.jacfwd`` each step, no line search and a
fixed 6 iterations. The project's targets are printed beside the numbers.

Cases: a rectangular wing, span 20 m, chord 1 m, thin airfoil, V = 20 m/s. The
20-panel row is the public reference case (α = 30°); the other rows are at α = 5°.
Each timed call gets a different α (a fresh state), so no result can be reused.

Usage::

    python benchmarks/bench_solve.py [--panels 20,31,100,200] [--reps 50] [--write]
                                     [--profile] [--runtime]

``--write`` also writes the output to ``benchmarks/results/bench_solve.md``.
``--profile`` adds a breakdown of one solve (geometry, induction matrices, Newton,
loads) at 31 and 100 panels, from jitted prefixes of the solve pipeline.
``--runtime`` adds the solve times in child processes under other runtime settings:
synchronous CPU dispatch (``JAX_CPU_ENABLE_ASYNC_DISPATCH=false``), the process pinned
to one core, and both. They change how a call reaches the XLA executable, not
what it computes (the table reports the children's largest |ΔCL| against the parent).
"""

from __future__ import annotations

import argparse
import collections
import datetime
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

if os.environ.get("AWEVSM_BENCH_PIN"):  # before jax starts its thread pools
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

import jax
import jax.numpy as jnp
import jaxlib
import numpy as np
from jax import lax

# Steady state: awevsm's own programs compiled optimised from their first call
# (awevsm._compile); bench_first_call.py measures the default tiers.
os.environ.setdefault("AWEVSM_COMPILE", "optimised")

import awevsm  # enables float64 (before any array is created)
from awevsm.vsm import polars as _polars
from awevsm.vsm.circulation import induced, residual, residual_scale, solve_gamma
from awevsm.vsm.geometry import build_panels, reference_values
from awevsm.vsm.induction import aic_at_points
from awevsm.vsm.loads import coefficients, panel_forces
from awevsm.vsm.problem import prepare_problem, prepare_solve, problem_static
from awevsm.vsm.state import local_wind

COEFS = ("CL", "CD", "CY", "Cl", "Cm", "Cn")
AIRSPEED, RHO = 20.0, 1.225
REF_PANELS, REF_ALPHA_DEG, OTHER_ALPHA_DEG = 20, 30.0, 5.0
D_ALPHA = 1e-4  # rad, α step between timed calls
BASELINE_ITERS = 6

# Targets of the project and the public reference (20-panel case, authors' machines).
T_SOLVE_MS = {31: 0.15, 100: 1.0}
T_JAC_RATIO = 3.0
T_FIRST_S = 3.0
PUBLIC_REF_MS = {"Julia VSM": 0.42, "Python VSM": 32.0}

OPTIONS = awevsm.SolverOptions(model="VSM")


def log(*a):
    print(*a, file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- cases


def make_kite(n: int) -> awevsm.Kite:
    surface = {"name": "wing", "planform": "rectangular", "span": 20.0, "root_chord": 1.0}
    return awevsm.parse_kite({"surfaces": [{**surface, "panels": n, "airfoil": "thin"}]})


def make_state(alpha, beta=0.0, rates=None) -> awevsm.State:
    """A State built from arrays directly (State.create validates on the Python side)."""
    return awevsm.State(
        alpha=jnp.asarray(alpha, dtype=float),
        beta=jnp.asarray(beta, dtype=float),
        airspeed=jnp.asarray(AIRSPEED),
        rho=jnp.asarray(RHO),
        rates=jnp.zeros(3) if rates is None else jnp.asarray(rates, dtype=float),
        controls=jnp.zeros(0),
    )


def case_alpha(n: int) -> float:
    return np.deg2rad(REF_ALPHA_DEG if n == REF_PANELS else OTHER_ALPHA_DEG)


def _wait(out):
    """Block until ``out`` is computed. A concrete Result is computed when
    ``awevsm.solve`` returns; reading Γ is the cost of using one field.
    ``jax.block_until_ready`` would make all 18 of its lazy fields (about 60 µs, the
    "Reading a result" table)."""
    if isinstance(out, awevsm.Result):
        np.asarray(out.gamma)
    else:
        jax.block_until_ready(out)


def timed(fn, args_list) -> np.ndarray:
    """Wall time [s] of ``fn(*args)`` for each args tuple, blocking on the result."""
    out = np.empty(len(args_list))
    for i, args in enumerate(args_list):
        t0 = time.perf_counter()
        _wait(fn(*args))
        out[i] = time.perf_counter() - t0
    return out


# ------------------------------------------------------------------ awevsm functions


def solve_fn(kite, state):
    return awevsm.solve(kite, state, OPTIONS)


def coefs_of_x(x, kite):
    """The six coefficients as a function of x = (α, β, p̂, q̂, r̂)."""
    r = awevsm.solve(kite, make_state(x[0], x[1], x[2:5]), OPTIONS)
    return jnp.stack([getattr(r, c) for c in COEFS])


jac_fn = jax.jit(jax.jacfwd(coefs_of_x))


# ----------------------------------------------------------------------- baseline


def _loads(kite, state, options, panels, ref, problem, static, gamma):
    """The post-processing of ``awevsm.vsm.solve.solve_jitted`` (coefficients from Γ), for kites
    without controls. The Checks table compares its CL with awevsm's."""
    u_cp = problem.v_cp + induced(problem.aic, gamma)
    alpha_cp = jnp.arctan2(jnp.sum(u_cp * panels.z_hat, -1), jnp.sum(u_cp * panels.x_hat, -1))
    _, cd, cm = _polars.evaluate(kite.polars, static.index, alpha_cp, problem.delta, static.weight)
    aic_ac = aic_at_points(panels.ac, kite, panels, state, options, on_ac=True)
    u_ac = local_wind(panels.ac, state, ref) + induced(aic_ac, gamma)
    f, m_sec = panel_forces(panels, gamma, u_ac, u_cp, cd, cm, state.rho)
    force = jnp.sum(f, axis=0)
    moment = jnp.sum(jnp.cross(panels.ac - ref["point"][None, :], f) + m_sec, axis=0)
    q_inf = 0.5 * state.rho * state.airspeed**2
    return coefficients(force, moment, state.alpha, state.beta, q_inf, ref)


def make_baseline(kite):
    """Naive jitted Newton prototype: AIC rebuilt per call, J = jacfwd(residual) each
    step, full steps (no line search), a fixed number of iterations; same loads."""
    static = problem_static(kite, OPTIONS)

    @jax.jit
    def baseline(kite, state):
        panels, ref, problem = prepare_problem(kite, state, OPTIONS)
        F = lambda g: residual(static, g, problem)  # noqa: E731

        def step(_, g):
            return g - jnp.linalg.solve(jax.jacfwd(F)(g), F(g))

        gamma = lax.fori_loop(0, BASELINE_ITERS, step, jnp.zeros(panels.n))
        coef = _loads(kite, state, OPTIONS, panels, ref, problem, static, gamma)
        return {c: coef[c] for c in COEFS}, gamma

    @jax.jit
    def scaled_residual(kite, state, gamma):
        _, _, problem = prepare_problem(kite, state, OPTIONS)
        return jnp.max(jnp.abs(residual(static, gamma, problem))) / residual_scale(problem)

    return baseline, scaled_residual


# ---------------------------------------------------------------------- benchmark


def bench_case(n: int, reps: int) -> dict:
    kite = make_kite(n)
    a0 = case_alpha(n)
    alphas = a0 + D_ALPHA * np.arange(1, reps + 4)
    states = [(kite, make_state(a)) for a in alphas]
    xs = [(jnp.array([a, 0.0, 0.0, 0.0, 0.0]), kite) for a in alphas]
    s0 = make_state(a0)

    # First calls (trace + compile + run), in a fixed order: solve, jacfwd, BASELINE.
    t0 = time.perf_counter()
    r0 = jax.block_until_ready(solve_fn(kite, s0))
    first = time.perf_counter() - t0
    x0 = jnp.array([a0, 0.0, 0.0, 0.0, 0.0])
    t0 = time.perf_counter()
    jac0 = jax.block_until_ready(jac_fn(x0, kite))
    first_jac = time.perf_counter() - t0
    baseline, scaled_residual = make_baseline(kite)
    t0 = time.perf_counter()
    b0, g_b = jax.block_until_ready(baseline(kite, s0))
    first_base = time.perf_counter() - t0

    # Timed calls, interleaved (solve, jacfwd, BASELINE for each α) so that load from
    # other processes affects the three alike; the first 3 rounds are warm-up.
    t = np.empty((3, reps + 3))
    for i in range(reps + 3):
        t[0, i] = timed(solve_fn, [states[i]])[0]
        t[1, i] = timed(jac_fn, [xs[i]])[0]
        t[2, i] = timed(baseline, [states[i]])[0]
    t_solve, t_jac, t_base = np.median(t[:, 3:], axis=1)
    spread = np.percentile(t[0, 3:], [10, 90])

    return dict(
        n=n, alpha_deg=float(np.rad2deg(a0)), first=first, solve=t_solve,
        spread=spread, iters=int(r0.iterations), converged=bool(r0.converged), residual=float(r0.residual),
        jac=t_jac, first_jac=first_jac, jac_finite=bool(np.all(np.isfinite(jac0))),
        base=t_base, first_base=first_base,
        base_residual=float(scaled_residual(kite, s0, g_b)),
        dCL=abs(float(b0["CL"]) - float(r0.CL)), CL=float(r0.CL), CD=float(r0.CD),
    )  # fmt: skip


# ------------------------------------------------------------------------ runtime

#: Child-process configurations of ``--runtime``: (label, extra environment).
RUNTIMES = (
    ("default (asynchronous dispatch, all cores)", {}),
    ("`JAX_CPU_ENABLE_ASYNC_DISPATCH=false`", {"JAX_CPU_ENABLE_ASYNC_DISPATCH": "false"}),
    ("pinned to one core (asynchronous dispatch)", {"AWEVSM_BENCH_PIN": "1"}),
    ("`JAX_CPU_ENABLE_ASYNC_DISPATCH=false`, pinned to one core",
     {"JAX_CPU_ENABLE_ASYNC_DISPATCH": "false", "AWEVSM_BENCH_PIN": "1"}),
)  # fmt: skip


RUNTIME_REPS = 300


def solve_times(panels: list[int], reps: int) -> dict:
    """Median, p10, p90 [ms] of one solve and its CL, per panel count (child mode)."""
    out = {}
    for n in panels:
        kite = make_kite(n)
        alphas = case_alpha(n) + D_ALPHA * np.arange(1, reps + 4)
        r0 = jax.block_until_ready(solve_fn(kite, make_state(case_alpha(n))))
        t = timed(solve_fn, [(kite, make_state(a)) for a in alphas])[3:] * 1e3
        out[n] = dict(med=float(np.median(t)), p10=float(np.percentile(t, 10)),
                      p90=float(np.percentile(t, 90)), CL=float(r0.CL))  # fmt: skip
    return out


def runtime_rows(panels: list[int], reps: int) -> list[tuple[str, dict]]:
    rows = []
    for label, env in RUNTIMES:
        cmd = [
            sys.executable,
            __file__,
            "--child",
            "--panels",
            ",".join(map(str, panels)),
            "--reps",
            str(reps),
        ]
        proc = subprocess.run(cmd, env={**os.environ, **env}, capture_output=True, text=True, check=True)
        data = json.loads(proc.stdout.strip().splitlines()[-1])
        rows.append((label, {int(k): v for k, v in data.items()}))
    return rows


def fmt_runtime(rows, parent: dict, reps: int) -> list[str]:
    panels = sorted(rows[0][1])
    out = ["| runtime setting | " + " | ".join(f"{n} panels [ms]" for n in panels) + " | targets (31 / 100 panels) |",
           "|---|" + "---:|" * len(panels) + "---|"]  # fmt: skip
    for label, data in rows:
        cells = [f"{data[n]['med']:.3f} ({data[n]['p10']:.3f}–{data[n]['p90']:.3f})" for n in panels]
        status = ", ".join(
            f"{n}: {'met' if data[n]['med'] <= lim else 'not met'}"
            for n, lim in T_SOLVE_MS.items()
            if n in data
        )
        out.append(f"| {label} | " + " | ".join(cells) + f" | {status or '–'} |")
    dcl = max(abs(data[n]["CL"] - parent[n]) for _, data in rows for n in panels if n in parent)
    out += ["", f"Median (p10–p90) of one solve over {reps} calls, each setting in its own process (solves "
            f"only, not interleaved with jacfwd and BASELINE as above); max |ΔCL| against this process: {dcl:.1e}."]  # fmt: skip
    return out


# ------------------------------------------------------------------------ profile


def profile_case(n: int, reps: int) -> tuple[list[tuple[str, float, float, str]], float]:
    """Cost of the stages of one solve, from jitted prefixes of the pipeline.

    Each prefix returns its outputs (so they are materialised, as in the full solve);
    a stage's cost is the difference of consecutive prefix medians. All functions are
    timed interleaved (round-robin) so that machine drift hits them alike.
    """
    kite = make_kite(n)
    o = OPTIONS
    static = problem_static(kite, o)

    def p0(kite, s):
        return s.alpha * 1.0

    def p1(kite, s):
        panels = build_panels(kite)
        ref = reference_values(kite, panels)
        cp = panels.control_points(o.model)
        return panels, ref, cp, local_wind(cp, s, ref)

    def p2(kite, s):
        return prepare_solve(kite, s, o)

    def p3(kite, s):
        panels, ref, problem, aic_ac, wake_ac = prepare_solve(kite, s, o)
        return solve_gamma(static, problem), aic_ac, wake_ac

    def p5(kite, s):
        return solve_fn(kite, s)

    alphas = np.deg2rad(OTHER_ALPHA_DEG) + D_ALPHA * np.arange(reps + 1)
    states = [make_state(a) for a in alphas]

    # Isolated kernels, inputs materialised (no fusion with the geometry build).
    panels = jax.jit(build_panels)(kite)
    n = panels.n
    cp = jnp.concatenate([panels.control_points(o.model), panels.ac])
    own = np.zeros((2 * n, n), dtype=bool)
    own[n:] = np.eye(n, dtype=bool)
    aic = jax.jit(lambda pts, panels, kite, s: aic_at_points(pts, kite, panels, s, o, on_ac=own))
    ident = jax.jit(lambda pts, panels, kite, s: pts * 1.0)
    problem = jax.jit(lambda kite, s: prepare_problem(kite, s, o)[2])(kite, states[0])
    newton = [
        jax.jit(lambda th, k=k: solve_gamma(problem_static(kite, awevsm.SolverOptions(max_iter=k)), th)[0])
        for k in (1, 3)
    ]

    # Everything timed round-robin, so that load from other processes hits all alike.
    fns = [(jax.jit(f), None) for f in (p0, p1, p2, p3)] + [(p5, None)]
    fns += [
        (aic, (cp, panels, kite, states[0])),
        (ident, (cp, panels, kite, states[0])),
        (newton[0], (problem,)),
        (newton[1], (problem,)),
    ]
    for f, args in fns:
        jax.block_until_ready(f(*(args or (kite, states[0]))))
    t = np.empty((len(fns), reps))
    for i in range(reps):
        for j, (f, args) in enumerate(fns):
            t[j, i] = timed(f, [args or (kite, states[i + 1])])[0]
    med = np.median(t, axis=1) * 1e3
    iters = int(solve_fn(kite, states[0]).iterations)
    iso = dict(aic=med[5], ident=med[6], newton1=med[7], newton3=med[8])

    total = med[4]
    stages = [
        ("dispatch (jit call with the solve's arguments, trivial body)", med[0], ""),
        ("geometry: panels, reference values, control points, local wind", med[1] - med[0], ""),
        ("induction matrices at the control points (+ VSM self-term) and the aerodynamic centres, one kernel over 2N points", med[2] - med[1],
         f"isolated, geometry as input: {iso['aic'] - iso['ident']:.3f} ms"),
        (f"Newton solve ({iters} iterations + initial residual)", med[3] - med[2],
         f"isolated: {(iso['newton3'] - iso['newton1']) / 2:.3f} ms per iteration"),
        ("loads: polars, panel forces, coefficients, Trefftz drag, Result", med[4] - med[3], ""),
    ]  # fmt: skip
    return [(name, ms, ms / total, note) for name, ms, note in stages], total


def in_program_cost(n: int, reps: int, k: int = 11) -> tuple[float, float]:
    """(one standalone call, cost per solve inside one program) [ms].

    The second is ``(t(k) − t(1)) / (k − 1)`` for a jitted ``lax.fori_loop`` of k solves,
    each of a kite whose float parameters are scaled by (1 + 1e-12·acc), acc depending on
    the previous solve, so that XLA can hoist nothing out of the loop. The difference
    between the two is what a call costs beyond computing.
    """
    kite = make_kite(n)

    def many(kite, a, count):
        def body(i, acc):
            scaled = jax.tree_util.tree_map(
                lambda x: x * (1 + 1e-12 * acc) if jnp.issubdtype(x.dtype, jnp.floating) else x, kite
            )
            return acc + awevsm.solve(scaled, make_state(a + 1e-6 * i + 1e-9 * acc), OPTIONS).CL

        return lax.fori_loop(0, count, body, 0.0)

    fns = [jax.jit(lambda kite, a, c=c: many(kite, a, c)) for c in (1, k)]
    a0 = np.deg2rad(OTHER_ALPHA_DEG)
    for f in fns:
        jax.block_until_ready(f(kite, a0))
    t = np.empty((2, reps))
    for i in range(reps):
        for j, f in enumerate(fns):
            t[j, i] = timed(f, [(kite, a0 + D_ALPHA * i)])[0]
    t1, tk = np.median(t, axis=1) * 1e3
    return t1, (tk - t1) / (k - 1)


#: ``--profile``: ways of reading a solved Result, (label, function of the Result).
READS = (
    ("`np.asarray(r.CL)`", lambda r: np.asarray(r.CL)),
    ("`float(r.CL)`", lambda r: float(r.CL)),
    ("`r.CL.item()`", lambda r: r.CL.item()),
    ("`jax.device_get(r.CL)`", lambda r: jax.device_get(r.CL)),
    ("`jax.block_until_ready(r)` (all 18 arrays, already computed)", lambda r: jax.block_until_ready(r)),
    (
        "`jax.tree_util.tree_map(np.asarray, r)` (all 18 arrays)",
        lambda r: jax.tree_util.tree_map(np.asarray, r),
    ),
    ("`jax.device_get(r)` (all 18 arrays)", lambda r: jax.device_get(r)),
)


def read_costs(n: int, reps: int) -> list[tuple[str, float]]:
    """Median time [µs] of each way of reading a Result (``READS``), each timed on a
    fresh, already computed Result whose fields have not been read (``awevsm.solve``
    makes a field, a NumPy view of the result's one buffer, when it is first read)."""
    kite = make_kite(n)
    alphas = case_alpha(n) + D_ALPHA * np.arange(1, reps + 1)
    t = np.empty((len(READS), reps))
    for i, a in enumerate(alphas):
        for j, (_, read) in enumerate(READS):
            r = solve_fn(kite, make_state(a))  # computed on return (unpack reads the buffer)
            t0 = time.perf_counter()
            read(r)
            t[j, i] = time.perf_counter() - t0
    med = np.median(t[:, min(50, reps // 2) :], axis=1) * 1e6
    return [(label, float(m)) for (label, _), m in zip(READS, med, strict=True)]


def kernel_times(n: int, reps: int, top: int = 12) -> tuple[list[tuple[str, float, float]], int]:
    """Per-kernel time of one solve [µs], from XLA:CPU's own trace events.

    The solve is compiled with ``xla_cpu_enable_xprof_traceme`` (an option of this one
    executable) and run under ``jax.profiler.trace``; every kernel (thunk) is then an
    event named after its HLO instruction. Returns the ``top`` kernels by time per
    solve as (name, µs per solve, calls per solve), and the number of distinct
    kernels. Tracing adds roughly 0.5 µs to every kernel call, so small kernels read
    dearer than they are; use it to find the large ones.
    """
    kite = make_kite(n)
    f = jax.jit(
        lambda k, s: awevsm.solve(k, s, OPTIONS), compiler_options={"xla_cpu_enable_xprof_traceme": True}
    )
    states = [make_state(case_alpha(n) + D_ALPHA * i) for i in range(reps)]
    for st in states[:50]:
        jax.block_until_ready(f(kite, st))
    d = tempfile.mkdtemp(prefix="awevsm_trace_")
    try:
        with jax.profiler.trace(d):
            for st in states:
                jax.block_until_ready(f(kite, st))
        data = jax.profiler.ProfileData.from_file(str(next(Path(d).rglob("*.xplane.pb"))))
    finally:
        shutil.rmtree(d, ignore_errors=True)
    total, count = collections.Counter(), collections.Counter()
    for plane in data.planes:
        for line in plane.lines:
            for ev in line.events:
                total[ev.name] += ev.duration_ns
                count[ev.name] += 1
    # Kernel events carry HLO instruction names (lower case); the runtime's own spans do
    # not. Loops and conditionals contain kernels that are counted on their own.
    hlo = [k for k in total if re.fullmatch(r"[a-z][a-z0-9_\-]*(\.\d+)?", k)
           and not k.startswith(("while", "cond"))]  # fmt: skip
    rows = sorted(((k, total[k] / reps / 1e3, count[k] / reps) for k in hlo), key=lambda r: -r[1])
    return rows[:top], len(hlo)


# ------------------------------------------------------------------------- output


def machine_header(args, load_start, load_end) -> list[str]:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    dev = jax.devices()[0]
    return [
        "# awevsm solve benchmark",
        "",
        f"- date: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}",
        f"- jax {jax.__version__}, jaxlib {jaxlib.__version__}, device {dev.platform} "
        f"({dev.device_kind}), x64 {jax.config.jax_enable_x64}",
        f"- CPU: {cpu}; cores: {os.cpu_count()} ({usable} usable by this process)",
        f"- python {platform.python_version()}, {platform.system()} {platform.release()}",
        f"- command: `python benchmarks/bench_solve.py {' '.join(sys.argv[1:])}`",
        f"- options: {OPTIONS}",
        f"- case: rectangular wing, span 20 m, chord 1 m, thin airfoil, V = {AIRSPEED} m/s; "
        f"α = {REF_ALPHA_DEG:g}° at {REF_PANELS} panels (public reference case), "
        f"{OTHER_ALPHA_DEG:g}° otherwise; every timed call has a different α (+{D_ALPHA:g} rad per call)",
        f"- {args.reps} timed calls per median, after 3 warm-up calls; solve, jacfwd and BASELINE "
        "calls interleaved; times are wall clock around `jax.block_until_ready`",
        "- load average (1/5/15 min) at start: "
        + " / ".join(f"{x:.2f}" for x in load_start)
        + ", at end: "
        + " / ".join(f"{x:.2f}" for x in load_end)
        + " (the benchmark itself adds about 1; other processes may share the machine)",
    ]


def fmt_table(rows) -> list[str]:
    out = [
        "| panels | α [°] | first call [s] | solve [ms] | iterations | jacfwd [ms] | jacfwd / solve "
        "| BASELINE [ms] | speed-up vs BASELINE |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        out.append(
            f"| {r['n']} | {r['alpha_deg']:g} | {r['first']:.2f} | {r['solve'] * 1e3:.3f} | {r['iters']} "
            f"| {r['jac'] * 1e3:.3f} | {r['jac'] / r['solve']:.2f} | {r['base'] * 1e3:.3f} "
            f"| {r['base'] / r['solve']:.2f}× |"
        )
    return out


def fmt_targets(rows) -> list[str]:
    by_n = {r["n"]: r for r in rows}
    mark = lambda ok: "**met**" if ok else "**not met**"  # noqa: E731
    out = ["| target | measured | status |", "|---|---:|---|"]
    for n, lim in T_SOLVE_MS.items():
        if n in by_n:
            ms = by_n[n]["solve"] * 1e3
            out.append(f"| one VSM solve ≤ {lim:g} ms at {n} panels | {ms:.3f} ms | {mark(ms <= lim)} |")
        else:
            out.append(f"| one VSM solve ≤ {lim:g} ms at {n} panels | not measured | – |")
    for r in rows:
        q = r["jac"] / r["solve"]
        out.append(
            f"| jacfwd ≤ {T_JAC_RATIO:g}× one solve, {r['n']} panels | {q:.2f}× | {mark(q <= T_JAC_RATIO)} |"
        )
    for r in rows:
        out.append(
            f"| first call ≤ {T_FIRST_S:g} s, {r['n']} panels | {r['first']:.2f} s | {mark(r['first'] <= T_FIRST_S)} |"
        )
    return out


def fmt_public(rows) -> list[str]:
    by_n = {r["n"]: r for r in rows}
    here = f"{by_n[REF_PANELS]['solve'] * 1e3:.3f} ms" if REF_PANELS in by_n else "not measured"
    refs = ", ".join(f"{k} {v:g} ms" for k, v in PUBLIC_REF_MS.items())
    return [
        f"Public reference, {REF_PANELS}-panel case (α = {REF_ALPHA_DEG:g}°): {refs}, measured by their "
        f"authors on their machines (not this machine). awevsm here: {here}.",
    ]


def fmt_checks(rows) -> list[str]:
    out = ["| panels | solve p10–p90 [ms] | converged | residual ‖F‖∞/(Vc) | CL | CD | jacfwd finite | first jacfwd call [s] "
           f"| BASELINE first call [s] | BASELINE residual ({BASELINE_ITERS} it.) | \\|ΔCL\\| vs BASELINE |",
           "|---:|---:|---|---:|---:|---:|---|---:|---:|---:|---:|"]  # fmt: skip
    for r in rows:
        out.append(
            f"| {r['n']} | {r['spread'][0] * 1e3:.3f}–{r['spread'][1] * 1e3:.3f} | {r['converged']} | {r['residual']:.1e} | {r['CL']:.6f} | {r['CD']:.6f} "
            f"| {r['jac_finite']} | {r['first_jac']:.2f} | {r['first_base']:.2f} | {r['base_residual']:.1e} "
            f"| {r['dCL']:.1e} |"
        )
    return out


def fmt_profile(n, stages, total) -> list[str]:
    out = [
        f"### {n} panels (one solve: {total:.3f} ms)",
        "",
        "| stage | ms | share | note |",
        "|---|---:|---:|---|",
    ]
    for name, ms, share, note in stages:
        out.append(f"| {name} | {ms:.3f} | {100 * share:.0f} % | {note} |")
    return out + [""]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--panels", default="20,31,100,200", help="comma-separated panel counts")
    ap.add_argument("--reps", type=int, default=50, help="timed calls per median (≥ 50 recommended)")
    ap.add_argument("--write", action="store_true", help="write benchmarks/results/bench_solve.md")
    ap.add_argument("--profile", action="store_true", help="add a stage breakdown at 31 and 100 panels")
    ap.add_argument("--runtime", action="store_true", help="add solve times under other JAX runtime settings")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    panels = [int(p) for p in args.panels.split(",") if p.strip()]
    if args.reps < 1 or not panels or min(panels) < 1:
        ap.error("--reps and --panels must be positive")
    if args.child:
        print(json.dumps(solve_times(panels, args.reps)))
        return 0

    jax.config.update("jax_enable_compilation_cache", False)  # first-call times are real compiles
    jax.block_until_ready(jax.jit(lambda x: x + 1.0)(jnp.zeros(3)))  # backend start-up, not counted

    t_start = time.perf_counter()
    load_start = os.getloadavg()
    rows = []
    for n in panels:
        log(f"benchmarking {n} panels ...")
        rows.append(bench_case(n, args.reps))

    lines = machine_header(args, load_start, os.getloadavg()) + [""]
    lines += ["## Results", ""] + fmt_table(rows) + [""]
    lines += [
        "Columns: *first call* is the first `awevsm.solve` call for that panel count (tracing + "
        "compilation + one solve); *solve* is the median of one jitted solve after compilation; "
        "*jacfwd* is the median of `jax.jit(jax.jacfwd(f))` of (CL, CD, CY, Cl, Cm, Cn) with respect "
        "to (α, β, p̂, q̂, r̂); *BASELINE* is the median of a naive jitted Newton prototype in this "
        f"script (same residual, J = `jax.jacfwd(residual)` each step, no line search, a fixed "
        f"{BASELINE_ITERS} iterations in `lax.fori_loop`, induction matrix rebuilt per call, same loads); "
        "*speed-up* = BASELINE / solve.",
        "",
        "## Targets",
        "",
    ]
    lines += fmt_targets(rows) + [""] + fmt_public(rows) + [""]
    lines += ["## Checks", ""] + fmt_checks(rows) + [""]
    bad = [r["n"] for r in rows if not r["converged"] or not r["jac_finite"] or r["dCL"] > 1e-9]
    if bad:
        lines += [
            f"**Warning**: at {bad} panels awevsm did not converge, jacfwd is not finite or BASELINE "
            "disagrees with awevsm (|ΔCL| > 1e-9: the BASELINE's copy of the loads may be out of date).",
            "",
        ]

    if args.profile:
        lines += [
            "## Where the time of one solve goes",
            "",
            "Stage cost = difference of the medians of jitted prefixes of the solve pipeline (each "
            "returns its outputs), timed interleaved; *isolated* = the kernel jitted alone on "
            "materialised inputs, less the cost of a trivial jit with the same inputs.",
            "",
        ]
        for n in (31, 100):
            log(f"profiling {n} panels ...")
            stages, total = profile_case(n, max(args.reps, 200))
            lines += fmt_profile(n, stages, total)
        lines += [
            "### Cost per solve inside one program",
            "",
            "A jitted `lax.fori_loop` of 11 solves of slightly perturbed kites (nothing can be hoisted), "
            "against the same program with one solve: the difference per extra solve is what a solve "
            "computes; the rest of a standalone call is dispatch, the hand-off to XLA's threads and the "
            "output buffers.",
            "",
            "| panels | standalone call [ms] | per solve inside one program [ms] |",
            "|---:|---:|---:|",
        ]
        for n in (31, 100):
            t1, per = in_program_cost(n, max(args.reps, 100))
            lines.append(f"| {n} | {t1:.3f} | {per:.3f} |")
        lines += [
            "",
            "### Reading a result (31 panels)",
            "",
            "`awevsm.solve` returns one buffer; each field is a NumPy view of it, made when first "
            "read. Median over fresh results (nothing read yet):",
            "",
            "| read | µs |",
            "|---|---:|",
        ]
        lines += [f"| {label} | {us:.1f} |" for label, us in read_costs(31, max(args.reps, 300))]
        lines.append("")
        for n in (31, 100):
            log(f"kernel trace at {n} panels ...")
            krows, nk = kernel_times(n, max(args.reps, 200))
            lines += [
                f"### Largest kernels of one solve, {n} panels (XLA trace events)",
                "",
                f"{nk} distinct kernels; the solve compiled with `xla_cpu_enable_xprof_traceme` and run under "
                "`jax.profiler.trace`. Tracing adds about 0.5 µs to every kernel call, so kernels called "
                "hundreds of times for a few operations each (the row swaps of `lu_pivots_to_permutation`, "
                "a loop of N steps per LU) read far dearer than they run.",
                "",
                "| kernel (HLO name) | µs per solve | calls per solve | µs per call |",
                "|---|---:|---:|---:|",
            ]
            lines += [f"| `{k}` | {us:.1f} | {c:.0f} | {us / c:.2f} |" for k, us, c in krows]
            lines.append("")

    if args.runtime:
        log("timing under other runtime settings (child processes) ...")
        lines += [
            "## Runtime settings",
            "",
            "The same solve (same compiled program) reached under other runtime settings. "
            "With asynchronous dispatch (JAX's default) each call hands the executable to a worker "
            "thread and waits for it; synchronous dispatch runs it on the calling thread. A process "
            "pinned to one core before JAX starts gets an XLA intra-op pool of one thread, so the "
            "executor never hands kernels to a second core and waits for them there.",
            "",
        ]
        # The first ~100 calls of a fresh process run slower (allocator and caches settle).
        reps = max(args.reps, RUNTIME_REPS)
        lines += fmt_runtime(runtime_rows(panels, reps), {r["n"]: r["CL"] for r in rows}, reps) + [""]

    lines.append(f"Total benchmark time: {time.perf_counter() - t_start:.0f} s.")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.write:
        out = Path(__file__).resolve().parent / "results" / "bench_solve.md"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
        log(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
