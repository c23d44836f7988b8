"""The curve classes: :class:`Slerp`, :class:`Squad`, :class:`Step`, :class:`Linear`, :class:`Cubic`, :class:`CubicSpline`."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..track import check_finite
from .batch import Batch
from .keys import _as_keys, _as_query, _warn_long_arcs
from .rotations import slerp_batch, squad_batch
from .vectors import cubic_batch, hermite_batch, linear_batch, step_batch


class _Curve:
    """Shared behaviour: keys shared by ``tracks`` tracks, sampled through a :class:`Batch`."""

    _quaternions = False
    _normalize_keys = True

    def __init__(self, times, values, where=None):
        # stacklevel: _as_keys <- this <- the subclass's __init__ <- the caller
        name = "quats" if self._quaternions and self._normalize_keys else "values"
        self.times, values, self._value_shape = _as_keys(times, values, self._quaternions, where, name,
                                                         normalize=self._normalize_keys, stacklevel=4)
        n, tracks, width = values.shape
        # Flat keys, track i owning keys i*n:(i+1)*n, component-major (width, tracks * n).
        self._flat_times = np.tile(self.times, tracks)
        self._flat_values = self._flat(values)
        self._offsets = np.arange(tracks + 1) * n
        self._batch = None

    @staticmethod
    def _flat(values: np.ndarray) -> np.ndarray:
        """``(n, tracks, k)`` -> component-major flat ``(k, tracks * n)``."""
        n, tracks, width = values.shape
        return np.ascontiguousarray(values.transpose(2, 1, 0)).reshape(width, tracks * n)

    def _unflat(self, flat: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`_flat`, reshaped to ``(n,) + value shape``."""
        n, tracks = self.times.size, self._offsets.size - 1
        return flat.reshape(-1, tracks, n).transpose(2, 1, 0).reshape((n,) + self._value_shape)

    def _finish(self, batch: Batch) -> None:
        self._batch = batch

    def _track_label(self, track: int) -> str:
        return f"track {track}: " if self._offsets.size > 2 else ""

    @property
    def values(self) -> np.ndarray:
        """The key values as used (normalised, unflipped for rotation curves), shape ``(n,) + value shape``."""
        return self._unflat(self._key_values())

    def _key_values(self) -> np.ndarray:
        return self._flat_values

    def __call__(self, times) -> np.ndarray:
        """Values at ``times`` (scalar or ``(m,)``): shape ``(m,) + value_shape`` or ``value_shape``."""
        query, scalar = _as_query(times)
        out = self._batch.sample(query)
        out = out.reshape((query.size,) + self._value_shape)
        return out[0] if scalar else out

    def __repr__(self) -> str:
        return (f"{type(self).__name__}({self.times.size} keys over [{self.times[0]:g}, {self.times[-1]:g}] s, "
                f"value shape {self._value_shape})")


class Slerp(_Curve):
    """Spherical linear interpolation of rotation keys.

    Parameters
    ----------
    times : array_like, shape (n,)
        Strictly increasing, finite key times (seconds), ``n >= 1``.
    quats : array_like, shape (n, 4) or (n, tracks, 4)
        Unit quaternions ``(w, x, y, z)`` (normalised here, with a
        :class:`~quatanim.errors.RenormalizedWarning` when far from unit).
    where : str, optional
        Prefix for error messages (e.g. a file name).

    Notes
    -----
    The keys are first unflipped (each key's sign chosen so that its dot
    product with the previous key is non-negative), so every segment takes
    the short way. On ``[t_j, t_{j+1}]`` with ``u = (t - t_j)/(t_{j+1} - t_j)``:
    ``slerp(u) = a_j (a_j⁻¹ a_{j+1})^u = a_j cos(uθ_j) + e_j sin(uθ_j)``, with
    ``θ_j`` the angle between the 4-vectors and ``e_j`` the unit direction of
    ``a_{j+1} - (a_j·a_{j+1}) a_j``: constant angular speed ``2θ_j/h_j`` in the
    segment, exactly ``a_j`` at ``t_j``. ``θ_j`` and ``e_j`` are computed once
    per key.

    Small angles: no series or normalised-lerp fallback is needed, because
    nothing divides by the angle. ``e_j = r/|r|`` (``r`` the part of
    ``a_{j+1}`` orthogonal to ``a_j``, ``|r| = sin θ_j``) has an error of about
    one ulp divided by ``|r|``, and it enters multiplied by
    ``sin(uθ_j) <= |r|``, so samples stay within a few ulps for keys down to
    identical; only ``|r| = 0`` exactly (below :data:`TINY`) has no direction,
    and the segment is then constant, its exact limit.

    Keys 180° apart (``a·b = 0`` after unflipping, to within :data:`LONG_ARC`)
    have no shorter way: the arc is the one their stored signs give
    (deterministic), and a :class:`~quatanim.errors.LongArcWarning` says so.

    Examples
    --------
    >>> curve = Slerp([0.0, 2.0], [[1, 0, 0, 0], [0, 1, 0, 0]])  # 180° about x
    >>> curve([0.0, 1.0, 5.0]).round(4)
    array([[1.    , 0.    , 0.    , 0.    ],
           [0.7071, 0.7071, 0.    , 0.    ],
           [0.    , 1.    , 0.    , 0.    ]])
    """

    _quaternions = True

    def __init__(self, times, quats, where=None):
        super().__init__(times, quats, where)
        self._finish(slerp_batch(self._flat_times, self._flat_values, self._offsets))
        _warn_long_arcs(self._batch, where, self._track_label)

    def _key_values(self):
        return self._batch.table[2:6, :]


