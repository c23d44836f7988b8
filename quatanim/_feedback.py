"""What the CLI shows while a library function runs: its progress bar factory and stderr printer.

The CLI sets them around a call (:func:`feedback`); from Python they are None and nothing is shown.
:mod:`quatanim.api` and :mod:`quatanim.examine` read :data:`FEEDBACK` when they run a command's work.
"""

from __future__ import annotations

import contextlib

#: What the CLI shows while a function runs (a progress bar, lines on stderr); None from Python.
FEEDBACK: dict = {"progress": None, "echo": None}


@contextlib.contextmanager
def feedback(progress=None, echo=None):
    """The CLI's progress bar factory and stderr printer for the calls inside (not for scripts)."""
    saved = dict(FEEDBACK)
    FEEDBACK.update(progress=progress, echo=echo)
    try:
        yield
    finally:
        FEEDBACK.update(saved)
