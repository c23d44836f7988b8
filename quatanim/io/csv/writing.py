"""Writing CSV: numbers in shortest round-trip form, rows streamed in chunks, atomically."""

from __future__ import annotations

import csv
from typing import Iterator, Sequence

import numpy as np

from ...track import Asset
from ..atomic import open_output
from .parse import CHUNK_ROWS, MATRIX4_COLUMNS, QUAT_COLUMNS, SCALE_COLUMNS, TRANSLATION_COLUMNS
from .keyframes import CsvLayout
from .tables import Table


def _format_rows(columns: list[tuple[str, object]], count: int) -> Iterator[list]:
    """Rows of Python objects (str and float) in chunks, for :class:`csv.writer`."""
    for start in range(0, count, CHUNK_ROWS):
        stop = min(start + CHUNK_ROWS, count)
        parts = []
        for _, values in columns:
            if isinstance(values, np.ndarray):
                parts.append((values[start:stop] + 0.0).tolist())  # + 0.0: -0.0 is written as 0.0
            else:
                parts.append(values[start:stop])
        yield from zip(*parts)


def write_rows(path: str, header: Sequence[str], columns: list[tuple[str, object]], count: int,
               *, inputs: Sequence[str] = (), overwrite: bool = False) -> None:
    """Write CSV columns (float arrays or lists of text, each ``count`` long) atomically.

    Floats are written with :func:`repr`, the shortest text that reads back
    as the same float64. ``path`` ``-`` is standard output.
    """
    with open_output(path, "w", inputs=inputs, overwrite=overwrite) as stream:
        writer = csv.writer(stream, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(_format_rows(columns, count))


def write_table(path: str, table: Table, columns: Sequence[tuple[str, np.ndarray]],
                *, inputs: Sequence[str] = (), overwrite: bool = False) -> None:
    """Write a converted table: the passed-through columns first, then ``columns`` (name, (n,) floats)."""
    columns = list(table.passthrough) + [(name, np.asarray(values, dtype=np.float64)) for name, values in columns]
    write_rows(path, [name for name, _ in columns], columns, len(table), inputs=inputs, overwrite=overwrite)


def write(asset: Asset, path: str, fmt: str = "csv", matrices: bool = False, overwrite: bool = False,
          inputs: Sequence[str] = (), **ignored) -> None:
    """Write an asset's clips as CSV rows.

    The clips written are the resampled ones (``clip.meta["resampled"]``), or
    every clip when none was resampled (keys are written as they are).
    Columns: ``animation`` when more than one clip is written, ``node`` when
    the input CSV had one (always for glTF / BVH input), ``time``, then
    ``w, x, y, z`` and ``tx, ty, tz`` / ``sx, sy, sz`` where the input had
    them — or, with ``matrices=True``, ``m00 … m33`` (``T·R·S`` per row).
    Rows are in time order; rows at the same time are in node order (first
    appearance). A node without one of the channels written has empty cells
    there (``--matrices`` uses the node's rest value for a missing channel:
    a glTF node's own translation / rotation / scale, a BVH joint's offset,
    identity for CSV input).
    """
    from ..arrays import clip_rows, written_clips

    clips = written_clips(asset)
    layout = asset.source if isinstance(asset.source, CsvLayout) else None
    blocks = [clip_rows(clip, asset) for clip in clips]
    with_node = layout.node if layout is not None else True
    if matrices:
        groups = [("m", MATRIX4_COLUMNS)]
    else:
        groups = [("rotation", QUAT_COLUMNS)]
        for path_name, names, flag in (("translation", TRANSLATION_COLUMNS, "translation"),
                                       ("scale", SCALE_COLUMNS, "scale")):
            wanted = getattr(layout, flag) if layout is not None else any(block.has(path_name) for block in blocks)
            if wanted:
                groups.append((path_name, names))
    header = (["animation"] if len(clips) > 1 else []) + (["node"] if with_node else []) + ["time"]
    header += [column for _, names in groups for column in names]

    columns: list[tuple[str, object]] = []
    if len(clips) > 1:
        columns.append(("animation", [clip.name for clip, block in zip(clips, blocks) for _ in range(block.count)]))
    if with_node:
        columns.append(("node", [name for block in blocks for name in block.node_column()]))
    columns.append(("time", np.concatenate([block.times for block in blocks])))
    for path_name, names in groups:
        if path_name == "m":
            values = np.concatenate([block.matrices().reshape(-1, 16) for block in blocks])
        else:
            values = np.concatenate([block.channel(path_name) for block in blocks])
        for k, name in enumerate(names):
            column = values[:, k]
            if np.isnan(column).any():
                text = np.array([repr(v) for v in column.tolist()], dtype=object)
                text[np.isnan(column)] = ""
                columns.append((name, text.tolist()))
            else:
                columns.append((name, column))
    count = sum(block.count for block in blocks)
    write_rows(path, header, columns, count, inputs=inputs, overwrite=overwrite)
