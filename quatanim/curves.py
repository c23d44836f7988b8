"""Keyframe curves: built from key times and values, called on times.

Every curve is built from key ``times`` of shape ``(n,)`` and key values of
shape ``(n, k)``, or ``(n, tracks, k)`` for many tracks that share their key
times, and called on times of shape ``(m,)`` to give ``(m, k)`` (``(m, tracks,
k)``); a scalar time gives one value of shape ``(k,)`` (``(tracks, k)``).
Times before the first key or after the last clamp to that key, as glTF does;
a single key is a constant curve.

================  ==========================================================
:class:`Slerp`    rotations, constant angular speed between keys (C0)
:class:`Squad`    rotations, Shoemake's squad with time-scaled tangents (C1)
:class:`Step`     anything, holds the previous key
:class:`Linear`   vectors, straight lines between keys (C0)
:class:`Cubic`    vectors, the C1 Hermite counterpart of :class:`Squad`
:class:`CubicSpline`  glTF's ``CUBICSPLINE`` Hermite with explicit tangents
================  ==========================================================

Quaternions are ``(w, x, y, z)``. Rotation keys are validated with
:func:`quatanim.quat.as_quats` and normalised (with a
:class:`~quatanim.errors.RenormalizedWarning` when a norm is more than
:data:`UNIT_TOLERANCE` from 1).

How it is fast
--------------
Everything a segment needs (its start time, angular rate, arc direction,
squad control points, polynomial coefficients) is computed once per key when
the curve is built, in a table with one column per key (the segment starting
there; a track's last key holds a constant segment, and kernels clamp the
segment parameter at 0 so the first segment also serves earlier times). The
table is built in groups of whole tracks (:data:`BLOCK_KEYS` keys) so that the
intermediates stay in cache. Sampling sorted times needs one search of the key
times into the frame times (arithmetic on a uniform grid, checked exactly);
each sample's segment then comes from per-segment frame counts: with many
samples per segment the table's columns are ``np.repeat``-ed, with few they
are gathered by index. Samples are evaluated block by block
(:data:`BLOCK_SAMPLES`; gathered tiles :data:`GATHER_BLOCKS` times as many) in a component-major ``(rows, samples)`` layout and
written into component planes ``(k, tracks, m)``; the ``(m, tracks, k)`` result
is a view of those planes (``out[..., 0]`` is contiguous, ``out`` is not
C-contiguous: writing interleaved components cost about a tenth of the time
on a 100-track rig). Sines and cosines come
from one ``tan`` of the half angle (``s = 2τ/(1+τ²)``, ``c = (1-τ²)/(1+τ²)``),
which is SIMD-accelerated in NumPy where ``sin``/``cos`` often are not. The same
machinery (:class:`Batch`) samples many tracks with different key times in one
pass. :func:`quatanim.resample.sample_tracks` (and ``resample``) use :func:`sample_keys`,
which never builds the whole table: it builds and samples groups of whole
tracks (:data:`GROUP_SAMPLES` samples) one after the other, each group's table
in a per-thread work buffer that later groups and calls reuse (see
:func:`_scratch`: touching fresh memory costs a page fault per 4 KB page,
about as much as the arithmetic on it), and samples it while it is in cache.
There is no Python loop per key, frame or track, only per block or group.

Threads: blocks are independent and write disjoint slices of the output (and
table groups disjoint columns of the table, :func:`sample_keys`' groups disjoint
tracks of the output), and NumPy releases the GIL in its
ufuncs and in ``np.take``, so gathered blocks and table groups of batches of at
least :data:`THREAD_MIN_WORK` samples (or keys) are shared between
``min(2, os.cpu_count())`` threads, with results bit-identical to one thread.
Repeated blocks stay in the calling thread (``np.repeat`` holds the GIL) unless
their runs are long (:data:`REPEAT_THREAD_SAMPLES` samples per segment). Set the environment variable
``QUATANIM_THREADS=1`` to keep all work in the calling thread (or ``N`` for
``N`` threads); see :func:`thread_count`.

Examples
--------
>>> import numpy as np
>>> from quatanim.curves import Slerp
>>> half_turn_z = [[1, 0, 0, 0], [0, 0, 0, 1]]
>>> Slerp([0.0, 1.0], half_turn_z)(0.5).round(6)  # 90 degrees about z
array([0.707107, 0.      , 0.      , 0.707107])
"""

from __future__ import annotations

import itertools
import os
import threading
import warnings

import numpy as np

from .errors import InputError, LongArcWarning, RenormalizedWarning
from .quat import as_quats
from .track import check_finite, check_times

__all__ = [
    "Slerp", "Squad", "Step", "Linear", "Cubic", "CubicSpline",
    "slerp", "squad", "Batch", "UNIT_TOLERANCE", "thread_count",
]

#: Input quaternions whose norm differs from 1 by more than this are reported
#: with a :class:`~quatanim.errors.RenormalizedWarning`; all are normalised.
#: Float32 glTF data and CSV files with 6 decimals stay well inside it.
UNIT_TOLERANCE = 1e-5

#: Samples evaluated per block: the block's working set (a few dozen rows of
#: this many float64) stays in the L2 cache.
BLOCK_SAMPLES = 8192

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

#: Consecutive keys (after unflipping) with ``a·b`` below this are 180° apart
#: to within about 2e-6 rad (1e-4 degrees): the two directions of travel are
#: (nearly) equally short, so the one the stored signs give is a choice, and
#: the curves report it with a :class:`~quatanim.errors.LongArcWarning`.
LONG_ARC = 1e-6

#: Work (samples, or keys of a table build) below which a batch stays in the
#: calling thread: two threads pay off only once a chunk takes well over the
#: ~50 µs it costs to hand it to the pool.
THREAD_MIN_WORK = 100_000


# ---------------------------------------------------------------------------
# Threads
#
# NumPy's ufuncs and ``np.take`` release the GIL (``np.repeat`` does not), so independent
# gathered tiles and table groups of a batch (which write disjoint slices of a preallocated output) run
# in parallel threads. Every tile is computed exactly as in one thread, so the
# results are bit-identical. ``QUATANIM_THREADS`` (read at each call) sets the
# number of threads; the default is ``min(2, os.cpu_count())``;
# ``QUATANIM_THREADS=1`` keeps everything in the calling thread.

_pool = None
_pool_size = 0
_pool_pid = None
_pool_lock = threading.Lock()


