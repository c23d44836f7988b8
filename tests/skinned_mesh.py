"""A skinned character around a BVH clip, for the skin tests, ``make bench`` and ``samples/make_skinned.py``.

:func:`skinned_glb` converts a BVH with quatanim (``quatanim resample``'s glTF: one node per joint),
drops the joints' axis gizmos and adds what a character file has: one mesh, a tube around every bone
(from a joint to each child, and to its ``End Site``), skinned to the skeleton with a ``skin``:

- ``inverseBindMatrices``: the inverse of each joint's rest world transform, composed here from the
  nodes' TRS with plain numpy (not quatanim's skeleton code, which the tests check);
- per vertex two influences, the bone's parent joint and its child joint, blended along the bone
  (``w_child = BLEND · f`` at fraction ``f`` of the way, so every vertex of the bone moves with its
  parent and the far end partly with the child); an End Site's tube follows its joint alone;
- weights stored as ``float``, normalized ``uint8`` or normalized ``uint16`` (rounded so the
  integers sum to the maximum exactly), joints as ``UNSIGNED_BYTE`` (``UNSIGNED_SHORT`` past 255);
- optionally one morph target (a bulge of every vertex along its ring's normal) and a second
  animation.

Lengths are scaled by ``metres_per_unit`` (the BVH's translations and offsets), so a centimetre BVH
becomes a metre glTF.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

#: Share of the child joint at the far end of a bone.
BLEND = 0.5
#: Vertices around a tube, and rings along a bone.
SIDES, RINGS = 6, 4


def _quat_matrix(xyzw) -> np.ndarray:
    x, y, z, w = xyzw
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rest_worlds(nodes: list) -> tuple[np.ndarray, list]:
    """Rest world 4x4 of every node (T · R · S down the children), and each node's parent."""
    parents = [-1] * len(nodes)
    for i, node in enumerate(nodes):
        for child in node.get("children", []):
            parents[child] = i
    local = []
    for node in nodes:
        m = np.eye(4)
        m[:3, :3] = _quat_matrix(node.get("rotation", [0, 0, 0, 1])) * np.asarray(node.get("scale", [1, 1, 1]))
        m[:3, 3] = node.get("translation", [0, 0, 0])
        local.append(m)
    worlds = [None] * len(nodes)

    def world(i):
        if worlds[i] is None:
            worlds[i] = local[i] if parents[i] < 0 else world(parents[i]) @ local[i]
        return worlds[i]

    return np.array([world(i) for i in range(len(nodes))]), parents


def _tube(start, end, radius, rings=RINGS, sides=SIDES):
    """Vertices (rings x sides, 3) around the segment, their fraction along it, and triangle indices."""
    axis = end - start
    length = np.linalg.norm(axis)
    direction = axis / length if length > 0 else np.array([0.0, 1.0, 0.0])
    helper = np.array([1.0, 0, 0]) if abs(direction[0]) < 0.9 else np.array([0, 0, 1.0])
    u = np.cross(direction, helper)
    u /= np.linalg.norm(u)
    v = np.cross(direction, u)
    fractions = np.linspace(0.0, 1.0, rings)
    angles = 2 * np.pi * np.arange(sides) / sides
    ring = np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v
    points = start + fractions[:, None, None] * axis + radius * ring[None]
    normals = np.broadcast_to(ring[None], points.shape)
    faces = []
    for r in range(rings - 1):
        for s in range(sides):
            a, b = r * sides + s, r * sides + (s + 1) % sides
            faces += [(a, b, a + sides), (b, b + sides, a + sides)]
    return (points.reshape(-1, 3), np.repeat(fractions, sides), normals.reshape(-1, 3), np.array(faces))


def _scaled_asset(bvh_path, metres_per_unit: float):
    import quatanim
    from dataclasses import replace

    asset = quatanim.load(str(bvh_path))
    if metres_per_unit == 1.0:
        return asset
    s = metres_per_unit
    clips = [replace(clip, tracks=[t.replace(values=t.values * s) if t.path == "translation" else t
                                   for t in clip.tracks]) for clip in asset.clips]
    source = replace(asset.source, offsets=asset.source.offsets * s,
                     end_sites={k: np.asarray(v) * s for k, v in asset.source.end_sites.items()})
    return replace(asset, clips=clips, source=source)


