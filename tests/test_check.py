"""Tests for quatanim.check and ``quatanim check`` (and the shared ANGLE option type)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import types
import warnings

import click
import numpy as np
import pytest
from click.testing import CliRunner

from quatanim import check as check_module
from quatanim.check import (
    CUBIC_TOLERANCE,
    DEFAULTS,
    GIMBAL_MARGIN,
    SEVERITIES,
    UNIT_TOLERANCE,
    Finding,
    check_asset,
    check_file,
    failed,
    hermite_norms,
)
from quatanim.cli.options import ANGLE, POSITIVE_ANGLE, parse_angle
from quatanim.errors import InputError, RenormalizedWarning
from quatanim.track import Asset, Clip, Track


def about_z(degrees):
    """Unit quaternions (w, x, y, z) of rotations about +z, written out by hand."""
    half = np.radians(np.asarray(degrees, dtype=float)) / 2
    return np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=-1)


def asset_of(*tracks, fmt="csv", source=None):
    return Asset([Clip("take", list(tracks))], "take." + fmt, fmt, source)


def rotation(values, times=None, **fields):
    values = np.asarray(values, dtype=float)
    times = np.arange(len(values), dtype=float) / 10 if times is None else times
    fields.setdefault("where", "take.csv")
    return Track("hip", "rotation", times, values, **fields)


def codes(findings):
    return [f.code for f in findings]


# --------------------------------------------------------------------------- clean data


def test_smooth_unit_keys_are_clean():
    assert check_asset(asset_of(rotation(about_z(np.linspace(0, 170, 18))))) == []


def test_translation_tracks_are_not_checked():
    track = Track("hip", "translation", [0, 1], [[0, 0, 0], [5, 5, 5]])
    assert check_asset(asset_of(track)) == []


# --------------------------------------------------------------------------- unit length


def test_non_unit_uses_the_khronos_tolerance_on_the_norm():
    keys = about_z([0, 10, 20, 30])
    keys[1] *= 1 + UNIT_TOLERANCE * 1.01  # just beyond
    keys[2] *= 1 - UNIT_TOLERANCE * 0.99  # just within
    keys[3] *= 0.5
    (finding,) = check_asset(asset_of(rotation(keys)))
    assert UNIT_TOLERANCE == 0.00769  # glTF-Validator unitLengthThresholdVec4, compared on |q|
    assert finding.code == "NON_UNIT" and finding.severity == "error"
    assert finding.keys == (1, 3)
    assert finding.location == "take.csv key 1 (t=0.1 s)"
    assert "2 of 4 keys are not unit length" in finding.message
    assert "largest | |q| - 1 | = 0.5 at key 3" in finding.message


def test_non_unit_from_the_raw_norms_a_reader_kept():
    # A reader that normalised keys on reading can keep the file's norms in meta["norms"].
    track = rotation(about_z([0, 10, 20]), meta={"norms": np.array([1.0, 1.02, 1.0])})
    (finding,) = check_asset(asset_of(track))
    assert finding.code == "NON_UNIT" and finding.keys == (1,)


# --------------------------------------------------------------------------- steps and flips


def test_half_turn_is_a_large_step_by_default():
    keys = about_z([0, 90, 270])  # 90 -> 270 is a half turn: the direction is a coin toss
    findings = check_asset(asset_of(rotation(keys)))
    assert codes(findings) == ["LARGE_STEP"]
    (finding,) = findings
    assert finding.severity == "error" and finding.keys == (1,)
    assert "from key 1 at 0.1 s to the next key (largest 180°)" in finding.message


def test_half_turn_stored_in_float32_is_still_reported():
    keys = about_z([0, 180]).astype(np.float32).astype(np.float64)
    keys /= np.linalg.norm(keys, axis=-1, keepdims=True)
    assert codes(check_asset(asset_of(rotation(keys)))) == ["LARGE_STEP"]


def test_steps_below_the_limit_are_fine_and_the_limit_is_adjustable():
    track = rotation(about_z([0, 100, 170]))  # 100 and 70 degree steps
    assert check_asset(asset_of(track)) == []
    (finding,) = check_asset(asset_of(track), max_step=math.radians(90))
    assert finding.code == "LARGE_STEP" and finding.keys == (0,)
    assert "1 step of 90° or more" in finding.message


def test_stored_hemisphere_flip_is_a_warning_at_the_flipped_key():
    keys = about_z([0, 10, 20, 30])
    keys[2] *= -1  # same rotation, opposite sign: flips into and out of the other hemisphere
    (finding,) = check_asset(asset_of(rotation(keys)))
    assert finding.code == "HEMISPHERE_FLIP" and finding.severity == "warning"
    assert finding.keys == (2, 3)
    assert finding.location == "take.csv key 2 (t=0.2 s)"
    assert "dot product -0.996" in finding.message


def test_rows_meta_gives_file_and_line():
    keys = about_z([0, 10, 20])
    keys[1] *= -1
    track = rotation(keys, meta={"rows": np.array([5, 6, 9])}, where="take.bvh")
    (finding,) = check_asset(asset_of(track))
    assert finding.location == "take.bvh:6"


def test_max_step_must_be_positive():
    with pytest.raises(InputError, match="expected `max_step` to be a finite angle > 0"):
        check_asset(asset_of(rotation(about_z([0, 1]))), max_step=0.0)


# --------------------------------------------------------------------------- CUBICSPLINE


def constant_speed_cubic(degrees_per_second=90.0, keys=5):
    """Keys about z at constant angular speed, with the exact derivative as both tangents."""
    times = np.arange(keys, dtype=float)
    omega = np.radians(degrees_per_second)
    values = about_z(np.degrees(omega * times))
    # d/dt (cos(wt/2), 0, 0, sin(wt/2)) = w/2 (-sin(wt/2), 0, 0, cos(wt/2))
    derivative = omega / 2 * np.stack([-values[:, 3], 0 * times, 0 * times, values[:, 0]], axis=-1)
    return times, values, derivative


def test_hermite_norms_by_hand():
    # Zero tangents between the identity and a 180 degree turn about z: at s = 1/2 both
    # Hermite weights are 1/2, so p = ((1, 0, 0, 0) + (0, 0, 0, 1)) / 2, |p| = sqrt(2)/2.
    values = np.array([[1.0, 0, 0, 0], [0, 0, 0, 1.0]])
    norms = hermite_norms([0.0, 1.0], values, np.zeros((2, 4)), np.zeros((2, 4)), samples=4)
    np.testing.assert_allclose(norms[0, [0, 2]], [1.0, np.sqrt(0.5)], rtol=0, atol=1e-15)


def test_cubic_with_rotation_tangents_stays_on_the_sphere():
    times, values, derivative = constant_speed_cubic()
    track = rotation(values, times, interpolation="CUBICSPLINE", in_tangents=derivative, out_tangents=derivative)
    assert check_asset(asset_of(track)) == []


def test_cubic_with_unscaled_tangents_leaves_the_sphere():
    times, values, derivative = constant_speed_cubic()
    track = rotation(values, times, interpolation="CUBICSPLINE", in_tangents=derivative * 30,
                     out_tangents=derivative * 30)  # per-frame units at 30 fps
    (finding,) = check_asset(asset_of(track))
    assert finding.code == "CUBIC_OFF_SPHERE" and finding.severity == "error"
    assert finding.keys == (0, 1, 2, 3)
    assert f"expected at most {CUBIC_TOLERANCE:g}" in finding.message
    assert check_asset(asset_of(track), cubic_tolerance=1e6) == []


# --------------------------------------------------------------------------- gimbal lock


def test_euler_middle_angle_near_90_is_gimbal_lock():
    euler = np.array([[10.0, 45.0, 0.0], [10.0, 89.5, 0.0], [10.0, -90.0, 5.0], [0.0, 88.0, 0.0]])
    track = rotation(about_z([0, 1, 2, 3]), meta={"euler": euler, "euler_order": "ZXY", "euler_degrees": True})
    (finding,) = check_asset(asset_of(track))
    assert finding.code == "GIMBAL_LOCK" and finding.severity == "warning"
    assert finding.keys == (1, 2)
    assert GIMBAL_MARGIN == pytest.approx(math.radians(1))
    assert "middle angle 89.5° of order ZXY" in finding.message
    assert codes(check_asset(asset_of(track), gimbal_margin=math.radians(3))) == ["GIMBAL_LOCK"]
    assert check_asset(asset_of(track), gimbal_margin=math.radians(3))[0].keys == (1, 2, 3)


def test_proper_euler_sequences_lock_at_0_and_180():
    euler = np.array([[10.0, 0.5, 0.0], [10.0, 90.0, 0.0], [0.0, 179.6, 0.0]])
    track = rotation(about_z([0, 1, 2]), meta={"euler": euler, "euler_order": "ZXZ", "euler_degrees": True})
    assert check_asset(asset_of(track))[0].keys == (0, 2)


# --------------------------------------------------------------------------- glTF nodes


def gltf_source(nodes):
    """A stand-in for the reader's GltfSource: the glTF JSON (``None`` = property absent)."""
    return types.SimpleNamespace(json={"nodes": [{k: v for k, v in n.items() if v is not None} for n in nodes]})


