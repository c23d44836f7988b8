"""Tests for quatanim.diff: channels compared as played, against references that share no code with it.

References: rotations built by hand (a key turned by a known angle about a known axis), the
glTF specification's sampler formulas (``tests/gltf_reference.py``) with the angle computed
here from the Hamilton product, float32 rounding bounds derived from the data.
"""

from __future__ import annotations

import math
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import gltf_reference as ref
from quat_helpers import hamilton, relative_angle_deg
from quatanim import io
from quatanim.diff import TIME_TOLERANCE, diff_assets, grid
from quatanim.errors import InputError
from quatanim.resample import resample_clip
from quatanim.track import Asset, Clip, Track

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return io.load(str(path))


def axis_angle(axis, degrees):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    half = math.radians(degrees) / 2
    return np.concatenate([[math.cos(half)], math.sin(half) * axis])


def random_rig(seed=7, nodes=("hips", "spine", "head"), keys=12):
    """A clip of smooth-ish random rotations (uneven key times) plus a translation."""
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.05, 0.2, keys))
    times -= times[0]
    tracks = []
    for node in nodes:
        steps = rng.normal(size=(keys, 3)) * 0.15
        quats = [np.array([1.0, 0, 0, 0])]
        for step in steps[1:]:
            quats.append(hamilton(quats[-1], axis_angle(step, math.degrees(np.linalg.norm(step)))))
        tracks.append(Track(node, "rotation", times, np.array(quats)))
    tracks.append(Track("hips", "translation", times, rng.normal(size=(keys, 3))))
    return Clip("take", tracks)


def asset(*clips, path="rig.csv"):
    return Asset(list(clips), path, "csv")


# --------------------------------------------------------------------------- identical inputs


@pytest.mark.parametrize("name", ["walk.bvh", "rig.glb", "interpolations.gltf", "walk_cycle.csv",
                                  "multi_animation.glb"])
def test_a_file_against_itself_is_zero(name):
    report = diff_assets(load(SAMPLES / name), load(SAMPLES / name))
    assert report.channels and not report.only_in_a and not report.only_in_b
    for channel in report.channels:
        assert channel.max == 0.0 and channel.mean == 0.0, channel
        assert not channel.ranges_differ
    assert report.failures(tolerance=1e-12, tolerance_distance=1e-12) == []


# --------------------------------------------------------------------------- float32 storage


def test_a_file_against_its_resample_differs_only_by_float32_storage(tmp_path):
    source = load(SAMPLES / "walk.bvh")
    (clip,) = source.clips
    fps = clip.meta["frame_rate"]  # 30: Frame Time 0.0333333 is 1/30 to 7 decimals (issue 21)
    resampled = Asset([resample_clip(clip, fps)], None, "bvh", source.source)
    output = tmp_path / "walk.glb"
    io.save(resampled, str(output))
    report = diff_assets(source, load(output))
    assert not report.only_in_a and not report.only_in_b and len(report.channels) == len(clip.tracks)
    eps = 2.0 ** -24  # float32 rounds to nearest: relative error at most half an ulp
    t_max = max(track.times[-1] for track in clip.tracks)
    for channel, track in zip(report.channels, clip.tracks):
        dt = np.diff(track.times)
        if track.path == "rotation":
            speed = np.max(np.radians(relative_angle_deg(track.values[:-1], track.values[1:])) / dt)
            # |dq| <= eps |q| moves the rotation by at most 2 eps rad; a time moved by eps t by speed eps t.
            bound = math.degrees(2 * eps + speed * eps * t_max)
        else:
            speed = np.max(np.abs(np.diff(track.values, axis=0)) / dt[:, None])
            bound = eps * np.max(np.abs(track.values)) + speed * eps * t_max
        assert 0 < channel.max <= 1.5 * bound, (channel, bound)
        assert not channel.ranges_differ


# --------------------------------------------------------------------------- one key turned


def test_one_key_turned_by_one_degree_is_found_where_and_as_large_as_it_is():
    clip = random_rig()
    target, key = "spine", 5
    tracks = []
    for track in clip.tracks:
        if track.target == target and track.path == "rotation":
            values = track.values.copy()
            values[key] = hamilton(values[key], axis_angle([0.3, -0.5, 0.8], 1.0))
            track = track.replace(values=values)
        tracks.append(track)
    report = diff_assets(asset(clip), asset(Clip("take", tracks), path="turned.csv"))
    changed = [c for c in report.channels if c.max > 0]
    assert [(c.node, c.path) for c in changed] == [(target, "rotation")]
    (channel,) = changed
    assert channel.max == pytest.approx(1.0, abs=1e-6)
    assert channel.at == clip.tracks[1].times[key]
    assert channel.unit == "deg"
    assert report.failures(tolerance=math.radians(0.999)) and not report.failures(tolerance=math.radians(1.001))


