"""Tests of quatanim.inspect and ``quatanim inspect``: closed forms, scipy as an oracle, the CLI."""

from __future__ import annotations

import json
import os
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quatanim import inspect as library
from quatanim.errors import IgnoredDataWarning
from quatanim.io import gltf
from quatanim.track import Asset, Clip, Track

SAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "samples")


def z_rotations(degrees) -> np.ndarray:
    half = np.radians(np.asarray(degrees, dtype=float)) / 2
    return np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=1)


def test_steps_and_speed_closed_form():
    times = [0.0, 1.0, 1.5, 2.5]
    stats = library.rotation_statistics(times, z_rotations([0, 30, 100, 100]))
    assert stats["max_step_deg"] == pytest.approx(70.0, abs=1e-9)
    assert stats["max_step_key"] == 2
    assert stats["max_speed_deg_per_s"] == pytest.approx(140.0, abs=1e-9)  # 70 deg in 0.5 s
    assert stats["hemisphere_flips"] == 0 and stats["non_unit_keys"] == 0 and stats["zero_keys"] == 0


def test_flips_count_negative_dots_but_not_as_steps():
    keys = z_rotations([0, 30, 100, 100])
    keys[2] *= -1  # the same rotation stored as -q
    stats = library.rotation_statistics([0, 1, 1.5, 2.5], keys)
    assert stats["hemisphere_flips"] == 2
    assert stats["max_step_deg"] == pytest.approx(70.0, abs=1e-9)


def test_non_unit_and_zero_keys():
    keys = z_rotations([0, 30, 60, 90])
    keys[1] *= 1.01
    stats = library.rotation_statistics([0, 1, 2, 3], keys)
    assert stats["non_unit_keys"] == 1 and stats["max_norm_error"] == pytest.approx(0.01)
    assert library.rotation_statistics([0, 1, 2, 3], keys, unit_tolerance=0.02)["non_unit_keys"] == 0
    keys[2] = 0.0
    stats = library.rotation_statistics([0, 1, 2, 3], keys)
    assert stats["zero_keys"] == 1 and stats["non_unit_keys"] == 2
    assert stats["max_step_deg"] == pytest.approx(30.0, abs=1e-6)  # only the segment not touching the zero key
    single = library.rotation_statistics([0.0], keys[:1])
    assert single["max_step_deg"] is None and single["max_speed_deg_per_s"] is None


def test_against_scipy_on_random_keys():
    rng = np.random.default_rng(11)
    times = np.cumsum(rng.uniform(0.05, 0.5, size=50))
    keys = Rotation.random(50, random_state=rng)
    quats = keys.as_quat()[:, [3, 0, 1, 2]]  # scipy is scalar-last
    quats *= np.where(rng.random(50) < 0.3, -1.0, 1.0)[:, None]
    steps = np.degrees((keys[:-1].inv() * keys[1:]).magnitude())
    stats = library.rotation_statistics(times, quats)
    assert stats["max_step_deg"] == pytest.approx(steps.max(), abs=1e-9)
    assert stats["max_speed_deg_per_s"] == pytest.approx((steps / np.diff(times)).max(), rel=1e-12)
    assert stats["hemisphere_flips"] == int(np.sum(np.sum(quats[:-1] * quats[1:], axis=1) < 0))


def test_summarize_gltf_sample_is_plain_json():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        asset = gltf.read(os.path.join(SAMPLES, "rig.glb"))
    summary = library.summarize(asset)
    text = json.dumps(summary, allow_nan=False)  # no NaN, only JSON types
    assert json.loads(text) == summary
    assert summary["format"] == "glb"
    assert summary["document"]["nodes"] == 8 and summary["document"]["scenes"] == 2
    walk, idle = summary["animations"]
    assert (walk["name"], idle["name"]) == ("walk", "idle")
    assert [c["node"] for c in walk["channels"]][:3] == ["hips", "hips", "spine"]
    neck = next(c for c in walk["channels"] if c["node"] == "neck")
    assert neck["interpolation"] == "CUBICSPLINE" and neck["keys"] == 3
    assert neck["max_step_deg"] == pytest.approx(np.degrees(0.3), abs=1e-4)  # 0 -> 0.3 rad about y
    scale = next(c for c in walk["channels"] if c["path"] == "scale")
    assert "max_step_deg" not in scale


def test_summary_lists_untouched_channels(tmp_path):
    from test_io_gltf import minimal, save_glb

    document, blob = minimal()
    document["animations"][0]["channels"].append({"sampler": 0, "target": {"path": "rotation"}})
    path = save_glb(tmp_path, document, blob)
    with pytest.warns(IgnoredDataWarning):
        summary = library.summarize(gltf.read(path))
    assert summary["animations"][0]["untouched_channels"] == ["animations[0].channels[1]"]
    assert "animations[0].channels[1]: kept as is" in library.format_table(summary)


def test_table_is_compact_and_complete():
    track = Track("top", "rotation", [0.0, 0.5, 1.0], z_rotations([0, 90, 180]))
    vector = Track("top", "translation", [0.0, 1.0], [[0, 0, 0], [1, 0, 0]])
    summary = library.summarize(Asset([Clip("spin", [track, vector])], "top.csv", "csv"))
    table = library.format_table(summary)
    lines = table.splitlines()
    assert lines[0] == "top.csv (csv): 1 animation"
    assert "animation 0 'spin': 0.000-1.000 s, 2 channels" in table
    header = next(line for line in lines if line.strip().startswith("node"))
    row = next(line for line in lines if "rotation" in line)
    assert header.split()[:4] == ["node", "path", "interp", "keys"]
    assert row.split() == ["top", "rotation", "LINEAR", "3", "0.000", "1.000", "90.00", "180.0", "0", "0"]


def test_cli_json_and_table(run_cli):
    path = os.path.join(SAMPLES, "interpolations.gltf")
    result = run_cli(["inspect", path, "--json"])
    assert result.status == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary == json.loads(json.dumps(library.summarize(gltf.read(path))))
    assert [c["interpolation"] for c in summary["animations"][0]["channels"]] == ["STEP", "LINEAR", "CUBICSPLINE",
                                                                                   "CUBICSPLINE"]
    linear = summary["animations"][0]["channels"][1]
    assert linear["hemisphere_flips"] == 2 and linear["start"] == 0.25
    table = run_cli(["inspect", path])
    assert table.status == 0 and "CUBICSPLINE" in table.stdout.decode() and table.stderr == ""


def test_cli_csv_input(run_cli):
    result = run_cli(["inspect", os.path.join(SAMPLES, "walk_cycle.csv"), "--json"])
    assert result.status == 0, result.stderr
    assert json.loads(result.stdout)["format"] == "csv"


def test_cli_errors(tmp_path, run_cli):
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"glTF\x02\x00\x00\x00")
    result = run_cli(["inspect", str(bad)])
    assert result.status == 1 and result.stderr_lines == [f"Error: {bad}: truncated GLB: 8 bytes; expected at least "
                                                          "the 12-byte header"]
    result = run_cli(["inspect", os.path.join(SAMPLES, "rig.glb"), "--unit-tolerance", "-1"])
    assert result.status == 2


def test_cli_default_mirrors_the_library():
    from quatanim.cli import inspect as command

    assert command.UNIT_TOLERANCE == library.UNIT_TOLERANCE == library.DEFAULTS["unit_tolerance"]
