"""Conversions between quaternions and other rotation representations.

Euler angles (all 12 axis sequences, intrinsic or extrinsic), 3x3 rotation
matrices, 4x4 homogeneous transforms (translation · rotation · scale),
axis-angle pairs and rotation vectors. Quaternions are ``(..., 4)`` float64,
scalar first ``(w, x, y, z)``; matrices use column vectors (``v' = M v``), as
glTF does. Every function broadcasts over leading axes without Python loops
(except the inherently sequential part of ``to_euler(..., continuous=True)``,
which is vectorised too, see there).

Conventions
-----------
Euler order strings are those of ``scipy.spatial.transform.Rotation``: three
letters from ``x, y, z``, no two consecutive letters equal; uppercase letters
are *intrinsic* rotations (about the axes of the rotating body, ``"XYZ"`` is
``R = R_X(a) R_Y(b) R_Z(c)``), lowercase letters *extrinsic* ones (about the
fixed world axes, ``"xyz"`` is ``R = R_z(c) R_y(b) R_x(a)``). In both cases
``angles[..., 0]`` is the angle of the first letter. Sequences with three
different axes are Tait-Bryan, those whose first and last axes agree
(``"zxz"``) are proper Euler. All 24 valid strings are in :data:`EULER_ORDERS`.

Where the input can be wrong, the error message names the offending element:
``row 17`` for a 1-D batch (the index along axis 0), ``index (3, 1)`` for
deeper batches. The raised :class:`~quatanim.errors.InputError` also carries
that position as its ``index`` attribute (a tuple), so a caller that knows the
file rows can map it back.
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np

from .errors import GimbalLockWarning, InputError, RenormalizedWarning
from .quat import ZERO_NORM, as_quats, exp, log, multiply

__all__ = ["EULER_ORDERS", "GIMBAL_TOLERANCE", "ORTHONORMAL_TOLERANCE", "ORTHONORMAL_LIMIT", "SHEAR_TOLERANCE",
           "AFFINE_ROW_TOLERANCE", "from_euler", "to_euler", "from_matrix", "to_matrix", "from_transform",
           "to_transform", "from_axis_angle", "to_axis_angle", "from_rotvec", "to_rotvec"]

#: The 24 valid Euler order strings: 12 axis sequences (6 Tait-Bryan, 6 proper
#: Euler), each intrinsic (uppercase) or extrinsic (lowercase).
EULER_ORDERS = tuple(
    "".join(letters) if case == "lower" else "".join(letters).upper()
    for case in ("upper", "lower")
    for letters in itertools.product("xyz", repeat=3)
    if letters[0] != letters[1] and letters[1] != letters[2]
)

#: Gimbal lock (radians): the middle Euler angle is within this distance of its
#: singular value (±π/2 for Tait-Bryan, 0 or π for proper Euler sequences).
#: Same value as scipy's ``Rotation.as_euler``.
GIMBAL_TOLERANCE = 1e-7

#: A rotation matrix whose ``max|MᵀM - I|`` exceeds this is replaced by the
#: nearest rotation *with* a :class:`~quatanim.errors.RenormalizedWarning`.
#: Below it the correction is silent: float32 storage (as in glTF) alone gives
#: deviations near 1e-7.
ORTHONORMAL_TOLERANCE = 1e-6

#: A matrix whose ``max|MᵀM - I|`` exceeds this is not a rotation with noise
#: but something else (scaled, sheared, garbage): an
#: :class:`~quatanim.errors.InputError`, never a silent correction.
ORTHONORMAL_LIMIT = 1e-2

#: A 4x4 transform whose 3x3 part, after dividing each column by its length
#: (the scale), has ``max|RᵀR - I|`` above this has shear, which translation ·
#: rotation · scale cannot express: an :class:`~quatanim.errors.InputError`.
#: Between :data:`ORTHONORMAL_TOLERANCE` and this the rotation is
#: orthonormalised with a warning.
SHEAR_TOLERANCE = 1e-4

#: The last row of a 4x4 transform must be ``(0, 0, 0, 1)`` within this.
AFFINE_ROW_TOLERANCE = 1e-9

#: Matrices closer than this (``max|MᵀM - I|``) to orthonormal are taken as
#: they are; the polar decomposition would only move them by round-off.
_ROUNDOFF = 1e-14

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


# --------------------------------------------------------------------------- helpers


def _position(index: tuple[int, ...]) -> str:
    """``" at row 3"`` / ``" at index (3, 1)"`` / ``""`` for an element of a batch."""
    if len(index) == 0:
        return ""
    if len(index) == 1:
        return f" at row {index[0]}"
    return f" at index {index}"


def _error_at(message: str, index: tuple[int, ...]) -> InputError:
    """An :class:`InputError` whose ``message`` contains ``{at}``, with ``.index`` set."""
    error = InputError(message.format(at=_position(index)))
    error.index = index
    return error


def _refuse(mask: np.ndarray, message) -> None:
    """Raise :func:`_error_at` the first True element of ``mask``; ``message(index)`` builds the text."""
    if np.any(mask):
        index = _first(mask)
        raise _error_at(message(index), index)


def _first(mask: np.ndarray) -> tuple[int, ...]:
    """Index (tuple of ints) of the first True element of ``mask``."""
    return tuple(int(i) for i in np.argwhere(mask)[0])


def _as_array(values, name: str, tail: tuple[int, ...]) -> np.ndarray:
    """Validate ``values`` as a finite float64 array of shape ``(...,) + tail``."""
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"expected `{name}` to be numeric, got {error}") from None
    if array.ndim < len(tail) or array.shape[array.ndim - len(tail):] != tail:
        shape = ", ".join(["..."] + [str(n) for n in tail])
        raise InputError(f"expected `{name}` to have shape ({shape}), got {array.shape}")
    _check_finite(array, name)
    return array


def _as_vectors(values, name: str, width: int) -> np.ndarray:
    """Validate ``values`` as a finite float64 array of shape ``(..., width)``."""
    return _as_array(values, name, (width,))


def _as_matrices(values, name: str, size: int) -> np.ndarray:
    """Validate ``values`` as a finite float64 array of shape ``(..., size, size)``."""
    return _as_array(values, name, (size, size))


def _check_finite(array: np.ndarray, name: str) -> None:
    bad = ~np.isfinite(array)
    if np.any(bad):
        index = _first(bad)
        error = InputError(f"expected `{name}` to be finite, got {array[index]} at index {index}")
        error.index = index
        raise error


def _unit_quats(quats, name: str = "quats") -> np.ndarray:
    """Validated and normalised ``(..., 4)`` quaternions."""
    quats = as_quats(quats, name)
    return quats / np.sqrt(np.sum(quats * quats, axis=-1))[..., None]


def _wrap(angles: np.ndarray) -> np.ndarray:
    """Wrap radians into ``(-π, π]``; values already inside are returned unchanged (bit for bit)."""
    outside = (angles > np.pi) | (angles <= -np.pi)
    return np.where(outside, np.pi - np.mod(np.pi - angles, 2.0 * np.pi), angles)


def _parse_order(order) -> tuple[list[int], bool]:
    """``(axes, intrinsic)`` for an Euler order string, or an :class:`InputError`."""
    if not isinstance(order, str) or order not in EULER_ORDERS:
        raise InputError(
            f"invalid Euler order {order!r}; expected 3 letters from x, y, z with no two consecutive "
            "letters equal, all uppercase (intrinsic, e.g. 'XYZ') or all lowercase (extrinsic, e.g. 'zxz')"
        )
    return [_AXIS_INDEX[letter] for letter in order.lower()], order.isupper()


# --------------------------------------------------------------------------- Euler angles


def from_euler(angles, order: str, degrees: bool = False) -> np.ndarray:
    """Quaternions from Euler angles, for any of the 24 conventions.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        ``angles[..., 0]`` is the angle of the first rotation of the sequence
        (the first letter of ``order``), and so on.
    order : str
        One of :data:`EULER_ORDERS`: uppercase = intrinsic (body axes),
        lowercase = extrinsic (world axes), as in scipy.
    degrees : bool
        Angles in degrees instead of radians.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``. With ``e_n(t) = (cos(t/2), sin(t/2) n)``
        the elementary rotation about axis ``n``:

        - intrinsic ``"ABC"``: ``q = e_A(a1) e_B(a2) e_C(a3)``
        - extrinsic ``"abc"``: ``q = e_c(a3) e_b(a2) e_a(a1)``

        The product is returned as computed, without choosing a hemisphere, so
        smoothly varying angles give smoothly varying quaternions.

    Raises
    ------
    InputError
        For an invalid ``order``, a wrong shape, NaN or infinite angles.

    Examples
    --------
    >>> from_euler([90, 0, 0], "xyz", degrees=True).round(6)
    array([0.707107, 0.707107, 0.      , 0.      ])
    >>> from_euler([0, 0, 90], "XYZ", degrees=True).round(6)
    array([0.707107, 0.      , 0.      , 0.707107])
    """
    axes, intrinsic = _parse_order(order)
    angles = _as_vectors(angles, "angles", 3)
    if degrees:
        angles = np.deg2rad(angles)
    half = 0.5 * angles
    cos, sin = np.cos(half), np.sin(half)
    elementary = np.zeros(angles.shape[:-1] + (3, 4))
    elementary[..., 0] = cos
    for position, axis in enumerate(axes):
        elementary[..., position, 1 + axis] = sin[..., position]
    first, second, third = elementary[..., 0, :], elementary[..., 1, :], elementary[..., 2, :]
    if intrinsic:
        return multiply(multiply(first, second), third)
    return multiply(third, multiply(second, first))


def to_euler(quats, order: str, degrees: bool = False, continuous: bool = False) -> np.ndarray:
    """Euler angles of rotations, for any of the 24 conventions.

    Parameters
    ----------
    quats : array_like, shape (..., 4)
        Rotations ``(w, x, y, z)``; normalised here (a zero quaternion raises).
    order : str
        One of :data:`EULER_ORDERS`, as in :func:`from_euler`.
    degrees : bool
        Return degrees instead of radians.
    continuous : bool
        Treat axis 0 as a sequence of frames and return smooth angle curves
        (see Notes). With ``False`` each rotation is decomposed on its own into
        the principal ranges.

    Returns
    -------
    ndarray, shape (..., 3)
        ``(a1, a2, a3)`` with ``from_euler(angles, order)`` equal to ``quats``
        up to sign. Without ``continuous`` the ranges are scipy's: ``a1`` and
        ``a3`` in ``(-π, π]``, ``a2`` in ``[-π/2, π/2]`` for Tait-Bryan
        sequences and ``[0, π]`` for proper Euler ones.

    Warns
    -----
    GimbalLockWarning
        Once per call when some rotations are at gimbal lock: ``a2`` within
        :data:`GIMBAL_TOLERANCE` of ``±π/2`` (Tait-Bryan) or of ``0`` / ``π``
        (proper Euler). Then only ``a1 + a3`` or ``a1 - a3`` is determined.
        Rule: the **third angle is set to 0 and the first absorbs the lost
        degree of freedom** (scipy's rule). With ``continuous=True`` the third
        angle instead keeps its value from the last frame before that was not
        locked (0 when there is none), and the first again absorbs the rest.
        The message names the rows (indices along axis 0); the warning object
        also has a ``rows`` attribute, an integer array of them.

    Notes
    -----
    The decomposition is the direct quaternion method of Bernardes & Viollet,
    "Quaternion to Euler angles conversion: a direct, general and
    computationally efficient method", PLoS ONE 17(11), 2022, which treats all
    12 sequences alike. For the extrinsic sequence of axes ``(i, j, k)`` (an
    intrinsic sequence is the extrinsic one reversed, with the angles
    reversed), ``e = ±1`` the parity of ``(i, j, k)``, and ``q = (w, q_1, q_2,
    q_3)``:

    - proper Euler (``i == k``, take ``k`` the third axis):
      ``(a, b, c, d) = (w, q_i, q_j, e q_k)``
    - Tait-Bryan: ``(a, b, c, d) = (w - q_j, q_i + e q_k, q_j + w, e q_k - q_i)``

    then ``t2 = 2 atan2(hypot(c, d), hypot(a, b))``, ``h+ = atan2(b, a)``,
    ``h- = atan2(d, c)``, ``t1 = h+ - h-``, ``t3 = h+ + h-``; for Tait-Bryan
    ``t3 <- e t3`` and ``t2 <- t2 - π/2``, evaluated as the equal
    ``atan2(2 (w q_j - e q_i q_k), hypot(a, b) hypot(c, d))`` so that small
    middle angles keep their relative accuracy. Only ``atan2`` is used, so the
    result is accurate near the singularities and for tiny angles (relative
    error near 1e-15 at 1e-12 rad).

    Every rotation has two decompositions (besides multiples of 2π):
    ``(a1, a2, a3)`` and ``(a1 + π, π - a2, a3 + π)`` for Tait-Bryan,
    ``(a1 + π, -a2, a3 + π)`` for proper Euler. With ``continuous=True`` frame
    ``n`` takes the one nearer (sum of squared angle differences modulo 2π)
    to frame ``n - 1``'s choice, and each angle is then unwrapped along axis 0
    (``np.unwrap``), so a spinning object gives smooth curves with no
    179° -> -179° jumps and no ``(a1, a2, a3) -> (a1 + π, π - a2, a3 + π)``
    flips. The first frame keeps its principal decomposition. Angles may then
    leave the principal ranges. The branch choice is a cumulative parity
    (``cumsum`` of the per-frame switches), so nothing loops over frames.

    Raises
    ------
    InputError
        ``order`` is not one of :data:`EULER_ORDERS`, or ``quats`` is not valid (see :func:`to_matrix`).

    Examples
    --------
    >>> q = from_euler([10, 20, 30], "XYZ", degrees=True)
    >>> to_euler(q, "XYZ", degrees=True).round(6)
    array([10., 20., 30.])
    >>> to_euler(-q, "zxz", degrees=True).round(6)  # q and -q: the same rotation
    array([-32.72683 ,  22.268744,  64.49445 ])
    >>> spin = from_euler([[170, 0, 0], [180, 0, 0], [190, 0, 0]], "zyx", degrees=True)
    >>> to_euler(spin, "zyx", degrees=True).round(6)[:, 0]
    array([ 170.,  180., -170.])
    >>> to_euler(spin, "zyx", degrees=True, continuous=True).round(6)[:, 0]
    array([170., 180., 190.])
    """
    axes, intrinsic = _parse_order(order)
    q = _unit_quats(quats)
    i, j, k = axes[::-1] if intrinsic else axes
    proper = i == k
    if proper:
        k = 3 - i - j
    parity = (i - j) * (j - k) * (k - i) // 2  # +1 for an even permutation of (x, y, z), -1 odd
    w, qi, qj, qk = q[..., 0], q[..., 1 + i], q[..., 1 + j], parity * q[..., 1 + k]
    if proper:
        a, b, c, d = w, qi, qj, qk
        middle = 2.0 * np.arctan2(np.hypot(c, d), np.hypot(a, b))  # in [0, π]
        locked_zero = middle <= GIMBAL_TOLERANCE
        locked_pi = middle >= np.pi - GIMBAL_TOLERANCE
    else:
        a, b, c, d = w - qj, qi + qk, qj + w, qk - qi
        # 2 atan2(r2, r1) - π/2 = atan2(r2² - r1², 2 r1 r2) with r2² - r1² = 4 (w q_j - q_i e q_k):
        # the same angle, in [-π/2, π/2], but with relative accuracy for small angles.
        middle = np.arctan2(2.0 * (w * qj - qi * qk), np.hypot(a, b) * np.hypot(c, d))
        locked_zero = middle <= GIMBAL_TOLERANCE - 0.5 * np.pi
        locked_pi = middle >= 0.5 * np.pi - GIMBAL_TOLERANCE
    half_sum = np.arctan2(b, a)
    half_diff = np.arctan2(d, c)
    locked = locked_zero | locked_pi
    # Extrinsic-order angles t1 (first world rotation) and t3 (last one).
    t1 = half_sum - half_diff
    t3 = half_sum + half_diff
    if intrinsic:  # the user's third angle is t1: set it to 0, t3 absorbs
        t1 = np.where(locked, 0.0, t1)
        t3 = np.where(locked_zero, 2.0 * half_sum, np.where(locked_pi, 2.0 * half_diff, t3))
    else:  # the user's third angle is t3
        t1 = np.where(locked_zero, 2.0 * half_sum, np.where(locked_pi, -2.0 * half_diff, t1))
        t3 = np.where(locked, 0.0, t3)
    if not proper:
        t3 = parity * t3
    first, third = (t3, t1) if intrinsic else (t1, t3)
    angles = np.stack((_wrap(first), middle, _wrap(third)), axis=-1)

    if np.any(locked):
        _warn_gimbal(locked, order, proper, continuous)
    if continuous and angles.ndim >= 2 and angles.shape[0] > 1:
        # At a locked frame only a1 - shift_sign * a3 is determined (t1 + t3 when
        # the raw middle angle is near 0, t3 - t1 near π, with the Tait-Bryan
        # parity on t3), so moving a3 by delta moves a1 by shift_sign * delta.
        shift_sign = np.where(locked_zero, -1.0, 1.0) * (1.0 if proper else parity)
        angles = _continuous(angles, locked, shift_sign, proper)
    if degrees:
        angles = np.rad2deg(angles)
        if not continuous:  # keep (-180, 180] after rounding
            angles[..., 0::2] = np.where(angles[..., 0::2] <= -180.0, 180.0, angles[..., 0::2])
    return angles


def _warn_gimbal(locked: np.ndarray, order: str, proper: bool, continuous: bool) -> None:
    """Emit one :class:`GimbalLockWarning` naming the locked rows (indices along axis 0)."""
    singular = "0 or 180" if proper else "+-90"
    if continuous:
        rule = "the third angle kept its previous frame's value and the first absorbs the lost degree of freedom"
    else:
        rule = "the third angle was set to 0 and the first absorbs the lost degree of freedom"
    if locked.ndim == 0:
        rows = np.zeros(0, dtype=int)
        place = "the rotation is"
    else:
        rows = np.unique(np.nonzero(locked)[0])
        shown = ", ".join(str(int(row)) for row in rows[:5])
        more = f", ... ({len(rows)} rows in all)" if len(rows) > 5 else ""
        place = f"{len(rows)} row{'s' if len(rows) != 1 else ''} ({shown}{more}) {'are' if len(rows) != 1 else 'is'}"
    warning = GimbalLockWarning(
        f"gimbal lock for order {order!r}: {place} within {GIMBAL_TOLERANCE:g} rad of the singular "
        f"middle angle ({singular} degrees); {rule}"
    )
    warning.rows = rows
    warnings.warn(warning, stacklevel=3)


def _continuous(angles: np.ndarray, locked: np.ndarray, shift_sign: np.ndarray, proper: bool) -> np.ndarray:
    """Pick, frame by frame along axis 0, the decomposition nearest the previous one; unwrap."""
    count = angles.shape[0]
    frames = np.arange(count).reshape((count,) + (1,) * (locked.ndim - 1))
    # Index of the last unlocked frame at or before each frame (-1 if none).
    last_free = np.maximum.accumulate(np.where(locked, -1, frames), axis=0)
    # The previous unlocked frame strictly before each frame.
    previous_free = np.concatenate((np.full_like(last_free[:1], -1), last_free[:-1]), axis=0)

    # Locked frames: the third angle follows the last unlocked frame, the first absorbs.
    has_free = last_free >= 0
    source = np.where(has_free, last_free, 0)
    held_third = np.take_along_axis(angles[..., 2], source, axis=0)
    held_third = np.where(locked & has_free, held_third, angles[..., 2])
    delta = held_third - angles[..., 2]
    angles = angles.copy()
    angles[..., 0] += shift_sign * delta
    angles[..., 2] = held_third

    # The other branch of each frame: (a1 + π, π - a2, a3 + π) or (a1 + π, -a2, a3 + π).
    def other(values):
        middle = -values[..., 1] if proper else np.pi - values[..., 1]
        return np.stack((values[..., 0] + np.pi, middle, values[..., 2] + np.pi), axis=-1)

    reference = np.take_along_axis(angles, np.where(previous_free >= 0, previous_free, 0)[..., None], axis=0)
    same = np.sum(_wrap(angles - reference) ** 2, axis=-1)
    switched = np.sum(_wrap(angles - other(reference)) ** 2, axis=-1)
    switch = (switched < same) & (previous_free >= 0) & ~locked
    branch = np.cumsum(switch, axis=0) % 2 == 1
    angles = np.where(branch[..., None], other(angles), angles)
    return np.unwrap(angles, axis=0)


# --------------------------------------------------------------------------- matrices


def to_matrix(quats, normalize: bool = True) -> np.ndarray:
    """Rotation matrices of quaternions (normalised first), column-vector convention.

    Parameters
    ----------
    quats : array_like, shape (..., 4)
    normalize : bool
        ``False``: the formula below applied to the quaternions as they are, unchecked, as three.js's
        ``Matrix4.compose`` does: for ``q = s·u`` (``|u| = 1``) that is ``s² R(u) + (1 - s²) I``, a
        rotation only when ``s = 1`` (:func:`quatanim.skeleton.three_rotation_matrices`).

    Returns
    -------
    ndarray, shape (..., 3, 3)
        For a unit ``(w, x, y, z)``, with ``v' = M v``::

            | 1-2(y²+z²)  2(xy-wz)    2(xz+wy)   |
            | 2(xy+wz)    1-2(x²+z²)  2(yz-wx)   |
            | 2(xz-wy)    2(yz+wx)    1-2(x²+y²) |

    Raises
    ------
    InputError
        ``quats`` is not of shape ``(..., 4)``, or holds NaN, infinity or a zero quaternion.

    Examples
    --------
    >>> to_matrix([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)]).round(12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    q = _unit_quats(quats) if normalize else np.asarray(quats, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    rows = (
        np.stack((1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)), axis=-1),
        np.stack((2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)), axis=-1),
        np.stack((2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)), axis=-1),
    )
    return np.stack(rows, axis=-2)


