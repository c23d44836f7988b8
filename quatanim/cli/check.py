"""``quatanim check``: lint keyframes; exit 1 when problems are found."""

from __future__ import annotations

import click

from .options import POSITIVE_ANGLE, global_options, state

#: quatanim.check.DEFAULTS["max_step"] (π rad) as written on the command line; a test keeps them equal.
MAX_STEP_DEFAULT = "180deg"


@click.command(short_help="Lint keyframes for problems; exit 1 when any are found.")
@click.argument("file", metavar="FILE", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--max-step", type=POSITIVE_ANGLE, default=MAX_STEP_DEFAULT, show_default=True, metavar="ANGLE",
              help="Report consecutive keys this far apart or more (180deg, 3.14rad, or degrees).")
@click.option("--json", "as_json", is_flag=True, help="Print the findings as JSON on stdout.")
@global_options
def check(file, max_step, as_json):
    """Check FILE (CSV, glTF/GLB or BVH) for keyframe problems.

    Reports, each with its location (file:line, or the glTF path and key):
    keys 180 degrees or more apart (--max-step), keys stored in opposite
    hemispheres, keys not of unit length (Khronos validator tolerance),
    key times that do not increase, CUBICSPLINE tangents that leave the unit
    sphere, Euler (BVH) channels near gimbal lock, animated glTF nodes that
    also have a matrix, and the reader's own warnings.

    \b
    Exit status: 0 no errors (warnings are listed), 1 errors found
    (with --strict: any finding), 2 usage error.
    """
    import json

    from ..check import check_file, failed
    from .progress import progress

    findings = check_file(file, max_step=max_step, progress=lambda tracks: progress(tracks, "Checking"))
    bad = failed(findings, strict=state.strict)
    if as_json:
        errors = sum(f.severity == "error" for f in findings)
        report = {"file": file, "ok": not bad, "strict": state.strict, "errors": errors,
                  "warnings": len(findings) - errors, "findings": [f.as_dict() for f in findings]}
        click.echo(json.dumps(report, indent=2))
    else:
        for finding in findings:
            click.echo(str(finding))
        if not state.quiet:
            click.echo(_summary(file, findings), err=True)
    if bad:
        raise click.exceptions.Exit(1)


def _summary(file, findings) -> str:
    errors = sum(f.severity == "error" for f in findings)
    warnings = len(findings) - errors
    if not findings:
        return f"{file}: no problems found"
    return f"{file}: {errors} error{'s' if errors != 1 else ''}, {warnings} warning{'s' if warnings != 1 else ''}"
