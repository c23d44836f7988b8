"""The key search: top-down refinement of many tracks at once (see :mod:`quatanim.reduce`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._log import get_logger
from ..curves import threads as _threads
from .error import _dot, _ranges, _segment_ids, _unique, _unit, error
from .played import Flat, Reference, candidate
from .settings import CHUNK_POINTS, MIN_SPLIT, REFINE_BAND, SUBDIVISION_LIMIT
from .storage import _Storage

logger = get_logger(__name__)


@dataclass
class _Result:
    """Per track: reduced keys and the error reached."""

    times: list[np.ndarray]
    values: list[np.ndarray]
    in_tangents: list[np.ndarray | None]
    out_tangents: list[np.ndarray | None]
    max_error: np.ndarray
    mean_error: np.ndarray
    constant: np.ndarray


class _Grid:
    """Fixed check points of every track: ``samples`` per knot interval (the knots included).

    Knots are the candidate key times (the original keys, or the frames of a
    bake). Arrays are flat over all tracks, sorted by (track, time); ``ref``
    holds the reference values ``(k, S)``.
    """

    def __init__(self, reference: Reference, knots: Flat, samples: int, primary: np.ndarray | None = None):
        k = knots
        per = np.where(k.last, 1, samples)
        owner = np.repeat(np.arange(k.times.size), per)
        m = np.arange(owner.size) - np.repeat(np.cumsum(per) - per, per)
        h = k.times[k.next] - k.times
        times = k.times[owner] + (m / samples) * h[owner]
        self.track = k.track[owner]
        self.time = times
        self.knot = m == 0
        # Knots tried first when splitting: all but a bake's frames (which come second).
        self.primary = self.knot & (True if primary is None else primary[owner])
        self.reference = reference
        if k.times.size == reference.times.size and np.array_equal(k.times, reference.times):
            # The knots are the keys (reduce): interval and parameter are known, no search.
            ends = np.flatnonzero(k.last[owner])
            self.j = owner.copy()
            self.j[ends] = np.maximum(owner[ends] - 1, reference.start[self.track[ends]])
            u = m / samples
            u[ends] = 1.0
            self.ref = reference.evaluate_at(self.j, u, times)
        else:
            self.j = reference.locate(self.track, times)
            self.ref = reference.evaluate(self.j, times)  # unit for rotations: every piece kind gives unit values
        self.glob = times + reference.shift[self.track]
        counts = np.bincount(self.track, minlength=k.count.size)
        self.stop = np.cumsum(counts)
        self.start = self.stop - counts

    def corner_at(self, points: np.ndarray) -> np.ndarray:
        """Whether each point is at an interior original key, where the curve may have a corner
        (tangents are one-sided there)."""
        j = self.j[points]
        return (self.time[points] == self.reference.times[j]) & (j > self.reference.start[self.track[points]])

    def key_at(self, points: np.ndarray) -> np.ndarray:
        """The original key at each point (its global index), or -1."""
        reference, j, time = self.reference, self.j[points], self.time[points]
        at_next = time == reference.times[reference.next[j]]
        return np.where(time == reference.times[j], j, np.where(at_next, reference.next[j], -1))

    def knots_only(self) -> "_Grid":
        """The grid of the knots alone (``samples=1``): this grid's points at the knots, whose
        values are the same (evaluated there once)."""
        grid = object.__new__(_Grid)
        at = np.flatnonzero(self.knot)
        for name in ("track", "time", "knot", "primary", "j", "glob"):
            setattr(grid, name, getattr(self, name)[at])
        grid.reference = self.reference
        grid.ref = np.ascontiguousarray(self.ref[:, at])
        counts = np.bincount(grid.track, minlength=self.start.size)
        grid.stop = np.cumsum(counts)
        grid.start = grid.stop - counts
        return grid

    def locate(self, track: np.ndarray, glob: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Index of the first point at or after each global time, and whether it is that time exactly."""
        pos = np.searchsorted(self.glob, glob, side="left")
        at = np.minimum(pos, self.glob.size - 1)
        return pos, (self.glob[at] == glob) & (self.track[at] == track)


def _vertex(t: np.ndarray, error: np.ndarray, i: np.ndarray) -> np.ndarray:
    """Time of the vertex of the parabola through the points ``i - 1``, ``i``, ``i + 1`` of ``(t, error)``,
    within ``[t[i - 1], t[i + 1]]`` (their midpoint when the three are collinear)."""
    t0, t1, t2 = t[i - 1], t[i], t[i + 1]
    e0, e1, e2 = error[i - 1], error[i], error[i + 1]
    d1, d2 = t1 - t0, t1 - t2
    denominator = d1 * (e1 - e2) - d2 * (e1 - e0)
    safe = np.abs(denominator) > 0
    vertex = t1 - 0.5 * (d1 * d1 * (e1 - e2) - d2 * d2 * (e1 - e0)) / np.where(safe, denominator, 1.0)
    return np.where(safe, np.clip(vertex, t0, t2), 0.5 * (t0 + t2))


