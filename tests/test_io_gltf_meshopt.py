"""quatanim.io.gltf.meshopt against meshoptimizer's own codec (the ``meshopt`` PyPI binding, test-only).

Both directions for bitstream version 0: meshoptimizer's encoder output decoded by quatanim,
quatanim's encoder output decoded by meshoptimizer, on data shaped to hit every group mode, block
boundaries and strides. Version 1 (KHR_meshopt_compression): meshoptimizer's encoder output at every
level decoded by quatanim, byte for byte, on data that hits every control and channel mode, and
streams with every channel mode and rotation decoded as meshoptimizer's decoder does; the filters
against meshoptimizer's filter decoders; bad and corrupted streams rejected with a ValueError (as
meshoptimizer rejects them), never another exception.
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
    # The size a search compares, without the stream: the length of the stream meshoptimizer decoded.
    assert codec.attributes_size(data) == len(encoded)


def test_the_size_of_an_empty_stream_is_its_header_and_tail():
    empty = np.zeros((0, 8), dtype=np.uint8)
    assert codec.attributes_size(empty) == len(codec.encode_attributes(empty)) == 1 + 32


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


@pytest.mark.parametrize("version", [0, 1])
@pytest.mark.parametrize("count", [257, 40])
def test_filters_take_what_the_decoder_returns(version, count):
    """Decoded elements are C-contiguous rows, which the filters view as wider integers (257 keys: a block
    and one element, once a layout the filters could not view)."""
    quats = np.random.default_rng(count).normal(size=(count, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    stored = np.ascontiguousarray(meshopt.encode_filter_quat(quats, 8, 16)).view(np.uint8).reshape(-1, 8)
    encoded = meshopt.encode_vertex_buffer_level(stored, 2, version=version)
    decoded = codec.decode_attributes(encoded, count, 8)
    assert decoded.flags.c_contiguous
    expected = reference_decode(encoded, count, 8, "QUATERNION").view("<i2").astype(int)
    assert np.abs(codec.unfilter(decoded, "QUATERNION").view("<i2").astype(int) - expected).max() <= 1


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
    (lambda data: b"\xa2" + data[1:], "0xa2"),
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
        codec.unfilter(np.zeros((2, 4), np.uint8), "SEPIA")
    with pytest.raises(ValueError, match="COLOR filter with byteStride 12"):
        codec.unfilter(np.zeros((2, 12), np.uint8), "COLOR")


# --------------------------------------------------------------------------- bitstream version 1

#: The shared shapes plus a count below a group in a wide element, a block and one more, several blocks.
SHAPES_V1 = SHAPES + [(3, 32), (513, 4), (2000, 8)]
KINDS = ("mixed", "random", "constant", "floats", "shorts")


def rows_of(kind: str, count: int, stride: int, seed: int) -> np.ndarray:
    """Rows that make meshoptimizer's version-1 encoder pick each control and channel mode.

    Constant bytes give zero data blocks (control 2), noise literal ones (control 3), small steps
    the 1/2/4-bit groups (controls 0 and 1); float random walks favour 4-byte XOR channels, 16-bit
    random walks 2-byte delta channels.
    """
    rng = np.random.default_rng(seed)
    if kind == "mixed":
        return sample_data(count, stride, seed)
    if kind == "random":
        return rng.integers(0, 256, size=(count, stride), dtype=np.uint8)
    if kind == "constant":
        return np.full((count, stride), 0x5A, dtype=np.uint8)
    if kind == "floats":
        walk = np.cumsum(rng.normal(size=(count, stride // 4)), axis=0).astype("<f4")
        return walk.view(np.uint8).reshape(count, stride)
    walk = np.cumsum(rng.integers(-300, 300, size=(count, stride // 2)), axis=0).astype("<i2")
    return walk.view(np.uint8).reshape(count, stride)


@pytest.mark.parametrize("count, stride", SHAPES_V1)
def test_decodes_the_version_1_streams_meshoptimizer_encodes(count, stride):
    for kind in KINDS:
        data = rows_of(kind, count, stride, seed=count * 7 + stride)
        for level in range(4):
            encoded = meshopt.encode_vertex_buffer_level(data, level, version=1)
            assert encoded[0] == 0xA1
            np.testing.assert_array_equal(codec.decode_attributes(encoded, count, stride), data, err_msg=(kind, level))


def test_the_version_1_streams_use_every_control_and_channel_mode():
    """The streams above cover the format: controls 0-3 in the blocks, channel modes 0, 1 and 2 in the tail."""
    controls, channels = set(), set()
    for count, stride in SHAPES_V1:
        for kind in KINDS:
            for level in range(4):
                encoded = np.frombuffer(meshopt.encode_vertex_buffer_level(rows_of(kind, count, stride, count * 7 + stride),
                                                                           level, version=1), dtype=np.uint8)
                first_block = encoded[1:1 + stride // 4]
                controls |= {int(byte >> shift) & 3 for byte in first_block for shift in (0, 2, 4, 6)}
                channels |= {int(byte) & 3 for byte in encoded[-(stride // 4):]}
    assert controls == {0, 1, 2, 3} and channels == {0, 1, 2}


def test_every_channel_mode_and_rotation_decodes_as_meshoptimizer_decodes_it():
    """A stream's channel bytes rewritten to each mode (XOR with every rotation): the same bytes as meshoptimizer's."""
    for count, stride in ((300, 8), (1000, 12), (17, 64)):
        data = rows_of("floats", count, stride, seed=stride)
        encoded = bytearray(meshopt.encode_vertex_buffer_level(data, 3, version=1))
        rng = np.random.default_rng(count)
        for choice in [0x00, 0x01, *(rotation << 4 | 2 for rotation in range(16))]:
            channels = rng.choice([0x00, 0x01, choice], size=stride // 4)
            channels[0] = choice
            encoded[-(stride // 4):] = bytes(channels.astype(np.uint8))
            ours = codec.decode_attributes(bytes(encoded), count, stride)
            np.testing.assert_array_equal(ours, reference_decode(bytes(encoded), count, stride), err_msg=hex(choice))


def test_corrupted_version_1_streams_fail_as_meshoptimizer_fails():
    """Bytes changed, dropped or added anywhere but the channel modes: a ValueError exactly where meshoptimizer
    also refuses the stream, and otherwise meshoptimizer's bytes; never another exception."""
    rng = np.random.default_rng(21)
    for count, stride, kind in ((300, 8, "mixed"), (600, 12, "floats"), (40, 64, "random"), (20, 4, "shorts")):
        encoded = meshopt.encode_vertex_buffer_level(rows_of(kind, count, stride, 5), 2, version=1)
        body = len(encoded) - stride // 4
        for trial in range(60):
            at = int(rng.integers(1, body))
            how = trial % 3
            if how == 0:
                mutated = encoded[:at] + bytes([int(rng.integers(0, 256))]) + encoded[at + 1:]
            elif how == 1:
                mutated = encoded[:at] + encoded[at + int(rng.integers(1, 9)):]
            else:
                mutated = encoded[:at] + bytes(rng.integers(0, 256, size=int(rng.integers(1, 9)), dtype=np.uint8)) + encoded[at:]
            try:
                expected = reference_decode(mutated, count, stride)
            except ValueError:
                expected = None
            if expected is None:
                with pytest.raises(ValueError):
                    codec.decode_attributes(mutated, count, stride)
            else:
                np.testing.assert_array_equal(codec.decode_attributes(mutated, count, stride), expected)


