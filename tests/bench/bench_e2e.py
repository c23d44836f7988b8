"""End to end, whole process (issue 13): ``quatanim`` commands against gltfpack and against themselves.

Rows, each timed as subprocesses, interleaved (every command once per round), median of
``runs`` rounds after one warm-up round (which also writes the bytecode caches: timed
processes run with ``PYTHONDONTWRITEBYTECODE`` unset, as a user's install has them):

- rig GLB, 100 nodes x 1,000 LINEAR rotation keys (smooth, evenly spaced over 40 s), to 60 fps:
  ``quatanim resample rig.glb --fps 60 -o out.glb`` vs ``gltfpack -i rig.glb -o out.glb -af 60``;
- small skinned GLB (a 3-joint skin on a 4-triangle mesh, 3 rotation channels x 50 keys), to 30 fps,
  the same two commands;
- ``quatanim resample walk.bvh --fps 30`` to ``.glb`` vs the same to ``.csv`` (samples/walk.bvh);
- ``quatanim resample keys.csv --fps 30`` to ``.glb`` vs the same to ``.csv`` (the rig's keys as CSV);
- ``quatanim --help`` vs ``python -c "import click"``.

The files are built here, seeded, straight from the glTF layout (numpy and json, not quatanim).
The playback check is three-way at the output frames of each glTF row: quatanim's output and
gltfpack's output (decoded here: gltfpack stores rotations as normalised int16 with 12-bit
precision; without ``-c`` nothing is compressed) are each compared with the input evaluated by
the glTF spec's LINEAR formula (slerp between the float32 keys, written out below), and the
largest angle of each is printed in degrees.
"""

from __future__ import annotations

import json
import os
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
GLTFPACK = ROOT / "tests" / "validator" / "node_modules" / ".bin" / "gltfpack"
WALK_BVH = ROOT / "samples" / "walk.bvh"

#: The rig: nodes, keys per node, duration (s), output fps, seed.
RIG = dict(nodes=100, keys=1000, duration=40.0, fps=60.0, seed=13)
#: The small skinned file: joints (one rotation channel each), keys, duration (s), output fps, seed.
SKINNED = dict(joints=3, keys=50, duration=2.0, fps=30.0, seed=14)
#: Sizes for the smoke test (tiny) and the real run (full).
SIZES = {"full": dict(rig=RIG), "tiny": dict(rig=dict(RIG, nodes=4, keys=50, duration=2.0))}

FLOAT, UNSIGNED_SHORT, UNSIGNED_INT = 5126, 5123, 5125
NORMALIZED_DIVISORS = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
COMPONENT_DTYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
TYPE_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}

# ---------------------------------------------------------------------------
# Building the inputs (independent of quatanim)


def smooth_rotations(rng: np.random.Generator, tracks: int, times: np.ndarray) -> np.ndarray:
    """``(tracks, n, 4)`` unit quaternions (w, x, y, z) of a smooth motion: a rotation vector that is a
    sum of three sines per axis (periods 1.5-10 s, up to about 100 degrees in all)."""
    amplitude = rng.uniform(0.1, 0.6, (tracks, 1, 3, 3))
    omega = 2 * np.pi / rng.uniform(1.5, 10.0, (tracks, 1, 3, 3))
    phase = rng.uniform(0, 2 * np.pi, (tracks, 1, 3, 3))
    rotvec = np.sum(amplitude * np.sin(omega * times[None, :, None, None] + phase), axis=-1)
    angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    axis = rotvec / np.where(angle > 0, angle, 1.0)
    return np.concatenate([np.cos(angle / 2), axis * np.sin(angle / 2)], axis=-1)


def write_glb(path: Path, document: dict, blob: bytes) -> None:
    """A GLB from a glTF JSON document and its binary chunk (both padded to 4 bytes)."""
    blob = bytes(blob) + b"\0" * (-len(blob) % 4)
    document["buffers"] = [{"byteLength": len(blob)}]
    text = json.dumps(document, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    total = 12 + 8 + len(text) + 8 + len(blob)
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(text), 0x4E4F534A) + text
                     + struct.pack("<II", len(blob), 0x004E4942) + blob)


