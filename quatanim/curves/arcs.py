"""Great-arc arithmetic shared by the rotation kernels, and element-wise :func:`slerp` and :func:`squad`."""

from __future__ import annotations

import numpy as np

#: Guard for divisions by ``sin`` of an arc (or ``|x - y| |x + y|``). The
#: kernels never divide by an angle: a segment's arc direction is
#: ``r / |r|`` with ``r`` the part of the end key orthogonal to the start key,
#: which stays accurate to a few ulps of the *result* as ``|r|`` goes to zero
#: (the error of the direction is multiplied by ``sin`` of a smaller angle).
#: Only an exactly zero ``|r|`` (identical keys) has no direction; there the
#: direction is zero and the segment is constant, the exact limit.
#: Below this value a divisor is replaced by it, which changes nothing
#: representable.
TINY = 1e-300


def _arc(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit direction ``e`` and angle ``θ`` of the great arc from ``a`` to ``b``.

    ``a`` and ``b`` are unit 4-vectors with the component axis FIRST, shape
    ``(4, ...)``. With ``d = a·b`` and ``r = b - d a`` (the part of ``b``
    orthogonal to ``a``): ``θ = atan2(|r|, d)`` in ``[0, π]`` and
    ``e = r / |r|``, so that ``a cos(φ) + e sin(φ)`` runs from ``a`` (φ = 0)
    to ``b`` (φ = θ). No sign is flipped: this is the geodesic on the
    3-sphere between the given 4-vectors. For ``|r| = 0`` the direction is
    zero (the arc is a point).
    """
    d = np.einsum("i...,i...->...", a, b)
    r = b - d * a
    sine = np.sqrt(np.einsum("i...,i...->...", r, r))
    theta = np.arctan2(sine, d)
    e = r / np.maximum(sine, TINY)
    return e, theta


def _cos_sin_double(phi: np.ndarray, overwrite: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(cos 2φ, sin 2φ)`` from one ``tan``: with ``τ = tan φ``, ``v = 2/(1+τ²)``,
    ``cos 2φ = v - 1`` and ``sin 2φ = τ v``. Exact at ``φ = 0`` (gives 1, 0).
    ``overwrite=True`` returns the sines in ``phi``'s memory."""
    tau = np.tan(phi, out=phi if overwrite else None)
    v = np.multiply(tau, tau)
    v += 1.0
    np.divide(2.0, v, out=v)
    tau *= v
    v -= 1.0
    return v, tau


def _body_axis(a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Vector part ``(3, ...)`` of ``a* e`` for ``e`` orthogonal to ``a`` (both ``(4, ...)``).

    For the arc ``a cos φ + e sin φ = a exp(φ (0, n))`` this is the body-frame
    axis ``n`` (``e = a (0, n)``): ``a_w e_v - e_w a_v - a_v × e_v``.
    """
    aw, ax, ay, az = a
    ew, ex, ey, ez = e
    return np.stack((
        aw * ex - ew * ax - (ay * ez - az * ey),
        aw * ey - ew * ay - (az * ex - ax * ez),
        aw * ez - ew * az - (ax * ey - ay * ex),
    ))


# ---------------------------------------------------------------------------
# Element-wise slerp and squad


def slerp(t, a, b) -> np.ndarray:
    """Spherical linear interpolation ``slerp(t, a, b) = a (a⁻¹ b)^t``, element-wise.

    Parameters
    ----------
    t : array_like, shape (...)
        Interpolation parameter in ``[0, 1]``; 0 gives ``a``, 1 gives ``b``.
    a, b : array_like, shape (..., 4)
        Unit quaternions (broadcast against ``t``).

    Returns
    -------
    ndarray, shape (...,  4)
        ``a cos(tθ) + e sin(tθ)`` with ``θ`` the angle between the 4-vectors
        and ``e`` the unit direction of ``b - (a·b) a``.

    Notes
    -----
    This is the geodesic on the 3-sphere between the given 4-vectors: no sign
    is flipped, so ``a·b < 0`` goes the long way as a rotation (what
    :func:`squad` needs; :class:`Slerp` unflips its keys first). Accurate for
    ``a ≈ b`` (no division by the angle); ``a = ±b`` exactly antipodal has no
    defined arc.
    """
    t = np.asarray(t, dtype=np.float64)
    a = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    b = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    e, theta = _arc(a, b)
    c, s = _cos_sin_double(0.5 * t * theta)
    return np.moveaxis(a * c + e * s, 0, -1)


def squad(t, a, p, q, b) -> np.ndarray:
    """Shoemake's ``squad(t, a, p, q, b) = slerp(2t(1-t), slerp(t, a, b), slerp(t, p, q))``.

    Parameters
    ----------
    t : array_like, shape (...)
    a, p, q, b : array_like, shape (..., 4)
        Segment start ``a``, inner control points ``p`` and ``q``, end ``b``
        (unit quaternions with consistent signs; no sign is flipped).

    Returns
    -------
    ndarray, shape (..., 4)

    Notes
    -----
    Evaluated with the same arithmetic as :class:`Squad`'s kernel: the outer
    slerp between ``x = slerp(t, a, b)`` and ``y = slerp(t, p, q)`` uses the
    chord ``δ = y - x`` (``ρ = |δ| = 2 sin(θ/2)``, ``σ = |x + y| = sqrt(4 - ρ²)``):
    ``slerp(w, x, y) = x (cos wθ + sin wθ · ρ/σ) + δ · 2 sin wθ / (ρσ)``, with
    ``θ/2 = atan(ρ/σ)`` and ``ρ/σ = sqrt(ρ²/(4 - ρ²))``, accurate for ``x ≈ y``.
    """
    t = np.asarray(t, dtype=np.float64)
    a, p, q, b = (np.moveaxis(np.asarray(v, dtype=np.float64), -1, 0) for v in (a, p, q, b))
    e1, theta1 = _arc(a, b)
    e2, theta2 = _arc(p, q)
    half = 0.5 * t
    c1, s1 = _cos_sin_double(half * theta1)
    c2, s2 = _cos_sin_double(half * theta2)
    x = a * c1 + e1 * s1
    delta = p * c2 + e2 * s2 - x
    return np.moveaxis(_outer_slerp(x, delta, 2.0 * t * (1.0 - t)), 0, -1)


def _outer_slerp(x: np.ndarray, delta: np.ndarray, w: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``slerp(w, x, x + δ)`` for unit ``x`` and ``x + δ``, component axis first (see :func:`squad`).

    With the ratio ``q = ρ/σ = tan(θ/2)`` (from ``q² = ρ²/(4 - ρ²)``, one ``sqrt``):
    ``θ/2 = atan(q)``, ``ρ/σ = q`` and ``2/(ρσ) = 2q/ρ²``, so
    ``slerp = x (cos wθ + q sin wθ) + δ · 2 q sin wθ / ρ²``. ``δ = 0`` gives ``x``
    exactly (``q = 0``, and ``0 / TINY = 0``). Overwrites ``x`` and ``delta``."""
    rho2 = np.einsum("i...,i...->...", delta, delta)
    ratio = np.subtract(4.0, rho2)                # σ² = 4 - ρ²
    np.maximum(ratio, TINY, out=ratio)
    np.divide(rho2, ratio, out=ratio)
    np.sqrt(ratio, out=ratio)                     # q = ρ/σ = tan(θ/2)
    phi = np.arctan(ratio)
    phi *= w                                      # wθ/2
    c, s = _cos_sin_double(phi, overwrite=True)
    s *= ratio                                    # q sin wθ
    c += s                                        # cos wθ + q sin wθ
    np.maximum(rho2, TINY, out=rho2)
    s /= rho2
    s *= 2.0                                      # 2 q sin wθ / ρ²
    x *= c
    delta *= s
    return np.add(x, delta, out=out)

