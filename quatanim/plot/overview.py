"""Pictures of a whole skeleton: what moves (``quatanim plot``), where two files differ (``diff --plot``).

An overview has one row per node, ordered as the hierarchy (parents before
children, each label indented by its depth), and a value per node over time as a
colour strip with one shared, labelled colour scale:

- :func:`plot_overview`: the angular speed (°/s) of every rotation track; under
  it the panels of :func:`~quatanim.plot.plot_track` for the node that turns most
  (largest total rotation), named in the title;
- :func:`plot_diff_overview`: the difference per node over time of a
  :class:`~quatanim.diff.DiffReport` (degrees, or file units with ``--distance``),
  the gate's bound marked on the colour scale, and the panels of
  :func:`~quatanim.plot.plot_diff` for the worst node;
- :func:`plot_node_values`: any value per node over time (nodes x times) with a
  unit and an optional tolerance; :func:`plot_shell_errors` is its entry point
  for the world-space shell error of ``diff --shell D``.

Each strip is drawn from per-pixel extremes (:func:`~quatanim.plot.motion.pixel_extremes`),
not from every sample: the upper half of a row is the largest value within each
pixel's time span, the lower half the smallest, so a spike shorter than a pixel
shows and a clip of 100,000 frames costs a few hundred columns. Rows are 14 to 28
pixels high (labels never overlap); the figure grows with the number of nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .common import DEFAULTS, OUTSIDE, _matplotlib, _save, new_figure, output_format
from .motion import (MAX_DEPTH, Strips, column_edges, hierarchy_of, largest, node_motion, node_order, strips_of,
                     window_of)

#: Layout of an overview, in pixels (points in an SVG), and its colour map.
OVERVIEW = {
    "row_height": (14, 28),     # smallest and largest height of a row
    "strips_height": 560,       # the strips' height when rows need not be smaller or larger
    "min_strips_height": 140,
    "panel_height": 200,        # each detail panel
    "indent": 12,               # per level of the hierarchy
    "colour_map": "magma_r",    # 0 is pale, the largest value dark
    "below_tolerance": "Blues",  # with a tolerance: up to it (pale to mid blue) ...
    "above_tolerance": "Reds",   # ... and beyond it (red to dark red)
    "no_value": "#d9d9d9",      # a pixel without a value (a STEP jump)
    "highlight": "#0a7d2c",     # the outline of the row whose details are drawn
}
TOP, GAP, PANEL_GAP, BOTTOM, LABEL_PAD = 64, 64, 16, 48, 8
#: Fraction of the width left of the legends and the colour scale (as the single-node picture).
RIGHT = 0.79
#: How the report's units are written on a colour scale.
UNITS_SHOWN = {"deg": "°", "units": "file units"}


@dataclass
class Layout:
    """Where an overview's parts go (pixels from the top left): strips, then detail panels."""

    width: int
    dpi: int
    left: int
    right: int
    row: float
    strips: int
    panels: list
    font: float  # label size, pixels

    @property
    def columns(self) -> int:
        """Pixel columns of the strips: one per pixel of their width."""
        return max(1, self.right - self.left)

    @property
    def height(self) -> int:
        return int(TOP + self.strips + GAP + sum(self.panels) + PANEL_GAP * max(0, len(self.panels) - 1) + BOTTOM)


def overview_layout(names, depths, panels, width: int = DEFAULTS["width"], dpi: int = DEFAULTS["dpi"]) -> Layout:
    """Rows of 14-28 pixels, a label column as wide as the longest indented name, ``panels`` heights below."""
    count = max(1, len(names))
    low, high = OVERVIEW["row_height"]
    row = min(high, max(low, OVERVIEW["strips_height"] / count))
    strips = int(round(max(row * count, OVERVIEW["min_strips_height"])))
    font = min(13.0, 0.72 * strips / count)
    text = max((min(d, MAX_DEPTH) * OVERVIEW["indent"] + 0.62 * font * len(n) for n, d in zip(names, depths)),
               default=0.0)
    left = int(math.ceil(min(0.35 * width, max(80.0, LABEL_PAD + text + 12))))
    return Layout(int(width), int(dpi), left, int(RIGHT * width), strips / count, strips, list(panels), font)


