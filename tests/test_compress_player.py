"""quatanim compress against the independent player (tests/world_player.py: written from the glTF spec,
meshoptimizer's own decoder for the compressed views): the bound holds at and between keys on every clip,
and diff --shell agrees with the player.

The CMU clips (tests/mocap/README.md) are used when present (QUATANIM_MOCAP_DIR or shared/mocap);
the capture-like generated clip always runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from quatanim import io
from quatanim.compress import compress_asset
from quatanim.diff import diff_assets

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mocap_sample  # noqa: E402
import world_player  # noqa: E402

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def base_of(bvh: Path, folder: Path, run_cli) -> Path:
    base = folder / (bvh.name.split(".")[0] + "_base.glb")
    assert run_cli(["resample", str(bvh), "--fps", "30", "-o", str(base), "-q"]).status == 0
    return base


def check_with_player(base: Path, out: Path, error: float, shell: float, reported: float) -> float:
    a, b = world_player.load_player(base), world_player.load_player(out)
    times = world_player.dense_times(a.key_times(0), inner=3)
    errors = world_player.shell_error(a, b, times, shell)
    worst = world_player.max_error(errors)[1]
    assert worst <= error, f"{out.name}: the player sees {worst:.6g} > bound {error:g}"
    assert worst <= reported * (1 + 1e-5) + 1e-12, "the command reported less than a viewer sees"
    return worst


def every_animation_within(source: Path, out: Path, error: float, shell: float) -> bool:
    """True when the player sees every animation of ``out`` within ``error`` of ``source``'s, at and between keys."""
    a, b = world_player.load_player(source), world_player.load_player(out)
    for animation in range(len(a.animations)):
        times = world_player.dense_times(a.key_times(animation), inner=3)
        errors = world_player.shell_error(a, b, times, shell, animation, animation)
        assert world_player.max_error(errors)[1] <= error, (out.name, animation)
    return True


def test_bound_holds_for_the_independent_player(tmp_path, run_cli):
    bvh = tmp_path / "generated.bvh"
    bvh.write_text(mocap_sample.mocap_bvh(frames=120))
    error, shell = 0.01, 3.0  # centimetres
    base = base_of(bvh, tmp_path, run_cli)
    data, report = compress_asset(io.load(str(base)), error, shell)
    out = tmp_path / "out.glb"
    out.write_bytes(data)
    check_with_player(base, out, error, shell, report.max_error)
    assert report.bytes_out < report.bytes_in


#: three.js plays in float32: its world positions are a few 1e-8 m off quatanim's float64 three player (metres).
THREE_FLOAT32 = 2e-7


