"""The ``awevsm`` command line: one operating point (``solve``) or an α sweep (``sweep``).

Angles are in degrees on the command line and in the output; the library itself works
in radians. Exit status: 0 success, 2 bad input (a one-line ``awevsm: error: ...`` on
stderr naming the field), 3 when any point did not converge (the results are still
printed; the points are named on stderr).

With ``--json`` or ``--csv`` stdout holds only the JSON document or the CSV table;
everything else (warnings, the progress bar) goes to stderr.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
from pathlib import Path

import jax
import numpy as np

import awevsm

__all__ = ["main", "parse_list"]

EXIT_OK = 0
EXIT_INPUT = 2
EXIT_NOT_CONVERGED = 3

#: Largest number of points solved in one vmapped call.
CHUNK = 256
#: Largest number of points a LIST may expand to.
MAX_POINTS = 100_000

COEFFS = ("CL", "CD", "CY", "Cl", "Cm", "Cn")
POINT_KEYS = ("alpha_deg", "beta_deg", "airspeed", *COEFFS, "converged", "residual", "iterations")

# Options whose value may start with "-" (a negative number, a negative range start).
_VALUE_OPTIONS = ("--alpha", "--beta", "--airspeed", "--rho", "--rates", "--x", "--z")


# --------------------------------------------------------------------------- parsing


def _float(text: str, field: str, expected: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise awevsm.InputError(field, text, expected) from None
    if not math.isfinite(v):
        raise awevsm.InputError(field, text, expected)
    return v


def parse_list(text: str, field: str = "--alpha") -> list[float]:
    """Parse a LIST: one value ``"5"``, a comma list ``"0,2,5"`` or a range
    ``"START:STOP:STEP"``.

    A range includes STOP when STOP lies on the grid START + k·STEP to within 1e-9
    (in units of STEP): ``"0:10:2"`` gives 0, 2, 4, 6, 8, 10 and ``"0:9:2"`` gives
    0, 2, 4, 6, 8. Grid values are rounded to 12 decimals (so ``"0:1:0.1"`` gives 0.3,
    not 0.30000000000000004). Raises :class:`~awevsm.InputError` naming ``field``.
    """
    expected = 'a finite number, a comma list "0,2,5" or START:STOP:STEP, e.g. "0:10:2"'
    if not isinstance(text, str) or not text.strip():
        raise awevsm.InputError(field, text, expected)
    s = text.strip()
    if ":" in s:
        parts = s.split(":")
        if len(parts) != 3:
            raise awevsm.InputError(field, text, expected)
        start, stop, step = (_float(p.strip(), field, expected) for p in parts)
        if step == 0:
            raise awevsm.InputError(field, text, "a non-zero STEP in START:STOP:STEP")
        k = (stop - start) / step
        if not math.isfinite(k) or k + 1 > MAX_POINTS:
            raise awevsm.InputError(field, text, f"a range of at most {MAX_POINTS} points")
        if k < -1e-9:
            raise awevsm.InputError(field, text, "a STEP whose sign takes START towards STOP")
        m = round(k)
        on_grid = abs(k - m) <= 1e-9
        n = max(m if on_grid else math.floor(k), 0) + 1
        values = [round(start + i * step, 12) for i in range(n)]
        if on_grid:
            values[-1] = stop
        return [v + 0.0 for v in values]  # no -0.0
    values = [_float(p.strip(), field, expected) for p in s.split(",")]
    if len(values) > MAX_POINTS:
        raise awevsm.InputError(field, text, f"at most {MAX_POINTS} points")
    return values


def _parse_rates(text: str) -> tuple[float, float, float]:
    expected = 'three finite numbers "p,q,r" (non-dimensional body rates)'
    parts = text.split(",")
    if len(parts) != 3:
        raise awevsm.InputError("--rates", text, expected)
    p, q, r = (_float(x.strip(), "--rates", expected) for x in parts)
    return p, q, r


class _ArgumentError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser that raises instead of exiting, so main() returns the code."""

    def error(self, message):
        raise _ArgumentError(f"{self.prog}: error: {message}")


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="awevsm",
        description="Vortex Step Method aerodynamics of airborne-wind-energy kites.",
        epilog="Examples:\n"
        "  awevsm solve rectangular-ar10 --alpha 5\n"
        "  awevsm sweep rectangular-ar10 --alpha 0:10:2 --csv > polar.csv\n"
        "  awevsm sweep my_kite.toml --alpha=-4:12:1 --set wing.dihedral_deg=5 --plot polar.png\n"
        f"Built-in kites: {', '.join(awevsm.builtin_kites())}.\n"
        "Exit status: 0 ok, 2 bad input, 3 some point did not converge.\n"
        "Compiled solves are cached in ~/.cache/awevsm/jax (AWEVSM_CACHE_DIR=DIR moves it, "
        "AWEVSM_CACHE_DIR=off turns it off).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"awevsm {awevsm.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    common = _Parser(add_help=False)
    common.add_argument("kite", metavar="KITE", help="built-in kite name or path to a .toml kite file")
    common.add_argument("--beta", default="0", metavar="B", help="sideslip angle [deg] (default 0)")
    common.add_argument(
        "--airspeed", type=float, default=20.0, metavar="V", help="apparent wind speed [m/s] (default 20)"
    )
    common.add_argument(
        "--rho", type=float, default=1.225, metavar="R", help="air density [kg/m³] (default 1.225)"
    )
    common.add_argument(
        "--rates",
        default="0,0,0",
        metavar="p,q,r",
        help="non-dimensional body rates p̂=pb/2V, q̂=qc/2V, r̂=rb/2V (default 0,0,0)",
    )
    common.add_argument(
        "--model",
        type=str.upper,
        choices=("VSM", "LLT"),
        default="VSM",
        help="aerodynamic model (default VSM)",
    )
    common.add_argument(
        "--filaments", type=int, choices=(3, 5), default=5, help="filaments per horseshoe (default 5)"
    )
    common.add_argument(
        "--wake", choices=("freestream", "body"), default="freestream",
        help="trailing legs along V∞ (default) or along body x as AVL; with 'body' a sweep shares one "
        "vortex system and runs about ten times faster (docs/scale.md)",
    )  # fmt: skip
    common.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a kite parameter in file units, e.g. wing.dihedral_deg=5 (repeatable)",
    )
    # Hidden: the Newton iteration limit (lets tests force non-convergence).
    common.add_argument("--max-iter", dest="max_iter", type=int, default=None, help=argparse.SUPPRESS)

    p_solve = sub.add_parser(
        "solve",
        parents=[common],
        help="solve one operating point",
        description="Solve one operating point and print the coefficients.",
    )
    p_solve.add_argument("--alpha", required=True, metavar="A", help="angle of attack [deg]")
    p_solve.add_argument("--json", action="store_true", help="print JSON (with the spanwise distribution)")

    p_sweep = sub.add_parser(
        "sweep",
        parents=[common],
        help="sweep the angle of attack",
        description="Solve a list of angles of attack. A LIST is one value, a comma list "
        '"0,2,5" or START:STOP:STEP (STOP included when on the grid). Write a negative '
        "start as --alpha=-4:12:1 or --alpha -4:12:1.",
    )
    p_sweep.add_argument("--alpha", required=True, metavar="LIST", help="angles of attack [deg]")
    fmt = p_sweep.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print JSON")
    fmt.add_argument("--csv", action="store_true", help="print CSV")
    p_sweep.add_argument(
        "--plot", metavar="FILE.png", default=None, help="write CL, CD, Cm against α to a PNG"
    )
    p_sweep.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help=f"progress bar on stderr (default: when stderr is a terminal and there are more than {CHUNK} points)",
    )
    _add_batch_options(p_sweep)

    p_lut = sub.add_parser(
        "lut",
        parents=[common],
        help="write aerodynamic look-up tables (CSV, YAML)",
        description="Solve the grid alpha x beta x controls and write the coefficient tables. "
        "--beta takes a LIST here. The format follows the suffix of --out: .csv (one row per "
        "point) or .yaml/.yml (MegAWES' aero layout); --out may be repeated. Angles in degrees; "
        'a control\'s values are degrees for model = "polar" controls, the delta C_L otherwise.',
    )
    p_lut.add_argument("--alpha", required=True, metavar="LIST", help="angles of attack [deg], increasing")
    p_lut.add_argument(
        "--delta",
        action="append",
        default=[],
        metavar="NAME=LIST",
        help="a control axis, e.g. elevator=-5:5:5 (repeatable)",
    )
    p_lut.add_argument(
        "--out", action="append", required=True, metavar="FILE", help="table file (.csv, .yaml, .yml)"
    )
    p_lut.add_argument(
        "--progress", action=argparse.BooleanOptionalAction, default=None, help="progress bar on stderr"
    )
    _add_batch_options(p_lut)
    from awevsm.cli import stability as cli_stability

    cli_stability.add_parsers(sub, common)
    from awevsm.cli import trim as trim_cli
    from awevsm.io import avl_export, avl_import

    avl_export.add_parser(sub)
    avl_import.add_parser(sub)
    trim_cli.add_trim_parser(sub)
    p_val = sub.add_parser(
        "validate",
        help="reproduce the thesis' validation build-up and write a report",
        description="Run the validation cases (elliptic wing vs analytic, dihedral Clβ, downwash, tail "
        "moments, VSM vs AVL, full kite, trim) and write DIR/report.md with tables and PNG figures. "
        "Exit status 1 if a case fails.",
    )
    p_val.add_argument("--out", default="validation", metavar="DIR", help="output folder (default ./validation)")
    p_val.add_argument("--quick", action="store_true", help="fewer points per case (for tests)")
    p_val.add_argument("--case", action="append", default=None, metavar="NAME", help="run only this case (repeatable)")
    return parser