def skinned_glb(bvh_path, out_path=None, *, metres_per_unit: float = 1.0, radius: float = 0.03,
                weights: str = "float", morph: bool = False, second_animation: bool = False,
                fps: float | None = None) -> bytes:
    """The GLB bytes of a skinned character around ``bvh_path`` (see the module docstring); written to
    ``out_path`` when given. ``radius`` is the tubes' radius in metres (file units after scaling); ``fps``
    resamples the clip first (``quatanim resample --fps``)."""
    from quatanim.io.gltf.container import serialise, split_glb
    from quatanim.io.gltf.writer import encode

    asset = _scaled_asset(bvh_path, metres_per_unit)
    if fps is not None:
        from dataclasses import replace

        import quatanim

        asset = replace(asset, clips=[quatanim.resample_clip(clip, fps) for clip in asset.clips])
    if second_animation:
        from dataclasses import replace

        clip = asset.clips[0]
        half = clip.time_range[0] + 0.5 * (clip.time_range[1] - clip.time_range[0])
        tail = [t.replace(times=t.times[t.times >= half] - half, values=t.values[t.times >= half])
                for t in clip.tracks]
        asset = replace(asset, clips=[clip, replace(clip, name=f"{clip.name}_tail", tracks=tail)])
    data, _ = encode(asset, "character.glb", "glb")
    json_bytes, binary = split_glb(data, "character.glb")
    document = json.loads(json_bytes)
    binary = bytearray(binary or b"")
    nodes = document["nodes"]
    joint_count = len(nodes)
    for node in nodes:
        node.pop("mesh", None)
    document.pop("meshes", None)
    worlds, parents = rest_worlds(nodes)
    origins = worlds[:, :3, 3]
    names = [node["name"] for node in nodes]
    sites = {names.index(asset.source.names[k]): np.asarray(v, dtype=np.float64)
             for k, v in asset.source.end_sites.items()}
    positions, normals, joints, blend, faces = [], [], [], [], []
    base = 0
    for child in range(joint_count):
        segments = []
        if parents[child] >= 0:
            segments.append((parents[child], child, origins[parents[child]], origins[child]))
        if child in sites:
            segments.append((child, child, origins[child], worlds[child][:3, :3] @ sites[child] + origins[child]))
        for parent, far, start, end in segments:
            if np.linalg.norm(end - start) < 1e-9:
                continue
            points, fractions, ring_normals, triangles = _tube(start, end, radius)
            positions.append(points)
            normals.append(ring_normals)
            share = BLEND * fractions if far != parent else np.zeros_like(fractions)
            influence = np.tile([parent, far, 0, 0], (points.shape[0], 1))
            influence[share == 0, 1] = 0  # the validator: a joint with zero weight is joint 0
            joints.append(influence)
            blend.append(np.stack([1 - share, share, 0 * share, 0 * share], axis=1))
            faces.append(triangles + base)
            base += points.shape[0]
    positions = np.concatenate(positions).astype(np.float32)
    normals = np.concatenate(normals).astype(np.float32)
    joints = np.concatenate(joints)
    blend = np.concatenate(blend)
    faces = np.concatenate(faces).astype(np.uint32 if base > 65535 else np.uint16)
    if weights == "float":
        weight_data, weight_type, normalized = blend.astype(np.float32), 5126, False
    else:
        top, dtype, weight_type = (255, np.uint8, 5121) if weights == "uint8" else (65535, np.uint16, 5123)
        quantised = np.round(blend * top).astype(np.int64)
        quantised[:, 0] = top - quantised[:, 1:].sum(axis=1)
        weight_data, normalized = quantised.astype(dtype), True
    joint_data = joints.astype(np.uint8 if joint_count < 256 else np.uint16)
    joint_type = 5121 if joint_count < 256 else 5123
    inverse = np.linalg.inv(worlds).transpose(0, 2, 1).astype(np.float32)  # column-major

    views, accessors = document.setdefault("bufferViews", []), document.setdefault("accessors", [])

    def add(array: np.ndarray, component: int, kind: str, target=None, normalized_=False, bounds=False) -> int:
        while len(binary) % 4:
            binary.append(0)
        raw = np.ascontiguousarray(array).tobytes()
        view = {"buffer": 0, "byteOffset": len(binary), "byteLength": len(raw)}
        if target:
            view["target"] = target
        views.append(view)
        binary.extend(raw)
        accessor = {"bufferView": len(views) - 1, "componentType": component, "count": int(array.shape[0]),
                    "type": kind}
        if normalized_:
            accessor["normalized"] = True
        if bounds:
            accessor["min"] = [float(v) for v in array.min(axis=0)]
            accessor["max"] = [float(v) for v in array.max(axis=0)]
        accessors.append(accessor)
        return len(accessors) - 1

    attributes = {"POSITION": add(positions, 5126, "VEC3", 34962, bounds=True),
                  "NORMAL": add(normals, 5126, "VEC3", 34962),
                  "JOINTS_0": add(joint_data, joint_type, "VEC4", 34962),
                  "WEIGHTS_0": add(weight_data, weight_type, "VEC4", 34962, normalized)}
    primitive = {"attributes": attributes, "indices": add(faces.reshape(-1, 1), 5125 if faces.dtype == np.uint32
                                                            else 5123, "SCALAR", 34963)}
    mesh = {"name": "body", "primitives": [primitive]}
    if morph:
        bulge = (normals * radius * 0.5).astype(np.float32)
        primitive["targets"] = [{"POSITION": add(bulge, 5126, "VEC3", 34962, bounds=True)}]
        mesh["weights"] = [0.0]
    document["meshes"] = [mesh]
    ibm = add(inverse.reshape(joint_count, 16), 5126, "MAT4")
    roots = [i for i in range(joint_count) if parents[i] < 0]
    document["skins"] = [{"name": "skeleton", "joints": list(range(joint_count)), "inverseBindMatrices": ibm,
                          "skeleton": roots[0]}]
    nodes.append({"name": "body", "mesh": 0, "skin": 0})
    document["scenes"][document.get("scene", 0)]["nodes"].append(len(nodes) - 1)
    if morph:  # a breathing bulge: weights 0 -> 1 -> 0 over the first animation
        clip = asset.clips[0]
        start, end = clip.time_range
        times = np.linspace(start, end, 9).astype(np.float32)
        values = (0.5 - 0.5 * np.cos(2 * np.pi * (times - start) / max(end - start, 1e-9))).astype(np.float32)
        animation = document["animations"][0]
        animation["samplers"].append({"input": add(times[:, None], 5126, "SCALAR", bounds=True),
                                      "output": add(values[:, None], 5126, "SCALAR"), "interpolation": "LINEAR"})
        animation["channels"].append({"sampler": len(animation["samplers"]) - 1,
                                      "target": {"node": len(nodes) - 1, "path": "weights"}})
    document, binary = _compact(document, bytes(binary))
    out = serialise(document, binary, "glb")
    if out_path is not None:
        Path(out_path).write_bytes(out)
    return out


