"""BVH frame times as capture tools write them (issue 21), against the test's own forward kinematics.

``Frame Time: 0.0333333`` is 1/30 rounded to the 7 decimals written, ``0.008333`` is 1/120 to 6,
``0.0417`` is 1/24 to 4 (1/24 = 0.041666…): by the rule, frame ``i`` is then at ``i / N``
exactly. ``0.0334`` is no ``1/N`` to 4 decimals: frame ``i`` is at ``i * 0.0334``.

Each case writes a BVH file (as the format is described: ``HIERARCHY`` with ``OFFSET`` and
``CHANNELS``, ``MOTION`` with one row per frame), resamples it at its rate with the CLI to CSV,
and composes the joints' world positions twice in float64 with its own forward kinematics:
from the file's channels (rotations as the product of the axis rotations in the order the
channels are listed, position channels replacing the joint's ``OFFSET``) and from the resampled
local quaternions and translations. With the rule, output frame ``k`` puts every joint where
frame ``k`` of the file does.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from quatanim.io import load
from quatanim.io.bvh import frame_rate

#: (name, parent, offset, channels): Spine and LeftLeg list their rotations in other orders.
JOINTS = [
    ("Hips", None, (0.0, 90.0, 0.0), "Zrotation Xrotation Yrotation"),
    ("Spine", "Hips", (0.0, 10.0, 0.0), "Zrotation Yrotation Xrotation"),
    ("Head", "Spine", (0.0, 15.0, 1.0), "Xrotation Yrotation Zrotation"),
    ("LeftLeg", "Hips", (5.0, -2.0, 0.0), "Yrotation Xrotation Zrotation"),
]
POSITIONS = "Xposition Yposition Zposition"


def motion(frames: int, every_joint: bool) -> dict[str, np.ndarray]:
    """Per joint, the channel values of each frame (positions first when the joint has them)."""
    phase = np.arange(frames) * (2 * np.pi / 47.0)
    values = {}
    for number, (name, parent, offset, _) in enumerate(JOINTS):
        angles = np.stack([40.0 * np.sin(phase * (1 + 0.3 * axis) + number + axis) for axis in range(3)], axis=-1)
        if parent is None or every_joint:
            wiggle = np.stack([3.0 * np.sin(phase + axis + number) for axis in range(3)], axis=-1)
            values[name] = np.concatenate([np.array(offset) + 7.0 + wiggle, angles], axis=-1)  # not the OFFSET
        else:
            values[name] = angles
    return values


def bvh_text(frames: int, frame_time: str, every_joint: bool = False) -> str:
    values = motion(frames, every_joint)
    lines = ["HIERARCHY"]

    def block(index: int, depth: int) -> None:
        name, parent, offset, channels = JOINTS[index]
        pad = "\t" * depth
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {offset[0]:.6f} {offset[1]:.6f} {offset[2]:.6f}")
        count = 6 if parent is None or every_joint else 3
        lines.append(f"{pad}\tCHANNELS {count} {POSITIONS + ' ' if count == 6 else ''}{channels}")
        children = [k for k, joint in enumerate(JOINTS) if joint[1] == name]
        for child in children:
            block(child, depth + 1)
        if not children:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET 0.000000 5.000000 0.000000",
                          f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    block(0, 0)
    order = []

    def walk(index):  # channel columns follow the hierarchy's depth-first order
        order.append(JOINTS[index][0])
        for child in [k for k, joint in enumerate(JOINTS) if joint[1] == JOINTS[index][0]]:
            walk(child)

    walk(0)
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {frame_time}"]
    table = np.concatenate([values[name] for name in order], axis=-1)
    lines += [" ".join(f"{v:.4f}" for v in row) for row in table]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------ forward kinematics

def axis_matrix(axis: str, degrees: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotation matrices about ``axis`` by ``degrees`` (right-handed, active)."""
    a = np.radians(degrees)
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    rows = {"x": [[one, zero, zero], [zero, c, -s], [zero, s, c]],
            "y": [[c, zero, s], [zero, one, zero], [-s, zero, c]],
            "z": [[c, -s, zero], [s, c, zero], [zero, zero, one]]}[axis]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def quat_matrix(q: np.ndarray) -> np.ndarray:
    """(n, 3, 3) matrices of unit quaternions (w, x, y, z) (the textbook formula)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    rows = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def world_positions(local: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict[str, np.ndarray]:
    """Joint positions (n, 3) from local (rotation (n, 3, 3), translation (n, 3)), parents first."""
    world = {}
    for name, parent, _, _ in JOINTS:
        rotation, translation = local[name]
        if parent is None:
            world[name] = (rotation, translation)
        else:
            parent_rotation, parent_position = world[parent]
            world[name] = (parent_rotation @ rotation, parent_position + np.einsum("nij,nj->ni", parent_rotation,
                                                                                     translation))
    return {name: position for name, (_, position) in world.items()}


def file_positions(frames: int, every_joint: bool) -> dict[str, np.ndarray]:
    values = motion(frames, every_joint)
    local = {}
    for name, parent, offset, channels in JOINTS:
        row = np.array([[float(f"{v:.4f}") for v in frame] for frame in values[name]])  # as written
        has_position = row.shape[1] == 6
        angles = row[:, 3:] if has_position else row
        rotation = np.broadcast_to(np.eye(3), (frames, 3, 3))
        for slot, channel in enumerate(channels.split()):  # M = R(first) R(second) R(third)
            rotation = rotation @ axis_matrix(channel[0].lower(), angles[:, slot])
        translation = row[:, :3] if has_position else np.broadcast_to(np.array(offset), (frames, 3))
        local[name] = (rotation, translation)
    return world_positions(local)


def output_positions(path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    rows = list(csv.DictReader(open(path)))
    by_node: dict[str, list[dict]] = {}
    for row in rows:
        by_node.setdefault(row["node"], []).append(row)
    times = np.array([float(row["time"]) for row in by_node["Hips"]])
    local = {}
    for name, _, offset, _ in JOINTS:
        mine = by_node[name]
        quats = np.array([[float(row[c]) for c in "wxyz"] for row in mine])
        if mine[0]["tx"]:
            translation = np.array([[float(row[c]) for c in ("tx", "ty", "tz")] for row in mine])
        else:
            translation = np.broadcast_to(np.array(offset), (len(mine), 3))
        local[name] = (quat_matrix(quats), translation)
    return times, world_positions(local)


CASES = [  # (Frame Time as written, rate to resample at, frame i's time)
    ("0.0333333", 30.0, lambda i: i / 30),
    ("0.008333", 120.0, lambda i: i / 120),
    ("0.0417", 24.0, lambda i: i / 24),  # 1/24 to 4 decimals: the rule applies
    ("0.0334", 1 / 0.0334, lambda i: i * 0.0334),  # no 1/N is 0.0334 to 4 decimals
]


@pytest.mark.parametrize("every_joint", [False, True], ids=["root-positions", "positions-on-every-joint"])
@pytest.mark.parametrize("frame_time, fps, placed", CASES, ids=[case[0] for case in CASES])
def test_resample_at_the_file_rate_puts_every_joint_where_the_file_does(tmp_path, run_cli, frame_time, fps, placed,
                                                                        every_joint):
    frames = 361  # 12 s at 30 fps: long enough for i * 0.0333333 to drift 1.2e-5 s off the grid
    path = tmp_path / "take.bvh"
    path.write_text(bvh_text(frames, frame_time, every_joint))
    asset = load(str(path))
    expected_times = np.array([placed(i) for i in range(frames)])
    for track in asset.clips[0].tracks:
        np.testing.assert_array_equal(track.times, expected_times)
    out = tmp_path / "frames.csv"
    result = run_cli(["resample", str(path), "--fps", repr(fps), "-o", str(out)])
    assert result.status == 0, result.stderr
    times, resampled = output_positions(out)
    assert times.size == frames  # no frame appended beside the grid's last
    np.testing.assert_allclose(times, expected_times, atol=1e-12, rtol=0)
    original = file_positions(frames, every_joint)
    for name, *_ in JOINTS:
        np.testing.assert_allclose(resampled[name], original[name], atol=1e-9, rtol=0, err_msg=name)


def test_without_the_rule_the_grid_would_drift(tmp_path):
    """What the rule fixes: i * 0.0333333 is 1.2e-5 s off frame i / 30 by the end of this clip."""
    frames = 361
    path = tmp_path / "take.bvh"
    path.write_text(bvh_text(frames, "0.0333333"))
    (times,) = {tuple(track.times) for track in load(str(path)).clips[0].tracks}
    assert np.array_equal(times, np.arange(frames) / 30)
    drift = np.abs(np.arange(frames) * 0.0333333 - np.arange(frames) / 30)
    assert drift[-1] > 1e-5  # 360 frames x 3.3e-8 s: what i * Frame Time would have been off by


def test_position_channels_replace_the_offset(tmp_path):
    path = tmp_path / "take.bvh"
    frames = 5
    path.write_text(bvh_text(frames, "0.0333333", every_joint=True))
    values = motion(frames, every_joint=True)
    tracks = {(t.target, t.path): t for t in load(str(path)).clips[0].tracks}
    for name, _, offset, _ in JOINTS:
        written = np.array([[float(f"{v:.4f}") for v in row[:3]] for row in values[name]])
        np.testing.assert_array_equal(tracks[name, "translation"].values, written)
        assert not np.allclose(written, np.array(offset) + written)  # replaced, not added


@pytest.mark.parametrize("frame_time, rate, where", [
    ("0.0333333", 30, "i/30"), ("0.008333", 120, "i/120"), ("0.0417", 24, "i/24"), ("0.0334", 1 / 0.0334, "i*0.0334"),
])
def test_inspect_shows_the_rate_used(tmp_path, run_cli, frame_time, rate, where):
    path = tmp_path / "take.bvh"
    path.write_text(bvh_text(4, frame_time))
    result = run_cli(["inspect", str(path)])
    assert result.status == 0, result.stderr
    assert f"  frame time: {frame_time}, frame rate: {rate:g}, frame times: {where}\n" in result.stdout.decode()
    info = json.loads(run_cli(["inspect", str(path), "--json"]).stdout)["animations"][0]["info"]
    assert info == {"frame_time": frame_time, "frame_rate": float(rate), "frame_times": where}


@pytest.mark.parametrize("text, expected", [
    ("0.0333333", 30), ("0.033333", 30), ("0.0333", 30), ("0.03333333333333333", 30), ("3.33333e-2", 30),
    ("0.008333", 120), ("0.0083333", 120), ("0.016667", 60), ("0.0416667", 24), ("0.0417", 24), ("0.04167", 24),
    ("0.04", 25), ("0.1", 10), ("1", 1), ("0.011111", 90), ("0.0334", None), ("0.0335", None), ("0.03334", None),
    ("0.0083", 120),
])
def test_frame_rate_rule_by_hand(text, expected):
    """Worked by hand: 1/30 = 0.03333…, 1/24 = 0.041666… (0.0417 to 4 decimals, 0.04167 to 5), 1/120 =
    0.008333…; 0.0334 is between 1/30 (0.0333) and 1/29 (0.0345) to 4 decimals, so no N; 0.0083 is both 1/120
    (0.0083333) and 1/121 (0.0082645) to 4 decimals, and 1/120 is the nearer."""
    assert frame_rate(text) == expected
