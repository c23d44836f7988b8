"""An independent world-space player for glTF 2.0 and BVH, written from the specifications (test-only).

It shares no code with quatanim (it never imports it): the measuring side of ``quatanim compress``
(issue 20), its tests and ``make bench`` use it to see what a Khronos-conformant viewer shows.

What it does, each step as the glTF 2.0 specification words it:

* **Files**: ``.glb`` (12-byte header, a JSON chunk, an optional BIN chunk) and ``.gltf`` (JSON,
  buffers from ``data:`` URIs or files beside it), parsed with :mod:`json` and :mod:`struct`.
* **Accessors** (spec 3.6.2): ``byteOffset`` of view and accessor, ``byteStride`` (tightly packed
  when absent), ``FLOAT``, ``UNSIGNED_INT``, and ``BYTE``/``UNSIGNED_BYTE``/``SHORT``/``UNSIGNED_SHORT``,
  which when ``normalized`` decode as ``max(c / 127, -1)``, ``c / 255``, ``max(c / 32767, -1)``,
  ``c / 65535`` (spec 3.11, "Animations", and 3.6.2.4); sparse accessors (base values or zeros,
  then ``values`` written at ``indices``).
* **Compressed views**: a buffer view with ``EXT_meshopt_compression`` or
  ``KHR_meshopt_compression`` is decoded by meshoptimizer's own JavaScript decoder through
  ``tests/meshopt_node.py`` (:func:`meshopt_node.decode_gltf`). Until that module is on main a
  TEMPORARY FALLBACK decodes through the ``meshopt`` PyPI binding (meshoptimizer's C++ decoder,
  ``meshopt.decode_gltf_buffer``), which reads ``EXT_meshopt_compression``'s version-0 streams; it
  is marked below and goes when ``meshopt_node`` lands.
* **Sampling** (spec Appendix C): the key ``k`` with ``t_k <= t < t_k+1``; before the first key the
  first value, from the last key on the last value (clamping); ``STEP`` holds ``v_k``; ``LINEAR``
  lerps, and for rotations slerps with ``a = arccos(|v_k . v_k+1|)``, ``s = sign(v_k . v_k+1)``,
  ``sin(a (1 - t)) / sin(a) v_k + s sin(a t) / sin(a) v_k+1`` (a lerp when ``a`` is tiny);
  ``CUBICSPLINE`` is the Hermite form with the tangents scaled by ``t_d = t_k+1 - t_k``:
  ``(2t^3 - 3t^2 + 1) v_k + t_d (t^3 - 2t^2 + t) b_k + (-2t^3 + 3t^2) v_k+1 + t_d (t^3 - t^2) a_k+1``.
  Rotations are normalised after every interpolation, as the Khronos sample viewer does (for
  CUBICSPLINE the specification requires it).
* **Nodes** (spec 3.7.3): local ``matrix`` (column-major) or ``T * R * S``; animated paths replace the
  node's own TRS values; ``world = parent_world @ local`` down the ``children`` lists. Every node is
  computed; those in no scene are their own roots.
* **BVH** (Biovision): ``ROOT``/``JOINT``/``End Site`` blocks, ``OFFSET``, ``CHANNELS``; a joint's
  rotation is the product of its axis rotations in the order the file lists the channels
  (``Zrotation Xrotation Yrotation`` is ``Rz @ Rx @ Ry``); position channels replace the offset's
  axes (three.js's ``BVHLoader`` does the same); between frames rotations slerp and positions lerp
  (the frames played as glTF LINEAR keys). An ``End Site`` is a leaf node named
  :func:`end_site_name` of its joint. Frame ``i`` is at ``i * Frame Time``, or at ``i / N`` when the
  ``Frame Time`` written is ``1/N`` rounded to its decimals (quatanim's manual, docs/formats.md "BVH":
  capture tools write ``0.0333333`` for 30 fps), :func:`bvh_frame_times`.

The shell error (ACL's metric) of two transforms ``A`` and ``B`` of a node at a time is
``max over |u| = 1 of |A (D u) - B (D u)|``: the largest distance between the images of a point at
distance ``D`` from the joint (``u`` in the joint's own frame, so for rigid transforms the sphere of
radius ``D`` around the joint origin). It is taken over a Fibonacci sphere (:func:`fibonacci_sphere`)
and, where both transforms are rigid, by the exact maximum derived in :func:`rigid_shell_max`.

API: :func:`load_player`, :class:`Player` (``world``, ``local``, ``node_names``, ``key_times``),
:func:`shell_error`, :func:`max_error`, :func:`p99_error`, :func:`dense_times`,
:func:`shell_upper_bound`.
"""

