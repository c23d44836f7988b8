"""Tests for quatanim.io.bvh: hand-written files with known rotations, errors with file:line, scale."""

from __future__ import annotations

import itertools
import os
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quatanim.errors import FormatError, InputError
from quatanim.io import bvh, load
from quatanim.quat import rotate

ATOL = 1e-12


def same_rotation(p, q, atol=1e-9):
    """q and -q are the same rotation: compare up to sign, per row."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    return np.all(np.minimum(np.abs(p - q).max(axis=-1), np.abs(p + q).max(axis=-1)) < atol)


def elementary(axis: str, degrees: float) -> np.ndarray:
    """The 3x3 rotation about one coordinate axis, written out by hand."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return {
        "X": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "Y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "Z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def to_wxyz(rotation: Rotation) -> np.ndarray:
    return np.roll(rotation.as_quat(), 1, axis=-1)


def write(tmp_path, text: str, name: str = "take.bvh") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


ONE_JOINT = """\
HIERARCHY
ROOT Hips
{{
  OFFSET 0 0 0
  CHANNELS {count} {channels}
  End Site
  {{
    OFFSET 0 1 0
  }}
}}
MOTION
Frames: {frames}
Frame Time: {frame_time}
{rows}
"""


def one_joint(channels: list[str], rows, frame_time=0.04) -> str:
    rows = np.atleast_2d(rows)
    return ONE_JOINT.format(
        count=len(channels), channels=" ".join(channels), frames=len(rows), frame_time=frame_time,
        rows="\n".join(" ".join(repr(float(v)) for v in row) for row in rows),
    )


def tracks_by(asset):
    return {(t.target, t.path): t for t in asset.clips[0].tracks}


# --------------------------------------------------------------------------- known rotations


def test_zrotation_90_is_cos45_sin45(tmp_path):
    path = write(tmp_path, one_joint(["Zrotation"], [[90.0]]))
    rotation = tracks_by(bvh.read(path))[("Hips", "rotation")]
    half = np.sqrt(0.5)
    assert same_rotation(rotation.values, [[half, 0.0, 0.0, half]], atol=ATOL)


