"""quatanim's meshopt codec against meshoptimizer 1.3's own, the npm package three.js runs (tests/meshopt_node.py).

The reference is ``MeshoptDecoder.decodeGltfBuffer`` (WebAssembly, SIMD build) and ``MeshoptEncoder``
from the ``meshoptimizer`` npm package pinned in tests/validator, run in node; nothing here
re-derives what they compute. Covered:

- every compressed view of gltfpack's ``-c``, ``-cc``, ``-cz`` and ``-ce khr`` outputs of the
  samples, of the committed corpus and of a generated capture-like rig with many keys decodes,
  through the codec and through the reader, to meshoptimizer's bytes (every filter, both
  bitstream versions);
- random and corner-case data through every filter, and streams of every version, level, channel
  mode and corruption, decoded (or refused) as meshoptimizer decodes (or refuses) them;
- the encoders: :func:`filter_quaternions` (bits 4..16) and :func:`filter_exponential` (every mode,
  bits 1..24) give meshopt_encodeFilterQuat's and meshopt_encodeFilterExp's words, and what
  :func:`encode_attributes` writes comes back through meshoptimizer's decoder byte for byte.
"""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import meshopt_node as reference
from mocap_sample import mocap_bvh
from node_tools import node_tool
from quatanim.io import gltf
from quatanim.io.gltf import meshopt as codec

meshopt = pytest.importorskip("meshopt")  # the PyPI binding: a second, in-process encoder for version 1 streams

HERE = os.path.dirname(os.path.abspath(__file__))
SAMPLES = os.path.join(HERE, os.pardir, "samples")
CORPUS = os.path.join(HERE, "corpus")
#: gltfpack flag sets: EXT version 0 without and with filters, KHR version 1 without and with filters
#: (gltfpack 1.3's -cz writes exactly what -cc -ce khr writes; a test checks that).
FLAGS = [("-c",), ("-cc",), ("-cz",), ("-c", "-ce", "khr")]
#: Filters and the strides they take.
FILTER_STRIDES = [("NONE", 4), ("NONE", 12), ("OCTAHEDRAL", 4), ("OCTAHEDRAL", 8), ("QUATERNION", 8),
                  ("EXPONENTIAL", 4), ("EXPONENTIAL", 12), ("COLOR", 4), ("COLOR", 8)]
REFERENCE = settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                           HealthCheck.data_too_large])


def ours(request: dict) -> bytes:
    """quatanim's codec on one reference request (ATTRIBUTES): decode, then unfilter."""
    elements = codec.decode_attributes(request["source"], request["count"], request["stride"])
    return codec.unfilter(elements, request.get("filter", "NONE")).tobytes()


def test_the_reference_is_meshoptimizer_1_3_pinned_beside_the_validator_with_its_simd_decoder():
    info = reference.reference_info()
    assert info["version"].startswith("1.3.") and info["simd"], info
    with open(os.path.join(reference.VALIDATOR_DIR, "package.json")) as stream:
        pinned = json.load(stream)["dependencies"]["meshoptimizer"]
    with open(os.path.join(reference.VALIDATOR_DIR, "package-lock.json")) as stream:
        locked = json.load(stream)["packages"]["node_modules/meshoptimizer"]["version"]
    assert pinned == locked == info["version"]


# --------------------------------------------------------------------------- files as shipped


