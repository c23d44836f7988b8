"""Tests for quatanim.resample: frame_times, sample_tracks and resample_clip.

References: per-track curves (tested on their own against scipy and plain
formulas in test_curves.py), scipy's Slerp, the glTF CUBICSPLINE formula
written out, and exact ``start + k/fps`` arithmetic.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quatanim import curves, resample
from quatanim.curves import Cubic, Linear, Slerp, Squad, Step, play
from quatanim.errors import ClampWarning, InputError, LongArcWarning, RenormalizedWarning
from quatanim.resample import DEFAULTS, METHODS, frame_times, resample_clip, sample_tracks
from quatanim.track import Clip, Track

from scipy.spatial.transform import Rotation
from scipy.spatial.transform import Slerp as ScipySlerp


def random_unit(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def random_track(rng, n, start=0.0, spread=(0.05, 1.0)):
    times = start + np.concatenate(([0.0], rng.uniform(*spread, n - 1))).cumsum()
    keys = random_unit(rng, n)
    return times, keys


def same_rotation_error(p, q):
    return float(np.max(1.0 - np.abs(np.sum(np.asarray(p) * np.asarray(q), axis=-1))))


# ---------------------------------------------------------------------------
# frame_times


def test_methods_and_defaults():
    assert METHODS == ("auto", "slerp", "squad", "step")
    assert DEFAULTS == {"method": "auto", "loop": False}


def test_frame_times_end_on_the_grid():
    times = frame_times(0.0, 1.0, 10)
    np.testing.assert_array_equal(times, np.arange(11) / 10)
    np.testing.assert_array_equal(frame_times(1.5, 2.5, 4), 1.5 + np.arange(5) / 4)
    np.testing.assert_array_equal(frame_times(2.0, 2.0, 30), [2.0])


@pytest.mark.parametrize("fps", [24, 25, 30, 60, 29.97, 1000])
def test_frame_times_ends_that_are_grid_frames_add_nothing(fps):
    for k in [1, 3, 7, 10, 23, 99, 1001]:
        end = 0.25 + k / fps
        times = frame_times(0.25, end, fps)
        assert times.size == k + 1, (fps, k)
        np.testing.assert_array_equal(times, 0.25 + np.arange(k + 1) / fps)


def test_frame_times_off_grid_end():
    near = frame_times(0.0, 1.0 + 1e-10, 10)        # within 1e-9: the grid frame is the last frame
    np.testing.assert_array_equal(near, np.arange(11) / 10)
    far = frame_times(0.0, 1.0 + 1e-3, 10)          # appended after the last grid frame
    np.testing.assert_array_equal(far, np.append(np.arange(11) / 10, 1.001))
    short = frame_times(0.0, 0.125, 10)
    np.testing.assert_array_equal(short, [0.0, 0.1, 0.125])
    below = frame_times(0.0, 1.0 - 1e-10, 10)       # the grid frame 1.0 is 1e-10 past the end: still within
    np.testing.assert_array_equal(below, np.arange(11) / 10)


def test_frame_times_are_computed_directly_not_accumulated():
    times = frame_times(0.0, 1000.0, 1000)
    assert times.size == 1_000_001
    k = np.arange(times.size)
    np.testing.assert_array_equal(times, k / 1000)            # start + k/fps, bit for bit
    accumulated = np.cumsum(np.full(times.size - 1, 1 / 1000))
    assert np.abs(accumulated - times[1:]).max() > 1e-12       # what accumulation would drift to
    np.testing.assert_array_equal(frame_times(0.1, 0.4, 10), 0.1 + np.arange(4) / 10)


@pytest.mark.parametrize("args, message", [
    ((1.0, 0.0, 30), r"expected `start` <= `end`, got start 1 after end 0"),
    ((0.0, 1.0, 0), r"expected `fps` to be finite and positive, got 0"),
    ((0.0, 1.0, -5), r"expected `fps` to be finite and positive, got -5"),
    ((0.0, 1.0, float("nan")), r"expected `fps` to be finite and positive, got nan"),
    ((0.0, 1.0, float("inf")), r"expected `fps` to be finite and positive, got inf"),
    ((0.0, float("nan"), 30), r"expected `end` to be finite, got nan"),
    ((0.0, 1.0, "fast"), r"expected `fps` to be a number, got 'fast'"),
    ((0.0, 1e9, 1e6), r"expected at most"),
])
def test_frame_times_bad_input(args, message):
    with pytest.raises(InputError, match=message):
        frame_times(*args)


# ---------------------------------------------------------------------------
# sample_tracks


def mixed_tracks(rng, tracks=6):
    """Tracks with different key counts (including one key) and time ranges."""
    key_times, key_quats = [], []
    for i in range(tracks):
        n = [1, 2, 3, 17, 40, 5][i % 6]
        times, keys = random_track(rng, n, start=rng.uniform(-0.5, 1.0))
        key_times.append(times)
        key_quats.append(keys * np.where(rng.random(n) < 0.3, -1.0, 1.0)[:, None])
    return key_times, key_quats


@pytest.mark.parametrize("method, curve", [("slerp", Slerp), ("squad", Squad), ("step", Step)])
@pytest.mark.parametrize("frames_per_key", ["few", "many"])
def test_sample_tracks_agrees_with_per_track_curves(method, curve, frames_per_key):
    rng = np.random.default_rng(20)
    key_times, key_quats = mixed_tracks(rng)
    lo = min(t[0] for t in key_times) - 0.3
    hi = max(t[-1] for t in key_times) + 0.3
    frames = np.linspace(lo, hi, 15 if frames_per_key == "few" else 3000)
    out = sample_tracks(key_times, key_quats, frames, method=method)
    assert out.shape == (frames.size, len(key_times), 4)
    assert out.base is not None and out.transpose(2, 1, 0).flags.c_contiguous  # a view of component planes
    for i, (times, keys) in enumerate(zip(key_times, key_quats)):
        expected = curve(times, keys)(frames)
        if method == "step":
            expected = expected / np.linalg.norm(expected, axis=1, keepdims=True)
        np.testing.assert_allclose(out[:, i], expected, atol=1e-14)


def test_sample_tracks_slerp_matches_scipy():
    rng = np.random.default_rng(21)
    key_times, key_quats = [], []
    for _ in range(8):
        times, keys = random_track(rng, int(rng.integers(2, 30)))
        key_times.append(times)
        key_quats.append(keys)
    frames = np.linspace(0.0, min(t[-1] for t in key_times), 500)
    out = sample_tracks(key_times, key_quats, frames)
    for i, (times, keys) in enumerate(zip(key_times, key_quats)):
        theirs = ScipySlerp(times, Rotation.from_quat(keys[:, [1, 2, 3, 0]]))(frames).as_quat()[:, [3, 0, 1, 2]]
        assert same_rotation_error(out[:, i], theirs) < 1e-13


@pytest.mark.parametrize("method", ["slerp", "squad", "step"])
def test_sample_tracks_small_blocks_and_groups(method, monkeypatch):
    """Block and group boundaries fall inside tracks and segments; results do not change."""
    rng = np.random.default_rng(22)
    key_times, key_quats = mixed_tracks(rng, tracks=12)
    frames = np.sort(rng.uniform(-1.0, 8.0, 257))
    expected = sample_tracks(key_times, key_quats, frames, method=method, loop=True)
    monkeypatch.setattr(curves.batch, "BLOCK_SAMPLES", 7)
    monkeypatch.setattr(curves.batch, "BLOCK_KEYS", 5)
    for repeat_min in (0, 10**9):                     # both sampling strategies
        monkeypatch.setattr(curves.batch, "REPEAT_MIN_SAMPLES", repeat_min)
        np.testing.assert_allclose(sample_tracks(key_times, key_quats, frames, method=method, loop=True),
                                   expected, atol=1e-15)


@pytest.mark.parametrize("method, loop", [("slerp", False), ("squad", False), ("squad", True)])
@pytest.mark.parametrize("group_samples", [1, 150, 4000])
def test_grouped_build_and_sample_equals_one_batch(method, loop, group_samples, monkeypatch):
    """sample_keys builds and samples groups of whole tracks; the result is bit for bit the one
    table's, for sorted and unsorted frames, both sampling strategies and any group size."""
    rng = np.random.default_rng(24)
    key_times, key_quats = mixed_tracks(rng, tracks=30)
    key_quats[9][2:4] = [[1.0, 0, 0, 0], [0, 0, 0, 1.0]]            # 180° apart: a long arc in a later group
    times, offsets = play._flatten_times(key_times)
    quats = play._flatten_values(key_quats, offsets, 4, "key_quats")
    build = curves.slerp_batch if method == "slerp" else functools.partial(curves.squad_batch, loop=loop)
    frames = np.sort(rng.uniform(-1.0, 8.0, 211))
    monkeypatch.setattr(curves.rotations, "GROUP_SAMPLES", group_samples)
    for repeat_min in (0, 10**9):
        monkeypatch.setattr(curves.batch, "REPEAT_MIN_SAMPLES", repeat_min)
        batch = build(times, quats, offsets)
        for query in (frames, frames[::-1], rng.permutation(frames)):
            samples, long_arcs = curves.sample_keys(method, times, quats, offsets, query, loop=loop)
            assert np.array_equal(samples, batch.sample(query))
            assert np.array_equal(long_arcs, batch.long_arcs) and long_arcs.size == 1
            assert play._flat_location(offsets, int(long_arcs[0])) == (9, 2)


