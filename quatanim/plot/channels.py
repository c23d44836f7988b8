"""The channels of two files that differ most (``quatanim diff --plot`` on a file with one rotation track)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .common import DEFAULTS, OUTSIDE, _figure, _finish, _matplotlib, _save, output_format
from .motion import sample_times
from .tracks import Series, _at_keys, _draw_components, _draw_difference, _hemisphere


def draw_channel(axes, report, channel, window, pixels: int, Line2D, tolerance: float | None = None,
                 tolerance_distance: float | None = None, samples: int = DEFAULTS["samples"]) -> None:
    """Two panels of one :class:`~quatanim.diff.ChannelDiff`: A's and B's values, then their difference.

    Both are played as their files define them on the grid of :func:`sample_times`
    over both tracks' keys; the difference is measured as the report measures it
    (degrees, or the displacement at the channel's lever), with the gate's bound
    as a line when one is given.
    """
    from ..diff import compare
    from ..skeleton import displacement
    from ..resample import play_tracks

    a, b = channel.track_a, channel.track_b
    times = sample_times([a.times, b.times], samples, *window)
    (errors,) = compare([a], [b], times)
    if channel.path == "rotation":
        errors = np.degrees(errors) if channel.lever is None else displacement(errors, channel.lever)
    played = play_tracks([a, b], times)
    if channel.path == "rotation":
        played[1] = _hemisphere(played[0], played[1])
        names = "wxyz"
    else:
        components = played[0].shape[1]
        names = "xyz" if channel.path in ("translation", "scale") else [
            f"{'weight' if channel.path == 'weights' else 'component'} {i}" for i in range(components)]
    series = [Series(label, track, "auto", times, values, None, None, None)
              for label, track, values in zip((report.a, report.b), (a, b), played)]
    keys = [(times[i], values[i]) for values, i in ((played[0], _at_keys(times, a.times)),
                                                     (played[1], _at_keys(times, b.times)))]
    _draw_components(axes[0], series, names, lambda s: s.quats, keys, window, pixels, Line2D, OUTSIDE,
                     title=f"{channel.node} {channel.path}")
    axes[0].set_ylabel(channel.path)
    bound = report.bound(channel, tolerance, tolerance_distance)
    _draw_difference(axes[1], times, errors, bound, "°" if channel.unit == "deg" else "", OUTSIDE,
                     name="difference")
    axes[1].set_ylabel(f"difference ({channel.unit})")


def plot_diff(report, output: str, count: int | None = None, *, tolerance: float | None = None,
              tolerance_distance: float | None = None, samples: int = DEFAULTS["samples"],
              width: int = DEFAULTS["width"], height: int | None = None, dpi: int = DEFAULTS["dpi"],
              inputs=(), overwrite: bool = False) -> list:
    """Draw the worst channels of a :class:`~quatanim.diff.DiffReport`: values of both files, and their difference.

    Two panels per channel (:meth:`~quatanim.diff.DiffReport.worst`, ``count``
    of them, default ``DEFAULTS["plot_channels"]`` of :mod:`quatanim.diff`):
    the components of A (solid) and B (dashed), keys marked as in
    :func:`~quatanim.plot.plot_track`; then the difference over time on a dense
    grid (degrees, or the report's units), with the gate's bound as a line when
    one is given. ``height`` defaults to 300 pixels per channel. Returns the
    channels drawn. (:func:`~quatanim.plot.plot_diff_overview` draws every node
    at once.)
    """
    from ..diff import DEFAULTS as DIFF_DEFAULTS

    fmt = output_format(output)
    _matplotlib()
    channels = report.worst(DIFF_DEFAULTS["plot_channels"] if count is None else count, tolerance,
                            tolerance_distance)
    if not channels:
        raise InputError("no channel is in both files; nothing to draw")
    height = height or 300 * len(channels) + 100
    fig, axes, Line2D = _figure(width, height, dpi, 2 * len(channels), [3, 2] * len(channels))
    window = channels_window(channels)
    for index, channel in enumerate(channels):
        draw_channel(axes[2 * index:2 * index + 2], report, channel, window, int(width * 0.7), Line2D, tolerance,
                     tolerance_distance, samples)
    what = "the channel that differs most" if len(channels) == 1 else f"the {len(channels)} channels that differ most"
    _finish(fig, axes, window, f"{report.a} vs {report.b}: {what}")
    _save(fig, output, fmt, dpi, inputs, overwrite)
    return channels


def channels_window(channels) -> tuple[float, float]:
    """The time range of the channels' tracks in both files (s)."""
    return (float(min(min(c.track_a.times[0], c.track_b.times[0]) for c in channels)),
            float(max(max(c.track_a.times[-1], c.track_b.times[-1]) for c in channels)))
