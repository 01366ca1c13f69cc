"""``awevsm validate``: runs the validation cases (:mod:`awevsm.validation.cases`) and
writes their report.

:func:`run` writes ``report.md`` and the PNG figures into a folder. The library does not
print; progress goes through an optional callback.
"""

from __future__ import annotations

import time

from awevsm.io.outputs import check_folder, save_figure, write_atomic
from awevsm.validation.cases import CASES, Case

__all__ = ["Case", "run", "CASES"]


def _md_table(header, rows):
    def fmt(v):
        if isinstance(v, bool):
            return "pass" if v else "**FAIL**"
        if isinstance(v, float):
            return f"{v:.5g}"
        return str(v)

    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(fmt(v) for v in r) + " |" for r in rows]
    return "\n".join(out)


def run(out_dir, cases=None, quick=False, progress=None) -> list[Case]:
    """Run the validation cases and write ``out_dir/report.md`` and ``out_dir/*.png``.

    ``progress(name)`` is called before each case (the CLI shows it).
    """
    out = check_folder(out_dir, "out_dir", create=True)  # before the first case runs
    results = []
    for name in cases or CASES:
        if progress:
            progress(name)
        t0 = time.perf_counter()
        case = CASES[name](quick=quick)
        case.seconds = time.perf_counter() - t0
        if case.figure is not None:
            save_figure(case.figure, out / f"{case.name}.png", "out_dir", dpi=110)
        results.append(case)
    lines = ["# awevsm validation report", ""]
    lines += ["| case | verdict | tolerance | time [s] |", "|---|---|---|---|"]
    lines += [
        f"| {c.title} | {'pass' if c.passed else '**FAIL**'} | {c.tolerance} | {c.seconds:.1f} |"
        for c in results
    ]
    for c in results:
        lines += ["", f"## {c.title}: {'pass' if c.passed else 'FAIL'}", "", f"Tolerance: {c.tolerance}.", ""]
        lines += [_md_table(c.header, c.rows), ""]
        if c.notes:
            lines += [c.notes, ""]
        if c.figure is not None:
            lines += [f"![{c.name}]({c.name}.png)", ""]
    write_atomic(out / "report.md", "\n".join(lines), "out_dir")
    return results
