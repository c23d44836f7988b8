"""``quatanim resample``: keyframes in, curves built, frames out.

Reads any keyframe file (:func:`quatanim.io.load`: CSV, glTF/GLB, BVH),
resamples the chosen clips with :func:`quatanim.resample.resample_clip` on one
frame grid per clip, and writes with :func:`quatanim.io.save` (CSV, ``.npy``,
``.json``, glTF/GLB). Clips not chosen with ``--animation`` are kept as they
were (a glTF output still holds them).
"""

from __future__ import annotations

import math

import click

from .options import (
    POSITIVE_ANGLE,
    LibraryChoice,
    LibraryDefault,
    end_option,
    fps_option,
    check_compress,
    chosen_output_format,
    compress_option,
    global_options,
    input_format_option,
    loop_option,
    output_option,
    overwrite_option,
    start_option,
    state,
)
from .batching import batch_options, check_single_output, inputs_argument

EPILOG = """\b
Examples:
  quatanim resample samples/walk_cycle.csv --fps 30 --method squad --loop -o walk30.csv
  quatanim resample samples/rig.csv --fps 60 --matrices -o rig60.npy
  quatanim resample samples/rig.glb --fps 60 --animation walk -o rig60.glb
  cat keys.csv | quatanim resample - --fps 24 --format json -o frames.json
  quatanim resample samples/walk_cycle.csv --fps 60 --method squad --to cubic --tolerance 0.1deg -o walk.glb
  quatanim resample assets/ --fps 30 --out-dir build/30fps --report build/30fps.json
"""

#: Output formats --format accepts (a suffix .csv/.npy/.json/.gltf/.glb says it too).
FORMATS = ("csv", "npy", "json", "gltf", "glb")


def _check_to(ctx, chosen, to, tolerance, method):
    """Usage errors of ``--to cubic`` / ``--tolerance`` (exit 2)."""
    if to == "linear":
        if tolerance is not None:
            raise click.UsageError("--tolerance is for --to cubic (LINEAR frames are exact)", ctx=ctx)
        return
    if chosen not in ("gltf", "glb"):
        raise click.UsageError(f"--to cubic writes glTF CUBICSPLINE samplers; a {chosen} output holds frames "
                               "(write .gltf/.glb)", ctx=ctx)
    if tolerance is None:
        raise click.UsageError("--to cubic needs --tolerance (the largest rotation error, e.g. 0.1deg)", ctx=ctx)
    if method == "step":
        raise click.UsageError("--to cubic bakes a smooth curve; --method step holds keys (use auto, slerp or "
                               "squad)", ctx=ctx)


def _check_format(ctx, chosen, matrices):
    """Usage errors of an output format (exit 2)."""
    if matrices and chosen in ("gltf", "glb"):
        raise click.UsageError(
            f"--matrices writes per-frame 4x4 transforms to CSV, .npy or .json; a {chosen} output stores "
            "rotation channels (drop --matrices, or write e.g. -o frames.npy)",
            ctx=ctx,
        )


def _check_options(ctx, output, fmt, matrices, start, end):
    """Usage errors (exit 2) that need more than one option, before anything is read."""
    if start is not None and end is not None and start > end:
        raise click.BadParameter(f"expected --start <= --end, got --start {start} and --end {end}",
                                 ctx=ctx, param_hint="'--start' / '--end'")
    if output is None:
        return None
    chosen = chosen_output_format(ctx, output, fmt)
    _check_format(ctx, chosen, matrices)
    return chosen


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
@click.option("--to", "to", type=click.Choice(["linear", "cubic"]), default="linear", show_default=True,
              help="linear: every frame (LINEAR/STEP samplers); cubic: glTF CUBICSPLINE keys on the frames "
                   "and keys, as few as keep the curve within --tolerance (quatanim.reduce.bake_cubic).")
@click.option("--tolerance", type=POSITIVE_ANGLE, default=None, metavar="ANGLE",
              help="With --to cubic: the largest rotation error (0.1deg, 0.002rad, degrees).")
@compress_option
@input_format_option
@batch_options()
@overwrite_option
@global_options
@click.pass_context
def resample(ctx, inputs, output, fps, method, start, end, loop, matrices, fmt, animations, to, tolerance,
             compress, input_format, columns, frame_rate, overwrite, **batch):
    """Resample keyframes at a frame rate with slerp, squad or step.

    Frame times are start + k/fps (start and end default to the first and
    last key over the tracks resampled); when end is more than 1e-9 s off the
    grid it is appended as the last frame. All tracks of a clip share the
    grid. Output by suffix or --format: .csv (the input's node column, time,
    w,x,y,z, then tx,ty,tz / sx,sy,sz where the input had them), .npy
    (frames × nodes × 4), .json, .gltf/.glb; '-' writes CSV to stdout.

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
    chosen = _check_options(ctx, None if many else output, fmt, matrices, start, end)
    options = {"fps": fps, "method": method, "start": start, "end": end, "loop": loop, "matrices": matrices,
               "animations": list(animations), "to": to, "tolerance": tolerance, "format": fmt,
               "input_format": input_format, "columns": columns, "frame_rate": frame_rate, "compress": compress}

    def check_format(chosen):
        _check_format(ctx, chosen, matrices)
        _check_to(ctx, chosen, to, tolerance, method)
        check_compress(ctx, chosen, compress)

    if many:
        from . import batching

        jobs = batching.plan(ctx, "resample", inputs, out_dir=batch["out_dir"], fmt=fmt, overwrite=overwrite,
                             check_format=check_format)
        if not batching.run(ctx, "resample", jobs, options, label="Resampling", overwrite=overwrite, **batch).ok:
            ctx.exit(1)
        return
    check_format(chosen)
    from ..batch.tasks import resample_file
    from . import batching
    from .progress import progress

    batching.run_single(resample_file, inputs[0], output, {**options, "format": chosen, "overwrite": overwrite},
                        progress=progress, report=batch["report"])
