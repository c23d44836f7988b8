"""The file functions of :mod:`quatanim.api` (issue 23) with the readers' options of issue 21.

``input_format`` (``"motive"`` included), ``columns`` and ``frame_rate`` are arguments of every function
that reads keyframes, named and defaulted as the commands' ``--input-format``, ``--columns`` and
``--frame-rate`` (tests/test_api.py compares the signatures). Here each function is run with them
against its command on the same input: the same bytes, the same report, the same errors. The
references are independent of the code under test: times ``frame / rate`` computed here, rotations
from scipy, and the commands' own outputs for the API.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import quatanim
from quatanim.errors import InputError, OptionError, UsageError

from conftest import run_cli_in_process
from test_io_motive import BODIES, motive_export

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"

FRAMES = np.array([0, 2, 5, 9, 14, 20])
RATE = 24.0
#: Smooth turns, scalar first; the file writes them with repr (exact float64).
WXYZ = (Rotation.from_rotvec(np.outer(FRAMES / RATE, [0.9, -0.4, 1.3])) * Rotation.from_quat([0.1, 0.2, 0.3, 0.9])
        ).as_quat()[:, [3, 0, 1, 2]]
#: The header's names are none the CSV reader knows: --columns names every one.
COLUMNS = {"frame": "F", "w": "A", "x": "B", "y": "C", "z": "D"}
COLUMNS_ARGUMENT = "frame=F,w=A,x=B,y=C,z=D"


def cli(*argv, cwd=None):
    result = run_cli_in_process([str(a) for a in argv], cwd=cwd)
    assert result.exception is None, result.exception
    return result


@pytest.fixture
def frames_csv(tmp_path):
    path = tmp_path / "take.csv"
    rows = [",".join(["F", "A", "B", "C", "D"])]
    rows += [",".join([str(frame)] + [repr(float(v)) for v in q]) for frame, q in zip(FRAMES, WXYZ)]
    path.write_text("\n".join(rows) + "\n")
    return path


READ = ["--columns", COLUMNS_ARGUMENT, "--frame-rate", str(RATE)]


def test_load_takes_columns_as_a_mapping_or_the_command_line_text(frames_csv):
    for columns in (COLUMNS, COLUMNS_ARGUMENT, COLUMNS_ARGUMENT.split(",")):
        (track,) = quatanim.load(frames_csv, columns=columns, frame_rate=RATE).clips[0].tracks
        np.testing.assert_array_equal(track.times, FRAMES / RATE)
        np.testing.assert_array_equal(track.values, WXYZ)


def test_resample_file_with_reader_options_writes_what_the_command_writes(frames_csv, tmp_path):
    done = cli("resample", frames_csv, "--fps", "30", "--method", "squad", *READ, "-o", tmp_path / "cli.csv",
               "--report", tmp_path / "report.json")
    assert done.status == 0, done.stderr
    result = quatanim.resample_file(frames_csv, tmp_path / "api.csv", fps=30, method="squad", columns=COLUMNS,
                                    frame_rate=RATE)
    assert (tmp_path / "api.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    record = json.loads((tmp_path / "report.json").read_text())["files"][0]
    mine = json.loads(json.dumps(result.as_dict()))
    for entry in (record, mine):
        entry.pop("seconds"), entry.pop("output")
    assert mine == record and mine["keys_in"] == FRAMES.size
    times = [float(row["time"]) for row in csv.DictReader(open(tmp_path / "api.csv"))]
    np.testing.assert_allclose(times, np.arange(26) / 30, atol=1e-12)  # frame 20 at 24 fps is 25/30 s
    # a batch runs the task in quatanim.batch.tasks with the options it was given: the same bytes
    done = cli("resample", frames_csv, "--fps", "30", "--method", "squad", *READ, "--out-dir", tmp_path / "batch")
    assert done.status == 0, done.stderr
    assert (tmp_path / "batch" / "take.csv").read_bytes() == (tmp_path / "api.csv").read_bytes()


def test_reduce_file_with_reader_options_reports_what_the_command_does(frames_csv, tmp_path):
    done = cli("reduce", frames_csv, "--tolerance", "2deg", *READ, "-o", tmp_path / "cli.glb",
               "--report", tmp_path / "report.json")
    assert done.status == 0, done.stderr
    report = quatanim.reduce_file(frames_csv, tmp_path / "api.glb", tolerance="2deg", columns=COLUMNS_ARGUMENT,
                                  frame_rate=RATE)
    assert (tmp_path / "api.glb").read_bytes() == (tmp_path / "cli.glb").read_bytes()
    document = json.loads((tmp_path / "report.json").read_text())
    mine = json.loads(json.dumps(report.to_dict()))
    for entry in (document, mine):
        entry.pop("seconds"), entry.pop("input", None), entry.pop("output", None)
    assert mine == document and report.keys_before == FRAMES.size


def test_check_and_inspect_with_reader_options_are_the_commands_documents(frames_csv):
    done = cli("check", frames_csv, "--max-step", "5deg", *READ, "--json")
    findings = quatanim.check_file(frames_csv, max_step="5deg", columns=COLUMNS, frame_rate=RATE)
    assert findings and [f.as_dict() for f in findings] == json.loads(done.stdout)["findings"]
    done = cli("inspect", frames_csv, *READ, "--json")
    assert done.status == 0, done.stderr
    summary = quatanim.inspect_file(frames_csv, columns=COLUMNS, frame_rate=RATE)
    assert json.loads(done.stdout) == json.loads(json.dumps(summary))
    (channel,) = summary["animations"][0]["channels"]
    assert channel["keys"] == FRAMES.size and channel["end"] == pytest.approx(20 / RATE)


def test_diff_files_takes_shell_and_reader_options(frames_csv, tmp_path):
    moved = tmp_path / "rig60.glb"
    quatanim.resample_file(SAMPLES / "rig.glb", moved, fps=60)
    done = cli("diff", SAMPLES / "rig.glb", moved, "--shell", "0.05", "--json", "-q")
    assert done.status == 0, done.stderr
    report = quatanim.diff_files(SAMPLES / "rig.glb", moved, shell=0.05)
    assert json.loads(done.stdout) == json.loads(json.dumps(report.to_dict()))
    assert report.world and report.world_max > 0
    assert any(reason.startswith("world ") for reason in report.failures(tolerance_distance=report.world_max / 2))
    # two CSVs read with --columns/--frame-rate: the same document as the command, no difference
    copy = tmp_path / "copy.csv"
    copy.write_bytes(frames_csv.read_bytes())
    done = cli("diff", frames_csv, copy, *READ, "--json")
    assert done.status == 0, done.stderr
    report = quatanim.diff_files(frames_csv, copy, columns=COLUMNS, frame_rate=RATE)
    assert json.loads(done.stdout) == json.loads(json.dumps(report.to_dict()))
    assert report.channels and max(channel.max for channel in report.channels) == 0


def test_input_format_motive(tmp_path):
    take = tmp_path / "take.txt"  # a suffix that says nothing: input_format says motive
    take.write_bytes(motive_export(BODIES, markers=False).encode("utf-8"))
    with pytest.raises(InputError):
        quatanim.load(take)
    asset = quatanim.load(take, "motive")
    assert sorted(track.target for track in asset.clips[0].tracks if track.path == "rotation") == ["Head", "Wand"]
    done = cli("inspect", take, "--input-format", "motive", "--json")
    assert done.status == 0, done.stderr
    assert json.loads(done.stdout) == json.loads(json.dumps(quatanim.inspect_file(take, input_format="motive")))
    done = cli("resample", take, "--input-format", "motive", "--fps", "60", "-o", tmp_path / "cli.glb")
    assert done.status == 0, done.stderr
    quatanim.resample_file(take, tmp_path / "api.glb", fps=60, input_format="motive")
    assert (tmp_path / "api.glb").read_bytes() == (tmp_path / "cli.glb").read_bytes()


def test_convert_file_takes_columns_for_the_quaternion_tables(tmp_path):
    table = tmp_path / "table.csv"
    rows = ["T,A,B,C,D"] + [",".join([repr(t)] + [repr(float(v)) for v in q]) for t, q in zip(FRAMES / RATE, WXYZ)]
    table.write_text("\n".join(rows) + "\n")
    columns = "time=T,w=A,x=B,y=C,z=D"
    done = cli("convert", "quat-to-euler", table, "--order", "ZYX", "--radians", "--columns", columns,
               "-o", tmp_path / "cli.csv")
    assert done.status == 0, done.stderr
    quatanim.convert_file(table, tmp_path / "api.csv", "quat-to-euler", order="ZYX", degrees=False,
                          columns=columns)
    assert (tmp_path / "api.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    angles = np.array([[float(row[f"angle{i}"]) for i in (1, 2, 3)] for row in csv.DictReader(open(tmp_path / "api.csv"))])
    expected = Rotation.from_quat(WXYZ[:, [1, 2, 3, 0]]).as_euler("ZYX")
    np.testing.assert_allclose(angles, np.unwrap(expected, axis=0), atol=1e-12)
    with pytest.raises(UsageError, match="--columns names quaternion columns; euler-to-quat reads none"):
        quatanim.convert_file(table, tmp_path / "no.csv", "euler-to-quat", order="ZYX", columns=columns)
    assert not (tmp_path / "no.csv").exists()


BAD_READING = [
    (dict(columns="w"), ["--columns", "w"], "expected ROLE=NAME items such as w=QW,x=QX, got 'w'"),
    (dict(columns={"quat": "QW"}), ["--columns", "quat=QW"], "unknown role 'quat' in 'quat=QW'"),
    (dict(columns=["w=A", "w=B"]), ["--columns", "w=A", "--columns", "w=B"],
     "w is named twice ('A' and 'B'); expected each role once"),
    (dict(frame_rate=0), ["--frame-rate", "0"], "expected --frame-rate to be a finite number > 0, got 0"),
    (dict(input_format="fbx"), ["--input-format", "fbx"], "expected --input-format to be one of csv, motive, gltf"),
]


@pytest.mark.parametrize("kwargs, argv, message", BAD_READING, ids=[" ".join(c[1]) for c in BAD_READING])
def test_bad_reader_options_are_usage_errors_before_anything_is_read(frames_csv, tmp_path, kwargs, argv, message):
    done = cli("resample", frames_csv, "--fps", "30", *argv, "-o", tmp_path / "cli.csv")
    assert done.status == 2
    if "frame_rate" not in kwargs and "input_format" not in kwargs:  # click says these its own way
        assert message in done.stderr, done.stderr
    for function, extra in ((quatanim.resample_file, dict(fps=30)), (quatanim.reduce_file, dict(tolerance="1deg"))):
        with pytest.raises(UsageError, match=message.replace("(", r"\(").replace(")", r"\)")):
            function(frames_csv, tmp_path / "api.csv", **extra, **kwargs)
    for function in (quatanim.check_file, quatanim.inspect_file, quatanim.load):
        with pytest.raises(UsageError):
            function(frames_csv, **({"format": kwargs["input_format"]} if function is quatanim.load
                                    and "input_format" in kwargs else kwargs))
    with pytest.raises(UsageError):
        quatanim.diff_files(frames_csv, frames_csv, **kwargs)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["take.csv"]


def test_a_missing_frame_rate_is_an_option_error_as_the_command_says(frames_csv, tmp_path):
    done = cli("resample", "take.csv", "--fps", "30", "--columns", COLUMNS_ARGUMENT, "-o", "out.csv", cwd=tmp_path)
    assert done.status == 2
    with pytest.raises(OptionError) as raised:
        quatanim.resample_file(frames_csv, tmp_path / "out.csv", fps=30, columns=COLUMNS)
    assert isinstance(raised.value, InputError)
    assert raised.value.reason in done.stderr and "--frame-rate" in raised.value.reason
    assert not (tmp_path / "out.csv").exists()


def test_compress_reads_its_input_with_the_reader_options(frames_csv, tmp_path):
    done = cli("compress", "--help")
    assert b"--columns" in done.stdout and b"--frame-rate" in done.stdout
    done = cli("compress", frames_csv, *READ, "--shell", "1", "--error", "0.001", "-o", tmp_path / "one.glb",
               "--report", tmp_path / "report.json", "-q")
    assert done.status == 0, done.stderr
    (track,) = quatanim.load(tmp_path / "one.glb").clips[0].tracks
    assert track.times[0] == 0 and track.times[-1] == pytest.approx(20 / RATE, abs=1e-6)  # float32 times
    (record,) = json.loads((tmp_path / "report.json").read_text())["files"]
    assert record["status"] == "written" and record["max_error"] <= 0.001
    done = cli("compress", frames_csv, *READ, "--shell", "1", "--error", "0.001", "--out-dir", tmp_path / "many",
               "-q")
    assert done.status == 0, done.stderr
    assert (tmp_path / "many" / "take.glb").read_bytes() == (tmp_path / "one.glb").read_bytes()
    done = cli("compress", frames_csv, "--columns", COLUMNS_ARGUMENT, "--shell", "1", "--error", "0.001",
               "-o", tmp_path / "none.glb")
    assert done.status == 2 and "--frame-rate" in done.stderr
    assert not (tmp_path / "none.glb").exists()


def test_a_usage_error_from_the_api_is_exit_status_2(frames_csv, monkeypatch):
    """The CLI checks its options before calling :mod:`quatanim.api`; one it let through is still a usage error."""
    import quatanim.api

    def refuse(*args, **kwargs):
        raise UsageError("expected --unit-tolerance to be a number >= 0, got -1", ("--unit-tolerance",))

    monkeypatch.setattr(quatanim.api, "inspect_file", refuse)
    done = cli("inspect", frames_csv, *READ)
    assert done.status == 2
    assert done.stderr.strip() == "Error: expected --unit-tolerance to be a number >= 0, got -1"