@pytest.mark.skipif(mocap_sample.mocap_dir() is None, reason=mocap_sample.MOCAP_HOW)
def test_every_cmu_clip_keeps_the_bound_in_both_players_and_the_report_is_never_below_either(tmp_path, run_cli):
    """All 24 CMU clips in one batch (resample, then compress DIR --out-dir): each output, against its base,
    within the bound as the tests' own player (glTF spec, meshoptimizer's decoder) and as three.js r187 itself
    play it (tests/three_node.py), at and between keys; --report's max_error at least what either sees."""
    import json

    import three_node

    bvh, base, out = tmp_path / "bvh", tmp_path / "base", tmp_path / "out"
    bvh.mkdir()
    names = mocap_sample.cmu_clip_names()
    for name in names:
        mocap_sample.write_cmu_clip(name, bvh)
    error, shell = mocap_sample.CMU_CLIP_ERROR, mocap_sample.CMU_CLIP_SHELL
    assert run_cli(["resample", str(bvh), "--fps", "30", "--out-dir", str(base), "--format", "glb", "-q"]).status == 0
    report_path = tmp_path / "report.json"
    result = run_cli(["compress", str(base), "--out-dir", str(out), "--error", str(error), "--shell", str(shell),
                      "--report", str(report_path), "-q"])
    assert result.status == 0, result.stderr
    records = {Path(r["input"]).stem: r for r in json.loads(report_path.read_text())["files"]}
    requests, checks = [], []
    for name in names:
        a, b = world_player.load_player(base / f"{name}.glb"), world_player.load_player(out / f"{name}.glb")
        times = world_player.dense_times(a.key_times(0), inner=3)
        worst = world_player.max_error(world_player.shell_error(a, b, times, shell))[1]
        record = records[name]
        assert worst <= error, (name, worst)
        assert worst <= record["max_error"] * (1 + 1e-5) + 1e-12, name
        assert record["bytes_out"] < record["bytes_in"] and set(record["players"]) == {"normalised", "three"}
        requests += [(str(base / f"{name}.glb"), 0, times), (str(out / f"{name}.glb"), 0, times)]
        checks.append((name, three_node.node_names(base / f"{name}.glb"), three_node.node_names(out / f"{name}.glb")))
    played = three_node.play_many(requests)
    for k, (name, names_a, names_b) in enumerate(checks):
        by_a = {names_a[i]: m for i, m in played[2 * k].items()}
        by_b = {names_b[i]: m for i, m in played[2 * k + 1].items()}
        shared = [n for n in by_a if n in by_b]
        worst = max(float(world_player.shell_distance(by_a[n], by_b[n], shell).max()) for n in shared)
        assert worst <= error + THREE_FLOAT32, (name, worst)
        assert worst <= records[name]["max_error"] * (1 + 1e-5) + THREE_FLOAT32, name


def test_no_meshopt_and_samples_for_the_independent_player(tmp_path):
    for name, kwargs in (("rig.glb", {}), ("rig.glb", {"use_meshopt": False}), ("multi_animation.glb", {})):
        data, report = compress_asset(io.load(str(SAMPLES / name)), 0.0001, **kwargs)
        out = tmp_path / f"out_{len(kwargs)}.glb"
        out.write_bytes(data)
        assert every_animation_within(SAMPLES / name, out, 0.0001, 0.03)


def test_diff_shell_agrees_with_the_player(tmp_path, run_cli):
    bvh = tmp_path / "g.bvh"
    bvh.write_text(mocap_sample.mocap_bvh(frames=90))
    base = base_of(bvh, tmp_path, run_cli)
    out = tmp_path / "coarse.glb"
    # a coarse bound, so that the differences are far above rounding
    data, _ = compress_asset(io.load(str(base)), 0.5, 3.0)
    out.write_bytes(data)
    # the spec player's errors (diff's default, both, is the max with three.js's: tests/test_three_player.py)
    report = diff_assets(io.load(str(base)), io.load(str(out)), shell=3.0, player="normalised")
    a, b = world_player.load_player(base), world_player.load_player(out)
    assert diff_assets(io.load(str(base)), io.load(str(out)), shell=3.0).world_max >= report.world_max
    for entry in report.world:
        errors = world_player.shell_error(a, b, entry.times, 3.0)
        assert entry.node in errors
        assert np.allclose(entry.errors, errors[entry.node], rtol=1e-3, atol=1e-8), entry.node  # between keys the two players round differently (seen: 1e-4 relative)
    assert report.world_max > 0.1


CORPUS = Path(__file__).resolve().parent / "corpus"


@pytest.mark.parametrize("name", ["rig_plain.glb", "rig_c.glb", "rig_cc.glb", "rig_khr.glb", "pointer.gltf",
                                  "sparse_quantized.glb"])
def test_corpus_files_skinned_and_gltfpack_made_keep_the_bound_and_stay_valid(tmp_path, name):
    """Skinned rigs (as written and as gltfpack compressed them, EXT and KHR), pointer and sparse accessors."""
    from gltf_validator import require_validator, validate

    data, report = compress_asset(io.load(str(CORPUS / name)), 0.0001)
    out = tmp_path / "out.glb"
    out.write_bytes(data)
    assert every_animation_within(CORPUS / name, out, 0.0001, 0.03)
    require_validator()
    assert validate(str(out))[0].num_errors == 0