class _Blob:
    """Accessors appended to one buffer, one buffer view each."""

    def __init__(self, document: dict):
        self.document, self.data = document, bytearray()
        document.setdefault("bufferViews", [])
        document.setdefault("accessors", [])

    def add(self, array: np.ndarray, component: int, kind: str, target: int | None = None,
            bounds: bool = False) -> int:
        raw = np.ascontiguousarray(array, dtype=COMPONENT_DTYPES[component]).tobytes()
        self.data += b"\0" * (-len(self.data) % 4)
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if target is not None:
            view["target"] = target
        self.document["bufferViews"].append(view)
        self.data += raw
        accessor = {"bufferView": len(self.document["bufferViews"]) - 1, "componentType": component,
                    "count": int(array.shape[0]), "type": {1: "SCALAR", 3: "VEC3", 4: "VEC4", 16: "MAT4"}[
                        1 if array.ndim == 1 else int(np.prod(array.shape[1:]))]}
        if bounds:
            flat = np.asarray(array, np.float32).reshape(array.shape[0], -1)
            accessor["min"] = [float(v) for v in flat.min(axis=0)]
            accessor["max"] = [float(v) for v in flat.max(axis=0)]
        self.document["accessors"].append(accessor)
        return len(self.document["accessors"]) - 1


def _animation(blob: _Blob, node_ids, times: np.ndarray, quats: np.ndarray) -> dict:
    """One animation: one LINEAR rotation sampler per node, all sharing one time accessor."""
    times_accessor = blob.add(times.astype(np.float32), FLOAT, "SCALAR", bounds=True)
    samplers, channels = [], []
    for track, node in enumerate(node_ids):
        xyzw = quats[track][:, [1, 2, 3, 0]].astype(np.float32)
        samplers.append({"input": times_accessor, "output": blob.add(xyzw, FLOAT, "VEC4"), "interpolation": "LINEAR"})
        channels.append({"sampler": track, "target": {"node": node, "path": "rotation"}})
    return {"name": "bench", "samplers": samplers, "channels": channels}


def build_rig(path: Path, nodes: int, keys: int, duration: float, seed: int, **_) -> tuple:
    """The rig GLB: ``nodes`` named nodes, each with ``keys`` LINEAR rotation keys; returns (times, quats)."""
    rng = np.random.default_rng(seed)
    times = np.linspace(0.0, duration, keys)
    quats = smooth_rotations(rng, nodes, times)
    document = {"asset": {"version": "2.0", "generator": "quatanim make bench"}, "scene": 0,
                "scenes": [{"nodes": list(range(nodes))}],
                "nodes": [{"name": f"joint_{i:03d}"} for i in range(nodes)]}
    blob = _Blob(document)
    document["animations"] = [_animation(blob, range(nodes), times, quats)]
    write_glb(path, document, blob.data)
    return times, quats


def build_skinned(path: Path, joints: int, keys: int, duration: float, seed: int, **_) -> tuple:
    """A small skinned GLB: a chain of ``joints`` joints 1 m apart along +y, a strip of quads
    skinned to them, one LINEAR rotation channel per joint; returns (times, quats)."""
    rng = np.random.default_rng(seed)
    times = np.linspace(0.0, duration, keys)
    quats = smooth_rotations(rng, joints, times)
    rows = joints + 1
    positions = np.array([[x, float(y), 0.0] for y in range(rows) for x in (-0.25, 0.25)], np.float32)
    indices = np.array([[2 * y, 2 * y + 1, 2 * y + 3, 2 * y, 2 * y + 3, 2 * y + 2] for y in range(joints)],
                       np.uint16).ravel()
    joint_of_row = np.minimum(np.arange(rows), joints - 1)
    joint_ids = np.zeros((2 * rows, 4), np.uint16)
    joint_ids[:, 0] = np.repeat(joint_of_row, 2)
    weights = np.zeros((2 * rows, 4), np.float32)
    weights[:, 0] = 1.0
    inverse_bind = np.stack([np.eye(4, dtype=np.float32) for _ in range(joints)])
    for joint in range(joints):
        inverse_bind[joint][1, 3] = -float(joint)  # column-major in glTF: translation in the last row
    inverse_bind = np.transpose(inverse_bind, (0, 2, 1)).reshape(joints, 16)
    document = {"asset": {"version": "2.0", "generator": "quatanim make bench"}, "scene": 0,
                "scenes": [{"nodes": [0, 1]}],
                "nodes": [{"name": "body", "mesh": 0, "skin": 0}]
                + [{"name": f"bone_{j}", **({"children": [j + 2]} if j + 1 < joints else {}),
                    **({"translation": [0.0, 1.0, 0.0]} if j else {})} for j in range(joints)]}
    blob = _Blob(document)
    attributes = {"POSITION": blob.add(positions, FLOAT, "VEC3", target=34962, bounds=True),
                  "JOINTS_0": blob.add(joint_ids, UNSIGNED_SHORT, "VEC4", target=34962),
                  "WEIGHTS_0": blob.add(weights, FLOAT, "VEC4", target=34962)}
    document["meshes"] = [{"name": "strip", "primitives": [
        {"attributes": attributes, "indices": blob.add(indices, UNSIGNED_SHORT, "SCALAR", target=34963)}]}]
    document["skins"] = [{"joints": list(range(1, joints + 1)), "skeleton": 1,
                          "inverseBindMatrices": blob.add(inverse_bind, FLOAT, "MAT4")}]
    document["animations"] = [_animation(blob, range(1, joints + 1), times, quats)]
    write_glb(path, document, blob.data)
    return times, quats