def _compact(document: dict, binary: bytes) -> tuple[dict, bytes]:
    """Drop the accessors and views nothing uses any more (the joints' gizmo mesh), renumbering the rest."""
    used: list[int] = []

    def use(index):
        if index not in used:
            used.append(index)
        return index

    for animation in document.get("animations", []):
        for sampler in animation["samplers"]:
            use(sampler["input"]), use(sampler["output"])
    for mesh in document.get("meshes", []):
        for primitive in mesh["primitives"]:
            for value in primitive["attributes"].values():
                use(value)
            if "indices" in primitive:
                use(primitive["indices"])
            for target in primitive.get("targets", []):
                for value in target.values():
                    use(value)
    for skin in document.get("skins", []):
        if "inverseBindMatrices" in skin:
            use(skin["inverseBindMatrices"])
    accessors = {old: new for new, old in enumerate(sorted(used))}
    views, out = {}, bytearray()
    new_views = []
    for old in sorted(used):
        view_index = document["accessors"][old]["bufferView"]
        if view_index in views:
            continue
        view = dict(document["bufferViews"][view_index])
        start = view.get("byteOffset", 0)
        chunk = binary[start:start + view["byteLength"]]
        while len(out) % 4:
            out.append(0)
        view["byteOffset"] = len(out)
        out.extend(chunk)
        views[view_index] = len(new_views)
        new_views.append(view)
    document["accessors"] = [dict(accessor, bufferView=views[accessor["bufferView"]])
                             for accessor in (document["accessors"][old] for old in sorted(used))]
    document["bufferViews"] = new_views
    for animation in document.get("animations", []):
        for sampler in animation["samplers"]:
            sampler["input"], sampler["output"] = accessors[sampler["input"]], accessors[sampler["output"]]
    for mesh in document.get("meshes", []):
        for primitive in mesh["primitives"]:
            primitive["attributes"] = {k: accessors[v] for k, v in primitive["attributes"].items()}
            if "indices" in primitive:
                primitive["indices"] = accessors[primitive["indices"]]
            primitive["targets"] = [{k: accessors[v] for k, v in t.items()} for t in primitive.get("targets", [])]
            if not primitive["targets"]:
                del primitive["targets"]
    for skin in document.get("skins", []):
        if "inverseBindMatrices" in skin:
            skin["inverseBindMatrices"] = accessors[skin["inverseBindMatrices"]]
    for key in ("materials", "textures", "images", "samplers"):
        if key in document and not any("material" in p for m in document.get("meshes", []) for p in m["primitives"]):
            del document[key]
    return document, bytes(out)


def trim_bvh(text: str, frames: int) -> str:
    """A BVH's text with its first ``frames`` frames only (a shorter real clip for quick tests)."""
    head, _, motion = text.partition("MOTION")
    lines = motion.strip().splitlines()
    count = next(i for i, line in enumerate(lines) if line.strip().lower().startswith("frame time")) + 1
    body = lines[count:count + frames]
    return f"{head}MOTION\nFrames: {len(body)}\n{lines[count - 1]}\n" + "\n".join(body) + "\n"
