"""OptiTrack Motive CSV exports (issue 21), written here from Motive's public description of the format.

The export is laid out as OptiTrack documents it and as real exports look: a metadata line
(``Format Version,1.23,Take Name,…,Capture Frame Rate,…,Export Frame Rate,…,Rotation Type,…,
Length Units,…``), a blank line, the rows ``,Type,…``, ``,Name,…``, ``,ID,…``, the component
row ``,,Rotation,…,Position,…,Mean Marker Error,…`` and the axis row
``Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,…``; one group of columns per rigid body (rotation X, Y,
Z, W, position X, Y, Z, mean marker error), then rigid body markers, bone markers and markers
(positions), with numbers written to 6 decimals and empty cells where a body was occluded.

The rotations are scipy's; expected values are computed with scipy (``Rotation.from_quat`` of
the numbers as written, ``Rotation.from_euler`` for the Euler variants, ``Slerp`` across gaps)
and numpy (``interp`` for positions).
"""

from __future__ import annotations

import csv
import io
import json
import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from quatanim.errors import IgnoredDataWarning, InputError
from quatanim.io import load

FRAMES = 24
RATE = 120.0
TIMES_WRITTEN = [f"{k / RATE:.6f}" for k in range(FRAMES)]
TIMES = np.arange(FRAMES) / RATE  # the times written are these to 6 decimals: the keys are on the 120 fps grid

#: Frames where each body was occluded: Wand in the middle, Head at both ends.
OCCLUDED = {"Wand": [8, 9, 10, 11], "Head": [0, 1, 22, 23]}


def smooth_rotations(seed: int) -> Rotation:
    """A slowly turning body: keys close enough for slerp between neighbours to be meaningful."""
    rng = np.random.default_rng(seed)
    start = Rotation.random(random_state=seed)
    rates = rng.normal(size=3) * 2.0  # rad/s
    return Rotation.from_rotvec(np.outer(np.arange(FRAMES) / RATE, rates)) * start


def body(name, ident, seed, rotation_type="Quaternion"):
    rotations = smooth_rotations(seed)
    rng = np.random.default_rng(seed + 100)
    positions = np.cumsum(rng.normal(scale=0.01, size=(FRAMES, 3)), axis=0) + rng.normal(size=3)
    if rotation_type == "Quaternion":
        values = rotations.as_quat()  # x, y, z, w: Motive's order
    else:  # angles about X, Y, Z (degrees), composed in rotation_type's order
        in_order = rotations.as_euler(rotation_type, degrees=True)
        values = np.empty((FRAMES, 3))
        for slot, axis in enumerate(rotation_type):
            values[:, "XYZ".index(axis)] = in_order[:, slot]
    return {"name": name, "id": ident, "rotation": values, "position": positions}


def cell(value) -> str:
    return "" if np.isnan(value) else f"{value:.6f}"


def motive_export(bodies, *, rotation_type="Quaternion", export_rate="120.000000", times=None, markers=True,
                  units="Meters", occluded=OCCLUDED) -> str:
    """The text of a Motive CSV export (format version 1.23) of ``bodies``."""
    times = TIMES_WRITTEN if times is None else times
    meta = ["Format Version", "1.23", "Take Name", "Take 2024-03-05 02.15.30 PM", "Take Notes", "",
            "Capture Frame Rate", "120.000000", "Export Frame Rate", export_rate, "Capture Start Time",
            "2024-03-05 02.15.30.123 PM", "Capture Start Frame", "51234", "Total Frames in Take", str(len(times)),
            "Total Exported Frames", str(len(times)), "Rotation Type", rotation_type, "Length Units", units,
            "Coordinate Space", "Global"]
    types, names, ids, components, axes = ["", "Type"], ["", "Name"], ["", "ID"], ["", ""], ["Frame", "Time (Seconds)"]
    columns = []  # per data column: (body index, kind, axis) or None for a column of other data
    rotation_axes = "XYZW" if rotation_type == "Quaternion" else "XYZ"
    for index, item in enumerate(bodies):
        for component, letters in (("Rotation", rotation_axes), ("Position", "XYZ"), ("Mean Marker Error", "")):
            for axis in letters or [""]:
                types.append("Rigid Body")
                names.append(item["name"])
                ids.append(item["id"])
                components.append(component)
                axes.append(axis)
                columns.append((index, component, axis))
    if markers:
        extra = [("Rigid Body Marker", "Wand:Marker1", "Position", "XYZ"),
                 ("Rigid Body Marker", "Wand:Marker1", "Marker Quality", ""),
                 ("Bone Marker", "Skeleton:LFHD", "Position", "XYZ"),
                 ("Marker", "Wand:Marker1", "Position", "XYZ"), ("Marker", "Unlabeled 1000", "Position", "XYZ")]
        for kind, name, component, letters in extra:
            for axis in letters or [""]:
                types.append(kind)
                names.append(name)
                ids.append('"' + "9E207518D8A311E969D7AB6B1FACE49B"[: 8 + len(name)] + '"')
                components.append(component)
                axes.append(axis)
                columns.append(None)
    lines = [",".join(meta), "", ",".join(types), ",".join(names), ",".join(ids), ",".join(components),
             ",".join(axes)]
    for frame, time in enumerate(times):
        row = [str(frame), time]
        for column in columns:
            if column is None:
                row.append("" if frame % 7 == 3 else f"{0.5 + 0.001 * frame:.6f}")
                continue
            index, component, axis = column
            item = bodies[index]
            if frame in occluded.get(item["name"], ()):
                row.append("")
            elif component == "Rotation":
                row.append(cell(item["rotation"][frame, rotation_axes.index(axis)]))
            elif component == "Position":
                row.append(cell(item["position"][frame, "XYZ".index(axis)]))
            else:
                row.append("0.000120")
        lines.append(",".join(row))
    return "\r\n".join(lines) + "\r\n"  # Motive writes Windows line ends


