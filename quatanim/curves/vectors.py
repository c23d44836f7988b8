"""Vector batches: step, linear, glTF CUBICSPLINE Hermite and the C1 cubic."""

from __future__ import annotations

import numpy as np

from .arcs import TINY
from .batch import Batch, _Layout

# --- step -------------------------------------------------------------------


def _step_kernel(rows, u, out):
    out[...] = rows


def step_batch(times: np.ndarray, values: np.ndarray, offsets: np.ndarray) -> Batch:
    """A :class:`Batch` holding the previous key; ``values`` ``(k, N)``."""
    return Batch(times, _Layout(offsets), np.ascontiguousarray(values), values.shape[0], _step_kernel, held=True)


# --- linear -----------------------------------------------------------------
# rows: 0 t_j, 1 1/h, 2:2+k v_j, 2+k: v_{j+1}


def _linear_kernel(rows, u, out):
    width = out.shape[0]
    after = rows[2 + width:]
    after *= u
    np.subtract(1.0, u, out=u)
    before = rows[2:2 + width]
    before *= u
    np.add(before, after, out=out)


def linear_batch(times: np.ndarray, values: np.ndarray, offsets: np.ndarray) -> Batch:
    """A :class:`Batch` of straight lines between keys; ``values`` ``(k, N)``.

    Evaluated as ``(1 - u) v_j + u v_{j+1}``, which cannot overflow for finite
    keys (``v_j + u (v_{j+1} - v_j)`` does, for keys of opposite sign near the
    float64 limit).
    """
    layout = _Layout(offsets)
    width = values.shape[0]
    table = np.empty((2 + 2 * width, layout.size))
    table[0] = times
    _, table[1] = layout.segment_times(times)
    table[2:2 + width] = values
    table[2 + width:] = layout.shifted(values, 1)
    return Batch(times, layout, table, width, _linear_kernel)


# --- cubic Hermite ----------------------------------------------------------
# rows: 0 t_j, 1 1/h, then c0, c1, c2, c3 (k rows each): p(u) = c0 + u (c1 + u (c2 + u c3))

#: Cubic keys (or tangent steps ``h m``) beyond ``2**SAFE_EXPONENT`` (about
#: 1e301) are scaled down by an exact power of two for the cubic arithmetic,
#: whose sums of a few of them could overflow float64; samples are scaled back.
SAFE_EXPONENT = 1000


def _exponent(array: np.ndarray) -> int:
    """Binary exponent of the largest ``|entry|`` (as ``np.frexp``; 0 when empty or zero)."""
    return int(np.frexp(np.max(np.abs(array)))[1]) if array.size else 0


def _horner(rows, u, out=None):
    c = rows[2:].reshape((4, -1) + rows.shape[1:])
    value = c[3]
    value *= u
    value += c[2]
    value *= u
    value += c[1]
    value *= u
    return np.add(value, c[0], out=out)


def _hermite_kernel(rows, u, out, unscale=1.0):
    if unscale == 1.0:
        _horner(rows, u, out)
    else:
        np.multiply(_horner(rows, u), unscale, out=out)


def _normalized_hermite_kernel(rows, u, out):
    value = _horner(rows, u)
    length = np.sqrt(np.einsum("i...,i...->...", value, value))
    np.maximum(length, TINY, out=length)
    np.divide(value, length, out=out)


def hermite_batch(times: np.ndarray, values: np.ndarray, out_tangents: np.ndarray, in_tangents: np.ndarray,
                  offsets: np.ndarray, normalize: bool = False, unscale: float = 1.0) -> Batch:
    """A :class:`Batch` of cubic Hermite segments (glTF ``CUBICSPLINE`` form); arrays ``(k, N)``.

    On ``[t_j, t_{j+1}]`` with ``h = t_{j+1} - t_j`` and ``u = (t - t_j)/h``:
    ``p = (2u³-3u²+1) v_j + h (u³-2u²+u) b_j + (-2u³+3u²) v_{j+1} + h (u³-u²) a_{j+1}``
    with ``b`` = ``out_tangents`` and ``a`` = ``in_tangents`` (per second),
    as polynomial coefficients ``c0 = v_j``, ``c1 = h b_j``,
    ``c2 = 3(v_{j+1} - v_j) - h (2 b_j + a_{j+1})``, ``c3 = 2(v_j - v_{j+1}) + h (b_j + a_{j+1})``.
    ``normalize=True`` divides each value by its norm (rotations); otherwise
    samples are multiplied by ``unscale`` (see :data:`SAFE_EXPONENT`).
    """
    layout = _Layout(offsets)
    width = values.shape[0]
    span, inverse = layout.segment_times(times)           # both 0 at last keys
    exponent = max(_exponent(values), max(_exponent(out_tangents), _exponent(in_tangents)) + _exponent(span))
    if exponent > SAFE_EXPONENT:
        scale = 2.0 ** (SAFE_EXPONENT - exponent)
        values, out_tangents, in_tangents = values * scale, out_tangents * scale, in_tangents * scale
        unscale /= scale
    hb = out_tangents * span
    ha = layout.shifted(in_tangents, 1) * span
    chord = layout.shifted(values, 1) - values
    table = np.empty((2 + 4 * width, layout.size))
    table[0] = times
    table[1] = inverse
    c = table[2:].reshape(4, width, layout.size)
    c[0] = values
    c[1] = hb
    c[2] = 3.0 * chord - 2.0 * hb - ha
    c[3] = hb + ha - 2.0 * chord
    if normalize:
        kernel = _normalized_hermite_kernel
    elif unscale == 1.0:
        kernel = _hermite_kernel
    else:
        def kernel(rows, u, out):
            _hermite_kernel(rows, u, out, unscale)
    return Batch(times, layout, table, width, kernel, unit=normalize)


def _cubic_tangents(times: np.ndarray, values: np.ndarray, layout: _Layout, loop: bool) -> np.ndarray:
    """Per-second tangents ``(k, N)`` of :class:`Cubic` (the rule is in its docstring)."""
    forward = layout.shifted(values, 1)
    backward = layout.shifted(values, -1)
    span = layout.shifted(times, 1) - layout.shifted(times, -1)
    if loop:
        wrap = layout.lengths >= 3
        first, last = layout.first[wrap], layout.last[wrap]
        ends = np.concatenate((first, last))
        backward[:, ends] = np.tile(values[:, last - 1], 2)
        forward[:, ends] = np.tile(values[:, first + 1], 2)
        span[ends] = np.tile((times[last] - times[last - 1]) + (times[first + 1] - times[first]), 2)
    span[span == 0] = 1.0                      # single-key tracks: zero tangent
    forward -= backward
    forward /= span
    return forward


def cubic_batch(times: np.ndarray, values: np.ndarray, offsets: np.ndarray, loop: bool = False) -> Batch:
    """A :class:`Batch` of :class:`Cubic` tracks; ``values`` ``(k, N)``."""
    exponent = _exponent(values)
    scale = 2.0 ** (SAFE_EXPONENT - exponent) if exponent > SAFE_EXPONENT else 1.0
    if scale != 1.0:
        values = values * scale                          # the tangents' differences must not overflow
    tangents = _cubic_tangents(times, values, _Layout(offsets), loop)
    return hermite_batch(times, values, tangents, tangents, offsets, unscale=1.0 / scale)

