"""Curves as three.js r187 plays a glTF animation: the ``three`` player's interpolants.

three.js does not play glTF's LINEAR rotations as the specification says (a slerp of unit
quaternions). Its ``GLTFLoader`` stores every sampler's key times and values in
``Float32Array``\\ s (a normalized integer accessor is scaled by ``1 / 127``, ``1 / 32767``,
... into a new ``Float32Array``, never renormalised), and its interpolants work on those
values as stored:

* ``QuaternionLinearInterpolant`` calls ``Quaternion.slerpFlat(q0, q1, α)`` with
  ``α = (t - t0) / (t1 - t0)``: when the two keys are identical it copies the key; otherwise
  it flips ``q1`` when ``d = q0 · q1 < 0``, and when ``d < 0.9995`` slerps,
  ``sin((1 - α)θ)/sin θ · q0 + sin(αθ)/sin θ · q1`` with ``θ = acos d``, *without*
  normalising (the result keeps the keys' norm, ``|q| = s`` for keys ``s · u``); only when
  ``d >= 0.9995`` it lerps and then normalises.
* ``LinearInterpolant`` (translation, scale, weights): ``v0 (1 - α) + v1 α``.
* ``DiscreteInterpolant`` (STEP): the key at or before ``t``.
* ``GLTFCubicSplineInterpolant`` (CUBICSPLINE): the Hermite form with tangents times
  ``t1 - t0``; for rotations the result is then normalised (``Quaternion.normalize``).
* ``Interpolant.evaluate``: the segment is the one with ``t0 <= t < t1``; before the first
  key the first value, from the last key on the last value, copied as stored.

The interpolants' result is the ``AnimationMixer``'s ``Float64Array`` buffer, so the
arithmetic is double precision: only the keys are float32. This module rounds key times,
values and tangents to float32 and then follows the source operation by operation (the
same dot product order, the same ``1 / sqrt`` then multiply), so that it matches three.js to
the last few float64 bits (``Math.acos``/``Math.sin`` may differ from NumPy's by an ulp).

:func:`three_sample` plays flat keys of many tracks (the layout of :func:`~quatanim.curves.build_batch`).
"""

from __future__ import annotations

import numpy as np

#: ``Quaternion.slerpFlat`` slerps below this key dot product, and lerps then normalises from it on.
THREE_LERP_DOT = 0.9995

#: The kinds :func:`three_sample` plays (the names of :data:`quatanim.curves.KINDS` that glTF uses).
THREE_KINDS = ("step", "linear", "slerp", "hermite", "hermite-normalized")


def as_float32(values) -> np.ndarray:
    """``values`` rounded to float32 as three.js stores them, returned as float64."""
    return np.asarray(values, dtype=np.float64).astype(np.float32).astype(np.float64)