def write_keys_csv(path: Path, times: np.ndarray, quats: np.ndarray, nodes: int) -> None:
    """The first ``nodes`` tracks as a keyframe CSV (node,time,w,x,y,z), 9 significant digits."""
    lines = ["node,time,w,x,y,z"]
    for track in range(nodes):
        for t, q in zip(times, quats[track]):
            lines.append(f"joint_{track:03d},{t:.9g},{q[0]:.9g},{q[1]:.9g},{q[2]:.9g},{q[3]:.9g}")
    path.write_text("\n".join(lines) + "\n")


# ---------------------------------------------------------------------------
# Reading the outputs back (independent of quatanim)


def read_glb(path: Path) -> tuple[dict, bytes]:
    """(JSON document, BIN chunk) of a GLB."""
    data = path.read_bytes()
    magic, _, _ = struct.unpack_from("<III", data, 0)
    if magic != 0x46546C67:
        raise ValueError(f"{path}: not a GLB")
    length, _ = struct.unpack_from("<II", data, 12)
    document = json.loads(data[20:20 + length])
    offset = 20 + length
    blob = b""
    if offset < len(data):
        blob_length, _ = struct.unpack_from("<II", data, offset)
        blob = data[offset + 8:offset + 8 + blob_length]
    return document, blob


def read_accessor(document: dict, blob: bytes, index: int) -> np.ndarray:
    """An accessor as float64 ``(count, width)`` (or ``(count,)``): strides, normalised integers
    (glTF 2.0 §3.11: ``max(c / (2^(b-1) - 1), -1)`` for signed, ``c / (2^b - 1)`` for unsigned)."""
    accessor = document["accessors"][index]
    if "sparse" in accessor:
        raise ValueError(f"accessor {index}: sparse accessors are not decoded here")
    view = document["bufferViews"][accessor["bufferView"]]
    dtype = np.dtype(COMPONENT_DTYPES[accessor["componentType"]])
    width = TYPE_WIDTHS[accessor["type"]]
    stride = view.get("byteStride") or dtype.itemsize * width
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    count = accessor["count"]
    raw = np.lib.stride_tricks.as_strided(np.frombuffer(blob, dtype, offset=start, count=1 + (count - 1) * stride
                                                        // dtype.itemsize + width - 1),
                                          shape=(count, width), strides=(stride, dtype.itemsize))
    values = raw.astype(np.float64)
    if accessor.get("normalized"):
        divisor = NORMALIZED_DIVISORS[accessor["componentType"]]
        values = np.maximum(values / divisor, -1.0)
    return values[:, 0] if width == 1 else values


def rotation_channels(path: Path) -> dict:
    """``{node name: (times, quats (w, x, y, z))}`` of the first animation's rotation channels."""
    document, blob = read_glb(path)
    animation = document["animations"][0]
    channels = {}
    for channel in animation["channels"]:
        if channel["target"]["path"] != "rotation":
            continue
        sampler = animation["samplers"][channel["sampler"]]
        name = document["nodes"][channel["target"]["node"]].get("name", str(channel["target"]["node"]))
        times = read_accessor(document, blob, sampler["input"])
        xyzw = read_accessor(document, blob, sampler["output"])
        channels[name] = (times, xyzw[:, [3, 0, 1, 2]], sampler.get("interpolation", "LINEAR"))
    return channels


def spec_linear(times: np.ndarray, quats: np.ndarray, at: np.ndarray) -> np.ndarray:
    """glTF 2.0 LINEAR rotation (Appendix C): clamp outside the keys, else slerp from key k to
    k+1 at t = (at - t_k) / (t_k+1 - t_k), taking the shorter way (negate q_k+1 when the dot < 0)."""
    at = np.clip(at, times[0], times[-1])
    k = np.clip(np.searchsorted(times, at, side="right") - 1, 0, times.size - 2)
    t = ((at - times[k]) / (times[k + 1] - times[k]))[:, None]
    a, b = quats[k], quats[k + 1]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.minimum(dot, 1.0))
    sin = np.sin(theta)
    small = sin < 1e-9
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / np.where(small, 1.0, sin))
    wb = np.where(small, t, np.sin(t * theta) / np.where(small, 1.0, sin))
    out = wa * a + wb * b
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (radians) between unit quaternions, q and -q alike: 4 atan2(|a - s b|, |a + s b|)
    with s the sign of a.b (|a -/+ s b| = 2 sin/cos of a quarter of the angle)."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    sign = np.where(np.sum(a * b, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    return 4 * np.arctan2(np.linalg.norm(a - sign * b, axis=-1), np.linalg.norm(a + sign * b, axis=-1))


