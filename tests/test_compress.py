"""quatanim compress: the world-space bound holds on the file as written, each storage choice keeps it,
usage and input errors, the report, the validator.

The bound is checked here with forward kinematics written for the test from the glTF spec (4x4
matrices composed parent by parent, rotations through scipy) and the shell maximum sampled on a
sphere of directions, on the output decoded by the reader, at the frames and between them.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quatanim import io
from quatanim.compress import compress_asset
from quatanim.resample import play_tracks

sys.path.insert(0, str(Path(__file__).resolve().parent))
from gltf_validator import require_validator, validate  # noqa: E402
from mocap_sample import mocap_bvh  # noqa: E402

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def directions(count=400):
    k = np.arange(count) + 0.5
    polar, azimuth = np.arccos(1 - 2 * k / count), math.pi * (1 + 5**0.5) * k
    return np.stack((np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)), axis=-1)


def worlds(document_nodes, names, clip, times, rest_override=None):
    """World 4x4 matrices (T, nodes) of glTF nodes playing ``clip``: parent · T · R · S, from the spec."""
    played = dict(zip([(t.target, t.path) for t in clip.tracks], play_tracks(clip.tracks, times))) if clip else {}
    children = {c for n in document_nodes for c in n.get("children", [])}
    out = np.zeros((times.size, len(document_nodes), 4, 4))

    def local(i):
        node = document_nodes[i]
        if "matrix" in node:
            return np.broadcast_to(np.array(node["matrix"], float).reshape(4, 4).T, (times.size, 4, 4))
        t = played.get((names[i], "translation"), np.broadcast_to(node.get("translation", [0, 0, 0]), (times.size, 3)))
        if (names[i], "rotation") in played:
            wxyz = played[names[i], "rotation"]
            xyzw = wxyz[:, [1, 2, 3, 0]]
        else:
            xyzw = np.broadcast_to(node.get("rotation", [0, 0, 0, 1]), (times.size, 4))
        s = played.get((names[i], "scale"), np.broadcast_to(node.get("scale", [1, 1, 1]), (times.size, 3)))
        m = np.zeros((times.size, 4, 4))
        m[:, :3, :3] = Rotation.from_quat(xyzw).as_matrix() * np.asarray(s)[:, None, :]
        m[:, :3, 3] = t
        m[:, 3, 3] = 1
        return m

    def walk(i, parent):
        out[:, i] = parent @ local(i)
        for c in document_nodes[i].get("children", []):
            walk(c, out[:, i])

    for root in range(len(document_nodes)):
        if root not in children:
            walk(root, np.broadcast_to(np.eye(4), (times.size, 4, 4)))
    return out


def shell_sampled(a, b, shell):
    """Largest displacement of points at ``shell`` around each joint: (T, nodes)."""
    points = shell * directions()
    homogeneous = np.concatenate([points, np.ones((points.shape[0], 1))], axis=1)
    moved = np.einsum("tnij,pj->tnpi", a - b, homogeneous)[..., :3]
    return np.linalg.norm(moved, axis=-1).max(axis=-1)


def check_bound(reference_path, output_path, error, shell, reference_asset=None):
    """The largest sampled world-space shell error of the output against the reference, at and between keys."""
    ref = reference_asset or io.load(str(reference_path))
    out = io.load(str(output_path))
    ref_doc = ref.source.json
    out_doc = out.source.json
    keys = np.unique(np.concatenate([t.times for t in ref.clips[0].tracks]))
    times = np.union1d(keys, keys[:-1] + np.diff(keys) * 0.37)
    wa = worlds(ref_doc["nodes"], ref.source.node_names, ref.clips[0], times)
    wb = worlds(out_doc["nodes"], out.source.node_names, out.clips[0] if out.clips else None, times)
    return shell_sampled(wa, wb, shell).max()


@pytest.fixture(scope="module")
def mocap_glb(tmp_path_factory):
    """A capture-like 19-joint clip (centimetres) converted to GLB, as `resample --fps 30 -o base.glb` does."""
    folder = tmp_path_factory.mktemp("mocap")
    bvh = folder / "mocap.bvh"
    bvh.write_text(mocap_bvh(frames=150))
    from quatanim.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["resample", str(bvh), "--fps", "30", "-o", str(folder / "base.glb"), "-q"])
    assert exit_.value.code in (0, None)
    return folder / "base.glb"


def test_bound_holds_on_capture_like_motion_and_beats_float(mocap_glb, tmp_path):
    error, shell = 0.01, 3.0  # 0.01 cm at a 3 cm shell, file units are centimetres
    data, report = compress_asset(io.load(str(mocap_glb)), error, shell)
    out = tmp_path / "small.glb"
    out.write_bytes(data)
    worst = check_bound(mocap_glb, out, error, shell)
    assert worst <= error
    assert report.max_error <= error and worst <= report.max_error * (1 + 1e-6) + 1e-12  # never less than seen
    assert report.bytes_out < report.bytes_in / 2
    require_validator()
    assert validate(str(out))[0].num_errors == 0


def test_bvh_input_bound_includes_end_sites(tmp_path):
    bvh = tmp_path / "m.bvh"
    bvh.write_text(mocap_bvh(frames=60))
    asset = io.load(str(bvh))
    data, report = compress_asset(asset, 0.05, 3.0)
    names = [node["node"] for node in report.nodes]
    assert any(name.endswith("_end") for name in names) or not asset.source.end_sites
    assert report.max_error <= 0.05


def test_a_track_within_budget_of_its_rest_value_is_dropped_and_one_beyond_it_is_kept(tmp_path):
    """Two joints: 'still' wobbles by 1e-7 rad (far inside the budget), 'moving' turns 30 degrees."""
    from quatanim.track import Asset, Clip, Track

    times = np.linspace(0, 1, 31)
    wobble = 1e-7 * np.sin(times * 7)
    still = np.stack([np.cos(wobble / 2), np.sin(wobble / 2), 0 * times, 0 * times], axis=1)
    turn = np.radians(30) * times
    moving = np.stack([np.cos(turn / 2), 0 * times, 0 * times, np.sin(turn / 2)], axis=1)

    class Source:
        names, parents = ["still", "moving"], [-1, 0]
        offsets = np.array([[0.0, 0, 0], [0, 10, 0]])
        end_sites = {1: np.array([0.0, 10, 0])}

    asset = Asset([Clip("c", [Track("still", "rotation", times, still), Track("moving", "rotation", times, moving)])],
                  "two.bvh", "bvh", Source())
    data, report = compress_asset(asset, 0.01, 1.0)
    out = tmp_path / "two.glb"
    out.write_bytes(data)
    written = io.load(str(out))
    paths = {(t.target, t.path) for t in written.clips[0].tracks}
    assert ("moving", "rotation") in paths and ("still", "rotation") not in paths
    nodes = {n["node"]: n for n in report.nodes}
    assert nodes["still"]["rotation"]["storage"] in ("rest", "rest-write")
    assert report.max_error <= 0.01


def test_bit_depth_follows_the_lever_and_every_kept_track_shares_one_time_accessor(mocap_glb, tmp_path):
    data, report = compress_asset(io.load(str(mocap_glb)), 0.01, 3.0)
    out = tmp_path / "small.glb"
    out.write_bytes(data)
    document = io.load(str(out)).source.json
    samplers = document["animations"][0]["samplers"]
    counts = {document["accessors"][s["input"]]["count"] for s in samplers}
    frames = max(counts)
    shared = {s["input"] for s in samplers if document["accessors"][s["input"]]["count"] == frames}
    assert len(shared) == 1  # every track kept at the frames uses one time accessor
    nodes = {n["node"]: n for n in report.nodes}

    def precision(entry):  # higher = more exact storage
        storage = entry["rotation"]
        return {"float": 100, "exponential": 50 - storage["bits"]}.get(storage["storage"], storage["bits"] or 0)

    # the hips move everything: stored at least as exactly as a wrist at the end of a chain
    assert precision(nodes["Hips"]) >= precision(nodes["LeftWrist"])


def test_the_budget_is_used_not_wasted(mocap_glb):
    """The storage chosen is not needlessly exact: most of the bound is used (fails if the search
    stopped at the most exact storage everywhere)."""
    data, report = compress_asset(io.load(str(mocap_glb)), 0.01, 3.0)
    assert report.max_error > 0.5 * 0.01


@pytest.mark.parametrize("args, message", [
    (["--error", "0"], "expected a finite length > 0"),
    (["--error", "-1"], "expected a finite length > 0"),
    (["--error", "nan"], "expected a finite length > 0"),
    (["--error", "abc"], "is not a valid float"),
    (["--error", "0.01", "--shell", "0"], "expected a finite length > 0"),
])
def test_usage_errors(run_cli, tmp_path, args, message):
    out = tmp_path / "o.glb"
    result = run_cli(["compress", str(SAMPLES / "rig.glb"), "-o", str(out), *args])
    assert result.status == 2 and message in result.stderr and not out.exists()
    assert sum(line.startswith("Error:") for line in result.stderr_lines) == 1


def test_bvh_without_shell_is_a_usage_error(run_cli, tmp_path):
    out = tmp_path / "o.glb"
    result = run_cli(["compress", str(SAMPLES / "walk.bvh"), "-o", str(out), "--error", "0.01"])
    assert result.status == 2 and "--shell" in result.stderr and not out.exists()
    assert result.stderr_lines[0].startswith("Error:")


def test_csv_without_shell_and_no_animation_are_input_errors(run_cli, tmp_path):
    out = tmp_path / "o.glb"
    result = run_cli(["compress", str(SAMPLES / "walk_cycle.csv"), "-o", str(out), "--error", "0.01"])
    assert result.status == 1 and "--shell" in result.stderr and not out.exists()
    still = tmp_path / "still.gltf"
    still.write_text(json.dumps({"asset": {"version": "2.0"}, "nodes": [{"name": "a"}], "scenes": [{"nodes": [0]}]}))
    result = run_cli(["compress", str(still), "-o", str(out), "--error", "0.01"])
    assert result.status == 1 and "no animation" in result.stderr and not out.exists()


def test_report_and_stderr_line(run_cli, tmp_path):
    out, report = tmp_path / "rig.glb", tmp_path / "report.json"
    result = run_cli(["compress", str(SAMPLES / "rig.glb"), "-o", str(out), "--error", "0.0001",
                      "--report", str(report)])
    assert result.status == 0, result.stderr
    line = result.stderr_lines[-1]
    assert line.startswith("animation ") and "x of raw); world error max" in line and "(bound 0.0001 at shell 0.03)" in line
    document = json.loads(report.read_text())
    assert document["command"] == "compress" and set(document) >= {"quatanim", "command", "summary", "files"}
    record = document["files"][0]
    for key in ("bytes_in", "bytes_out", "raw_bytes", "ratio_raw", "error_bound", "shell", "max_error", "p99_error",
                "seconds", "nodes"):
        assert key in record, key
    assert record["max_error"] <= 0.0001 and record["p99_error"] <= record["max_error"]
    assert record["ratio_raw"] == pytest.approx(record["raw_bytes"] / record["bytes_out"], rel=1e-3)
    assert check_bound(SAMPLES / "rig.glb", out, 0.0001, 0.03) <= 0.0001


def test_no_meshopt_writes_quantisation_only_and_keeps_the_bound(tmp_path, mocap_glb):
    data, report = compress_asset(io.load(str(mocap_glb)), 0.01, 3.0, use_meshopt=False)
    out = tmp_path / "plain.glb"
    out.write_bytes(data)
    document = io.load(str(out)).source.json
    assert "EXT_meshopt_compression" not in document.get("extensionsUsed", [])
    assert check_bound(mocap_glb, out, 0.01, 3.0) <= 0.01
    require_validator()
    assert validate(str(out))[0].num_errors == 0


def test_samples_and_corpus_stay_valid_and_within_the_bound(tmp_path):
    require_validator()
    outputs = []
    for name in ("rig.glb", "multi_animation.glb", "interpolations.gltf", "sparse.glb"):
        out = tmp_path / (Path(name).stem + ".glb")
        data, report = compress_asset(io.load(str(SAMPLES / name)), 0.0001)
        out.write_bytes(data)
        assert report.max_error <= 0.0001
        outputs.append(str(out))
    assert all(r.num_errors == 0 for r in validate(*outputs))


def test_the_output_reads_and_resamples_without_warnings(mocap_glb, tmp_path, run_cli):
    """Quantised rotations (QUATERNION, EXPONENTIAL) are as unit as their storage allows: no spurious warning."""
    out = tmp_path / "small.glb"
    assert run_cli(["compress", str(mocap_glb), "-o", str(out), "--error", "0.01", "--shell", "3", "-q"]).status == 0
    result = run_cli(["resample", str(out), "--fps", "30", "-o", str(tmp_path / "again.glb")])
    assert result.status == 0 and result.stderr == ""
    document = io.load(str(out)).source.json
    filters = {view.get("extensions", {}).get("EXT_meshopt_compression", {}).get("filter") for view in
               document["bufferViews"]}
    assert "EXPONENTIAL" in filters or "QUATERNION" in filters


def test_compress_file_writes_what_the_command_writes(tmp_path, run_cli):
    import quatanim
    from quatanim.errors import UsageError

    by_cli, by_api = tmp_path / "cli.glb", tmp_path / "api.glb"
    report_path = tmp_path / "r.json"
    assert run_cli(["compress", str(SAMPLES / "rig.glb"), "-o", str(by_cli), "--error", "0.0001", "--report",
                    str(report_path), "-q"]).status == 0
    report = quatanim.compress_file(str(SAMPLES / "rig.glb"), str(by_api), error=0.0001)
    assert by_api.read_bytes() == by_cli.read_bytes()
    record = json.loads(report_path.read_text())["files"][0]
    assert {k: v for k, v in report.to_dict().items()} == {k: record[k] for k in report.to_dict()}
    for bad in (0, -1.0, float("nan")):
        with pytest.raises(UsageError):
            quatanim.compress_file(str(SAMPLES / "rig.glb"), str(tmp_path / "x.glb"), error=bad)
    with pytest.raises(UsageError, match="--shell"):
        quatanim.compress_file(str(SAMPLES / "walk.bvh"), str(tmp_path / "x.glb"), error=0.01)
    assert not (tmp_path / "x.glb").exists()


def test_a_batch_prints_one_line_per_file_and_its_report_has_the_records(tmp_path, run_cli):
    folder = tmp_path / "in"
    folder.mkdir()
    for name in ("rig.glb", "multi_animation.glb"):
        (folder / name).write_bytes((SAMPLES / name).read_bytes())
    report = tmp_path / "r.json"
    result = run_cli(["compress", str(folder), "--out-dir", str(tmp_path / "out"), "--error", "0.0001",
                      "--report", str(report)])
    assert result.status == 0, result.stderr
    lines = [line for line in result.stderr_lines if "world error max" in line]
    assert len(lines) == 2 and all("x of raw)" in line for line in lines)
    records = json.loads(report.read_text())["files"]
    assert {Path(r["input"]).name for r in records} == {"rig.glb", "multi_animation.glb"}
    assert all(r["max_error"] <= 0.0001 and r["bytes_out"] > 0 for r in records)
    quiet = run_cli(["compress", str(folder), "--out-dir", str(tmp_path / "out"), "--error", "0.0001", "--force", "-q"])
    assert quiet.status == 0 and quiet.stderr == ""


def animated_triangle_like(folder: Path) -> Path:
    """The Khronos AnimatedTriangle's animation, from its JSON's values: one node, 5 LINEAR float32 rotation
    keys at 0, .25, .5, .75, 1 s (a quarter turn at a time about z, stored as 0.707: norm 0.99985), 100 bytes."""
    import base64
    import struct

    times = [0.0, 0.25, 0.5, 0.75, 1.0]
    half = 0.707
    rotations = [[0, 0, 0, 1], [0, 0, half, half], [0, 0, 1, 0], [0, 0, half, -half], [0, 0, 0, 1]]
    data = struct.pack("<25f", *times, *[v for row in rotations for v in row])
    document = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"rotation": [0.0, 0.0, 0.0, 1.0]}],
        "animations": [{"samplers": [{"input": 0, "interpolation": "LINEAR", "output": 1}],
                        "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}]}],
        "buffers": [{"uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode(),
                     "byteLength": len(data)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(data)}],
        "accessors": [{"bufferView": 0, "byteOffset": 0, "componentType": 5126, "count": 5, "type": "SCALAR",
                       "min": [0.0], "max": [1.0]},
                      {"bufferView": 0, "byteOffset": 20, "componentType": 5126, "count": 5, "type": "VEC4"}]}
    path = folder / "triangle.gltf"
    path.write_text(json.dumps(document))
    return path


@pytest.mark.parametrize("source", ["built", "khronos"])
@pytest.mark.parametrize("use_meshopt", [True, False])
def test_a_tiny_animation_is_never_written_larger(tmp_path, source, use_meshopt):
    """AnimatedTriangle: 100 bytes of animation in; compress wrote 103 (meshopt's headers outweigh 5 keys)."""
    import warnings

    import world_player

    if source == "built":
        path = animated_triangle_like(tmp_path)
    else:
        from khronos_assets import khronos

        path = khronos("AnimatedTriangle")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its keys are 0.99985 long: the reader says so
        data, report = compress_asset(io.load(str(path)), 0.0001, use_meshopt=use_meshopt)
    out = tmp_path / "out.glb"
    out.write_bytes(data)
    assert report.bytes_in == 100 and report.bytes_out <= report.bytes_in
    a, b = world_player.load_player(path), world_player.load_player(out)
    errors = world_player.shell_error(a, b, world_player.dense_times(a.key_times(0)), 0.03)
    assert world_player.max_error(errors)[1] <= 0.0001
