"""``quatanim resample`` with glTF/GLB in and out, end to end.

The resampled values are checked at the frame times against ``tests/gltf_reference.py`` (the
input's samplers evaluated with the specification's formulas), every written file goes through
the Khronos validator, and bad inputs must give one ``Error:`` line naming the element, exit
status 1, no output and an untouched input.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import gltf_reference as ref
from gltf_validator import assert_valid
from quatanim.io import gltf
from test_io_gltf import F32, SAMPLE_FILES, glb_to_gltf, minimal, sample, save_glb, save_gltf, split_glb


def digest(path) -> str:
    with open(path, "rb") as stream:
        return hashlib.sha256(stream.read()).hexdigest()


def expected_frames(start: float, end: float, fps: float) -> np.ndarray:
    """Frame times as the issue defines them: start + k/fps, end appended when > 1e-9 off the grid."""
    frames = start + np.arange(int(np.floor((end - start) * fps + 1e-9)) + 1) / fps
    return np.append(frames, end) if end - frames[-1] > 1e-9 else frames


def assert_plays_like(before: ref.Sampler, after: ref.Sampler, frames: np.ndarray, label=None) -> None:
    """``after`` holds ``before`` evaluated by the reference at ``frames``, to float32 precision."""
    np.testing.assert_allclose(after.times, frames, rtol=0, atol=F32 * max(1.0, frames[-1]))
    # At the float64 frame times the resampler used (a STEP key at float32(0.6) lies just after 0.6).
    expected = ref.evaluate_many(before, frames)
    if before.path == "rotation":
        expected /= np.linalg.norm(expected, axis=1, keepdims=True)
        assert ref.same_rotation(after.outputs, expected, atol=2 * F32), label
    else:
        np.testing.assert_allclose(after.outputs, expected, rtol=0, atol=2 * F32 * max(1, np.abs(expected).max()))


def check_against_reference(source: str, output: str, fps: float, animations=None) -> None:
    """Every resampled channel of ``output`` equals the input's sampler at the frame times."""
    document = gltf.read(source)
    written = gltf.read(output)
    for index, clip in enumerate(document.clips):
        if animations is not None and index not in animations:
            continue
        inputs = ref.samplers(source, index)
        outputs = ref.samplers(output, index)
        start, end = clip.time_range
        frames = expected_frames(start, end, fps)
        assert len(outputs) == len(inputs)
        for before, after in zip(inputs, outputs):
            held = "STEP" if before.interpolation == "STEP" else "LINEAR"
            assert after.interpolation == held and after.node == before.node and after.path == before.path
            assert_plays_like(before, after, frames, (index, before.node))
        # One frame grid per animation, stored once.
        samplers = (split_glb(output)[0] if output.endswith(".glb") else json.load(open(output)))["animations"][index]["samplers"]
        assert len({s["input"] for s in samplers}) == 1
    assert len(written.clips) == len(document.clips)


def test_resample_every_sample_matches_the_specification(tmp_path, run_cli):
    outputs = []
    for name in SAMPLE_FILES:
        for suffix in (".glb", ".gltf"):
            out = str(tmp_path / (os.path.splitext(name)[0] + suffix))
            result = run_cli(["resample", sample(name), "--fps", "24", "-o", out])
            assert result.status == 0, result.stderr
            check_against_reference(sample(name), out, 24.0)
            outputs.append(out)
    assert_valid(*outputs)


def test_resample_selected_animations_only(tmp_path, run_cli):
    source = sample("multi_animation.glb")
    out = str(tmp_path / "out.glb")
    result = run_cli(["resample", source, "--fps", "20", "--animation", "wave", "--animation", "0", "-o", out])
    assert result.status == 0, result.stderr
    assert_valid(out)
    check_against_reference(source, out, 20.0, animations={0, 2})
    for index in (1, 3):  # untouched animations: same keys, same values
        for old, new in zip(ref.samplers(source, index), ref.samplers(out, index), strict=True):
            np.testing.assert_array_equal(old.times, new.times)
            np.testing.assert_array_equal(old.outputs, new.outputs)
    result = run_cli(["resample", source, "--fps", "20", "--animation", "missing", "-o", out])
    assert result.status == 1 and "no animation 'missing'" in result.stderr


