"""What a viewer decodes from the output: float32, quantised rotations and clamped tangents."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..quantize import QUANTIZE_SCALES, decoded_rotations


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

