"""``quatanim convert``: Euler angles, quaternions and matrices, CSV out.

Each subcommand reads a CSV table (``INPUT``, ``-`` for stdin), converts
every row with :mod:`quatanim.convert` and writes a CSV table (``-o``,
default stdout). ``time`` and ``node`` columns are passed through unchanged,
first, in their input order. The column rules are those of
:mod:`quatanim.io.csv`. ``quat-to-euler`` and ``quat-to-matrix`` also read
the rotation tracks of keyframe files (``.bvh``, ``.gltf``, ``.glb``) as
rows ``[animation,]node,time`` (:mod:`quatanim.io.table`).
"""

from __future__ import annotations

import click

from .batching import batch_options, check_single_output, inputs_argument
from .options import (
    check_order,
    columns_option,
    degrees_option,
    global_options,
    order_option,
    overwrite_option,
)

#: convert always writes CSV (there is no --format), so it has its own -o text.
table_output_option = click.option(
    "-o", "--output", default="-", show_default=True, type=click.Path(dir_okay=False, allow_dash=True),
    help="Output CSV file; '-' writes to stdout.",
)

EPILOG = """\b
Examples:
  quatanim convert euler-to-quat angles.csv --order ZYX -o quats.csv
  quatanim convert quat-to-euler samples/walk_cycle.csv --order ZYX
  quatanim convert quat-to-euler samples/walk.bvh --order ZXY -o angles.csv
  quatanim convert matrix-to-quat transforms.csv -o quats.csv
  quatanim convert quat-to-matrix samples/rig.csv -o matrices.csv
  quatanim convert quat-to-euler mocap/ --order ZXY --out-dir angles/
"""


def _order(order: str) -> str:
    try:
        return check_order(order)
    except click.BadParameter as error:
        error.ctx = click.get_current_context()
        raise


@click.group("convert", epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@global_options
def convert():
    """Convert between Euler angles, quaternions and matrices (CSV out).

    Columns are found by name (case-insensitive, any order): quaternions
    w,x,y,z (scalar first), also qw, quat_w, Rotation.W, ..., q0..q3
    (= w,x,y,z), or named with --columns; matrices m00…m22 or m00…m33 (m<row><column>,
    column vectors v' = M v); Euler angles are the three numeric columns
    besides time and node, in file order. time and node are passed through.
    quat-to-euler and quat-to-matrix also read the rotation keys of .bvh,
    .gltf and .glb files, written as rows [animation,]node,time,...
    """


def _convert(conversion: str, inputs, output, options: dict, overwrite: bool, batch: dict) -> None:
    """Run one conversion: on one input as always, or on many with --out-dir (CSV outputs)."""
    from . import batching

    ctx = click.get_current_context()
    options = {"conversion": conversion, **options}
    if check_single_output(ctx, inputs, batch["out_dir"]):
        jobs = batching.plan(ctx, "convert", inputs, out_dir=batch["out_dir"], overwrite=overwrite)
        if not batching.run(ctx, "convert", jobs, options, label="Converting", overwrite=overwrite, **batch).ok:
            ctx.exit(1)
        return
    from ..api import convert_file

    batching.run_single(convert_file, inputs[0], output, options, overwrite=overwrite, report=batch["report"])


@convert.command("euler-to-quat")
@inputs_argument
@table_output_option
@order_option
@degrees_option
@batch_options()
@overwrite_option
@global_options
def euler_to_quat(inputs, output, order, degrees, overwrite, **batch):
    """Euler angles (three columns) to quaternions w,x,y,z.

    \b
    Example:
      quatanim convert euler-to-quat angles.csv --order ZYX -o quats.csv
    """
    _order(order)
    _convert("euler-to-quat", inputs, output, {"order": order, "degrees": degrees}, overwrite, batch)


@convert.command("quat-to-euler")
@inputs_argument
@table_output_option
@order_option
@degrees_option
@click.option("--continuous/--no-continuous", default=True, show_default=True,
              help="Unwrap the angles along the rows (per node) so that spinning gives smooth curves; "
                   "--no-continuous gives scipy's ranges.")
@columns_option
@batch_options()
@overwrite_option
@global_options
def quat_to_euler(inputs, output, order, degrees, continuous, columns, overwrite, **batch):
    """Quaternions w,x,y,z to Euler angles angle1,angle2,angle3.

    angle1 is the first rotation of --order, angle3 the last. With
    --continuous (the default) each angle follows the previous row of the
    same node, unwrapped by 360°; gimbal lock is reported as a warning.
    INPUT is a CSV table, or a .bvh/.gltf/.glb file whose rotation tracks
    become rows [animation,]node,time (animation when there are several).

    \b
    Example:
      quatanim convert quat-to-euler samples/walk_cycle.csv --order ZYX
    """
    _order(order)
    _convert("quat-to-euler", inputs, output, {"order": order, "degrees": degrees, "continuous": continuous,
                                               "columns": columns}, overwrite, batch)


@convert.command("matrix-to-quat")
@inputs_argument
@table_output_option
@batch_options()
@overwrite_option
@global_options
def matrix_to_quat(inputs, output, overwrite, **batch):
    """Matrices m00…m22 (or 4x4 m00…m33) to quaternions w,x,y,z.

    4x4 input is decomposed as translation · rotation · scale and also
    writes tx,ty,tz,sx,sy,sz. Reflections and shear are errors; slightly
    non-orthonormal matrices are replaced by the nearest rotation.

    \b
    Example:
      quatanim convert matrix-to-quat transforms.csv -o quats.csv
    """
    _convert("matrix-to-quat", inputs, output, {}, overwrite, batch)


@convert.command("quat-to-matrix")
@inputs_argument
@table_output_option
@columns_option
@batch_options()
@overwrite_option
@global_options
def quat_to_matrix(inputs, output, columns, overwrite, **batch):
    """Quaternions w,x,y,z to matrices m00…m22 (m00…m33 with tx,ty,tz / sx,sy,sz).

    With translation or scale columns the 4x4 transform T · R · S is
    written (a missing translation is 0, a missing scale 1). INPUT may
    also be a .bvh/.gltf/.glb file: its rotation tracks become rows
    [animation,]node,time,m00…m22.

    \b
    Example:
      quatanim convert quat-to-matrix samples/rig.csv -o matrices.csv
    """
    _convert("quat-to-matrix", inputs, output, {"columns": columns}, overwrite, batch)
