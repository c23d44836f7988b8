"""Tests for quatanim.curves: Slerp, Squad, Step, Linear, Cubic, CubicSpline and the element-wise helpers.

References are independent of the code under test: scipy's ``Slerp`` (scalar
last, converted here), a plain per-segment squad written below "in the most
straightforward manner", closed forms (rotations about one axis), the glTF
spec formula written out per segment, and finite differences.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quatanim import curves
from quatanim.curves import Cubic, CubicSpline, Linear, Slerp, Squad, Step
from quatanim.errors import InputError, LongArcWarning, RenormalizedWarning

from scipy.spatial.transform import Rotation
from scipy.spatial.transform import Slerp as ScipySlerp


# ---------------------------------------------------------------------------
# Plain reference quaternion helpers (scalar first), written out independently


def ref_mul(p, q):
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])


def ref_conj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def ref_log(q):
    """(vector) log of a unit quaternion: atan2(|v|, w) v/|v|."""
    v = np.asarray(q[1:], dtype=float)
    s = np.linalg.norm(v)
    return np.zeros(3) if s == 0 else v * (np.arctan2(s, q[0]) / s)


def ref_exp(v):
    a = np.linalg.norm(v)
    if a == 0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate(([np.cos(a)], np.sin(a) * np.asarray(v) / a))


def ref_slerp(t, a, b):
    """a (a⁻¹ b)^t, no sign flip."""
    return ref_mul(a, ref_exp(t * ref_log(ref_mul(ref_conj(a), b))))


def ref_squad(t, a, p, q, b):
    return ref_slerp(2 * t * (1 - t), ref_slerp(t, a, b), ref_slerp(t, p, q))


def ref_unflip(keys):
    keys = np.array(keys, dtype=float)
    for i in range(1, len(keys)):
        if np.dot(keys[i], keys[i - 1]) < 0:
            keys[i] = -keys[i]
    return keys


def ref_classic_controls(keys):
    """Shoemake's inner control points, correctly framed, for evenly spaced keys; ends s = a."""
    keys = ref_unflip(keys)
    controls = keys.copy()
    for i in range(1, len(keys) - 1):
        a = keys[i]
        inv = ref_conj(a)
        tangent = -(ref_log(ref_mul(inv, keys[i + 1])) + ref_log(ref_mul(inv, keys[i - 1]))) / 4
        controls[i] = ref_mul(a, ref_exp(tangent))
    return keys, controls


def ref_squad_curve(times, keys, controls, t):
    """Evaluate the piecewise squad at one time ``t`` (inside the key range)."""
    j = min(np.searchsorted(times, t, side="right") - 1, len(times) - 2)
    u = (t - times[j]) / (times[j + 1] - times[j])
    return ref_squad(u, keys[j], controls[j], controls[j + 1], keys[j + 1])


def same_rotation_error(p, q):
    """Max over rows of ``1 - |p·q|`` (q ≡ -q), for unit quaternions ``(..., 4)``."""
    return float(np.max(1.0 - np.abs(np.sum(np.asarray(p) * np.asarray(q), axis=-1))))


def geodesic(p, q):
    """Rotation angle between rotations (radians), sign-insensitive, accurate for small angles."""
    p, q = np.asarray(p), np.asarray(q)
    d = np.abs(np.sum(p * q, axis=-1))
    chord = np.linalg.norm(p - np.sign(np.sum(p * q, axis=-1))[..., None] * q, axis=-1)
    return 4 * np.arcsin(np.clip(chord / 2, 0, 1)) * (d >= 0)


def random_unit(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def random_walk(rng, n, max_step):
    """Keys whose consecutive rotations differ by up to ``max_step`` radians, random signs."""
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = rng.uniform(0.0, max_step, n)
    keys = [random_unit(rng, 1)[0]]
    for axis, angle in zip(axes[1:], angles[1:]):
        step = np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis))
        keys.append(ref_mul(keys[-1], step))
    keys = np.array(keys)
    signs = np.where(rng.random(n) < 0.3, -1.0, 1.0)
    return keys * signs[:, None]


