"""The glTF corpus (``tests/corpus``, made by ``make_corpus.py``): files as shipped, end to end.

For every file: ``inspect`` and ``check`` succeed, ``resample`` and ``reduce`` write files the
Khronos validator accepts with no warning the input did not have, that play, at the output's key
times, as the input evaluated with the specification's formulas (``tests/gltf_reference.py``,
which decodes meshopt data with meshoptimizer's own decoder), and whose mesh data -- compressed
or not -- is byte for byte the input's.
"""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest

import gltf_reference as ref
from gltf_validator import assert_valid, validate, warning_codes
from node_tools import node_tool
from quatanim.errors import InputError
from quatanim.io import gltf
from test_cli_resample_gltf import check_against_reference
from test_io_gltf import split_glb

CORPUS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")
FILES = ["rig_plain.glb", "rig_c.glb", "rig_cc.glb", "multi_plain.glb", "multi_c.glb", "multi_cc.glb",
         "pointer.gltf", "sparse_quantized.glb"]


def corpus(name: str) -> str:
    return os.path.join(CORPUS, name)


def document_of(path: str) -> tuple[dict, bytes | None]:
    if path.endswith(".glb"):
        return split_glb(path)
    with open(path) as stream:
        return json.load(stream), None


def buffer_bytes(path: str, document: dict, blob: bytes | None, index: int) -> bytes:
    uri = document["buffers"][index].get("uri")
    if uri is None:
        return blob
    import base64

    return base64.b64decode(uri.split(",", 1)[1])


def mesh_data(path: str) -> list[tuple]:
    """For every mesh primitive accessor: its JSON and the bytes stored for its buffer view.

    A compressed view contributes its compressed bytes and its extension object (minus the
    buffer/byteOffset, which the output may move); a plain view its bytes.
    """
    document, blob = document_of(path)
    result = []
    for mesh in document.get("meshes", []):
        for primitive in mesh["primitives"]:
            for index in [*primitive["attributes"].values(), primitive.get("indices")]:
                if index is None:
                    continue
                accessor = dict(document["accessors"][index])
                view = document["bufferViews"][accessor.pop("bufferView")]
                extensions = view.get("extensions", {})
                extension = extensions.get("EXT_meshopt_compression") or extensions.get("KHR_meshopt_compression")
                part = extension if extension is not None else view
                data = buffer_bytes(path, document, blob, part["buffer"])
                start = part.get("byteOffset", 0)
                described = {k: v for k, v in (extension or view).items() if k not in ("buffer", "byteOffset")}
                result.append((json.dumps(accessor, sort_keys=True), json.dumps(described, sort_keys=True),
                               data[start:start + part["byteLength"]]))
    return result


@pytest.fixture(scope="module")
def baselines():
    """The validator's warnings for each corpus file (what an output may keep)."""
    return {name: warning_codes(report) for name, report in zip(FILES, validate(*map(corpus, FILES)))}


@pytest.mark.parametrize("name", FILES)
def test_inspect_and_check_read_the_file(name, run_cli):
    for argv in (["inspect", corpus(name)], ["inspect", "--json", corpus(name)], ["check", corpus(name)]):
        result = run_cli(argv)
        assert result.status == 0 and result.exception is None, (argv, result.stderr)


@pytest.mark.parametrize("name", FILES)
def test_resample_plays_the_input_and_keeps_the_mesh(name, tmp_path, run_cli, baselines):
    suffix = os.path.splitext(name)[1]
    out = str(tmp_path / f"out{suffix}")
    result = run_cli(["resample", corpus(name), "--fps", "24", "-o", out])
    assert result.status == 0, result.stderr
    assert not [line for line in result.stderr_lines if "pointer" in line], result.stderr  # no pointer left out
    assert_valid(out, baseline={out: baselines[name]})
    check_against_reference(corpus(name), out, 24.0)
    assert mesh_data(out) == mesh_data(corpus(name))