def thread_count() -> int:
    """Threads the batched curves use: ``QUATANIM_THREADS`` if set (at least 1; a value that is
    not an integer means 1), else ``min(2, os.cpu_count())``."""
    value = os.environ.get("QUATANIM_THREADS", "").strip()
    if value:
        try:
            return max(1, int(value))
        except ValueError:
            return 1
    return max(1, min(2, os.cpu_count() or 1))


def _run_chunks(tasks: list, work: int) -> list:
    """Call every ``task()`` and return their results, in the order of the list.

    With more than one thread and ``work >= THREAD_MIN_WORK`` the calling
    thread and the helpers of a lazily created, reused pool take tasks from
    one shared counter until none are left (so a helper that gets no CPU time
    costs nothing: the calling thread simply runs more tasks).
    """
    threads = min(thread_count(), len(tasks))
    if threads <= 1 or work < THREAD_MIN_WORK:
        return [task() for task in tasks]
    from concurrent.futures import ThreadPoolExecutor, wait      # here: keeps `import quatanim` light

    global _pool, _pool_size, _pool_pid
    with _pool_lock:
        # a forked child inherits the pool object but not its threads: it makes its own
        if _pool is None or _pool_size < threads - 1 or _pool_pid != os.getpid():
            _pool = ThreadPoolExecutor(max_workers=threads - 1, thread_name_prefix="quatanim")
            _pool_size, _pool_pid = threads - 1, os.getpid()
        pool = _pool
    results = [None] * len(tasks)
    counter = itertools.count()             # next() on it is atomic under the GIL
    failed = []

    def run():
        for index in counter:
            if index >= len(tasks) or failed:
                return
            try:
                results[index] = tasks[index]()
            except BaseException:
                failed.append(True)
                raise

    errors = np.geterr()                    # the caller's floating-point error handling, for the helpers

    def helper():
        with np.errstate(**errors):
            run()

    futures = [pool.submit(helper) for _ in range(threads - 1)]
    try:
        run()
    finally:
        for future in futures:
            future.cancel()                 # a helper that has not started yet is not waited for
        wait(futures)                       # no task outlives the call, even when one failed
    for future in futures:
        if not future.cancelled():
            future.result()                 # a helper's exception
    return results


#: Largest buffer (float64 entries) :func:`_scratch` keeps per thread and name (8 MB).
SCRATCH_KEEP = 1 << 20

_scratch_buffers = threading.local()


def _scratch(name: str, size: int) -> np.ndarray:
    """A float64 work buffer of ``size`` entries, private to the calling thread and reused by later
    calls with the same ``name`` (up to :data:`SCRATCH_KEEP` entries; larger ones are fresh).

    Touching freshly allocated memory costs a page fault per 4 KB page (about 1 µs each on a
    VM, more than the arithmetic on it), so the per-group tables and gather buffers of the
    batched passes are reused. The contents are arbitrary: callers overwrite them.
    """
    if size > SCRATCH_KEEP:
        return np.empty(size)
    buffer = getattr(_scratch_buffers, name, None)
    if buffer is None or buffer.size < size:
        buffer = np.empty(max(size, min(1 << 15, SCRATCH_KEEP)))
        setattr(_scratch_buffers, name, buffer)
    return buffer[:size]


# ---------------------------------------------------------------------------
# Validation


def _as_times(times, name: str = "times", where: str | None = None) -> np.ndarray:
    """Key times as a float64 ``(n,)`` array, finite and strictly increasing, ``n >= 1``."""
    try:
        times = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"expected `{name}` to be numeric, got {error}", where) from None
    if times.ndim != 1 or times.size == 0:
        raise InputError(f"expected `{name}` to have shape (n,) with n >= 1, got {times.shape}", where)
    check_times(times, name, where=where)
    return times


def quat_norms(quats: np.ndarray, axis: int = -1) -> np.ndarray:
    """``|q|`` along the component ``axis``, also for finite quaternions whose ``|q|²`` overflows."""
    with np.errstate(over="ignore"):
        if axis == 0:
            norms = np.sqrt(np.einsum("i...,i...->...", quats, quats))
        elif axis == -1:
            norms = np.sqrt(np.einsum("...i,...i->...", quats, quats))
        else:
            norms = np.sqrt(np.sum(np.square(quats), axis=axis))
    huge = ~np.isfinite(norms)
    if np.any(huge):
        biggest = np.max(np.abs(quats), axis=axis, keepdims=True)
        scaled = np.sqrt(np.sum(np.square(quats / biggest), axis=axis)) * np.squeeze(biggest, axis=axis)
        norms = np.where(huge, scaled, norms)
    return norms


def _normalized(quats: np.ndarray, name: str, where: str | None, stacklevel: int = 2) -> np.ndarray:
    """``quats / |quats|``, warning when a norm is off by more than :data:`UNIT_TOLERANCE`."""
    norms = quat_norms(quats)
    off = np.abs(norms - 1.0) > UNIT_TOLERANCE
    if np.any(off):
        index = tuple(int(i) for i in np.argwhere(off)[0])
        prefix = f"{where}: " if where else ""
        warnings.warn(
            f"{prefix}{int(np.count_nonzero(off))} of the `{name}` are not unit quaternions "
            f"(first at index {index}, norm {norms[index]:.9g}); they were normalised",
            RenormalizedWarning,
            stacklevel=stacklevel + 1,
        )
    return quats / norms[..., None]


def _as_keys(times, values, quaternions: bool, where: str | None, name: str = "values", normalize: bool = True,
             stacklevel: int = 2):
    """Validate keys; return ``(times (n,), values (n, tracks, k), value_shape)``.

    Quaternion keys are normalised unless ``normalize`` is false."""
    times = _as_times(times, where=where)
    n = times.size
    if quaternions:
        values = as_quats(values, name, where)
    else:
        try:
            values = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise InputError(f"expected `{name}` to be numeric, got {error}", where) from None
    expected = f"({n}, 4) or ({n}, tracks, 4)" if quaternions else f"({n},), ({n}, k) or ({n}, tracks, k)"
    if values.ndim == 0 or values.shape[0] != n or values.ndim > 3 or (quaternions and values.ndim < 2):
        raise InputError(f"expected `{name}` to have shape {expected} for {n} key times, got {values.shape}", where)
    if not quaternions:
        check_finite(values, name, where=where)
    value_shape = values.shape[1:]
    width = value_shape[-1] if value_shape else 1
    values = values.reshape(n, -1, width)
    if quaternions and normalize:
        values = _normalized(values, name, where, stacklevel + 1)
    return times, values, value_shape