def test_sample_tracks_results_are_not_scratch_memory():
    """The batched passes reuse per-thread work buffers; what they return is never one."""
    rng = np.random.default_rng(25)
    key_times, key_quats = mixed_tracks(rng, tracks=200)
    frames = np.linspace(-0.5, 3.0, 700)
    first = sample_tracks(key_times, key_quats, frames, method="squad")
    kept = first.copy()
    second = sample_tracks(key_times[::-1], key_quats[::-1], frames[::-1], method="slerp")
    assert np.array_equal(first, kept)
    assert not np.shares_memory(first, second)
    np.testing.assert_allclose(second[::-1, 0], Slerp(key_times[-1], key_quats[-1])(frames), atol=1e-14)


def test_sample_tracks_unsorted_frames_and_keys_at_their_times():
    rng = np.random.default_rng(23)
    key_times, key_quats = mixed_tracks(rng)
    frames = rng.uniform(-1, 3, 101)
    out = sample_tracks(key_times, key_quats, frames, method="squad")
    order = np.argsort(frames)
    np.testing.assert_array_equal(sample_tracks(key_times, key_quats, frames[order], method="squad"), out[order])
    for method in ("slerp", "squad", "step"):
        for i, (times, keys) in enumerate(zip(key_times, key_quats)):
            at_keys = sample_tracks([times], [keys], times, method=method)[:, 0]
            assert same_rotation_error(at_keys, keys / np.linalg.norm(keys, axis=1, keepdims=True)) < 1e-14


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 9), st.integers(1, 60))
def test_sample_tracks_property(seed, tracks, frames):
    rng = np.random.default_rng(seed)
    key_times, key_quats = [], []
    for _ in range(tracks):
        times, keys = random_track(rng, int(rng.integers(1, 12)), start=rng.uniform(-2, 2), spread=(1e-3, 2.0))
        key_times.append(times)
        key_quats.append(keys)
    times = np.sort(rng.uniform(-3, 10, frames))
    for method, curve in (("slerp", Slerp), ("squad", Squad)):
        out = sample_tracks(key_times, key_quats, times, method=method)
        np.testing.assert_allclose(np.linalg.norm(out, axis=2), 1.0, atol=1e-14)
        for i in range(tracks):
            np.testing.assert_allclose(out[:, i], curve(key_times[i], key_quats[i])(times), atol=1e-14)


