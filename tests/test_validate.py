"""`awevsm validate` (reduced): every case passes and the report and figures are written."""

import pytest

import awevsm
from awevsm.cli.app import main
from awevsm.validation import report as validate


@pytest.mark.slow  # ~13 s; CI also runs the full `awevsm validate` before the tests
def test_validate_quick(tmp_path, capsys):
    cases = [c for c in validate.CASES if c != "trim" or hasattr(awevsm, "trim")]
    argv = ["validate", "--out", str(tmp_path), "--quick"] + [a for c in cases for a in ("--case", c)]
    rc = main(argv)
    out, _ = capsys.readouterr()
    assert rc == 0, out
    report = (tmp_path / "report.md").read_text()
    assert "**FAIL**" not in report
    for c in cases:
        assert (tmp_path / f"{c}.png").stat().st_size > 5000
        assert f"({c}.png)" in report