def _add_batch_options(p):
    p.add_argument(
        "--devices", type=int, default=1, metavar="N",
        help="split each chunk of points over N devices (default 1; docs/scale.md)",
    )  # fmt: skip
    p.add_argument(
        "--warm-start", dest="warm_start", action="store_true",
        help="continuation in alpha: start each angle from the previous one's solution (stall)",
    )  # fmt: skip


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--alpha -4:12:1`` → ``--alpha=-4:12:1``, so argparse does not take the value for
    an option (it only recognises plain negative numbers such as ``-4`` by itself)."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if (
            a in _VALUE_OPTIONS
            and i + 1 < len(argv)
            and len(argv[i + 1]) > 1
            and argv[i + 1][0] == "-"
            and (
                argv[i + 1][1].isdigit()
                or argv[i + 1][1] == "."
                or argv[i + 1][1:4].lower() in ("inf", "nan")
            )
        ):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


# --------------------------------------------------------------------------- solving


def _setup(args):
    """Kite, options and the validated scalar state inputs (SI, radians) from the args."""
    beta_deg = parse_list(args.beta, "--beta")
    if len(beta_deg) != 1:
        raise awevsm.InputError("--beta", args.beta, "a single value [deg]")
    beta_deg = beta_deg[0]
    rates = _parse_rates(args.rates)
    # Validates airspeed, rho (names the field, e.g. "invalid airspeed = -1.0; ...").
    awevsm.State.create(0.0, math.radians(beta_deg), args.airspeed, args.rho, rates)
    kw = dict(model=args.model, filaments=args.filaments, wake=args.wake)
    if args.max_iter is not None:
        kw["max_iter"] = args.max_iter
    try:
        options = awevsm.SolverOptions(**kw)
    except awevsm.InputError as exc:
        if exc.field == "max_iter":
            raise awevsm.InputError("--max-iter", exc.value, exc.expected) from None
        raise
    kite = awevsm.load_kite(args.kite)
    if args.overrides:
        kite = awevsm.apply_overrides(kite, args.overrides)
    return kite, options, beta_deg, rates


