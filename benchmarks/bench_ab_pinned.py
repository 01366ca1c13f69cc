"""A/B timing in fresh processes pinned to one core: the working tree against a git ref.

``bench_ab.py`` runs both versions in one process. On this 2-core machine a small solve's
time there, and in any unpinned process, depends on how XLA's runtime spreads the
program's kernels over the two cores' threads: from one process to the next a 30-panel
solve moved by ±30 % with the same code. Pinned to one core (``taskset``) it moves by
about ±2 %. Here each version runs in its own fresh processes, pinned to the same core,
alternating, ``--reps`` processes per version and case; each process times one case's
single solves (``awevsm.solve``, Γ read back; 60 rounds over 11 α) or
``awevsm.stability_derivatives`` (20 rounds), and reports its median; the table gives the median of the processes' medians and their spread.

The ref is ``git archive REF awevsm`` unpacked into a temporary directory and put first
on ``PYTHONPATH`` (the package imports itself by absolute name, so it must be the only
``awevsm`` on the path, not renamed).

Usage::

    python benchmarks/bench_ab_pinned.py REF [--panels 31,100,200] [--calls solve,stability,frozen] [--reps 6] [--core 1] [--write NAME]
"""

from __future__ import annotations

import argparse
import datetime
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import os, sys, time
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1"); os.environ.setdefault("AWEVSM_COMPILE", "optimised")
import jax, numpy as np, awevsm
n, wake, call = int(sys.argv[1]), sys.argv[2], sys.argv[3]
V, RHO = 20.0, 1.225
kite = awevsm.parse_kite({"surfaces": [{"name": "wing", "planform": "rectangular", "span": 10.0,
                                        "root_chord": 1.0, "panels": n, "airfoil": "thin"}]})
opts = awevsm.SolverOptions(wake=wake)
def state(a):
    return awevsm.State(alpha=np.float64(np.deg2rad(a)), beta=np.float64(0.0), airspeed=np.float64(V),
                        rho=np.float64(RHO), rates=np.zeros(3), controls=np.zeros(0))
if call == "solve":
    def f(a):
        np.asarray(awevsm.solve(kite, state(a), opts).gamma)
elif call == "frozen":
    system = awevsm.freeze(kite, opts)
    def f(a):
        np.asarray(awevsm.solve_frozen(system, kite, state(a), opts).gamma)
else:
    def f(a):
        jax.block_until_ready(awevsm.stability_derivatives(kite, state(a), opts).stability)
alphas = np.linspace(0.0, 10.0, 11)
for a in alphas:
    f(a)
ts = []
for k in range(20 if call == "stability" else 60):
    for a in alphas + 1e-3 * k:
        t = time.perf_counter()
        f(a)
        ts.append(time.perf_counter() - t)
print(float(np.median(ts)), awevsm.__file__)
"""


def run(src: Path, n: int, wake: str, call: str, core: int) -> float:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run(
        ["taskset", "-c", str(core), sys.executable, "-c", _CHILD, str(n), wake, call],
        env=env, capture_output=True, text=True, check=True, cwd=tempfile.gettempdir(),
    )  # fmt: skip
    t, where = out.stdout.split()
    if not where.startswith(str(src)):
        raise RuntimeError(f"the child imported {where}, not the package under {src}")
    return float(t)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("ref", help="git ref to compare the working tree with")
    ap.add_argument("--panels", default="31,100,200")
    ap.add_argument(
        "--calls", default="solve",
        help="comma-separated: solve, stability (awevsm.stability_derivatives), frozen (awevsm.solve_frozen, wake along x)",
    )
    ap.add_argument("--reps", type=int, default=6, help="processes per version and case")
    ap.add_argument("--core", type=int, default=1)
    ap.add_argument("--write", metavar="NAME", help="also write benchmarks/results/NAME")
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench-ab-pinned-"))
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", a.ref, "awevsm"], capture_output=True, check=True
    )
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive.stdout, check=True)
    head = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    )
    sides = {"ref": tmp, "working tree": ROOT}
    rows = []
    cases = [
        (c, int(p), w)
        for c in a.calls.split(",")
        for p in a.panels.split(",")
        for w in (("body",) if c == "frozen" else ("body", "freestream"))
    ]
    for call, n, wake in cases:
        times = {k: [] for k in sides}
        for i in range(a.reps):
            for k in sorted(sides, reverse=i % 2 == 1):  # alternate which goes first
                times[k].append(run(sides[k], n, wake, call, a.core))
        m = {k: statistics.median(v) for k, v in times.items()}
        spread = {k: (min(v) / m[k] - 1, max(v) / m[k] - 1) for k, v in times.items()}
        rows.append((call, n, wake, m, spread))
        print(f"{call} {n} {wake}: ref {m['ref'] * 1e3:.3f} ms, working tree {m['working tree'] * 1e3:.3f} ms",
              file=sys.stderr, flush=True)  # fmt: skip
    lines = [
        "# A/B in fresh processes pinned to one core",
        "",
        f"- date: {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')}",
        f"- ref: `{a.ref}`; working tree at HEAD {head.stdout.strip()} plus uncommitted changes, if any",
        f"- command: `python benchmarks/bench_ab_pinned.py {' '.join(argv if argv is not None else sys.argv[1:])}`",
        f"- {a.reps} processes per version and case, alternating, each pinned to core {a.core}; each process's "
        "median of 660 single solves (or frozen solves) or 220 `stability_derivatives` (rectangular wing, span 10 m, chord 1 m, "
        "thin airfoil, α 0…10°); "
        "the median of the processes' medians, and their spread (lowest, highest) about it",
        "",
        "| call | panels | wake | ref [ms] | working tree [ms] | change | ref spread | working tree spread |",
        "|---|---:|---|---:|---:|---:|---|---|",
    ]
    for call, n, wake, m, s in rows:
        r, w = m["ref"], m["working tree"]
        sp = {k: f"{v[0] * 100:+.1f} / {v[1] * 100:+.1f} %" for k, v in s.items()}
        lines.append(f"| {call} | {n} | {wake} | {r * 1e3:.3f} | {w * 1e3:.3f} | {(w / r - 1) * 100:+.1f} % "
                     f"| {sp['ref']} | {sp['working tree']} |")  # fmt: skip
    text = "\n".join(lines) + "\n"
    print(text)
    if a.write:
        (ROOT / "benchmarks" / "results" / a.write).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