#: The written (rounded) numbers parsed back: what a reader of the file has.
def written(values):
    return np.array([[float(f"{v:.6f}") for v in row] for row in values])


BODIES = [body("Wand", "1", 1), body("Head", "2", 2)]
SKIPPED = "skipping 13 columns (Rigid Body Marker: 4, Bone Marker: 3, Marker: 6)"  # Mean Marker Error: quietly


@pytest.fixture
def take(tmp_path):
    path = tmp_path / "take.csv"
    path.write_bytes(motive_export(BODIES).encode("utf-8"))
    return str(path)


def kept(name):
    return np.array([k for k in range(FRAMES) if k not in OCCLUDED[name]])


def test_two_rigid_bodies_become_nodes_with_missing_keys_where_occluded(take):
    with pytest.warns(IgnoredDataWarning) as caught:
        asset = load(take)
    assert [str(w.message) for w in caught] == [
        f"{take}:7: {SKIPPED}; quatanim reads the Rotation and Position of rigid bodies"]
    assert asset.format == "motive"
    tracks = {(t.target, t.path): t for t in asset.clips[0].tracks}
    assert list(tracks) == [("Wand", "rotation"), ("Wand", "translation"), ("Head", "rotation"),
                            ("Head", "translation")]
    for item in BODIES:
        rows = kept(item["name"])
        rotation, translation = tracks[item["name"], "rotation"], tracks[item["name"], "translation"]
        np.testing.assert_array_equal(rotation.times, TIMES[rows])
        np.testing.assert_array_equal(translation.times, TIMES[rows])
        expected = Rotation.from_quat(written(item["rotation"][rows])).as_quat()[:, [3, 0, 1, 2]]
        np.testing.assert_allclose(rotation.values, expected, atol=1e-15, rtol=0)
        np.testing.assert_array_equal(translation.values, written(item["position"][rows]))
        assert list(rotation.meta["rows"]) == [8 + k for k in rows]  # the file line of each key
    assert asset.source.length_units == "Meters"
    assert asset.clips[0].meta["info"]["length_units"] == "Meters"
    assert asset.source.metadata["Take Name"] == "Take 2024-03-05 02.15.30 PM"