@pytest.fixture(scope="module")
def shipped(tmp_path_factory, run_cli):
    """gltfpack outputs (every flag set) of the samples and of a capture-like rig, and the corpus' packed files."""
    gltfpack = node_tool("gltfpack")
    root = tmp_path_factory.mktemp("shipped")
    bvh = root / "capture.bvh"
    bvh.write_text(mocap_bvh(frames=1200))  # 19 joints x 1200 keys: a rotation view of many blocks
    done = run_cli(["resample", str(bvh), "--fps", "30", "-o", str(root / "capture.glb")])
    assert done.status == 0, done.stderr
    sources = {"rig": os.path.join(SAMPLES, "rig.glb"), "multi": os.path.join(SAMPLES, "multi_animation.glb"),
               "capture": str(root / "capture.glb")}
    files = [os.path.join(CORPUS, name) for name in ("rig_c.glb", "rig_cc.glb", "rig_khr.glb", "multi_c.glb",
                                                     "multi_cc.glb")]
    for name, source in sources.items():
        for flags in FLAGS:
            out = str(root / f"{name}{''.join(flags)}.glb")
            done = subprocess.run([gltfpack, "-i", source, "-o", out, *flags], capture_output=True, text=True,
                                  timeout=300)
            assert done.returncode == 0, done.stderr
            files.append(out)
    out = str(root / "capture-cc.gltf")  # a .gltf with its .bin beside it
    subprocess.run([gltfpack, "-i", sources["capture"], "-o", out, "-cc"], check=True, capture_output=True, timeout=300)
    return files + [out]


def test_every_compressed_view_of_gltfpack_files_decodes_as_meshoptimizer_decodes_it(shipped):
    requests, where = [], []
    for path in shipped:
        for index, request in reference.compressed_views(path).items():
            if request["mode"] == "ATTRIBUTES":  # TRIANGLES/INDICES (mesh indices) quatanim never decodes
                requests.append(request)
                where.append((os.path.basename(path), index, request["filter"]))
    expected = reference.decode_views(requests)
    for request, decoded, at in zip(requests, expected, where):
        assert ours(request) == decoded, at
    # The files cover what the test is for: every filter, both bitstream versions, views of many blocks.
    assert {filter_name for _, _, filter_name in where} == set(codec.FILTERS)
    assert {request["source"][0] for request in requests} == {0xA0, 0xA1}
    assert max(request["count"] for request in requests) > 10 * codec.block_elements(8)


def test_the_reader_decodes_views_as_meshoptimizer_decodes_them(shipped):
    """What quatanim's glTF reader decoded for the animation (its cache of decoded views) is meshoptimizer's bytes."""
    views = {(path, index): request for path in shipped for index, request in reference.compressed_views(path).items()}
    expected = dict(zip(views, reference.decode_views(list(views.values()))))
    checked = 0
    for path in shipped:
        decoded = gltf.read(path).source._loader.decoded
        assert decoded, path
        for index, data in decoded.items():
            assert bytes(data) == expected[path, index], (os.path.basename(path), index)
            checked += 1
    assert checked >= 3 * len(shipped)
    # decode_gltf gives the same, from a .glb and from a .gltf with its .bin beside it
    for path in (shipped[0], shipped[-1]):
        assert reference.decode_gltf(path) == {index: expected[path, index] for key_path, index in views
                                               if key_path == path}


def test_gltfpack_cz_is_cc_with_the_khr_extension(shipped, tmp_path):
    """Why -cz stands for both: gltfpack 1.3 writes the same bytes for -cz and for -cc -ce khr."""
    out = str(tmp_path / "rig-cc-khr.glb")
    subprocess.run([node_tool("gltfpack"), "-i", os.path.join(SAMPLES, "rig.glb"), "-o", out, "-cc", "-ce", "khr"],
                   check=True, capture_output=True, timeout=300)
    with open(out, "rb") as ours_, open(next(path for path in shipped if path.endswith("rig-cz.glb")), "rb") as cz:
        assert ours_.read() == cz.read()


def test_quaternion_keys_decode_in_meshoptimizers_unscaled_form(shipped):
    """On the capture rig's ``-cc`` file some keys decode differently when the components are scaled before w is
    rebuilt (the specification's formulation); quatanim gives meshoptimizer's value on every one."""
    path = next(path for path in shipped if path.endswith("capture-cc.glb"))
    views = {index: request for index, request in reference.compressed_views(path).items()
             if request["filter"] == "QUATERNION"}
    expected = reference.decode_gltf(path)
    differing = 0
    for index, request in views.items():
        stored = codec.decode_attributes(request["source"], request["count"], 8).view("<i2").reshape(-1, 4)
        one = (stored[:, 3].astype(np.int32) | 3).astype(np.float32)
        xyz = stored[:, :3].astype(np.float32) * (np.float32(1 / np.sqrt(2)) / one)[:, None]
        w = np.sqrt(np.maximum(np.float32(0), np.float32(1) - (xyz * xyz).sum(axis=1, dtype=np.float32)))
        scaled_first = np.trunc(w * np.float32(32767) + np.float32(0.5)).astype(np.int16)
        reference_w = np.frombuffer(expected[index], "<i2").reshape(-1, 4)[np.arange(len(stored)), stored[:, 3] & 3]
        differing += int((scaled_first != reference_w).sum())
        assert ours(request) == expected[index]
    assert differing > 0


