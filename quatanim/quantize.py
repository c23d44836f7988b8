"""Normalized-integer storage of rotations, shared by the glTF writer and keyframe reduction.

glTF 2.0 allows rotation sampler outputs as normalized BYTE or SHORT, decoded
as ``max(c / 127, -1)`` or ``max(c / 32767, -1)``. A viewer then normalises the
decoded quaternion. :func:`quantize_rotations` picks, per key, the integer
rounding (floor or ceil per component) whose decoded length is nearest 1 among
those that turn the key no farther than plain rounding may, ``2 asin(1 / scale)``
(:func:`unit_rounding`: a viewer that does not normalise, three.js, then
plays near-rotations, and the Khronos validator's unit-length check passes);
:func:`decoded_rotations` is what a viewer reads back. The writer stores the
first and reduction measures its error on the second, so the error bound a
reduction reports includes the quantisation.
"""

from __future__ import annotations

import numpy as np

#: Largest integer of each storage kind (the decoding divisor).
QUANTIZE_SCALES = {"int16": 32767.0, "int8": 127.0}

#: Rounded keys stay this close to unit length after decoding.
QUANTIZED_UNIT_TOLERANCE = 0.005


def unit_rounding(scaled, decode, exact, budget="key") -> np.ndarray:
    """Per key, the floor/ceil rounding of ``scaled`` whose decoded quaternion is nearest unit length.

    A viewer that does not normalise (three.js composes the quaternion as decoded) turns a
    quaternion ``s u`` (``|u| = 1``) into ``s² R + (1 - s²) I``: the norm error is world error. Among
    the ``2^m`` roundings of each key's ``m`` stored components (floor or ceil of each), this picks the
    one whose decoded norm is closest to 1 while its rotation (the decoded quaternion normalised, as a
    normalising viewer plays it) stays within ``budget`` of the exact key.

    Parameters
    ----------
    scaled : ndarray, shape (n, m)
        The real values the integers stand for (``q * 32767``, meshopt's ``q * sqrt(2) * top``...).
    decode : callable
        ``(N, m)`` integers (float64) -> ``(N, 4)`` decoded quaternions, as a viewer decodes them, in
        the component order of ``exact``.
    exact : ndarray, shape (n, 4)
        The unit quaternions being stored.
    budget : float, ndarray of shape (n,) or {"key", "track"}
        Largest angle (radians) to the exact key. ``"key"`` (default): each key's own angle under
        plain rounding (round half away from zero), so that no key turns farther than plain rounding
        turns it and each key's rounding depends on that key alone (a reduction that quantises
        candidate keys one subset at a time sees the same integers as the writer); ``"track"``: the
        largest such angle over all the keys (the worst key is no worse than plain rounding makes it).

    Returns
    -------
    ndarray, shape (n, m), float64 holding integers
        Plain rounding where no rounding keeps the budget (only when ``budget`` is given smaller).
    """
    scaled = np.asarray(scaled, dtype=np.float64)
    exact = np.asarray(exact, dtype=np.float64)
    count, width = scaled.shape
    plain = np.trunc(scaled + np.where(scaled >= 0, 0.5, -0.5))
    corners = (np.arange(1 << width)[:, None] >> np.arange(width)[None, :]) & 1  # (C, m)
    options = np.floor(scaled)[:, None, :] + corners[None]  # (n, C, m)
    options = np.concatenate((plain[:, None, :], options), axis=1)
    decoded = np.asarray(decode(options.reshape(-1, width)), dtype=np.float64).reshape(count, -1, 4)
    norms = np.sqrt(np.sum(decoded**2, axis=-1))
    unit = decoded / np.where(norms > 0, norms, 1.0)[..., None]
    angles = np.where(norms > 0, _angles(unit, exact[:, None, :]), np.inf)
    if isinstance(budget, str):
        budget = angles[:, 0] if budget == "key" else float(angles[:, 0].max(initial=0.0))
    allowed = angles <= np.broadcast_to(np.asarray(budget, dtype=np.float64), (count,))[:, None]
    allowed[:, 0] |= ~allowed.any(axis=1)
    choice = np.argmin(np.where(allowed, np.abs(norms - 1.0), np.inf), axis=1)
    return options[np.arange(count), choice]


def _angles(unit: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions, ``4 asin(|p - s q| / 2)`` (``s`` the sign of ``p·q``): exact near 0."""
    sign = np.where(np.sum(unit * exact, axis=-1) < 0, -1.0, 1.0)
    chord = np.sqrt(np.sum((unit - sign[..., None] * exact) ** 2, axis=-1))
    return 4.0 * np.arcsin(np.minimum(0.5 * chord, 1.0))


def quantize_rotations(quats, quantize: str, budget=None) -> np.ndarray:
    """Round unit quaternions to normalized integers, as near unit length as the angle allows.

    Parameters
    ----------
    quats : array_like, shape (n, 4)
        Unit quaternions (any component order: each component is rounded alike).
    quantize : {"int16", "int8"}
    budget : float or {"key", "track"}, optional
        Largest angle (radians) of a key to its rounding (:func:`unit_rounding`). Default: ``2 asin(1 /
        scale)``, the bound plain rounding keeps (each component within ``1 / (2 scale)``, the 4-vector
        within ``1 / scale``), the same for every key: the integers of a key depend on that key alone.

    Returns
    -------
    ndarray, shape (n, 4), float64 holding integers
        For each key, among the 16 roundings (floor or ceil per component) within ``budget``, the one
        whose decoded length is nearest 1 (:func:`unit_rounding`): a viewer that does not normalise
        (three.js) sees a rotation, the Khronos validator's unit-length check passes (it rejects
        rotations more than 0.00769 off unit length, which plain int8 rounding can exceed).

    Examples
    --------
    >>> quantize_rotations([[1.0, 0.0, 0.0, 0.0]], "int8")
    array([[127.,   0.,   0.,   0.]])
    """
    scale = QUANTIZE_SCALES[quantize]
    quats = np.asarray(quats, dtype=np.float64).reshape(-1, 4)
    scaled = np.clip(quats, -1.0, 1.0) * scale
    budget = 2.0 * np.arcsin(1.0 / scale) if budget is None else budget
    ints = unit_rounding(scaled, lambda c: np.maximum(np.clip(c, -scale, scale) / scale, -1.0), quats, budget)
    return np.clip(ints, -scale, scale)


def decoded_rotations(quats, quantize: str) -> np.ndarray:
    """The quaternions a viewer decodes from ``quats`` stored as normalized ``quantize`` integers.

    ``max(c / 32767, -1)`` (int16) or ``max(c / 127, -1)`` (int8) of
    :func:`quantize_rotations`; not normalised (a viewer normalises).
    """
    return np.maximum(quantize_rotations(quats, quantize) / QUANTIZE_SCALES[quantize], -1.0)