def test_zrotation_then_xrotation_composes_in_file_order(tmp_path):
    # Zrotation 90 Xrotation 90: M = Rz(90) Rx(90); Rx takes +y to +z, Rz keeps +z. So +y -> +z.
    # The other composition, Rx(90) Rz(90), would take +y to -x.
    path = write(tmp_path, one_joint(["Zrotation", "Xrotation"], [[90.0, 90.0]]))
    q = tracks_by(bvh.read(path))[("Hips", "rotation")].values[0]
    np.testing.assert_allclose(rotate(q, [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0], atol=ATOL)


@pytest.mark.parametrize("axes", ["".join(p) for p in itertools.permutations("XYZ")])
def test_every_channel_permutation_matches_hand_composed_matrices(tmp_path, axes):
    rng = np.random.default_rng(8)
    angles = rng.uniform(-170.0, 170.0, size=(7, 3))
    path = write(tmp_path, one_joint([f"{a}rotation" for a in axes], angles))
    quats = tracks_by(bvh.read(path))[("Hips", "rotation")].values
    # Reference: product of the axis rotations in channel order, applied to column vectors.
    matrices = np.array([
        elementary(axes[0], a[0]) @ elementary(axes[1], a[1]) @ elementary(axes[2], a[2]) for a in angles
    ])
    assert same_rotation(quats, to_wxyz(Rotation.from_matrix(matrices)), atol=1e-10)
    # ... which is scipy's intrinsic sequence with the axes as listed.
    assert same_rotation(quats, to_wxyz(Rotation.from_euler(axes, angles, degrees=True)), atol=1e-10)
    assert bvh.read(path).source.rotation_orders == [axes]


def test_euler_angles_kept_in_meta_for_gimbal_checks(tmp_path):
    angles = [[10.0, 89.5, -20.0], [0.0, 0.0, 0.0]]
    path = write(tmp_path, one_joint(["Yrotation", "Xrotation", "Zrotation"], angles))
    meta = tracks_by(bvh.read(path))[("Hips", "rotation")].meta
    assert meta["euler_order"] == "YXZ"
    assert meta["euler_degrees"] is True
    np.testing.assert_array_equal(meta["euler"], angles)


# --------------------------------------------------------------------------- hierarchy and positions

SKELETON = """\
HIERARCHY
ROOT Hips
{
\tOFFSET 0.5 90 -1
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Left Up Leg
\t{
\t\tOFFSET 10 -2 0
\t\tCHANNELS 6 Zposition Xposition Yposition Xrotation Yrotation Zrotation
\t\tJOINT LeftLeg
\t\t{
\t\t\tOFFSET 0 -40 0
\t\t\tCHANNELS 1 Xrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 -42 3
\t\t\t}
\t\t}
\t}
\tJOINT Spine
\t{
\t\tOFFSET 0 12 0
\t\tCHANNELS 0
\t\tJOINT Head
\t\t{
\t\t\tOFFSET 0 30 0
\t\t\tCHANNELS 2 Yrotation Xrotation
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0083333
1 2 3 0 0 0   30 10 20 0 0 0   45   0 0
4 5 6 90 0 0  31 11 21 0 90 0  -45  90 90

7 8 9 0 0 90  32 12 22 0 0 0   0    0 0
"""


def test_hierarchy_names_parents_offsets_end_sites(tmp_path):
    asset = bvh.read(write(tmp_path, SKELETON, "walk.bvh"))
    skeleton = asset.source
    assert asset.format == "bvh"
    assert skeleton.names == ["Hips", "Left Up Leg", "LeftLeg", "Spine", "Head"]
    assert skeleton.parents == [-1, 0, 1, 0, 3]
    np.testing.assert_array_equal(skeleton.offsets, [[0.5, 90, -1], [10, -2, 0], [0, -40, 0], [0, 12, 0], [0, 30, 0]])
    assert list(skeleton.end_sites) == [2]
    np.testing.assert_array_equal(skeleton.end_sites[2], [0, -42, 3])
    assert skeleton.channels[3] == ()
    assert skeleton.frame_count == 3
    assert skeleton.frame_time == pytest.approx(0.0083333)


def test_clip_tracks_times_and_positions(tmp_path):
    path = write(tmp_path, SKELETON, "walk.bvh")
    asset = load(path)  # through the registry
    (clip,) = asset.clips
    assert clip.name == "walk"
    tracks = tracks_by(asset)
    assert [(t.target, t.path) for t in clip.tracks] == [
        ("Hips", "translation"), ("Hips", "rotation"),
        ("Left Up Leg", "translation"), ("Left Up Leg", "rotation"),
        ("LeftLeg", "rotation"), ("Head", "rotation"),
    ]  # Spine has no channels: no track
    for track in clip.tracks:
        # 0.0083333 is 1/120 to 7 decimals: frame i at i/120 exactly (issue 21)
        np.testing.assert_array_equal(track.times, np.arange(3) / 120)
        assert track.interpolation == "LINEAR"
        assert track.where == path
    np.testing.assert_array_equal(tracks[("Hips", "translation")].values, [[1, 2, 3], [4, 5, 6], [7, 8, 9]])
    # Zposition Xposition Yposition -> (x, y, z) = (10, 20, 30) for the first row.
    np.testing.assert_array_equal(tracks[("Left Up Leg", "translation")].values,
                                  [[10, 20, 30], [11, 21, 31], [12, 22, 32]])
    half = np.sqrt(0.5)
    assert same_rotation(tracks[("Hips", "rotation")].values,
                         [[1, 0, 0, 0], [half, 0, 0, half], [half, 0, half, 0]], atol=ATOL)
    assert same_rotation(tracks[("Left Up Leg", "rotation")].values[1], [half, 0, half, 0], atol=ATOL)
    c, s = np.cos(np.radians(22.5)), np.sin(np.radians(22.5))
    assert same_rotation(tracks[("LeftLeg", "rotation")].values, [[c, s, 0, 0], [c, -s, 0, 0], [1, 0, 0, 0]], atol=ATOL)
    # Yrotation 90 Xrotation 90 = Ry(90) Rx(90): +y -> +z -> +x... check against hand matrices.
    expected = elementary("Y", 90) @ elementary("X", 90)
    assert same_rotation(tracks[("Head", "rotation")].values[1], to_wxyz(Rotation.from_matrix(expected)), atol=1e-12)
    # Rows: the file line of each key (the blank line between rows 2 and 3 is skipped).
    first_row = SKELETON.splitlines().index("Frame Time: 0.0083333") + 2
    np.testing.assert_array_equal(tracks[("Hips", "rotation")].meta["rows"], [first_row, first_row + 1, first_row + 3])
    assert "euler" not in tracks[("LeftLeg", "rotation")].meta  # one channel: no gimbal lock possible


def test_position_on_some_axes_keeps_offset_on_the_others(tmp_path):
    text = SKELETON.replace("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                            "CHANNELS 4 Yposition Zrotation Xrotation Yrotation")
    text = text.replace("1 2 3 0 0 0", "2 0 0 0").replace("4 5 6 90", "5 90").replace("7 8 9 0", "8 0")
    translation = tracks_by(bvh.read(write(tmp_path, text)))[("Hips", "translation")].values
    np.testing.assert_array_equal(translation, [[0.5, 2, -1], [0.5, 5, -1], [0.5, 8, -1]])


def test_crlf_line_ends_and_lowercase_keywords(tmp_path):
    text = one_joint(["Zrotation", "Xrotation", "Yrotation"], [[90.0, 0, 0]]).replace("ROOT", "root")
    path = tmp_path / "crlf.bvh"
    path.write_bytes(text.replace("\n", "\r\n").encode())
    rotation = tracks_by(bvh.read(str(path)))[("Hips", "rotation")]
    half = np.sqrt(0.5)
    assert same_rotation(rotation.values, [[half, 0, 0, half]], atol=ATOL)


def test_multiple_roots(tmp_path):
    text = SKELETON.replace("MOTION", "ROOT Prop\n{\n OFFSET 1 2 3\n CHANNELS 1 Yrotation\n}\nMOTION")
    text = text.replace("45   0 0\n", "45   0 0 90\n").replace("90 90\n", "90 90 0\n").replace("0    0 0\n", "0    0 0 0\n")
    asset = bvh.read(write(tmp_path, text))
    assert asset.source.names[-1] == "Prop"
    assert asset.source.parents[-1] == -1
    half = np.sqrt(0.5)
    assert same_rotation(tracks_by(asset)[("Prop", "rotation")].values[0], [half, 0, half, 0], atol=ATOL)


# --------------------------------------------------------------------------- errors


def read_error(tmp_path, text: str) -> str:
    path = write(tmp_path, text, "bad.bvh")
    with pytest.raises(InputError) as caught:
        bvh.read(path)
    assert isinstance(caught.value, FormatError)
    return str(caught.value)


GOOD = one_joint(["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"],
                 [[0, 0, 0, 1, 2, 3], [0, 0, 0, 4, 5, 6]])


def line_of(text: str, needle: str) -> int:
    return next(number for number, line in enumerate(text.splitlines(), start=1) if needle in line)


def test_error_not_bvh(tmp_path):
    message = read_error(tmp_path, "time,w,x,y,z\n0,1,0,0,0\n")
    assert message == "bad.bvh:1: found 'time,w,x,y,z'; expected a BVH file starting with HIERARCHY".replace(
        "bad.bvh", str(tmp_path / "bad.bvh"))


def test_error_bad_keyword(tmp_path):
    text = GOOD.replace("  End Site", "  Ending Site")
    message = read_error(tmp_path, text)
    assert message.startswith(f"{tmp_path / 'bad.bvh'}:{line_of(text, 'Ending')}: unexpected 'Ending'; expected ")
    assert "OFFSET, CHANNELS, JOINT, End Site or '}'" in message


def test_error_unknown_channel_and_short_channel_list(tmp_path):
    text = GOOD.replace("Zrotation Xrotation", "Zrotation Wrotation")
    message = read_error(tmp_path, text)
    assert f":{line_of(text, 'CHANNELS')}: 'Wrotation' is not a channel name; expected 6 of Xposition" in message
    text = GOOD.replace("CHANNELS 6", "CHANNELS 7")
    message = read_error(tmp_path, text)
    assert "'7' is not a channel count; expected an integer from 0 to 6" in message
    text = GOOD.replace("Xrotation Yrotation", "Xrotation")
    message = read_error(tmp_path, text)
    assert f":{line_of(text, 'End Site')}: 'End' is not a channel name" in message


def test_error_duplicate_channel_and_joint_names(tmp_path):
    message = read_error(tmp_path, GOOD.replace("Xrotation Yrotation", "Xrotation Zrotation"))
    assert "channel 'Zrotation' appears twice; expected each channel at most once" in message
    text = SKELETON.replace("JOINT Head", "JOINT LeftLeg")
    message = read_error(tmp_path, text)
    first, second = [n for n, line in enumerate(text.splitlines(), start=1) if "JOINT LeftLeg" in line]
    assert message == (f"{tmp_path / 'bad.bvh'}:{second}: joint name 'LeftLeg' is used twice "
                       f"(first at line {first}); expected unique joint names")


def test_error_wrong_number_of_values_in_a_row(tmp_path):
    text = GOOD.replace("0.0 0.0 0.0 4.0 5.0 6.0", "0.0 0.0 0.0 4.0 5.0")
    message = read_error(tmp_path, text)
    assert message == (f"{tmp_path / 'bad.bvh'}:{line_of(text, '4.0 5.0')}: motion row has 5 values; "
                       "expected 6 (one per channel declared in HIERARCHY)")


def test_error_non_numeric_and_non_finite(tmp_path):
    text = GOOD.replace("4.0 5.0 6.0", "4.0 abc 6.0")
    message = read_error(tmp_path, text)
    assert message == (f"{tmp_path / 'bad.bvh'}:{line_of(text, 'abc')}: value 5 is 'abc', not a number; "
                       "expected a decimal number")
    text = GOOD.replace("4.0 5.0 6.0", "4.0 nan 6.0")
    assert f":{line_of(text, 'nan')}: value 5 is 'nan'; expected a finite number" in read_error(tmp_path, text)


def test_error_frame_count_mismatch(tmp_path):
    text = GOOD.replace("Frames: 2", "Frames: 3")
    message = read_error(tmp_path, text)
    assert f"the file has 2 motion rows; expected 3 as declared by 'Frames:' at line {line_of(text, 'Frames')}" in message
    text = GOOD.replace("Frames: 2", "Frames: 1")
    assert "the file has 2 motion rows; expected 1" in read_error(tmp_path, text)
    assert "'Frames: <count>' with a count >= 1" in read_error(tmp_path, GOOD.replace("Frames: 2", "Frames: 0"))
    assert "frame count 'two' is not a whole number" in read_error(tmp_path, GOOD.replace("Frames: 2", "Frames: two"))


def test_error_missing_or_bad_frame_time(tmp_path):
    text = GOOD.replace("Frame Time: 0.04\n", "")
    message = read_error(tmp_path, text)
    assert message.startswith(f"{tmp_path / 'bad.bvh'}:{line_of(text, 'Frames') + 1}: found '0.0 0.0 0.0 1.0 2.0 3.0'; "
                              "expected 'Frame Time: <seconds>'")
    for bad in ("0", "-0.04", "inf"):
        message = read_error(tmp_path, GOOD.replace("Frame Time: 0.04", f"Frame Time: {bad}"))
        assert f"frame time is {bad}; expected a finite number of seconds > 0" in message
    assert "frame time 'fast' is not a number" in read_error(tmp_path, GOOD.replace("0.04", "fast"))


def test_error_truncated_hierarchy(tmp_path):
    text = GOOD[: GOOD.index("End Site")]
    message = read_error(tmp_path, text)
    assert "unexpected end of file; expected OFFSET, CHANNELS, JOINT, End Site or '}'" in message
    message = read_error(tmp_path, GOOD.replace("OFFSET 0 1 0", "OFFSET 0 one 0"))
    assert "'one' is not a number; expected three OFFSET values" in message


def test_missing_file_is_an_input_error(tmp_path):
    path = tmp_path / "missing.bvh"
    with pytest.raises(InputError) as caught:
        bvh.read(str(path))
    assert str(caught.value) == f"{path}: cannot read: no such file or directory; expected an existing, readable BVH file"


# --------------------------------------------------------------------------- a real-sized file


def generate(path, joints: int = 30, frames: int = 10_000, seed: int = 30):
    """A chain of ``joints`` joints, root with positions, channel orders cycling through all 6."""
    rng = np.random.default_rng(seed)
    orders = ["".join(p) for p in itertools.permutations("XYZ")]
    lines = ["HIERARCHY"]
    for j in range(joints):
        keyword = "ROOT" if j == 0 else "JOINT"
        rotation = " ".join(f"{a}rotation" for a in orders[j % 6])
        channels = f"CHANNELS 6 Xposition Yposition Zposition {rotation}" if j == 0 else f"CHANNELS 3 {rotation}"
        lines += [f"{keyword} J{j}", "{", f"OFFSET 0 {j} 0", channels]
    lines += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * joints
    data = rng.uniform(-180.0, 180.0, size=(frames, 3 + 3 * joints))
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.008333"]
    body = "\n".join(" ".join(f"{v:.4f}" for v in row) for row in data) + "\n"
    path.write_text("\n".join(lines) + "\n" + body)
    return np.round(data, 4), orders


def test_real_sized_file_loads_fast_and_right(tmp_path):
    path = tmp_path / "capture.bvh"
    data, orders = generate(path)
    started = time.perf_counter()
    asset = load(str(path))
    elapsed = time.perf_counter() - started
    assert elapsed < 5.0, f"30 joints x 10,000 frames took {elapsed:.2f} s"
    tracks = tracks_by(asset)
    assert len(asset.clips[0].tracks) == 31
    for joint in (0, 1, 17, 29):
        columns = data[:, 3 + 3 * joint: 6 + 3 * joint]
        expected = to_wxyz(Rotation.from_euler(orders[joint % 6], columns, degrees=True))
        assert same_rotation(tracks[(f"J{joint}", "rotation")].values, expected, atol=1e-10)
    np.testing.assert_array_equal(tracks[("J0", "translation")].values, data[:, :3])
    assert tracks[("J29", "rotation")].times[-1] == 9_999 / 120  # 0.008333 is 1/120 to 6 decimals


def test_angle_wrap_does_not_flip_the_quaternion_sign(tmp_path):
    # 179 -> -179 degrees about Z is a 2 degree turn; the quaternions must stay in one hemisphere.
    path = write(tmp_path, one_joint(["Zrotation", "Xrotation", "Yrotation"], [[179.0, 0, 0], [-179.0, 0, 0], [-170, 0, 0]]))
    quats = tracks_by(bvh.read(path))[("Hips", "rotation")].values
    dots = np.sum(quats[1:] * quats[:-1], axis=-1)
    assert np.all(dots > 0.99)
    expected = to_wxyz(Rotation.from_euler("ZXY", [[179.0, 0, 0], [-179.0, 0, 0], [-170, 0, 0]], degrees=True))
    assert same_rotation(quats, expected, atol=1e-12)


# --------------------------------------------------------------------------- the bundled sample

SAMPLE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "samples", "walk.bvh")


def make_walk_sample() -> str:
    """The text of samples/walk.bvh: a 7-joint walk cycle, 1.0667 s at 30 fps, analytic and deterministic.

    Hips translate forward (z) and bob (y), yaw and roll a little; each leg swings at the
    hip (flexion about x, ±25°) with the knee bending (0-60°) half a cycle apart from the
    other leg; the spine counter-twists; the head nods. Hips use ``Zrotation Xrotation
    Yrotation`` (the common mocap order), the legs ``Xrotation Yrotation Zrotation``, the
    spine and head ``Yrotation Xrotation Zrotation``, so the reader's channel orders are all
    exercised. Regenerate with ``python -c "import tests.test_io_bvh as t; print(t.make_walk_sample(), end='')"``.
    """
    joints = [  # name, parent, offset, rotation channels, end site
        ("Hips", None, (0.0, 95.0, 0.0), "ZXY", None),
        ("Spine", "Hips", (0.0, 10.0, 0.0), "YXZ", None),
        ("Head", "Spine", (0.0, 45.0, 2.0), "YXZ", (0.0, 20.0, 0.0)),
        ("LeftUpLeg", "Hips", (9.0, -5.0, 0.0), "XYZ", None),
        ("LeftLeg", "LeftUpLeg", (0.0, -42.0, 0.0), "XYZ", (0.0, -45.0, 4.0)),
        ("RightUpLeg", "Hips", (-9.0, -5.0, 0.0), "XYZ", None),
        ("RightLeg", "RightUpLeg", (0.0, -42.0, 0.0), "XYZ", (0.0, -45.0, 4.0)),
    ]
    lines = ["HIERARCHY"]

    def emit(index: int, depth: int) -> None:
        name, parent, offset, order, end = joints[index]
        pad = "\t" * depth
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}\tOFFSET {offset[0]:.2f} {offset[1]:.2f} {offset[2]:.2f}")
        rotation = " ".join(f"{axis}rotation" for axis in order)
        channels = f"6 Xposition Yposition Zposition {rotation}" if parent is None else f"3 {rotation}"
        lines.append(f"{pad}\tCHANNELS {channels}")
        for child, (_, child_parent, *_rest) in enumerate(joints):
            if child_parent == name:
                emit(child, depth + 1)
        if end is not None:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{",
                          f"{pad}\t\tOFFSET {end[0]:.2f} {end[1]:.2f} {end[2]:.2f}", f"{pad}\t}}"])
        lines.append(pad + "}")

    emit(0, 0)
    frames, frame_time = 32, 1.0 / 30.0
    phase = 2 * np.pi * np.arange(frames) * frame_time / (frames * frame_time)
    columns = {
        "Hips": [np.zeros(frames), 95.0 + 2.0 * np.cos(2 * phase), 120.0 * np.arange(frames) * frame_time,
                 3.0 * np.sin(phase), 4.0 + 2.0 * np.cos(2 * phase), 6.0 * np.sin(phase)],  # x y z, Z X Y
        "Spine": [-8.0 * np.sin(phase), 3.0 + np.cos(2 * phase), -2.0 * np.sin(phase)],  # Y X Z
        "Head": [4.0 * np.sin(phase), -5.0 + 3.0 * np.sin(2 * phase), np.zeros(frames)],  # Y X Z
    }
    for side, shift in (("Left", 0.0), ("Right", np.pi)):
        swing = phase + shift
        columns[f"{side}UpLeg"] = [-25.0 * np.sin(swing), 2.0 * np.cos(swing), (3.0 if side == "Left" else -3.0)
                                   + np.zeros(frames)]  # X Y Z
        columns[f"{side}Leg"] = [30.0 + 30.0 * np.cos(swing + 1.0), np.zeros(frames), np.zeros(frames)]
    order = [name for name, *_ in joints]
    table = np.column_stack([column for name in order for column in columns[name]])
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {frame_time:.7f}"]
    lines += [" ".join(f"{value:.4f}" for value in row) for row in table]
    return "\n".join(lines) + "\n"


