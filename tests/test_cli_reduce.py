"""``quatanim reduce`` end to end: CSV and glTF/GLB/BVH in, outputs reopened and checked independently.

Runs are in-process through the ``run_cli`` fixture (``quatanim.cli.main``), plus one
subprocess run. CSV outputs are reopened with the library and played with scipy's ``Slerp``
(or :class:`quatanim.curves.Squad` for ``--method squad``); glTF outputs are decoded and played
by ``tests/gltf_reference.py`` (the specification's formulas, independent of quatanim) and
checked by the Khronos validator.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import gltf_reference as ref
from gltf_validator import assert_valid, validate, warning_codes
from quatanim import io
from quatanim.curves import Squad
from quatanim.track import Asset, Clip, Track
from test_io_gltf import NON_ANIMATION_KEYS, _document, _mesh_data
from test_reduce import angle, play, random_walk, smooth_track

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
F32 = 2e-6  # float32 storage of times and values (radians / units)


def ok(result):
    assert result.status == 0, result.stderr
    assert result.exception is None, result.exception
    return result


def usage_error(result, text):
    assert result.status == 2, (result.status, result.stderr)
    assert text in result.stderr, result.stderr
    return result


def load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return io.load(str(path))


def dense_csv(tmp_path, name="dense.csv", seed=3, nodes=("hip", "knee")):
    """A 60 fps CSV of smooth motion with translation, as `resample --fps 60` would write it."""
    rng = np.random.default_rng(seed)
    tracks = []
    for node in nodes:
        rotation = smooth_track(rng, duration=3.0, fps=60, target=node)
        frames = rotation.times
        position = np.stack([np.sin(2 * frames), 0.1 * frames, np.zeros_like(frames)], axis=1)
        tracks += [rotation, Track(node, "translation", frames, position)]
    from quatanim.io.csv import CsvLayout

    asset = Asset([Clip("dense", tracks)], None, "csv", CsvLayout(("node", "time"), True, True, False))
    path = tmp_path / name
    io.save(asset, str(path))
    return path


def dense_glb(tmp_path, run_cli, name="rig60.glb"):
    """samples/rig.glb resampled at 60 fps by quatanim itself."""
    path = tmp_path / name
    ok(run_cli(["resample", SAMPLES / "rig.glb", "--fps", "60", "-o", path, "-q"]))
    return path


def gltf_errors(before: str, after: str, animation: int):
    """Per channel (node, path): the largest difference between the two files' samplers, played by the spec."""
    result = {}
    for a, b in zip(ref.samplers(before, animation), ref.samplers(after, animation)):
        assert (a.node, a.path) == (b.node, b.path)
        t = np.unique(np.concatenate([np.linspace(a.times[0], a.times[-1], 6001), a.times, b.times]))
        va, vb = ref.evaluate_many(a, t), ref.evaluate_many(b, t)
        if a.path == "rotation":
            va, vb = ref.xyzw_to_wxyz(va), ref.xyzw_to_wxyz(vb)
            va /= np.linalg.norm(va, axis=1)[:, None]
            vb /= np.linalg.norm(vb, axis=1)[:, None]
            error = float(angle(va, vb).max())
        else:
            error = float(np.linalg.norm(va - vb, axis=1).max())
        result[(a.node, a.path)] = (error, len(a.times), len(b.times), b.interpolation)
    return result


# --------------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------------


def test_csv_round_trip_within_the_bound(tmp_path, run_cli):
    source = dense_csv(tmp_path)
    out = tmp_path / "small.csv"
    report = tmp_path / "report.json"
    result = ok(run_cli(["reduce", source, "--tolerance", "0.2deg", "--position-tolerance", "0.01", "-o", out,
                         "--report", report]))
    before, after = load(source), load(out)
    assert after.format == "csv"
    for a, b in zip(before.clips[0].tracks, after.clips[0].tracks):
        assert (a.target, a.path) == (b.target, b.path)
        t = np.linspace(0, 3, 20001)
        if a.path == "rotation":
            assert angle(play(a, t), play(b, t)).max() <= math.radians(0.2) + 1e-9
        else:
            assert np.linalg.norm(play(a, t) - play(b, t), axis=1).max() <= 1e-2 + 1e-9
        assert b.times.size < a.times.size / 2
    # one set of key times per node (a CSV row holds all of a node's channels)
    tracks = {(t.target, t.path): t for t in after.clips[0].tracks}
    assert np.array_equal(tracks[("hip", "rotation")].times, tracks[("hip", "translation")].times)
    data = json.loads(report.read_text())
    assert data["keys_before"] == 4 * 181 and data["keys_after"] < data["keys_before"] / 2
    assert data["max_error_deg"] <= 0.2 and data["within_tolerance"] is True
    assert [c["node"] for c in data["channels"]] == ["hip", "hip", "knee", "knee"]
    assert data["input"] == str(source) and data["output"] == str(out)
    # the summary on stderr: per channel before/after and errors, then the totals
    assert "hip" in result.stderr and "rotation LINEAR" in result.stderr
    assert f"{4 * 181} -> {data['keys_after']} keys" in result.stderr


