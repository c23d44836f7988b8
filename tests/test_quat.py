"""Tests of the quaternion algebra in quatanim.quat.

References: hand-derived products (``i j = k``), hypothesis properties of the
algebra, scipy.spatial.transform.Rotation (scalar-last, converted with
``_to_scipy``), closed forms (``q^t = (cos(t a/2), sin(t a/2) n)``), and a
truncated power series for ``exp``. Comparisons of rotations are q ≡ -q aware.
"""

from __future__ import annotations

import math

import numpy as np
from quat_helpers import from_scipy as _from_scipy, rotation_error as _rotation_error, to_scipy as _to_scipy
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from quatanim import quat
from quatanim.convert import to_matrix
from quatanim.errors import InputError
from quatanim.quat import (
    angle,
    as_quats,
    conjugate,
    dot,
    exp,
    identity,
    inverse,
    log,
    multiply,
    norm,
    normalize,
    power,
    rotate,
    unflip,
)

settings.register_profile("quatanim", max_examples=150, deadline=None)
settings.load_profile("quatanim")

ONE, I, J, K = np.eye(4)


# --------------------------------------------------------------------------- strategies and helpers

_component = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False, allow_infinity=False)


@st.composite
def quaternions(draw, min_norm=1e-3):
    """Arbitrary (non-unit) quaternions with a norm of at least ``min_norm``."""
    q = np.array([draw(_component) for _ in range(4)])
    if np.linalg.norm(q) < min_norm:
        q = q + np.array([1.0, 0.0, 0.0, 0.0])
        if np.linalg.norm(q) < min_norm:
            q = np.array([1.0, 0.5, -0.25, 0.125])
    return q


@st.composite
def unit_quaternions(draw):
    q = draw(quaternions(min_norm=1e-2))
    return q / np.linalg.norm(q)


@st.composite
def vectors(draw):
    return np.array([draw(_component) for _ in range(3)])




def _exp_series(q, terms=60):
    """exp(q) = sum q^n / n!, with the products by the code's multiply checked separately."""
    total = np.array([1.0, 0.0, 0.0, 0.0])
    term = np.array([1.0, 0.0, 0.0, 0.0])
    for n in range(1, terms):
        term = _hamilton_by_matrix(term, q) / n
        total = total + term
    return total


def _hamilton_by_matrix(p, q):
    """p q as the 4x4 left-multiplication matrix of p applied to q (an independent formula)."""
    w, x, y, z = p
    left = np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])
    return left @ np.asarray(q, dtype=float)


# --------------------------------------------------------------------------- hand-derived algebra


def test_unit_products():
    # Hamilton's i² = j² = k² = ijk = -1 and the cyclic products.
    assert np.array_equal(multiply(I, J), K)
    assert np.array_equal(multiply(J, K), I)
    assert np.array_equal(multiply(K, I), J)
    assert np.array_equal(multiply(J, I), -K)
    assert np.array_equal(multiply(K, J), -I)
    assert np.array_equal(multiply(I, K), -J)
    for unit in (I, J, K):
        assert np.array_equal(multiply(unit, unit), -ONE)
    assert np.array_equal(multiply(multiply(I, J), K), -ONE)
    assert np.array_equal(multiply(ONE, [1.0, 2.0, 3.0, 4.0]), [1.0, 2.0, 3.0, 4.0])


def test_hand_computed_product():
    # (1 + 2i + 3j + 4k)(5 + 6i + 7j + 8k) by the lecture's expansion, by hand:
    # w = 5 - 12 - 21 - 32 = -60, x = 6 + 10 + 24 - 28 = 12,
    # y = 7 - 16 + 15 + 24 = 30,  z = 8 + 14 - 18 + 20 = 24.
    assert np.array_equal(multiply([1, 2, 3, 4], [5, 6, 7, 8]), [-60, 12, 30, 24])
    assert np.array_equal(conjugate([1, 2, 3, 4]), [1, -2, -3, -4])
    assert norm([1, 2, 3, 4]) == math.sqrt(30)
    assert dot([1, 2, 3, 4], [5, 6, 7, 8]) == 70
    assert np.allclose(inverse([1, 2, 3, 4]), np.array([1, -2, -3, -4]) / 30, atol=1e-17)
    # 90° about z rotates x to y.
    s = math.sqrt(0.5)
    assert np.allclose(rotate([s, 0, 0, s], [1, 0, 0]), [0, 1, 0], atol=1e-15)


