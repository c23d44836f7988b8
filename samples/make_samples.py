"""Build the glTF/GLB samples in this directory (deterministic: same bytes on every run).

    python samples/make_samples.py            # or: make samples

The files are assembled straight from the glTF 2.0 layout with numpy and
``struct`` -- not with quatanim's writer -- so that they are independent test
inputs. Each is meant to pass the Khronos validator without errors or warnings.

Quaternions are written in glTF's (x, y, z, w) order throughout this script.

========================  ===================================================================
file                      what it exercises
========================  ===================================================================
interpolations.gltf/.bin  STEP, LINEAR and CUBICSPLINE rotation channels (one per node), a
                          CUBICSPLINE translation, uneven key spacing, a key stored as -q
                          (shortest-path slerp), a channel starting after t = 0 (clamping);
                          external ``.bin`` buffer
multi_animation.glb       four animations; node "head" is animated by three of them, and
                          animation "wave" animates only some nodes
rig.glb                   node hierarchy (hips > spine > chest > neck/arms) with translation,
                          rotation and scale channels, a skinned mesh with a texture, a camera,
                          two scenes, extras and a material extension -- the elements a
                          resample must preserve
quantized.gltf            rotation outputs as normalized SHORT and normalized BYTE (core
                          glTF 2.0); buffer embedded as a data: URI
sparse.glb                sparse accessors: rotation outputs with a few keys substituted, and
                          translation outputs with no buffer view (zeros plus substitutions)
========================  ===================================================================
"""

from __future__ import annotations

import base64
import json
import os
import struct
import zlib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
GENERATOR = "quatanim samples/make_samples.py"

FLOAT, BYTE, UBYTE, SHORT, USHORT, UINT = 5126, 5120, 5121, 5122, 5123, 5125
DTYPES = {FLOAT: "<f4", BYTE: "<i1", UBYTE: "<u1", SHORT: "<i2", USHORT: "<u2", UINT: "<u4"}
TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963


# -- small helpers ----------------------------------------------------------------


