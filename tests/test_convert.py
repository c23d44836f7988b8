"""Tests of quatanim.convert against independent references.

References: scipy.spatial.transform.Rotation (scalar-last quaternions, so every
comparison goes through ``_to_scipy`` / ``_from_scipy``), matrices built by hand
or by Rodrigues' formula, closed forms. Quaternion comparisons are q ≡ -q aware.
"""

from __future__ import annotations

import contextlib
import math
import warnings

import numpy as np
from quat_helpers import from_scipy as _from_scipy, rotation_error as _rotation_error, to_scipy as _to_scipy
import pytest
from scipy.linalg import polar
from scipy.spatial.transform import Rotation

from quatanim import convert, quat
from quatanim.convert import (
    EULER_ORDERS,
    from_axis_angle,
    from_euler,
    from_matrix,
    from_rotvec,
    from_transform,
    to_axis_angle,
    to_euler,
    to_matrix,
    to_rotvec,
    to_transform,
)
from quatanim.errors import GimbalLockWarning, InputError, RenormalizedWarning

TAIT_BRYAN = [order for order in EULER_ORDERS if order[0].lower() != order[2].lower()]
PROPER = [order for order in EULER_ORDERS if order[0].lower() == order[2].lower()]


# --------------------------------------------------------------------------- helpers


def _wrapped(angles):
    """Angles modulo 2π, into (-π, π]; computed independently of the code under test."""
    return np.pi - np.mod(np.pi - np.asarray(angles, dtype=float), 2 * np.pi)