@dataclass
class Detail:
    """The panels under the strips: of which node, titled how, and what they draw.

    ``data`` is a :class:`~quatanim.plot.PlotData` (the single-node panels), a
    :class:`~quatanim.diff.ChannelDiff` (A's and B's values and their difference;
    ``report`` with it, and the gate's ``tolerance`` (radians) and
    ``tolerance_distance`` as :meth:`~quatanim.diff.DiffReport.bound` takes them),
    or ``(times, values)`` of the node (one panel: its value over time, and
    ``tolerance`` in the strips' unit as a line).
    """

    node: str
    title: str
    data: object
    report: object = None
    tolerance: float | None = None
    tolerance_distance: float | None = None


@dataclass
class Overview:
    """What an overview draws: the :class:`~quatanim.plot.motion.Strips`, the layout, the detail, the title.

    ``figure`` is the matplotlib ``Figure`` once drawn (``plot_*`` functions,
    :func:`overview_figure`), for reading back what was drawn.
    """

    strips: Strips
    layout: Layout
    detail: Detail
    title: str
    figure: object = field(default=None, repr=False)


def _label(name: str, depth: int, layout: Layout) -> str:
    room = (layout.left - LABEL_PAD - 12 - min(depth, MAX_DEPTH) * OVERVIEW["indent"]) / (0.62 * layout.font)
    return name if len(name) <= room + 1e-6 else name[:max(1, int(room) - 1)] + "…"


def _panel_heights(data) -> list:
    from ..diff import ChannelDiff
    from .tracks import PlotData

    height = OVERVIEW["panel_height"]
    if isinstance(data, PlotData):
        return [height] * (3 if data.difference is None else 4)
    if isinstance(data, ChannelDiff):
        return [int(1.2 * height), int(0.8 * height)]
    return [height]


# ---------------------------------------------------------------------------
# What moves


def compute_overview(clip, asset=None, methods=DEFAULTS["methods"], order: str = DEFAULTS["order"],
                     samples: int = DEFAULTS["samples"], loop: bool = False, start: float | None = None,
                     end: float | None = None, width: int = DEFAULTS["width"], dpi: int = DEFAULTS["dpi"],
                     name: str | None = None) -> Overview:
    """The angular speed of every rotation track of ``clip``, and the panels of the one that turns most.

    Rows are ordered by the hierarchy of ``asset`` (:func:`~quatanim.plot.motion.node_order`;
    the file's order without one). Each track is played as its file defines it
    (:func:`~quatanim.plot.motion.node_motion`); the detail panels are those of
    :func:`~quatanim.plot.compute` (``methods``, ``order``, ``loop``) for the track
    with the largest total rotation over ``[start, end]``. The title names the
    clip, ``name`` (the file's, when given) and that node. No matplotlib needed.
    """
    from .tracks import compute

    rotations = [track for track in clip.tracks if track.path == "rotation"]
    if not rotations:
        raise InputError(f"animation {clip.name!r} has no rotation track; expected one to plot")
    rows, depths = node_order([track.target for track in rotations], hierarchy_of(asset))
    tracks = [rotations[i] for i in rows]
    names = [track.target for track in tracks]
    window = window_of(tracks, start, end)
    layout = overview_layout(names, depths, [OVERVIEW["panel_height"]] * 3, width, dpi)
    edges = column_edges(window, layout.columns)
    totals, low, high = node_motion(tracks, window, edges, loop=loop)
    chosen = largest(totals)
    strips = Strips(names, depths, edges, low, high, "angular speed", "°/s", None, chosen, totals)
    shown = window if window[1] > window[0] else (None, None)
    data = compute(tracks[chosen], methods, order, samples, loop, *shown)
    duration = window[1] - window[0]
    detail = Detail(names[chosen], f"{names[chosen]} rotation ({tracks[chosen].interpolation} keys) — turns most: "
                                   f"{totals[chosen]:.4g}° in {duration:.4g} s, up to {strips.peaks[chosen]:.4g}°/s",
                    data)
    title = (f"{clip.name}{f' — {name}' if name else ''}: angular speed of {len(names)} nodes; "
             f"below, {names[chosen]}, which turns most")
    return Overview(strips, layout, detail, title)