@pytest.mark.parametrize("name", FILES)
@pytest.mark.parametrize("method", ["slerp", "cubic"])
def test_reduce_stays_within_the_bound(name, method, tmp_path, run_cli, baselines):
    tolerance = 0.5  # degrees
    out = str(tmp_path / f"out{os.path.splitext(name)[1]}")
    result = run_cli(["reduce", corpus(name), "--tolerance", f"{tolerance}deg", "--method", method, "-o", out, "-q"])
    assert result.status == 0, result.stderr
    assert_valid(out, baseline={out: baselines[name]})
    assert mesh_data(out) == mesh_data(corpus(name))
    before_document = gltf.read(corpus(name))
    for index in range(len(before_document.clips)):
        inputs, outputs = ref.samplers(corpus(name), index), ref.samplers(out, index)
        assert [(s.node, s.path, s.pointer) for s in inputs] == [(s.node, s.path, s.pointer) for s in outputs]
        for before, after in zip(inputs, outputs):
            times = np.linspace(before.times[0], before.times[-1], 97)
            expected, played = ref.evaluate_many(before, times), ref.evaluate_many(after, times)
            if before.path == "rotation":
                expected /= np.linalg.norm(expected, axis=1, keepdims=True)
                played /= np.linalg.norm(played, axis=1, keepdims=True)
                angles = 2 * np.degrees(np.arccos(np.minimum(1.0, np.abs(np.sum(expected * played, axis=1)))))
                assert angles.max() <= tolerance * 1.001 + 1e-4, (name, index, before.node)
            else:  # translation, scale and pointer channels are reduced losslessly (or kept)
                np.testing.assert_allclose(played, expected, rtol=0, atol=1e-5 * max(1.0, np.abs(expected).max()))


def test_meshopt_decoding_matches_the_uncompressed_twin():
    """gltfpack -c is lossless: its decoded tracks are exactly those of the uncompressed file."""
    for plain, packed in (("rig_plain.glb", "rig_c.glb"), ("multi_plain.glb", "multi_c.glb")):
        a, b = gltf.read(corpus(plain)), gltf.read(corpus(packed))
        for clip_a, clip_b in zip(a.clips, b.clips, strict=True):
            for track_a, track_b in zip(clip_a.tracks, clip_b.tracks, strict=True):
                assert (track_a.target, track_a.path) == (track_b.target, track_b.path)
                np.testing.assert_array_equal(track_a.times, track_b.times)
                np.testing.assert_array_equal(track_a.values, track_b.values)


def test_filtered_meshopt_data_reads_as_meshoptimizer_decodes_it():
    """-cc's filters are lossy: the reference is meshoptimizer's decoder (through tests/gltf_reference.py);
    rig_khr.glb is -cc as KHR_meshopt_compression (bitstream version 1)."""
    for name in ("rig_cc.glb", "multi_cc.glb", "rig_khr.glb"):
        asset = gltf.read(corpus(name))
        for index, clip in enumerate(asset.clips):
            for track, sampler in zip(clip.tracks, ref.samplers(corpus(name), index), strict=True):
                np.testing.assert_array_equal(track.times, sampler.times)
                outputs = ref.xyzw_to_wxyz(sampler.outputs) if track.path == "rotation" else sampler.outputs
                np.testing.assert_array_equal(track.values, outputs)


