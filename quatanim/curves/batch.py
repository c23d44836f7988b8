"""The batched engine: :class:`Batch`, a table of per-segment constants sampled in one pass."""

from __future__ import annotations

import numpy as np

from . import threads as _threads
from .threads import _scratch

#: Samples evaluated per block. The tile size was chosen by measurement (tiles
#: of 2,048 to 65,536 samples were timed; this one was fastest with one and with
#: two threads), not by cache size: a squad block's 20 rows of 8,192 float64 are
#: 1.3 MB, more than this machine's 512 KB L2, so it streams through L3.
BLOCK_SAMPLES = 8192

#: Points :meth:`Batch.evaluate` gathers and evaluates at a time (bounds its working set).
POINT_BLOCK = 1 << 15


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
        ``kernel(rows, u, out)`` writes the values of a block of samples to
        ``out``, shape ``(width, tracks, frames)`` (a block of the component
        planes behind the ``(m, T, width)`` result) or ``(width, P)`` (points of
        :meth:`evaluate`): ``rows`` is the table with one column per sample, of
        shape ``(rows,) + out.shape[1:]``, and ``u`` the segment parameter
        ``max(t - t_j, 0) * rate`` (rows 0 and 1 hold ``t_j`` and the rate: ``1/h``,
        or ``θ/(2h)`` for slerp, whose parameter is the half angle); the kernel may
        overwrite both.
    held : bool
        The kernel holds the segment's start value (STEP): the table has no
        time rows, no parameter is computed, and a segment's end is the next key.

    Evaluating at points
    --------------------
    Besides :meth:`sample` (all tracks at common frame times), a batch evaluates
    at any points: :meth:`evaluate` at ``(segment, u)`` pairs or at ``(segment,
    time)`` pairs, :meth:`segment_at` finds the segment of ``(track, time)``
    pairs, :meth:`evaluate_times` combines the two, and :meth:`derivative` gives
    one-sided or central time derivatives of a segment's own formula. A segment
    is named by the flat index of its first key; :attr:`spans` gives every
    segment's duration.
    """

    def __init__(self, times: np.ndarray, layout: _Layout, table: np.ndarray, width: int, kernel,
                 held: bool = False, unit: bool = False):
        self.times = times
        self.layout = layout
        self.table = table
        self.width = int(width)
        self.kernel = kernel
        self.held = bool(held)
        #: Every value is a unit quaternion (slerp, squad, normalised Hermite).
        self.unit = bool(unit)
        self.tracks = layout.tracks
        self._spans = None
        self._global = None

    def _run_kernel(self, rows: np.ndarray, frames: np.ndarray, out: np.ndarray) -> None:
        """The kernel on ``rows`` at times ``frames`` (broadcast against ``rows[0]``)."""
        self.kernel(rows, None if self.held else _parameter(frames, rows[0], rows[1]), out)

    # -- evaluating at points ----------------------------------------------------------------

    @property
    def spans(self) -> np.ndarray:
        """``h_j = t_{j+1} - t_j`` of every segment ``(N,)``, 0 at a track's last key."""
        if self._spans is None:
            self._spans = self.layout.segment_times(self.times)[0]
        return self._spans

    def segment_at(self, tracks, times) -> np.ndarray:
        """The segment (flat index of its first key) holding each ``(track, time)`` pair ``(P,)``.

        ``t_j <= t < t_{j+1}``; times before a track's first key give its first
        segment, times at or after its last key its last segment (a single-key
        track: its key), so that :meth:`evaluate` at those times clamps (or, for
        ``extrapolate=True``, extends the end segments' formulas).
        """
        tracks = np.asarray(tracks, dtype=np.intp)
        times = np.asarray(times, dtype=np.float64)
        layout = self.layout
        if self._global is None:
            # All tracks laid end to end on one increasing axis (each shifted to start one second
            # after the previous one ends), so that one search finds every pair's key.
            first = self.times[layout.first]
            spans = self.times[layout.last] - first
            start = np.zeros(layout.tracks)
            np.cumsum(spans[:-1] + 1.0, out=start[1:])
            shift = start - first
            self._global = (self.times + np.repeat(shift, layout.lengths), shift)
        axis, shift = self._global
        index = np.searchsorted(axis, times + shift[tracks], side="right") - 1
        first = layout.first[tracks]
        return np.clip(index, first, np.maximum(layout.last[tracks] - 1, first))

    def evaluate(self, segments, u=None, *, times=None, extrapolate: bool = False) -> np.ndarray:
        """Values of ``segments`` ``(P,)`` at parameters ``u`` in ``[0, 1]`` or at ``times`` ``(P,)``.

        Returns ``(P, width)``, the view of component planes ``(width, P)`` (so
        ``.T`` is C-contiguous). ``u`` is the fraction of the segment,
        ``(t - t_j) / h_j``; it is turned into the kernel's parameter exactly as
        :meth:`sample` turns a time (``u h_j`` is the time since ``t_j``). Before
        the segment's start the value is clamped to its start unless
        ``extrapolate``; beyond its end the segment's formula is extended, except
        for a held (STEP) segment, whose value from its end on is the next key
        (glTF: ``t >= t_{k+1}`` gives ``v_{k+1}``).
        """
        segments = np.asarray(segments, dtype=np.intp).reshape(-1)
        if (u is None) == (times is None):
            raise ValueError("give exactly one of `u` and `times`")
        if u is not None:
            u = np.broadcast_to(np.asarray(u, dtype=np.float64), segments.shape)
        else:
            times = np.broadcast_to(np.asarray(times, dtype=np.float64), segments.shape)
        if self.held:
            last = np.zeros(self.times.size + 1, dtype=bool)
            last[self.layout.last] = True
            if u is not None:
                after = np.asarray(u) >= 1.0
            else:
                after = np.asarray(times) >= self.times[np.minimum(segments + 1, self.times.size - 1)]
            segments = np.where(after & ~last[segments], segments + 1, segments)
        planes = np.empty((self.width, segments.size))
        for start in range(0, segments.size, POINT_BLOCK):
            part = slice(start, start + POINT_BLOCK)
            index = segments[part]
            rows = _gather(self.table, index)
            if self.held:
                self.kernel(rows, None, planes[:, part])
                continue
            if u is not None:
                elapsed = np.multiply(u[part], self.spans[index])
            else:
                elapsed = np.subtract(times[part], rows[0])
            if not extrapolate:
                np.maximum(elapsed, 0.0, out=elapsed)
            elapsed *= rows[1]
            self.kernel(rows, elapsed, planes[:, part])
        return planes.T

    def evaluate_times(self, tracks, times, extrapolate: bool = False) -> np.ndarray:
        """Values at ``(track, time)`` pairs ``(P,)``: ``(P, width)`` (see :meth:`segment_at`).

        Track ``i``'s values at its own times, e.g. a dense grid per track: the
        values :meth:`sample` gives, clamped outside the keys (``extrapolate``
        extends the first and last segments' formulas instead).
        """
        tracks = np.asarray(tracks, dtype=np.intp)
        times = np.asarray(times, dtype=np.float64)
        segments = self.segment_at(tracks, times)
        if not extrapolate:                               # after the last key: its constant segment
            last = self.layout.last[tracks]
            segments = np.where(times >= self.times[last], last, segments)
        return self.evaluate(segments, times=times, extrapolate=extrapolate)

    def derivative(self, segments, times, side, step: float = 1e-4) -> np.ndarray:
        """Time derivatives ``(P, width)`` of ``segments`` at ``times``, from the segment's own formula.

        Second-order finite differences with a step of ``step`` times the
        segment's duration: ``side`` ``(P,)`` -1 takes the left difference
        ``(3 f(t) - 4 f(t - δ) + f(t - 2δ)) / 2δ``, +1 the right one, 0 the
        central ``(f(t + δ) - f(t - δ)) / 2δ``; the formula is extended beyond
        the segment's ends, so at a key the two sides give the two one-sided
        derivatives of a curve with a corner there. Zero for single keys. For
        rotations (:attr:`unit`) neighbouring samples are put in the hemisphere
        of ``f(t)`` first.
        """
        segments = np.asarray(segments, dtype=np.intp)
        times = np.asarray(times, dtype=np.float64)
        side = np.broadcast_to(np.asarray(side), segments.shape)
        spans = self.spans[segments]
        delta = step * np.where(spans > 0, spans, 1.0)

        def at(offset):
            return self.evaluate(segments, times=times + offset * delta, extrapolate=True).T

        f0, fp, fm, fpp, fmm = at(0), at(1), at(-1), at(2), at(-2)
        if self.unit:
            fp, fm, fpp, fmm = (f * np.where(np.einsum("ij,ij->j", f, f0) < 0, -1.0, 1.0)
                                for f in (fp, fm, fpp, fmm))
        central = (fp - fm) / (2 * delta)
        right = (-3 * f0 + 4 * fp - fpp) / (2 * delta)
        left = (3 * f0 - 4 * fm + fmm) / (2 * delta)
        out = np.where(side < 0, left, np.where(side > 0, right, central))
        return np.where(spans > 0, out, 0.0).T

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
            self._run_kernel(block, frames[frame0:frame1], view[:, track0:track1, frame0:frame1])

        # np.repeat holds the GIL (np.take, below, releases it), so with short runs two threads
        # only take turns (measured 0.8-0.93x of one thread on W3's 15 samples per segment);
        # with long runs (REPEAT_THREAD_SAMPLES) the kernel, which releases it, dominates.
        if threads:
            blocks = _blocks(tracks, m, GATHER_BLOCKS * BLOCK_SAMPLES)
            _threads._run_chunks([lambda b=b: tile(*b) for b in blocks], m * tracks)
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
            self._run_kernel(block, frames[frame0:frame1], out[frame0:frame1, track0:track1].transpose(2, 1, 0))

        tiles = [(track0, min(track0 + block_tracks, tracks), frame0, min(frame0 + block_frames, m))
                 for track0 in range(0, tracks, block_tracks) for frame0 in range(0, m, block_frames)]
        _threads._run_chunks([lambda b=b: tile(*b) for b in tiles], m * tracks if threads else 0)


