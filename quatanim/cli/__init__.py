"""The ``quatanim`` command line: a click group whose commands live one per module.

Commands are imported only when invoked (``quatanim --help`` imports none of
them, nor numpy), and each command module imports the library inside its
function.

:func:`main` is the error contract:

- exit status 0 on success, 1 for bad data or a failed write, 2 for usage
  errors (click's, :class:`~quatanim.errors.UsageError`, and an input that
  needs an option it was not given, :class:`~quatanim.errors.OptionError`:
  ``--frame-rate`` for frame numbers), 130 / 143 when interrupted by SIGINT /
  SIGTERM (outputs being written are discarded:
  :func:`quatanim.io.atomic.open_output` removes its temporary file on the way
  out);
- one stderr line per error, ``Error: <where>: <what was wrong>; <what was
  expected>`` — library errors (:class:`~quatanim.errors.QuatanimError`), OS
  errors naming their file, usage errors (with a pointer to ``--help``);
  anything else is a bug and is reported as ``Error: internal error (…)``;
- no traceback unless ``--debug`` or ``QUATANIM_DEBUG=1`` (not ``0``/``no``);
- warnings as ``Warning: …`` (``-q`` hides them, ``--strict`` makes
  quatanim's own warnings errors); a warning that is not quatanim's (numpy's
  "overflow encountered", say) is shown as an internal warning to report;
- standard output closed by its reader (``| head``) ends the run quietly with
  status 1; standard output on a full device is an error naming ``<stdout>``.

Each call starts from fresh settings (``-q``, ``--strict`` and the warning
filters do not leak into the next call), so tests can run it in-process.
"""

from __future__ import annotations

import errno
import importlib
import os
import signal
import sys
import warnings

import click

from .. import __version__
from .options import global_options, state

#: command name -> (module under quatanim.cli, one-line help shown by ``quatanim --help``)
COMMANDS = {
    "convert": ("convert", "Convert between Euler angles, quaternions and matrices (CSV)."),
    "resample": ("resample", "Resample keyframes at a frame rate with slerp, squad or step."),
    "inspect": ("inspect", "Summarise the animations, channels and key statistics of a file."),
    "reduce": ("reduce", "Remove keys while staying within a rotation error bound."),
    "check": ("check", "Lint keyframes for problems; exit 1 when any are found."),
    "plot": ("plot", "Draw a track's quaternion, Euler and angular-speed curves."),
    "diff": ("diff", "Compare two files channel by channel as played; a gate with --tolerance."),
    "compress": ("compress", "Write the smallest glTF animation within a world-space error bound."),
}

EPILOG = """\b
Examples:
  quatanim convert euler-to-quat angles.csv --order ZYX -o quats.csv
  quatanim resample samples/walk_cycle.csv --fps 30 --method squad -o walk30.csv
  quatanim resample samples/rig.glb --fps 60 -o rig60.glb
  quatanim inspect samples/rig.glb --json
  quatanim reduce rig60.glb --tolerance 0.1deg -o rig_small.glb
  quatanim check rig.glb --max-step 180deg
  quatanim plot samples/walk_cycle.csv --method slerp,squad -o curves.png
  quatanim diff rig60.glb rig_small.glb --tolerance 0.1deg
  quatanim compress rig60.glb -o rig_web.glb --error 0.0001

Conventions: quaternions are (w, x, y, z), Hamilton product, column vectors;
Euler orders follow scipy (uppercase intrinsic, lowercase extrinsic).
Exit status: 0 success, 1 bad data or failed write, 2 usage error.
"""


class LazyGroup(click.Group):
    """A group that imports a command's module only when that command runs."""

    def list_commands(self, ctx):
        return list(COMMANDS)

    def get_command(self, ctx, name):
        if name not in COMMANDS:
            return None
        module_name, _ = COMMANDS[name]
        try:
            module = importlib.import_module(f".{module_name}", __name__)
        except ModuleNotFoundError as error:
            if error.name == f"{__name__}.{module_name}":
                return None
            raise
        return getattr(module, name)

    def format_commands(self, ctx, formatter):
        rows = [(name, help_text) for name, (_, help_text) in COMMANDS.items()]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