from __future__ import annotations

import base64
import gzip
import json
import os
import re
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

COMPONENTS = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
#: The divisor of a normalized integer component (spec 3.11); signed ones are clamped at -1.
NORMALIZED = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
MESHOPT = ("EXT_meshopt_compression", "KHR_meshopt_compression")
#: Below this ``sin(a)`` a LINEAR rotation is lerped (then normalised), as the sample viewer does.
SLERP_LERP_BELOW = 1e-6
#: Rigid when ``|L^T L - I|`` and ``|det L - 1|`` are under this (the exact shell maximum applies).
RIGID_TOLERANCE = 1e-6
#: Points on the sphere by default.
SPHERE_POINTS = 256
#: Sphere points (transforms x directions) evaluated at once by :func:`sphere_shell_max`.
SPHERE_BLOCK = 1 << 20
TRS_PATHS = ("translation", "rotation", "scale")
REST = {"translation": (0.0, 0.0, 0.0), "rotation": (0.0, 0.0, 0.0, 1.0), "scale": (1.0, 1.0, 1.0)}


class PlayerError(ValueError):
    """A file the player cannot read (says which file and what)."""


def end_site_name(joint: str) -> str:
    """The node name of a BVH joint's ``End Site`` leaf: ``"<joint>_end"``."""
    return f"{joint}_end"


# --------------------------------------------------------------------------- model


@dataclass
class Channel:
    """One animated path of one node: key ``times`` (K,), ``values`` (K, w) or, for CUBICSPLINE,
    (K, 3, w) as (in-tangent, value, out-tangent); rotations in glTF's (x, y, z, w)."""

    node: int
    path: str
    times: np.ndarray
    values: np.ndarray
    interpolation: str = "LINEAR"


@dataclass
class Player:
    """Nodes (rest TRS or matrix, parents) and animations, played as a viewer does.

    ``world(times, animation)`` -> ``(T, N, 4, 4)`` float64 world matrices (column vectors);
    ``animation=None`` is the rest pose.
    """

    path: str
    node_names: list
    parents: np.ndarray                  # (N,), -1 for a root
    translation: np.ndarray              # (N, 3) rest values
    rotation: np.ndarray                 # (N, 4) x, y, z, w
    scale: np.ndarray                    # (N, 3)
    matrix: dict = field(default_factory=dict)   # node -> (4, 4) for nodes given as a matrix
    animations: list = field(default_factory=list)        # list of list of Channel
    animation_names: list = field(default_factory=list)

    @property
    def order(self) -> list:
        """Node indices, every parent before its children."""
        children = [[] for _ in self.node_names]
        roots = []
        for node, parent in enumerate(self.parents):
            (roots if parent < 0 else children[parent]).append(node)
        order, stack = [], list(reversed(roots))
        while stack:
            node = stack.pop()
            order.append(node)
            stack.extend(reversed(children[node]))
        if len(order) != len(self.node_names):
            raise PlayerError(f"{self.path}: the node hierarchy has a cycle")
        return order

    def channels(self, animation) -> list:
        if animation is None:
            return []
        if not 0 <= animation < len(self.animations):
            raise PlayerError(f"{self.path}: no animation {animation} (it has {len(self.animations)})")
        return self.animations[animation]

    def key_times(self, animation: int = 0) -> np.ndarray:
        """Every key time of the animation's channels, sorted, unique."""
        times = [c.times for c in self.channels(animation)]
        return np.unique(np.concatenate(times)) if times else np.zeros(0)

    def animated_nodes(self, animation: int = 0) -> list:
        return sorted({c.node for c in self.channels(animation) if c.path in TRS_PATHS})

    def local(self, times, animation: int | None = 0) -> dict:
        """``{"translation": (T, N, 3), "rotation": (T, N, 4) xyzw, "scale": (T, N, 3)}`` as played."""
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        out = {path: np.repeat(getattr(self, path)[None], times.size, axis=0) for path in TRS_PATHS}
        for channel in self.channels(animation):
            if channel.path in TRS_PATHS:
                out[channel.path][:, channel.node] = sample(channel, times)
        return out

    def world(self, times, animation: int | None = 0) -> np.ndarray:
        local = self.local(times, animation)
        matrices = trs_matrices(local["translation"], local["rotation"], local["scale"])
        for node, matrix in self.matrix.items():
            if not any(c.node == node and c.path in TRS_PATHS for c in self.channels(animation)):
                matrices[:, node] = matrix
        world = np.empty_like(matrices)
        for node in self.order:
            parent = self.parents[node]
            world[:, node] = matrices[:, node] if parent < 0 else world[:, parent] @ matrices[:, node]
        return world


