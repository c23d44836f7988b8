#!/usr/bin/env python
"""The reduction case of ``make bench`` (issue 15): ``quatanim reduce`` against glTF-Transform.

Builds (seeded, with pygltflib, not with quatanim) a rig GLB of 100 nodes x 2,399 LINEAR
rotation keys: a smooth 40 s clip at 60 fps, each node's rotation ``exp(r(t)/2)`` with a
rotation vector ``r(t)`` made of three sinusoids per axis (0.2-1.1 Hz, amplitudes up to
0.35 rad, the k-th divided by k) around a rest pose, float32, each sampler its own input accessor. Then times whole processes,
interleaved, median of ``runs``:

- ``quatanim reduce rig.glb --tolerance 0.1deg -o out.glb`` (geodesic bound 0.1°);
- ``gltf-transform resample rig.glb out.glb --tolerance 0.0001`` (glTF-Transform 4.5.1, pinned
  beside the validator; a per-component tolerance, no angular bound).

The quatanim command is run once before timing, with ``PYTHONDONTWRITEBYTECODE`` unset, so its
``.pyc`` files exist; the timed processes run without it too. Prints both times, the ratio and the
keys each output keeps (read back with pygltflib), and checks quatanim's output bound
independently (slerp of the stored float32 keys against slerp of the input's, 16 points per
input frame interval).

Standalone: ``python tests/bench/bench_reduce.py [--runs N] [--nodes N] [--profile]``;
``--profile`` prints cProfile's slowest functions of one in-process reduction.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

WHAT = "`quatanim reduce --tolerance 0.1deg` smooth rig GLB vs `gltf-transform resample --tolerance 0.0001`"
TARGET = 1.0                       # reduce at most 1.0x glTF-Transform's time
NODES, KEYS, FPS, SEED = 100, 2399, 60.0, 15
FLOAT = 5126
ROOT = Path(__file__).resolve().parents[2]
GLTF_TRANSFORM = ROOT / "tests" / "validator" / "node_modules" / ".bin" / "gltf-transform"


def rig_rotations(nodes: int = NODES, keys: int = KEYS, fps: float = FPS, seed: int = SEED):
    """Key times ``(keys,)`` and unit quaternions ``(nodes, keys, 4)`` (w, x, y, z) of the smooth clip."""
    rng = np.random.default_rng(seed)
    times = np.arange(keys) / fps
    frequency = rng.uniform(0.2, 1.1, (nodes, 3, 3))         # node, axis, sinusoid
    amplitude = rng.uniform(0.05, 0.35, (nodes, 3, 3)) / np.arange(1, 4)
    phase = rng.uniform(0, 2 * np.pi, (nodes, 3, 3))
    vector = np.einsum("nas,nkas->nka", amplitude,
                       np.sin(2 * np.pi * frequency[:, None] * times[None, :, None, None] + phase[:, None]))
    vector += rng.uniform(-1, 1, (nodes, 1, 3))                # a rest pose per node
    angle = np.linalg.norm(vector, axis=-1, keepdims=True)
    axis = vector / np.maximum(angle, 1e-300)
    quats = np.concatenate((np.cos(angle / 2), np.sin(angle / 2) * axis), axis=-1)
    return times, quats


def build_rig(path: Path, nodes: int = NODES, keys: int = KEYS) -> None:
    """Write the rig as a GLB: one node and one LINEAR rotation channel per node."""
    from pygltflib import (GLTF2, Accessor, Animation, AnimationChannel, AnimationChannelTarget,
                           AnimationSampler, Asset, Buffer, BufferView, Node, Scene)

    times, quats = rig_rotations(nodes, keys)
    t32 = times.astype("<f4")
    gltf = GLTF2(asset=Asset(version="2.0", generator="quatanim make bench (bench_reduce)"))
    gltf.scenes = [Scene(nodes=list(range(nodes)))]
    gltf.scene = 0
    animation = Animation(name="smooth", channels=[], samplers=[])
    times_blob, values_blob = bytearray(), bytearray()
    for node in range(nodes):
        gltf.nodes.append(Node(name=f"joint_{node:03d}"))
        gltf.accessors.append(Accessor(bufferView=0, byteOffset=len(times_blob), componentType=FLOAT,
                                       count=keys, type="SCALAR", min=[float(t32[0])], max=[float(t32[-1])]))
        times_blob += t32.tobytes()
        gltf.accessors.append(Accessor(bufferView=1, byteOffset=len(values_blob), componentType=FLOAT,
                                       count=keys, type="VEC4"))
        values_blob += quats[node][:, [1, 2, 3, 0]].astype("<f4").tobytes()
        animation.samplers.append(AnimationSampler(input=2 * node, output=2 * node + 1, interpolation="LINEAR"))
        animation.channels.append(AnimationChannel(sampler=node,
                                                   target=AnimationChannelTarget(node=node, path="rotation")))
    blob = bytes(times_blob) + bytes(values_blob)
    gltf.bufferViews = [BufferView(buffer=0, byteOffset=0, byteLength=len(times_blob)),
                        BufferView(buffer=0, byteOffset=len(times_blob), byteLength=len(values_blob))]
    gltf.animations = [animation]
    gltf.buffers = [Buffer(byteLength=len(blob))]
    gltf.set_binary_blob(blob)
    gltf.save_binary(str(path))


def _accessor(gltf, blob: bytes, index: int) -> np.ndarray:
    accessor = gltf.accessors[index]
    view = gltf.bufferViews[accessor.bufferView]
    width = {"SCALAR": 1, "VEC4": 4}[accessor.type]
    dtype = {5126: "<f4", 5122: "<i2", 5120: "<i1"}[accessor.componentType]
    size = np.dtype(dtype).itemsize
    stride = view.byteStride or size * width
    start = (view.byteOffset or 0) + (accessor.byteOffset or 0)
    raw = np.frombuffer(blob, np.uint8, (accessor.count - 1) * stride + size * width, start)
    rows = np.lib.stride_tricks.as_strided(raw, (accessor.count, size * width), (stride, 1))
    return np.ascontiguousarray(rows).view(dtype).astype(np.float64).reshape(accessor.count, width)


def rotation_channels(path: Path) -> dict:
    """``{node name: (times, xyzw values)}`` of every rotation channel of a GLB (float32 outputs)."""
    from pygltflib import GLTF2

    gltf = GLTF2.load(str(path))
    blob = gltf.binary_blob()
    channels = {}
    for animation in gltf.animations:
        for channel in animation.channels:
            if channel.target.path != "rotation":
                continue
            sampler = animation.samplers[channel.sampler]
            channels[gltf.nodes[channel.target.node].name] = (
                _accessor(gltf, blob, sampler.input)[:, 0], _accessor(gltf, blob, sampler.output),
                sampler.interpolation)
    return channels


def _slerp(times: np.ndarray, xyzw: np.ndarray, t: np.ndarray) -> np.ndarray:
    """glTF LINEAR rotation (the specification's slerp), clamped; xyzw in and out."""
    q = xyzw / np.linalg.norm(xyzw, axis=1, keepdims=True)
    if times.size == 1:
        return np.repeat(q, t.size, axis=0)
    t = np.clip(t, times[0], times[-1])
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2)
    u = (t - times[k]) / (times[k + 1] - times[k])
    a, b = q[k], q[k + 1]
    d = np.sum(a * b, axis=1)
    b = np.where(d[:, None] < 0, -b, b)
    d = np.abs(d)
    angle = np.arccos(np.minimum(d, 1.0))
    small = angle < 1e-8
    sine = np.where(small, 1.0, np.sin(angle))
    wa = np.where(small, 1 - u, np.sin((1 - u) * angle) / sine)
    wb = np.where(small, u, np.sin(u * angle) / sine)
    out = wa[:, None] * a + wb[:, None] * b
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def check_bound(source: Path, reduced: Path, tolerance: float) -> float:
    """Largest angle (radians) between the reduced and the input rotation curves, 16 points per frame."""
    before, after = rotation_channels(source), rotation_channels(reduced)
    worst = 0.0
    for name, (times, values, _) in before.items():
        t = np.linspace(times[0], times[-1], 16 * (times.size - 1) + 1)
        p = _slerp(times, values, t)
        r_times, r_values, interpolation = after[name]
        if interpolation != "LINEAR":
            raise ValueError(f"{name}: expected a LINEAR output sampler, got {interpolation}")
        q = _slerp(r_times, r_values, t)
        chord = np.linalg.norm(p - np.where(np.sum(p * q, axis=1)[:, None] < 0, -q, q), axis=1)
        worst = max(worst, float(np.max(4 * np.arcsin(np.minimum(chord / 2, 1.0)))))
    return worst


