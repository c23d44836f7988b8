"""Tests for the point evaluation of quatanim.curves batches (what reduction, check and plot use).

``Batch.evaluate`` at (segment, parameter) and (segment, time) points, ``segment_at``,
``evaluate_times``, ``derivative``, ``build_batch`` and ``segment_windows``. References:
scipy's ``Slerp``, the glTF specification's Hermite written out here, closed forms
(a steady turn about one axis), and the batches' own ``sample`` for agreement of the two
evaluation paths.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.spatial.transform import Slerp as ScipySlerp

from quatanim import curves


def random_track(rng, n):
    times = np.cumsum(rng.uniform(0.05, 0.4, n))
    quats = rng.normal(size=(n, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    steps = Rotation.from_rotvec(rng.normal(scale=0.4, size=(n, 3)))
    walk = Rotation.from_quat(quats[0, [1, 2, 3, 0]])
    out = [walk]
    for step in steps[1:]:
        out.append(step * out[-1])
    quats = np.array([r.as_quat()[[3, 0, 1, 2]] for r in out])
    quats[rng.random(n) < 0.3] *= -1                       # stored in either hemisphere
    return times, quats


def flat(tracks):
    times = np.concatenate([t for t, _ in tracks])
    values = np.concatenate([q for _, q in tracks]).T.copy()
    offsets = np.concatenate(([0], np.cumsum([t.size for t, _ in tracks])))
    return times, values, offsets


def angle(p, q):
    """Geodesic angle between rotations (rows), q ≡ -q."""
    d = np.abs(np.sum(p * q, axis=-1))
    return 2 * np.arccos(np.minimum(d, 1.0))


def test_evaluate_at_segment_parameters_matches_scipy_slerp():
    rng = np.random.default_rng(1)
    tracks = [random_track(rng, n) for n in (5, 9, 2)]
    times, values, offsets = flat(tracks)
    batch = curves.build_batch("slerp", times, values, offsets)
    for i, (t, q) in enumerate(tracks):
        segments = np.repeat(np.arange(offsets[i], offsets[i + 1] - 1), 7)
        u = np.tile(np.linspace(0, 1, 7), t.size - 1)
        ours = batch.evaluate(segments, u)
        local = segments - offsets[i]
        expected = ScipySlerp(t, Rotation.from_quat(q[:, [1, 2, 3, 0]]))(
            t[local] + u * (t[local + 1] - t[local])).as_quat()[:, [3, 0, 1, 2]]
        assert ours.shape == (segments.size, 4)
        assert angle(ours, expected).max() < 1e-7           # arccos-based angle: ~1e-8 resolution


def test_evaluate_times_equals_sample_for_every_kind():
    rng = np.random.default_rng(2)
    tracks = [random_track(rng, n) for n in (6, 1, 4)]
    times, values, offsets = flat(tracks)
    tangents = rng.normal(size=values.shape)
    frames = np.linspace(-0.5, times.max() + 0.5, 301)
    for kind in curves.KINDS:
        batch = curves.build_batch(kind, times, values, offsets, in_tangents=tangents, out_tangents=-tangents)
        sampled = batch.sample(frames)                      # (m, tracks, 4)
        for track in range(3):
            ours = batch.evaluate_times(np.full(frames.size, track), frames)
            np.testing.assert_allclose(ours, sampled[:, track], rtol=0, atol=1e-14, err_msg=kind)


def test_segment_at_clamps_to_the_track_and_finds_keys_exactly():
    times = np.array([0.0, 1.0, 2.0, 5.0, 7.0, 9.0])
    offsets = np.array([0, 3, 4, 6])                         # tracks of 3, 1 and 2 keys
    batch = curves.build_batch("linear", times, np.ones((1, 6)), offsets)
    tracks = np.array([0, 0, 0, 0, 0, 1, 1, 2, 2, 2])
    at = np.array([-1.0, 0.0, 1.0, 1.5, 3.0, 4.0, 6.0, 6.0, 7.5, 10.0])
    assert batch.segment_at(tracks, at).tolist() == [0, 0, 1, 1, 1, 3, 3, 4, 4, 4]


def test_step_segments_end_on_the_next_key():
    times = np.array([0.0, 1.0, 2.0])
    values = np.array([[0.0, 5.0, 7.0]])
    batch = curves.build_batch("step", times, values, np.array([0, 3]))
    assert batch.evaluate([0, 0, 0, 1, 2], [0.0, 0.999, 1.0, 1.0, 1.0])[:, 0].tolist() == [0, 0, 5, 7, 7]
    assert batch.evaluate([0, 0, 1], times=[0.5, 1.0, 3.0])[:, 0].tolist() == [0, 5, 7]


def spec_hermite(times, values, b, a, k, s):
    """glTF CUBICSPLINE on interval k at s, as the specification writes it."""
    td = times[k + 1] - times[k]
    return ((2 * s**3 - 3 * s**2 + 1)[:, None] * values[k] + (td * (s**3 - 2 * s**2 + s))[:, None] * b[k]
            + (-2 * s**3 + 3 * s**2)[:, None] * values[k + 1] + (td * (s**3 - s**2))[:, None] * a[k + 1])


def test_hermite_points_and_derivatives_match_the_specification():
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.2, 1.0, 6))
    values, a, b = rng.normal(size=(3, 6, 3))
    batch = curves.build_batch("hermite", times, values.T.copy(), np.array([0, 6]),
                               in_tangents=a.T.copy(), out_tangents=b.T.copy())
    k = np.repeat(np.arange(5), 9)
    s = np.tile(np.linspace(0, 1, 9), 5)
    np.testing.assert_allclose(batch.evaluate(k, s), spec_hermite(times, values, b, a, k, s), atol=1e-12)
    # at every key the one-sided derivatives are the stored tangents: b_k leaving, a_k arriving
    keys = np.arange(5)
    right = batch.derivative(keys, times[keys], np.ones(5))
    left = batch.derivative(keys, times[keys + 1], -np.ones(5))
    np.testing.assert_allclose(right, b[:5], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(left, a[1:], rtol=1e-6, atol=1e-6)


def test_slerp_derivative_is_the_closed_form_of_a_steady_turn():
    # 1.2 rad about z over 2 s: q(t) = (cos(0.3 t), 0, 0, sin(0.3 t)), q'(t) = 0.3 (-sin, 0, 0, cos)
    times = np.array([0.0, 2.0])
    keys = np.array([[1.0, 0, 0, 0], [np.cos(0.6), 0, 0, np.sin(0.6)]])
    batch = curves.build_batch("slerp", times, keys.T.copy(), np.array([0, 2]))
    t = np.array([0.0, 0.7, 2.0])
    expected = 0.3 * np.stack([-np.sin(0.3 * t), 0 * t, 0 * t, np.cos(0.3 * t)], axis=1)
    for side in (-1, 0, 1):
        np.testing.assert_allclose(batch.derivative(np.zeros(3, dtype=int), t, np.full(3, side)), expected,
                                   atol=1e-8)


@pytest.mark.parametrize("kind", ["squad", "cubic", "slerp", "hermite-normalized"])
def test_batches_of_segment_windows_play_those_segments_as_the_whole_tracks(kind):
    rng = np.random.default_rng(4)
    tracks = [random_track(rng, n) for n in (7, 2, 5)]
    times, values, offsets = flat(tracks)
    tangents = rng.normal(size=values.shape) * 0.1
    whole = curves.build_batch(kind, times, values, offsets, in_tangents=tangents, out_tangents=tangents)
    chosen = np.array([0, 3, 5, 7, 10])                      # first, middle and last segments of tracks
    keys, windows, first = curves.segment_windows(offsets, chosen, curves.NEIGHBOURS[kind])
    part = curves.build_batch(kind, times[keys], values[:, keys], windows,
                              in_tangents=tangents[:, keys], out_tangents=tangents[:, keys])
    u = np.linspace(0, 1, 11)
    for segment, local in zip(chosen, first):
        ours = part.evaluate(np.full(u.size, local), u)
        theirs = whole.evaluate(np.full(u.size, segment), u)
        if kind in ("cubic",):
            np.testing.assert_allclose(ours, theirs, atol=1e-13)
        else:
            assert angle(ours, theirs).max() < 1e-7


def test_build_batch_rejects_unknown_kinds_and_missing_tangents():
    with pytest.raises(ValueError, match="unknown curve kind"):
        curves.build_batch("bezier", np.zeros(1), np.zeros((4, 1)), np.array([0, 1]))
    with pytest.raises(ValueError, match="tangents"):
        curves.build_batch("hermite", np.zeros(1), np.zeros((4, 1)), np.array([0, 1]))