def test_sample_tracks_empty_inputs():
    assert sample_tracks([], [], np.linspace(0, 1, 5)).shape == (5, 0, 4)
    keys = np.array([[1.0, 0, 0, 0], [0.6, 0.8, 0, 0]])
    assert sample_tracks([np.array([0.0, 1.0])], [keys], np.array([])).shape == (0, 1, 4)


@pytest.mark.parametrize("times, quats, message", [
    ([[0.0, 1.0], [0.0, 1.0, 1.0]], None,
     r"expected `key_times\[1\]` to be strictly increasing, got 1\.0 after 1\.0 at key 2"),
    ([[0.0, 1.0], [0.0, 2.0, 1.0]], None,
     r"expected `key_times\[1\]` to be strictly increasing, got 1\.0 after 2\.0 at key 2"),
    ([[0.0, np.nan], [0.0, 1.0, 2.0]], None, r"expected `key_times\[0\]` to be finite, got nan at key 1"),
    ([[0.0, 1.0], []], None, r"expected `key_times\[1\]` to have at least one key, got none"),
    ([[0.0, 1.0], [[0.0, 1.0, 2.0]]], None, r"expected `key_times\[1\]` to have shape \(n,\), got \(1, 3\)"),
    ([[0.0, 1.0], [0.0, 1.0, 2.0]], [np.eye(4)[:2], np.eye(4)[:2]],
     r"expected `key_quats\[1\]` to have shape \(3, 4\), got \(2, 4\)"),
    ([[0.0, 1.0], [0.0, 1.0, 2.0]], [np.eye(4)[:2], np.eye(3)],
     r"expected `key_quats\[1\]` to have shape \(3, 4\), got \(3, 3\)"),
    ([[0.0, 1.0], [0.0, 1.0, 2.0]], [np.eye(4)[:2], [[1, 0, 0, 0], [0, 0, 0, 0], [0, 1, 0, 0]]],
     r"expected `key_quats\[1\]` to have non-zero norms, got a zero quaternion at key 1"),
    ([[0.0, 1.0], [0.0, 1.0, 2.0]], [np.eye(4)[:2], [[1, 0, 0, 0], [0, np.nan, 0, 0], [0, 1, 0, 0]]],
     r"expected `key_quats\[1\]` to be finite, got nan at index \(1, 1\)"),
    ([[0.0, 1.0], [0.0, 1.0, 2.0]], [np.eye(4)[:2]], r"expected `key_quats` to hold 2 arrays \(one per track\), got 1"),
])
def test_sample_tracks_bad_input(times, quats, message):
    if quats is None:
        quats = [np.tile([1.0, 0, 0, 0], (len(t), 1)) for t in times]
    with pytest.raises(InputError, match=message):
        sample_tracks([np.asarray(t, dtype=float) for t in times], quats, np.linspace(0, 1, 3))


