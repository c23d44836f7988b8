"""Animation samplers as glTF stores them: what the writer and the rewriter both write.

:class:`AnimationData` turns tracks into samplers: key times as float32 input
accessors (shared between tracks with equal times), outputs as float32 or
normalized integers (:func:`quantize_rotations`), optionally through meshopt's
QUATERNION filter, placed in buffer views by :meth:`AnimationData.finish`.
:mod:`.writer` uses it for a new asset, :mod:`.rewriter` for the changed
animations of a glTF input; both re-export nothing of each other.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..._log import get_logger
from ...errors import IgnoredDataWarning, InputError, RenormalizedWarning
from ... import quantize as _quantize
from ...track import Track
from . import meshopt
from .container import PLACEHOLDER, Blob, Placeholder
from .spec import (COMPONENT_DTYPES, FLOAT, FLOAT32_MAX, NORMALIZED_DIVISORS, PATH_TYPES, SIGNED_TYPES, WXYZ_TO_XYZW,
                   XYZW_TO_WXYZ)

logger = get_logger(__name__)

#: Bits per component of rotations stored through meshopt's QUATERNION filter.
MESHOPT_QUATERNION_BITS = 16
#: A bound on the rotation angle (radians) the QUATERNION filter moves a unit quaternion: three
#: components rounded to 16-bit integers scaled by sqrt(2), the fourth recomputed, all four
#: rounded again to normalized SHORT (chord < 2/32767 including the renormalisation players do).
MESHOPT_ROTATION_ERROR = 4.0 * float(np.arcsin(1.0 / 32767.0))
#: What a decoded key's norm ``s`` adds for a player that composes it as decoded (three.js: ``s² R + (1 - s²) I``,
#: which moves a point ``r`` away by up to ``|1 - s²| |R - I| r <= 2 |1 - s²| r``): the four components are
#: rounded to 1/32767 each, so ``|s - 1| <= 1/32767`` and ``2 |1 - s²| <= 4.0001 / 32767``.
MESHOPT_NORM_ERROR = 4.0001 / 32767.0

#: ``quantize`` option -> (componentType, dtype, largest magnitude).
QUANTIZE = {"int16": (5122, "<i2", 32767), "int8": (5120, "<i1", 127)}
#: LINEAR/STEP rotation values further than this from unit length are normalised with a warning.
UNIT_TOLERANCE = 1e-3


def quantize_rotations(quats, quantize: str) -> np.ndarray:
    """Round unit quaternions to normalized ``int16``/``int8`` (see :func:`quatanim.quantize.quantize_rotations`)."""
    return _quantize.quantize_rotations(quats, quantize).astype(QUANTIZE[quantize][1])


def dequantize(values, component_type: int) -> np.ndarray:
    """Decode normalized integers as glTF specifies (``max(c / 127, -1)``, ``c / 255``, ...)."""
    decoded = np.asarray(values, dtype=np.float64) / NORMALIZED_DIVISORS[component_type]
    return np.maximum(decoded, -1.0) if component_type in SIGNED_TYPES else decoded


def quantized(quats, quantize: str | None) -> np.ndarray:
    """The rotations a viewer decodes after :func:`write` stores ``quats`` with ``quantize``.

    Parameters
    ----------
    quats : array_like, shape (n, 4)
        Unit quaternions ``(w, x, y, z)``.
    quantize : {None, "int16", "int8"}

    Returns
    -------
    ndarray, shape (n, 4)
        ``(w, x, y, z)``; float32-rounded for ``None``.
    """
    quats = np.asarray(quats, dtype=np.float64)
    if quantize is None:
        return quats.astype(np.float32).astype(np.float64)
    component = QUANTIZE[quantize][0]
    xyzw = quats[..., WXYZ_TO_XYZW].reshape(-1, 4)
    return dequantize(quantize_rotations(xyzw, quantize), component)[:, XYZW_TO_WXYZ].reshape(quats.shape)


def output_type(track: Track) -> str:
    """The accessor type of a track's sampler output: by path, or by width for ``pointer`` tracks."""
    if track.path == "pointer":
        return "SCALAR" if track.values.shape[1] == 1 else f"VEC{track.values.shape[1]}"
    return PATH_TYPES[track.path]


