"""Cost of the full stability Jacobian 6 × (5 + n_controls) relative to one solve.

    python benchmarks/bench_stability.py [--reps 30]

Kite: wing + HT + VT (30/12/8 panels, thin airfoils) with elevator, ailerons and rudder
(ΔC_L controls), α = 4°, β = 2°. Baseline in the same run: the same Jacobian by central
finite differences (2 × (5 + 3) solves), which is what a code without AD has to do.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

# Steady state: awevsm's own programs compiled optimised from their first call
# (awevsm._compile); bench_first_call.py measures the default tiers.
os.environ.setdefault("AWEVSM_COMPILE", "optimised")

import awevsm

KITE = {
    "reference": {"area": 10.0, "span": 10.0, "chord": 1.0, "point": [0.5, 0.0, 0.0]},
    "surfaces": [
        {
            "name": "wing",
            "planform": "tapered",
            "span": 10.0,
            "root_chord": 1.3,
            "tip_chord": 0.7,
            "dihedral_deg": 4.0,
            "panels": 30,
        },
        {
            "name": "ht",
            "planform": "rectangular",
            "span": 3.0,
            "root_chord": 0.6,
            "origin": [5.0, 0.0, 1.0],
            "panels": 12,
        },
        {
            "name": "vt",
            "planform": "tapered",
            "span": 1.2,
            "root_chord": 0.7,
            "tip_chord": 0.4,
            "origin": [4.9, 0.0, 1.0],
            "vertical": True,
            "panels": 8,
        },
    ],
    "controls": [
        {"name": "elevator", "surface": "ht"},
        {"name": "aileron", "surface": "wing", "kind": "antisymmetric", "span": [0.4, 1.0]},
        {"name": "rudder", "surface": "vt"},
    ],
}


def median_ms(fn, reps):
    jax.block_until_ready(fn(0))
    ts = []
    for i in range(reps):
        t = time.perf_counter()
        jax.block_until_ready(fn(i + 1))
        ts.append(time.perf_counter() - t)
    return 1e3 * statistics.median(ts)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=30)
    args = ap.parse_args()
    kite = awevsm.parse_kite(KITE)
    opts = awevsm.SolverOptions()
    nc = len(kite.controls)

    def state(i):
        return awevsm.State(
            alpha=jnp.asarray(np.deg2rad(4.0) + 1e-5 * i), beta=jnp.asarray(np.deg2rad(2.0)), airspeed=jnp.asarray(30.0),
            rho=jnp.asarray(1.225), rates=jnp.zeros(3), controls=jnp.zeros(nc),
        )  # fmt: skip

    t0 = time.perf_counter()
    jax.block_until_ready(awevsm.solve(kite, state(0), opts))
    first_solve = time.perf_counter() - t0
    t0 = time.perf_counter()
    jax.block_until_ready(awevsm.stability_derivatives(kite, state(0), opts).stability)
    first_jac = time.perf_counter() - t0

    t_solve = median_ms(lambda i: awevsm.solve(kite, state(i), opts).CL, args.reps)
    t_jac = median_ms(lambda i: awevsm.stability_derivatives(kite, state(i), opts).stability, args.reps)

    def coeffs(x, i):
        s = state(i)
        s = awevsm.State(alpha=x[0], beta=x[1], airspeed=s.airspeed, rho=s.rho, rates=x[2:5], controls=x[5:])
        r = awevsm.solve(kite, s, opts)
        return jnp.stack([r.CL, r.CD, r.CY, r.Cl_s, r.Cm, r.Cn_s])

    def fd_jac(i):
        s = state(i)
        x0 = jnp.concatenate([jnp.stack([s.alpha, s.beta]), s.rates, s.controls])
        h = 1e-6
        cols = [
            (coeffs(x0.at[k].add(h), i) - coeffs(x0.at[k].add(-h), i)) / (2 * h) for k in range(x0.shape[0])
        ]
        return jnp.stack(cols, -1)

    t_fd = median_ms(fd_jac, max(5, args.reps // 5))
    print("# Stability Jacobian benchmark")
    print(
        f"jax {jax.__version__}, {platform.machine()}, {len(jax.devices())} CPU device(s); machine shared with other jobs: compare ratios, not absolute times"
    )
    print(f"kite: wing+HT+VT, {kite.spec.n_panels} panels, controls {kite.controls}")
    print()
    print("| quantity | time [ms] | relative to one solve |")
    print("|---|---:|---:|")
    print(f"| one VSM solve | {t_solve:.3f} | 1.00 |")
    print(
        f"| full Jacobian 6 × {5 + nc} (stability + body axes, jacfwd) | {t_jac:.3f} | {t_jac / t_solve:.2f} |"
    )
    print(
        f"| BASELINE: central differences, {2 * (5 + nc)} solves (stability axes only) | {t_fd:.3f} | {t_fd / t_solve:.2f} |"
    )
    print()
    print(f"first call (compile): solve {first_solve:.2f} s, derivatives {first_jac:.2f} s")


if __name__ == "__main__":
    main()
