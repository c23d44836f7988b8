"""``quatanim resample``: keyframes in, curves built, frames out.

Reads any keyframe file (:func:`quatanim.io.load`: CSV, glTF/GLB, BVH),
resamples the chosen clips with :func:`quatanim.resample.resample_clip` on one
frame grid per clip, and writes with :func:`quatanim.io.save` (CSV, ``.npy``,
``.json``, glTF/GLB). Clips not chosen with ``--animation`` are kept as they
were (a glTF output still holds them).
"""

from __future__ import annotations

import click

from .. import choices
from .options import (
    POSITIVE_ANGLE,
    LibraryChoice,
    LibraryDefault,
    end_option,
    fps_option,
    chosen_output_format,
    compress_option,
    global_options,
    input_format_option,
    loop_option,
    output_option,
    overwrite_option,
    start_option,
    units_option,
    usage,
)
from .batching import batch_options, check_single_output, inputs_argument

DEFAULTS = choices.COMMAND_DEFAULTS["resample"]

EPILOG = """\b
Examples:
  quatanim resample samples/walk_cycle.csv --fps 30 --method squad --loop -o walk30.csv
  quatanim resample samples/rig.csv --fps 60 --matrices -o rig60.npy
  quatanim resample samples/rig.glb --fps 60 --animation walk -o rig60.glb
  cat keys.csv | quatanim resample - --fps 24 --format json -o frames.json
  quatanim resample samples/walk_cycle.csv --fps 60 --method squad --to cubic --tolerance 0.1deg -o walk.glb
  quatanim resample assets/ --fps 30 --out-dir build/30fps --report build/30fps.json
  quatanim resample samples/shot.usda --fps 24 -o shot.glb
  quatanim resample samples/walk.bvh --fps 30 --units cm -o walk.usda
"""

#: Output formats --format accepts (a suffix .csv/.npy/.json/.gltf/.glb says it too).
FORMATS = choices.RESAMPLE_FORMATS


def _check_format(ctx, chosen, matrices, to="linear", tolerance=None, method="auto", compress=None):
    """Usage errors of an output format (exit 2): :func:`quatanim.usage.resample_output`."""
    from .. import usage as checks

    usage(ctx, checks.resample_output, chosen, matrices=matrices, to=to, tolerance=tolerance, method=method,
          compress=compress)


def _check_options(ctx, output, fmt, start, end):
    """Usage errors (exit 2) that need more than one option, before anything is read; the output format."""
    from .. import usage as checks

    usage(ctx, checks.start_end, start, end)
    return None if output is None else chosen_output_format(ctx, output, fmt)


@click.command("resample", epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@inputs_argument
@output_option
@fps_option
@click.option("--method", cls=LibraryDefault, library="quatanim.resample", type=LibraryChoice("quatanim.resample"),
              show_default=True,
              help="auto: each track's own interpolation (slerp for CSV; glTF's STEP, LINEAR, CUBICSPLINE); "
                   "slerp; squad (smooth, C1 vectors); step (hold).")
@start_option
@end_option
@loop_option
@click.option("--matrices", is_flag=True,
              help="Write per-frame 4x4 transforms T·R·S (CSV m00…m33, .npy frames×nodes×4×4, .json).")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default=None,
              help="Output format when the suffix does not say (needed for '-' other than CSV).")
@click.option("--animation", "animations", multiple=True, metavar="NAME|INDEX",
              help="Resample only this animation (repeatable) [default: all].")
@click.option("--to", "to", type=click.Choice(choices.RESAMPLE_TO), default=DEFAULTS["to"], show_default=True,
              help="linear: every frame (LINEAR/STEP samplers); cubic: glTF CUBICSPLINE keys on the frames "
                   "and keys, as few as keep the curve within --tolerance (quatanim.reduce.bake_cubic).")
@click.option("--tolerance", type=POSITIVE_ANGLE, default=None, metavar="ANGLE",
              help="With --to cubic: the largest rotation error (0.1deg, 0.002rad, degrees).")
@compress_option
@units_option
@input_format_option
@batch_options()
@overwrite_option
@global_options
@click.pass_context
def resample(ctx, inputs, output, fps, method, start, end, loop, matrices, fmt, animations, to, tolerance,
             compress, units, input_format, columns, frame_rate, overwrite, **batch):
    """Resample keyframes at a frame rate with slerp, squad or step.

    Frame times are start + k/fps (start and end default to the first and
    last key over the tracks resampled); when end is more than 1e-9 s off the
    grid it is appended as the last frame. All tracks of a clip share the
    grid. Output by suffix or --format: .csv (the input's node column, time,
    w,x,y,z, then tx,ty,tz / sx,sy,sz where the input had them), .npy
    (frames × nodes × 4), .json, .gltf/.glb, .usda/.usdc/.usd/.usdz (a
    UsdSkel stage timed at --fps; BVH input needs --units); '-' writes CSV
    to stdout.

    Several INPUTs (files, or directories searched recursively) need
    --out-dir DIR: each output keeps its input's relative path, with the
    suffix of --format (default: the input's own format, CSV for BVH).
    Outputs already up to date (same input bytes, options and version,
    per DIR's manifest) are skipped; --force redoes them.

    \b
    Example:
      quatanim resample samples/walk_cycle.csv --fps 30 --method squad --loop -o walk30.csv
    """
    many = check_single_output(ctx, inputs, batch["out_dir"])
    chosen = _check_options(ctx, None if many else output, fmt, start, end)
    options = {"fps": fps, "method": method, "start": start, "end": end, "loop": loop, "matrices": matrices,
               "animations": list(animations), "to": to, "tolerance": tolerance, "format": fmt,
               "input_format": input_format, "columns": columns, "frame_rate": frame_rate, "compress": compress,
               "units": units}

    def check_format(chosen):
        _check_format(ctx, chosen, matrices, to, tolerance, method, compress)

    from . import batching

    if many:
        jobs = batching.plan(ctx, "resample", inputs, out_dir=batch["out_dir"], fmt=fmt, overwrite=overwrite,
                             check_format=check_format)
        if not batching.run(ctx, "resample", jobs, options, label="Resampling", overwrite=overwrite, **batch).ok:
            ctx.exit(1)
        return
    check_format(chosen)
    from ..api import resample_file

    batching.run_single(resample_file, inputs[0], output, options, overwrite=overwrite, report=batch["report"])