def plot_overview(clip, output: str, asset=None, methods=DEFAULTS["methods"], order: str = DEFAULTS["order"], *,
                  name: str | None = None, loop: bool = False, samples: int = DEFAULTS["samples"],
                  start: float | None = None, end: float | None = None, width: int = DEFAULTS["width"],
                  dpi: int = DEFAULTS["dpi"], inputs=(), overwrite: bool = False) -> Overview:
    """Draw the overview of ``clip`` (:func:`compute_overview`) to a PNG or SVG file; returns what was drawn.

    ``width`` is in pixels (points in an SVG); the height follows from the number
    of nodes (:func:`overview_layout`). ``inputs``, ``overwrite`` as for
    :func:`~quatanim.plot.plot_track`.
    """
    fmt = output_format(output)
    _matplotlib()
    overview = compute_overview(clip, asset, methods, order, samples, loop, start, end, width, dpi, name)
    overview.figure = overview_figure(overview)
    _save(overview.figure, output, fmt, dpi, inputs, overwrite)
    return overview


# ---------------------------------------------------------------------------
# Where two files differ, and any value per node


def diff_overview(report, tolerance: float | None = None, tolerance_distance: float | None = None, assets=(),
                  width: int = DEFAULTS["width"], dpi: int = DEFAULTS["dpi"]) -> Overview | None:
    """The difference per rotation channel over time of a :class:`~quatanim.diff.DiffReport`, or None.

    One animation is drawn: that of the rotation channel that differs most (all
    rotations share the gate's bound); its rotation channels are the rows, ordered
    by the hierarchy of the first of ``assets`` that has one, coloured by the
    report's difference at each time of the animation's grid (degrees; file units
    with ``distance``). The gate's bound (:meth:`~quatanim.diff.DiffReport.bound`)
    is marked on the colour scale. None when that animation has fewer than two
    rotation channels (:func:`~quatanim.plot.plot_diff` draws those).
    """
    rotations = [c for c in report.channels if c.path == "rotation"]
    if not rotations:
        return None
    worst = max(rotations, key=lambda c: c.max)
    channels = [c for c in rotations if c.animation == worst.animation]
    if len(channels) < 2:
        return None
    hierarchy = next((h for h in map(hierarchy_of, assets) if h is not None), None)
    rows, depths = node_order([c.node for c in channels], hierarchy)
    channels = [channels[i] for i in rows]
    names = [c.node for c in channels]
    bound = report.bound(worst, tolerance, tolerance_distance)
    quantity = "difference" if worst.lever is None else "difference at the chain end"
    unit = UNITS_SHOWN.get(worst.unit, worst.unit)
    # diff_assets measures every channel of an animation on one grid
    overview = node_values_overview(names, depths, channels[0].times, [c.errors for c in channels],
                                    quantity=quantity, unit=unit, tolerance=bound, chosen=channels.index(worst),
                                    width=width, dpi=dpi,
                                    title=f"{report.a} vs {report.b}, {worst.animation}: difference of "
                                          f"{len(names)} nodes; below, {worst.node}, which differs most")
    gate = "" if bound is None else f" (tolerance {_amount(bound, worst.unit)})"
    title = f"{worst.node} rotation — differs most: {_amount(worst.max, worst.unit)} at {worst.at:.4g} s{gate}"
    overview.detail = Detail(worst.node, title, worst, report, tolerance, tolerance_distance)
    overview.layout.panels = _panel_heights(worst)
    return overview


def _amount(value: float, unit: str) -> str:
    return f"{value:.4g}°" if unit == "deg" else f"{value:.4g} {UNITS_SHOWN.get(unit, unit)}"


def plot_diff_overview(report, output: str, *, tolerance: float | None = None,
                       tolerance_distance: float | None = None, assets=(), width: int = DEFAULTS["width"],
                       dpi: int = DEFAULTS["dpi"], inputs=(), overwrite: bool = False):
    """Draw ``quatanim diff --plot``: the difference overview (:func:`diff_overview`), or the worst channels.

    When the animation that differs most has fewer than two rotation channels,
    draws :func:`~quatanim.plot.plot_diff`'s picture instead and returns its
    channels; otherwise returns the :class:`Overview`.
    """
    from .channels import plot_diff

    fmt = output_format(output)
    _matplotlib()
    overview = diff_overview(report, tolerance, tolerance_distance, assets, width, dpi)
    if overview is None:
        return plot_diff(report, output, tolerance=tolerance, tolerance_distance=tolerance_distance, width=width,
                         dpi=dpi, inputs=inputs, overwrite=overwrite)
    overview.figure = overview_figure(overview)
    _save(overview.figure, output, fmt, dpi, inputs, overwrite)
    return overview


