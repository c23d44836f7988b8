"""Tests of quatanim.io.gltf: reading, writing, preservation, conformance and bad input.

Independent references: ``tests/gltf_reference.py`` (accessors decoded element by element with
pygltflib, samplers evaluated with the specification's formulas) and the Khronos validator
(``tests/gltf_validator.py``). Handmade files are assembled here from raw JSON and bytes.
"""

from __future__ import annotations

import base64
import copy
import hashlib
import json
import os
import shutil
import struct
import time
import tracemalloc
import warnings

import numpy as np
import pytest

import gltf_reference as ref
from gltf_validator import assert_valid, validate, warning_codes
from quatanim.errors import FormatError, IgnoredDataWarning, InputError, OutputError
from quatanim.io import gltf
from quatanim.track import Asset, Clip, Track

SAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "samples")
SAMPLE_FILES = ["interpolations.gltf", "multi_animation.glb", "rig.glb", "quantized.gltf", "sparse.glb"]
F32 = 1e-6  # float32 precision on values of magnitude ~1


def sample(name: str) -> str:
    return os.path.join(SAMPLES, name)


def digest(path) -> str:
    with open(path, "rb") as stream:
        return hashlib.sha256(stream.read()).hexdigest()


# -- building files by hand -------------------------------------------------------------


def glb_bytes(document: dict, blob: bytes | None) -> bytes:
    text = json.dumps(document).encode()
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    if blob is not None:
        blob = blob + b"\0" * (-len(blob) % 4)
        chunks += struct.pack("<II", len(blob), 0x004E4942) + blob
    return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks


def minimal(times=(0.0, 0.5, 1.0), outputs=None, interpolation="LINEAR", path="rotation", component=5126,
            normalized=False):
    """A one-node, one-channel glTF document and its buffer (outputs in glTF order)."""
    times = np.asarray(times, dtype="<f4")
    if outputs is None:
        angles = np.linspace(0, 1.2, len(times))
        outputs = np.stack([np.zeros_like(angles), np.sin(angles / 2), np.zeros_like(angles), np.cos(angles / 2)], 1)
    outputs = np.asarray(outputs)
    out_bytes = outputs.astype(gltf.COMPONENT_DTYPES[component]).tobytes()
    blob = times.tobytes() + out_bytes
    width = outputs.shape[1] if outputs.ndim == 2 else 1
    document = {
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "bone"}],
        "buffers": [{"byteLength": len(blob)}],
        "bufferViews": [{"buffer": 0, "byteLength": times.nbytes},
                        {"buffer": 0, "byteOffset": times.nbytes, "byteLength": len(out_bytes)}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(times), "type": "SCALAR",
             "min": [float(times.min())], "max": [float(times.max())]},
            {"bufferView": 1, "componentType": component, "count": len(outputs),
             "type": {1: "SCALAR", 3: "VEC3", 4: "VEC4"}[width], **({"normalized": True} if normalized else {})},
        ],
        "animations": [{"name": "take", "channels": [{"sampler": 0, "target": {"node": 0, "path": path}}],
                        "samplers": [{"input": 0, "output": 1, "interpolation": interpolation}]}],
    }
    return document, blob


def save_glb(tmp_path, document, blob, name="case.glb") -> str:
    path = os.path.join(tmp_path, name)
    with open(path, "wb") as stream:
        stream.write(glb_bytes(document, blob))
    return path


def save_gltf(tmp_path, document, blob, name="case.gltf", bin_name="case.bin") -> str:
    document = copy.deepcopy(document)
    document["buffers"][0]["uri"] = bin_name
    with open(os.path.join(tmp_path, bin_name), "wb") as stream:
        stream.write(blob)
    path = os.path.join(tmp_path, name)
    with open(path, "w") as stream:
        json.dump(document, stream)
    return path


def split_glb(path: str) -> tuple[dict, bytes | None]:
    """The JSON and BIN chunk of a GLB (a second, independent GLB parser for the tests)."""
    data = open(path, "rb").read()
    json_length = struct.unpack_from("<I", data, 12)[0]
    document = json.loads(data[20:20 + json_length])
    rest = 20 + json_length
    blob = data[rest + 8:rest + 8 + struct.unpack_from("<I", data, rest)[0]] if rest < len(data) else None
    return document, blob


def glb_to_gltf(path: str, tmp_path, name: str) -> str:
    """Repackage a GLB as .gltf + external .bin (same JSON otherwise)."""
    document, blob = split_glb(path)
    return save_gltf(tmp_path, document, blob, name=name + ".gltf", bin_name=name + ".bin")


def gltf_to_glb(path: str, tmp_path, name: str) -> str:
    """Repackage a .gltf (external or data: buffer) as a GLB."""
    document = json.load(open(path))
    uri = document["buffers"][0].pop("uri")
    if uri.startswith("data:"):
        blob = base64.b64decode(uri.split(",", 1)[1])
    else:
        blob = open(os.path.join(os.path.dirname(path), uri), "rb").read()
    return save_glb(tmp_path, document, blob, name=name + ".glb")


def reference_resample(asset: Asset, path: str, fps: float = 30.0, animations=None) -> Asset:
    """The clips resampled by the reference evaluator: what a correct `resample --method auto` must give."""
    clips = []
    for index, clip in enumerate(asset.clips):
        if animations is not None and index not in animations:
            clips.append(clip)
            continue
        samplers = ref.samplers(path, index)
        start, end = clip.time_range
        frames = start + np.arange(int(np.floor((end - start) * fps + 1e-9)) + 1) / fps
        if end - frames[-1] > 1e-9:
            frames = np.append(frames, end)
        tracks = []
        for track, sampler in zip(clip.tracks, samplers):
            values = ref.evaluate_many(sampler, frames)
            if track.path == "rotation":
                values = ref.xyzw_to_wxyz(values)
            tracks.append(track.replace(times=frames, values=values, interpolation="LINEAR",
                                        in_tangents=None, out_tangents=None))
        clips.append(Clip(clip.name, tracks, {**clip.meta, "resampled": True}))
    return Asset(clips, asset.path, asset.format, asset.source)


def read_quiet(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IgnoredDataWarning)
        return gltf.read(path)


# -- reading ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SAMPLE_FILES)
def test_read_matches_independent_decoding(name):
    path = sample(name)
    asset = gltf.read(path)
    assert asset.format == ("glb" if name.endswith(".glb") else "gltf")
    document = json.load(open(path)) if name.endswith(".gltf") else split_glb(path)[0]
    assert len(asset.clips) == len(document["animations"])
    for index, clip in enumerate(asset.clips):
        assert clip.meta["index"] == index
        assert clip.name == document["animations"][index].get("name", f"animation{index}")
        samplers = ref.samplers(path, index)
        assert len(clip.tracks) == len(samplers)
        for c, (track, expected) in enumerate(zip(clip.tracks, samplers)):
            assert track.where == f"animations[{index}].channels[{c}]"
            assert track.meta["node"] == expected.node
            assert track.target == document["nodes"][expected.node]["name"]
            assert track.path == expected.path and track.interpolation == expected.interpolation
            np.testing.assert_array_equal(track.times, expected.times)
            outputs = expected.outputs
            if track.path == "rotation":
                outputs = ref.xyzw_to_wxyz(outputs)
            if track.interpolation == "CUBICSPLINE":
                np.testing.assert_array_equal(track.in_tangents, outputs[:, 0])
                np.testing.assert_array_equal(track.values, outputs[:, 1])
                np.testing.assert_array_equal(track.out_tangents, outputs[:, 2])
            else:
                np.testing.assert_array_equal(track.values, outputs)


