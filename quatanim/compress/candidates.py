"""The ways one track can be stored, each with its measured size and its error as played.

For a track resampled at the clip's shared frames, :func:`candidates` lists every
storage ``quatanim compress`` may choose, from the most exact to the cheapest:

- rotations: float32 (16 bytes a key); with meshopt, the ``QUATERNION`` filter at
  16 down to 4 bits; without, normalized SHORT and BYTE; every key's integers rounded for a
  decoded norm nearest 1 within the angle plain rounding allows
  (:func:`quatanim.io.gltf.meshopt_filters.filter_quaternions_unit`,
  :func:`quatanim.quantize.quantize_rotations`), so that a player that does not normalise
  (three.js) sees near-rotations;
- translations and scales: float32; with meshopt, the ``EXPONENTIAL`` filter with one
  exponent per component, from float32's precision up to steps of the error bound;
- one key holding a constant value (the middle of the track's range);
- no track at all: the node's rest value, or (when the file allows it) the constant
  written into the node as its rest value;
- the track as the input stores it (its own keys, interpolation and tangents, float32:
  :func:`input_candidate`), so that nothing is ever stored larger than it came.

Each candidate carries the values a viewer decodes from it at the frames, its size in
bytes (meshopt-encoded when compressed: measured with the encoder the file is written
with, not estimated; rotations as decoded, not normalised) and its local error at the dense
grid: for rotations the chord ``2 sin(θ/2)`` of the angle to the input's curve (a point ``r``
away moves by ``chord · r``),
for vectors the Euclidean distance (scale: the largest component difference).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..io.gltf import meshopt
from ..io.gltf.meshopt_filters import filter_quaternions_unit
from ..io.gltf.spec import FLOAT, WXYZ_TO_XYZW, XYZW_TO_WXYZ
from ..io.gltf.writer import dequantize, quantize_rotations
from ..track import Track

#: Storages that keep one key per frame (and can keep one per n-th frame).
FRAME_KINDS = ("float", "quaternion", "exponential", "int16", "int8")
#: Also the encoder's plain rounding of each depth beside the best-norm one (smoother integers, which meshopt's
#: codec stores in fewer bytes; the search keeps it where both players allow).
PLAIN_QUATERNIONS = True
#: QUATERNION filter bit depths tried, most exact first.
QUATERNION_BITS = tuple(range(16, 3, -1))
#: EXPONENTIAL filter mantissa bits tried for rotations (between float32 and the 16-bit QUATERNION filter);
#: translations try 24 bits down until a step exceeds twice the bound.
ROTATION_EXPONENT_BITS = tuple(range(22, 15, -1))


@dataclass
class Lazy:
    """A size measured when first asked for (:attr:`Candidate.bytes`): most candidates are pruned unmeasured."""

    data: np.ndarray
    use_meshopt: bool
    extra: int = 0


@dataclass
class Candidate:
    """One way to store a track (see the module docstring)."""

    kind: str  # float, quaternion, exponential, int16, int8, constant, rest, rest-write
    bits: int | None
    size: "int | Lazy"  # bytes, or what to encode to know them
    values: np.ndarray | None  # decoded at the frames (constant: one row); None for rest
    stored: dict | None = field(default=None, repr=False)  # what the writer stores (data, component, ...)
    error: np.ndarray | None = field(default=None, repr=False)  # local error at the dense grid
    constant: np.ndarray | None = None  # the value held (constant, rest, rest-write)
    times: np.ndarray | None = None  # key times when not the clip's frames (every n-th frame)
    track: Track | None = field(default=None, repr=False)  # what plays it, when not keys at ``times`` (input)

    @property
    def bytes(self) -> int:
        """Bytes as stored (the encoder's, measured on first use)."""
        if isinstance(self.size, Lazy):
            self.size = encoded_size(self.size.data, self.size.use_meshopt) + self.size.extra
        return self.size

    @property
    def keeps_track(self) -> bool:
        return self.kind not in ("rest", "rest-write")

    def describe(self) -> dict:
        """The report's entry: storage, bits, keys."""
        keys = 0 if self.values is None or not self.keeps_track else int(self.values.shape[0])
        return {"storage": self.kind, "bits": self.bits, "keys": keys}


def encoded_size(data: np.ndarray, use_meshopt: bool) -> int:
    """Bytes of ``data`` (rows of one accessor) as stored: meshopt-encoded, or raw."""
    raw = np.ascontiguousarray(data).reshape(data.shape[0], -1).view(np.uint8)
    return meshopt.attributes_size(raw) if use_meshopt else int(raw.nbytes)


def _rotation_candidates(frames: np.ndarray, use_meshopt: bool) -> list[Candidate]:
    xyzw = frames[:, WXYZ_TO_XYZW]
    stored32 = xyzw.astype(np.float32)
    found = [Candidate("float", 32, Lazy(stored32, use_meshopt), stored32[:, XYZW_TO_WXYZ].astype(np.float64),
                       {"data": stored32, "component": FLOAT, "normalized": False, "filter": "NONE"})]
    if use_meshopt:
        # between float32 and 16 bits: the components as floats with one exponent per column (EXPONENTIAL)
        for bits in ROTATION_EXPONENT_BITS:
            words, decoded = _exponential(xyzw, bits)
            found.append(Candidate("exponential", bits, Lazy(words, True), decoded[:, XYZW_TO_WXYZ],
                                   {"data": words.view("<f4"), "component": FLOAT, "normalized": False,
                                    "filter": "EXPONENTIAL"}))
        found += quaternion_candidates(frames, QUATERNION_BITS)
    else:
        for name, component in (("int16", 5122), ("int8", 5120)):
            ints = quantize_rotations(xyzw, name)
            found.append(Candidate(name, 16 if name == "int16" else 8, encoded_size(ints, False),
                                   dequantize(ints, component)[:, XYZW_TO_WXYZ],
                                   {"data": ints, "component": component, "normalized": True, "filter": "NONE"}))
    return found


def _vector_candidates(frames: np.ndarray, use_meshopt: bool, coarsest: float) -> list[Candidate]:
    stored32 = frames.astype(np.float32)
    found = [Candidate("float", 32, Lazy(stored32, use_meshopt), stored32.astype(np.float64),
                       {"data": stored32, "component": FLOAT, "normalized": False, "filter": "NONE"})]
    if not use_meshopt:
        return found
    for bits in range(24, 0, -1):
        words, decoded = _exponential(frames, bits)
        found.append(Candidate("exponential", bits, Lazy(words, True), decoded,
                               {"data": words.view("<f4"), "component": FLOAT, "normalized": False,
                                "filter": "EXPONENTIAL"}))
        if np.max(np.abs(decoded - frames)) > coarsest:
            break
    return found


def _exponential(values: np.ndarray, bits: int) -> tuple[np.ndarray, np.ndarray]:
    """meshoptimizer's EXPONENTIAL words for ``values`` (one exponent per column) and what a decoder gives."""
    words = meshopt.filter_exponential(values, bits, "shared-component")
    decoded = meshopt.unfilter(words.view(np.uint8).reshape(words.shape[0], -1), "EXPONENTIAL")
    return words, decoded.view("<f4").reshape(words.shape).astype(np.float64)


def _unit(quats: np.ndarray) -> np.ndarray:
    quats = np.asarray(quats, dtype=np.float64)
    return quats / np.linalg.norm(quats, axis=-1, keepdims=True)


def constant_value(track: Track, frames_values: np.ndarray) -> np.ndarray:
    """The value a one-key track holds: the middle of the range (rotations: the normalised mean of the keys
    turned into one hemisphere)."""
    if track.path == "rotation":
        from ..quat import unflip

        return _unit(np.mean(unflip(frames_values, axis=0), axis=0))
    return 0.5 * (frames_values.min(axis=0) + frames_values.max(axis=0))


def quaternion_candidates(frames_values: np.ndarray, bits) -> list[Candidate]:
    """The ``QUATERNION`` filter storages of rotation keys ``(n, 4)`` (w, x, y, z) at the given bit depths."""
    from ..quat import unflip

    xyzw = unflip(frames_values, axis=0)[:, WXYZ_TO_XYZW]
    found = []
    depths = list(bits)
    roundings = [filter_quaternions_unit(xyzw, depths) if depths else []]
    if PLAIN_QUATERNIONS:
        roundings.append([meshopt.filter_quaternions(xyzw, depth) for depth in depths])
    for words in roundings:
        for depth, ints in zip(depths, words):
            decoded = meshopt.unfilter(ints.view(np.uint8).reshape(-1, 8), "QUATERNION").view("<i2").reshape(-1, 4)
            values = dequantize(decoded, 5122)[:, XYZW_TO_WXYZ]
            found.append(Candidate("quaternion", depth, Lazy(ints, True), values,
                                   {"data": ints, "component": 5122, "normalized": True, "filter": "QUATERNION"}))
    return found


def held_candidates(track: Track, frames_values: np.ndarray, rest: np.ndarray, rest_write: bool) -> list[Candidate]:
    """One held key, the value written into the node (``rest_write``), and the node's rest value."""
    value = constant_value(track, frames_values)
    width = value.size
    held = value.astype(np.float32).astype(np.float64)
    if track.path == "rotation":
        held = _unit(held)
    stored_held = (held[WXYZ_TO_XYZW] if track.path == "rotation" else held).astype(np.float32)[None, :]
    found = [Candidate("constant", 32, 4 * width, held[None, :],
                       {"data": stored_held, "component": FLOAT, "normalized": False, "filter": "NONE"},
                       constant=held)]
    if rest_write:
        found.append(Candidate("rest-write", None, 0, None, constant=held))
    found.append(Candidate("rest", None, 0, None, constant=np.asarray(rest, dtype=np.float64)))
    return found


def candidates(track: Track, frames_values: np.ndarray, rest: np.ndarray, use_meshopt: bool, coarsest: float,
               rest_write: bool) -> list[Candidate]:
    """Every storage of ``track`` (see the module docstring); ``frames_values`` is the track played at the frames.

    ``coarsest`` (file units) bounds the steps of vector quantisation worth trying; ``rest_write`` allows
    writing a constant into the node.
    """
    if track.path == "rotation":
        from ..quat import unflip

        found = _rotation_candidates(unflip(frames_values, axis=0), use_meshopt)
    elif track.path == "translation":
        found = _vector_candidates(frames_values, use_meshopt, coarsest)
    else:  # scale: exact storage, or held
        found = _vector_candidates(frames_values, False, coarsest)
    return found + held_candidates(track, frames_values, rest, rest_write)


def decimated_candidates(frames: np.ndarray, values: np.ndarray, step: int, bits) -> list[Candidate]:
    """``QUATERNION`` storages of every ``step``-th frame (and the last), their own time accessor counted."""
    pick = np.unique(np.append(np.arange(0, frames.size, step), frames.size - 1))
    keys = encoded_size(frames[pick].astype(np.float32)[:, None], True)
    found = quaternion_candidates(values[pick], bits)
    for option in found:
        option.times = frames[pick]
        option.size = Lazy(option.size.data, True, option.size.extra + keys)
    return found


def stored32(track: Track) -> Track:
    """``track`` with its times and values as float32 would store them (a glTF input's already are)."""
    f = (lambda a: None if a is None else np.asarray(a, dtype=np.float32).astype(np.float64))
    return track.replace(times=f(track.times), values=f(track.values), in_tangents=f(track.in_tangents),
                         out_tangents=f(track.out_tangents), meta={})


def input_candidate(track: Track, frames: np.ndarray, use_meshopt: bool) -> Candidate:
    """The track as it is (its own keys, interpolation and tangents, float32; ``track`` plays it); its bytes
    count its own time accessor unless its times are the frames."""
    as_stored = stored32(track)
    values = as_stored.values.astype(np.float32)
    if track.interpolation == "CUBICSPLINE":
        values = np.stack((as_stored.in_tangents, as_stored.values, as_stored.out_tangents), axis=1).reshape(
            -1, track.values.shape[1]).astype(np.float32)
    size = encoded_size(values, use_meshopt)
    if not np.array_equal(as_stored.times, frames):
        size += encoded_size(as_stored.times.astype(np.float32)[:, None], use_meshopt)
    return Candidate("input", 32, size, as_stored.values, track=as_stored)