def test_broadcasting_and_shapes():
    rng = np.random.default_rng(1)
    p = rng.normal(size=(5, 1, 4))
    q = rng.normal(size=(1, 7, 4))
    assert multiply(p, q).shape == (5, 7, 4)
    assert np.allclose(multiply(p, q)[2, 3], _hamilton_by_matrix(p[2, 0], q[0, 3]), atol=1e-14)
    assert dot(p, q).shape == (5, 7) and norm(p).shape == (5, 1)
    assert rotate(p, rng.normal(size=(5, 7, 3))).shape == (5, 7, 3)
    assert power(p, np.linspace(0, 1, 7)[None, :]).shape == (5, 7, 4)
    assert identity().shape == (4,) and identity(3).shape == (3, 4) and identity((2, 3)).shape == (2, 3, 4)
    assert np.array_equal(identity(2), [[1, 0, 0, 0], [1, 0, 0, 0]])


# --------------------------------------------------------------------------- properties


@given(quaternions(), quaternions())
def test_multiply_matches_matrix_form(p, q):
    assert np.allclose(multiply(p, q), _hamilton_by_matrix(p, q), rtol=0, atol=1e-12)


@given(unit_quaternions(), unit_quaternions())
def test_multiply_composes_like_scipy(p, q):
    # p q rotates by q first, then by p: scipy's Rotation(p) * Rotation(q).
    composed = Rotation.from_quat(_to_scipy(p)) * Rotation.from_quat(_to_scipy(q))
    assert _rotation_error(multiply(p, q), _from_scipy(composed.as_quat())) < 1e-14


@given(quaternions(), quaternions(), quaternions())
def test_associativity(p, q, r):
    left = multiply(multiply(p, q), r)
    right = multiply(p, multiply(q, r))
    scale = norm(p) * norm(q) * norm(r)
    assert np.max(np.abs(left - right)) <= 1e-14 * scale


@given(quaternions())
def test_inverse(q):
    assert np.allclose(multiply(q, inverse(q)), ONE, rtol=0, atol=1e-14)
    assert np.allclose(multiply(inverse(q), q), ONE, rtol=0, atol=1e-14)
    assert np.allclose(inverse(inverse(q)), q, rtol=1e-14, atol=1e-14 * norm(q))


@given(quaternions(), quaternions())
def test_norm_is_multiplicative(p, q):
    assert math.isclose(norm(multiply(p, q)), norm(p) * norm(q), rel_tol=1e-14)
    assert np.allclose(conjugate(multiply(p, q)), multiply(conjugate(q), conjugate(p)), rtol=0, atol=1e-13)


@given(quaternions(min_norm=1e-2))
def test_exp_log_round_trip(q):
    assert np.allclose(exp(log(q)), q, rtol=0, atol=1e-13 * norm(q))
    # log lands in the principal branch: vector part of length in [0, π].
    assert np.linalg.norm(log(q)[1:]) <= np.pi + 1e-15
    assert math.isclose(log(q)[0], math.log(norm(q)), rel_tol=1e-14, abs_tol=1e-15)


@given(st.floats(-3.0, 3.0), vectors())
def test_exp_matches_power_series(w, v):
    v = v / max(1.0, np.linalg.norm(v) / 3.0)  # |q| <= ~4 so 60 terms converge to float64
    q = np.array([w, *v])
    reference = _exp_series(q)
    assert np.allclose(exp(q), reference, rtol=0, atol=1e-13 * max(1.0, np.linalg.norm(reference)))


@given(vectors())
def test_log_exp_round_trip_for_pure_vectors(v):
    v = v * (3.0 / max(3.0, np.linalg.norm(v)))  # |v| < π: inside the principal branch
    q = np.array([0.0, *v])
    assert np.allclose(log(exp(q)), q, rtol=0, atol=1e-14)


@given(quaternions(), st.floats(-3.0, 3.0))
def test_power_is_exp_t_log(q, t):
    assert np.allclose(power(q, t), exp(t * log(q)), rtol=0, atol=1e-13 * max(1.0, norm(q) ** t))


@given(
    st.floats(0.0, 2 * np.pi - 1e-9),
    vectors().filter(lambda v: np.linalg.norm(v) > 1e-3),
    st.floats(-4.0, 4.0),
)
def test_power_closed_form(a, axis, t):
    n = axis / np.linalg.norm(axis)
    q = np.array([math.cos(a / 2), *(math.sin(a / 2) * n)])
    expected = np.array([math.cos(t * a / 2), *(math.sin(t * a / 2) * n)])
    assert np.allclose(power(q, t), expected, rtol=0, atol=1e-13)


