"""``quatanim inspect FILE... [--json]``: summarise files' animations, channels and key statistics."""

from __future__ import annotations

import click

from .. import choices
from .batching import batch_options, inputs_argument, is_batch
from .options import global_options, input_format_option, reading

#: quatanim.inspect.UNIT_TOLERANCE, from the numpy-free table of defaults (tests check that they agree).
UNIT_TOLERANCE = choices.COMMAND_DEFAULTS["inspect"]["unit_tolerance"]


@click.command("inspect")
@inputs_argument
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of a table.")
@click.option("--unit-tolerance", type=click.FloatRange(min=0.0), default=UNIT_TOLERANCE, show_default=True,
              help="Rotation keys with | |q| - 1 | above this are reported as not unit length.")
@input_format_option
@batch_options(outputs=False, report=False)
@global_options
@click.pass_context
def inspect(ctx, inputs, as_json, unit_tolerance, input_format, columns, frame_rate, **batch):
    """Summarise the animations, channels and key statistics of INPUT (CSV, glTF, GLB, BVH).

    For each animation: its channels (node, path, interpolation, key count,
    time range); for rotations also the largest angle between consecutive keys,
    the maximum angular speed, hemisphere flips (consecutive keys with a
    negative dot product) and keys that are not unit length.

    Several INPUTs, or directories (searched recursively), give one table
    per file, each headed by its file, or with --json one document
    {"files": [...]}; a file that cannot be read is an error (exit 1) and
    the others are still shown.

    \b
    Examples:
      quatanim inspect samples/rig.glb
      quatanim inspect samples/walk_cycle.csv --json
      quatanim inspect samples/
    """
    import json

    if not is_batch(inputs):
        from .. import inspect as library
        from ..api import inspect_file

        summary = inspect_file(inputs[0], unit_tolerance=unit_tolerance, **reading(input_format, columns, frame_rate))
        click.echo(json.dumps(summary, indent=2, allow_nan=False) if as_json else library.format_table(summary))
        return
    from . import batching

    jobs = batching.plan(ctx, "inspect", inputs)
    shown = []

    def show(result) -> None:
        if not as_json:
            click.echo(("\n" if shown else "") + result.data["table"])
            shown.append(result.input)

    options = {"unit_tolerance": unit_tolerance, **reading(input_format, columns, frame_rate)}
    result = batching.run(ctx, "inspect", jobs, options, label="Inspecting", show=show, **batch)
    if as_json:
        files = [r.data["summary"] if r.ok else {"file": r.input, "error": r.error} for r in result.results]
        click.echo(json.dumps({"files": files}, indent=2, allow_nan=False))
    if not result.ok:
        ctx.exit(1)