def _one_line(text: str) -> str:
    """Collapse a message to one line: the contract is one stderr line per error."""
    return " ".join(str(text).split())


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Print a warning as one ``Warning: …`` line (nothing with ``-q``).

    quatanim's own warnings (:class:`~quatanim.errors.QuatanimWarning`) are messages for the
    user. Any other warning (numpy's "overflow encountered in …", a dependency's deprecation)
    means an input reached code that did not expect it: it is shown as an internal warning
    to report, like an internal error, with its source location under ``--debug``.
    """
    from ..errors import QuatanimWarning

    if state.quiet:
        return
    if issubclass(category, QuatanimWarning):
        click.echo(f"Warning: {_one_line(message)}", err=True)
        return
    origin = f" at {filename}:{lineno}" if state.debug else ""
    click.echo(
        f"Warning: internal warning ({category.__name__}: {_one_line(message)}{origin}); rerun with --debug "
        "or QUATANIM_DEBUG=1 and report it",
        err=True,
    )


class _Signalled(BaseException):
    """Raised from the SIGINT/SIGTERM handler so that outputs are cleaned up on the way out.

    A ``BaseException`` (like ``KeyboardInterrupt``) so that no ``except
    Exception`` in the library or in click swallows it; every
    :func:`~quatanim.io.atomic.open_output` on the way up removes its
    temporary file.
    """

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


#: signals handled, and the exit status of each (128 + signal number, as shells report)
SIGNALS = {signal.SIGINT: 130, signal.SIGTERM: 143}


def _on_signal(signum, frame):
    # Ignore repeats: the clean-up on the way out is short and must not be interrupted. (A
    # Python no-op, not SIG_IGN: a signal already pending when the handler becomes SIG_IGN makes
    # CPython print "Signal 15 ignored due to race condition" with a traceback.)
    for other in SIGNALS:
        signal.signal(other, _ignore_repeat)
    raise _Signalled(signum)


def _ignore_repeat(signum, frame):
    """Handler for a second SIGINT/SIGTERM while the first one is being handled."""


def _install_signal_handlers(previous: dict) -> None:
    """Install :func:`_on_signal`, recording each old handler in ``previous`` *before* replacing it.

    Recording first keeps ``previous`` right even if a signal arrives half way.
    """
    for signum in SIGNALS:
        try:
            handler = signal.getsignal(signum)
            if handler == signal.SIG_IGN:
                continue  # ignored by whoever started us (nohup, a background job): keep it so
            previous[signum] = handler
            signal.signal(signum, _on_signal)
        except (ValueError, OSError):  # not the main thread: leave the defaults
            previous.pop(signum, None)
            break


def _restore_signal_handlers(previous: dict, final: bool) -> None:
    """Put the old handlers back; at the end of a real run, Python's SIGINT handler becomes the default.

    (With ``final``, a Ctrl-C in the last instants then ends the process with status 130
    instead of printing a ``KeyboardInterrupt`` traceback.)
    """
    for signum, handler in previous.items():
        if handler is None or (final and handler is signal.default_int_handler):
            handler = signal.SIG_DFL
        signal.signal(signum, handler)


def _debug_from_environment() -> bool:
    return os.environ.get("QUATANIM_DEBUG", "").strip().lower() not in ("", "0", "false", "no", "off")


#: what a user can do about an OS error, by errno
_OS_HINTS = {
    errno.ENOENT: "expected an existing file",
    errno.EACCES: "expected a file you have permission to read or write",
    errno.EPERM: "expected a file you have permission to read or write",
    errno.EISDIR: "expected a file, not a directory",
    errno.ENOSPC: "expected a device with enough free space",
    errno.EFBIG: "expected room for the output within the file size limit",
    errno.EROFS: "expected a writable file system",
}


def _describe_os_error(error: OSError) -> str:
    what = (error.strerror or str(error)).rstrip(".")
    what = what[:1].lower() + what[1:]
    hint = _OS_HINTS.get(error.errno, "expected a readable input and a writable output")
    if error.filename is not None:
        where = os.fsdecode(error.filename)
    elif error.errno in (errno.ENOSPC, errno.EFBIG, errno.EIO):
        # Outputs written through open_output raise OutputError naming their path; an
        # unnamed write error is standard output (click.echo, print of a report).
        where = "<stdout>"
    else:
        where = "quatanim"
    return f"{where}: {what}; {hint}"


def _silence_stdout() -> None:
    """Point fd 1 at /dev/null so that the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # stdout is not a real file (tests)
        pass


def _quiet_flush() -> None:
    """After a failure: flush what stdout holds, or drop it if stdout cannot take it."""
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        _silence_stdout()


def _usage_line(error: click.UsageError) -> str:
    message = _one_line(error.format_message()).rstrip(".")
    if error.ctx is not None:
        return f"Error: {message}; see '{error.ctx.command_path} --help'"
    return f"Error: {message}; see 'quatanim --help'"


@click.group(cls=LazyGroup, epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "-V", "--version", prog_name="quatanim")
@global_options
def cli():
    """Resample, convert, inspect and reduce animation keyframe orientations.

    Reads quaternions, Euler angles or matrices from CSV, glTF/GLB, BVH or USD;
    builds slerp or squad quaternion curves (or glTF's STEP, LINEAR and
    CUBICSPLINE); writes glTF channels, USD stages, CSV, NumPy arrays or 4x4
    matrices.
    """


