"""Tests of quatanim.io.table: the rotation tracks of a keyframe file as a ``convert`` table."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from quatanim import io
from quatanim.convert import from_euler, to_euler
from quatanim.errors import GimbalLockWarning, InputError
from quatanim.io import csv as csv_io
from quatanim.io.table import read_rotations, rotation_table
from quatanim.track import Asset, Clip, Track

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def unit(q):
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def test_rows_by_clip_then_time_then_track():
    a = Track("a", "rotation", [0.0, 2.0], [[1, 0, 0, 0], [0, 1, 0, 0]], where="animations[0].channels[0]")
    b = Track("b", "rotation", [1.0, 2.0, 3.0], [[0, 0, 1, 0], [0, 0, 0, 1], [1, 0, 0, 0]],
              where="animations[0].channels[2]")
    moved = Track("a", "translation", [0.5], [[1, 2, 3]], where="animations[0].channels[1]")
    c = Track("a", "rotation", [0.0], [[0, 0, 0, 2]], where="animations[1].channels[0]")  # not unit in the file
    asset = Asset([Clip("first", [a, moved, b]), Clip("second", [c])], "x.glb", "glb")
    table = rotation_table(asset)
    columns = dict(table.passthrough)
    assert [name for name, _ in table.passthrough] == ["animation", "node", "time"]
    assert columns["animation"] == ["first"] * 5 + ["second"]
    assert columns["node"] == ["a", "b", "a", "b", "b", "a"]
    assert columns["time"].tolist() == [0.0, 1.0, 2.0, 2.0, 3.0, 0.0]
    assert np.array_equal(table.values, [[1, 0, 0, 0], [0, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 1],
                                         [1, 0, 0, 0], [0, 0, 0, 1]])
    assert table.translation is None and table.scale is None
    assert table.lines is None
    assert table.location(3) == "x.glb: animations[0].channels[2] key 1"
    assert table.location(5) == "x.glb: animations[1].channels[0] key 0"
    assert table.listing([0, 2]) == "animations[0].channels[0] key 0, animations[0].channels[0] key 1"


def test_one_clip_has_no_animation_column_and_no_rotation_is_an_error():
    track = Track("hip", "rotation", [0.0], [[1, 0, 0, 0]])
    assert [name for name, _ in rotation_table(Asset([Clip("walk", [track])], "w.bvh", "bvh")).passthrough] == [
        "node", "time"]
    only_moves = Asset([Clip("walk", [Track("hip", "translation", [0.0], [[0, 0, 0]])])], "w.glb", "glb")
    with pytest.raises(InputError, match=r"^w\.glb: has no rotation tracks; expected at least one"):
        rotation_table(only_moves)


def test_bvh_rows_are_located_by_file_line_and_warnings_name_them(tmp_path):
    # ZXY with the middle (X) angle at 90 degrees on the second frame: gimbal lock.
    text = ("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
            "  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 3\nFrame Time: 0.5\n"
            "10 20 30\n10 90 30\n10 20 30\n")
    path = tmp_path / "lock.bvh"
    path.write_text(text)
    table = read_rotations(str(path))
    assert table.lines.tolist() == [14, 15, 16]
    assert dict(table.passthrough)["time"].tolist() == [0.0, 0.5, 1.0]
    with pytest.warns(GimbalLockWarning) as record:
        csv_io.apply(table, to_euler, table.values, order="ZXY", degrees=True, continuous=True, per_node=True)
    assert str(record[0].message).startswith(f"{path}: gimbal lock for order 'ZXY': 1 row (line 15) is within")


def gimbal_warning(middle_angles) -> str:
    """The gimbal-lock warning of quat-to-euler (order ZXY) for glTF keys with these middle angles."""
    angles = np.column_stack([np.full(len(middle_angles), 10.0), middle_angles, np.full(len(middle_angles), 30.0)])
    track = Track("top", "rotation", np.arange(float(len(angles))), from_euler(angles, "ZXY", degrees=True),
                  where="animations[0].channels[3]")
    table = rotation_table(Asset([Clip("spin", [track])], "spin.gltf", "gltf"))
    with pytest.warns(GimbalLockWarning) as record:
        csv_io.apply(table, to_euler, table.values, order="ZXY", degrees=True, per_node=True)
    return str(record[0].message)


def test_gltf_warning_names_the_track_and_key():
    assert gimbal_warning([20.0, 90.0]).startswith(
        "spin.gltf: gimbal lock for order 'ZXY': 1 row (animations[0].channels[3] key 1) is within")
    places = ", ".join(f"animations[0].channels[3] key {k}" for k in range(5))
    assert f"7 rows ({places}, ... (7 in all)) are within" in gimbal_warning([90.0] * 7)


@pytest.mark.parametrize("sample", ["walk.bvh", "multi_animation.glb", "quantized.gltf", "rig.glb"])
def test_samples_hold_every_rotation_key_once(sample):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        asset = io.load(str(SAMPLES / sample))
        table = read_rotations(str(SAMPLES / sample))
    tracks = [(clip.name, track) for clip in asset.clips for track in clip.tracks if track.path == "rotation"]
    assert len(table) == sum(track.times.size for _, track in tracks)
    assert np.allclose(np.linalg.norm(table.values, axis=1), 1.0, rtol=0, atol=1e-15)
    columns = dict(table.passthrough)
    for number, (clip_name, track) in enumerate(tracks):
        mine = table.nodes == number
        assert set(np.array(columns["node"], dtype=object)[mine]) == {track.target}
        if "animation" in columns:
            assert set(np.array(columns["animation"], dtype=object)[mine]) == {clip_name}
        assert np.array_equal(columns["time"][mine], track.times)
        assert np.allclose(table.values[mine], unit(track.values), rtol=0, atol=1e-15)
    assert ("animation" in columns) == (len(asset.clips) > 1)
    assert (table.lines is not None) == sample.endswith(".bvh")


def test_csv_paths_still_read_as_tables(tmp_path):
    path = tmp_path / "q.txt"
    path.write_text("node,time,w,x,y,z\nhip,0,1,0,0,0\n")
    table = read_rotations(str(path))
    assert [name for name, _ in table.passthrough] == ["node", "time"]
    assert dict(table.passthrough)["time"] == ["0"]  # table cells pass through as written


@pytest.mark.parametrize("reader", [csv_io.read_euler, csv_io.read_matrices, csv_io.read_quats])
def test_table_readers_refuse_keyframe_files(reader):
    path = str(SAMPLES / "walk.bvh")
    with pytest.raises(InputError, match=rf"^{path}: a BVH file \(by its suffix\) holds keyframes, not a table; "
                                         r"expected a CSV table of .* in a \.csv file or '-'"):
        reader(path)