# --------------------------------------------------------------------------- math from the spec


def quaternion_matrices(xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)`` (x, y, z, w), column vectors."""
    x, y, z, w = np.moveaxis(np.asarray(xyzw, dtype=np.float64), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def trs_matrices(translation, rotation, scale) -> np.ndarray:
    """``T @ R @ S`` as ``(..., 4, 4)``."""
    rotation = np.asarray(rotation, dtype=np.float64)
    shape = rotation.shape[:-1]
    out = np.zeros(shape + (4, 4))
    out[..., :3, :3] = quaternion_matrices(rotation) * np.asarray(scale, dtype=np.float64)[..., None, :]
    out[..., :3, 3] = translation
    out[..., 3, 3] = 1.0
    return out


def _normalise(values: np.ndarray) -> np.ndarray:
    return values / np.linalg.norm(values, axis=-1, keepdims=True)


def sample(channel: Channel, times: np.ndarray) -> np.ndarray:
    """The channel's values at ``times`` (T,), per spec Appendix C; rotations normalised."""
    keys = channel.times
    cubic = channel.interpolation == "CUBICSPLINE"
    points = channel.values[:, 1] if cubic else channel.values
    rotation = channel.path == "rotation"
    if keys.size == 1:
        out = np.repeat(points[:1], times.size, axis=0)
        return _normalise(out) if rotation else out
    k = np.clip(np.searchsorted(keys, times, side="right") - 1, 0, keys.size - 2)
    t_d = keys[k + 1] - keys[k]
    t = np.clip((times - keys[k]) / t_d, 0.0, 1.0)[:, None]    # 0 before the first key, 1 after the last
    v0, v1 = points[k], points[k + 1]
    if channel.interpolation == "STEP":
        out = np.where(t >= 1.0, v1, v0)
    elif cubic:
        b0, a1 = channel.values[k, 2], channel.values[k + 1, 0]
        t2, t3 = t * t, t * t * t
        out = ((2 * t3 - 3 * t2 + 1) * v0 + t_d[:, None] * (t3 - 2 * t2 + t) * b0
               + (-2 * t3 + 3 * t2) * v1 + t_d[:, None] * (t3 - t2) * a1)
    elif rotation:
        dot = np.sum(v0 * v1, axis=-1, keepdims=True)
        s = np.where(dot < 0, -1.0, 1.0)
        a = np.arccos(np.clip(np.abs(dot), 0.0, 1.0))
        sin_a = np.sin(a)
        tiny = sin_a < SLERP_LERP_BELOW
        safe = np.where(tiny, 1.0, sin_a)
        w0 = np.where(tiny, 1.0 - t, np.sin(a * (1.0 - t)) / safe)
        w1 = np.where(tiny, t, np.sin(a * t) / safe)
        out = w0 * v0 + s * w1 * v1
    else:
        out = (1.0 - t) * v0 + t * v1
    return _normalise(out) if rotation else out


# --------------------------------------------------------------------------- glTF files