def playback_error(source: Path, output: Path, fps: float) -> dict:
    """Largest angle (degrees) between ``output``'s rotation keys and ``source``'s LINEAR curve at
    the output's own key times (what a player shows at each output frame), over all channels."""
    inputs, outputs = rotation_channels(source), rotation_channels(output)
    worst, frames, checked = 0.0, 0, 0
    for name, (times, quats, _) in inputs.items():
        if name not in outputs:
            raise ValueError(f"{output.name}: no rotation channel for node {name!r}")
        at, played, interpolation = outputs[name]
        if interpolation != "LINEAR":
            raise ValueError(f"{output.name}: {name} is {interpolation}; expected LINEAR frames")
        step = np.diff(at)
        if step.size and np.max(np.abs(step - 1.0 / fps)) > 1e-4:
            raise ValueError(f"{output.name}: {name}'s key times are not a {fps:g} fps grid")
        worst = max(worst, float(np.max(angle_between(played, spec_linear(times, quats, at)))))
        frames = max(frames, at.size)
        checked += 1
    return dict(max_error_deg=float(np.degrees(worst)), channels=checked, frames=frames)


# ---------------------------------------------------------------------------
# Timing


def timed_environment(env: dict) -> dict:
    """``env`` for the timed processes: bytecode caches written and used, as in a user's install."""
    return {key: value for key, value in env.items() if key != "PYTHONDONTWRITEBYTECODE"}