def _gather(table: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``np.take(table, index, axis=1)``; where ``index`` comes in runs of one column (many points
    of each segment, as keyframe reduction evaluates them), each column is repeated over its run."""
    if index.size > 64:
        change = np.flatnonzero(index[1:] != index[:-1]) + 1
        if change.size * 4 < index.size:
            starts = np.concatenate(([0], change))
            counts = np.diff(np.append(starts, index.size))
            return np.repeat(table[:, index[starts]], counts, axis=1)
    return np.take(table, index, axis=1)


def sorted_unique(values) -> np.ndarray:
    """The distinct values of a 1-D array, sorted: ``np.unique`` without its first call's import of
    ``numpy.ma`` (tens of milliseconds of a command's start-up)."""
    values = np.sort(np.asarray(values).reshape(-1))
    if values.size < 2:
        return values
    keep = np.empty(values.size, dtype=bool)
    keep[0] = True
    np.not_equal(values[1:], values[:-1], out=keep[1:])
    return values[keep]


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
    groups = sorted_unique(np.searchsorted(offsets, np.arange(0, size, BLOCK_KEYS), side="right") - 1)
    groups = np.append(groups, offsets.size - 1)

    def group(track0, track1):
        key0, key1 = offsets[track0], offsets[track1]
        layout = _Layout(offsets[track0:track1 + 1] - key0)
        found = build(table[:, key0:key1], layout, times[key0:key1], *(c[..., key0:key1] for c in columns),
                      **options)
        return found + key0

    long_arcs = _threads._run_chunks([lambda g=g: group(*g) for g in zip(groups[:-1], groups[1:])], size)
    return table, np.concatenate([np.zeros(0, dtype=np.intp)] + long_arcs)