def _as_query(times) -> tuple[np.ndarray, bool]:
    """Query times as a finite float64 ``(m,)`` array and whether a scalar was given."""
    try:
        query = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"expected the times to sample at to be numeric, got {error}") from None
    scalar = query.ndim == 0
    if query.ndim > 1:
        raise InputError(f"expected the times to sample at to have shape (m,) or be a scalar, got {query.shape}")
    query = query.reshape(-1)
    if not np.all(np.isfinite(query)):
        index = int(np.argmax(~np.isfinite(query)))
        raise InputError(f"expected the times to sample at to be finite, got {query[index]} at index {index}")
    return query, scalar


def long_arc_message(times: np.ndarray, offsets: np.ndarray, long_arcs: np.ndarray, label=None) -> str:
    """The text of a :class:`~quatanim.errors.LongArcWarning` for a batch's ``long_arcs``.

    ``label(track)`` names a track for the message (e.g. ``"'hip' rotation: "``).
    """
    first = int(long_arcs[0])
    track = int(np.searchsorted(offsets, first, side="right")) - 1
    key = first - int(offsets[track])
    more = f" ({long_arcs.size} pairs in all)" if long_arcs.size > 1 else ""
    return (f"{label(track) if label else ''}keys {key} and {key + 1} (at {times[first]:g} s and "
            f"{times[first + 1]:g} s) are 180° apart{more}; the direction of travel follows their stored signs")


def _warn_long_arcs(batch, where: str | None, label=None, stacklevel: int = 3) -> None:
    if batch.long_arcs.size:
        prefix = f"{where}: " if where else ""
        warnings.warn(prefix + long_arc_message(batch.times, batch.layout.offsets, batch.long_arcs, label),
                      LongArcWarning, stacklevel=stacklevel + 1)


# ---------------------------------------------------------------------------
# Shared arc arithmetic (component-major: component axis first)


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


# ---------------------------------------------------------------------------
# The batched engine
#
# Keys of many tracks are kept flat and COMPONENT-MAJOR: key times ``(N,)``,
# values ``(k, N)`` (one column per key), track ``i`` owning keys
# ``offsets[i]:offsets[i+1]``. The table of a :class:`Batch` has one column per
# key: the constants of the segment ``[t_j, t_{j+1})`` starting there, or, for
# a track's last key, of a constant segment holding it. Each track's first
# segment also serves the times before its first key: every kernel clamps its
# segment parameter at 0 from below, so those times give the first key.