def test_sample_tracks_bad_method_frames_and_renormalised_keys():
    good_times, good_quats = [np.array([0.0, 1.0])], [np.array([[1.0, 0, 0, 0], [0.6, 0.8, 0, 0]])]
    with pytest.raises(InputError, match=r"unknown method 'cubic'; expected one of slerp, squad, step"):
        sample_tracks(good_times, good_quats, [0.0], method="cubic")
    with pytest.raises(InputError, match=r"expected `frame_times` to be finite, got nan at index 1"):
        sample_tracks(good_times, good_quats, [0.0, np.nan])
    with pytest.raises(InputError, match=r"expected `frame_times` to have shape \(m,\)"):
        sample_tracks(good_times, good_quats, [[0.0]])
    with pytest.warns(RenormalizedWarning, match=r"1 of the `key_quats` are not unit quaternions \(first in track 0 at key 1"):
        out = sample_tracks(good_times, [np.array([[1.0, 0, 0, 0], [1.8, 2.4, 0, 0]])], [1.0])
    np.testing.assert_allclose(out[0, 0], [0.6, 0.8, 0, 0])


@pytest.mark.parametrize("off, warns", [(0.4e-5, False), (0.9e-5, False), (-0.9e-5, False),
                                        (1.1e-5, True), (-1.1e-5, True)])
def test_renormalised_warning_at_the_unit_tolerance(off, warns):
    """Norms within UNIT_TOLERANCE (1e-5) of 1 are normalised quietly, ones beyond it with a
    warning naming the first; the quick all-unit check and the exact one agree on both sides."""
    times = [np.linspace(0.0, 1.0, 5)] * 3
    quats = [random_unit(np.random.default_rng(i), 5) for i in range(3)]
    quats[2] = quats[2].copy()
    quats[2][3] *= 1.0 + off
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = sample_tracks(times, quats, [0.75])
    messages = [str(w.message) for w in caught if issubclass(w.category, RenormalizedWarning)]
    assert messages == (["1 of the `key_quats` are not unit quaternions (first in track 2 at key 3, "
                         f"norm {1.0 + off:.9g}); they were normalised"] if warns else [])
    np.testing.assert_allclose(out[0, 2], quats[2][3] / np.linalg.norm(quats[2][3]), atol=1e-15)


