"""An independent glTF animation evaluator, written straight from the glTF 2.0 specification.

Test-only. It shares no code with quatanim: it reads the file with pygltflib, decodes
accessors with plain ``struct``-free numpy in the simplest possible way (one element at a
time where that is clearer), keeps glTF's ``(x, y, z, w)`` order, and evaluates samplers
with the formulas of Appendix C ("Animation Sampler Interpolation Modes"):

* find ``k`` with ``t_k <= t_c < t_{k+1}`` by binary search; clamp outside the key range;
* STEP: ``v_k``;
* LINEAR (not rotation): ``(1 - t) v_k + t v_{k+1}``;
* LINEAR rotation: ``a = arccos(|v_k . v_{k+1}|)``, ``s = sign(v_k . v_{k+1})``,
  ``v_t = sin(a (1 - t)) / sin(a) v_k + s sin(a t) / sin(a) v_{k+1}`` (lerp when ``a`` is ~0);
* CUBICSPLINE: ``(2t^3 - 3t^2 + 1) v_k + t_d (t^3 - 2t^2 + t) b_k + (-2t^3 + 3t^2) v_{k+1}
  + t_d (t^3 - t^2) a_{k+1}``, normalised for rotations;

with ``t_d = t_{k+1} - t_k`` and ``t = (t_c - t_k) / t_d``.
"""

from __future__ import annotations

import bisect
import json
import os
import re
from dataclasses import dataclass

import numpy as np
import pygltflib

_DTYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def load(path: str) -> pygltflib.GLTF2:
    return pygltflib.GLTF2().load(path)


def _view_bytes(gltf: pygltflib.GLTF2, index: int, base_dir: str) -> tuple[bytes, int]:
    """``(bytes holding bufferViews[index], offset of the view in them)``.

    A view compressed with EXT_meshopt_compression or KHR_meshopt_compression is decoded by the
    ``meshopt`` PyPI binding of meshoptimizer itself (the C++ decoder), an oracle independent of
    quatanim's NumPy decoder.
    """
    view = gltf.bufferViews[index]
    extensions = view.extensions or {}
    extension = extensions.get("EXT_meshopt_compression") or extensions.get("KHR_meshopt_compression")
    if extension is None:
        return _buffer_bytes(gltf, view.buffer, base_dir), view.byteOffset or 0
    import meshopt

    data = _buffer_bytes(gltf, extension["buffer"], base_dir)
    start = extension.get("byteOffset", 0)
    decoded = meshopt.decode_gltf_buffer(data[start:start + extension["byteLength"]], extension["count"],
                                         extension["byteStride"], extension["mode"], extension.get("filter"))
    return np.ascontiguousarray(decoded).tobytes(), 0


def _buffer_bytes(gltf: pygltflib.GLTF2, index: int, base_dir: str) -> bytes:
    buffer = gltf.buffers[index]
    if buffer.uri is None:
        return gltf.binary_blob()
    if buffer.uri.startswith("data:"):
        import base64

        return base64.b64decode(buffer.uri.split(",", 1)[1])
    with open(os.path.join(base_dir, buffer.uri), "rb") as stream:
        return stream.read()


def accessor(gltf: pygltflib.GLTF2, index: int, base_dir: str) -> np.ndarray:
    """Decode an accessor to float64 ``(count, width)``: element by element, as the spec describes."""
    acc = gltf.accessors[index]
    dtype = np.dtype(_DTYPES[acc.componentType])
    width = _WIDTHS[acc.type]
    out = np.zeros((acc.count, width))
    if acc.bufferView is not None:
        view = gltf.bufferViews[acc.bufferView]
        data, view_offset = _view_bytes(gltf, acc.bufferView, base_dir)
        element = dtype.itemsize * width
        stride = view.byteStride or element
        start = view_offset + (acc.byteOffset or 0)
        for i in range(acc.count):
            at = start + i * stride
            out[i] = np.frombuffer(data[at:at + element], dtype=dtype)
    if acc.sparse is not None:
        sparse = acc.sparse
        index_dtype = np.dtype(_DTYPES[sparse.indices.componentType])
        data, view_offset = _view_bytes(gltf, sparse.indices.bufferView, base_dir)
        at = view_offset + (sparse.indices.byteOffset or 0)
        positions = np.frombuffer(data[at:at + sparse.count * index_dtype.itemsize], dtype=index_dtype)
        data, view_offset = _view_bytes(gltf, sparse.values.bufferView, base_dir)
        at = view_offset + (sparse.values.byteOffset or 0)
        values = np.frombuffer(data[at:at + sparse.count * width * dtype.itemsize], dtype=dtype).reshape(-1, width)
        for position, value in zip(positions, values):
            out[int(position)] = value
    if acc.normalized:
        if acc.componentType == 5120:
            out = np.maximum(out / 127.0, -1.0)
        elif acc.componentType == 5122:
            out = np.maximum(out / 32767.0, -1.0)
        elif acc.componentType == 5121:
            out = out / 255.0
        elif acc.componentType == 5123:
            out = out / 65535.0
    return out


