"""One entry point for every kind of batch, and batches of chosen segments.

:func:`build_batch` makes the :class:`~quatanim.curves.batch.Batch` of a curve kind
from flat keys; :func:`segment_windows` picks, for chosen segments, the keys
their constants depend on, so that a batch of just those segments plays them
exactly as a batch of the whole tracks would (keyframe reduction builds its
candidate curves this way, one iteration after another).

Kinds
-----
==========================  =====================================================
``"step"``                  hold the previous key (glTF ``STEP``)
``"linear"``                straight lines (glTF ``LINEAR`` for vectors)
``"slerp"``                 shortest-path slerp (glTF ``LINEAR`` for rotations)
``"squad"``                 Shoemake's squad with time-scaled tangents (C1)
``"cubic"``                 the C1 cubic through vector keys (squad's counterpart)
``"hermite"``               glTF ``CUBICSPLINE`` with explicit tangents
``"hermite-normalized"``    glTF ``CUBICSPLINE`` of rotations (each value normalised)
==========================  =====================================================
"""

from __future__ import annotations

import numpy as np

from .batch import Batch
from .rotations import slerp_batch, squad_batch
from .vectors import cubic_batch, hermite_batch, linear_batch, step_batch

#: The kinds :func:`build_batch` builds.
KINDS = ("step", "linear", "slerp", "squad", "cubic", "hermite", "hermite-normalized")

#: Keys before and after a segment that its constants depend on, per kind: a squad
#: segment's inner control points come from its keys' neighbours, a C1 cubic's tangents too.
NEIGHBOURS = {"step": 0, "linear": 0, "slerp": 0, "squad": 1, "cubic": 1, "hermite": 0, "hermite-normalized": 0}


def build_batch(kind: str, times: np.ndarray, values: np.ndarray, offsets: np.ndarray, *,
                in_tangents: np.ndarray | None = None, out_tangents: np.ndarray | None = None,
                loop: bool = False, norms: np.ndarray | None = None) -> Batch:
    """The batch of ``kind`` over flat keys: ``times`` ``(N,)``, ``values`` ``(k, N)``, ``offsets`` ``(T + 1,)``.

    ``in_tangents`` / ``out_tangents`` ``(k, N)`` (per second) for the Hermite
    kinds; ``loop`` for squad and cubic; ``norms`` (of rotation keys) if already
    known. Rotation kinds normalise (and unflip) their keys; the Hermite kinds
    use the values as given, their tangents refer to them.
    """
    if kind == "slerp":
        return slerp_batch(times, values, offsets, norms=norms)
    if kind == "squad":
        return squad_batch(times, values, offsets, loop=loop, norms=norms)
    if kind == "step":
        return step_batch(times, values, offsets)
    if kind == "linear":
        return linear_batch(times, values, offsets)
    if kind == "cubic":
        return cubic_batch(times, values, offsets, loop=loop)
    if kind in ("hermite", "hermite-normalized"):
        if in_tangents is None or out_tangents is None:
            raise ValueError(f"a {kind} batch needs in_tangents and out_tangents")
        return hermite_batch(times, values, out_tangents, in_tangents, offsets,
                             normalize=kind == "hermite-normalized")
    raise ValueError(f"unknown curve kind {kind!r}; expected one of {', '.join(KINDS)}")


def segment_windows(offsets: np.ndarray, segments: np.ndarray, neighbours: int):
    """Keys of a batch that plays just ``segments`` as the whole tracks play them.

    Parameters
    ----------
    offsets : ndarray, shape (T + 1,)
        Track offsets of the flat keys.
    segments : ndarray, shape (S,)
        Flat index of each chosen segment's first key (not a track's last key).
    neighbours : int
        Keys on each side the segment's constants depend on (:data:`NEIGHBOURS`).

    Returns
    -------
    keys : ndarray of int, shape (M,)
        Flat indices of the keys to build from: per segment, its two keys and up
        to ``neighbours`` keys of its track on each side, as a track of its own.
    window_offsets : ndarray, shape (S + 1,)
        The track offsets of those windows.
    first : ndarray of int, shape (S,)
        Where each segment's first key is in ``keys``: the segment of the new batch.

    Examples
    --------
    >>> keys, windows, first = segment_windows(np.array([0, 5]), np.array([0, 3]), 1)
    >>> keys.tolist(), windows.tolist(), first.tolist()
    ([0, 1, 2, 2, 3, 4], [0, 3, 6], [0, 4])
    """
    segments = np.asarray(segments, dtype=np.intp)
    track = np.searchsorted(offsets, segments, side="right") - 1
    lo = np.maximum(segments - neighbours, offsets[track])
    hi = np.minimum(segments + 1 + neighbours, offsets[track + 1] - 1)
    counts = hi - lo + 1
    window_offsets = np.zeros(segments.size + 1, dtype=np.intp)
    np.cumsum(counts, out=window_offsets[1:])
    keys = np.arange(int(window_offsets[-1])) - np.repeat(window_offsets[:-1] - lo, counts)
    return keys, window_offsets, window_offsets[:-1] + (segments - lo)