@pytest.mark.parametrize("group_samples", [1, None])          # every track its own group, or one group
def test_keys_180_degrees_apart_warn_with_their_track(group_samples, monkeypatch):
    if group_samples:
        monkeypatch.setattr(curves.rotations, "GROUP_SAMPLES", group_samples)
    times = [np.array([0.0, 1.0]), np.array([0.0, 1.0, 2.0])]
    quats = [np.array([[1.0, 0, 0, 0], [0.6, 0.8, 0, 0]]), np.array([[1.0, 0, 0, 0], [0, 0, 0, 1.0], [0, 0, 0, 1.0]])]
    for method in ("slerp", "squad"):
        with pytest.warns(LongArcWarning, match=r"^key_quats\[1\]: keys 0 and 1 \(at 0 s and 1 s\) are 180° apart"):
            sample_tracks(times, quats, [0.5], method=method)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sample_tracks(times, quats, [0.5], method="step")           # step has no direction to choose
    clip = Clip("c", [Track("spine", "rotation", times[0], quats[0], where="walk.csv"),
                      Track("hip", "rotation", times[1], quats[1], where="walk.csv")])
    for method in ("slerp", "squad"):
        with pytest.warns(LongArcWarning,
                          match=r"^walk\.csv: 'hip' rotation: keys 0 and 1 \(at 0 s and 1 s\) are 180°"):
            resample_clip(clip, fps=2, method=method)


# ---------------------------------------------------------------------------
# resample_clip


def spec_cubic_spline(times, values, in_tangents, out_tangents, t, normalize):
    if t <= times[0]:
        p = values[0]
    elif t >= times[-1]:
        p = values[-1]
    else:
        k = np.searchsorted(times, t, side="right") - 1
        td = times[k + 1] - times[k]
        s = (t - times[k]) / td
        p = ((2 * s**3 - 3 * s**2 + 1) * values[k] + td * (s**3 - 2 * s**2 + s) * out_tangents[k]
             + (-2 * s**3 + 3 * s**2) * values[k + 1] + td * (s**3 - s**2) * in_tangents[k + 1])
    return p / np.linalg.norm(p) if normalize else p


def mixed_clip(rng):
    rot_times, rot_keys = random_track(rng, 6, start=0.2)
    cubic_times, cubic_keys = random_track(rng, 5, start=0.0)
    tracks = [
        Track("hip", "rotation", rot_times, rot_keys, "LINEAR", where="walk.gltf", meta={"channel": 0}),
        Track("hip", "translation", [0.0, 0.5, 2.0], rng.normal(size=(3, 3)), "LINEAR", meta={"channel": 1}),
        Track("knee", "scale", [0.1, 1.0, 1.5], rng.uniform(0.5, 2, (3, 3)), "STEP", meta={"channel": 2}),
        Track("knee", "rotation", cubic_times, cubic_keys, "CUBICSPLINE",
              in_tangents=rng.normal(size=(5, 4)), out_tangents=rng.normal(size=(5, 4)), meta={"channel": 3}),
        Track("face", "weights", [0.0, 1.0, 2.2], rng.uniform(0, 1, (3, 2)), "CUBICSPLINE",
              in_tangents=rng.normal(size=(3, 2)), out_tangents=rng.normal(size=(3, 2)), meta={"channel": 4}),
        Track("knee", "rotation", [0.5], random_unit(rng, 1), "STEP", meta={"channel": 5}),
    ]
    return Clip("Walk", tracks, {"index": 3})


