"""Exception and warning types raised by quatanim.

Every error a user can cause is a :class:`QuatanimError`. Data errors are also
``ValueError`` so that generic callers can catch them the usual way. The CLI
prints ``Error: <message>`` for any of them and exits with status 1.

Messages say *where* (file and row/column, or a glTF path such as
``animations[0].samplers[2].output``), *what* was wrong and *what was
expected*: ``walk.csv:17: column 'w' is not a number ('abc'); expected a
decimal number``.
"""

from __future__ import annotations


class QuatanimError(Exception):
    """Base class for every error quatanim raises on purpose."""


class InputError(QuatanimError, ValueError):
    """Input data (an array, a CSV cell, a glTF element) is invalid.

    Parameters
    ----------
    message : str
        What was wrong and what was expected.
    where : str, optional
        The location, e.g. ``"walk.csv:17"`` or ``"animations[0].samplers[2]"``.
        It is prefixed to the message as ``"<where>: "``.
    """

    def __init__(self, message: str, where: str | None = None):
        self.where = where
        self.reason = message
        super().__init__(f"{where}: {message}" if where else message)


class OptionError(InputError):
    """The input needs an option it was not given, e.g. ``--frame-rate`` for a CSV whose times are frame numbers.

    An :class:`InputError` located at the file (``keys.csv:1: …``) whose message names the
    option; the CLI reports it as a usage error (exit status 2).
    """


class FormatError(InputError):
    """A file is not in the format it claims to be (bad magic, truncated, invalid JSON)."""


class OutputError(QuatanimError, OSError):
    """An output could not be written (permission, full device, missing directory)."""


class QuatanimWarning(UserWarning):
    """Base class of quatanim's warnings; ``--strict`` turns them into errors, ``-q`` hides them."""


class GimbalLockWarning(QuatanimWarning):
    """An Euler decomposition is at (or within 1e-7 rad of) gimbal lock."""


class RenormalizedWarning(QuatanimWarning):
    """Input quaternions or matrices were not unit / orthonormal and were corrected."""


class LongArcWarning(QuatanimWarning):
    """Consecutive keys are 180 degrees (or more) apart, so the direction of travel is a choice."""


class ClampWarning(QuatanimWarning):
    """A requested time range reaches outside the key range and was clamped."""


class IgnoredDataWarning(QuatanimWarning):
    """Input data that quatanim does not use (unknown columns, extension channels) was kept or skipped."""