# --------------------------------------------------------------------------- missing


def test_a_missing_channel_fails_the_gate_unless_allowed():
    clip = random_rig()
    fewer = Clip("take", [t for t in clip.tracks if t.target != "head"])
    report = diff_assets(asset(clip), asset(fewer, path="fewer.csv"))
    assert [m.to_dict() for m in report.only_in_a] == [{"animation": "take", "node": "head", "path": "rotation"}]
    assert report.only_in_b == []
    assert all(c.max == 0 for c in report.channels)
    (reason,) = report.failures(tolerance=math.radians(0.1))
    assert "head" in reason and "only in rig.csv" in reason
    assert report.failures(tolerance=math.radians(0.1), allow_missing=True) == []
    assert report.failures() == []  # no tolerance: a report, not a gate
    reverse = diff_assets(asset(fewer, path="fewer.csv"), asset(clip))
    assert [m.node for m in reverse.only_in_b] == ["head"]
    assert reverse.failures(tolerance_distance=1.0)


def test_animations_pair_by_name_then_by_index():
    clip = random_rig()
    other = random_rig(seed=8)
    a = asset(Clip("walk", clip.tracks), Clip("run", other.tracks), Clip("idle", clip.tracks))
    b = asset(Clip("run", other.tracks), Clip("walk", clip.tracks), Clip("jump", clip.tracks),
              Clip("extra", clip.tracks))
    report = diff_assets(a, b)
    assert {c.animation for c in report.channels} == {"walk", "run", "idle"}  # idle ~ jump at index 2
    assert all(c.max == 0 for c in report.channels)
    assert [m.to_dict() for m in report.only_in_b] == [{"animation": "extra", "node": None, "path": None}]
    assert report.failures(tolerance=1.0)


# --------------------------------------------------------------------------- the glTF specification


def test_angles_equal_the_gltf_specification_formulas(tmp_path, run_cli):
    source = tmp_path / "interpolations.gltf"
    for name in ("interpolations.gltf", "interpolations.bin"):
        shutil.copy(SAMPLES / name, tmp_path / name)
    baked = tmp_path / "baked.glb"
    result = run_cli(["resample", source, "--fps", "7", "--method", "squad", "-o", baked, "-q"])
    assert result.status == 0, result.stderr
    report = diff_assets(load(source), load(baked))
    a, b = ref.samplers(str(source), 0), ref.samplers(str(baked), 0)
    times = np.unique(np.concatenate([s.times for s in a + b]))
    midpoints = (times[1:] + times[:-1]) / 2
    times = np.sort(np.concatenate([times, midpoints]))
    assert len(report.channels) == len(a) == 4
    for channel, sa, sb in zip(report.channels, a, b):
        assert (sa.node, sa.path) == (sb.node, sb.path)
        assert channel.path == sa.path
        va, vb = ref.evaluate_many(sa, times), ref.evaluate_many(sb, times)
        if sa.path == "rotation":
            errors = relative_angle_deg(ref.xyzw_to_wxyz(va), ref.xyzw_to_wxyz(vb))
        else:
            errors = np.max(np.abs(va - vb), axis=1)
        np.testing.assert_allclose(channel.times, times, rtol=0, atol=1e-12)
        assert channel.max == pytest.approx(errors.max(), abs=1e-7)
        assert channel.mean == pytest.approx(errors.mean(), abs=1e-7)
        assert channel.at == pytest.approx(times[np.argmax(errors)], abs=1e-12)
        assert channel.max > 0.1  # squad at 7 fps really changed the curves
    # resample puts every channel of an animation on one grid: each spans 0-2.25 s.
    linear = next(c for c in report.channels if c.node == "linear")
    assert linear.ranges == ((0.25, 2.25), (0.0, 2.25)) and linear.ranges_differ
    assert {c.ranges[1] for c in report.channels} == {(0.0, 2.25)}


# --------------------------------------------------------------------------- grid, ranges, distance


