"""The error measure: the geodesic angle between rotations, the distance between vectors.

Point arrays are component-major, shape ``(k, P)``. No curve is evaluated here: both sides come
from :mod:`quatanim.curves` (see :mod:`quatanim.reduce.played`).
"""

from __future__ import annotations

import numpy as np

from ..curves.batch import sorted_unique as _unique  # noqa: F401  (np.unique without numpy.ma)
from ..quat import angle_planes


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


def error(reference: np.ndarray, output: np.ndarray, rotation: bool) -> np.ndarray:
    """Per point: the angle between rotations (:func:`quatanim.quat.angle_planes`), else the Euclidean distance."""
    if rotation:
        return angle_planes(reference, output)
    return _norm(reference - output)


def _segment_ids(counts: np.ndarray) -> np.ndarray:
    return np.repeat(np.arange(counts.size), counts)


def _ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Concatenation of ``arange(starts[i], starts[i] + counts[i])``."""
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    offsets = np.cumsum(counts) - counts
    return np.arange(total) - np.repeat(offsets - starts, counts)



def _offsets(track: np.ndarray) -> np.ndarray:
    """Offsets ``(T + 1,)`` of the runs of a sorted ``track`` array."""
    if track.size == 0:
        return np.zeros(1, dtype=np.int64)
    starts = np.flatnonzero(np.concatenate(([True], track[1:] != track[:-1])))
    return np.concatenate((starts, [track.size])).astype(np.int64)