@pytest.mark.parametrize("tiny", [5e-324, 1e-310, -2e-320, 2.22507386e-311])
@pytest.mark.parametrize("axis", [(0.0, 0.0, 1.0), (0.0, 1.0, 1.0), (1.0, -1.0, 1.0)])
def test_log_near_minus_one_with_subnormal_axis(tiny, axis):
    # Found by hypothesis: t / |v| overflowed to inf for q = (-1, 0, 0, 5e-324), and v / |v| was
    # not unit for q = (-1, 0, 5e-324, 5e-324) (|v| rounds to 5e-324 among subnormals).
    # By hand: q = (cos π, sin π n) with n = sign(tiny) axis / |axis|, so log q = (0, π n).
    axis = np.array(axis)
    q = np.array([-1.0, *(tiny * axis)])
    n = math.copysign(1.0, tiny) * axis / np.linalg.norm(axis)
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        assert np.allclose(log(q), [0.0, *(np.pi * n)], rtol=0, atol=1e-15)
        assert np.linalg.norm(log(q)[1:]) <= np.pi + 1e-15
        assert np.allclose(power(q, 2), multiply(q, q), rtol=0, atol=1e-13)


@given(quaternions(min_norm=1e-1))
def test_integer_powers(q):
    assert np.allclose(power(q, 2), multiply(q, q), rtol=0, atol=1e-13 * norm(q) ** 2)
    assert np.allclose(power(q, 3), multiply(q, multiply(q, q)), rtol=0, atol=1e-13 * norm(q) ** 3)
    assert np.allclose(power(q, -1), inverse(q), rtol=0, atol=1e-13 / norm(q))
    assert np.allclose(power(q, 0), ONE, rtol=0, atol=1e-15)
    assert np.allclose(power(q, 1), q, rtol=0, atol=1e-14 * norm(q))


@given(quaternions(), vectors())
def test_rotate_agrees_with_matrix_and_scipy(q, v):
    by_matrix = to_matrix(q) @ v
    by_scipy = Rotation.from_quat(_to_scipy(q)).apply(v)
    scale = max(1.0, np.linalg.norm(v))
    assert np.allclose(rotate(q, v), by_matrix, rtol=0, atol=1e-14 * scale)
    assert np.allclose(rotate(q, v), by_scipy, rtol=0, atol=1e-14 * scale)
    # The literal sandwich q (0, v) q⁻¹.
    sandwich = multiply(multiply(q, [0.0, *v]), inverse(q))
    assert np.allclose(rotate(q, v), sandwich[1:], rtol=0, atol=1e-13 * scale)
    assert np.allclose(rotate(-q, v), rotate(q, v), rtol=0, atol=1e-14 * scale)


@given(unit_quaternions(), unit_quaternions())
def test_angle_is_the_geodesic_distance(p, q):
    reference = (Rotation.from_quat(_to_scipy(p)).inv() * Rotation.from_quat(_to_scipy(q))).magnitude()
    assert math.isclose(angle(p, q), reference, rel_tol=0, abs_tol=1e-14)
    assert angle(p, q) == angle(q, p)
    assert angle(q, -q) == 0.0
    assert angle(p, -q) == angle(p, q)
    assert 0.0 <= angle(p, q) <= np.pi
    assert angle(q, q) == 0.0 and angle(-q, q) == 0.0
    assert angle(3.0 * p, q) == pytest.approx(angle(p, q), abs=1e-15)  # normalised first


@given(st.lists(unit_quaternions(), min_size=1, max_size=30), st.lists(st.booleans(), min_size=30, max_size=30))
def test_unflip(keys, flips):
    keys = np.array(keys)
    signed = keys * np.where(np.array(flips[: len(keys)]), -1.0, 1.0)[:, None]
    before = signed.copy()
    out = unflip(signed)
    assert np.array_equal(signed, before)  # input untouched
    assert np.all(np.sum(out[1:] * out[:-1], axis=-1) >= 0)
    assert np.array_equal(out[0], signed[0])
    # Each key is the same rotation, possibly negated.
    assert np.all(np.all(out == signed, axis=-1) | np.all(out == -signed, axis=-1))


def test_unflip_along_other_axes():
    rng = np.random.default_rng(2)
    keys = rng.normal(size=(3, 20, 4))  # 3 tracks, 20 keys each
    out = unflip(keys, axis=1)
    assert np.all(np.sum(out[:, 1:] * out[:, :-1], axis=-1) >= 0)
    for track in range(3):
        assert np.array_equal(out[track], unflip(keys[track]))
    assert np.array_equal(unflip(keys[:, :1], axis=1), keys[:, :1])
    # A long alternating sequence: every other key flips.
    q = np.array([[1.0, 0.1, 0, 0], [-1.0, -0.1, 0, 0]] * 50)
    assert np.array_equal(unflip(q), np.array([[1.0, 0.1, 0, 0]] * 100))


# --------------------------------------------------------------------------- small angles