def node_values_overview(names, depths, times, values, *, quantity: str, unit: str, tolerance: float | None = None,
                         chosen: int | None = None, title: str | None = None, width: int = DEFAULTS["width"],
                         dpi: int = DEFAULTS["dpi"]) -> Overview:
    """An overview of any value per node over time, and one panel of the chosen node's value.

    Parameters
    ----------
    names : sequence of str
        One per row, top to bottom (:func:`~quatanim.plot.motion.node_order` puts
        them in hierarchy order).
    depths : sequence of int
        Per row, its indentation.
    times : ndarray, shape (m,)
        Increasing (s).
    values : ndarray, shape (n, m), or a sequence of n arrays of shape (m,)
        Per node, its value at each time (drawn as the line through them).
    quantity, unit : str
        The colour scale's label, ``"shell error"``, ``"file units"``.
    tolerance : float, optional
        In ``unit``: marked on the colour scale and drawn on the panel.
    chosen : int, optional
        The row whose panel is drawn (default: the one with the largest value).
    """
    names = list(names)
    layout = overview_layout(names, list(depths), [OVERVIEW["panel_height"]], width, dpi)
    times = np.asarray(times, dtype=np.float64)
    if times.ndim != 1 or times.size == 0 or np.any(np.diff(times) <= 0) or not np.all(np.isfinite(times)):
        raise InputError("expected `times` to be a non-empty, finite and strictly increasing 1-D array")
    edges = column_edges((float(times[0]), float(times[-1])), layout.columns)
    strips = strips_of(names, list(depths), times, values, edges, quantity, unit, tolerance, chosen)
    row = strips.chosen
    values = np.asarray(values[row], dtype=np.float64)
    worst = int(np.nanargmax(values)) if np.any(np.isfinite(values)) else 0
    suffix = unit if unit == "°" else f" {unit}"
    detail = Detail(names[row], f"{names[row]} — largest {quantity}: {values[worst]:.4g}{suffix} at "
                                f"{times[worst]:.4g} s", (times, values), tolerance=tolerance)
    title = title or f"{quantity} of {len(names)} nodes; below, {names[row]}, the largest"
    return Overview(strips, layout, detail, title)


def plot_node_values(names, depths, times, values, output: str, *, quantity: str, unit: str,
                     tolerance: float | None = None, chosen: int | None = None, title: str | None = None,
                     width: int = DEFAULTS["width"], dpi: int = DEFAULTS["dpi"], inputs=(),
                     overwrite: bool = False) -> Overview:
    """Draw :func:`node_values_overview` to a PNG or SVG file; returns what was drawn."""
    fmt = output_format(output)
    _matplotlib()
    overview = node_values_overview(names, depths, times, values, quantity=quantity, unit=unit,
                                    tolerance=tolerance, chosen=chosen, title=title, width=width, dpi=dpi)
    overview.figure = overview_figure(overview)
    _save(overview.figure, output, fmt, dpi, inputs, overwrite)
    return overview


def plot_shell_errors(names, depths, times, errors, output: str, *, distance: float,
                      tolerance: float | None = None, title: str | None = None, **options) -> Overview:
    """The picture of ``quatanim diff A B --shell D --plot OUT``: the world-space shell error per node over time.

    ``errors`` (nodes x times, file units) as the shell measure gives them (the
    points at ``distance`` around each joint, composed through the hierarchy);
    ``tolerance`` in file units (``--tolerance-distance``). Otherwise as
    :func:`plot_node_values`.
    """
    return plot_node_values(names, depths, times, errors, output, quantity=f"shell error at {distance:g}",
                            unit="file units", tolerance=tolerance, title=title, **options)