def test_resample_interpolates_across_gaps_and_holds_at_the_ends(take, tmp_path, run_cli):
    out = tmp_path / "frames.csv"
    result = run_cli(["resample", take, "--fps", "120", "--format", "csv", "-o", str(out)])
    assert result.status == 0, result.stderr
    assert result.stderr_lines == [f"Warning: {take}:7: {SKIPPED}; quatanim reads the Rotation and Position of "
                                   "rigid bodies"]
    rows = list(csv.reader(open(out)))
    assert rows[0] == ["node", "time", "w", "x", "y", "z", "tx", "ty", "tz"]
    by_node = {}
    for row in rows[1:]:
        by_node.setdefault(row[0], []).append([float(v) for v in row[1:]])
    assert list(by_node) == ["Wand", "Head"]
    for item in BODIES:
        frames = np.array(by_node[item["name"]])
        grid = frames[:, 0]
        np.testing.assert_allclose(grid, np.arange(FRAMES) / RATE, atol=1e-12, rtol=0)
        keep = kept(item["name"])
        keys = Rotation.from_quat(written(item["rotation"][keep]))
        inside = (grid >= TIMES[keep[0]]) & (grid <= TIMES[keep[-1]])
        expected = np.empty((grid.size, 4))
        expected[inside] = Slerp(TIMES[keep], keys)(grid[inside]).as_quat()[:, [3, 0, 1, 2]]
        expected[grid < TIMES[keep[0]]] = keys[0].as_quat()[[3, 0, 1, 2]]  # held, as glTF clamps
        expected[grid > TIMES[keep[-1]]] = keys[-1].as_quat()[[3, 0, 1, 2]]
        dots = np.abs(np.einsum("ij,ij->i", frames[:, 1:5], expected))
        np.testing.assert_allclose(dots, 1.0, atol=1e-12, rtol=0)
        positions = written(item["position"][keep])
        for axis in range(3):
            np.testing.assert_allclose(frames[:, 5 + axis], np.interp(grid, TIMES[keep], positions[:, axis]),
                                       atol=1e-12, rtol=0)
    # Wand's gap (frames 8-11) is interpolated, not zero, not repeated
    wand = np.array(by_node["Wand"])
    assert not np.allclose(wand[9, 1:5], wand[7, 1:5]) and not np.allclose(wand[9, 1:5], wand[12, 1:5])


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_euler_rotation_types_are_converted_with_the_stated_order(tmp_path, order):
    bodies = [body("Wand", "1", 3, order), body("Head", "2", 4, order)]
    path = tmp_path / "euler.csv"
    path.write_text(motive_export(bodies, rotation_type=order, markers=False))
    tracks = {(t.target, t.path): t for t in load(str(path)).clips[0].tracks}
    for item in bodies:
        rows = kept(item["name"])
        angles = written(item["rotation"][rows])  # X, Y, Z columns as written
        in_order = np.stack([angles[:, "XYZ".index(axis)] for axis in order], axis=-1)
        expected = Rotation.from_euler(order, in_order, degrees=True).as_quat()[:, [3, 0, 1, 2]]
        got = tracks[item["name"], "rotation"].values
        np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", got, expected)), 1.0, atol=1e-12, rtol=0)
        assert np.all(np.einsum("ij,ij->i", got[1:], got[:-1]) > 0)  # one hemisphere along the frames
        # and it is the rotation scipy's intrinsic sequence gives, not the extrinsic one
        extrinsic = Rotation.from_euler(order.lower(), in_order, degrees=True).as_quat()[:, [3, 0, 1, 2]]
        assert not np.allclose(np.abs(np.einsum("ij,ij->i", got, extrinsic)), 1.0, atol=1e-6)


def test_export_frame_rate_disagreeing_with_the_time_column_warns(tmp_path):
    path = tmp_path / "half.csv"
    path.write_text(motive_export(BODIES, times=[f"{k / 60:.6f}" for k in range(FRAMES)], markers=False))
    with pytest.warns(IgnoredDataWarning) as caught:
        asset = load(str(path))
    messages = [str(w.message) for w in caught]
    assert any(m.startswith(f"{path}:1: Export Frame Rate is 120.000000 but the time column advances at 60 frames "
                            "per second (line 9: frame 1 at 0.016667 s, 0.00833333 s at 120 fps); the times of the "
                            "time column are used") for m in messages), messages
    np.testing.assert_array_equal(asset.clips[0].tracks[0].times[:2], [0.0, 0.016667])


def test_agreeing_rates_do_not_warn(tmp_path):
    import warnings

    path = tmp_path / "quiet.csv"
    path.write_text(motive_export(BODIES, markers=False))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load(str(path))


def test_inspect_shows_length_units(take, run_cli):
    result = run_cli(["inspect", take, "-q"])
    assert result.status == 0, result.stderr
    table = result.stdout.decode()
    assert table.startswith(f"{take} (motive): 1 animation")
    assert "length units: Meters, rotation type: Quaternion, export frame rate: 120" in table
    summary = json.loads(run_cli(["inspect", take, "--json", "-q"]).stdout)
    assert summary["animations"][0]["info"]["length_units"] == "Meters"
    assert summary["animations"][0]["info"]["take_name"] == "Take 2024-03-05 02.15.30 PM"


