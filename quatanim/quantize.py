"""Normalized-integer storage of rotations, shared by the glTF writer and keyframe reduction.

glTF 2.0 allows rotation sampler outputs as normalized BYTE or SHORT, decoded
as ``max(c / 127, -1)`` or ``max(c / 32767, -1)``. A viewer then normalises the
decoded quaternion. :func:`quantize_rotations` picks, per key, the integer
vector nearest to the quaternion among those whose decoded length stays within
:data:`QUANTIZED_UNIT_TOLERANCE` of 1 (the Khronos validator rejects rotations
more than 0.00769 off unit length, which plain int8 rounding can exceed);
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


def quantize_rotations(quats, quantize: str) -> np.ndarray:
    """Round unit quaternions to normalized integers, staying near unit length.

    Parameters
    ----------
    quats : array_like, shape (n, 4)
        Unit quaternions (any component order: each component is rounded alike).
    quantize : {"int16", "int8"}

    Returns
    -------
    ndarray, shape (n, 4), float64 holding integers
        For each key the integer vector ``c`` nearest to ``scale * q`` among the
        16 roundings (floor or ceil per component) whose decoded length is
        within :data:`QUANTIZED_UNIT_TOLERANCE` of 1 (plain rounding when none is).

    Examples
    --------
    >>> quantize_rotations([[1.0, 0.0, 0.0, 0.0]], "int8")
    array([[127.,   0.,   0.,   0.]])
    """
    scale = QUANTIZE_SCALES[quantize]
    quats = np.asarray(quats, dtype=np.float64).reshape(-1, 4)
    scaled = np.clip(quats, -1.0, 1.0) * scale
    corners = (np.arange(16)[:, None] >> np.arange(4)[None, :]) & 1  # (16, 4) floor/ceil choices
    candidates = np.clip(np.floor(scaled)[:, None, :] + corners[None], -scale, scale)  # (n, 16, 4)
    decoded = candidates / scale
    error = np.sum((decoded - quats[:, None, :]) ** 2, axis=-1)
    off_unit = np.abs(np.sqrt(np.sum(decoded**2, axis=-1)) - 1.0) > QUANTIZED_UNIT_TOLERANCE
    choice = np.argmin(np.where(off_unit, np.inf, error), axis=1)
    chosen = candidates[np.arange(quats.shape[0]), choice]
    return np.where(np.all(off_unit, axis=1)[:, None], np.round(scaled), chosen)


def decoded_rotations(quats, quantize: str) -> np.ndarray:
    """The quaternions a viewer decodes from ``quats`` stored as normalized ``quantize`` integers.

    ``max(c / 32767, -1)`` (int16) or ``max(c / 127, -1)`` (int8) of
    :func:`quantize_rotations`; not normalised (a viewer normalises).
    """
    return np.maximum(quantize_rotations(quats, quantize) / QUANTIZE_SCALES[quantize], -1.0)