def _random_quats(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _rodrigues(axis, angle):
    """R = I + sin θ K + (1 - cos θ) K², K the cross-product matrix of the unit axis."""
    axis = np.asarray(axis, dtype=float)
    x, y, z = axis / np.linalg.norm(axis)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


@contextlib.contextmanager
def _no_warnings():
    """Context in which any warning is an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


# --------------------------------------------------------------------------- Euler: oracle


@pytest.mark.parametrize("order", EULER_ORDERS)
@pytest.mark.parametrize("degrees", [False, True])
def test_from_euler_matches_scipy(order, degrees):
    rng = np.random.default_rng(1)
    limit = 360.0 if degrees else 2 * np.pi
    angles = rng.uniform(-limit, limit, size=(200, 3))
    ours = from_euler(angles, order, degrees=degrees)
    reference = _from_scipy(Rotation.from_euler(order, angles, degrees=degrees).as_quat())
    assert ours.shape == (200, 4)
    assert _rotation_error(ours, reference) < 1e-14
    assert np.allclose(np.linalg.norm(ours, axis=-1), 1.0, atol=1e-15)


@pytest.mark.parametrize("order", EULER_ORDERS)
@pytest.mark.parametrize("degrees", [False, True])
def test_to_euler_matches_scipy(order, degrees):
    rng = np.random.default_rng(2)
    quats = _random_quats(rng, 300) * rng.uniform(0.5, 2.0, size=(300, 1))  # non-unit: normalised
    with _no_warnings():
        ours = to_euler(quats, order, degrees=degrees)
    reference = Rotation.from_quat(_to_scipy(quats)).as_euler(order, degrees=degrees)
    full = 360.0 if degrees else 2 * np.pi
    difference = np.mod(ours - reference + full / 2, full) - full / 2  # scipy uses [-π, π), ours (-π, π]
    assert np.max(np.abs(difference)) < (1e-10 if degrees else 1e-12)
    _assert_principal_ranges(ours, order, degrees)
    assert _rotation_error(from_euler(ours, order, degrees=degrees), quats / np.linalg.norm(quats, axis=-1, keepdims=True)) < 1e-14


def _assert_principal_ranges(angles, order, degrees):
    half = 180.0 if degrees else np.pi
    assert np.all(angles[..., 0] > -half) and np.all(angles[..., 0] <= half)
    assert np.all(angles[..., 2] > -half) and np.all(angles[..., 2] <= half)
    if order[0].lower() == order[2].lower():
        assert np.all(angles[..., 1] >= 0) and np.all(angles[..., 1] <= half)
    else:
        assert np.all(np.abs(angles[..., 1]) <= half / 2)


def test_euler_hand_values():
    s = math.sqrt(0.5)
    # 90° about x, extrinsic or intrinsic single axis: (cos 45°, sin 45°, 0, 0).
    assert np.allclose(from_euler([90, 0, 0], "xyz", degrees=True), [s, s, 0, 0], atol=1e-15)
    # Intrinsic "ZYX" yaw 90° then pitch 90° about the new Y (which is world -x):
    # q = e_z(90) e_y(90) = (1/2, -1/2, 1/2, 1/2).
    assert np.allclose(from_euler([90, 90, 0], "ZYX", degrees=True), [0.5, -0.5, 0.5, 0.5], atol=1e-15)
    # The same letters extrinsic: q = e_y(90) e_z(90) = (1/2, 1/2, 1/2, 1/2).
    assert np.allclose(from_euler([90, 90, 0], "zyx", degrees=True), [0.5, 0.5, 0.5, 0.5], atol=1e-15)
    # 180° about z -> yaw 180 in (-180, 180]: exactly +180, not -180.
    assert to_euler([0, 0, 0, 1], "zyx", degrees=True)[0] == 180.0
    assert to_euler([0, 0, 0, 1], "zyx")[0] == np.pi


def test_euler_broadcasts_and_keeps_shapes():
    rng = np.random.default_rng(3)
    angles = rng.uniform(-3, 3, size=(5, 7, 3))
    quats = from_euler(angles, "YXZ")
    assert quats.shape == (5, 7, 4)
    back = to_euler(quats, "YXZ")
    assert back.shape == (5, 7, 3)
    assert np.allclose(back.reshape(-1, 3), to_euler(quats.reshape(-1, 4), "YXZ"), atol=0)
    assert from_euler([0.1, 0.2, 0.3], "xyz").shape == (4,)
    assert to_euler([1, 0, 0, 0], "xyz").shape == (3,)


@pytest.mark.parametrize("bad", ["xxy", "XyZ", "abc", "xy", "xyzx", "", "XYY", None, 3])
def test_invalid_order_is_an_input_error(bad):
    with pytest.raises(InputError, match=r"invalid Euler order .*expected 3 letters from x, y, z"):
        from_euler([0, 0, 0], bad)
    with pytest.raises(InputError, match=r"invalid Euler order"):
        to_euler([1, 0, 0, 0], bad)


def test_euler_orders_lists_the_24_conventions():
    assert len(EULER_ORDERS) == 24 == len(set(EULER_ORDERS))
    assert len(TAIT_BRYAN) == 12 and len(PROPER) == 12
    for order in EULER_ORDERS:  # every one is accepted by the oracle too
        Rotation.from_euler(order, [0.1, 0.2, 0.3])


def test_euler_bad_values():
    with pytest.raises(InputError, match=r"expected `angles` to have shape \(\.\.\., 3\), got \(2,\)"):
        from_euler([1, 2], "xyz")
    with pytest.raises(InputError, match=r"expected `angles` to be finite, got nan"):
        from_euler([[0, 0, 0], [0, np.nan, 0]], "xyz")
    with pytest.raises(InputError, match=r"zero quaternion at index \(1,\)") as info:
        to_euler([[1, 0, 0, 0], [0, 0, 0, 0]], "xyz")
    assert info.value.index == (1,)
    with pytest.raises(InputError) as info:
        from_euler([[0, 0, 0], [0, 0, 0], [0, np.inf, 0]], "xyz")
    assert info.value.index == (2, 1)


def test_euler_small_angles_accurate():
    # A tiny rotation's angles are recovered with relative error near 1e-15.
    for order in ["xyz", "ZYX", "yxz"]:
        angles = np.array([1e-12, -2e-12, 3e-12])
        back = to_euler(from_euler(angles, order), order)
        assert np.all(np.abs(back - angles) <= 1e-14 * np.abs(angles)), order
    with _no_warnings():
        assert np.array_equal(to_euler([1.0, 0, 0, 0], "xyz"), np.zeros(3))


# --------------------------------------------------------------------------- Euler: gimbal lock


def _near_lock_angles(order, offsets, rng):
    """Random first/third angles, middle angle at its singular values plus ``offsets``."""
    proper = order[0].lower() == order[2].lower()
    singular = [0.0, np.pi] if proper else [-np.pi / 2, np.pi / 2]
    rows = []
    for value in singular:
        for offset in offsets:
            sign = 1.0 if (value == 0.0 or value == -np.pi / 2) else -1.0  # stay inside the range
            rows.append([rng.uniform(-3, 3), value + sign * offset, rng.uniform(-3, 3)])
    return np.array(rows)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_gimbal_lock_matches_scipy_and_keeps_the_rotation(order):
    rng = np.random.default_rng(4)
    offsets = [0.0, 1e-12, 1e-9, 5e-8, 1e-6, 1e-4, 1e-2]
    angles = _near_lock_angles(order, offsets, rng)
    quats = from_euler(angles, order)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ours = to_euler(quats, order)
    gimbal = [w for w in caught if issubclass(w.category, GimbalLockWarning)]
    assert len(gimbal) == 1
    expected_rows = [i for i in range(len(angles)) if offsets[i % len(offsets)] <= 5e-8]
    assert list(gimbal[0].message.rows) == expected_rows

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = Rotation.from_quat(_to_scipy(quats)).as_euler(order)
    locked = np.zeros(len(angles), bool)
    locked[expected_rows] = True
    # Locked rows: the third angle is 0 (both), first and middle agree with scipy.
    assert np.all(ours[locked, 2] == 0.0)
    assert np.max(np.abs(_wrapped(ours[locked] - reference[locked]))) < 1e-9
    # Free rows near the lock are ill-conditioned individually, but they are
    # still the same rotation, and agree with scipy to the conditioning.
    assert np.max(np.abs(_wrapped(ours[~locked] - reference[~locked]))) < 1e-6
    _assert_principal_ranges(ours, order, degrees=False)
    error = _rotation_error(from_euler(ours, order), quats)
    assert error < 1e-7  # the lock tolerance (1e-7 rad) bounds what is lost
    assert _rotation_error(from_euler(ours[~locked], order), quats[~locked]) < 1e-12


def test_gimbal_warning_names_rows_once():
    q_free = from_euler([0.1, 0.2, 0.3], "xyz")
    q_lock = from_euler([0.1, np.pi / 2, 0.3], "xyz")
    quats = np.stack([q_free] * 3 + [q_lock] + [q_free] * 5 + [q_lock] * 8)
    with pytest.warns(GimbalLockWarning) as record:
        to_euler(quats, "xyz")
    assert len(record) == 1
    message = str(record[0].message)
    assert "9 rows (3, 9, 10, 11, 12, ... (9 rows in all))" in message
    assert "third angle was set to 0" in message and "'xyz'" in message
    assert record[0].filename == __file__  # stacklevel points at the caller

    with pytest.warns(GimbalLockWarning, match=r"1 row \(0\) is within 1e-07 rad"):
        to_euler(q_lock[None], "xyz")
    with pytest.warns(GimbalLockWarning, match=r"the rotation is within"):
        to_euler(q_lock, "xyz")
    with _no_warnings():
        to_euler(np.stack([q_free] * 4), "xyz")


def test_gimbal_rows_are_along_axis_0():
    lock = from_euler([0.0, 0.0, 0.5], "zxz")  # proper Euler: middle 0 is a lock
    free = from_euler([0.1, 0.5, 0.5], "zxz")
    quats = np.stack([[free, free], [free, lock], [lock, lock]])
    with pytest.warns(GimbalLockWarning) as record:
        to_euler(quats, "zxz")
    assert list(record[0].message.rows) == [1, 2]


def test_gimbal_warning_can_be_an_error():
    with warnings.catch_warnings():
        warnings.simplefilter("error", GimbalLockWarning)
        with pytest.raises(GimbalLockWarning):
            to_euler([1, 0, 0, 0], "zxz")  # identity: proper Euler middle angle 0


# --------------------------------------------------------------------------- Euler: continuous


def _spin(axis, frames, turns):
    """An object spinning ``turns`` times about ``axis``: exp(t a n / 2) by Rodrigues-free closed form."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    angles = np.linspace(0.0, 2 * np.pi * turns, frames)
    return np.concatenate([np.cos(angles / 2)[:, None], np.sin(angles / 2)[:, None] * axis], axis=-1), angles


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_continuous_spinning_object_is_smooth(order):
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(100):  # random axes and starts, keeping those that stay away from gimbal lock
        if checked == 3:
            break
        spin, spin_angles = _spin(rng.normal(size=3), 721, turns=3)  # 1.5° per frame
        quats = quat.multiply(spin, _random_quats(rng, 1)[0])  # start from a random orientation
        step = spin_angles[1] - spin_angles[0]
        principal = to_euler(quats, order)
        proper = order[0].lower() == order[2].lower()
        distance_to_lock = np.min(
            np.minimum(principal[:, 1], np.pi - principal[:, 1]) if proper else np.pi / 2 - np.abs(principal[:, 1])
        )
        if distance_to_lock < 0.2:  # near gimbal lock the angles are legitimately fast
            continue
        checked += 1
        with _no_warnings():
            smooth = to_euler(quats, order, continuous=True)
        jumps = np.max(np.abs(np.diff(smooth, axis=0)))
        bound = 3 * step / math.sin(distance_to_lock)  # |Euler rates| <= ~|ω| / sin(distance to lock)
        assert jumps < bound, (order, jumps, bound)
        # The principal decomposition does jump (so the test can fail) ...
        assert np.max(np.abs(np.diff(principal, axis=0))) > 3.0
        # ... and the smooth angles are still the same rotations, starting at the principal ones.
        assert _rotation_error(from_euler(smooth, order), quats) < 1e-12
        assert np.allclose(smooth[0], principal[0], atol=1e-15)
    assert checked == 3


@pytest.mark.parametrize("order", ["xyz", "ZYX", "yzx", "XZY"])
def test_continuous_spin_about_the_middle_axis_through_gimbal_lock(order):
    # Spinning about the middle axis passes exactly through ±90°: the smooth
    # answer is (0, t, 0) with t growing linearly (mod the 2π of the start).
    middle_axis = np.eye(3)["xyz".index(order[1].lower())]
    quats, spin_angles = _spin(middle_axis, 241, turns=2)  # 3° steps, hits 90° exactly
    with pytest.warns(GimbalLockWarning):
        smooth = to_euler(quats, order, continuous=True)
    assert np.max(np.abs(smooth[:, 0])) < 1e-7
    assert np.max(np.abs(smooth[:, 2])) < 1e-7
    assert np.max(np.abs(smooth[:, 1] - spin_angles)) < 1e-7
    assert _rotation_error(from_euler(smooth, order), quats) < 1e-12


@pytest.mark.parametrize("order", ["XYZ", "zyx", "ZXZ", "yxy"])
@pytest.mark.parametrize("side", ["low", "high"])  # -90° / 0° or +90° / 180°
def test_continuous_recovers_a_smooth_path_through_exact_lock(order, side):
    # Angles that cross the lock exactly at one frame, with non-zero first and
    # third angles: the smooth decomposition is the original path (at the
    # locked frame the third angle is held from the frame before, so the
    # error is one frame's change of the third angle).
    frames = 101
    t = np.linspace(0.0, 1.0, frames)
    proper = order[0].lower() == order[2].lower()
    lock_value = (np.pi / 2 if not proper else np.pi) if side == "high" else (-np.pi / 2 if not proper else 0.0)
    middle = lock_value + 0.6 * (t - 0.5)
    middle[50] = lock_value
    path = np.stack([0.3 + 2.0 * t, middle, -0.5 + 1.5 * t], axis=-1)
    quats = from_euler(path, order)
    with pytest.warns(GimbalLockWarning, match=r"1 row \(50\) is .*kept its previous frame's value"):
        smooth = to_euler(quats, order, continuous=True)
    per_frame = 2.0 / (frames - 1)
    # Frame 0 is principal, so when the path starts outside the principal
    # ranges the answer is the path's other branch, followed smoothly.
    other = np.stack([path[:, 0] + np.pi, (0.0 if proper else np.pi) - path[:, 1], path[:, 2] + np.pi], axis=-1)
    reference = path if np.max(np.abs(_wrapped(smooth[0] - path[0]))) < 1e-9 else other
    assert (reference is path) == (side == "high")
    # Away from frame 50, only a 2π offset of the whole curve may remain; subtract the start.
    offset = _wrapped(smooth[0] - reference[0]) - (smooth[0] - reference[0])
    difference = smooth + offset - reference
    assert np.max(np.abs(np.delete(difference, 50, axis=0))) < 1e-6
    assert np.max(np.abs(difference[50])) < 2 * per_frame
    assert _rotation_error(from_euler(smooth, order), quats) < 1e-7
    with pytest.warns(GimbalLockWarning):
        principal = to_euler(quats, order)
    assert np.max(np.abs(_wrapped(principal - path))) > 0.5  # without continuity: a spike or flip


def test_continuous_unwraps_per_column_and_per_track():
    # Two tracks along axis 1: a yaw spin (-> unbounded yaw) and a static one.
    yaw = np.linspace(0, 6 * np.pi, 200)
    spinning = from_euler(np.stack([yaw, np.zeros_like(yaw), np.zeros_like(yaw)], -1), "zyx")
    static = np.broadcast_to(from_euler([0.2, 0.1, -0.3], "zyx"), (200, 4))
    quats = np.stack([spinning, static], axis=1)  # (200, 2, 4)
    smooth = to_euler(quats, "zyx", continuous=True)
    assert smooth.shape == (200, 2, 3)
    assert np.allclose(smooth[:, 0, 0], yaw, atol=1e-12)
    assert np.allclose(smooth[:, 1], [0.2, 0.1, -0.3], atol=1e-12)
    assert np.allclose(smooth[:, 0], to_euler(spinning, "zyx", continuous=True), atol=0)
    # Degrees: the same curve scaled.
    assert np.allclose(to_euler(spinning, "zyx", degrees=True, continuous=True)[:, 0], np.rad2deg(yaw), atol=1e-9)
    # Continuous on a single rotation or a single frame is the principal answer.
    assert np.array_equal(to_euler(spinning[5], "zyx", continuous=True), to_euler(spinning[5], "zyx"))
    assert np.array_equal(to_euler(spinning[:1], "zyx", continuous=True), to_euler(spinning[:1], "zyx"))


def test_continuous_flips_back_to_the_original_branch():
    # The alternative branch (a + π, π - b, c + π) of a smooth Tait-Bryan path
    # must be avoided: a path with |b| < 90° is reproduced exactly.
    t = np.linspace(0, 1, 50)
    path = np.stack([3.0 * np.sin(4 * t), 1.4 * np.sin(7 * t), 2.5 * np.cos(5 * t)], axis=-1)
    smooth = to_euler(from_euler(path, "YZX"), "YZX", continuous=True)
    assert np.allclose(smooth, path, atol=1e-12)
    # And an input that starts on the other branch stays on it (frame 0 is principal).
    other = np.stack([path[:, 0] + np.pi, np.pi - path[:, 1], path[:, 2] + np.pi], axis=-1)
    smooth = to_euler(from_euler(other, "YZX"), "YZX", continuous=True)
    assert np.allclose(smooth, path + (smooth[0] - path[0]), atol=1e-12)
    assert np.allclose(_wrapped(smooth[0] - path[0]), 0, atol=1e-12)


# --------------------------------------------------------------------------- matrices


def test_to_matrix_matches_scipy_and_hand_values():
    rng = np.random.default_rng(6)
    quats = _random_quats(rng, 100)
    reference = Rotation.from_quat(_to_scipy(quats)).as_matrix()
    assert np.max(np.abs(to_matrix(quats) - reference)) < 1e-15
    assert np.max(np.abs(to_matrix(3.0 * quats) - reference)) < 1e-15  # normalised first
    s = math.sqrt(0.5)
    # 90° about z maps x to y (column vectors): first column (0, 1, 0).
    assert np.allclose(to_matrix([s, 0, 0, s]), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    assert np.allclose(to_matrix([s, s, 0, 0]), [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-15)
    assert to_matrix(np.zeros((2, 5, 4)) + [1, 0, 0, 0]).shape == (2, 5, 3, 3)


def test_from_matrix_matches_scipy_and_round_trips():
    rng = np.random.default_rng(7)
    quats = _random_quats(rng, 500)
    matrices = Rotation.from_quat(_to_scipy(quats)).as_matrix()
    with _no_warnings():
        ours = from_matrix(matrices)
    assert _rotation_error(ours, quats) < 1e-15 * 4
    assert np.all(ours[:, 0] >= 0)  # hemisphere w >= 0
    assert _rotation_error(from_matrix(to_matrix(quats)), quats) < 1e-15 * 4
    assert np.max(np.abs(to_matrix(from_matrix(matrices)) - matrices)) < 1e-15 * 4
    assert from_matrix(matrices.reshape(5, 100, 3, 3)).shape == (5, 100, 4)


HALF_TURN_AXES = [
    (1, 0, 0), (0, 1, 0), (0, 0, 1), (-1, 0, 0),
    (1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1),
    (1, 1, 1), (1, -1, 1), (-1, 1, 1), (1, 1, -1), (3, 4, 0), (0.1, 0.2, 0.97),
]


@pytest.mark.parametrize("axis", HALF_TURN_AXES)
def test_exact_half_turns(axis):
    # R = 2 n nᵀ - I is the 180° rotation about n; its quaternion is ±(0, n).
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    matrix = 2.0 * np.outer(n, n) - np.eye(3)
    with _no_warnings():
        q = from_matrix(matrix)
    assert _rotation_error(q, np.concatenate([[0.0], n])) < 1e-15 * 4
    assert abs(q[0]) < 1e-15
    assert np.max(np.abs(to_matrix(q) - matrix)) < 1e-15 * 4
    scipy_q = _from_scipy(Rotation.from_matrix(matrix).as_quat())
    assert _rotation_error(q, scipy_q) < 1e-14


def _copysign_method(m):
    """The lecture's fix (diagonal magnitudes, signs of the off-diagonal differences)."""
    a, e, i = m[0, 0], m[1, 1], m[2, 2]
    w = math.sqrt(max(0, 1 + a + e + i)) / 2
    x = math.copysign(math.sqrt(max(0, 1 + a - e - i)) / 2, m[2, 1] - m[1, 2])
    y = math.copysign(math.sqrt(max(0, 1 - a + e - i)) / 2, m[0, 2] - m[2, 0])
    z = math.copysign(math.sqrt(max(0, 1 - a - e + i)) / 2, m[1, 0] - m[0, 1])
    return np.array([w, x, y, z])


def test_half_turn_where_the_copysign_method_is_wrong():
    # The seed's copysign method returns the half turn about (1, 1, 0) for the
    # one about (1, -1, 0): this matrix is a case the test above must catch.
    n = np.array([1.0, -1.0, 0.0]) / math.sqrt(2)
    matrix = 2.0 * np.outer(n, n) - np.eye(3)
    assert _rotation_error(_copysign_method(matrix), [0, *n]) > 0.5
    assert _rotation_error(from_matrix(matrix), [0, *n]) < 1e-15


@pytest.mark.parametrize("exponent", [2, 4, 6, 8, 10, 12])
def test_near_half_turns(exponent):
    rng = np.random.default_rng(8 + exponent)
    for _ in range(20):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        angle = np.pi - 10.0 ** (-exponent) * rng.choice([-1, 1])
        expected = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * n])
        q = from_matrix(_rodrigues(n, angle))
        assert _rotation_error(q, expected) < 1e-15 * 4


def test_small_rotation_matrix():
    n = np.array([2.0, -1.0, 2.0]) / 3.0
    for angle in [1e-4, 1e-8, 1e-12]:
        q = from_matrix(_rodrigues(n, angle))
        assert abs(q[0] - math.cos(angle / 2)) < 1e-15
        # The matrix entries carry absolute error ~1e-16, so the axis part is accurate to that.
        assert np.max(np.abs(q[1:] - math.sin(angle / 2) * n)) < 1e-16 * 4
    assert np.array_equal(from_matrix(np.eye(3)), [1.0, 0.0, 0.0, 0.0])


def test_reflections_and_singular_matrices_are_errors():
    with pytest.raises(InputError, match=r"matrix is a reflection or singular \(det=-1\); expected a rotation"):
        from_matrix(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(InputError, match=r"reflection or singular \(det=0\)"):
        from_matrix(np.zeros((3, 3)))
    batch = np.stack([np.eye(3), np.eye(3), -np.eye(3)])
    with pytest.raises(InputError, match=r"matrix at row 2 is a reflection") as info:
        from_matrix(batch)
    assert info.value.index == (2,)
    with pytest.raises(InputError, match=r"at index \(2, 0\)"):
        from_matrix(batch.reshape(3, 1, 3, 3))
    with pytest.raises(InputError, match=r"expected `matrices` to have shape \(\.\.\., 3, 3\)"):
        from_matrix(np.eye(4))
    with pytest.raises(InputError, match=r"expected `matrices` to be finite"):
        from_matrix(np.full((3, 3), np.nan))


def test_nearly_orthonormal_matrices_are_corrected():
    rng = np.random.default_rng(9)
    rotations = Rotation.from_quat(_to_scipy(_random_quats(rng, 10))).as_matrix()
    tiny = rotations + 1e-9 * rng.normal(size=rotations.shape)
    noisy = rotations + 1e-4 * rng.normal(size=rotations.shape)
    nearest_tiny = np.stack([polar(m)[0] for m in tiny])
    nearest_noisy = np.stack([polar(m)[0] for m in noisy])
    with _no_warnings():  # below ORTHONORMAL_TOLERANCE: silent, still the nearest rotation
        q = from_matrix(tiny)
    assert np.max(np.abs(to_matrix(q) - nearest_tiny)) < 1e-14
    with pytest.warns(RenormalizedWarning, match=r"matrix at row 0 is not orthonormal .*, and 9 more\); replaced by the nearest rotation"):
        q = from_matrix(noisy)
    assert np.max(np.abs(to_matrix(q) - nearest_noisy)) < 1e-14
    # Without orthonormalisation: converted as given, close but not the nearest.
    with pytest.warns(RenormalizedWarning, match=r"converted as given"):
        q_raw = from_matrix(noisy, orthonormalize=False)
    assert 1e-12 < _rotation_error(q_raw, from_matrix(nearest_noisy)) < 1e-3
    assert convert.ORTHONORMAL_TOLERANCE == 1e-6 and convert.ORTHONORMAL_LIMIT == 1e-2


@pytest.mark.parametrize(
    "matrix",
    [
        2.0 * np.eye(3),  # scaled
        np.array([[1.0, 0.3, 0], [0, 1, 0], [0, 0, 1]]),  # sheared
        np.diag([1.0, 1.0, 1.05]),  # non-uniform scale
    ],
)
def test_far_from_orthonormal_is_an_error(matrix):
    with pytest.raises(InputError, match=r"matrix is not orthonormal \(max\|MᵀM - I\| = .*scaled or sheared\); expected a rotation"):
        from_matrix(matrix)


# --------------------------------------------------------------------------- 4x4 transforms


def _trs_reference(translation, quats, scale):
    """T @ R @ S built from separate 4x4 matrices, rotation from scipy."""
    out = []
    for t, q, s in zip(translation, quats, scale):
        T = np.eye(4)
        T[:3, 3] = t
        R = np.eye(4)
        R[:3, :3] = Rotation.from_quat(_to_scipy(q)).as_matrix()
        S = np.diag([*s, 1.0])
        out.append(T @ R @ S)
    return np.array(out)


def test_transform_round_trip_against_scipy():
    rng = np.random.default_rng(10)
    n = 50
    translation = rng.uniform(-10, 10, size=(n, 3))
    quats = _random_quats(rng, n)
    scale = rng.uniform(0.1, 5.0, size=(n, 3))
    matrices = to_transform(translation, quats, scale)
    assert np.max(np.abs(matrices - _trs_reference(translation, quats, scale))) < 1e-13
    with _no_warnings():
        t, q, s = from_transform(matrices)
    assert np.max(np.abs(t - translation)) == 0.0
    assert _rotation_error(q, quats) < 1e-14
    assert np.max(np.abs(s - scale) / scale) < 1e-14
    # Scipy's rigid transform agrees on translation and rotation for unit scale.
    rigid = to_transform(translation, quats, None)
    t, q, s = from_transform(rigid)
    assert np.allclose(s, 1.0, atol=1e-15)
    scipy_rotation = Rotation.from_matrix(rigid[:, :3, :3])
    assert _rotation_error(q, _from_scipy(scipy_rotation.as_quat())) < 1e-14


def test_transform_hand_values():
    # Translate (1, 2, 3), 90° about z, uniform scale 2: x -> (0, 2, 0) + t.
    m = np.array([[0, -2, 0, 1], [2, 0, 0, 2], [0, 0, 2, 3], [0, 0, 0, 1]], float)
    t, q, s = from_transform(m)
    assert np.array_equal(t, [1, 2, 3])
    assert np.allclose(q, [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], atol=1e-15)
    assert np.allclose(s, [2, 2, 2], atol=1e-15)
    # Non-uniform scale is applied first, in the local axes: T R S.
    m = to_transform([0, 0, 0], [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], [1, 3, 1])
    assert np.allclose(m @ [0, 1, 0, 1], [-3, 0, 0, 1], atol=1e-15)
    assert np.array_equal(to_transform(), np.eye(4))
    assert to_transform(np.zeros((4, 1, 3)), np.array([[1.0, 0, 0, 0]] * 6), None).shape == (4, 6, 4, 4)


def test_transform_errors():
    good = to_transform([1, 2, 3], [1, 0, 0, 0], [1, 1, 1])
    with pytest.raises(InputError, match=r"has last row \(1, 2, 3, 1\); expected \(0, 0, 0, 1\).*transposed"):
        from_transform(good.T)
    reflected = to_transform([0, 0, 0], [1, 0, 0, 0], [1, 1, -1])
    with pytest.raises(InputError, match=r"negative determinant: a negative scale \(reflection\) \(det=-1\)"):
        from_transform(reflected)
    flat = to_transform([0, 0, 0], [1, 0, 0, 0], [1, 0, 1])
    with pytest.raises(InputError, match=r"zero determinant"):
        from_transform(flat)
    sheared = np.eye(4)
    sheared[0, 1] = 0.2
    with pytest.raises(InputError, match=r"has shear .*expected translation · rotation · scale"):
        from_transform(sheared)
    batch = np.stack([good, good, sheared])
    with pytest.raises(InputError, match=r"4x4 matrix at row 2 has shear") as info:
        from_transform(batch)
    assert info.value.index == (2,)
    with pytest.raises(InputError, match=r"expected `matrices` to have shape \(\.\.\., 4, 4\)"):
        from_transform(np.eye(3))


def test_transform_slight_noise_warns_and_corrects():
    rng = np.random.default_rng(11)
    m = to_transform([1, 2, 3], _random_quats(rng, 1)[0], [2, 3, 4])
    noisy = m.copy()
    noisy[:3, :3] += 2e-5 * rng.normal(size=(3, 3))
    with pytest.warns(RenormalizedWarning, match=r"rotation part of 4x4 matrix is not orthonormal"):
        t, q, s = from_transform(noisy)
    assert np.allclose(s, [2, 3, 4], atol=1e-3)
    assert _rotation_error(q, from_transform(m)[1]) < 1e-4


# --------------------------------------------------------------------------- axis-angle, rotation vectors


def test_axis_angle_against_scipy():
    rng = np.random.default_rng(12)
    axes = rng.normal(size=(100, 3)) * rng.uniform(0.1, 10, size=(100, 1))  # not unit: normalised
    angles = rng.uniform(-2 * np.pi, 2 * np.pi, size=100)
    unit = axes / np.linalg.norm(axes, axis=-1, keepdims=True)
    q = from_axis_angle(axes, angles)
    reference = _from_scipy(Rotation.from_rotvec(unit * angles[:, None]).as_quat())
    assert _rotation_error(q, reference) < 1e-15 * 4
    assert np.allclose(q[:, 0], np.cos(angles / 2), atol=1e-15)  # not hemisphere-normalised
    assert _rotation_error(from_axis_angle(axes, np.rad2deg(angles), degrees=True), reference) < 1e-14

    axis, angle = to_axis_angle(q)
    scipy_rotvec = Rotation.from_quat(_to_scipy(q)).as_rotvec()
    assert np.allclose(angle, np.linalg.norm(scipy_rotvec, axis=-1), atol=1e-14, rtol=0)
    assert np.allclose(axis * angle[:, None], scipy_rotvec, atol=1e-14, rtol=0)
    assert np.all((angle >= 0) & (angle <= np.pi))
    assert np.allclose(np.linalg.norm(axis, axis=-1), 1.0, atol=1e-15)
    axis_minus, angle_minus = to_axis_angle(-q)  # q and -q: same axis and angle
    assert np.allclose(axis_minus, axis, atol=0) and np.allclose(angle_minus, angle, atol=0)
    assert np.allclose(to_axis_angle(q, degrees=True)[1], np.rad2deg(angle), atol=1e-12)


def test_axis_angle_edge_cases():
    axis, angle = to_axis_angle([1, 0, 0, 0])
    assert np.array_equal(axis, [1, 0, 0]) and angle == 0.0
    axis, angle = to_axis_angle([[1, 0, 0, 0], [0, 0, 1, 0]])
    assert np.array_equal(axis, [[1, 0, 0], [0, 1, 0]]) and np.array_equal(angle, [0, np.pi])
    assert np.allclose(from_axis_angle([0, 0, 5], np.pi), [0, 0, 0, 1], atol=1e-16)
    assert from_axis_angle([[0, 0, 1]] * 3, np.zeros((2, 1))).shape == (2, 3, 4)
    with pytest.raises(InputError, match=r"axis at row 1 is zero; expected a non-zero rotation axis"):
        from_axis_angle([[0, 0, 1], [0, 0, 0]], [1, 2])
    with pytest.raises(InputError, match=r"axis is zero"):
        from_axis_angle([0, 0, 0], 1.0)
    with pytest.raises(InputError, match=r"expected `angle` to be finite"):
        from_axis_angle([1, 0, 0], np.inf)
    # Tiny angles: accurate to ~1e-15 relative.
    e = 1e-12
    axis, angle = to_axis_angle([math.cos(e / 2), 0, math.sin(e / 2), 0])
    assert abs(angle - e) <= 1e-15 * e and np.array_equal(axis, [0, 1, 0])


def test_rotvec_against_scipy():
    rng = np.random.default_rng(13)
    directions = rng.normal(size=(200, 3))
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    lengths = rng.uniform(0, 3 * np.pi, size=200)
    rotvecs = directions * lengths[:, None]
    q = from_rotvec(rotvecs)
    reference = _from_scipy(Rotation.from_rotvec(rotvecs).as_quat())
    assert _rotation_error(q, reference) < 1e-15 * 4
    assert np.allclose(q[:, 0], np.cos(lengths / 2), atol=1e-15)
    assert _rotation_error(from_rotvec(np.rad2deg(rotvecs), degrees=True), reference) < 1e-14
    back = to_rotvec(q)
    assert np.allclose(back, Rotation.from_quat(_to_scipy(q)).as_rotvec(), atol=1e-13, rtol=0)
    assert np.all(np.linalg.norm(back, axis=-1) <= np.pi + 1e-15)
    assert np.allclose(to_rotvec(-q), back, atol=0)
    assert np.allclose(to_rotvec(q, degrees=True), np.rad2deg(back), atol=1e-12)


def test_rotvec_small_angles():
    n = np.array([2.0, -1.0, 2.0]) / 3.0
    for e in [1e-4, 1e-8, 1e-12, 1e-200]:
        q = from_rotvec(e * n)
        # exact: (cos(e/2), sin(e/2) n) with cos(e/2) = 1 - e²/8 and sin(e/2) = e/2 (1 - e²/24) to float64
        assert abs(q[0] - (1.0 - e * e / 8.0)) <= 1e-16
        assert np.all(np.abs(q[1:] - 0.5 * e * (1.0 - e * e / 24.0) * n) <= 2e-16 * 0.5 * e)
        back = to_rotvec(np.array([math.cos(e / 2), *(math.sin(e / 2) * n)]))
        assert np.all(np.abs(back - e * n) <= 2e-16 * e)
    assert np.array_equal(from_rotvec([0.0, 0.0, 0.0]), [1.0, 0.0, 0.0, 0.0])
    assert np.array_equal(to_rotvec([1.0, 0.0, 0.0, 0.0]), [0.0, 0.0, 0.0])
    assert np.allclose(to_rotvec([0.0, 0.0, 0.0, -1.0]), [0.0, 0.0, -np.pi], atol=0)  # half turn: ±π z
    with pytest.raises(InputError, match=r"expected `rotvecs` to have shape \(\.\.\., 3\)"):
        from_rotvec([1.0, 2.0])
    with pytest.raises(InputError, match=r"zero quaternion"):
        to_rotvec([0.0, 0.0, 0.0, 0.0])
