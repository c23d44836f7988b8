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

from .options import (
    check_order,
    degrees_option,
    global_options,
    input_argument,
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
    w,x,y,z (scalar first); matrices m00…m22 or m00…m33 (m<row><column>,
    column vectors v' = M v); Euler angles are the three numeric columns
    besides time and node, in file order. time and node are passed through.
    quat-to-euler and quat-to-matrix also read the rotation keys of .bvh,
    .gltf and .glb files, written as rows [animation,]node,time,...
    """


@convert.command("euler-to-quat")
@input_argument
@table_output_option
@order_option
@degrees_option
@overwrite_option
@global_options
def euler_to_quat(input, output, order, degrees, overwrite):
    """Euler angles (three columns) to quaternions w,x,y,z.

    \b
    Example:
      quatanim convert euler-to-quat angles.csv --order ZYX -o quats.csv
    """
    _order(order)
    from ..convert import from_euler
    from ..io import csv as csv_io

    table = csv_io.read_euler(input)
    quats = csv_io.apply(table, from_euler, table.values, order=order, degrees=degrees)
    csv_io.write_table(output, table, zip(csv_io.QUAT_COLUMNS, quats.T), inputs=[input], overwrite=overwrite)


@convert.command("quat-to-euler")
@input_argument
@table_output_option
@order_option
@degrees_option
@click.option("--continuous/--no-continuous", default=True, show_default=True,
              help="Unwrap the angles along the rows (per node) so that spinning gives smooth curves; "
                   "--no-continuous gives scipy's ranges.")
@overwrite_option
@global_options
def quat_to_euler(input, output, order, degrees, continuous, overwrite):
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
    from ..convert import to_euler
    from ..io import csv as csv_io
    from ..io.table import read_rotations

    table = read_rotations(input)
    angles = csv_io.apply(table, to_euler, table.values, order=order, degrees=degrees,
                          continuous=continuous, per_node=True)
    names = ("angle1", "angle2", "angle3")
    csv_io.write_table(output, table, zip(names, angles.T), inputs=[input], overwrite=overwrite)


@convert.command("matrix-to-quat")
@input_argument
@table_output_option
@overwrite_option
@global_options
def matrix_to_quat(input, output, overwrite):
    """Matrices m00…m22 (or 4x4 m00…m33) to quaternions w,x,y,z.

    4x4 input is decomposed as translation · rotation · scale and also
    writes tx,ty,tz,sx,sy,sz. Reflections and shear are errors; slightly
    non-orthonormal matrices are replaced by the nearest rotation.

    \b
    Example:
      quatanim convert matrix-to-quat transforms.csv -o quats.csv
    """
    from ..convert import from_matrix, from_transform
    from ..io import csv as csv_io

    table = csv_io.read_matrices(input)
    if table.values.shape[-1] == 4:
        translation, quats, scale = csv_io.apply(table, from_transform, table.values)
        columns = [*zip(csv_io.QUAT_COLUMNS, quats.T), *zip(csv_io.TRANSLATION_COLUMNS, translation.T),
                   *zip(csv_io.SCALE_COLUMNS, scale.T)]
    else:
        quats = csv_io.apply(table, from_matrix, table.values)
        columns = list(zip(csv_io.QUAT_COLUMNS, quats.T))
    csv_io.write_table(output, table, columns, inputs=[input], overwrite=overwrite)


@convert.command("quat-to-matrix")
@input_argument
@table_output_option
@overwrite_option
@global_options
def quat_to_matrix(input, output, overwrite):
    """Quaternions w,x,y,z to matrices m00…m22 (m00…m33 with tx,ty,tz / sx,sy,sz).

    With translation or scale columns the 4x4 transform T · R · S is
    written (a missing translation is 0, a missing scale 1). INPUT may
    also be a .bvh/.gltf/.glb file: its rotation tracks become rows
    [animation,]node,time,m00…m22.

    \b
    Example:
      quatanim convert quat-to-matrix samples/rig.csv -o matrices.csv
    """
    from ..convert import to_matrix, to_transform
    from ..io import csv as csv_io
    from ..io.table import read_rotations

    table = read_rotations(input, transform=True)
    if table.translation is None and table.scale is None:
        matrices, names = to_matrix(table.values), csv_io.MATRIX3_COLUMNS
    else:
        matrices, names = to_transform(table.translation, table.values, table.scale), csv_io.MATRIX4_COLUMNS
    columns = zip(names, matrices.reshape(len(table), -1).T)
    csv_io.write_table(output, table, columns, inputs=[input], overwrite=overwrite)
