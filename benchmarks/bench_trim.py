"""Timing benchmark and parameter studies of the circular-flight trim (``awevsm.flight``).

Prints Markdown:

* **Timing**: for MegAWES at several panel counts and both tether models, the first
  call (trace + compile + one trim), the median time of one trim after compilation,
  Levenberg–Marquardt iterations and the scaled residual, and the median of one VSM
  solve of the same kite for scale. Each timed trim has a different pitch angle (a
  fresh input). Target: one trim ≤ 50 ms after compile at 60 panels.
* ``--studies``: the thesis' parameter studies (pitch, mass, attachment point) on the
  built-in MegAWES, trim sensitivities, the tether comparison in the style of the
  thesis' Table 3 (simplified vs lumped-mass tether), the Zefiro-class kite and the
  eigenvalues of the linearised motion about the reference trim.
* ``--check-ad``: ``jax.jacfwd`` of :func:`awevsm.trim` itself (through its
  implicit ``custom_jvp`` rule) against :func:`awevsm.trim_sensitivities`.
* ``--reel-out``: the built-in MegAWES reeling out at W = 15 m/s (docs/trim.md §2, §7):
  trims over v_r, Loyd's scaling, the reel-out at which U0 is MegAWES' 60 m/s, the lumped
  tether, the gravity form, the size of the neglected Coriolis term and the reel-out at
  which the trim at MegAWES' 22 m/s meets its traction set-point.

Usage::

    python benchmarks/bench_trim.py [--panels 28,46,60] [--reps 20] [--studies]
                                    [--check-ad] [--reel-out] [--write]

``--write`` also writes the output to ``benchmarks/results/bench_trim.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import os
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
import awevsm.flight as T
from awevsm.flight.balance import kinematics
from awevsm.flight.problem import effective_problem
from awevsm.vsm.geometry import surface_slices
from awevsm.vsm.sections import section_report

T_TRIM_MS = 50.0
T_PANELS = 60
PANEL_SPLIT = {28: (16, 8, 4), 46: (30, 10, 6), 60: (40, 12, 8), 100: (70, 20, 10)}


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def megawes(n: int) -> awevsm.Kite:
    k = awevsm.load_kite("megawes")
    split = PANEL_SPLIT[n]
    return k.with_panels(split)


def timing(panels, reps, out):
    out.append("## Timing\n")
    out.append(
        "| kite | panels | tether | first call [s] | trim [ms] | iterations | residual | one VSM solve [ms] |"
    )
    out.append("|---|---:|---|---:|---:|---:|---:|---:|")
    rows = {}
    for n in panels:
        kite = megawes(n)
        cond = T.TrimConditions.create(kite)
        st = awevsm.State.create(0.1, airspeed=150.0, controls=[0.0, 0.0, 0.0])
        jax.block_until_ready(awevsm.solve(kite, st).CL)
        ts = []
        for i in range(reps):
            s2 = dataclasses.replace(st, alpha=jnp.asarray(0.1 + 1e-4 * i))
            t0 = time.perf_counter()
            jax.block_until_ready(awevsm.solve(kite, s2).CL)
            ts.append(time.perf_counter() - t0)
        t_vsm = 1e3 * float(np.median(ts))
        for tether in ("simple", "lumped"):
            opts = T.TrimOptions(tether=tether)
            log(f"trim: {n} panels, {tether} ...")
            t0 = time.perf_counter()
            r = T.trim(kite, cond, opts)
            jax.block_until_ready(r.x)
            first = time.perf_counter() - t0
            ts, its, res = [], [], []
            for i in range(reps):
                c = cond.replace(pitch=cond.pitch + 1e-4 * (i + 1))  # near the kite's default pitch
                t0 = time.perf_counter()
                r = T.trim(kite, c, opts)
                jax.block_until_ready(r.x)
                ts.append(time.perf_counter() - t0)
                its.append(int(r.iterations))
                res.append(float(r.residual))
                assert bool(r.converged)
            med = 1e3 * float(np.median(ts))
            rows[(n, tether)] = med
            out.append(
                f"| megawes | {n} | {tether} | {first:.1f} | {med:.1f} | {min(its)}–{max(its)} | "
                f"≤ {max(res):.1e} | {t_vsm:.2f} |"
            )
    out.append(
        "\nColumns: *first call*: trace + compile + one trim; *trim*: median wall time of one "
        "`awevsm.trim` after compilation (default guess, LM to ‖r‖∞ ≤ 1e-10, the "
        "final force breakdown), each call at a different pitch; *one VSM solve*: median of "
        "`awevsm.solve` of the same kite (α = 5.7°, 150 m/s) for scale.\n"
    )
    if (T_PANELS, "simple") in rows:
        m = rows[(T_PANELS, "simple")]
        out.append("| target | measured | status |\n|---|---:|---|")
        out.append(
            f"| one trim ≤ {T_TRIM_MS:.0f} ms after compile, {T_PANELS}-panel kite (simple tether) | "
            f"{m:.1f} ms | {'**met**' if m <= T_TRIM_MS else '**not met**'} |"
        )
        if (T_PANELS, "lumped") in rows:
            m = rows[(T_PANELS, "lumped")]
            out.append(
                f"| the same, lumped-mass tether | {m:.1f} ms | {'**met**' if m <= T_TRIM_MS else '**not met**'} |"
            )
        out.append("")


def _fmt_x(r):
    x = np.asarray(r.x)
    return f"{x[0]:.2f} | {x[1]:.1f} | {x[2]:.5f} | {x[3]:+.4f} | {x[4]:+.4f} | {x[5]:+.4f}"


def studies(out):
    from awevsm.validation.megawes_table import TRIM_PITCH_DEG as P0

    kite = awevsm.load_kite("megawes")
    # The realistic trim's pitch (docs/trim.md §7): body α ≈ 3°, inside MegAWES' table.
    cond = T.TrimConditions.create(kite, pitch=np.radians(P0))
    opts = T.TrimOptions()
    n = kite.spec.n_panels
    out.append(
        f"## Parameter studies (MegAWES, {n} panels, simple tether with its drag, thesis' form, "
        f"W = {float(cond.wind):.0f} m/s, L0 = {float(cond.tether.length):.2f} m)\n"
    )
    hdr = "| U0 [m/s] | R0 [m] | ε_t | ΔC_L elevator | ΔC_L aileron | ΔC_L rudder | α [°] | \\|F_T\\| [kN] | it. | residual |"
    sep = "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"

    def row(label, r):
        if not bool(r.converged):
            return f"| {label} | not converged (residual {float(r.residual):.1e}, aero converged {bool(r.aero_converged)}) |"
        return (
            f"| {label} | {_fmt_x(r)} | {np.degrees(float(r.alpha)):.2f} | {float(r.tether_tension) / 1e3:.1f} | "
            f"{int(r.iterations)} | {float(r.residual):.1e} |"
        )

    log("studies: pitch ...")
    out.append("### Pitch angle\n")
    out.append("| pitch [°] " + hdr + "\n" + sep)
    for p in (-12, -10, -8, -6, -4, -2, 0):
        out.append(row(f"{p}", T.trim(kite, cond.replace(pitch=np.radians(p)), opts)))
    log("studies: mass ...")
    out.append(f"\n### Mass (pitch {P0:g}°)\n")
    out.append("| mass [kg] " + hdr + "\n" + sep)
    m0 = float(kite.params["mass"]["mass"])
    for f in (0.25, 0.5, 1.0, 1.5, 2.0, 4.0):
        k = kite.replace(**{"mass.mass": f * m0})
        out.append(row(f"{f * m0:.0f}", T.trim(k, cond, opts)))
    log("studies: attachment ...")
    out.append(f"\n### Attachment point (pitch {P0:g}°; offsets from the CG, geometry axes: x aft, z up)\n")
    out.append("| Δx, Δz [m] " + hdr + "\n" + sep)
    a0 = np.asarray(kite.params["tether"]["attachment"])
    for dx, dz in (
        (0.0, 0.0),
        (-0.5, 0.0),
        (-0.25, 0.0),
        (0.25, 0.0),
        (0.5, 0.0),
        (0.0, -0.5),
        (0.0, -1.0),
        (-0.25, -0.5),
    ):
        k = kite.replace(**{"tether.attachment": a0 + np.array([dx, 0.0, dz])})
        out.append(row(f"{dx:+.2f}, {dz:+.2f}", T.trim(k, cond, opts)))

    log("studies: sensitivities ...")
    s = T.trim_sensitivities(kite, cond, opts)
    out.append(f"\n### Trim sensitivities at pitch {P0:g}° (implicit differentiation)\n")
    out.append(
        "| parameter | dU0 | dR0 | dε_t | dΔC_L,e | dΔC_L,a | dΔC_L,r |\n|---|---:|---:|---:|---:|---:|---:|"
    )
    names = {
        "wind": "wind [per m/s]",
        "pitch": "pitch [per rad]",
        "mass": "mass [per kg]",
        "tail_area": "HT area [per m²]",
    }
    for k_, lab in names.items():
        out.append(f"| {lab} | " + " | ".join(f"{v:.4g}" for v in np.asarray(s[k_])) + " |")
    att = np.asarray(s["attachment"])
    for j, ax in enumerate("xyz"):
        out.append(f"| attachment {ax} [per m] | " + " | ".join(f"{v:.4g}" for v in att[:, j]) + " |")

    log("studies: tethers ...")
    out.append(
        "\n### Tether force at trim: simplified vs lumped-mass (the thesis' Table 3)\n\n"
        f"MegAWES, its tether (reference-data.md §2.4), W = 15 m/s, pitch {P0:g}°. Rotating-frame "
        "components of the tether force on the kite: x along the flight velocity, y radially "
        "outward, z along the circle axis toward the ground station's side. Gravity form: "
        "circle-axis elevation 26.9° (`circle_simInput.yaml`), the kite at the top of the circle.\n"
    )
    out.append(
        "| form | tether model | F_Tx [kN] | F_Ty [kN] | F_Tz [kN] | \\|F_T\\| [kN] | U0 [m/s] | R0 [m] | it. |\n"
        "|---|---|---:|---:|---:|---:|---:|---:|---:|"
    )
    pairs = []
    for grav in (False, True):
        form = "gravity, β_e 26.9°" if grav else "thesis (no g)"
        res = {}
        for label, o, c in (
            ("simplified (line + its drag)", T.TrimOptions(gravity=grav), cond),
            ("lumped mass (MegAWES, fixed)", T.TrimOptions(gravity=grav, tether="lumped"), cond),
            ("simplified, no drag", T.TrimOptions(gravity=grav, tether_drag=False), cond),
            ("lumped, C_D,t = 0", T.TrimOptions(gravity=grav, tether="lumped"), cond.replace(tether_cd=0.0)),
        ):
            r = T.trim(kite, c, o)
            assert bool(r.converged), (form, label)
            f = np.asarray(r.forces["tether"]) / 1e3
            res[label] = f
            out.append(
                f"| {form} | {label} | {f[0]:.2f} | {f[1]:.2f} | {f[2]:.2f} | {np.linalg.norm(f):.2f} | "
                f"{float(r.x[0]):.2f} | {float(r.x[1]):.1f} | {int(r.iterations)} |"
            )
        pairs.append((form, res))
    out.append("\nRelative difference lumped vs simplified, per component:\n")
    out.append("| form | pair | x | y | z |\n|---|---|---:|---:|---:|")
    for form, res in pairs:
        for a, b in (
            ("lumped mass (MegAWES, fixed)", "simplified (line + its drag)"),
            ("lumped, C_D,t = 0", "simplified, no drag"),
        ):
            with np.errstate(divide="ignore", invalid="ignore"):
                d = res[a] / res[b] - 1
            cells = " | ".join("—" if abs(res[b][i]) < 1e-6 else f"{100 * d[i]:+.2f} %" for i in range(3))
            out.append(f"| {form} | {a} vs {b} | {cells} |")

    log("studies: zefiro-class ...")
    z = awevsm.load_kite("zefiro-class")
    out.append("\n### Zefiro-class kite (all values assumed; not the published Zefiro), pitch 0\n")
    out.append("| W [m/s] | tether | form " + hdr + "\n|---:|---|---" + sep)
    for W in (8.0, 10.0, 12.0):
        cz = T.TrimConditions.create(z, wind=W)
        for o, lab in (
            (T.TrimOptions(), "simple | thesis"),
            (T.TrimOptions(tether="lumped"), "lumped | thesis"),
            (T.TrimOptions(gravity=True), "simple | gravity"),
        ):
            r = T.trim(z, cz, o)
            out.append(row(f"{W:.0f} | {lab}", r))

    log("studies: stability ...")
    base = T.trim(kite, cond, opts)
    st = T.linear_stability(kite, cond, base, opts)
    ev = np.sort_complex(np.asarray(st.eigenvalues))
    out.append(f"\n### Linearised motion about the reference trim (pitch {P0:g}°, simple tether)\n")
    out.append(f"max |ds/dt| at the trim: {np.abs(st.rhs_at_trim).max():.1e}\n")
    out.append("| eigenvalue [1/s] | period [s] | time to double/half [s] |\n|---|---:|---:|")
    for e in ev:
        if e.imag < -1e-12:
            continue
        per = f"{2 * np.pi / e.imag:.2f}" if e.imag > 1e-12 else "—"
        t2 = f"{np.log(2) / abs(e.real):.2f}" if abs(e.real) > 1e-9 else "∞"
        out.append(
            f"| {e.real:+.4f} {'±' if e.imag > 1e-12 else ''}{f' {e.imag:.4f}i' if e.imag > 1e-12 else ''} | {per} | {t2} |"
        )
    out.append("")


def check_ad(out):
    kite = megawes(28)
    cond = T.TrimConditions.create(kite)
    opts = T.TrimOptions()
    log("check-ad: jacfwd through trim() ...")
    s = T.trim_sensitivities(kite, cond, opts, parameters=("wind", "pitch", "mass"))

    def f(p):
        k = kite.replace(**{"mass.mass": p[2]})
        return T.trim(k, cond.replace(wind=p[0], pitch=p[1]), opts).x

    J = np.asarray(jax.jacfwd(f)(jnp.array([float(cond.wind), float(cond.pitch), 6885.166])))
    ref = np.stack([np.asarray(s[n]) for n in ("wind", "pitch", "mass")], 1)
    err = np.abs(J - ref).max(axis=0) / np.abs(ref).max(axis=0)
    out.append("## jacfwd through trim() vs trim_sensitivities\n")
    out.append(
        "MegAWES 28 panels: largest column-scaled difference (wind, pitch, mass): "
        + ", ".join(f"{e:.1e}" for e in err)
        + "\n"
    )


def reel_out(out):
    from awevsm.validation import megawes_table as mt

    kite = awevsm.load_kite("megawes")
    w = 15.0
    cond = T.TrimConditions.create(kite, wind=w)  # the kite file's pitch, -6°
    opts = T.TrimOptions()
    m = float(kite.params["mass"]["mass"])
    L0 = float(cond.tether.length)
    out.append(
        f"## Reel-out (MegAWES, {kite.spec.n_panels} panels, simple tether with its drag, thesis' form, "
        f"W = {w:.0f} m/s, pitch {np.degrees(float(cond.pitch)):g}°)\n"
    )

    def trim(v, c=cond, o=opts):
        return T.trim(kite, c.replace(reel_out=v), o)

    def cone(r):
        return float(r.ground_distance) / (L0 * (1 + float(r.eps_t)))  # cos κ

    log("reel-out: trims over v_r ...")
    s = T.trim_sensitivities(kite, cond.replace(reel_out=w / 3), opts, parameters=("reel_out",))
    v60 = w / 3 + (mt.OPERATING["initial_speed"] - float(s["trim"].U0)) / float(s["reel_out"][0])
    fixed = trim(0.0)
    out.append(
        "| v_r [m/s] | U0 [m/s] | R0 [m] | ε_t | ΔC_L elevator | ΔC_L aileron | ΔC_L rudder | α [°] | β [°] | "
        "V [m/s] | \\|F_T\\| [kN] | T v_r [MW] | U0/U0(0) | (W − v_r cos κ)/W | T/T(0) | it. |"
    )
    out.append("|---:|" + "---:|" * 15)
    for v in (0.0, 4.0, w / 3, v60, 6.0, 7.0):
        r = trim(v)
        if not bool(r.converged):
            out.append(f"| {v:.3f} | not converged (residual {float(r.residual):.1e}) |")
            continue
        t = float(r.tether_tension)
        out.append(
            f"| {v:.3f} | {_fmt_x(r)} | {np.degrees(float(r.alpha)):.2f} | {np.degrees(float(r.beta)):.2f} | "
            f"{float(r.airspeed):.2f} | {t / 1e3:.1f} | {t * v / 1e6:.3f} | {float(r.U0) / float(fixed.U0):.4f} | "
            f"{(w - v * cone(r)) / w:.4f} | {t / float(fixed.tether_tension):.4f} | {int(r.iterations)} |"
        )
    out.append(
        f"\nv_r = {v60:.3f} m/s is one Newton step from W/3 on dU0/dv_r = {float(s['reel_out'][0]):.4f} "
        "(trim_sensitivities) toward U0 = 60 m/s.\n"
    )

    log("reel-out: lumped tether, gravity form ...")
    rs, rl = trim(w / 3), trim(w / 3, o=T.TrimOptions(tether="lumped"))
    out.append("### Lumped tether at v_r = W/3\n")
    out.append("| tether | U0 [m/s] | R0 [m] | ε_t | ΔC_L e | ΔC_L a | ΔC_L r | \\|F_T\\| [kN] |")
    out.append("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, r in (("simple", rs), ("lumped", rl)):
        out.append(f"| {name} | {_fmt_x(r)} | {float(r.tether_tension) / 1e3:.1f} |")
    out.append("\n### Gravity form (elevation 26.9°, the top of the circle)\n")
    out.append(
        "| v_r [m/s] | U0 [m/s] | R0 [m] | ε_t | ΔC_L e | ΔC_L a | ΔC_L r | β [°] | \\|F_T\\| [kN] | "
        "fin-tip α_eff [°] | fin-tip ∂F/∂Γ |"
    )
    out.append("|---:|" + "---:|" * 10)
    og = T.TrimOptions(gravity=True)
    fin = surface_slices(kite.spec)["vt"]
    tips = [fin.start, fin.stop - 1]
    why = []
    x = None
    # Warm-started from the last converged trim: the fin tips' approach to the fold.
    for v in (0.0, 2.0, 3.0, 3.02, 3.04, 3.06, 3.08, 3.10, 4.0):
        cv = cond.replace(reel_out=v)
        r = T.trim(kite, cv, og, guess=x)
        if not bool(r.converged):
            d = T.trim_diagnosis(kite, cv, r, og)
            out.append(
                f"| {v:g} | not converged (residual {float(r.residual):.1e}, aero converged "
                f"{bool(r.aero_converged)}, β {np.degrees(float(r.beta)):.1f}°, ΔC_L rudder "
                f"{float(r.x[5]):+.3f}): {d.reason} |"
            )
            why.append(f"- v_r = {v:g} m/s: {d.message}")
            continue
        x = np.asarray(r.x)
        c, o = effective_problem(cv, og)
        kin = kinematics(kite, c, x, o)
        s = section_report(kin["kite_cg"], kin["state"], awevsm.solve(kin["kite_cg"], kin["state"], o.solver).gamma, o.solver)
        out.append(
            f"| {v:g} | {_fmt_x(r)} | {np.degrees(float(r.beta)):.2f} | {float(r.tether_tension) / 1e3:.1f} | "
            + ", ".join(f"{np.degrees(s.alpha_eff[i]):.2f}" for i in tips)
            + " | "
            + ", ".join(f"{s.diagonal[i]:.3f}" for i in tips)
            + " |"
        )
    out.append(
        "\nEach trim starts from the last converged one. `trim_diagnosis` of the rows that do not "
        "converge:\n\n" + "\n".join(why) + "\n"
    )

    log("reel-out: Coriolis estimate ...")
    # The gravity form with β_e = 0 and φ = −90° puts m g along −x_R (against the flight) and
    # leaves the wind the thesis' (0, 0, −W): a tangential force of m g, fixed-point on g.
    out.append("\n### The neglected Coriolis term at v_r = W/3\n")
    out.append("| tangential force | F [kN] | U0 [m/s] | R0 [m] | \\|F_T\\| [kN] |")
    out.append("|---|---:|---:|---:|---:|")
    out.append(
        f"| none (the trim) | 0 | {float(rs.U0):.2f} | {float(rs.R0):.1f} | {float(rs.tether_tension) / 1e3:.1f} |"
    )
    for label, k in (("2 m Ω v_r sin κ (constant Ω)", 2.0), ("m Ω v_r sin κ (constant U0)", 1.0)):
        r = rs
        for _ in range(4):
            g = k * float(r.omega) * (w / 3) * np.sqrt(1 - cone(r) ** 2)
            cg = cond.replace(reel_out=w / 3, g=g, elevation=0.0, azimuth=-np.pi / 2)
            r = T.trim(kite, cg, og)
        out.append(
            f"| {label} | {m * g / 1e3:.2f} | {float(r.U0):.2f} | {float(r.R0):.1f} | "
            f"{float(r.tether_tension) / 1e3:.1f} |"
        )
    out.append(
        f"\nThe aerodynamic force along x_R at v_r = W/3: {float(rs.forces['aero'][0]) / 1e3:.1f} kN.\n"
    )

    log("reel-out: MegAWES' set-point at 22 m/s ...")
    c22 = cond.replace(wind=22.0)
    target = mt.OPERATING["traction_setpoint"]
    a, b = 6.0, 7.0
    ta, tb = float(trim(a, c22).tether_tension), float(trim(b, c22).tether_tension)
    for _ in range(3):  # secant on the tension
        c = b + (target - tb) * (b - a) / (tb - ta)
        a, ta, b, tb = b, tb, c, float(trim(c, c22).tether_tension)
    r = trim(b, c22)
    out.append(
        f"At W = 22 m/s the trim's tension is the traction set-point ({target / 1e3:.0f} kN) at v_r = {b:.2f} m/s "
        f"(v_r/W = {b / 22:.3f}; U0 {float(r.U0):.1f} m/s, R0 {float(r.R0):.1f} m); with the tether fixed it is "
        f"{float(trim(0.0, c22).tether_tension) / 1e3:.0f} kN.\n"
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--panels", default="28,46,60")
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--studies", action="store_true")
    ap.add_argument("--check-ad", action="store_true")
    ap.add_argument("--reel-out", action="store_true")
    ap.add_argument("--no-timing", action="store_true")
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args(argv)
    panels = [int(p) for p in args.panels.split(",") if p]
    for p in panels:
        if p not in PANEL_SPLIT:
            ap.error(f"--panels: one of {sorted(PANEL_SPLIT)}")
    load0 = os.getloadavg()
    out = ["# awevsm trim benchmark\n"]
    out.append(f"- date: {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')}")
    out.append(
        f"- jax {jax.__version__}, jaxlib {jaxlib.__version__}, device {jax.devices()[0].platform}, "
        f"python {platform.python_version()}, cores: {os.cpu_count()}"
    )
    out.append(
        f"- command: `python benchmarks/bench_trim.py {' '.join(argv if argv is not None else sys.argv[1:])}`"
    )
    body = []
    if not args.no_timing:
        timing(panels, args.reps, body)
    if args.studies:
        studies(body)
    if args.check_ad:
        check_ad(body)
    if args.reel_out:
        reel_out(body)
    load1 = os.getloadavg()
    out.append(
        f"- load average (1/5/15 min) at start: {' / '.join(f'{x:.2f}' for x in load0)}, at end: "
        f"{' / '.join(f'{x:.2f}' for x in load1)} (other processes may share the machine)\n"
    )
    text = "\n".join(out + body) + "\n"
    print(text)
    if args.write:
        p = Path(__file__).parent / "results" / "bench_trim.md"
        p.parent.mkdir(exist_ok=True)
        p.write_text(text)
        log(f"wrote {p}")


if __name__ == "__main__":
    main()
