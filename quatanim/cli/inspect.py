"""``quatanim inspect FILE [--json]``: summarise a file's animations, channels and key statistics."""

from __future__ import annotations

import click

from .options import global_options, input_argument

#: Mirrors quatanim.inspect.UNIT_TOLERANCE (kept here so that --help does not import numpy);
#: tests check that the two agree.
UNIT_TOLERANCE = 1e-3


@click.command("inspect")
@input_argument
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of a table.")
@click.option("--unit-tolerance", type=click.FloatRange(min=0.0), default=UNIT_TOLERANCE, show_default=True,
              help="Rotation keys with | |q| - 1 | above this are reported as not unit length.")
@global_options
def inspect(input, as_json, unit_tolerance):
    """Summarise the animations, channels and key statistics of INPUT (CSV, glTF, GLB, BVH).

    For each animation: its channels (node, path, interpolation, key count,
    time range); for rotations also the largest angle between consecutive keys,
    the maximum angular speed, hemisphere flips (consecutive keys with a
    negative dot product) and keys that are not unit length.

    \b
    Examples:
      quatanim inspect samples/rig.glb
      quatanim inspect samples/walk_cycle.csv --json
    """
    import json

    from .. import inspect as library
    from .. import io

    summary = library.summarize(io.load(input), unit_tolerance=unit_tolerance)
    click.echo(json.dumps(summary, indent=2, allow_nan=False) if as_json else library.format_table(summary))