def three_sample(kind: str, times: np.ndarray, values: np.ndarray, offsets: np.ndarray, frames: np.ndarray, *,
                 in_tangents: np.ndarray | None = None, out_tangents: np.ndarray | None = None) -> np.ndarray:
    """Play flat keys as three.js r187 does, at ``frames``.

    Parameters
    ----------
    kind : {"step", "linear", "slerp", "hermite", "hermite-normalized"}
        glTF STEP, LINEAR of vectors, LINEAR of rotations (``slerpFlat``), CUBICSPLINE of vectors
        and of rotations.
    times : ndarray, shape (N,)
        Key times of all tracks, one after the other (strictly increasing within a track).
    values : ndarray, shape (k, N)
        Key values, component-major; rotations ``(w, x, y, z)``, as decoded (not normalised).
    offsets : ndarray, shape (T + 1,)
        Track ``j`` has the keys ``offsets[j]:offsets[j + 1]``.
    frames : ndarray, shape (m,)
    in_tangents, out_tangents : ndarray, shape (k, N), optional
        For the Hermite kinds (per second).

    Returns
    -------
    ndarray, shape (m, T, k)

    Examples
    --------
    >>> keys = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 1.001]])  # identity, 1.001 x half turn about z
    >>> played = three_sample("slerp", np.array([0.0, 1.0]), keys, np.array([0, 2]), np.array([0.5]))
    >>> played[0, 0].round(6)   # the slerp branch keeps the second key's norm in its share
    array([0.707107, 0.      , 0.      , 0.707814])
    """
    if kind not in THREE_KINDS:
        raise ValueError(f"unknown kind {kind!r}; expected one of {', '.join(THREE_KINDS)}")
    times = as_float32(times)
    values = as_float32(values)
    offsets = np.asarray(offsets, dtype=np.int64)
    frames = np.asarray(frames, dtype=np.float64).reshape(-1)
    upper = np.empty((frames.size, offsets.size - 1), dtype=np.int64)
    for track in range(offsets.size - 1):  # the first key after t, per track (one search per track)
        first, end = offsets[track], offsets[track + 1]
        upper[:, track] = first + np.searchsorted(times[first:end], frames, side="right")
    start, stop = offsets[:-1], offsets[1:]
    held = np.clip(upper - 1, start, stop - 1)  # copySampleValue_: before the start, after the end, STEP
    out = np.moveaxis(values[:, held], 0, -1).copy()
    if kind == "step":
        return out
    inner = (upper > start) & (upper < stop)
    i1 = upper[inner]
    i0 = i1 - 1
    t0, t1 = times[i0], times[i1]
    t = np.broadcast_to(frames[:, None], upper.shape)[inner]
    if kind == "slerp":
        out[inner] = _slerp_flat(values[:, i0], values[:, i1], (t - t0) / (t1 - t0)).T
    elif kind == "linear":
        weight1 = (t - t0) / (t1 - t0)
        out[inner] = (values[:, i0] * (1 - weight1) + values[:, i1] * weight1).T
    else:
        if in_tangents is None or out_tangents is None:
            raise ValueError(f"a {kind} curve needs in_tangents and out_tangents")
        played = _hermite(values, as_float32(in_tangents), as_float32(out_tangents), i0, i1, t0, t, t1)
        if kind == "hermite-normalized":
            played = played * (1 / np.sqrt(_xyzw_dot(played, played)))
        out[inner] = played.T
    return out


def _xyzw_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``x0 x1 + y0 y1 + z0 z1 + w0 w1`` in three.js's order, of ``(4, n)`` ``(w, x, y, z)`` columns."""
    return a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[0] * b[0]


def _slerp_flat(q0: np.ndarray, q1: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """``Quaternion.slerpFlat`` of ``(4, n)`` key columns at ``alpha`` ``(n,)``, operation by operation."""
    same = np.all(q0 == q1, axis=0)
    dot = _xyzw_dot(q0, q1)
    sign = np.where(dot < 0, -1.0, 1.0)
    q1 = q1 * sign
    dot = dot * sign
    lerp = dot >= THREE_LERP_DOT
    s = 1 - alpha
    t = alpha.copy()
    arc = ~lerp
    theta = np.arccos(dot[arc])
    sine = np.sin(theta)
    s[arc] = np.sin(s[arc] * theta) / sine
    t[arc] = np.sin(t[arc] * theta) / sine
    mixed = q0 * s + q1 * t
    factor = 1 / np.sqrt(_xyzw_dot(mixed[:, lerp], mixed[:, lerp]))
    mixed[:, lerp] *= factor
    return np.where(same, q0, mixed)


def _hermite(values, in_tangents, out_tangents, i0, i1, t0, t, t1) -> np.ndarray:
    """``GLTFCubicSplineInterpolant.interpolate_`` of the segments ``i0 -> i1`` at ``t``: ``(k, n)``."""
    td = t1 - t0
    p = (t - t0) / td
    pp = p * p
    ppp = pp * p
    s2 = -2 * ppp + 3 * pp
    s3 = ppp - pp
    s0 = 1 - s2
    s1 = s3 - pp + p
    return s0 * values[:, i0] + s1 * (out_tangents[:, i0] * td) + s2 * values[:, i1] + s3 * (in_tangents[:, i1] * td)