def test_csv_keys_are_the_original_keys(tmp_path, run_cli):
    """A slerp reduction of a CSV writes a subset of its keys, unchanged."""
    source = dense_csv(tmp_path, nodes=("hip",))
    out = tmp_path / "small.csv"
    ok(run_cli(["reduce", source, "--tolerance", "0.5deg", "--position-tolerance", "0.01", "-o", out, "-q"]))
    before, after = load(source).clips[0].tracks[0], load(out).clips[0].tracks[0]
    index = np.searchsorted(before.times, after.times)
    assert np.array_equal(before.times[index], after.times)
    # the same numbers (the reader normalises every key once more: a last-bit difference at most)
    np.testing.assert_allclose(before.values[index], after.values, rtol=0, atol=4e-16)


def test_csv_squad_keys_play_within_the_bound_with_squad(tmp_path, run_cli):
    rng = np.random.default_rng(4)
    frames = np.linspace(0, 4, 121)
    keys = Squad(np.linspace(0, 4, 6), random_walk(rng, 6, 1.0, flip=0))(frames)
    source = tmp_path / "keys.csv"
    io.save(Asset([Clip("keys", [Track("keys", "rotation", frames, keys)])], None, "csv", None), str(source))
    out = tmp_path / "squad.csv"
    ok(run_cli(["reduce", source, "--tolerance", "0.1deg", "--method", "squad", "-o", out, "-q"]))
    reduced = load(out).clips[0].tracks[0]
    t = np.linspace(0, 4, 20001)
    assert angle(Squad(frames, keys)(t), Squad(reduced.times, reduced.values)(t)).max() <= math.radians(0.1) + 1e-9
    assert reduced.times.size < frames.size / 2


def test_stdout_output_and_quiet(tmp_path, run_cli):
    source = dense_csv(tmp_path, nodes=("hip",))
    result = ok(run_cli(["reduce", source, "--tolerance", "1deg", "-q"]))
    assert result.stderr == ""
    header = result.stdout.decode().splitlines()[0]
    assert header.split(",")[:3] == ["node", "time", "w"]
    json_out = ok(run_cli(["reduce", source, "--tolerance", "1deg", "--format", "json", "-q"]))
    assert json.loads(json_out.stdout)["format"] == "quatanim-frames"
    report = ok(run_cli(["reduce", source, "--tolerance", "1deg", "-q", "-o", tmp_path / "x.csv", "--report", "-"]))
    assert json.loads(report.stdout)["settings"]["method"] == "slerp"


# --------------------------------------------------------------------------------------------------
# glTF
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("method,quantize", [("slerp", None), ("cubic", None), ("slerp", "int16"),
                                             ("cubic", "int16")])
def test_gltf_within_the_bound_valid_and_everything_else_kept(tmp_path, run_cli, method, quantize):
    source = dense_glb(tmp_path, run_cli)
    out = tmp_path / f"small-{method}-{quantize}.glb"
    argv = ["reduce", source, "--tolerance", "0.1deg", "--method", method, "--position-tolerance", "1e-4",
            "--scale-tolerance", "1e-4", "-o", out, "--report", tmp_path / "r.json"]
    if quantize:
        argv += ["--quantize", quantize]
    ok(run_cli(argv))
    baseline = {str(out): warning_codes(validate(str(source))[0])}
    assert_valid(str(out), baseline=baseline)
    document = json.loads((tmp_path / "r.json").read_text())
    before, after = ref.load(str(source)), ref.load(str(out))
    for a in range(len(before.animations)):
        for (node, path), (error, n_before, n_after, interpolation) in gltf_errors(str(source), str(out), a).items():
            bound = math.radians(0.1) if path == "rotation" else 1e-4
            assert error <= bound + F32, (a, node, path, error)
            assert n_after <= n_before
            assert interpolation == ("CUBICSPLINE" if method == "cubic" else "LINEAR") or n_after == n_before
    assert document["within_tolerance"]
    # everything but the animation data is as it was
    original, written = _document(str(source)), _document(str(out))
    for key in set(original) | set(written):
        if key not in NON_ANIMATION_KEYS:
            assert written.get(key) == original.get(key), key
    for (name_a, a), (name_b, b) in zip(_mesh_data(str(source)), _mesh_data(str(out))):
        assert name_a == name_b
        np.testing.assert_array_equal(a, b)
    assert [x.name for x in before.animations] == [x.name for x in after.animations]
    if quantize:
        rotations = [after.accessors[s.output] for anim in after.animations for c, s in
                     ((c, anim.samplers[c.sampler]) for c in anim.channels) if c.target.path == "rotation"]
        assert {(acc.componentType, acc.normalized) for acc in rotations} == {(5122, True)}
    assert os.path.getsize(out) < os.path.getsize(source)


