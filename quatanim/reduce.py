"""Keyframe reduction with a guaranteed error bound, and compact smooth (CUBICSPLINE) curves.

Resampling makes files big; :func:`reduce_clip` makes them small again
without visible change. Unlike a per-component tolerance, the bound is stated
as the *geodesic angle* between the reduced curve, evaluated the way the output
will be played, and the original curve, evaluated with its own interpolation:

* ``method="slerp"``: the output keys are played with shortest-path slerp
  (glTF ``LINEAR``), vectors with linear interpolation;
* ``method="squad"``: the output keys are played with :class:`quatanim.curves.Squad`
  (vectors with :class:`quatanim.curves.Cubic`), as ``quatanim resample --method
  squad`` plays a CSV;
* ``method="cubic"``: glTF ``CUBICSPLINE`` samplers (Hermite in R⁴, normalised
  for rotations) whose tangents are fitted to the original curve, so a viewer
  plays a smooth curve from far fewer keys than a ``LINEAR`` bake.

``STEP`` channels stay ``STEP`` (a jump cannot be played by an interpolating
curve); their held values are reduced under the same bound.

Example: ``samples/walk_cycle.csv`` played with squad and baked at 60 fps is
67 frames; ``reduce_clip(clip, np.radians(0.1))`` keeps 51 of them (37 with
``method="squad"``), and no instant of the reduced curve, at a frame or
between frames, is further than 0.1° from the baked one. A smooth squad curve
through 7 keys baked at 60 fps for 6 s (361 frames) keeps 83 keys with
``slerp`` and 17 with ``cubic`` at 0.1°.

Algorithm
---------
Top-down refinement (Douglas-Peucker-like insertion), vectorised across all
segments of all tracks at once. The *candidates* are the original key times
(the frames, for :func:`bake_cubic`).

1. Every track starts with its first and last key.
2. Each iteration evaluates every segment still *pending*, splits the ones
   over the tolerance at their worst point and marks the others final. The
   error at a point is the geodesic angle between the reference ``r`` and the
   output ``o`` as played (from the stored values: float32 for glTF, or the
   decoded integers with ``quantize``), ``4 asin(|r - s o| / 2)`` with
   ``s = sign(r·o)``, accurate near zero.
3. A split goes at the worst candidate over the bound; when no candidate is
   over it but another point is, at that point. A new key takes the
   reference value there (and, for ``cubic``, the reference's one-sided
   derivatives as in/out tangents, per second, as glTF stores them: at an
   original ``LINEAR`` key the curve has a corner, and glTF's separate in- and
   out-tangents keep it). ``squad`` segments depend on their neighbours' keys
   (Shoemake's inner control points), so a split there re-opens the two
   neighbouring segments.
4. Two stages: first the checks are the candidates inside each segment only
   (cheap), then, starting from that result, every kept segment is checked
   on the dense grid: its two keys, the :data:`DEFAULTS` ``["samples"]``
   sub-samples of each candidate interval inside it, and
   ``["segment_samples"]`` evenly spaced points of the segment itself, so even
   a segment between two adjacent candidates is checked inside. Every local
   maximum of the error within :data:`REFINE_BAND` of the tolerance is then
   evaluated again at the vertex of the parabola through it and its
   neighbours, so that a peak between check points is found (an independent
   check at 4000 points per second finds errors within 0.1% of the reported
   ones).
5. When the dense stage wants a key between candidates, that point becomes a
   candidate and the track is refined again from scratch (at most
   :data:`DISCOVERY_ROUNDS` times). Every key then comes from a candidate, and
   a curve reduced again replays exactly the same decisions (its candidates
   are the keys chosen, with the same errors): reducing is idempotent.

A channel whose every check point is within tolerance of its first value
collapses to one key (two when it spans its clip's time range alone, so the
clip keeps its duration). Where the output would store as many numbers as the
input or more, the input channel is kept as it is (``never_larger``). Keys at
original keys are the input's keys exactly (slerp, squad and STEP outputs).

Errors: rotations as angles (radians); translation and scale as the Euclidean
distance between the reference and output vectors, in the file's units.
Without ``position_tolerance`` / ``scale_tolerance`` those channels are reduced
losslessly: only keys that interpolation reproduces to
:data:`LOSSLESS_TOLERANCE` (relative to the channel's magnitude;
:data:`FLOAT32_LOSSLESS` with float32 storage) are removed.

Distance and hierarchies
------------------------
``distance=D`` measures a rotation error as the displacement of a point at
distance ``D`` from the joint, ``2 D sin(angle / 2)``, and the tolerance ``θ``
becomes the displacement bound ``T = 2 D sin(θ / 2)`` at the end of every
chain of the node hierarchy (``D`` beyond the chain's last joint). A rotation
error ``ε_i`` at joint ``i`` moves the end of a chain ``C`` by at most
``2 r_iC sin(ε_i / 2)``, with ``r_iC = D +`` the bone lengths from ``i`` to the
end of ``C`` (whatever the pose, by the triangle inequality); errors along a
chain add up, so ``C``'s budget is split evenly over its ``n_C`` animated
rotation joints. Each joint gets the smallest angle its chains allow,
``ε_i = min_C 2 asin(T / (2 n_C r_iC))``, and then every chain end stays within
``T`` (the report gives the bound reached, ``chain_error``). Bone lengths are
the node offsets (the largest key of a translation channel where there is
one); scale channels are not accounted for. Without a hierarchy (CSV), each
node is its own chain and the angle bound is the tolerance itself.

Quantisation
------------
``quantize="int16"|"int8"`` evaluates the output on the values a viewer decodes
from normalized SHORT/BYTE rotation outputs (``max(c / 32767, -1)``, then
normalised) -- rounded as :func:`quatanim.io.gltf.quantize_rotations` rounds
them -- so the reported maximum error includes the quantisation error and the
bound still holds. A stored key can be off by up to :func:`quantization_error`
(0.0035° for int16, 0.9° for int8); a smaller tolerance is refused. CUBICSPLINE
tangents are clamped to [-1, 1] (normalized integers hold no more) and the
curve is refined where that matters.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Sequence

import numpy as np

from .errors import InputError, QuatanimWarning
from .quantize import QUANTIZE_SCALES, decoded_rotations
from .quat import conjugate, exp, log, multiply, norm
from .track import Asset, Clip, Track, select_clips

logger = logging.getLogger(__name__)

#: Output interpolations of :func:`reduce_clip`.
METHODS = ("slerp", "squad", "cubic")
#: Rotation storage of :func:`reduce_clip` with ``quantize``.
QUANTIZE = ("int16", "int8")
#: Reference curves: ``auto`` = each track's own interpolation.
REFERENCES = ("auto", "slerp", "squad")

#: Defaults, shared with the ``quatanim reduce`` command.
DEFAULTS: dict[str, Any] = {
    "method": "slerp",
    # Check points per original key interval (including the key itself).
    "samples": 8,
    # Evenly spaced check points inside every kept segment.
    "segment_samples": 8,
    "reference": "auto",
    "distance": None,
    "position_tolerance": None,
    "scale_tolerance": None,
    "quantize": None,
}


#: Without ``position_tolerance`` / ``scale_tolerance``: error allowed relative to ``1 + max |value|``.
LOSSLESS_TOLERANCE = 1e-9
#: The same for float32 storage (glTF), whose rounding alone is up to about 1e-7 relative.
FLOAT32_LOSSLESS = 1e-6
#: Segments shorter than ``MIN_SPLIT * max(1, |t|)`` seconds are not split further
#: (keeps key times apart in float32; a bound not met then is reported).
MIN_SPLIT = 1e-5
#: Step of the finite differences giving tangents, relative to the key interval.
FD_STEP = 1e-4
#: In the fine stage, every local maximum of the error above ``(1 - REFINE_BAND)`` times
#: the tolerance is refined at the vertex of the parabola through it and its neighbours,
#: so that a peak between two check points is not missed.
REFINE_BAND = 0.1
#: Between two candidates, a segment is split at most until it is this many times shorter than the
#: original key interval it lies in (a bound that storage precision cannot meet is then reported).
SUBDIVISION_LIMIT = 64
#: Smallest rotation tolerance (radians) with float32 storage: float32 values can be off by
#: ``2 asin(2^-23)`` ≈ 2.4e-7 rad on their own.
FLOAT32_FLOOR = 1e-6
#: Largest float32 value.
FLOAT32_MAX = float(np.finfo(np.float32).max)
#: Largest key time magnitude (seconds) the reduction accepts: all tracks are laid end to end on one
#: float64 time axis, which must still resolve about a microsecond.
MAX_TIME = 1e9
#: Resolution of the ``progress(done, total)`` callback.
PROGRESS_STEPS = 1000
#: Check points evaluated at a time (bounds memory, keeps the working set in cache).
CHUNK_POINTS = 1 << 18
#: Rounds of adding candidate times where the dense check wants keys between candidates.
DISCOVERY_ROUNDS = 4

_STEP, _LINEAR, _CUBIC, _SQUAD = 0, 1, 2, 3
_CODES = {"STEP": _STEP, "LINEAR": _LINEAR, "CUBICSPLINE": _CUBIC}


class ToleranceWarning(QuatanimWarning):
    """A channel could not be reduced to within the tolerance (the report gives the error reached)."""


# ----------------------------------------------------------------------------
# Kernels. Point arrays are component-major, shape (k, P); no Python loops.
# ----------------------------------------------------------------------------


def _dot(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Sum over the component axis 0 of ``p * q``."""
    out = p[0] * q[0]
    for i in range(1, p.shape[0]):
        out += p[i] * q[i]
    return out


def _norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(v, v))


def _unit(v: np.ndarray) -> np.ndarray:
    """``v / |v|`` along axis 0 (zero stays zero)."""
    n = _norm(v)
    return v / np.where(n > 0, n, 1.0)


