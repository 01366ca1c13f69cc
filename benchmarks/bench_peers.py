"""awevsm against its peers, in one run on one machine, on one wing.

Wing: rectangular, span 10 m, chord 1 m (AR 10), flat (thin-airfoil) sections, V = 20 m/s,
α = 0 … 10°, 30 and 100 spanwise panels (cosine spacing everywhere). Compared:

* **awevsm**: ``awevsm.solve`` (VSM, 5 filaments; wake along V∞, the default, and along
  body x, AVL's model), ``awevsm.sweep`` (batched, vmapped) and
  ``awevsm.stability_derivatives`` (jacfwd through the implicit Γ solve).
* **AVL 3** through ``optvl`` (the harness of ``tests/avl_reference.py`` /
  ``awevsm.validation.avl``), with 1 chordwise vortex (the same unknown count as awevsm) and with
  8 (the setting of the project's AVL comparisons). AVL computes the stability
  derivatives in the same ``execute_run``.
* **AeroSandbox** ``VortexLatticeMethod`` (1 chordwise panel) and ``LiftingLine``
  (its section lift comes from NeuralFoil for a NACA 0012, its CD includes profile
  drag). Their Jacobian is by forward differences (6 runs).

Timing: wall clock (``time.perf_counter``) around complete calls, median of ``--reps``
calls after warm-up, every call at a different α, in rounds: each tool gets a block of
5 consecutive calls per round, the tools in turn, so that load from other processes
hits them alike while each tool runs with warm caches, as in real use. Also measured: awevsm's batched
throughput at 100 panels (the 20 000 points/s target on 2 cores), the peak RSS of a
1000-point batch at 100 panels (fresh subprocesses), and where the time of a batched
sweep goes.

Usage::

    python benchmarks/bench_peers.py [--panels 30,100] [--reps 20] [--throughput-points 4096] [--write]
                                     [--runtime]

``--runtime`` reruns the 30-panel single solves (awevsm and AVL, 1 chordwise) in a child
process with synchronous dispatch on one pinned core (docs/solver.md, Performance).

``--write`` also writes ``benchmarks/results/bench_peers.md``. Needs the ``bench``
extra (``pip install ".[bench]"``: aerosandbox, optvl).
"""

from __future__ import annotations

import os

# One BLAS thread, set before numpy/scipy load OpenBLAS. jaxlib's LU (and numpy's, which
# AeroSandbox uses) call OpenBLAS, whose threaded getrf for N ≳ 128 slowed down 100× or
# more on this shared 2-core machine (threads spinning against other processes):
# measured 0.35 ms → 120 ms for one 150 × 150 LU. Override with OPENBLAS_NUM_THREADS.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
if os.environ.get("AWEVSM_BENCH_PIN"):  # --runtime child: one core, before jax starts its pools
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

import argparse
import datetime
import json
import platform
import shutil
import subprocess
import sys
import tempfile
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
from awevsm.analyses.frozen import freeze, solve_frozen
from awevsm.vsm.circulation import jacobian, residual, solve_gamma
from awevsm.vsm.problem import prepare_problem, problem_static
from awevsm.vsm.solve import reference_inverse, solve_shared

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

SPAN, CHORD, V, RHO = 10.0, 1.0, 20.0, 1.225
ALPHAS_DEG = np.arange(0.0, 10.01, 1.0)
ALPHA_REPORT = 5.0
OPT_FREE = awevsm.SolverOptions()
OPT_BODY = awevsm.SolverOptions(wake="body")
TARGET_PTS_S = 20_000
TARGET_RSS_GB = 2.0
BLOCK = 5  # consecutive calls per tool and round


