"""Many inputs per command: the shared options and the driver over :func:`quatanim.batch.run`.

A command runs in *batch mode* when it is given ``--out-dir``, several inputs,
or a directory; otherwise one input with ``-o`` behaves exactly as it always
has. In batch mode every file is attempted: a failed file prints its one-line
``Error: FILE: …`` and the others go on; the summary line
(``120 written, 3 up to date, 1 failed``) goes to stderr unless ``-q``; the
exit status is 1 when any file failed. Nothing here imports numpy or dask.
"""

from __future__ import annotations

import os

import click

from .options import state


class _Inputs(click.Argument):
    """``INPUT...``: one or more inputs, named ``INPUT`` in messages (``Missing argument 'INPUT'``)."""

    def __init__(self, *args, label: str = "INPUT", **kwargs):
        self.label = label
        super().__init__(*args, **kwargs)

    @property
    def human_readable_name(self) -> str:
        return self.label

    def make_metavar(self, *args, **kwargs) -> str:
        return self.label + "..."

    def get_error_hint(self, ctx) -> str:
        return f"'{self.label}'"


def many_inputs(label: str = "INPUT"):
    """The ``inputs`` argument: one or more files or directories (``-`` is stdin for a single input)."""
    return click.argument("inputs", cls=_Inputs, label=label, nargs=-1, required=True,
                          type=click.Path(allow_dash=True))


inputs_argument = many_inputs()


def _at_least_one(ctx, param, value):
    if value is not None and value < 1:
        raise click.BadParameter(f"expected a number of processes >= 1, got {value}")
    return value


def batch_options(*, outputs: bool = True, report: bool = True):
    """``--jobs``, ``--fail-fast``, ``--scheduler``, and for commands that write ``--out-dir``, ``--force``,
    ``--report``. The command receives them as keyword arguments (collect them with ``**batch``)."""
    decorators = []
    if outputs:
        decorators.append(click.option(
            "--out-dir", "out_dir", type=click.Path(file_okay=True, dir_okay=True), default=None, metavar="DIR",
            help="Write one output per input under DIR, keeping each input's path relative to its argument "
                 "(created if missing; holds the manifest that lets later runs skip up-to-date outputs)."))
    decorators += [
        click.option("--jobs", "-j", "jobs", type=int, default=None, callback=_at_least_one, metavar="N",
                     help="Worker processes for several files [default: the CPUs this process may use]."),
        click.option("--fail-fast", is_flag=True, help="Start no new file after the first one that fails."),
        click.option("--scheduler", envvar="QUATANIM_SCHEDULER", default=None, metavar="ADDRESS",
                     help="Run the files on a Dask cluster (tcp://host:8786, also QUATANIM_SCHEDULER); needs "
                          "'pip install quatanim[dask]' and workers that see the same paths."),
    ]
    if outputs:
        decorators.append(click.option("--force", is_flag=True,
                                       help="Redo every output, even those the manifest says are up to date."))
        decorators.append(click.option(
            "--wait", "wait", type=click.FloatRange(min=0.0), default=0.0, show_default=True, metavar="SECONDS",
            help="When another quatanim run is writing DIR, wait this long for it to finish before giving up."))
        decorators.append(click.option(
            "--force-unlock", is_flag=True,
            help="Take over DIR's lock left by a run on another host (only when no run there is writing it)."))
    if report:
        decorators.append(click.option(
            "--report", "report", type=click.Path(dir_okay=False, allow_dash=True), default=None, metavar="FILE",
            help="Write one JSON record per input (status, error, seconds, counts, warnings); '-' for stdout."))

    def decorate(function):
        for decorator in reversed(decorators):
            function = decorator(function)
        return function

    return decorate


def is_batch(inputs, out_dir=None) -> bool:
    """True when the command runs over many files (``--out-dir``, several inputs, or a directory)."""
    return out_dir is not None or len(inputs) > 1 or any(path != "-" and os.path.isdir(path) for path in inputs)


