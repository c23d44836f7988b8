"""quatanim.io.gltf.meshopt against meshoptimizer's own codec (the ``meshopt`` PyPI binding, test-only).

Both directions: meshoptimizer's encoder output decoded by quatanim, quatanim's encoder output
decoded by meshoptimizer, on data shaped to hit every group mode, block boundaries and strides;
the filters against meshoptimizer's filter decoders; bad streams rejected.
"""

from __future__ import annotations

import numpy as np
import pytest

from quatanim.io.gltf import meshopt as codec

meshopt = pytest.importorskip("meshopt")

#: Counts around the 16-element group and the 256-element block, strides up to the 256-byte limit.
SHAPES = [(1, 4), (15, 4), (16, 8), (17, 12), (255, 16), (256, 8), (257, 8), (1000, 12), (300, 64), (40, 256)]


def sample_data(count: int, stride: int, seed: int) -> np.ndarray:
    """Bytes with runs of constants, small steps and noise: every delta encoding gets used."""
    rng = np.random.default_rng(seed)
    data = rng.integers(0, 256, size=(count, stride), dtype=np.uint8)
    data[:, 0::4] = 7  # constant column: all-zero groups
    data[:, 1::4] = np.cumsum(rng.integers(-1, 2, size=(count, len(range(1, stride, 4)))), axis=0).astype(np.uint8)
    data[:, 2::4] = np.cumsum(rng.integers(-6, 7, size=(count, len(range(2, stride, 4)))), axis=0).astype(np.uint8)
    return data


def reference_decode(data: bytes, count: int, stride: int, filter_name=None) -> np.ndarray:
    decoded = meshopt.decode_vertex_buffer(data, count, stride, filter_name)
    return np.ascontiguousarray(decoded).view(np.uint8).reshape(count, stride)


@pytest.mark.parametrize("count, stride", SHAPES)
def test_decodes_what_meshoptimizer_encodes(count, stride):
    data = sample_data(count, stride, seed=count * 1000 + stride)
    for level in (0, 2, 3):
        encoded = meshopt.encode_vertex_buffer_level(data, level, version=0)
        assert encoded[0] == 0xA0
        np.testing.assert_array_equal(codec.decode_attributes(encoded, count, stride), data)


@pytest.mark.parametrize("count, stride", SHAPES)
def test_meshoptimizer_decodes_what_quatanim_encodes(count, stride):
    data = sample_data(count, stride, seed=count + stride)
    encoded = codec.encode_attributes(data)
    np.testing.assert_array_equal(reference_decode(encoded, count, stride), data)
    np.testing.assert_array_equal(codec.decode_attributes(encoded, count, stride), data)
    # Within a few bytes of meshoptimizer's own (level 0, which makes the same per-group choices).
    assert len(encoded) <= len(meshopt.encode_vertex_buffer_level(data, 0, version=0)) + 8


def test_quaternion_filter_matches_meshoptimizer():
    rng = np.random.default_rng(3)
    quats = rng.normal(size=(500, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    for bits in (8, 12, 16):
        stored = np.ascontiguousarray(meshopt.encode_filter_quat(quats, 8, bits)).view(np.uint8).reshape(-1, 8)
        expected = reference_decode(meshopt.encode_vertex_buffer_level(stored, 2, version=0), 500, 8, "QUATERNION")
        ours = codec.unfilter(stored.copy(), "QUATERNION")
        # The specification allows one unit in the last place; meshoptimizer rounds the same way.
        assert np.abs(ours.view("<i2").astype(int) - expected.view("<i2").astype(int)).max() <= 1
        decoded = ours.view("<i2").reshape(-1, 4) / 32767.0
        error = np.minimum(np.abs(decoded - quats).max(axis=1), np.abs(decoded + quats).max(axis=1))
        assert error.max() <= 2.0 ** (1 - bits) * 1.5


def test_quaternion_filter_encoding_roundtrips_through_meshoptimizer():
    rng = np.random.default_rng(4)
    quats = rng.normal(size=(300, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    stored = codec.filter_quaternions(quats, 16).view(np.uint8).reshape(-1, 8)
    decoded = reference_decode(codec.encode_attributes(stored), 300, 8, "QUATERNION").view("<i2") / 32767.0
    error = np.minimum(np.abs(decoded - quats).max(axis=1), np.abs(decoded + quats).max(axis=1))
    assert error.max() <= 1.5 / 32767 + 1.0 / 32767


@pytest.mark.parametrize("stride", [4, 8])
def test_octahedral_filter_matches_meshoptimizer(stride):
    rng = np.random.default_rng(stride)
    vectors = rng.normal(size=(400, 4))
    vectors[:, :3] /= np.linalg.norm(vectors[:, :3], axis=1, keepdims=True)
    vectors[:, 3] = np.sign(vectors[:, 3])
    stored = np.ascontiguousarray(meshopt.encode_filter_oct(vectors, stride, 8 if stride == 4 else 12))
    stored = stored.view(np.uint8).reshape(-1, stride)
    expected = reference_decode(meshopt.encode_vertex_buffer_level(stored, 2, version=0), 400, stride, "OCTAHEDRAL")
    dtype = "<i1" if stride == 4 else "<i2"
    ours = codec.unfilter(stored.copy(), "OCTAHEDRAL")
    assert np.abs(ours.view(dtype).astype(int) - expected.view(dtype).astype(int)).max() <= 1


def test_exponential_filter_is_two_to_the_e_times_m():
    rng = np.random.default_rng(5)
    exponents = rng.integers(-30, 10, size=(50, 3))
    mantissas = rng.integers(-(1 << 23), 1 << 23, size=(50, 3))
    words = ((exponents.astype(np.int64) << 24) | (mantissas & 0xFFFFFF)).astype(np.uint32).astype("<u4")
    decoded = codec.unfilter(words.view(np.uint8).reshape(50, 12), "EXPONENTIAL").view("<f4").reshape(50, 3)
    np.testing.assert_array_equal(decoded, (mantissas * 2.0 ** exponents).astype(np.float32))
    values = rng.normal(size=(50, 3)) * 100
    stored = np.ascontiguousarray(meshopt.encode_filter_exp(values, 20)).view(np.uint8).reshape(50, 12)
    expected = reference_decode(meshopt.encode_vertex_buffer_level(stored, 2, version=0), 50, 12, "EXPONENTIAL")
    np.testing.assert_array_equal(codec.unfilter(stored.copy(), "EXPONENTIAL"), expected)


@pytest.mark.parametrize("mutation, message", [
    (lambda data: b"\xa1" + data[1:], "0xa1"),
    (lambda data: b"\x00" + data[1:], "0x00"),
    (lambda data: data[:20], "expected at least"),
    (lambda data: data[:1] + data[40:], "stream"),
    (lambda data: data[:1] + b"\0" * 7 + data[1:], "left over"),
])
def test_bad_streams_are_refused(mutation, message):
    data = sample_data(300, 8, seed=9)
    encoded = meshopt.encode_vertex_buffer_level(data, 2, version=0)
    with pytest.raises(ValueError, match=message):
        codec.decode_attributes(mutation(encoded), 300, 8)


def test_unknown_filter_and_bad_strides_are_refused():
    with pytest.raises(ValueError, match="expected a multiple of 4"):
        codec.decode_attributes(b"\xa0" + bytes(40), 2, 6)
    with pytest.raises(ValueError, match="QUATERNION filter with byteStride 4"):
        codec.unfilter(np.zeros((2, 4), np.uint8), "QUATERNION")
    with pytest.raises(ValueError, match="unknown filter"):
        codec.unfilter(np.zeros((2, 4), np.uint8), "COLOR")
