"""``quatanim plot``: draw a rotation track's quaternion, Euler and angular-speed curves."""

from __future__ import annotations

import click

from .options import check_order, global_options, input_argument, loop_option, overwrite_option

#: quatanim.plot.DEFAULTS as written on the command line (no numpy import for --help); a test keeps them equal.
METHODS_DEFAULT = "slerp,squad"
ORDER_DEFAULT = "ZYX"


def _methods(ctx, param, value):
    methods = tuple(m.strip().lower() for m in value.split(",") if m.strip())
    if not methods:
        raise click.BadParameter("expected one or more of auto, slerp, squad, step, separated by commas")
    from ..resample import METHODS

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
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), callback=_image_output,
              help="Image to write: .png or .svg (by suffix).")
@click.option("--method", "methods", default=METHODS_DEFAULT, show_default=True, callback=_methods, metavar="LIST",
              help="Interpolations to draw, comma-separated: auto (the track's own), slerp, squad, step.")
@click.option("--node", default=None, metavar="NAME", help="Node whose rotation to plot [default: the first].")
@click.option("--animation", default=None, metavar="NAME|INDEX", help="Animation to plot from [default: the first].")
@click.option("--order", default=ORDER_DEFAULT, show_default=True, callback=_order, metavar="SEQ",
              help="Euler order of the middle panel (uppercase intrinsic, lowercase extrinsic; ZYX = yaw, pitch, roll).")
@loop_option
@overwrite_option
@global_options
def plot(input, output, methods, node, animation, order, loop, overwrite):
    """Draw a rotation track of INPUT: quaternion components, Euler angles
    (unwrapped) and angular speed over time, one colour per method, keys
    marked. Slerp's speed jumps at keys; squad's is smooth.

    Needs matplotlib: pip install 'quatanim[plot]'.

    \b
    Example:
      quatanim plot samples/walk_cycle.csv --method slerp,squad -o curves.png
    """
    from .. import io
    from ..plot import plot_track, select_track

    asset = io.load(input)
    clip, track = select_track(asset, node=node, animation=animation)
    title = f"{track.target} rotation ({clip.name}, {track.interpolation} keys) - {input}"
    plot_track(track, output, methods, order, title=title, loop=loop, inputs=[input], overwrite=overwrite)