def read_gltf(path: str) -> tuple:
    """``(document, buffers: list of bytes or None)`` of a .gltf or .glb file."""
    data = Path(path).read_bytes()
    binary = None
    if data[:4] == b"glTF":
        version, length = struct.unpack_from("<II", data, 4)
        if version != 2:
            raise PlayerError(f"{path}: GLB version {version}; expected 2")
        offset, document = 12, None
        while offset + 8 <= min(length, len(data)):
            chunk_length, chunk_type = struct.unpack_from("<II", data, offset)
            chunk = data[offset + 8:offset + 8 + chunk_length]
            if chunk_type == 0x4E4F534A:
                document = json.loads(chunk)
            elif chunk_type == 0x004E4942 and binary is None:
                binary = chunk
            offset += 8 + chunk_length + (-chunk_length % 4)
        if document is None:
            raise PlayerError(f"{path}: GLB without a JSON chunk")
    else:
        document = json.loads(data)
    buffers = []
    for index, buffer in enumerate(document.get("buffers", [])):
        uri = buffer.get("uri")
        if uri is None:
            buffers.append(binary if index == 0 else None)     # None: a meshopt fallback buffer
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            from urllib.parse import unquote
            buffers.append((Path(path).parent / unquote(uri)).read_bytes())
    return document, buffers


def _meshopt_views(path: str, document: dict, buffers: list) -> dict:
    """``{view index: decoded bytes}`` of the meshopt-compressed views."""
    if not any(MESHOPT[0] in (v.get("extensions") or {}) or MESHOPT[1] in (v.get("extensions") or {})
               for v in document.get("bufferViews", [])):
        return {}
    try:
        import meshopt_node
    except ImportError:
        meshopt_node = None
    if meshopt_node is not None:
        return {int(k): bytes(v) for k, v in meshopt_node.decode_gltf(str(path)).items()}
    # TEMPORARY FALLBACK until tests/meshopt_node.py (meshoptimizer's JS decoder) is on main: the
    # meshopt PyPI binding (meshoptimizer's C++ decoder, version-0 streams).
    import meshopt

    warnings.warn("world_player: tests/meshopt_node.py is missing; decoding meshopt views with the meshopt "
                  "PyPI binding (temporary fallback)", stacklevel=3)
    decoded = {}
    for index, view in enumerate(document["bufferViews"]):
        extensions = view.get("extensions") or {}
        extension = extensions.get(MESHOPT[0]) or extensions.get(MESHOPT[1])
        if extension is None:
            continue
        source = buffers[extension["buffer"]]
        start = extension.get("byteOffset", 0)
        array = meshopt.decode_gltf_buffer(source[start:start + extension["byteLength"]], extension["count"],
                                           extension["byteStride"], extension["mode"], extension.get("filter"))
        decoded[index] = np.ascontiguousarray(array).tobytes()
    return decoded


def read_accessor(document: dict, buffers: list, views: dict, index: int) -> np.ndarray:
    """Accessor ``index`` as float64 ``(count, width)``: strides, normalization, sparse (spec 3.6.2)."""
    accessor = document["accessors"][index]
    component, width, count = accessor["componentType"], WIDTHS[accessor["type"]], accessor["count"]
    if "bufferView" in accessor:
        values = _strided(document, buffers, views, accessor["bufferView"], accessor.get("byteOffset", 0),
                          component, width, count)
    else:
        values = np.zeros((count, width))
    sparse = accessor.get("sparse")
    if sparse:
        where = _strided(document, buffers, views, sparse["indices"]["bufferView"],
                         sparse["indices"].get("byteOffset", 0), sparse["indices"]["componentType"], 1,
                         sparse["count"], tight=True)[:, 0].astype(np.int64)
        replacement = _strided(document, buffers, views, sparse["values"]["bufferView"],
                               sparse["values"].get("byteOffset", 0), component, width, sparse["count"], tight=True)
        values = values.copy()
        values[where] = replacement
    if accessor.get("normalized"):
        values = np.maximum(values / NORMALIZED[component], -1.0)
    return values