def axis_angle_xyzw(axis, angles) -> np.ndarray:
    """Unit quaternions (x, y, z, w) for rotations by ``angles`` (radians, (n,)) about ``axis``."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    angles = np.asarray(angles, dtype=np.float64)
    half = angles[:, None] / 2
    return np.concatenate([np.sin(half) * axis, np.cos(half)], axis=1)


def xyzw_multiply(p, q) -> np.ndarray:
    """Hamilton product of (x, y, z, w) quaternions."""
    x1, y1, z1, w1 = np.moveaxis(np.asarray(p, dtype=np.float64), -1, 0)
    x2, y2, z2, w2 = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.stack([
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    ], axis=-1)


def finite_difference_tangents(times, values) -> np.ndarray:
    """Catmull-Rom-like tangents (per second) for CUBICSPLINE: central differences, one-sided at the ends."""
    times = np.asarray(times, dtype=np.float64)
    return np.gradient(values, times, axis=0)


def box(size=(1.0, 1.0, 1.0), center=(0.0, 0.0, 0.0)):
    """A box as 24 vertices (flat normals), uv per face and 36 indices, counter-clockwise outward."""
    sx, sy, sz = np.asarray(size) / 2
    faces = [  # normal, u axis, v axis
        ((1, 0, 0), (0, 0, -1), (0, 1, 0)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
        ((0, 1, 0), (1, 0, 0), (0, 0, -1)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
        ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),
    ]
    positions, normals, uvs, indices = [], [], [], []
    half = np.array([sx, sy, sz])
    for f, (n, u, v) in enumerate(faces):
        n, u, v = (np.array(a, dtype=np.float64) for a in (n, u, v))
        for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            positions.append((n + du * u + dv * v) * half + center)
            normals.append(n)
            uvs.append(((du + 1) / 2, 1 - (dv + 1) / 2))
        base = 4 * f
        indices += [base, base + 1, base + 2, base, base + 2, base + 3]
    return (np.array(positions, np.float32), np.array(normals, np.float32), np.array(uvs, np.float32),
            np.array(indices, np.uint16))


def checker_png(size: int = 8) -> bytes:
    """A tiny deterministic RGB checkerboard PNG."""
    rows = b""
    for y in range(size):
        row = bytearray([0])
        for x in range(size):
            row += bytes((230, 200, 60) if (x + y) % 2 else (60, 90, 200))
        rows += bytes(row)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", size, size, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows, 9)) + chunk(b"IEND", b"")


class Builder:
    """Accumulates glTF JSON and one binary buffer."""

    def __init__(self):
        self.doc = {"asset": {"version": "2.0", "generator": GENERATOR}}
        self.blob = bytearray()

    def add(self, key: str, item: dict) -> int:
        self.doc.setdefault(key, []).append(item)
        return len(self.doc[key]) - 1

    def view(self, data: bytes, target: int | None = None) -> int:
        self.blob += b"\0" * (-len(self.blob) % 4)
        view = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        self.blob += data
        return self.add("bufferViews", view)

    def accessor(self, array, component: int = FLOAT, normalized: bool = False, bounds: bool = False,
                 target: int | None = None, **extra) -> int:
        array = np.asarray(array)
        if array.ndim == 1:
            array = array[:, None]
        data = np.ascontiguousarray(array, dtype=DTYPES[component])
        accessor = {"bufferView": self.view(data.tobytes(), target), "componentType": component,
                    "count": int(array.shape[0]), "type": TYPES[array.shape[1]]}
        if normalized:
            accessor["normalized"] = True
        if bounds:
            accessor["min"] = [float(x) for x in data.min(axis=0)]
            accessor["max"] = [float(x) for x in data.max(axis=0)]
        accessor.update(extra)
        return self.add("accessors", accessor)

    def sampler(self, animation: dict, times, outputs, interpolation="LINEAR", component=FLOAT, normalized=False) -> int:
        times = np.asarray(times, dtype=np.float32)
        sampler = {"input": self.accessor(times, bounds=True), "interpolation": interpolation,
                   "output": self.accessor(outputs, component, normalized)}
        animation.setdefault("samplers", []).append(sampler)
        return len(animation["samplers"]) - 1

    def channel(self, animation: dict, node: int, path: str, times, outputs, interpolation="LINEAR", **kwargs):
        sampler = self.sampler(animation, times, outputs, interpolation, **kwargs)
        animation.setdefault("channels", []).append({"sampler": sampler, "target": {"node": node, "path": path}})

    def box_mesh(self, name: str, size=(1, 1, 1), center=(0, 0, 0), material: int | None = None) -> int:
        positions, normals, _, indices = box(size, center)
        primitive = {"attributes": {
            "POSITION": self.accessor(positions, bounds=True, target=ARRAY_BUFFER),
            "NORMAL": self.accessor(normals, target=ARRAY_BUFFER)},
            "indices": self.accessor(indices, USHORT, target=ELEMENT_ARRAY_BUFFER)}
        if material is not None:
            primitive["material"] = material
        return self.add("meshes", {"name": name, "primitives": [primitive]})

    def finish(self, uri: str | None = None) -> dict:
        self.blob += b"\0" * (-len(self.blob) % 4)
        buffer = {"byteLength": len(self.blob)}
        if uri is not None:
            buffer["uri"] = uri
        self.doc["buffers"] = [buffer]
        return self.doc

    def json_text(self) -> bytes:
        return (json.dumps(self.doc, indent=1) + "\n").encode("utf-8")

    def save_gltf(self, name: str, external_bin: bool) -> list[str]:
        """``name.gltf`` with ``name.bin`` beside it, or with the buffer as a data: URI."""
        if external_bin:
            bin_name = os.path.splitext(name)[0] + ".bin"
            self.finish(bin_name)
            _write(bin_name, bytes(self.blob))
            _write(name, self.json_text())
            return [name, bin_name]
        self.finish("data:application/octet-stream;base64," + base64.b64encode(bytes(self.blob)).decode("ascii"))
        _write(name, self.json_text())
        return [name]

    def save_glb(self, name: str) -> list[str]:
        self.finish()
        text = json.dumps(self.doc, separators=(",", ":")).encode("utf-8")
        text += b" " * (-len(text) % 4)
        chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
        chunks += struct.pack("<II", len(self.blob), 0x004E4942) + bytes(self.blob)
        _write(name, struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks)
        return [name]


def _write(name: str, data: bytes) -> None:
    with open(os.path.join(HERE, name), "wb") as stream:
        stream.write(data)


# -- the samples ----------------------------------------------------------------------


def interpolations() -> list[str]:
    """Three nodes side by side, each turning with a different interpolation; external .bin."""
    b = Builder()
    mesh = b.box_mesh("bar", size=(0.2, 1.0, 0.2), center=(0, 0.5, 0))
    for i, name in enumerate(("step", "linear", "cubic")):
        b.add("nodes", {"name": name, "mesh": mesh, "translation": [1.5 * (i - 1), 0.0, 0.0]})
    b.doc["scenes"] = [{"name": "interpolations", "nodes": [0, 1, 2]}]
    b.doc["scene"] = 0
    animation = {"name": "interpolations"}
    times = np.array([0.0, 0.4, 1.0, 1.3, 2.0])  # uneven spacing
    angles = np.radians([0.0, 60.0, 150.0, 200.0, 300.0])
    keys = xyzw_multiply(axis_angle_xyzw([0, 0, 1], angles), axis_angle_xyzw([1, 0, 0], np.radians([0, 20, 0, -20, 0])))
    b.channel(animation, 0, "rotation", times, keys, "STEP")
    flipped = keys.copy()
    flipped[2] *= -1  # -q is the same rotation: the slerp must still take the short way
    b.channel(animation, 1, "rotation", times + 0.25, flipped, "LINEAR")  # starts after t = 0
    tangents = finite_difference_tangents(times, keys)
    in_tangents, out_tangents = tangents.copy(), 0.8 * tangents
    in_tangents[0] = out_tangents[-1] = 0  # unused by the spline; the specification asks for zeros
    b.channel(animation, 2, "rotation", times, np.stack([in_tangents, keys, out_tangents], axis=1).reshape(-1, 4),
              "CUBICSPLINE")
    lift = np.array([[1.5, 0, 0], [1.5, 0.3, 0], [1.5, 0.1, 0], [1.5, 0.5, 0], [1.5, 0, 0]])
    in_tangents = np.array([[0, 0, 0], [0, 0.5, 0], [0, -1, 0], [0, 0.2, 0], [0, -0.5, 0]], dtype=float)
    out_tangents = np.array([[0, 1, 0], [0, 0.2, 0], [0, 0.4, 0], [0, -0.6, 0], [0, 0, 0]], dtype=float)
    b.channel(animation, 2, "translation", times, np.stack([in_tangents, lift, out_tangents], axis=1).reshape(-1, 3),
              "CUBICSPLINE")
    b.add("animations", animation)
    return b.save_gltf("interpolations.gltf", external_bin=True)


def multi_animation() -> list[str]:
    """A head on a body, four animations; the head is animated by three of them."""
    b = Builder()
    body_mesh = b.box_mesh("body", size=(0.6, 1.0, 0.4), center=(0, 0.5, 0))
    head_mesh = b.box_mesh("head", size=(0.35, 0.35, 0.35), center=(0, 0.175, 0))
    arm_mesh = b.box_mesh("arm", size=(0.12, 0.6, 0.12), center=(0, -0.3, 0))
    b.add("nodes", {"name": "body", "mesh": body_mesh, "children": [1, 2, 3]})
    b.add("nodes", {"name": "head", "mesh": head_mesh, "translation": [0.0, 1.0, 0.0]})
    b.add("nodes", {"name": "arm_l", "mesh": arm_mesh, "translation": [0.38, 0.95, 0.0]})
    b.add("nodes", {"name": "arm_r", "mesh": arm_mesh, "translation": [-0.38, 0.95, 0.0]})
    b.doc["scenes"] = [{"nodes": [0]}]
    b.doc["scene"] = 0

    nod = {"name": "nod"}
    t = np.linspace(0.0, 1.0, 5)
    b.channel(nod, 1, "rotation", t, axis_angle_xyzw([1, 0, 0], np.radians([0, 25, 0, 25, 0])))
    shake = {"name": "shake"}
    t = np.linspace(0.0, 1.2, 7)
    b.channel(shake, 1, "rotation", t, axis_angle_xyzw([0, 1, 0], np.radians([0, 40, -40, 40, -40, 40, 0])))
    wave = {"name": "wave"}
    t = np.array([0.0, 0.3, 0.6, 0.9, 1.2, 1.5])
    b.channel(wave, 2, "rotation", t, axis_angle_xyzw([0, 0, 1], np.radians([0, 150, 120, 150, 120, 0])))
    b.channel(wave, 1, "rotation", t[[0, 2, 5]], axis_angle_xyzw([0, 0, 1], np.radians([0, -15, 0])), "STEP")
    jump = {"name": "jump"}
    t = np.array([0.0, 0.25, 0.5, 0.75])
    b.channel(jump, 0, "translation", t, [[0, 0, 0], [0, 0.4, 0], [0, 0.5, 0], [0, 0, 0]])
    b.channel(jump, 0, "scale", t, [[1, 1, 1], [0.95, 1.1, 0.95], [1, 1, 1], [1.1, 0.85, 1.1]])
    b.channel(jump, 2, "rotation", t, axis_angle_xyzw([0, 0, 1], np.radians([0, 60, 90, 0])))
    b.channel(jump, 3, "rotation", t, axis_angle_xyzw([0, 0, 1], np.radians([0, -60, -90, 0])))
    b.channel(jump, 1, "rotation", t, axis_angle_xyzw([1, 0, 0], np.radians([0, -10, -15, 0])))
    for animation in (nod, shake, wave, jump):
        b.add("animations", animation)
    return b.save_glb("multi_animation.glb")


def rig() -> list[str]:
    """A small skinned figure: TRS channels on a node hierarchy plus everything a copy must keep."""
    b = Builder()
    # Joints: 0 hips, 1 spine, 2 chest, 3 neck, 4 arm_l, 5 arm_r; node 6 the skinned mesh, 7 the camera.
    joints = [
        ("hips", None, [0.0, 1.0, 0.0]), ("spine", 0, [0.0, 0.2, 0.0]), ("chest", 1, [0.0, 0.25, 0.0]),
        ("neck", 2, [0.0, 0.25, 0.0]), ("arm_l", 2, [0.25, 0.15, 0.0]), ("arm_r", 2, [-0.25, 0.15, 0.0]),
    ]
    world = []
    for name, parent, offset in joints:
        node = {"name": name, "translation": offset}
        b.add("nodes", node)
        world.append(np.asarray(offset) + (world[parent] if parent is not None else 0))
        if parent is not None:
            b.doc["nodes"][parent].setdefault("children", []).append(len(b.doc["nodes"]) - 1)
    b.doc["nodes"][0]["extras"] = {"role": "root joint"}

    # Skinned mesh: one box per joint, rigidly bound to it (weights 1).
    sizes = [(0.35, 0.2, 0.2), (0.3, 0.25, 0.18), (0.4, 0.25, 0.2), (0.15, 0.25, 0.15), (0.4, 0.1, 0.1), (0.4, 0.1, 0.1)]
    centers = [(0, 0.1, 0), (0, 0.12, 0), (0, 0.12, 0), (0, 0.12, 0), (0.2, 0, 0), (-0.2, 0, 0)]
    positions, normals, uvs, indices, joint_ids = [], [], [], [], []
    for j, (size, center) in enumerate(zip(sizes, centers)):
        p, n, uv, idx = box(size, np.asarray(center) + world[j])
        indices.append(idx + sum(len(x) for x in positions))
        positions.append(p), normals.append(n), uvs.append(uv)
        joint_ids.append(np.tile([j, 0, 0, 0], (len(p), 1)))
    positions, normals, uvs = (np.concatenate(a) for a in (positions, normals, uvs))
    weights = np.tile([1.0, 0.0, 0.0, 0.0], (len(positions), 1))
    inverse_bind = np.tile(np.eye(4), (len(joints), 1, 1))
    inverse_bind[:, :3, 3] = -np.asarray(world)
    b.add("images", {"name": "checker", "mimeType": "image/png", "bufferView": b.view(checker_png())})
    b.add("samplers", {"magFilter": 9728, "minFilter": 9728, "wrapS": 10497, "wrapT": 10497})
    b.add("textures", {"sampler": 0, "source": 0})
    b.add("materials", {
        "name": "suit", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0,
                                                 "roughnessFactor": 0.7},
        "emissiveFactor": [0.05, 0.05, 0.05],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}},
        "extras": {"note": "kept verbatim by quatanim"},
    })
    b.doc["extensionsUsed"] = ["KHR_materials_emissive_strength"]
    mesh = b.add("meshes", {"name": "figure", "primitives": [{
        "attributes": {
            "POSITION": b.accessor(positions, bounds=True, target=ARRAY_BUFFER),
            "NORMAL": b.accessor(normals, target=ARRAY_BUFFER),
            "TEXCOORD_0": b.accessor(uvs, target=ARRAY_BUFFER),
            "JOINTS_0": b.accessor(np.concatenate(joint_ids), UBYTE, target=ARRAY_BUFFER),
            "WEIGHTS_0": b.accessor(weights, target=ARRAY_BUFFER),
        },
        "indices": b.accessor(np.concatenate(indices), USHORT, target=ELEMENT_ARRAY_BUFFER),
        "material": 0,
    }]})
    # Column-major MAT4 as glTF stores it.
    b.add("skins", {"name": "figure", "joints": list(range(len(joints))), "skeleton": 0,
                    "inverseBindMatrices": b.accessor(inverse_bind.transpose(0, 2, 1).reshape(-1, 16))})
    b.add("nodes", {"name": "figure", "mesh": mesh, "skin": 0})
    b.add("cameras", {"name": "front", "type": "perspective",
                      "perspective": {"yfov": 0.8, "znear": 0.05, "zfar": 100.0, "aspectRatio": 1.5}})
    b.add("nodes", {"name": "camera", "camera": 0, "translation": [0.0, 1.3, 3.0]})
    b.doc["scenes"] = [{"name": "figure", "nodes": [0, 6, 7]}, {"name": "figure without camera", "nodes": [0, 6]}]
    b.doc["scene"] = 0
    b.doc["extras"] = {"made by": GENERATOR}

    animation = {"name": "walk"}
    t = np.linspace(0.0, 1.0, 9)
    phase = 2 * np.pi * t
    b.channel(animation, 0, "translation", t, np.stack([0.3 * t, 1.0 + 0.03 * np.cos(2 * phase), 0 * t], axis=1))
    b.channel(animation, 0, "rotation", t, axis_angle_xyzw([0, 1, 0], 0.15 * np.sin(phase)))
    b.channel(animation, 1, "rotation", t, axis_angle_xyzw([1, 0, 0], 0.1 * np.sin(2 * phase)))
    b.channel(animation, 2, "rotation", t, xyzw_multiply(axis_angle_xyzw([0, 1, 0], -0.2 * np.sin(phase)),
                                                         axis_angle_xyzw([0, 0, 1], 0.05 * np.cos(phase))))
    b.channel(animation, 2, "scale", t, np.stack([1 + 0.04 * np.sin(2 * phase)] * 3, axis=1))
    b.channel(animation, 4, "rotation", t, axis_angle_xyzw([0, 0, 1], -1.2 + 0.5 * np.sin(phase)))
    b.channel(animation, 5, "rotation", t, axis_angle_xyzw([0, 0, 1], 1.2 + 0.5 * np.sin(phase)))
    t3 = np.array([0.0, 0.5, 1.0])
    in_tangents = np.array([[0, 0, 0, 0], [0, 0, 0, 0], [0, -0.6, 0, 0]])
    out_tangents = np.array([[0, 0.6, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    keys = axis_angle_xyzw([0, 1, 0], [0.0, 0.3, 0.0])
    b.channel(animation, 3, "rotation", t3, np.stack([in_tangents, keys, out_tangents], axis=1).reshape(-1, 4),
              "CUBICSPLINE")
    b.add("animations", animation)
    idle = {"name": "idle", "extras": {"loop": True}}
    t = np.array([0.0, 1.0, 2.0])
    b.channel(idle, 2, "scale", t, [[1, 1, 1], [1.03, 1.03, 1.03], [1, 1, 1]])
    b.add("animations", idle)
    return b.save_glb("rig.glb")


def quantized() -> list[str]:
    """Rotation outputs stored as normalized SHORT and normalized BYTE; data: URI buffer."""
    b = Builder()
    mesh = b.box_mesh("pointer", size=(0.1, 0.1, 1.0), center=(0, 0, 0.5))
    b.add("nodes", {"name": "short", "mesh": mesh, "translation": [-0.5, 0.0, 0.0]})
    b.add("nodes", {"name": "byte", "mesh": mesh, "translation": [0.5, 0.0, 0.0]})
    b.doc["scenes"] = [{"nodes": [0, 1]}]
    b.doc["scene"] = 0
    animation = {"name": "turn"}
    t = np.linspace(0.0, 2.0, 9)
    keys = xyzw_multiply(axis_angle_xyzw([0, 1, 0], np.linspace(0, 2 * np.pi, 9)),
                         axis_angle_xyzw([1, 0, 0], 0.4 * np.sin(np.linspace(0, 2 * np.pi, 9))))
    # Rounding each component (the specification's c = round(f * 32767)), sign kept consistent.
    b.channel(animation, 0, "rotation", t, np.round(keys * 32767), component=SHORT, normalized=True)
    b.channel(animation, 1, "rotation", t, np.round(keys * 127), "STEP", component=BYTE, normalized=True)
    b.add("animations", animation)
    return b.save_gltf("quantized.gltf", external_bin=False)


def sparse() -> list[str]:
    """Sparse accessors on sampler outputs."""
    b = Builder()
    mesh = b.box_mesh("block", size=(0.3, 0.3, 0.3))
    b.add("nodes", {"name": "spinner", "mesh": mesh})
    b.add("nodes", {"name": "hopper", "mesh": mesh, "translation": [1.0, 0.0, 0.0]})
    b.doc["scenes"] = [{"nodes": [0, 1]}]
    b.doc["scene"] = 0
    animation = {"name": "sparse"}
    t = np.linspace(0.0, 1.5, 7)
    base = axis_angle_xyzw([0, 1, 0], np.linspace(0, 0.8 * np.pi, 7))
    changed = np.array([2, 5], dtype=np.uint16)
    replacement = axis_angle_xyzw([1, 0, 0], [0.7, -0.5])
    # Rotation: base keys in a buffer view, keys 2 and 5 substituted.
    rotation = b.sampler(animation, t, base)
    b.doc["accessors"][animation["samplers"][rotation]["output"]]["sparse"] = {
        "count": 2,
        "indices": {"bufferView": b.view(changed.tobytes()), "componentType": USHORT},
        "values": {"bufferView": b.view(replacement.astype("<f4").tobytes())},
    }
    animation.setdefault("channels", []).append({"sampler": rotation, "target": {"node": 0, "path": "rotation"}})
    # Translation: no buffer view at all (zeros), keys 1 and 3 lifted; UNSIGNED_BYTE indices with an offset.
    times = b.accessor(t[:5].astype(np.float32), bounds=True)
    lifted = np.array([[0, 0.5, 0], [0, 0.25, 0]], dtype="<f4")
    indices_view = b.view(bytes([0, 0, 1, 3]))
    translation = b.add("accessors", {
        "componentType": FLOAT, "count": 5, "type": "VEC3",
        "sparse": {"count": 2, "indices": {"bufferView": indices_view, "byteOffset": 2, "componentType": UBYTE},
                   "values": {"bufferView": b.view(lifted.tobytes())}},
    })
    animation["samplers"].append({"input": times, "output": translation})
    animation["channels"].append({"sampler": 1, "target": {"node": 1, "path": "translation"}})
    b.add("animations", animation)
    return b.save_glb("sparse.glb")


SAMPLES = (interpolations, multi_animation, rig, quantized, sparse)


def main() -> None:
    for make in SAMPLES:
        for name in make():
            print(os.path.join("samples", name))


if __name__ == "__main__":
    main()