def key_count(path: Path) -> int:
    return sum(times.size for times, _, _ in rotation_channels(path).values())


def _environment(env: dict | None) -> dict:
    env = dict(os.environ if env is None else env)
    env.pop("PYTHONDONTWRITEBYTECODE", None)        # the timed processes use (and write) .pyc files
    return env


def measure(runs: int = 5, command: list | None = None, env: dict | None = None,
            nodes: int = NODES, keys: int = KEYS) -> dict:
    """Time both commands on the rig; returns times, ratio, keys and the independent bound check."""
    command = command or [sys.executable, "-m", "quatanim"]
    env = _environment(env)
    result = dict(what=WHAT, ratio=None, nodes=nodes, keys_per_node=keys)
    if not GLTF_TRANSFORM.exists() or shutil.which("node") is None:
        result["note"] = f"n/a (glTF-Transform not installed: {GLTF_TRANSFORM}; run make install)"
        return result
    with tempfile.TemporaryDirectory(prefix="quatanim-bench-reduce-") as folder:
        folder = Path(folder)
        source = folder / "rig.glb"
        build_rig(source, nodes, keys)
        ours_out, theirs_out = folder / "out.glb", folder / "gltf-transform.glb"
        ours = command + ["reduce", str(source), "--tolerance", "0.1deg", "-o", str(ours_out)]
        theirs = [str(GLTF_TRANSFORM), "resample", str(source), str(theirs_out), "--tolerance", "0.0001"]
        for argv in (ours, theirs):      # warm-up: writes quatanim's .pyc files, warms node's caches
            done = subprocess.run(argv, env=env, capture_output=True)
            if done.returncode != 0:
                last = (done.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[-1]
                result["note"] = f"n/a ({Path(argv[0]).name} failed: exit {done.returncode}, {last[:160]})"
                return result
        times = {"quatanim": [], "gltf-transform": []}
        for _ in range(runs):
            for name, argv in (("quatanim", ours), ("gltf-transform", theirs)):
                start = time.perf_counter()
                subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                times[name].append(time.perf_counter() - start)
        input_keys = key_count(source)
        ours_keys, theirs_keys = key_count(ours_out), key_count(theirs_out)
        bound = check_bound(source, ours_out, np.radians(0.1))
    ours_median, theirs_median = statistics.median(times["quatanim"]), statistics.median(times["gltf-transform"])
    result.update(input_keys=input_keys, quatanim_keys=ours_keys, gltf_transform_keys=theirs_keys,
                  quatanim_times_s=times["quatanim"], gltf_transform_times_s=times["gltf-transform"],
                  quatanim_median_s=ours_median, gltf_transform_median_s=theirs_median,
                  ratio=ours_median / theirs_median, max_error_rad=bound)
    result["note"] = f"{ours_median:.2f} s vs {theirs_median:.2f} s"
    result["summary"] = (
        f"{nodes} nodes x {keys:,} LINEAR rotation keys ({input_keys:,} keys): "
        f"`quatanim reduce --tolerance 0.1deg` {ours_median:.2f} s, {ours_keys:,} keys kept "
        f"(max error {np.degrees(bound):.4f}° checked independently); "
        f"`gltf-transform resample --tolerance 0.0001` {theirs_median:.2f} s, {theirs_keys:,} keys kept; "
        f"ratio {ours_median / theirs_median:.2f}x (target <= {TARGET:g}x), median of {runs}, interleaved")
    return result


def target(result: dict | None) -> dict:
    """The reduction target row of ``make bench``: reduce at most :data:`TARGET` times glTF-Transform's time."""
    result = result or {}
    ratio = result.get("ratio")
    status = "n/a" if ratio is None else ("PASS" if ratio <= TARGET else "FAIL")
    note = result.get("note", "skipped")
    if ratio is not None:
        note += f"; keys {result['quatanim_keys']:,} vs {result['gltf_transform_keys']:,}"
    return dict(what=WHAT, target=f"<= {TARGET:g}x", ratio=ratio, status=status, note=note)


def profile(nodes: int = NODES, keys: int = KEYS, lines: int = 25) -> str:
    """cProfile of one in-process ``load -> reduce_asset -> save`` (the CLI's work without start-up)."""
    import cProfile
    import io
    import pstats

    from quatanim import io as qio
    from quatanim.reduce import reduce_asset

    with tempfile.TemporaryDirectory(prefix="quatanim-bench-reduce-") as folder:
        source = Path(folder) / "rig.glb"
        build_rig(source, nodes, keys)
        profiler = cProfile.Profile()
        profiler.enable()
        asset = qio.load(str(source))
        small, _ = reduce_asset(asset, np.radians(0.1), float32=True)
        qio.save(small, str(Path(folder) / "out.glb"))
        profiler.disable()
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(lines)
    return text.getvalue()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--nodes", type=int, default=NODES)
    parser.add_argument("--keys", type=int, default=KEYS)
    parser.add_argument("--profile", action="store_true", help="print cProfile of one in-process reduction")
    args = parser.parse_args(argv)
    if args.profile:
        print(profile(args.nodes, args.keys))
        return 0
    result = measure(args.runs, nodes=args.nodes, keys=args.keys)
    print(result.get("summary", result.get("note")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