def test_bundled_sample_is_what_the_generator_writes():
    with open(SAMPLE, encoding="utf-8") as stream:
        assert stream.read() == make_walk_sample()


def test_bundled_sample_reads_and_checks_clean():
    from quatanim.check import check_file

    asset = load(SAMPLE)
    assert asset.source.names == ["Hips", "Spine", "Head", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg"]
    assert asset.source.parents == [-1, 0, 1, 0, 3, 0, 5]
    assert len(asset.clips[0].tracks) == 8 and asset.clips[0].tracks[0].times.size == 32
    assert check_file(SAMPLE) == []


def test_bvh_to_gltf_holds_the_skeleton(tmp_path):
    """A glTF written from BVH: the joints as a node hierarchy with the offsets, one channel per joint."""
    from gltf_validator import assert_valid

    from quatanim.io import save

    asset = load(SAMPLE)
    output = tmp_path / "walk.glb"
    save(asset, str(output))
    assert_valid(str(output))
    back = load(str(output))
    document = back.source
    names = [node.name for node in document.nodes]
    skeleton = asset.source
    assert names[: len(skeleton.names)] == skeleton.names
    for index, parent in enumerate(skeleton.parents):
        children = document.nodes[parent].children if parent >= 0 else document.scenes[document.scene or 0].nodes
        assert index in children
        np.testing.assert_allclose(document.nodes[index].translation or [0, 0, 0], skeleton.offsets[index], atol=1e-6)
    original = tracks_by(asset)
    written = tracks_by(back)
    assert set(written) == set(original)
    for key, track in original.items():
        np.testing.assert_allclose(written[key].times, track.times, atol=1e-6)
        if key[1] == "rotation":
            assert same_rotation(written[key].values, track.values, atol=1e-6)
        else:
            np.testing.assert_allclose(written[key].values, track.values, atol=1e-4)


def test_inspect_reads_bvh(tmp_path, run_cli):
    """`quatanim inspect --json` on BVH: one rotation channel, steps and speed from the file's angles."""
    import json

    # Zrotation 0, 30, 100 degrees at 0.5 s per frame: largest step 70°, speed 140°/s.
    path = write(tmp_path, one_joint(["Zrotation", "Xrotation", "Yrotation"], [[0, 0, 0], [30, 0, 0], [100, 0, 0]],
                                     frame_time=0.5))
    result = run_cli(["inspect", path, "--json"])
    assert result.status == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["format"] == "bvh"
    (channel,) = summary["animations"][0]["channels"]
    assert (channel["node"], channel["path"], channel["keys"]) == ("Hips", "rotation", 3)
    assert channel["max_step_deg"] == pytest.approx(70.0, abs=1e-9)
    assert channel["max_speed_deg_per_s"] == pytest.approx(140.0, abs=1e-9)
    assert (channel["start"], channel["end"]) == (0.0, 1.0)
