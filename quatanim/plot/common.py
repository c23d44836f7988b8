"""What every picture shares: defaults, colours, the matplotlib import, the canvas and the atomic save."""

from __future__ import annotations

import os

import numpy as np

from ..errors import InputError, QuatanimError

#: Defaults of :func:`~quatanim.plot.plot_track`, reused by ``quatanim plot``.
DEFAULTS = {
    "methods": ("slerp", "squad"),
    "order": "ZYX",
    "width": 1200,  # pixels of a PNG (SVG: the same size in points at 72/in: 864 x 648 pt at dpi 100)
    "height": 900,
    "dpi": 100,
    "samples": 1200,  # samples in view per curve (at least)
}

#: Output suffix -> matplotlib format.
FORMATS = {".png": "png", ".svg": "svg"}

#: One colour per quaternion component; Euler angles take the colour of their axis.
COMPONENT_COLOURS = {"w": "#7f3fbf", "x": "#d62728", "y": "#2ca02c", "z": "#1f77b4"}
#: Colours of further vector components (morph weights), in turn.
CYCLE = ("#d62728", "#2ca02c", "#1f77b4", "#7f3fbf", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
#: Speed lines, one colour per method (or per file: A then B), distinct from the component colours.
COLOURS = {"auto": "#8c564b", "slerp": "#ff7f0e", "squad": "#222222", "step": "#e377c2"}
SERIES_COLOURS = ("#ff7f0e", "#222222", "#8c564b", "#e377c2")
KEY_COLOUR = "black"
DIFFERENCE_COLOUR = "#b2182b"
#: Line style per method (or per file) on the component and Euler panels.
STYLES = ("-", "--", "-.", ":")

INSTALL_HINT = "pip install 'quatanim[plot]'"

#: matplotlib settings every picture is drawn and saved with: an SVG keeps its text as text
#: (searchable, selectable, editable node names), not as glyph outlines.
RC = {"svg.fonttype": "none"}

#: Legends right of the panels, where they hide no curve.
OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0, "fontsize": "small"}


def _matplotlib():
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
    except ImportError:
        raise QuatanimError(f"plotting needs matplotlib, an optional extra; install it with: {INSTALL_HINT}") from None
    return Figure, FigureCanvasAgg, Line2D


def new_figure(width: int, height: int, dpi: int):
    """A bare ``Figure`` of ``width`` x ``height`` pixels on an Agg canvas (no pyplot, no window)."""
    Figure, FigureCanvasAgg, _ = _matplotlib()
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _figure(width, height, dpi, rows, ratios=None):
    """A figure of ``rows`` panels sharing the time axis, legends on the right."""
    _, _, Line2D = _matplotlib()
    fig = new_figure(width, height, dpi)
    axes = fig.subplots(rows, 1, sharex=True, gridspec_kw={"height_ratios": ratios} if ratios else None)
    fig.subplots_adjust(left=0.08, right=0.79, top=1 - 60 / height, bottom=45 / height, hspace=0.18)
    return fig, list(np.atleast_1d(axes)), Line2D


def _finish(fig, axes, window, title) -> None:
    for panel in axes:
        panel.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    if window[1] > window[0]:
        axes[-1].set_xlim(*window)
    fig.suptitle(title)


def output_format(path: str) -> str:
    """``"png"`` or ``"svg"`` from the suffix of ``path``; anything else raises InputError."""
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in FORMATS:
        raise InputError(f"cannot tell the image format from the suffix {suffix or '(none)'!r}; "
                         f"expected a file name ending in {' or '.join(FORMATS)}", path)
    return FORMATS[suffix]


def _save(fig, output: str, fmt: str, dpi: int, inputs, overwrite: bool) -> None:
    """Write ``fig`` atomically (:func:`quatanim.io.atomic.open_output`), with :data:`RC` (SVG text as text)."""
    from matplotlib import rc_context

    from ..io.atomic import open_output

    metadata = {"Date": None} if fmt == "svg" else {}
    with rc_context(RC), open_output(output, "wb", inputs=inputs, overwrite=overwrite) as stream:
        fig.savefig(stream, format=fmt, dpi=dpi, metadata=metadata)
