"""``quatanim diff A B``: how much two files differ, channel by channel, as played; a gate with --tolerance."""

from __future__ import annotations

import click

from ..choices import COMMAND_DEFAULTS, DIFF_PLAYERS
from .options import (POSITIVE_ANGLE, _finite_positive, global_options, input_format_option, overwrite_option, reading,
                      state)

EPILOG = """\b
Examples:
  quatanim diff walk.bvh walk60.glb
  quatanim diff rig60.glb rig_small.glb --tolerance 0.1deg --tolerance-distance 1e-4
  quatanim diff mocap.bvh mocap.glb --distance 0.1 --tolerance-distance 0.002 --json
  quatanim diff rig60.glb rig_packed.glb --tolerance 0.1deg --plot diff.png
  quatanim diff base.glb small.glb --shell 0.03 --tolerance-distance 0.0001 --allow-missing
  quatanim diff character.glb small.glb --skin --tolerance-distance 0.0001 --plot skin.png
"""

_file = click.Path(dir_okay=False, allow_dash=True)
DIFF_DEFAULTS = COMMAND_DEFAULTS["diff"]


def _image_output(ctx, param, value):
    if value is not None and not value.lower().endswith((".png", ".svg")):
        raise click.BadParameter(f"expected a file name ending in .png or .svg, got {value!r}")
    return value


@click.command("diff", epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("a", metavar="A", type=_file)
@click.argument("b", metavar="B", type=_file)
@click.option("--fps", type=float, callback=_finite_positive, default=None, metavar="F",
              help="Compare at frame times start + k/F [default: every key time of either file and the "
                   "midpoints between them].")
@click.option("--tolerance", type=POSITIVE_ANGLE, default=None, metavar="ANGLE",
              help="Gate: exit 1 when a rotation differs by more (0.1deg, 0.002rad; a plain number is degrees) "
                   "or a channel is missing.")
@click.option("--tolerance-distance", type=float, callback=_finite_positive, default=None, metavar="D",
              help="Gate for translation, scale and weights (largest component difference), and for "
                   "rotations measured with --distance (file units).")
@click.option("--allow-missing", is_flag=True, help="Let the gate pass channels or animations found in one file only.")
@click.option("--distance", type=float, callback=_finite_positive, default=None, metavar="D",
              help="Measure rotations as the displacement of a point D beyond the end of each joint's chain, "
                   "as reduce --distance does (file units).")
@click.option("--shell", type=float, callback=_finite_positive, default=None, metavar="D",
              help="Also compare every node in world space: the largest displacement of a point D (file units) "
                   "from the joint, per node (max, p99, when); with --tolerance-distance a gate on the largest.")
@click.option("--skin", is_flag=True,
              help="Also draw every vertex of every mesh (skinned or rigid) with both files' animations, as the "
                   "--player draws them: per mesh the largest displacement (max, p99, when, which vertex, which "
                   "player; file units, glTF: metres); with --tolerance-distance a gate on the largest.")
@click.option("--player", type=click.Choice(DIFF_PLAYERS), default=DIFF_DEFAULTS["player"], show_default=True,
              help="How --shell and --skin play both files: normalised (the glTF specification: unit quaternions "
                   "slerped, as Babylon.js and Blender play them), three (three.js r187: quaternions as decoded, "
                   "normalised only between nearly equal keys, composed without normalising), or both (per node "
                   "and time the larger error; each node says which player gave its largest).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of the table.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), callback=_image_output, default=None,
              metavar="FILE", help="Also draw the difference of every node over time, one row per node in "
                                   "hierarchy order, and under it the node that differs most: both files' values "
                                   "and their difference (.png or .svg).")
@input_format_option
@overwrite_option
@global_options
def diff(a, b, fps, tolerance, tolerance_distance, allow_missing, distance, shell, skin, player, as_json, plot_path,
         input_format, columns, frame_rate, overwrite):
    """Compare A and B (CSV, glTF/GLB, BVH) channel by channel, each played
    with its own interpolation: per channel the largest and mean rotation
    angle between them (degrees), or the largest difference of translation,
    scale and weights, and when it is largest; channels and animations in one
    file only; time ranges that differ.

    With --shell D, also every node's world transform (composed through the
    hierarchy, BVH End Sites included): the largest displacement of a point D
    from the joint, per node, as the --player plays both files (default both:
    the glTF specification and three.js, the larger error, and which one).
    With --skin, every vertex of every mesh as drawn (linear blend
    skinning), per mesh.

    With --tolerance (and --tolerance-distance) it is a gate: exit status 1
    when a channel differs by more (with --shell: when the largest world
    error exceeds --tolerance-distance; with --skin: when a vertex moves by
    more), or a channel is in one file only
    (unless --allow-missing); 0 otherwise.
    """
    import json

    from ..api import diff_files

    report = diff_files(a, b, fps=fps, distance=distance, shell=shell, player=player, skin=skin,
                        **reading(input_format, columns, frame_rate))
    assets = report.assets  # the pictures read the hierarchy from them
    failures = report.failures(tolerance, tolerance_distance, allow_missing)
    if plot_path and report.skin:
        from ..plot.overview import plot_skin_diff

        plot_skin_diff(report, plot_path, tolerance=tolerance_distance, inputs=[a, b], overwrite=overwrite)
    elif plot_path and report.world:
        from ..plot.overview import plot_world_diff

        plot_world_diff(report, plot_path, assets=assets, tolerance=tolerance_distance, inputs=[a, b],
                        overwrite=overwrite)
    elif plot_path:
        from ..plot import plot_diff_overview

        plot_diff_overview(report, plot_path, tolerance=tolerance, tolerance_distance=tolerance_distance,
                           assets=assets, inputs=[a, b], overwrite=overwrite)
    click.echo(json.dumps(report.to_dict(), indent=2, allow_nan=False) if as_json else report.format_table())
    if not state.quiet:
        click.echo(report.summary(), err=True)
        for reason in failures:
            click.echo(f"gate failed: {reason}", err=True)
    if failures:
        raise click.exceptions.Exit(1)
