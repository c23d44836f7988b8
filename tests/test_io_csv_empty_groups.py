"""Keyframe CSVs with ``node`` where a node lacks a channel: its cells of that whole group are empty.

quatanim's own writer produces such files (glTF / BVH input where some nodes have translation
and others do not); they must read back. Expected keys here are written out by hand or parsed
from the file text with :mod:`csv` in the test, never taken from the reader under test.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from quatanim.errors import InputError
from quatanim.io import csv as csv_io
from quatanim.io.csv import parse as csv_parse

SAMPLES = Path(__file__).resolve().parent.parent / "samples"

H = 0.5 ** 0.5

HAND = """node,time,w,x,y,z,tx,ty,tz,sx,sy,sz
hip,0,1,0,0,0,0,1,0,,,
arm,0,0,1,0,0,,,,2,2,2
root,0,,,,,5,6,7,,,
hip,0.5,0,0,1,0,0,2,0,,,
arm,1,0,0,0,1,,,,3,3,3
hip,1,0,0,0,1,0,3,0,,,
root,2,,,,,8,9,10,,,
"""


def write(tmp_path, text, name="keys.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8", newline="")
    return str(path)


def tracks_by(asset):
    return {(t.target, t.path): t for t in asset.clips[0].tracks}


@pytest.mark.parametrize("chunk", [csv_parse.CHUNK_ROWS, 2])
def test_empty_groups_are_missing_channels(tmp_path, monkeypatch, chunk):
    monkeypatch.setattr(csv_parse, "CHUNK_ROWS", chunk)  # 2: filled and empty groups in different chunks
    tracks = tracks_by(csv_io.read(write(tmp_path, HAND)))
    assert sorted(tracks) == sorted([("hip", "rotation"), ("hip", "translation"), ("arm", "rotation"),
                                     ("arm", "scale"), ("root", "translation")])
    hip_r, hip_t = tracks["hip", "rotation"], tracks["hip", "translation"]
    np.testing.assert_array_equal(hip_r.times, [0, 0.5, 1])
    np.testing.assert_array_equal(hip_r.values, [[1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_array_equal(hip_t.times, [0, 0.5, 1])
    np.testing.assert_array_equal(hip_t.values, [[0, 1, 0], [0, 2, 0], [0, 3, 0]])
    np.testing.assert_array_equal(hip_r.meta["rows"], [2, 5, 7])
    np.testing.assert_array_equal(tracks["arm", "rotation"].values, [[0, 1, 0, 0], [0, 0, 0, 1]])
    np.testing.assert_array_equal(tracks["arm", "scale"].times, [0, 1])
    np.testing.assert_array_equal(tracks["arm", "scale"].values, [[2, 2, 2], [3, 3, 3]])
    root = tracks["root", "translation"]
    np.testing.assert_array_equal(root.times, [0, 2])
    np.testing.assert_array_equal(root.values, [[5, 6, 7], [8, 9, 10]])
    assert root.meta["lines"] == (4, 8)
    np.testing.assert_array_equal(root.meta["rows"], [4, 8])


def test_renormalised_keys_beside_rows_without_rotation(tmp_path):
    text = "node,time,w,x,y,z,tx,ty,tz\nroot,0,,,,,1,2,3\nhip,0,2,0,0,0,,,\n"
    with pytest.warns(Warning, match=r":3: 1 key with \|q\| off 1 .*largest 1, line 3"):
        tracks = tracks_by(csv_io.read(write(tmp_path, text)))
    np.testing.assert_array_equal(tracks["hip", "rotation"].values, [[1, 0, 0, 0]])
    np.testing.assert_array_equal(tracks["hip", "rotation"].meta["norms"], [2])


@pytest.mark.parametrize("text, message", [
    ("node,time,w,x,y,z,tx,ty,tz\na,0,1,0,0,0,1,2,3\nb,0,1,0,0,0,,5,\n",
     r"keys\.csv:3: column 'tx' is empty but 'ty' is not; expected all of tx,ty,tz or none"),
    ("node,time,w,x,y,z,tx,ty,tz\na,0,1,0,0,0,1,2,3\nb,0,1,0,0,0,,,\nb,1,1,0,0,0,1,2,\n",
     r"keys\.csv:4: column 'tz' is empty but 'tx' is not; expected all of tx,ty,tz or none"),
    ("node,time,W,X,Y,Z\na,0,1,0,0,0\nb,0,1,0,,0\n",
     r"keys\.csv:3: column 'Y' is empty but 'W' is not; expected all of W,X,Y,Z or none"),
    ("node,time,w,x,y,z,sx,sy,sz\na,0,1,0,0,0,1,1,1\na,1,1,0,0,0,,,1\n",
     r"keys\.csv:3: column 'sx' is empty but 'sz' is not; expected all of sx,sy,sz or none"),
])
def test_partly_empty_group_is_an_error(tmp_path, text, message):
    with pytest.raises(InputError, match=message):
        csv_io.read(write(tmp_path, text))


@pytest.mark.parametrize("text, line, groups", [
    ("node,time,w,x,y,z,tx,ty,tz\na,0,1,0,0,0,1,2,3\nb,0,,,,,,,\n", 3, "w,x,y,z or all of tx,ty,tz"),
    ("node,time,w,x,y,z\na,0,1,0,0,0\na,1, , ,,\n", 3, "w,x,y,z"),
])
def test_row_without_any_value_is_an_error(tmp_path, text, line, groups):
    with pytest.raises(InputError, match=rf"keys\.csv:{line}: row has no values \(all its value cells are empty\); "
                                         rf"expected all of {groups}$"):
        csv_io.read(write(tmp_path, text))


@pytest.mark.parametrize("text, message", [
    # Without a node column the file is one node: an empty cell is a missing number, as before.
    ("time,w,x,y,z,tx,ty,tz\n0,1,0,0,0,,,\n", r"keys\.csv:2: column 'tx' is empty; expected a decimal number"),
    # Empty time or node cells are never allowed; literal nan stays not finite.
    ("node,time,w,x,y,z\na,,1,0,0,0\n", r"keys\.csv:2: column 'time' is empty; expected a decimal number"),
    ("node,time,w,x,y,z,tx,ty,tz\na,0,1,0,0,0,nan,,\n", r"keys\.csv:2: column 'tx' is not finite \('nan'\)"),
    ("node,time,w,x,y,z,tx,ty,tz\na,0,1,0,0,0,,,\na,1,1,0,0,0,1,abc,\n",
     r"keys\.csv:3: column 'ty' is not a number \('abc'\); expected a decimal number"),
])
def test_other_empty_cells_keep_their_errors(tmp_path, text, message):
    with pytest.raises(InputError, match=message):
        csv_io.read(write(tmp_path, text))


def test_convert_tables_still_refuse_empty_cells(tmp_path):
    with pytest.raises(InputError, match=r"keys\.csv:3: column 'w' is empty; expected a decimal number"):
        csv_io.read_quats(write(tmp_path, "node,w,x,y,z\na,1,0,0,0\nb,,,,\n"))


def written_keys(path):
    """Per node, the (time, w, x, y, z) rows of the file whose w cell is filled, parsed with csv."""
    keys = {}
    with open(path, newline="", encoding="utf-8") as stream:
        for row in csv.DictReader(stream):
            if row["w"] != "":
                keys.setdefault(row["node"], []).append([float(row[c]) for c in ("time", "w", "x", "y", "z")])
    return {node: np.array(rows) for node, rows in keys.items()}


def test_reduce_output_of_a_bvh_reads_back(tmp_path, run_cli):
    x, y = tmp_path / "x.csv", tmp_path / "y.csv"
    result = run_cli(["reduce", SAMPLES / "walk.bvh", "--tolerance", "0.5deg", "-o", x])
    assert result.status == 0, result.stderr
    assert ",,," in x.read_text()  # the case at hand: nodes without translation have empty cells

    result = run_cli(["inspect", x])
    assert result.status == 0, result.stderr
    out = result.stdout.decode() if isinstance(result.stdout, bytes) else result.stdout
    assert "Spine" in out and "translation" in out

    tracks = tracks_by(csv_io.read(str(x)))
    keys = written_keys(x)
    assert len(keys) == 7  # Hips, Spine, Head and two joints per leg
    for node, rows in keys.items():
        track = tracks[node, "rotation"]
        np.testing.assert_array_equal(track.times, rows[:, 0])
        np.testing.assert_allclose(track.values, rows[:, 1:], rtol=0, atol=1e-15)
    assert ("Hips", "translation") in tracks
    assert [node for node, path in tracks if path == "translation"] == ["Hips"]

    result = run_cli(["resample", x, "--fps", "30", "-o", y])
    assert result.status == 0, result.stderr
    again = tracks_by(csv_io.read(str(y)))
    assert sorted(again) == sorted(tracks)
    for node, rows in keys.items():  # both start at a key at t=0 and end at the last key
        resampled = again[node, "rotation"]
        np.testing.assert_allclose(resampled.values[0], rows[0, 1:], atol=1e-12)
        assert resampled.times[0] == rows[0, 0]
