"""``quatanim reduce``: remove keys while the curve, as it will be played, stays within a bound.

Reads any keyframe file (:func:`quatanim.io.load`), reduces the chosen clips
with :func:`quatanim.reduce.reduce_asset`, writes with :func:`quatanim.io.save`
(a glTF output keeps everything else of a glTF input, as ``resample`` does),
prints the summary on stderr and, with ``--report``, writes it as JSON.
"""

from __future__ import annotations

import math

import click

from .batching import batch_options, check_single_output, inputs_argument
from .. import choices
from .options import (POSITIVE_ANGLE, LibraryChoice, LibraryDefault, chosen_output_format, compress_option,
                      global_options, input_format_option, node_bounds_options, output_option, overwrite_option,
                      state, units_option, usage)

EPILOG = """\b
Examples:
  quatanim reduce rig60.glb --tolerance 0.1deg -o rig_small.glb
  quatanim reduce rig60.glb --tolerance 0.05deg --method cubic --quantize int16 -o rig_tiny.glb
  quatanim reduce mocap.bvh --tolerance 0.5deg --distance 0.1 --report report.json -o mocap.glb
  quatanim reduce mocap.bvh --tolerance 0.5deg --distance 0.1 --error-for '*Foot*=0.0005' -o mocap.glb
  quatanim reduce walk30.csv --tolerance 0.2deg --method squad -o walk_keys.csv
  quatanim reduce build/60fps/ --tolerance 0.1deg --out-dir build/small --report build/small.json
"""

#: Output formats --format accepts (a suffix .csv/.json/.gltf/.glb says it too).
FORMATS = choices.REDUCE_FORMATS


class _Bar:
    """``progress(done, total)`` for the library, drawn with :class:`quatanim.cli.progress.progress`."""

    def __init__(self, factory):
        self.factory = factory
        self.bar = None
        self.done = 0

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None:
            self.bar = self.factory(total, "Reducing")
        self.bar.update(done - self.done)
        self.done = done

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _positive(ctx, param, value):
    if value is not None and (not math.isfinite(value) or value <= 0):
        raise click.BadParameter(f"expected a finite number > 0, got {value}")
    return value


def _check_format(ctx, chosen, method, quantize, tolerance, compress=None):
    """Usage errors of an output format (exit 2): :func:`quatanim.usage.reduce_output`."""
    from .. import usage as checks

    usage(ctx, checks.reduce_output, chosen, method=method, quantize=quantize, tolerance=tolerance, compress=compress)


def _check_options(ctx, output, fmt, method, quantize, tolerance, report, compress=None):
    """Usage errors (exit 2) that need more than one option, before anything is read."""
    from .. import usage as checks

    usage(ctx, checks.reduce_quantize, quantize, tolerance)
    if output is None:
        return None
    chosen = chosen_output_format(ctx, output, fmt)
    _check_format(ctx, chosen, method, quantize, tolerance, compress)
    if report == "-" and output == "-":
        raise click.UsageError("the output and --report cannot both go to stdout ('-')", ctx=ctx)
    return chosen


@click.command("reduce", epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@inputs_argument
@output_option
@click.option("--tolerance", required=True, type=POSITIVE_ANGLE, metavar="ANGLE",
              help="Largest rotation error, as a geodesic angle: 0.1deg, 0.002rad (a plain number is degrees).")
@click.option("--method", cls=LibraryDefault, library="quatanim.reduce", type=LibraryChoice("quatanim.reduce"),
              show_default=True,
              help="How the output is played: slerp (glTF LINEAR), squad (keys for 'resample --method "
                   "squad', CSV), cubic (glTF CUBICSPLINE with fitted tangents).")
@click.option("--distance", type=float, callback=_positive, metavar="D",
              help="Measure rotation error as the displacement of a point D (file units) from the joint; "
                   "with a node hierarchy the end of every chain stays within 2·D·sin(tolerance/2).")
@click.option("--position-tolerance", type=float, callback=_positive, metavar="X",
              help="Largest translation error (Euclidean, file units) [default: lossless].")
@click.option("--scale-tolerance", type=float, callback=_positive, metavar="X",
              help="Largest scale error (Euclidean) [default: lossless].")
@click.option("--quantize", type=click.Choice(choices.QUANTIZATIONS),
              help="Store glTF rotation outputs as normalized SHORT/BYTE; the error bound includes it.")
@click.option("--report", "report", type=click.Path(dir_okay=False, allow_dash=True), metavar="FILE",
              help="Also write the summary as JSON ('-' for stdout); with --out-dir, one record per input, "
                   "each with its summary.")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default=None,
              help="Output format when the suffix does not say (needed for '-' other than CSV).")
@click.option("--animation", "animations", multiple=True, metavar="NAME|INDEX",
              help="Reduce only this animation (repeatable) [default: all].")
@compress_option
@units_option
@node_bounds_options
@input_format_option
@batch_options(report=False)
@overwrite_option
@global_options
@click.pass_context
def reduce(ctx, inputs, output, tolerance, method, distance, position_tolerance, scale_tolerance, quantize, report,
           fmt, animations, compress, units, error_for, shell_for, input_format, columns, frame_rate, overwrite,
           **batch):
    """Remove keys while staying within a rotation error bound.

    The bound is checked the way the output will be played (slerp for glTF
    LINEAR, squad, or glTF CUBICSPLINE), against the input's own curves, on
    a dense grid inside every kept segment -- not only at the removed keys.
    Translation and scale are reduced within --position-tolerance and
    --scale-tolerance (losslessly without them). A CSV output keeps one set
    of key times per node; a glTF output of a glTF input keeps everything
    else in the file. Prints keys before/after and the errors reached per
    channel on stderr (-q hides it).

    \b
    Example:
      quatanim reduce rig60.glb --tolerance 0.1deg -o rig_small.glb
    """
    many = check_single_output(ctx, inputs, batch["out_dir"])
    from .. import usage as checks

    usage(ctx, checks.node_bounds_need_distance, distance, error_for, shell_for)
    _check_options(ctx, None if many else output, fmt, method, quantize, tolerance, report, compress)
    options = {"tolerance": tolerance, "method": method, "distance": distance,
               "position_tolerance": position_tolerance, "scale_tolerance": scale_tolerance, "quantize": quantize,
               "animations": list(animations), "format": fmt, "input_format": input_format,
               "columns": columns, "frame_rate": frame_rate,
               "compress": compress, "units": units, "error_for": error_for, "shell_for": shell_for}
    from . import batching

    if many:
        jobs = batching.plan(ctx, "reduce", inputs, out_dir=batch["out_dir"], fmt=fmt, overwrite=overwrite,
                             check_format=lambda chosen: _check_format(ctx, chosen, method, quantize, tolerance,
                                                                       compress))
        if not batching.run(ctx, "reduce", jobs, options, label="Reducing", overwrite=overwrite, report=report,
                            **batch).ok:
            ctx.exit(1)
        return
    import json

    from ..api import reduce_file
    from ..io.atomic import open_output
    from .progress import progress

    bar = _Bar(progress)
    try:
        summary = batching.run_single(reduce_file, inputs[0], output, options, overwrite=overwrite, progress=bar)
    finally:
        bar.close()
    if report:
        data = summary.to_dict()
        data["input"], data["output"] = inputs[0], output
        with open_output(report, "w", inputs=[inputs[0]], overwrite=overwrite) as stream:
            stream.write(json.dumps(data, indent=2, allow_nan=False) + "\n")
    if not state.quiet:
        click.echo(summary.summary(), err=True)