def _angle(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions ``p`` and ``q`` ``(4, P)`` (q ≡ -q), accurate near 0.

    With ``c = |p - s q|`` (``s = sign(p·q)``, the chord on the 3-sphere) the
    angle of ``p* q`` is ``4 asin(c / 2)``: twice the angle between the points.
    """
    s = np.where(_dot(p, q) < 0, -1.0, 1.0)
    return 4.0 * np.arcsin(np.minimum(0.5 * _norm(p - s * q), 1.0))


def _arc(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit direction ``e`` of ``b - (a·b) a`` and the angle ``Ω`` between unit 4-vectors ``a``, ``b`` (4, n).

    ``Ω = 2 atan2(|a - b|, |a + b|)``, so that ``a cos(uΩ) + e sin(uΩ)`` is the
    geodesic from ``a`` (u = 0) to ``b`` (u = 1); identical keys give ``e = 0``.
    """
    r = b - _dot(a, b) * a
    return _unit(r), 2.0 * np.arctan2(_norm(a - b), _norm(a + b))


def _segment_ids(counts: np.ndarray) -> np.ndarray:
    return np.repeat(np.arange(counts.size), counts)


def _ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Concatenation of ``arange(starts[i], starts[i] + counts[i])``."""
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    offsets = np.cumsum(counts) - counts
    return np.arange(total) - np.repeat(offsets - starts, counts)


def _flat_unflip(values: np.ndarray, track: np.ndarray) -> np.ndarray:
    """Hemisphere-consistent signs along each track of a flat (n, 4) array (first key keeps its sign)."""
    if values.shape[0] < 2:
        return values
    dots = np.einsum("ij,ij->i", values[1:], values[:-1])
    signs = np.ones(values.shape[0])
    signs[1:] = np.where(dots < 0, -1.0, 1.0)
    first = np.ones(values.shape[0], dtype=bool)
    first[1:] = track[1:] != track[:-1]
    signs[first] = 1.0
    prefix = np.cumprod(signs)
    starts = np.maximum.accumulate(np.where(first, np.arange(values.shape[0]), 0))
    return values * (prefix * prefix[starts])[:, None]


def _offsets(track: np.ndarray) -> np.ndarray:
    """Offsets ``(T + 1,)`` of the runs of a sorted ``track`` array."""
    if track.size == 0:
        return np.zeros(1, dtype=np.int64)
    starts = np.flatnonzero(np.concatenate(([True], track[1:] != track[:-1])))
    return np.concatenate((starts, [track.size])).astype(np.int64)


def _cubic_tangents(times: np.ndarray, values: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Per-second tangents of :class:`quatanim.curves.Cubic` (open ends) for flat tracks ``(N, k)``.

    ``m_i = (v_{i+1} - v_{i-1}) / (t_{i+1} - t_{i-1})`` inside, one-sided at the
    ends, zero for a single key (the rule of :class:`~quatanim.curves.Cubic`).
    """
    n = times.size
    index = np.arange(n)
    first = np.zeros(n, dtype=bool)
    first[offsets[:-1]] = True
    last = np.zeros(n, dtype=bool)
    last[offsets[1:] - 1] = True
    nxt = np.where(last, index, index + 1)
    prev = np.where(first, index, index - 1)
    span = times[nxt] - times[prev]
    span[span == 0] = 1.0
    return (values[nxt] - values[prev]) / span[:, None]


def _squad_controls(times: np.ndarray, quats: np.ndarray, offsets: np.ndarray, loop: bool = False) -> np.ndarray:
    """Inner control points ``s_i`` ``(N, 4)`` of :class:`quatanim.curves.Squad` for unflipped unit keys.

    The rule documented there: with ``L_j = log(a_j⁻¹ a_{j+1})`` (vector part)
    and ``h_j = t_{j+1} - t_j``, ``s_i = a_i exp(T_i)``,
    ``T_i = (h_i L_{i-1} - h_{i-1} L_i) / (2 (h_{i-1} + h_i))``; open ends
    ``s = a``; ``loop`` (``n >= 3``) takes ``a_{n-2}`` before ``a_0`` and ``a_1``
    after ``a_{n-1}``.
    """
    n = times.size
    index = np.arange(n)
    first = np.zeros(n, dtype=bool)
    first[offsets[:-1]] = True
    last = np.zeros(n, dtype=bool)
    last[offsets[1:] - 1] = True
    nxt = np.where(last, index, index + 1)
    relative = multiply(conjugate(quats), quats[nxt])
    logs = log(relative / norm(relative)[:, None])[:, 1:]          # L_j; zero at last keys
    h = np.where(last, 0.0, times[nxt] - times)
    prev = np.maximum(index - 1, 0)
    log_prev, h_prev = logs[prev], h[prev]
    log_here, h_here = logs, h
    interior = ~first & ~last
    if loop:
        lengths = np.diff(offsets)
        wrap = lengths >= 3
        f, l = offsets[:-1][wrap], offsets[1:][wrap] - 1
        log_prev, h_prev, log_here, h_here = log_prev.copy(), h_prev.copy(), log_here.copy(), h_here.copy()
        log_prev[f], h_prev[f] = logs[l - 1], h[l - 1]
        log_prev[l], h_prev[l] = logs[l - 1], h[l - 1]
        log_here[l], h_here[l] = logs[f], h[f]
        interior[f] = True
        interior[l] = True
    span = h_prev + h_here
    weight = np.where(interior, 0.5 / np.where(span > 0, span, 1.0), 0.0)
    tangent = (log_prev * h_here[:, None] - log_here * h_prev[:, None]) * weight[:, None]
    return multiply(quats, exp(np.concatenate((np.zeros((n, 1)), tangent), axis=1)))


class _Pieces:
    """Per-segment constants of ``n`` curve pieces, evaluated at ``(segment, u)`` points.

    Parameters
    ----------
    kind : {"step", "linear", "hermite", "squad"}
        ``linear`` is shortest-path slerp for rotations and straight lines for
        vectors; ``hermite`` is glTF's ``CUBICSPLINE`` segment (normalised for
        rotations); ``squad`` is Shoemake's squad (rotations only).
    rotation : bool
    a, b : ndarray, shape (n, k)
        Start and end values of each piece.
    h : ndarray, shape (n,)
        Durations (seconds).
    pa, pb : ndarray, shape (n, k), optional
        ``hermite``: the start's out-tangent ``b_j`` and the end's in-tangent
        ``a_{j+1}`` (per second); ``squad``: the inner control points ``s_j``, ``s_{j+1}``.
    """

    def __init__(self, kind: str, rotation: bool, a, b, h, pa=None, pb=None):
        self.kind = kind
        self.rotation = rotation
        a = np.ascontiguousarray(a.T)
        b = np.ascontiguousarray(b.T)
        if kind == "step":
            self.a, self.b = a, b
        elif kind == "linear" and rotation:
            b = b * np.where(_dot(a, b) < 0, -1.0, 1.0)
            self.a = a
            self.e, self.omega = _arc(a, b)
        elif kind == "linear":
            self.a = a
            self.slope = b - a
        elif kind == "hermite":
            hb = pa.T * h
            ha = pb.T * h
            chord = b - a
            self.c = np.stack((a, hb, 3.0 * chord - 2.0 * hb - ha, hb + ha - 2.0 * chord))  # (4, k, n)
        elif kind == "squad":
            p, q = pa.T, pb.T
            self.a, self.p = a, p
            self.e1, self.th1 = _arc(a, b)
            self.e2, self.th2 = _arc(p, q)
        else:  # pragma: no cover
            raise ValueError(kind)

    def __call__(self, seg: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Values ``(k, P)`` of pieces ``seg`` ``(P,)`` at parameters ``u`` ``(P,)``."""
        if self.kind == "step":  # the end of a piece is the next key's value (glTF: t >= t_k gives v_k)
            return np.where(u >= 1.0, self.b[:, seg], self.a[:, seg])
        if self.kind == "linear" and self.rotation:
            phi = u * self.omega[seg]
            return self.a[:, seg] * np.cos(phi) + self.e[:, seg] * np.sin(phi)
        if self.kind == "linear":
            return self.a[:, seg] + u * self.slope[:, seg]
        if self.kind == "hermite":
            c = self.c[:, :, seg]
            value = ((c[3] * u + c[2]) * u + c[1]) * u + c[0]
            return _unit(value) if self.rotation else value
        # squad(u, a, p, q, b) = slerp(2u(1-u), slerp(u, a, b), slerp(u, p, q)), no sign flipped.
        phi1 = u * self.th1[seg]
        phi2 = u * self.th2[seg]
        x = self.a[:, seg] * np.cos(phi1) + self.e1[:, seg] * np.sin(phi1)
        y = self.p[:, seg] * np.cos(phi2) + self.e2[:, seg] * np.sin(phi2)
        f, omega = _arc(x, y)
        w = 2.0 * u * (1.0 - u) * omega
        return x * np.cos(w) + f * np.sin(w)


# ----------------------------------------------------------------------------
# Storage: what a viewer decodes
# ----------------------------------------------------------------------------


def quantization_error(quantize: str | None) -> float:
    """Largest rotation angle (radians) between a unit quaternion and its stored form.

    A normalized integer encoding with divisor ``s`` moves each component by at
    most ``1/(2s)``, so the 4-vector by at most ``1/s``, and the rotation by at
    most ``2 asin(1/s)``: 6.1e-5 rad (0.0035°) for int16, 0.0157 rad (0.90°)
    for int8. ``None`` (float32) gives 0 here (about 1e-7 rad in fact).
    """
    if quantize is None:
        return 0.0
    return 2.0 * math.asin(1.0 / QUANTIZE_SCALES[quantize])


def quantized_rotations(quats, quantize: str) -> np.ndarray:
    """The quaternions a viewer decodes from ``quats`` stored as normalized ``quantize`` integers.

    See :func:`quatanim.quantize.decoded_rotations`: the same rounding the
    glTF writer stores, decoded as the glTF specification says. Not normalised.

    Parameters
    ----------
    quats : array_like, shape (n, 4)
    quantize : {"int16", "int8"}

    Returns
    -------
    ndarray, shape (n, 4)
    """
    return decoded_rotations(quats, quantize)


def _quantized_tangents(tangents: np.ndarray, quantize: str) -> np.ndarray:
    """Tangents clamped to [-1, 1], rounded to normalized integers and decoded."""
    scale = QUANTIZE_SCALES[quantize]
    return np.maximum(np.round(np.clip(tangents, -1.0, 1.0) * scale) / scale, -1.0)


@dataclass(frozen=True)
class _Storage:
    """How the output stores values: exactly (CSV), float32 (glTF) or quantised rotations."""

    float32: bool = False
    quantize: str | None = None

    def values(self, values: np.ndarray, rotation: bool, cubic: bool = False) -> np.ndarray:
        """``(n, k)`` values as decoded from the output (glTF normalises LINEAR/STEP rotations first)."""
        if rotation and not cubic:
            values = values / np.linalg.norm(values, axis=1)[:, None]
        if rotation and self.quantize:
            return quantized_rotations(values, self.quantize)
        if self.float32:
            return values.astype(np.float32).astype(np.float64)
        return values

    def tangents(self, tangents: np.ndarray, rotation: bool) -> np.ndarray:
        if rotation and self.quantize:
            return _quantized_tangents(tangents, self.quantize)
        if self.float32:
            return tangents.astype(np.float32).astype(np.float64)
        return tangents

    def clamp(self, tangents: np.ndarray, rotation: bool) -> np.ndarray:
        """Tangents as they are written (clamped to what the encoding holds)."""
        if rotation and self.quantize:
            return np.clip(tangents, -1.0, 1.0)
        return tangents


# ----------------------------------------------------------------------------
# Reference curves of many tracks in flat arrays
# ----------------------------------------------------------------------------


class _Flat:
    """Key times of many tracks in one array, track-major and time-sorted.

    ``global = time + shift[track]`` is strictly increasing over the whole array
    (tracks laid end to end, one second apart), so a single ``searchsorted``
    finds the key interval of any ``(track, time)`` pair.
    """

    def __init__(self, times: list[np.ndarray]):
        counts = np.array([t.size for t in times], dtype=np.int64)
        self.count = counts
        self.stop = np.cumsum(counts)
        self.start = self.stop - counts
        self.track = _segment_ids(counts)
        self.times = np.concatenate(times) if times else np.zeros(0)
        first = self.times[self.start]
        spans = self.times[self.stop - 1] - first
        base = np.concatenate(([0.0], np.cumsum(spans + 1.0)[:-1]))
        self.shift = base - first
        self.gtimes = self.times + self.shift[self.track]
        self.last = np.zeros(self.times.size, dtype=bool)
        self.last[self.stop - 1] = True
        self.next = np.where(self.last, np.arange(self.times.size), np.arange(self.times.size) + 1)

    def locate(self, track: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Global index of the first key of the interval holding ``t`` (clipped to the track's intervals)."""
        j = np.searchsorted(self.gtimes, t + self.shift[track], side="right") - 1
        return np.clip(j, self.start[track], np.maximum(self.stop[track] - 2, self.start[track]))


class _Reference(_Flat):
    """The original curves: each track evaluated with its interpolation code.

    Interval ``j`` (global index of its first key) holds one :class:`_Pieces`
    entry per code present; a last key is a constant entry.
    """

    def __init__(self, tracks: Sequence[Track], codes: Sequence[int], rotation: bool, loop: bool = False):
        super().__init__([t.times for t in tracks])
        self.rotation = rotation
        self.width = tracks[0].values.shape[1]
        self.key_codes = np.repeat(np.asarray(codes, dtype=np.int64), self.count)
        values = np.concatenate([t.values for t in tracks]).astype(np.float64)
        self.given = values  # as stored in the input (keys kept as keys are written exactly so)
        if rotation:
            # LINEAR / STEP / squad keys are played along shortest paths: make that explicit. CUBICSPLINE
            # keys are a curve in R^4 exactly as stored (a viewer does not flip them).
            cubic = self.key_codes == _CUBIC
            values = np.where(cubic[:, None], values, _flat_unflip(_unit(values.T).T, self.track))
        self.values = values
        nxt = self.next
        h = np.where(self.last, 1.0, self.times[nxt] - self.times)
        self.inverse_h = np.where(self.last, 0.0, 1.0 / h)
        b = values[nxt]
        self.pieces = {}
        for code in np.unique(self.key_codes):
            if code == _STEP:
                piece = _Pieces("step", rotation, values, b, h)
            elif code == _LINEAR:
                piece = _Pieces("linear", rotation, values, b, h)
            elif code == _CUBIC:
                outs = np.concatenate([t.out_tangents if c == _CUBIC else np.zeros_like(t.values)
                                       for t, c in zip(tracks, codes)])
                ins = np.concatenate([t.in_tangents if c == _CUBIC else np.zeros_like(t.values)
                                      for t, c in zip(tracks, codes)])
                piece = _Pieces("hermite", rotation, values, b, h, outs, ins[nxt])
            elif rotation:
                s = _squad_controls(self.times, values, _offsets(self.track), loop)
                piece = _Pieces("squad", rotation, values, b, h, s, s[nxt])
            else:
                m = _cubic_tangents(self.times, values, _offsets(self.track))
                piece = _Pieces("hermite", rotation, values, b, h, m, m[nxt])
            self.pieces[int(code)] = piece

    def evaluate(self, j: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Values ``(k, P)`` at times ``t`` (P,) on intervals ``j`` (P,); the formula extends slightly outside."""
        return self.evaluate_at(j, (t - self.times[j]) * self.inverse_h[j], t)

    def evaluate_at(self, j: np.ndarray, u: np.ndarray, t: np.ndarray) -> np.ndarray:
        """:meth:`evaluate` with the interval parameters ``u`` already known."""
        if _STEP in self.pieces:  # at (or after) the next key, its value: compare times, not a rounded u
            step = self.key_codes[j] == _STEP
            u = np.where(step, np.where((t >= self.times[self.next[j]]) & ~self.last[j], 1.0, 0.0), u)
        if len(self.pieces) == 1:
            (piece,) = self.pieces.values()
            return piece(j, u)
        out = np.empty((self.width, j.size))
        code = self.key_codes[j]
        for c, piece in self.pieces.items():
            m = code == c
            out[:, m] = piece(j[m], u[m])
        return out

    def derivative(self, j: np.ndarray, t: np.ndarray, side: np.ndarray) -> np.ndarray:
        """d/dt ``(k, P)`` of the curve on interval ``j`` at ``t``: ``side`` -1 left, +1 right, 0 central.

        Second-order finite differences with a step of :data:`FD_STEP` times the
        interval, on the interval's own formula (so a corner at a key gives its
        one-sided derivatives). Zero for single-key tracks.
        """
        h = np.where(self.inverse_h[j] > 0, 1.0 / np.where(self.inverse_h[j] > 0, self.inverse_h[j], 1.0), 1.0)
        delta = FD_STEP * h
        f0 = self.evaluate(j, t)
        fp, fm = self.evaluate(j, t + delta), self.evaluate(j, t - delta)
        fpp, fmm = self.evaluate(j, t + 2 * delta), self.evaluate(j, t - 2 * delta)
        if self.rotation:  # guard against a sign change between neighbouring samples
            fp, fm, fpp, fmm = (f * np.where(_dot(f, f0) < 0, -1.0, 1.0) for f in (fp, fm, fpp, fmm))
        central = (fp - fm) / (2 * delta)
        right = (-3 * f0 + 4 * fp - fpp) / (2 * delta)
        left = (3 * f0 - 4 * fm + fmm) / (2 * delta)
        out = np.where(side < 0, left, np.where(side > 0, right, central))
        return np.where(self.inverse_h[j] > 0, out, 0.0)


# ----------------------------------------------------------------------------
# The refinement
# ----------------------------------------------------------------------------


@dataclass
class _Result:
    """Per track: reduced keys and the error reached."""

    times: list[np.ndarray]
    values: list[np.ndarray]
    in_tangents: list[np.ndarray | None]
    out_tangents: list[np.ndarray | None]
    max_error: np.ndarray
    mean_error: np.ndarray
    constant: np.ndarray


class _Grid:
    """Fixed check points of every track: ``samples`` per knot interval (the knots included).

    Knots are the candidate key times (the original keys, or the frames of a
    bake). Arrays are flat over all tracks, sorted by (track, time); ``ref``
    holds the reference values ``(k, S)``.
    """

    def __init__(self, reference: _Reference, knots: _Flat, samples: int, primary: np.ndarray | None = None):
        k = knots
        per = np.where(k.last, 1, samples)
        owner = np.repeat(np.arange(k.times.size), per)
        m = np.arange(owner.size) - np.repeat(np.cumsum(per) - per, per)
        h = k.times[k.next] - k.times
        times = k.times[owner] + (m / samples) * h[owner]
        self.track = k.track[owner]
        self.time = times
        self.knot = m == 0
        # Knots tried first when splitting: all but a bake's frames (which come second).
        self.primary = self.knot & (True if primary is None else primary[owner])
        if k.times.size == reference.times.size and np.array_equal(k.times, reference.times):
            # The knots are the keys (reduce): interval and parameter are known, no search.
            last = k.last[owner]
            self.j = np.where(last, np.maximum(owner - 1, reference.start[self.track]), owner)
            self.ref = reference.evaluate_at(self.j, np.where(last, 1.0, m / samples), times)
        else:
            self.j = reference.locate(self.track, times)
            self.ref = reference.evaluate(self.j, times)  # unit for rotations: every piece kind gives unit values
        self.glob = times + reference.shift[self.track]
        counts = np.bincount(self.track, minlength=k.count.size)
        self.stop = np.cumsum(counts)
        self.start = self.stop - counts
        # At an interior original key the curve may have a corner: tangents are one-sided there.
        at_key = times == reference.times[self.j]
        self.corner = at_key & (self.j > reference.start[self.track])
        at_next = times == reference.times[reference.next[self.j]]
        self.key = np.where(at_key, self.j, np.where(at_next, reference.next[self.j], -1))

    def locate(self, track: np.ndarray, glob: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Index of the first point at or after each global time, and whether it is that time exactly."""
        pos = np.searchsorted(self.glob, glob, side="left")
        at = np.minimum(pos, self.glob.size - 1)
        return pos, (self.glob[at] == glob) & (self.track[at] == track)


class _Keys:
    """The kept keys of all tracks of one refinement, flat, sorted by (track, time)."""

    FIELDS = ("track", "time", "glob", "pos", "on_grid", "raw", "out", "stored", "tin", "tout", "sin", "sout",
              "done", "max", "mean")

    def __init__(self, **arrays):
        for name in self.FIELDS:
            setattr(self, name, arrays[name])

    def insert(self, at: np.ndarray, other: "_Keys") -> None:
        for name in self.FIELDS:
            setattr(self, name, np.insert(getattr(self, name), at, getattr(other, name), axis=0))

    def last_of_track(self) -> np.ndarray:
        last = np.ones(self.track.size, dtype=bool)
        last[:-1] = self.track[1:] != self.track[:-1]
        return last


class _Refiner:
    """Top-down refinement of many tracks of one kind (rotation or vector) and one output mode.

    Two stages share one loop (see the module docstring): first on the knots
    alone (each check is an original key), then on the dense grid plus evenly
    spaced points of every kept segment, starting from the first stage's keys.
    """

    def __init__(self, reference: _Reference, mode: str, tolerance: np.ndarray, storage: _Storage,
                 samples: int, segment_samples: int, knots: list[np.ndarray] | None = None,
                 snap: bool = False, discover: bool = False, secondary: list[np.ndarray | None] | None = None):
        self.ref = reference
        self.on_settled: Callable[[float], None] | None = None  # seconds of curve checked, for progress
        self.snap = snap
        self.discover = discover
        self.discovered: list[tuple[int, float]] = []
        self.mode = mode
        self.rotation = reference.rotation
        self.tol = np.asarray(tolerance, dtype=np.float64)
        self.storage = storage
        knots = knots if knots is not None else [reference.times[a:b] for a, b in zip(reference.start, reference.stop)]
        self.knots = _Flat(knots)
        primary = None
        if secondary is not None:
            primary = np.concatenate([~np.isin(k, np.setdiff1d(sec, reference.times[a:b])) if sec is not None
                                      else np.ones(k.size, dtype=bool)
                                      for k, sec, a, b in zip(knots, secondary, reference.start, reference.stop)])
        self.coarse = _Grid(reference, self.knots, 1, primary)
        if mode == "step":  # piecewise constant against piecewise constant: the knots are exact checks
            self.fine, self.segment_samples = self.coarse, 0
        else:
            self.fine = _Grid(reference, self.knots, max(int(samples), 1), primary)
            self.segment_samples = max(int(segment_samples), 0)

    # -- keys --------------------------------------------------------------------------------

    def _new_keys(self, grid: _Grid, track: np.ndarray, time: np.ndarray, source: np.ndarray) -> _Keys:
        """Keys at ``time`` on ``track``; ``source`` = index of each in ``grid``, or -1 for other times."""
        on = source >= 0
        src = np.where(on, source, 0)
        glob = time + self.ref.shift[track]
        j = np.where(on, grid.j[src], self.ref.locate(track, time))
        raw = grid.ref[:, src].copy()
        off = ~on
        if off.any():
            raw[:, off] = self.ref.evaluate(j[off], time[off])
        if self.rotation:
            raw = _unit(raw)
        tin = tout = np.zeros_like(raw)
        if self.mode == "cubic":
            first = time <= self.ref.times[self.ref.start[track]]
            end = time >= self.ref.times[self.ref.stop[track] - 1]
            corner = on & grid.corner[src] & ~first & ~end
            side_in = np.where(first, 1, np.where(end | corner, -1, 0))
            side_out = np.where(end, -1, np.where(first | corner, 1, 0))
            tin = self.ref.derivative(np.where(corner, j - 1, j), time, side_in)
            tout = self.ref.derivative(j, time, side_out)
            if self.rotation:  # tangent to the sphere at the (unit) key
                tin = tin - raw * _dot(tin, raw)
                tout = tout - raw * _dot(tout, raw)
            tin = self.storage.clamp(tin, self.rotation)
            tout = self.storage.clamp(tout, self.rotation)
        raw, tin, tout = raw.T, tin.T, tout.T
        out = raw
        if self.mode != "cubic":  # a key at an original key is that key, exactly as the input stores it
            key = np.where(on, grid.key[src], -1)
            same = key >= 0
            if same.any():
                out = raw.copy()
                out[same] = self.ref.given[key[same]]
        n = time.size
        pos, at = self.grid.locate(track, glob)
        return _Keys(
            track=track, time=time, glob=glob, pos=pos, on_grid=at, raw=raw, out=out,
            stored=self.storage.values(out, self.rotation, self.mode == "cubic"), tin=tin, tout=tout,
            sin=self.storage.tangents(tin, self.rotation), sout=self.storage.tangents(tout, self.rotation),
            done=np.zeros(n, dtype=bool), max=np.zeros(n), mean=np.zeros(n),
        )

    def _initial_keys(self, starts: list[np.ndarray]) -> _Keys:
        counts = np.array([s.size for s in starts], dtype=np.int64)
        track = _segment_ids(counts)
        time = np.concatenate(starts) if starts else np.zeros(0)
        grid = self.fine
        pos, at = grid.locate(track, time + self.ref.shift[track])
        return self._new_keys(grid, track, time, np.where(at, np.minimum(pos, grid.glob.size - 1), -1))

    # -- the output curve and errors ------------------------------------------------------------

    def _error(self, reference: np.ndarray, output: np.ndarray) -> np.ndarray:
        if self.rotation:
            return _angle(reference, output)
        return _norm(reference - output)

    def _pieces(self, keys: _Keys, a: np.ndarray) -> _Pieces:
        """The output curve of segments ``a -> a + 1`` as played."""
        b = a + 1
        h = keys.time[b] - keys.time[a]
        va, vb = keys.stored[a], keys.stored[b]
        if self.rotation and self.mode != "cubic":
            va, vb = _unit(va.T).T, _unit(vb.T).T
        if self.mode == "step":
            return _Pieces("step", self.rotation, va, vb, h)
        if self.mode == "slerp":
            return _Pieces("linear", self.rotation, va, vb, h)
        if self.mode == "cubic":
            return _Pieces("hermite", self.rotation, va, vb, h, keys.sout[a], keys.sin[b])
        # squad: inner control points (tangents for vectors) from each key's neighbours
        offsets = _offsets(keys.track)
        if self.rotation:
            values = _flat_unflip(_unit(keys.stored.T).T, keys.track)
            s = _squad_controls(keys.time, values, offsets)
            return _Pieces("squad", True, values[a], values[b], h, s[a], s[b])
        m = _cubic_tangents(keys.time, keys.stored, offsets)
        return _Pieces("hermite", False, va, vb, h, m[a], m[b])

    # -- the loop ------------------------------------------------------------------------------

    def run(self, required: list[np.ndarray | None] | None = None) -> _Result:
        """Refine every track; ``required[i]`` are key times track ``i`` starts from (then never collapsed)."""
        ntracks = self.knots.count.size
        fine = self.fine
        required = list(required) if required is not None else [None] * ntracks
        free = np.array([r is None for r in required], dtype=bool)
        # Constant channels: every check value within tolerance of the first one (as stored).
        held = self.storage.values(fine.ref[:, fine.start].T, self.rotation, self.mode == "cubic").T
        if self.rotation:
            held = _unit(held)
        e = self._error(fine.ref, held[:, fine.track])
        const_max = np.maximum.reduceat(e, fine.start)
        const_mean = np.add.reduceat(e, fine.start) / np.maximum(fine.stop - fine.start, 1)
        constant = (const_max <= self.tol) & free
        starts = []
        for i in range(ntracks):  # initial key times per track: both ends, or the required ones
            if constant[i]:
                starts.append(np.zeros(0))
            elif required[i] is not None:
                starts.append(np.asarray(required[i], dtype=np.float64))
            else:
                starts.append(np.unique(fine.time[[fine.start[i], fine.stop[i] - 1]]))
        self.grid = fine
        keys = self._initial_keys(starts)
        iterations = 0
        for grid, samples in ((self.coarse, 0), (self.fine, self.segment_samples)):
            self.grid = grid
            keys.pos, keys.on_grid = grid.locate(keys.track, keys.glob)
            keys.done[:] = keys.last_of_track()
            while True:
                a = np.flatnonzero(~keys.done)
                if a.size == 0:
                    break
                iterations += 1
                self._iterate(grid, samples, keys, a, grid is self.fine)
            if grid is self.fine:
                break
        logger.debug("refined %d tracks in %d iterations", ntracks, iterations)
        return self._collect(keys, constant, const_max, const_mean)

    def _iterate(self, grid: _Grid, samples: int, keys: _Keys, a: np.ndarray, fine: bool) -> None:
        """Check the segments ``a -> a + 1`` (in chunks of about :data:`CHUNK_POINTS` points), split the bad ones."""
        b = a + 1
        lo = keys.pos[a] + keys.on_grid[a]
        size = np.maximum(keys.pos[b] - lo, 0) + (samples + 2 if fine else 0)
        ends = np.cumsum(size)
        cuts = np.searchsorted(ends, np.arange(CHUNK_POINTS, int(ends[-1]), CHUNK_POINTS), side="left") + 1
        bounds = np.unique(np.concatenate(([0], cuts, [a.size])))
        parts = [self._check(grid, samples, keys, a[i:j], fine) for i, j in zip(bounds[:-1], bounds[1:]) if j > i]
        worst, mean, violate, pick_t, pick_source, pick_knot = (np.concatenate(x) for x in zip(*parts))
        track = keys.track[a]
        if fine and self.discover and violate.any():
            # A split at a point that is not a candidate: make it one and refine the track again
            # from scratch (see _run), so that every key of the result is a candidate's.
            odd = violate & ~pick_knot
            if odd.any():
                self.discovered.extend(zip(track[odd].tolist(), pick_t[odd].tolist()))
                restart = np.zeros(self.knots.count.size, dtype=bool)
                restart[track[odd]] = True
                keys.done |= restart[keys.track]
                violate &= ~restart[track]
        passed = ~violate
        keys.done[a[passed]] = True
        keys.max[a[passed]] = worst[passed]
        keys.mean[a[passed]] = mean[passed]
        if self.on_settled is not None:
            self.on_settled(float(np.sum(keys.time[b[passed]] - keys.time[a[passed]])))
        if not violate.any():
            return
        new = self._new_keys(grid, track[violate], pick_t[violate], pick_source[violate])
        if self.mode == "squad":  # the neighbours' inner control points change: check them again
            last = keys.last_of_track()
            before_a = a[violate] - 1
            before_a = before_a[(before_a >= 0) & ~last[np.maximum(before_a, 0)]]
            keys.done[before_a] = False
            after = b[violate]
            keys.done[after[~last[after]]] = False
        keys.insert(b[violate], new)

    def _check(self, grid: _Grid, samples: int, keys: _Keys, a: np.ndarray, fine: bool):
        """Errors of the segments ``a -> a + 1``: per segment the worst and mean error, whether to split, where.

        Coarse stage (``fine=False``): the grid points strictly inside. Fine stage:
        the segment's two keys (their stored values are checked too), the grid
        points inside and ``samples`` evenly spaced points, in time order; then
        every local maximum within :data:`REFINE_BAND` of the tolerance is
        refined by evaluating the error again at the vertex of the parabola
        through it and its two neighbours.
        """
        b = a + 1
        nseg = a.size
        ta, tb = keys.time[a], keys.time[b]
        h = tb - ta
        track = keys.track[a]
        tol = self.tol[track]
        lo = keys.pos[a] + keys.on_grid[a]
        counts = np.maximum(keys.pos[b] - lo, 0)
        inner = _ranges(lo, counts)
        inner_seg = _segment_ids(counts)
        m = samples if fine else 0
        ends = 2 if fine else 0
        size = counts + m + ends
        offset = np.cumsum(size) - size
        total = int(size.sum())
        t = np.empty(total)
        seg = np.repeat(np.arange(nseg), size)
        source = np.full(total, -1, dtype=np.int64)
        knot = np.zeros(total, dtype=bool)
        primary = np.zeros(total, dtype=bool)
        reference = np.empty((self.ref.width, total))
        # Positions in time order within each segment.
        rank = np.arange(inner.size) - np.repeat(np.cumsum(counts) - counts, counts)
        u_inner = (grid.time[inner] - ta[inner_seg]) / h[inner_seg]
        composite = 2.0 * inner_seg + u_inner             # increasing: segment, then time
        if m:
            seg_u = np.repeat(np.arange(nseg), m)
            k = np.tile(np.arange(1, m + 1), nseg)
            composite_u = 2.0 * seg_u + k / (m + 1)
            # uniform points before each grid point (strictly), grid points before each uniform point
            before = np.searchsorted(composite_u, composite, side="left") - m * inner_seg
            grid_before = np.searchsorted(composite, composite_u, side="right") - (np.cumsum(counts) - counts)[seg_u]
        else:
            before = 0
        at = offset[inner_seg] + (1 if fine else 0) + rank + before
        t[at] = grid.time[inner]
        source[at] = inner
        knot[at] = grid.knot[inner]
        primary[at] = grid.primary[inner]
        reference[:, at] = grid.ref[:, inner]
        if fine:
            first, last = offset, offset + size - 1
            t[first], t[last] = ta, tb
            source[first] = source[last] = -2          # keys already: never inserted again
            reference[:, first] = keys.raw[a].T
            reference[:, last] = keys.raw[b].T
        if m:
            t_u = ta[seg_u] + (k / (m + 1)) * h[seg_u]
            at_u = offset[seg_u] + 1 + (k - 1) + grid_before
            t[at_u] = t_u
            ref_u = self.ref.evaluate(self.ref.locate(track[seg_u], t_u), t_u)
            reference[:, at_u] = ref_u
        pieces = self._pieces(keys, a)
        error = self._error(reference, pieces(seg, (t - ta[seg]) / h[seg])) if total else np.zeros(0)

        if total:
            starts = offset[size > 0]
            worst = np.zeros(nseg)
            worst[size > 0] = np.maximum.reduceat(error, starts)
        else:
            worst = np.zeros(nseg)
        if fine:  # time-weighted mean (trapezoids)
            area = np.zeros(nseg)
            pair = seg[1:] == seg[:-1]
            np.add.at(area, seg[1:][pair], 0.5 * (error[1:] + error[:-1])[pair] * np.diff(t)[pair])
            mean = area / h
        else:
            mean = np.bincount(seg, weights=error, minlength=nseg) / np.maximum(np.bincount(seg, minlength=nseg), 1)

        extra_t = extra_seg = extra_error = None
        if fine and total > 2:
            # Parabolic refinement of every interior local maximum near the tolerance.
            mid = np.arange(1, total - 1)
            interior = (seg[mid] == seg[mid - 1]) & (seg[mid] == seg[mid + 1])
            e0, e1, e2 = error[mid - 1], error[mid], error[mid + 1]
            peak = interior & (e1 >= e0) & (e1 >= e2) & (e1 > (1.0 - REFINE_BAND) * tol[seg[mid]])
            i = mid[peak]
            if i.size:
                t0, t1, t2 = t[i - 1], t[i], t[i + 1]
                e0, e1, e2 = error[i - 1], error[i], error[i + 1]
                d1, d2 = t1 - t0, t1 - t2
                denominator = d1 * (e1 - e2) - d2 * (e1 - e0)
                safe = np.abs(denominator) > 0
                vertex = t1 - 0.5 * (d1 * d1 * (e1 - e2) - d2 * d2 * (e1 - e0)) / np.where(safe, denominator, 1.0)
                vertex = np.where(safe, np.clip(vertex, t0, t2), 0.5 * (t0 + t2))
                vs = seg[i]
                ref_v = self.ref.evaluate(self.ref.locate(track[vs], vertex), vertex)
                extra_error = self._error(ref_v, pieces(vs, (vertex - ta[vs]) / h[vs]))
                extra_t, extra_seg = vertex, vs
                np.maximum.at(worst, vs, extra_error)

        # Split point: the worst violating knot (original key or discovered; a bake's frames second),
        # else the worst violating point.
        if extra_t is not None:
            t = np.concatenate([t, extra_t])
            seg = np.concatenate([seg, extra_seg])
            error = np.concatenate([error, extra_error])
            source = np.concatenate([source, np.full(extra_t.size, -1)])
            knot = np.concatenate([knot, np.zeros(extra_t.size, dtype=bool)])
            primary = np.concatenate([primary, np.zeros(extra_t.size, dtype=bool)])
        over = error > tol[seg]
        # original keys first (a bake's frames next), then any other point
        priority = np.where(over, np.where(primary, 3.0, np.where(knot, 2.0, 1.0)), 0.0)
        score = priority * (1.0 + (error.max() if error.size else 0.0)) + error
        score[source == -2] = -1.0
        best = np.full(nseg, -1.0)
        np.maximum.at(best, seg, score)
        hit = np.flatnonzero((score == best[seg]) & (score >= 0))
        pick = np.full(nseg, t.size)
        np.minimum.at(pick, seg[hit], hit)
        # Baking (``snap``): no knot over the bound but some point is: split at the knot nearest to
        # that point, if any, so that keys stay on the frames wherever they can.
        if self.snap and t.size:
            chosen = np.minimum(pick, t.size - 1)
            nearest = (pick < t.size) & ~knot[chosen] & (best > 0)
            if nearest.any() and knot.any():
                k_idx = np.flatnonzero(knot)
                k_seg = seg[k_idx]
                distance = np.abs(t[k_idx] - t[chosen][k_seg])
                closest = np.full(nseg, np.inf)
                np.minimum.at(closest, k_seg, distance)
                winner = k_idx[distance == closest[k_seg]]
                first_winner = np.full(nseg, t.size)
                np.minimum.at(first_winner, seg[winner], winner)
                use = nearest & (first_winner < t.size)
                pick = np.where(use, first_winner, pick)

        splittable = h > MIN_SPLIT * np.maximum(1.0, np.abs(tb))
        if t.size:  # between candidates, subdivide an original key interval at most SUBDIVISION_LIMIT times
            chosen = np.minimum(pick, t.size - 1)
            interval = np.full(nseg, np.inf)
            for where in (ta, tb, t[chosen]):  # the shortest original interval the segment touches
                j = self.ref.locate(track, where)
                inverse = self.ref.inverse_h[j]
                interval = np.minimum(interval, np.where(inverse > 0, 1.0 / np.where(inverse > 0, inverse, 1.0), np.inf))
                j = self.ref.locate(track, np.maximum(where - 1e-9 * np.maximum(1.0, np.abs(where)), ta))
                inverse = self.ref.inverse_h[j]
                interval = np.minimum(interval, np.where(inverse > 0, 1.0 / np.where(inverse > 0, inverse, 1.0), np.inf))
            splittable &= knot[chosen] | (h * SUBDIVISION_LIMIT >= interval)
        # Only a point inside can be fixed by a split (a stored key's own error cannot).
        inside = np.zeros(nseg)
        np.maximum.at(inside, seg, np.where(source == -2, 0.0, error))
        violate = (inside > tol) & splittable & (pick < t.size)
        chosen = np.minimum(pick, max(t.size - 1, 0))
        if t.size == 0:
            empty = np.zeros(nseg)
            return worst, mean, np.zeros(nseg, dtype=bool), empty, np.full(nseg, -1), np.zeros(nseg, dtype=bool)
        violate &= source[chosen] != -2
        return worst, mean, violate, t[chosen], source[chosen], knot[chosen]

    def _collect(self, keys: _Keys, constant, const_max, const_mean) -> _Result:
        ntracks = self.knots.count.size
        counts = np.bincount(keys.track, minlength=ntracks)
        stop = np.cumsum(counts)
        start = stop - counts
        inside = ~keys.last_of_track()
        seg_h = np.zeros(keys.time.size)
        seg_h[:-1] = np.where(inside[:-1], keys.time[1:] - keys.time[:-1], 0.0)
        max_error = const_max.copy()
        mean_error = const_mean.copy()
        present = counts > 0
        if keys.time.size:
            max_error[present] = np.maximum.reduceat(np.where(inside, keys.max, 0.0), start[present])
            weighted = np.add.reduceat(keys.mean * seg_h, start[present])
            span = np.add.reduceat(seg_h, start[present])
            mean_error[present] = np.where(span > 0, weighted / np.where(span > 0, span, 1.0), 0.0)
        raw = keys.out
        cubic = self.mode == "cubic"
        fine = self.fine
        times, values, tins, touts = [], [], [], []
        for i in range(ntracks):  # the output arrays of each track (one slice each)
            if constant[i]:
                s0, s1 = fine.start[i], fine.stop[i] - 1
                value = fine.ref[:, s0]
                if not cubic and fine.key[s0] >= 0:
                    value = self.ref.given[fine.key[s0]]
                ends = np.unique(fine.time[[s0, s1]])
                times.append(ends)
                values.append(np.tile(value, (ends.size, 1)))
                tins.append(np.zeros_like(values[-1]) if cubic else None)
                touts.append(np.zeros_like(values[-1]) if cubic else None)
                continue
            sl = slice(start[i], stop[i])
            times.append(keys.time[sl].copy())
            values.append(raw[sl].copy())
            tins.append(keys.tin[sl].copy() if cubic else None)
            touts.append(keys.tout[sl].copy() if cubic else None)
        return _Result(times, values, tins, touts, max_error, mean_error, constant)


# ----------------------------------------------------------------------------
# Reports
# ----------------------------------------------------------------------------


@dataclass
class ChannelReport:
    """Keys and error of one reduced channel.

    Errors are radians for rotations and file units for translation and scale.
    ``tolerance`` is the bound applied to this channel (for rotations with a
    ``distance`` and a hierarchy, the joint's share of the chain budget).
    ``lever`` is the distance from the joint to the farthest chain end used to
    turn its angle into a displacement (``distance`` plus bone lengths).
    """

    clip: str
    target: str
    path: str
    interpolation: str
    keys_before: int
    keys_after: int
    max_error: float
    mean_error: float
    tolerance: float
    reduced: bool = True
    lever: float | None = None
    source_interpolation: str = ""

    @property
    def within_tolerance(self) -> bool:
        return not self.reduced or self.max_error <= self.tolerance * (1.0 + 1e-9)

    @property
    def displacement(self) -> float | None:
        """``2 lever sin(max_error / 2)`` for rotations with a distance."""
        if self.lever is None or self.path != "rotation":
            return None
        return float(displacement(self.max_error, self.lever))

    def to_dict(self) -> dict:
        data = {
            "clip": self.clip, "node": self.target, "path": self.path, "interpolation": self.interpolation,
            "input_interpolation": self.source_interpolation or self.interpolation,
            "keys_before": self.keys_before, "keys_after": self.keys_after, "reduced": self.reduced,
            "max_error": self.max_error, "mean_error": self.mean_error, "tolerance": self.tolerance,
            "within_tolerance": self.within_tolerance,
        }
        if self.path == "rotation":
            data["unit"] = "rad"
            data["max_error_deg"] = math.degrees(self.max_error)
            data["mean_error_deg"] = math.degrees(self.mean_error)
            data["tolerance_deg"] = math.degrees(self.tolerance)
        else:
            data["unit"] = "file units"
        if self.lever is not None and self.path == "rotation":
            data["lever"] = self.lever
            data["displacement"] = self.displacement
        return data


@dataclass
class ReduceReport:
    """What :func:`reduce_clip` / :func:`reduce_asset` / :func:`bake_cubic` did, per channel.

    Attributes
    ----------
    channels : list of ChannelReport
    settings : dict
        ``tolerance`` (radians), ``method``, ``distance``, ``position_tolerance``,
        ``scale_tolerance``, ``quantize``, ``reference``.
    chain_error : float or None
        With ``distance``: the largest bound on the displacement of a chain end,
        ``max_C Σ_i 2 r_iC sin(ε_i / 2)`` over the chains, from the errors reached.
    displacement_tolerance : float or None
        With ``distance``: ``2 D sin(tolerance / 2)``.
    seconds : float
        Time taken.
    """

    channels: list[ChannelReport]
    settings: dict
    chain_error: float | None = None
    displacement_tolerance: float | None = None
    seconds: float = 0.0

    @property
    def keys_before(self) -> int:
        return sum(c.keys_before for c in self.channels)

    @property
    def keys_after(self) -> int:
        return sum(c.keys_after for c in self.channels)

    def max_error(self, path: str = "rotation") -> float:
        """Largest error over the channels of ``path`` (0 when there are none)."""
        return max((c.max_error for c in self.channels if c.path == path), default=0.0)

    def mean_error(self, path: str = "rotation") -> float:
        """Mean error over the channels of ``path``, weighted by their key counts before."""
        chosen = [c for c in self.channels if c.path == path and c.reduced]
        weight = sum(c.keys_before for c in chosen)
        return sum(c.mean_error * c.keys_before for c in chosen) / weight if weight else 0.0

    @property
    def within_tolerance(self) -> bool:
        return all(c.within_tolerance for c in self.channels)

    def to_dict(self) -> dict:
        settings = dict(self.settings)
        settings["tolerance_deg"] = math.degrees(settings["tolerance"])
        data = {
            "settings": settings,
            "keys_before": self.keys_before,
            "keys_after": self.keys_after,
            "max_error": {path: self.max_error(path) for path in ("rotation", "translation", "scale")
                          if any(c.path == path for c in self.channels)},
            "mean_error": {path: self.mean_error(path) for path in ("rotation", "translation", "scale")
                           if any(c.path == path for c in self.channels)},
            "within_tolerance": self.within_tolerance,
            "seconds": self.seconds,
            "channels": [c.to_dict() for c in self.channels],
        }
        if "rotation" in data["max_error"]:
            data["max_error_deg"] = math.degrees(data["max_error"]["rotation"])
        if self.chain_error is not None:
            data["chain_error"] = self.chain_error
            data["displacement_tolerance"] = self.displacement_tolerance
        return data

    def summary(self) -> str:
        """A plain-text table: keys before/after and errors per channel, then totals."""
        s = self.settings
        lines = []
        rows = [("clip", "node", "channel", "keys", "kept", "max error", "mean error")]
        for c in self.channels:
            if c.path == "rotation":
                err = (f"{math.degrees(c.max_error):.4g}°", f"{math.degrees(c.mean_error):.4g}°")
            else:
                err = (f"{c.max_error:.4g}", f"{c.mean_error:.4g}")
            kept = str(c.keys_after) if c.reduced else f"{c.keys_after} (kept)"
            how = c.interpolation
            if c.source_interpolation and c.source_interpolation != c.interpolation:
                how = f"{c.source_interpolation}->{c.interpolation}"
            rows.append((c.clip, c.target, f"{c.path} {how}", str(c.keys_before), kept) + err)
        widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
        for r in rows:
            lines.append("  ".join(cell.ljust(w) if k < 3 else cell.rjust(w) for k, (cell, w) in
                                   enumerate(zip(r, widths))).rstrip())
        before, after = self.keys_before, self.keys_after
        saved = 100.0 * (1.0 - after / before) if before else 0.0
        total = (f"{before} -> {after} keys ({saved:.1f}% fewer); method {s['method']}, "
                 f"tolerance {math.degrees(s['tolerance']):.4g}°")
        if any(c.path == "rotation" for c in self.channels):
            total += (f"; rotation max {math.degrees(self.max_error()):.4g}°, "
                      f"mean {math.degrees(self.mean_error()):.4g}°")
        if s.get("quantize"):
            total += f" (including {s['quantize']} quantisation)"
        if self.chain_error is not None:
            total += (f"; chain ends moved at most {self.chain_error:.4g} "
                      f"(bound {self.displacement_tolerance:.4g} at distance {s['distance']:.4g})")
        lines.append(total)
        lines.append(f"{self.seconds:.2f} s")
        return "\n".join(lines)


# ----------------------------------------------------------------------------
# Skeletons and the per-joint share of a chain's budget
# ----------------------------------------------------------------------------


@dataclass
class Skeleton:
    """A node hierarchy: ``names``, ``parents`` (index, -1 for roots), ``offsets`` (J, 3).

    ``ends`` adds, per joint index, the length of a segment beyond it that ends a
    chain (a BVH ``End Site``).
    """

    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    ends: dict[int, float] = field(default_factory=dict)


def skeleton_of(asset: Asset) -> Skeleton | None:
    """The node hierarchy of ``asset`` (glTF nodes, a BVH skeleton), or None (CSV: no hierarchy)."""
    source = asset.source
    if source is None:
        return None
    document = getattr(source, "json", None)
    if isinstance(document, dict):  # glTF: nodes with children, rest translations (or matrices)
        nodes = document.get("nodes") or []
        names = list(getattr(source, "node_names", None) or [f"node{i}" for i in range(len(nodes))])
        parents = [-1] * len(nodes)
        offsets = np.zeros((len(nodes), 3))
        for i, node in enumerate(nodes):
            if not isinstance(node, dict):
                continue
            for child in node.get("children") or []:
                if isinstance(child, int) and 0 <= child < len(nodes) and child != i:
                    parents[child] = i
            if isinstance(node.get("translation"), list) and len(node["translation"]) == 3:
                offsets[i] = node["translation"]
            elif isinstance(node.get("matrix"), list) and len(node["matrix"]) == 16:
                offsets[i] = node["matrix"][12:15]  # column-major: the 4th column
        return Skeleton(names, parents, offsets)
    names = getattr(source, "names", None)
    parents = getattr(source, "parents", None)
    offsets = getattr(source, "offsets", None)
    if names is None or parents is None or offsets is None:
        return None
    ends = {int(k): float(np.linalg.norm(v)) for k, v in (getattr(source, "end_sites", None) or {}).items()}
    return Skeleton(list(names), [int(p) for p in parents], np.asarray(offsets, dtype=np.float64).reshape(-1, 3), ends)


def _chains(clip: Clip, tolerance: float, distance: float, skeleton: Skeleton | None):
    """Per rotation target: (angle tolerance, lever, [(chain id, r_iC)]) and the chain counts.

    See the module docstring ("Distance and hierarchies").
    """
    budget = 2.0 * distance * math.sin(tolerance / 2.0)
    rotated = {t.target for t in clip.tracks if t.path == "rotation"}
    joints: dict[str, list[tuple[int, float]]] = {name: [] for name in rotated}
    counts: list[int] = []
    index = {name: i for i, name in enumerate(skeleton.names)} if skeleton is not None else {}
    if skeleton is not None:
        n = len(skeleton.names)
        lengths = np.linalg.norm(skeleton.offsets, axis=1)
        for track in clip.tracks:  # animated bone lengths: the longest key
            if track.path == "translation" and track.target in index:
                lengths[index[track.target]] = max(lengths[index[track.target]],
                                                   float(np.max(np.linalg.norm(track.values, axis=1))))
        has_child = [False] * n
        for i, p in enumerate(skeleton.parents):
            if 0 <= p < n:
                has_child[p] = True
        for leaf in (i for i in range(n) if not has_child[i]):
            path = []
            k, guard = leaf, 0
            while 0 <= k < n and guard <= n:
                path.append(k)
                k, guard = skeleton.parents[k], guard + 1
            animated = [k for k in path if skeleton.names[k] in rotated]
            if not animated:
                continue
            chain = len(counts)
            counts.append(len(animated))
            reach = distance + skeleton.ends.get(leaf, 0.0)  # from joint path[i] to the chain end
            for k in path:  # leaf first, going up
                if skeleton.names[k] in rotated:
                    joints[skeleton.names[k]].append((chain, reach))
                reach += lengths[k]
    for name in rotated:  # not in the hierarchy: a chain of its own
        if not joints[name]:
            joints[name].append((len(counts), distance))
            counts.append(1)
    result = {}
    for name, links in joints.items():
        angles = [2.0 * math.asin(min(1.0, budget / (2.0 * counts[c] * r))) for c, r in links]
        result[name] = (min(angles), max(r for _, r in links), links)
    return result, counts, budget


def chain_levers(clip: Clip, distance: float, skeleton: Skeleton | None) -> dict[str, float]:
    """Per rotation target of ``clip``: its lever at ``distance``, as ``reduce(..., distance=D)`` uses it.

    The lever is ``D`` plus the bone lengths from the joint to the farthest end of
    its chains (``D`` alone without a hierarchy); see the module docstring,
    "Distance and hierarchies". :func:`displacement` turns an angle into the
    displacement of that chain end.
    """
    chains, _, _ = _chains(clip, 0.0, float(distance), skeleton)
    return {name: lever for name, (_, lever, _) in chains.items()}


def displacement(angle, lever):
    """``2 lever sin(angle / 2)``: how far a rotation error ``angle`` (radians) moves a point ``lever`` away."""
    return 2.0 * np.asarray(lever, dtype=np.float64) * np.sin(np.asarray(angle, dtype=np.float64) / 2.0)


def _chain_error(chains, errors: dict[str, float], counts) -> float:
    total = [0.0] * len(counts)
    for name, (_, _, links) in chains.items():
        for chain, reach in links:
            total[chain] += 2.0 * reach * math.sin(errors.get(name, 0.0) / 2.0)
    return max(total, default=0.0)


# ----------------------------------------------------------------------------
# Public entry points
# ----------------------------------------------------------------------------


def _check_settings(tolerance, method, distance, position_tolerance, scale_tolerance, quantize, reference,
                    samples, segment_samples, float32=False) -> float:
    try:
        tolerance = float(tolerance)
    except (TypeError, ValueError):
        raise InputError(f"expected `tolerance` to be a number of radians, got {tolerance!r}") from None
    if not math.isfinite(tolerance) or tolerance <= 0:
        raise InputError(f"expected `tolerance` to be a finite angle > 0 (radians), got {tolerance!r}")
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    if reference not in REFERENCES:
        raise InputError(f"unknown reference {reference!r}; expected one of {', '.join(REFERENCES)}")
    if quantize is not None and quantize not in QUANTIZE:
        raise InputError(f"unknown quantize {quantize!r}; expected one of {', '.join(QUANTIZE)}")
    for name, value in (("distance", distance), ("position_tolerance", position_tolerance),
                        ("scale_tolerance", scale_tolerance)):
        if value is not None and (not math.isfinite(float(value)) or float(value) <= 0):
            raise InputError(f"expected `{name}` to be a finite number > 0, got {value!r}")
    if int(samples) < 1 or int(segment_samples) < 0:
        raise InputError(f"expected `samples` >= 1 and `segment_samples` >= 0, got {samples} and {segment_samples}")
    if float32 and tolerance <= FLOAT32_FLOOR:
        raise InputError(
            f"a rotation stored as float32 can be off by about 2.4e-7 rad on its own; expected a tolerance above "
            f"{FLOAT32_FLOOR:g} rad ({math.degrees(FLOAT32_FLOOR):.2g}°), got {tolerance:.3g} rad")
    if tolerance <= quantization_error(quantize):
        raise InputError(
            f"a rotation stored as {quantize} can be off by up to {math.degrees(quantization_error(quantize)):.3g}°, "
            f"more than the tolerance {math.degrees(tolerance):.3g}°; expected a larger tolerance"
            + (" or int16" if quantize == "int8" else "")
        )
    return tolerance


_OUTPUT_INTERPOLATION = {"step": "STEP", "slerp": "LINEAR", "squad": "LINEAR", "cubic": "CUBICSPLINE"}


@dataclass
class _Job:
    """One track to reduce, with its settings."""

    clip: int
    track: Track
    tolerance: float
    mode: str
    code: int
    lever: float | None = None
    knots: np.ndarray | None = None
    secondary: np.ndarray | None = None


def _code(track: Track, reference: str, method: str) -> int:
    if track.interpolation == "STEP":
        return _STEP
    if reference == "squad":
        return _SQUAD
    if reference == "slerp":
        return _LINEAR
    played = track.meta.get("reduced")
    if isinstance(played, dict) and played.get("method") == "squad":  # keys reduced for squad are played so
        return _SQUAD
    return _CODES[track.interpolation]


def _run(jobs: list[_Job], storage: _Storage, samples: int, segment_samples: int, loop: bool,
         required: dict[int, np.ndarray] | None = None, progress: "_Progress | None" = None) -> dict[int, tuple]:
    """Reduce every job, batched by (rotation or vector, output mode); returns per job index its results.

    A track whose dense check wants a key where no candidate is gets that point
    as a candidate and is refined again, up to :data:`DISCOVERY_ROUNDS` times
    (after that such keys are inserted directly). Then every key comes from a
    candidate, and reducing the result again replays the same decisions.
    """
    groups: dict[tuple, list[int]] = {}
    for i, job in enumerate(jobs):
        groups.setdefault((job.track.path == "rotation", job.mode), []).append(i)
    out = {}
    for (rotation, mode), members in groups.items():
        snap = any(jobs[i].knots is not None for i in members)
        knots = {i: jobs[i].knots if jobs[i].knots is not None else jobs[i].track.times for i in members}
        pending = list(members)
        # Vectors are handled divided by a power of two near their magnitude: exact, and values near the
        # float64 limits (a translation of 1e308) neither overflow in differences nor lose their small keys.
        scale = {i: 1.0 if rotation else _power_of_two(jobs[i].track) for i in members}
        scaled = {i: jobs[i].track if scale[i] == 1.0 else _scaled(jobs[i].track, scale[i]) for i in members}
        for round_ in range(DISCOVERY_ROUNDS + 1):
            tracks = [scaled[i] for i in pending]
            reference = _Reference(tracks, [jobs[i].code for i in pending], rotation, loop)
            refiner = _Refiner(reference, mode, np.array([jobs[i].tolerance / scale[i] for i in pending]), storage,
                               samples, segment_samples, [knots[i] for i in pending], snap=snap,
                               discover=round_ < DISCOVERY_ROUNDS, secondary=[jobs[i].secondary for i in pending])
            wanted = None if required is None else [required.get(i) for i in pending]
            if progress is not None:
                refiner.on_settled = progress.add
            result = refiner.run(wanted)
            found: dict[int, list[float]] = {}
            for k, time in refiner.discovered:
                found.setdefault(pending[k], []).append(time)
            for k, i in enumerate(pending):
                if i in found:
                    knots[i] = np.union1d(knots[i], found[i])
                    continue
                c = scale[i]
                tin, tout = result.in_tangents[k], result.out_tangents[k]
                values = result.values[k] * c
                if c != 1.0 and mode != "cubic":  # keys at original keys: the given values, exactly
                    at = np.isin(result.times[k], jobs[i].track.times)
                    index = np.searchsorted(jobs[i].track.times, result.times[k][at])
                    values[at] = jobs[i].track.values[index]
                if tin is not None and c != 1.0:
                    with np.errstate(over="ignore"):
                        tin, tout = tin * c, tout * c
                    if not (np.all(np.isfinite(tin)) and np.all(np.isfinite(tout))):
                        raise InputError("CUBICSPLINE tangents of this channel overflow float64 (its values change by "
                                         "more than 1.8e308 per second); expected smaller values or another method",
                                         jobs[i].track.where or jobs[i].track.target)
                out[i] = (result.times[k], values, tin, tout,
                          float(result.max_error[k]) * c, float(result.mean_error[k]) * c, bool(result.constant[k]))
            pending = [i for i in pending if i in found]
            if not pending:
                break
            logger.debug("refining %d track(s) again with %d new candidate times", len(pending),
                         sum(len(v) for v in found.values()))
    return out


def _power_of_two(track: Track) -> float:
    """``2^k`` near the largest magnitude of a vector track's values and tangents (1 for small ones)."""
    largest = float(np.max(np.abs(track.values)))
    for tangents in (track.in_tangents, track.out_tangents):
        if tangents is not None and tangents.size:
            largest = max(largest, float(np.max(np.abs(tangents))))
    if not 0.0 < largest < np.inf:
        return 1.0
    exponent = int(np.frexp(largest)[1])
    return 1.0 if -64 <= exponent <= 64 else float(np.ldexp(1.0, exponent - 1))  # largest / scale in [1, 2)


def _scaled(track: Track, scale: float) -> Track:
    f = lambda a: None if a is None else a / scale
    return track.replace(values=f(track.values), in_tangents=f(track.in_tangents), out_tangents=f(track.out_tangents))


def _reduce(clips: list[Clip], tolerance, method, distance, position_tolerance, scale_tolerance, quantize,
            float32, reference, skeleton, shared_keys, samples, segment_samples, loop=False, knots=None,
            clip_names=None, keep_smaller=True, progress=None):
    """Shared body of :func:`reduce_clip`, :func:`reduce_asset` and :func:`bake_cubic`."""
    import time as _time

    began = _time.perf_counter()
    tolerance = _check_settings(tolerance, method, distance, position_tolerance, scale_tolerance, quantize,
                                reference, samples, segment_samples, float32)
    storage = _Storage(float32=bool(float32), quantize=quantize)
    jobs: list[_Job] = []
    passthrough: list[tuple[int, int]] = []
    placement: list[list] = []
    chain_data = []
    for c, clip in enumerate(clips):
        chains = counts = budget = None
        if distance is not None:
            chains, counts, budget = _chains(clip, tolerance, float(distance), skeleton)
        chain_data.append((chains, counts, budget))
        slots = []
        for k, track in enumerate(clip.tracks):
            if track.path in ("weights", "pointer") or track.times.size < 2:  # pointer: KHR_animation_pointer, kept
                slots.append(("keep", len(passthrough)))
                passthrough.append((c, k))
                continue
            if float32 and np.max(np.abs(track.values)) > FLOAT32_MAX:
                raise InputError(f"values overflow float32; expected magnitudes below {FLOAT32_MAX:.3g} for glTF "
                                 f"(got {float(np.max(np.abs(track.values))):.3g})", track.where or track.target)
            if np.max(np.abs(track.times)) > MAX_TIME:
                raise InputError(
                    f"key times reach {float(track.times[np.argmax(np.abs(track.times))])!r} s; expected times within "
                    f"±{MAX_TIME:g} s (the reduction compares times to a precision of about 1e-6 s)",
                    track.where or track.target)
            if track.path == "rotation":
                tol, lever = tolerance, None
                if chains is not None:
                    tol, lever, _ = chains[track.target]
                if tol <= quantization_error(quantize):
                    raise InputError(
                        f"{track.where or track.target}: the share of the chain budget for joint {track.target!r} "
                        f"is {math.degrees(tol):.3g}°, below what {quantize} storage can hold "
                        f"({math.degrees(quantization_error(quantize)):.3g}°); expected a larger tolerance or "
                        "distance, or int16")
            else:
                given = position_tolerance if track.path == "translation" else scale_tolerance
                lossless = FLOAT32_LOSSLESS if float32 else LOSSLESS_TOLERANCE
                tol = float(given) if given is not None else lossless * (1.0 + float(np.max(np.abs(track.values))))
                lever = None
            mode = "step" if track.interpolation == "STEP" else method
            slots.append(("job", len(jobs)))
            jobs.append(_Job(c, track, tol, mode, _code(track, reference, method), lever,
                             *((None, None) if knots is None else knots(clip, track))))
        placement.append(slots)

    meter = None
    if progress is not None:  # two stages check each second of every track once
        meter = _Progress(progress, 2.0 * sum(float(j.track.times[-1] - j.track.times[0]) for j in jobs))
    held = sorted({f"{j.track.target}/{j.track.path}" for j in jobs if j.mode == "step"})
    if shared_keys and held:
        warnings.warn(f"STEP channels ({', '.join(held[:5])}{' ...' if len(held) > 5 else ''}) are reduced as held "
                      "values: their keys stay within the bound when played with step (e.g. 'quatanim resample "
                      "--method step'), not with slerp", ToleranceWarning, stacklevel=3)
    results = _run(jobs, storage, samples, segment_samples, loop, progress=meter)
    if meter is not None:
        meter.finish()
    originals = set()
    if keep_smaller and quantize is None:
        # Never make a channel bigger: where the output would store as much as the input or more (a
        # sparse CUBICSPLINE played as slerp, a LINEAR channel without redundant keys as CUBICSPLINE), or
        # misses the bound, keep the input channel as it is (exact).
        for i, job in enumerate(jobs):
            track = job.track
            same = job.code == _CODES.get(track.interpolation) and (not shared_keys or track.interpolation == "LINEAR")
            unmet = results[i][4] > job.tolerance * (1.0 + 1e-9)  # a bound not reached: the input is exact
            if same and (unmet or _stored_size(results[i][0].size, _OUTPUT_INTERPOLATION[job.mode],
                                               track.values.shape[1]) >=
                         _stored_size(track.times.size, track.interpolation, track.values.shape[1])):
                results[i] = (track.times, track.values, track.in_tangents, track.out_tangents, 0.0, 0.0, False)
                originals.add(i)
    if shared_keys:
        results = _share_keys(jobs, results, storage, samples, segment_samples, loop)

    out_clips, channels = [], []
    for c, clip in enumerate(clips):
        name = clip_names[c] if clip_names else clip.name
        chains, counts, budget = chain_data[c]
        built: list[Track] = []
        job_ids = [slot[1] for slot in placement[c] if slot[0] == "job"]
        collapse = set() if shared_keys else _collapsible(jobs, results, job_ids)
        errors: dict[str, float] = {}
        for (kind, index), track in zip(placement[c], clip.tracks):
            if kind == "keep":
                built.append(track)
                channels.append(ChannelReport(name, track.target, track.path, track.interpolation,
                                              track.times.size, track.times.size, 0.0, 0.0, 0.0, reduced=False,
                                              source_interpolation=track.interpolation))
                continue
            job = jobs[index]
            times, values, tin, tout, max_error, mean_error, constant = results[index]
            if index in originals and np.array_equal(times, track.times):
                built.append(track)
                channels.append(ChannelReport(name, track.target, track.path, track.interpolation, track.times.size,
                                              track.times.size, 0.0, 0.0, job.tolerance, reduced=False,
                                              lever=job.lever, source_interpolation=track.interpolation))
                continue
            if index in collapse:
                times, values = times[:1], values[:1]
                tin = tin[:1] if tin is not None else None
                tout = tout[:1] if tout is not None else None
            interpolation = _OUTPUT_INTERPOLATION[job.mode]
            meta = dict(track.meta)
            meta["reduced"] = {"method": job.mode, "tolerance": job.tolerance, "max_error": max_error}
            built.append(track.replace(times=times, values=values, interpolation=interpolation,
                                       in_tangents=tin, out_tangents=tout, meta=meta))
            channels.append(ChannelReport(name, track.target, track.path, interpolation, track.times.size,
                                          times.size, max_error, mean_error, job.tolerance, lever=job.lever,
                                          source_interpolation=track.interpolation))
            if track.path == "rotation":
                errors[track.target] = max(errors.get(track.target, 0.0), max_error)
        out_clips.append(replace(clip, tracks=built, meta={**clip.meta, "reduced": True}))
    chain_error = displacement = None
    if distance is not None:
        chain_error = max((_chain_error(chains, {ch.target: ch.max_error for ch in channels
                                                 if ch.clip == (clip_names[c] if clip_names else clips[c].name)
                                                 and ch.path == "rotation"}, counts)
                           for c, (chains, counts, _) in enumerate(chain_data)), default=0.0)
        displacement = 2.0 * float(distance) * math.sin(tolerance / 2.0)
    settings = {"tolerance": tolerance, "method": method, "distance": distance,
                "position_tolerance": position_tolerance, "scale_tolerance": scale_tolerance,
                "quantize": quantize, "reference": reference, "samples": int(samples),
                "segment_samples": int(segment_samples)}
    report = ReduceReport(channels, settings, chain_error, displacement, _time.perf_counter() - began)
    unmet = [c for c in channels if not c.within_tolerance]
    if unmet:
        listing = ", ".join(f"{c.target}/{c.path} ({c.max_error:.3g} > {c.tolerance:.3g})" for c in unmet[:5])
        paths = {c.path for c in unmet}
        hint = "a larger tolerance" if paths == {"rotation"} else (
            "a larger tolerance (translation and scale: --position-tolerance / --scale-tolerance; "
            "without them they are reduced losslessly, which interpolation cannot reach here)")
        warnings.warn(f"{len(unmet)} channel(s) could not be brought within the tolerance: {listing}"
                      + (" ..." if len(unmet) > 5 else "") + f"; the report gives the errors reached. Expected {hint}",
                      ToleranceWarning, stacklevel=3)
    return out_clips, report


class _Progress:
    """Seconds of curve checked so far, reported as ``progress(done, total)`` in :data:`PROGRESS_STEPS` steps."""

    def __init__(self, callback: Callable[[int, int], None], seconds: float):
        self.callback = callback
        self.seconds = max(seconds, 1e-300)
        self.done = 0.0
        self.reported = -1

    def add(self, seconds: float) -> None:
        self.done += seconds
        step = min(int(PROGRESS_STEPS * self.done / self.seconds), PROGRESS_STEPS - 1)
        if step > self.reported:
            self.reported = step
            self.callback(step, PROGRESS_STEPS)

    def finish(self) -> None:
        self.callback(PROGRESS_STEPS, PROGRESS_STEPS)


def _stored_size(keys: int, interpolation: str, width: int) -> int:
    """Numbers a glTF sampler stores: a time and a value per key, plus two tangents for CUBICSPLINE."""
    return keys * (1 + width * (3 if interpolation == "CUBICSPLINE" else 1))


def _collapsible(jobs, results, job_ids) -> set[int]:
    """Constant channels that can drop to one key without changing their clip's time range."""
    constant = [i for i in job_ids if results[i][6]]
    others = [i for i in job_ids if not results[i][6]]
    if not constant or not others:
        return set()
    start = min(results[i][0][0] for i in others)
    end = max(results[i][0][-1] for i in others)
    return {i for i in constant if results[i][0][0] >= start and results[i][0][-1] <= end}


def _share_keys(jobs, results, storage, samples, segment_samples, loop, rounds: int = 8):
    """Give all channels of a node the same key times (a CSV row holds them all), keeping the bound."""
    for _ in range(rounds):
        union: dict[tuple, np.ndarray] = {}
        for i, job in enumerate(jobs):
            key = (job.clip, job.track.target)
            times = results[i][0]
            union[key] = times if key not in union else np.union1d(union[key], times)
        required = {}
        for i, job in enumerate(jobs):
            wanted = union[(job.clip, job.track.target)]
            if not np.array_equal(results[i][0], wanted):
                required[i] = wanted
        if not required:
            return results
        subset = sorted(required)
        again = _run([jobs[i] for i in subset], storage, samples, segment_samples, loop,
                     {k: required[i] for k, i in enumerate(subset)})
        for k, i in enumerate(subset):
            results[i] = again[k]
    raise InputError("could not give the channels of each node the same key times; expected this to converge")


def reduce_track(track: Track, tolerance: float, method: str = DEFAULTS["method"], *, distance: float | None = None,
                 position_tolerance: float | None = None, scale_tolerance: float | None = None,
                 quantize: str | None = None, float32: bool = False, reference: str = DEFAULTS["reference"],
                 samples: int = DEFAULTS["samples"], segment_samples: int = DEFAULTS["segment_samples"],
                 never_larger: bool = True) -> Track:
    """Remove keys of one track while its curve stays within ``tolerance`` of the original.

    Parameters
    ----------
    track : Track
    tolerance : float
        Largest rotation error, radians (geodesic angle; with ``distance`` see
        the module docstring).
    method : {"slerp", "squad", "cubic"}
        How the output is played (see the module docstring). ``STEP`` tracks stay ``STEP``.
    distance : float, optional
        Measure rotation errors as displacements at this distance from the joint.
    position_tolerance, scale_tolerance : float, optional
        Largest Euclidean error of translation / scale keys, in the file's units
        (default: lossless, :data:`LOSSLESS_TOLERANCE`).
    quantize : {None, "int16", "int8"}
        Evaluate rotations as stored in normalized integers.
    float32 : bool
        Evaluate values as stored in float32 (glTF float accessors).
    reference : {"auto", "slerp", "squad"}
        The original curve: ``auto`` = the track's own interpolation, else its
        keys played with slerp (linear) or squad (C1 cubic).
    samples, segment_samples : int
        Check grid density (see :data:`DEFAULTS`).
    never_larger : bool
        Keep the input track as it is where the output would store as many
        numbers or more (a sparse ``CUBICSPLINE`` played as slerp needs keys
        between its keys; a ``LINEAR`` track without redundant keys costs three
        times as much as ``CUBICSPLINE``), or would miss the bound. Not with
        ``quantize`` (the input's stored form is not checked then).

    Returns
    -------
    Track
        ``LINEAR`` (slerp and squad), ``CUBICSPLINE`` (cubic) or ``STEP``; keys
        are a subset of the original keys where the original is piecewise
        geodesic, plus points of the original curve where it is not.

    Examples
    --------
    >>> import numpy as np
    >>> from quatanim.track import Track
    >>> times = np.linspace(0, 1, 101)
    >>> half = times[:, None] * np.pi / 4                     # a steady turn about z
    >>> quats = np.hstack([np.cos(half), 0 * half, 0 * half, np.sin(half)])
    >>> reduce_track(Track("joint", "rotation", times, quats), np.radians(0.1)).times
    array([0., 1.])
    """
    clips, _ = _reduce([Clip("track", [track])], tolerance, method, distance, position_tolerance,
                       scale_tolerance, quantize, float32, reference, None, False, samples, segment_samples,
                       keep_smaller=never_larger)
    return clips[0].tracks[0]


def reduce_clip(clip: Clip, tolerance: float, method: str = DEFAULTS["method"], *, distance: float | None = None,
                position_tolerance: float | None = None, scale_tolerance: float | None = None,
                quantize: str | None = None, float32: bool = False, reference: str = DEFAULTS["reference"],
                skeleton: Skeleton | None = None, shared_keys: bool = False,
                samples: int = DEFAULTS["samples"], segment_samples: int = DEFAULTS["segment_samples"],
                never_larger: bool = True) -> tuple[Clip, ReduceReport]:
    """Reduce every track of ``clip`` (all in one vectorised pass); see :func:`reduce_track`.

    Additional parameters
    ---------------------
    skeleton : Skeleton, optional
        The node hierarchy for ``distance`` (:func:`skeleton_of`).
    shared_keys : bool
        Give all channels of a node the same key times (CSV rows hold them all).

    Returns
    -------
    (Clip, ReduceReport)
        The clip with ``meta["reduced"] = True``; weights channels and single
        keys are kept as they are.
    """
    clips, report = _reduce([clip], tolerance, method, distance, position_tolerance, scale_tolerance, quantize,
                            float32, reference, skeleton, shared_keys, samples, segment_samples,
                            keep_smaller=never_larger)
    return clips[0], report


def reduce_asset(asset: Asset, tolerance: float, method: str = DEFAULTS["method"], *, animations=(),
                 distance: float | None = None, position_tolerance: float | None = None,
                 scale_tolerance: float | None = None, quantize: str | None = None, float32: bool = False,
                 reference: str = DEFAULTS["reference"], shared_keys: bool = False,
                 samples: int = DEFAULTS["samples"], segment_samples: int = DEFAULTS["segment_samples"],
                 never_larger: bool = True,
                 progress: Callable[[int, int], None] | None = None) -> tuple[Asset, ReduceReport]:
    """Reduce the clips of ``asset`` chosen by ``animations`` (names or indices; all when empty).

    All tracks of all chosen clips are reduced in one pass. The hierarchy for
    ``distance`` comes from the asset (:func:`skeleton_of`). For CSV input with
    ``method="squad"`` and ``reference="auto"``, the original keys are also
    played with squad (a CSV does not say how it is played; quatanim plays
    both with the method asked for). Clips not chosen are kept as they are.
    ``progress(done, total)``, if given, is called as the work advances (a
    progress bar); the other parameters are those of :func:`reduce_clip`.

    Returns
    -------
    (Asset, ReduceReport)

    Examples
    --------
    >>> from quatanim import io                                          # doctest: +SKIP
    >>> small, report = reduce_asset(io.load("rig60.glb"), np.radians(0.1), float32=True)  # doctest: +SKIP
    >>> io.save(small, "rig_small.glb")                                 # doctest: +SKIP
    """
    chosen = select_clips(asset, animations)
    if reference == "auto" and asset.format == "csv" and method == "squad":
        reference = "squad"
    skeleton = skeleton_of(asset) if distance is not None else None
    clips = list(asset.clips)
    reduced, report = _reduce([clips[i] for i in chosen], tolerance, method, distance, position_tolerance,
                              scale_tolerance, quantize, float32, reference, skeleton, shared_keys, samples,
                              segment_samples, keep_smaller=never_larger, progress=progress)
    for i, clip in zip(chosen, reduced):
        clips[i] = replace(clip, meta={**clip.meta, "index": clip.meta.get("index", i)})
    return replace(asset, clips=clips), report


def bake_cubic(clip: Clip, tolerance: float, fps: float | None = None, method: str = "squad", *,
               start: float | None = None, end: float | None = None, loop: bool = False,
               position_tolerance: float | None = None, scale_tolerance: float | None = None,
               quantize: str | None = None, float32: bool = False, samples: int = DEFAULTS["samples"],
               segment_samples: int = DEFAULTS["segment_samples"]) -> tuple[Clip, ReduceReport]:
    """Bake a clip's curves into compact glTF ``CUBICSPLINE`` form within ``tolerance``.

    The curve played from the keys (``method="squad"``: Shoemake's squad and the
    C1 cubic for vectors, as ``quatanim resample --method squad`` plays them;
    ``"slerp"``: slerp and straight lines; ``"auto"``: each track's own
    interpolation) is the reference. The candidate key times are the keys
    themselves (the reference's breakpoints: a C1 cubic through vector keys is
    reproduced exactly there) and, with ``fps``, the frames ``start + k/fps``
    (:func:`quatanim.resample.frame_times`, the clip's key range by default),
    so the result needs far fewer keys than the ``LINEAR`` bake at that rate
    while a viewer's normalised Hermite stays within ``tolerance`` of the
    reference everywhere. ``STEP`` tracks stay ``STEP``.

    Returns
    -------
    (Clip, ReduceReport)
        ``clip.meta`` gets ``reduced`` and ``resampled`` set (it replaces the
        clip's samplers in a glTF output), ``fps`` and ``method``; the report
        gives the maximum error reached.

    Examples
    --------
    >>> baked, report = bake_cubic(clip, np.radians(0.1), fps=60)   # doctest: +SKIP
    >>> report.max_error()                                           # doctest: +SKIP
    0.00171...
    """
    if method not in ("squad", "slerp", "auto"):
        raise InputError(f"unknown method {method!r}; expected squad, slerp or auto")
    knots = None
    if fps is not None:
        from .resample import frame_times

        first, last = clip.time_range
        frames = frame_times(first if start is None else start, last if end is None else end, fps)

        def knots(clip_, track):
            lo, hi = max(track.times[0], frames[0]), min(track.times[-1], frames[-1])
            if hi <= lo:
                return np.array([lo]), None
            between = frames[(frames > lo) & (frames < hi)]
            inside = np.union1d(between, track.times[(track.times > lo) & (track.times < hi)])
            return np.concatenate(([lo], inside, [hi])), between

    reference = {"squad": "squad", "slerp": "slerp", "auto": "auto"}[method]
    clips, report = _reduce([clip], tolerance, "cubic", None, position_tolerance, scale_tolerance, quantize,
                            float32, reference, None, False, samples, segment_samples, loop=loop, knots=knots,
                            keep_smaller=False)
    baked = clips[0]
    meta = {**baked.meta, "reduced": True, "resampled": True, "method": method}
    if fps is not None:
        meta["fps"] = fps
        report.settings["fps"] = fps
        report.settings["frames"] = int(frames.size)
    return replace(baked, meta=meta), report
