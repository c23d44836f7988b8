"""diff --shell: per-node world-space shell error, against a reference FK written in the test; the gate."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from quatanim import io
from quatanim.diff import diff_assets

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_compress import shell_sampled, worlds  # noqa: E402

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """rig.glb and a copy whose first rotation key of one joint is bent by 1 degree."""
    folder = tmp_path_factory.mktemp("shell")
    a = io.load(str(SAMPLES / "rig.glb"))
    from dataclasses import replace

    from quatanim.convert import from_axis_angle
    from quatanim.quat import multiply

    clip = a.clips[0]
    k = next(i for i, t in enumerate(clip.tracks) if t.path == "rotation" and t.times.size > 3)
    track = clip.tracks[k]
    values = track.values.copy()
    values[2] = multiply(values[2], from_axis_angle([1, 0, 0], 1.0, degrees=True))
    tracks = list(clip.tracks)
    tracks[k] = track.replace(values=values)
    bent = replace(a, clips=[replace(clip, tracks=tracks)] + a.clips[1:])
    io.save(bent, str(folder / "bent.glb"))
    return SAMPLES / "rig.glb", folder / "bent.glb", track.target, float(track.times[2])


def test_world_error_agrees_with_the_reference_fk(pair):
    a_path, b_path, joint, when = pair
    a, b = io.load(str(a_path)), io.load(str(b_path))
    report = diff_assets(a, b, shell=0.05)
    by_node = {w.node: w for w in report.world if w.animation == a.clips[0].name}
    times = next(iter(by_node.values())).times
    wa = worlds(a.source.json["nodes"], a.source.node_names, a.clips[0], times)
    wb = worlds(b.source.json["nodes"], b.source.node_names, b.clips[0], times)
    sampled = shell_sampled(wa, wb, 0.05)  # (T, nodes): a lower bound of the exact maximum
    for i, name in enumerate(a.source.node_names):
        if name not in by_node:
            continue
        exact = by_node[name].errors
        assert np.all(sampled[:, i] <= exact + 1e-12)
        assert np.allclose(sampled[:, i], exact, rtol=2e-2, atol=1e-12)
    worst = max(report.world, key=lambda w: w.max)
    assert worst.at == pytest.approx(when) and report.world_max == worst.max > 0
    assert by_node[joint].max > 0


def test_cli_json_keys_and_gate(run_cli, pair):
    a_path, b_path, joint, when = pair
    result = run_cli(["diff", str(a_path), str(b_path), "--shell", "0.05", "--json", "-q"])
    assert result.status == 0
    document = json.loads(result.stdout)
    assert {"channels", "world", "world_max"} <= set(document)
    entry = document["world"][0]
    assert set(entry) >= {"node", "max", "p99", "at", "unit"} and entry["unit"] == "file units"
    assert document["world_max"] == max(w["max"] for w in document["world"])
    over = run_cli(["diff", str(a_path), str(b_path), "--shell", "0.05", "--tolerance-distance",
                    str(document["world_max"] / 2), "-q"])
    assert over.status == 1
    under = run_cli(["diff", str(a_path), str(b_path), "--shell", "0.05", "--tolerance-distance",
                     str(document["world_max"] * 2), "--tolerance", "5deg"])
    assert under.status == 0, under.stderr


def test_shell_needs_a_hierarchy(run_cli):
    result = run_cli(["diff", str(SAMPLES / "walk_cycle.csv"), str(SAMPLES / "walk_cycle.csv"), "--shell", "1"])
    assert result.status == 1 and "hierarchy" in result.stderr


def test_bvh_against_its_gltf_includes_end_sites(run_cli, tmp_path):
    out = tmp_path / "walk.glb"
    assert run_cli(["resample", str(SAMPLES / "walk.bvh"), "--fps", "30", "-o", str(out)]).status == 0
    result = run_cli(["diff", str(SAMPLES / "walk.bvh"), str(out), "--shell", "3", "--json", "-q"])
    nodes = [w["node"] for w in json.loads(result.stdout)["world"]]
    assert "Head_end" in nodes and "Hips" in nodes


def test_shell_plot_draws_the_world_overview(run_cli, pair, tmp_path):
    pytest.importorskip("matplotlib")
    a_path, b_path, joint, when = pair
    out = tmp_path / "world.svg"
    result = run_cli(["diff", str(a_path), str(b_path), "--shell", "0.05", "--plot", str(out), "-q"])
    assert result.status == 0, result.stderr
    text = out.read_text()
    assert "shell error at 0.05" in text and joint in text  # SVG text stays text

    from quatanim.diff import diff_assets
    from quatanim.plot.overview import plot_world_diff

    assets = io.load(str(a_path)), io.load(str(b_path))
    report = diff_assets(*assets, shell=0.05)
    drawn = plot_world_diff(report, str(tmp_path / "world.png"), assets=assets)
    worst = max(report.world, key=lambda w: w.max)
    assert drawn.strips.names[int(np.argmax(drawn.strips.high.max(axis=1)))] == worst.node