def test_animated_node_with_matrix_and_non_unit_node_rotation():
    source = gltf_source([
        {"name": "root", "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], "rotation": None},
        {"name": "hip", "matrix": None, "rotation": [0, 0, 0, 0.9]},
        {"name": "still", "matrix": [2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1], "rotation": None},
    ])
    tracks = [
        Track("root", "rotation", [0, 1], about_z([0, 10]), where="animations[0].channels[0]", meta={"node": 0}),
        Track("hip", "translation", [0, 1], [[0, 0, 0], [1, 0, 0]], where="animations[0].channels[1]"),
    ]
    findings = check_asset(Asset([Clip("walk", tracks)], "walk.gltf", "gltf", source))
    assert [(f.location, f.code, f.severity) for f in findings] == [
        ("nodes[1].rotation", "NODE_ROTATION_NON_UNIT", "error"),
        ("nodes[0].matrix", "ANIMATED_NODE_MATRIX", "error"),
    ]  # node 2 has a matrix but is not animated: fine
    assert "animations[0].channels[0]" in findings[1].message


# --------------------------------------------------------------------------- findings, severity


def test_every_code_has_a_documented_severity():
    assert set(SEVERITIES.values()) == {"error", "warning"}
    for code in SEVERITIES:
        assert code in check_module.__doc__


def test_failed_and_strict():
    warning = Finding("a", "HEMISPHERE_FLIP", "m", "warning")
    error = Finding("a", "NON_UNIT", "m", "error")
    assert not failed([])
    assert not failed([warning])
    assert failed([warning], strict=True)
    assert failed([warning, error])
    assert json.loads(json.dumps(error.as_dict())) == {
        "location": "a", "code": "NON_UNIT", "severity": "error", "message": "m", "keys": []}


def test_progress_callable_sees_every_rotation_track():
    seen = []

    def progress(tracks):
        seen.append(len(tracks))
        return iter(tracks)

    tracks = [rotation(about_z([0, 1])), Track("hip", "translation", [0, 1], [[0, 0, 0]] * 2), rotation(about_z([0, 2]))]
    check_asset(asset_of(*tracks), progress=progress)
    assert seen == [2]


# --------------------------------------------------------------------------- check_file


def test_reader_warnings_become_findings(monkeypatch):
    def fake_load(path, fmt=None, **options):
        warnings.warn(f"{path}:7: 1 key with |q| off 1 renormalised; expected unit quaternions", RenormalizedWarning)
        return asset_of(rotation(about_z([0, 1])))

    monkeypatch.setattr("quatanim.io.load", fake_load)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing may escape as a real warning
        (finding,) = check_file("take.csv")
    assert (finding.location, finding.code, finding.severity) == ("take.csv:7", "RENORMALIZED", "warning")
    assert finding.message == "1 key with |q| off 1 renormalised; expected unit quaternions"


def test_times_not_increasing_becomes_a_finding(monkeypatch):
    def fake_load(path, fmt=None, **options):
        raise InputError("expected `times` to be strictly increasing, got 0.5 after 1.0 at key 3",
                         "animations[0].samplers[1].input")

    monkeypatch.setattr("quatanim.io.load", fake_load)
    (finding,) = check_file("walk.glb")
    assert finding.location == "animations[0].samplers[1].input"
    assert finding.code == "TIMES_NOT_INCREASING" and finding.severity == "error"
    assert "got 0.5 after 1.0 at key 3" in finding.message


def test_other_reader_errors_propagate(monkeypatch):
    def fake_load(path, fmt=None, **options):
        raise InputError("column 'w' is not a number ('abc'); expected a decimal number", "take.csv:3")

    monkeypatch.setattr("quatanim.io.load", fake_load)
    with pytest.raises(InputError, match="not a number"):
        check_file("take.csv")


# --------------------------------------------------------------------------- CLI

BVH = """\
HIERARCHY
ROOT Hips
{{
  OFFSET 0 0 0
  CHANNELS 3 Zrotation Xrotation Yrotation
}}
MOTION
Frames: {frames}
Frame Time: 0.1
{rows}
"""


def bvh_file(tmp_path, rows, name="take.bvh"):
    path = tmp_path / name
    path.write_text(BVH.format(frames=len(rows), rows="\n".join(" ".join(str(v) for v in r) for r in rows)))
    return str(path)


def run(*args):
    return subprocess.run([sys.executable, "-m", "quatanim", *args], capture_output=True, text=True, timeout=60)


def test_cli_clean_file_exits_0(tmp_path):
    path = bvh_file(tmp_path, [[0, 0, 0], [10, 0, 0], [20, 0, 0]])
    result = run("check", path)
    assert result.returncode == 0, result.stderr
    assert result.stdout == ""
    assert result.stderr == f"{path}: no problems found\n"
    assert run("check", "-q", path).stderr == ""


def test_cli_warning_exits_0_and_1_with_strict(tmp_path):
    path = bvh_file(tmp_path, [[0, 0, 0], [10, 89.9, 0], [20, 0, 0]])  # gimbal lock at frame 1, line 11
    result = run("check", path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"{path}:11: warning GIMBAL_LOCK: 'Hips' rotation: 1 frame near gimbal lock")
    assert result.stderr == f"{path}: 0 errors, 1 warning\n"
    strict = run("check", "--strict", path)
    assert strict.returncode == 1
    assert strict.stdout == result.stdout


def test_cli_errors_exit_1_with_locations(tmp_path):
    # Frames 1 -> 2: a half turn about z (0 -> 180 degrees).
    path = bvh_file(tmp_path, [[0, 0, 0], [0, 0, 0], [180, 0, 0]])
    result = run("check", path)
    assert result.returncode == 1
    assert result.stdout.startswith(f"{path}:11: error LARGE_STEP: 'Hips' rotation: 1 step of 180° or more")
    assert result.stderr == f"{path}: 1 error, 0 warnings\n"
    assert run("check", "--max-step", "181deg", path).returncode == 0  # geodesic steps never exceed 180°
    smaller = run("check", "--max-step", "0.5rad", bvh_file(tmp_path, [[0, 0, 0], [30, 0, 0]], "b.bvh"))
    assert smaller.returncode == 1 and "LARGE_STEP" in smaller.stdout
    assert run("check", "--max-step", "45", bvh_file(tmp_path, [[0, 0, 0], [30, 0, 0]], "c.bvh")).returncode == 0


def test_cli_json(tmp_path):
    path = bvh_file(tmp_path, [[0, 0, 0], [10, 89.9, 0], [190, 0, 0]])
    result = run("check", "--json", path)
    assert result.returncode == 1
    report = json.loads(result.stdout)
    assert report["file"] == path and report["ok"] is False and report["strict"] is False
    assert (report["errors"], report["warnings"]) == (1, 1)
    assert [(f["code"], f["severity"], f["keys"]) for f in report["findings"]] == [
        ("LARGE_STEP", "error", [1]), ("GIMBAL_LOCK", "warning", [1])]
    assert report["findings"][0]["location"] == f"{path}:11"
    assert result.stderr == ""


def test_cli_times_not_increasing_csv(tmp_path):
    path = tmp_path / "back.csv"
    path.write_text("time,w,x,y,z\n0,1,0,0,0\n1,1,0,0,0\n0.5,1,0,0,0\n")
    result = run("check", "--json", str(path))
    assert result.returncode == 1, result.stderr
    (finding,) = json.loads(result.stdout)["findings"]
    assert finding["code"] == "TIMES_NOT_INCREASING"
    assert finding["location"] == f"{path}:4"


def test_cli_usage_errors_exit_2(tmp_path):
    path = bvh_file(tmp_path, [[0, 0, 0]])
    for bad in ("fast", "0deg", "-5", "nan"):
        result = run("check", "--max-step", bad, path)
        assert result.returncode == 2, (bad, result.stderr)
        assert "--max-step" in result.stderr
    assert run("check").returncode == 2


def test_cli_unreadable_file_exits_1(tmp_path):
    path = tmp_path / "broken.bvh"
    path.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n")
    result = run("check", str(path))
    assert result.returncode == 1
    assert result.stderr.startswith(f"Error: {path}:5: '}}' is not a number; expected three OFFSET values")


def test_cli_default_is_the_library_default():
    from quatanim.cli.check import MAX_STEP_DEFAULT

    assert parse_angle(MAX_STEP_DEFAULT) == DEFAULTS["max_step"]


# --------------------------------------------------------------------------- ANGLE


@pytest.mark.parametrize("text, radians", [
    ("180deg", math.pi), ("180", math.pi), ("90°", math.pi / 2), (" 45 DEG ", math.pi / 4),
    ("3.14rad", 3.14), ("0.1deg", math.radians(0.1)), ("-30", -math.pi / 6), ("1e-3rad", 1e-3), (90, math.pi / 2),
])
def test_parse_angle(text, radians):
    assert parse_angle(text) == pytest.approx(radians, rel=1e-15)


@pytest.mark.parametrize("text", ["", "deg", "fast", "1.0 degs", "nan", "infdeg", "12rad5"])
def test_parse_angle_rejects(text):
    with pytest.raises(ValueError, match="expected"):
        parse_angle(text)


def test_angle_param_types():
    @click.command()
    @click.option("--tolerance", type=POSITIVE_ANGLE, default="0.1deg")
    @click.option("--offset", type=ANGLE, default=None)
    def command(tolerance, offset):
        click.echo(repr((tolerance, offset)))

    runner = CliRunner()
    assert runner.invoke(command, []).output.strip() == repr((math.radians(0.1), None))
    assert runner.invoke(command, ["--offset", "-90"]).output.strip() == repr((math.radians(0.1), -math.pi / 2))
    result = runner.invoke(command, ["--tolerance", "0"])
    assert result.exit_code == 2 and "expected an angle > 0, got '0'" in result.output
    result = runner.invoke(command, ["--offset", "abc"])
    assert result.exit_code == 2 and "expected an angle such as 180deg, 3.14rad or 90 (degrees), got 'abc'" in result.output


# --------------------------------------------------------------------------- real glTF files, and the validator


def minimal_gltf(path, rotations_xyzw, node=None, times=None):
    """A one-node glTF with one LINEAR rotation channel, buffers embedded (built by hand)."""
    import base64

    rotations = np.asarray(rotations_xyzw, dtype="<f4")
    times = np.arange(len(rotations), dtype="<f4") if times is None else np.asarray(times, dtype="<f4")
    blob = times.tobytes() + rotations.tobytes()
    document = {
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [dict({"name": "hip"}, **(node or {}))],
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": times.nbytes},
                        {"buffer": 0, "byteOffset": times.nbytes, "byteLength": rotations.nbytes}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(times), "type": "SCALAR",
             "min": [float(times.min())], "max": [float(times.max())]},
            {"bufferView": 1, "componentType": 5126, "count": len(rotations), "type": "VEC4"},
        ],
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}],
                        "samplers": [{"input": 0, "output": 1}]}],
    }
    path.write_text(json.dumps(document))
    return str(path)