def irregular_times(rng, n, low=0.2, high=2.0):
    return np.concatenate(([rng.uniform(-1, 1)], rng.uniform(low, high, n - 1))).cumsum()


def body_velocity(curve, t, eps, side):
    """Finite-difference body angular velocity 2 log(q(t)⁻¹ q(t ± eps)) / eps (one-sided)."""
    if side > 0:
        q0, q1 = curve(np.array([t, t + eps]))
    else:
        q0, q1 = curve(np.array([t - eps, t]))
    relative = ref_mul(ref_conj(q0), q1)
    relative *= np.sign(relative[0]) or 1.0
    return 2 * ref_log(relative) / eps


def scipy_slerp(times, keys, frames):
    rotations = Rotation.from_quat(np.asarray(keys)[:, [1, 2, 3, 0]])
    out = ScipySlerp(times, rotations)(frames).as_quat()
    return out[:, [3, 0, 1, 2]]


# ---------------------------------------------------------------------------
# Slerp


def test_slerp_matches_scipy_on_irregular_keys_with_flips():
    rng = np.random.default_rng(1)
    times = irregular_times(rng, 200)
    keys = random_walk(rng, 200, np.radians(150))
    frames = np.linspace(times[0], times[-1], 5001)
    ours = Slerp(times, keys)(frames)
    assert ours.shape == (5001, 4)
    assert same_rotation_error(ours, scipy_slerp(times, keys, frames)) < 1e-13
    assert np.allclose(np.linalg.norm(ours, axis=1), 1.0, atol=1e-14)


def test_slerp_many_tracks_sharing_times_matches_scipy_per_track():
    rng = np.random.default_rng(2)
    times = irregular_times(rng, 30)
    keys = np.stack([random_walk(rng, 30, 2.0) for _ in range(5)], axis=1)   # (n, tracks, 4)
    frames = rng.uniform(times[0] - 1, times[-1] + 1, 300)                    # unsorted, clamped ends
    ours = Slerp(times, keys)(frames)
    assert ours.shape == (300, 5, 4)
    clamped = np.clip(frames, times[0], times[-1])
    for track in range(5):
        assert same_rotation_error(ours[:, track], scipy_slerp(times, keys[:, track], clamped)) < 1e-13


def test_slerp_hemisphere_flips_never_take_the_long_way():
    rng = np.random.default_rng(3)
    keys = random_walk(rng, 50, np.radians(170))
    times = np.arange(50.0)
    flipped = keys * np.where(rng.random(50) < 0.5, -1.0, 1.0)[:, None]
    frames = np.linspace(0, 49, 49 * 64 + 1)
    a, b = Slerp(times, keys)(frames), Slerp(times, flipped)(frames)
    assert same_rotation_error(a, b) < 1e-13
    # Each segment is travelled in a straight (short) arc: its dense samples add up to the key angle.
    steps = geodesic(b[1:], b[:-1]).reshape(49, 64).sum(axis=1)
    key_angles = geodesic(keys[1:], keys[:-1])
    assert np.all(key_angles < np.pi)
    np.testing.assert_allclose(steps, key_angles, rtol=1e-9, atol=1e-12)


def test_slerp_exact_at_keys_constant_speed_and_clamped():
    rng = np.random.default_rng(4)
    times = irregular_times(rng, 12)
    keys = ref_unflip(random_walk(rng, 12, 2.5))
    keys /= np.linalg.norm(keys, axis=1, keepdims=True)
    curve = Slerp(times, keys)
    np.testing.assert_allclose(curve(times), keys, atol=1e-15)
    np.testing.assert_array_equal(curve(times[:-1]), curve.values[:-1])    # segment starts are exact
    np.testing.assert_array_equal(curve([times[0] - 5, times[-1] + 5]), keys[[0, -1]])
    # constant angular speed inside a segment: equal time steps, equal angles
    j = 5
    inside = np.linspace(times[j], times[j + 1], 9)
    angles = geodesic(curve(inside)[1:], curve(inside)[:-1])
    np.testing.assert_allclose(angles, geodesic(keys[j], keys[j + 1]) / 8, rtol=1e-10)


