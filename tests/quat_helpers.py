"""Test-only helpers shared by the quaternion test files: scipy's (x, y, z, w) order, q ≡ -q comparison, and
the Hamilton product and relative angle written out by hand (independent of quatanim)."""

from __future__ import annotations

import numpy as np


def to_scipy(q):
    """``(w, x, y, z)`` -> scipy's ``(x, y, z, w)``."""
    return np.roll(np.asarray(q, dtype=float), -1, axis=-1)


def from_scipy(q):
    """scipy's ``(x, y, z, w)`` -> ``(w, x, y, z)``."""
    return np.roll(np.asarray(q, dtype=float), 1, axis=-1)


def rotation_error(p, q) -> float:
    """max over elements of min(|p - q|, |p + q|): zero iff the same rotations (unit inputs)."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    return float(np.max(np.minimum(np.max(np.abs(p - q), axis=-1), np.max(np.abs(p + q), axis=-1))))


def hamilton(p, q):
    """``p q`` for (..., 4) arrays, (w, x, y, z), written out from i² = j² = k² = ijk = -1."""
    w1, x1, y1, z1 = np.moveaxis(np.asarray(p, dtype=float), -1, 0)
    w2, x2, y2, z2 = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=-1)


def relative_angle_deg(p, q):
    """Rotation angle of ``p* q`` in degrees: ``2 atan2(|vector part|, |scalar part|)`` (q ≡ -q)."""
    p = np.asarray(p, dtype=float) / np.linalg.norm(p, axis=-1, keepdims=True)
    q = np.asarray(q, dtype=float) / np.linalg.norm(q, axis=-1, keepdims=True)
    r = hamilton(p * np.array([1, -1, -1, -1]), q)
    return np.degrees(2 * np.arctan2(np.linalg.norm(r[..., 1:], axis=-1), np.abs(r[..., 0])))