def log(*a):
    print(*a, file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------- tools


def make_kite(n: int) -> awevsm.Kite:
    s = {"name": "wing", "planform": "rectangular", "span": SPAN, "root_chord": CHORD, "panels": n}
    return awevsm.parse_kite(
        {"surfaces": [s], "reference": {"area": SPAN * CHORD, "span": SPAN, "chord": CHORD}}
    )


def state(alpha_deg: float, beta=0.0) -> awevsm.State:
    """NumPy leaves: building the State costs ~3 µs (jnp leaves: ~0.2 ms of dispatches)."""
    return awevsm.State(
        alpha=np.float64(np.deg2rad(alpha_deg)), beta=np.float64(beta), airspeed=np.float64(V),
        rho=np.float64(RHO), rates=np.zeros(3), controls=np.zeros(0),
    )  # fmt: skip


def _read(r):
    """CL, CD, CDi_ff as Python floats, as AVL's harness returns them. The fields of a
    concrete Result are NumPy views of its one buffer, each made when first read
    (``awevsm.vsm.result.unpack``); the time includes making these three."""
    return tuple(float(np.asarray(x)) for x in (r.CL, r.CD, r.CDi_ff))


class Awevsm:
    def __init__(self, n, options, label):
        self.kite, self.options, self.label = make_kite(n), options, label

    def solve(self, a):
        return _read(awevsm.solve(self.kite, state(a), self.options))

    def sweep(self, alphas):
        r = awevsm.sweep(self.kite, awevsm.grid(alpha=np.deg2rad(alphas), airspeed=V, rho=RHO), self.options)
        return r.CL, r.CD

    def jacobian(self, a):
        d = jax.block_until_ready(awevsm.stability_derivatives(self.kite, state(a), self.options))
        return np.asarray(d.stability)


class AwevsmFrozen(Awevsm):
    """``awevsm.analyses.frozen``: the vortex system (and a reference inverse Jacobian) built once,
    as AVL keeps its factorised induction matrix between runs; sweep and Jacobian as
    ``Awevsm`` with the wake along x."""

    def __init__(self, n, options, label):
        super().__init__(n, options, label)
        self.system = jax.block_until_ready(freeze(self.kite, options))

    def solve(self, a):
        return _read(solve_frozen(self.system, self.kite, state(a), self.options))


class Avl:
    """optvl with one loaded geometry; each call sets α and runs AVL's OPER x."""

    def __init__(self, n, nchord):
        from awevsm.validation import avl as _avl

        self._avl = _avl
        self.label = f"AVL, {nchord} chordwise"
        self.version = _avl.OPTVL_VERSION
        self.dir = tempfile.mkdtemp(prefix="bench_avl_")
        path = os.path.join(self.dir, "wing.avl")
        surf = _avl.rectangular_wing(span=SPAN, chord=CHORD, nspan=n // 2, nchord=nchord)
        _avl.write_avl_file(path, [surf], SPAN * CHORD, CHORD, SPAN, (0.25 * CHORD, 0.0, 0.0))
        with _avl.fortran_stdout_to_devnull():
            self.s = _avl.avl_solver(path)

    def _run(self, a):
        self.s.set_variable("alpha", float(a))
        self.s.execute_run()

    def solve(self, a):
        with self._avl.fortran_stdout_to_devnull():
            self._run(a)
            f = self.s.get_total_forces()
        return float(f["CL"]), float(f["CDi"]), float(f["CDff"])

    def sweep(self, alphas):
        out = [self.solve(a) for a in alphas]
        return np.array([o[0] for o in out]), np.array([o[1] for o in out])

    def jacobian(self, a):
        with self._avl.fortran_stdout_to_devnull():
            self._run(a)
            sd = self.s.get_stab_derivs()
        return np.array([sd["dCL/dalpha"], sd["dCL/dbeta"], sd["dCL/dp'"], sd["dCL/dq'"], sd["dCL/dr'"]])


class Asb:
    """AeroSandbox VortexLatticeMethod (1 chordwise panel) or LiftingLine."""

    def __init__(self, n, kind):
        import aerosandbox as asb

        self.asb, self.kind = asb, kind
        self.label = "AeroSandbox VLM" if kind == "vlm" else "AeroSandbox LiftingLine"
        self.version = asb.__version__
        af = asb.Airfoil("naca0012")
        xs = [asb.WingXSec(xyz_le=[0, y, 0], chord=CHORD, airfoil=af) for y in (0.0, SPAN / 2)]
        wing = asb.Wing(symmetric=True, xsecs=xs)
        self.plane = asb.Airplane(
            wings=[wing], s_ref=SPAN * CHORD, c_ref=CHORD, b_ref=SPAN, xyz_ref=[0.25, 0, 0]
        )
        self.n = n

    def _run(self, a, beta=0.0, p=0.0, q=0.0, r=0.0):
        op = self.asb.OperatingPoint(velocity=V, alpha=float(a), beta=float(beta), p=p, q=q, r=r)
        if self.kind == "vlm":
            m = self.asb.VortexLatticeMethod(
                self.plane, op, spanwise_resolution=self.n // 2, chordwise_resolution=1
            )
        else:
            m = self.asb.LiftingLine(self.plane, op, spanwise_resolution=self.n // 2)
        return m.run()

    def solve(self, a):
        r = self._run(a)
        return float(r["CL"]), float(r["CD"]), float("nan")

    def sweep(self, alphas):
        out = [self._run(a) for a in alphas]
        return np.array([float(o["CL"]) for o in out]), np.array([float(o["CD"]) for o in out])

    def jacobian(self, a):
        """Forward differences of CL in α, β [deg → per rad] and p̂, q̂, r̂ (6 runs)."""
        h = 1e-3
        base = float(self._run(a)["CL"])
        hat = {"p": 2 * V / SPAN, "q": 2 * V / CHORD, "r": 2 * V / SPAN}  # p = p̂ 2V/b …
        d = [
            (float(self._run(a + np.rad2deg(h))["CL"]) - base) / h,
            (float(self._run(a, beta=np.rad2deg(h))["CL"]) - base) / h,
        ]
        for k in ("p", "q", "r"):
            d.append((float(self._run(a, **{k: h * hat[k]})["CL"]) - base) / h)
        return np.array(d)


# ------------------------------------------------------------------------ measuring


def median_time(fn, args_list):
    out = []
    for args in args_list:
        t0 = time.perf_counter()
        fn(*args)
        out.append(time.perf_counter() - t0)
    return float(np.median(out))


def _remove_avl_dirs(tools):
    for t in tools:
        if isinstance(t, Avl):
            shutil.rmtree(t.dir, ignore_errors=True)


def bench_panels(n, reps, with_ll):
    log(f"{n} panels: setting up ...")
    tools = [
        Awevsm(n, OPT_FREE, "awevsm (wake along V∞)"),
        Awevsm(n, OPT_BODY, "awevsm (wake along x, as AVL)"),
        AwevsmFrozen(n, OPT_BODY, "awevsm, frozen vortex system (wake along x)"),
    ]
    tools += [Avl(n, 1), Avl(n, 8), Asb(n, "vlm")]
    if with_ll:
        tools.append(Asb(n, "ll"))
    # Accuracy over α = 0 … 10° (one call per α; also warms every tool up).
    acc = {}
    for t in tools:
        t0 = time.perf_counter()
        acc[t.label] = np.array([t.solve(a) for a in ALPHAS_DEG])
        t.first = time.perf_counter() - t0
        t.jacobian(ALPHA_REPORT)  # compile / warm up
        t.sweep(ALPHAS_DEG)
    log(f"{n} panels: timing ...")
    # Timing in rounds: each round gives every tool a block of BLOCK consecutive calls
    # (a fresh α each), tools in turn, so that machine drift hits them alike while a tool
    # keeps its caches warm within a block, as in real use (a call right after another
    # tool's is up to 2× slower: its caches and thread pool are cold).
    t_solve = {t.label: [] for t in tools}
    t_place = {t.label: [[] for _ in range(BLOCK)] for t in tools}  # by place in the block
    t_jac = {t.label: [] for t in tools}
    t_sweep = {t.label: [] for t in tools}
    slow = {"AeroSandbox LiftingLine"}
    rounds = max(1, reps // BLOCK)
    for i in range(rounds):
        for t in tools:
            if t.label in slow and i >= 1:
                continue
            block = 3 if t.label in slow else BLOCK
            alphas = ALPHA_REPORT + 0.01 * (i * BLOCK + np.arange(block) + 1)
            times = [median_time(t.solve, [(a,)]) for a in alphas]
            t_solve[t.label] += times
            if block == BLOCK:
                for j, x in enumerate(times):
                    t_place[t.label][j].append(x)
            t_jac[t.label] += [median_time(t.jacobian, [(a,)]) for a in alphas]
            t_sweep[t.label] += [
                median_time(t.sweep, [(ALPHAS_DEG + 0.01 * (i + 1) + 1e-3 * j,)]) for j in range(2)
            ]
    times = {
        t.label: dict(
            solve=float(np.median(t_solve[t.label])),
            jac=float(np.median(t_jac[t.label])),
            sweep=float(np.median(t_sweep[t.label])),
            calls=len(t_solve[t.label]),
            first=t.first,
            place=[float(np.median(x)) if x else float("nan") for x in t_place[t.label]],
        )
        for t in tools
    }
    _remove_avl_dirs(tools)
    return dict(n=n, acc=acc, times=times, labels=[t.label for t in tools])


#: ``--runtime``: the single-solve comparison rerun in a child process with these settings.
RUNTIME_ENV = {"JAX_CPU_ENABLE_ASYNC_DISPATCH": "false", "AWEVSM_BENCH_PIN": "1"}


def solve_only(n, reps):
    """Median time [s] of one solve per tool (awevsm's three ways and AVL, 1 chordwise),
    in rounds of blocks as :func:`bench_panels` (child mode of ``--runtime``)."""
    tools = [
        Awevsm(n, OPT_FREE, "awevsm (wake along V∞)"),
        Awevsm(n, OPT_BODY, "awevsm (wake along x, as AVL)"),
        AwevsmFrozen(n, OPT_BODY, "awevsm, frozen vortex system (wake along x)"),
        Avl(n, 1),
    ]
    for t in tools:
        for a in ALPHAS_DEG:
            t.solve(a)
    out = {t.label: [] for t in tools}
    for i in range(max(1, reps // BLOCK)):
        for t in tools:
            alphas = ALPHA_REPORT + 0.01 * (i * BLOCK + np.arange(BLOCK) + 1)
            out[t.label] += [median_time(t.solve, [(a,)]) for a in alphas]
    _remove_avl_dirs(tools)
    return {k: float(np.median(v)) for k, v in out.items()}


def runtime_solve(n, reps):
    cmd = [sys.executable, __file__, "--child-solve", str(n), "--reps", str(reps)]
    proc = subprocess.run(cmd, env={**os.environ, **RUNTIME_ENV}, capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def throughput(n, points, chunks, options, reps=2, method="auto"):
    kite = make_kite(n)
    st = awevsm.grid(alpha=np.deg2rad(np.linspace(0.0, 10.0, points)), airspeed=V, rho=RHO)
    out = {}
    for c in chunks:
        awevsm.sweep(kite, st, options, chunk=c, distributions=False, method=method)  # compile
        ts = []
        for i in range(reps):
            st_i = awevsm.grid(
                alpha=np.deg2rad(np.linspace(0.0, 10.0, points)) + 1e-6 * (i + 1), airspeed=V, rho=RHO
            )
            t0 = time.perf_counter()
            r = awevsm.sweep(kite, st_i, options, chunk=c, distributions=False, method=method)
            ts.append(time.perf_counter() - t0)
        out[c] = dict(
            pts_s=points / min(ts), converged=bool(np.all(r.status.converged)),
            iters=int(np.max(r.status.iterations)), CL=np.asarray(r.CL),
        )  # fmt: skip
    return out


_RSS_SCRIPT = """
import json, sys, time
sys.path.insert(0, {bench!r})
import numpy as np
import awevsm
from bench_peers import make_kite, V, RHO

def status(key):  # kB → MB, from /proc/self/status (VmRSS now, VmHWM peak)
    for line in open("/proc/self/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1]) / 1024

kite = make_kite({n})
st = awevsm.grid(alpha=np.deg2rad(np.linspace(0.0, 10.0, {points})), airspeed=V, rho=RHO)
opts = awevsm.SolverOptions(wake={wake!r})
base = status("VmRSS")
t0 = time.perf_counter()
awevsm.sweep(kite, st, opts, chunk={chunk})  # compiles, then runs
first = time.perf_counter() - t0
peak_first = status("VmHWM")
with open("/proc/self/clear_refs", "w") as f:  # reset the high-water mark to the current RSS
    f.write("5")
before = status("VmRSS")
t0 = time.perf_counter()
r = awevsm.sweep(kite, st, opts, chunk={chunk})
run = time.perf_counter() - t0
print("RESULT " + json.dumps(dict(base_mb=base, peak_first_mb=peak_first, before_mb=before,
                                  peak_run_mb=status("VmHWM"), first_s=first, run_s=run,
                                  converged=bool(np.all(r.status.converged)))))
"""


def peak_rss(n, points, chunk, wake):
    code = _RSS_SCRIPT.format(
        bench=str(Path(__file__).resolve().parent), n=n, points=points, chunk=chunk, wake=wake
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    if p.returncode != 0:
        raise RuntimeError(p.stderr[-2000:])
    line = [x for x in p.stdout.splitlines() if x.startswith("RESULT ")][-1]
    return json.loads(line[7:])


def sweep_profile(n, points, options, reps=3):
    """Where the time of a batched sweep goes: jitted, vmapped prefixes of the pipeline."""
    kite = make_kite(n)
    static = problem_static(kite, options)
    st = awevsm.grid(alpha=np.deg2rad(np.linspace(0.0, 10.0, points)), airspeed=V, rho=RHO)
    st = jax.tree_util.tree_map(jnp.asarray, st)

    def theta_only(s):
        # Return a reduction of the matrix: returning it from vmap would broadcast an
        # unbatched (shared) matrix to (B, N, N, 3) and time that copy instead.
        th = prepare_problem(kite, s, options)[2]
        return th.v_cp, sum(jnp.sum(a) for a in th.aic)

    def newton(s):
        return solve_gamma(static, prepare_problem(kite, s, options)[2])[0]

    def one_lu(s):  # one Newton linear solve (J at Γ = 0), as a cost unit
        th = prepare_problem(kite, s, options)[2]
        g = jnp.zeros(n)
        return jnp.linalg.solve(jacobian(static, g, th), residual(static, g, th))

    def full(s):
        return awevsm.solve(kite, s, options).CL

    fns = {"prepare_problem (geometry + induction matrix)": theta_only, "+ Newton (solve_gamma)": newton,
           "full solve (+ induction matrix at the aerodynamic centres, loads, Trefftz)": full,
           "one LU solve of J (per Newton step)": one_lu}  # fmt: skip
    out = {}
    for name, f in fns.items():
        g = jax.jit(jax.vmap(f))
        jax.block_until_ready(g(st))
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            jax.block_until_ready(g(st))
            ts.append(time.perf_counter() - t0)
        out[name] = min(ts) / points * 1e6  # µs per point
    if options.wake == "body":  # the chord iteration over the same batch, for comparison
        mid = jax.tree_util.tree_map(lambda x: x[points // 2], st)
        j_inv = reference_inverse(kite, mid, options)
        jax.block_until_ready(solve_shared(kite, st, j_inv, options))
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            jax.block_until_ready(solve_shared(kite, st, j_inv, options))
            ts.append(time.perf_counter() - t0)
        out["full solve by the chord iteration (`awevsm.vsm.solve.solve_shared`, whole batch)"] = (
            min(ts) / points * 1e6
        )
    else:
        out["full solve by the chord iteration (`awevsm.vsm.solve.solve_shared`, whole batch)"] = float("nan")
    iters = int(np.max(awevsm.sweep(kite, jax.device_get(st), options, method="newton").status.iterations))
    return out, iters


# --------------------------------------------------------------------------- output


def machine_lines(args, load_start, load_end, versions):
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    mem = ""
    try:
        kb = int(
            next(
                x for x in Path("/proc/meminfo").read_text().splitlines() if x.startswith("MemTotal")
            ).split()[1]
        )
        mem = f", {kb / 1024**2:.0f} GiB RAM"
    except (OSError, StopIteration, ValueError):
        pass
    dev = jax.devices()[0]
    return [
        "# awevsm against AVL and AeroSandbox",
        "",
        f"- date: {datetime.datetime.now().astimezone().isoformat(timespec='seconds')}",
        f"- CPU: {cpu}; {os.cpu_count()} cores ({usable} usable){mem}",
        f"- python {platform.python_version()}, {platform.system()} {platform.release()}",
        f"- jax {jax.__version__}, jaxlib {jaxlib.__version__}, device {dev.platform}, x64 {jax.config.jax_enable_x64}; "
        + ", ".join(f"{k} {v}" for k, v in versions.items()),
        f"- command: `python benchmarks/bench_peers.py {' '.join(sys.argv[1:])}`; "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')} (see the script's header)",
        f"- wing: rectangular, span {SPAN:g} m, chord {CHORD:g} m (AR {SPAN / CHORD:g}), flat sections, V = {V:g} m/s, "
        f"α = 0 … 10° (timings at α ≈ {ALPHA_REPORT:g}°, a fresh α every call)",
        f"- medians of {max(1, args.reps // BLOCK) * BLOCK} calls (sweeps: {2 * max(1, args.reps // BLOCK)}; AeroSandbox "
        f"LiftingLine: 3 and 2), in rounds: every tool gets a block of {BLOCK} consecutive calls per round, tools in turn",
        "- load average (1/5/15 min) at start: " + " / ".join(f"{x:.2f}" for x in load_start)
        + ", at end: " + " / ".join(f"{x:.2f}" for x in load_end)
        + " (the machine is shared: other processes run beside this benchmark)",
    ]  # fmt: skip


def fmt_timing(res):
    ref = res["labels"][0]
    t = res["times"]
    out = [
        f"### {res['n']} panels",
        "",
        "| tool | one solve [ms] | sweep of 11 α [ms] | stability Jacobian [ms] | first 11 calls [s] "
        "| solve / awevsm | sweep / awevsm | Jacobian / awevsm |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label in res["labels"]:
        x = t[label]
        out.append(
            f"| {label} | {x['solve'] * 1e3:.3f} | {x['sweep'] * 1e3:.2f} | {x['jac'] * 1e3:.3f} | {x['first']:.2f} "
            f"| {x['solve'] / t[ref]['solve']:.2f} | {x['sweep'] / t[ref]['sweep']:.2f} | {x['jac'] / t[ref]['jac']:.2f} |"
        )
    return out


def fmt_places(res):
    out = [
        f"{res['n']} panels:",
        "",
        "| tool | " + " | ".join(f"call {j + 1} [ms]" for j in range(BLOCK)) + " |",
        "|---|" + "---:|" * BLOCK,
    ]
    for label in res["labels"]:
        place = res["times"][label]["place"]
        if not all(np.isfinite(place)):
            continue  # AeroSandbox LiftingLine: shorter blocks
        out.append(f"| {label} | " + " | ".join(f"{x * 1e3:.3f}" for x in place) + " |")
    return out


def fmt_accuracy(res):
    labels = res["labels"]
    ref = "AVL, 8 chordwise"
    i5 = int(np.argmin(np.abs(ALPHAS_DEG - ALPHA_REPORT)))
    out = [
        f"### {res['n']} panels (reference: {ref})",
        "",
        f"| tool | CL at {ALPHA_REPORT:g}° | CDi at {ALPHA_REPORT:g}° (near field) | CDi Trefftz | ΔCL at {ALPHA_REPORT:g}° "
        "| max \\|ΔCL\\| over 0…10° | ΔCDi at 5° (near field) | max \\|ΔCDi\\|/CDi over 1…10° |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    r = res["acc"][ref]
    for label in labels:
        a = res["acc"][label]
        dcl = a[:, 0] - r[:, 0]
        dcd = a[:, 1] - r[:, 1]
        rel_cd = np.max(np.abs(dcd[1:] / r[1:, 1]))
        ff = "–" if not np.isfinite(a[i5, 2]) else f"{a[i5, 2]:.6f}"
        out.append(
            f"| {label} | {a[i5, 0]:.5f} | {a[i5, 1]:.6f} | {ff} | {dcl[i5]:+.2e} | {np.max(np.abs(dcl)):.2e} "
            f"| {dcd[i5]:+.2e} | {rel_cd:.2%} |"
        )
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--panels", default="30,100")
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--throughput-points", type=int, default=4096)
    ap.add_argument("--no-liftingline", action="store_true", help="skip AeroSandbox's LiftingLine (slow)")
    ap.add_argument("--write", action="store_true", help="write benchmarks/results/bench_peers.md")
    ap.add_argument(
        "--runtime", action="store_true",
        help="also time the 30-panel single solves with synchronous dispatch on one pinned core",
    )  # fmt: skip
    ap.add_argument("--child-solve", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    panels = [int(p) for p in args.panels.split(",")]
    if args.child_solve:
        print(json.dumps(solve_only(args.child_solve, max(args.reps, 100))))
        return 0

    import aerosandbox

    from awevsm.validation import avl as _avl

    versions = {"optvl": _avl.OPTVL_VERSION, "aerosandbox": aerosandbox.__version__}
    jax.block_until_ready(jax.jit(lambda x: x + 1.0)(jnp.zeros(3)))
    t_start, load_start = time.perf_counter(), os.getloadavg()

    results = [bench_panels(n, args.reps, not args.no_liftingline) for n in panels]

    log("throughput ...")
    n_thr = 100
    thr = {
        "wake along V∞ (Newton per point)": throughput(
            n_thr, args.throughput_points, (16, 64, 256), OPT_FREE
        ),
        'wake along x, Newton per point (`method="newton"`, BASELINE)': throughput(
            n_thr, args.throughput_points, (64, 256, 1024), OPT_BODY, method="newton"
        ),
        'wake along x, chord iteration (`method="auto"`, the default)': throughput(
            n_thr, args.throughput_points, (64, 256, 1024, 4096), OPT_BODY
        ),
    }
    thr30 = throughput(30, args.throughput_points, (256,), OPT_BODY)
    log("profile ...")
    prof, prof_iters = sweep_profile(n_thr, 256, OPT_BODY)
    prof_free, _ = sweep_profile(n_thr, 64, OPT_FREE)
    log("peak RSS ...")
    rss = {
        "1000 points, one chunk of 1000, wake along V∞": peak_rss(100, 1000, 1000, "freestream"),
        "1000 points, chunks of 256 (the default), wake along V∞": peak_rss(100, 1000, 256, "freestream"),
        "1000 points, one chunk of 1000, wake along x": peak_rss(100, 1000, 1000, "body"),
    }

    lines = machine_lines(args, load_start, os.getloadavg(), versions) + [""]
    lines += ["## Timings", ""]
    lines += [
        "*one solve*: one call for one α, everything included (awevsm: `awevsm.solve`, compiled; AVL: "
        "`set_variable('alpha')`, `execute_run()`, `get_total_forces()` on a loaded geometry, so AVL reuses its "
        "factorised induction matrix; AeroSandbox: building the solver object and `run()`). *sweep of 11 α*: "
        "awevsm `awevsm.sweep` (one vmapped batch); the others a Python loop of single solves. *stability "
        "Jacobian*: awevsm `awevsm.stability_derivatives` (6 coefficients × α, β, p̂, q̂, r̂ by `jacfwd`); AVL "
        "`execute_run()` + `get_stab_derivs()` (AVL solves for the unit perturbations in the same run); "
        "AeroSandbox forward differences of CL (6 runs). *first 11 calls*: the accuracy pass over α = 0 … 10°, "
        "including awevsm's compilation.",
        "",
    ]
    for res in results:
        lines += fmt_timing(res) + [""]
    lines += [
        "### One solve by its place in the block",
        "",
        f"The one-solve times above by the call's place in its block of {BLOCK} (medians over the rounds). "
        "Each block follows the other tools' blocks and this tool's Jacobians and sweeps, so the first call "
        "finds cold caches and an idle second thread; a tool's steady time in a loop of calls is the last "
        "places' (docs/solver.md, Performance).",
        "",
    ]
    for res in results:
        lines += fmt_places(res) + [""]
    lines += ["## Accuracy: CL and CDi", ""]
    lines += [
        "CDi near field: awevsm CD (flat sections: no profile drag), AVL `CDi`, AeroSandbox CD (LiftingLine: "
        "includes NeuralFoil profile drag of a NACA 0012, and its section lift is NeuralFoil's, so it is not a "
        "like-for-like inviscid result). Trefftz: awevsm `CDi_ff`, AVL `CDff`.",
        "",
    ]
    for res in results:
        lines += fmt_accuracy(res) + [""]

    lines += ["## Batched sweep throughput (100 panels)", ""]
    lines += [
        f"`awevsm.sweep` over {args.throughput_points} angles in [0°, 10°], `distributions=False`, best of 2 after "
        "compiling; points/s = points / wall time of the whole call (host loop, transfers included).",
        "",
        "With the wake along x all points share one vortex system, and `awevsm.sweep` solves them by a chord "
        "iteration with one inverse Jacobian (that of the sweep's median state) for the whole batch: each step is "
        "matrix–matrix products over the batch instead of an LU factorisation per point and Newton step. "
        "*iterations* = the largest per point; *max |ΔCL|* against the Newton BASELINE of the same chunk size.",
        "",
        "| wake, method | chunk | points/s | iterations | converged | max \\|ΔCL\\| vs BASELINE |",
        "|---|---:|---:|---:|---|---:|",
    ]
    base = thr['wake along x, Newton per point (`method="newton"`, BASELINE)']
    for wake, d in thr.items():
        for c, x in d.items():
            ref = base.get(c, base[max(base)])["CL"]
            lines.append(
                f"| {wake} | {c} | {x['pts_s']:.0f} | {x['iters']} | {x['converged']} "
                f"| {np.max(np.abs(x['CL'] - ref)):.1e} |"
            )
    lines.append(
        f"| wake along x, chord, **30 panels** | 256 | {thr30[256]['pts_s']:.0f} | {thr30[256]['iters']} "
        f"| {thr30[256]['converged']} | |"
    )
    lines += [""]
    lines += [
        f"### Where the time of a batched sweep goes (100 panels, µs per point; Newton takes {prof_iters} iterations)",
        "",
        "Jitted, vmapped prefixes of the pipeline, timed alone (best of 3). With the wake along x the induction "
        "matrices do not depend on the state, and the vmapped program builds them once per batch (checked on the "
        "jaxpr in tests/test_sweep.py), so the per-point cost of vmapped Newton is the iteration, and in it the "
        "LU solve; the last row is the chord iteration that `awevsm.sweep` uses there (no per-point LU).",
        "",
        "| stage | wake along x, batch 256 | wake along V∞, batch 64 |",
        "|---|---:|---:|",
    ]
    for k in prof:
        lines.append(f"| {k} | {prof[k]:.1f} | {prof_free[k]:.1f} |")
    lines += [""]
    lines += ["## Memory: peak RSS of a 1000-point batch at 100 panels", ""]
    lines += [
        "A fresh Python process each (Linux `/proc/self/status`): RSS after importing and loading the kite; the "
        "peak (VmHWM) over the first `awevsm.sweep` of 1000 points, which compiles the chunk program and runs it "
        "(with the per-panel distributions); then the high-water mark is reset (`/proc/self/clear_refs`) and the "
        "same sweep runs again, compiled: its peak and its increase over the RSS before it.",
        "",
        "| case | RSS after import [MB] | peak, first sweep (compile + run) [MB] | peak, compiled sweep [MB] "
        "| increase during the compiled sweep [MB] | first / compiled sweep [s] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for k, x in rss.items():
        lines.append(
            f"| {k} | {x['base_mb']:.0f} | {x['peak_first_mb']:.0f} | {x['peak_run_mb']:.0f} "
            f"| {x['peak_run_mb'] - x['before_mb']:.0f} | {x['first_s']:.1f} / {x['run_s']:.1f} |"
        )
    lines += [""]

    # Targets.
    by_n = {r["n"]: r for r in results}
    mark = lambda ok: "**met**" if ok else "**not met**"  # noqa: E731
    lines += ["## Targets", "", "| target | measured | status |", "|---|---:|---|"]
    if 30 in by_n:
        t = by_n[30]["times"]
        aw = t["awevsm (wake along V∞)"]["solve"]
        for lab in ("AVL, 1 chordwise", "AVL, 8 chordwise"):
            lines.append(
                f"| one solve at 30 panels ≤ {lab} (same run) | awevsm {aw * 1e3:.3f} ms vs {t[lab]['solve'] * 1e3:.3f} ms "
                f"| {mark(aw <= t[lab]['solve'])} |"
            )
        awb = t["awevsm (wake along x, as AVL)"]["solve"]
        lines.append(
            f"| (same, awevsm with the wake along x) vs AVL, 1 chordwise | {awb * 1e3:.3f} ms vs "
            f"{t['AVL, 1 chordwise']['solve'] * 1e3:.3f} ms | {mark(awb <= t['AVL, 1 chordwise']['solve'])} |"
        )
        awf = t["awevsm, frozen vortex system (wake along x)"]["solve"]
        lines.append(
            f"| (same, awevsm on a frozen vortex system, as AVL reuses its matrix) vs AVL, 1 chordwise | "
            f"{awf * 1e3:.3f} ms vs {t['AVL, 1 chordwise']['solve'] * 1e3:.3f} ms "
            f"| {mark(awf <= t['AVL, 1 chordwise']['solve'])} |"
        )
    best = max(x["pts_s"] for d in thr.values() for x in d.values())
    best_free = max(x["pts_s"] for x in thr["wake along V∞ (Newton per point)"].values())
    best_newton = max(x["pts_s"] for x in base.values())
    lines.append(
        f"| batched sweep at 100 panels ≥ {TARGET_PTS_S} points/s on 2 cores | {best:.0f} points/s (wake along x, "
        f"chord); Newton per point {best_newton:.0f}; {best_free:.0f} along V∞ | {mark(best >= TARGET_PTS_S)} |"
    )
    one = rss["1000 points, one chunk of 1000, wake along V∞"]
    dflt = rss["1000 points, chunks of 256 (the default), wake along V∞"]
    lines.append(
        f"| 1000-point batch at 100 panels ≤ {TARGET_RSS_GB:g} GB, default chunks (256) | whole-process peak "
        f"{dflt['peak_first_mb']:.0f} MB (compile included) | {mark(dflt['peak_first_mb'] / 1024 <= TARGET_RSS_GB)} |"
    )
    lines.append(
        f"| (same) as one vmapped batch of 1000 (`chunk=1000`) | whole-process peak {one['peak_first_mb']:.0f} MB "
        f"| {mark(one['peak_first_mb'] / 1024 <= TARGET_RSS_GB)} |"
    )
    if args.runtime and 30 in by_n:
        log("single solves at 30 panels, synchronous dispatch, one core (child process) ...")
        rt = runtime_solve(30, args.reps)
        avl = rt["AVL, 1 chordwise"]
        lines += ["", "### The same single solves with synchronous dispatch on one pinned core", ""]
        lines += [
            "A child process with `JAX_CPU_ENABLE_ASYNC_DISPATCH=false`, pinned to one core (docs/solver.md, "
            f"Performance), 30 panels, α = {ALPHA_REPORT:g}°, median of at least 100 calls in rounds, AVL timed "
            "in the same process:",
            "",
            "| tool | one solve [ms] | vs AVL, 1 chordwise |",
            "|---|---:|---|",
        ]
        for lab, sec in rt.items():
            rel = "" if lab == "AVL, 1 chordwise" else f"{mark(sec <= avl)} ({sec / avl:.2f}×)"
            lines.append(f"| {lab} | {sec * 1e3:.3f} | {rel} |")
    lines += ["", f"Total benchmark time: {time.perf_counter() - t_start:.0f} s."]
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.write:
        out = Path(__file__).resolve().parent / "results" / "bench_peers.md"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
        log(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
