"""What moves, node by node, without drawing: the plot grid, angular speed, hierarchy order, per-pixel strips.

No matplotlib here. Everything is played through the curve engine
(:func:`quatanim.resample.play_tracks`) and measured with
:func:`quatanim.quat.angle`; nothing here builds or evaluates a curve itself.

- :func:`sample_times`: the grid every picture is drawn on (each key interval split
  into equal steps, every key time on it).
- :func:`angular_speed`: ``|ω| = angle(q_k, q_{k+1}) / (t_{k+1} - t_k)`` over a grid.
- :func:`node_order`: rows in hierarchy order (parents before children), with depths.
- :func:`pixel_extremes`: per pixel column, the smallest and largest value of a curve
  drawn through samples, so a strip of 100,000 frames is drawn from a few hundred
  columns without losing a spike.
- :func:`interval_extremes`: the same for values that hold over intervals (the mean
  angular speed between two samples), so a jump at a key stays at the key.
- :func:`node_motion`: per rotation track, the per-pixel extremes of its angular speed
  and its total rotation, in bounded memory (a few tracks per pass);
  :func:`most_moving` the track that turns most.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..quat import angle
from .common import DEFAULTS

#: Samples per key interval at least, so that dense keys (mocap) are still drawn between keys.
SAMPLES_PER_INTERVAL = 16
#: Upper bound of the samples drawn per curve (10,000 keys x 16 = 160,000 fits).
MAX_SAMPLES = 200_000
#: Samples per key interval at least on an overview's grid (its strips need pixels, not smooth lines).
OVERVIEW_SAMPLES_PER_INTERVAL = 4
#: Samples (grid times x tracks) played or reduced at once by :func:`node_motion` and
#: :func:`strips_of`: bounds their memory (about 160 bytes per sample at the peak).
PASS_SAMPLES = 400_000
#: A STEP key turning faster than this (°/s over its jump) is a jump, drawn as "no value".
JUMP = 1e-9
#: Depth beyond which a row's label is indented no further.
MAX_DEPTH = 16


def window_of(tracks, start=None, end=None) -> tuple[float, float]:
    """The time range shown: ``[start, end]``, by default the keys' range of ``tracks``."""
    first = min(float(t.times[0]) for t in tracks)
    last = max(float(t.times[-1]) for t in tracks)
    lo = first if start is None else float(start)
    hi = last if end is None else float(end)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(f"expected a finite time window, got {lo:g} to {hi:g} s")
    if lo >= hi and not (start is None and end is None):
        raise InputError(f"expected --start before --end, got {lo:g} to {hi:g} s")
    return lo, hi