def test_length_units_are_kept_in_json_output(take, tmp_path, run_cli):
    out = tmp_path / "frames.json"
    result = run_cli(["resample", take, "--fps", "60", "-q", "-o", str(out)])
    assert result.status == 0, result.stderr
    document = json.loads(out.read_text())
    assert document["clips"][0]["length_units"] == "Meters"


def test_recognised_by_first_line_forced_with_input_format_and_read_from_stdin(take, tmp_path, run_cli):
    text = open(take, "rb").read()
    other = tmp_path / "export.txt"
    other.write_bytes(text)
    expected = run_cli(["resample", take, "--fps", "30", "-q"]).stdout
    assert expected.startswith(b"node,time,w,x,y,z,tx,ty,tz\n")
    assert run_cli(["resample", str(other), "--fps", "30", "-q", "--input-format", "motive"]).stdout == expected
    assert run_cli(["resample", "-", "--fps", "30", "-q"], stdin=text).stdout == expected
    assert run_cli(["resample", "-", "--fps", "30", "-q", "--input-format", "motive"], stdin=text).stdout == expected
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + text)
    assert run_cli(["resample", str(bom), "--fps", "30", "-q"]).stdout == expected


def test_convert_quat_to_euler_reads_a_motive_export(take, run_cli):
    result = run_cli(["convert", "quat-to-euler", take, "--order", "YXZ", "--no-continuous", "-q"])
    assert result.status == 0, result.stderr
    rows = list(csv.reader(io.StringIO(result.stdout.decode())))
    assert rows[0] == ["node", "time", "angle1", "angle2", "angle3"]
    wand = np.array([[float(v) for v in row[2:]] for row in rows[1:] if row[0] == "Wand"])
    keep = kept("Wand")
    expected = Rotation.from_quat(written(BODIES[0]["rotation"][keep])).as_euler("YXZ", degrees=True)
    np.testing.assert_allclose(wand, expected, atol=1e-9)


def test_batch_of_motive_and_plain_csv(take, tmp_path, run_cli):
    source = tmp_path / "takes"
    source.mkdir()
    (source / "take.csv").write_bytes(open(take, "rb").read())
    (source / "plain.csv").write_text("t,qx,qy,qz,qw\n0,0,0,0,1\n1,0,0,1,0\n")
    out = tmp_path / "out"
    result = run_cli(["resample", str(source), "--fps", "10", "--out-dir", str(out), "--jobs", "2", "-q"])
    assert result.status == 0, result.stderr
    assert open(out / "take.csv").readline() == "node,time,w,x,y,z,tx,ty,tz\n"
    assert open(out / "plain.csv").readline() == "time,w,x,y,z\n"


def test_frame_rate_and_columns_are_not_for_motive(take, run_cli):
    result = run_cli(["inspect", take, "--frame-rate", "30"])
    assert result.status == 0
    assert (f"Warning: {take}: --frame-rate not used: the input is an OptiTrack Motive export; expected them for "
            "CSV keyframe files") in result.stderr_lines


# ------------------------------------------------------------------------------ refused exports


def replace_line(text: str, number: int, new: str) -> str:
    lines = text.split("\r\n")
    lines[number - 1] = new
    return "\r\n".join(lines)


def edit_cell(text: str, line: int, column: int, value: str) -> str:
    lines = text.split("\r\n")
    cells = lines[line - 1].split(",")
    cells[column] = value
    lines[line - 1] = ",".join(cells)
    return "\r\n".join(lines)


GOOD = motive_export(BODIES, markers=False)

