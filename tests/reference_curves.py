"""Independent curve players for tests: the glTF specification's formulas and the manual's squad rule (docs/math.md).

Test-only, and sharing no code with quatanim (neither ``quatanim.curves`` nor
``quatanim.reduce``): plain NumPy, scalar-first quaternions ``(w, x, y, z)``,
written from the documents rather than from the implementation.

* glTF 2.0, Appendix C (animation sampler interpolation): STEP holds ``v_k``;
  LINEAR vectors ``(1 - t) v_k + t v_{k+1}``; LINEAR rotations
  ``a = arccos(|v_k·v_{k+1}|)``, ``s = sign(v_k·v_{k+1})``,
  ``sin(a(1 - t))/sin(a) v_k + s sin(a t)/sin(a) v_{k+1}``; CUBICSPLINE
  ``(2t³ - 3t² + 1) v_k + t_d (t³ - 2t² + t) b_k + (-2t³ + 3t²) v_{k+1} + t_d (t³ - t²) a_{k+1}``,
  normalised for rotations; ``t = (t_c - t_k)/t_d``, clamped outside the keys.
* The manual's squad (docs/math.md) (``quatanim resample --method squad``): keys unflipped (each
  key's sign makes its dot product with the previous one non-negative);
  ``L_j = log(a_j⁻¹ a_{j+1})``, ``h_j = t_{j+1} - t_j``, inner control points
  ``s_i = a_i exp((h_i L_{i-1} - h_{i-1} L_i) / (2 (h_{i-1} + h_i)))`` (``s = a`` at open
  ends); segment ``j`` is ``slerp(2u(1-u), slerp(u, a_j, a_{j+1}), slerp(u, s_j, s_{j+1}))``
  with slerps along the great arc between the given 4-vectors (no sign flipped).
  Vectors: the C1 cubic Hermite with ``m_i = (v_{i+1} - v_{i-1})/(t_{i+1} - t_{i-1})``,
  one-sided at the ends.
"""

from __future__ import annotations

import numpy as np


def qmul(p, q):
    """Hamilton product of ``(..., 4)`` arrays."""
    w1, x1, y1, z1 = np.moveaxis(p, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(q, -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=-1)


def qconj(q):
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qlog(q):
    """Vector part of log of unit quaternions: ``atan2(|v|, w) v / |v|``."""
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = np.arctan2(s, q[..., :1])
    return np.where(s > 0, v * angle / np.where(s > 0, s, 1.0), 0.0)


def qexp(v):
    """exp of pure quaternions ``(0, v)``: ``(cos|v|, sin|v| v/|v|)``."""
    a = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.concatenate([np.cos(a), np.where(a > 0, np.sin(a) * v / np.where(a > 0, a, 1.0), 0.0)], axis=-1)


def _unit(q):
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def great_arc(t, a, b):
    """``sin((1-t)Ω)/sin Ω a + sin(tΩ)/sin Ω b``, ``Ω = arccos(a·b)`` (no sign flipped; lerp when tiny)."""
    d = np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)
    omega = np.arccos(d)[..., None]
    t = np.asarray(t)[..., None]
    small = omega < 1e-9
    sine = np.where(small, 1.0, np.sin(omega))
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * omega) / sine)
    wb = np.where(small, t, np.sin(t * omega) / sine)
    return _unit(wa * a + wb * b)


def _interval(times, t):
    times = np.asarray(times, dtype=np.float64)
    t = np.clip(np.asarray(t, dtype=np.float64), times[0], times[-1])
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, max(times.size - 2, 0))
    td = times[np.minimum(k + 1, times.size - 1)] - times[k]
    u = np.where(td > 0, (t - times[k]) / np.where(td > 0, td, 1.0), 0.0)
    return k, u, td


def gltf_step(times, values, t):
    times, values = np.asarray(times), np.asarray(values, dtype=np.float64)
    k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 1)
    return values[k]