class AnimationData:
    """Writes samplers for tracks: accessors appended to a document, bytes to a pending block.

    All new accessors of one animation go into one buffer view (each accessor
    4-byte aligned); :meth:`finish` places that view in the output buffer.
    """

    def __init__(self, document: dict, quantize: str | None, compress: str | None = None, group_views: bool = False):
        self.doc = document
        self.quantize = quantize
        self.compress = compress
        #: With ``compress``: one view per animation and (filter, stride) instead of one per accessor,
        #: so that the meshopt stream of similar tracks runs on (``quatanim compress``).
        self.group_views = group_views
        self.calls = 0
        self.pending: list[tuple[list[dict], bytes]] = []  # (new accessor objects, bytes) per animation
        self.compressed: list[tuple[dict, np.ndarray, str]] = []  # (accessor, (count, stride) bytes, filter)
        #: Largest rotation angle (radians) by which meshopt encoding moved a key (0 without ``compress``).
        self.encoder_error = 0.0

    def samplers(self, tracks: list[Track]) -> list[dict]:
        """One sampler per track; tracks with equal float32 times share one input accessor."""
        block = Blob()
        accessors: list[dict] = []
        inputs: dict[bytes, int] = {}
        converted: dict[int, tuple] = {}  # id(track.times) -> (float32 times, key): resampled tracks share one array
        samplers = []
        self.calls += 1
        for track in tracks:
            cached = converted.get(id(track.times))
            if cached is not None and cached[0] is track.times:
                times, key = cached[1], cached[2]
            else:
                original = track.times
                times, track = _float32_keys(track)
                key = times.tobytes()
                if track.times is original:
                    converted[id(original)] = (original, times, key)
            if track.interpolation == "CUBICSPLINE" and times.size < 2:
                # glTF requires two keys for CUBICSPLINE; one key plays the same as LINEAR.
                track = track.replace(interpolation="LINEAR", in_tangents=None, out_tangents=None)
            if key not in inputs:
                inputs[key] = self.add_accessor(block, accessors, times[:, None], FLOAT, "SCALAR", False,
                                                bounds=([float(times[0])], [float(times[-1])]))
            data, component, normalized, filter_name = self.output(track)
            output = self.add_accessor(block, accessors, data, component, output_type(track), normalized,
                                       filter_name=filter_name)
            samplers.append({"input": inputs[key], "interpolation": track.interpolation, "output": output})
        if accessors:
            self.pending.append((accessors, block.bytes()))
        return samplers

    def add_accessor(self, block: Blob, accessors: list, data: np.ndarray, component: int, kind: str,
                     normalized: bool, bounds=None, filter_name: str = "NONE") -> int:
        stored = np.ascontiguousarray(data, dtype=COMPONENT_DTYPES[component])
        accessor = {"bufferView": None, "componentType": component, "count": int(data.shape[0]), "type": kind}
        if self.compress:  # a view of its own (or of its group), compressed by finish()
            self.compressed.append((accessor, stored.reshape(stored.shape[0], -1).view(np.uint8), filter_name,
                                    self.calls if self.group_views else None))
        else:
            accessor["byteOffset"] = block.add(stored.tobytes())
        if normalized:
            accessor["normalized"] = True
        if bounds is not None:
            accessor["min"], accessor["max"] = bounds
        self.doc.setdefault("accessors", []).append(accessor)
        if not self.compress:
            accessors.append(accessor)
        return len(self.doc["accessors"]) - 1

    def output(self, track: Track) -> tuple[np.ndarray, int, bool, str]:
        """The output accessor data ``(elements, width)``, componentType, normalized flag and meshopt filter.

        With ``compress="meshopt"``, LINEAR/STEP rotations (not ``quantize="int8"``) are stored for
        the QUATERNION filter (16 bits): normalized SHORT once decoded. A track whose
        ``meta["stored"]`` holds its encoding (``data``, ``component``, ``normalized``, ``filter``:
        :mod:`quatanim.compress` chose it) is written as it says.
        """
        stored = track.meta.get("stored")
        if stored is not None:
            return stored["data"], stored["component"], stored["normalized"], stored["filter"]
        if (self.compress and track.path == "rotation" and track.interpolation != "CUBICSPLINE"
                and self.quantize != "int8"):
            xyzw = _unit_rotations(track.values, track)[:, WXYZ_TO_XYZW]
            stored = meshopt.filter_quaternions_unit(xyzw, MESHOPT_QUATERNION_BITS)
            decoded = dequantize(meshopt.unfilter(stored.view(np.uint8).reshape(-1, 8), "QUATERNION")
                                 .view("<i2").reshape(-1, 4), 5122)
            decoded /= np.linalg.norm(decoded, axis=1, keepdims=True)
            dots = np.abs(np.sum(decoded * xyzw, axis=1))
            self.encoder_error = max(self.encoder_error, float(2 * np.arccos(np.clip(dots, 0.0, 1.0)).max()))
            return stored, 5122, True, "QUATERNION"
        return (*self.plain_output(track), "NONE")

    def plain_output(self, track: Track) -> tuple[np.ndarray, int, bool]:
        """The output accessor data ``(elements, width)``, its componentType and normalized flag."""
        values = track.values
        if track.path == "rotation" and track.interpolation != "CUBICSPLINE":
            values = _unit_rotations(values, track)
        if track.interpolation == "CUBICSPLINE":
            in_tangents = track.in_tangents.copy()
            out_tangents = track.out_tangents.copy()
            in_tangents[0] = 0.0  # unused by the spline; the specification asks for zeros
            out_tangents[-1] = 0.0
            stacked = np.stack((in_tangents, values, out_tangents), axis=1)  # (n, 3, k)
        else:
            stacked = values[:, None, :]
        if track.path == "rotation":
            stacked = stacked[..., WXYZ_TO_XYZW]
        width = 1 if track.path == "weights" else stacked.shape[-1]
        flat = stacked.reshape(-1, width)
        if track.path == "rotation" and self.quantize:
            component, _, scale = QUANTIZE[self.quantize]
            if track.interpolation == "CUBICSPLINE":
                tangents = stacked[:, [0, 2]]
                if np.any(np.abs(tangents) > 1.0):
                    warnings.warn(
                        f"{track.where or track.target}: CUBICSPLINE tangents exceed ±1 and cannot be stored as "
                        f"normalized {self.quantize}; this rotation channel is written as float32",
                        IgnoredDataWarning, stacklevel=5,
                    )
                    return self.float32(flat, track), FLOAT, False
                ints = np.round(stacked * scale)
                ints[:, 1] = quantize_rotations(stacked[:, 1], self.quantize)
                return ints.reshape(-1, 4), component, True
            return quantize_rotations(flat, self.quantize), component, True
        return self.float32(flat, track), FLOAT, False

    @staticmethod
    def float32(values: np.ndarray, track: Track) -> np.ndarray:
        return _to_float32(values, "values overflow float32; expected magnitudes below 3.4e38", track)

    def finish(self, blob: Blob, fallback: Placeholder | None = None) -> None:
        """Place the pending animation data in ``blob``, one buffer view per animation.

        Compressed accessors get a view each: the EXT_meshopt_compression stream in
        ``blob``, the uncompressed layout in ``fallback`` (a buffer without data).
        """
        views = self.doc.setdefault("bufferViews", [])
        groups: dict[tuple, list] = {}
        for accessor, data, filter_name, group in self.compressed:
            key = (group, filter_name, data.shape[1]) if group is not None else (id(accessor),)
            groups.setdefault(key, []).append((accessor, data, filter_name))
        for members in groups.values():
            data = members[0][1] if len(members) == 1 else np.concatenate([m[1] for m in members])
            filter_name = members[0][2]
            first = 0
            for accessor, part, _ in members:
                if len(members) > 1:
                    accessor["byteOffset"] = first * int(part.shape[1])
                first += int(part.shape[0])
            encoded = meshopt.encode_attributes(data)
            extension = {"buffer": 0, "byteOffset": blob.add(encoded, alignment=4), "byteLength": len(encoded),
                         "byteStride": int(data.shape[1]), "mode": "ATTRIBUTES", "count": int(data.shape[0])}
            if filter_name != "NONE":
                extension["filter"] = filter_name
            views.append({"buffer": PLACEHOLDER, "byteOffset": fallback.add(data.nbytes), "byteLength": int(data.nbytes),
                          "extensions": {fallback.name: extension}})
            for accessor, _, _ in members:
                accessor["bufferView"] = len(views) - 1
        self.compressed = []
        for accessors, data in self.pending:
            offset = blob.add(data, alignment=4)
            views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data)})
            for accessor in accessors:  # objects, not indices: compaction may renumber accessors
                accessor["bufferView"] = len(views) - 1
        self.pending = []