def test_normalized_integers_decode_as_the_specification_says(tmp_path):
    # Signed: max(c / 127, -1) -- so -128 and -127 both decode to -1. Unsigned: c / 255.
    cases = [
        (5120, [[-128, -127, 0, 127], [64, -64, 1, -1]], lambda c: np.maximum(np.asarray(c) / 127, -1)),
        (5122, [[-32768, -32767, 0, 32767], [16384, -1, 1, 200]], lambda c: np.maximum(np.asarray(c) / 32767, -1)),
        (5121, [[0, 255, 128, 1], [3, 4, 5, 6]], lambda c: np.asarray(c) / 255),
        (5123, [[0, 65535, 32768, 1], [3, 4, 5, 6]], lambda c: np.asarray(c) / 65535),
    ]
    for component, ints, decode in cases:
        document, blob = minimal(times=(0.0, 1.0), outputs=ints, component=component, normalized=True)
        track = gltf.read(save_glb(tmp_path, document, blob, f"n{component}.glb")).clips[0].tracks[0]
        expected = decode(ints)[:, [3, 0, 1, 2]]  # xyzw -> wxyz
        np.testing.assert_allclose(track.values, expected, rtol=0, atol=1e-15)


def test_byte_stride_and_offsets(tmp_path):
    # Times and rotations interleaved in one strided view, starting at an odd offset in the buffer.
    times = np.array([0.0, 0.25, 1.0], dtype="<f4")
    quats = np.array([[0, 0, 0, 1], [0, 0.6, 0, 0.8], [0.6, 0, 0, 0.8]], dtype="<f4")
    stride = 24  # 4 bytes time + 16 bytes quaternion + 4 bytes padding
    row = np.zeros((3, stride), dtype=np.uint8)
    row[:, 0:4] = times.view(np.uint8).reshape(3, 4)
    row[:, 4:20] = quats.view(np.uint8).reshape(3, 16)
    blob = b"\x07" * 8 + row.tobytes()
    document = {
        "asset": {"version": "2.0"}, "nodes": [{"name": "n"}],
        "buffers": [{"byteLength": len(blob)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 8, "byteLength": len(blob) - 8, "byteStride": stride}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "SCALAR", "min": [0], "max": [1]},
                      {"bufferView": 0, "byteOffset": 4, "componentType": 5126, "count": 3, "type": "VEC4"}],
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}],
                        "samplers": [{"input": 0, "output": 1}]}],
    }
    track = gltf.read(save_glb(tmp_path, document, blob)).clips[0].tracks[0]
    np.testing.assert_array_equal(track.times, times)
    np.testing.assert_array_equal(track.values, quats[:, [3, 0, 1, 2]])
    assert gltf.read(str(tmp_path / "case.glb")).clips[0].name == "animation0"


def test_gltf_and_glb_inputs_read_identically(tmp_path):
    for name in SAMPLE_FILES:
        path = sample(name)
        stem = os.path.splitext(name)[0]
        other = glb_to_gltf(path, tmp_path, stem) if name.endswith(".glb") else gltf_to_glb(path, tmp_path, stem)
        a, b = gltf.read(path), gltf.read(other)
        assert a.format != b.format
        for clip_a, clip_b in zip(a.clips, b.clips, strict=True):
            assert clip_a.name == clip_b.name
            for ta, tb in zip(clip_a.tracks, clip_b.tracks, strict=True):
                assert (ta.target, ta.path, ta.interpolation) == (tb.target, tb.path, tb.interpolation)
                np.testing.assert_array_equal(ta.times, tb.times)
                np.testing.assert_array_equal(ta.values, tb.values)


def test_node_names_duplicates_and_missing(tmp_path):
    document, blob = minimal()
    document["nodes"] = [{"name": "arm"}, {"name": "arm"}, {}, {"name": "node2"}]
    document["animations"][0]["channels"] = [
        {"sampler": 0, "target": {"node": n, "path": "rotation"}} for n in range(4)]
    tracks = gltf.read(save_glb(tmp_path, document, blob)).clips[0].tracks
    # Shared or missing names fall back to node<i>; a clash with such a label is made unique.
    assert [t.target for t in tracks] == ["node0", "node1", "node2", "node2#3"]


def test_extension_channels_are_kept_and_reported(tmp_path):
    document, blob = minimal()
    document["animations"][0]["channels"] += [
        {"sampler": 0, "target": {"path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": "/nodes/0/rotation"}}}},
        {"sampler": 0, "target": {"path": "rotation"}},  # no node: ignored unless an extension says otherwise
        {"sampler": 0, "target": {"path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": "/nodes/0/name"}}}},
    ]
    document["extensionsUsed"] = ["KHR_animation_pointer"]
    path = save_glb(tmp_path, document, blob)
    with pytest.warns(IgnoredDataWarning, match=r"animations\[0\]\.channels\[2\] \(no target node\).*channels\[3\] "
                                                r"\(pointer '/nodes/0/name'"):
        asset = gltf.read(path)
    clip = asset.clips[0]
    # The pointer to a node's rotation is a rotation track like the core channel.
    assert [t.path for t in clip.tracks] == ["rotation", "rotation"] and clip.meta["untouched"] == [2, 3]
    assert clip.tracks[1].meta["pointer"] == "/nodes/0/rotation" and clip.tracks[1].target == clip.tracks[0].target

    # Resampling the clip rewrites channels 0 and 1 (keeping 1 a pointer channel) and keeps the two others
    # with their sampler data.
    resampled = reference_resample(asset, path)
    out = str(tmp_path / "out.glb")
    gltf.write(resampled, out)
    written, written_blob = split_glb(out)
    channels = written["animations"][0]["channels"]
    assert channels[1]["target"] == document["animations"][0]["channels"][1]["target"]
    assert channels[2]["target"] == {"path": "rotation"}
    assert channels[3]["target"] == document["animations"][0]["channels"][3]["target"]
    kept = written["animations"][0]["samplers"][channels[2]["sampler"]]
    assert channels[3]["sampler"] == channels[2]["sampler"] not in (channels[0]["sampler"], channels[1]["sampler"])
    old_times = ref.accessor(ref.load(path), 0, str(tmp_path))
    new_times = ref.accessor(ref.load(out), kept["input"], str(tmp_path))
    np.testing.assert_array_equal(old_times, new_times)
    np.testing.assert_array_equal(ref.accessor(ref.load(path), 1, str(tmp_path)),
                                  ref.accessor(ref.load(out), kept["output"], str(tmp_path)))
    resampled_pointer = written["animations"][0]["samplers"][channels[1]["sampler"]]
    assert ref.accessor(ref.load(out), resampled_pointer["input"], str(tmp_path)).size > old_times.size
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IgnoredDataWarning)
        again = gltf.read(out)
    assert again.clips[0].meta["untouched"] == [2, 3]
    baseline = validate(path)[0]
    assert_valid(out, baseline={out: warning_codes(baseline)})