def test_gltf_and_glb_inputs_give_identical_results(tmp_path, run_cli):
    source = sample("rig.glb")
    other = glb_to_gltf(source, tmp_path, "rig_split")
    outputs = []
    for i, path in enumerate((source, other)):
        out = str(tmp_path / f"out{i}.glb")
        assert run_cli(["resample", path, "--fps", "30", "-o", out]).status == 0
        outputs.append(open(out, "rb").read())
    assert outputs[0] == outputs[1]


def test_csv_to_glb_to_csv_reproduces_the_csv_resample(tmp_path, run_cli):
    from quatanim import io

    csv_path = sample("rig.csv")
    glb_path = str(tmp_path / "rig.glb")
    io.save(io.load(csv_path), glb_path)  # keys as float32 glTF channels on gizmo nodes
    assert_valid(glb_path)
    direct, through = str(tmp_path / "direct.csv"), str(tmp_path / "through.csv")
    assert run_cli(["resample", csv_path, "--fps", "30", "-o", direct]).status == 0
    assert run_cli(["resample", glb_path, "--fps", "30", "-o", through]).status == 0
    a, b = io.load(direct), io.load(through)
    assert [t.target for t in a.clips[0].tracks] == [t.target for t in b.clips[0].tracks]
    for ta, tb in zip(a.clips[0].tracks, b.clips[0].tracks, strict=True):
        assert ta.path == tb.path
        np.testing.assert_allclose(ta.times, tb.times, rtol=0, atol=1e-6)
        if ta.path == "rotation":
            assert ref.same_rotation(ta.values, tb.values, atol=4 * F32)
        else:
            np.testing.assert_allclose(ta.values, tb.values, rtol=0, atol=4 * F32)


def test_csv_resampled_to_glb_is_valid_and_visible(tmp_path, run_cli):
    out = str(tmp_path / "walk.glb")
    result = run_cli(["resample", sample("rig.csv"), "--fps", "60", "-o", out])
    assert result.status == 0, result.stderr
    assert_valid(out)
    document = split_glb(out)[0]
    assert {n["name"] for n in document["nodes"]} == {"root", "spine", "chest", "head"}
    assert all("mesh" in n for n in document["nodes"])


def test_matrices_with_gltf_output_is_a_usage_error(tmp_path, run_cli):
    out = tmp_path / "out.glb"
    result = run_cli(["resample", sample("rig.glb"), "--fps", "30", "--matrices", "-o", str(out)])
    assert result.status == 2 and not out.exists()