def _point(alpha_deg, beta_deg, airspeed, r, i=None) -> dict:
    get = (lambda x: np.asarray(x)) if i is None else (lambda x: np.asarray(x)[i])
    p = {"alpha_deg": float(alpha_deg), "beta_deg": float(beta_deg), "airspeed": float(airspeed)}
    for k in COEFFS:
        p[k] = float(get(getattr(r, k)))
    p["converged"] = bool(get(r.converged))
    p["residual"] = float(get(r.residual))
    p["iterations"] = int(get(r.iterations))
    return p


def _devices(n: int) -> int:
    avail = jax.device_count()
    if not 1 <= n <= avail:
        raise awevsm.InputError("--devices", n, f"an integer in [1, {avail}] (devices available)")
    return n


def _sweep_points(kite, options, alphas_deg, beta_deg, airspeed, rho, rates, progress, devices=1, warm=False):
    from tqdm import tqdm

    from awevsm.analyses.sweep import grid, sweep

    n = len(alphas_deg)
    if progress is None:
        progress = n > CHUNK and sys.stderr.isatty()
    states = grid(
        alpha=np.deg2rad(np.asarray(alphas_deg, dtype=float)), beta=math.radians(beta_deg),
        airspeed=float(airspeed), rho=float(rho), p=rates[0], q=rates[1], r=rates[2],
    )  # fmt: skip
    with tqdm(total=n, disable=not progress, file=sys.stderr, unit="pt", desc="awevsm sweep") as bar:
        r = sweep(
            kite, states, options, chunk=CHUNK, devices=_devices(devices), warm_start=warm,
            distributions=False, progress=bar.update,
        )  # fmt: skip
    return [_point(a, beta_deg, airspeed, r, j) for j, a in enumerate(alphas_deg)]


