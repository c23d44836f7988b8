"""The curves the reduction compares, played through :mod:`quatanim.curves` and nothing else.

* :class:`Reference`: the input tracks, each with its own interpolation (or the
  one ``reference`` asks for), as :func:`quatanim.curves.build_batch` plays it:
  glTF ``STEP``, ``LINEAR`` (shortest-path slerp for rotations), ``CUBICSPLINE``
  (normalised for rotations), or squad / the C1 cubic.
* :func:`candidate`: the output being built, from the values as a viewer
  decodes them, for chosen segments only (a batch of those segments and the
  neighbouring keys their constants depend on, :func:`quatanim.curves.segment_windows`).

Both return component-major points ``(k, P)``; :mod:`quatanim.reduce.error`
measures the angle between them.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .. import curves
from ..track import Track
from .error import _offsets, _segment_ids, _unique
from .settings import _CUBIC, _LINEAR, _STEP, FD_STEP


class Flat:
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


def _kind(code: int, rotation: bool) -> str:
    """The :func:`quatanim.curves.build_batch` kind that plays interpolation ``code``."""
    if code == _STEP:
        return "step"
    if code == _LINEAR:
        return "slerp" if rotation else "linear"
    if code == _CUBIC:
        return "hermite-normalized" if rotation else "hermite"
    return "squad" if rotation else "cubic"


class Reference(Flat):
    """The original curves: each track played by :mod:`quatanim.curves` with its interpolation code.

    One batch per code present, over all keys of the group (a track is only
    evaluated on the batch of its own code). Rotations held by ``STEP`` are
    normalised (the error measure compares unit quaternions); every other
    rotation kind gives unit values itself. ``given`` keeps the keys as the
    input stores them (keys kept as keys are written exactly so).
    """

    def __init__(self, tracks: Sequence[Track], codes: Sequence[int], rotation: bool, loop: bool = False):
        super().__init__([t.times for t in tracks])
        self.rotation = rotation
        self.width = tracks[0].values.shape[1]
        self.key_codes = np.repeat(np.asarray(codes, dtype=np.int64), self.count)
        self.given = np.concatenate([t.values for t in tracks]).astype(np.float64)
        h = np.where(self.last, 1.0, self.times[self.next] - self.times)
        self.inverse_h = np.where(self.last, 0.0, 1.0 / h)
        offsets = np.concatenate(([0], self.stop)).astype(np.int64)
        values = np.ascontiguousarray(self.given.T)
        self.batches = {}
        for code in _unique(self.key_codes):
            code = int(code)
            kind = _kind(code, rotation)
            tangents = {}
            if code == _CUBIC:
                tangents = {name: np.ascontiguousarray(np.concatenate(
                    [getattr(t, name) if c == _CUBIC else np.zeros_like(t.values) for t, c in zip(tracks, codes)]).T)
                    for name in ("in_tangents", "out_tangents")}
            held = values
            if code == _STEP and rotation:
                held = values / curves.quat_norms(values, axis=0)
            self.batches[code] = curves.build_batch(kind, self.times, held, offsets, loop=loop, **tangents)

    def _each(self, j: np.ndarray, evaluate) -> np.ndarray:
        """``evaluate(batch, mask)`` ``(P', k)`` on the points of each code, as ``(k, P)``."""
        if len(self.batches) == 1:
            (batch,) = self.batches.values()
            return np.ascontiguousarray(evaluate(batch, slice(None)).T)
        out = np.empty((self.width, j.size))
        code = self.key_codes[j]
        for c, batch in self.batches.items():
            m = code == c
            out[:, m] = evaluate(batch, m).T
        return out

    def evaluate(self, j: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Values ``(k, P)`` at times ``t`` (P,) on intervals ``j`` (P,); the formula extends slightly outside."""
        return self._each(j, lambda batch, m: batch.evaluate(j[m], times=t[m], extrapolate=True))

    def evaluate_at(self, j: np.ndarray, u: np.ndarray, t: np.ndarray) -> np.ndarray:
        """:meth:`evaluate` with the interval parameters ``u`` already known."""
        return self._each(j, lambda batch, m: batch.evaluate(j[m], u[m]))

    def derivative(self, j: np.ndarray, t: np.ndarray, side: np.ndarray) -> np.ndarray:
        """d/dt ``(k, P)`` on interval ``j`` at ``t``: ``side`` -1 left, +1 right, 0 central.

        :meth:`quatanim.curves.Batch.derivative` with a step of :data:`FD_STEP`
        times the interval, on the interval's own formula (so a corner at a key
        gives its one-sided derivatives). Zero for single-key tracks.
        """
        return self._each(j, lambda batch, m: batch.derivative(j[m], t[m], side[m], FD_STEP))


#: The batch kind that plays each output mode.
_MODE_KINDS = {("step", True): "step", ("step", False): "step", ("slerp", True): "slerp",
               ("slerp", False): "linear", ("cubic", True): "hermite-normalized", ("cubic", False): "hermite",
               ("squad", True): "squad", ("squad", False): "cubic"}


def candidate(mode: str, rotation: bool, times: np.ndarray, track: np.ndarray, stored: np.ndarray,
              in_tangents: np.ndarray, out_tangents: np.ndarray, segments: np.ndarray,
              order: np.ndarray | None = None):
    """The output curve of ``segments`` (index of each one's first key), as a viewer plays it.

    ``times`` ``(n,)``, ``track`` ``(n,)`` and ``stored`` ``(n, k)`` are all kept keys
    (sorted by track and time), with the values as the output decodes them;
    ``in_tangents``/``out_tangents`` ``(n, k)`` (``cubic``). With ``order``, the kept keys
    are ``order`` (indices into those arrays, sorted) and ``segments`` are positions in it.
    Returns ``play(seg, u)``: values ``(k, P)`` of segments ``segments[seg]`` at parameters ``u``.
    """
    kind = _MODE_KINDS[(mode, rotation)]
    offsets = _offsets(track if order is None else track[order])
    keys, windows, first = curves.segment_windows(offsets, segments, curves.NEIGHBOURS[kind])
    if order is not None:
        keys = order[keys]
    tangents = {}
    if kind.startswith("hermite"):
        tangents = {"in_tangents": np.ascontiguousarray(in_tangents[keys].T),
                    "out_tangents": np.ascontiguousarray(out_tangents[keys].T)}
    values = np.ascontiguousarray(stored[keys].T)
    if kind == "step" and rotation:                   # held rotations are compared as unit quaternions
        values /= curves.quat_norms(values, axis=0)
    batch = curves.build_batch(kind, times[keys], values, windows, **tangents)

    def play(seg: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(batch.evaluate(first[seg], u).T)

    return play