def explicit(ctx, name: str) -> bool:
    """True when option ``name`` was given on the command line (not its default)."""
    from click.core import ParameterSource

    return ctx.get_parameter_source(name) not in (ParameterSource.DEFAULT, ParameterSource.DEFAULT_MAP, None)


def check_single_output(ctx, inputs, out_dir, name: str = "output") -> bool:
    """Batch mode or not; ``-o`` with several inputs (or with ``--out-dir``) is a usage error (exit 2)."""
    if not is_batch(inputs, out_dir):
        return False
    if explicit(ctx, name):
        many = ("several inputs were given" if len(inputs) > 1 else "the input is a directory" if out_dir is None
                else "--out-dir was given")
        raise click.UsageError(f"-o/--output names one output file, but {many}; use --out-dir DIR (and no -o) to "
                               "write one output per input", ctx=ctx)
    if out_dir is None:
        what = "several inputs need" if len(inputs) > 1 else "a directory of inputs needs"
        raise click.UsageError(f"{what} --out-dir DIR for their outputs (-o names one output file)", ctx=ctx)
    return True


def plan(ctx, command: str, inputs, *, out_dir=None, fmt=None, overwrite=False, check_format=None):
    """The jobs of the batch; a batch that cannot run as asked is a usage error (exit 2)."""
    from .. import batch

    try:
        jobs = batch.plan(inputs, command, out_dir=out_dir, format=fmt, overwrite=overwrite)
    except batch.BatchUsageError as error:
        raise click.UsageError(str(error), ctx=ctx) from None
    if check_format is not None:
        for chosen in sorted({job.format for job in jobs if job.format}):
            check_format(chosen)
    return jobs


def run(ctx, command: str, planned, options: dict, *, label: str, out_dir=None, show=None, summary=True,
        **batch_settings):
    """Run the batch, printing each file's errors and warnings as it completes (in input order).

    ``show(result)`` prints what the command reports per file (check findings, inspect tables).
    Returns the :class:`~quatanim.batch.BatchResult`; the caller exits 1 when it is not ok.
    """
    from .. import batch
    from .progress import progress

    settings = {key: batch_settings.get(key) for key in ("jobs", "scheduler", "report")}
    settings["wait"] = batch_settings.get("wait") or 0.0
    flags = {key: bool(batch_settings.get(key)) for key in ("force", "fail_fast", "overwrite", "force_unlock")}
    with progress(len(planned), f"{label} files") as bar:

        def on_result(result) -> None:
            if not state.quiet and result.status != "up-to-date":  # warnings were shown when it was made
                for line in result.warnings:
                    click.echo(f"Warning: {line}", err=True)
            if result.error is not None:
                click.echo(f"Error: {result.error}", err=True)
            elif show is not None:
                show(result)
            bar.update(1)

        result = batch.run(planned, command, options, out_dir=out_dir, strict=state.strict, on_result=on_result,
                           **settings, **flags)
    if not state.quiet and summary:
        click.echo(result.summary(), err=True)
    return result


def run_single(function, input, output, options: dict, *, overwrite: bool = False, progress=None, report=None):
    """One input and ``-o``, as the command always ran: errors propagate to ``main`` (one ``Error:`` line).

    ``function`` is the command's function in :mod:`quatanim.api` (the one a script calls), or the
    name of a command that has none there (``"compress"``), whose task in :mod:`quatanim.batch.tasks`
    then runs as the api functions run theirs. It runs with the CLI's progress bar (``progress``,
    default :func:`quatanim.cli.progress.progress`) and its stderr lines. With ``report``, the run
    also writes the batch report's document with its one record.
    """
    from ..api import _feedback, _written

    if progress is None:
        from .progress import progress
    echo = None if state.quiet else (lambda line: click.echo(line, err=True))
    with _feedback(progress=progress, echo=echo):
        if isinstance(function, str):
            command = function
            result = _written(command, input, output, {**options, "overwrite": overwrite})[0]
        else:
            command = function.__name__.split("_")[0]
            result = function(input, output, **options, overwrite=overwrite)
    if report is not None:
        from .. import batch

        batch.write_report(report, batch.BatchResult(command, [result]), [input], overwrite=overwrite)
    return result