def test_resample_clip_auto_follows_each_tracks_interpolation():
    rng = np.random.default_rng(30)
    clip = mixed_clip(rng)
    out = resample_clip(clip, fps=10)
    first = min(t.times[0] for t in clip.tracks)
    last = max(t.times[-1] for t in clip.tracks)
    frames = frame_times(first, last, 10)
    assert out.name == "Walk"
    assert out.meta == {"index": 3, "resampled": True, "fps": 10.0}
    assert [(t.target, t.path, t.where, t.meta) for t in out.tracks] == \
        [(t.target, t.path, t.where, t.meta) for t in clip.tracks]
    for new, old in zip(out.tracks, clip.tracks):
        # A held (STEP) track stays held between the frames; everything else is LINEAR at the frames.
        assert new.interpolation == ("STEP" if old.interpolation == "STEP" else "LINEAR")
        np.testing.assert_array_equal(new.times, frames)
        if old.interpolation == "CUBICSPLINE":
            expected = np.array([spec_cubic_spline(old.times, old.values, old.in_tangents, old.out_tangents, t,
                                                   old.path == "rotation") for t in frames])
        elif old.interpolation == "STEP":
            expected = Step(old.times, old.values)(frames)
        elif old.path == "rotation":
            expected = Slerp(old.times, old.values)(frames)
        else:
            expected = Linear(old.times, old.values)(frames)
        np.testing.assert_allclose(new.values, expected, atol=1e-12, err_msg=f"{old.path} {old.interpolation}")


@pytest.mark.parametrize("method", ["slerp", "squad", "step"])
def test_resample_clip_methods_override_interpolations(method):
    rng = np.random.default_rng(31)
    clip = mixed_clip(rng)
    out = resample_clip(clip, fps=8, method=method, loop=True)
    frames = out.tracks[0].times
    for new, old in zip(out.tracks, clip.tracks):
        rotation = old.path == "rotation"
        if method == "step":
            expected = Step(old.times, old.values)(frames)
        elif method == "slerp":
            expected = (Slerp if rotation else Linear)(old.times, old.values)(frames)
        else:
            expected = (Squad(old.times, old.values, loop=True) if rotation
                        else Cubic(old.times, old.values, loop=True))(frames)
        assert new.interpolation == ("STEP" if method == "step" else "LINEAR")
        np.testing.assert_allclose(new.values, expected, atol=1e-13)


def test_resampling_at_the_keys_own_times_returns_the_keys():
    rng = np.random.default_rng(32)
    times = np.arange(9) / 4.0                         # on a 4 fps grid
    keys = random_unit(rng, 9)
    vectors = rng.normal(size=(9, 3))
    clip = Clip("c", [Track("a", "rotation", times, keys), Track("a", "translation", times, vectors)])
    for method in ("auto", "slerp", "squad", "step"):
        out = resample_clip(clip, fps=4, method=method)
        np.testing.assert_array_equal(out.tracks[0].times, times)
        assert same_rotation_error(out.tracks[0].values, keys) < 1e-14
        np.testing.assert_allclose(out.tracks[1].values, vectors, atol=1e-14)