def test_pointer_channels_resample_component_wise(tmp_path, run_cli):
    out = str(tmp_path / "out.gltf")
    assert run_cli(["resample", corpus("pointer.gltf"), "--fps", "10", "-o", out]).status == 0
    written = json.load(open(out))
    targets = [c["target"] for c in written["animations"][0]["channels"]]
    original = [c["target"] for c in json.load(open(corpus("pointer.gltf")))["animations"][0]["channels"]]
    assert targets == original  # pointer channels stay pointer channels
    inputs, outputs = ref.samplers(corpus("pointer.gltf"), 0), ref.samplers(out, 0)
    assert [s.pointer for s in outputs] == ["/nodes/1/rotation", "/materials/0/pbrMetallicRoughness/baseColorFactor",
                                            "/cameras/0/perspective/yfov",
                                            "/extensions/KHR_lights_punctual/lights/0/intensity", None]
    frames = np.arange(21) / 10
    for before, after in zip(inputs, outputs):
        np.testing.assert_allclose(after.times, frames, atol=1e-6)
    # Held (STEP) camera field of view: the key value until the next key.
    np.testing.assert_allclose(outputs[2].outputs[:, 0], np.where(frames < 0.7, 0.8, np.where(frames < 1.4, 0.5, 1.1)),
                               atol=1e-6)
    # CUBICSPLINE light intensity: Hermite of the keys (closed form at t = 0.5 s, halfway in [0, 1] s).
    t, t_d = 0.5, 1.0
    v0, b0, v1, a1 = 0.0, 0.0, 5.0, -3.0
    hermite = ((2 * t**3 - 3 * t**2 + 1) * v0 + t_d * (t**3 - 2 * t**2 + t) * b0 + (-2 * t**3 + 3 * t**2) * v1
               + t_d * (t**3 - t**2) * a1)
    assert outputs[3].outputs[5, 0] == pytest.approx(hermite, abs=1e-5)


def test_khr_meshopt_compression_resamples_and_keeps_the_mesh(tmp_path, run_cli):
    out = str(tmp_path / "out.glb")
    result = run_cli(["resample", corpus("rig_khr.glb"), "--fps", "24", "-o", out])
    assert result.status == 0, result.stderr
    assert_valid(out, baseline={out: warning_codes(validate(corpus("rig_khr.glb"))[0])})
    check_against_reference(corpus("rig_khr.glb"), out, 24.0)
    assert mesh_data(out) == mesh_data(corpus("rig_khr.glb"))
    assert "KHR_meshopt_compression" in document_of(out)[0]["extensionsRequired"]


def test_undecodable_compression_is_a_clear_error(tmp_path):
    """A corrupt version-1 stream: one InputError naming the file, the view and what is wrong."""
    document, _ = split_glb(corpus("rig_khr.glb"))
    view = next(v for v in document["bufferViews"] if v.get("extensions", {}).get("KHR_meshopt_compression", {})
                .get("filter") == "QUATERNION")
    extension = view["extensions"]["KHR_meshopt_compression"]
    broken = bytearray(open(corpus("rig_khr.glb"), "rb").read())
    start = 20 + int.from_bytes(broken[12:16], "little") + 8 + extension.get("byteOffset", 0)  # in the BIN chunk
    assert broken[start] == 0xA1
    broken[start + 1:start + extension["byteLength"] - 24] = bytes(extension["byteLength"] - 25)  # zero deltas
    path = tmp_path / "broken.glb"
    path.write_bytes(bytes(broken))
    with pytest.raises(InputError) as caught:
        gltf.read(str(path))
    message = str(caught.value)
    assert "broken.glb" in message and "bufferViews[" in message and "KHR_meshopt_compression" in message
    assert "cannot be decoded" in message and "expected" in message and "\n" not in message.strip()


SAMPLES = os.path.join(os.path.dirname(CORPUS), os.pardir, "samples")
#: gltfpack flags -> the largest change from the plain (uncompressed) twin: rotation angle (rad), and
#: translation/scale relative to the track's size. -ce khr is -c (lossless, but gltfpack rounds its
#: rotations a hair differently from the plain file's); -cz adds the QUATERNION and EXPONENTIAL filters.
KHR_FLAGS = {("-ce", "khr"): (1e-7, 0.0), ("-cz",): (1e-3, 1e-4)}


