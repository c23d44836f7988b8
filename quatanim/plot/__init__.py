"""Pictures of rotation tracks: what ``quatanim plot`` and ``quatanim diff --plot`` draw.

- :mod:`~quatanim.plot.tracks`: one node (:func:`plot_track`: quaternion, Euler and
  angular-speed panels) or the same node of two files (:func:`plot_overlay`).
- :mod:`~quatanim.plot.overview`: a whole skeleton, one row per node in hierarchy
  order: what moves (:func:`plot_overview`), where two files differ
  (:func:`plot_diff_overview`), any value per node over time (:func:`plot_node_values`,
  :func:`plot_shell_errors`).
- :mod:`~quatanim.plot.channels`: the channels of two files that differ most (:func:`plot_diff`).
- :mod:`~quatanim.plot.motion`: the numbers behind them, without matplotlib (the grid,
  angular speed, hierarchy order, per-pixel extremes, the node that turns most).

matplotlib is an optional extra (``pip install 'quatanim[plot]'``), imported only
when drawing, without pyplot (a bare ``Figure`` on the Agg canvas): no window, no
global backend switch, safe in servers and threads. An SVG keeps its text as text
(``svg.fonttype: none``).
"""

from .channels import plot_diff
from .common import DEFAULTS, FORMATS, INSTALL_HINT, output_format
from .motion import (MAX_SAMPLES, SAMPLES_PER_INTERVAL, Strips, angular_speed, hierarchy_of, most_moving,
                     node_motion, node_order, pixel_extremes, sample_times)
from .overview import (OVERVIEW, Overview, compute_overview, diff_overview, node_values_overview,
                       overview_figure, plot_diff_overview, plot_node_values, plot_overview, plot_shell_errors)
from .tracks import (KEY_MARKERS, PlotData, Series, compute, compute_overlay, figure, plot_overlay, plot_track,
                     select_clip, select_track)

__all__ = [
    "DEFAULTS", "FORMATS", "INSTALL_HINT", "KEY_MARKERS", "MAX_SAMPLES", "OVERVIEW", "SAMPLES_PER_INTERVAL",
    "Overview", "PlotData", "Series", "Strips", "angular_speed", "compute", "compute_overlay", "compute_overview",
    "diff_overview", "figure", "hierarchy_of", "most_moving", "node_motion", "node_order", "node_values_overview",
    "output_format", "overview_figure", "pixel_extremes", "plot_diff", "plot_diff_overview", "plot_node_values",
    "plot_overlay", "plot_overview", "plot_shell_errors", "plot_track", "sample_times", "select_clip",
    "select_track",
]
