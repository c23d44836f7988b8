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

from .choices import RESAMPLE_DEFAULTS, RESAMPLE_METHODS
# Tracks are played by the curves package (below quatanim.skeleton, which plays them too).
from .curves.play import TRACK_METHODS, play_tracks, sample_tracks  # noqa: F401 - re-exported
from .errors import ClampWarning, InputError
from .track import Clip, Track

__all__ = ["METHODS", "DEFAULTS", "GRID_TOLERANCE", "frame_times", "sample_tracks", "play_tracks", "resample_clip"]

#: Method names and defaults (defined in :mod:`quatanim.choices`, which the CLI reads without numpy).
METHODS, DEFAULTS = RESAMPLE_METHODS, RESAMPLE_DEFAULTS

#: An end time further than this (seconds) from the last grid frame is appended as an extra frame.
GRID_TOLERANCE = 1e-9

#: Largest frame grid :func:`frame_times` builds (a guard against a mistyped fps or range).
MAX_FRAMES = 200_000_000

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
