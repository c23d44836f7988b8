"""A picture of one rotation track: what ``quatanim plot`` draws.

Three panels over time, sharing the time axis:

1. the quaternion components ``w, x, y, z`` of the curve,
2. its Euler angles in a chosen order (default :data:`DEFAULTS` ``["order"]``,
   ``ZYX`` = yaw, pitch, roll), unwrapped continuously
   (``to_euler(..., continuous=True)``) so that a turn past 180° does not jump,
3. its angular speed ``|ω| = angle(q_k, q_{k+1}) / (t_{k+1} - t_k)`` in °/s,

with one colour per interpolation method and the keys marked (black dots on
the first two panels, dotted vertical lines on the third). Slerp's speed is
constant between keys and jumps at them; squad's is continuous, so the
difference is visible at a glance.

The curves are exactly what ``quatanim resample`` computes: each method is
sampled with :func:`quatanim.resample.resample_clip` on a dense frame grid
(:func:`sample_curves`); plotting never touches the input data. Keys are drawn
normalised and hemisphere-aligned (:func:`quatanim.quat.unflip`), as the
curves use them, so the dots lie on the curves.

matplotlib is an optional extra (``pip install 'quatanim[plot]'``), imported
only when drawing, without pyplot (a bare ``Figure`` on the Agg canvas): no
window, no global backend switch, safe in servers and threads.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError, QuatanimError
from .quat import angle, normalize, unflip
from .track import Asset, Clip, Track, select_clips

#: Defaults of :func:`plot_track`, reused by ``quatanim plot``.
DEFAULTS = {
    "methods": ("slerp", "squad"),
    "order": "ZYX",
    "width": 1200,  # pixels of a PNG (SVG: the same size in points at 72/in: 864 x 648 pt at dpi 100)
    "height": 900,
    "dpi": 100,
    "samples": 1200,  # frames of the dense grid each method is sampled on (at least)
}

#: Frames per key interval at least, so that dense keys (mocap) are still drawn between keys.
SAMPLES_PER_INTERVAL = 16
#: Upper bound of the frames drawn per method (10,000 keys x 16 = 160,000 fits).
MAX_SAMPLES = 200_000

#: Output suffix -> matplotlib format.
FORMATS = {".png": "png", ".svg": "svg"}

#: One colour per method (matplotlib's tab10 colours), keys in black.
COLOURS = {"auto": "#2ca02c", "slerp": "#1f77b4", "squad": "#d62728", "step": "#9467bd"}
KEY_COLOUR = "black"
#: Line style per component / Euler angle.
STYLES = ("-", "--", "-.", ":")

INSTALL_HINT = "pip install 'quatanim[plot]'"


@dataclass
class PlotData:
    """What is drawn: the key data and, per method, the sampled curve.

    Attributes
    ----------
    track : Track
        The rotation track plotted (as read, unchanged).
    keys : ndarray, shape (n, 4)
        Its keys normalised and hemisphere-aligned, as drawn.
    times : dict of str -> ndarray, shape (m,)
        Sample times per method.
    curves : dict of str -> ndarray, shape (m, 4)
        The sampled quaternions per method (:func:`sample_curves`).
    euler : dict of str -> ndarray, shape (m, 3)
        Continuous Euler angles in degrees, ``order`` as given.
    speed_times, speed : dict of str -> ndarray, shape (m - 1,)
        Interval midpoints and angular speed (°/s); NaN for an interval with a
        key strictly inside (it would average two segments).
    order : str
    """

    track: Track
    keys: np.ndarray
    order: str
    times: dict = field(default_factory=dict)
    curves: dict = field(default_factory=dict)
    euler: dict = field(default_factory=dict)
    speed_times: dict = field(default_factory=dict)
    speed: dict = field(default_factory=dict)


def select_track(asset: Asset, node: str | None = None, animation=None) -> tuple[Clip, Track]:
    """The clip and rotation track to plot: ``node``'s (default: the first rotation track).

    ``animation`` is a clip name or index as for ``--animation`` (default: the first clip).
    Raises :class:`~quatanim.errors.InputError` listing what the file has.
    """
    if not asset.clips:
        raise InputError("the file has no animations; expected at least one rotation track", asset.path)
    clip = asset.clips[select_clips(asset, [animation])[0] if animation is not None else 0]
    rotations = [track for track in clip.tracks if track.path == "rotation"]
    if not rotations:
        raise InputError(f"animation {clip.name!r} has no rotation track; expected one to plot", asset.path)
    if node is None:
        return clip, rotations[0]
    for track in rotations:
        if track.target == node:
            return clip, track
    names = ", ".join(repr(t.target) for t in rotations)
    raise InputError(f"no rotation track for node {node!r} in animation {clip.name!r}; the file has: {names}",
                     asset.path)


def sample_curves(track: Track, methods=DEFAULTS["methods"], samples: int = DEFAULTS["samples"],
                  loop: bool = False) -> tuple[dict, dict]:
    """Sample ``track`` with each method exactly as ``quatanim resample`` would.

    Each method runs :func:`quatanim.resample.resample_clip` on a one-track
    clip at ``fps = (frames - 1) / duration``, with ``frames`` the largest of
    ``samples`` and :data:`SAMPLES_PER_INTERVAL` per key interval, at most
    :data:`MAX_SAMPLES`.

    Returns
    -------
    times, curves : dict of str -> ndarray
        Per method, the frame times ``(m,)`` and quaternions ``(m, 4)``.
    """
    from .resample import METHODS, resample_clip

    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InputError(f"unknown method {', '.join(map(repr, unknown)) or '(none)'}; expected some of "
                         f"{', '.join(METHODS)}")
    start, end = track.duration
    duration = end - start
    frames = min(max(int(samples), SAMPLES_PER_INTERVAL * (track.times.size - 1) + 1, 2), MAX_SAMPLES)
    fps = (frames - 1) / duration if duration > 0 else 1.0
    times, curves = {}, {}
    for method in methods:
        clip = resample_clip(Clip("plot", [track]), fps, method=method, loop=loop)
        (frames,) = clip.tracks
        times[method] = frames.times
        curves[method] = frames.values
    return times, curves


def angular_speed(times, quats) -> tuple[np.ndarray, np.ndarray]:
    """Midpoints and mean angular speed (°/s) of each interval of a sampled curve.

    ``speed_k = angle(q_k, q_{k+1}) / (t_{k+1} - t_k)`` with the geodesic angle
    of :func:`quatanim.quat.angle`.
    """
    times = np.asarray(times, dtype=np.float64)
    if times.size < 2:
        return np.zeros(0), np.zeros(0)
    steps = angle(quats[:-1], quats[1:])
    return 0.5 * (times[1:] + times[:-1]), np.degrees(steps / np.diff(times))


def compute(track: Track, methods=DEFAULTS["methods"], order: str = DEFAULTS["order"],
            samples: int = DEFAULTS["samples"], loop: bool = False) -> PlotData:
    """Everything :func:`plot_track` draws, without drawing (no matplotlib needed)."""
    from .convert import to_euler

    keys = unflip(normalize(track.values), axis=0)
    data = PlotData(track=track, keys=keys, order=order)
    data.times, data.curves = sample_curves(track, methods, samples, loop)
    for method, quats in data.curves.items():
        data.euler[method] = to_euler(quats, order, degrees=True, continuous=True)
        midpoints, speed = angular_speed(data.times[method], quats)
        # An interval with a key strictly inside averages two segments (and, where the motion
        # reverses at the key, shows a false dip): leave it out, so a jump reads as a jump.
        grid = data.times[method]
        straddled = np.searchsorted(track.times, grid[:-1], side="right") < np.searchsorted(track.times, grid[1:])
        data.speed_times[method], data.speed[method] = midpoints, np.where(straddled, np.nan, speed)
    return data


def _matplotlib():
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
    except ImportError:
        raise QuatanimError(f"plotting needs matplotlib, an optional extra; install it with: {INSTALL_HINT}") from None
    return Figure, FigureCanvasAgg, Line2D


def figure(data: PlotData, title: str | None = None, width: int = DEFAULTS["width"],
           height: int = DEFAULTS["height"], dpi: int = DEFAULTS["dpi"]):
    """A matplotlib ``Figure`` of ``data`` (three panels), on an Agg canvas."""
    Figure, FigureCanvasAgg, Line2D = _matplotlib()
    from .convert import to_euler

    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    quat_axes, euler_axes, speed_axes = fig.subplots(3, 1, sharex=True)
    track = data.track
    key_euler = to_euler(data.keys, data.order, degrees=True, continuous=True)

    for method in data.curves:
        colour = COLOURS.get(method, None)
        for component, style in zip(range(4), STYLES):
            quat_axes.plot(data.times[method], data.curves[method][:, component], color=colour, linestyle=style,
                           linewidth=1.2)
        for component in range(3):
            euler_axes.plot(data.times[method], data.euler[method][:, component], color=colour,
                            linestyle=STYLES[component], linewidth=1.2)
        speed_axes.plot(data.speed_times[method], data.speed[method], color=colour, linewidth=1.2,
                        label=_method_label(method, track))
    for component in range(4):
        quat_axes.plot(track.times, data.keys[:, component], linestyle="none", marker="o", markersize=3.5,
                       color=KEY_COLOUR)
    for component in range(3):
        euler_axes.plot(track.times, key_euler[:, component], linestyle="none", marker="o", markersize=3.5,
                        color=KEY_COLOUR)
    for time in track.times[: 500]:  # beyond that the lines would only grey the panel
        speed_axes.axvline(time, color=KEY_COLOUR, linestyle=":", linewidth=0.6, alpha=0.5)

    quat_axes.set_ylabel("quaternion")
    euler_axes.set_ylabel(f"Euler {data.order} (°)")
    speed_axes.set_ylabel("angular speed (°/s)")
    speed_axes.set_xlabel("time (s)")
    for axes in (quat_axes, euler_axes, speed_axes):
        axes.grid(True, alpha=0.3)
    # Legends right of the panels, where they hide no curve.
    fig.subplots_adjust(left=0.08, right=0.8, top=0.92, bottom=0.07, hspace=0.12)
    outside = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0, "fontsize": "small"}
    component_handles = [Line2D([], [], color="grey", linestyle=s, label=n) for s, n in zip(STYLES, "wxyz")]
    component_handles.append(Line2D([], [], color=KEY_COLOUR, marker="o", linestyle="none", label="keys"))
    quat_axes.legend(handles=component_handles, **outside)
    angle_names = [f"{axis} (angle {i + 1})" for i, axis in enumerate(data.order)]
    euler_axes.legend(handles=[Line2D([], [], color="grey", linestyle=s, label=n) for s, n in zip(STYLES, angle_names)],
                      **outside)
    speed_axes.legend(**outside)
    fig.suptitle(title or f"{track.target} rotation")
    return fig


def _method_label(method: str, track: Track) -> str:
    return f"auto ({track.interpolation})" if method == "auto" else method


def output_format(path: str) -> str:
    """``"png"`` or ``"svg"`` from the suffix of ``path``; anything else raises InputError."""
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in FORMATS:
        raise InputError(f"cannot tell the image format from the suffix {suffix or '(none)'!r}; "
                         f"expected a file name ending in {' or '.join(FORMATS)}", path)
    return FORMATS[suffix]


def plot_track(track: Track, output: str, methods=DEFAULTS["methods"], order: str = DEFAULTS["order"], *,
               title: str | None = None, loop: bool = False, samples: int = DEFAULTS["samples"],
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
    inputs, overwrite
        As for :func:`~quatanim.io.atomic.open_output` (refuse to overwrite an input).

    Returns
    -------
    PlotData
        The arrays that were drawn.
    """
    from .io.atomic import open_output

    fmt = output_format(output)
    _matplotlib()  # fail before any work when matplotlib is missing
    data = compute(track, methods, order, samples, loop)
    fig = figure(data, title=title, width=width, height=height, dpi=dpi)
    metadata = {"Date": None} if fmt == "svg" else {}
    with open_output(output, "wb", inputs=inputs, overwrite=overwrite) as stream:
        fig.savefig(stream, format=fmt, dpi=dpi, metadata=metadata)
    return data
