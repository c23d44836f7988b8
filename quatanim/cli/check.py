"""``quatanim check``: lint keyframes; exit 1 when problems are found."""

from __future__ import annotations

import click

from .batching import batch_options, is_batch, many_inputs
from .options import POSITIVE_ANGLE, global_options, input_format_option, reading, state

#: quatanim.check.DEFAULTS["max_step"] (π rad) as written on the command line; a test keeps them equal.
MAX_STEP_DEFAULT = "180deg"


@click.command(short_help="Lint keyframes for problems; exit 1 when any are found.")
@many_inputs("FILE")
@click.option("--max-step", type=POSITIVE_ANGLE, default=MAX_STEP_DEFAULT, show_default=True, metavar="ANGLE",
              help="Report consecutive keys this far apart or more (180deg, 3.14rad, or degrees).")
@click.option("--json", "as_json", is_flag=True, help="Print the findings as JSON on stdout (one document).")
@input_format_option
@batch_options(outputs=False, report=False)
@global_options
@click.pass_context
def check(ctx, inputs, max_step, as_json, input_format, columns, frame_rate, **batch):
    """Check FILE (CSV, glTF/GLB, BVH or USD) for keyframe problems.

    Reports, each with its location (file:line, or the glTF path and key):
    keys 180 degrees or more apart (--max-step), keys stored in opposite
    hemispheres, keys not of unit length (Khronos validator tolerance),
    key times that do not increase, CUBICSPLINE tangents that leave the unit
    sphere, Euler (BVH) channels near gimbal lock, animated glTF nodes that
    also have a matrix, and the reader's own warnings.

    Several FILEs, or directories (searched recursively for .csv, .gltf,
    .glb, .bvh), are checked in one run, findings prefixed by their file,
    so 'quatanim check assets/' is a CI gate.

    \b
    Exit status: 0 no errors (warnings are listed), 1 errors found in any
    file, or a file that cannot be read (with --strict: any finding),
    2 usage error.
    """
    import json

    if is_batch(inputs):
        _check_many(ctx, inputs, max_step, as_json, batch, reading(input_format, columns, frame_rate))
        return
    from ..api import _feedback, check_file
    from ..check import failed
    from .progress import progress

    file = inputs[0]
    with _feedback(progress=progress):
        findings = check_file(file, max_step=max_step, **reading(input_format, columns, frame_rate))
    bad = failed(findings, strict=state.strict)
    if as_json:
        click.echo(json.dumps(_document(file, [f.as_dict() for f in findings], bad), indent=2))
    else:
        for finding in findings:
            click.echo(str(finding))
        if not state.quiet:
            click.echo(_summary(file, findings), err=True)
    if bad:
        raise click.exceptions.Exit(1)


def _document(file, findings: list, bad: bool) -> dict:
    errors = sum(f["severity"] == "error" for f in findings)
    return {"file": file, "ok": not bad, "strict": state.strict, "errors": errors,
            "warnings": len(findings) - errors, "findings": findings}


def _prefixed(file: str, line: str) -> str:
    """A finding line with its file in front (CSV and BVH locations already start with it)."""
    return line if line.startswith(file) else f"{file}: {line}"


def _check_many(ctx, inputs, max_step, as_json, batch, read_options=None) -> None:
    import json

    from . import batching

    jobs = batching.plan(ctx, "check", inputs)
    documents = []

    def show(result) -> None:
        if as_json:
            return
        for line in result.data["finding_lines"]:
            click.echo(_prefixed(result.input, line))
        if not state.quiet:
            click.echo(_summary(result.input, result.data["findings"]), err=True)

    result = batching.run(ctx, "check", jobs, {"max_step": max_step, "strict": state.strict,
                                                    **(read_options or {})}, label="Checking",
                          show=show, summary=False, **batch)
    bad = sum(1 for r in result.results if r.ok and r.data.get("bad"))
    if as_json:
        for r in result.results:
            if r.ok:
                documents.append(_document(r.input, r.data["findings"], r.data["bad"]))
            else:
                documents.append({"file": r.input, "ok": False, "strict": state.strict, "error": r.error,
                                  "errors": None, "warnings": None, "findings": []})
        errors = sum(d["errors"] or 0 for d in documents)
        warnings = sum(d["warnings"] or 0 for d in documents)
        click.echo(json.dumps({"ok": result.ok and not bad, "strict": state.strict, "files_checked": len(documents),
                               "files_with_errors": bad, "files_failed": result.count("failed"), "errors": errors,
                               "warnings": warnings, "files": documents}, indent=2))
    if not state.quiet:
        what = "with findings" if state.strict else "with errors"
        click.echo(f"{len(result.results)} checked, {bad} {what}, {result.count('failed')} could not be read"
                   + (f", {result.not_started} not started" if result.not_started else ""), err=True)
    if bad or not result.ok:
        ctx.exit(1)


def _summary(file, findings) -> str:
    errors = sum((f["severity"] if isinstance(f, dict) else f.severity) == "error" for f in findings)
    warnings = len(findings) - errors
    if not findings:
        return f"{file}: no problems found"
    return f"{file}: {errors} error{'s' if errors != 1 else ''}, {warnings} warning{'s' if warnings != 1 else ''}"