class Squad(_Curve):
    """Spherical quadrangle interpolation (Shoemake's squad) of rotation keys, C1 in time.

    Parameters
    ----------
    times : array_like, shape (n,)
        Strictly increasing, finite key times (seconds), ``n >= 1``.
    quats : array_like, shape (n, 4) or (n, tracks, 4)
        Unit quaternions ``(w, x, y, z)``.
    loop : bool
        The keys are a cycle whose last key repeats the first rotation: the
        neighbours of the first and last key are taken from the other end.
    where : str, optional
        Prefix for error messages.

    Notes
    -----
    Keys are unflipped first (see :class:`Slerp`). Segment ``j`` is
    ``squad(u, a_j, s_j, s_{j+1}, a_{j+1})`` with
    ``squad(u, a, p, q, b) = slerp(2u(1-u), slerp(u, a, b), slerp(u, p, q))``
    (see :func:`squad`) and ``u = (t - t_j)/h_j``, ``h_j = t_{j+1} - t_j``.

    **Control points.** With ``L_j = log(a_j⁻¹ a_{j+1})`` (body frame, a 3-vector)
    the inner control point of key ``i`` is ``s_i = a_i exp(T_i)`` with

    ``T_i = (h_i L_{i-1} - h_{i-1} L_i) / (2 (h_{i-1} + h_i))``.

    Derivation: in the tangent space at ``a_i`` write ``D⁺ = log(a_i⁻¹ a_{i+1}) = L_i``,
    ``D⁻ = log(a_i⁻¹ a_{i-1}) = -L_{i-1}`` and ``T = log(a_i⁻¹ s_i)``. Differentiating
    squad at its ends gives the body angular velocity (in log units, half
    the angular velocity vector) per unit of ``u``: ``D⁺ + 2T`` leaving ``a_i``
    (segment ``i``) and ``-D⁻ - 2T`` arriving at ``a_i`` (segment ``i-1``).
    Per second these are ``(D⁺ + 2T)/h_i`` and ``(-D⁻ - 2T)/h_{i-1}``; equating
    them gives ``T = -(h_{i-1} D⁺ + h_i D⁻) / (2 (h_{i-1} + h_i))``, the formula
    above. The velocity at key ``i`` is then ``(D⁺ - D⁻)/(h_{i-1} + h_i)``: the
    chord from ``a_{i-1}`` to ``a_{i+1}`` over the time between them (a
    Catmull-Rom tangent), for every spacing. For evenly spaced keys
    ``T_i = -(log(a_i⁻¹ a_{i+1}) + log(a_i⁻¹ a_{i-1}))/4``, the classic
    (correctly framed) Shoemake control point.

    Open ends use ``s_0 = a_0`` and ``s_{n-1} = a_{n-1}`` (the curve leaves the
    first key and reaches the last along the slerp chord's direction).
    ``loop=True`` with ``n >= 3`` uses ``a_{n-2}`` (interval ``h_{n-2}``) as the
    key before ``a_0`` and ``a_1`` (interval ``h_0``) as the key after
    ``a_{n-1}``, so both ends get the same tangent and the angular velocity is
    continuous across the wrap when ``a_{n-1}`` is the rotation ``a_0``.

    **Signs.** ``s_i`` is built from ``a_i`` (``|T_i| <= π/4``), so it shares
    ``a_i``'s hemisphere, and no slerp inside squad flips a sign: the curve
    follows the unflipped keys' direction of travel even when keys are far
    apart (steps up to about 170°, where ``s_j·s_{j+1}`` can be negative),
    instead of swinging the long way round.

    Examples
    --------
    >>> times = [0.0, 1.0, 3.0]
    >>> keys = [[1, 0, 0, 0], [0.92388, 0.38268, 0, 0], [0.70711, 0.70711, 0, 0]]
    >>> Squad(times, keys)(1.0).round(5)  # passes through its keys
    array([0.92388, 0.38268, 0.     , 0.     ])
    """

    _quaternions = True

    def __init__(self, times, quats, loop=False, where=None):
        super().__init__(times, quats, where)
        self.loop = bool(loop)
        self._finish(squad_batch(self._flat_times, self._flat_values, self._offsets, loop=self.loop))
        _warn_long_arcs(self._batch, where, self._track_label)

    def _key_values(self):
        return self._batch.table[4:8, :]

    @property
    def controls(self) -> np.ndarray:
        """The inner control points ``s_i``, shape ``(n, 4)`` or ``(n, tracks, 4)``."""
        return self._unflat(self._batch.controls)


