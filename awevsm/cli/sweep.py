"""``awevsm sweep``: an α sweep, printed as a table, JSON or CSV, optionally plotted."""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

from awevsm.cli import common

__all__ = ["add_parser", "run", "sweep_points"]


def add_parser(subparsers) -> None:
    """Add the ``sweep`` subcommand to ``subparsers`` (from ``add_subparsers``)."""
    p = subparsers.add_parser(
        "sweep",
        parents=[common.kite_options()],
        help="sweep the angle of attack",
        description="Solve a list of angles of attack. A LIST is one value, a comma list "
        '"0,2,5" or START:STOP:STEP (STOP included when on the grid). Write a negative '
        "start as --alpha=-4:12:1 or --alpha -4:12:1.",
    )
    p.add_argument("--alpha", required=True, metavar="LIST", help="angles of attack [deg]")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print JSON")
    fmt.add_argument("--csv", action="store_true", help="print CSV")
    p.add_argument("--plot", metavar="FILE.png", default=None, help="write CL, CD, Cm against α to a PNG")
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: when stderr is a terminal and there are more than "
        f"{common.CHUNK} points)",
    )
    common.add_batch_options(p)


def sweep_points(kite, options, alphas_deg, beta_deg, airspeed, rho, rates, progress, devices=1, warm=False):
    """Solve the angles ``alphas_deg`` [deg] in chunks of :data:`~awevsm.cli.common.CHUNK`
    points; one :func:`~awevsm.cli.common.point_record` per angle."""
    from tqdm import tqdm

    from awevsm.analyses.sweep import grid, sweep

    n = len(alphas_deg)
    if progress is None:
        progress = n > common.CHUNK and sys.stderr.isatty()
    states = grid(
        alpha=np.deg2rad(np.asarray(alphas_deg, dtype=float)), beta=math.radians(beta_deg),
        airspeed=float(airspeed), rho=float(rho), p=rates[0], q=rates[1], r=rates[2],
    )  # fmt: skip
    with tqdm(total=n, disable=not progress, file=sys.stderr, unit="pt", desc="awevsm sweep") as bar:
        r = sweep(
            kite, states, options, chunk=common.CHUNK, devices=common.check_devices(devices),
            warm_start=warm, distributions=False, progress=bar.update,
        )  # fmt: skip
    return [common.point_record(a, beta_deg, airspeed, r, j) for j, a in enumerate(alphas_deg)]


def _print_table(kite, options, points, beta_deg, airspeed, rho, rates):
    print(common.header(kite, options, beta_deg, airspeed, rho, rates))
    cols = ["alpha_deg", *common.COEFFS, "conv", "residual", "iter"]
    widths = [10, *([11] * len(common.COEFFS)), 5, 10, 5]
    print(" ".join(f"{c:>{w}}" for c, w in zip(cols, widths, strict=True)))
    for p in points:
        cells = [f"{p['alpha_deg']:>10g}"]
        cells += [common.fmt_fixed(p[k], 11) for k in common.COEFFS]
        cells += [
            f"{'yes' if p['converged'] else 'NO':>5}",
            f"{p['residual']:>10.2e}",
            f"{p['iterations']:>5d}",
        ]
        print(" ".join(cells))


def _print_csv(points):
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(common.POINT_KEYS)
    for p in points:
        w.writerow(
            [("true" if p[k] else "false") if k == "converged" else repr(p[k]) for k in common.POINT_KEYS]
        )


def _write_plot(path: Path, points, title: str):
    """CL(α), CD(α), Cm(α) subplots, drawn with the Agg backend (never shown)."""
    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:  # switching would close pyplot's figures
        matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from awevsm.io.outputs import save_figure

    alpha = np.array([p["alpha_deg"] for p in points])
    bad = np.array([not p["converged"] for p in points])
    fig = Figure(figsize=(6.0, 8.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    for ax, key in zip(axes, ("CL", "CD", "Cm"), strict=True):
        y = np.array([p[key] for p in points])
        ax.plot(alpha, y, "o-", ms=3, lw=1.2, color="C0")
        if bad.any():
            ax.plot(alpha[bad], y[bad], "x", ms=7, color="C3", label="not converged")
            ax.legend(loc="best", fontsize="small")
        ax.set_ylabel(key)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("α [deg]")
    axes[0].set_title(title, fontsize="medium")
    save_figure(fig, path, "--plot")


def run(args) -> int:
    """Run ``sweep``: 0 all converged, 3 some point did not (all are still printed)."""
    alphas = common.parse_list(args.alpha, "--alpha")
    plot = common.check_plot_path(args.plot) if args.plot else None
    kite, options, beta_deg, rates = common.setup(args)
    points = sweep_points(
        kite, options, alphas, beta_deg, args.airspeed, args.rho, rates, args.progress,
        args.devices, args.warm_start,
    )  # fmt: skip
    if args.json:
        print(common.dump_json({"kite": kite.name, "model": options.model, "points": points}))
    elif args.csv:
        _print_csv(points)
    else:
        _print_table(kite, options, points, beta_deg, args.airspeed, args.rho, rates)
    sys.stdout.flush()
    if plot is not None:
        title = common.header(kite, options, beta_deg, args.airspeed, args.rho, rates)
        _write_plot(plot, points, title)
    return common.report_not_converged(points)