def _strided(document, buffers, views, view_index, offset, component, width, count, tight=False) -> np.ndarray:
    """``count`` elements of ``width`` raw components (as float64) from a view, honouring byteStride."""
    view = document["bufferViews"][view_index]
    dtype = np.dtype(COMPONENTS[component])
    if view_index in views:
        data, base = views[view_index], 0
    else:
        data, base = buffers[view["buffer"]], view.get("byteOffset", 0)
        if data is None:
            raise PlayerError(f"bufferView {view_index}: its buffer has no data")
    stride = (None if tight else view.get("byteStride")) or dtype.itemsize * width
    if count == 0:
        return np.zeros((0, width))
    start = base + offset
    span = (count - 1) * stride + dtype.itemsize * width
    if start + span > len(data):
        raise PlayerError(f"bufferView {view_index}: {count} elements of {width} x {dtype} at stride {stride} "
                          f"need {start + span} bytes; the data has {len(data)}")
    raw = np.frombuffer(data, np.uint8, count=span, offset=start)
    rows = np.lib.stride_tricks.as_strided(raw, shape=(count, dtype.itemsize * width), strides=(stride, 1))
    return np.ascontiguousarray(rows).view(dtype).reshape(count, width).astype(np.float64)


_POINTER = re.compile(r"^/nodes/(\d+)/(translation|rotation|scale)$")


def _gltf_player(path: str) -> Player:
    document, buffers = read_gltf(path)
    views = _meshopt_views(path, document, buffers)
    nodes = document.get("nodes", [])
    count = len(nodes)
    parents = np.full(count, -1, dtype=np.int64)
    for index, node in enumerate(nodes):
        for child in node.get("children", []):
            if parents[child] >= 0:
                raise PlayerError(f"{path}: node {child} has two parents")
            parents[child] = index
    rest = {p: np.array([node.get(p, REST[p]) for node in nodes], dtype=np.float64).reshape(count, len(REST[p]))
            for p in TRS_PATHS}
    matrix = {i: np.asarray(n["matrix"], dtype=np.float64).reshape(4, 4).T for i, n in enumerate(nodes) if "matrix" in n}
    names = [node.get("name", f"node_{i}") for i, node in enumerate(nodes)]
    animations, animation_names = [], []
    cache: dict = {}

    def accessor(index):
        if index not in cache:
            cache[index] = read_accessor(document, buffers, views, index)
        return cache[index]

    for number, animation in enumerate(document.get("animations", [])):
        channels = []
        for channel in animation["channels"]:
            sampler = animation["samplers"][channel["sampler"]]
            target = channel["target"]
            node, target_path = target.get("node"), target["path"]
            if target_path == "pointer":
                match = _POINTER.match(((target.get("extensions") or {}).get("KHR_animation_pointer") or {})
                                       .get("pointer", ""))
                if not match:
                    continue
                node, target_path = int(match.group(1)), match.group(2)
            if target_path not in TRS_PATHS or node is None:
                continue
            interpolation = sampler.get("interpolation", "LINEAR")
            times = accessor(sampler["input"])[:, 0]
            values = accessor(sampler["output"])
            if interpolation == "CUBICSPLINE":
                values = values.reshape(times.size, 3, values.shape[-1])
            channels.append(Channel(node, target_path, times, values, interpolation))
        animations.append(channels)
        animation_names.append(animation.get("name", f"animation_{number}"))
    return Player(str(path), names, parents, rest["translation"], rest["rotation"], rest["scale"], matrix,
                  animations, animation_names)


# --------------------------------------------------------------------------- BVH files


def bvh_frame_times(frames: int, frame_time: str) -> np.ndarray:
    """The times of ``frames`` BVH frames whose ``Frame Time`` is written ``frame_time``.

    ``i / N`` when the text is ``1/N`` for an integer ``N`` rounded to the decimals written (within
    half a unit of its last digit, in exact rationals; the nearer ``N`` if two are), else
    ``i * Frame Time``: ``"0.0333333"`` is 1/30, ``"0.0417"`` 1/24, ``"0.0334"`` no ``1/N``.
    """
    from fractions import Fraction

    written = Fraction(frame_time)
    decimals = len(frame_time.partition(".")[2]) if "." in frame_time and "e" not in frame_time.lower() else 0
    if decimals and written > 0:
        half_unit = Fraction(1, 2 * 10 ** decimals)
        near = int(1 / written)
        rates = [n for n in (near, near + 1) if n >= 1 and abs(Fraction(1, n) - written) <= half_unit]
        if rates:
            rate = min(rates, key=lambda n: abs(Fraction(1, n) - written))
            return np.arange(frames) / rate
    return np.arange(frames) * float(frame_time)