REFUSED = [
    ("partly empty rotation", edit_cell(GOOD, 12, 5, ""),
     "12: rigid body 'Wand': Rotation W is empty but Rotation X is not; expected all of its Rotation cells or none "
     "(an occluded frame)"),
    ("text in a position", edit_cell(GOOD, 13, 7, "abc"),
     "13: column 'Wand Position Y' is not a number ('abc'); expected a decimal number"),
    ("time not increasing", edit_cell(GOOD, 14, 1, "0.001000"),
     "14: column 'Time (Seconds)' is not increasing (0.001 after 0.041667 on line 13); expected strictly "
     "increasing times"),
    ("empty time", edit_cell(GOOD, 9, 1, ""), "9: column 'Time (Seconds)' is empty; expected a decimal number"),
    ("short row", replace_line(GOOD, 10, "2,0.016667,0.1"),
     "10: row has 3 cells but the axis row has 18; expected one cell per column"),
    ("no axis row", "\r\n".join(GOOD.split("\r\n")[:6]) + "\r\n",
     "1: no axis row 'Frame,Time (Seconds),X,Y,Z,…' in the header; expected a Motive export with its header "
     "information (Type, Name, ID, components and axes rows)"),
    ("no Name row", "\r\n".join(line for n, line in enumerate(GOOD.split("\r\n"), start=1) if n != 4),
     "6: the header has no Name row; expected the rows Type, Name, ID and the components (Rotation, Position) "
     "above 'Frame,Time (Seconds),…'"),
    ("unknown rotation type", GOOD.replace("Rotation Type,Quaternion", "Rotation Type,Matrix"),
     "1: Rotation Type is 'Matrix'; expected Quaternion or an Euler order (XYZ, XZY, YXZ, YZX, ZXY, ZYX)"),
    ("quaternion without W", replace_line(GOOD, 7, GOOD.split("\r\n")[6].replace("Frame,Time (Seconds),X,Y,Z,W",
                                                                                  "Frame,Time (Seconds),X,Y,Z,Z")),
     "7: rigid body 'Wand' has two Rotation Z columns (columns 5 and 6); expected one per axis"),
    ("Euler type over quaternion columns", GOOD.replace("Rotation Type,Quaternion", "Rotation Type,XYZ"),
     "7: rigid body 'Wand' has Rotation columns W, X, Y, Z and Rotation Type is XYZ; expected Rotation X, Y, Z"),
    ("two bodies of one name", GOOD.replace(",Head,", ",Wand,"),
     "7: two rigid bodies are named 'Wand' (IDs 1 and 2); expected one name per rigid body (rename one in Motive)"),
    ("markers only", motive_export([], markers=True),
     "7: the export has no rigid body columns (it has Rigid Body Marker (4), Bone Marker (3), Marker (6)); "
     "expected Rigid Body Rotation and Position columns (export with Rigid Bodies on)"),
    ("always occluded", motive_export(BODIES, markers=False, occluded={"Wand": range(FRAMES), "Head": range(FRAMES)}),
     "7: no rigid body has a tracked frame (every Rotation and Position cell is empty); expected at least one frame "
     "with a rigid body's values"),
    ("zero quaternion", edit_cell(edit_cell(edit_cell(edit_cell(GOOD, 15, 2, "0"), 15, 3, "0"), 15, 4, "0"), 15, 5, "0"),
     "15: zero quaternion (w, x, y, z) = (0.0, 0.0, 0.0, 0.0); expected a non-zero quaternion (a rotation)"),
]


@pytest.mark.parametrize("label, text, message", REFUSED, ids=[case[0] for case in REFUSED])
@pytest.mark.parametrize("command", ["resample", "inspect", "convert"])
def test_refused_export_one_error_line_nothing_written(tmp_path, run_cli, label, text, message, command):
    (tmp_path / "take.csv").write_bytes(text.encode("utf-8"))
    argv = {"resample": ["resample", "take.csv", "--fps", "30", "-o", "out.glb"],
            "inspect": ["inspect", "take.csv", "--json"],
            "convert": ["convert", "quat-to-euler", "take.csv", "--order", "ZYX", "-o", "out.csv"]}[command]
    result = run_cli(argv, cwd=tmp_path)
    assert result.status == 1
    errors = [line for line in result.stderr_lines if line.startswith("Error:")]
    assert errors == [f"Error: take.csv:{message}"]
    assert all(line.startswith("Warning: ") for line in result.stderr_lines if line not in errors)
    assert sorted(os.listdir(tmp_path)) == ["take.csv"]
    assert result.stdout == b""


def test_a_motive_export_is_not_a_table(take, run_cli, tmp_path):
    result = run_cli(["convert", "euler-to-quat", take, "--order", "ZYX", "-o", str(tmp_path / "q.csv")])
    assert result.status == 1
    assert result.stderr_lines == [
        f"Error: {take}:1: the file is an OptiTrack Motive export (its first line is 'Format Version,…'); expected a "
        "table with one header row (Motive exports are read as keyframes: resample, inspect, convert quat-to-euler, "
        "--input-format motive)"]


def test_library_error_type(tmp_path):
    path = tmp_path / "take.csv"
    path.write_text("Format Version,1.23\n\nFrame,Time (Seconds)\n0,0\n")
    with pytest.raises(InputError, match=r":3: the header has no Type or Name or the component row"):
        load(str(path))