def sample_times(key_times, samples: int = DEFAULTS["samples"], start: float | None = None,
                 end: float | None = None, per_interval: int = SAMPLES_PER_INTERVAL) -> np.ndarray:
    """The plot grid: every key interval overlapping ``[start, end]`` split into equal steps.

    Every key time of ``key_times`` (a list of ``(n_i,)`` arrays) is on the grid, so
    no sampled interval straddles a key. Each interval gets ``n`` steps, the largest
    of ``per_interval`` and ``samples`` over the intervals in view, at most
    :data:`MAX_SAMPLES` in all; where the window reaches beyond the keys (the
    curves hold their end keys there) that span is split into as many steps.
    """
    keys = np.unique(np.concatenate([np.asarray(t, dtype=np.float64) for t in key_times]))
    lo = keys[0] if start is None else float(start)
    hi = keys[-1] if end is None else float(end)
    first = max(0, int(np.searchsorted(keys, lo, side="right")) - 1)
    last = min(keys.size - 1, int(np.searchsorted(keys, hi, side="left")))
    inside = keys[first:last + 1]
    if inside.size >= 2:
        intervals = inside.size - 1
        steps = max(per_interval, math.ceil(samples / intervals))
        steps = max(1, min(steps, MAX_SAMPLES // intervals))
        fractions = np.arange(steps) / steps
        grid = (inside[:-1, None] + np.diff(inside)[:, None] * fractions).ravel()
        grid = np.append(grid, inside[-1])
    else:
        grid, steps = inside, per_interval
    # Beyond the keys the curve holds: split like a key interval, so its speed drops to 0 at the key.
    fractions = np.arange(steps) / steps
    if lo < grid[0]:
        grid = np.concatenate([lo + (grid[0] - lo) * fractions, grid])
    if hi > grid[-1]:
        grid = np.concatenate([grid, hi - (hi - grid[-1]) * fractions[::-1]])
    return grid


def angular_speed(times, quats) -> tuple[np.ndarray, np.ndarray]:
    """Midpoints and mean angular speed (°/s) of each interval of a sampled curve.

    ``speed_k = angle(q_k, q_{k+1}) / (t_{k+1} - t_k)`` with the geodesic angle
    of :func:`quatanim.quat.angle`. ``quats`` is ``(m, 4)`` or ``(..., m, 4)``
    (several curves on one grid); the speed is ``(m - 1,)`` or ``(..., m - 1)``.
    """
    times = np.asarray(times, dtype=np.float64)
    quats = np.asarray(quats, dtype=np.float64)
    if times.size < 2:
        return np.zeros(0), np.zeros(quats.shape[:-2] + (0,))
    steps = angle(quats[..., :-1, :], quats[..., 1:, :])
    return 0.5 * (times[1:] + times[:-1]), np.degrees(steps / np.diff(times))


# ---------------------------------------------------------------------------
# Rows in hierarchy order


def hierarchy_of(asset):
    """``(names, parents)`` of ``asset``'s node hierarchy (glTF nodes, a BVH skeleton), or None (CSV).

    The one place the pictures read a hierarchy from (:func:`quatanim.skeleton.skeleton_of`).
    """
    if asset is None:
        return None
    from ..skeleton import skeleton_of

    skeleton = skeleton_of(asset)
    return None if skeleton is None else (list(skeleton.names), list(skeleton.parents))


def node_order(targets, hierarchy=None) -> tuple[list[int], list[int]]:
    """Rows of an overview: ``targets`` in hierarchy order, and each one's depth.

    Parameters
    ----------
    targets : sequence of str
        The nodes to show (one row each), in the file's order.
    hierarchy : (names, parents) or None
        As from :func:`hierarchy_of`: ``parents[i]`` is the index of node ``i``'s
        parent in ``names``, -1 for a root.

    Returns
    -------
    order : list of int
        Indices into ``targets``: depth first from each root (roots and children in
        the hierarchy's own order), parents before children; targets not in the
        hierarchy follow, in their own order.
    depths : list of int
        Per row of ``order``: how many of the shown nodes are its ancestors.

    Examples
    --------
    >>> node_order(["hand", "hips", "arm"], (["hips", "arm", "hand"], [-1, 0, 1]))
    ([1, 2, 0], [0, 1, 2])
    """
    targets = list(targets)
    if hierarchy is None:
        return list(range(len(targets))), [0] * len(targets)
    names, parents = hierarchy
    count = len(names)
    index: dict[str, int] = {}
    for i, name in enumerate(names):
        index.setdefault(name, i)
    row_of: dict[int, int] = {}
    for row, target in enumerate(targets):
        if target in index:
            row_of.setdefault(index[target], row)
    children: list[list[int]] = [[] for _ in range(count)]
    roots = []
    for i, parent in enumerate(parents):
        if 0 <= parent < count and parent != i:
            children[parent].append(i)
        else:
            roots.append(i)
    order, depths, seen = [], [], set()
    stack = [(root, 0) for root in reversed(roots)]
    while stack:  # depth first, without recursion (deep chains); a cycle is visited once
        node, depth = stack.pop()
        if node in seen:
            continue
        seen.add(node)
        shown = node in row_of
        if shown:
            order.append(row_of[node])
            depths.append(depth)
        stack.extend((child, depth + shown) for child in reversed(children[node]))
    placed = set(order)
    rest = [row for row in range(len(targets)) if row not in placed]
    return order + rest, depths + [0] * len(rest)


# ---------------------------------------------------------------------------
# Strips: per pixel column, the smallest and largest value


def pixel_extremes(times, values, edges) -> tuple[np.ndarray, np.ndarray]:
    """Per row and pixel column, the smallest and largest value of the curve through the samples.

    The curve of a row is the polyline through ``(times[k], values[row, k])``,
    holding its end values outside ``times``; column ``c`` spans
    ``[edges[c], edges[c + 1]]``. Its extremes there are those of the samples
    inside it and of the curve at its two edges, so a spike narrower than a pixel
    still shows, and a column between two samples gets the line between them.
    NaN samples (a STEP jump) are left out.

    Parameters
    ----------
    times : ndarray, shape (m,)
        Increasing.
    values : ndarray, shape (n, m)
    edges : ndarray, shape (c + 1,)
        Increasing.

    Returns
    -------
    low, high : ndarray, shape (n, c)
    """
    times = np.asarray(times, dtype=np.float64)
    values = np.atleast_2d(np.asarray(values, dtype=np.float64))
    edges = np.asarray(edges, dtype=np.float64)
    if times.size == 0:
        return _no_values(values.shape[0], edges)
    # The curve at every edge: linear between the samples around it, held outside them.
    right = np.clip(np.searchsorted(times, edges, side="right"), 1, max(1, times.size - 1))
    left = right - 1
    if times.size == 1:
        at_edges = np.repeat(values[:, :1], edges.size, axis=1)
    else:
        span = times[right] - times[left]
        weight = np.clip((edges - times[left]) / np.where(span > 0, span, 1.0), 0.0, 1.0)
        at_edges = values[:, left] * (1.0 - weight) + values[:, right] * weight
    with np.errstate(invalid="ignore"):
        low = np.fmin(at_edges[:, :-1], at_edges[:, 1:])
        high = np.fmax(at_edges[:, :-1], at_edges[:, 1:])
    _fold(low, high, times, values, edges, (times >= edges[0]) & (times <= edges[-1]))  # the samples inside
    return low, high


def _no_values(rows: int, edges) -> tuple[np.ndarray, np.ndarray]:
    nan = np.full((rows, edges.size - 1), np.nan)
    return nan, nan.copy()


def _fold(low, high, positions, values, edges, inside) -> None:
    """Fold ``values[:, inside]``, at times ``positions[inside]`` (sorted), into the extremes of their columns."""
    if not np.any(inside):
        return
    column = np.clip(np.searchsorted(edges, positions[inside], side="right") - 1, 0, edges.size - 2)
    first = np.flatnonzero(np.r_[True, column[1:] != column[:-1]])
    chosen, where = values[:, inside], column[first]
    with np.errstate(invalid="ignore"):
        low[:, where] = np.fmin(low[:, where], np.fmin.reduceat(chosen, first, axis=1))
        high[:, where] = np.fmax(high[:, where], np.fmax.reduceat(chosen, first, axis=1))


def interval_extremes(bounds, values, edges) -> tuple[np.ndarray, np.ndarray]:
    """Per row and pixel column, the smallest and largest of values that each hold over an interval.

    ``values[row, k]`` holds over ``[bounds[k], bounds[k + 1])`` (an interval's mean
    angular speed); column ``c`` takes every interval that overlaps
    ``[edges[c], edges[c + 1])`` for a positive time, so a jump at a key stays
    where the key is. Outside ``bounds`` the first or last value holds. NaN
    values (a STEP jump) are left out.

    Parameters
    ----------
    bounds : ndarray, shape (m + 1,)
        Increasing.
    values : ndarray, shape (n, m)
    edges : ndarray, shape (c + 1,)
        Increasing.

    Returns
    -------
    low, high : ndarray, shape (n, c)
    """
    bounds = np.asarray(bounds, dtype=np.float64)
    values = np.atleast_2d(np.asarray(values, dtype=np.float64))
    edges = np.asarray(edges, dtype=np.float64)
    count = values.shape[1]
    if count == 0:
        return _no_values(values.shape[0], edges)
    # The interval holding at each column's start, then those starting inside the column.
    holding = np.clip(np.searchsorted(bounds, edges[:-1], side="right") - 1, 0, count - 1)
    low, high = values[:, holding].copy(), values[:, holding].copy()
    starts = bounds[:-1]
    _fold(low, high, starts, values, edges, (starts > edges[0]) & (starts < edges[-1]))
    return low, high


@dataclass
class Strips:
    """A value per node over time, as an overview draws it: per pixel column, its extremes.

    Attributes
    ----------
    names : list of str
        One per row, top to bottom (hierarchy order).
    depths : list of int
        Per row, its depth (the label's indentation).
    edges : ndarray, shape (c + 1,)
        Times of the pixel columns' edges (s).
    low, high : ndarray, shape (n, c)
        Per row and column, the smallest and largest value (:func:`pixel_extremes`).
    quantity, unit : str
        What the values are, for the colour scale's label: ``"angular speed"``, ``"°/s"``.
    tolerance : float or None
        In ``unit``: marked on the colour scale.
    chosen : int
        The row whose detail panels are drawn (the node that moves or differs most).
    totals : ndarray, shape (n,), or None
        Per row, its total rotation in degrees (angular-speed strips).
    """

    names: list
    depths: list
    edges: np.ndarray
    low: np.ndarray
    high: np.ndarray
    quantity: str
    unit: str
    tolerance: float | None = None
    chosen: int = 0
    totals: np.ndarray | None = None

    @property
    def window(self) -> tuple[float, float]:
        return float(self.edges[0]), float(self.edges[-1])

    @property
    def peaks(self) -> np.ndarray:
        """Per row, its largest value, shape (n,) (0 for a row without any)."""
        high = np.where(np.isnan(self.high), -np.inf, self.high)
        return np.maximum(high.max(axis=1, initial=-np.inf), 0.0) if self.high.size else np.zeros(len(self.names))


def column_edges(window, columns: int) -> np.ndarray:
    """``columns + 1`` evenly spaced times over ``window`` (a degenerate window is widened by 0.5 s each way)."""
    lo, hi = window
    if not hi > lo:
        lo, hi = lo - 0.5, hi + 0.5
    return np.linspace(lo, hi, max(1, int(columns)) + 1)


def strips_of(names, depths, times, values, edges, quantity: str, unit: str, tolerance: float | None = None,
              chosen: int | None = None) -> Strips:
    """:class:`Strips` of values known at ``times``, rows already in order.

    ``values`` is ``(n, m)``, an array or a sequence of ``(m,)`` rows (reduced
    :data:`PASS_SAMPLES` samples at a time, so the rows need not be stacked).
    ``chosen`` defaults to the row with the largest value.
    """
    times = np.asarray(times, dtype=np.float64)
    count = len(names)
    if len(values) != count or len(depths) != count:
        raise InputError(f"expected one row of values and one depth per node ({count}), got {len(values)} rows "
                         f"and {len(depths)} depths")
    edges = np.asarray(edges, dtype=np.float64)
    low = np.empty((count, edges.size - 1))
    high = np.empty((count, edges.size - 1))
    step = max(1, PASS_SAMPLES // max(1, times.size))
    for first in range(0, count, step):
        block = [np.asarray(values[i], dtype=np.float64) for i in range(first, min(count, first + step))]
        if any(row.shape != times.shape for row in block):
            shapes = sorted({row.shape for row in block if row.shape != times.shape})
            raise InputError(f"expected each row of values to have shape {times.shape} (one per time), got {shapes[0]}")
        low[first:first + len(block)], high[first:first + len(block)] = pixel_extremes(times, np.stack(block), edges)
    strips = Strips(list(names), list(depths), edges, low, high, quantity, unit, tolerance)
    strips.chosen = int(np.argmax(strips.peaks)) if chosen is None else int(chosen)
    return strips


# ---------------------------------------------------------------------------
# How much each rotation track moves


def _groups(tracks) -> list[list[int]]:
    """Indices of tracks that share their key times (and interpolation), each group played on one grid."""
    groups: dict[tuple, list[int]] = {}
    for index, track in enumerate(tracks):
        times = np.ascontiguousarray(track.times, dtype=np.float64)
        groups.setdefault((times.size, times.tobytes(), track.interpolation), []).append(index)
    return list(groups.values())


def node_motion(tracks, window, edges=None, method: str = "auto", loop: bool = False):
    """Per rotation track: its total rotation over ``window`` and, with ``edges``, its speed per pixel.

    Each track is played (``method``, default as its file defines it) on the grid of
    :func:`sample_times` over its own keys (at least
    :data:`OVERVIEW_SAMPLES_PER_INTERVAL` steps per interval, and four per pixel
    column), clipped to ``window``; tracks that share their key times are played
    together, :data:`PASS_SAMPLES` samples at a time, so memory stays bounded
    whatever the clip's size.

    Returns
    -------
    totals : ndarray, shape (n,)
        Total rotation (degrees): the sum of the angles between consecutive samples,
        STEP jumps included.
    low, high : ndarray, shape (n, c), or None
        Per-pixel extremes of the angular speed (°/s; :func:`interval_extremes`); a
        STEP track's jumps are left out of its speed, and the largest speed of a
        pixel with a jump is NaN (drawn as "no value": a jump has no speed).
    """
    from ..resample import play_tracks

    lo, hi = window
    columns = 0 if edges is None else edges.size - 1
    totals = np.zeros(len(tracks))
    low = high = None
    if edges is not None:
        low, high = np.full((len(tracks), columns), np.nan), np.full((len(tracks), columns), np.nan)
    for members in _groups(tracks):
        first = tracks[members[0]]
        grid = sample_times([first.times], max(1, 4 * columns), lo, hi, OVERVIEW_SAMPLES_PER_INTERVAL)
        grid = np.unique(np.clip(grid, lo, hi)) if hi > lo else grid[:1]
        step = max(1, PASS_SAMPLES // max(1, grid.size))
        held = method == "step" or (method == "auto" and first.interpolation == "STEP")
        for start in range(0, len(members), step):
            chunk = members[start:start + step]
            quats = np.stack(play_tracks([tracks[i] for i in chunk], grid, method=method, loop=loop))
            _, speed = angular_speed(grid, quats)
            del quats
            totals[chunk] = np.sum(speed * np.diff(grid), axis=-1) if speed.size else 0.0
            if edges is None:
                continue
            if not speed.size:  # one sample: nothing turns
                low[chunk], high[chunk] = 0.0, 0.0
                continue
            jumped = None
            if held:  # an interval ending at a key is a jump, not a speed
                jumps = np.isin(grid[1:], first.times) & (grid[1:] > first.times[0])
                jumped = speed[:, jumps] > JUMP
                speed[:, jumps] = np.nan
            block_low, block_high = interval_extremes(grid, speed, edges)
            if jumped is not None and jumped.any():  # a pixel with a jump has no largest speed: "no value"
                hit = np.clip(np.searchsorted(edges, grid[1:][jumps], side="right") - 1, 0, columns - 1)
                rows, which = np.nonzero(jumped)
                block_high[rows, hit[which]] = np.nan
            low[chunk], high[chunk] = block_low, block_high
    return totals, low, high


#: Totals closer than this (relative) are equal: the first of them in row order is the one that turns most.
TIES = 1e-9


def largest(totals) -> int:
    """The index of the largest of ``totals``, the first of those equal to it within :data:`TIES`."""
    totals = np.asarray(totals, dtype=np.float64)
    return int(np.flatnonzero(totals >= totals.max() * (1.0 - TIES))[0])


def most_moving(tracks, start: float | None = None, end: float | None = None, asset=None) -> int:
    """The index of the rotation track of ``tracks`` that turns most over ``[start, end]``.

    Of tracks that turn equally (:data:`TIES`), the first in the hierarchy order of
    ``asset`` (:func:`node_order`; the order of ``tracks`` without one), as the
    overview would pick it.
    """
    if len(tracks) == 1:
        return 0
    order, _ = node_order([track.target for track in tracks], hierarchy_of(asset))
    totals, _, _ = node_motion([tracks[i] for i in order], window_of(tracks, start, end))
    return order[largest(totals)]
