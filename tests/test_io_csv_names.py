"""CSV as people and capture tools write it (issue 21): column names, ``frame`` + ``--frame-rate``,
``--columns``, ``;`` files with decimal commas, tab-separated files, for every command that reads CSV.

Every file here is written by the test from the header styles the issue lists (never with
quatanim's writer); the rotations are scipy's (``Rotation.random``, ``as_quat`` is scalar last)
and the expected values are scipy's, reordered to (w, x, y, z) by the test. A refused file
must give one ``Error: FILE:LINE: …`` line and write nothing.
"""

from __future__ import annotations

import csv
import io
import json
import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from quatanim.errors import IgnoredDataWarning, InputError, OptionError
from quatanim.io import csv as csv_io
from quatanim.io import load

RNG = np.random.default_rng(21)
KEYS = 6
TIMES = np.array([0.0, 0.25, 0.5, 1.0, 1.25, 2.0])
ROTATIONS = Rotation.random(KEYS, random_state=21)
XYZW = ROTATIONS.as_quat()  # scipy: scalar last
WXYZ = XYZW[:, [3, 0, 1, 2]]
POSITIONS = RNG.normal(size=(KEYS, 3))

#: What each role's column holds, for writing files in any header order.
VALUES = {"time": TIMES, "w": WXYZ[:, 0], "x": WXYZ[:, 1], "y": WXYZ[:, 2], "z": WXYZ[:, 3],
          "tx": POSITIONS[:, 0], "ty": POSITIONS[:, 1], "tz": POSITIONS[:, 2]}


def write_table(path, header, roles, separator=",", decimal="."):
    """Write ``header`` (as given) over rows of ``VALUES[role]`` for each column's role."""
    lines = [separator.join(header)]
    for row in range(KEYS):
        cells = [repr(float(VALUES[role][row])) for role in roles]
        if decimal != ".":
            cells = [cell.replace(".", decimal) for cell in cells]
        lines.append(separator.join(cells))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(path)


def same_rotations(a, b, atol=1e-12):
    a, b = np.asarray(a), np.asarray(b)
    dots = np.abs(np.einsum("ij,ij->i", a, b))
    return np.allclose(dots, 1.0, atol=atol, rtol=0)


# ------------------------------------------------------------------------------ header styles

#: (header as written, role of each column): every style the issue names, in various orders.
STYLES = [
    (["time", "w", "x", "y", "z"], ["time", "w", "x", "y", "z"]),
    (["Time", "Quat.W", "Quat.X", "Quat.Y", "Quat.Z"], ["time", "w", "x", "y", "z"]),
    (["t", "x", "y", "z", "w"], ["time", "x", "y", "z", "w"]),
    (["time", "qx", "qy", "qz", "qw"], ["time", "x", "y", "z", "w"]),
    (["qw", "qx", "qy", "qz", "timestamp"], ["w", "x", "y", "z", "time"]),
    (["seconds", "quat_w", "quat_x", "quat_y", "quat_z"], ["time", "w", "x", "y", "z"]),
    (["Time (Seconds)", "Rotation.X", "Rotation.Y", "Rotation.Z", "Rotation.W"], ["time", "x", "y", "z", "w"]),
    (["time_s", "orientation:w", "orientation:x", "orientation:y", "orientation:z"], ["time", "w", "x", "y", "z"]),
    (["TIME", "Quaternion W", "Quaternion X", "Quaternion Y", "Quaternion Z"], ["time", "w", "x", "y", "z"]),
    (["time", "rot-z", "rot-y", "rot-x", "rot-w"], ["time", "z", "y", "x", "w"]),
    (["time", "rotation_w", "rotation_x", "rotation_y", "rotation_z"], ["time", "w", "x", "y", "z"]),
    (["time", "q0", "q1", "q2", "q3"], ["time", "w", "x", "y", "z"]),
    (["Q3", "Q2", "Q1", "Q0", "T"], ["z", "y", "x", "w", "time"]),
    ([" Time ", "\"qw\"", "QX", "qY", "Qz"], ["time", "w", "x", "y", "z"]),
]

