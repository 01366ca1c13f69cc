"""`awevsm validate` (reduced): every case passes and the report and figures are written."""

import pytest

import awevsm
from awevsm.cli.app import main
from awevsm.validation import report as validate

#: Cases left out here: each has its own tests (test_free_flight_avl, test_simulate),
#: and CI runs the full `awevsm validate` before the tests; together they were two
#: thirds of this test's time.
COVERED_ELSEWHERE = ("free_flight_modes", "simulation")


@pytest.mark.slow  # CI also runs the full `awevsm validate` before the tests
def test_validate_quick(tmp_path, capsys):
    cases = [
        c for c in validate.CASES if (c != "trim" or hasattr(awevsm, "trim")) and c not in COVERED_ELSEWHERE
    ]
    argv = ["validate", "--out", str(tmp_path), "--quick"] + [a for c in cases for a in ("--case", c)]
    rc = main(argv)
    out, _ = capsys.readouterr()
    assert rc == 0, out
    report = (tmp_path / "report.md").read_text()
    assert "**FAIL**" not in report
    for c in cases:
        assert (tmp_path / f"{c}.png").stat().st_size > 5000
        assert f"({c}.png)" in report