def _run(argv) -> int:
    """Run the group; return the exit status. Errors are reported here, one line each."""
    from ..errors import OptionError, QuatanimError, UsageError

    try:
        result = cli.main(args=argv, prog_name="quatanim", standalone_mode=False)
        # standalone_mode=False returns the code of ctx.exit(code) (e.g. `check` finding
        # problems exits 1), or the command's return value (None).
        status = result if isinstance(result, int) and not isinstance(result, bool) else 0
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            _silence_stdout()
            return 1
        except OSError as error:
            _silence_stdout()
            click.echo(f"Error: {_describe_os_error(error)}", err=True)
            return 1
        return status
    except click.exceptions.Exit as exit_:
        return exit_.exit_code
    except click.exceptions.NoArgsIsHelpError as error:
        error.show()
        return error.exit_code
    except click.UsageError as error:
        click.echo(_usage_line(error), err=True)
        return error.exit_code
    except click.ClickException as error:
        click.echo(f"Error: {_one_line(error.format_message())}", err=True)
        return error.exit_code
    except (click.exceptions.Abort, KeyboardInterrupt):
        # SIGINT arriving where our handler is not installed (not the main thread).
        click.echo("Error: interrupted by SIGINT; unfinished output was discarded", err=True)
        return SIGNALS[signal.SIGINT]
    except (OptionError, UsageError) as error:
        # Arguments :mod:`quatanim.api` refused (the CLI checks them first, so rarely), or an input
        # that needs an option it was not given: usage errors.
        if state.debug:
            raise
        click.echo(f"Error: {_one_line(error)}", err=True)
        return 2
    except (QuatanimError, Warning) as error:
        # A Warning reaches here only as an exception, i.e. under --strict.
        if state.debug:
            raise
        click.echo(f"Error: {_one_line(error)}", err=True)
        return 1
    except BrokenPipeError:
        # The reader of our stdout went away (e.g. `| head`): stop quietly with status 1, as
        # click does for a broken pipe inside a command (the output is incomplete, so not 0).
        _silence_stdout()
        return 1
    except OSError as error:
        if state.debug:
            raise
        click.echo(f"Error: {_one_line(_describe_os_error(error))}", err=True)
        return 1
    except MemoryError:
        if state.debug:
            raise
        click.echo("Error: out of memory; expected an input small enough for this machine", err=True)
        return 1
    except Exception as error:  # a bug: keep the user's terminal clean, ask for the traceback
        if state.debug:
            raise
        click.echo(
            f"Error: internal error ({type(error).__name__}: {_one_line(error)}); rerun with --debug "
            "or QUATANIM_DEBUG=1 and report the traceback",
            err=True,
        )
        return 1


#: Threads OpenBLAS starts when numpy is imported, unless the user says otherwise (see below).
BLAS_THREADS = "1"


def _single_threaded_blas() -> None:
    """One OpenBLAS thread for this process, unless ``OPENBLAS_NUM_THREADS`` is already set.

    quatanim's kernels are elementwise NumPy passes that run in its own threads
    (``QUATANIM_THREADS``) and call BLAS only on tiny matrices, where OpenBLAS runs one thread
    anyway; the thread pool OpenBLAS sets up when numpy is imported cost about 25 ms of CPU
    (15% of ``import numpy``) on every command. Only before numpy is loaded (a test calling
    :func:`main` in a process that has numpy already changes nothing).
    """
    if "numpy" not in sys.modules:
        os.environ.setdefault("OPENBLAS_NUM_THREADS", BLAS_THREADS)


def main(argv=None) -> None:
    """Entry point of the ``quatanim`` console script; always ends with ``SystemExit``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``). Each call
        starts from fresh global settings, so tests may call it many times in
        one process.
    """
    from ..errors import QuatanimWarning

    _single_threaded_blas()
    state.reset()
    previous: dict = {}
    try:
        # The handlers are installed inside this try: a signal arriving at any point after
        # installation is reported here (it propagates through _run, past its handlers).
        _install_signal_handlers(previous)
        state.debug = _debug_from_environment()
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            warnings.simplefilter("default", QuatanimWarning)
            status = _run(argv)
        if status != 0:
            _quiet_flush()
    except _Signalled as signalled:
        name = signal.Signals(signalled.signum).name
        click.echo(f"Error: interrupted by {name}; unfinished output was discarded", err=True)
        status = SIGNALS[signalled.signum]
    finally:
        _restore_signal_handlers(previous, final=argv is None)
        state.reset()
    sys.exit(status)