def run(argv: list, env: dict, cwd: Path) -> float:
    start = time.perf_counter()
    done = subprocess.run(argv, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        last = (done.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[-1]
        raise RuntimeError(f"{' '.join(map(str, argv))} exited {done.returncode}: {last[:200]}")
    return elapsed


#: (what, target ratio, numerator row, denominator row)
TARGETS = (
    ("`quatanim resample rig.glb --fps 60` vs `gltfpack -af 60` (100 nodes x 1,000 keys)", 1.0,
     "rig quatanim", "rig gltfpack"),
    ("`quatanim resample skinned.glb --fps 30` vs `gltfpack -af 30` (3 channels x 50 keys)", 1.0,
     "skinned quatanim", "skinned gltfpack"),
    ("`quatanim resample walk.bvh --fps 30` to .glb vs to .csv", 1.3, "bvh to glb", "bvh to csv"),
    ("`quatanim resample keys.csv --fps 30` to .glb vs to .csv", 1.3, "csv to glb", "csv to csv"),
    ("`quatanim --help` vs `python -c \"import click\"` (bytecode cached)", 1.3, "help", "import click"),
)


def measure(size: str, runs: int, command: list, env: dict) -> dict:
    """Build the files, time every row ``runs`` times interleaved after one warm-up, check playback."""
    env = timed_environment(env)
    rig = SIZES[size]["rig"]
    result = dict(rows={}, targets=[], checks=[], runs=runs, rig=rig, skinned=SKINNED)
    with tempfile.TemporaryDirectory(prefix="quatanim-e2e-") as folder:
        folder = Path(folder)
        times, quats = build_rig(folder / "rig.glb", **rig)
        build_skinned(folder / "skinned.glb", **SKINNED)
        csv_nodes = min(rig["nodes"], 20)
        write_keys_csv(folder / "keys.csv", times, quats, csv_nodes)
        result["keys_csv"] = f"{csv_nodes} nodes x {rig['keys']:,} keys"
        rows = {
            "rig quatanim": command + ["resample", "rig.glb", "--fps", f"{rig['fps']:g}", "-o", "rig-q.glb"],
            "rig gltfpack": [str(GLTFPACK), "-i", "rig.glb", "-o", "rig-g.glb", "-af", f"{rig['fps']:g}"],
            "skinned quatanim": command + ["resample", "skinned.glb", "--fps", f"{SKINNED['fps']:g}",
                                           "-o", "skinned-q.glb"],
            "skinned gltfpack": [str(GLTFPACK), "-i", "skinned.glb", "-o", "skinned-g.glb", "-af",
                                 f"{SKINNED['fps']:g}"],
            "bvh to glb": command + ["resample", str(WALK_BVH), "--fps", "30", "-o", "walk.glb"],
            "bvh to csv": command + ["resample", str(WALK_BVH), "--fps", "30", "-o", "walk.csv"],
            "csv to glb": command + ["resample", "keys.csv", "--fps", "30", "-o", "keys.glb"],
            "csv to csv": command + ["resample", "keys.csv", "--fps", "30", "-o", "keys-out.csv"],
            "help": command + ["--help"],
            "import click": [sys.executable, "-c", "import click"],
        }
        if not GLTFPACK.exists():
            for name in ("rig gltfpack", "skinned gltfpack"):
                rows.pop(name)
                result["rows"][name] = dict(note=f"n/a ({GLTFPACK} missing: make install)")
        failed = {}
        for name, argv in rows.items():  # warm-up: page cache, bytecode caches, the outputs to check
            try:
                run(argv, env, folder)
            except RuntimeError as error:
                failed[name] = f"failed: {error}"
        timings = {name: [] for name in rows if name not in failed}
        for _ in range(runs):
            for name in timings:
                timings[name].append(run(rows[name], env, folder))
        for name, argv in rows.items():
            row = dict(command=" ".join(argv[len(command):] if argv[:len(command)] == command else argv))
            if name in failed:
                row["note"] = failed[name]
            else:
                row.update(times_s=timings[name], median_s=statistics.median(timings[name]))
            result["rows"][name] = row
        for label, source, fps, outputs in (
                ("rig", "rig.glb", rig["fps"], ("rig-q.glb", "rig-g.glb")),
                ("skinned", "skinned.glb", SKINNED["fps"], ("skinned-q.glb", "skinned-g.glb"))):
            check = dict(file=label, source="the input's float32 keys, glTF LINEAR (spec slerp)")
            for who, output in zip(("quatanim", "gltfpack"), outputs):
                try:
                    check[who] = playback_error(folder / source, folder / output, fps)
                except (OSError, ValueError, KeyError, IndexError) as error:
                    check[who] = dict(note=f"not checked: {type(error).__name__}: {error}")
            result["checks"].append(check)
    for what, goal, numerator, denominator in TARGETS:
        a = result["rows"].get(numerator, {}).get("median_s")
        b = result["rows"].get(denominator, {}).get("median_s")
        ratio = a / b if a and b else None
        status = "n/a" if ratio is None else ("PASS" if ratio <= goal else "FAIL")
        note = f"{a * 1e3:.0f} ms vs {b * 1e3:.0f} ms" if ratio is not None else "skipped or failed"
        result["targets"].append(dict(what=what, target=f"<= {goal:g}x", ratio=ratio, status=status, note=note))
    return result


def describe(result: dict) -> list:
    """Report lines: each row's median, then the three-way playback check."""
    lines = [f"End to end (issue 13; whole process, median of {result['runs']} interleaved runs after one warm-up, "
             "bytecode cached; rig "
             f"{result['rig']['nodes']} nodes x {result['rig']['keys']:,} LINEAR keys over {result['rig']['duration']:g} s, "
             f"skinned {SKINNED['joints']} channels x {SKINNED['keys']} keys, keys.csv {result['keys_csv']}):"]
    width = max(len(name) for name in result["rows"])
    for name, row in result["rows"].items():
        if "median_s" in row:
            lines.append(f"  {name:{width}s} {row['median_s'] * 1e3:8.1f} ms  (min {min(row['times_s']) * 1e3:.1f})"
                         f"  {row['command']}")
        else:
            lines.append(f"  {name:{width}s} {row.get('note', '')}")
    lines.append("Playback at the output frames, largest angle against the input evaluated by the glTF spec's "
                 "LINEAR formula:")
    for check in result["checks"]:
        parts = []
        for who in ("quatanim", "gltfpack"):
            entry = check.get(who, {})
            parts.append(f"{who} {entry['max_error_deg']:.2e} deg over {entry['channels']} channels x "
                         f"{entry['frames']} frames" if "max_error_deg" in entry else f"{who} {entry.get('note')}")
        lines.append(f"  {check['file']}: " + "; ".join(parts))
    return lines