def test_slerp_closed_form_about_one_axis_including_near_identical_keys():
    axis = np.array([1.0, 2.0, -2.0]) / 3.0

    def about_axis(angle):
        angle = np.asarray(angle, dtype=float)
        return np.concatenate((np.cos(angle / 2)[..., None], np.sin(angle / 2)[..., None] * axis), axis=-1)

    u = np.linspace(0, 1, 101)
    for delta in (1.0, 1e-4, 1e-8, 1e-12, 1e-15, 0.0):
        keys = about_axis([0.3, 0.3 + delta])
        out = Slerp([0.0, 1.0], keys)(u)
        assert np.all(np.isfinite(out))
        np.testing.assert_allclose(out, about_axis(0.3 + u * delta), rtol=0, atol=1e-15)


def test_slerp_single_key_and_scalar_time():
    key = np.array([0.5, 0.5, 0.5, 0.5])
    curve = Slerp([2.0], [key])
    np.testing.assert_array_equal(curve([-1.0, 2.0, 9.0]), np.tile(key, (3, 1)))
    assert curve(3.0).shape == (4,)
    two = Slerp([0.0, 1.0], [[1, 0, 0, 0], [np.sqrt(0.5), 0, np.sqrt(0.5), 0]])
    assert two(0.5).shape == (4,)
    np.testing.assert_allclose(two(0.5), [np.cos(np.pi / 8), 0, np.sin(np.pi / 8), 0], atol=1e-15)


@pytest.mark.parametrize("cls", [Slerp, Squad])
def test_keys_180_degrees_apart_warn_and_follow_their_signs(cls):
    for sign in (1.0, -1.0):
        with pytest.warns(LongArcWarning, match=r"^walk\.csv: keys 1 and 2 \(at 1 s and 2 s\) are 180° apart; "
                                                r"the direction of travel follows their stored signs"):
            curve = cls([0.0, 1.0, 2.0], [[1, 0, 0, 0], [1, 0, 0, 0], [0, 0, sign, 0]], where="walk.csv")
        # 180° about y, half-way: about +y or -y as the stored sign says (exactly 90° for slerp)
        middle = curve(1.5)
        assert np.sign(middle[2]) == sign and abs(middle[1]) < 1e-12 and abs(middle[3]) < 1e-12
        if cls is Slerp:
            np.testing.assert_allclose(middle, [np.sqrt(0.5), 0, sign * np.sqrt(0.5), 0], atol=1e-12)
    keys = np.array([[[1, 0, 0, 0], [1, 0, 0, 0]], [[0, 1, 0, 0], [0.6, 0.8, 0, 0]], [[0, 1, 0, 0], [0, 0, 0, 1]]])
    with pytest.warns(LongArcWarning, match=r"^track 0: keys 0 and 1 .* \(2 pairs in all\)"):
        cls([0.0, 1.0, 2.0], keys)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cls([0.0, 1.0], [[1, 0, 0, 0], [1e-3, 0, 1, 0]])          # 179.9°: a clear short way


