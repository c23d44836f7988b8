"""Best-norm rounding (quatanim.quantize.unit_rounding) for normalized int16/int8 and meshopt's QUATERNION
filter: among every floor/ceil rounding that keeps the angle budget, the chosen one's decoded norm is the
nearest to 1 -- checked by brute force over the roundings (itertools), angles from scipy, the QUATERNION
words decoded by meshoptimizer's own decoder (tests/meshopt_node.py) as well as by quatanim's."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial.transform import Rotation

from quatanim.io.gltf.meshopt_filters import filter_quaternions, filter_quaternions_unit, unfilter
from quatanim.quantize import quantize_rotations

#: Candidates whose angle is this close to the budget are left out of the comparison (float ties).
TIE = 1e-10


def unit_quaternions(count=st.integers(1, 12)):
    return count.flatmap(lambda n: hnp.arrays(np.float64, (n, 4), elements=st.floats(-1, 1))).filter(
        lambda q: np.all(np.linalg.norm(q, axis=1) > 0.1)).map(lambda q: q / np.linalg.norm(q, axis=1, keepdims=True))


def scipy_angle(decoded: np.ndarray, exact: np.ndarray) -> float:
    """The rotation angle between a decoded (normalised) and the exact quaternion, (x, y, z, w) order."""
    return float((Rotation.from_quat(decoded) * Rotation.from_quat(exact).inv()).magnitude())


def brute_force(key, chosen, options, budget, plain):
    """Every rounding in ``options`` (decoded quaternion, as a viewer reads it) within ``budget``: none nearer
    unit length than the chosen one (ties at the budget left out); none within it: plain rounding."""
    angles = [scipy_angle(decoded, key) for decoded in options]
    if all(angle > budget + TIE for angle in angles):
        assert np.array_equal(chosen, plain)
        return
    assert scipy_angle(chosen, key) <= budget + TIE
    for decoded, angle in zip(options, angles):
        if angle <= budget - TIE:
            assert abs(np.linalg.norm(chosen) - 1) <= abs(np.linalg.norm(decoded) - 1) + 1e-15


@settings(max_examples=60, deadline=None)
@given(unit_quaternions(), st.sampled_from(["int16", "int8"]), st.floats(0.5, 3.0))
def test_normalized_integers_take_the_best_norm_within_the_budget(quats, kind, widen):
    scale = {"int16": 32767.0, "int8": 127.0}[kind]
    budget = widen / scale  # about the angle one step of rounding turns a key
    ints = quantize_rotations(quats, kind, budget)
    for key, chosen in zip(quats, ints):
        decoded = chosen / scale
        options = [(np.floor(key * scale) + corner) / scale for corner in itertools.product((0, 1), repeat=4)]
        plain = np.trunc(key * scale + np.where(key >= 0, 0.5, -0.5)) / scale
        brute_force(key, decoded, options, budget, plain)


def decode(words: np.ndarray) -> np.ndarray:
    return unfilter(words.view(np.uint8).reshape(-1, 8), "QUATERNION").view("<i2").astype(np.float64) / 32767.0


@settings(max_examples=60, deadline=None)
@given(unit_quaternions(), st.integers(4, 16), st.floats(0.5, 3.0))
def test_quaternion_filter_takes_the_best_norm_within_the_budget(quats, bits, widen):
    top = (1 << (bits - 1)) - 1
    budget = widen * np.sqrt(2) / top
    words = filter_quaternions_unit(quats, bits, budget)
    plain = filter_quaternions(quats, bits)
    assert np.array_equal(words[:, 3], plain[:, 3])  # the same dropped component and scale
    chosen, plain_decoded = decode(words), decode(plain)
    q32 = quats.astype(np.float32).astype(np.float64)
    for row, key in enumerate(q32 / np.linalg.norm(q32, axis=1, keepdims=True)):
        index = int(plain[row, 3]) & 3
        largest = key[index]
        scaled = [key[(index + k + 1) & 3] * np.sqrt(2) * (1 if largest >= 0 else -1) * top for k in range(3)]
        options = []
        for corner in itertools.product((0, 1), repeat=3):
            candidate = plain[row:row + 1].copy()
            candidate[0, :3] = np.clip(np.floor(scaled) + corner, -top, top)
            options.append(decode(candidate)[0])
        brute_force(key, chosen[row], options, budget, plain_decoded[row])


def test_meshoptimizer_decodes_the_best_norm_words_as_quatanim_does_and_nearer_unit_length():
    import meshopt_node as reference
    from quatanim.io.gltf import meshopt as codec

    rng = np.random.default_rng(7)
    quats = rng.normal(size=(400, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    for bits in (16, 12, 8):
        words = filter_quaternions_unit(quats, bits)
        stored = words.view(np.uint8).reshape(-1, 8)
        request = {"source": codec.encode_attributes(stored), "count": len(quats), "stride": 8,
                   "filter": "QUATERNION"}
        expected, = reference.decode_views([request])
        theirs = np.frombuffer(expected, "<i2").reshape(-1, 4) / 32767.0
        assert np.array_equal(theirs, decode(words))
        off = lambda decoded: np.mean(np.abs(np.linalg.norm(decoded, axis=1) - 1))  # noqa: E731
        plain = off(decode(filter_quaternions(quats, bits)))
        assert off(theirs) < plain  # each key's own angle as the budget (the default)
        assert off(decode(filter_quaternions_unit(quats, bits, "track"))) < 0.6 * plain  # the track's worst


@pytest.mark.parametrize("kind", ["int16", "int8"])
def test_default_budget_keeps_plain_roundings_bound_and_depends_on_that_key_alone(kind):
    rng = np.random.default_rng(3)
    quats = rng.normal(size=(300, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    scale = {"int16": 32767.0, "int8": 127.0}[kind]
    plain = np.round(quats * scale) / scale
    chosen = quantize_rotations(quats, kind) / scale
    for c, q in zip(chosen, quats):  # the bound plain rounding keeps: each component within 1 / (2 scale)
        assert scipy_angle(c, q) <= 2 * np.arcsin(1 / scale) + 1e-12
    assert np.abs(np.linalg.norm(chosen, axis=1) - 1).mean() < 0.7 * np.abs(np.linalg.norm(plain, axis=1) - 1).mean()
    assert np.array_equal(quantize_rotations(quats[7:40], kind), quantize_rotations(quats, kind)[7:40])
    track = quantize_rotations(quats, kind, "track") / scale  # the track's budget: the worst key no worse
    assert max(scipy_angle(c, q) for c, q in zip(track, quats)) <= max(scipy_angle(p, q) for p, q in zip(plain, quats))
