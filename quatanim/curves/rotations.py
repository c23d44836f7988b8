"""Rotation batches: slerp and squad tables, their kernels, and :func:`sample_keys`."""

from __future__ import annotations

import numpy as np

from . import batch as _batch
from . import threads as _threads
from .arcs import TINY, _body_axis, _cos_sin_double, _outer_slerp
from .batch import Batch, _build_table, _in_given_order, _Layout, sorted_unique
from .keys import quat_norms
from .threads import _scratch

#: Consecutive keys (after unflipping) with ``a·b`` below this are 180° apart
#: to within about 2e-6 rad (1e-4 degrees): the two directions of travel are
#: (nearly) equally short, so the one the stored signs give is a choice, and
#: the curves report it with a :class:`~quatanim.errors.LongArcWarning`.
LONG_ARC = 1e-6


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


def _slerp_kernel(rows, u, out):
    c, s = _cos_sin_double(u, overwrite=True)          # u: the half angle (t - t_j) θ/(2h)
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
    batch = Batch(times, _Layout(offsets), table, 4, _slerp_kernel, unit=True)
    batch.long_arcs = long_arcs
    return batch


# --- squad ------------------------------------------------------------------
# rows: 0 t_j, 1 1/h, 2 θ1/2 (a→b), 3 θ2/2 (p→q), 4:8 a, 8:12 p, 12:16 e1, 16:20 e2


def _squad_kernel(rows, u, out):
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
    batch = Batch(times, _Layout(offsets), table, 4, _squad_kernel, unit=True)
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

#: With many samples per segment (see :data:`~quatanim.curves.batch.REPEAT_MIN_SAMPLES`) the groups of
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
    (and at most :data:`~quatanim.curves.batch.BLOCK_KEYS` keys); each group's table is built in a reused
    per-thread buffer (:func:`_scratch`) and sampled straight away, while it is in cache.
    With few samples per segment the groups are shared between the threads; with many
    (:data:`~quatanim.curves.batch.REPEAT_MIN_SAMPLES`) they are :data:`REPEATED_GROUPS` times larger and stay in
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
    repeated = m * tracks >= _batch.REPEAT_MIN_SAMPLES * int(offsets[-1])
    group_samples = GROUP_SAMPLES * (REPEATED_GROUPS if repeated else 1)
    bounds = None
    if m * tracks > group_samples or offsets[-1] > _batch.BLOCK_KEYS:
        # groups of whole tracks, cut where the running count of samples or keys passes a multiple
        cost = np.maximum(np.arange(1, tracks + 1) * (m / group_samples), offsets[1:] / _batch.BLOCK_KEYS)
        cuts = np.flatnonzero(np.diff(np.floor(cost).astype(np.int64), prepend=0)) + 1
        bounds = sorted_unique(np.concatenate(([0], cuts, [tracks]))).astype(np.intp)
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
        long_arcs.extend(_threads._run_chunks(tasks, 0 if repeated else tracks * m))      # in track order
        return planes.transpose(2, 1, 0)

    long_arcs = [np.zeros(0, dtype=np.intp)]
    samples = _in_given_order(query, sample_sorted)
    return samples, np.concatenate(long_arcs)