def test_slerp_is_rotation_equivariant():
    rng = np.random.default_rng(5)
    times = irregular_times(rng, 10)
    keys = random_walk(rng, 10, 2.0)
    frames = np.linspace(times[0], times[-1], 333)
    r = random_unit(rng, 1)[0]
    left = np.array([ref_mul(r, q) for q in keys])
    rotated = np.array([ref_mul(r, q) for q in Slerp(times, keys)(frames)])
    assert same_rotation_error(Slerp(times, left)(frames), rotated) < 1e-13


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12), st.floats(0.01, 3.1))
def test_slerp_property_agrees_with_scipy(seed, n, step):
    rng = np.random.default_rng(seed)
    times = irregular_times(rng, n, 0.01, 3.0)
    keys = random_walk(rng, n, step)
    frames = rng.uniform(times[0], times[-1], 50)
    ours = Slerp(times, keys)(frames)
    assert same_rotation_error(ours, scipy_slerp(times, keys, frames) if n > 1 else np.tile(keys[0], (50, 1))) < 1e-12


def test_elementwise_slerp_and_squad_match_plain_formulas():
    rng = np.random.default_rng(6)
    a, b, p, q = (random_unit(rng, 20) for _ in range(4))
    t = rng.uniform(0, 1, 20)
    expected = np.array([ref_slerp(ti, ai, bi) for ti, ai, bi in zip(t, a, b)])
    np.testing.assert_allclose(curves.slerp(t, a, b), expected, atol=1e-13)
    expected = np.array([ref_squad(*args) for args in zip(t, a, p, q, b)])
    np.testing.assert_allclose(curves.squad(t, a, p, q, b), expected, atol=1e-12)
    np.testing.assert_allclose(curves.squad(0.0, a, p, q, b), a, atol=1e-15)
    np.testing.assert_allclose(curves.squad(1.0, a, p, q, b), b, atol=1e-14)


# ---------------------------------------------------------------------------
# Squad


def test_squad_passes_through_keys_and_stays_unit():
    rng = np.random.default_rng(7)
    times = irregular_times(rng, 40)
    keys = random_walk(rng, 40, 2.5)
    curve = Squad(times, keys)
    assert same_rotation_error(curve(times), keys) < 1e-14
    dense = curve(np.linspace(times[0] - 1, times[-1] + 1, 20001))
    np.testing.assert_allclose(np.linalg.norm(dense, axis=1), 1.0, atol=1e-14)


def test_squad_matches_plain_reference_for_evenly_spaced_keys():
    rng = np.random.default_rng(8)
    n = 25
    times = 0.5 + 0.25 * np.arange(n)
    keys = random_walk(rng, n, 2.0)
    unflipped, controls = ref_classic_controls(keys)
    curve = Squad(times, keys)
    np.testing.assert_allclose(curve.controls, controls, atol=1e-14)
    frames = rng.uniform(times[0], times[-1], 500)
    expected = np.array([ref_squad_curve(times, unflipped, controls, t) for t in frames])
    np.testing.assert_allclose(curve(frames), expected, atol=2e-14)


def test_squad_matches_numpy_quaternion_for_evenly_spaced_keys():
    import quaternion
    rng = np.random.default_rng(9)
    times = np.linspace(0.0, 3.0, 16)
    keys = ref_unflip(random_walk(rng, 16, 1.5))
    frames = np.linspace(0.0, 3.0, 301)
    theirs = quaternion.as_float_array(quaternion.squad(quaternion.as_quat_array(keys), times, frames))
    assert same_rotation_error(Squad(times, keys)(frames), theirs) < 1e-12


def squad_velocity_jumps(curve, times, eps=1e-6):
    """Relative jump of the finite-difference angular velocity at each interior key."""
    jumps = []
    for t in times[1:-1]:
        left, right = body_velocity(curve, t, eps, -1), body_velocity(curve, t, eps, +1)
        jumps.append(np.linalg.norm(left - right) / max(np.linalg.norm(left), np.linalg.norm(right), 1e-3))
    return np.array(jumps)


class _PlainSquad:
    """The plain reference curve (classic, unscaled control points), callable like a curve."""

    def __init__(self, times, keys):
        self.times = times
        self.keys, self.controls = ref_classic_controls(keys)

    def __call__(self, frames):
        return np.array([ref_squad_curve(self.times, self.keys, self.controls, t) for t in frames])