@pytest.mark.parametrize("e", [1e-12, 1e-10, 1e-8, 1e-6, 9.99e-5, 1e-4, 1.01e-4, 1e-3])
def test_small_angle_accuracy(e):
    # Exact references: for e below 1e-3, cos(e) and sin(e) are what math
    # computes (correctly rounded to ~0.5 ulp), and the closed forms are:
    n = np.array([2.0, -1.0, 2.0]) / 3.0
    q = np.array([math.cos(e), *(math.sin(e) * n)])  # angle 2e about n
    # log(cos e, sin e n) = (0, e n)
    logged = log(q)
    assert abs(logged[0]) <= 2e-16
    assert np.all(np.abs(logged[1:] - e * n) <= 2e-15 * e * np.abs(n))
    # exp(0, e n) = (cos e, sin e n)
    expected = exp(np.array([0.0, *(e * n)]))
    assert abs(expected[0] - math.cos(e)) <= 1e-16
    assert np.all(np.abs(expected[1:] - math.sin(e) * n) <= 2e-15 * e * np.abs(n))
    # q^t = (cos(t e), sin(t e) n)
    for t in (0.5, 0.25, 3.0, -1.0):
        powered = power(q, t)
        assert abs(powered[0] - math.cos(t * e)) <= 1e-15
        assert np.all(np.abs(powered[1:] - math.sin(t * e) * n) <= 4e-15 * abs(t) * e * np.abs(n))
    # angle(1, q) = 2e; angle(q*, q) = 4e (the product of two small rotations).
    assert abs(angle(ONE, q) - 2 * e) <= 2e-15 * e
    assert abs(angle(conjugate(q), q) - 4 * e) <= 4e-15 * e


def test_identical_inputs_never_nan():
    rng = np.random.default_rng(3)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    relative = multiply(conjugate(q), q)  # identity up to rounding
    for value in (log(relative), power(relative, 0.37), exp(log(relative)), angle(q, q), log(ONE), power(ONE, 0.5)):
        assert np.all(np.isfinite(value))
    assert np.array_equal(log(ONE), np.zeros(4))
    assert np.array_equal(exp(np.zeros(4)), ONE)
    assert np.array_equal(power(ONE, 0.5), ONE)
    assert np.all(angle(q, q) == 0.0)
    assert np.all(angle(relative, ONE) < 1e-15)
    # The half turn (-1, 0, 0, 0): log picks the documented axis (1, 0, 0).
    assert np.allclose(log(-ONE), [0.0, np.pi, 0.0, 0.0], atol=0)
    assert np.allclose(power(-ONE, 0.5), [0.0, 1.0, 0.0, 0.0], atol=1e-16)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("function", [normalize, inverse, log, lambda q: power(q, 0.5), lambda q: angle(q, q), lambda q: rotate(q, [1, 0, 0])])
def test_zero_quaternion_is_an_error(function):
    with pytest.raises(InputError, match=r"non-zero norms, got a zero quaternion at index \(1,\)"):
        function(np.array([[1.0, 0, 0, 0], [0.0, 0, 0, 0]]))
    with pytest.raises(InputError, match=r"zero quaternion"):
        function(np.array([0.0, 1e-13, 0, 0]))  # below ZERO_NORM


def test_as_quats_validation():
    assert as_quats([1, 0, 0, 0]).dtype == np.float64
    with pytest.raises(InputError, match=r"expected `quats` to have shape \(\.\.\., 4\), got \(3,\)"):
        as_quats([1, 0, 0])
    with pytest.raises(InputError, match=r"expected `keys` to be finite, got nan at index \(0, 2\)") as info:
        as_quats([[1, 0, np.nan, 0]], name="keys")
    assert info.value.index == (0, 2)
    with pytest.raises(InputError) as info:
        as_quats([[1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0]])
    assert info.value.index == (2,)
    with pytest.raises(InputError, match=r"^walk.csv:3: expected `quats` to be numeric"):
        as_quats([["a", 0, 0, 0]], where="walk.csv:3")
    assert quat.ZERO_NORM == 1e-12 and quat.SMALL_ANGLE == 1e-4


def test_angle_planes_is_the_geodesic_distance_for_component_major_batches():
    rng = np.random.default_rng(20261221)
    p = rng.normal(size=(500, 4))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    # Pairs from far apart down to 1e-9 rad, with half of q stored in the other hemisphere.
    turns = _from_scipy(Rotation.from_rotvec(rng.normal(size=(500, 3)) * np.logspace(-9, 0.5, 500)[:, None]).as_quat())
    q = multiply(p, turns)
    q[::2] *= -1.0
    reference = (Rotation.from_quat(_to_scipy(p)).inv() * Rotation.from_quat(_to_scipy(q))).magnitude()
    planes = quat.angle_planes(np.ascontiguousarray(p.T), np.ascontiguousarray(q.T))
    assert planes.shape == (500,)
    assert np.allclose(planes, reference, rtol=1e-7, atol=1e-15)
    assert np.allclose(planes, angle(p, q), rtol=0, atol=2e-15)
    assert np.all(quat.angle_planes(p.T.copy(), -p.T) == 0.0)
