"""`quatanim resample` on CSV (and BVH) keyframes: frames, output formats (CSV, .npy, .json, matrices, .glb), errors.

Runs are in-process through the ``run_cli`` fixture (``quatanim.cli.main``), plus one
subprocess run of the ``make demo`` command. Outputs are reopened with the library (and numpy /
json for .npy / .json); scipy's ``Slerp`` is the test-only oracle for slerp frames.
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from quatanim.errors import InputError
from quatanim.io import arrays
from quatanim.io import csv as csv_io
from quatanim.track import Asset, Clip, Track

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
WALK = str(SAMPLES / "walk_cycle.csv")
SPIN = str(SAMPLES / "spinning_top.csv")
RIG = str(SAMPLES / "rig.csv")
M_COLUMNS = [f"m{r}{c}" for r in range(4) for c in range(4)]


def ok(result):
    assert result.status == 0, result.stderr
    assert result.exception is None
    return result


def read_keys(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return csv_io.read(str(path))


def table(text: str):
    """Header and rows of CSV text as (list of names, list of lists of str)."""
    lines = text.strip("\n").split("\n")
    return lines[0].split(","), [line.split(",") for line in lines[1:]]


def numbers(rows, start=0):
    return np.array([[float(cell) for cell in row[start:]] for row in rows])


def same_rotation(p, q, atol=1e-12):
    return np.allclose(np.abs(np.sum(np.asarray(p) * np.asarray(q), axis=-1)), 1.0, atol=atol)


def keys_on_grid(tmp_path, fps=10, count=7, seed=1, nodes=("a",)):
    rng = np.random.default_rng(seed)
    lines = ["node,time,w,x,y,z,tx,ty,tz"]
    expected = {}
    for node in nodes:
        quats = rng.normal(size=(count, 4))
        quats /= np.linalg.norm(quats, axis=1)[:, None]
        quats *= np.sign(quats[:, :1])
        translation = rng.normal(size=(count, 3))
        expected[node] = (quats, translation)
        for k in range(count):
            lines.append(",".join([node, repr(k / fps), *map(repr, quats[k].tolist()), *map(repr, translation[k].tolist())]))
    path = tmp_path / "grid.csv"
    path.write_text("\n".join(lines) + "\n")
    return str(path), expected


# ------------------------------------------------------------------ frames


def test_demo_command_prints_the_first_frames():
    done = subprocess.run(
        f"{sys.executable} -m quatanim resample {WALK} --fps 30 --method squad --loop -o - | head -n 12",
        shell=True, capture_output=True, text=True, cwd=SAMPLES.parent,
    )
    assert done.returncode == 0 and done.stderr == ""
    header, rows = table(done.stdout)
    assert header == ["time", "w", "x", "y", "z"]
    assert len(rows) == 11
    values = numbers(rows)
    assert np.allclose(values[:, 0], np.arange(11) / 30, rtol=0, atol=1e-15)
    assert np.allclose(np.linalg.norm(values[:, 1:], axis=1), 1.0, atol=1e-12)
    keys = read_keys(WALK).clips[0].tracks[0]
    assert same_rotation(values[0, 1:], keys.values[0])


def test_walk_cycle_slerp_matches_scipy(run_cli):
    result = ok(run_cli(["resample", WALK, "--fps", "30", "--method", "slerp"]))
    header, rows = table(result.stdout.decode())
    frames = numbers(rows)
    keys = read_keys(WALK).clips[0].tracks[0]
    assert frames[0, 0] == keys.times[0] and frames[-1, 0] == keys.times[-1]
    assert np.allclose(np.diff(frames[:-1, 0]), 1 / 30, atol=1e-12)
    oracle = Slerp(keys.times, Rotation.from_quat(keys.values, scalar_first=True))(frames[:, 0])
    assert same_rotation(frames[:, 1:], oracle.as_quat(scalar_first=True), atol=1e-12)


def test_method_auto_is_slerp_for_csv(run_cli):
    auto = ok(run_cli(["resample", WALK, "--fps", "24"])).stdout
    slerp = ok(run_cli(["resample", WALK, "--fps", "24", "--method", "slerp"])).stdout
    assert auto == slerp


def test_spinning_top_takes_the_short_way_like_every_slerp(run_cli):
    result = ok(run_cli(["resample", SPIN, "--fps", "50", "--method", "slerp"]))
    frames = numbers(table(result.stdout.decode())[1])
    keys = read_keys(SPIN).clips[0].tracks[0]
    oracle = Slerp(keys.times, Rotation.from_quat(keys.values, scalar_first=True))(frames[:, 0])
    assert same_rotation(frames[:, 1:], oracle.as_quat(scalar_first=True), atol=1e-12)
    inside = (frames[:, 0] > 0.4) & (frames[:, 0] < 0.8)
    step = Rotation.from_quat(frames[inside, 1:], scalar_first=True)
    # 0.4 s over 20 frames: each step is 1/20 of the short 129 degree arc, not of the 231 degrees spun
    angles = np.degrees((step[1:] * step[:-1].inv()).magnitude())
    assert np.allclose(angles, angles[0], atol=1e-6) and 6.0 < angles[0] < 6.7


@pytest.mark.parametrize("method", ["slerp", "squad", "step"])
def test_resampling_at_the_key_times_returns_the_keys(run_cli, tmp_path, method):
    path, expected = keys_on_grid(tmp_path, nodes=("a", "b"))
    result = ok(run_cli(["resample", path, "--fps", "10", "--method", method]))
    header, rows = table(result.stdout.decode())
    assert header == ["node", "time", "w", "x", "y", "z", "tx", "ty", "tz"]
    assert [row[0] for row in rows] == ["a", "b"] * 7  # frame by frame, nodes in order
    values = numbers(rows, 1)
    for node, (quats, translation) in expected.items():
        mine = np.array([row[0] == node for row in rows])
        assert np.allclose(values[mine, 0], np.arange(7) / 10, atol=1e-15)
        assert same_rotation(values[mine, 1:5], quats, atol=1e-12)
        assert np.allclose(values[mine, 5:], translation, atol=1e-12)


def test_step_holds_the_previous_key(run_cli, tmp_path):
    path = tmp_path / "k.csv"
    path.write_text("time,w,x,y,z\n0,1,0,0,0\n1,0,1,0,0\n2,0,0,1,0\n")
    result = ok(run_cli(["resample", path, "--fps", "4", "--method", "step"]))
    frames = numbers(table(result.stdout.decode())[1])
    assert frames[:, 0].tolist() == [k / 4 for k in range(9)]
    expected = [[1, 0, 0, 0]] * 4 + [[0, 1, 0, 0]] * 4 + [[0, 0, 1, 0]]
    assert same_rotation(frames[:, 1:], expected)


def test_rig_keeps_columns_and_puts_all_nodes_on_one_grid(run_cli, tmp_path):
    out = tmp_path / "rig30.csv"
    ok(run_cli(["resample", RIG, "--fps", "30", "--method", "squad", "-o", out]))
    header, rows = table(out.read_text())
    assert header == ["node", "time", "w", "x", "y", "z", "tx", "ty", "tz", "sx", "sy", "sz"]
    assert len(rows) == 61 * 4
    assert [row[0] for row in rows[:8]] == ["root", "spine", "chest", "head"] * 2
    back = read_keys(out)
    by = {(t.target, t.path): t for t in back.clips[0].tracks}
    for node in ("root", "spine", "chest", "head"):
        assert np.allclose(by[(node, "rotation")].times, np.arange(61) / 30, atol=1e-12)
    keys = {(t.target, t.path): t for t in read_keys(RIG).clips[0].tracks}
    root = by[("root", "translation")]
    assert np.allclose(root.values[[0, 15, 30, 45, 60]], keys[("root", "translation")].values, atol=1e-12)


def test_start_and_end(run_cli):
    result = ok(run_cli(["resample", WALK, "--fps", "10", "--start", "0.25", "--end", "0.72"]))
    times = numbers(table(result.stdout.decode())[1])[:, 0]
    assert np.allclose(times, [0.25, 0.35, 0.45, 0.55, 0.65, 0.72], atol=1e-12)  # end appended off the grid


def test_stdin_input_and_stdout_output(run_cli):
    data = Path(WALK).read_bytes()
    from_stdin = ok(run_cli(["resample", "-", "--fps", "30", "--method", "squad", "--loop"], stdin=data)).stdout
    from_file = ok(run_cli(["resample", WALK, "--fps", "30", "--method", "squad", "--loop", "-o", "-"])).stdout
    assert from_stdin == from_file and from_stdin.startswith(b"time,w,x,y,z\n")


def test_animation_selects_the_csv_clip(run_cli):
    by_name = ok(run_cli(["resample", WALK, "--fps", "10", "--animation", "walk_cycle"])).stdout
    by_index = ok(run_cli(["resample", WALK, "--fps", "10", "--animation", "0"])).stdout
    assert by_name == by_index


# ------------------------------------------------------------------ output formats


def test_npy_and_csv_agree(run_cli, tmp_path):
    ok(run_cli(["resample", RIG, "--fps", "24", "--method", "squad", "-o", tmp_path / "rig.csv"]))
    ok(run_cli(["resample", RIG, "--fps", "24", "--method", "squad", "-o", tmp_path / "rig.npy"]))
    frames = np.load(tmp_path / "rig.npy")
    header, rows = table((tmp_path / "rig.csv").read_text())
    assert frames.shape == (49, 4, 4) and frames.dtype == np.dtype("<f8")
    assert np.array_equal(frames.reshape(-1, 4), numbers(rows, 2)[:, :4])


def test_npy_and_csv_matrices_agree_and_compose_trs(run_cli, tmp_path):
    ok(run_cli(["resample", RIG, "--fps", "24", "-o", tmp_path / "frames.csv"]))
    ok(run_cli(["resample", RIG, "--fps", "24", "--matrices", "-o", tmp_path / "m.csv"]))
    ok(run_cli(["resample", RIG, "--fps", "24", "--matrices", "-o", tmp_path / "m.npy"]))
    header, rows = table((tmp_path / "m.csv").read_text())
    assert header == ["node", "time", *M_COLUMNS]
    matrices = numbers(rows, 2).reshape(-1, 4, 4)
    assert np.array_equal(np.load(tmp_path / "m.npy").reshape(-1, 4, 4), matrices)
    values = numbers(table((tmp_path / "frames.csv").read_text())[1], 1)
    rotation = Rotation.from_quat(values[:, 1:5], scalar_first=True).as_matrix()
    expected = np.zeros_like(matrices)
    expected[:, :3, :3] = rotation * values[:, None, 8:11]  # R · diag(s)
    expected[:, :3, 3] = values[:, 5:8]
    expected[:, 3, 3] = 1.0
    assert np.allclose(matrices, expected, atol=1e-14)


def test_json_is_self_describing_and_agrees_with_csv(run_cli, tmp_path):
    ok(run_cli(["resample", RIG, "--fps", "10", "-o", tmp_path / "rig.json"]))
    ok(run_cli(["resample", RIG, "--fps", "10", "-o", tmp_path / "rig.csv"]))
    document = json.loads((tmp_path / "rig.json").read_text())
    assert document["format"] == "quatanim-frames" and document["version"] == 1
    assert "w, x, y, z" in document["conventions"]["rotation"]
    (clip,) = document["clips"]
    assert clip["name"] == "rig" and clip["resampled"] is True and clip["fps"] == 10.0
    assert np.allclose(clip["times"], np.arange(21) / 10, atol=1e-12)
    assert [(t["node"], t["path"]) for t in clip["tracks"]][:3] == [("root", "rotation"), ("root", "translation"),
                                                                    ("root", "scale")]
    header, rows = table((tmp_path / "rig.csv").read_text())
    values = numbers(rows, 1)
    nodes = [row[0] for row in rows]
    for track in clip["tracks"]:
        columns = {"rotation": slice(1, 5), "translation": slice(5, 8), "scale": slice(8, 11)}[track["path"]]
        mine = np.array([n == track["node"] for n in nodes])
        assert np.array_equal(np.array(track["values"]), values[mine][:, columns])


def test_json_matrices(run_cli, tmp_path):
    ok(run_cli(["resample", WALK, "--fps", "10", "--matrices", "-o", tmp_path / "w.json"]))
    ok(run_cli(["resample", WALK, "--fps", "10", "--matrices", "-o", tmp_path / "w.npy"]))
    (track,) = json.loads((tmp_path / "w.json").read_text())["clips"][0]["tracks"]
    assert track["path"] == "matrix" and track["node"] == "walk_cycle"
    assert np.array_equal(np.array(track["values"]), np.load(tmp_path / "w.npy")[:, 0])


def test_format_option_for_stdout_and_suffixless_paths(run_cli, tmp_path):
    result = ok(run_cli(["resample", WALK, "--fps", "10", "--format", "npy", "-o", "-"]))
    frames = np.load(io.BytesIO(result.stdout))
    assert frames.shape == (12, 1, 4)
    ok(run_cli(["resample", WALK, "--fps", "10", "--format", "json", "-o", tmp_path / "frames"]))
    assert json.loads((tmp_path / "frames").read_text())["clips"][0]["times"][1] == 0.1


def test_npy_needs_exactly_one_clip():
    times = np.array([0.0, 1.0])
    quats = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    clips = [Clip(name, [Track("hip", "rotation", times, quats)], meta={"resampled": True, "index": k})
             for k, name in enumerate(["Walk", "Run"])]
    asset = Asset(clips, path="rig.glb", format="glb")
    with pytest.raises(InputError) as caught:
        arrays.write(asset, "never-written.npy")
    assert str(caught.value) == (
        "rig.glb: .npy holds the frames of one animation, but 2 are to be written (0 ('Walk'), 1 ('Run')); "
        "expected one: choose it with --animation NAME|INDEX, or write .json or .csv"
    )
    assert not Path("never-written.npy").exists()


def test_csv_with_several_clips_has_an_animation_column(tmp_path):
    times = np.array([0.0, 1.0])
    quats = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    clips = [Clip(name, [Track("hip", "rotation", times, quats)], meta={"resampled": True, "index": k})
             for k, name in enumerate(["Walk", "Run"])]
    out = tmp_path / "both.csv"
    csv_io.write(Asset(clips, path="rig.glb", format="glb"), str(out))
    header, rows = table(out.read_text())
    assert header == ["animation", "node", "time", "w", "x", "y", "z"]
    assert [row[:3] for row in rows] == [["Walk", "hip", "0.0"], ["Walk", "hip", "1.0"],
                                         ["Run", "hip", "0.0"], ["Run", "hip", "1.0"]]


def test_json_of_unresampled_keys_has_per_track_times(tmp_path):
    asset = read_keys(RIG)
    out = tmp_path / "keys.json"
    arrays.write(asset, str(out), fmt="json")
    (clip,) = json.loads(out.read_text())["clips"]
    assert "times" not in clip
    head = next(t for t in clip["tracks"] if t["node"] == "head")
    assert len(head["times"]) == len(head["values"]) == 8


# ------------------------------------------------------------------ bad input and usage errors


BAD = [
    ("time,w,x,y,z\n0,1,0,0,0\n1,1,0,0,0\n1,0,1,0,0\n",
     "4: column 'time' is not increasing (1.0 after 1.0 on line 3); expected strictly increasing key times"),
    ("time,w,x,y,z\n0.5,1,0,0,0\n0.2,1,0,0,0\n",
     "3: column 'time' is not increasing (0.2 after 0.5 on line 2); expected strictly increasing key times"),
    ("time,w,x,y,z\n0,1,0,0,0\n1,NaN,0,0,0\n", "3: column 'w' is not finite ('NaN'); expected a finite decimal number"),
    ("node,time,w,x,y,z\nhip,0,1,0,0,0\n,1,1,0,0,0\n", "3: column 'node' is empty; expected a node name"),
    ("time,w,x,y,z,yaw\n0,1,0,0,0,10\n",
     "1: the file mixes quaternion columns (w, x, y, z) and Euler angle columns (yaw); expected only quaternion columns"),
    ("w,x,y,z\n1,0,0,0\n",
     "1: missing column 'time'; expected a time column with the key times in seconds (time, t, seconds, "
     "time (seconds), time_s, timestamp), or a 'frame' column with --frame-rate (the header has: w, x, y, z)"),
    ("time,yaw,pitch,roll\n0,1,2,3\n",
     "1: missing column 'w'; expected quaternion columns w, x, y, z (for Euler angles run `quatanim convert "
     "euler-to-quat --order …` first) (the header has: time, yaw, pitch, roll)"),
    ("time,w,x,y,z\n0,1,0,0,0,\n", "2: row has 6 cells but the header has 5; expected one cell per column"),
    ("time,w,x,y,z\n0,0,0,0,0\n",
     "2: zero quaternion (w, x, y, z) = (0.0, 0.0, 0.0, 0.0); expected a non-zero quaternion (a rotation)"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[f"bad-{k}" for k in range(len(BAD))])
@pytest.mark.parametrize("suffix", ["csv", "npy"])
def test_bad_input_error_line_exit_1_no_output(run_cli, tmp_path, text, message, suffix):
    source = tmp_path / "keys.csv"
    source.write_text(text)
    before = source.read_bytes()
    out = tmp_path / f"out.{suffix}"
    result = run_cli(["resample", source, "--fps", "30", "-o", out])
    assert result.status == 1
    assert result.stderr_lines == [f"Error: {source}:{message}"]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keys.csv"]
    assert source.read_bytes() == before


def test_unknown_animation_is_an_input_error(run_cli, tmp_path):
    out = tmp_path / "o.csv"
    result = run_cli(["resample", WALK, "--fps", "30", "--animation", "Run", "-o", out])
    assert result.status == 1
    assert result.stderr_lines == [f"Error: {WALK}: no animation 'Run'; the file has: 0 ('walk_cycle')"]
    assert not out.exists()


def test_output_is_input_refused_unless_overwrite(run_cli, tmp_path):
    source = tmp_path / "keys.csv"
    source.write_bytes(Path(WALK).read_bytes())
    result = run_cli(["resample", source, "--fps", "10", "-o", source])
    assert result.status == 1
    assert result.stderr_lines[0].startswith(f"Error: {source}: output is the input file")
    assert source.read_bytes() == Path(WALK).read_bytes()
    ok(run_cli(["resample", source, "--fps", "10", "-o", source, "--overwrite"]))
    assert read_keys(source).clips[0].tracks[0].times.size == 12


@pytest.mark.parametrize(
    "options, expected",
    [
        (["--fps", "0"], "Error: Invalid value for '--fps': expected a finite number > 0, got 0.0"),
        (["--fps", "-24"], "Error: Invalid value for '--fps': expected a finite number > 0, got -24.0"),
        (["--fps", "nan"], "Error: Invalid value for '--fps': expected a finite number > 0, got nan"),
        (["--fps", "inf"], "Error: Invalid value for '--fps': expected a finite number > 0, got inf"),
        ([], "Error: Missing option '--fps'"),
        (["--fps", "30", "--start", "2", "--end", "1"],
         "Error: Invalid value for '--start' / '--end': expected --start <= --end, got --start 2.0 and --end 1.0"),
        (["--fps", "30", "--end", "inf"], "Error: Invalid value for '--end': expected a finite number, got inf"),
        (["--fps", "30", "--method", "cubic"], "Error: Invalid value for '--method': 'cubic' is not one of"),
        (["--fps", "30", "--format", "xml"], "Error: Invalid value for '--format': 'xml' is not one of"),
        (["--fps", "30", "--matrices", "-o", "OUT.glb"], "Error: --matrices writes per-frame 4x4 transforms"),
        (["--fps", "30", "-o", "OUT.txt"], "Error: Invalid value for '-o' / '--output':"),
    ],
)
def test_usage_errors_exit_2_no_output(run_cli, tmp_path, options, expected):
    options = [str(tmp_path / ("out." + o[4:])) if o.startswith("OUT.") else o for o in options]
    if "-o" not in options:
        options += ["-o", str(tmp_path / "out.csv")]
    result = run_cli(["resample", WALK, *options])
    assert result.status == 2, result.stderr
    assert result.stderr_lines[-1].startswith(expected), result.stderr_lines
    assert list(tmp_path.iterdir()) == []


def test_help_shows_the_library_default_method(run_cli):
    result = ok(run_cli(["resample", "--help"]))
    text = " ".join(result.stdout.decode().split())
    assert "[auto|slerp|squad|step]" in text
    assert "[default: auto]" in text


# ------------------------------------------------------------------ BVH input to every output

#: Root: positions and Zrotation Xrotation Yrotation (intrinsic ZXY); Arm: Xrotation Yrotation Zrotation.
BVH_ROOT = np.array([[0, 10, 20], [30, 15, 10], [60, 20, 0], [90, 15, -10], [120, 10, -20.0]])
BVH_ARM = np.array([[5, 0, 0], [25, 10, -5], [45, 20, -10], [65, 10, -15], [85, 0, -20.0]])
BVH_POSITIONS = np.array([[0, 90, 0], [1, 91, 0], [2, 90, 0.5], [3, 91, 1], [4, 90, 1.5]])


def bvh_file(tmp_path):
    lines = ["HIERARCHY", "ROOT Hips", "{", "OFFSET 0 90 0",
             "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
             "JOINT Arm", "{", "OFFSET 0 10 0", "CHANNELS 3 Xrotation Yrotation Zrotation",
             "End Site", "{", "OFFSET 0 5 0", "}", "}", "}", "MOTION", "Frames: 5", "Frame Time: 0.1"]
    lines += [" ".join(map(repr, row.tolist())) for row in np.hstack([BVH_POSITIONS, BVH_ROOT, BVH_ARM])]
    path = tmp_path / "arm.bvh"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def bvh_expected(frames):
    """scipy oracle: the BVH keys (intrinsic Euler in channel order) slerped, positions lerped."""
    keys = np.arange(5) * 0.1
    rotations = [Slerp(keys, Rotation.from_euler(order, angles, degrees=True))(frames).as_quat(scalar_first=True)
                 for order, angles in (("ZXY", BVH_ROOT), ("XYZ", BVH_ARM))]
    positions = np.column_stack([np.interp(frames, keys, BVH_POSITIONS[:, k]) for k in range(3)])
    return np.stack(rotations, axis=1), positions


def test_bvh_resamples_to_every_output(run_cli, tmp_path):
    from quatanim import io as quatanim_io

    source = bvh_file(tmp_path)
    frames = np.arange(11) * 0.04  # 0 .. 0.4 s at 25 fps
    rotations, positions = bvh_expected(frames)
    outputs = {suffix: tmp_path / f"frames.{suffix}" for suffix in ("csv", "npy", "json", "glb")}
    for path in outputs.values():
        ok(run_cli(["resample", source, "--fps", "25", "-o", path]))

    header, rows = table(outputs["csv"].read_text())
    assert header == ["node", "time", "w", "x", "y", "z", "tx", "ty", "tz"]
    assert [row[0] for row in rows] == ["Hips", "Arm"] * frames.size
    assert np.allclose(numbers(rows[0::2], 1)[:, 0], frames, rtol=0, atol=1e-12)
    assert same_rotation(numbers(rows[0::2], 2)[:, :4], rotations[:, 0])
    assert same_rotation(numbers([row[:6] for row in rows[1::2]], 2), rotations[:, 1])
    assert np.allclose(numbers(rows[0::2], 6), positions, rtol=0, atol=1e-12)
    assert all(row[6:] == ["", "", ""] for row in rows[1::2])  # the arm has no position channels

    array = np.load(outputs["npy"])
    assert array.shape == (frames.size, 2, 4)
    assert same_rotation(array, rotations)

    document = json.loads(outputs["json"].read_text())
    (clip,) = document["clips"]
    assert (clip["name"], clip["resampled"], clip["fps"]) == ("arm", True, 25.0)
    assert np.allclose(clip["times"], frames, rtol=0, atol=1e-12)
    by = {(track["node"], track["path"]): np.array(track["values"]) for track in clip["tracks"]}
    assert sorted(by) == [("Arm", "rotation"), ("Hips", "rotation"), ("Hips", "translation")]
    assert same_rotation(by[("Arm", "rotation")], rotations[:, 1])
    assert np.allclose(by[("Hips", "translation")], positions, rtol=0, atol=1e-12)

    glb = quatanim_io.load(str(outputs["glb"]))
    tracks = {(track.target, track.path): track for clip in glb.clips for track in clip.tracks}
    for node, k in (("Hips", 0), ("Arm", 1)):
        track = tracks[(node, "rotation")]
        assert np.allclose(track.times, frames, rtol=0, atol=1e-6)  # float32 in the file
        assert same_rotation(track.values / np.linalg.norm(track.values, axis=1)[:, None], rotations[:, k],
                             atol=1e-6)
    assert np.allclose(tracks[("Hips", "translation")].values, positions, rtol=0, atol=1e-5)


def test_bvh_matrices_and_squad(run_cli, tmp_path):
    source = bvh_file(tmp_path)
    out = tmp_path / "m.npy"
    ok(run_cli(["resample", source, "--fps", "25", "--matrices", "-o", out]))
    frames = np.arange(11) * 0.04
    rotations, positions = bvh_expected(frames)
    matrices = np.load(out)
    assert matrices.shape == (frames.size, 2, 4, 4)
    assert np.allclose(matrices[:, 0, :3, 3], positions, rtol=0, atol=1e-12)
    expected = Rotation.from_quat(rotations.reshape(-1, 4), scalar_first=True).as_matrix().reshape(-1, 2, 3, 3)
    assert np.allclose(matrices[:, :, :3, :3], expected, rtol=0, atol=1e-12)
    squad = tmp_path / "squad.npy"
    ok(run_cli(["resample", source, "--fps", "25", "--method", "squad", "-o", squad]))
    values = np.load(squad)
    assert same_rotation(values[::5], rotations[::5])  # squad passes through the keys (every 5th frame)