@pytest.mark.parametrize("spacing", ["even", "uneven"])
def test_squad_angular_velocity_is_continuous_across_keys(spacing):
    rng = np.random.default_rng(10)
    for trial in range(5):
        n = 9
        keys = random_walk(rng, n, 2.0)
        times = np.arange(n) * 0.7 if spacing == "even" else irregular_times(rng, n, 0.1, 3.0)
        jumps = squad_velocity_jumps(Squad(times, keys), times)
        assert jumps.max() < 1e-3, jumps
        if spacing == "uneven":
            # The measurement can fail: classic control points jump on uneven keys.
            assert squad_velocity_jumps(_PlainSquad(times, keys), times).max() > 0.05


def test_squad_loop_is_continuous_across_the_wrap():
    rng = np.random.default_rng(11)
    n = 8
    keys = random_walk(rng, n, 1.8)
    keys[-1] = -keys[0]                         # the cycle repeats its first rotation (any sign)
    times = irregular_times(rng, n, 0.3, 2.0)
    curve = Squad(times, keys, loop=True)
    eps = 1e-6
    arriving = body_velocity(curve, times[-1], eps, -1)
    leaving = body_velocity(curve, times[0], eps, +1)
    assert np.linalg.norm(arriving - leaving) < 1e-3 * np.linalg.norm(leaving)
    assert squad_velocity_jumps(curve, times).max() < 1e-3
    # Without loop the ends are not matched.
    open_curve = Squad(times, keys)
    jump = np.linalg.norm(body_velocity(open_curve, times[-1], eps, -1) - body_velocity(open_curve, times[0], eps, 1))
    assert jump > 1e-2


def _dense_segments(times, per_segment):
    n = len(times)
    return np.concatenate([np.linspace(times[j], times[j + 1], per_segment, endpoint=False)
                           for j in range(n - 1)] + [times[-1:]])


def _swing_report(times, keys, controls, dense, per_segment):
    """(largest dense step relative to the largest key step / per_segment,
    largest ratio of a segment's travelled angle to its bound)."""
    n = len(times)
    steps = geodesic(dense[1:], dense[:-1])
    key_angles = geodesic(keys[1:], keys[:-1])
    travelled = np.add.reduceat(steps, np.arange(0, (n - 1) * per_segment, per_segment))
    # A path that keeps to the keys' direction travels at most the key angle plus
    # the detours to the two control points; a long-way swing adds about a full turn.
    offsets = geodesic(keys, controls)
    bound = key_angles + offsets[:-1] + offsets[1:]
    return steps.max() * per_segment / key_angles.max(), (travelled / bound).max()


@pytest.mark.parametrize("seed", range(4))
def test_squad_large_steps_never_swing_the_long_way(seed):
    rng = np.random.default_rng(100 + seed)
    n, per_segment = 60, 200
    keys = random_walk(rng, n, np.radians(170))
    times = irregular_times(rng, n, 0.2, 2.0)
    curve = Squad(times, keys)
    controls = curve.controls
    assert np.any(np.sum(controls[1:] * controls[:-1], axis=1) < 0)   # the case that needs care occurs
    dense = curve(_dense_segments(times, per_segment))
    step_ratio, travel_ratio = _swing_report(times, curve.values, controls, dense, per_segment)
    assert step_ratio < 3.0
    assert travel_ratio < 1.0


def test_swing_check_catches_short_way_control_points():
    """The same check fails for squad whose slerps all take the short way (sign chosen per slerp)."""
    rng = np.random.default_rng(100)
    n, per_segment = 30, 50
    keys = random_walk(rng, n, np.radians(170))
    times = irregular_times(rng, n, 0.2, 2.0)
    curve = Squad(times, keys)
    a, s = curve.values, curve.controls

    def short(t, p, q):
        return ref_slerp(t, p, -q if np.dot(p, q) < 0 else q)

    frames = _dense_segments(times, per_segment)
    dense = []
    for f in frames:
        j = min(np.searchsorted(times, f, side="right") - 1, n - 2)
        u = (f - times[j]) / (times[j + 1] - times[j])
        dense.append(short(2 * u * (1 - u), short(u, a[j], a[j + 1]), short(u, s[j], s[j + 1])))
    step_ratio, travel_ratio = _swing_report(times, a, s, np.array(dense), per_segment)
    assert step_ratio > 3.0 or travel_ratio > 1.0


