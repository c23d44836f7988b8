"""quatanim.curves.three: the keys as three.js r187 plays them, against values derived by hand from
three's source (``Quaternion.slerpFlat``, ``LinearInterpolant``, ``DiscreteInterpolant``,
``GLTFCubicSplineInterpolant``, ``Interpolant.evaluate``). The comparison with three.js itself is
``tests/test_three_player.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from quatanim.curves import THREE_KINDS, three_sample
from quatanim.resample import play_tracks
from quatanim.track import Track
from quat_helpers import rotation_error

#: 1 + 2^-10: exact in float32, so the hand-derived values need no rounding of the keys.
S = 1.0009765625


def play(kind, times, keys, frames, **tangents):
    """One track: keys (n, k) -> (m, k)."""
    keys = np.asarray(keys, dtype=float)
    tangents = {name: np.asarray(v, dtype=float).T for name, v in tangents.items()}
    return three_sample(kind, np.asarray(times, dtype=float), keys.T, np.array([0, len(keys)]),
                        np.asarray(frames, dtype=float), **tangents)[:, 0]


def test_the_slerp_branch_keeps_a_non_unit_norm():
    # identity and S x (half turn about z): dot 0 < 0.9995, theta = pi/2; at alpha 1/2 both weights are
    # sin(pi/4) / sin(pi/2) = sqrt(1/2), and nothing normalises the sum
    played = play("slerp", [0.0, 1.0], [[1, 0, 0, 0], [0, 0, 0, S]], [0.5])[0]
    half = math.sqrt(0.5)
    np.testing.assert_allclose(played, [half, 0, 0, S * half], rtol=0, atol=1e-15)
    assert np.linalg.norm(played) == pytest.approx(math.sqrt(0.5 + 0.5 * S * S), abs=1e-15)


def test_the_lerp_branch_normalises():
    # two keys of norm S, 0.02 rad apart about x: dot = S^2 cos(0.01) >= 0.9995, so lerp then 1/sqrt
    angle = 0.02
    keys = S * np.array([[1, 0, 0, 0], [math.cos(angle / 2), math.sin(angle / 2), 0, 0]])
    keys = keys.astype(np.float32).astype(float)
    played = play("slerp", [0.0, 2.0], keys, [1.0])[0]
    mid = (keys[0] + keys[1]) / 2
    np.testing.assert_allclose(played, mid / np.linalg.norm(mid), rtol=0, atol=1e-15)
    assert np.linalg.norm(played) == pytest.approx(1.0, abs=1e-15)


def test_identical_keys_and_the_ends_copy_the_key_as_stored():
    key = [S, 0.0, 0.0, 0.0]
    played = play("slerp", [0.0, 1.0, 2.0], [key, key, [1, 0, 0, 0]], [-1.0, 0.0, 0.5, 2.0, 3.0])
    np.testing.assert_array_equal(played, [key, key, key, [1, 0, 0, 0], [1, 0, 0, 0]])


def test_a_flipped_key_takes_the_short_way():
    # q1 = -(cos 30, sin 30 about z): dot = -cos 30 < 0, so q1 is negated; alpha 1/2 is the 30 degree turn
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    played = play("slerp", [0.0, 1.0], [[1, 0, 0, 0], [-c, 0, 0, -s]], [0.5])[0]
    expected = [math.cos(math.radians(15)), 0, 0, math.sin(math.radians(15))]
    np.testing.assert_allclose(played, expected, rtol=0, atol=1e-7)  # float32 keys


def test_keys_are_float32():
    played = play("linear", [0.0, 1.0], [[0.1, 0, 0], [0.1, 0, 0]], [0.5])[0]
    assert played[0] == float(np.float32(0.1)) != 0.1


def test_the_segment_is_t0_le_t_lt_t1_and_step_holds_the_key_before():
    times = [0.0, 1.0, 2.0]
    keys = [[0.0], [10.0], [20.0]]
    np.testing.assert_array_equal(play("step", times, keys, [-1, 0, 0.99, 1.0, 1.5, 2.0, 5.0])[:, 0],
                                  [0, 0, 0, 10, 10, 20, 20])
    # LinearInterpolant: v0 (1 - a) + v1 a
    np.testing.assert_allclose(play("linear", times, keys, [0.25, 1.0, 1.75])[:, 0], [2.5, 10, 17.5], atol=1e-12)


def test_cubicspline_is_the_hermite_form_and_normalised_for_rotations():
    # p0 = 0, p1 = 1, out-tangent of key 0 = 2 /s, in-tangent of key 1 = 4 /s, td = 2 s; at p = 1/2:
    # s0 = 1/2, s1 = 1/8, s2 = 1/2, s3 = -1/8 -> 0 + 1/8 * 4 + 1/2 - 1/8 * 8 = 0
    value = play("hermite", [0.0, 2.0], [[0.0], [1.0]], [1.0], in_tangents=[[0.0], [4.0]],
                 out_tangents=[[2.0], [0.0]])[0, 0]
    assert value == pytest.approx(0.0, abs=1e-15)
    keys = [[S, 0, 0, 0], [0, 0, 0, S]]
    zero = np.zeros((2, 4))
    rotation = play("hermite-normalized", [0.0, 1.0], keys, [0.5], in_tangents=zero, out_tangents=zero)[0]
    np.testing.assert_allclose(rotation, [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], atol=1e-15)
    # at a key it copies the value as stored (copySampleValue_ does not normalise)
    np.testing.assert_array_equal(play("hermite-normalized", [0.0, 1.0], keys, [1.0], in_tangents=zero,
                                       out_tangents=zero)[0], keys[1])


def test_many_tracks_in_one_call_equal_one_track_at_a_time():
    rng = np.random.default_rng(7)
    tracks = [(np.sort(rng.choice(np.arange(40) / 10, size=n, replace=False)), rng.normal(size=(n, 4)))
              for n in (1, 2, 5, 9)]
    frames = np.linspace(-0.5, 4.5, 31)
    times = np.concatenate([t for t, _ in tracks])
    values = np.concatenate([v for _, v in tracks]).T
    offsets = np.cumsum([0] + [len(t) for t, _ in tracks])
    together = three_sample("slerp", times, values, offsets, frames)
    for j, (t, v) in enumerate(tracks):
        np.testing.assert_array_equal(together[:, j], play("slerp", t, v, frames))


def test_unknown_kind_and_missing_tangents_raise():
    with pytest.raises(ValueError, match="expected one of"):
        play("squad", [0.0, 1.0], [[1, 0, 0, 0]] * 2, [0.5])
    with pytest.raises(ValueError, match="tangents"):
        play("hermite", [0.0, 1.0], [[1.0]] * 2, [0.5])
    assert "squad" not in THREE_KINDS


def _unit(rng_values):
    q = np.asarray(rng_values, dtype=float)
    return q / np.linalg.norm(q)


quaternions = st.lists(st.floats(-1, 1, allow_nan=False), min_size=4, max_size=4).filter(
    lambda q: np.linalg.norm(q) > 0.1).map(_unit)


@settings(max_examples=200, deadline=None)
@given(quaternions, quaternions, st.floats(0, 1))
def test_unit_keys_play_as_the_normalised_player_within_1e_6(a, b, alpha):
    # unit keys (rounded to float32: |q| = 1 +- 1e-7): both branches of slerpFlat agree with the
    # specification's slerp, far apart or near; not half a turn apart (|a . b| ~ 0), where the way round is a
    # coin toss decided by the sign of a dot product that float32 keys may round to zero
    assume(abs(float(np.dot(a, b))) > 1e-3)
    track = Track("n", "rotation", [0.0, 1.0], [a, b])
    three, = play_tracks([track], [alpha], player="three")
    spec, = play_tracks([track], [alpha])
    assert rotation_error(three, spec) < 1e-6  # q and -q: quatanim unflips the second key, three.js at t1