@dataclass
class Sampler:
    """One channel's sampler as stored: ``outputs`` in glTF order (xyzw for rotations)."""

    node: int | None
    path: str  # a node path, or "pointer" for a KHR_animation_pointer to another property
    interpolation: str
    times: np.ndarray
    outputs: np.ndarray  # (n, k) or, for CUBICSPLINE, (n, 3, k): in-tangent, value, out-tangent
    pointer: str | None = None

    def __call__(self, t_c: float) -> np.ndarray:
        return evaluate(self, t_c)


def samplers(path: str, animation: int) -> list[Sampler]:
    """The node channels of ``animations[animation]`` in channel order, and KHR_animation_pointer channels
    to node properties or to other numbers and vectors of the file."""
    gltf = load(path)
    base_dir = os.path.dirname(os.path.abspath(path))
    result = []
    anim = gltf.animations[animation]
    document = json.loads(gltf.to_json())
    for channel in anim.channels:
        node, path, pointer = channel.target.node, channel.target.path, None
        if path == "pointer":
            pointer = ((channel.target.extensions or {}).get("KHR_animation_pointer") or {}).get("pointer", "")
            match = re.fullmatch(r"/nodes/(\d+)/(translation|rotation|scale|weights)", pointer)
            if match and int(match.group(1)) < len(gltf.nodes):
                node, path = int(match.group(1)), match.group(2)
            elif not _is_number_or_vector(document, pointer):
                continue
        elif node is None or path not in ("translation", "rotation", "scale", "weights"):
            continue
        sampler = anim.samplers[channel.sampler]
        times = accessor(gltf, sampler.input, base_dir)[:, 0]
        outputs = accessor(gltf, sampler.output, base_dir)
        n = len(times)
        per_key = 3 if sampler.interpolation == "CUBICSPLINE" else 1
        outputs = outputs.reshape(n, per_key, -1)
        if per_key == 1:
            outputs = outputs[:, 0]
        result.append(Sampler(None if path == "pointer" else node, path, sampler.interpolation or "LINEAR", times,
                              outputs, pointer))
    return result


def _is_number_or_vector(document: dict, pointer: str) -> bool:
    """True when the JSON pointer designates a number or an array of 2-4 numbers in the document."""
    value = document
    for token in pointer.split("/")[1:]:
        token = token.replace("~1", "/").replace("~0", "~")
        if isinstance(value, dict) and token in value:
            value = value[token]
        elif isinstance(value, list) and token.isdigit() and int(token) < len(value):
            value = value[int(token)]
        else:
            return False
    numbers = value if isinstance(value, list) and 2 <= len(value) <= 4 else [value]
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in numbers)


def evaluate(sampler: Sampler, t_c: float) -> np.ndarray:
    """The sampler's value at time ``t_c`` (one time: the reference is kept scalar on purpose)."""
    times = sampler.times
    cubic = sampler.interpolation == "CUBICSPLINE"
    values = sampler.outputs[:, 1] if cubic else sampler.outputs
    if t_c <= times[0]:
        return values[0].copy()
    if t_c >= times[-1]:
        return values[-1].copy()
    k = bisect.bisect_right(list(times), t_c) - 1  # t_k <= t_c < t_{k+1}
    if t_c == times[k]:
        return values[k].copy()  # a requested time that exists is used as-is
    t_d = times[k + 1] - times[k]
    t = (t_c - times[k]) / t_d
    if sampler.interpolation == "STEP":
        return values[k].copy()
    if sampler.interpolation == "LINEAR":
        if sampler.path != "rotation":
            return (1 - t) * values[k] + t * values[k + 1]
        d = float(np.dot(values[k], values[k + 1]))
        a = np.arccos(min(1.0, abs(d)))
        s = 1.0 if d >= 0 else -1.0
        if a < 1e-6:
            v = (1 - t) * values[k] + s * t * values[k + 1]
            return v / np.linalg.norm(v)
        return np.sin(a * (1 - t)) / np.sin(a) * values[k] + s * np.sin(a * t) / np.sin(a) * values[k + 1]
    # CUBICSPLINE
    v_k, b_k = sampler.outputs[k, 1], sampler.outputs[k, 2]
    a_k1, v_k1 = sampler.outputs[k + 1, 0], sampler.outputs[k + 1, 1]
    v = ((2 * t**3 - 3 * t**2 + 1) * v_k + t_d * (t**3 - 2 * t**2 + t) * b_k
         + (-2 * t**3 + 3 * t**2) * v_k1 + t_d * (t**3 - t**2) * a_k1)
    if sampler.path == "rotation":
        v = v / np.linalg.norm(v)
    return v


def evaluate_many(sampler: Sampler, times) -> np.ndarray:
    return np.array([evaluate(sampler, float(t)) for t in times])


def xyzw_to_wxyz(q) -> np.ndarray:
    q = np.asarray(q)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def same_rotation(p, q, atol: float) -> bool:
    """True when unit quaternions ``p`` and ``q`` (same order) agree up to sign within ``atol``."""
    p, q = np.asarray(p, dtype=np.float64), np.asarray(q, dtype=np.float64)
    error = np.minimum(np.abs(p - q).max(axis=-1), np.abs(p + q).max(axis=-1))
    return bool(np.all(error <= atol))