@pytest.mark.parametrize("mutation, message", [
    (lambda data: data[:30] + data[-24:], "stream ends inside a block"),
    (lambda data: data[:30], "channel mode byte|stream"),
    (lambda data: data[:10], "expected at least"),
    (lambda data: data[:1] + b"\0" * 5 + data[1:], "left over"),
    (lambda data: data[:-2] + b"\x03\x00", "channel mode byte 0x03 for bytes 0..3"),
    (lambda data: data[:-2] + b"\x00\x13", "channel mode byte 0x13 for bytes 4..7"),  # low bits 3
])
def test_bad_version_1_streams_are_refused(mutation, message):
    encoded = meshopt.encode_vertex_buffer_level(sample_data(300, 8, seed=9), 2, version=1)
    with pytest.raises(ValueError, match=message):
        codec.decode_attributes(mutation(encoded), 300, 8)


def test_a_count_the_stream_cannot_hold_is_refused_before_walking():
    encoded = meshopt.encode_vertex_buffer_level(sample_data(300, 8, seed=9), 2, version=1)
    with pytest.raises(ValueError, match="cannot hold 3000000000 elements"):
        codec.decode_attributes(encoded, 3_000_000_000, 8)


def test_a_literal_data_block_past_the_end_is_refused():
    data = rows_of("random", 200, 4, seed=3)
    encoded = meshopt.encode_vertex_buffer_level(data, 2, version=1)
    assert encoded[1] == 0xFF  # the four bytes of the block are literal
    with pytest.raises(ValueError, match="literal"):
        codec.decode_attributes(encoded[:150] + encoded[-24:], 200, 4)


def test_ext_meshopt_compression_takes_version_0_only():
    encoded = meshopt.encode_vertex_buffer_level(sample_data(50, 8, seed=1), 2, version=1)
    with pytest.raises(ValueError, match=r"0xa1 \(version 1, KHR_meshopt_compression's codec\); expected 0xa0"):
        codec.decode_attributes(encoded, 50, 8, versions=(0,))


@pytest.mark.parametrize("stride", [4, 8])
def test_color_filter_matches_meshoptimizer(stride):
    rng = np.random.default_rng(40 + stride)
    colors = rng.random(size=(500, 4))
    colors[:7] = [[0, 0, 0, 0], [1, 1, 1, 1], [1, 0, 0, 1], [0, 1, 0, 0.5], [0, 0, 1, 0], [0.5, 0.5, 0.5, 1], [1, 1, 0, 0]]
    unsigned = "<u1" if stride == 4 else "<u2"
    top = 255 if stride == 4 else 65535
    for bits in ((2, 5, 8) if stride == 4 else (6, 12, 16)):
        stored = np.ascontiguousarray(meshopt.encode_filter_color(colors, stride, bits)).view(np.uint8).reshape(-1, stride)
        encoded = meshopt.encode_vertex_buffer_level(stored, 2, version=1)
        expected = reference_decode(encoded, 500, stride, "COLOR").view(unsigned).astype(int)
        ours = codec.unfilter(codec.decode_attributes(encoded, 500, stride), "COLOR").view(unsigned).astype(int)
        # The specification allows one unit in the last place (meshoptimizer's 8-bit SSE path uses an
        # approximate reciprocal); nearly all agree exactly.
        assert np.abs(ours - expected).max() <= 1 and (ours == expected).mean() > 0.99, bits
        # And the colours come back within the K-bit quantisation (alpha has K-1 bits).
        error = np.abs(ours / top - colors)
        assert error[:, :3].max() <= 2.0 ** (1 - bits) * 1.5 and error[:, 3].max() <= 2.0 ** (2 - bits) * 1.5, bits