def test_resample_clip_range_options_and_clamping():
    rng = np.random.default_rng(33)
    clip = mixed_clip(rng)
    inside = resample_clip(clip, fps=5, start=0.5, end=1.0)
    np.testing.assert_array_equal(inside.tracks[0].times, np.append(0.5 + np.arange(3) / 5, 1.0))
    with pytest.warns(ClampWarning, match=r"clip 'Walk': the range \[-1, 3\] s reaches outside the keys"):
        wide = resample_clip(clip, fps=2, start=-1.0, end=3.0)
    np.testing.assert_allclose(wide.tracks[1].values[0], clip.tracks[1].values[0])
    np.testing.assert_allclose(wide.tracks[1].values[-1], clip.tracks[1].values[-1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        resample_clip(clip, fps=5)                     # the default range never warns


def test_resample_clip_bad_options():
    clip = mixed_clip(np.random.default_rng(34))
    with pytest.raises(InputError, match=r"unknown method 'cubic'; expected one of auto, slerp, squad, step"):
        resample_clip(clip, fps=30, method="cubic")
    with pytest.raises(InputError, match=r"expected `fps` to be finite and positive, got 0"):
        resample_clip(clip, fps=0)
    with pytest.raises(InputError, match=r"expected `start` <= `end`"):
        resample_clip(clip, fps=30, start=2.0, end=1.0)


def test_resample_clip_zero_rotation_names_its_source():
    tracks = [Track("a", "rotation", [0.0, 1.0], [[1.0, 0, 0, 0], [0.0, 0, 0, 0]], where="walk.csv")]
    with pytest.raises(InputError, match=r"^walk\.csv: expected `rotation values\[0\]` to have non-zero norms"):
        resample_clip(Clip("c", tracks), fps=10)


def test_resample_clip_without_tracks():
    out = resample_clip(Clip("empty", [], {"a": 1}), fps=30)
    assert out.tracks == [] and out.meta == {"a": 1, "resampled": True, "fps": 30.0}


def test_sample_tracks_keys_whose_squared_norm_overflows():
    unit = np.array([[1.0, 0, 0, 0], [0.6, 0.8, 0, 0], [0.6, 0, 0.8, 0]])
    times = [np.array([0.0, 1.0, 2.0])]
    frames = np.linspace(0, 2, 9)
    for method in ("slerp", "squad", "step"):
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)               # no overflow inside
            with pytest.warns(RenormalizedWarning, match=r"3 of the `key_quats` are not unit"):
                out = sample_tracks(times, [unit * 1e300], frames, method=method)
        np.testing.assert_allclose(out, sample_tracks(times, [unit], frames, method=method), atol=1e-15)


@pytest.mark.parametrize("method", ["slerp", "squad", "step"])
@pytest.mark.parametrize("shape", [(40, 100, 300, "gathered"), (3, 50, 750, "short runs"),
                                   (3, 50, 5000, "long runs")])       # 0.75, 15 and 100 samples per segment
@pytest.mark.parametrize("group_samples", [3000, 10**9])     # groups of tracks shared, or one table's tiles
def test_sample_tracks_threads_give_bit_identical_results(monkeypatch, method, shape, group_samples):
    tracks, keys, frames, tiles = shape
    monkeypatch.setattr(curves.rotations, "GROUP_SAMPLES", group_samples)
    rng = np.random.default_rng(61)
    key_times, key_quats = zip(*(random_track(rng, keys, start=rng.uniform(0, 1), spread=(0.01, 0.03))
                                 for _ in range(tracks)))
    grid = np.linspace(-0.5, 0.02 * keys + 1.0, frames)
    # small blocks, groups and threshold: many chunks on a small problem
    monkeypatch.setattr(curves.threads, "THREAD_MIN_WORK", 1000)
    monkeypatch.setattr(curves.batch, "BLOCK_SAMPLES", 512)
    monkeypatch.setattr(curves.batch, "BLOCK_KEYS", 64)
    used = []
    real = curves._run_chunks

    def spy(tasks, work):
        used.append((len(tasks), work, curves.thread_count()))
        return real(tasks, work)

    monkeypatch.setattr(curves.threads, "_run_chunks", spy)
    monkeypatch.setenv("QUATANIM_THREADS", "1")
    single = sample_tracks(list(key_times), list(key_quats), grid, method=method)
    monkeypatch.setenv("QUATANIM_THREADS", "2")
    threaded = sample_tracks(list(key_times), list(key_quats), grid, method=method)
    assert np.array_equal(single, threaded)
    # gathered tiles and groups are shared between threads; repeated tiles only with long runs
    # (np.repeat holds the GIL), and not inside sample_keys' groups, which stay in the calling
    # thread then (BLOCK_KEYS = 64 makes three of slerp's and squad's 150 keys, too few for
    # threaded table groups)
    shared = any(count > 1 and threads == 2 and work >= curves.threads.THREAD_MIN_WORK for count, work, threads in used)
    assert shared == (tiles == "gathered" or (tiles == "long runs" and method == "step"))
    # and against the per-track curve
    reference = {"slerp": Slerp, "squad": Squad, "step": Step}[method]
    for track in (0, tracks - 1):
        np.testing.assert_allclose(threaded[:, track], reference(key_times[track], key_quats[track])(grid),
                                   rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", ["slerp", "squad"])
def test_one_long_track_shares_its_repeated_tiles_between_threads(monkeypatch, method):
    """One track with many samples per segment (W1's shape): the repeated tiles run in two
    threads, with results bit-identical to one thread."""
    rng = np.random.default_rng(62)
    times, keys = random_track(rng, 60, spread=(0.5, 1.5))
    grid = np.linspace(-1.0, times[-1] + 1.0, 40 * 60)               # 40 samples per segment
    monkeypatch.setattr(curves.threads, "THREAD_MIN_WORK", 1000)
    monkeypatch.setattr(curves.batch, "BLOCK_SAMPLES", 128)
    used = []
    real = curves._run_chunks
    monkeypatch.setattr(curves.threads, "_run_chunks", lambda tasks, work: used.append((len(tasks), work)) or real(tasks, work))
    monkeypatch.setenv("QUATANIM_THREADS", "1")
    single = sample_tracks([times], [keys], grid, method=method)
    monkeypatch.setenv("QUATANIM_THREADS", "2")
    used.clear()
    threaded = sample_tracks([times], [keys], grid, method=method)
    assert np.array_equal(single, threaded)
    assert (-(-grid.size // (4 * 128)), grid.size) in used          # tiles of GATHER_BLOCKS x BLOCK_SAMPLES
    curve = Slerp if method == "slerp" else Squad
    np.testing.assert_allclose(threaded[:, 0], curve(times, keys)(grid), rtol=0, atol=1e-14)


def test_scratch_buffers_are_per_thread_reused_and_capped(monkeypatch):
    import threading
    monkeypatch.setattr(curves.threads, "SCRATCH_KEEP", 1000)
    first = curves._scratch("test", 10)
    again = curves._scratch("test", 900)
    assert first.size == 10 and again.size == 900 and np.shares_memory(first, again)     # reused
    assert not np.shares_memory(curves._scratch("other", 10), again)                    # one per name
    big = curves._scratch("test", 1001)
    assert big.size == 1001 and not np.shares_memory(big, again)                       # above the cap: fresh
    assert np.shares_memory(curves._scratch("test", 5), again)                         # and not kept
    seen = []
    thread = threading.Thread(target=lambda: seen.append(curves._scratch("test", 10)))
    thread.start()
    thread.join()
    assert not np.shares_memory(seen[0], again)                                        # one per thread


def test_thread_count_reads_the_environment(monkeypatch):
    import os
    monkeypatch.delenv("QUATANIM_THREADS", raising=False)
    assert curves.thread_count() == max(1, min(2, os.cpu_count() or 1))
    for value, expected in (("1", 1), ("3", 3), ("0", 1), ("many", 1), (" 2 ", 2)):
        monkeypatch.setenv("QUATANIM_THREADS", value)
        assert curves.thread_count() == expected


def test_threaded_chunks_run_every_task_once_and_propagate_errors(monkeypatch):
    monkeypatch.setenv("QUATANIM_THREADS", "2")
    monkeypatch.setattr(curves.threads, "THREAD_MIN_WORK", 1)
    calls = []
    assert curves._run_chunks([lambda i=i: calls.append(i) or i * i for i in range(50)], 10) == \
        [i * i for i in range(50)]
    assert sorted(calls) == list(range(50))

    def boom():
        raise ValueError("tile failed")

    with pytest.raises(ValueError, match="tile failed"):
        curves._run_chunks([boom] + [lambda: 1] * 20, 10)
    with pytest.raises(ValueError, match="tile failed"):
        curves._run_chunks([lambda: 1] * 20 + [boom], 10)


def test_threaded_sampling_in_a_forked_child(monkeypatch):
    import multiprocessing
    import os
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork on this platform")
    monkeypatch.setenv("QUATANIM_THREADS", "2")
    monkeypatch.setattr(curves.threads, "THREAD_MIN_WORK", 1)
    assert curves._run_chunks([lambda i=i: i for i in range(10)], 10) == list(range(10))   # pool exists
    import time
    pid = os.fork()
    if pid == 0:                                          # the child: must not hang on the parent's pool
        ok = False
        try:
            ok = curves._run_chunks([lambda i=i: i for i in range(10)], 10) == list(range(10))
        finally:
            os._exit(0 if ok else 1)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            assert os.waitstatus_to_exitcode(status) == 0
            return
        time.sleep(0.05)
    os.kill(pid, 9)
    pytest.fail("threaded sampling hung in a forked child")
