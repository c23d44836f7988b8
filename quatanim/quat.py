"""Quaternion algebra on arrays of shape ``(..., 4)``, scalar first ``(w, x, y, z)``.

Hamilton convention (``i j = k``), active rotations, column vectors: the unit
quaternion ``q = (cos(a/2), sin(a/2) n)`` rotates a vector ``v`` by angle ``a``
about the unit axis ``n`` as ``v' = q (0, v) q*``. All functions broadcast over
leading axes and never loop in Python.

Functions that take the logarithm or a power divide by ``sin`` of the half
angle. Below :data:`SMALL_ANGLE` they switch to Taylor series, so identical or
nearly identical inputs stay accurate to a few ulps instead of producing NaN.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError

#: Below this vector-part length (radians, for unit quaternions) ``sin(s)/s``
#: and friends use their Taylor series. At 1e-4 the first omitted term is
#: below 1e-24 relative, far under float64 resolution.
SMALL_ANGLE = 1e-4

#: Quaternions with a norm below this are treated as zero (no rotation defined).
ZERO_NORM = 1e-12


def as_quats(quats, name: str = "quats", where: str | None = None) -> np.ndarray:
    """Validate ``quats`` and return it as a float64 array of shape ``(..., 4)``.

    Raises :class:`~quatanim.errors.InputError` for a wrong last axis, NaN or
    infinite entries, or a zero quaternion (norm below :data:`ZERO_NORM`). For
    the last two the error's ``index`` attribute is the offending element's
    index (a tuple; ``index[0]`` is the row along axis 0).
    """
    try:
        array = np.asarray(quats, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"expected `{name}` to be numeric, got {error}", where) from None
    if array.ndim == 0 or array.shape[-1] != 4:
        raise InputError(f"expected `{name}` to have shape (..., 4), got {array.shape}", where)
    if not np.all(np.isfinite(array)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        error = InputError(f"expected `{name}` to be finite, got {array[index]} at index {index}", where)
        error.index = index
        raise error
    norms = np.sqrt(np.einsum("...i,...i->...", array, array))
    if np.any(norms < ZERO_NORM):
        index = tuple(int(i) for i in np.argwhere(norms < ZERO_NORM)[0])
        error = InputError(f"expected `{name}` to have non-zero norms, got a zero quaternion at index {index}", where)
        error.index = index
        raise error
    return array


def _array(q, name: str) -> np.ndarray:
    """``q`` as float64 with a last axis of 4, else :class:`InputError` (values are not checked: :func:`as_quats`)."""
    try:
        array = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"expected `{name}` to be numeric, got {error}") from None
    if array.ndim == 0 or array.shape[-1] != 4:
        raise InputError(f"expected `{name}` to have shape (..., 4), got {array.shape}")
    return array


def identity(shape=()) -> np.ndarray:
    """The identity rotation ``(1, 0, 0, 0)``, broadcast to ``shape + (4,)``.

    Parameters
    ----------
    shape : int or tuple of int
        The leading axes (``()``: one quaternion).

    Returns
    -------
    ndarray, shape (*shape, 4)

    Raises
    ------
    InputError
        ``shape`` is not a tuple of non-negative integers.

    Examples
    --------
    >>> identity(2)
    array([[1., 0., 0., 0.],
           [1., 0., 0., 0.]])
    """
    shape = (shape,) if np.ndim(shape) == 0 else tuple(shape)
    if not all(isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 0 for n in shape):
        raise InputError(f"expected `shape` to be non-negative integers, got {shape}")
    out = np.zeros(shape + (4,))
    out[..., 0] = 1.0
    return out


def multiply(p, q) -> np.ndarray:
    """Hamilton product ``p q`` (apply ``q`` first, then ``p``).

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Broadcast against each other.

    Returns
    -------
    ndarray, shape (..., 4)
        ``(w1w2 - v1.v2, w1 v2 + w2 v1 + v1 x v2)``.

    Raises
    ------
    InputError
        An input is not numeric or its last axis is not 4.

    Examples
    --------
    >>> multiply([0, 1, 0, 0], [0, 0, 1, 0])  # i j = k
    array([0., 0., 0., 1.])
    """
    p = _array(p, "p")
    q = _array(q, "q")
    w1, x1, y1, z1 = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    w2, x2, y2, z2 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        (
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ),
        axis=-1,
    )


def conjugate(q) -> np.ndarray:
    """``q* = (w, -x, -y, -z)``: the inverse rotation of a unit quaternion.

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 4)

    Raises
    ------
    InputError
        ``q`` is not numeric or its last axis is not 4.

    Examples
    --------
    >>> conjugate([0.5, 0.5, 0.5, 0.5])
    array([ 0.5, -0.5, -0.5, -0.5])
    """
    q = _array(q, "q")
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def dot(p, q) -> np.ndarray:
    """Four-dimensional dot product ``w1 w2 + x1 x2 + y1 y2 + z1 z2``.

    For unit quaternions it is ``cos`` of half the rotation angle between them, up to sign:
    negative means ``q`` is in the other hemisphere (slerp from ``p`` would take the long way).

    Parameters
    ----------
    p, q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (...)

    Raises
    ------
    InputError
        An input is not numeric or its last axis is not 4.

    Examples
    --------
    >>> float(dot([1, 0, 0, 0], [-1, 0, 0, 0]))  # the same rotation, opposite hemisphere
    -1.0
    """
    p = _array(p, "p")
    q = _array(q, "q")
    return np.sum(p * q, axis=-1)


def norm(q) -> np.ndarray:
    """``|q| = sqrt(w² + x² + y² + z²)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (...)

    Raises
    ------
    InputError
        ``q`` is not numeric or its last axis is not 4.

    Examples
    --------
    >>> norm([[1, 1, 1, 1], [0, 0, 3, 4]])
    array([2., 5.])
    """
    q = _array(q, "q")
    return np.sqrt(np.sum(q * q, axis=-1))


def normalize(q) -> np.ndarray:
    """``q / |q|``: the unit quaternion of the same rotation.

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 4)

    Raises
    ------
    InputError
        ``q`` is not numeric, its last axis is not 4, or it holds NaN, infinity or a zero
        quaternion (norm below :data:`ZERO_NORM`; the error's ``index`` says where).

    Examples
    --------
    >>> normalize([0, 0, 0, 2])
    array([0., 0., 0., 1.])
    """
    q = as_quats(q, "q")
    return q / norm(q)[..., None]


def inverse(q) -> np.ndarray:
    """``q⁻¹ = q* / |q|²``, so that ``q q⁻¹ = (1, 0, 0, 0)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 4)

    Raises
    ------
    InputError
        As :func:`normalize`: a zero, NaN or infinite quaternion, or a last axis other than 4.

    Examples
    --------
    >>> inverse([0, 0, 0, 2])
    array([ 0. , -0. , -0. , -0.5])
    """
    q = as_quats(q, "q")
    return conjugate(q) / np.sum(q * q, axis=-1)[..., None]


def rotate(q, vectors) -> np.ndarray:
    """Rotate ``vectors`` (shape ``(..., 3)``) by the rotations ``q`` (shape ``(..., 4)``).

    Computes ``q (0, v) q*`` for ``q`` normalised, as
    ``v + 2 w (u x v) + 2 u x (u x v)`` with ``u`` the vector part.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Rotations; normalised here.
    vectors : array_like, shape (..., 3)
        Broadcast against the leading axes of ``q``.

    Returns
    -------
    ndarray, shape (..., 3)

    Raises
    ------
    InputError
        ``q`` is not a valid rotation (see :func:`normalize`), or ``vectors`` is not of shape ``(..., 3)``.

    Examples
    --------
    >>> import math
    >>> quarter = [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]  # 90° about z
    >>> rotate(quarter, [1.0, 0.0, 0.0]).round(12)
    array([0., 1., 0.])
    """
    q = normalize(q)
    try:
        v = np.asarray(vectors, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"expected `vectors` to be numeric, got {error}") from None
    if v.ndim == 0 or v.shape[-1] != 3:
        raise InputError(f"expected `vectors` to have shape (..., 3), got {v.shape}")
    u = q[..., 1:]
    w = q[..., :1]
    uv = np.cross(u, v)
    return v + 2.0 * (w * uv + np.cross(u, uv))


def _sinc(s: np.ndarray) -> np.ndarray:
    """``sin(s) / s`` with its Taylor series below :data:`SMALL_ANGLE`."""
    small = s < SMALL_ANGLE
    safe = np.where(small, 1.0, s)
    s2 = s * s
    return np.where(small, 1.0 - s2 / 6.0 + s2 * s2 / 120.0, np.sin(safe) / safe)


def _scaled_length(v: np.ndarray) -> np.ndarray:
    """Euclidean length over the last axis, scaled first so tiny (subnormal) squares keep full precision."""
    largest = np.max(np.abs(v), axis=-1)
    safe = np.where(largest > 0, largest, 1.0)
    return largest * np.sqrt(np.sum((v / safe[..., None]) ** 2, axis=-1))


def exp(q) -> np.ndarray:
    """Quaternion exponential.

    For ``q = (w, s n)`` with ``|n| = 1``: ``exp(q) = e^w (cos s, sin s n)``.
    Accurate for ``s`` down to zero (series for ``sin(s)/s``).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Any quaternions; a pure one ``(0, a/2 n)`` gives the rotation by ``a`` about ``n``.

    Returns
    -------
    ndarray, shape (..., 4)

    Raises
    ------
    InputError
        ``q`` is not numeric or its last axis is not 4.

    Examples
    --------
    >>> import math
    >>> exp([0, 0, 0, math.pi / 4]).round(6)  # 90° about z
    array([0.707107, 0.      , 0.      , 0.707107])
    """
    q = _array(q, "q")
    v = q[..., 1:]
    s = np.sqrt(np.sum(v * v, axis=-1))
    scale = np.exp(q[..., 0])
    return np.concatenate(
        ((scale * np.cos(s))[..., None], (scale * _sinc(s))[..., None] * v), axis=-1
    )


def log(q) -> np.ndarray:
    """Quaternion logarithm.

    For ``q = |q| (cos t, sin t n)`` with ``t`` in ``[0, π]``:
    ``log(q) = (ln |q|, t n)``. For the real negative quaternions (``t = π``,
    no axis defined) the axis ``(1, 0, 0)`` is chosen.

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 4)
        For a unit ``q`` the pure quaternion ``(0, a/2 n)`` of its rotation by ``a`` about ``n``.

    Raises
    ------
    InputError
        As :func:`normalize`: a zero, NaN or infinite quaternion, or a last axis other than 4.

    Examples
    --------
    >>> import math
    >>> log([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]).round(6)  # half of 90°, about z
    array([0.      , 0.      , 0.      , 0.785398])
    """
    q = as_quats(q, "q")
    v = q[..., 1:]
    s = _scaled_length(v)
    w = q[..., 0]
    length = np.sqrt(w * w + s * s)
    angle = np.arctan2(s, w)
    # t / s where s > 0; its limit 1/|q| for s == 0 and w > 0.
    safe = np.where(s > 0, s, 1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        ratio = np.where(s > 0, angle / safe, 1.0 / length)
        vector = ratio[..., None] * v
    # Near -1 with a subnormal vector part t / s overflows (and s itself has lost digits):
    # scale the unit axis, normalised from v / max |v| at full precision, instead.
    overflowed = np.isinf(ratio)
    if np.any(overflowed):
        largest = np.max(np.abs(v), axis=-1, keepdims=True)
        scaled = v / np.where(largest > 0, largest, 1.0)
        axis = scaled / np.sqrt(np.sum(scaled * scaled, axis=-1, keepdims=True))
        vector = np.where(overflowed[..., None], angle[..., None] * axis, vector)
    negative_real = (s == 0) & (w < 0)
    if np.any(negative_real):
        vector = np.where(negative_real[..., None], np.array([np.pi, 0.0, 0.0]), vector)
    return np.concatenate((np.log(length)[..., None], vector), axis=-1)


def power(q, t) -> np.ndarray:
    """``q^t = exp(t log q)``; ``t`` broadcasts against the leading axes of ``q``.

    For a unit ``q = (cos(a/2), sin(a/2) n)`` this is ``(cos(t a/2), sin(t a/2) n)``:
    the rotation about the same axis by ``t`` times the angle.

    Parameters
    ----------
    q : array_like, shape (..., 4)
    t : float or array_like
        Exponents, broadcast against ``q.shape[:-1]``.

    Returns
    -------
    ndarray, shape (..., 4)

    Raises
    ------
    InputError
        As :func:`log`.

    Examples
    --------
    >>> power([0, 0, 0, 1], 0.5).round(6)  # half of 180° about z
    array([0.707107, 0.      , 0.      , 0.707107])
    """
    t = np.asarray(t, dtype=np.float64)
    return exp(t[..., None] * log(q))


def angle_planes(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """:func:`angle` of unit quaternions stored component-major, shape ``(4, P)``, for large batches.

    With ``c = |p - s q|`` (``s = sign(p·q)``, the chord on the 3-sphere) the angle of
    ``p* q`` is ``4 asin(c / 2)``: accurate near 0, ``q ≡ -q``. The inputs must already be
    unit (no normalisation); the work is done in place on one ``(4, P)`` temporary, which is
    what keeps the reduction's error measure over millions of points cheap.
    """
    flip = p[0] * q[0]
    for k in range(1, 4):
        flip += p[k] * q[k]
    chord = np.multiply(q, np.where(flip < 0, -1.0, 1.0))
    np.subtract(p, chord, out=chord)
    np.multiply(chord, chord, out=chord)
    length = chord[0]
    for component in chord[1:]:
        length += component
    np.sqrt(length, out=length)
    length *= 0.5
    np.minimum(length, 1.0, out=length)
    np.arcsin(length, out=length)
    length *= 4.0
    return length


def angle(p, q) -> np.ndarray:
    """Rotation angle (radians, in ``[0, π]``) of ``p⁻¹ q``: the geodesic distance.

    ``q`` and ``-q`` are the same rotation, so ``angle(q, -q) == 0``. For unit
    ``p, q`` at 4-D angle ``φ``, ``|p - q| = 2 sin(φ/2)`` and
    ``|p + q| = 2 cos(φ/2)``, and the rotation angle is ``2 φ`` (or
    ``2 (π - φ)`` for ``-q``), so it is computed as
    ``4 atan2(min(|p - q|, |p + q|), max(|p - q|, |p + q|))`` on normalised
    inputs: accurate for tiny angles (no ``arccos`` of a number near 1),
    exactly ``0`` for identical (or negated) inputs, exactly symmetric.

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Normalised here.

    Returns
    -------
    ndarray, shape (...)

    Raises
    ------
    InputError
        As :func:`normalize`: a zero, NaN or infinite quaternion, or a last axis other than 4.

    Examples
    --------
    >>> import math
    >>> quarter = [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]
    >>> round(math.degrees(angle([1, 0, 0, 0], quarter)), 9), float(angle(quarter, [-x for x in quarter]))
    (90.0, 0.0)
    """
    p = normalize(p)
    q = normalize(q)
    minus = np.sqrt(np.sum((p - q) ** 2, axis=-1))
    plus = np.sqrt(np.sum((p + q) ** 2, axis=-1))
    return 4.0 * np.arctan2(np.minimum(minus, plus), np.maximum(minus, plus))


def unflip(q, axis: int = 0) -> np.ndarray:
    """Flip signs along ``axis`` so consecutive quaternions have a non-negative dot product.

    ``q`` and ``-q`` are the same rotation, but slerp between keys with a
    negative dot product takes the long way (more than 180°). The first
    element keeps its sign; each later one is negated when its dot product with
    the (already corrected) previous one is negative.

    Parameters
    ----------
    q : array_like, shape (..., n, ..., 4)
    axis : int
        The sequence axis (not the last one).

    Returns
    -------
    ndarray
        A copy of ``q`` with signs flipped.

    Raises
    ------
    InputError
        ``q`` is not numeric or its last axis is not 4.

    Examples
    --------
    >>> unflip([[0.5, 0.5, 0.5, 0.5], [-0.5, -0.5, -0.5, -0.5], [0.5, 0.5, 0.5, 0.5]])
    array([[0.5, 0.5, 0.5, 0.5],
           [0.5, 0.5, 0.5, 0.5],
           [0.5, 0.5, 0.5, 0.5]])
    """
    q = np.array(_array(q, "q"), dtype=np.float64)
    moved = np.moveaxis(q, axis, 0)
    if moved.shape[0] < 2:
        return q
    dots = np.sum(moved[1:] * moved[:-1], axis=-1)
    signs = np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)
    moved[1:] *= signs[..., None]
    return np.moveaxis(moved, 0, axis)
