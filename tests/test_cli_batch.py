"""The commands over many inputs: --out-dir, -o usage errors, per-file errors, summary, --report, check and
inspect of several files, --scheduler errors. Outputs are compared with one-file runs of the same command."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
BAD = Path(__file__).resolve().parent / "bad_inputs"


@pytest.fixture
def assets(tmp_path) -> Path:
    root = tmp_path / "assets"
    (root / "walk").mkdir(parents=True)
    shutil.copy(SAMPLES / "rig.csv", root / "rig.csv")
    shutil.copy(SAMPLES / "walk_cycle.csv", root / "walk" / "cycle.csv")
    shutil.copy(SAMPLES / "rig.glb", root / "walk" / "rig.glb")
    return root


def files(directory: Path) -> dict:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*"))
            if p.is_file() and not p.name.startswith(".")}


def test_out_dir_mirrors_inputs_and_equals_one_file_runs(run_cli, assets, tmp_path):
    result = run_cli(["resample", assets, "--fps", "30", "--out-dir", tmp_path / "out"])
    assert result.status == 0, result.stderr
    assert result.stderr_lines == ["3 written, 0 up to date, 0 failed"]
    assert result.stdout == b""
    assert sorted(files(tmp_path / "out")) == ["rig.csv", os.path.join("walk", "cycle.csv"),
                                                os.path.join("walk", "rig.glb")]
    for relative, data in files(tmp_path / "out").items():
        single = tmp_path / ("single" + Path(relative).suffix)
        assert run_cli(["resample", assets / relative, "--fps", "30", "-o", single]).status == 0
        assert data == single.read_bytes(), relative
    again = run_cli(["resample", assets, "--fps", "30", "--out-dir", tmp_path / "out"])
    assert (again.status, again.stderr_lines) == (0, ["0 written, 3 up to date, 0 failed"])
    forced = run_cli(["resample", assets, "--fps", "30", "--out-dir", tmp_path / "out", "--force", "-q"])
    assert (forced.status, forced.stderr) == (0, "")


def test_format_picks_the_suffix(run_cli, assets, tmp_path):
    result = run_cli(["resample", assets / "rig.csv", assets / "walk" / "cycle.csv", "--fps", "10", "--format", "npy",
                      "--out-dir", tmp_path / "out", "-q"])
    assert result.status == 0, result.stderr
    assert sorted(files(tmp_path / "out")) == ["cycle.npy", "rig.npy"]
    import numpy as np

    assert np.load(tmp_path / "out" / "cycle.npy").shape == (12, 1, 4)  # 0..1.1 s at 10 fps, one track


@pytest.mark.parametrize("argv, message", [
    (["{a}", "{b}", "-o", "x.csv"], "use --out-dir DIR"),
    (["{a}", "{b}"], "several inputs need --out-dir DIR"),
    (["{dir}"], "a directory of inputs needs --out-dir DIR"),
    (["{a}", "--out-dir", "{out}", "-o", "x.csv"], "use --out-dir DIR"),
    (["{a}", "{a}", "--out-dir", "{out}"], "would both write"),
    (["{a}", "{dir}/walk", "--format", "npy", "--out-dir", "{out}"], "rig.csv and {dir}/walk/rig.glb would both write"),
    (["{a}", "--out-dir", "{file}"], "--out-dir is an existing file"),
    (["{dir}", "--out-dir", "{dir}"], "would replace its own input"),
    (["{a}", "--out-dir", "{out}", "--jobs", "0"], "expected a number of processes >= 1"),
])
def test_usage_errors_exit_2_and_write_nothing(run_cli, assets, tmp_path, argv, message):
    (tmp_path / "file").write_text("x")
    names = {"a": assets / "rig.csv", "b": assets / "walk" / "cycle.csv", "dir": assets, "out": tmp_path / "out",
             "file": tmp_path / "file"}
    before = files(assets)
    result = run_cli(["resample", *[arg.format(**names) for arg in argv], "--fps", "30"], cwd=tmp_path)
    assert result.status == 2, result.stderr
    assert len(result.stderr_lines) == 1 and result.stderr_lines[0].startswith("Error: ")
    assert message.format(**names) in result.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "x.csv").exists()
    assert files(assets) == before


def test_a_failed_file_does_not_stop_the_others(run_cli, assets, tmp_path):
    shutil.copy(BAD / "csv_nan_in_w.csv", assets / "bad.csv")
    os.symlink(tmp_path / "nowhere.csv", assets / "unreadable.csv")  # unreadable even for root
    result = run_cli(["resample", assets, "--fps", "30", "--out-dir", tmp_path / "out",
                      "--report", tmp_path / "report.json"])
    assert result.status == 1
    errors = [line for line in result.stderr_lines if line.startswith("Error: ")]
    assert errors == [
        f"Error: {assets / 'bad.csv'}:3: column 'w' is not finite ('nan'); expected a finite decimal number",
        f"Error: {assets / 'unreadable.csv'}: cannot read: no such file or directory; expected an existing, "
        "readable CSV file"]
    assert result.stderr_lines[-1] == "3 written, 0 up to date, 2 failed"
    assert sorted(files(tmp_path / "out")) == ["rig.csv", os.path.join("walk", "cycle.csv"),
                                                os.path.join("walk", "rig.glb")]
    report = json.loads((tmp_path / "report.json").read_text())
    assert [r["status"] for r in report["files"]][:1] == ["failed"]
    quiet = run_cli(["resample", assets, "--fps", "30", "--out-dir", tmp_path / "out", "-q"])
    assert quiet.status == 1 and quiet.stderr_lines == errors


def test_fail_fast(run_cli, tmp_path):
    directory = tmp_path / "in"
    directory.mkdir()
    shutil.copy(BAD / "csv_nan_in_w.csv", directory / "a.csv")
    shutil.copy(SAMPLES / "rig.csv", directory / "b.csv")
    result = run_cli(["resample", directory, "--fps", "30", "--out-dir", tmp_path / "out", "--fail-fast", "-j", "1"])
    assert result.status == 1
    assert result.stderr_lines[-1] == "0 written, 0 up to date, 1 failed, 1 not started"
    assert not (tmp_path / "out" / "b.csv").exists()


def test_jobs_2_equals_jobs_1(run_cli, assets, tmp_path):
    for jobs in ("1", "2"):
        result = run_cli(["resample", assets, "--fps", "24", "--out-dir", tmp_path / jobs, "-j", jobs,
                          "--report", tmp_path / f"{jobs}.json"])
        assert result.status == 0, result.stderr
    assert files(tmp_path / "1") == files(tmp_path / "2")
    reports = []
    for jobs in ("1", "2"):
        records = json.loads((tmp_path / f"{jobs}.json").read_text())["files"]
        reports.append([{**r, "seconds": None, "output": os.path.relpath(r["output"], tmp_path / jobs)}
                        for r in records])
    assert reports[0] == reports[1]


def test_one_input_report(run_cli, tmp_path):
    result = run_cli(["resample", SAMPLES / "walk_cycle.csv", "--fps", "10", "-o", tmp_path / "w.csv",
                      "--report", tmp_path / "r.json"])
    assert result.status == 0, result.stderr
    [record] = json.loads((tmp_path / "r.json").read_text())["files"]
    assert (record["status"], record["tracks"], record["keys_in"], record["frames_out"]) == ("written", 1, 9, 12)


def test_reduce_and_convert_take_directories(run_cli, assets, tmp_path):
    result = run_cli(["reduce", assets, "--tolerance", "0.5deg", "--out-dir", tmp_path / "small", "-q",
                      "--report", tmp_path / "reduce.json"])
    assert result.status == 0, result.stderr
    report = json.loads((tmp_path / "reduce.json").read_text())
    assert [r["status"] for r in report["files"]] == ["written"] * 3
    assert all(r["keys_out"] == r["reduce"]["keys_after"] <= r["keys_in"] for r in report["files"])
    result = run_cli(["convert", "quat-to-matrix", assets, "--out-dir", tmp_path / "m", "-q"])
    assert result.status == 0, result.stderr
    assert sorted(files(tmp_path / "m")) == ["rig.csv", os.path.join("walk", "cycle.csv"),
                                              os.path.join("walk", "rig.csv")]
    single = run_cli(["convert", "quat-to-matrix", assets / "walk" / "rig.glb"])
    assert (tmp_path / "m" / "walk" / "rig.csv").read_bytes() == single.stdout


def test_check_many_files_is_a_ci_gate(run_cli, tmp_path):
    directory = tmp_path / "lint"
    directory.mkdir()
    shutil.copy(SAMPLES / "spinning_top.csv", directory / "top.csv")
    shutil.copy(SAMPLES / "interpolations.gltf", directory / "interpolations.gltf")
    shutil.copy(SAMPLES / "interpolations.bin", directory / "interpolations.bin")
    ok = run_cli(["check", directory])
    assert ok.status == 0, ok.stderr
    lines = ok.stdout.decode().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith(f"{directory / 'interpolations.gltf'}: animations[0].channels[1] key 2")
    assert lines[1].startswith(f"{directory / 'top.csv'}:7: warning HEMISPHERE_FLIP")
    assert ok.stderr_lines[-1] == "2 checked, 0 with errors, 0 could not be read"
    # keys 180 degrees apart: an error-level finding in one file makes the run fail
    (directory / "half_turn.csv").write_text("time,w,x,y,z\n0,1,0,0,0\n1,0,0,0,1\n")
    gate = run_cli(["check", directory, "-q"])
    assert gate.status == 1 and gate.stderr == ""
    assert any(": error LARGE_STEP:" in line for line in gate.stdout.decode().splitlines())
    document = json.loads(run_cli(["check", directory, "--json"]).stdout)
    assert (document["ok"], document["files_checked"], document["files_with_errors"]) == (False, 3, 1)
    assert [Path(f["file"]).name for f in document["files"]] == ["half_turn.csv", "interpolations.gltf", "top.csv"]
    assert run_cli(["check", directory, "--strict", "-q"]).status == 1


def test_check_and_inspect_report_unreadable_files_and_go_on(run_cli, tmp_path):
    bad = BAD / "csv_nan_in_w.csv"
    result = run_cli(["check", bad, SAMPLES / "rig.glb"])
    assert result.status == 1
    assert f"Error: {bad}:3: column 'w' is not finite" in result.stderr
    assert f"{SAMPLES / 'rig.glb'}: no problems found" in result.stderr
    inspected = run_cli(["inspect", SAMPLES / "rig.glb", bad, SAMPLES / "walk.bvh", "--json"])
    assert inspected.status == 1
    document = json.loads(inspected.stdout)
    assert [f.get("format") for f in document["files"]] == ["glb", None, "bvh"]
    assert document["files"][1]["error"].startswith(f"{bad}:3:")
    table = run_cli(["inspect", SAMPLES / "rig.glb", SAMPLES / "walk.bvh"]).stdout.decode()
    assert table.startswith(f"{SAMPLES / 'rig.glb'} (glb):") and f"\n\n{SAMPLES / 'walk.bvh'} (bvh):" in table


def test_scheduler_without_dask_names_the_install_command(run_cli, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    result = run_cli(["resample", SAMPLES / "rig.csv", "--fps", "30", "--out-dir", tmp_path / "out",
                      "--scheduler", "tcp://127.0.0.1:8786"])
    assert result.status == 1
    assert result.stderr_lines == ["Error: --scheduler needs Dask's distributed scheduler, which is not installed; "
                                   "install it with: pip install 'quatanim[dask]'"]
    assert not (tmp_path / "out").exists()


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_unreachable_scheduler_is_one_error_line_not_a_hang(tmp_path):
    pytest.importorskip("distributed")
    address = f"tcp://127.0.0.1:{_free_port()}"
    env = {**os.environ, "QUATANIM_SCHEDULER": address}
    process = subprocess.run([sys.executable, "-m", "quatanim", "resample", str(SAMPLES / "rig.csv"), "--fps", "30",
                              "--out-dir", str(tmp_path / "out")], capture_output=True, text=True, env=env,
                             timeout=60)
    assert process.returncode == 1
    lines = process.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: {address}: the Dask scheduler did not answer within 5 s")
    assert not (tmp_path / "out").exists()


def test_usage_errors_do_not_import_dask_or_process_pools():
    code = ("import sys\nfrom quatanim.cli import main\n"
            "try:\n    main(['resample', 'a.csv', 'b.csv', '--fps', '30', '-o', 'x.csv'])\n"
            "except SystemExit as e:\n    assert e.code == 2, e.code\n"
            "bad = [m for m in ('dask', 'distributed', 'concurrent.futures', 'multiprocessing') if m in sys.modules]\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=60)


def test_directory_without_keyframe_files_and_a_corrupt_manifest(run_cli, assets, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "readme.txt").write_text("x")
    result = run_cli(["resample", empty, "--fps", "30", "--out-dir", tmp_path / "out"])
    assert result.status == 1
    assert result.stderr_lines == [f"Error: {empty}: no file quatanim reads (.csv, .gltf, .glb, .bvh, .usd, .usda, "
                                   ".usdc, .usdz) in this "
                                   "directory or below it; expected a directory of keyframe files"]
    assert not (tmp_path / "out").exists()
    assert run_cli(["resample", assets, "--fps", "30", "--out-dir", tmp_path / "out", "-q"]).status == 0
    (tmp_path / "out" / ".quatanim-manifest.json").write_text("[1, 2")
    rebuilt = run_cli(["resample", assets, "--fps", "30", "--out-dir", tmp_path / "out"])
    assert rebuilt.status == 0
    assert rebuilt.stderr_lines == [f"Warning: {tmp_path / 'out' / '.quatanim-manifest.json'}: it is not valid JSON; "
                                    "rebuilding it, so every output is redone", "3 written, 0 up to date, 0 failed"]
    assert json.loads((tmp_path / "out" / ".quatanim-manifest.json").read_text())["format"] == "quatanim-manifest"


def test_progress_over_files_on_a_terminal(run_cli, assets, tmp_path, monkeypatch):
    from quatanim.cli import progress

    counted = []
    original = progress.progress.update

    def update(self, steps=1):
        counted.append((self.label, self.length, steps))
        return original(self, steps)

    monkeypatch.setattr(progress, "enabled", lambda: not progress.state.quiet)  # stderr as if a terminal
    monkeypatch.setattr(progress.progress, "update", update)
    monkeypatch.setattr(progress.progress.__init__, "__kwdefaults__", {"delay": 0.0})
    result = run_cli(["resample", assets, "--fps", "30", "--out-dir", tmp_path / "out", "-j", "1"])
    assert result.status == 0, result.stderr
    files = [entry for entry in counted if entry[0] == "Resampling files"]
    assert files == [("Resampling files", 3, 1)] * 3
    assert "Resampling files" in result.stderr and result.stdout == b""
    quiet = run_cli(["resample", assets, "--fps", "30", "--out-dir", tmp_path / "out2", "-j", "1", "-q"])
    assert quiet.stderr == ""