def test_source_exposes_the_pygltflib_document():
    asset = gltf.read(sample("rig.glb"))
    import pygltflib

    assert isinstance(asset.source.document, pygltflib.GLTF2)
    assert asset.source.nodes[0].name == "hips"  # falls through to the document
    assert asset.source.skins[0].joints == [0, 1, 2, 3, 4, 5]


# -- bad input ------------------------------------------------------------------------------


def _error(path, error=InputError) -> str:
    with pytest.raises(error) as info:
        read_quiet(path)
    return str(info.value)


def test_truncated_glb_at_every_structural_boundary(tmp_path):
    data = open(sample("sparse.glb"), "rb").read()
    json_length = struct.unpack_from("<I", data, 12)[0]
    for cut in (0, 5, 11, 12, 16, 20, 20 + json_length // 2, 20 + json_length + 4, len(data) - 1):
        path = tmp_path / f"cut{cut}.glb"
        path.write_bytes(data[:cut])
        message = _error(str(path), FormatError)
        assert message.startswith(f"{path}: ") and ("truncated" in message or "declares" in message), message


def test_truncated_glb_with_fixed_header_length(tmp_path):
    # Cut inside the BIN chunk but with the header length patched: the chunk overruns the file.
    data = bytearray(open(sample("sparse.glb"), "rb").read())
    data = data[:-40]
    struct.pack_into("<I", data, 8, len(data))
    path = tmp_path / "cut.glb"
    path.write_bytes(bytes(data))
    assert "chunk 1" in _error(str(path), FormatError)


@pytest.mark.parametrize("mutation, expected", [
    (lambda d: b"glTX" + d[4:], "GLB header: bad magic b'glTX'; expected b'glTF'"),
    (lambda d: d[:4] + struct.pack("<I", 1) + d[8:], "GLB header: container version 1; expected 2"),
    (lambda d: d[:16] + b"BINX" + d[20:], "the first chunk is not the JSON chunk"),
])
def test_bad_glb_header(tmp_path, mutation, expected):
    path = tmp_path / "bad.glb"
    path.write_bytes(mutation(open(sample("sparse.glb"), "rb").read()))
    assert expected in _error(str(path), FormatError)


@pytest.mark.parametrize("text, expected", [
    ('{"asset": {"version": "2.0"}, "nodes": [', "invalid JSON at line 1 column"),
    ("[1, 2]", "the JSON is an array; expected an object"),
    ('{"asset": {"version": NaN}}', "NaN is not valid JSON"),
    (b"\xff\xfe{}", "not UTF-8"),
    ('{"asset": {"version": "1.0"}}', "asset.version is '1.0'; expected '2.0'"),
    ('{"nodes": []}', "asset.version: missing; expected '2.0'"),
    ("  \n", "empty file; expected a glTF JSON document"),
])
def test_invalid_json(tmp_path, text, expected):
    path = tmp_path / "bad.gltf"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    assert expected in _error(str(path))


def _mutated(tmp_path, change, name="case.glb", **kwargs) -> str:
    document, blob = minimal(**kwargs)
    changed = change(document, blob)
    blob = changed if isinstance(changed, bytes) else blob
    return save_glb(tmp_path, document, blob, name)


BAD_CASES = {
    "accessor past its view": (
        lambda d, b: d["bufferViews"][1].update(byteLength=40),
        "accessors[1]: 3 elements of 16 bytes from byteOffset 0 (stride 16) need 48 bytes, but bufferViews[1] has 40"),
    "accessor offset past its view": (
        lambda d, b: d["accessors"][1].update(byteOffset=8),
        "accessors[1]: 3 elements of 16 bytes from byteOffset 8"),
    "view past its buffer": (
        lambda d, b: d["bufferViews"][1].update(byteLength=4000),
        "bufferViews[1]: byteOffset 12 + byteLength 4000 = 4012 reaches past the end of buffers[0] (60 bytes)"),
    "buffer shorter than declared": (
        lambda d, b: d["buffers"][0].update(byteLength=4096),
        "buffers[0]: declares byteLength 4096 but the GLB BIN chunk has 60 bytes"),
    "decreasing times": (
        lambda d, b: b[:4] + struct.pack("<f", 1.5) + b[8:],
        "animations[0].samplers[0].input: key time 1.0 comes after 1.5 at key 2 (accessors[0]); expected strictly "
        "increasing key times"),
    "equal times": (
        lambda d, b: b[:4] + struct.pack("<f", 0.0) + b[8:],
        "animations[0].samplers[0].input: key time 0.0 comes after 0.0 at key 1 (accessors[0]); expected strictly "
        "increasing key times"),
    "zero quaternion": (
        lambda d, b: b[:28] + bytes(16) + b[44:],
        "animations[0].samplers[0].output: key 1 is the zero quaternion (0, 0, 0, 0); expected unit quaternions"),
    "NaN time": (
        lambda d, b: b[:4] + struct.pack("<f", float("nan")) + b[8:],
        "accessors[0]: element 1 component 0 is nan; expected finite numbers"),
    "unknown interpolation": (
        lambda d, b: d["animations"][0]["samplers"][0].update(interpolation="SMOOTH"),
        "animations[0].samplers[0].interpolation: is the string 'SMOOTH'; expected one of STEP, LINEAR, CUBICSPLINE"),
    "cubic count": (
        lambda d, b: d["animations"][0]["samplers"][0].update(interpolation="CUBICSPLINE"),
        "animations[0].samplers[0].output: CUBICSPLINE output accessors[1] has 3 elements for 3 key times; "
        "expected 3 x 3 = 9"),
    "output count": (
        lambda d, b: d["accessors"][1].update(count=2),
        "animations[0].samplers[0].output: accessors[1] has 2 elements for 3 key times; expected 3"),
    "missing node": (
        lambda d, b: d["animations"][0]["channels"][0]["target"].update(node=5),
        "animations[0].channels[0].target.node: refers to nodes[5], but the file has 1 nodes"),
    "missing sampler": (
        lambda d, b: d["animations"][0]["channels"][0].update(sampler=3),
        "animations[0].channels[0].sampler: refers to samplers[3], but animations[0] has 1 samplers"),
    "missing accessor": (
        lambda d, b: d["animations"][0]["samplers"][0].update(input=9),
        "animations[0].samplers[0].input: refers to accessors[9], but the file has 2 accessors"),
    "missing view": (
        lambda d, b: d["accessors"][1].update(bufferView=7),
        "accessors[1].bufferView: refers to bufferViews[7], but the file has 2 bufferViews"),
    "wrong output type": (
        lambda d, b: d["accessors"][1].update(type="VEC3", count=4),
        "animations[0].samplers[0].output: accessors[1] has type VEC3; expected VEC4"),
    "integer times": (
        lambda d, b: d["accessors"][0].update(componentType=5125),
        "animations[0].samplers[0].input: accessors[0] has componentType 5125; expected 5126"),
    "bad component type": (
        lambda d, b: d["accessors"][1].update(componentType=5130),
        "accessors[1].componentType: is the number 5130; expected one of"),
    "normalized float": (
        lambda d, b: d["accessors"][1].update(normalized=True),
        "accessors[1].normalized: is true for componentType 5126"),
    "string count": (
        lambda d, b: d["accessors"][1].update(count="3"),
        "accessors[1].count: is the string '3'; expected an integer >= 1"),
    "animations not an array": (
        lambda d, b: d.update(animations={"0": {}}),
        "animations: is an object; expected an array"),
    "channel without target": (
        lambda d, b: d["animations"][0]["channels"][0].pop("target"),
        "animations[0].channels[0].target: is null; expected an object"),
    "no BIN chunk for buffer 1": (
        lambda d, b: (d["buffers"].append({"byteLength": 4}), d["bufferViews"][1].update(buffer=1)),
        "buffers[1]: has no `uri` and there is no GLB BIN chunk for it"),
    "bad data uri": (
        lambda d, b: d["buffers"][0].update(uri="data:application/octet-stream;base64,@@@@"),
        "buffers[0].uri: holds invalid base64 data"),
    "absolute uri": (
        lambda d, b: d["buffers"][0].update(uri="https://example.com/x.bin"),
        "buffers[0].uri: 'https://example.com/x.bin' is not a relative path"),
    "sparse index out of range": (
        lambda d, b: (d["accessors"][1].update(sparse={"count": 1, "indices": {"bufferView": 0, "byteOffset": 4, "componentType": 5125},
                                                       "values": {"bufferView": 1}})),
        "accessors[1].sparse.indices: contain 1056964608; expected indices below the count 3"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_elements_are_named(tmp_path, case):
    change, expected = BAD_CASES[case]
    path = _mutated(tmp_path, change)
    message = _error(path)
    assert message.startswith(f"{path}: "), message
    assert expected in message, message


def test_missing_bin(tmp_path):
    document, blob = minimal()
    path = save_gltf(tmp_path, document, blob, bin_name="keys.bin")
    os.remove(tmp_path / "keys.bin")
    message = _error(path)
    assert "buffers[0].uri: cannot read 'keys.bin'" in message and "No such file or directory" in message


def test_huge_counts_fail_fast_without_allocating(tmp_path):
    # Counts claiming billions of elements: checked against the bytes present before allocating.
    cases = {
        "times": lambda d, b: (d["accessors"][0].update(count=3_000_000_000), d["accessors"][1].update(count=3_000_000_000)),
        "sparse": lambda d, b: (d["accessors"][1].pop("bufferView"), d["accessors"][1].update(count=2_000_000_000)),
        "implicit": lambda d, b: (d["accessors"][0].pop("bufferView"), d["accessors"][0].update(count=1 << 31)),
    }
    tracemalloc.start()
    try:
        for name, change in cases.items():
            path = _mutated(tmp_path, change, name=f"{name}.glb")
            started = time.perf_counter()
            with pytest.raises(InputError) as info:
                read_quiet(path)
            assert time.perf_counter() - started < 1.0
            assert "accessors[" in str(info.value)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 20_000_000, peak


def test_reading_never_modifies_the_input(tmp_path):
    for name in ("interpolations.gltf", "interpolations.bin"):
        shutil.copy(sample(name), tmp_path / name)
    before = {name: digest(tmp_path / name) for name in os.listdir(tmp_path)}
    asset = gltf.read(str(tmp_path / "interpolations.gltf"))
    gltf.write(reference_resample(asset, str(tmp_path / "interpolations.gltf")), str(tmp_path / "out.glb"))
    assert {name: digest(tmp_path / name) for name in before} == before
    assert_valid(str(tmp_path / "out.glb"))


# -- writing from glTF ---------------------------------------------------------------------


NON_ANIMATION_KEYS = ("animations", "accessors", "bufferViews", "buffers")


def _document(path: str) -> dict:
    return split_glb(path)[0] if path.endswith(".glb") else json.load(open(path))


def _mesh_data(path: str) -> list:
    """Every accessor the non-animation parts reference, decoded, plus image bytes."""
    g = ref.load(path)
    base = os.path.dirname(path)
    data = []
    for mesh in g.meshes:
        for primitive in mesh.primitives:
            for name, index in sorted(vars(primitive.attributes).items()):
                if index is not None:
                    data.append((name, ref.accessor(g, index, base)))
            data.append(("indices", ref.accessor(g, primitive.indices, base)))
    for skin in g.skins:
        data.append(("ibm", ref.accessor(g, skin.inverseBindMatrices, base)))
    for image in g.images:
        if image.bufferView is not None:
            view = g.bufferViews[image.bufferView]
            blob = ref._buffer_bytes(g, view.buffer, base)
            data.append(("image", np.frombuffer(blob[view.byteOffset or 0:(view.byteOffset or 0) + view.byteLength],
                                                dtype=np.uint8)))
    return data


@pytest.mark.parametrize("name", SAMPLE_FILES)
def test_resampled_copy_preserves_everything_else_and_matches_the_spec(tmp_path, name):
    path = sample(name)
    asset = gltf.read(path)
    resampled = reference_resample(asset, path, fps=24)
    outputs = [str(tmp_path / "out.glb"), str(tmp_path / "out.gltf")]
    for out in outputs:
        gltf.write(resampled, out)
    assert_valid(*outputs)
    original = _document(path)
    original_mesh_data = _mesh_data(path)
    for out in outputs:
        written = _document(out)
        for key in set(original) | set(written):
            if key not in NON_ANIMATION_KEYS:
                assert written.get(key) == original.get(key), key
        # Animations: same names, extras, channel targets; every sampler LINEAR at the frame times.
        assert [a.get("name") for a in written["animations"]] == [a.get("name") for a in original["animations"]]
        assert [a.get("extras") for a in written["animations"]] == [a.get("extras") for a in original["animations"]]
        for a, animation in enumerate(written["animations"]):
            assert [c["target"] for c in animation["channels"]] == [c["target"] for c in original["animations"][a]["channels"]]
            inputs = {s["input"] for s in animation["samplers"]}
            assert len(inputs) == 1  # one frame grid per animation, stored once
            accessor = written["accessors"][inputs.pop()]
            assert accessor["componentType"] == 5126 and "min" in accessor and "max" in accessor
        mesh_data = _mesh_data(out)
        assert [n for n, _ in mesh_data] == [n for n, _ in original_mesh_data]
        for (_, a), (_, b) in zip(mesh_data, original_mesh_data):
            np.testing.assert_array_equal(a, b)
        # The written samplers, evaluated independently at the frame times, are the input's samplers there.
        for index, clip in enumerate(resampled.clips):
            for track, sampler, source in zip(clip.tracks, ref.samplers(out, index), ref.samplers(path, index)):
                assert sampler.interpolation == "LINEAR"
                np.testing.assert_allclose(sampler.times, track.times, rtol=0, atol=1e-6 * max(1, track.times[-1]))
                expected = ref.evaluate_many(source, sampler.times)
                got = sampler.outputs
                if track.path == "rotation":  # unit quaternions (the quantised sample's keys are slightly off)
                    unit = expected / np.linalg.norm(expected, axis=1, keepdims=True)
                    assert ref.same_rotation(got, unit, atol=2 * F32)
                else:
                    np.testing.assert_allclose(got, expected, rtol=0, atol=2 * F32 * max(1, np.abs(expected).max()))


def test_gltf_and_glb_inputs_give_identical_outputs(tmp_path):
    for name in ("rig.glb", "interpolations.gltf"):
        path = sample(name)
        stem = os.path.splitext(name)[0]
        other = glb_to_gltf(path, tmp_path, stem + "_x") if name.endswith(".glb") else gltf_to_glb(path, tmp_path, stem + "_x")
        written = []
        for i, source in enumerate((path, other)):
            out = str(tmp_path / f"{stem}_{i}.glb")
            gltf.write(reference_resample(gltf.read(source), source), out)
            written.append(open(out, "rb").read())
        assert written[0] == written[1]


def test_unchanged_asset_round_trips_its_data(tmp_path):
    path = sample("rig.glb")
    out = str(tmp_path / "copy.glb")
    gltf.write(gltf.read(path), out)
    assert split_glb(out)[0] == split_glb(path)[0]
    assert split_glb(out)[1] == split_glb(path)[1]


def test_only_replaced_sampler_data_is_dropped(tmp_path):
    path = sample("multi_animation.glb")
    asset = gltf.read(path)
    original = split_glb(path)[0]
    resampled = reference_resample(asset, path, fps=10, animations={1})  # only 'shake'
    out = str(tmp_path / "out.glb")
    gltf.write(resampled, out)
    assert_valid(out)
    written, blob = split_glb(out)
    shake = original["animations"][1]
    old_only = {s[k] for s in shake["samplers"] for k in ("input", "output")}
    assert len(written["accessors"]) == len(original["accessors"]) - len(old_only) + 2  # one grid + one output
    # Other animations are untouched: same samplers, same decoded data.
    for a in (0, 2, 3):
        for old, new in zip(ref.samplers(path, a), ref.samplers(out, a)):
            np.testing.assert_array_equal(old.times, new.times)
            np.testing.assert_array_equal(old.outputs, new.outputs)
    # The buffer holds exactly the kept views plus the new animation data (compact, 4-byte aligned).
    used = sum(v["byteLength"] for v in written["bufferViews"])
    assert used <= len(blob) <= used + 4 * len(written["bufferViews"])
    assert written["buffers"] == [{"byteLength": len(blob)}]


def test_removed_tracks_drop_their_channels(tmp_path):
    path = sample("rig.glb")
    asset = gltf.read(path)
    walk = asset.clips[0]
    kept = [t for t in walk.tracks if t.path == "rotation"]
    out = str(tmp_path / "out.glb")
    gltf.write(Asset([Clip(walk.name, kept, walk.meta)], asset.path, asset.format, asset.source), out)
    assert_valid(out)
    written = split_glb(out)[0]
    assert [c["target"]["path"] for c in written["animations"][0]["channels"]] == ["rotation"] * len(kept)
    for old, new in zip(ref.samplers(path, 1), ref.samplers(out, 1), strict=True):  # idle untouched
        np.testing.assert_array_equal(old.times, new.times)
        np.testing.assert_array_equal(old.outputs, new.outputs)


def test_cubicspline_and_step_tracks_are_written_with_their_interpolation(tmp_path):
    path = sample("interpolations.gltf")
    asset = gltf.read(path)
    clip = asset.clips[0]
    # Change every key slightly so that the clip counts as modified, keep interpolation and tangents.
    tracks = [t.replace(times=t.times * 2) for t in clip.tracks]
    out = str(tmp_path / "out.gltf")
    gltf.write(Asset([Clip(clip.name, tracks, clip.meta)], asset.path, asset.format, asset.source), out)
    assert_valid(out)
    again = gltf.read(out).clips[0]
    for written, track in zip(again.tracks, tracks):
        assert written.interpolation == track.interpolation
        np.testing.assert_allclose(written.times, track.times, rtol=1e-7)
        np.testing.assert_allclose(written.values, track.values, atol=F32)
        if track.interpolation == "CUBICSPLINE":
            np.testing.assert_allclose(written.out_tangents[:-1], track.out_tangents[:-1], atol=F32 * 10)
            np.testing.assert_allclose(written.in_tangents[1:], track.in_tangents[1:], atol=F32 * 10)
            assert not written.in_tangents[0].any() and not written.out_tangents[-1].any()
    # Tracks with the same key times share one input accessor ('linear' starts 0.25 s later).
    document = json.load(open(out))
    assert len({s["input"] for s in document["animations"][0]["samplers"]}) == 2


@pytest.mark.parametrize("kind, bound", [("int16", 2e-4), ("int8", 0.03)])
def test_quantized_rotations(tmp_path, kind, bound):
    rng = np.random.default_rng(7)
    path = sample("rig.glb")
    asset = gltf.read(path)
    resampled = reference_resample(asset, path, fps=60)
    out = str(tmp_path / f"{kind}.glb")
    gltf.write(resampled, out, quantize=kind)
    assert_valid(out)
    written = split_glb(out)[0]
    assert "KHR_mesh_quantization" not in written.get("extensionsUsed", [])  # core glTF 2.0 allows it
    component = gltf.QUANTIZE[kind][0]
    again = gltf.read(out)
    for clip, clip_again in zip(resampled.clips, again.clips):
        for index, (track, back) in enumerate(zip(clip.tracks, clip_again.tracks)):
            sampler = written["animations"][clip.meta["index"]]["samplers"][back.meta["sampler"]]
            accessor = written["accessors"][sampler["output"]]
            if track.path != "rotation":
                assert accessor["componentType"] == 5126
                continue
            assert accessor["componentType"] == component and accessor["normalized"] is True
            np.testing.assert_array_equal(back.values, gltf.quantized(track.values, kind))  # what a viewer decodes
            assert ref.same_rotation(back.values, track.values, atol=bound)
            norms = np.linalg.norm(back.values, axis=1)
            assert np.all(np.abs(norms - 1) <= gltf.QUANTIZED_UNIT_TOLERANCE + 1e-12)
    # Random unit quaternions: never further than plain rounding allows, always near unit length.
    quats = rng.normal(size=(2000, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    decoded = gltf.quantized(quats, kind)
    scale = gltf.QUANTIZE[kind][2]
    assert np.all(np.abs(decoded - quats) <= 1.0 / scale + 1e-12)
    assert np.all(np.abs(np.linalg.norm(decoded, axis=1) - 1) <= gltf.QUANTIZED_UNIT_TOLERANCE + 1e-12)


def test_quantized_cubicspline_with_large_tangents_falls_back_to_float(tmp_path):
    times = np.array([0.0, 1.0])
    values = np.array([[1.0, 0, 0, 0], [np.cos(1.0), 0, np.sin(1.0), 0]])
    tangents = np.array([[0.0, 0, 2.0, 0], [0.0, 0, 2.0, 0]])
    track = Track("bone", "rotation", times, values, "CUBICSPLINE", tangents, tangents)
    small = Track("bone2", "rotation", times, values, "CUBICSPLINE", tangents / 4, tangents / 4)
    out = str(tmp_path / "q.glb")
    with pytest.warns(IgnoredDataWarning, match="tangents exceed"):
        gltf.write(Asset([Clip("c", [track, small])], "c.csv", "csv"), out, quantize="int16")
    assert_valid(out)
    document = split_glb(out)[0]
    outputs = [document["accessors"][s["output"]]["componentType"] for s in document["animations"][0]["samplers"]]
    assert outputs == [5126, 5122]


def test_unknown_extensions_keep_all_data(tmp_path):
    document, blob = minimal()
    document["extensionsUsed"] = ["VENDOR_thing"]
    document["nodes"][0]["extensions"] = {"VENDOR_thing": {"accessor": 1}}
    path = save_glb(tmp_path, document, blob)
    asset = gltf.read(path)
    out = str(tmp_path / "out.glb")
    gltf.write(reference_resample(asset, path), out)
    written, written_blob = split_glb(out)
    assert written["nodes"] == document["nodes"]
    assert written["accessors"][:2] == document["accessors"]  # nothing renumbered
    assert written_blob[:len(blob)] == blob
    report = validate(out)[0]
    assert report.num_errors == 0


def test_external_images_still_resolve_from_another_directory(tmp_path):
    source_dir = tmp_path / "in"
    out_dir = tmp_path / "out" / "deeper"
    source_dir.mkdir()
    out_dir.mkdir(parents=True)
    shutil.copy(sample("interpolations.gltf"), source_dir / "scene.gltf")
    shutil.copy(sample("interpolations.bin"), source_dir / "interpolations.bin")
    document = json.load(open(source_dir / "scene.gltf"))
    png = struct.pack(">8s", b"\x89PNG\r\n\x1a\n")
    (source_dir / "tex dir").mkdir()
    (source_dir / "tex dir" / "my tex.png").write_bytes(png)
    document["images"] = [{"uri": "tex%20dir/my%20tex.png"}]
    json.dump(document, open(source_dir / "scene.gltf", "w"))
    asset = gltf.read(str(source_dir / "scene.gltf"))
    out = out_dir / "scene.gltf"
    gltf.write(reference_resample(asset, str(source_dir / "scene.gltf")), str(out))
    uri = json.load(open(out))["images"][0]["uri"]
    assert uri == "../../in/tex%20dir/my%20tex.png"
    from urllib.parse import unquote

    assert (out_dir / unquote(uri)).read_bytes() == png
    written = json.load(open(out))
    assert written["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")


# -- writing from other inputs ------------------------------------------------------------


def _csv_like_asset(rng) -> tuple[Asset, list[Track]]:
    t = np.linspace(0.0, 2.0, 21)
    q = rng.normal(size=(21, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    tracks = [
        Track("hip", "rotation", t, q),
        Track("hip", "translation", t, rng.normal(size=(21, 3))),
        Track("knee", "rotation", t[:6], q[:6], "STEP"),
        Track("foot", "scale", t, 1 + 0.1 * rng.normal(size=(21, 3))),
        Track("toe", "rotation", t, q[::-1]),
    ]
    return Asset([Clip("walk", tracks)], "walk.csv", "csv", None), tracks


def test_new_asset_from_tracks(tmp_path):
    asset, tracks = _csv_like_asset(np.random.default_rng(3))
    outputs = [str(tmp_path / "new.glb"), str(tmp_path / "new.gltf")]
    for out in outputs:
        gltf.write(asset, out)
    assert_valid(*outputs)
    for out in outputs:
        document = _document(out)
        assert [n["name"] for n in document["nodes"]] == ["hip", "knee", "foot", "toe"]
        assert all(n["mesh"] == 0 for n in document["nodes"])
        assert document["scenes"] == [{"nodes": [0, 1, 2, 3]}]
        primitive = document["meshes"][0]["primitives"][0]
        assert set(primitive["attributes"]) == {"POSITION", "NORMAL", "COLOR_0"}
        # Nodes without translation tracks are spread out so that their gizmos do not overlap.
        offsets = [n.get("translation", [0, 0, 0])[0] for n in document["nodes"][1:]]
        assert len(set(offsets)) == 3
        back = gltf.read(out).clips[0]
        assert back.name == "walk"
        for written, track in zip(back.tracks, tracks, strict=True):
            assert (written.target, written.path, written.interpolation) == (track.target, track.path, track.interpolation)
            np.testing.assert_allclose(written.times, track.times, rtol=1e-7)
            np.testing.assert_allclose(written.values, track.values, atol=F32)
        samplers = document["animations"][0]["samplers"]
        assert len({s["input"] for s in samplers}) == 2  # the 21-key grid shared, the 6-key one


def test_new_asset_with_a_skeleton(tmp_path):
    from quatanim.io.bvh import Skeleton

    skeleton = Skeleton(names=["Hips", "Spine", "Head", "Hand"], parents=[-1, 0, 1, 1],
                        offsets=np.array([[0, 0, 0], [0, 10, 0], [0, 10, 0], [5, 8, 0]], dtype=float))
    t = np.array([0.0, 0.1, 0.2])
    q = np.array([[1, 0, 0, 0], [np.cos(0.1), np.sin(0.1), 0, 0], [np.cos(0.2), np.sin(0.2), 0, 0]])
    tracks = [Track("Hips", "translation", t, np.zeros((3, 3))), Track("Spine", "rotation", t, q),
              Track("Extra", "rotation", t, q)]
    out = str(tmp_path / "skeleton.glb")
    gltf.write(Asset([Clip("take", tracks)], "take.bvh", "bvh", skeleton), out)
    assert_valid(out)
    document = split_glb(out)[0]
    assert [n["name"] for n in document["nodes"]] == ["Hips", "Spine", "Head", "Hand", "Extra"]
    assert document["nodes"][0]["children"] == [1]
    assert document["nodes"][1]["children"] == [2, 3]
    assert document["nodes"][3]["translation"] == [5.0, 8.0, 0.0]
    assert document["scenes"][0]["nodes"] == [0, 4]
    targets = [document["nodes"][c["target"]["node"]]["name"] for c in document["animations"][0]["channels"]]
    assert targets == ["Hips", "Spine", "Extra"]


def test_write_rejections_leave_existing_output(tmp_path):
    out = tmp_path / "out.glb"
    out.write_bytes(b"precious")
    asset, _ = _csv_like_asset(np.random.default_rng(0))
    with pytest.raises(InputError, match="per-frame matrices cannot be written as glTF"):
        gltf.write(asset, str(out), matrices=True)
    negative = Track("bone", "rotation", [-0.5, 0.5], [[1, 0, 0, 0], [1, 0, 0, 0]], where="keys.csv")
    with pytest.raises(InputError, match=r"keys.csv: key time -0.5 is negative; expected times >= 0 for glTF output"):
        gltf.write(Asset([Clip("c", [negative])], "c.csv", "csv"), str(out))
    with pytest.raises(InputError, match="unknown quantize 'int4'"):
        gltf.write(asset, str(out), quantize="int4")
    zero = Track("bone", "rotation", [0.0, 1.0], [[1, 0, 0, 0], [0, 0, 0, 0]])
    with pytest.raises(InputError, match="rotation key 1 is the zero quaternion"):
        gltf.write(Asset([Clip("c", [zero])], "c.csv", "csv"), str(out))
    missing = gltf.read(sample("rig.glb"))
    renamed = [t.replace(target="nobody") for t in missing.clips[0].tracks]
    with pytest.raises(InputError, match="no node named 'nobody' in the glTF file"):
        gltf.write(Asset([Clip("walk", renamed, missing.clips[0].meta)], missing.path, "glb", missing.source), str(out))
    assert out.read_bytes() == b"precious"
    assert os.listdir(tmp_path) == ["out.glb"]  # no temporary files left


def test_output_may_not_replace_the_input_without_overwrite(tmp_path):
    path = tmp_path / "rig.glb"
    shutil.copy(sample("rig.glb"), path)
    before = digest(path)
    asset = gltf.read(str(path))
    resampled = reference_resample(asset, str(path))
    with pytest.raises(OutputError, match="output is the input file"):
        gltf.write(resampled, str(path))
    assert digest(path) == before
    gltf.write(resampled, str(path), overwrite=True)
    assert digest(path) != before
    assert_valid(str(path))
    assert len(gltf.read(str(path)).clips[0].tracks[0].times) == 31


def test_renormalised_rotation_values_warn(tmp_path):
    from quatanim.errors import RenormalizedWarning

    track = Track("bone", "rotation", [0.0, 1.0], [[1.0, 0, 0, 0], [0, 0, 0, 1.1]])
    out = str(tmp_path / "n.glb")
    with pytest.warns(RenormalizedWarning, match="off unit length were normalised"):
        gltf.write(Asset([Clip("c", [track])], "c.csv", "csv"), out)
    np.testing.assert_allclose(gltf.read(out).clips[0].tracks[0].values[1], [0, 0, 0, 1], atol=F32)
    assert_valid(out)


def test_written_files_keep_the_inputs_warnings_only(tmp_path):
    # An input with a validator warning (an unused accessor): the output may keep it, never add others.
    document, blob = minimal()
    document["accessors"].append({"componentType": 5126, "count": 1, "type": "SCALAR"})
    path = save_glb(tmp_path, document, blob)
    asset = gltf.read(path)
    out = str(tmp_path / "out.glb")
    gltf.write(reference_resample(asset, path), out)
    baseline = validate(path)[0]
    assert baseline.num_errors == 0
    assert_valid(out, baseline={out: warning_codes(baseline)})


def test_keys_closer_than_float32_resolution_are_merged(tmp_path):
    # A frame grid's appended end (1.2 as read from float32) next to the grid frame 1.2.
    end = float(np.float32(1.2))
    times = np.append(np.arange(13) / 10, end)
    values = np.zeros((14, 3))
    values[-1] = 1.0
    track = Track("bone", "translation", times, values)
    out = str(tmp_path / "m.glb")
    gltf.write(Asset([Clip("c", [track])], "c.csv", "csv"), out)
    assert_valid(out)
    back = gltf.read(out).clips[0].tracks[0]
    assert len(back.times) == 13 and back.times[-1] == end
    np.testing.assert_array_equal(back.values[-1], [1, 1, 1])  # the later key wins


def test_axis_gizmo_geometry():
    from quatanim.io.gizmo import AXIS_COLORS, axis_gizmo

    mesh = axis_gizmo(0.5)
    assert mesh.positions.dtype == np.float32 and mesh.indices.dtype == np.uint16
    assert np.all(mesh.positions.max(axis=0) <= 0.5 + 1e-6)
    np.testing.assert_allclose(mesh.positions.max(axis=0), 0.5, atol=1e-6)  # each arrow reaches +size on its axis
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-6)
    corners = mesh.positions[mesh.indices].reshape(-1, 3, 3).astype(np.float64)
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    assert np.all(np.linalg.norm(cross, axis=1) > 0)  # no degenerate triangles
    face_normals = mesh.normals[mesh.indices].reshape(-1, 3, 3)[:, 0]
    assert np.all(np.sum(cross * face_normals, axis=1) > 0)  # counter-clockwise seen from outside
    # The tip of the x arrow is red, of y green, of z blue.
    for axis, color in enumerate(AXIS_COLORS):
        tip = np.argmax(mesh.positions[:, axis])
        np.testing.assert_allclose(mesh.colors[tip], color, atol=1e-6)
    assert np.array_equal(axis_gizmo(0.5).positions, mesh.positions)  # deterministic


def test_mutated_documents_fail_cleanly(tmp_path):
    """Random changes to a valid GLB's JSON and bytes: read and write raise only quatanim errors."""
    from quatanim.errors import QuatanimError

    rng = np.random.default_rng(2024)
    document, blob = split_glb(sample("multi_animation.glb"))
    replacements = [None, True, -1, 0, 1, 3, 10**12, 1.5, "x", "CUBICSPLINE", "weights", "pointer", [], {}, [0],
                    {"a": 1}, "data:,", "missing.bin"]

    def paths(value, prefix=()):
        yield prefix
        items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
        for key, child in items:
            yield from paths(child, prefix + (key,))

    everything = list(paths(document))[1:]
    failures = 0
    for case in range(300):
        mutated = copy.deepcopy(document)
        for _ in range(int(rng.integers(1, 4))):
            where = everything[int(rng.integers(len(everything)))]
            parent = mutated
            try:
                for key in where[:-1]:
                    parent = parent[key]
                parent[where[-1]] = replacements[int(rng.integers(len(replacements)))]
            except (KeyError, IndexError, TypeError):
                continue
        data = bytearray(glb_bytes(mutated, blob))
        for _ in range(int(rng.integers(0, 3))):
            data[int(rng.integers(len(data)))] = int(rng.integers(256))
        path = tmp_path / "m.glb"
        path.write_bytes(bytes(data))
        try:
            asset = read_quiet(str(path))
            clips = [Clip(c.name, [t.replace(times=t.times + 0.0) for t in c.tracks], c.meta) for c in asset.clips]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                gltf.write(Asset(clips, asset.path, asset.format, asset.source), str(tmp_path / "out.glb"))
        except QuatanimError:
            failures += 1
    assert 0 < failures < 300


def test_validator_is_required_in_ci(monkeypatch, tmp_path):
    import gltf_validator

    monkeypatch.setattr(gltf_validator, "PACKAGE", str(tmp_path / "absent" / "package.json"))
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI must run the glTF validator"):
        gltf_validator.require_validator()
    monkeypatch.setenv("CI", "")
    with pytest.raises(pytest.skip.Exception, match="not installed"):
        gltf_validator.require_validator()


def test_tracks_carry_their_nodes_rest_pose(tmp_path):
    document, blob = minimal()
    half = float(np.sqrt(0.5))
    document["nodes"][0].update(translation=[1, 2, 3], rotation=[0, half, 0, half], scale=[2, 2, 2])
    rest = read_quiet(save_glb(tmp_path, document, blob)).clips[0].tracks[0].meta["rest"]
    np.testing.assert_allclose(rest["translation"], [1, 2, 3], atol=0)
    np.testing.assert_allclose(rest["rotation"], [half, 0, half, 0], atol=1e-15)  # (w, x, y, z)
    np.testing.assert_allclose(rest["scale"], [2, 2, 2], atol=0)

    document["nodes"][0] = {"name": "bone"}  # glTF defaults
    rest = read_quiet(save_glb(tmp_path, document, blob)).clips[0].tracks[0].meta["rest"]
    assert [list(rest[k]) for k in ("translation", "rotation", "scale")] == [[0, 0, 0], [1, 0, 0, 0], [1, 1, 1]]

    # A (forbidden on animated nodes, but seen) column-major matrix: T(4, 5, 6) · Rz(90°) · S(2).
    document["nodes"][0] = {"name": "bone", "matrix": [0, 2, 0, 0, -2, 0, 0, 0, 0, 0, 2, 0, 4, 5, 6, 1]}
    rest = read_quiet(save_glb(tmp_path, document, blob)).clips[0].tracks[0].meta["rest"]
    np.testing.assert_allclose(rest["translation"], [4, 5, 6], atol=1e-15)
    np.testing.assert_allclose(np.abs(rest["rotation"]), [half, 0, 0, half], atol=1e-15)
    np.testing.assert_allclose(rest["scale"], [2, 2, 2], atol=1e-15)

    document["nodes"][0] = {"name": "bone", "translation": [1, "two", 3]}
    with pytest.raises(InputError) as caught:
        read_quiet(save_glb(tmp_path, document, blob))
    assert str(caught.value).endswith('nodes[0].translation: is [1, "two", 3]; expected an array of 3 numbers')


def test_bundled_samples_are_what_the_generator_writes(tmp_path, monkeypatch):
    """samples/make_samples.py is the reproducible source of the glTF samples: same bytes, every file."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_samples", os.path.join(SAMPLES, "make_samples.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, "HERE", str(tmp_path))
    written = [name for make in module.SAMPLES for name in make()]
    assert set(SAMPLE_FILES) <= set(written)
    for name in written:
        assert (tmp_path / name).read_bytes() == open(sample(name), "rb").read(), name
    assert_valid(*(sample(name) for name in SAMPLE_FILES))  # the inputs themselves are clean glTF


@pytest.mark.parametrize("times, translation, expected", [
    ([0.0, 1e39], [[0, 0, 0], [1, 0, 0]], "key times overflow float32; expected times below 3.4e38"),
    ([0.0, 1.0], [[0, 0, 0], [-1e39, 0, 0]], "values overflow float32; expected magnitudes below 3.4e38"),
])
def test_values_beyond_float32_are_a_clean_error(tmp_path, times, translation, expected):
    clip = Clip("take", [Track("box", "translation", times, translation, where="take.csv")])
    out = tmp_path / "out.glb"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy "overflow encountered in cast"
        with pytest.raises(InputError) as caught:
            gltf.write(Asset([clip], "take.csv", "csv"), str(out))
    assert str(caught.value) == f"take.csv: {expected}"
    assert not out.exists()


def test_copy_json_is_a_deep_copy_sharing_no_container():
    from quatanim.io.gltf.container import copy_json

    document = json.loads(json.dumps({"asset": {"version": "2.0"}, "nodes": [{"name": "a", "rotation": [0, 0, 0, 1]}],
                                      "animations": [{"channels": [], "samplers": [{"input": 0}]}], "n": None,
                                      "f": 1.5, "b": True}))
    copied = copy_json(document)
    assert copied == copy.deepcopy(document) and json.dumps(copied) == json.dumps(document)

    def containers(value, found):
        if isinstance(value, (dict, list)):
            found.append(id(value))
            for item in value.values() if isinstance(value, dict) else value:
                containers(item, found)
        return found

    assert not set(containers(document, [])) & set(containers(copied, []))
    copied["nodes"][0]["rotation"][3] = 0.5
    assert document["nodes"][0]["rotation"][3] == 1


@pytest.mark.parametrize("component,divisor,short", [(5122, 32767, 0.9), (5120, 127, 0.0)])
def test_normalized_rotations_warn_only_beyond_their_storage_rounding(tmp_path, component, divisor, short):
    """Keys of a normalized BYTE/SHORT accessor may be 1/D off unit length as stored (D = 127, 32767);
    resampling normalises those silently, and still warns for a key further off."""
    from quatanim.errors import RenormalizedWarning
    from quatanim.resample import resample_clip

    angle = np.linspace(0, 1.2, 3)
    unit = np.stack([np.zeros(3), np.sin(angle / 2), np.zeros(3), np.cos(angle / 2)], 1)
    within = np.round(unit * divisor * (1 - short / divisor))  # rounded (SHORT: also 0.9/D short): <= 1/D off
    beyond = within.copy()
    beyond[1] = np.round(unit[1] * divisor * (1 - 3.0 / divisor))  # 3/D short: not the storage's doing
    for ints, warns in ((within, False), (beyond, True)):
        document, blob = minimal(outputs=ints, component=component, normalized=True)
        track = gltf.read(save_glb(tmp_path, document, blob, f"n{component}{warns}.glb")).clips[0].tracks[0]
        norms = np.linalg.norm(track.values, axis=1)
        assert track.meta["unit_tolerance"] == 1 / divisor
        assert (np.abs(norms - 1).max() > 1 / divisor) == warns and np.abs(norms - 1).max() > 1e-5
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            out = resample_clip(Clip("take", [track]), fps=10)
        assert any(issubclass(w.category, RenormalizedWarning) for w in caught) == warns
        np.testing.assert_allclose(np.linalg.norm(out.tracks[0].values, axis=1), 1, atol=1e-15)
    float_track = gltf.read(save_glb(tmp_path, *minimal(), "float.glb")).clips[0].tracks[0]
    assert "unit_tolerance" not in float_track.meta


def test_source_resources_name_the_external_buffers_read(tmp_path):
    document, blob = minimal()
    path = save_gltf(tmp_path, document, blob)
    asset = gltf.read(path)
    assert asset.source.resources == (os.path.join(str(tmp_path), "case.bin"),)
    assert gltf.read(save_glb(tmp_path, document, blob)).source.resources == ()
