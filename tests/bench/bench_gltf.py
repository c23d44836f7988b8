"""The GLB end-to-end case of ``make bench``.

Builds a GLB with pygltflib directly (not with quatanim): one node per W2 track
(100 nodes x 1,000 rotation keys at irregular times over 40 s, LINEAR samplers,
float32, each sampler its own input accessor), then times, as subprocesses and
interleaved:

- ``quatanim resample in.glb --fps 60 -o out.glb`` (end to end: start-up, read, resample, write);
- ``python -c "GLTF2.load(in).save(out)"``: pygltflib alone loading and saving the same file.

Both include the interpreter's start-up. When the command is not available yet
(or fails), the result says so and carries no ratio.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import bench_workloads as wl

WHAT = "`quatanim resample` GLB 100 nodes x 1,000 keys at 60 fps vs pygltflib load+save"

PYGLTFLIB_ROUND_TRIP = ("import sys; from pygltflib import GLTF2; "
                        "GLTF2.load(sys.argv[1]).save(sys.argv[2])")

FLOAT = 5126  # glTF componentType for float32


def build_glb(workload, path: Path) -> None:
    """Write ``workload`` as a GLB: one node and one LINEAR rotation channel per track."""
    from pygltflib import (GLTF2, Accessor, Animation, AnimationChannel, AnimationChannelTarget,
                           AnimationSampler, Asset, Buffer, BufferView, Node, Scene)

    times_blob, values_blob = bytearray(), bytearray()
    gltf = GLTF2(asset=Asset(version="2.0", generator="quatanim make bench"))
    gltf.scenes = [Scene(nodes=list(range(workload.tracks)))]
    gltf.scene = 0
    animation = Animation(name="bench", channels=[], samplers=[])
    accessors = []
    for track, (times, quats) in enumerate(zip(workload.key_times, workload.key_quats)):
        gltf.nodes.append(Node(name=f"joint_{track:03d}"))
        t32 = times.astype("<f4")
        xyzw = quats[:, [1, 2, 3, 0]]
        xyzw = (xyzw / np.linalg.norm(xyzw, axis=-1, keepdims=True)).astype("<f4")
        accessors.append(Accessor(bufferView=0, byteOffset=len(times_blob), componentType=FLOAT,
                                  count=int(t32.size), type="SCALAR",
                                  min=[float(t32[0])], max=[float(t32[-1])]))
        times_blob += t32.tobytes()
        accessors.append(Accessor(bufferView=1, byteOffset=len(values_blob), componentType=FLOAT,
                                  count=int(t32.size), type="VEC4"))
        values_blob += xyzw.tobytes()
        animation.samplers.append(AnimationSampler(input=2 * track, output=2 * track + 1,
                                                   interpolation="LINEAR"))
        animation.channels.append(AnimationChannel(sampler=track,
                                                   target=AnimationChannelTarget(node=track, path="rotation")))
    blob = bytes(times_blob) + bytes(values_blob)
    gltf.bufferViews = [BufferView(buffer=0, byteOffset=0, byteLength=len(times_blob)),
                        BufferView(buffer=0, byteOffset=len(times_blob), byteLength=len(values_blob))]
    gltf.accessors = accessors
    gltf.animations = [animation]
    gltf.buffers = [Buffer(byteLength=len(blob))]
    gltf.set_binary_blob(blob)
    gltf.save_binary(str(path))


def read_accessor(gltf, index: int) -> np.ndarray:
    """Decode a float32 accessor (with or without byteStride) of a loaded GLB."""
    components = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}
    accessor = gltf.accessors[index]
    if accessor.componentType != FLOAT or accessor.sparse is not None:
        raise ValueError(f"accessor {index}: only plain float32 is decoded here")
    view = gltf.bufferViews[accessor.bufferView]
    blob = gltf.binary_blob()
    width = components[accessor.type]
    stride = view.byteStride or 4 * width
    start = (view.byteOffset or 0) + (accessor.byteOffset or 0)
    rows = [np.frombuffer(blob, "<f4", width, start + i * stride) for i in range(accessor.count)] \
        if stride != 4 * width else [np.frombuffer(blob, "<f4", accessor.count * width, start)]
    return np.concatenate(rows).reshape(accessor.count, width) if width > 1 else np.concatenate(rows)


def check_output(workload, path: Path) -> str:
    """Compare a few resampled channels of the CLI's output with scipy Slerp of the float32 keys."""
    from pygltflib import GLTF2
    from scipy.spatial.transform import Rotation, Slerp

    gltf = GLTF2.load(str(path))
    names = {node.name: i for i, node in enumerate(gltf.nodes)}
    animation = gltf.animations[0]
    worst, checked = 0.0, 0
    for channel in animation.channels:
        if channel.target.path != "rotation":
            continue
        track = int(gltf.nodes[channel.target.node].name.split("_")[1])
        if track % max(1, workload.tracks // 5):
            continue
        sampler = animation.samplers[channel.sampler]
        stored_frames = read_accessor(gltf, sampler.input).astype(np.float64)
        values = read_accessor(gltf, sampler.output).astype(np.float64)
        keys = workload.key_quats[track][:, [1, 2, 3, 0]].astype("<f4").astype(np.float64)
        times = workload.key_times[track].astype("<f4").astype(np.float64)
        # evaluate at the float64 grid k / fps: the float32 stored times are up to ~2e-6 s off at
        # 40 s, which at these angular speeds (up to 120 degrees per key) is ~1e-4 rad
        frames = wl.grid(float(times[0]), float(times[-1]), workload.fps)
        if frames.size != stored_frames.size or np.max(np.abs(frames - stored_frames)) > 1e-5:
            raise ValueError(f"output frame times are not the {workload.fps:g} fps grid")
        expected = Slerp(times, Rotation.from_quat(keys))(frames).as_quat()
        worst = max(worst, wl.max_angle(values[:, [3, 0, 1, 2]], expected[:, [3, 0, 1, 2]]))
        checked += 1
    return (f"output checked on {checked} channels against scipy Slerp of the float32 keys at k/fps: "
            f"max angle {worst:.2e} rad; {len(names)} nodes, "
            f"{len(animation.channels)} channels, "
            f"{gltf.accessors[animation.samplers[0].input].count:,} frames")


#: Tolerances of the reduction row (issue 7): W2 resampled at 60 fps, reduced at 0.1 and 1 degree.
REDUCE_TOLERANCES = ("0.1deg", "1deg")


def key_count(path: Path) -> tuple[int, int]:
    """(keys over all animation samplers, samplers) of a GLB, read with pygltflib."""
    from pygltflib import GLTF2

    gltf = GLTF2.load(str(path))
    samplers = [s for a in gltf.animations for s in a.samplers]
    return sum(gltf.accessors[s.input].count for s in samplers), len(samplers)


def measure_reduce(command: list, env: dict, resampled: Path, folder: Path, runs: int) -> dict:
    """``quatanim reduce resampled.glb --tolerance T -o reduced.glb``: keys, file size and time per T."""
    keys, samplers = key_count(resampled)
    report = dict(input_keys=keys, input_bytes=resampled.stat().st_size, samplers=samplers, rows=[])
    for tolerance in REDUCE_TOLERANCES:
        target = folder / f"reduced-{tolerance}.glb"
        argv = command + ["reduce", str(resampled), "--tolerance", tolerance, "-o", str(target)]
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            done = subprocess.run(argv, env=env, capture_output=True)
            times.append(time.perf_counter() - start)
            if done.returncode != 0 or not target.exists():
                last = (done.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[-1]
                report["note"] = f"n/a (not implemented yet: exit {done.returncode}, {last[:160]})"
                return report
        reduced_keys, _ = key_count(target)
        report["rows"].append(dict(tolerance=tolerance, keys=reduced_keys, bytes=target.stat().st_size,
                                   times_s=times, median_s=statistics.median(times)))
    return report


def describe_reduce(report: dict | None) -> list:
    """Lines for the report."""
    if not report:
        return []
    head = (f"Reduction (issue 7): the resampled GLB ({report['samplers']} samplers, {report['input_keys']:,} keys, "
            f"{report['input_bytes'] / 2**20:.2f} MiB)")
    if report.get("note"):
        return [f"{head}: {report['note']}"]
    lines = [head + " — W2's keys are a random walk of up to 120° steps at ~25 keys/s, so every original "
             "key is a corner the reduced curve must keep: a worst case for reduction:"]
    for row in report["rows"]:
        lines.append(f"  --tolerance {row['tolerance']:7s} {row['keys']:>9,} keys "
                     f"({row['keys'] / report['input_keys'] * 100:5.1f}%), {row['bytes'] / 2**20:6.2f} MiB, "
                     f"{row['median_s']:.2f} s end to end (median of {len(row['times_s'])})")
    return lines


def measure(size: str, runs: int, command: list, env: dict) -> dict:
    tracks, keys, duration, fps, seed = wl.SIZES[size]["W2"]
    workload = wl.make_workload("GLB", "GLB rig", tracks, keys, duration, fps, seed + 100)
    result = dict(what=WHAT, ratio=None)
    with tempfile.TemporaryDirectory(prefix="quatanim-bench-") as folder:
        folder = Path(folder)
        source = folder / "rig.glb"
        build_glb(workload, source)
        size_bytes = source.stat().st_size
        cli = command + ["resample", str(source), "--fps", f"{fps:g}", "-o", str(folder / "out.glb")]
        baseline = [sys.executable, "-c", PYGLTFLIB_ROUND_TRIP, str(source), str(folder / "copy.glb")]
        result.update(command=f"quatanim resample rig.glb --fps {fps:g} -o out.glb", input_bytes=size_bytes,
                      tracks=tracks, keys_per_track=keys, fps=fps)
        probe = subprocess.run(cli, env=env, capture_output=True)
        if probe.returncode != 0 or not (folder / "out.glb").exists():
            last = (probe.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[-1]
            result["note"] = f"n/a (not implemented yet: exit {probe.returncode}, {last[:160]})"
            return result
        try:
            result["check"] = check_output(workload, folder / "out.glb")
        except Exception as error:  # the timing still stands; say why it was not checked
            result["check"] = f"output not checked: {type(error).__name__}: {error}"
        cli_times, base_times = [], []
        subprocess.run(baseline, env=env, check=True)
        for _ in range(runs):
            for times, argv in ((cli_times, cli), (base_times, baseline)):
                start = time.perf_counter()
                subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL)
                times.append(time.perf_counter() - start)
        from pygltflib import GLTF2

        start = time.perf_counter()
        GLTF2.load(str(source)).save(str(folder / "copy2.glb"))
        in_process = time.perf_counter() - start
        result["reduce"] = measure_reduce(command, env, folder / "out.glb", folder, min(runs, 3))
    cli_median, base_median = statistics.median(cli_times), statistics.median(base_times)
    result.update(cli_times_s=cli_times, pygltflib_times_s=base_times, cli_median_s=cli_median,
                  pygltflib_median_s=base_median, pygltflib_in_process_s=in_process,
                  ratio=cli_median / base_median)
    result["note"] = f"{cli_median * 1e3:.0f} ms vs {base_median * 1e3:.0f} ms"
    result["summary"] = (f"{tracks} nodes x {keys:,} keys ({size_bytes / 2**20:.2f} MiB) at {fps:g} fps: "
                         f"`{result['command']}` {cli_median * 1e3:.0f} ms, pygltflib load+save subprocess "
                         f"{base_median * 1e3:.0f} ms (in-process {in_process * 1e3:.0f} ms), median of "
                         f"{runs}; {result['check']}")
    return result
