"""``quatanim plot``: an overview of every node's angular speed, or one rotation track's curves."""

from __future__ import annotations

import click

from .options import (POSITIVE_ANGLE, check_order, end_option, global_options, input_argument, input_format_option,
                      library_constant, loop_option, overwrite_option, reading, start_option)

#: quatanim.plot.DEFAULTS as written on the command line (no numpy import for --help); a test keeps them equal.
METHODS_DEFAULT = "slerp,squad"
ORDER_DEFAULT = "ZYX"


def _methods(ctx, param, value):
    methods = tuple(m.strip().lower() for m in value.split(",") if m.strip())
    if not methods:
        raise click.BadParameter("expected one or more of auto, slerp, squad, step, separated by commas")
    METHODS = library_constant("quatanim.resample", "METHODS")
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise click.BadParameter(f"unknown method {', '.join(map(repr, unknown))}; expected one or more of "
                                 f"{', '.join(METHODS)}, separated by commas")
    return tuple(dict.fromkeys(methods))


def _order(ctx, param, value):
    return check_order(value)


def _image_output(ctx, param, value):
    lowered = value.lower()
    if not (lowered.endswith(".png") or lowered.endswith(".svg")):
        raise click.BadParameter(f"expected a file name ending in .png or .svg, got {value!r}")
    return value


@click.command("plot", context_settings={"help_option_names": ["-h", "--help"]})
@input_argument
@click.argument("other", metavar="[B]", required=False, type=click.Path(dir_okay=False, allow_dash=True))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), callback=_image_output,
              help="Image to write: .png or .svg (by suffix).")
@click.option("--method", "methods", default=METHODS_DEFAULT, show_default=True, callback=_methods, metavar="LIST",
              help="Interpolations to draw, comma-separated: auto (the track's own), slerp, squad, step. "
                   "With two inputs: one method for both [default: auto, each as its file plays it].")
@click.option("--node", default=None, metavar="NAME",
              help="Node whose rotation to plot [default: with several rotation tracks, an overview of all "
                   "above the panels of the node that turns most; with a second file B, that node].")
@click.option("--animation", default=None, metavar="NAME|INDEX", help="Animation to plot from [default: the first].")
@click.option("--order", default=ORDER_DEFAULT, show_default=True, callback=_order, metavar="SEQ",
              help="Euler order of the middle panel (uppercase intrinsic, lowercase extrinsic; ZYX = yaw, pitch, roll).")
@start_option
@end_option
@click.option("--tolerance", type=POSITIVE_ANGLE, default=None, metavar="ANGLE",
              help="With two inputs: draw this angle as a line on the panel of the angle between them.")
@loop_option
@input_format_option
@overwrite_option
@global_options
@click.pass_context
def plot(ctx, input, other, output, methods, node, animation, order, start, end, tolerance, loop, input_format,
         columns, frame_rate, overwrite):
    """Draw the rotations of INPUT. With more than one rotation track and no
    --node, an overview: one row per node in hierarchy order (indented by
    depth), its angular speed over time as a colour strip (°/s, one scale),
    and under it the panels of the node that turns most.

    The panels of one node (--node, or a file with one track): quaternion
    components, Euler angles (unwrapped) and angular speed over time, one
    colour per component, one line style per method, keys marked (ticks when
    there are many in view). Slerp's speed steps at keys; squad's is smooth.

    With a second file B, draws the same track of both (A solid, B dashed),
    each played as its file defines it, and a panel of the angle between
    them over time (--tolerance as a line).

    Needs matplotlib: pip install 'quatanim[plot]'.

    \b
    Examples:
      quatanim plot samples/walk.bvh -o overview.png
      quatanim plot samples/walk_cycle.csv --method slerp,squad -o curves.png
      quatanim plot mocap.bvh --node LeftWrist --start 2 --end 4 -o wrist.png
      quatanim plot rig60.glb rig_small.glb --node chest --tolerance 0.1deg -o chest.png
    """
    if start is not None and end is not None and start >= end:
        raise click.BadParameter(f"expected --start before --end, got {start:g} and {end:g}", param_hint="'--start'")
    given = ctx.get_parameter_source("methods") is not click.core.ParameterSource.DEFAULT
    if other is None and tolerance is not None:
        raise click.UsageError("--tolerance draws a line on the angle between two files; give a second input B",
                               ctx=ctx)
    if other is not None and given and len(methods) != 1:
        raise click.BadParameter("expected one method with two inputs (both are played the same way)",
                                 param_hint="'--method'")
    import os

    from ..batch.tasks import load_input
    from ..diff import node_names
    from ..plot import plot_overlay, plot_overview, plot_track, select_clip, select_track

    options = reading(input_format, columns, frame_rate)
    asset = load_input(input, options)
    name = os.path.basename(input) if input != "-" else "stdin"
    clip, rotations = select_clip(asset, animation)
    if other is None and node is None and len(rotations) > 1:
        plot_overview(clip, output, asset, methods, order, loop=loop, start=start, end=end, inputs=[input],
                      overwrite=overwrite, name=name)
        return
    clip, track = select_track(asset, node=node, animation=animation, start=start, end=end)
    if other is None:
        title = f"{track.target} rotation — {clip.name}, {track.interpolation} keys — {name}"
        plot_track(track, output, methods, order, title=title, loop=loop, start=start, end=end, inputs=[input],
                   overwrite=overwrite)
        return
    asset_b = load_input(other, options)
    clip_b, _ = select_track(asset_b, animation=animation)  # the animation (and that it has a rotation)
    aliases = {a: b for b, a in node_names(asset, clip, asset_b, clip_b).items()}
    _, track_b = select_track(asset_b, node=aliases.get(track.target, track.target), animation=animation)
    name_b = os.path.basename(other) if other != "-" else "stdin"
    if name_b == name:
        name, name_b = input, other
    title = f"{track.target} rotation — {name} ({track.interpolation}) vs {name_b} ({track_b.interpolation})"
    plot_overlay(track, track_b, output, (name, name_b), methods[0] if given else "auto", order, tolerance=tolerance,
                 title=title, loop=loop, start=start, end=end, inputs=[input, other], overwrite=overwrite)
