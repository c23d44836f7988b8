"""The end-to-end bench's own decoding and playback check (tests/bench/bench_e2e.py): it must be able to fail."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

sys.path.insert(0, str(Path(__file__).resolve().parent / "bench"))

import bench_e2e as e2e  # noqa: E402


def _frames_glb(path: Path, source: Path, fps: float, turn_degrees: float = 0.0, int16: bool = False) -> None:
    """An 'output' built from the source's keys with scipy's Slerp at fps frames, optionally turned by
    ``turn_degrees`` about x at one frame, stored as float32 or normalised int16."""
    channels = e2e.rotation_channels(source)
    document = {"asset": {"version": "2.0"}, "nodes": [{"name": name} for name in channels]}
    blob = e2e._Blob(document)
    samplers, targets = [], []
    for node, (name, (times, quats, _)) in enumerate(channels.items()):
        frames = np.arange(round(times[-1] * fps) + 1) / fps
        xyzw = Slerp(times, Rotation.from_quat(quats[:, [1, 2, 3, 0]]))(frames).as_quat()
        if turn_degrees and node == 0:
            turned = Rotation.from_rotvec([np.radians(turn_degrees), 0, 0]) * Rotation.from_quat(xyzw[5])
            xyzw[5] = turned.as_quat()
        times_accessor = blob.add(frames.astype(np.float32), e2e.FLOAT, "SCALAR", bounds=True)
        if int16:
            output = blob.add(np.round(xyzw * 32767).astype(np.int16), 5122, "VEC4")
            document["accessors"][output]["normalized"] = True
        else:
            output = blob.add(xyzw.astype(np.float32), e2e.FLOAT, "VEC4")
        samplers.append({"input": times_accessor, "output": output, "interpolation": "LINEAR"})
        targets.append({"sampler": node, "target": {"node": node, "path": "rotation"}})
    document["animations"] = [{"samplers": samplers, "channels": targets}]
    e2e.write_glb(path, document, blob.data)


def test_spec_linear_is_slerp_through_the_keys():
    rng = np.random.default_rng(3)
    times = np.sort(rng.uniform(0, 2, 6))
    quats = Rotation.random(6, random_state=4).as_quat()[:, [3, 0, 1, 2]]
    quats[2] *= -1  # the shorter way regardless of the stored sign
    at = np.linspace(times[0] - 0.1, times[-1] + 0.1, 101)
    expected = Slerp(times, Rotation.from_quat(quats[:, [1, 2, 3, 0]]))(np.clip(at, times[0], times[-1])).as_quat()
    assert np.max(e2e.angle_between(e2e.spec_linear(times, quats, at), expected[:, [3, 0, 1, 2]])) < 1e-12


def test_playback_check_measures_what_an_output_plays(tmp_path):
    source = tmp_path / "rig.glb"
    e2e.build_rig(source, nodes=3, keys=20, duration=2.0, seed=1)
    exact, turned, quantised = tmp_path / "exact.glb", tmp_path / "turned.glb", tmp_path / "int16.glb"
    _frames_glb(exact, source, 30.0)
    _frames_glb(turned, source, 30.0, turn_degrees=1.0)
    _frames_glb(quantised, source, 30.0, int16=True)
    assert e2e.playback_error(source, exact, 30.0)["max_error_deg"] < 1e-4  # float32 rounding only
    assert abs(e2e.playback_error(source, turned, 30.0)["max_error_deg"] - 1.0) < 1e-3
    error = e2e.playback_error(source, quantised, 30.0)["max_error_deg"]
    assert 1e-4 < error < 1e-2  # 16-bit components: about 2 / 32767 rad at most