# --------------------------------------------------------------------------- output


def _json_safe(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    return x


def _dump_json(doc: dict) -> str:
    return json.dumps(_json_safe(doc), indent=2, allow_nan=False)


def _g(x: float) -> str:
    return f"{x:g}"


def _f(x: float, width: int) -> str:
    """Fixed 6 decimals, without a "-" on values that round to zero."""
    t = f"{x:.6f}"
    if t.lstrip("-").strip("0.") == "":
        t = t.lstrip("-")
    return f"{t:>{width}}"


def _status_text(p: dict) -> str:
    word = "converged" if p["converged"] else "NOT converged"
    return f"{word} (residual {p['residual']:.3g}, {p['iterations']} iterations)"


def _header(kite, options, beta_deg, airspeed, rho, rates) -> str:
    return (
        f"kite {kite.name}, {options.model}, {options.filaments} filaments, wake {options.wake}; "
        f"beta = {_g(beta_deg)} deg, V = {_g(airspeed)} m/s, rho = {_g(rho)} kg/m^3, "
        f"rates = ({', '.join(_g(x) for x in rates)})"
    )


def _print_solve_table(kite, options, p, rho, rates):
    lines = [
        _header(kite, options, p["beta_deg"], p["airspeed"], rho, rates),
        f"alpha = {_g(p['alpha_deg'])} deg",
        "",
    ]
    lines += [f"  {k:<3} {_f(p[k], 12)}" for k in COEFFS]
    lines += ["", _status_text(p)]
    print("\n".join(lines))


def _print_sweep_table(kite, options, points, beta_deg, airspeed, rho, rates):
    print(_header(kite, options, beta_deg, airspeed, rho, rates))
    cols = ["alpha_deg", *COEFFS, "conv", "residual", "iter"]
    widths = [10, *([11] * len(COEFFS)), 5, 10, 5]
    print(" ".join(f"{c:>{w}}" for c, w in zip(cols, widths, strict=True)))
    for p in points:
        cells = [f"{p['alpha_deg']:>10g}"]
        cells += [_f(p[k], 11) for k in COEFFS]
        cells += [
            f"{'yes' if p['converged'] else 'NO':>5}",
            f"{p['residual']:>10.2e}",
            f"{p['iterations']:>5d}",
        ]
        print(" ".join(cells))


def _print_csv(points):
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(POINT_KEYS)
    for p in points:
        w.writerow([("true" if p[k] else "false") if k == "converged" else repr(p[k]) for k in POINT_KEYS])


def _check_plot_path(path: str) -> Path:
    """Checked before any solve: a writable file path with an image suffix."""
    from awevsm.io.outputs import check_figure_path

    return check_figure_path(path, "--plot")


def _write_plot(path: Path, points, title: str):
    """CL(α), CD(α), Cm(α) subplots, drawn with the Agg backend (never shown)."""
    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:  # switching would close pyplot's figures
        matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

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
    from awevsm.io.outputs import save_figure

    save_figure(fig, path, "--plot")


def _report_not_converged(points) -> int:
    bad = [p for p in points if not p["converged"]]
    if not bad:
        return EXIT_OK
    shown = ", ".join(
        f"alpha = {_g(p['alpha_deg'])} deg (residual {p['residual']:.3g} after {p['iterations']} iterations)"
        for p in bad[:20]
    )
    more = f" and {len(bad) - 20} more" if len(bad) > 20 else ""
    print(
        f"awevsm: warning: {len(bad)} of {len(points)} points did not converge: {shown}{more}",
        file=sys.stderr,
    )
    return EXIT_NOT_CONVERGED


# --------------------------------------------------------------------------- commands


def _cmd_solve(args) -> int:
    alpha = parse_list(args.alpha, "--alpha")
    if len(alpha) != 1:
        raise awevsm.InputError("--alpha", args.alpha, "a single value [deg] (use `awevsm sweep` for a list)")
    alpha_deg = alpha[0]
    kite, options, beta_deg, rates = _setup(args)
    state = awevsm.State.create(
        math.radians(alpha_deg), math.radians(beta_deg), args.airspeed, args.rho, rates
    )
    r = awevsm.solve(kite, state, options)  # concrete: NumPy fields already
    p = _point(alpha_deg, beta_deg, args.airspeed, r)
    if args.json:
        doc = {
            "kite": kite.name,
            "model": options.model,
            "points": [p],
            "distribution": {
                "y": np.asarray(r.ac)[:, 1].tolist(),
                "gamma": np.asarray(r.gamma).tolist(),
                "alpha_eff_deg": np.rad2deg(np.asarray(r.alpha_eff)).tolist(),
                "cl": np.asarray(r.cl).tolist(),
            },
        }
        print(_dump_json(doc))
    else:
        _print_solve_table(kite, options, p, args.rho, rates)
    sys.stdout.flush()
    return _report_not_converged([p])


def _cmd_sweep(args) -> int:
    alphas = parse_list(args.alpha, "--alpha")
    plot = _check_plot_path(args.plot) if args.plot else None
    kite, options, beta_deg, rates = _setup(args)
    points = _sweep_points(
        kite, options, alphas, beta_deg, args.airspeed, args.rho, rates, args.progress,
        args.devices, args.warm_start,
    )  # fmt: skip
    if args.json:
        print(_dump_json({"kite": kite.name, "model": options.model, "points": points}))
    elif args.csv:
        _print_csv(points)
    else:
        _print_sweep_table(kite, options, points, beta_deg, args.airspeed, args.rho, rates)
    sys.stdout.flush()
    if plot is not None:
        _write_plot(plot, points, _header(kite, options, beta_deg, args.airspeed, args.rho, rates))
    return _report_not_converged(points)


def _cmd_lut(args) -> int:
    from tqdm import tqdm

    from awevsm.analyses import lut

    alphas = parse_list(args.alpha, "--alpha")
    betas = parse_list(args.beta, "--beta")
    kite, options, _, rates = _setup(argparse.Namespace(**{**vars(args), "beta": "0"}))
    controls = {}
    for item in args.delta:
        name, eq, text = item.partition("=")
        name = name.strip()
        if not eq or name not in kite.controls:
            raise awevsm.InputError(
                "--delta", item, f"NAME=LIST with NAME one of {list(kite.controls)}" if kite.controls else
                "nothing: the kite has no controls",
            )  # fmt: skip
        if name in controls:
            raise awevsm.InputError("--delta", item, f"one --delta per control ({name} given twice)")
        controls[name] = parse_list(text, f"--delta {name}")
    from awevsm.io.outputs import check_writable

    outs = [Path(o) for o in args.out]
    if len({o.resolve() for o in outs}) != len(outs):
        raise awevsm.InputError("--out", args.out, "distinct table files")
    for o in outs:  # every path before the grid is solved
        lut.format_of(o)
        check_writable(o, "--out", example="table.csv")
    n = len(alphas) * len(betas) * math.prod(len(v) for v in controls.values())
    progress = args.progress if args.progress is not None else (n > CHUNK and sys.stderr.isatty())
    with tqdm(total=n, disable=not progress, file=sys.stderr, unit="pt", desc="awevsm lut") as bar:
        table = lut.build_table(
            kite, alphas, betas, controls, airspeed=args.airspeed, rho=args.rho, rates=rates, options=options,
            warm_start=args.warm_start, chunk=CHUNK, devices=_devices(args.devices), progress=bar.update,
        )  # fmt: skip
    for o in outs:
        try:
            table.write(o)  # atomic: a failed write leaves no partial file
        except awevsm.InputError as exc:
            raise awevsm.InputError("--out", str(o), exc.expected) from None
        print(f"wrote {o} ({n} points, axes {', '.join(table.axes)})")
    sys.stdout.flush()
    bad = int(np.sum(table.data["converged"] == 0))
    if bad:
        msg = f"awevsm: warning: {bad} of {n} points did not converge (converged = 0 in the table)"
        print(msg, file=sys.stderr)
        return EXIT_NOT_CONVERGED
    return EXIT_OK


def _cmd_validate(args) -> int:
    from tqdm import tqdm

    from awevsm.validation import report as validate

    names = args.case or list(validate.CASES)
    for n in names:
        if n not in validate.CASES:
            raise awevsm.InputError("--case", n, f"one of {list(validate.CASES)}")
    from awevsm.io.outputs import check_folder

    out = check_folder(args.out, "--out", create=True)  # before the first case runs
    with tqdm(total=len(names), desc="awevsm validate", unit="case", file=sys.stderr, disable=not sys.stderr.isatty()) as bar:

        def progress(name):
            if bar.n < bar.total and name != names[0]:
                bar.update(1)
            bar.set_postfix_str(name)
            if bar.disable:
                print(f"awevsm validate: {name} ...", file=sys.stderr, flush=True)

        try:
            results = validate.run(out, names, quick=args.quick, progress=progress)
        except awevsm.InputError as exc:
            if exc.field != "out_dir":
                raise
            raise awevsm.InputError("--out", args.out, exc.expected) from None
        bar.update(bar.total - bar.n)
    width = max(len(c.title) for c in results)
    for c in results:
        print(f"{c.title:<{width}}  {'pass' if c.passed else 'FAIL'}  ({c.seconds:.1f} s)")
    print(f"report: {out / 'report.md'}")
    return 0 if all(c.passed for c in results) else 1


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def main(argv: list[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _build_parser()
    try:
        args = parser.parse_args(_join_negative_values(argv))
    except _ArgumentError as exc:
        print(_one_line(exc), file=sys.stderr)
        return EXIT_INPUT
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else 0
    # Each command is a new process that would compile its solves again (about 2 s
    # each); the persistent cache loads them instead. AWEVSM_CACHE_DIR=off turns it off.
    awevsm.enable_compilation_cache()
    try:
        if args.command == "solve":
            return _cmd_solve(args)
        if args.command == "trim":
            from awevsm.cli import trim as trim_cli

            return trim_cli.trim_command(args)
        if args.command == "export-avl":
            from awevsm.io import avl_export

            return avl_export.run(args)
        if args.command == "import-avl":
            from awevsm.io import avl_import

            return avl_import.run(args)
        if args.command == "validate":
            return _cmd_validate(args)
        if args.command in ("derivatives", "downwash", "moments"):
            from awevsm.cli import stability as cli_stability

            return cli_stability.run(args, _setup, parse_list, _dump_json, _check_plot_path)
        if args.command == "lut":
            return _cmd_lut(args)
        return _cmd_sweep(args)
    except awevsm.InputError as exc:
        print(f"awevsm: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # e.g. `awevsm sweep ... | head`: stop quietly
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes at exit
        except (OSError, ValueError):
            pass
        return EXIT_OK
    except KeyboardInterrupt:
        print("awevsm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