def test_squad_two_keys_is_slerp_and_single_key_is_constant():
    rng = np.random.default_rng(12)
    keys = random_walk(rng, 2, 2.0)
    frames = np.linspace(-1, 3, 41)
    np.testing.assert_allclose(Squad([0.0, 2.0], keys)(frames), Slerp([0.0, 2.0], keys)(frames), atol=1e-15)
    np.testing.assert_allclose(Squad([0.0, 2.0], keys, loop=True)(frames), Slerp([0.0, 2.0], keys)(frames),
                               atol=1e-15)
    one = Squad([1.0], keys[:1])
    np.testing.assert_allclose(one(frames), np.tile(keys[0] / np.linalg.norm(keys[0]), (41, 1)), atol=1e-16)


def test_squad_many_tracks_match_single_tracks():
    rng = np.random.default_rng(13)
    times = irregular_times(rng, 10)
    keys = np.stack([random_walk(rng, 10, 2.0) for _ in range(3)], axis=1)
    frames = np.linspace(times[0] - 1, times[-1] + 1, 97)
    together = Squad(times, keys, loop=True)(frames)
    for track in range(3):
        np.testing.assert_allclose(together[:, track], Squad(times, keys[:, track], loop=True)(frames), atol=0)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 10))
def test_squad_property_keys_unit_and_continuous(seed, n):
    rng = np.random.default_rng(seed)
    times = irregular_times(rng, n, 0.05, 3.0)
    keys = random_walk(rng, n, 2.5)
    curve = Squad(times, keys)
    assert same_rotation_error(curve(times), keys) < 1e-13
    frames = rng.uniform(times[0], times[-1], 64)
    np.testing.assert_allclose(np.linalg.norm(curve(frames), axis=1), 1.0, atol=1e-14)
    assert squad_velocity_jumps(curve, times, eps=1e-7).max() < 1e-3


# ---------------------------------------------------------------------------
# Step, Linear, Cubic, CubicSpline


def test_step_holds_the_previous_key():
    times = np.array([0.0, 1.0, 2.5])
    values = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    out = Step(times, values)([-1.0, 0.0, 0.999, 1.0, 2.4, 2.5, 10.0])
    np.testing.assert_array_equal(out, values[[0, 0, 0, 1, 1, 2, 2]])
    assert Step(times, [7.0, 8.0, 9.0])(1.5) == 8.0


def test_linear_interpolates_and_clamps():
    times = np.array([0.0, 2.0, 3.0])
    values = np.array([[0.0, 10.0], [2.0, 10.0], [2.0, 0.0]])
    out = Linear(times, values)([-1.0, 0.5, 2.0, 2.5, 4.0])
    np.testing.assert_allclose(out, [[0, 10], [0.5, 10], [2, 10], [2, 5], [2, 0]], atol=1e-15)


def test_cubic_is_c1_and_reproduces_straight_lines():
    rng = np.random.default_rng(14)
    times = irregular_times(rng, 12, 0.1, 2.0)
    values = rng.normal(size=(12, 3))
    curve = Cubic(times, values)
    np.testing.assert_allclose(curve(times), values, atol=1e-13)
    eps = 1e-6
    for t in times[1:-1]:
        left = (curve(t) - curve(t - eps)) / eps
        right = (curve(t + eps) - curve(t)) / eps
        np.testing.assert_allclose(left, right, atol=1e-4 * (1 + np.abs(left).max()))
        central = (curve(t + eps) - curve(t - eps)) / (2 * eps)
        i = np.searchsorted(times, t)
        np.testing.assert_allclose(central, (values[i + 1] - values[i - 1]) / (times[i + 1] - times[i - 1]),
                                   rtol=1e-4, atol=1e-4)
    line = 3.0 * times[:, None] - 1.0
    frames = np.linspace(times[0], times[-1], 77)
    np.testing.assert_allclose(Cubic(times, line)(frames), 3.0 * frames[:, None] - 1.0, atol=1e-12)