def plot_world_diff(report, output: str, *, assets=(), tolerance: float | None = None, **options) -> Overview:
    """``quatanim diff A B --shell D --plot OUT``: :func:`plot_shell_errors` of the animation whose world error
    is largest, one row per node and End Site in hierarchy order (A's hierarchy, else B's)."""
    from ..skeleton import skeleton_of

    worst = max(report.world, key=lambda w: w.max)
    rows = [w for w in report.world if w.animation == worst.animation]
    skeleton = next((s for s in (skeleton_of(a) for a in assets) if s is not None), None)
    hierarchy = None if skeleton is None else (skeleton.point_names, [int(p) for p in skeleton.point_parents])
    order, depths = node_order([w.node for w in rows], hierarchy)
    rows = [rows[i] for i in order]
    values = np.stack([w.errors for w in rows])
    return plot_shell_errors([w.node for w in rows], depths, rows[0].times, values, output, distance=report.shell,
                             tolerance=tolerance, title=f"{report.a} -> {report.b}: {worst.animation}", **options)


def plot_skin_diff(report, output: str, *, tolerance: float | None = None, **options) -> Overview:
    """``quatanim diff A B --skin --plot OUT``: per mesh of the animation whose vertices move most, the largest
    vertex displacement at each time (file units), with a line at ``tolerance`` (``--tolerance-distance``)."""
    worst = max(report.skin, key=lambda s: s.max)
    rows = [s for s in report.skin if s.animation == worst.animation]
    values = np.stack([s.errors for s in rows])
    return plot_node_values([s.mesh for s in rows], [0] * len(rows), rows[0].times, values, output,
                            quantity="vertex displacement", unit="file units", tolerance=tolerance,
                            title=f"{report.a} -> {report.b}: {worst.animation}", **options)


# ---------------------------------------------------------------------------
# Drawing


def overview_figure(overview: Overview):
    """A matplotlib ``Figure`` of ``overview``: the strips, the colour scale, the detail panels."""
    _, _, Line2D = _matplotlib()
    layout, strips = overview.layout, overview.strips
    width, height = layout.width, layout.height
    fig = new_figure(width, height, layout.dpi)

    def rect(left, top, w, h):  # pixels from the top left -> figure fractions
        return [left / width, 1 - (top + h) / height, w / width, h / height]

    strip_axes = fig.add_axes(rect(layout.left, TOP, layout.columns, layout.strips))
    image = _draw_strips(fig, strip_axes, strips, layout)
    colour_axes = fig.add_axes(rect(layout.right + 14, TOP, 14, layout.strips))
    _draw_scale(fig, image, colour_axes, strips)
    top = TOP + layout.strips + GAP
    panels = []
    for h in layout.panels:
        panels.append(fig.add_axes(rect(layout.left, top, layout.columns, h), sharex=strip_axes))
        top += h + PANEL_GAP
    _draw_detail(panels, overview, Line2D)
    for panel in panels:
        panel.grid(True, alpha=0.3)
    for panel in panels[:-1]:
        panel.tick_params(labelbottom=False)
    panels[-1].set_xlabel("time (s)")
    panels[0].set_title(overview.detail.title, loc="left", fontsize="medium", fontweight="bold")
    strip_axes.set_xlim(*strips.window)
    fig.suptitle(overview.title, y=1 - 14 / height, va="top")
    return fig


def _draw_strips(fig, axes, strips: Strips, layout: Layout):
    from matplotlib.patches import Rectangle
    from matplotlib.transforms import blended_transform_factory

    count = len(strips.names)
    image = np.empty((2 * count, strips.high.shape[1]))
    image[0::2], image[1::2] = strips.high, strips.low  # upper half: largest in the pixel; lower: smallest
    colours, norm = _colouring(strips)
    lo, hi = strips.window
    drawn = axes.imshow(image, cmap=colours, norm=norm, aspect="auto", interpolation="nearest",
                        extent=(lo, hi, count, 0), origin="upper")
    if count > 1:
        axes.hlines(np.arange(1, count), lo, hi, colors="white", linewidth=0.8)
    axes.add_patch(Rectangle((lo, strips.chosen), hi - lo, 1, fill=False, edgecolor=OVERVIEW["highlight"],
                             linewidth=2.0, clip_on=False, zorder=3))
    axes.set_ylim(count, 0)
    axes.set_yticks([])
    axes.tick_params(axis="x", labelsize="small")
    where = blended_transform_factory(fig.transFigure, axes.transData)
    points = 72.0 / layout.dpi
    for row, (name, depth) in enumerate(zip(strips.names, strips.depths)):
        x = (LABEL_PAD + min(depth, MAX_DEPTH) * OVERVIEW["indent"]) / layout.width
        axes.text(x, row + 0.5, _label(name, depth, layout), transform=where, ha="left", va="center",
                  fontsize=layout.font * points, fontweight="bold" if row == strips.chosen else "normal",
                  color=OVERVIEW["highlight"] if row == strips.chosen else "black", clip_on=False)
    return drawn


