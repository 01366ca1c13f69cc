"""``awevsm validate``: the thesis' validation build-up, written as a report with figures."""

from __future__ import annotations

import sys

import awevsm

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    """Add the ``validate`` subcommand to ``subparsers`` (from ``add_subparsers``)."""
    p = subparsers.add_parser(
        "validate",
        help="reproduce the thesis' validation build-up and write a report",
        description="Run the validation cases (elliptic wing vs analytic, dihedral Clβ, downwash, tail "
        "moments, VSM vs AVL, full kite, trim) and write DIR/report.md with tables and PNG figures. "
        "Exit status 1 if a case fails.",
    )
    p.add_argument("--out", default="validation", metavar="DIR", help="output folder (default ./validation)")
    p.add_argument("--quick", action="store_true", help="fewer points per case (for tests)")
    p.add_argument(
        "--case", action="append", default=None, metavar="NAME", help="run only this case (repeatable)"
    )


def run(args) -> int:
    """Run ``validate``: 0 every case passed, 1 some case failed."""
    from tqdm import tqdm

    from awevsm.io.outputs import check_folder
    from awevsm.validation import report as validate

    names = args.case or list(validate.CASES)
    for n in names:
        if n not in validate.CASES:
            raise awevsm.InputError("--case", n, f"one of {list(validate.CASES)}")
    out = check_folder(args.out, "--out", create=True)  # before the first case runs
    with tqdm(
        total=len(names),
        desc="awevsm validate",
        unit="case",
        file=sys.stderr,
        disable=not sys.stderr.isatty(),
    ) as bar:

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
