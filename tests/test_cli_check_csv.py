"""`quatanim check` on keyframe CSV: the CSV reader's per-key lines and norms reach the findings.

The reader records, per key, its file line (``meta["rows"]``) and ``|q|`` before normalising
(``meta["norms"]``); ``check`` must report a non-unit key as a ``NON_UNIT`` error at that line
(exit 1), not only as the reader's ``RENORMALIZED`` warning.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: Line 5 holds |q| = 1.5 (node a), line 7 |q| = 1.004 (within the Khronos tolerance, node b);
#: line 4 is blank, so lines are not row numbers.
TEXT = (
    "node,time,w,x,y,z\n"
    "a,0,1,0,0,0\n"
    "b,0,1,0,0,0\n"
    "\n"
    "a,1,1.5,0,0,0\n"
    "b,1,0.8,0.6,0,0\n"
    "b,2,0.6024,0.8032,0,0\n"
)


@pytest.fixture
def keys(tmp_path):
    path = tmp_path / "take.csv"
    path.write_text(TEXT)
    return str(path)


def test_non_unit_csv_key_is_an_error_at_its_line(keys, run_cli):
    result = run_cli(["check", keys, "--json"])
    assert result.status == 1, result.stderr
    report = json.loads(result.stdout)
    assert report["ok"] is False and report["errors"] == 1
    by_code = {finding["code"]: finding for finding in report["findings"]}
    non_unit = by_code["NON_UNIT"]
    assert (non_unit["location"], non_unit["severity"], non_unit["keys"]) == (f"{keys}:5", "error", [1])
    assert non_unit["message"].startswith("'a' rotation: 1 of 2 keys are not unit length")
    assert "largest | |q| - 1 | = 0.5 at key 1" in non_unit["message"]
    # The reader's warning is still there, with its own location; b's 1.004 is not an error.
    assert by_code["RENORMALIZED"]["severity"] == "warning"
    assert sorted(by_code) == ["NON_UNIT", "RENORMALIZED"]


def test_unit_csv_keys_pass(tmp_path, run_cli):
    path = tmp_path / "fine.csv"
    path.write_text(TEXT.replace("1.5,0,0,0", "1,0,0,0").replace("0.6024,0.8032", "0.6,0.8"))
    result = run_cli(["check", str(path)])
    assert result.status == 0, result.stderr
    assert result.stdout == b""
    assert result.stderr_lines == [f"{path}: no problems found"]


def test_exit_status_and_line_through_the_real_process(keys):
    result = subprocess.run([sys.executable, "-m", "quatanim", "check", keys], capture_output=True, text=True)
    assert result.returncode == 1
    assert f"{keys}:5: error NON_UNIT: 'a' rotation:" in result.stdout