def test_gltf_reduced_twice_is_unchanged(tmp_path, run_cli):
    source = dense_glb(tmp_path, run_cli)
    once, twice = tmp_path / "once.glb", tmp_path / "twice.glb"
    ok(run_cli(["reduce", source, "--tolerance", "0.2deg", "--position-tolerance", "1e-4", "-o", once, "-q"]))
    ok(run_cli(["reduce", once, "--tolerance", "0.2deg", "--position-tolerance", "1e-4", "-o", twice, "-q"]))
    for a in range(len(ref.load(str(once)).animations)):
        for x, y in zip(ref.samplers(str(once), a), ref.samplers(str(twice), a)):
            np.testing.assert_array_equal(x.times, y.times)
            np.testing.assert_array_equal(x.outputs, y.outputs)


def test_gltf_animation_option_reduces_only_that_one(tmp_path, run_cli):
    source = SAMPLES / "multi_animation.glb"
    dense = tmp_path / "multi60.glb"
    ok(run_cli(["resample", source, "--fps", "60", "-o", dense, "-q"]))
    out = tmp_path / "one.glb"
    ok(run_cli(["reduce", dense, "--tolerance", "0.5deg", "--animation", "1", "-o", out, "-q"]))
    for a in range(len(ref.load(str(dense)).animations)):
        counts = [(len(x.times), len(y.times)) for x, y in zip(ref.samplers(str(dense), a), ref.samplers(str(out), a))]
        if a == 1:
            assert any(n < m for m, n in counts)
        else:
            assert all(n == m for m, n in counts)


def test_bvh_with_distance_bounds_the_chain_ends(tmp_path, run_cli):
    source = SAMPLES / "walk.bvh"
    out = tmp_path / "walk.glb"
    report = tmp_path / "walk.json"
    ok(run_cli(["reduce", source, "--tolerance", "0.5deg", "--distance", "5", "--position-tolerance", "0.01",
                "-o", out, "--report", report, "-q"]))
    data = json.loads(report.read_text())
    assert data["settings"]["distance"] == 5
    assert data["chain_error"] <= data["displacement_tolerance"] * (1 + 1e-9)
    assert data["displacement_tolerance"] == pytest.approx(2 * 5 * math.sin(math.radians(0.5) / 2))
    rotations = [c for c in data["channels"] if c["path"] == "rotation" and c["reduced"]]
    assert rotations and all(c["max_error"] <= c["tolerance"] for c in rotations)
    assert min(c["tolerance"] for c in rotations) < math.radians(0.5)  # the root's share is smaller
    assert_valid(str(out))


def test_a_subprocess_run(tmp_path):
    source = dense_csv(tmp_path, nodes=("hip",))
    out = tmp_path / "small.csv"
    done = subprocess.run([sys.executable, "-m", "quatanim", "reduce", str(source), "--tolerance", "0.002rad",
                           "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "keys" in done.stderr and out.exists()


# --------------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("extra,text", [
    (["--tolerance", "0"], "expected an angle > 0"),
    (["--tolerance", "-0.1deg"], "expected an angle > 0"),
    (["--tolerance", "0.1degrees"], "expected an angle such as"),
    (["--tolerance", "0.1furlong"], "expected an angle such as"),
    ([], "Missing option '--tolerance'"),
    (["--tolerance", "0.1deg", "--method", "bezier"], "'bezier' is not one of"),
    (["--tolerance", "0.1deg", "--distance", "0"], "expected a finite number > 0"),
    (["--tolerance", "0.1deg", "--position-tolerance", "-1"], "expected a finite number > 0"),
    (["--tolerance", "0.1deg", "--method", "cubic"], "--method cubic writes glTF CUBICSPLINE"),
    (["--tolerance", "0.1deg", "--quantize", "int16"], "--quantize stores glTF rotation outputs"),
    (["--tolerance", "0.1deg", "--report", "-", "-o", "-"], "cannot both go to stdout"),
])
def test_usage_errors_on_csv(tmp_path, run_cli, extra, text):
    source = dense_csv(tmp_path, nodes=("hip",))
    out = tmp_path / "out.csv"
    argv = ["reduce", source] + extra
    if "-o" not in extra:
        argv += ["-o", out]
    usage_error(run_cli(argv), text)
    assert not out.exists()