def gltf_linear(times, values, t, rotation):
    """glTF LINEAR: straight lines, or the specification's slerp for rotations."""
    values = np.asarray(values, dtype=np.float64)
    if values.shape[0] == 1:
        return np.repeat(_unit(values) if rotation else values, np.size(t), axis=0)
    k, u, _ = _interval(times, t)
    a, b = values[k], values[k + 1]
    if not rotation:
        return (1.0 - u)[:, None] * a + u[:, None] * b
    a, b = _unit(a), _unit(b)
    s = np.where(np.sum(a * b, axis=1) < 0, -1.0, 1.0)[:, None]
    return great_arc(u, a, s * b)


def gltf_cubicspline(times, values, in_tangents, out_tangents, t, rotation):
    values = np.asarray(values, dtype=np.float64)
    if values.shape[0] == 1:
        out = np.repeat(values, np.size(t), axis=0)
    else:
        k, s, td = _interval(times, t)
        s2, s3 = s * s, s * s * s
        out = ((2 * s3 - 3 * s2 + 1)[:, None] * values[k]
               + (td * (s3 - 2 * s2 + s))[:, None] * np.asarray(out_tangents)[k]
               + (-2 * s3 + 3 * s2)[:, None] * values[k + 1]
               + (td * (s3 - s2))[:, None] * np.asarray(in_tangents)[k + 1])
    return _unit(out) if rotation else out


def unflip(quats):
    q = _unit(np.asarray(quats, dtype=np.float64)).copy()
    for i in range(1, q.shape[0]):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q


def squad_controls(times, keys):
    """``s_i`` of the manual's rule (docs/math.md) for unflipped unit keys (open ends ``s = a``)."""
    n = keys.shape[0]
    s = keys.copy()
    h = np.diff(times)
    logs = qlog(qmul(qconj(keys[:-1]), keys[1:]))          # L_j, j = 0 … n-2
    for i in range(1, n - 1):
        tangent = (h[i] * logs[i - 1] - h[i - 1] * logs[i]) / (2 * (h[i - 1] + h[i]))
        s[i] = qmul(keys[i], qexp(tangent))
    return s


def squad(times, quats, t):
    """The manual's squad through rotation keys, clamped outside them."""
    times = np.asarray(times, dtype=np.float64)
    keys = unflip(quats)
    if keys.shape[0] == 1:
        return np.repeat(keys, np.size(t), axis=0)
    s = squad_controls(times, keys)
    k, u, _ = _interval(times, t)
    outer = great_arc(u, keys[k], keys[k + 1])
    inner = great_arc(u, s[k], s[k + 1])
    return great_arc(2 * u * (1 - u), outer, inner)


def c1_cubic(times, values, t):
    """The manual's C1 cubic through vector keys (squad's counterpart for translation and scale)."""
    times, values = np.asarray(times, dtype=np.float64), np.asarray(values, dtype=np.float64)
    n = times.size
    if n == 1:
        return np.repeat(values, np.size(t), axis=0)
    after = np.minimum(np.arange(n) + 1, n - 1)
    before = np.maximum(np.arange(n) - 1, 0)
    m = (values[after] - values[before]) / (times[after] - times[before])[:, None]
    return gltf_cubicspline(times, values, m, m, t, rotation=False)


def play(track, t, squad_playback=False):
    """A quatanim Track as a viewer plays it (``squad_playback``: keys meant for squad / the C1 cubic)."""
    rotation = track.path == "rotation"
    if track.interpolation == "STEP":
        out = gltf_step(track.times, track.values, t)
        return _unit(out) if rotation else out
    if track.interpolation == "CUBICSPLINE":
        return gltf_cubicspline(track.times, track.values, track.in_tangents, track.out_tangents, t, rotation)
    if squad_playback:
        return squad(track.times, track.values, t) if rotation else c1_cubic(track.times, track.values, t)
    return gltf_linear(track.times, track.values, t, rotation)


def rotation_angle(p, q):
    """Geodesic angle between rotations (rows), q ≡ -q: ``2 atan2(|vec(p* q)|, |w(p* q)|)``."""
    r = qmul(qconj(_unit(p)), _unit(q))
    return 2 * np.arctan2(np.linalg.norm(r[:, 1:], axis=1), np.abs(r[:, 0]))