@pytest.fixture(scope="module")
def khr_packed(tmp_path_factory):
    """gltfpack (pinned) of the animated samples: {(sample, flags): path}, flags () for the plain twin."""
    gltfpack = node_tool("gltfpack")
    root = tmp_path_factory.mktemp("khr")
    files = {}
    for sample in ("rig.glb", "multi_animation.glb"):
        for flags in [(), *KHR_FLAGS]:
            out = str(root / f"{sample[:-4]}{''.join(flags)}.glb")
            done = subprocess.run([gltfpack, "-i", os.path.join(SAMPLES, sample), "-o", out, *flags],
                                  capture_output=True, text=True, timeout=120)
            assert done.returncode == 0, done.stderr
            files[sample, flags] = out
    return files


def attribute_stream_headers(path: str) -> set[int]:
    document, blob = split_glb(path)
    return {blob[extension.get("byteOffset", 0)] for view in document["bufferViews"]
            for extension in [view.get("extensions", {}).get("KHR_meshopt_compression")]
            if extension and extension["mode"] == "ATTRIBUTES"}


def test_gltfpack_khr_files_read_as_meshoptimizer_decodes_them(khr_packed):
    """Every animation view of gltfpack's KHR_meshopt_compression output (bitstream version 1) reads as
    meshoptimizer's own decoder decodes it, bit for bit."""
    for (sample, flags), path in khr_packed.items():
        if not flags:
            continue
        assert attribute_stream_headers(path) == {0xA1}, (sample, flags)
        for index, clip in enumerate(gltf.read(path).clips):
            for track, sampler in zip(clip.tracks, ref.samplers(path, index), strict=True):
                np.testing.assert_array_equal(track.times, sampler.times)
                outputs = ref.xyzw_to_wxyz(sampler.outputs) if track.path == "rotation" else sampler.outputs
                np.testing.assert_array_equal(track.values, outputs)


def test_resampled_gltfpack_khr_files_play_as_the_uncompressed_twin(khr_packed, tmp_path, run_cli):
    for sample in ("rig.glb", "multi_animation.glb"):
        played = {}
        for flags in [(), *KHR_FLAGS]:
            out = str(tmp_path / f"{sample[:-4]}{''.join(flags)}.glb")
            result = run_cli(["resample", khr_packed[sample, flags], "--fps", "30", "-o", out])
            assert result.status == 0 and "Error" not in result.stderr, result.stderr
            played[flags] = gltf.read(out)
        for flags, (angle, relative) in KHR_FLAGS.items():
            for clip_a, clip_b in zip(played[()].clips, played[flags].clips, strict=True):
                for track_a, track_b in zip(clip_a.tracks, clip_b.tracks, strict=True):
                    assert (track_a.target, track_a.path) == (track_b.target, track_b.path)
                    np.testing.assert_array_equal(track_a.times, track_b.times)
                    if track_a.path == "rotation":
                        assert angles_between(track_a.values, track_b.values).max() <= angle, (sample, flags)
                    else:
                        size = max(1.0, float(np.abs(track_a.values).max()))
                        np.testing.assert_allclose(track_b.values, track_a.values, rtol=0, atol=relative * size)


