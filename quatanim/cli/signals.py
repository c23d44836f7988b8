"""SIGINT and SIGTERM during a run: an exception on the way out, so outputs being written are discarded.

:func:`quatanim.cli.main` installs :func:`_on_signal` for the run and puts the old
handlers back after it; the exit status is 128 + the signal number (:data:`SIGNALS`).
"""

from __future__ import annotations

import signal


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