def _to_float32(values: np.ndarray, message: str, track: Track) -> np.ndarray:
    """``values`` as float32, refusing (before casting: numpy would warn) magnitudes float32 cannot hold."""
    if np.any(np.abs(values) > FLOAT32_MAX):
        raise InputError(message, track.where or track.target)
    return values.astype(np.float32)


def _float32_keys(track: Track) -> tuple[np.ndarray, Track]:
    """The track's key times in float32 (glTF's only time type) and the track without collapsed keys.

    Keys closer than float32 can tell apart (e.g. a frame grid's appended end,
    ``1.2`` next to the float32 time ``1.2000000476837158`` read from a file)
    would make the times non-increasing; of each such run the last key is
    kept (the value from that instant on).
    """
    where = track.where or track.target
    times = _to_float32(track.times, "key times overflow float32; expected times below 3.4e38", track)
    if times[0] < 0:
        raise InputError(f"key time {float(track.times[0])!r} is negative; expected times >= 0 for glTF output "
                         "(glTF animations start at t = 0: shift the keys, or resample with --start 0 or later)", where)
    keep = np.append(np.diff(times) > 0, True)
    if keep.all():
        return times, track
    logger.info("%s: %d keys closer than float32 resolution merged", where, int((~keep).sum()))
    changes = {"times": track.times[keep], "values": track.values[keep]}
    if track.interpolation == "CUBICSPLINE":
        changes.update(in_tangents=track.in_tangents[keep], out_tangents=track.out_tangents[keep])
    return times[keep], track.replace(**changes)


def _unit_rotations(values: np.ndarray, track: Track) -> np.ndarray:
    norms = np.linalg.norm(values, axis=1)
    if np.any(norms < 1e-12):
        k = int(np.argmax(norms < 1e-12))
        raise InputError(f"rotation key {k} is the zero quaternion; expected unit quaternions", track.where or track.target)
    worst = float(np.max(np.abs(norms - 1.0)))
    if worst > UNIT_TOLERANCE:
        warnings.warn(f"{track.where or track.target}: rotation keys up to {worst:.3g} off unit length were normalised "
                      "for glTF", RenormalizedWarning, stacklevel=6)
    return values / norms[:, None]
