"""The reduction bound, checked by players independent of both quatanim.reduce and quatanim.curves.

The reduced and the original curves are played by ``tests/reference_curves.py`` (the glTF
specification's STEP / LINEAR / CUBICSPLINE formulas and the manual's squad rule (docs/math.md), written
there from the documents) on a grid far denser than the reduction's own checks, and by
``tests/gltf_reference.py`` (the specification's evaluator reading the written file) for
glTF output; the Khronos validator checks the files. Also: a CUBICSPLINE sampler written by
``reduce --method cubic`` or ``resample --to cubic`` always has at least two keys (issue 14):
a constant channel becomes LINEAR.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import gltf_reference as spec
import reference_curves as rc
from gltf_validator import assert_valid
from quatanim import io
from quatanim import reduce as R
from quatanim.track import Asset, Clip, Track

TOL = math.radians(0.3)
#: Points per second of the independent grid (the reduction checks 8 per key interval + 8 per segment).
DENSE = 3000
SLACK = 1e-9


def walk(rng, n, duration, max_step, target):
    times = np.linspace(0.0, duration, n)
    steps = Rotation.from_rotvec(rng.normal(size=(n, 3)) * max_step)
    rotations = [Rotation.identity()]
    for step in steps[1:]:
        rotations.append(rotations[-1] * step)
    quats = Rotation.concatenate(rotations).as_quat()[:, [3, 0, 1, 2]]
    quats[rng.random(n) < 0.2] *= -1
    return Track(target, "rotation", times, quats)


def smooth(rng, n, duration, target):
    """A smooth rotation sampled at n frames (LINEAR), from a few sinusoids of a rotation vector."""
    times = np.linspace(0.0, duration, n)
    vector = sum(rng.uniform(-0.4, 0.4, 3) * np.sin(rng.uniform(0.2, 0.6) * 2 * np.pi * times[:, None]
                                                   + rng.uniform(0, 6)) for _ in range(3))
    return Track(target, "rotation", times, Rotation.from_rotvec(vector).as_quat()[:, [3, 0, 1, 2]])


def cubic(rng, n, duration, target):
    track = walk(rng, n, duration, 0.25, target)
    values = rc.unflip(track.values)
    tangents = rng.normal(scale=0.2, size=(2, n, 4))
    return Track(target, "rotation", track.times, values, "CUBICSPLINE", tangents[0], tangents[1])


def position(rng, n, duration, target):
    times = np.linspace(0.0, duration, n)
    values = np.stack([np.sin(1.3 * times), 0.2 * times ** 2, np.cos(2.1 * times) * 0.5], axis=1)
    return Track(target, "translation", times, values + rng.normal(scale=1e-3, size=values.shape))


def worst(original: Track, reduced: Track, squad_original: bool, squad_reduced: bool) -> float:
    t0, t1 = original.times[0], original.times[-1]
    keys = np.concatenate([original.times, reduced.times])
    t = np.unique(np.concatenate([np.linspace(t0, t1, int(DENSE * (t1 - t0)) + 2), keys,
                                  np.clip(keys - 1e-7, t0, t1), np.clip(keys + 1e-7, t0, t1)]))
    a = rc.play(original, t, squad_original)
    b = rc.play(reduced, t, squad_reduced)
    if original.path == "rotation":
        return float(rc.rotation_angle(a, b).max())
    return float(np.linalg.norm(a - b, axis=1).max())


@pytest.mark.parametrize("method", ["slerp", "squad", "cubic"])
def test_the_bound_holds_when_played_by_the_specification_and_the_readme(method):
    rng = np.random.default_rng(15)
    tracks = [walk(rng, 120, 4.0, 0.08, "walk"), smooth(rng, 241, 4.0, "smooth"), cubic(rng, 14, 4.0, "cubic"),
              position(rng, 121, 4.0, "walk")]
    reference = "squad" if method == "squad" else "auto"
    clip, report = R.reduce_clip(Clip("c", tracks), TOL, method, reference=reference, position_tolerance=1e-3)
    for original, reduced, channel in zip(tracks, clip.tracks, report.channels):
        squad = method == "squad"
        if squad:   # reference="squad": the input keys are played with squad, whatever their interpolation
            original = original.replace(interpolation="LINEAR", in_tangents=None, out_tangents=None)
        error = worst(original, reduced, squad_original=squad, squad_reduced=squad and channel.reduced)
        bound = channel.tolerance
        assert error <= bound + SLACK, (method, original.target, original.path, error, bound)
        assert channel.max_error <= bound * (1 + 1e-9)
        assert abs(channel.max_error - error) <= 0.05 * bound       # the report is the worst error
    smooth_channel = report.channels[1]
    assert smooth_channel.keys_after < smooth_channel.keys_before / 2      # and it does reduce


def test_the_bound_holds_with_float32_storage_and_gltf_playback(tmp_path):
    rng = np.random.default_rng(16)
    tracks = [smooth(rng, 301, 5.0, f"j{i}") for i in range(3)]
    clip = Clip("anim", tracks)
    source = tmp_path / "in.glb"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        io.save(Asset([clip], None, "csv"), str(source))
        asset = io.load(str(source))
        reduced, report = R.reduce_asset(asset, TOL, "cubic", float32=True)
        out = tmp_path / "out.glb"
        io.save(reduced, str(out))
    assert_valid(str(source), str(out))
    before = {s.node: s for s in spec.samplers(str(source), 0)}
    for sampler in spec.samplers(str(out), 0):
        original = before[sampler.node]
        t = np.unique(np.concatenate([np.linspace(original.times[0], original.times[-1], 1500), sampler.times]))
        a = spec.xyzw_to_wxyz(spec.evaluate_many(original, t))
        b = spec.xyzw_to_wxyz(spec.evaluate_many(sampler, t))
        assert sampler.interpolation == "CUBICSPLINE"
        assert rc.rotation_angle(a, b).max() <= TOL + 1e-6         # float32 times: ~1e-7 rad on their own


def constant_rig(tmp_path) -> tuple:
    """A GLB of three 60 fps rotation channels: one moving, two constant (one of them the identity)."""
    rng = np.random.default_rng(17)
    moving = smooth(rng, 181, 3.0, "arm")
    still = Track("hip", "rotation", moving.times, np.tile([0.8, 0.6, 0.0, 0.0], (181, 1)))
    identity = Track("head", "rotation", moving.times, np.tile([1.0, 0.0, 0.0, 0.0], (181, 1)))
    path = tmp_path / "rig.glb"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        io.save(Asset([Clip("anim", [moving, still, identity])], None, "csv"), str(path))
    return path, moving


@pytest.mark.parametrize("command", [["reduce", "--tolerance", "0.1deg", "--method", "cubic"],
                                     ["resample", "--fps", "60", "--to", "cubic", "--tolerance", "0.1deg"]])
def test_constant_channels_never_become_single_key_cubicsplines(tmp_path, run_cli, command):
    source, _ = constant_rig(tmp_path)
    out = tmp_path / "out.glb"
    result = run_cli([command[0], source, *command[1:], "-o", out, "-q"])
    assert result.status == 0, result.stderr
    samplers = spec.samplers(str(out), 0)
    for sampler in samplers:
        if sampler.interpolation == "CUBICSPLINE":
            assert sampler.times.size >= 2, sampler.node
    kinds = {sampler.node: (sampler.interpolation, sampler.times.size) for sampler in samplers}
    assert kinds[0][0] == "CUBICSPLINE"                      # the moving arm
    assert kinds[1][0] == "LINEAR" and kinds[1][1] <= 2      # the constant channels
    assert kinds[2][0] == "LINEAR" and kinds[2][1] <= 2
    assert_valid(str(source), str(out))
    before = {s.node: s for s in spec.samplers(str(source), 0)}
    for sampler in samplers:                                 # and they still play the same
        t = np.linspace(0.0, 3.0, 301)
        a = spec.xyzw_to_wxyz(spec.evaluate_many(before[sampler.node], t))
        b = spec.xyzw_to_wxyz(spec.evaluate_many(sampler, t))
        assert rc.rotation_angle(a, b).max() <= math.radians(0.1) + 1e-6