class _Keys:
    """The kept keys of all tracks of one refinement, flat, sorted by (track, time)."""

    FIELDS = ("track", "time", "glob", "pos", "on_grid", "raw", "out", "stored", "tin", "tout", "sin", "sout",
              "done", "max", "mean")

    def __init__(self, **arrays):
        for name in self.FIELDS:
            setattr(self, name, arrays[name])

    def insert(self, at: np.ndarray, other: "_Keys") -> None:
        """Insert ``other``'s keys before the keys at the sorted indices ``at`` (as ``np.insert``),
        every field in one pass (the merged positions are computed once)."""
        n, m = self.track.size, other.track.size
        placed = at + np.arange(m)
        kept = np.ones(n + m, dtype=bool)
        kept[placed] = False
        kept = np.flatnonzero(kept)
        for name in self.FIELDS:
            old, new = getattr(self, name), getattr(other, name)
            if old is None:
                continue
            merged = np.empty((n + m,) + old.shape[1:], dtype=old.dtype)
            merged[kept] = old
            merged[placed] = new
            setattr(self, name, merged)

    def last_of_track(self) -> np.ndarray:
        last = np.ones(self.track.size, dtype=bool)
        last[:-1] = self.track[1:] != self.track[:-1]
        return last


class _Refiner:
    """Top-down refinement of many tracks of one kind (rotation or vector) and one output mode.

    Two stages share one loop (see the module docstring): first on the knots
    alone (each check is an original key), then on the dense grid plus evenly
    spaced points of every kept segment, starting from the first stage's keys.
    """

    def __init__(self, reference: Reference, mode: str, tolerance: np.ndarray, storage: _Storage,
                 samples: int, segment_samples: int, knots: list[np.ndarray] | None = None,
                 snap: bool = False, discover: bool = False, secondary: list[np.ndarray | None] | None = None):
        self.ref = reference
        self.on_settled: Callable[[float], None] | None = None  # seconds of curve checked, for progress
        self.snap = snap
        self.discover = discover
        self.discovered: list[tuple[int, float]] = []
        self.mode = mode
        self.rotation = reference.rotation
        self.tol = np.asarray(tolerance, dtype=np.float64)
        self.storage = storage
        knots = knots if knots is not None else [reference.times[a:b] for a, b in zip(reference.start, reference.stop)]
        self.knots = Flat(knots)
        primary = None
        if secondary is not None:
            primary = np.concatenate([~np.isin(k, np.setdiff1d(sec, reference.times[a:b])) if sec is not None
                                      else np.ones(k.size, dtype=bool)
                                      for k, sec, a, b in zip(knots, secondary, reference.start, reference.stop)])
        if mode == "step":  # piecewise constant against piecewise constant: the knots are exact checks
            self.coarse = _Grid(reference, self.knots, 1, primary)
            self.fine, self.segment_samples = self.coarse, 0
        else:
            self.fine = _Grid(reference, self.knots, max(int(samples), 1), primary)
            self.coarse = self.fine.knots_only()
            self.segment_samples = max(int(segment_samples), 0)

    # -- keys --------------------------------------------------------------------------------

    def _new_keys(self, grid: _Grid, track: np.ndarray, time: np.ndarray, source: np.ndarray) -> _Keys:
        """Keys at ``time`` on ``track``; ``source`` = index of each in ``grid``, or -1 for other times."""
        on = source >= 0
        src = np.where(on, source, 0)
        glob = time + self.ref.shift[track]
        j = np.where(on, grid.j[src], self.ref.locate(track, time))
        raw = grid.ref[:, src].copy()
        off = ~on
        if off.any():
            raw[:, off] = self.ref.evaluate(j[off], time[off])
        if self.rotation:
            raw = _unit(raw)
        tin = tout = None                  # tangents: cubic only
        if self.mode == "cubic":
            first = time <= self.ref.times[self.ref.start[track]]
            end = time >= self.ref.times[self.ref.stop[track] - 1]
            corner = on & grid.corner_at(src) & ~first & ~end
            side_in = np.where(first, 1, np.where(end | corner, -1, 0))
            side_out = np.where(end, -1, np.where(first | corner, 1, 0))
            tin = self.ref.derivative(np.where(corner, j - 1, j), time, side_in)
            tout = self.ref.derivative(j, time, side_out)
            if self.rotation:  # tangent to the sphere at the (unit) key
                tin = tin - raw * _dot(tin, raw)
                tout = tout - raw * _dot(tout, raw)
            tin = self.storage.clamp(tin, self.rotation)
            tout = self.storage.clamp(tout, self.rotation)
            tin, tout = tin.T, tout.T
        raw = raw.T
        out = raw
        if self.mode != "cubic":  # a key at an original key is that key, exactly as the input stores it
            key = np.where(on, grid.key_at(src), -1)
            same = key >= 0
            if same.any():
                out = raw.copy()
                out[same] = self.ref.given[key[same]]
        n = time.size
        pos, at = self.grid.locate(track, glob)
        return _Keys(
            track=track, time=time, glob=glob, pos=pos, on_grid=at, raw=raw, out=out,
            stored=self.storage.values(out, self.rotation, self.mode == "cubic"), tin=tin, tout=tout,
            sin=None if tin is None else self.storage.tangents(tin, self.rotation),
            sout=None if tout is None else self.storage.tangents(tout, self.rotation),
            done=np.zeros(n, dtype=bool), max=np.zeros(n), mean=np.zeros(n),
        )

    def _initial_keys(self, starts: list[np.ndarray]) -> _Keys:
        counts = np.array([s.size for s in starts], dtype=np.int64)
        track = _segment_ids(counts)
        time = np.concatenate(starts) if starts else np.zeros(0)
        grid = self.fine
        pos, at = grid.locate(track, time + self.ref.shift[track])
        return self._new_keys(grid, track, time, np.where(at, np.minimum(pos, grid.glob.size - 1), -1))

    # -- the output curve and errors ------------------------------------------------------------

    def _error(self, reference: np.ndarray, output: np.ndarray) -> np.ndarray:
        return error(reference, output, self.rotation)

    def _pieces(self, keys: _Keys, a: np.ndarray):
        """The output curve of segments ``a -> a + 1`` as played: ``play(seg, u)`` on segment ``a[seg]``."""
        return candidate(self.mode, self.rotation, keys.time, keys.track, keys.stored, keys.sin, keys.sout, a)

    # -- the loop ------------------------------------------------------------------------------

    def run(self, required: list[np.ndarray | None] | None = None) -> _Result:
        """Refine every track; ``required[i]`` are key times track ``i`` starts from (then never collapsed)."""
        ntracks = self.knots.count.size
        fine = self.fine
        required = list(required) if required is not None else [None] * ntracks
        free = np.array([r is None for r in required], dtype=bool)
        # Constant channels: every check value within tolerance of the first one (as stored). The knots
        # are fine-grid points, so a track with a knot off its first value is not constant: only the
        # others are checked on the whole fine grid.
        held = self.storage.values(fine.ref[:, fine.start].T, self.rotation, self.mode == "cubic").T
        if self.rotation:
            held = _unit(held)
        coarse = self.coarse
        e = self._error(coarse.ref, held[:, coarse.track])
        maybe = (np.maximum.reduceat(e, coarse.start) <= self.tol) & free
        const_max = np.zeros(ntracks)
        const_mean = np.zeros(ntracks)
        if maybe.any():
            points = _ranges(fine.start[maybe], (fine.stop - fine.start)[maybe])
            e = self._error(fine.ref[:, points], held[:, fine.track[points]])
            starts = np.cumsum((fine.stop - fine.start)[maybe]) - (fine.stop - fine.start)[maybe]
            const_max[maybe] = np.maximum.reduceat(e, starts)
            const_mean[maybe] = np.add.reduceat(e, starts) / np.maximum((fine.stop - fine.start)[maybe], 1)
        constant = (const_max <= self.tol) & maybe
        starts = []
        for i in range(ntracks):  # initial key times per track: both ends, or the required ones
            if constant[i]:
                starts.append(np.zeros(0))
            elif required[i] is not None:
                starts.append(np.asarray(required[i], dtype=np.float64))
            else:
                starts.append(_unique(fine.time[[fine.start[i], fine.stop[i] - 1]]))
        self.grid = fine
        keys = self._initial_keys(starts)
        iterations = 0
        stages = ((self.coarse, 0), (self.fine, self.segment_samples))
        if self.coarse is not self.fine and not self.snap:
            self.grid = self.coarse
            pos, on = self.coarse.locate(keys.track, keys.glob)
            if on.all():                 # every key on a knot: the coarse stage on a mask of the knots
                keys, iterations = self._coarse_on_knots(keys, pos)
                stages = stages[1:]
        for grid, samples in stages:
            self.grid = grid
            keys.pos, keys.on_grid = grid.locate(keys.track, keys.glob)
            keys.done[:] = keys.last_of_track()
            while True:
                a = np.flatnonzero(~keys.done)
                if a.size == 0:
                    break
                iterations += 1
                self._iterate(grid, samples, keys, a, grid is self.fine)
            if grid is self.fine:
                break
        logger.debug("refined %d tracks in %d iterations", ntracks, iterations)
        return self._collect(keys, constant, const_max, const_mean)

    def _coarse_on_knots(self, keys: _Keys, pos: np.ndarray) -> tuple[_Keys, int]:
        """The coarse stage when every key is a knot: the same decisions as :meth:`_iterate` on the
        coarse grid, with the kept keys a mask of the knots (nothing is inserted: each key's fields
        go to its knot's row) and the segments the runs between kept knots of a track."""
        grid = self.coarse
        size = grid.time.size
        keep = np.zeros(size, dtype=bool)
        done = np.zeros(size, dtype=bool)
        worst_at, mean_at = np.zeros(size), np.zeros(size)
        rows = {}
        for name in ("raw", "out", "stored", "tin", "tout", "sin", "sout"):
            value = getattr(keys, name)
            if value is not None:
                rows[name] = np.zeros((size,) + value.shape[1:])
                rows[name][pos] = value
        keep[pos] = True
        iterations = 0
        while True:
            order = np.flatnonzero(keep)
            track = grid.track[order]
            same = track[1:] == track[:-1]               # consecutive kept knots of one track: a segment
            where = np.flatnonzero(same & ~done[order[:-1]])
            if where.size == 0:
                break
            iterations += 1
            a, b = order[where], order[where + 1]
            play = candidate(self.mode, self.rotation, grid.time, grid.track, rows["stored"], rows.get("sin"),
                             rows.get("sout"), where, order)
            worst, mean, violate, pick = self._check_runs_chunked(grid, a, b, play)
            passed = ~violate
            done[a[passed]] = True
            worst_at[a[passed]] = worst[passed]
            mean_at[a[passed]] = mean[passed]
            if self.on_settled is not None:
                self.on_settled(float(np.sum(grid.time[b[passed]] - grid.time[a[passed]])))
            if not violate.any():
                continue
            new = pick[violate]
            added = self._new_keys(grid, grid.track[new], grid.time[new], new)
            for name, array in rows.items():
                array[new] = getattr(added, name)
            keep[new] = True
            if self.mode == "squad":  # the neighbours' inner control points change: check them again
                before = where[violate] - 1
                before = before[(before >= 0) & same[np.maximum(before, 0)]]
                done[order[before]] = False
                after = where[violate] + 1
                after = after[(after < same.size) & same[np.minimum(after, same.size - 1)]]
                done[order[after]] = False
        order = np.flatnonzero(keep)
        fields = {name: array[order] for name, array in rows.items()}
        result = _Keys(track=grid.track[order], time=grid.time[order], glob=grid.glob[order],
                       pos=order, on_grid=np.ones(order.size, dtype=bool), done=done[order],
                       max=worst_at[order], mean=mean_at[order],
                       **{name: fields.get(name) for name in ("raw", "out", "stored", "tin", "tout", "sin", "sout")})
        return result, iterations

    def _check_runs_chunked(self, grid: _Grid, a: np.ndarray, b: np.ndarray, play):
        """:meth:`_check_runs` of the segments between knots ``a`` and ``b``, in chunks of about
        :data:`CHUNK_POINTS` points shared between threads (results as in one call)."""
        ends = np.cumsum(b - a - 1)
        cuts = np.searchsorted(ends, np.arange(CHUNK_POINTS, int(ends[-1]), CHUNK_POINTS), side="left") + 1 \
            if ends.size and ends[-1] > CHUNK_POINTS else np.zeros(0, dtype=np.int64)
        bounds = _unique(np.concatenate(([0], cuts, [a.size])))

        def part(i, j):
            return self._check_runs(grid, a[i:j] + 1, b[i:j] - a[i:j] - 1, grid.time[a[i:j]], grid.time[b[i:j]],
                                    grid.track[a[i:j]], lambda seg, u: play(seg + i, u))

        parts = _threads._run_chunks([lambda i=i, j=j: part(i, j) for i, j in zip(bounds[:-1], bounds[1:]) if j > i],
                                     int(ends[-1]) if ends.size else 0)
        return tuple(np.concatenate(x) for x in zip(*parts))

    def _check_runs(self, grid: _Grid, lo: np.ndarray, counts: np.ndarray, ta: np.ndarray, tb: np.ndarray,
                    track: np.ndarray, play):
        """Segments from ``ta`` to ``tb`` checked at the grid points ``lo … lo + counts - 1`` (the knots
        strictly inside): per segment the worst and mean error, whether to split, and where.

        The same decisions as the general :meth:`_check` (whose split score ranks primary knots over
        the bound by their error: the split goes at the first worst knot), in contiguous runs: one
        gather of the reference values, one evaluation of the candidate ``play``, reductions per segment.
        """
        nseg = lo.size
        worst, mean = np.zeros(nseg), np.zeros(nseg)
        violate = np.zeros(nseg, dtype=bool)
        pick = np.zeros(nseg, dtype=np.int64)
        some = counts > 0
        if some.any():
            h = tb - ta
            inner = _ranges(lo, counts)
            seg = _segment_ids(counts)
            u = (grid.time[inner] - ta[seg]) / h[seg]
            error = self._error(grid.ref[:, inner], play(seg, u))
            starts = (np.cumsum(counts) - counts)[some]
            worst[some] = np.maximum.reduceat(error, starts)
            mean[some] = np.add.reduceat(error, starts) / counts[some]
            first = np.where(error == worst[seg], np.arange(error.size), error.size)
            pick[some] = inner[np.minimum.reduceat(first, starts)]
            splittable = h > MIN_SPLIT * np.maximum(1.0, np.abs(tb))
            violate = some & (worst > self.tol[track]) & splittable
        return worst, mean, violate, pick

    def _iterate(self, grid: _Grid, samples: int, keys: _Keys, a: np.ndarray, fine: bool) -> None:
        """Check the segments ``a -> a + 1`` (in chunks of about :data:`CHUNK_POINTS` points), split the bad ones."""
        b = a + 1
        lo = keys.pos[a] + keys.on_grid[a]
        size = np.maximum(keys.pos[b] - lo, 0) + (samples + 2 if fine else 0)
        ends = np.cumsum(size)
        cuts = np.searchsorted(ends, np.arange(CHUNK_POINTS, int(ends[-1]), CHUNK_POINTS), side="left") + 1
        bounds = _unique(np.concatenate(([0], cuts, [a.size])))
        if self.snap:
            check = self._check
        elif fine:
            def check(grid_, samples_, keys_, a_, fine_):
                return self._check_dense(grid_, samples_, keys_, a_)
        else:
            def check(grid_, samples_, keys_, a_, fine_):
                return self._check_knots(grid_, keys_, a_)
        # chunks are independent (NumPy releases the GIL in their array passes): shared between threads
        parts = _threads._run_chunks([lambda i=i, j=j: check(grid, samples, keys, a[i:j], fine)
                                      for i, j in zip(bounds[:-1], bounds[1:]) if j > i], int(ends[-1]))
        worst, mean, violate, pick_t, pick_source, pick_knot = (np.concatenate(x) for x in zip(*parts))
        track = keys.track[a]
        if fine and self.discover and violate.any():
            # A split at a point that is not a candidate: make it one and refine the track again
            # from scratch (see _run), so that every key of the result is a candidate's.
            odd = violate & ~pick_knot
            if odd.any():
                self.discovered.extend(zip(track[odd].tolist(), pick_t[odd].tolist()))
                restart = np.zeros(self.knots.count.size, dtype=bool)
                restart[track[odd]] = True
                keys.done |= restart[keys.track]
                violate &= ~restart[track]
        passed = ~violate
        keys.done[a[passed]] = True
        keys.max[a[passed]] = worst[passed]
        keys.mean[a[passed]] = mean[passed]
        if self.on_settled is not None:
            self.on_settled(float(np.sum(keys.time[b[passed]] - keys.time[a[passed]])))
        if not violate.any():
            return
        new = self._new_keys(grid, track[violate], pick_t[violate], pick_source[violate])
        if self.mode == "squad":  # the neighbours' inner control points change: check them again
            last = keys.last_of_track()
            before_a = a[violate] - 1
            before_a = before_a[(before_a >= 0) & ~last[np.maximum(before_a, 0)]]
            keys.done[before_a] = False
            after = b[violate]
            keys.done[after[~last[after]]] = False
        keys.insert(b[violate], new)

    def _check_knots(self, grid: _Grid, keys: _Keys, a: np.ndarray):
        """The coarse stage's :meth:`_check` when every check point is a primary knot (no bake):
        the knots strictly inside each segment ``a -> a + 1`` (see :meth:`_check_runs`)."""
        b = a + 1
        lo = keys.pos[a] + keys.on_grid[a]
        counts = np.maximum(keys.pos[b] - lo, 0)
        worst, mean, violate, pick = self._check_runs(grid, lo, counts, keys.time[a], keys.time[b], keys.track[a],
                                                      self._pieces(keys, a))
        return worst, mean, violate, grid.time[pick], np.where(violate, pick, -1), grid.knot[pick]

    def _segments(self, keys: _Keys, a: np.ndarray):
        """Segments ``a -> a + 1``: end index, count, start and end times, durations, tracks,
        tolerances, and the grid points strictly inside (counts, flat indices, segment of each)."""
        b = a + 1
        ta, tb = keys.time[a], keys.time[b]
        track = keys.track[a]
        lo = keys.pos[a] + keys.on_grid[a]
        counts = np.maximum(keys.pos[b] - lo, 0)
        return b, a.size, ta, tb, tb - ta, track, self.tol[track], counts, _ranges(lo, counts), _segment_ids(counts)

    def _check_dense(self, grid: _Grid, samples: int, keys: _Keys, a: np.ndarray):
        """The fine stage's :meth:`_check` (no bake): the same points, errors and decisions, computed
        by group (keys, grid points, evenly spaced points) and merged into time order as 1-D arrays;
        per-segment reductions run over contiguous runs (``reduceat``) instead of ``ufunc.at``."""
        b, nseg, ta, tb, h, track, tol, counts, inner, inner_seg = self._segments(keys, a)
        m = samples
        size = counts + m + 2
        offset = np.cumsum(size) - size
        total = int(offset[-1] + size[-1])
        first, last = offset, offset + size - 1
        play = self._pieces(keys, a)
        segments = np.arange(nseg)
        # time order inside a segment: key, then grid points and evenly spaced points merged, then key
        rank = np.arange(inner.size) - np.repeat(np.cumsum(counts) - counts, counts)
        u_inner = (grid.time[inner] - ta[inner_seg]) / h[inner_seg]
        before = np.zeros(inner.size, dtype=np.int64)
        if m:
            # evenly spaced points strictly before each grid point, as the composite keys
            # 2 s + u (segment, then time) of the general path order them
            composite = 2.0 * inner_seg + u_inner
            base = 2.0 * inner_seg
            before = np.clip(np.ceil(u_inner * (m + 1)).astype(np.int64) - 1, 0, m)
            for _ in range(2):
                before += (before < m) & (base + (before + 1) / (m + 1) < composite)
            for _ in range(2):
                before -= (before > 0) & (base + before / (m + 1) >= composite)
        at = offset[inner_seg] + 1 + rank + before
        error = np.empty(total)
        t = np.empty(total)
        source = np.full(total, -1, dtype=np.int64)
        error[first] = self._error(keys.raw[a].T, play(segments, np.zeros(nseg)))
        error[last] = self._error(keys.raw[b].T, play(segments, (tb - ta) / h))
        t[first], t[last] = ta, tb
        source[first] = source[last] = -2                 # keys already: never inserted again
        error[at] = self._error(grid.ref[:, inner], play(inner_seg, u_inner))
        t[at] = grid.time[inner]
        source[at] = inner
        if m:
            seg_u = np.repeat(segments, m)
            k = np.tile(np.arange(1, m + 1), nseg)
            # grid points before each evenly spaced point: those with fewer evenly spaced points before them
            histogram = np.bincount(inner_seg * (m + 1) + before, minlength=nseg * (m + 1)).reshape(nseg, m + 1)
            grid_before = np.cumsum(histogram, axis=1)[seg_u, k - 1]
            t_u = ta[seg_u] + (k / (m + 1)) * h[seg_u]
            at_u = offset[seg_u] + k + grid_before
            t[at_u] = t_u
            reference = self.ref.evaluate(self.ref.locate(track[seg_u], t_u), t_u)
            error[at_u] = self._error(reference, play(seg_u, (t_u - ta[seg_u]) / h[seg_u]))
        worst = np.maximum.reduceat(error, offset)
        step = np.zeros(total)                             # time-weighted mean (trapezoids)
        step[:-1] = 0.5 * (error[1:] + error[:-1]) * np.diff(t)
        step[last] = 0.0
        mean = np.add.reduceat(step, offset) / h
        # parabolic refinement of every interior local maximum near the tolerance
        tol_at = np.repeat(tol, size)
        interior = np.ones(total, dtype=bool)
        interior[first] = interior[last] = False
        i = np.flatnonzero(interior)
        i = i[(error[i] >= error[i - 1]) & (error[i] >= error[i + 1]) & (error[i] > (1.0 - REFINE_BAND) * tol_at[i])]
        vs = np.repeat(segments, size)[i]
        vertex = _vertex(t, error, i)
        extra = np.zeros(0)
        if i.size:
            reference = self.ref.evaluate(self.ref.locate(track[vs], vertex), vertex)
            extra = self._error(reference, play(vs, (vertex - ta[vs]) / h[vs]))
            np.maximum.at(worst, vs, extra)
        # split point: the worst violating primary knot, then knot, then any other point (as _check)
        largest = max(float(error.max()), float(extra.max()) if extra.size else 0.0)
        ends = source == -2
        on_grid = np.maximum(source, 0)
        rank_of = np.where(source >= 0, 2.0 + grid.primary[on_grid], 1.0)   # knots are primary or not
        rank_of = np.where((source >= 0) & ~grid.knot[on_grid], 1.0, rank_of)
        score = np.where(error > tol_at, rank_of, 0.0) * (1.0 + largest) + error
        score[ends] = -1.0
        best = np.maximum.reduceat(score, offset)
        extra_score = np.where(extra > tol[vs], 1.0, 0.0) * (1.0 + largest) + extra
        if extra.size:
            np.maximum.at(best, vs, extra_score)
        hit = (score == np.repeat(best, size)) & (score >= 0)
        pick = np.minimum.reduceat(np.where(hit, np.arange(total), total), offset)
        chosen_t, chosen_source = np.zeros(nseg), np.full(nseg, -2, dtype=np.int64)
        found = pick < total
        chosen_t[found], chosen_source[found] = t[pick[found]], source[pick[found]]
        if extra.size:                                     # no main point is the best: the first vertex that is
            wanted = (extra_score == best[vs]) & (extra_score >= 0) & ~found[vs]
            first_extra = np.full(nseg, extra.size)
            np.minimum.at(first_extra, vs[wanted], np.flatnonzero(wanted))
            use = first_extra < extra.size
            chosen_t[use], chosen_source[use] = vertex[first_extra[use]], -1
            found |= use
        chosen_knot = (chosen_source >= 0) & grid.knot[np.maximum(chosen_source, 0)]
        inside = np.maximum.reduceat(np.where(ends, 0.0, error), offset)
        if extra.size:
            np.maximum.at(inside, vs, extra)
        violate = (inside > tol) & found & (chosen_source != -2) & (h > MIN_SPLIT * np.maximum(1.0, np.abs(tb)))
        limited = np.flatnonzero(violate & ~chosen_knot)
        if limited.size:  # between candidates, subdivide an original key interval at most SUBDIVISION_LIMIT times
            interval = np.full(limited.size, np.inf)
            lo_t = ta[limited]
            for where in (ta[limited], tb[limited], chosen_t[limited]):  # the shortest original interval touched
                for probe in (where, np.maximum(where - 1e-9 * np.maximum(1.0, np.abs(where)), lo_t)):
                    inverse = self.ref.inverse_h[self.ref.locate(track[limited], probe)]
                    interval = np.minimum(interval, np.where(inverse > 0, 1.0 / np.where(inverse > 0, inverse, 1.0),
                                                             np.inf))
            violate[limited] &= h[limited] * SUBDIVISION_LIMIT >= interval
        return worst, mean, violate, chosen_t, chosen_source, chosen_knot

    def _check(self, grid: _Grid, samples: int, keys: _Keys, a: np.ndarray, fine: bool):
        """Errors of the segments ``a -> a + 1``: per segment the worst and mean error, whether to split, where.

        Coarse stage (``fine=False``): the grid points strictly inside. Fine stage:
        the segment's two keys (their stored values are checked too), the grid
        points inside and ``samples`` evenly spaced points, in time order; then
        every local maximum within :data:`REFINE_BAND` of the tolerance is
        refined by evaluating the error again at the vertex of the parabola
        through it and its two neighbours.
        """
        b, nseg, ta, tb, h, track, tol, counts, inner, inner_seg = self._segments(keys, a)
        m = samples if fine else 0
        ends = 2 if fine else 0
        size = counts + m + ends
        offset = np.cumsum(size) - size
        total = int(size.sum())
        t = np.empty(total)
        seg = np.repeat(np.arange(nseg), size)
        source = np.full(total, -1, dtype=np.int64)
        knot = np.zeros(total, dtype=bool)
        primary = np.zeros(total, dtype=bool)
        reference = np.empty((self.ref.width, total))
        # Positions in time order within each segment.
        rank = np.arange(inner.size) - np.repeat(np.cumsum(counts) - counts, counts)
        u_inner = (grid.time[inner] - ta[inner_seg]) / h[inner_seg]
        composite = 2.0 * inner_seg + u_inner             # increasing: segment, then time
        if m:
            seg_u = np.repeat(np.arange(nseg), m)
            k = np.tile(np.arange(1, m + 1), nseg)
            composite_u = 2.0 * seg_u + k / (m + 1)
            # uniform points before each grid point (strictly), grid points before each uniform point
            before = np.searchsorted(composite_u, composite, side="left") - m * inner_seg
            grid_before = np.searchsorted(composite, composite_u, side="right") - (np.cumsum(counts) - counts)[seg_u]
        else:
            before = 0
        at = offset[inner_seg] + (1 if fine else 0) + rank + before
        t[at] = grid.time[inner]
        source[at] = inner
        knot[at] = grid.knot[inner]
        primary[at] = grid.primary[inner]
        reference[:, at] = grid.ref[:, inner]
        if fine:
            first, last = offset, offset + size - 1
            t[first], t[last] = ta, tb
            source[first] = source[last] = -2          # keys already: never inserted again
            reference[:, first] = keys.raw[a].T
            reference[:, last] = keys.raw[b].T
        if m:
            t_u = ta[seg_u] + (k / (m + 1)) * h[seg_u]
            at_u = offset[seg_u] + 1 + (k - 1) + grid_before
            t[at_u] = t_u
            ref_u = self.ref.evaluate(self.ref.locate(track[seg_u], t_u), t_u)
            reference[:, at_u] = ref_u
        pieces = self._pieces(keys, a)
        error = self._error(reference, pieces(seg, (t - ta[seg]) / h[seg])) if total else np.zeros(0)

        if total:
            starts = offset[size > 0]
            worst = np.zeros(nseg)
            worst[size > 0] = np.maximum.reduceat(error, starts)
        else:
            worst = np.zeros(nseg)
        if fine:  # time-weighted mean (trapezoids)
            area = np.zeros(nseg)
            pair = seg[1:] == seg[:-1]
            np.add.at(area, seg[1:][pair], 0.5 * (error[1:] + error[:-1])[pair] * np.diff(t)[pair])
            mean = area / h
        else:
            mean = np.bincount(seg, weights=error, minlength=nseg) / np.maximum(np.bincount(seg, minlength=nseg), 1)

        extra_t = extra_seg = extra_error = None
        if fine and total > 2:
            # Parabolic refinement of every interior local maximum near the tolerance.
            mid = np.arange(1, total - 1)
            interior = (seg[mid] == seg[mid - 1]) & (seg[mid] == seg[mid + 1])
            e0, e1, e2 = error[mid - 1], error[mid], error[mid + 1]
            peak = interior & (e1 >= e0) & (e1 >= e2) & (e1 > (1.0 - REFINE_BAND) * tol[seg[mid]])
            i = mid[peak]
            if i.size:
                vertex = _vertex(t, error, i)
                vs = seg[i]
                ref_v = self.ref.evaluate(self.ref.locate(track[vs], vertex), vertex)
                extra_error = self._error(ref_v, pieces(vs, (vertex - ta[vs]) / h[vs]))
                extra_t, extra_seg = vertex, vs
                np.maximum.at(worst, vs, extra_error)

        # Split point: the worst violating knot (original key or discovered; a bake's frames second),
        # else the worst violating point.
        if extra_t is not None:
            t = np.concatenate([t, extra_t])
            seg = np.concatenate([seg, extra_seg])
            error = np.concatenate([error, extra_error])
            source = np.concatenate([source, np.full(extra_t.size, -1)])
            knot = np.concatenate([knot, np.zeros(extra_t.size, dtype=bool)])
            primary = np.concatenate([primary, np.zeros(extra_t.size, dtype=bool)])
        over = error > tol[seg]
        # original keys first (a bake's frames next), then any other point
        priority = np.where(over, np.where(primary, 3.0, np.where(knot, 2.0, 1.0)), 0.0)
        score = priority * (1.0 + (error.max() if error.size else 0.0)) + error
        score[source == -2] = -1.0
        best = np.full(nseg, -1.0)
        np.maximum.at(best, seg, score)
        hit = np.flatnonzero((score == best[seg]) & (score >= 0))
        pick = np.full(nseg, t.size)
        np.minimum.at(pick, seg[hit], hit)
        # Baking (``snap``): no knot over the bound but some point is: split at the knot nearest to
        # that point, if any, so that keys stay on the frames wherever they can.
        if self.snap and t.size:
            chosen = np.minimum(pick, t.size - 1)
            nearest = (pick < t.size) & ~knot[chosen] & (best > 0)
            if nearest.any() and knot.any():
                k_idx = np.flatnonzero(knot)
                k_seg = seg[k_idx]
                distance = np.abs(t[k_idx] - t[chosen][k_seg])
                closest = np.full(nseg, np.inf)
                np.minimum.at(closest, k_seg, distance)
                winner = k_idx[distance == closest[k_seg]]
                first_winner = np.full(nseg, t.size)
                np.minimum.at(first_winner, seg[winner], winner)
                use = nearest & (first_winner < t.size)
                pick = np.where(use, first_winner, pick)

        splittable = h > MIN_SPLIT * np.maximum(1.0, np.abs(tb))
        if t.size:  # between candidates, subdivide an original key interval at most SUBDIVISION_LIMIT times
            chosen = np.minimum(pick, t.size - 1)
            interval = np.full(nseg, np.inf)
            for where in (ta, tb, t[chosen]):  # the shortest original interval the segment touches
                j = self.ref.locate(track, where)
                inverse = self.ref.inverse_h[j]
                interval = np.minimum(interval, np.where(inverse > 0, 1.0 / np.where(inverse > 0, inverse, 1.0), np.inf))
                j = self.ref.locate(track, np.maximum(where - 1e-9 * np.maximum(1.0, np.abs(where)), ta))
                inverse = self.ref.inverse_h[j]
                interval = np.minimum(interval, np.where(inverse > 0, 1.0 / np.where(inverse > 0, inverse, 1.0), np.inf))
            splittable &= knot[chosen] | (h * SUBDIVISION_LIMIT >= interval)
        # Only a point inside can be fixed by a split (a stored key's own error cannot).
        inside = np.zeros(nseg)
        np.maximum.at(inside, seg, np.where(source == -2, 0.0, error))
        violate = (inside > tol) & splittable & (pick < t.size)
        chosen = np.minimum(pick, max(t.size - 1, 0))
        if t.size == 0:
            empty = np.zeros(nseg)
            return worst, mean, np.zeros(nseg, dtype=bool), empty, np.full(nseg, -1), np.zeros(nseg, dtype=bool)
        violate &= source[chosen] != -2
        return worst, mean, violate, t[chosen], source[chosen], knot[chosen]

    def _collect(self, keys: _Keys, constant, const_max, const_mean) -> _Result:
        ntracks = self.knots.count.size
        counts = np.bincount(keys.track, minlength=ntracks)
        stop = np.cumsum(counts)
        start = stop - counts
        inside = ~keys.last_of_track()
        seg_h = np.zeros(keys.time.size)
        seg_h[:-1] = np.where(inside[:-1], keys.time[1:] - keys.time[:-1], 0.0)
        max_error = const_max.copy()
        mean_error = const_mean.copy()
        present = counts > 0
        if keys.time.size:
            max_error[present] = np.maximum.reduceat(np.where(inside, keys.max, 0.0), start[present])
            weighted = np.add.reduceat(keys.mean * seg_h, start[present])
            span = np.add.reduceat(seg_h, start[present])
            mean_error[present] = np.where(span > 0, weighted / np.where(span > 0, span, 1.0), 0.0)
        raw = keys.out
        cubic = self.mode == "cubic"
        fine = self.fine
        times, values, tins, touts = [], [], [], []
        for i in range(ntracks):  # the output arrays of each track (one slice each)
            if constant[i]:
                s0, s1 = fine.start[i], fine.stop[i] - 1
                value = fine.ref[:, s0]
                key = int(fine.key_at(np.array([s0]))[0])
                if not cubic and key >= 0:
                    value = self.ref.given[key]
                ends = _unique(fine.time[[s0, s1]])
                times.append(ends)
                values.append(np.tile(value, (ends.size, 1)))
                tins.append(np.zeros_like(values[-1]) if cubic else None)
                touts.append(np.zeros_like(values[-1]) if cubic else None)
                continue
            sl = slice(start[i], stop[i])
            times.append(keys.time[sl].copy())
            values.append(raw[sl].copy())
            tins.append(keys.tin[sl].copy() if cubic else None)
            touts.append(keys.tout[sl].copy() if cubic else None)
        return _Result(times, values, tins, touts, max_error, mean_error, constant)