BAD = {
    "decreasing times": (lambda d, b: b[:4] + np.float32(1.5).tobytes() + b[8:],
                         "animations[0].samplers[0].input: key time 1.0 comes after 1.5 at key 2"),
    "cubic count": (lambda d, b: d["animations"][0]["samplers"][0].update(interpolation="CUBICSPLINE"),
                    "animations[0].samplers[0].output: CUBICSPLINE output accessors[1] has 3 elements"),
    "unknown interpolation": (lambda d, b: d["animations"][0]["samplers"][0].update(interpolation="BEZIER"),
                              "animations[0].samplers[0].interpolation: is the string 'BEZIER'"),
    "missing node": (lambda d, b: d["animations"][0]["channels"][0]["target"].update(node=3),
                     "animations[0].channels[0].target.node: refers to nodes[3]"),
    "missing sampler": (lambda d, b: d["animations"][0]["channels"][0].update(sampler=2),
                        "animations[0].channels[0].sampler: refers to samplers[2]"),
    "accessor past view": (lambda d, b: d["accessors"][1].update(byteOffset=16),
                           "accessors[1]: 3 elements of 16 bytes from byteOffset 16"),
    "huge count": (lambda d, b: (d["accessors"][0].update(count=4_000_000_000), d["accessors"][1].update(count=4_000_000_000)),
                   "accessors[0]: 4000000000 elements of 4 bytes"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_exit_1_nothing_written(tmp_path, run_cli, case):
    change, expected = BAD[case]
    document, blob = minimal()
    changed = change(document, blob)
    blob = changed if isinstance(changed, bytes) else blob
    path = save_glb(tmp_path, document, blob, "bad.glb")
    before = digest(path)
    out = tmp_path / "out.glb"
    result = run_cli(["resample", path, "--fps", "30", "-o", str(out)])
    assert result.status == 1
    assert result.stderr_lines == [f"Error: {path}: {result.stderr.split(': ', 2)[2].strip()}"]
    assert expected in result.stderr, result.stderr
    assert "Traceback" not in result.stderr
    assert not out.exists() and sorted(os.listdir(tmp_path)) == ["bad.glb"]
    assert digest(path) == before


def test_missing_bin_and_existing_output_survives(tmp_path, run_cli):
    document, blob = minimal()
    path = save_gltf(tmp_path, document, blob, bin_name="gone.bin")
    os.remove(tmp_path / "gone.bin")
    out = tmp_path / "out.glb"
    out.write_bytes(b"keep me")
    result = run_cli(["resample", path, "--fps", "30", "-o", str(out)])
    assert result.status == 1 and "buffers[0].uri: cannot read 'gone.bin'" in result.stderr
    assert out.read_bytes() == b"keep me"
    assert sorted(os.listdir(tmp_path)) == ["case.gltf", "out.glb"]


def test_truncated_glb_in_a_subprocess(tmp_path):
    data = open(sample("rig.glb"), "rb").read()
    path = tmp_path / "cut.glb"
    path.write_bytes(data[:1000])
    out = tmp_path / "out.glb"
    result = subprocess.run([sys.executable, "-m", "quatanim", "resample", str(path), "--fps", "30", "-o", str(out)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert result.stderr.strip() == (f"Error: {path}: truncated GLB: the header declares {len(data)} bytes but the "
                                     f"file has 1000; expected the complete file of {len(data)} bytes")
    assert not out.exists()


def test_output_over_the_input_needs_overwrite(tmp_path, run_cli):
    path = tmp_path / "rig.glb"
    shutil.copy(sample("rig.glb"), path)
    before = digest(path)
    result = run_cli(["resample", str(path), "--fps", "30", "-o", str(path)])
    assert result.status == 1 and "output is the input file" in result.stderr
    assert digest(path) == before
    assert run_cli(["resample", str(path), "--fps", "30", "-o", str(path), "--overwrite"]).status == 0
    assert_valid(str(path))


def _two_node_rig(tmp_path) -> str:
    """Node 'bone' (rest translation and scale) animates rotation only; node 'arm' (rest rotation
    90° about z, rest scale) animates translation only."""
    document, blob = minimal(times=(0.0, 0.5, 1.0))
    moves = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 2.0, 0.0]], dtype="<f4").tobytes()
    document["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(moves)})
    document["accessors"].append({"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3"})
    blob += moves
    document["buffers"][0]["byteLength"] = len(blob)
    half = float(np.sqrt(0.5))
    document["nodes"] = [{"name": "bone", "translation": [1.0, 2.0, 3.0], "scale": [2.0, 0.5, 1.0], "children": [1]},
                         {"name": "arm", "rotation": [0.0, 0.0, half, half], "scale": [3.0, 3.0, 3.0]}]
    animation = document["animations"][0]
    animation["samplers"].append({"input": 0, "output": 2, "interpolation": "LINEAR"})
    animation["channels"].append({"sampler": 1, "target": {"node": 1, "path": "translation"}})
    return save_glb(tmp_path, document, blob, name="rest.glb")


def _trs(translation, quats_wxyz, scale) -> np.ndarray:
    """T·R·S built with scipy's matrices (an oracle independent of quatanim.convert)."""
    from scipy.spatial.transform import Rotation

    rotation = Rotation.from_quat(np.roll(quats_wxyz, -1, axis=-1)).as_matrix()
    out = np.zeros(rotation.shape[:-2] + (4, 4))
    out[..., :3, :3] = rotation * np.asarray(scale)[..., None, :]
    out[..., :3, 3] = translation
    out[..., 3, 3] = 1.0
    return out


def test_matrices_from_gltf_use_each_nodes_rest_pose(tmp_path, run_cli):
    source = _two_node_rig(tmp_path)
    keys = tmp_path / "keys.csv"
    mats = tmp_path / "mats.csv"
    assert run_cli(["resample", source, "--fps", "4", "-o", keys]).status == 0
    assert run_cli(["resample", source, "--fps", "4", "--matrices", "-o", mats]).status == 0
    table = np.genfromtxt(keys, delimiter=",", names=True, dtype=None, encoding="utf-8")
    header = mats.read_text().splitlines()[0].split(",")
    rows = [line.split(",") for line in mats.read_text().splitlines()[1:]]
    assert header[:2] == ["node", "time"] and len(rows) == 2 * 5
    nodes = [row[0] for row in rows]
    matrices = np.array([[float(v) for v in row[2:]] for row in rows]).reshape(-1, 4, 4)
    bone = np.array(nodes) == "bone"
    quats = np.stack([table[c] for c in "wxyz"], axis=1)[table["node"] == "bone"]
    moves = np.stack([table[c] for c in ("tx", "ty", "tz")], axis=1)[table["node"] == "arm"]
    np.testing.assert_allclose(matrices[bone], _trs([1.0, 2.0, 3.0], quats, [2.0, 0.5, 1.0]), rtol=0, atol=1e-12)
    half = np.sqrt(0.5)
    np.testing.assert_allclose(matrices[~bone], _trs(moves, np.tile([half, 0, 0, half], (5, 1)), [3.0, 3.0, 3.0]),
                               rtol=0, atol=1e-12)
    # The .npy and .json frame writers use the same rest pose.
    npy = tmp_path / "mats.npy"
    assert run_cli(["resample", source, "--fps", "4", "--matrices", "-o", npy]).status == 0
    np.testing.assert_allclose(np.load(npy).reshape(-1, 4, 4), matrices, rtol=0, atol=1e-12)
    document = tmp_path / "mats.json"
    assert run_cli(["resample", source, "--fps", "4", "--matrices", "-o", document]).status == 0
    tracks = {t["node"]: np.array(t["values"]) for t in json.load(open(document))["clips"][0]["tracks"]}
    np.testing.assert_allclose(tracks["bone"], matrices[bone], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tracks["arm"], matrices[~bone], rtol=0, atol=1e-12)


def test_matrices_from_bvh_keep_the_joint_offsets(tmp_path, run_cli):
    text = ("HIERARCHY\nROOT hip\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
            "  JOINT knee\n  {\n    OFFSET 0.5 -4 0.25\n    CHANNELS 3 Zrotation Xrotation Yrotation\n"
            "    End Site\n    {\n      OFFSET 0 -4 0\n    }\n  }\n}\n"
            "MOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3 0 0 0 90 0 0\n1 2 3 0 0 0 0 90 0\n")
    source = tmp_path / "leg.bvh"
    source.write_text(text)
    out = tmp_path / "leg.csv"
    assert run_cli(["resample", source, "--fps", "2", "--matrices", "-o", out]).status == 0
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    knee = np.array([[float(v) for v in row[2:]] for row in rows if row[0] == "knee"]).reshape(-1, 4, 4)
    np.testing.assert_allclose(knee[:, :3, 3], [[0.5, -4, 0.25]] * 2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(knee[0, :3, :3], [[1, 0, 0], [0, 1, 0], [0, 0, 1]] @ np.array(
        [[1, 0, 0], [0, 1, 0], [0, 0, 1]]) @ [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)  # 90° about z


def _clamped(times, frames):
    return np.clip(frames, times[0], times[-1])


def test_method_slerp_and_step_rebuild_curves_from_the_key_values(tmp_path, run_cli):
    """--method slerp ignores glTF interpolation and tangents: scipy's Slerp of the key values for
    rotations, per-component linear interpolation for vectors; --method step holds each key."""
    from scipy.spatial.transform import Rotation, Slerp

    source = sample("interpolations.gltf")
    inputs = ref.samplers(source, 0)
    start = min(s.times[0] for s in inputs)
    end = max(s.times[-1] for s in inputs)
    frames = expected_frames(start, end, 30.0)
    for method in ("slerp", "step"):
        out = str(tmp_path / f"{method}.glb")
        result = run_cli(["resample", source, "--fps", "30", "--method", method, "-o", out])
        assert result.status == 0, result.stderr
        assert_valid(out)
        outputs = ref.samplers(out, 0)
        assert len(outputs) == len(inputs)
        for before, after in zip(inputs, outputs):
            keys = before.outputs[:, 1] if before.interpolation == "CUBICSPLINE" else before.outputs
            assert after.interpolation == ("STEP" if method == "step" else "LINEAR")
            np.testing.assert_allclose(after.times, frames, rtol=0, atol=F32 * end)
            at = _clamped(before.times, frames)
            if method == "step":
                expected = keys[np.searchsorted(before.times, at, side="right") - 1]
            elif before.path == "rotation":
                expected = Slerp(before.times, Rotation.from_quat(keys))(at).as_quat()
            else:
                expected = np.stack([np.interp(at, before.times, keys[:, k]) for k in range(keys.shape[1])], axis=1)
            if before.path == "rotation":
                assert ref.same_rotation(after.outputs, expected, atol=2 * F32), (method, before.node)
            else:
                np.testing.assert_allclose(after.outputs, expected, rtol=0, atol=2 * F32 * max(1, np.abs(expected).max()))


def _angular_speed(quats_xyzw, dt):
    from scipy.spatial.transform import Rotation

    rotations = Rotation.from_quat(quats_xyzw)
    return (rotations[1:] * rotations[:-1].inv()).magnitude() / dt


def test_method_squad_passes_through_the_keys_without_velocity_jumps(tmp_path, run_cli):
    times = (0.0, 0.5, 1.0, 1.5, 2.0)
    axes = np.array([[1, 0, 0], [0.6, 0.8, 0], [0, 1, 0], [0, 0.6, 0.8], [0, 0, 1]], float)
    angles = np.array([0.2, 0.9, 1.6, 0.4, 2.0])
    keys = np.concatenate([axes * np.sin(angles / 2)[:, None], np.cos(angles / 2)[:, None]], axis=1)  # xyzw
    document, blob = minimal(times=times, outputs=keys)
    source = save_glb(tmp_path, document, blob, name="keys.glb")
    fps = 200.0
    speeds = {}
    for method in ("slerp", "squad"):
        out = str(tmp_path / f"{method}.glb")
        assert run_cli(["resample", source, "--fps", str(fps), "--method", method, "-o", out]).status == 0
        assert_valid(out)
        (after,) = ref.samplers(out, 0)
        on_keys = np.round(np.array(times) * fps).astype(int)
        assert ref.same_rotation(after.outputs[on_keys], keys, atol=2 * F32)  # both interpolate the keys
        speeds[method] = _angular_speed(after.outputs, 1 / fps)
    interior = np.round(np.array(times[1:-1]) * fps).astype(int)
    jump = {m: np.abs(s[interior] - s[interior - 1]) for m, s in speeds.items()}
    # slerp's angular speed jumps at interior keys; squad's is continuous there (C1).
    assert np.all(jump["slerp"] > 0.3)
    assert np.all(jump["squad"] < 0.05)  # one frame's worth of smooth change at 200 fps
    assert np.max(np.abs(speeds["squad"] - speeds["slerp"])) > 0.1  # not the same curve


def _add_morph_mesh(document: dict, blob: bytes) -> bytes:
    """Give node 0 a one-triangle mesh with two morph targets (so that weights channels are valid)."""
    triangle = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype="<f4")
    parts = [triangle, np.tile(np.array([0, 0, 1], dtype="<f4"), (3, 1)), np.tile(np.array([0, 0, -1], dtype="<f4"), (3, 1))]
    for part in parts:
        document["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": part.nbytes})
        document["accessors"].append({"bufferView": len(document["bufferViews"]) - 1, "componentType": 5126,
                                      "count": 3, "type": "VEC3", "min": part.min(0).tolist(),
                                      "max": part.max(0).tolist()})
        blob += part.tobytes()
    document["buffers"][0]["byteLength"] = len(blob)
    first = len(document["accessors"]) - 3
    document["meshes"] = [{"primitives": [{"attributes": {"POSITION": first},
                                           "targets": [{"POSITION": first + 1}, {"POSITION": first + 2}]}],
                           "weights": [0.0, 0.0]}]
    document["nodes"][0]["mesh"] = 0
    return blob


def test_weights_channels_read_and_resample_as_the_specification_says(tmp_path, run_cli):
    """Morph target weights (2 targets), LINEAR and CUBICSPLINE, against the reference evaluator."""
    for interpolation in ("LINEAR", "CUBICSPLINE"):
        times = (0.0, 0.5, 1.25)
        values = np.array([[0.0, 1.0], [0.75, 0.25], [0.5, 0.0]])
        if interpolation == "CUBICSPLINE":
            tangents = np.array([[0.5, -1.0], [0.2, 0.1], [-0.4, 0.3]])
            values = np.stack([-tangents, values, tangents], axis=1)  # in-tangent, value, out-tangent
        document, blob = minimal(times=times, outputs=values.reshape(-1, 1), interpolation=interpolation,
                                 path="weights")
        blob = _add_morph_mesh(document, blob)
        source = save_glb(tmp_path, document, blob, name=f"weights_{interpolation}.glb")
        assert_valid(source)
        (track,) = gltf.read(source).clips[0].tracks
        stored = values[:, 1] if interpolation == "CUBICSPLINE" else values
        np.testing.assert_allclose(track.values, stored, rtol=0, atol=F32)
        assert track.values.shape == (3, 2)
        out = str(tmp_path / f"weights_{interpolation}_out.glb")
        result = run_cli(["resample", source, "--fps", "8", "-o", out])
        assert result.status == 0, result.stderr
        assert_valid(out)
        (before,) = ref.samplers(source, 0)
        (after,) = ref.samplers(out, 0)
        assert_plays_like(before, after, expected_frames(0.0, 1.25, 8.0))


def test_start_and_end_set_every_animations_frame_grid(tmp_path, run_cli):
    """--start/--end replace each animation's own key range; outside the keys the samplers clamp."""
    source = sample("multi_animation.glb")
    out = str(tmp_path / "ranged.glb")
    result = run_cli(["resample", source, "--fps", "10", "--start", "0.1", "--end", "1.35", "-o", out])
    assert result.status == 0, result.stderr
    assert_valid(out)
    frames = expected_frames(0.1, 1.35, 10.0)
    assert frames[-1] == 1.35 and frames.size == 14
    document = split_glb(out)[0]
    for index in range(len(document["animations"])):
        for before, after in zip(ref.samplers(source, index), ref.samplers(out, index), strict=True):
            assert after.interpolation == ("STEP" if before.interpolation == "STEP" else "LINEAR")
            assert_plays_like(before, after, frames, (index, before.node))
        inputs = {s["input"] for s in document["animations"][index]["samplers"]}
        assert len(inputs) == 1  # one grid per animation, stored once
        (grid,) = inputs
        assert document["accessors"][grid]["min"] == [pytest.approx(0.1)]
        assert document["accessors"][grid]["max"] == [pytest.approx(1.35)]