def _axis_quaternions(axis: str, degrees: np.ndarray) -> np.ndarray:
    """(x, y, z, w) of rotations by ``degrees`` about the X, Y or Z axis."""
    half = np.radians(degrees) / 2.0
    out = np.zeros(degrees.shape + (4,))
    out[..., "XYZ".index(axis)] = np.sin(half)
    out[..., 3] = np.cos(half)
    return out


def _multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (x, y, z, w) quaternions: the rotation ``a`` after ``b``."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def _bvh_player(path: str, text: str) -> Player:
    words = text.split()
    try:
        motion = words.index("MOTION")
    except ValueError:
        raise PlayerError(f"{path}: no MOTION section") from None
    names, parents, offsets, channels = [], [], [], []
    stack, i, pending = [], 0, None
    while i < motion:
        word = words[i]
        if word in ("ROOT", "JOINT"):
            pending = (words[i + 1], stack[-1] if stack else -1, True)
            i += 2
        elif word == "End":
            pending = (end_site_name(names[stack[-1]]), stack[-1], False)
            i += 2
        elif word == "{":
            if pending is not None:
                names.append(pending[0])
                parents.append(pending[1])
                offsets.append((0.0, 0.0, 0.0))
                channels.append([])
                stack.append(len(names) - 1)
                pending = None
            i += 1
        elif word == "}":
            stack.pop()
            i += 1
        elif word == "OFFSET":
            offsets[stack[-1]] = tuple(float(v) for v in words[i + 1:i + 4])
            i += 4
        elif word == "CHANNELS":
            n = int(words[i + 1])
            channels[stack[-1]] = words[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    frames = int(words[motion + 2])
    frame_time = words[motion + 5]
    width = sum(len(c) for c in channels)
    data = np.array(words[motion + 6:motion + 6 + frames * width], dtype=np.float64).reshape(frames, width)
    times = bvh_frame_times(frames, frame_time)
    offsets = np.array(offsets, dtype=np.float64)
    count = len(names)
    rotation_rest = np.tile([0.0, 0.0, 0.0, 1.0], (count, 1))
    animation, column = [], 0
    for joint, joint_channels in enumerate(channels):
        quat, position = None, None
        for name in joint_channels:
            values = data[:, column]
            column += 1
            kind, axis = name[1:].lower(), name[0].upper()
            if kind == "rotation":
                step = _axis_quaternions(axis, values)
                quat = step if quat is None else _multiply(quat, step)
            elif kind == "position":
                if position is None:
                    position = np.repeat(offsets[joint][None], frames, axis=0)
                position[:, "XYZ".index(axis)] = values
        if position is not None:
            animation.append(Channel(joint, "translation", times, position, "LINEAR"))
        if quat is not None:
            animation.append(Channel(joint, "rotation", times, quat, "LINEAR"))
    return Player(str(path), names, np.array(parents, dtype=np.int64), offsets, rotation_rest, np.ones((count, 3)),
                  {}, [animation], [Path(path).name.split(".")[0]])


def load_player(path) -> Player:
    """A :class:`Player` for a .gltf, .glb, .bvh or gzip-compressed .bvh.gz file."""
    path = os.fspath(path)
    if path.lower().endswith((".bvh", ".bvh.gz")):
        raw = Path(path).read_bytes()
        text = (gzip.decompress(raw) if raw[:2] == b"\x1f\x8b" else raw).decode("utf-8", errors="replace")
        return _bvh_player(path, text)
    return _gltf_player(path)


# --------------------------------------------------------------------------- shell error


def fibonacci_sphere(count: int = SPHERE_POINTS) -> np.ndarray:
    """``(count, 3)`` unit vectors spread evenly over the sphere (the golden-angle spiral)."""
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


def rigid_shell_max(a: np.ndarray, b: np.ndarray, shell: float) -> np.ndarray:
    """Exact ``max |A(D u) - B(D u)|`` over unit ``u`` for rigid 4x4 ``a``, ``b`` ``(..., 4, 4)``.

    Derivation: with ``R = R_b^T R_a`` (a rotation by ``theta`` about the unit axis ``n``) and
    ``c = R_b^T (t_a - t_b)``, ``|A(Du) - B(Du)| = |D (R - I) u + c|`` (``R_b`` keeps lengths). ``R - I``
    maps ``u``'s component ``u_p`` across ``n`` to ``2 sin(theta/2) Q u_p`` with ``Q`` a rotation about
    ``n`` (by ``pi/2 + theta/2``) and kills the component along ``n``; so, writing ``c = c_p + c_n n``,
    the squared distance is ``|2 D sin(theta/2) Q u_p + c_p|^2 + c_n^2``, largest for ``|u_p| = 1`` with
    ``Q u_p`` along ``c_p``: ``sqrt((2 D sin(theta/2) + |c_p|)^2 + c_n^2)``. Checks: ``theta = 0`` gives
    ``|t_a - t_b|``; equal origins give ``2 D sin(theta/2)``.
    """
    ra, rb = a[..., :3, :3], b[..., :3, :3]
    relative = np.swapaxes(rb, -1, -2) @ ra
    c = np.einsum("...ji,...j->...i", rb, a[..., :3, 3] - b[..., :3, 3])
    # axis * 2 sin(theta) from the antisymmetric part; cos(theta) from the trace
    axis = np.stack([relative[..., 2, 1] - relative[..., 1, 2], relative[..., 0, 2] - relative[..., 2, 0],
                     relative[..., 1, 0] - relative[..., 0, 1]], axis=-1)
    cos = np.clip((np.trace(relative, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    # 2 sin(theta/2) = |R_a - R_b|_F / sqrt 2 (R - I has singular values 2 sin(theta/2) twice and 0):
    # straight from the entries' differences, without the cancellation of sqrt(1 - cos) near 0
    two_sin_half = np.linalg.norm(ra - rb, axis=(-2, -1)) / np.sqrt(2.0)
    length = np.linalg.norm(axis, axis=-1, keepdims=True)
    n = np.where(length > 1e-12, axis / np.where(length > 1e-12, length, 1.0), 0.0)
    # theta within ~1e-6 of pi: the antisymmetric part is too small to give the axis accurately
    near_pi = (length[..., 0] <= 2e-6) & (cos < 0)
    if np.any(near_pi):   # theta ~ pi: the axis is the eigenvector of R + I (a column of R + I)
        plus = relative[near_pi] + np.eye(3)
        column = np.argmax(np.linalg.norm(plus, axis=-2), axis=-1)
        picked = plus[np.arange(plus.shape[0]), :, column]
        n[near_pi] = picked / np.linalg.norm(picked, axis=-1, keepdims=True)
    c_n = np.sum(c * n, axis=-1)
    c_p = np.linalg.norm(c - c_n[..., None] * n, axis=-1)
    return np.sqrt((shell * two_sin_half + c_p) ** 2 + c_n ** 2)


def is_rigid(matrices: np.ndarray, tolerance: float = RIGID_TOLERANCE) -> np.ndarray:
    linear = matrices[..., :3, :3]
    gram = np.swapaxes(linear, -1, -2) @ linear
    return (np.max(np.abs(gram - np.eye(3)), axis=(-2, -1)) < tolerance) & (np.abs(np.linalg.det(linear) - 1.0) < tolerance)


def sphere_shell_max(a: np.ndarray, b: np.ndarray, shell: float, directions: np.ndarray | None = None) -> np.ndarray:
    """``max |A(D u) - B(D u)|`` over the given unit ``directions`` (default: a Fibonacci sphere)."""
    directions = fibonacci_sphere() if directions is None else directions
    shape = np.broadcast_shapes(a.shape, b.shape)[:-2]
    difference = np.broadcast_to(a[..., :3, :3] - b[..., :3, :3], shape + (3, 3)).reshape(-1, 3, 3)
    offset = np.broadcast_to(a[..., :3, 3] - b[..., :3, 3], shape + (3,)).reshape(-1, 3)
    out = np.empty(difference.shape[0])
    block = max(1, SPHERE_BLOCK // len(directions))     # bounded memory: block x points x 3 at a time
    for start in range(0, out.size, block):
        moved = np.einsum("nij,pj->npi", difference[start:start + block], shell * directions)
        moved += offset[start:start + block, None, :]
        out[start:start + block] = np.sqrt(np.max(np.einsum("npi,npi->np", moved, moved), axis=-1))
    return out.reshape(shape)


def shell_upper_bound(a: np.ndarray, b: np.ndarray, shell: float) -> np.ndarray:
    """``D sigma_max(L_a - L_b) + |t_a - t_b|``, never below the shell error (triangle inequality)."""
    sigma = np.linalg.norm(a[..., :3, :3] - b[..., :3, :3], ord=2, axis=(-2, -1))
    return shell * sigma + np.linalg.norm(a[..., :3, 3] - b[..., :3, 3], axis=-1)


def shell_distance(a: np.ndarray, b: np.ndarray, shell: float, directions: np.ndarray | None = None) -> np.ndarray:
    """The shell error of transforms ``a``, ``b`` ``(..., 4, 4)``: the exact maximum where both are
    rigid, else (and never less than) the maximum over the sphere directions."""
    sampled = sphere_shell_max(a, b, shell, directions)
    rigid = is_rigid(a) & is_rigid(b)
    if np.any(rigid):
        sampled = np.where(rigid, np.maximum(sampled, rigid_shell_max(a, b, shell)), sampled)
    return sampled


def shell_error(player_a: Player, player_b: Player, times, shell: float, animation_a: int | None = 0,
                animation_b: int | None = 0, match: str = "name", directions: np.ndarray | None = None) -> dict:
    """``{node name: (T,) shell errors}`` between the two players' world transforms at ``times``.

    ``match="name"`` pairs nodes by name (names must be unique in each file; nodes in only one file
    are left out), ``match="index"`` by index (the longer file's extra nodes are left out).
    """
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    if match == "name":
        for player in (player_a, player_b):
            if len(set(player.node_names)) != len(player.node_names):
                raise PlayerError(f"{player.path}: node names are not unique; use match='index'")
        where_b = {name: i for i, name in enumerate(player_b.node_names)}
        pairs = [(name, i, where_b[name]) for i, name in enumerate(player_a.node_names) if name in where_b]
    elif match == "index":
        count = min(len(player_a.node_names), len(player_b.node_names))
        pairs = [(player_a.node_names[i], i, i) for i in range(count)]
    else:
        raise ValueError(f"match={match!r}; expected 'name' or 'index'")
    world_a = player_a.world(times, animation_a)
    world_b = player_b.world(times, animation_b)
    if not pairs:
        return {}
    ia = np.array([p[1] for p in pairs])
    ib = np.array([p[2] for p in pairs])
    distances = shell_distance(world_a[:, ia], world_b[:, ib], shell, directions)
    return {name: distances[:, k] for k, (name, _, _) in enumerate(pairs)}


def max_error(errors: dict) -> tuple:
    """``(node, value, time index)`` of the largest error (``(None, 0.0, None)`` when empty)."""
    best = (None, 0.0, None)
    for node, values in errors.items():
        if values.size and float(values.max()) > best[1]:
            best = (node, float(values.max()), int(values.argmax()))
    return best


def p99_error(errors: dict) -> float:
    """The 99th percentile over every (node, time) error, pooled."""
    values = [v for v in errors.values() if v.size]
    return float(np.percentile(np.concatenate(values), 99)) if values else 0.0


def dense_times(key_times, inner: int = 3) -> np.ndarray:
    """The keys and ``inner`` evenly spaced points inside each key interval, sorted."""
    key_times = np.unique(np.asarray(key_times, dtype=np.float64))
    if key_times.size < 2:
        return key_times
    fractions = np.arange(1, inner + 1) / (inner + 1)
    inside = key_times[:-1, None] + np.diff(key_times)[:, None] * fractions[None, :]
    return np.unique(np.concatenate([key_times, inside.ravel()]))