@pytest.mark.parametrize("extra,text", [
    (["--method", "squad"], "--method squad keeps keys to be played with squad"),
    (["--quantize", "int8"], "int8 can be off by up to 0.902°"),
    (["--tolerance", "1e-9deg"], "glTF stores rotations as float32"),
])
def test_usage_errors_on_gltf(tmp_path, run_cli, extra, text):
    out = tmp_path / "out.glb"
    tolerance = [] if "--tolerance" in extra else ["--tolerance", "0.1deg"]
    usage_error(run_cli(["reduce", SAMPLES / "rig.glb", "-o", out] + tolerance + extra), text)
    assert not out.exists()


def test_bad_input_data_is_an_error_and_writes_nothing(tmp_path, run_cli):
    source = tmp_path / "bad.csv"
    source.write_text("time,w,x,y,z\n0,1,0,0,0\n0,1,0,0,0\n")
    out = tmp_path / "out.csv"
    result = run_cli(["reduce", source, "--tolerance", "0.1deg", "-o", out])
    assert result.status == 1
    assert result.stderr.startswith("Error: ") and "bad.csv:3" in result.stderr
    assert not out.exists()


def test_output_is_the_input_needs_overwrite(tmp_path, run_cli):
    source = dense_csv(tmp_path, nodes=("hip",))
    before = source.read_bytes()
    result = run_cli(["reduce", source, "--tolerance", "1deg", "-o", source])
    assert result.status == 1 and "--overwrite" in result.stderr
    assert source.read_bytes() == before
    ok(run_cli(["reduce", source, "--tolerance", "1deg", "-o", source, "--overwrite", "-q"]))
    assert len(source.read_bytes()) < len(before)


# --------------------------------------------------------------------------------------------------
# quatanim resample ... --to cubic (the bake of quatanim.reduce.bake_cubic)
# --------------------------------------------------------------------------------------------------


def test_resample_to_cubic_bakes_squad_within_the_tolerance(tmp_path, run_cli):
    source = SAMPLES / "walk_cycle.csv"
    out = tmp_path / "walk.glb"
    result = ok(run_cli(["resample", source, "--fps", "60", "--method", "squad", "--to", "cubic",
                         "--tolerance", "0.05deg", "-o", out]))
    assert "CUBICSPLINE keys; max rotation error" in result.stderr
    assert_valid(str(out))
    keys = load(source).clips[0].tracks[0]
    (sampler,) = ref.samplers(str(out), 0)
    assert sampler.interpolation == "CUBICSPLINE"
    frames = 1 + int(round((keys.times[-1] - keys.times[0]) * 60))
    assert len(sampler.times) < frames / 3
    t = np.linspace(keys.times[0], keys.times[-1], 5001)
    played = ref.xyzw_to_wxyz(ref.evaluate_many(sampler, t))
    assert angle(Squad(keys.times, keys.values)(t), played).max() <= math.radians(0.05) + F32


@pytest.mark.parametrize("extra,text", [
    (["--to", "cubic", "-o", "x.glb"], "--to cubic needs --tolerance"),
    (["--to", "cubic", "--tolerance", "0.1deg", "-o", "x.csv"], "--to cubic writes glTF CUBICSPLINE"),
    (["--tolerance", "0.1deg", "-o", "x.glb"], "--tolerance is for --to cubic"),
    (["--to", "cubic", "--tolerance", "0.1deg", "--method", "step", "-o", "x.glb"], "--method step holds keys"),
    (["--to", "cubic", "--tolerance", "0", "-o", "x.glb"], "expected an angle > 0"),
])
def test_resample_to_cubic_usage_errors(tmp_path, run_cli, extra, text):
    usage_error(run_cli(["resample", SAMPLES / "walk_cycle.csv", "--fps", "30"] + extra, cwd=tmp_path), text)
    assert not list(tmp_path.iterdir())
