"""Tests for quatanim.plot.motion: per-pixel extremes, hierarchy order, how much each node turns (no drawing)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quatanim.errors import InputError
from quatanim.plot import most_moving, node_motion, node_order, pixel_extremes, select_track
from quatanim.plot import motion as motion_module
from quatanim.plot.motion import PASS_SAMPLES, column_edges, interval_extremes, strips_of, window_of
from quatanim.track import Asset, Clip, Track

from quat_helpers import from_scipy


def about(axis, degrees):
    """Rotations by ``degrees`` about ``axis`` (scalar first), from scipy."""
    rotvecs = np.radians(np.asarray(degrees, dtype=float))[:, None] * np.asarray(axis, dtype=float)
    return from_scipy(Rotation.from_rotvec(rotvecs).as_quat())


# --------------------------------------------------------------------------- pixel extremes


def reference_extremes(times, values, edges):
    """Per column, min and max of the polyline through the samples (held outside them), column by column.

    The polyline's extremes over [a, b] are at its vertices inside and at a and b, so evaluating it there
    (np.interp) is exact; nothing is shared with the code under test.
    """
    low = np.empty((values.shape[0], edges.size - 1))
    high = np.empty_like(low)
    for row in range(values.shape[0]):
        for column in range(edges.size - 1):
            a, b = edges[column], edges[column + 1]
            points = np.concatenate([[a, b], times[(times >= a) & (times <= b)]])
            curve = np.interp(points, times, values[row])
            low[row, column], high[row, column] = curve.min(), curve.max()
    return low, high


def test_pixel_extremes_by_hand():
    times = np.array([0.0, 1.0, 1.2, 3.0])
    values = np.array([[0.0, 10.0, -2.0, 4.0]])
    low, high = pixel_extremes(times, values, np.array([0.0, 0.5, 1.5, 2.0, 4.0]))
    # [0, .5]: the line 0 -> 5; [.5, 1.5]: 5, the spike 10, the dip -2, then toward 4 (-2 + 0.3/1.8 * 6 = -1);
    # [1.5, 2]: -1 -> 2/3 (= -2 + 0.8 / 1.8 * 6); [2, 4]: up to 4, held after 3 s.
    np.testing.assert_allclose(low, [[0.0, -2.0, -1.0, -2 + 0.8 / 1.8 * 6]], atol=1e-12)
    np.testing.assert_allclose(high, [[5.0, 10.0, -2 + 0.8 / 1.8 * 6, 4.0]], atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(samples=st.integers(1, 60), columns=st.integers(1, 40), rows=st.integers(1, 3), seed=st.integers(0, 2**31))
def test_pixel_extremes_match_the_polyline(samples, columns, rows, seed):
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.01, 1.0, samples))
    values = rng.normal(size=(rows, samples))
    lo, hi = times[0] - rng.uniform(0, 1), times[-1] + rng.uniform(0, 1)
    edges = np.linspace(lo, hi, columns + 1) if rng.random() < 0.5 else np.linspace(times[0], times[-1] + 1e-9,
                                                                                    columns + 1)
    low, high = pixel_extremes(times, values, edges)
    expected_low, expected_high = reference_extremes(times, values, edges)
    np.testing.assert_allclose(low, expected_low, atol=1e-12)
    np.testing.assert_allclose(high, expected_high, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(intervals=st.integers(1, 60), columns=st.integers(1, 40), seed=st.integers(0, 2**31))
def test_interval_extremes_take_every_interval_overlapping_a_column(intervals, columns, seed):
    rng = np.random.default_rng(seed)
    bounds = np.cumsum(rng.uniform(0.01, 1.0, intervals + 1))
    values = rng.normal(size=(2, intervals))
    edges = np.linspace(bounds[0] - rng.uniform(0, 1), bounds[-1] + rng.uniform(0, 1), columns + 1)
    if rng.random() < 0.3:  # edges on interval bounds
        edges = bounds[::max(1, intervals // max(1, columns))]
        if edges.size < 2:
            return
    low, high = interval_extremes(bounds, values, edges)
    for column in range(edges.size - 1):
        a, b = edges[column], edges[column + 1]
        overlap = (bounds[:-1] < b) & (bounds[1:] > a)  # a positive time in common
        held = values[:, overlap]
        if a < bounds[0]:
            held = np.column_stack([held, values[:, :1]])
        if b > bounds[-1]:
            held = np.column_stack([held, values[:, -1:]])
        np.testing.assert_array_equal(low[:, column], held.min(axis=1))
        np.testing.assert_array_equal(high[:, column], held.max(axis=1))


def test_pixel_extremes_keep_a_spike_narrower_than_a_pixel_and_skip_nan():
    times = np.linspace(0.0, 10.0, 100_001)
    values = np.zeros((2, times.size))
    values[0, 54_321] = 7.0  # one sample in 100,000
    values[1, ::10] = np.nan  # STEP jumps: left out
    values[1, 5] = 3.0
    low, high = pixel_extremes(times, values, column_edges((0.0, 10.0), 100))
    assert high.shape == (2, 100)
    assert high[0].max() == 7.0 and int(np.argmax(high[0])) == 54  # 5.4321 s is in the 55th column
    assert np.count_nonzero(high[0]) == 1 and not np.any(low[0])
    assert high[1, 0] == 3.0 and np.all(np.isfinite(high[1])) and np.all(high[1, 1:] == 0.0)


# --------------------------------------------------------------------------- hierarchy order


def test_node_order_parents_before_children_with_depths():
    # hips > spine > chest > (neck > head, arm); hips > leg; listed out of order, a parent after its child.
    names = ["chest", "leg", "head", "hips", "neck", "spine", "arm"]
    parents = [5, 3, 4, -1, 0, 3, 0]
    targets = ["head", "arm", "hips", "leg", "chest", "prop", "neck"]  # spine is not animated; prop has no node
    order, depths = node_order(targets, (names, parents))
    rows = [targets[i] for i in order]
    # Depth first from the root, children in the order of the nodes (hips: leg (1) before spine (5); chest:
    # neck (4) before arm (6)); the node without a place in the hierarchy last.
    assert rows == ["hips", "leg", "chest", "neck", "head", "arm", "prop"]
    # Depth counts shown ancestors only: spine is not a row, so chest sits right under hips.
    assert depths == [0, 1, 1, 2, 3, 2, 0]


def test_node_order_without_hierarchy_and_with_a_cycle():
    assert node_order(["b", "a"]) == ([0, 1], [0, 0])
    # a <-> b point at each other (a broken file): every row appears once, nothing loops.
    order, depths = node_order(["a", "b", "c"], (["a", "b", "c"], [1, 0, -1]))
    assert sorted(order) == [0, 1, 2] and len(depths) == 3


def test_node_order_of_a_deep_chain_needs_no_recursion():
    count = 5000
    order, depths = node_order([f"j{i}" for i in range(count)], ([f"j{i}" for i in range(count)],
                                                                  [i - 1 for i in range(count)]))
    assert order == list(range(count)) and depths == list(range(count))


# --------------------------------------------------------------------------- motion


def test_total_rotation_and_speed_of_slerp_tracks():
    times = np.linspace(0.0, 2.0, 21)
    turning = Track("arm", "rotation", times, about([0, 0, 1], 90.0 * times))  # 90 °/s about z
    still = Track("hips", "rotation", times, about([1, 0, 0], np.full(times.size, 30.0)))
    rng = np.random.default_rng(7)
    wobbling = Track("head", "rotation", times, from_scipy(Rotation.random(times.size, random_state=rng).as_quat()))
    edges = column_edges((0.0, 2.0), 47)  # no edge on a key time but the ends
    totals, low, high = node_motion([turning, still, wobbling], (0.0, 2.0), edges)
    # A slerp moves along each key-to-key arc at constant speed: its path length is the sum of those arcs.
    keys = Rotation.from_quat(wobbling.values[:, [1, 2, 3, 0]])
    arcs = np.degrees((keys[:-1].inv() * keys[1:]).magnitude())
    np.testing.assert_allclose(totals, [180.0, 0.0, arcs.sum()], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(low[0], 90.0, rtol=1e-9)
    np.testing.assert_allclose(high[0], 90.0, rtol=1e-9)
    np.testing.assert_allclose(high[1], 0.0, atol=1e-9)
    # The wobbling track's speed per key interval is its arc / 0.1 s; each column (0.043 s) spans one or two.
    speeds = arcs / 0.1
    for column in range(47):
        a, b = edges[column], edges[column + 1]
        touched = speeds[(times[:-1] < b) & (times[1:] > a)]
        assert low[2, column] == pytest.approx(touched.min(), rel=1e-9)
        assert high[2, column] == pytest.approx(touched.max(), rel=1e-9)


def test_step_tracks_turn_by_their_jumps_and_have_no_speed_between_keys():
    times = np.array([0.0, 1.0, 2.0])
    track = Track("door", "rotation", times, about([0, 1, 0], [0.0, 40.0, 50.0]), interpolation="STEP")
    totals, low, high = node_motion([track], (0.0, 2.0), column_edges((0.0, 2.0), 40))
    assert totals[0] == pytest.approx(50.0, rel=1e-9)
    assert np.nanmax(high) == 0.0  # the jumps are left out of the speed (no 40° / 0.06 s spike) ...
    assert np.flatnonzero(np.isnan(high[0])).tolist() == [20, 39]  # ... and the pixels of the jumps (1, 2 s) have none
    assert np.all(low == 0.0)


def test_window_counts_only_the_motion_inside_it():
    times = np.linspace(0.0, 4.0, 41)
    early = Track("early", "rotation", times, about([0, 0, 1], np.minimum(times, 1.0) * 100.0))  # 100° by 1 s
    late = Track("late", "rotation", times, about([1, 0, 0], np.maximum(times - 2.0, 0.0) * 30.0))  # 60° after 2 s
    assert most_moving([late, early]) == 1
    assert most_moving([late, early], start=1.5) == 0
    totals, _, _ = node_motion([early, late], window_of([early], 0.5, 3.0))
    np.testing.assert_allclose(totals, [50.0, 30.0], rtol=1e-9)


def test_select_track_defaults_to_the_node_that_turns_most():
    times = np.linspace(0.0, 1.0, 5)
    tracks = [Track("root", "rotation", times, about([0, 0, 1], np.zeros(5))),
              Track("root", "translation", times, np.zeros((5, 3))),
              Track("wrist", "rotation", times, about([0, 1, 0], 80.0 * times)),
              Track("elbow", "rotation", times, about([1, 0, 0], 20.0 * times))]
    asset = Asset([Clip("wave", tracks)], "wave.csv", "csv")
    assert select_track(asset)[1].target == "wrist"
    assert select_track(asset, node="root")[1].target == "root"
    assert select_track(asset, end=0.5)[1].target == "wrist"


def test_node_motion_plays_a_bounded_number_of_samples_at_once(monkeypatch):
    """100,000 keys per track: each call of the curve engine plays at most PASS_SAMPLES samples (or one track)."""
    import quatanim.resample

    frames = 100_000
    times = np.arange(frames) / 60.0
    tracks = [Track(f"j{i}", "rotation", times, about([0, 0, 1], (i + 1) * np.sin(times)), where="big")
              for i in range(4)]
    calls = []
    play = quatanim.resample.play_tracks

    def counting(tracks, times, **kwargs):
        calls.append((len(tracks), np.asarray(times).size))
        return play(tracks, times, **kwargs)

    monkeypatch.setattr(quatanim.resample, "play_tracks", counting)
    edges = column_edges(window_of(tracks), 800)
    totals, low, high = node_motion(tracks, window_of(tracks), edges)
    assert high.shape == (4, 800)  # a pixel column each, whatever the number of frames
    assert all(size <= motion_module.MAX_SAMPLES + 2 for _, size in calls)
    assert all(count * size <= max(PASS_SAMPLES, size) for count, size in calls)
    assert sum(count for count, _ in calls) == 4
    assert int(np.argmax(totals)) == 3


def test_strips_of_checks_shapes_and_picks_the_largest_row():
    times = np.array([0.0, 1.0, 2.0])
    strips = strips_of(["a", "b"], [0, 1], times, [np.zeros(3), np.array([0.0, 2.0, 0.0])],
                       column_edges((0.0, 2.0), 4), "error", "units", tolerance=1.0)
    assert strips.chosen == 1 and strips.peaks.tolist() == [0.0, 2.0] and strips.window == (0.0, 2.0)
    with pytest.raises(InputError, match=r"expected each row of values to have shape \(3,\)"):
        strips_of(["a"], [0], times, [np.zeros(4)], column_edges((0.0, 2.0), 4), "error", "units")
    with pytest.raises(InputError, match="one row of values and one depth per node"):
        strips_of(["a", "b"], [0], times, np.zeros((2, 3)), column_edges((0.0, 2.0), 4), "error", "units")
    assert math.isclose(column_edges((1.0, 1.0), 2)[-1], 1.5)  # a single instant is widened


def test_a_window_beyond_the_keys_is_split_like_a_key_interval():
    from quatanim.plot import compute, sample_times

    grid = sample_times([np.array([1.0, 2.0])], 4, 0.0, 3.0, per_interval=4)
    np.testing.assert_allclose(grid, np.arange(13) * 0.25, atol=1e-15)
    # Held beyond its keys, the curve does not turn: its speed is 0 from the last key on, with no ramp.
    track = Track("arm", "rotation", [0.0, 1.0], about([0, 0, 1], [0.0, 60.0]))
    series = compute(track, methods=("slerp",), end=2.0).by_label("slerp")
    after = series.speed_times > 1.0
    np.testing.assert_allclose(series.speed[~after], 60.0, rtol=1e-9)
    np.testing.assert_allclose(series.speed[after], 0.0, atol=1e-9)
