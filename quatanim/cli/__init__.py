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

Modules: :mod:`.group` (the click group, :data:`COMMANDS`), :mod:`.running`
(:func:`main` and its error contract), :mod:`.signals` (SIGINT/SIGTERM), :mod:`.options`
(options shared by the commands), :mod:`.batching` and :mod:`.progress` (many files,
progress bars), and one module per command.
"""

from __future__ import annotations

from .._version import __version__  # noqa: F401 - quatanim --version
from .group import COMMANDS, EPILOG, LazyGroup, cli
from .options import global_options, state  # noqa: F401 - state: the settings of the running call
from .running import BLAS_THREADS, main
from .signals import SIGNALS

__all__ = ["main", "cli", "COMMANDS", "EPILOG", "LazyGroup", "SIGNALS", "BLAS_THREADS", "state"]