def test_the_grid_is_every_key_and_the_midpoints_or_the_frames():
    one = Track("a", "rotation", [0.0, 1.0], [[1.0, 0, 0, 0]] * 2)
    two = Track("b", "rotation", [0.5, 2.0], [[1.0, 0, 0, 0]] * 2)
    np.testing.assert_array_equal(grid([one, two]), [0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(grid([one, two], fps=2), [0, 0.5, 1.0, 1.5, 2.0])


def test_time_ranges_that_differ_are_reported_and_compared_held():
    a = Track("hip", "rotation", [0.0, 1.0], [axis_angle([0, 0, 1], 0), axis_angle([0, 0, 1], 10)])
    b = Track("hip", "rotation", [0.0, 1.0, 2.0], [axis_angle([0, 0, 1], d) for d in (0, 10, 30)])
    report = diff_assets(asset(Clip("c", [a])), asset(Clip("c", [b]), path="b.csv"))
    (channel,) = report.channels
    assert channel.ranges_differ and channel.ranges == ((0.0, 1.0), (0.0, 2.0))
    assert channel.max == pytest.approx(20.0, abs=1e-9) and channel.at == 2.0  # A holds 10° after 1 s
    assert report.to_dict()["ranges_differ"] == [{"animation": "c", "node": "hip", "path": "rotation",
                                                  "a": [0.0, 1.0], "b": [0.0, 2.0]}]
    assert report.format_table().splitlines()[-1] == ("time range differs: c hip rotation: 0-1 s in rig.csv, "
                                                      "0-2 s in b.csv")
    both = diff_assets(asset(Clip("c", [a, a.replace(target="knee")])),
                       asset(Clip("c", [b, b.replace(target="knee")]), path="b.csv"))
    assert both.format_table().splitlines()[-1] == ("time range differs: c (all 2 channels): 0-1 s in rig.csv, "
                                                    "0-2 s in b.csv")
    shifted = b.replace(times=b.times * (1 + TIME_TOLERANCE / 10))
    assert not diff_assets(asset(Clip("c", [b])), asset(Clip("c", [shifted]))).channels[0].ranges_differ


def test_distance_measures_the_chain_end_as_reduce_does(tmp_path):
    from quatanim.reduce import chain_levers, skeleton_of

    source = load(SAMPLES / "walk.bvh")
    (clip,) = source.clips
    turned = [t.replace(values=hamilton(t.values, axis_angle([1, 0, 0], 2.0))) if t.target == "LeftUpLeg"
              and t.path == "rotation" else t for t in clip.tracks]
    other = Asset([Clip(clip.name, turned)], "turned.bvh", "bvh", source.source)
    report = diff_assets(source, other, distance=10.0)
    channel = next(c for c in report.channels if c.node == "LeftUpLeg")
    # Hand-derived lever: 10 beyond the End Site (0, -45, 4) of LeftLeg, plus the LeftLeg bone (0, -42, 0).
    lever = 10.0 + math.hypot(45.0, 4.0) + 42.0
    assert chain_levers(clip, 10.0, skeleton_of(source))["LeftUpLeg"] == pytest.approx(lever)
    assert channel.unit == "units" and channel.lever == pytest.approx(lever)
    assert channel.max == pytest.approx(2 * lever * math.sin(math.radians(2.0) / 2), rel=1e-9)
    assert report.bound(channel, tolerance=math.radians(1)) == pytest.approx(2 * 10 * math.sin(math.radians(0.5)))
    assert report.failures(tolerance_distance=channel.max * 1.001) == []
    assert report.failures(tolerance_distance=channel.max * 0.999)


def test_different_weight_counts_are_an_error():
    a = Track("face", "weights", [0.0, 1.0], np.zeros((2, 2)))
    b = Track("face", "weights", [0.0, 1.0], np.zeros((2, 3)))
    with pytest.raises(InputError, match=r"'face' weights: 2 components in a\.csv, 3 in b\.csv"):
        diff_assets(asset(Clip("c", [a]), path="a.csv"), asset(Clip("c", [b]), path="b.csv"))


def test_long_grids_are_compared_a_few_channels_at_a_time(monkeypatch):
    import quatanim.diff as library

    clip = random_rig(nodes=("a", "b", "c", "d", "e"))
    other = random_rig(seed=9, nodes=("a", "b", "c", "d", "e"))
    whole = diff_assets(asset(clip), asset(other))
    monkeypatch.setattr(library, "PASS_SAMPLES", 30)
    split = diff_assets(asset(clip), asset(other))
    assert [c.to_dict() for c in split.channels] == [c.to_dict() for c in whole.channels]


def test_play_tracks_is_what_resample_writes():
    """diff plays tracks through resample's own evaluation: at frame times it is resample_clip."""
    from quatanim.resample import frame_times, play_tracks

    clip = load(SAMPLES / "interpolations.gltf").clips[0]
    frames = frame_times(*clip.time_range, 13)
    resampled = resample_clip(clip, 13)
    for played, track in zip(play_tracks(clip.tracks, frames), resampled.tracks):
        np.testing.assert_array_equal(played, track.values)
    with pytest.raises(InputError, match="unknown method 'cubic'"):
        play_tracks(clip.tracks, frames, method="cubic")