def angles_between(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rotation angles (radians) between rows of unit quaternions, q = -q aware."""
    p = p / np.linalg.norm(p, axis=1, keepdims=True)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    return 2 * np.arccos(np.minimum(1.0, np.abs(np.sum(p * q, axis=1))))


@pytest.mark.parametrize("name", ["rig_cc.glb", "multi_plain.glb", "pointer.gltf", "sparse_quantized.glb"])
def test_compressed_output_plays_the_input_within_the_stated_error(name, tmp_path, run_cli, baselines):
    from quatanim.io.gltf.writer import MESHOPT_ROTATION_ERROR

    out = str(tmp_path / f"out{os.path.splitext(name)[1]}")
    result = run_cli(["resample", corpus(name), "--fps", "24", "--compress", "meshopt", "-o", out])
    assert result.status == 0, result.stderr
    measured = [line for line in result.stderr_lines if line.startswith("meshopt: ")]
    assert len(measured) == 1, result.stderr
    stated = float(measured[0].split("at most ")[1].split("°")[0])
    assert_valid(out, baseline={out: baselines[name]})
    assert mesh_data(out) == mesh_data(corpus(name))
    document, _ = document_of(out)
    assert "EXT_meshopt_compression" in document["extensionsRequired"]
    worst = 0.0
    for index, clip in enumerate(gltf.read(corpus(name)).clips):
        start, end = clip.time_range
        frames = start + np.arange(int(np.floor((end - start) * 24 + 1e-9)) + 1) / 24
        if end - frames[-1] > 1e-9:
            frames = np.append(frames, end)
        # ref decodes the output's compressed views with meshoptimizer's own decoder.
        for before, after in zip(ref.samplers(corpus(name), index), ref.samplers(out, index), strict=True):
            np.testing.assert_allclose(after.times, frames, rtol=0, atol=1e-6)
            expected = ref.evaluate_many(before, frames)
            if before.path == "rotation":
                error = angles_between(expected, after.outputs)
                worst = max(worst, float(error.max()))
                assert error.max() <= MESHOPT_ROTATION_ERROR + 1e-6, (index, before.node)
            else:  # lossless
                np.testing.assert_allclose(after.outputs, expected, rtol=0, atol=3e-7 * max(1, np.abs(expected).max()))
    assert abs(np.degrees(worst) - stated) <= 2e-3 + 0.01 * stated  # the printed error is the measured one


def test_reduce_with_compression_keeps_the_tolerance(tmp_path, run_cli):
    tolerance = 0.2
    out = str(tmp_path / "out.glb")
    result = run_cli(["reduce", corpus("rig_c.glb"), "--tolerance", f"{tolerance}deg", "--compress", "meshopt",
                      "-o", out])
    assert result.status == 0, result.stderr
    assert any(line.startswith("meshopt: ") and "within" in line for line in result.stderr_lines), result.stderr
    for index in range(2):
        for before, after in zip(ref.samplers(corpus("rig_c.glb"), index), ref.samplers(out, index), strict=True):
            if before.path != "rotation":
                continue
            times = np.linspace(before.times[0], before.times[-1], 101)
            error = angles_between(ref.evaluate_many(before, times), ref.evaluate_many(after, times))
            assert np.degrees(error.max()) <= tolerance * 1.001, (index, before.node)
    usage = run_cli(["reduce", corpus("rig_c.glb"), "--tolerance", "0.01deg", "--compress", "meshopt", "-o", out])
    assert usage.status == 2 and "QUATERNION filter" in usage.stderr
    usage = run_cli(["resample", corpus("rig_c.glb"), "--fps", "10", "--compress", "meshopt", "-o",
                     str(tmp_path / "out.csv")])
    assert usage.status == 2 and "--compress meshopt" in usage.stderr


@pytest.mark.parametrize("name", ["rig_c.glb", "rig_cc.glb", "multi_cc.glb"])
def test_gltfpack_int16_rotations_resample_without_a_unit_warning(name, run_cli, tmp_path):
    """gltfpack's normalized SHORT rotations are 1 ± 2e-5 long as stored (finer than the curves' 1e-5
    warning, within the 1/32767 that rounding four components can move a norm): no warning."""
    asset = gltf.read(corpus(name))
    rotations = [track for clip in asset.clips for track in clip.tracks if track.path == "rotation"]
    deviation = max(float(np.abs(np.linalg.norm(track.values, axis=1) - 1).max()) for track in rotations)
    assert 1e-5 < deviation <= 1 / 32767  # the case this is about
    assert {track.meta["unit_tolerance"] for track in rotations} == {1 / 32767}
    result = run_cli(["resample", corpus(name), "--fps", "30", "-o", str(tmp_path / "out.glb")])
    assert result.status == 0 and "Warning" not in result.stderr, result.stderr
    result = run_cli(["diff", corpus(name), corpus(name)])
    assert result.status == 0 and "Warning" not in result.stderr, result.stderr