def test_cubic_loop_is_c1_across_the_wrap():
    times = np.array([0.0, 0.5, 1.5, 2.0, 3.0])
    values = np.array([[0.0], [1.0], [3.0], [2.0], [0.0]])
    curve = Cubic(times, values, loop=True)
    eps = 1e-6
    arriving = (curve(3.0) - curve(3.0 - eps)) / eps
    leaving = (curve(eps) - curve(0.0)) / eps
    np.testing.assert_allclose(arriving, leaving, atol=1e-4)
    np.testing.assert_allclose(leaving, (values[1] - values[3]) / (0.5 + 1.0), atol=1e-4)


def spec_cubic_spline(times, values, in_tangents, out_tangents, t, normalize=False):
    """glTF's CUBICSPLINE written out for one time inside the key range."""
    k = min(np.searchsorted(times, t, side="right") - 1, len(times) - 2)
    td = times[k + 1] - times[k]
    s = (t - times[k]) / td
    p = ((2 * s**3 - 3 * s**2 + 1) * values[k] + td * (s**3 - 2 * s**2 + s) * out_tangents[k]
         + (-2 * s**3 + 3 * s**2) * values[k + 1] + td * (s**3 - s**2) * in_tangents[k + 1])
    return p / np.linalg.norm(p) if normalize else p


@pytest.mark.parametrize("normalize", [False, True])
def test_cubic_spline_matches_the_spec_formula(normalize):
    rng = np.random.default_rng(15)
    n, k = 9, 4
    times = irregular_times(rng, n)
    values = random_unit(rng, n) if normalize else rng.normal(size=(n, k))
    a, b = rng.normal(size=(n, k)), rng.normal(size=(n, k))
    curve = CubicSpline(times, values, a, b, normalize=normalize)
    frames = rng.uniform(times[0], times[-1], 200)
    expected = np.array([spec_cubic_spline(times, values, a, b, t, normalize) for t in frames])
    np.testing.assert_allclose(curve(frames), expected, atol=1e-12)
    np.testing.assert_allclose(curve([times[0] - 1, times[-1] + 1]), values[[0, -1]], atol=1e-15)


def test_vector_curves_accept_one_dimensional_values_and_many_tracks():
    times = [0.0, 1.0, 2.0]
    assert Linear(times, [0.0, 1.0, 4.0])([0.5, 1.5]).shape == (2,)
    values = np.arange(3 * 2 * 3, dtype=float).reshape(3, 2, 3)
    out = Cubic(times, values)([0.25, 1.75])
    assert out.shape == (2, 2, 3)
    for track in range(2):
        np.testing.assert_allclose(out[:, track], Cubic(times, values[:, track])([0.25, 1.75]), atol=0)


# ---------------------------------------------------------------------------
# Bad input


@pytest.mark.parametrize("cls", [Slerp, Squad, Step])
def test_bad_times_raise_with_a_message(cls):
    keys = np.tile([1.0, 0, 0, 0], (3, 1))
    with pytest.raises(InputError, match=r"expected `times` to be strictly increasing, got (np\.float64\()?1\.0\)? "
                                         r"after (np\.float64\()?1\.0\)? at key 2"):
        cls([0.0, 1.0, 1.0], keys)
    with pytest.raises(InputError, match=r"expected `times` to be strictly increasing, got (np\.float64\()?0\.5"):
        cls([0.0, 1.0, 0.5], keys)
    with pytest.raises(InputError, match=r"expected `times` to be finite, got nan at key 1"):
        cls([0.0, np.nan, 2.0], keys)
    with pytest.raises(InputError, match=r"expected `times` to have shape \(n,\) with n >= 1"):
        cls([], keys[:0])


