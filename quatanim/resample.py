"""Resampling: every track of a clip on one frame grid, in one vectorised pass per kind of curve.

- :func:`frame_times` builds the grid ``t_k = start + k/fps``.
- :func:`sample_tracks` samples many rotation tracks, each with its own key
  times, at common frame times: the performance-critical entry point, one
  batched pass over all tracks (no Python loop per track, key or frame).
- :func:`play_tracks` evaluates tracks as they are played at any times.
- :func:`resample_clip` resamples a :class:`~quatanim.track.Clip`: rotations
  and vectors (translation, scale, morph weights), each track with the curve
  its interpolation or the chosen method asks for.

Examples
--------
>>> import numpy as np
>>> frame_times(0.0, 0.1, 30)        # 0.1 s is off the 1/30 s grid: appended
array([0.        , 0.03333333, 0.06666667, 0.1       ])
>>> keys = [np.array([[1.0, 0, 0, 0], [0.6, 0, 0, 0.8]])]
>>> sample_tracks([np.array([0.0, 1.0])], keys, np.array([0.0, 0.5, 1.0])).shape
(3, 1, 4)
"""

from __future__ import annotations

import warnings

import numpy as np

from ._log import get_logger
from . import curves
from .choices import DEFAULT_PLAYER, PLAYERS, RESAMPLE_DEFAULTS, RESAMPLE_METHODS
from .errors import ClampWarning, InputError, LongArcWarning, RenormalizedWarning
from .quat import ZERO_NORM
from .track import Clip, Track

logger = get_logger(__name__)

__all__ = ["METHODS", "DEFAULTS", "GRID_TOLERANCE", "frame_times", "sample_tracks", "play_tracks", "resample_clip"]

#: Method names and defaults (defined in :mod:`quatanim.choices`, which the CLI reads without numpy).
METHODS, DEFAULTS = RESAMPLE_METHODS, RESAMPLE_DEFAULTS

#: An end time further than this (seconds) from the last grid frame is appended as an extra frame.
GRID_TOLERANCE = 1e-9

#: Largest frame grid :func:`frame_times` builds (a guard against a mistyped fps or range).
MAX_FRAMES = 200_000_000

#: Methods :func:`sample_tracks` accepts.
TRACK_METHODS = ("slerp", "squad", "step")


def frame_times(start: float, end: float, fps: float) -> np.ndarray:
    """Frame times ``t_k = start + k/fps`` for ``k = 0 … K``, ending with ``end``.

    Parameters
    ----------
    start, end : float
        Seconds, ``start <= end``.
    fps : float
        Frames per second, finite and positive.

    Returns
    -------
    ndarray, shape (m,)
        Each ``t_k`` is computed directly as ``start + k / fps`` (never
        accumulated, so there is no drift over long ranges). ``K`` is the
        last grid frame not after ``end + GRID_TOLERANCE``. The end time is
        always the last frame: when ``end`` is more than :data:`GRID_TOLERANCE`
        (1e-9 s) after the last grid frame it is appended after it, so the
        last interval is shorter than ``1/fps``; within the tolerance the grid
        frame itself is the last frame.

    Raises
    ------
    InputError
        ``fps`` not finite and positive, ``start``/``end`` not finite, or ``start > end``.

    Examples
    --------
    >>> frame_times(1.0, 1.1, 20)
    array([1.  , 1.05, 1.1 ])
    >>> frame_times(0.0, 0.125, 10)
    array([0.   , 0.1  , 0.125])
    """
    fps, start, end = _as_float(fps, "fps"), _as_float(start, "start"), _as_float(end, "end")
    if not np.isfinite(fps) or fps <= 0:
        raise InputError(f"expected `fps` to be finite and positive, got {fps:g}")
    for name, value in (("start", start), ("end", end)):
        if not np.isfinite(value):
            raise InputError(f"expected `{name}` to be finite, got {value:g}")
    if start > end:
        raise InputError(f"expected `start` <= `end`, got start {start:g} after end {end:g}")
    steps = (end - start) * fps
    if steps > MAX_FRAMES:
        raise InputError(f"{steps:.3g} frames from {start:g} s to {end:g} s at {fps:g} fps; "
                         f"expected at most {MAX_FRAMES:,} (check --fps and the time range)")
    last = int(np.floor(steps))
    # floor() may be one off either way when (end - start) * fps rounds; decide on the times themselves.
    if start + (last + 1) / fps <= end + GRID_TOLERANCE:
        last += 1
    while last > 0 and start + last / fps > end + GRID_TOLERANCE:
        last -= 1
    times = start + np.arange(last + 1) / fps
    if end - times[-1] > GRID_TOLERANCE:
        times = np.append(times, end)
    return times