# --------------------------------------------------------------------------- random and corner-case data


def corner_rows(filter_name: str, stride: int) -> np.ndarray:
    """Stored values at the edges of each filter's arithmetic, as bytes (count, stride)."""
    if filter_name == "EXPONENTIAL":
        exponents = np.array([-128, -127, -126, -100, -24, -1, 0, 1, 23, 103, 104, 126, 127])
        mantissas = np.array([0, 1, -1, 2, 3, (1 << 23) - 1, -(1 << 23), 12345, -54321, 1 << 22])
        words = ((exponents[:, None] << 24) | (mantissas[None, :] & 0xFFFFFF)).ravel()
        words = np.resize(words.astype(np.int64).astype(np.uint32), (-(-words.size // (stride // 4)), stride // 4))
        return words.astype("<u4").view(np.uint8).reshape(-1, stride)
    if stride % 8:
        edges = np.array([0, 1, 2, 3, 63, 64, 127, 128, 129, 200, 254, 255], dtype=np.uint8)
    else:
        edges = np.array([0, 1, 3, 4, 32767, 32766, 32768, 32769, 65535, 65533, 16383, 4095, 23170, 46341],
                         dtype=np.uint16)
    grid = np.stack(np.meshgrid(edges, edges, edges, edges, indexing="ij"), axis=-1).reshape(-1, 4)
    flat = np.ascontiguousarray(grid.astype(edges.dtype.newbyteorder("<"))).view(np.uint8).ravel()
    return flat[:flat.size - flat.size % stride].reshape(-1, stride)


def test_corner_values_through_every_filter_decode_as_meshoptimizer_decodes_them():
    """Every combination of edge values per component (zero, ±1, the range ends, 1/sqrt(2) and the all-ones bits,
    exponents that wrap) for each filter and stride, both bitstream versions."""
    requests = []
    for filter_name, stride in FILTER_STRIDES:
        rows = corner_rows(filter_name, stride)
        for version in (0, 1):
            source = meshopt.encode_vertex_buffer_level(rows, 2, version=version)
            requests.append({"source": source, "count": len(rows), "stride": stride, "filter": filter_name,
                             "mode": "ATTRIBUTES"})
    for request, expected in zip(requests, reference.decode_views(requests)):
        assert ours(request) == expected, (request["filter"], request["stride"], request["source"][0])


@st.composite
def views(draw):
    """A random view: a filter and its stride, elements of random bytes (or random words of a chosen width)."""
    filter_name, stride = draw(st.sampled_from(FILTER_STRIDES))
    count = draw(st.integers(1, 300))
    rows = draw(hnp.arrays(np.uint8, (count, stride), elements=st.integers(0, 255)))
    version = draw(st.sampled_from([0, 1]))
    level = draw(st.integers(0, 3))
    return {"source": meshopt.encode_vertex_buffer_level(rows, level, version=version) if version
            else codec.encode_attributes(rows), "count": count, "stride": stride, "filter": filter_name,
            "mode": "ATTRIBUTES", "rows": rows}


@REFERENCE
@given(st.lists(views(), min_size=1, max_size=30))
def test_random_views_through_every_filter_decode_as_meshoptimizer_decodes_them(batch):
    """Random stored bytes, compressed by quatanim (version 0) or by meshoptimizer (version 1): both decoders agree
    byte for byte, before and after the filter."""
    unfiltered = [{**request, "filter": "NONE"} for request in batch]
    decoded = reference.decode_views(batch + unfiltered)
    for request, expected, plain in zip(batch, decoded, decoded[len(batch):]):
        assert plain == request["rows"].tobytes()
        assert ours(request) == expected, (request["filter"], request["stride"])


@st.composite
def unit_quaternions(draw, count=st.integers(1, 200)):
    n = draw(count)
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    quats = rng.normal(size=(n, 4))
    if draw(st.booleans()):  # ties and exact values: equal largest components, zeros, ±1
        quats = np.round(quats * 2) / 2
        quats[np.all(quats == 0, axis=1)] = [0, 0, 0, 1]
    return quats / np.linalg.norm(quats, axis=1, keepdims=True)


@REFERENCE
@given(unit_quaternions(), st.integers(4, 16))
def test_quaternions_filtered_by_quatanim_decode_as_meshoptimizer_decodes_them(quats, bits):
    stored = codec.filter_quaternions(quats, bits).view(np.uint8).reshape(-1, 8)
    request = {"source": codec.encode_attributes(stored), "count": len(quats), "stride": 8, "filter": "QUATERNION"}
    expected, = reference.decode_views([request])
    assert ours(request) == expected
    # and the filter's error is what filter_quaternions documents: 1 / (2 sqrt(2) top) for the three stored
    # components, 6 and 6 times that and its square for the rebuilt one; plus the decoder's rounding to 1/32767
    decoded = np.frombuffer(expected, "<i2").reshape(-1, 4) / 32767.0
    sign = np.where(np.sum(decoded * quats, axis=1) < 0, -1.0, 1.0)[:, None]
    error = np.abs(decoded - sign * quats)
    step = 1 / (2 * np.sqrt(2) * ((1 << (bits - 1)) - 1))
    rebuilt = np.arange(4) == (stored.view("<i2")[:, 3:4] & 3)
    slack = 1.0 / 32767 + 1e-7
    assert np.all(error[~rebuilt] <= step + slack)
    assert np.all(error[rebuilt] <= 6 * step + 6 * step ** 2 + slack)


# --------------------------------------------------------------------------- bitstreams


def stream_rows(kind: str, count: int, stride: int, rng) -> np.ndarray:
    if kind == "random":
        return rng.integers(0, 256, size=(count, stride), dtype=np.uint8)
    if kind == "floats":
        return np.cumsum(rng.normal(size=(count, stride // 4)), axis=0).astype("<f4").view(np.uint8).reshape(count, -1)
    if kind == "shorts":
        walk = np.cumsum(rng.integers(-300, 300, size=(count, stride // 2)), axis=0).astype("<i2")
        return walk.view(np.uint8).reshape(count, stride)
    rows = rng.integers(0, 256, size=(count, stride), dtype=np.uint8)
    rows[:, 0::4] = 7
    rows[:, 1::4] = np.cumsum(rng.integers(-1, 2, size=rows[:, 1::4].shape), axis=0).astype(np.uint8)
    return rows


def test_streams_of_meshoptimizers_encoder_at_every_version_and_level_decode_to_their_elements():
    """The npm package's encoder (1.3), versions 0 and 1, levels 0-3, counts around groups and blocks."""
    rng = np.random.default_rng(7)
    shapes = [(1, 4), (15, 4), (16, 8), (17, 12), (255, 16), (257, 8), (513, 4), (1000, 12), (300, 64), (40, 256)]
    inputs = [(stream_rows(kind, count, stride, rng), version, level)
              for count, stride in shapes for kind in ("random", "floats", "shorts", "mixed")
              for version in (0, 1) for level in (0, 1, 2, 3)]
    encoded = reference.encode_views([{"data": rows, "version": version, "level": level}
                                      for rows, version, level in inputs])
    requests = [{"source": source, "count": len(rows), "stride": rows.shape[1]}
                for source, (rows, _, _) in zip(encoded, inputs)]
    for request, expected, (rows, version, level) in zip(requests, reference.decode_views(requests), inputs):
        assert request["source"][0] == 0xA0 | version
        assert expected == rows.tobytes()
        assert ours(request) == expected, (rows.shape, version, level)


def test_every_channel_mode_byte_decodes_or_is_refused_as_meshoptimizer_does():
    """All 256 values of a version-1 channel mode byte (low 2 bits the mode, high 4 the XOR rotation; the rest
    ignored, mode 3 refused), on a stream meshoptimizer wrote."""
    rng = np.random.default_rng(8)
    rows = stream_rows("floats", 300, 8, rng)
    encoded = bytearray(meshopt.encode_vertex_buffer_level(rows, 3, version=1))
    requests = []
    for byte in range(256):
        encoded[-2] = byte
        requests.append({"source": bytes(encoded), "count": 300, "stride": 8})
    for byte, request, expected in zip(range(256), requests, reference.decode_views(requests, errors="return")):
        if isinstance(expected, Exception):
            assert byte & 3 == 3
            with pytest.raises(ValueError, match="channel mode byte"):
                ours(request)
        else:
            assert ours(request) == expected, hex(byte)


def mutations(encoded: bytes, rng, trials: int, protect: int) -> list[bytes]:
    """Streams with a byte changed, bytes dropped or bytes inserted somewhere before the last ``protect`` bytes."""
    out = []
    body = len(encoded) - protect
    for trial in range(trials):
        at = int(rng.integers(1, body))
        how = trial % 3
        if how == 0:
            out.append(encoded[:at] + bytes([int(rng.integers(0, 256))]) + encoded[at + 1:])
        elif how == 1:
            out.append(encoded[:at] + encoded[at + int(rng.integers(1, 9)):])
        else:
            out.append(encoded[:at] + bytes(rng.integers(0, 256, size=int(rng.integers(1, 9)), dtype=np.uint8))
                       + encoded[at:])
    return out


def test_corrupted_streams_are_refused_exactly_where_meshoptimizer_refuses_them():
    """Changed, dropped and added bytes in streams of both versions: a ValueError where meshoptimizer also refuses
    the stream, otherwise meshoptimizer's bytes; counts of zero with bytes left over refused by both."""
    rng = np.random.default_rng(21)
    requests = []
    for count, stride, kind in ((300, 8, "mixed"), (600, 12, "floats"), (40, 64, "random"), (20, 4, "shorts")):
        rows = stream_rows(kind, count, stride, rng)
        for version in (0, 1):
            encoded = meshopt.encode_vertex_buffer_level(rows, 2, version=version)
            protect = stride // 4 if version else 0
            for mutated in mutations(encoded, rng, 80, protect):
                requests.append({"source": mutated, "count": count, "stride": stride})
    for version, tail in ((0, 32), (1, 24)):
        empty = bytes([0xA0 | version]) + bytes(tail)
        requests += [{"source": empty, "count": 0, "stride": 8}, {"source": empty + b"\0", "count": 0, "stride": 8},
                     {"source": empty[:1] + b"\0" + empty[1:], "count": 0, "stride": 8}]
    refused = 0
    for request, expected in zip(requests, reference.decode_views(requests, errors="return")):
        if isinstance(expected, Exception):
            refused += 1
            with pytest.raises(ValueError):
                ours(request)
        else:
            assert ours(request) == expected
    assert 0.2 * len(requests) < refused < 0.95 * len(requests)


# --------------------------------------------------------------------------- encoders


def test_filter_quaternions_gives_meshopt_encodeFilterQuats_words_at_every_bit_depth():
    rng = np.random.default_rng(11)
    quats = rng.normal(size=(2000, 4))
    quats[:200] = np.round(quats[:200] * 2) / 2  # equal largest components, zeros, exact halves
    quats[:4] = [[0, 0, 0, 1], [1, 0, 0, 0], [0.5, -0.5, 0.5, -0.5], [-1, 0, 0, 0]]
    quats[np.all(quats == 0, axis=1)] = [0, 1, 0, 0]
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    quats[-1] = [0.9, 0.1, -0.3, 0.2]  # not unit: the encoder takes what it is given
    bit_depths = range(4, 17)
    expected = reference.encode_filters([{"filter": "QUATERNION", "values": quats, "stride": 8, "bits": bits}
                                         for bits in bit_depths])
    for bits, words in zip(bit_depths, expected):
        assert codec.filter_quaternions(quats, bits).tobytes() == words, bits
        binding = np.ascontiguousarray(meshopt.encode_filter_quat(quats.astype(np.float32), 8, bits))
        assert binding.tobytes() == words, bits  # the PyPI binding agrees too


def exp_values(rng, count: int = 600) -> np.ndarray:
    """Floats over many magnitudes, with zeros, negative zeros, denormals, powers of two and rounding ties."""
    values = rng.normal(size=(count, 3)) * np.array([100.0, 0.01, 1e-30])
    values[::7, 1] = 0.0
    values[::11] = 0.0
    values[3::13, 0] = -0.0
    values[:20, 2] = rng.normal(size=20) * 1e-39  # float32 denormals
    values[20:40] = 2.0 ** rng.integers(-60, 60, size=(20, 3)) * rng.choice([-1, 1], size=(20, 3))
    values[40:60] = (rng.integers(-4000, 4000, size=(20, 3)) + 0.5) / 64  # ties at several steps
    values[60:70, 0] = rng.normal(size=10) * 1e-35  # below the -100 exponent floor with the rest of the row tiny
    values[60:70, 1:] = 0.0
    values[70] = [3.0e38, -3.0e38, 1.0]  # near float32's largest (for 3 bits and more)
    return values


EXP_BITS = [1, 2, 3, 8, 12, 15, 16, 20, 23, 24]


def test_filter_exponential_gives_meshopt_encodeFilterExps_words_in_every_mode():
    rng = np.random.default_rng(12)
    values = exp_values(rng)
    cases = [(mode, bits) for mode in codec.EXP_MODES for bits in EXP_BITS]
    inputs = [values if bits >= 3 else values[np.abs(values).max(axis=1) < 2.0 ** 125] for _, bits in cases]
    expected = reference.encode_filters([{"filter": "EXPONENTIAL", "values": data, "stride": 12, "bits": bits,
                                          "mode": mode} for (mode, bits), data in zip(cases, inputs)])
    for (mode, bits), data, words in zip(cases, inputs, expected):
        assert codec.filter_exponential(data, bits, mode).tobytes() == words, (mode, bits)
        binding = meshopt.encode_filter_exp(data.astype(np.float32), bits, reference.EXP_MODES[mode])
        assert np.ascontiguousarray(binding).tobytes() == words, (mode, bits)
    assert codec.filter_exponential(values, 16).tobytes() == expected[cases.index(("shared-component", 16))]


@REFERENCE
@given(st.integers(1, 400), st.integers(1, 8), st.sampled_from(EXP_BITS), st.sampled_from(codec.EXP_MODES),
       st.integers(0, 2 ** 32 - 1), st.floats(-40, 40))
def test_filter_exponential_is_within_half_a_step_of_its_exponent_through_meshoptimizers_decoder(
        count, width, bits, mode, seed, magnitude):
    """Decoded by meshoptimizer, every component is within 2^(e-1) of the float32 input, e its word's exponent;
    with a shared exponent that is 2^(E - bits) for the largest frexp exponent E of the values sharing it."""
    rng = np.random.default_rng(seed)
    values = rng.normal(size=(count, width)) * 2.0 ** magnitude
    values[rng.random(size=values.shape) < 0.1] = 0.0
    words = codec.filter_exponential(values, bits, mode)
    request = {"source": codec.encode_attributes(words.view(np.uint8).reshape(count, -1)), "count": count,
               "stride": 4 * width, "filter": "EXPONENTIAL"}
    expected, = reference.decode_views([request])
    assert ours(request) == expected
    decoded = np.frombuffer(expected, "<f4").reshape(count, width).astype(np.float64)
    exact = values.astype(np.float32).astype(np.float64)
    step = 2.0 ** (words >> 24).astype(np.float64)
    assert np.all(np.abs(decoded - exact) <= step / 2)
    if mode in ("shared-component", "shared-vector"):
        frexp = np.frexp(exact)[1]
        shared = frexp.max(axis=0, keepdims=True) if mode == "shared-component" else frexp.max(axis=1, keepdims=True)
        bound = 2.0 ** (np.maximum(np.where(exact != 0, shared, -100), -100) - bits)
        assert np.all(np.abs(decoded - exact) <= np.broadcast_to(np.maximum(bound, 2.0 ** (-100 - bits)), exact.shape))


def test_filter_exponential_refuses_what_meshoptimizer_cannot_encode():
    with pytest.raises(ValueError, match="bits 25; expected 1 to 24"):
        codec.filter_exponential(np.ones((2, 3)), 25)
    with pytest.raises(ValueError, match="exponent mode 'shared'"):
        codec.filter_exponential(np.ones((2, 3)), 12, "shared")
    with pytest.raises(ValueError, match=r"shape \(n, k\) with k from 1 to 64, got \(3,\)"):
        codec.filter_exponential(np.ones(3), 12)
    with pytest.raises(ValueError, match="finite"):
        codec.filter_exponential(np.array([[1.0, np.nan]]), 12)
    with pytest.raises(ValueError, match="float32's range"):
        codec.filter_exponential(np.array([[1e39]]), 12)
    with pytest.raises(ValueError, match="magnitude 2\\^127 and above cannot take 2-bit mantissas"):
        codec.filter_exponential(np.array([[1.0], [2.0 ** 127]]), 2, "shared-component")
    assert codec.filter_exponential(np.array([[1.0], [2.0 ** 127]]), 3).shape == (2, 1)
    with pytest.raises(ValueError, match="bits 3; expected 4 to 16"):
        codec.filter_quaternions(np.array([[0.0, 0.0, 0.0, 1.0]]), 3)


def real_views(shipped) -> list[tuple[np.ndarray, str]]:
    """The decoded elements of every ATTRIBUTES view of the shipped files (keys, rotations, translations, mesh
    attributes), with their filter."""
    out = []
    for path in shipped[:8]:
        for request in reference.compressed_views(path).values():
            if request["mode"] == "ATTRIBUTES":
                out.append((codec.decode_attributes(request["source"], request["count"], request["stride"]),
                            request["filter"]))
    return out


def test_what_encode_attributes_writes_decodes_through_meshoptimizer_to_the_same_bytes(shipped):
    """Real views (stored bytes, before their filter) and random ones, written by quatanim's encoder: meshoptimizer
    decodes them to exactly those bytes, and, through each view's filter, to what quatanim's decoder gives."""
    rng = np.random.default_rng(13)
    elements = real_views(shipped)
    elements += [(stream_rows(kind, count, stride, rng), "NONE") for kind in ("random", "floats", "mixed")
                 for count, stride in ((1, 4), (16, 8), (257, 8), (1000, 12), (300, 64), (40, 256))]
    requests = [{"source": codec.encode_attributes(rows), "count": len(rows), "stride": rows.shape[1]}
                for rows, _ in elements]
    filtered = [{**request, "filter": filter_name} for request, (_, filter_name) in zip(requests, elements)]
    decoded = reference.decode_views(requests + filtered)
    for (rows, _), request, plain, after in zip(elements, filtered, decoded, decoded[len(requests):]):
        assert plain == rows.tobytes()
        assert ours(request) == after
    assert {filter_name for _, filter_name in elements} >= {"NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL"}


@REFERENCE
@given(st.integers(1, 40), st.integers(1, 600), st.integers(0, 2 ** 32 - 1))
def test_random_elements_written_by_encode_attributes_decode_through_meshoptimizer(stride4, count, seed):
    rng = np.random.default_rng(seed)
    rows = stream_rows(["random", "floats", "shorts", "mixed"][seed % 4], count, 4 * stride4, rng)
    decoded, = reference.decode_views([{"source": codec.encode_attributes(rows), "count": count,
                                        "stride": 4 * stride4}])
    assert decoded == rows.tobytes()


def test_files_quatanim_writes_with_meshopt_decode_through_meshoptimizer_as_quatanim_reads_them(tmp_path, run_cli):
    """``--compress meshopt`` output (QUATERNION-filtered rotations, lossless keys and translations): meshoptimizer
    decodes every compressed view to the bytes quatanim's reader decodes."""
    written = []
    for sample in ("rig.glb", "multi_animation.glb"):
        out = str(tmp_path / f"{sample[:-4]}_meshopt.glb")
        done = run_cli(["resample", os.path.join(SAMPLES, sample), "--fps", "30", "--compress", "meshopt", "-o", out])
        assert done.status == 0, done.stderr
        written.append(out)
    for path in written:
        expected = reference.decode_gltf(path)
        filters = {request["filter"] for request in reference.compressed_views(path).values()}
        assert "QUATERNION" in filters
        decoded = gltf.read(path).source._loader.decoded
        assert decoded
        for index, data in decoded.items():
            assert bytes(data) == expected[index], (path, index)


# --------------------------------------------------------------------------- the harness itself


def test_the_harness_decodes_every_mode_and_reports_refusals():
    """TRIANGLES and INDICES views (encoded by the same package) come back as they went in; a refused view raises
    a ReferenceDecodeError naming it, or takes its place with errors="return"; bad arguments are refused."""
    rng = np.random.default_rng(14)
    triangles = rng.integers(0, 500, size=300 * 3).astype("<u4")
    sequence = np.sort(rng.integers(0, 70000, size=1001)).astype("<u4")
    short = rng.integers(0, 2000, size=99).astype("<u2")
    data = [(triangles, "TRIANGLES", 4), (sequence, "INDICES", 4), (short, "TRIANGLES", 2)]
    encoded = reference.encode_views([{"data": values.view(np.uint8).reshape(-1, stride), "mode": mode}
                                      for values, mode, stride in data])
    requests = [{"source": source, "count": values.size, "stride": stride, "mode": mode}
                for source, (values, mode, stride) in zip(encoded, data)]
    decoded = reference.decode_views(requests)
    # encodeIndexBuffer reorders each triangle's vertices by rotation; the set of triangles is kept
    got = np.frombuffer(decoded[0], "<u4").reshape(-1, 3)
    assert sorted(map(tuple, np.sort(got, axis=1))) == sorted(map(tuple, np.sort(triangles.reshape(-1, 3), axis=1)))
    assert decoded[1] == sequence.tobytes()
    assert sorted(map(tuple, np.sort(np.frombuffer(decoded[2], "<u2").reshape(-1, 3), axis=1))) == \
        sorted(map(tuple, np.sort(short.reshape(-1, 3), axis=1)))
    broken = {"source": b"\xa0" + bytes(10), "count": 5, "stride": 8}
    with pytest.raises(reference.ReferenceDecodeError, match="item 1: Malformed buffer data"):
        reference.decode_views([requests[1], broken])
    result = reference.decode_views([broken, requests[1]], errors="return")
    assert isinstance(result[0], reference.ReferenceDecodeError) and result[1] == sequence.tobytes()
    with pytest.raises(ValueError, match="stride 6"):
        reference.decode_views([{"source": b"", "count": 1, "stride": 6, "mode": "ATTRIBUTES"}])
    with pytest.raises(ValueError, match="filter QUATERNION with stride 4"):
        reference.decode_views([{"source": b"", "count": 1, "stride": 4, "filter": "QUATERNION"}])
    assert reference.decode_views([]) == []


def test_without_the_npm_package_the_reference_tests_fail_in_ci_and_skip_locally(monkeypatch, tmp_path):
    monkeypatch.setattr(reference, "PACKAGE", str(tmp_path / "missing" / "package.json"))
    request = {"source": b"\xa0" + bytes(32), "count": 0, "stride": 8}
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI must run meshoptimizer's reference decoder: the meshoptimizer "
                                                    r"npm package is not installed; run `make test`"):
        reference.decode_views([request])
    monkeypatch.setenv("CI", "")
    with pytest.raises(pytest.skip.Exception, match="not installed"):
        reference.decode_views([request])