class _Layout:
    """Index bookkeeping for flat keys with track ``offsets``."""

    def __init__(self, offsets: np.ndarray):
        self.offsets = offsets
        self.tracks = offsets.size - 1
        self.size = int(offsets[-1])
        self.lengths = np.diff(offsets)
        self.first = offsets[:-1]                         # first key of each track
        self.last = offsets[1:] - 1                       # last key of each track
        self.key_track = np.repeat(np.arange(self.tracks), self.lengths)

    def shifted(self, values: np.ndarray, step: int) -> np.ndarray:
        """``values[:, j + step]`` within each track, ``values[:, j]`` past its end (``step`` = ±1)."""
        out = np.empty_like(values)
        if step > 0:
            out[..., :-1] = values[..., 1:]
            out[..., self.last] = values[..., self.last]
        else:
            out[..., 1:] = values[..., :-1]
            out[..., self.first] = values[..., self.first]
        return out

    def segment_times(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per key: ``h = t_{j+1} - t_j`` and ``1/h``, both 0 for last keys."""
        span = self.shifted(times, 1)
        span -= times
        inverse = np.divide(1.0, span, out=np.zeros_like(span), where=span > 0)
        return span, inverse


class Batch:
    """Many tracks' keys as one table of per-segment constants, sampled in one pass.

    Built by :func:`slerp_batch`, :func:`squad_batch`, :func:`step_batch`,
    :func:`linear_batch`, :func:`hermite_batch` and :func:`cubic_batch` from
    flat keys (see the comment above :class:`_Layout`).

    Parameters
    ----------
    times : ndarray, shape (N,)
        Flat key times.
    layout : _Layout
    table : ndarray, shape (rows, N)
        Per-segment constants, one column per key; what the rows mean is the
        kernel's business.
    width : int
        Components per output value.
    kernel : callable
        ``kernel(rows, frame_times, out)`` writes the values of a block of
        samples to ``out``, shape ``(width, tracks, frames)`` (a block of the
        component planes behind the ``(m, T, width)`` result): ``rows`` is the table with
        one column per sample, shape ``(rows, tracks, frames)`` (the kernel may
        overwrite it), ``frame_times`` has shape ``(frames,)``.
    """

    def __init__(self, times: np.ndarray, layout: _Layout, table: np.ndarray, width: int, kernel):
        self.times = times
        self.layout = layout
        self.table = table
        self.width = int(width)
        self.kernel = kernel
        self.tracks = layout.tracks

    def sample(self, frames: np.ndarray) -> np.ndarray:
        """Values at ``frames`` (finite, shape ``(m,)``, any order): ``(m, tracks, width)``, a view of
        component planes ``(width, tracks, m)``."""
        return _in_given_order(np.asarray(frames, dtype=np.float64), self._sample_sorted)

    def _sample_sorted(self, frames: np.ndarray) -> np.ndarray:
        # Component planes (width, tracks, m): every kernel pass writes runs of frames; the
        # result is the (m, tracks, width) view of them (no interleaving copy).
        planes = np.empty((self.width, self.tracks, frames.size))
        self._sample_into(frames, planes)
        return planes.transpose(2, 1, 0)

    def _sample_into(self, frames: np.ndarray, planes: np.ndarray, threads: bool = True) -> None:
        """Write the samples at sorted ``frames`` into ``planes`` ``(width, tracks, m)``;
        ``threads=False`` keeps the work in the calling thread."""
        m, tracks, layout = frames.size, self.tracks, self.layout
        out = planes.transpose(2, 1, 0)
        if m == 0 or tracks == 0:
            return
        # First sample of every segment in the track-major flat order ``track * m + frame``;
        # a track's first segment starts at its first frame.
        starts = _first_at_or_after(frames, self.times)
        starts[layout.first] = 0
        starts += layout.key_track * m
        ends = np.empty_like(starts)
        ends[:-1] = starts[1:]
        ends[-1] = tracks * m
        if m * tracks >= REPEAT_MIN_SAMPLES * starts.size:
            self._sample_repeated(frames, starts, ends, out,
                                  threads and m * tracks >= REPEAT_THREAD_SAMPLES * starts.size)
        else:
            self._sample_gathered(frames, np.repeat(np.arange(starts.size), ends - starts), out, threads)

    def _sample_repeated(self, frames, starts, ends, out, threads=False):
        """Many samples per segment: blocks of whole tracks or of one track's frames, built by
        repeating each segment's column of the table once per sample; ``threads``: blocks
        :data:`GATHER_BLOCKS` times larger, shared between the threads."""
        m, tracks = out.shape[:2]
        view = out.transpose(2, 1, 0)                     # (width, tracks, m)
        rows = self.table.shape[0]

        def tile(track0, track1, frame0, frame1):
            lo, hi = track0 * m + frame0, (track1 - 1) * m + frame1
            e0 = int(np.searchsorted(starts, lo, side="right")) - 1
            e1 = int(np.searchsorted(starts, hi, side="left"))
            counts = np.minimum(ends[e0:e1], hi) - np.maximum(starts[e0:e1], lo)
            block = np.repeat(self.table[:, e0:e1], counts, axis=1)
            block = block.reshape(rows, track1 - track0, frame1 - frame0)
            self.kernel(block, frames[frame0:frame1], view[:, track0:track1, frame0:frame1])

        # np.repeat holds the GIL (np.take, below, releases it), so with short runs two threads
        # only take turns (measured 0.8-0.93x of one thread on W3's 15 samples per segment);
        # with long runs (REPEAT_THREAD_SAMPLES) the kernel, which releases it, dominates.
        if threads:
            blocks = _blocks(tracks, m, GATHER_BLOCKS * BLOCK_SAMPLES)
            _run_chunks([lambda b=b: tile(*b) for b in blocks], m * tracks)
            return
        for block_range in _blocks(tracks, m):
            tile(*block_range)

    def _sample_gathered(self, frames, segments, out, threads=True):
        """Few samples per segment: gather each sample's column of the table by its segment
        index, in tiles of tracks x frames whose table columns (per track) and output rows
        (per frame) are both runs of some length."""
        m, tracks = out.shape[:2]
        segments = segments.reshape(tracks, m)
        samples = GATHER_BLOCKS * BLOCK_SAMPLES
        block_frames = min(m, max(1, samples // 8))
        block_tracks = min(tracks, max(8, samples // block_frames))

        rows = self.table.shape[0]

        def tile(track0, track1, frame0, frame1):
            # The thread's gather buffer (see _scratch); mode "clip" lets take write straight
            # into it (the indices are valid).
            index = segments[track0:track1, frame0:frame1]
            block = _scratch("gather", rows * index.size).reshape((rows,) + index.shape)
            np.take(self.table, index, axis=1, out=block, mode="clip")
            self.kernel(block, frames[frame0:frame1], out[frame0:frame1, track0:track1].transpose(2, 1, 0))

        tiles = [(track0, min(track0 + block_tracks, tracks), frame0, min(frame0 + block_frames, m))
                 for track0 in range(0, tracks, block_tracks) for frame0 in range(0, m, block_frames)]
        _run_chunks([lambda b=b: tile(*b) for b in tiles], m * tracks if threads else 0)


def _in_given_order(frames: np.ndarray, sample_sorted) -> np.ndarray:
    """``sample_sorted(frames)`` ``(m, ...)`` for frames in any order: unsorted frames are
    sampled sorted and the samples put back in the given order (a C-ordered result then)."""
    if frames.size > 1 and np.any(frames[1:] < frames[:-1]):
        order = np.argsort(frames, kind="stable")
        ordered = sample_sorted(frames[order])
        out = np.empty(ordered.shape)
        out[order] = ordered
        return out
    return sample_sorted(frames)


#: Samples per gathered tile (tracks x frames; see :meth:`Batch._sample_gathered`), in
#: units of :data:`BLOCK_SAMPLES`: up to ``GATHER_BLOCKS * BLOCK_SAMPLES // 8`` frames of at
#: least 8 tracks. Tiles of whole tracks of a few thousand frames (contiguous output runs,
#: fewer and longer NumPy calls) measured squad W2 (100 tracks x 2,401 frames) 16.8 -> 11.2 ms
#: and slerp 8.3 -> 5.8 ms to sample (median, 2 threads) with 4 (32768 samples) against 1,
#: whose 1024-frame tiles split each track into 1024 + 1024 + 353 frames; 8 was slower
#: again (out of cache). The gather buffer is ``20 x 32768`` float64 (5 MB) per thread.
GATHER_BLOCKS = 4

#: Below this many samples per segment (on average) :class:`Batch` gathers
#: table columns by each sample's segment index, in tiles of tracks x frames;
#: above, it repeats each segment's column (``np.repeat`` pays per run, a
#: gather per sample).
REPEAT_MIN_SAMPLES = 8

#: From this many samples per segment (on average) repeated blocks are
#: :data:`GATHER_BLOCKS` times larger and shared between the threads: runs are long,
#: so ``np.repeat`` (which holds the GIL) costs little next to the kernel (which
#: releases it). W1 of the benchmark (one track, 100 samples per segment): squad
#: 56-72 ms in one thread, 44-48 ms in two; slerp 21-27 ms, 20-24 ms. Below it
#: (W3's 15, a rig's 24) two threads were no faster or slower.
REPEAT_THREAD_SAMPLES = 32


def _first_at_or_after(frames: np.ndarray, times: np.ndarray) -> np.ndarray:
    """``np.searchsorted(frames, times, side="left")`` for sorted ``frames``.

    Frame grids are (nearly) uniform, so the index is first estimated as
    ``ceil((t - f_0) (m - 1) / (f_{m-1} - f_0))`` and then checked exactly
    (``frames[k-1] < t <= frames[k]``); only the estimates that fail are
    searched. Several times faster than a binary search per key.
    """
    m = frames.size
    if m < 2 or not frames[-1] > frames[0]:
        return np.searchsorted(frames, times, side="left")
    guess = np.subtract(times, frames[0])
    guess *= (m - 1) / (frames[-1] - frames[0])
    np.ceil(guess, out=guess)
    np.clip(guess, 0, m, out=guess)
    index = guess.astype(np.intp)
    bounds = np.empty(m + 2)
    bounds[0], bounds[1:-1], bounds[-1] = -np.inf, frames, np.inf     # bounds[k + 1] = frames[k]
    wrong = bounds[index] >= times
    wrong |= bounds[index + 1] < times
    if np.any(wrong):
        index[wrong] = np.searchsorted(frames, times[wrong], side="left")
    return index


def _blocks(tracks: int, m: int, size: int | None = None):
    """Blocks ``(track0, track1, frame0, frame1)`` of about ``size`` (:data:`BLOCK_SAMPLES`) samples.

    Either whole tracks side by side (short tracks) or a frame range of one
    track, so that a block's segments are one contiguous run of the table.
    """
    size = size or BLOCK_SAMPLES
    if m >= size:
        for track in range(tracks):
            for frame0 in range(0, m, size):
                yield track, track + 1, frame0, min(frame0 + size, m)
    else:
        step = max(1, size // m)
        for track0 in range(0, tracks, step):
            yield track0, min(track0 + step, tracks), 0, m


def _parameter(frames: np.ndarray, start: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """``max(t - t_j, 0) * rate``: a segment's parameter, clamped before its start."""
    u = np.subtract(frames, start)
    np.maximum(u, 0.0, out=u)
    u *= rate
    return u


#: Keys per construction group: a batch's table is built group by group of
#: whole tracks, so that the per-key intermediates stay in cache, and the
#: groups are shared between the threads. (With 2 threads, 32768 builds the
#: 100,000-key rig of the benchmark in 4 even groups: squad ~10% faster than
#: with 16384, whose 7 groups leave one thread idle at the end; one thread is
#: indifferent between the two.)
BLOCK_KEYS = 32768


def _build_table(rows: int, offsets: np.ndarray, build, times: np.ndarray, *columns, **options):
    """The ``(rows, N)`` table, filled by ``build(table_part, layout, times, *columns, **options)``
    for groups of whole tracks of about :data:`BLOCK_KEYS` keys (``columns`` are ``(..., N)``).

    ``build`` returns the (group-local) indices of keys starting a long arc (see
    :data:`LONG_ARC`); the table and all those indices are returned.
    """
    size = int(offsets[-1])
    table = np.empty((rows, size))
    groups = np.unique(np.searchsorted(offsets, np.arange(0, size, BLOCK_KEYS), side="right") - 1)
    groups = np.append(groups, offsets.size - 1)

    def group(track0, track1):
        key0, key1 = offsets[track0], offsets[track1]
        layout = _Layout(offsets[track0:track1 + 1] - key0)
        found = build(table[:, key0:key1], layout, times[key0:key1], *(c[..., key0:key1] for c in columns),
                      **options)
        return found + key0

    long_arcs = _run_chunks([lambda g=g: group(*g) for g in zip(groups[:-1], groups[1:])], size)
    return table, np.concatenate([np.zeros(0, dtype=np.intp)] + long_arcs)


def _unit_unflipped(quats: np.ndarray, layout: _Layout, out: np.ndarray, norms: np.ndarray) -> np.ndarray:
    """Normalise ``(4, N)`` quaternions (of the given ``norms``) into ``out`` and flip signs within
    each track so that consecutive keys have ``a_j·a_{j+1} >= 0`` (a track's first key keeps its sign).

    Returns those cosines ``a_j·a_{j+1}`` ``(N,)`` (1 at last keys).
    """
    np.multiply(quats, np.divide(1.0, norms), out=out)
    cosines = np.ones(layout.size)
    if layout.size > 1:
        np.einsum("ij,ij->j", out[:, 1:], out[:, :-1], out=cosines[:-1])
        cosines[layout.last] = 1.0                         # no pair across tracks
        # Key j + 1 flips relative to key j where their dot product is negative: the sign
        # of key j is the parity of the flips before it in its track.
        parity = np.zeros(layout.size, dtype=bool)
        np.logical_xor.accumulate(cosines[:-1] < 0, out=parity[1:])
        parity ^= np.repeat(parity[layout.first], layout.lengths)
        sign = parity * -2.0
        sign += 1.0
        out *= sign
        np.abs(cosines, out=cosines)
    return cosines


def _norms(quats: np.ndarray, norms: np.ndarray | None) -> np.ndarray:
    """``|q|`` of ``(4, N)`` quaternions unless given."""
    return quat_norms(quats, axis=0) if norms is None else norms


def _arc_to_next(points: np.ndarray, layout: _Layout, directions: np.ndarray,
                 cosines: np.ndarray | None = None, sines: bool = False):
    """:func:`_arc` from each of ``points`` ``(4, N)`` to the next in its track.

    Writes the directions into ``directions`` (zero at last keys) and returns the
    angles ``θ`` ``(N,)`` (zero at last keys); ``cosines`` are the ``p_j·p_{j+1}``
    if already known. With ``sines=True`` returns ``(θ, sin θ)``, the sines
    being ``|r|`` (at least :data:`TINY`; arbitrary at last keys).
    """
    if cosines is None:
        cosines = np.ones(layout.size)
        np.einsum("ij,ij->j", points[:, 1:], points[:, :-1], out=cosines[:-1])
    r = directions[:, :-1]
    np.multiply(points[:, :-1], cosines[:-1], out=r)
    np.subtract(points[:, 1:], r, out=r)
    directions[:, layout.last] = 0.0
    sine = np.sqrt(np.einsum("ij,ij->j", directions, directions))
    theta = np.arctan2(sine, cosines)
    theta[layout.last] = 0.0
    np.maximum(sine, TINY, out=sine)
    directions /= sine
    return (theta, sine) if sines else theta


# --- slerp ------------------------------------------------------------------
# rows: 0 start time t_j, 1 half-angle rate θ/(2h), 2:6 start key, 6:10 arc direction


def _slerp_kernel(rows, frames, out):
    c, s = _cos_sin_double(_parameter(frames, rows[0], rows[1]))
    a = rows[2:6]
    a *= c
    e = rows[6:10]
    e *= s
    np.add(a, e, out=out)


def _slerp_columns(table, layout, times, quats, norms):
    cosines = _unit_unflipped(quats, layout, table[2:6], norms)
    theta = _arc_to_next(table[2:6], layout, table[6:10], cosines)
    _, inverse = layout.segment_times(times)
    table[0] = times
    theta *= 0.5
    np.multiply(theta, inverse, out=table[1])
    return np.flatnonzero(cosines < LONG_ARC)


def slerp_batch(times: np.ndarray, quats: np.ndarray, offsets: np.ndarray, norms: np.ndarray | None = None) -> Batch:
    """A :class:`Batch` of slerp tracks: keys unflipped within each track, every segment the short way.

    ``times`` ``(N,)``; ``quats`` ``(4, N)``, one column per key (normalised
    here; pass their ``norms`` ``(N,)`` if already known); ``offsets`` ``(T + 1,)``.
    Validated by the caller. Keys starting a long arc (see :data:`LONG_ARC`)
    are listed in ``batch.long_arcs`` (flat key indices), for the caller to warn.
    """
    table, long_arcs = _build_table(10, offsets, _slerp_columns, times, quats, _norms(quats, norms))
    batch = Batch(times, _Layout(offsets), table, 4, _slerp_kernel)
    batch.long_arcs = long_arcs
    return batch


# --- squad ------------------------------------------------------------------
# rows: 0 t_j, 1 1/h, 2 θ1/2 (a→b), 3 θ2/2 (p→q), 4:8 a, 8:12 p, 12:16 e1, 16:20 e2


def _squad_kernel(rows, frames, out):
    u = _parameter(frames, rows[0], rows[1])
    shape = rows.shape[1:]
    phi = np.multiply(rows[2:4], u, out=rows[2:4])        # (2, ...) half angles of both arcs
    c, s = _cos_sin_double(phi, overwrite=True)
    points = rows[4:12].reshape((2, 4) + shape)           # (a, p)
    points *= c[:, None]
    arcs = rows[12:20].reshape((2, 4) + shape)            # (e1, e2)
    arcs *= s[:, None]
    points += arcs                                        # x = slerp(u, a, b), y = slerp(u, p, q)
    x, delta = points[0], points[1]
    delta -= x
    w = np.subtract(1.0, u)
    w *= u
    w *= 2.0
    _outer_slerp(x, delta, w, out)


def _times_vector(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``a (0, v)`` ``(4, ...)`` for a quaternion ``a`` ``(4, ...)`` and a 3-vector ``v`` ``(3, ...)``:
    ``(-a_v·v, a_w v + a_v × v)``."""
    aw, ax, ay, az = a
    vx, vy, vz = v
    return np.stack((
        -(ax * vx + ay * vy + az * vz),
        aw * vx + ay * vz - az * vy,
        aw * vy + az * vx - ax * vz,
        aw * vz + ax * vy - ay * vx,
    ))


def _squad_controls(h_after: np.ndarray, quats: np.ndarray, directions: np.ndarray, theta: np.ndarray,
                    cosines: np.ndarray, sines: np.ndarray, layout: _Layout, loop: bool,
                    out: np.ndarray) -> None:
    """Inner control points ``s_i`` of unflipped unit keys ``quats`` ``(4, N)`` into ``out``; see :class:`Squad`.

    ``h_after`` ``(N,)`` holds ``h_i = t_{i+1} - t_i``, zero at last keys; it is overwritten.
    ``directions`` ``(4, N)``, ``theta``, ``cosines`` and ``sines`` ``(N,)`` describe the arc from
    each key to the next (:func:`_arc_to_next`: ``a_{i+1} = a_i cos θ_i + e_i sin θ_i``, ``e_i``
    and ``θ_i`` zero at last keys).

    Computed in 4D, without body-frame vectors or quaternion products: for a unit
    ``a`` and a 3-vector ``T``, ``a exp(T) = a cos|V| + V sin|V|/|V|`` with the
    tangent ``V = a (0, T)`` (``|V| = |T|``, ``V ⊥ a``), and ``T_i`` is linear in the
    ``L_j``, so ``V_i = a_i (0, T_i)`` is the same combination of

    * ``a_i (0, L_i) = θ_i e_i`` (the arc leaving ``a_i``; ``L_i = θ_i a_i* e_i``), and
    * ``a_i (0, L_{i-1}) = θ_{i-1} f_{i-1}`` with ``f_{i-1} = e_{i-1} cos θ_{i-1} - a_{i-1} sin θ_{i-1}``,
      the unit tangent of the arc from ``a_{i-1}`` where it arrives at ``a_i``
      (``a_{i-1} exp(φ n)`` has derivative ``a_{i-1} exp(φ n) (0, n)``),

    ``V_i = (h_i θ_{i-1} f_{i-1} - h_{i-1} θ_i e_i) / (2 (h_{i-1} + h_i))``. Across a loop's
    wrap (where the neighbour is a key of the other end) the body vector is moved
    to the key explicitly: ``a_i (0, L)`` with ``L = θ a* e`` of that arc.
    """
    # h_i after each key is zero at last keys and θ_{i-1} (of the previous column) is zero at
    # first keys, so the open ends get V = 0 (s = a) without masks.
    h_before = np.zeros_like(h_after)
    h_before[1:] = h_after[:-1]
    if loop:
        # Tracks of at least 3 keys wrap: the key before a_0 is a_{n-2}, the key after
        # a_{n-1} is a_1 (the last key repeats the first rotation).
        wrap = layout.lengths >= 3
        first, last = layout.first[wrap], layout.last[wrap]
        h_before[first] = h_after[last - 1]
        h_after[last] = h_after[first]
    weight = np.add(h_before, h_after)
    np.maximum(weight, TINY, out=weight)                     # single keys: 0 / TINY = 0
    np.divide(0.5, weight, out=weight)
    h_after *= weight                                        # h_i / (2 (h_{i-1} + h_i))
    h_before *= weight                                       # h_{i-1} / (2 (h_{i-1} + h_i))
    # V = h_after θ_{i-1} (e_{i-1} cos θ_{i-1} - a_{i-1} sin θ_{i-1}) - h_before θ_i e_i
    leaving = np.multiply(h_before, theta)
    np.negative(leaving, out=leaving)
    tangent = np.multiply(directions, leaving)
    arriving = np.multiply(h_after[1:], theta[:-1])
    part = np.multiply(directions[:, :-1], np.multiply(arriving, cosines[:-1]))
    tangent[:, 1:] += part
    np.multiply(quats[:, :-1], np.multiply(arriving, sines[:-1]), out=part)
    tangent[:, 1:] -= part
    if loop and first.size:
        before = _times_vector(quats[:, first], _body_axis(quats[:, last - 1], directions[:, last - 1]))
        tangent[:, first] += before * (h_after[first] * theta[last - 1])
        after = _times_vector(quats[:, last], _body_axis(quats[:, first], directions[:, first]))
        tangent[:, last] -= after * (h_before[last] * theta[first])
    # s = a cos|V| + V sin|V| / |V|  (sin and cos from one tan(|V|/2); V = 0 gives a)
    length = np.sqrt(np.einsum("ij,ij->j", tangent, tangent))
    c, s = _cos_sin_double(0.5 * length, overwrite=True)
    np.maximum(length, TINY, out=length)
    s /= length
    tangent *= s
    np.multiply(quats, c, out=out)
    out += tangent


def _squad_columns(table, layout, times, quats, norms, loop):
    a, s, e = table[4:8], table[8:12], table[12:16]
    cosines = _unit_unflipped(quats, layout, a, norms)
    theta, sines = _arc_to_next(a, layout, e, cosines, sines=True)
    np.multiply(theta, 0.5, out=table[2])
    h, table[1] = layout.segment_times(times)
    _squad_controls(h, a, e, theta, cosines, sines, layout, loop, out=s)
    np.multiply(_arc_to_next(s, layout, table[16:20]), 0.5, out=table[3])
    table[0] = times
    return np.flatnonzero(cosines < LONG_ARC)


def squad_batch(times: np.ndarray, quats: np.ndarray, offsets: np.ndarray, loop: bool = False,
                norms: np.ndarray | None = None) -> Batch:
    """A :class:`Batch` of squad tracks; ``quats`` ``(4, N)`` (see :func:`slerp_batch`).

    The control points ``(4, N)`` are kept as ``batch.controls``, and the keys
    starting a long arc (see :data:`LONG_ARC`) as ``batch.long_arcs``.
    """
    table, long_arcs = _build_table(20, offsets, _squad_columns, times, quats, _norms(quats, norms), loop=loop)
    batch = Batch(times, _Layout(offsets), table, 4, _squad_kernel)
    batch.controls = table[8:12]
    batch.long_arcs = long_arcs
    return batch


# --- built and sampled in one pass ------------------------------------------

#: Samples (tracks x frames) per group of :func:`sample_keys`. Fewer, larger groups mean
#: fewer NumPy calls (each costs microseconds, more when two threads contend for the GIL);
#: on the W2 rig of the benchmark (100 tracks x 2,401 frames) groups of 65536 samples
#: (4 groups of 27 tracks) sampled slerp in 9 ms where 16384 took 16 ms and 4096 39 ms
#: (2 threads; one thread: 9.6, 11.0 and 15.9 ms).
GROUP_SAMPLES = 65536

#: With many samples per segment (see :data:`REPEAT_MIN_SAMPLES`) the groups of
#: :func:`sample_keys` are this many times larger and run in the calling thread: the
#: 10,000 tiny tracks of the benchmark's W3 took 23 ms in groups of 65536 samples and
#: 14.5 ms in groups of 262144 (one thread; two threads were no faster).
REPEATED_GROUPS = 4

_ROTATION_KINDS = {"slerp": (10, _slerp_columns, _slerp_kernel), "squad": (20, _squad_columns, _squad_kernel)}


def sample_keys(kind: str, times: np.ndarray, quats: np.ndarray, offsets: np.ndarray, frames: np.ndarray,
                norms: np.ndarray | None = None, loop: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``slerp_batch(...).sample(frames)`` (``kind="slerp"``) or the ``squad_batch`` equivalent,
    without the whole table: ``(samples (m, tracks, 4), long_arcs)``.

    The tracks are taken in groups of whole tracks of about :data:`GROUP_SAMPLES` samples
    (and at most :data:`BLOCK_KEYS` keys); each group's table is built in a reused
    per-thread buffer (:func:`_scratch`) and sampled straight away, while it is in cache.
    With few samples per segment the groups are shared between the threads; with many
    (:data:`REPEAT_MIN_SAMPLES`) they are :data:`REPEATED_GROUPS` times larger and stay in
    the calling thread. Results are bit-identical to building the batch and sampling it;
    a batch that makes one group (a small one, or one long track) is exactly that.
    """
    rows, build, kernel = _ROTATION_KINDS[kind]
    options = {"loop": loop} if kind == "squad" else {}
    norms = _norms(quats, norms)
    query = np.asarray(frames, dtype=np.float64)
    tracks, m = offsets.size - 1, query.size
    # Many samples per segment: np.repeat holds the GIL, so the groups stay in this thread, and
    # larger groups pay fewer per-group calls.
    repeated = m * tracks >= REPEAT_MIN_SAMPLES * int(offsets[-1])
    group_samples = GROUP_SAMPLES * (REPEATED_GROUPS if repeated else 1)
    bounds = None
    if m * tracks > group_samples or offsets[-1] > BLOCK_KEYS:
        # groups of whole tracks, cut where the running count of samples or keys passes a multiple
        cost = np.maximum(np.arange(1, tracks + 1) * (m / group_samples), offsets[1:] / BLOCK_KEYS)
        cuts = np.flatnonzero(np.diff(np.floor(cost).astype(np.int64), prepend=0)) + 1
        bounds = np.unique(np.concatenate(([0], cuts, [tracks]))).astype(np.intp)
    if bounds is None or bounds.size <= 2 or m == 0:
        make = slerp_batch if kind == "slerp" else squad_batch
        batch = make(times, quats, offsets, norms=norms, **options)
        return batch.sample(query), batch.long_arcs

    def sample_sorted(frames):
        planes = np.empty((4, tracks, m))

        def group(track0, track1):
            key0, key1 = offsets[track0], offsets[track1]
            layout = _Layout(offsets[track0:track1 + 1] - key0)
            table = _scratch("table", rows * (key1 - key0)).reshape(rows, key1 - key0)
            found = build(table, layout, times[key0:key1], quats[:, key0:key1], norms[key0:key1], **options)
            Batch(times[key0:key1], layout, table, 4, kernel)._sample_into(frames, planes[:, track0:track1],
                                                                            threads=False)
            return found + key0

        tasks = [lambda g=g: group(*g) for g in zip(bounds[:-1], bounds[1:])]
        long_arcs.extend(_run_chunks(tasks, 0 if repeated else tracks * m))      # in track order
        return planes.transpose(2, 1, 0)

    long_arcs = [np.zeros(0, dtype=np.intp)]
    samples = _in_given_order(query, sample_sorted)
    return samples, np.concatenate(long_arcs)


# --- step -------------------------------------------------------------------


def _step_kernel(rows, frames, out):
    out[...] = rows


def step_batch(times: np.ndarray, values: np.ndarray, offsets: np.ndarray) -> Batch:
    """A :class:`Batch` holding the previous key; ``values`` ``(k, N)``."""
    return Batch(times, _Layout(offsets), np.ascontiguousarray(values), values.shape[0], _step_kernel)


# --- linear -----------------------------------------------------------------
# rows: 0 t_j, 1 1/h, 2:2+k v_j, 2+k: v_{j+1}


def _linear_kernel(rows, frames, out):
    width = out.shape[0]
    u = _parameter(frames, rows[0], rows[1])
    after = rows[2 + width:]
    after *= u
    np.subtract(1.0, u, out=u)
    before = rows[2:2 + width]
    before *= u
    np.add(before, after, out=out)


def linear_batch(times: np.ndarray, values: np.ndarray, offsets: np.ndarray) -> Batch:
    """A :class:`Batch` of straight lines between keys; ``values`` ``(k, N)``.

    Evaluated as ``(1 - u) v_j + u v_{j+1}``, which cannot overflow for finite
    keys (``v_j + u (v_{j+1} - v_j)`` does, for keys of opposite sign near the
    float64 limit).
    """
    layout = _Layout(offsets)
    width = values.shape[0]
    table = np.empty((2 + 2 * width, layout.size))
    table[0] = times
    _, table[1] = layout.segment_times(times)
    table[2:2 + width] = values
    table[2 + width:] = layout.shifted(values, 1)
    return Batch(times, layout, table, width, _linear_kernel)


# --- cubic Hermite ----------------------------------------------------------
# rows: 0 t_j, 1 1/h, then c0, c1, c2, c3 (k rows each): p(u) = c0 + u (c1 + u (c2 + u c3))

#: Cubic keys (or tangent steps ``h m``) beyond ``2**SAFE_EXPONENT`` (about
#: 1e301) are scaled down by an exact power of two for the cubic arithmetic,
#: whose sums of a few of them could overflow float64; samples are scaled back.
SAFE_EXPONENT = 1000


def _exponent(array: np.ndarray) -> int:
    """Binary exponent of the largest ``|entry|`` (as ``np.frexp``; 0 when empty or zero)."""
    return int(np.frexp(np.max(np.abs(array)))[1]) if array.size else 0


def _horner(rows, frames, out=None):
    u = _parameter(frames, rows[0], rows[1])
    c = rows[2:].reshape((4, -1) + rows.shape[1:])
    value = c[3]
    value *= u
    value += c[2]
    value *= u
    value += c[1]
    value *= u
    return np.add(value, c[0], out=out)


def _hermite_kernel(rows, frames, out, unscale=1.0):
    if unscale == 1.0:
        _horner(rows, frames, out)
    else:
        np.multiply(_horner(rows, frames), unscale, out=out)


def _normalized_hermite_kernel(rows, frames, out):
    value = _horner(rows, frames)
    length = np.sqrt(np.einsum("i...,i...->...", value, value))
    np.maximum(length, TINY, out=length)
    np.divide(value, length, out=out)


def hermite_batch(times: np.ndarray, values: np.ndarray, out_tangents: np.ndarray, in_tangents: np.ndarray,
                  offsets: np.ndarray, normalize: bool = False, unscale: float = 1.0) -> Batch:
    """A :class:`Batch` of cubic Hermite segments (glTF ``CUBICSPLINE`` form); arrays ``(k, N)``.

    On ``[t_j, t_{j+1}]`` with ``h = t_{j+1} - t_j`` and ``u = (t - t_j)/h``:
    ``p = (2u³-3u²+1) v_j + h (u³-2u²+u) b_j + (-2u³+3u²) v_{j+1} + h (u³-u²) a_{j+1}``
    with ``b`` = ``out_tangents`` and ``a`` = ``in_tangents`` (per second),
    as polynomial coefficients ``c0 = v_j``, ``c1 = h b_j``,
    ``c2 = 3(v_{j+1} - v_j) - h (2 b_j + a_{j+1})``, ``c3 = 2(v_j - v_{j+1}) + h (b_j + a_{j+1})``.
    ``normalize=True`` divides each value by its norm (rotations); otherwise
    samples are multiplied by ``unscale`` (see :data:`SAFE_EXPONENT`).
    """
    layout = _Layout(offsets)
    width = values.shape[0]
    span, inverse = layout.segment_times(times)           # both 0 at last keys
    exponent = max(_exponent(values), max(_exponent(out_tangents), _exponent(in_tangents)) + _exponent(span))
    if exponent > SAFE_EXPONENT:
        scale = 2.0 ** (SAFE_EXPONENT - exponent)
        values, out_tangents, in_tangents = values * scale, out_tangents * scale, in_tangents * scale
        unscale /= scale
    hb = out_tangents * span
    ha = layout.shifted(in_tangents, 1) * span
    chord = layout.shifted(values, 1) - values
    table = np.empty((2 + 4 * width, layout.size))
    table[0] = times
    table[1] = inverse
    c = table[2:].reshape(4, width, layout.size)
    c[0] = values
    c[1] = hb
    c[2] = 3.0 * chord - 2.0 * hb - ha
    c[3] = hb + ha - 2.0 * chord
    if normalize:
        kernel = _normalized_hermite_kernel
    elif unscale == 1.0:
        kernel = _hermite_kernel
    else:
        def kernel(rows, frames, out):
            _hermite_kernel(rows, frames, out, unscale)
    return Batch(times, layout, table, width, kernel)


def _cubic_tangents(times: np.ndarray, values: np.ndarray, layout: _Layout, loop: bool) -> np.ndarray:
    """Per-second tangents ``(k, N)`` of :class:`Cubic` (the rule is in its docstring)."""
    forward = layout.shifted(values, 1)
    backward = layout.shifted(values, -1)
    span = layout.shifted(times, 1) - layout.shifted(times, -1)
    if loop:
        wrap = layout.lengths >= 3
        first, last = layout.first[wrap], layout.last[wrap]
        ends = np.concatenate((first, last))
        backward[:, ends] = np.tile(values[:, last - 1], 2)
        forward[:, ends] = np.tile(values[:, first + 1], 2)
        span[ends] = np.tile((times[last] - times[last - 1]) + (times[first + 1] - times[first]), 2)
    span[span == 0] = 1.0                      # single-key tracks: zero tangent
    forward -= backward
    forward /= span
    return forward


def cubic_batch(times: np.ndarray, values: np.ndarray, offsets: np.ndarray, loop: bool = False) -> Batch:
    """A :class:`Batch` of :class:`Cubic` tracks; ``values`` ``(k, N)``."""
    exponent = _exponent(values)
    scale = 2.0 ** (SAFE_EXPONENT - exponent) if exponent > SAFE_EXPONENT else 1.0
    if scale != 1.0:
        values = values * scale                          # the tangents' differences must not overflow
    tangents = _cubic_tangents(times, values, _Layout(offsets), loop)
    return hermite_batch(times, values, tangents, tangents, offsets, unscale=1.0 / scale)


# ---------------------------------------------------------------------------
# Curves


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