def _as_float(value, name: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(f"expected `{name}` to be a number, got {value!r}") from None


# ---------------------------------------------------------------------------
# Flat keys for the batched curves


def _flat_location(offsets: np.ndarray, index: int) -> tuple[int, int]:
    """``(track, key)`` of flat key ``index``."""
    track = int(np.searchsorted(offsets, index, side="right")) - 1
    return track, int(index - offsets[track])


def _flatten_times(key_times, name: str = "key_times") -> tuple[np.ndarray, np.ndarray]:
    """Concatenate per-track key times; validate; return ``(times (N,), offsets (T + 1,))``."""
    try:
        lengths = np.fromiter((len(t) for t in key_times), dtype=np.int64, count=len(key_times))
    except TypeError:
        raise InputError(f"expected `{name}` to be a list of (n_i,) arrays of key times") from None
    offsets = np.zeros(lengths.size + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    if lengths.size and lengths.min() == 0:
        track = int(np.argmin(lengths))
        raise InputError(f"expected `{name}[{track}]` to have at least one key, got none")
    try:
        times = np.concatenate(key_times).astype(np.float64, copy=False) if lengths.size else np.zeros(0)
    except (TypeError, ValueError):
        times = None
    if times is None or times.ndim != 1 or times.size != offsets[-1]:
        for track, t in enumerate(key_times):
            shape = np.shape(t)
            if len(shape) != 1:
                raise InputError(f"expected `{name}[{track}]` to have shape (n,), got {shape}")
        raise InputError(f"expected `{name}` to hold numeric (n_i,) arrays")
    if not np.all(np.isfinite(times)):
        track, key = _flat_location(offsets, int(np.argmax(~np.isfinite(times))))
        raise InputError(f"expected `{name}[{track}]` to be finite, got {key_times[track][key]} at key {key}")
    steps = np.diff(times)
    steps[offsets[1:-1] - 1] = 1.0              # pairs across tracks
    if np.any(steps <= 0):
        track, key = _flat_location(offsets, int(np.argmax(steps <= 0)) + 1)
        t = key_times[track]
        raise InputError(f"expected `{name}[{track}]` to be strictly increasing, "
                         f"got {float(t[key])!r} after {float(t[key - 1])!r} at key {key}")
    return times, offsets


def _flatten_values(key_values, offsets: np.ndarray, width: int | None, name: str,
                    check: bool = True) -> np.ndarray:
    """Concatenate per-track values ``(n_i, k)`` matching ``offsets``; return component-major ``(k, N)``,
    the transposed view of the concatenated ``(N, k)`` rows (the batched curves' builds read it
    group by group, in cache, instead of a whole transposed copy).

    ``check=False`` leaves the finite check (:func:`_check_finite_values`) to the caller."""
    tracks = offsets.size - 1
    if len(key_values) != tracks:
        raise InputError(f"expected `{name}` to hold {tracks} arrays (one per track), got {len(key_values)}")
    if tracks == 0:
        return np.zeros((width or 1, 0))
    try:
        lengths = np.fromiter(map(len, key_values), dtype=np.int64, count=tracks)
    except TypeError:
        lengths = None
    values = None
    if lengths is not None and np.array_equal(lengths, np.diff(offsets)):
        try:
            values = np.concatenate(key_values).astype(np.float64, copy=False).T
        except (AttributeError, IndexError, TypeError, ValueError):
            values = None
    if values is None or values.ndim != 2 or values.shape[1] != offsets[-1] or (
            width is not None and values.shape[0] != width):
        for track, v in enumerate(key_values):
            shape = np.shape(v)
            n = int(offsets[track + 1] - offsets[track])
            if len(shape) != 2 or shape[0] != n or (width is not None and shape[1] != width):
                expected = f"({n}, {width})" if width else f"({n}, k)"
                raise InputError(f"expected `{name}[{track}]` to have shape {expected}, got {shape}")
        try:
            values = np.concatenate(key_values).astype(np.float64).T
        except (TypeError, ValueError) as error:
            raise InputError(f"expected `{name}` to hold numeric arrays of one width, got {error}") from None
    if check:
        _check_finite_values(values, offsets, name)
    return values


def _check_finite_values(values: np.ndarray, offsets: np.ndarray, name: str) -> None:
    """Raise for the first non-finite entry of component-major ``values`` ``(k, N)``."""
    if not np.all(np.isfinite(values)):
        column, row = (int(i) for i in np.argwhere(~np.isfinite(values.T))[0])
        track, key = _flat_location(offsets, column)
        raise InputError(f"expected `{name}[{track}]` to be finite, got {values[row, column]} at index ({key}, {row})")


def _squared_norms(quats: np.ndarray) -> np.ndarray:
    """``Σ q²`` ``(N,)`` of component-major ``(4, N)`` quaternions, read in their memory order."""
    if quats.T.flags.c_contiguous:
        return np.einsum("ij,ij->i", quats.T, quats.T)
    return np.einsum("ij,ij->j", quats, quats)


def _check_norms(quats: np.ndarray, offsets: np.ndarray, name: str, where: str | None = None,
                 finite: bool = True, tolerance=None) -> np.ndarray:
    """Norms ``(N,)`` of component-major ``(4, N)`` quaternions; zero ones raise, non-unit ones warn
    (the batched curves normalise).

    ``finite=False``: the quaternions are not yet known to be finite. ``Σ q²`` is finite exactly
    when all four components are and their squares do not overflow, so one pass over the
    ``(N,)`` sums replaces a pass over the ``(4, N)`` components; only when it fails are the
    components checked (raising for NaN or infinity).

    ``tolerance``: the warning's bound on ``|norm - 1|``, one value or one per key (default
    :data:`curves.UNIT_TOLERANCE`)."""
    if not finite:
        with np.errstate(over="ignore"):
            squares = _squared_norms(quats)
        low, high = (float(squares.min()), float(squares.max())) if squares.size else (1.0, 1.0)
        if (1.0 - 0.5 * curves.UNIT_TOLERANCE) ** 2 <= low and high <= (1.0 + 0.5 * curves.UNIT_TOLERANCE) ** 2:
            return np.sqrt(squares, out=squares)        # the usual case: all finite, unit, non-zero
        if np.isfinite(high):                           # max propagates NaN: all finite
            norms = np.sqrt(squares, out=squares)
        else:
            _check_finite_values(quats, offsets, name)
            norms = curves.quat_norms(quats, axis=0)
    else:
        norms = curves.quat_norms(quats, axis=0)
    prefix = f"{where}: " if where else ""
    if np.any(norms < ZERO_NORM):
        track, key = _flat_location(offsets, int(np.argmax(norms < ZERO_NORM)))
        raise InputError(f"{prefix}expected `{name}[{track}]` to have non-zero norms, got a zero quaternion at key {key}")
    off = np.abs(norms - 1.0) > (curves.UNIT_TOLERANCE if tolerance is None else tolerance)
    if np.any(off):
        first = int(np.argmax(off))
        track, key = _flat_location(offsets, first)
        warnings.warn(f"{prefix}{int(np.count_nonzero(off))} of the `{name}` are not unit quaternions "
                      f"(first in track {track} at key {key}, norm {norms[first]:.9g}); they were normalised",
                      RenormalizedWarning, stacklevel=3)
    return norms


def _as_frames(frames) -> np.ndarray:
    try:
        frames = np.asarray(frames, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"expected `frame_times` to be numeric, got {error}") from None
    if frames.ndim != 1:
        raise InputError(f"expected `frame_times` to have shape (m,), got {frames.shape}")
    if not np.all(np.isfinite(frames)):
        index = int(np.argmax(~np.isfinite(frames)))
        raise InputError(f"expected `frame_times` to be finite, got {frames[index]} at index {index}")
    return frames


def sample_tracks(key_times, key_quats, frame_times, method: str = "slerp", loop: bool = False) -> np.ndarray:
    """Sample many rotation tracks at common frame times in one vectorised pass.

    Parameters
    ----------
    key_times : list of array_like, each shape (n_i,)
        Each track's strictly increasing, finite key times (seconds).
    key_quats : list of array_like, each shape (n_i, 4)
        Each track's key rotations ``(w, x, y, z)`` (normalised; signs free).
    frame_times : array_like, shape (m,)
        Times to sample at (sorted is fastest; any order works).
    method : {"slerp", "squad", "step"}
        As :class:`~quatanim.curves.Slerp`, :class:`~quatanim.curves.Squad`
        and :class:`~quatanim.curves.Step`.
    loop : bool
        For ``squad``: every track is a cycle (see :class:`~quatanim.curves.Squad`).

    Returns
    -------
    ndarray, shape (m, tracks, 4)
        Track ``i`` sampled at every frame; clamped to its first/last key
        outside its own key range.

    Notes
    -----
    All tracks' keys are concatenated with offsets and validated at once; the
    per-segment constants (arc angle and direction, squad control points) are
    computed once per key, and the frames' segments come from one search of
    the key times into the frame times and ``np.repeat``, in groups of whole
    tracks that are built and sampled while in cache
    (:func:`quatanim.curves.sample_keys`). No Python loop runs per track, key
    or frame. The result is a view of component planes
    ``(4, tracks, m)`` (``np.ascontiguousarray`` gives a C-ordered copy). Large batches are
    split between two threads (bit-identical results); the environment
    variable ``QUATANIM_THREADS=1`` turns that off.

    Raises
    ------
    InputError
        Key times that are not finite and strictly increasing, key values of the wrong shape or not
        finite, a zero quaternion, an unknown method, or frame times that are not finite.

    Examples
    --------
    >>> quarter = np.array([[1.0, 0, 0, 0], [np.sqrt(0.5), 0, 0, np.sqrt(0.5)]])
    >>> out = sample_tracks([np.array([0.0, 1.0])] * 2, [quarter, quarter[::-1]], [0.0, 1.0])
    >>> out[:, 1].round(4)
    array([[0.7071, 0.    , 0.    , 0.7071],
           [1.    , 0.    , 0.    , 0.    ]])
    """
    if method not in TRACK_METHODS:
        raise InputError(f"unknown method {method!r}; expected one of {', '.join(TRACK_METHODS)}")
    times, offsets = _flatten_times(key_times)
    quats = _flatten_values(key_quats, offsets, 4, "key_quats", check=False)
    norms = _check_norms(quats, offsets, "key_quats", finite=False)      # checks finiteness too
    frames = _as_frames(frame_times)
    if method == "step":
        return curves.step_batch(times, quats / norms, offsets).sample(frames)
    samples, long_arcs = curves.sample_keys(method, times, quats, offsets, frames, norms=norms, loop=bool(loop))
    if long_arcs.size:
        warnings.warn(curves.long_arc_message(times, offsets, long_arcs, lambda i: f"key_quats[{i}]: "),
                      LongArcWarning, stacklevel=2)
    return samples


# ---------------------------------------------------------------------------
# Clips


def _engine(track: Track, method: str) -> str:
    """Which batched curve samples ``track`` under ``method``."""
    rotation = track.path == "rotation"
    if method == "auto":
        if track.interpolation == "STEP":
            return "step"
        if track.interpolation == "CUBICSPLINE":
            return "hermite-normalized" if rotation else "hermite"
        return "slerp" if rotation else "linear"
    if method == "step":
        return "step"
    if method == "slerp":
        return "slerp" if rotation else "linear"
    return "squad" if rotation else "cubic"


def _label(track: Track) -> str:
    return f"{track.target!r} {track.path}: " if track.target else f"{track.path}: "


def _unit_tolerances(tracks: list[Track], offsets: np.ndarray):
    """Per key, how far from unit length a rotation may be before the warning: the curves' bound,
    or the coarser one of keys stored as normalized integers (``meta["unit_tolerance"]``: the glTF
    reader's, for the rounding of the storage). None when every track has the curves' bound."""
    stored = [track.meta.get("unit_tolerance") for track in tracks]
    if not any(isinstance(value, float) for value in stored):
        return None
    bounds = np.array([max(curves.UNIT_TOLERANCE, value) if isinstance(value, float) else curves.UNIT_TOLERANCE
                       for value in stored])
    return np.repeat(bounds, np.diff(offsets))


def _sample_group(engine: str, tracks: list[Track], frames: np.ndarray, loop: bool,
                  player: str = DEFAULT_PLAYER) -> np.ndarray:
    """Sample tracks of one engine and one width together: ``(m, len(tracks), k)``."""
    times, offsets = _flatten_times([track.times for track in tracks], "times")
    values = np.ascontiguousarray(np.concatenate([track.values for track in tracks]).T)
    if player == "three":
        tangents = {name: np.concatenate([getattr(track, name) for track in tracks]).T
                    for name in ("in_tangents", "out_tangents")} if engine.startswith("hermite") else {}
        return curves.three_sample(engine, times, values, offsets, frames, **tangents)
    if engine in ("slerp", "squad"):
        where = tracks[0].where if len({track.where for track in tracks}) == 1 else None
        norms = _check_norms(values, offsets, "rotation values", where, tolerance=_unit_tolerances(tracks, offsets))
        samples, long_arcs = curves.sample_keys(engine, times, values, offsets, frames, norms=norms, loop=loop)
        if long_arcs.size:
            track = tracks[int(np.searchsorted(offsets, long_arcs[0], side="right")) - 1]
            prefix = f"{track.where}: " if track.where else ""
            message = curves.long_arc_message(times, offsets, long_arcs, lambda i: _label(tracks[i]))
            warnings.warn(prefix + message, LongArcWarning, stacklevel=3)
        return samples
    tangents = {}
    if engine.startswith("hermite"):
        tangents = {name: np.ascontiguousarray(np.concatenate([getattr(track, name) for track in tracks]).T)
                    for name in ("in_tangents", "out_tangents")}
    return curves.build_batch(engine, times, values, offsets, loop=loop, **tangents).sample(frames)


def play_tracks(tracks, times, method: str = DEFAULTS["method"], loop: bool = DEFAULTS["loop"],
                player: str = DEFAULT_PLAYER) -> list[np.ndarray]:
    """Evaluate each track at ``times``, played as ``method`` says (default: as its file defines it).

    The evaluation behind :func:`resample_clip`, at any times: for ``quatanim diff``
    and ``quatanim plot``, which compare and draw curves as they are played.

    Parameters
    ----------
    tracks : sequence of Track
    times : array_like, shape (m,)
        Finite times (sorted is fastest); outside a track's keys it holds its first/last key.
    method : {"auto", "slerp", "squad", "step"}
        As for :func:`resample_clip`; ``auto`` plays STEP, LINEAR (slerp for
        rotations) and CUBICSPLINE (Hermite, normalised for rotations) as glTF does.
    loop : bool
        For ``squad``: tracks are cycles.
    player : {"normalised", "three"}
        ``normalised``: rotation keys are normalised (the glTF specification's slerp of unit
        quaternions). ``three``: the keys as decoded, played as three.js r187 plays them
        (:func:`quatanim.curves.three_sample`; only with method ``auto``).

    Returns
    -------
    list of ndarray, each shape (m, k)
        One per track, in order: its values at ``times``. Tracks of the same
        kind are sampled together through the batched curves.
    """
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    if player not in PLAYERS:
        raise InputError(f"unknown player {player!r}; expected one of {', '.join(PLAYERS)}")
    if player == "three" and method != "auto":
        raise InputError(f"the three player plays each track as its file defines it; expected method 'auto', "
                         f"got {method!r}")
    frames = _as_frames(times)
    groups: dict[tuple[str, int], list[int]] = {}
    for index, track in enumerate(tracks):
        groups.setdefault((_engine(track, method), track.values.shape[1]), []).append(index)
    sampled: list[np.ndarray | None] = [None] * len(tracks)
    for (engine, width), members in groups.items():
        logger.debug("sampling %d %s track(s) of width %d at %d times", len(members), engine, width, frames.size)
        values = _sample_group(engine, [tracks[i] for i in members], frames, bool(loop), player)
        for column, index in enumerate(members):
            sampled[index] = values[:, column]
    return sampled


def _played_as(track: Track, method: str) -> str:
    """The interpolation of a resampled track: STEP for ``step``, and for ``auto`` when the track holds its keys."""
    return "STEP" if method == "step" or (method == "auto" and track.interpolation == "STEP") else "LINEAR"


def resample_clip(clip: Clip, fps: float, method: str = DEFAULTS["method"], start: float | None = None,
                  end: float | None = None, loop: bool = DEFAULTS["loop"]) -> Clip:
    """Resample every track of ``clip`` on one frame grid.

    Parameters
    ----------
    clip : Clip
    fps : float
        Frames per second of the grid (:func:`frame_times`).
    method : {"auto", "slerp", "squad", "step"}
        ``auto``: each track as its own interpolation plays in glTF — STEP
        holds, LINEAR slerps rotations and interpolates vectors linearly,
        CUBICSPLINE evaluates the Hermite with its tangents scaled by the
        key interval (normalised for rotations). ``slerp``: rotations
        :class:`~quatanim.curves.Slerp`, vectors :class:`~quatanim.curves.Linear`.
        ``squad``: rotations :class:`~quatanim.curves.Squad`, vectors
        :class:`~quatanim.curves.Cubic`. ``step``: :class:`~quatanim.curves.Step`.
        Morph ``weights`` behave like vectors.
    start, end : float, optional
        Grid range; default the first and last key over all tracks. A range
        reaching outside the keys holds the first/last key there (with a
        :class:`~quatanim.errors.ClampWarning`).
    loop : bool
        For ``squad``: tracks are cycles whose last key repeats the first.

    Returns
    -------
    Clip
        Same name; ``meta`` is the input's plus ``resampled=True`` and
        ``fps``. Each track keeps its target, path, ``where`` and ``meta``, has
        the frame times as keys and interpolation ``"LINEAR"`` (``"STEP"`` for
        method ``step``, and for ``auto`` where the input track was STEP: a held value
        stays held between frames, not ramped). Tracks of the same kind are sampled together through
        the batched curves.

    Raises
    ------
    InputError
        ``fps`` not finite and > 0, ``start``/``end`` not finite or ``start > end``, or a grid too large
        to hold.

    Examples
    --------
    >>> track = Track("hip", "translation", [0.0, 1.0], [[0.0, 0, 0], [1.0, 0, 0]])
    >>> out = resample_clip(Clip("walk", [track]), fps=4)
    >>> out.tracks[0].values[:, 0]
    array([0.  , 0.25, 0.5 , 0.75, 1.  ])
    """
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    first, last = clip.time_range
    lo = first if start is None else _as_float(start, "start")
    hi = last if end is None else _as_float(end, "end")
    frames = frame_times(lo, hi, fps)
    if clip.tracks and (lo < first or hi > last):
        warnings.warn(f"clip {clip.name!r}: the range [{lo:g}, {hi:g}] s reaches outside the keys "
                      f"[{first:g}, {last:g}] s; the first/last key is held there", ClampWarning, stacklevel=2)
    sampled = play_tracks(clip.tracks, frames, method, loop)
    tracks = [Track(track.target, track.path, frames, values, _played_as(track, method), where=track.where,
                    meta=track.meta)
              for track, values in zip(clip.tracks, sampled)]
    return Clip(clip.name, tracks, {**clip.meta, "resampled": True, "fps": float(fps)})
