"""Test-only helpers shared by the quaternion test files: scipy's (x, y, z, w) order and q ≡ -q comparison."""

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