#: Header styles with a translation.
TRANSLATION_STYLES = [
    (["time", "qw", "qx", "qy", "qz", "pos_x", "pos_y", "pos_z"], ["time", "w", "x", "y", "z", "tx", "ty", "tz"]),
    (["time", "w", "x", "y", "z", "position.x", "position.y", "position.z"],
     ["time", "w", "x", "y", "z", "tx", "ty", "tz"]),
    (["t", "px", "py", "pz", "qx", "qy", "qz", "qw"], ["time", "tx", "ty", "tz", "x", "y", "z", "w"]),
    (["time", "tx", "ty", "tz", "x", "y", "z", "w"], ["time", "tx", "ty", "tz", "x", "y", "z", "w"]),
    (["Time", "Position:X", "Position:Y", "Position:Z", "Orientation:X", "Orientation:Y", "Orientation:Z",
      "Orientation:W"], ["time", "tx", "ty", "tz", "x", "y", "z", "w"]),
]


@pytest.mark.parametrize("header, roles", STYLES + TRANSLATION_STYLES, ids=lambda v: ",".join(v)[:60])
def test_every_header_style_reads_scipys_rotations(tmp_path, header, roles):
    path = write_table(tmp_path / "keys.csv", [cell if cell.startswith('"') else cell for cell in header], roles)
    asset = load(path)
    tracks = {track.path: track for track in asset.clips[0].tracks}
    np.testing.assert_array_equal(tracks["rotation"].times, TIMES)
    assert same_rotations(tracks["rotation"].values, WXYZ)
    np.testing.assert_allclose(tracks["rotation"].values, WXYZ, atol=1e-15, rtol=0)  # the signs as written too
    if "tx" in roles:
        np.testing.assert_array_equal(tracks["translation"].values, POSITIONS)
    else:
        assert "translation" not in tracks


