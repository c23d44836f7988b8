"""Keyframe files: :func:`read` a CSV into an :class:`~quatanim.track.Asset` (one clip, one track per node and path)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ...errors import InputError
from ...track import Asset, Clip, Track
from .parse import SCALE_COLUMNS, TRANSLATION_COLUMNS, _quote, _scan, _stem, logger
from .columns import _quat_plan, _unit_quats, _vectors


@dataclass(frozen=True)
class CsvLayout:
    """The column layout of a keyframe CSV, kept in ``Asset.source``.

    Writers use it to give CSV output the same identifying columns as the
    input: ``node`` if the input had it, and translation / scale columns
    where the input had them.
    """

    header: tuple[str, ...]
    node: bool
    translation: bool
    scale: bool


def read(path: str, columns: Mapping[str, str] | None = None, frame_rate: float | None = None,
         **options) -> Asset:
    """Read a keyframe CSV into an :class:`~quatanim.track.Asset`.

    Parameters
    ----------
    path : str
        The file, or ``"-"`` for standard input.
    columns : mapping of str to str, optional
        Explicit ``role -> header name`` (``--columns w=QW,x=QX,...``); the other
        columns are found by name (:mod:`quatanim.io.csv.names`).
    frame_rate : float, optional
        Frames per second of a file whose times are a ``frame`` column
        (time = frame / frame_rate); required for such a file, and unused (with a
        warning) for a file with a time column.

    Returns
    -------
    Asset
        ``format="csv"``, one clip named after the file's stem, with per node a
        ``rotation`` track (``LINEAR``, i.e. slerp) and ``translation`` /
        ``scale`` tracks when the file has those columns (in a file with
        ``node``, a row whose cells of a whole group — ``w, x, y, z``,
        ``tx, ty, tz`` or ``sx, sy, sz`` — are all empty has no key for that
        channel, and a node without any has no such track); ``source`` is a
        :class:`CsvLayout`. Each track's ``meta`` holds ``lines`` (first and
        last file line of the node's keys) and ``rows`` (int array, shape
        ``(n,)``: the 1-based file line of each key, as the BVH reader
        records it); rotation tracks also hold ``norms`` (shape ``(n,)``:
        ``|q|`` of each key as written, before normalising), which
        :mod:`quatanim.check` reports as ``NON_UNIT`` at ``file:line``.

    Raises
    ------
    InputError
        Located ``file:line``, see the module docstring; also for key times
        that are not strictly increasing within a node.
    OptionError
        A ``frame`` column and no time column, without ``frame_rate``.

    Examples
    --------
    >>> asset = read("samples/walk_cycle.csv")          # doctest: +SKIP
    >>> asset.clips[0].tracks[0].values.shape            # doctest: +SKIP
    (9, 4)
    """
    plan = _quat_plan(transform=True, keys=True, columns=columns, frame_rate=frame_rate)
    columns = _scan(path, plan)
    name = columns.name
    quats, norms = _unit_quats(columns)
    if "time" in columns.numeric:
        times = columns.numeric["time"]
        time_column = columns.header.cells[columns.roles["time"]]
    else:  # frame numbers: time = frame / frame_rate, each divided once (as the frame grid is)
        times = columns.numeric.pop("frame") / float(frame_rate)
        time_column = columns.header.cells[columns.roles["frame"]]
    translation = _vectors(columns, TRANSLATION_COLUMNS)
    scale = _vectors(columns, SCALE_COLUMNS)
    lines = columns.lines

    if columns.nodes is None:
        codes = np.zeros(times.size, dtype=np.int64)
        targets = [_stem(path)]
    else:
        codes = columns.nodes
        targets = columns.node_names
    order = np.argsort(codes, kind="stable")
    sorted_codes = codes[order]
    sorted_times = times[order]
    same_node = sorted_codes[1:] == sorted_codes[:-1]
    not_increasing = np.flatnonzero(same_node & (np.diff(sorted_times) <= 0))
    if not_increasing.size:
        row = order[not_increasing[0] + 1]
        previous = order[not_increasing[0]]
        node = f" of node {_quote(targets[codes[row]])}" if columns.nodes is not None else ""
        raise InputError(
            f"column {_quote(time_column)} is not increasing ({float(times[row])!r} after "
            f"{float(times[previous])!r} on line "
            f"{lines[previous]}); "
            f"expected strictly increasing key times{node}",
            f"{name}:{lines[row]}",
        )
    bounds = np.flatnonzero(~same_node) + 1
    channels = [(kind, values, None if values is None or not np.isnan(values[:, 0]).any() else ~np.isnan(values[:, 0]))
                for kind, values in (("rotation", quats), ("translation", translation), ("scale", scale))]
    tracks = []
    for code, node_rows in enumerate(np.split(order, bounds)):
        target = targets[code]
        for kind, values, present in channels:
            if values is None:
                continue
            rows = node_rows if present is None else node_rows[present[node_rows]]  # rows with a key for kind
            if not rows.size:
                continue
            meta = {"lines": (int(lines[rows[0]]), int(lines[rows[-1]])), "rows": lines[rows]}
            if kind == "rotation":
                meta["norms"] = norms[rows]
            tracks.append(Track(target, kind, times[rows], values[rows], "LINEAR", where=name, meta=meta))
    layout = CsvLayout(
        header=tuple(columns.header.cells),
        node=columns.nodes is not None,
        translation=translation is not None,
        scale=scale is not None,
    )
    logger.info("%s: %d keys, %d node(s)", name, times.size, len(targets))
    return Asset(clips=[Clip(_stem(path), tracks)], path=path, format="csv", source=layout)


# ------------------------------------------------------------------ tables