def _colouring(strips: Strips):
    """The colour map and norm of the strips: 0 pale, the largest value dark.

    With a tolerance, values up to it are blues and values beyond it reds (the
    scale is linear on each side of the tolerance), so what exceeds a gate stands
    out at a glance; when nothing exceeds it, the scale ends at the tolerance.
    """
    from matplotlib import colormaps
    from matplotlib.colors import ListedColormap, Normalize, TwoSlopeNorm

    peak = float(np.max(strips.peaks, initial=0.0))
    tolerance = strips.tolerance
    if tolerance is None or not tolerance > 0:
        colours = colormaps[OVERVIEW["colour_map"]]
        norm = Normalize(0.0, peak or 1.0)
    else:
        below = colormaps[OVERVIEW["below_tolerance"]](np.linspace(0.08, 0.85, 128))
        above = colormaps[OVERVIEW["above_tolerance"]](np.linspace(0.45, 1.0, 128))
        if peak > tolerance:
            colours, norm = ListedColormap(np.concatenate([below, above])), TwoSlopeNorm(tolerance, 0.0, peak)
        else:
            colours, norm = ListedColormap(below), Normalize(0.0, tolerance)
    return colours.with_extremes(bad=OVERVIEW["no_value"]), norm


def _draw_scale(fig, image, axes, strips: Strips) -> None:
    """The colour scale, labelled with the quantity and its unit; the tolerance as a line and a labelled tick."""
    bar = fig.colorbar(image, cax=axes)
    bar.set_label(f"{strips.quantity} ({strips.unit})")
    if np.isnan(strips.high).any():  # say what the grey pixels are
        what = "a STEP jump" if strips.quantity == "angular speed" else "no value"
        axes.annotate(f"grey: {what}", xy=(0.0, 0.0), xycoords="axes fraction", xytext=(0, -14),
                      textcoords="offset points", ha="left", va="top", fontsize="small", color="#555555")
    tolerance = strips.tolerance
    if tolerance is None:
        return
    axes.axhline(tolerance, color="white", linewidth=3.0)
    axes.axhline(tolerance, color="#1f77b4", linewidth=1.6)
    top = image.norm.vmax
    ticks = [t for t in bar.get_ticks() if 0 <= t <= top and abs(image.norm(t) - image.norm(tolerance)) > 0.06]
    bar.set_ticks(sorted(ticks + [tolerance]))
    labels = [f"{t:.4g}" if t != tolerance else f"{t:.4g} tolerance" for t in sorted(ticks + [tolerance])]
    bar.set_ticklabels(labels)
    for label, t in zip(axes.get_yticklabels(), sorted(ticks + [tolerance])):
        if t == tolerance:
            label.set_color("#1f77b4")
            label.set_fontweight("bold")


def _draw_detail(panels, overview: Overview, Line2D) -> None:
    from ..diff import ChannelDiff
    from .channels import draw_channel
    from .tracks import PlotData, _draw_difference, draw_track

    detail, pixels = overview.detail, overview.layout.columns
    if isinstance(detail.data, PlotData):
        draw_track(panels, detail.data, pixels, Line2D)
    elif isinstance(detail.data, ChannelDiff):
        draw_channel(panels, detail.report, detail.data, overview.strips.window, pixels, Line2D, detail.tolerance,
                     detail.tolerance_distance)
    else:
        times, values = detail.data
        strips = overview.strips
        suffix = strips.unit if strips.unit == "°" else f" {strips.unit}"
        _draw_difference(panels[0], times, values, detail.tolerance, suffix, OUTSIDE, name=detail.node)
        panels[0].set_ylabel(f"{strips.quantity} ({strips.unit})")