def _deviation(matrices: np.ndarray) -> np.ndarray:
    """``max|MᵀM - I|`` per matrix, shape ``(...)``."""
    gram = np.einsum("...ki,...kj->...ij", matrices, matrices)
    return np.max(np.abs(gram - np.eye(3)), axis=(-2, -1))


def _shepperd(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (``w >= 0``) of rotation matrices by Shepperd's largest-pivot method."""
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    # Row p is 4 q_p q for the pivot component p in (w, x, y, z).
    candidates = np.stack(
        (
            np.stack((1.0 + trace, m21 - m12, m02 - m20, m10 - m01), axis=-1),
            np.stack((m21 - m12, 1.0 + 2.0 * m00 - trace, m01 + m10, m02 + m20), axis=-1),
            np.stack((m02 - m20, m01 + m10, 1.0 + 2.0 * m11 - trace, m12 + m21), axis=-1),
            np.stack((m10 - m01, m02 + m20, m12 + m21, 1.0 + 2.0 * m22 - trace), axis=-1),
        ),
        axis=-2,
    )
    pivots = np.stack((1.0 + trace, 1.0 + 2.0 * m00 - trace, 1.0 + 2.0 * m11 - trace, 1.0 + 2.0 * m22 - trace), axis=-1)
    best = np.argmax(pivots, axis=-1)
    q = np.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.sqrt(np.sum(q * q, axis=-1))[..., None]
    return np.where(q[..., :1] < 0, -q, q)


def _nearest_rotation(matrices: np.ndarray) -> np.ndarray:
    """The rotation nearest (Frobenius) to each matrix of positive determinant: ``U Vᵀ`` of its SVD."""
    u, _, vt = np.linalg.svd(matrices)
    return u @ vt


def _rotation_quats(m: np.ndarray, orthonormalize: bool, what: str) -> np.ndarray:
    """Quaternions of (nearly) orthonormal matrices of positive determinant; warns / corrects."""
    deviation = _deviation(m)
    _refuse(deviation > ORTHONORMAL_LIMIT, lambda index: (
        f"{what}{{at}} is not orthonormal (max|MᵀM - I| = {deviation[index]:.3g}, e.g. scaled or sheared); "
        f"expected a rotation (max|MᵀM - I| <= {ORTHONORMAL_LIMIT:g})"))
    noisy = deviation > ORTHONORMAL_TOLERANCE
    if np.any(noisy):
        count = int(np.count_nonzero(noisy))
        index = _first(noisy)
        action = "replaced by the nearest rotation" if orthonormalize else "converted as given, quaternion normalised"
        more = f", and {count - 1} more" if count > 1 else ""
        warning = RenormalizedWarning(
            f"{what}{_position(index)} is not orthonormal (max|MᵀM - I| = {deviation[index]:.3g} > "
            f"{ORTHONORMAL_TOLERANCE:g}{more}); {action}"
        )
        warning.index = index
        warnings.warn(warning, stacklevel=3)
    if orthonormalize:
        fix = deviation > _ROUNDOFF
        if np.any(fix):
            m = m.copy()
            m[fix] = _nearest_rotation(m[fix])
    return _shepperd(m)


def from_matrix(matrices, orthonormalize: bool = True) -> np.ndarray:
    """Quaternions of 3x3 rotation matrices (column vectors, ``v' = M v``).

    Parameters
    ----------
    matrices : array_like, shape (..., 3, 3)
    orthonormalize : bool
        Replace each matrix that is not exactly orthonormal by the nearest
        rotation (polar decomposition ``M = U Σ Vᵀ -> U Vᵀ``) before
        converting. With ``False`` the matrix is converted as given and the
        resulting quaternion normalised (faster, error of the order of the
        deviation).

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions with ``w >= 0``.

    Raises
    ------
    InputError
        For ``det(M) <= 0`` (a reflection or singular matrix), or
        ``max|MᵀM - I| > ORTHONORMAL_LIMIT`` (``1e-2``: scaled, sheared, not a
        rotation), or NaN / infinite entries.

    Warns
    -----
    RenormalizedWarning
        Once, when some ``max|MᵀM - I|`` exceed :data:`ORTHONORMAL_TOLERANCE`
        (``1e-6``).

    Notes
    -----
    Shepperd's method (J. Guidance and Control 1(3), 1978): of
    ``4w² = 1 + tr M``, ``4x² = 1 + 2 m00 - tr M``, ``4y² = 1 + 2 m11 - tr M``,
    ``4z² = 1 + 2 m22 - tr M`` take the largest as pivot ``p``; the other
    components come from the off-diagonal sums and differences, e.g. for
    ``p = x``: ``4xw = m21 - m12``, ``4xy = m01 + m10``, ``4xz = m02 + m20``.
    The pivot is at least 1/2, so nothing is divided by a small number, and
    exact 180° rotations (``w = 0``) come out right, unlike the method that
    takes ``|x|, |y|, |z|`` from the diagonal and copies the signs of
    ``m21 - m12`` etc. (those differences are 0 at 180°).

    Examples
    --------
    >>> from_matrix([[1, 0, 0], [0, -1, 0], [0, 0, -1]])  # 180° about x
    array([0., 1., 0., 0.])
    """
    m = _as_matrices(matrices, "matrices", 3)
    det = np.linalg.det(m)
    _refuse(det <= 0, lambda index: (
        f"matrix{{at}} is a reflection or singular (det={det[index]:.6g}); expected a rotation (det = +1)"))
    return _rotation_quats(m, orthonormalize, "matrix")


def from_transform(matrices):
    """Decompose 4x4 homogeneous transforms ``M = T · R · S`` (column vectors).

    Parameters
    ----------
    matrices : array_like, shape (..., 4, 4)
        ``M = [[R S, t], [0, 0, 0, 1]]``: translation in the last column, the
        rotation times a diagonal positive scale in the upper-left 3x3 block
        (glTF's node matrix convention, there stored column-major).

    Returns
    -------
    translation : ndarray, shape (..., 3)
        ``M[..., :3, 3]``.
    quats : ndarray, shape (..., 4)
        Unit quaternions (``w >= 0``) of ``R``.
    scale : ndarray, shape (..., 3)
        The lengths of the columns of the 3x3 block, all positive.

    Raises
    ------
    InputError
        When the last row is not ``(0, 0, 0, 1)`` within
        :data:`AFFINE_ROW_TOLERANCE` (a projective or transposed, row-vector
        matrix); when ``det`` of the 3x3 block is ``<= 0`` (a negative scale,
        i.e. a reflection, or a zero one); when the columns, divided by their
        lengths, are not orthogonal within :data:`SHEAR_TOLERANCE` (shear:
        not expressible as T · R · S).

    Warns
    -----
    RenormalizedWarning
        When the normalised columns deviate from orthonormal by more than
        :data:`ORTHONORMAL_TOLERANCE` (but not more than
        :data:`SHEAR_TOLERANCE`); the rotation is then the nearest one.

    Examples
    --------
    >>> m = [[0, -2, 0, 1], [2, 0, 0, 2], [0, 0, 2, 3], [0, 0, 0, 1]]
    >>> t, q, s = from_transform(m)
    >>> t, q.round(6), s
    (array([1., 2., 3.]), array([0.707107, 0.      , 0.      , 0.707107]), array([2., 2., 2.]))
    """
    m = _as_matrices(matrices, "matrices", 4)
    last_row = m[..., 3, :]
    off = np.max(np.abs(last_row - np.array([0.0, 0.0, 0.0, 1.0])), axis=-1) > AFFINE_ROW_TOLERANCE
    _refuse(off, lambda index: (
        f"4x4 matrix{{at}} has last row ({', '.join(f'{value:.6g}' for value in last_row[index])}); expected "
        "(0, 0, 0, 1): an affine transform in the column-vector convention, translation in the last column "
        "(is the matrix transposed?)"))
    block = m[..., :3, :3]
    det = np.linalg.det(block)
    kinds = ("zero determinant: a zero scale", "negative determinant: a negative scale (reflection)")
    _refuse(det <= 0, lambda index: (
        f"4x4 matrix{{at}} has a {kinds[int(det[index] < 0)]} (det={det[index]:.6g}); "
        "expected translation · rotation · positive scale"))
    scale = np.sqrt(np.sum(block * block, axis=-2))
    rotation = block / scale[..., None, :]
    deviation = _deviation(rotation)
    _refuse(deviation > SHEAR_TOLERANCE, lambda index: (
        f"4x4 matrix{{at}} has shear (its 3x3 columns are not orthogonal: max|cos| = {deviation[index]:.3g}); "
        f"expected translation · rotation · scale (columns orthogonal within {SHEAR_TOLERANCE:g})"))
    quats = _rotation_quats(rotation, True, "rotation part of 4x4 matrix")
    return m[..., :3, 3].copy(), quats, scale


def to_transform(translation=None, quats=None, scale=None) -> np.ndarray:
    """Compose 4x4 homogeneous transforms ``M = T · R · S`` (column vectors).

    Parameters
    ----------
    translation : array_like, shape (..., 3), optional
        Default ``(0, 0, 0)``.
    quats : array_like, shape (..., 4), optional
        Rotations ``(w, x, y, z)``, normalised here. Default identity.
    scale : array_like, shape (..., 3), optional
        Per-axis scale, applied first (in the node's own axes). Default ``(1, 1, 1)``.

    Returns
    -------
    ndarray, shape (..., 4, 4)
        ``[[R diag(s), t], [0, 0, 0, 1]]``, the leading axes of the three
        inputs broadcast together.

    Raises
    ------
    InputError
        Shapes other than ``(..., 3)`` / ``(..., 4)``, that do not broadcast, or values not finite.

    Examples
    --------
    >>> to_transform([1, 2, 3], [1, 0, 0, 0], [2, 2, 2])
    array([[2., 0., 0., 1.],
           [0., 2., 0., 2.],
           [0., 0., 2., 3.],
           [0., 0., 0., 1.]])
    """
    translation = np.zeros(3) if translation is None else _as_vectors(translation, "translation", 3)
    rotation = np.eye(3) if quats is None else to_matrix(quats)
    scale = np.ones(3) if scale is None else _as_vectors(scale, "scale", 3)
    shape = np.broadcast_shapes(translation.shape[:-1], rotation.shape[:-2], scale.shape[:-1])
    out = np.zeros(shape + (4, 4))
    out[..., :3, :3] = rotation * scale[..., None, :]
    out[..., :3, 3] = translation
    out[..., 3, 3] = 1.0
    return out


# --------------------------------------------------------------------------- axis-angle, rotation vectors


def from_axis_angle(axis, angle, degrees: bool = False) -> np.ndarray:
    """Quaternions ``(cos(θ/2), sin(θ/2) n)`` of a rotation by ``θ`` about ``n``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axes; normalised here (a zero axis raises).
    angle : array_like, shape (...)
        Angles (right-hand rule), radians unless ``degrees``; broadcasts
        against the leading axes of ``axis``.
    degrees : bool

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions, not hemisphere-normalised (``θ`` in ``(π, 3π)``
        gives ``w < 0``), so smoothly varying input gives smooth output.

    Raises
    ------
    InputError
        A zero axis, an axis not of shape ``(..., 3)``, or values that are not finite.

    Examples
    --------
    >>> from_axis_angle([0, 0, 2], 180, degrees=True).round(12) + 0.0
    array([0., 0., 0., 1.])
    """
    axis = _as_vectors(axis, "axis", 3)
    try:
        angle = np.asarray(angle, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"expected `angle` to be numeric, got {error}") from None
    _check_finite(angle, "angle")
    lengths = np.sqrt(np.sum(axis * axis, axis=-1))
    _refuse(lengths < ZERO_NORM, lambda index: "axis{at} is zero; expected a non-zero rotation axis")
    if degrees:
        angle = np.deg2rad(angle)
    half = 0.5 * angle
    unit = axis / lengths[..., None]
    shape = np.broadcast_shapes(half.shape, unit.shape[:-1])
    cos = np.broadcast_to(np.cos(half), shape)[..., None]
    return np.concatenate((cos, np.sin(half)[..., None] * unit), axis=-1)


def to_axis_angle(quats, degrees: bool = False):
    """Axis and angle of rotations.

    Parameters
    ----------
    quats : array_like, shape (..., 4)
        Normalised here; ``q`` and ``-q`` give the same result.
    degrees : bool

    Returns
    -------
    axis : ndarray, shape (..., 3)
        Unit axes. For the identity (no axis defined) ``(1, 0, 0)``.
    angle : ndarray, shape (...)
        In ``[0, π]``: ``2 atan2(|v|, |w|)``, accurate for tiny angles.

    Raises
    ------
    InputError
        ``quats`` is not of shape ``(..., 4)``, or holds NaN, infinity or a zero quaternion.

    Examples
    --------
    >>> axis, angle = to_axis_angle([0, 0, -1, 0])
    >>> axis, float(angle) == np.pi
    (array([ 0., -1.,  0.]), True)
    """
    q = _unit_quats(quats)
    q = np.where(q[..., :1] < 0, -q, q)
    vector = q[..., 1:]
    length = np.sqrt(np.sum(vector * vector, axis=-1))
    angle = 2.0 * np.arctan2(length, q[..., 0])
    has_axis = length > 0
    axis = np.where(has_axis[..., None], vector / np.where(has_axis, length, 1.0)[..., None], np.array([1.0, 0.0, 0.0]))
    return axis, (np.rad2deg(angle) if degrees else angle)


def from_rotvec(rotvecs, degrees: bool = False) -> np.ndarray:
    """Quaternions of rotation vectors ``v = θ n`` (axis times angle).

    ``q = exp((0, v/2)) = (cos(θ/2), sin(θ/2)/θ · v)``, with the series of
    ``sin(θ/2)/θ`` for small ``θ`` (through :func:`quatanim.quat.exp`), so a
    zero vector gives the identity exactly and tiny ones stay accurate.

    Parameters
    ----------
    rotvecs : array_like, shape (..., 3)
        Radians unless ``degrees``.
    degrees : bool

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions (``w < 0`` when ``θ > π``; not hemisphere-normalised).

    Raises
    ------
    InputError
        ``rotvecs`` is not of shape ``(..., 3)`` or is not finite.

    Examples
    --------
    >>> from_rotvec([0, np.pi, 0]).round(12) + 0.0
    array([0., 0., 1., 0.])
    """
    v = _as_vectors(rotvecs, "rotvecs", 3)
    if degrees:
        v = np.deg2rad(v)
    return exp(np.concatenate((np.zeros(v.shape[:-1] + (1,)), 0.5 * v), axis=-1))


def to_rotvec(quats, degrees: bool = False) -> np.ndarray:
    """Rotation vectors ``θ n`` of rotations, ``θ`` in ``[0, π]``.

    ``v = 2 vec(log(±q))`` with the sign making ``w >= 0``; accurate for tiny
    angles (``atan2``, no division by a small ``sin``). ``q`` and ``-q`` give
    the same vector; at exactly ``θ = π`` the direction is that of ``q``'s
    vector part.

    Parameters
    ----------
    quats : array_like, shape (..., 4)
        Normalised here.
    degrees : bool

    Returns
    -------
    ndarray, shape (..., 3)

    Raises
    ------
    InputError
        ``quats`` is not of shape ``(..., 4)``, or holds NaN, infinity or a zero quaternion.

    Examples
    --------
    >>> to_rotvec([np.cos(0.25), 0, 0, -np.sin(0.25)]).round(12) + 0.0
    array([ 0. ,  0. , -0.5])
    """
    q = _unit_quats(quats)
    q = np.where(q[..., :1] < 0, -q, q)
    v = 2.0 * log(q)[..., 1:]
    return np.rad2deg(v) if degrees else v