def test_bad_quaternions_raise_with_a_message():
    with pytest.raises(InputError, match=r"expected `quats` to be finite, got nan at index \(1, 2\)"):
        Slerp([0.0, 1.0], [[1, 0, 0, 0], [0, 0, np.nan, 1]])
    with pytest.raises(InputError, match=r"expected `quats` to have non-zero norms, got a zero quaternion at index \(1,\)"):
        Squad([0.0, 1.0], [[1, 0, 0, 0], [0, 0, 0, 0]])
    with pytest.raises(InputError, match=r"expected `quats` to have shape \(\.\.\., 4\), got \(2, 3\)"):
        Slerp([0.0, 1.0], [[1, 0, 0], [0, 1, 0]])
    with pytest.raises(InputError, match=r"expected `quats` to have shape \(3, 4\) or \(3, tracks, 4\) for 3 key times"):
        Slerp([0.0, 1.0, 2.0], [[1, 0, 0, 0], [0, 1, 0, 0]])
    with pytest.raises(InputError, match=r"^walk\.csv: expected `times`"):
        Slerp([1.0, 0.0], [[1, 0, 0, 0], [0, 1, 0, 0]], where="walk.csv")


def test_bad_values_and_query_times_raise():
    with pytest.raises(InputError, match=r"expected `values` to be finite, got inf at index \(1, 0\)"):
        Linear([0.0, 1.0], [[0.0], [np.inf]])
    with pytest.raises(InputError, match=r"expected `in_tangents` to have the shape of `values`"):
        CubicSpline([0.0, 1.0], [[0.0], [1.0]], [[0.0]], [[0.0], [0.0]])
    with pytest.raises(InputError, match=r"expected the times to sample at to be finite, got nan at index 1"):
        Step([0.0, 1.0], [0.0, 1.0])([0.0, np.nan])


def test_non_unit_quaternions_are_renormalised_with_a_warning():
    keys = np.array([[2.0, 0, 0, 0], [0.6, 0, 0, 0.8]])
    with pytest.warns(RenormalizedWarning, match=r"1 of the `quats` are not unit quaternions \(first at index \(0, 0\), norm 2\)"):
        curve = Slerp([0.0, 1.0], keys)
    np.testing.assert_allclose(curve(0.0), [1, 0, 0, 0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Slerp([0.0, 1.0], [[1 + 1e-7, 0, 0, 0], [0.6, 0, 0, 0.8]])   # within tolerance: silent


def test_vector_curves_do_not_overflow_near_the_float64_limit():
    times = [0.0, 1.0, 1.5, 3.0]
    values = np.array([[1e308], [-1e308], [1.7e308], [-1.7e308]])
    frames = np.linspace(-1.0, 4.0, 101)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                   # no overflow RuntimeWarning either
        line = Linear(times, values)(frames)
        np.testing.assert_allclose(Linear(times[:2], values[:2])([0.25, 0.5]), [[5e307], [0.0]], rtol=1e-12, atol=1e293)
        for curve in (Cubic(times[:2], values[:2]), Cubic(times[:2], values[:2], loop=True),
                      CubicSpline(times[:2], values[:2], np.zeros((2, 1)), np.full((2, 1), 1e308))):
            assert np.all(np.isfinite(curve(frames)))
        cubic = Cubic(times[:2], values[:2])
    assert np.all(np.isfinite(line))
    # two keys with chord tangents: the cubic is the straight line, scaled back exactly
    np.testing.assert_allclose(cubic([0.0, 0.25, 1.0]), [[1e308], [5e307], [-1e308]], rtol=1e-12, atol=1e293)
