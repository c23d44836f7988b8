"""Pictures of one rotation track (or the same track of two files): the single-node picture.

One track (:func:`plot_track`): three panels over time, sharing the time axis,

1. the quaternion components ``w, x, y, z`` of the curve, one colour per component,
2. its Euler angles in a chosen order (default :data:`DEFAULTS` ``["order"]``,
   ``ZYX`` = yaw, pitch, roll), unwrapped continuously
   (``to_euler(..., continuous=True)``) so that a turn past 180° does not jump;
   each angle in the colour of its axis (x red, y green, z blue),
3. its angular speed ``|ω| = angle(q_k, q_{k+1}) / (t_{k+1} - t_k)`` in °/s,

with one line style per interpolation method on the first two panels and one
colour and width per method on the third: earlier methods are drawn wider and
lighter underneath, so slerp's steps stay visible under squad's smooth curve.
Keys are dots on the curves while at most :data:`KEY_MARKERS` are in view, and
thin ticks along the panel's bottom edge beyond that (no wall of key lines).

Two tracks (:func:`plot_overlay`, ``quatanim plot A B``): the same track from two
files, each played as its file defines it (method ``auto``), A solid and B
dashed, plus a fourth panel with the angle between them over time
(:func:`quatanim.diff.compare`) and the tolerance as a line when one is given.

The curves are exactly what ``quatanim resample`` plays: each is sampled with
:func:`quatanim.resample.play_tracks` on a grid that subdivides every key
interval evenly and contains every key time, so that no sampled interval
straddles a key: slerp's speed is flat between keys and jumps at them, and a
curve that has no gap is drawn without one (only STEP's jumps are left out of
its speed line). Plotting never changes the input data. Keys are drawn at
the curve's own sample at each key time (on the grid), so the dots lie on the
curves in every panel, whatever the sign of the stored quaternions.

matplotlib is an optional extra (``pip install 'quatanim[plot]'``), imported
only when drawing, without pyplot (a bare ``Figure`` on the Agg canvas): no
window, no global backend switch, safe in servers and threads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..quat import angle
from ..track import Asset, Clip, Track, select_clips
from .common import (COLOURS, COMPONENT_COLOURS, CYCLE, DEFAULTS, DIFFERENCE_COLOUR, KEY_COLOUR, OUTSIDE,
                     SERIES_COLOURS, STYLES, _figure, _finish, _matplotlib, _save, output_format)
from .motion import angular_speed, most_moving, sample_times, window_of

#: Keys in view up to which they are drawn as dots on the curves; beyond, as ticks on the bottom edge.
KEY_MARKERS = 100


@dataclass
class Series:
    """One curve drawn: a track played one way.

    ``times`` ``(m,)`` and ``quats`` ``(m, 4)`` are the samples; ``euler`` ``(m, 3)``
    continuous Euler angles in degrees; ``speed_times``, ``speed`` ``(m - 1,)``
    the interval midpoints and the angular speed (°/s), NaN across a STEP jump.
    """

    label: str
    track: Track
    method: str
    times: np.ndarray
    quats: np.ndarray
    euler: np.ndarray
    speed_times: np.ndarray
    speed: np.ndarray


@dataclass
class PlotData:
    """What is drawn: the series and, for two files, the angle between them.

    Attributes
    ----------
    series : list of Series
        One per method (one track) or per file (two tracks).
    keys : list of (int, ndarray (n,))
        Whose keys are marked: a series index and the key times of its track. A
        key is drawn at the series' own sample at that time (every key time is on
        the grid), so the dots lie on the curves in every panel.
    order : str
    window : (float, float)
        The time range shown.
    difference : (ndarray (m,), ndarray (m,)) or None
        Times and the angle between the two files' curves (degrees).
    tolerance : float or None
        Degrees, drawn as a line on the difference panel.
    """

    series: list
    keys: list
    order: str
    window: tuple
    difference: tuple | None = None
    tolerance: float | None = None
    labels: dict = field(default_factory=dict)

    def by_label(self, label: str) -> Series:
        return next(s for s in self.series if s.label == label)


def select_clip(asset: Asset, animation=None) -> tuple[Clip, list[Track]]:
    """The clip to plot and its rotation tracks.

    ``animation`` is a clip name or index as for ``--animation`` (default: the first clip).
    Raises :class:`~quatanim.errors.InputError` when there is no rotation track to draw.
    """
    if not asset.clips:
        raise InputError("the file has no animations; expected at least one rotation track", asset.path)
    clip = asset.clips[select_clips(asset, [animation])[0] if animation is not None else 0]
    rotations = [track for track in clip.tracks if track.path == "rotation"]
    if not rotations:
        raise InputError(f"animation {clip.name!r} has no rotation track; expected one to plot", asset.path)
    return clip, rotations


def select_track(asset: Asset, node: str | None = None, animation=None, start: float | None = None,
                 end: float | None = None) -> tuple[Clip, Track]:
    """The clip and rotation track to plot: ``node``'s (default: the node that turns most).

    Without ``node``, the rotation track with the largest total rotation over
    ``[start, end]`` (default: the keys' range; :func:`~quatanim.plot.motion.most_moving`),
    the one an overview of the file would show.
    ``animation`` is a clip name or index as for ``--animation`` (default: the first clip).
    Raises :class:`~quatanim.errors.InputError` listing what the file has.
    """
    clip, rotations = select_clip(asset, animation)
    if node is None:
        return clip, rotations[most_moving(rotations, start, end, asset)]
    for track in rotations:
        if track.target == node:
            return clip, track
    names = ", ".join(repr(t.target) for t in rotations)
    raise InputError(f"no rotation track for node {node!r} in animation {clip.name!r}; the file has: {names}",
                     asset.path)


def _series(label: str, track: Track, method: str, times: np.ndarray, order: str, loop: bool) -> Series:
    from ..convert import to_euler
    from ..resample import play_tracks

    (quats,) = play_tracks([track], times, method=method, loop=loop)
    midpoints, speed = angular_speed(times, quats)
    if method == "step" or (method == "auto" and track.interpolation == "STEP"):
        # A held curve jumps at its keys: an interval ending at a key is a jump, not a speed.
        jumps = np.isin(times[1:], track.times) & (times[1:] > track.times[0])
        speed = np.where(jumps, np.nan, speed)
    return Series(label, track, method, times, quats, to_euler(quats, order, degrees=True, continuous=True),
                  midpoints, speed)


def _check_methods(methods) -> None:
    from ..resample import METHODS

    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InputError(f"unknown method {', '.join(map(repr, unknown)) or '(none)'}; expected some of "
                         f"{', '.join(METHODS)}")


def compute(track: Track, methods=DEFAULTS["methods"], order: str = DEFAULTS["order"],
            samples: int = DEFAULTS["samples"], loop: bool = False, start: float | None = None,
            end: float | None = None) -> PlotData:
    """Everything :func:`plot_track` draws, without drawing (no matplotlib needed)."""
    _check_methods(methods)
    window = window_of([track], start, end)
    times = sample_times([track.times], samples, *window)
    series = [_series(method, track, method, times, order, loop) for method in methods]
    labels = {method: f"auto ({track.interpolation})" if method == "auto" else method for method in methods}
    return PlotData(series, [(0, track.times)], order, window, labels=labels)


def compute_overlay(track_a: Track, track_b: Track, labels=("A", "B"), method: str = "auto",
                    order: str = DEFAULTS["order"], samples: int = DEFAULTS["samples"], loop: bool = False,
                    start: float | None = None, end: float | None = None,
                    tolerance: float | None = None) -> PlotData:
    """What :func:`plot_overlay` draws: both tracks on one grid and the angle between them.

    B's samples are put in A's hemisphere (``q ≡ -q``) so that equal rotations draw
    as one curve. ``tolerance`` is in radians (drawn in degrees).
    """
    _check_methods([method])
    window = window_of([track_a, track_b], start, end)
    times = sample_times([track_a.times, track_b.times], samples, *window)
    first, second = (_series(label, track, method, times, order, loop)
                     for label, track in zip(labels, (track_a, track_b)))
    second.quats = _hemisphere(first.quats, second.quats)
    difference = np.degrees(angle(first.quats, second.quats))
    return PlotData([first, second], [(0, track_a.times), (1, track_b.times)], order, window, (times, difference),
                    None if tolerance is None else math.degrees(tolerance), labels={label: label for label in labels})


def _hemisphere(reference: np.ndarray, quats: np.ndarray) -> np.ndarray:
    """``quats`` with each sample negated where it is in the other hemisphere from ``reference``'s."""
    return quats * np.where(np.sum(reference * quats, axis=-1) < 0, -1.0, 1.0)[:, None]


def _at_keys(times: np.ndarray, key_times: np.ndarray) -> np.ndarray:
    """Indices of the grid ``times`` at the key times found on it."""
    index = np.clip(np.searchsorted(times, key_times), 0, times.size - 1)
    return index[times[index] == key_times]


def _component_colours(names) -> list[str]:
    return [COMPONENT_COLOURS.get(name.lower(), CYCLE[i % len(CYCLE)]) for i, name in enumerate(names)]


def _in_view(times: np.ndarray, window) -> np.ndarray:
    return times[(times >= window[0]) & (times <= window[1])]


def _key_colour(index: int, count: int) -> str:
    """Keys of one track in black; of two files, each in the colour of its speed line."""
    return KEY_COLOUR if count == 1 else SERIES_COLOURS[index % len(SERIES_COLOURS)]


def _mark_keys(axes, key_times, key_values, colours, window, edge: int = 0, pixels: int = 1000,
               dots: bool = True, colour: str = KEY_COLOUR) -> str:
    """Keys on one panel: dots on the curves when few are in view, else ticks on an edge.

    ``edge`` 0 puts the ticks on the bottom edge, 1 on the top (a second file).
    Returns ``"dots"`` or ``"ticks"`` (for the legend).
    """
    from matplotlib.markers import TICKDOWN, TICKUP

    shown = (key_times >= window[0]) & (key_times <= window[1])
    if dots and np.count_nonzero(shown) <= KEY_MARKERS:
        marker, size = ("o", 5.5) if edge == 0 else ("D", 3.5)  # B's inside A's where they coincide
        for column, colour in enumerate(colours):
            axes.plot(key_times[shown], key_values[shown, column], linestyle="none", marker=marker, markersize=size,
                      markerfacecolor=colour, markeredgecolor=colour, markeredgewidth=0.6, zorder=5)
        return "dots"
    times = key_times[shown]
    every = max(1, math.ceil(times.size / max(1, pixels // 3)))  # ticks at least 3 pixels apart
    axes.plot(times[::every], np.full(times[::every].size, float(edge)), linestyle="none",
              marker=TICKUP if edge == 0 else TICKDOWN, markersize=7, markeredgewidth=0.6, color=colour,
              alpha=0.7, transform=axes.get_xaxis_transform(), zorder=5)
    return "ticks"


def _draw_components(axes, data_series, names, values_of, key_sets, window, pixels, Line2D, outside, title=None,
                     labels=None):
    colours = _component_colours(names)
    for index, series in enumerate(data_series):
        values = values_of(series)
        for column, colour in enumerate(colours):
            axes.plot(series.times, values[:, column], color=colour, linestyle=STYLES[index % len(STYLES)],
                      linewidth=1.2)
    marks = [_mark_keys(axes, times, values, colours, window, edge=i % 2, pixels=pixels,
                        colour=_key_colour(i, len(key_sets))) for i, (times, values) in enumerate(key_sets)]
    handles = [Line2D([], [], color=c, label=n) for c, n in zip(colours, names)]
    if len(data_series) > 1:
        handles += [Line2D([], [], color="grey", linestyle=STYLES[i % len(STYLES)],
                           label=(labels or {}).get(s.label, s.label)) for i, s in enumerate(data_series)]
    for i, mark in enumerate(marks):
        owner = "keys" if len(marks) == 1 else f"keys {'AB'[i] if i < 2 else i}"
        if mark == "dots":
            handles.append(Line2D([], [], color=_key_colour(i, len(marks)), marker="o" if i % 2 == 0 else "D", linestyle="none",
                                  markerfacecolor="white", label=owner))
        else:
            where = "" if len(marks) == 1 else (" (bottom)" if i % 2 == 0 else " (top)")
            handles.append(Line2D([], [], color=_key_colour(i, len(marks)), marker="|", linestyle="none",
                                  label=f"{owner}{where}"))
    axes.legend(handles=handles, title=title, ncol=2 if len(handles) > 7 else 1, columnspacing=0.8, **outside)


def _draw_speed(axes, data: PlotData, outside) -> None:
    count = len(data.series)
    for index, series in enumerate(data.series):
        colour = COLOURS.get(series.label) or SERIES_COLOURS[index % len(SERIES_COLOURS)]
        width = 1.1 + 1.8 * (count - 1 - index)  # earlier ones wider, underneath: both stay visible
        axes.plot(series.speed_times, series.speed, color=colour, linewidth=width,
                  alpha=0.55 if index < count - 1 else 1.0, solid_capstyle="butt", zorder=2 + index,
                  label=data.labels.get(series.label, series.label))
    axes.legend(**outside)


def _draw_difference(axes, times, values, tolerance, unit_label, outside, name="difference") -> None:
    axes.plot(times, values, color=DIFFERENCE_COLOUR, linewidth=1.2, label=name)
    if values.size:
        worst = int(np.nanargmax(values))
        axes.plot([times[worst]], [values[worst]], linestyle="none", marker="o", markersize=5,
                  color=DIFFERENCE_COLOUR, label=f"max {values[worst]:.4g}{unit_label} at {times[worst]:.4g} s")
    if tolerance is not None:
        axes.axhline(tolerance, color="#444444", linestyle="--", linewidth=1.0,
                     label=f"tolerance {tolerance:.4g}{unit_label}")
    axes.set_ylim(bottom=0)
    axes.legend(**outside)


def figure(data: PlotData, title: str | None = None, width: int = DEFAULTS["width"],
           height: int = DEFAULTS["height"], dpi: int = DEFAULTS["dpi"]):
    """A matplotlib ``Figure`` of ``data`` (three panels, four with a difference), on an Agg canvas."""
    fig, axes, Line2D = _figure(width, height, dpi, 3 if data.difference is None else 4)
    draw_track(axes, data, int(width * 0.7), Line2D)
    _finish(fig, axes, data.window, title or f"{data.series[0].track.target} rotation")
    return fig


def draw_track(axes, data: PlotData, pixels: int, Line2D) -> None:
    """The panels of ``data`` on ``axes`` (three, four with a difference): components, Euler, speed."""
    quat_axes, euler_axes, speed_axes = axes[:3]
    at_keys = [(data.series[i], _at_keys(data.series[i].times, key_times)) for i, key_times in data.keys]
    key_sets = [(series.times[index], series.quats[index]) for series, index in at_keys]
    _draw_components(quat_axes, data.series, "wxyz", lambda s: s.quats, key_sets, data.window, pixels, Line2D,
                     OUTSIDE, labels=data.labels)
    euler_keys = [(series.times[index], series.euler[index]) for series, index in at_keys]
    angle_names = [f"{axis} (angle {i + 1})" for i, axis in enumerate(data.order)]
    colours = _component_colours(data.order)
    for index, series in enumerate(data.series):
        for column, colour in enumerate(colours):
            euler_axes.plot(series.times, series.euler[:, column], color=colour,
                            linestyle=STYLES[index % len(STYLES)], linewidth=1.2)
    for i, (times, values) in enumerate(euler_keys):
        _mark_keys(euler_axes, times, values, colours, data.window, edge=i % 2, pixels=pixels,
                   colour=_key_colour(i, len(euler_keys)))
    euler_axes.legend(handles=[Line2D([], [], color=c, label=n) for c, n in zip(colours, angle_names)], **OUTSIDE)
    _draw_speed(speed_axes, data, OUTSIDE)
    for i, (times, _) in enumerate(key_sets):  # the speed panel marks keys by ticks only: no wall of lines
        _mark_keys(speed_axes, times, None, (), data.window, edge=i % 2, pixels=pixels, dots=False,
                   colour=_key_colour(i, len(key_sets)))
    quat_axes.set_ylabel("quaternion")
    euler_axes.set_ylabel(f"Euler {data.order} (°)")
    speed_axes.set_ylabel("angular speed (°/s)")
    if data.difference is not None:
        times, degrees = data.difference
        _draw_difference(axes[3], times, degrees, data.tolerance, "°", OUTSIDE, name="angle between")
        axes[3].set_ylabel("angle between (°)")


def plot_track(track: Track, output: str, methods=DEFAULTS["methods"], order: str = DEFAULTS["order"], *,
               title: str | None = None, loop: bool = False, samples: int = DEFAULTS["samples"],
               start: float | None = None, end: float | None = None,
               width: int = DEFAULTS["width"], height: int = DEFAULTS["height"], dpi: int = DEFAULTS["dpi"],
               inputs=(), overwrite: bool = False) -> PlotData:
    """Draw ``track`` (quaternion, Euler and angular-speed panels) to a PNG or SVG file.

    Parameters
    ----------
    track : Track
        A rotation track.
    output : str
        ``*.png`` (``width`` x ``height`` pixels) or ``*.svg`` (the same size in
        points at 72 per inch of ``dpi``); written atomically through
        :func:`quatanim.io.atomic.open_output`.
    methods : sequence of str
        Interpolations to compare, from :data:`quatanim.resample.METHODS`.
    order : str
        Euler order of the middle panel (scipy convention).
    start, end : float, optional
        The time window shown (default: the keys' range); it is sampled as densely
        as the whole track would be.
    inputs, overwrite
        As for :func:`~quatanim.io.atomic.open_output` (refuse to overwrite an input).

    Returns
    -------
    PlotData
        The arrays that were drawn.
    """
    fmt = output_format(output)
    _matplotlib()  # fail before any work when matplotlib is missing
    data = compute(track, methods, order, samples, loop, start, end)
    _save(figure(data, title=title, width=width, height=height, dpi=dpi), output, fmt, dpi, inputs, overwrite)
    return data


def plot_overlay(track_a: Track, track_b: Track, output: str, labels=("A", "B"), method: str = "auto",
                 order: str = DEFAULTS["order"], *, tolerance: float | None = None, title: str | None = None,
                 loop: bool = False, samples: int = DEFAULTS["samples"], start: float | None = None,
                 end: float | None = None, width: int = DEFAULTS["width"], height: int = DEFAULTS["height"],
                 dpi: int = DEFAULTS["dpi"], inputs=(), overwrite: bool = False) -> PlotData:
    """Draw the same track from two files over each other, and the angle between them.

    Both are played as their files define them (``method="auto"``) unless a method
    is given; ``tolerance`` (radians) is drawn as a line on the angle panel.
    Otherwise as :func:`plot_track`.
    """
    fmt = output_format(output)
    _matplotlib()
    data = compute_overlay(track_a, track_b, labels, method, order, samples, loop, start, end, tolerance)
    _save(figure(data, title=title, width=width, height=height, dpi=dpi), output, fmt, dpi, inputs, overwrite)
    return data