def test_q0_to_q3_are_scalar_first(tmp_path):
    """q0 is w: a 90° turn about z written q0=cos 45°, q3=sin 45° is that turn, not one about another axis."""
    half = float(np.sqrt(0.5))
    path = tmp_path / "imu.csv"
    path.write_text(f"time,q0,q1,q2,q3\n0,1,0,0,0\n1,{half!r},0,0,{half!r}\n")
    (track,) = load(str(path)).clips[0].tracks
    expected = Rotation.from_euler("z", 90, degrees=True)
    got = Rotation.from_quat(track.values[1][[1, 2, 3, 0]])  # quatanim (w,x,y,z) -> scipy (x,y,z,w)
    assert got.approx_equal(expected, atol=1e-12)
    np.testing.assert_allclose(got.apply([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-12)


def test_resample_of_named_columns_matches_scipy_slerp(tmp_path, run_cli):
    path = write_table(tmp_path / "keys.csv", ["t", "qx", "qy", "qz", "qw"], ["time", "x", "y", "z", "w"])
    result = run_cli(["resample", path, "--fps", "8", "--method", "slerp", "-o", str(tmp_path / "out.csv")])
    assert result.status == 0, result.stderr
    rows = list(csv.DictReader(open(tmp_path / "out.csv")))
    assert list(rows[0]) == ["time", "w", "x", "y", "z"]  # output keeps today's names
    times = np.array([float(row["time"]) for row in rows])
    got = np.array([[float(row[c]) for c in "wxyz"] for row in rows])
    expected = Slerp(TIMES, ROTATIONS)(times).as_quat()[:, [3, 0, 1, 2]]
    assert same_rotations(got, expected, atol=1e-12)


# ------------------------------------------------------------------------------ frame numbers


def frame_file(tmp_path, name="frames.csv"):
    path = tmp_path / name
    frames = np.array([0, 3, 6, 12, 15, 24])
    lines = ["frame,qw,qx,qy,qz"] + [f"{f}," + ",".join(repr(float(v)) for v in q) for f, q in zip(frames, WXYZ)]
    path.write_text("\n".join(lines) + "\n")
    return str(path), frames


def test_frame_with_frame_rate_gives_frame_over_rate(tmp_path, run_cli):
    path, frames = frame_file(tmp_path)
    (track,) = load(path, columns=None, frame_rate=12.0).clips[0].tracks
    np.testing.assert_array_equal(track.times, frames / 12.0)
    out = tmp_path / "out.csv"
    result = run_cli(["resample", path, "--fps", "12", "--frame-rate", "12", "-o", str(out)])
    assert result.status == 0, result.stderr
    rows = list(csv.DictReader(open(out)))
    times = np.array([float(row["time"]) for row in rows])
    np.testing.assert_array_equal(times, np.arange(25) / 12.0)
    got = np.array([[float(row[c]) for c in "wxyz"] for row in rows])
    # at the key frames, the keys themselves
    assert same_rotations(got[frames], WXYZ)


def test_frame_without_frame_rate_is_a_usage_error_naming_the_option(tmp_path, run_cli):
    path, _ = frame_file(tmp_path)
    with pytest.raises(OptionError) as caught:
        load(path)
    assert caught.value.where == f"{path}:1"
    out = tmp_path / "out.csv"
    result = run_cli(["resample", "frames.csv", "--fps", "30", "-o", str(out)], cwd=tmp_path)
    assert result.status == 2
    assert result.stderr_lines == [
        "Error: frames.csv:1: the header has a frame column ('frame') but no time column; expected --frame-rate F "
        "to give the times (time = frame / F), or a time column in seconds"]
    assert not out.exists()


def test_frame_beside_a_time_column_is_recognised_and_frame_rate_warns(tmp_path):
    path = tmp_path / "both.csv"
    path.write_text("Frame,Time,qw,qx,qy,qz\n0,0,1,0,0,0\n1,0.5,1,0,0,0\n")
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        (track,) = load(str(path)).clips[0].tracks
    assert caught == []  # 'Frame' is known: no "ignoring column" warning
    np.testing.assert_array_equal(track.times, [0.0, 0.5])
    with pytest.warns(UserWarning, match=r"--frame-rate 30 is not used: the times are the column 'Time'"):
        load(str(path), frame_rate=30.0)


def test_frame_rate_must_be_positive(run_cli, tmp_path):
    path, _ = frame_file(tmp_path)
    result = run_cli(["resample", path, "--fps", "30", "--frame-rate", "0"])
    assert result.status == 2 and "--frame-rate" in result.stderr


# ------------------------------------------------------------------------------ --columns


def test_columns_maps_any_names(tmp_path, run_cli):
    path = write_table(tmp_path / "log.csv", ["Stamp", "A", "B", "C", "D", "E"], ["time", "x", "w", "z", "y", "tx"])
    with pytest.raises(InputError, match="missing column 'w'"):
        load(path)
    with pytest.warns(IgnoredDataWarning, match="ignoring column 'E'"):
        asset = load(path, columns={"time": "Stamp", "w": "B", "x": "A", "y": "D", "z": "C"})
    (track,) = asset.clips[0].tracks  # E is not named: ignored (with a warning)
    assert same_rotations(track.values, WXYZ)
    np.testing.assert_array_equal(track.times, TIMES)
    out = tmp_path / "out.csv"
    result = run_cli(["resample", path, "--fps", "4", "--columns", "time=Stamp,w=B,x=A", "--columns", "y=D,z=C",
                      "-o", str(out)])
    assert result.status == 0, result.stderr
    assert result.stderr_lines == [f"Warning: {path}:1: ignoring column 'E'; quatanim reads node, time, w, x, y, z, "
                                   "tx, ty, tz, sx, sy, sz"]
    assert out.read_text().startswith("time,w,x,y,z\n")


def test_columns_settles_an_ambiguous_header(tmp_path):
    path = write_table(tmp_path / "xyz.csv", ["time", "x", "y", "z", "qw", "qx", "qy", "qz"],
                       ["time", "tx", "ty", "tz", "w", "x", "y", "z"])
    with pytest.raises(InputError, match=r"ambiguous header: columns 'qx' \(column 6\) and 'x' \(column 2\)|"
                                         r"ambiguous header: columns 'x' \(column 2\) and 'qx' \(column 6\)"):
        load(path)
    asset = load(path, columns={"tx": "x", "ty": "y", "tz": "z"})
    tracks = {track.path: track for track in asset.clips[0].tracks}
    np.testing.assert_array_equal(tracks["translation"].values, POSITIONS)
    assert same_rotations(tracks["rotation"].values, WXYZ)


@pytest.mark.parametrize("argument, message", [
    ("w", "expected ROLE=NAME items such as w=QW,x=QX, got 'w'"),
    ("quat=QW", "unknown role 'quat' in 'quat=QW'"),
    ("w=A,w=B", "w is named twice ('A' and 'B'); expected each role once"),
])
def test_bad_columns_option_is_a_usage_error(tmp_path, run_cli, argument, message):
    path = write_table(tmp_path / "keys.csv", ["time", "w", "x", "y", "z"], ["time", "w", "x", "y", "z"])
    result = run_cli(["resample", path, "--fps", "4", "--columns", argument, "-o", str(tmp_path / "o.csv")])
    assert result.status == 2 and message in result.stderr, result.stderr
    assert not (tmp_path / "o.csv").exists()


# ------------------------------------------------------------------------------ locales


def test_semicolons_with_decimal_commas(tmp_path, run_cli):
    path = write_table(tmp_path / "europe.csv", ["Zeit;qw;qx;qy;qz"][0].replace("Zeit", "time").split(";"),
                       ["time", "w", "x", "y", "z"], separator=";", decimal=",")
    assert "0,25;" in open(path).read()
    (track,) = load(path).clips[0].tracks
    np.testing.assert_array_equal(track.times, TIMES)
    np.testing.assert_allclose(track.values, WXYZ, atol=1e-15, rtol=0)
    out = tmp_path / "out.csv"
    result = run_cli(["resample", path, "--fps", "4", "-o", str(out)])
    assert result.status == 0, result.stderr
    rows = list(csv.DictReader(open(out)))
    expected = Slerp(TIMES, ROTATIONS)(np.arange(9) / 4).as_quat()[:, [3, 0, 1, 2]]
    assert same_rotations([[float(row[c]) for c in "wxyz"] for row in rows], expected)


def test_semicolons_with_decimal_points_and_tabs_either_way(tmp_path):
    for separator, decimal in ((";", "."), ("\t", "."), ("\t", ",")):
        path = write_table(tmp_path / "k.csv", ["time", "qx", "qy", "qz", "qw", "pos_x", "pos_y", "pos_z"],
                           ["time", "x", "y", "z", "w", "tx", "ty", "tz"], separator=separator, decimal=decimal)
        tracks = {track.path: track for track in load(path).clips[0].tracks}
        np.testing.assert_array_equal(tracks["rotation"].times, TIMES)
        np.testing.assert_allclose(tracks["rotation"].values, WXYZ, atol=1e-15, rtol=0)
        np.testing.assert_array_equal(tracks["translation"].values, POSITIONS)


def test_convert_reads_names_and_locales_and_passes_time_through(tmp_path, run_cli):
    path = write_table(tmp_path / "q.csv", ["Time", "Quat.X", "Quat.Y", "Quat.Z", "Quat.W"],
                       ["time", "x", "y", "z", "w"], separator=";", decimal=",")
    out = tmp_path / "angles.csv"
    result = run_cli(["convert", "quat-to-euler", path, "--order", "ZYX", "--no-continuous", "-o", str(out)])
    assert result.status == 0, result.stderr
    rows = list(csv.reader(open(out)))
    assert rows[0] == ["time", "angle1", "angle2", "angle3"]
    np.testing.assert_array_equal([float(row[0]) for row in rows[1:]], TIMES)  # '0,25' written as 0.25
    angles = np.array([[float(v) for v in row[1:]] for row in rows[1:]])
    np.testing.assert_allclose(angles, ROTATIONS.as_euler("ZYX", degrees=True), atol=1e-9)
    # --columns reaches convert too
    named = write_table(tmp_path / "n.csv", ["T", "A", "B", "C", "D"], ["time", "w", "x", "y", "z"])
    result = run_cli(["convert", "quat-to-matrix", named, "--columns", "w=A,x=B,y=C,z=D,time=T",
                      "-o", str(tmp_path / "m.csv")])
    assert result.status == 0, result.stderr
    rows = list(csv.reader(open(tmp_path / "m.csv")))
    matrices = np.array([[float(v) for v in row[1:]] for row in rows[1:]]).reshape(-1, 3, 3)
    np.testing.assert_allclose(matrices, ROTATIONS.as_matrix(), atol=1e-12)


def test_euler_table_takes_the_new_time_names(tmp_path, run_cli):
    angles = ROTATIONS.as_euler("ZYX", degrees=True)
    lines = ["t;yaw;pitch;roll"] + [";".join(repr(float(v)) for v in (t, *row)).replace(".", ",")
                                    for t, row in zip(TIMES, angles)]
    (tmp_path / "e.csv").write_text("\n".join(lines) + "\n")
    result = run_cli(["convert", "euler-to-quat", "e.csv", "--order", "ZYX", "-o", "q.csv"], cwd=tmp_path)
    assert result.status == 0, result.stderr
    rows = list(csv.reader(open(tmp_path / "q.csv")))
    assert rows[0] == ["time", "w", "x", "y", "z"]
    assert same_rotations([[float(v) for v in row[1:]] for row in rows[1:]], WXYZ, atol=1e-12)


# ------------------------------------------------------------------------------ every command


@pytest.fixture
def named_file(tmp_path):
    return write_table(tmp_path / "capture.csv", ["Time (Seconds)", "Quat.X", "Quat.Y", "Quat.Z", "Quat.W"],
                       ["time", "x", "y", "z", "w"], separator="\t")


def test_inspect_check_reduce_diff_read_named_columns(named_file, tmp_path, run_cli):
    result = run_cli(["inspect", named_file, "--json"])
    assert result.status == 0, result.stderr
    (animation,) = json.loads(result.stdout)["animations"]
    assert animation["channels"][0]["keys"] == KEYS
    assert run_cli(["check", named_file]).status == 0
    out = tmp_path / "small.csv"
    result = run_cli(["reduce", named_file, "--tolerance", "0.01deg", "-o", str(out)])
    assert result.status == 0, result.stderr
    result = run_cli(["diff", named_file, str(out), "--tolerance", "0.02deg"])
    assert result.status == 0, result.stderr


def test_plot_reads_named_columns(named_file, tmp_path, run_cli):
    pytest.importorskip("matplotlib")
    out = tmp_path / "curves.png"
    result = run_cli(["plot", named_file, "-o", str(out)])
    assert result.status == 0, result.stderr
    assert out.stat().st_size > 0


def test_batch_reads_each_style_and_options_travel(tmp_path, run_cli):
    source = tmp_path / "in"
    source.mkdir()
    for number, (header, roles) in enumerate(STYLES[:4]):
        write_table(source / f"take{number}.csv", header, roles)
    frame_file(source, "frames.csv")
    out = tmp_path / "out"
    result = run_cli(["resample", str(source), "--fps", "12", "--out-dir", str(out), "--jobs", "1"])
    assert result.status == 1  # frames.csv needs --frame-rate: it fails alone, naming the option
    assert [line for line in result.stderr_lines if line.startswith("Error:")] == [
        f"Error: {source / 'frames.csv'}:1: the header has a frame column ('frame') but no time column; expected "
        "--frame-rate F to give the times (time = frame / F), or a time column in seconds"]
    assert sorted(p for p in os.listdir(out) if p.endswith(".csv")) == [f"take{n}.csv" for n in range(4)]
    result = run_cli(["resample", str(source), "--fps", "12", "--frame-rate", "12", "--out-dir", str(out),
                      "--jobs", "2"])
    assert result.status == 0, result.stderr
    rows = list(csv.DictReader(open(out / "frames.csv")))
    np.testing.assert_array_equal([float(row["time"]) for row in rows], np.arange(25) / 12)
    for number in range(4):
        rows = list(csv.DictReader(open(out / f"take{number}.csv")))
        expected = Slerp(TIMES, ROTATIONS)(np.array([float(row["time"]) for row in rows])).as_quat()[:, [3, 0, 1, 2]]
        assert same_rotations([[float(row[c]) for c in "wxyz"] for row in rows], expected)


def test_stdin_reads_names_and_semicolons(tmp_path, run_cli):
    path = write_table(tmp_path / "k.csv", ["t", "qx", "qy", "qz", "qw"], ["time", "x", "y", "z", "w"],
                       separator=";", decimal=",")
    result = run_cli(["resample", "-", "--fps", "4"], stdin=open(path, "rb").read())
    assert result.status == 0, result.stderr
    rows = list(csv.DictReader(io.StringIO(result.stdout.decode())))
    assert [float(row["time"]) for row in rows] == [k / 4 for k in range(9)]


# ------------------------------------------------------------------------------ refused files

REFUSED = [
    ("time,w,x,y,z,qw\n0,1,0,0,0,1\n",
     "1: ambiguous header: columns 'w' (column 2) and 'qw' (column 6) all name the quaternion's w; expected one "
     "column for w (choose it with --columns w=NAME)"),
    ("time,t,w,x,y,z\n0,0,1,0,0,0\n",
     "1: ambiguous header: columns 'time' (column 1) and 't' (column 2) all name the key time; expected one column "
     "for time (choose it with --columns time=NAME)"),
    ("time,x,y,z\n0,0,0,0\n",
     "1: ambiguous header: 'x' (column 2), 'y' (column 3), 'z' (column 4) could be a translation or a quaternion "
     "without w; expected a w column beside x, y, z for a quaternion, or --columns to say which (e.g. --columns "
     "w=NAME,x=x,y=y,z=z or tx=x,ty=y,tz=z) (the header has: time, x, y, z)"),
    ("time,qw,qx,qy,qz,x,y,z\n0,1,0,0,0,0,0,0\n",
     "1: ambiguous header: columns 'qx' (column 3) and 'x' (column 6) all name the quaternion's x; expected one "
     "column for x (choose it with --columns x=NAME)"),
    ("time,qw,qx,qy\n0,1,0,0\n",
     "1: missing column 'z'; expected quaternion columns w, x, y, z (the header has: time, qw, qx, qy)"),
    ("time,qw,qx,qy,qz,px,py\n0,1,0,0,0,0,0\n",
     "1: missing column 'tz'; expected translation columns tx, ty, tz together (the header has: time, qw, qx, qy, "
     "qz, px, py)"),
    ("time;w;x;y;z\n0;1;0;0;0\n1;1;0,5;0.5;0\n",
     "3: column 'y' is '0.5', with '.' as decimal mark, but the file uses ',' (line 3); expected one decimal mark "
     "throughout a ';'-separated file"),
    ("time;w;x;y;z\n0;1;0;0;0\n0,5;1;0;1,2,3;0\n", "3: column 'y' is not a number ('1.2.3'); expected a decimal number"),
    ("time\tw\tx\ty\tz\n0\t1\t0\t0\t0\n1;1;0;0;0\n",
     "3: row has 1 cell but the header has 5 (the header is tab-separated; this row seems to use ';'); expected one "
     "cell per column"),
    ("time,w;x,y,z\n0,1,0,0,0\n",
     "1: the header mixes separators (',' and ';'); expected one separator: commas, semicolons or tabs"),
    ("Time,QW,QX,QY,QZ\n0,1,0,0,0\n0,1,0,0,0\n",
     "3: column 'Time' is not increasing (0.0 after 0.0 on line 2); expected strictly increasing key times"),
]


@pytest.mark.parametrize("text, message", REFUSED, ids=[f"refused-{k}" for k in range(len(REFUSED))])
@pytest.mark.parametrize("command", ["resample", "inspect", "check", "reduce", "convert"])
def test_refused_file_one_error_line_nothing_written(tmp_path, run_cli, text, message, command):
    (tmp_path / "bad.csv").write_text(text, encoding="utf-8")
    argv = {"resample": ["resample", "bad.csv", "--fps", "30", "-o", "out.csv"],
            "inspect": ["inspect", "bad.csv"],
            "check": ["check", "bad.csv"],
            "reduce": ["reduce", "bad.csv", "--tolerance", "0.1deg", "-o", "out.csv"],
            "convert": ["convert", "quat-to-euler", "bad.csv", "--order", "ZYX", "-o", "out.csv"]}[command]
    if command == "convert" and ("not increasing" in message or "'tz'" in message):
        pytest.skip("a table's times are passed through, not checked; quat-to-euler reads no translation")
    if command == "check" and "not increasing" in message:
        pytest.skip("check reports times that do not increase as a finding (tests/test_check.py)")
    result = run_cli(argv, cwd=tmp_path)
    assert result.status == 1
    assert result.stderr_lines == [f"Error: bad.csv:{message}"]
    assert sorted(os.listdir(tmp_path)) == ["bad.csv"]


def test_columns_naming_a_missing_column_is_refused(tmp_path, run_cli):
    write_table(tmp_path / "k.csv", ["time", "w", "x", "y", "z"], ["time", "w", "x", "y", "z"])
    result = run_cli(["resample", "k.csv", "--fps", "4", "--columns", "w=QW", "-o", "o.csv"], cwd=tmp_path)
    assert result.status == 1
    assert result.stderr_lines == ["Error: k.csv:1: --columns w=QW: the header has no column 'QW' (the header has: "
                                   "time, w, x, y, z); expected a column name as written in the header"]
    assert sorted(os.listdir(tmp_path)) == ["k.csv"]


def test_read_quats_and_read_rotations_follow_the_same_rules(tmp_path):
    path = write_table(tmp_path / "t.csv", ["frame", "Quat.W", "Quat.X", "Quat.Y", "Quat.Z"],
                       ["time", "w", "x", "y", "z"])
    table = csv_io.read_quats(path)
    assert [name for name, _ in table.passthrough] == ["frame"]  # passed through (a table needs no times)
    assert same_rotations(table.values, WXYZ)
