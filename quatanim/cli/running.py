"""One run of the command line and its error contract (see :mod:`quatanim.cli`): :func:`main`.

:func:`main` sets up the run (fresh settings, warnings shown as ``Warning:`` lines,
the signal handlers of :mod:`.signals`), and ``_run`` turns every error into one
``Error: …`` line on stderr and an exit status.
"""

from __future__ import annotations

import errno
import os
import signal
import sys
import warnings

import click

from .group import cli
from .options import state
from .signals import SIGNALS, _install_signal_handlers, _restore_signal_handlers, _Signalled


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