class Step(_Curve):
    """Hold the previous key: ``v(t) = v_j`` for ``t_j <= t < t_{j+1}`` (glTF ``STEP``).

    Parameters
    ----------
    times : array_like, shape (n,)
    values : array_like, shape (n,), (n, k) or (n, tracks, k)
        Any values (rotations are held as given).

    Examples
    --------
    >>> Step([0.0, 1.0], [[0.0], [5.0]])([0.5, 1.0])
    array([[0.],
           [5.]])
    """

    def __init__(self, times, values, where=None):
        super().__init__(times, values, where)
        self._finish(step_batch(self._flat_times, self._flat_values, self._offsets))


class Linear(_Curve):
    """Straight lines between vector keys: ``v_j + (t - t_j)(v_{j+1} - v_j)/h_j`` (glTF ``LINEAR``).

    Parameters
    ----------
    times : array_like, shape (n,)
    values : array_like, shape (n,), (n, k) or (n, tracks, k)

    Examples
    --------
    >>> Linear([0.0, 2.0], [[0.0, 0.0], [2.0, 4.0]])(0.5)
    array([0.5, 1. ])
    """

    def __init__(self, times, values, where=None):
        super().__init__(times, values, where)
        self._finish(linear_batch(self._flat_times, self._flat_values, self._offsets))


class Cubic(_Curve):
    """C1 cubic Hermite through vector keys: the vector counterpart of :class:`Squad`.

    Parameters
    ----------
    times : array_like, shape (n,)
    values : array_like, shape (n,), (n, k) or (n, tracks, k)
    loop : bool
        The keys are a cycle whose last key repeats the first value.

    Notes
    -----
    Tangent rule (per second), the same as squad's angular velocity:
    interior keys ``m_i = (v_{i+1} - v_{i-1}) / (t_{i+1} - t_{i-1})`` (the chord
    over the time between the neighbours, which scales correctly for uneven
    spacing); open ends ``m_0 = (v_1 - v_0)/h_0`` and
    ``m_{n-1} = (v_{n-1} - v_{n-2})/h_{n-2}``; ``loop=True`` (``n >= 3``) gives
    both ends ``(v_1 - v_{n-2}) / (h_0 + h_{n-2})``. Each segment is the Hermite
    cubic of :class:`CubicSpline` with these tangents, so the curve and its
    time derivative are continuous at every key. In one dimension squad is
    exactly this cubic.

    Examples
    --------
    >>> Cubic([0.0, 1.0, 2.0], [[0.0], [1.0], [2.0]])(0.5)  # a straight line stays one
    array([0.5])
    """

    def __init__(self, times, values, loop=False, where=None):
        super().__init__(times, values, where)
        self.loop = bool(loop)
        self._finish(cubic_batch(self._flat_times, self._flat_values, self._offsets, loop=self.loop))


class CubicSpline(_Curve):
    """glTF's ``CUBICSPLINE``: a cubic Hermite with explicit in- and out-tangents.

    Parameters
    ----------
    times : array_like, shape (n,)
    values : array_like, shape (n,), (n, k) or (n, tracks, k)
        Key values ``v_k``.
    in_tangents, out_tangents : array_like, same shape as ``values``
        glTF's ``a_k`` and ``b_k`` (per second).
    normalize : bool
        Divide every sampled value by its norm, as the glTF specification
        requires for rotations (quaternion keys are then validated as such).

    Notes
    -----
    On ``[t_k, t_{k+1}]`` with ``t_d = t_{k+1} - t_k`` and ``t = (t_now - t_k)/t_d``:
    ``p(t) = (2t³-3t²+1) v_k + t_d (t³-2t²+t) b_k + (-2t³+3t²) v_{k+1} + t_d (t³-t²) a_{k+1}``.
    Clamped outside the keys (to ``v_0`` and ``v_{n-1}``). Quaternion keys keep
    the signs they were given: the tangents refer to them.

    Examples
    --------
    >>> zero = [[0.0], [0.0]]
    >>> CubicSpline([0.0, 1.0], [[0.0], [1.0]], zero, zero)(0.5)  # smoothstep
    array([0.5])
    """

    def __init__(self, times, values, in_tangents, out_tangents, normalize=False, where=None):
        # Rotations are validated as quaternions but used as given: the tangents refer to them.
        self._quaternions = bool(normalize)
        self._normalize_keys = False
        super().__init__(times, values, where)
        n, shape = self.times.size, self._value_shape
        tangents = []
        for name, array in (("in_tangents", in_tangents), ("out_tangents", out_tangents)):
            try:
                array = np.asarray(array, dtype=np.float64)
            except (TypeError, ValueError) as error:
                raise InputError(f"expected `{name}` to be numeric, got {error}", where) from None
            if array.shape != (n,) + shape:
                raise InputError(f"expected `{name}` to have the shape of `values` {(n,) + shape}, got {array.shape}",
                                 where)
            check_finite(array, name, where=where)
            tangents.append(self._flat(array.reshape(n, self._offsets.size - 1, -1)))
        self.normalize = bool(normalize)
        self._finish(hermite_batch(self._flat_times, self._flat_values, tangents[1], tangents[0], self._offsets,
                                   normalize=self.normalize))
