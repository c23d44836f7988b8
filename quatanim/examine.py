"""The per-file work of ``quatanim check`` and ``quatanim inspect``: :func:`check_file`, :func:`inspect_file`.

Each reads one file, with the options as the command takes them (checked by
:mod:`quatanim.usage`), and returns what the command reports: the findings of
:mod:`quatanim.check`, the summary of :mod:`quatanim.inspect`. Nothing is written.
The batch engine runs them for ``check`` and ``inspect`` (:mod:`quatanim.batch.tasks`),
and :mod:`quatanim.api` re-exports them (``quatanim.check_file``, ``quatanim.inspect_file``).

Importing this module does not import numpy.
"""

from __future__ import annotations

import os

from . import choices, usage
from ._feedback import FEEDBACK
from .errors import UsageError

__all__ = ["check_file", "inspect_file"]

_CHECK = choices.COMMAND_DEFAULTS["check"]
_INSPECT = choices.COMMAND_DEFAULTS["inspect"]


def check_file(input: str, *, max_step=_CHECK["max_step"], input_format: str | None = _CHECK["input_format"],
               columns=_CHECK["columns"], frame_rate: float | None = _CHECK["frame_rate"]):
    """Lint the keyframes of ``input``: ``quatanim check``. Nothing is written.

    Parameters
    ----------
    input : str
        A CSV, glTF/GLB, BVH or USD file.
    max_step : float or str
        Report consecutive keys this far apart or more: radians, or ``"180deg"`` (the default, π).
    input_format : {"csv", "motive", "gltf", "glb", "bvh", "usd"}, optional
        Read the input as this format instead of by its suffix.
    columns, frame_rate : optional
        The CSV reader's ``--columns`` and ``--frame-rate``, as :func:`quatanim.load` takes them.

    Returns
    -------
    list of Finding
        Every problem with its location, code, severity and message (``finding.as_dict()`` is a
        record of ``check --json``'s ``findings``); the command fails a file with any
        ``"error"`` finding (with ``--strict``: any finding), see :func:`quatanim.check.failed`.
        The reader's warnings are findings here, not Python warnings.

    Raises
    ------
    UsageError
        ``max_step`` is not an angle > 0 (or a reader option is out of range, as for :func:`quatanim.load`).
    InputError
        The file cannot be read at all (one whose key times do not increase is a finding instead).

    Examples
    --------
    >>> import quatanim
    >>> quatanim.check_file("samples/rig.glb")
    []
    >>> [f.code for f in quatanim.check_file("samples/walk_cycle.csv", max_step="10deg")]
    ['LARGE_STEP']
    """
    from . import check

    max_step = usage.angle_option(max_step, "--max-step", required=True)
    reading = usage.reading(input_format, columns, frame_rate)
    progress = FEEDBACK["progress"]
    return check.check_file(os.fspath(input), reading.pop("input_format"), max_step=max_step,
                            progress=(lambda tracks: progress(tracks, "Checking")) if progress else None, **reading)


def inspect_file(input: str, *, unit_tolerance: float = _INSPECT["unit_tolerance"],
                 input_format: str | None = _INSPECT["input_format"], columns=_INSPECT["columns"],
                 frame_rate: float | None = _INSPECT["frame_rate"]) -> dict:
    """Summarise the animations, channels and key statistics of ``input``: ``quatanim inspect``.

    Parameters
    ----------
    input : str
        A CSV, glTF/GLB, BVH or USD file.
    unit_tolerance : float
        Rotation keys with ``| |q| - 1 |`` above this (>= 0) count as not unit length.
    input_format : {"csv", "motive", "gltf", "glb", "bvh", "usd"}, optional
        Read the input as this format instead of by its suffix.
    columns, frame_rate : optional
        The CSV reader's ``--columns`` and ``--frame-rate``, as :func:`quatanim.load` takes them.

    Returns
    -------
    dict
        The ``inspect --json`` document: ``file``, ``format``, ``animations`` (each with its
        ``channels``: node, path, interpolation, keys, time range, and for rotations the largest
        step, speed, hemisphere flips and non-unit keys); :func:`quatanim.inspect.format_table`
        prints it as the command does.

    Raises
    ------
    UsageError
        ``unit_tolerance`` is negative or not a number (or a reader option is out of range).
    InputError
        The file cannot be read or is not valid.

    Examples
    --------
    >>> import quatanim
    >>> summary = quatanim.inspect_file("samples/walk_cycle.csv")
    >>> channel = summary["animations"][0]["channels"][0]
    >>> channel["keys"], round(channel["max_step_deg"], 2)
    (9, 22.47)
    """
    from . import inspect

    if isinstance(unit_tolerance, bool) or not isinstance(unit_tolerance, (int, float)) or not unit_tolerance >= 0:
        raise UsageError(f"expected --unit-tolerance to be a number >= 0, got {unit_tolerance!r}", ("--unit-tolerance",))
    from . import io

    reading = usage.reading(input_format, columns, frame_rate)
    asset = io.load(os.fspath(input), reading.pop("input_format"), **reading)
    return inspect.summarize(asset, unit_tolerance=float(unit_tolerance))