def test_gltf_findings_agree_with_the_khronos_validator(tmp_path):
    from gltf_validator import ERROR, validate

    unit = [0.0, 0.0, 0.0, 1.0]
    files = {
        "clean": minimal_gltf(tmp_path / "clean.gltf", [unit, [0, 0, 0.1736482, 0.9848078]]),
        # |q| = 1.008 > 1 + 0.00769 on key 1: both must object; 1.007 is within for both.
        "long": minimal_gltf(tmp_path / "long.gltf", [unit, [0, 0, 0, 1.008]]),
        "within": minimal_gltf(tmp_path / "within.gltf", [unit, [0, 0, 0, 1.007]]),
        "matrix": minimal_gltf(tmp_path / "matrix.gltf", [unit, unit],
                               node={"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 2, 0, 0, 1]}),
        "node": minimal_gltf(tmp_path / "node.gltf", [unit, unit], node={"rotation": [0, 0, 0, 0.99]}),
    }
    ours = {name: [(f.code, f.severity) for f in check_file(path)] for name, path in files.items()}
    assert ours == {
        "clean": [],
        "long": [("NON_UNIT", "error")],
        "within": [],
        "matrix": [("ANIMATED_NODE_MATRIX", "error")],
        "node": [("NODE_ROTATION_NON_UNIT", "error")],
    }
    reports = dict(zip(files, validate(*files.values())))
    theirs = {name: report.codes(ERROR) for name, report in reports.items()}
    assert theirs == {
        "clean": [],
        "long": ["ACCESSOR_ANIMATION_SAMPLER_OUTPUT_NON_NORMALIZED_QUATERNION"],
        "within": [],
        "matrix": ["ANIMATION_CHANNEL_TARGET_NODE_MATRIX"],
        "node": ["ROTATION_NON_UNIT"],
    }
    (finding,) = check_file(files["long"])
    assert finding.location == "animations[0].channels[0] key 1 (t=1 s)"


def test_gltf_times_not_increasing(tmp_path):
    path = minimal_gltf(tmp_path / "back.gltf", [[0, 0, 0, 1.0]] * 3, times=[0.0, 1.0, 0.5])
    (finding,) = check_file(path)
    assert finding.code == "TIMES_NOT_INCREASING"
    assert finding.location.endswith("animations[0].samplers[0].input")


def test_stale_per_key_meta_of_another_key_count_is_ignored():
    # resample keeps each track's meta: BVH Euler angles and rows then no longer match the keys.
    meta = {"euler": np.array([[0.0, 90.0, 0.0]] * 5), "euler_order": "ZXY", "euler_degrees": True,
            "rows": np.arange(5), "norms": np.full(5, 2.0)}
    track = rotation(about_z([0, 10, 20]), meta=meta)
    assert check_asset(asset_of(track)) == []
