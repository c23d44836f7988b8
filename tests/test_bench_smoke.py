"""Smoke test for ``make bench`` (tests/bench/): tiny workloads, the agreement code paths, the report.

Never asserts a timing: it checks that the workload builders do what the
benchmark says they do, that the peers and the agreement checks run and agree
where they must, and that the script runs end to end at tiny sizes.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parent / "bench"))

import bench_workloads as wl  # noqa: E402

#: slerp implementations must agree to this (radians), as the benchmark requires of quatanim.
SLERP_AGREEMENT = 1e-12
#: two evaluations of the same (classic Shoemake, short-way) squad must agree to this (radians).
SQUAD_AGREEMENT = 1e-10


def _sample_tracks():
    import quatanim

    return quatanim.sample_tracks


@pytest.fixture(scope="module", params=["W1", "W2", "W3"])
def workload(request):
    return wl.build(request.param, "tiny")


def test_builders_are_deterministic(workload):
    again = wl.build(workload.name, "tiny")
    for a, b in zip(workload.key_quats + workload.key_times, again.key_quats + again.key_times):
        np.testing.assert_array_equal(a, b)


def test_workload_keys_are_what_the_benchmark_says(workload):
    duration, fps = workload.meta["duration"], workload.meta["fps"]
    flipped = 0
    for times, quats in zip(workload.key_times, workload.key_quats):
        assert times[0] == 0.0 and times[-1] == duration
        assert np.all(np.diff(times) > 0)
        spacing = np.diff(times)
        assert spacing.max() / spacing.min() > 1.5 or times.size <= 4  # irregular
        np.testing.assert_allclose(np.linalg.norm(quats, axis=-1), 1.0, atol=1e-14)
        step = wl.rotation_angle(quats[:-1], quats[1:])
        assert step.max() <= wl.MAX_STEP + 1e-12
        flipped += int(np.sum(np.sum(quats[:-1] * quats[1:], axis=-1) < 0))
    assert flipped > 0
    np.testing.assert_array_equal(workload.frames, np.arange(round(duration * fps) + 1) / fps)


def test_full_sizes_match_the_issue():
    sizes = wl.SIZES["full"]
    assert wl.grid(0.0, sizes["W1"][2], sizes["W1"][3]).size == 1_000_001
    assert sizes["W1"][:2] == (1, 10_000) and sizes["W2"][:2] == (100, 1_000) and sizes["W3"][:2] == (10_000, 4)
    assert wl.grid(0.0, 40.0, 60.0).size == 2401 and wl.grid(0.0, 2.0, 30.0).size == 61


def test_grid_appends_an_off_grid_end():
    times = wl.grid(0.0, 1.05, 10.0)
    assert times[-1] == 1.05 and times[-2] == 1.0 and times.size == 12


def test_rotation_angle_matches_scipy_and_ignores_sign():
    rng = np.random.default_rng(7)
    p, q = rng.normal(size=(2, 50, 4))
    p /= np.linalg.norm(p, axis=-1, keepdims=True)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    expected = (Rotation.from_quat(p[:, [1, 2, 3, 0]]).inv() * Rotation.from_quat(q[:, [1, 2, 3, 0]])).magnitude()
    np.testing.assert_allclose(wl.rotation_angle(p, q), expected, atol=1e-12)
    np.testing.assert_allclose(wl.rotation_angle(p, -q), expected, atol=1e-12)
    tiny = np.array([np.cos(5e-14), np.sin(5e-14), 0.0, 0.0])
    np.testing.assert_allclose(wl.rotation_angle(np.array([1.0, 0, 0, 0]), tiny), 1e-13, rtol=1e-6)


def test_peers_slerp_agree(workload):
    import quaternion  # noqa: F401  (a dev dependency: a missing install must fail, not skip)
    scipy_result = wl.to_wxyz("scipy", wl.scipy_slerp(workload))
    nq_result = wl.to_wxyz("nq", wl.nq_slerp(workload))
    assert scipy_result.shape == (workload.frames.size, workload.tracks, 4)
    assert wl.max_angle(scipy_result, nq_result) < SLERP_AGREEMENT


def test_numpy_quaternion_squad_is_shoemake_squad_on_even_keys(workload):
    """The premise of the squad agreement check: numpy-quaternion = Shoemake squad, short-way slerps, s_0 = a_0."""
    import quaternion  # noqa: F401  (a dev dependency: a missing install must fail, not skip)
    even = workload.evenly_spaced()
    theirs = wl.to_wxyz("nq", wl.nq_squad(even))
    assert wl.max_angle(wl.shoemake_squad(even), theirs) < SQUAD_AGREEMENT
    report = wl.squad_segment_report(even, theirs, theirs)
    assert report["segments"] == sum(t.size - 1 for t in even.key_times)
    assert report["max_angle_all"] == 0.0


def test_slerp_path_literal_and_short():
    p = np.array([1.0, 0.0, 0.0, 0.0])
    q = np.array([-np.cos(0.3), np.sin(0.3), 0.0, 0.0])  # dot < 0
    half = wl.slerp_path(p, q, np.array(0.5))
    short = wl.slerp_path(p, q, np.array(0.5), shortest=True)
    np.testing.assert_allclose(np.linalg.norm(half), 1.0)
    # short way: half of the rotation between p and -q (angle 0.6 rad), i.e. 0.3 rad from p
    np.testing.assert_allclose(wl.rotation_angle(p, short), 0.3, atol=1e-12)
    # literal way: half of the 4D arc of pi - 0.3, a rotation of pi - 0.3
    np.testing.assert_allclose(wl.rotation_angle(p, half), np.pi - 0.3, atol=1e-12)


def test_memory_floor_has_the_output_shape(workload):
    out = wl.memory_floor(workload)
    assert out.shape == (workload.frames.size, workload.tracks, 4) and out.nbytes == workload.output_bytes


def test_quatanim_slerp_agrees_with_scipy(workload):
    _sample_tracks()
    ours = wl.quatanim_sample(workload, "slerp")
    assert ours.shape == (workload.frames.size, workload.tracks, 4)
    assert wl.max_angle(ours, wl.to_wxyz("scipy", wl.scipy_slerp(workload))) < SLERP_AGREEMENT


def test_quatanim_squad_agreement_path_runs(workload):
    _sample_tracks()
    import quaternion  # noqa: F401  (a dev dependency: a missing install must fail, not skip)
    even = workload.evenly_spaced()
    ours = wl.quatanim_sample(even, "squad")
    report = wl.squad_segment_report(even, ours, wl.to_wxyz("nq", wl.nq_squad(even)))
    assert report["max_angle_unambiguous"] < SQUAD_AGREEMENT


def test_bench_script_runs_end_to_end_at_tiny_sizes(tmp_path):
    import quaternion  # noqa: F401  (a dev dependency: a missing install must fail, not skip)
    import bench

    out = tmp_path / "bench.json"
    status = bench.main(["--size", "tiny", "--runs", "1", "--warmup", "0", "--json", str(out), "--skip-batch"])
    document = json.loads(out.read_text())
    assert status == 0, [c for c in document["agreement"] if c["ok"] is False]
    assert {row["workload"] for row in document["rows"]} == {"W1", "W2", "W3"}
    import bench_compress
    import bench_e2e

    # 12 + reduce vs glTF-Transform (bench_reduce.py) + the end-to-end rows + compress (bench_compress.py)
    # + the skinned characters (bench_skin.py: ratio at gltfpack's vertex error, every output within it)
    compress = document["compress"]
    assert len(document["targets"]) == 13 + len(bench_e2e.TARGETS) + len(compress["targets"]) + 2 == 22 + len(
        bench_e2e.TARGETS)
    skin = document["skin"]
    assert skin["files"] or skin["notes"]
    for record in skin["files"]:  # measured at gltfpack's own error, quatanim within it
        assert "note" in record or record["quatanim_error"] <= record["gltfpack_error"]
    for tool in ("gltfpack", "gltf-transform"):      # the peers were measured by the independent player
        rig = compress["tools"][tool]["rig"]
        assert rig["files"] == 1 and rig["total_ratio"] > 1 and 0 <= rig["worst_error"] < bench_compress.ERROR_M
    assert "quatanim" in compress["tools"]
    for check in document["e2e"]["checks"]:  # the three-way playback check ran on quatanim's output
        assert check["quatanim"]["max_error_deg"] < 1e-3, check
    assert any(t["what"].startswith("`quatanim reduce") for t in document["targets"])
    assert document["reduce"] and (document["reduce"].get("quatanim_keys") or document["reduce"].get("note"))
    assert all(t["status"] in ("PASS", "FAIL", "n/a") for t in document["targets"])
    plot = document["plot"]  # bench_plot.py: both overview pictures drawn and measured
    assert plot["nodes"] == 6 and plot["overview_png_bytes"] > 0 and plot["diff_png_bytes"] > 0
    assert plot["overview_peak_bytes"] > 0 and plot["diff_s"] > 0
    for row in document["rows"]:
        assert row["median_s"] is not None or row["note"]


def test_compress_bench_counts_the_stored_animation_views_once(tmp_path):
    """bench_compress.animation_bytes: the views of the samplers' accessors (sparse ones included), each
    once; a meshopt-compressed view counts its compressed byteLength; mesh views do not count."""
    import bench_compress

    meshopt = {"EXT_meshopt_compression": {"buffer": 0, "byteOffset": 0, "byteLength": 37, "byteStride": 8,
                                           "count": 10, "mode": "ATTRIBUTES"}}
    document = {
        "asset": {"version": "2.0"}, "buffers": [{"byteLength": 1000}],
        "bufferViews": [{"buffer": 0, "byteLength": 400},                       # mesh: not counted
                        {"buffer": 0, "byteLength": 40},                        # times, shared by two samplers
                        {"buffer": 0, "byteLength": 80, "extensions": meshopt},  # meshopt: 37 stored
                        {"buffer": 0, "byteLength": 6}, {"buffer": 0, "byteLength": 24}],  # sparse indices, values
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 10, "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5126, "count": 10, "type": "SCALAR"},
                      {"bufferView": 2, "componentType": 5122, "count": 10, "type": "VEC4", "normalized": True},
                      {"componentType": 5126, "count": 10, "type": "VEC3",
                       "sparse": {"count": 2, "indices": {"bufferView": 3, "componentType": 5123},
                                  "values": {"bufferView": 4}}}],
        "nodes": [{"name": "a"}, {"name": "b"}],
        "animations": [{"samplers": [{"input": 1, "output": 2}, {"input": 1, "output": 3}],
                        "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}},
                                     {"sampler": 1, "target": {"node": 1, "path": "translation"}}]}]}
    path = tmp_path / "a.gltf"
    path.write_text(json.dumps(document))
    assert bench_compress.animation_bytes(path) == 40 + 37 + 6 + 24


def test_compress_bench_raw_bytes_are_40_per_animated_node_per_frame(tmp_path):
    import bench_compress
    import world_player

    player = world_player.Player("x", ["a", "b", "c"], np.array([-1, 0, 0]), np.zeros((3, 3)),
                                 np.tile([0.0, 0, 0, 1], (3, 1)), np.ones((3, 3)), {}, [[
                                     world_player.Channel(0, "rotation", np.arange(5.0), np.tile([0.0, 0, 0, 1], (5, 1))),
                                     world_player.Channel(0, "translation", np.arange(5.0), np.zeros((5, 3))),
                                     world_player.Channel(2, "scale", np.arange(5.0), np.ones((5, 3)))]], ["x"])
    assert bench_compress.raw_bytes(player) == 40 * 2 * 5
