"""``quatanim compress``: the smallest glTF animation within a world-space error bound.

Reads glTF/GLB, BVH or CSV (:func:`quatanim.batch.tasks.load_input`, with ``--input-format``,
``--columns`` and ``--frame-rate``), chooses every track's storage
with :func:`quatanim.compress.compress_asset`, writes the glTF it returns atomically,
and prints one line per file on stderr (``-q`` hides it); ``--report`` writes the batch
report's document (also for one input).
"""

from __future__ import annotations

import math

import click

from .batching import batch_options, check_single_output, inputs_argument
from .options import (chosen_output_format, global_options, input_format_option, node_bounds_options, output_option,
                      overwrite_option, reading, state)

EPILOG = """\b
Examples:
  quatanim compress walk.glb -o walk_small.glb --error 0.0001            # 0.01 cm at a 3 cm shell (glTF: metres)
  quatanim compress mocap.bvh -o mocap.glb --error 0.01 --shell 3        # BVH in centimetres
  quatanim compress rig.glb -o rig_q.glb --error 0.0001 --no-meshopt     # for viewers without meshopt
  quatanim compress clips/ --out-dir build/small --error 0.0001 --report build/small.json
  quatanim compress character.glb -o small.glb --error 0.0001 --shell skin     # every drawn vertex within 0.01 cm
  quatanim compress character.glb -o small.glb --error 0.0001 --error-for '*Foot*=0.00002'
"""

#: Output formats: glTF only.
FORMATS = ("gltf", "glb")


def _length(ctx, param, value):
    if value is not None and (not math.isfinite(value) or value <= 0):
        raise click.BadParameter(f"expected a finite length > 0 (file units), got {value}")
    return value


def _check_output(ctx, chosen) -> None:
    if chosen not in FORMATS:
        raise click.UsageError(f"compress writes glTF; a {chosen} output holds no glTF animation (write .gltf/.glb "
                               "or --format glb)", ctx=ctx)


def _shell(ctx, param, value):
    """``--shell D`` or ``--shell skin`` (:func:`quatanim.usage.shell_option`)."""
    from .. import usage as checks
    from ..errors import UsageError

    try:
        return checks.shell_option(value)
    except UsageError as error:
        raise click.BadParameter(str(error), ctx=ctx, param=param) from None


def _check_shell(ctx, inputs, shell, input_format) -> None:
    """``--shell`` is required for BVH (its units are unknown), and ``--shell skin`` needs a mesh (BVH and CSV
    have none): usage errors before anything is read. (A CSV without it is refused by the library, exit 1: it
    has no hierarchy either; a glTF without a mesh is refused once read, exit 2.)"""
    import os

    from ..choices import SKIN_SHELL
    from ..errors import NoMeshError

    for path in inputs:
        kind = (input_format or os.path.splitext(path)[1].lower().lstrip(".")) if path != "-" else input_format
        if shell == SKIN_SHELL and kind in ("bvh", "csv", "motive"):
            raise click.UsageError(str(NoMeshError(path)), ctx=ctx)
        if shell is None and kind == "bvh":
            raise click.UsageError(f"{path}: a {kind.upper()} file's length units are unknown; --shell D is "
                                   "required (the shell radius in the file's units; glTF defaults to 0.03 m)", ctx=ctx)


@click.command("compress", epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@inputs_argument
@output_option
@click.option("--error", "error", type=float, required=True, callback=_length, metavar="E",
              help="World-space bound: no point at the shell around any joint moves by more (file units; glTF: "
                   "metres, so 0.0001 = 0.01 cm).")
@click.option("--shell", type=str, callback=_shell, default=None, metavar="D|skin",
              help="Shell radius around every joint, file units [default: 0.03 for glTF; required for BVH/CSV]; "
                   "'skin': each joint's radius from the meshes it moves (the farthest vertex), so that every "
                   "vertex as drawn (linear blend skinning) stays within --error.")
@click.option("--no-meshopt", "no_meshopt", is_flag=True,
              help="Quantisation only (normalized integers, held values): for viewers without the meshopt decoder.")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default=None,
              help="Output format when the suffix does not say (needed for '-').")
@click.option("--animation", "animations", multiple=True, metavar="NAME|INDEX",
              help="Compress only this animation (repeatable) [default: all].")
@node_bounds_options
@input_format_option
@batch_options()
@overwrite_option
@global_options
@click.pass_context
def compress(ctx, inputs, output, error, shell, no_meshopt, fmt, animations, error_for, shell_for, input_format,
             columns, frame_rate, overwrite, **batch):
    """Write the smallest glTF animation whose every node, as a viewer plays
    it, stays within --error of the input's in world space, at a shell of
    radius --shell around every joint (ACL's error metric): measured through
    the hierarchy on a dense grid, at and between keys, on the file as
    written. The bound holds for both ways viewers play glTF: the spec's
    (normalised slerp: Babylon.js, Blender, gltfpack's viewer) and three.js
    r187's (keys as decoded, slerpFlat, compose without normalising); the
    reported errors are the max over both. Per track it chooses float32,
    meshopt's QUATERNION filter at 4-16 bits or its EXPONENTIAL filter, one
    held key, or no track (the rest value), splitting the budget over the
    hierarchy by measured bytes; never more animation bytes than the input.

    With --shell skin the bound is on the mesh: each joint's shell is the
    farthest vertex it moves (in its own frame), so no vertex, as a viewer
    skins it, moves by more than --error (the weights summing to 1); the
    written file is then checked by skinning every vertex on the grid.
    --error-for and --shell-for set the bound and the shell of the nodes a
    glob matches (the first match wins).

    \b
    Example:
      quatanim compress walk.glb -o walk_small.glb --error 0.0001
    """
    many = check_single_output(ctx, inputs, batch["out_dir"])
    _check_shell(ctx, inputs, shell, input_format)
    options = {"error": error, "shell": shell, "meshopt": not no_meshopt, "animations": list(animations),
               "format": fmt, "error_for": error_for, "shell_for": shell_for,
               **reading(input_format, columns, frame_rate)}
    from . import batching

    if many:
        jobs = batching.plan(ctx, "compress", inputs, out_dir=batch["out_dir"], fmt=fmt, overwrite=overwrite,
                             check_format=lambda chosen: _check_output(ctx, chosen))
        def show(result) -> None:  # the line a single file prints, per file written
            from ..compress import CompressReport
            from ..compress.skin import summary

            if not state.quiet and "compress" in result.data:
                record = result.data["compress"]
                click.echo(f"{result.input}: {summary(CompressReport.from_dict(record), record.get('skin'))}", err=True)

        if not batching.run(ctx, "compress", jobs, options, label="Compressing", overwrite=overwrite, show=show,
                            **batch).ok:
            ctx.exit(1)
        return
    if output is None:
        raise click.UsageError("missing -o/--output FILE (the compressed glTF)", ctx=ctx)
    chosen = chosen_output_format(ctx, output, fmt)
    _check_output(ctx, chosen)
    if batch.get("report") == "-" and output == "-":
        raise click.UsageError("the output and --report cannot both go to stdout ('-')", ctx=ctx)
    batching.run_single("compress", inputs[0], output, {**options, "format": chosen}, overwrite=overwrite,
                        report=batch.get("report"))
