"""CSV keyframes and CSV tables: reading them strictly, writing them exactly.

Two kinds of CSV go through this module.

*Keyframe files* (``quatanim resample`` and every command that takes a
keyframe file) are read by :func:`read` into an :class:`~quatanim.track.Asset`
with one :class:`~quatanim.track.Clip` named after the file's stem::

    node,time,w,x,y,z,tx,ty,tz,sx,sy,sz
    hip,0.0,1.0,0.0,0.0,0.0,0.0,0.95,0.0,1.0,1.0,1.0
    ...

``time`` and ``w, x, y, z`` are required; ``node`` (several tracks in one
file), ``tx, ty, tz`` (translation) and ``sx, sy, sz`` (scale) are optional,
each group all or none. Rows of one node need not be contiguous: rows are
grouped by ``node`` in order of first appearance, and within a node the
``time`` cells must be strictly increasing in file order (quatanim never
re-sorts keys silently). Node names are trimmed and must not be empty. A file
without ``node`` holds one node, named after the file's stem (``stdin`` for
``-``). Quaternions are scalar first; every key is normalised, and keys whose
norm is off 1 by more than :data:`RENORMALIZE_TOLERANCE` are reported with a
:class:`~quatanim.errors.RenormalizedWarning`.

*Tables* (``quatanim convert``) are read by :func:`read_quats`,
:func:`read_euler` and :func:`read_matrices`; ``time`` and ``node`` are
optional there and passed through unchanged (as text). Quaternions are
``w, x, y, z``; matrices ``m00 … m22`` or ``m00 … m33`` (``m<row><column>``,
column vectors ``v' = M v``); Euler angles are the three remaining numeric
columns, in file order, the angles of the sequence's first, second and third
rotation.

Both kinds share the rules of the format:

- A header row names the columns; names are matched case-insensitively, in
  any order, with surrounding whitespace trimmed; quoted headers, a UTF-8
  byte-order mark and CRLF line ends are accepted; blank lines are skipped.
  Quoting is strict: spaces before an opening quote are skipped, but text
  after a closing quote, a quote never closed, UTF-16 text and a file
  separated with ``;`` or tabs are errors.
- Columns quatanim does not use are ignored with an
  :class:`~quatanim.errors.IgnoredDataWarning`. Missing or duplicate columns,
  a row with more or fewer cells than the header, non-numeric, NaN or
  infinite cells, zero quaternions, empty node names, an empty file, a header
  without rows and a file mixing two rotation representations (quaternion
  and Euler or matrix columns) raise :class:`~quatanim.errors.InputError`
  located as ``file:line`` (1-based line in the file, the header is line 1):
  ``walk.csv:17: column 'w' is not a number ('abc'); expected a decimal number``.
- Reading streams the rows and converts them to float64 arrays in chunks of
  :data:`CHUNK_ROWS`, so a large file is held as about 8 bytes per numeric
  cell (less than its text) plus one chunk of text.

Numbers are written in Python's shortest round-trip form (``repr``), so a
float64 written and read back is the same float64.
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import logging
import os
import re
import sys
import warnings
from dataclasses import dataclass, field
from . import open_input
from typing import Callable, Iterator, Sequence

import numpy as np

from ..errors import IgnoredDataWarning, InputError, RenormalizedWarning
from ..quat import ZERO_NORM
from ..track import Asset, Clip, Track
from .atomic import open_output

logger = logging.getLogger(__name__)

#: Rows parsed to arrays at a time; bounds the text held in memory while reading.
CHUNK_ROWS = 65536
#: ... and cells: a file with very many columns is read in chunks of fewer rows.
CHUNK_CELLS = 1 << 20

#: Names shown when a message lists columns (the rest are counted), and the
#: longest name or cell a message shows in full.
LISTED_COLUMNS = 12
SHOWN_LENGTH = 40

#: Keys whose norm ``|q|`` differs from 1 by more than this are renormalised with a
#: :class:`~quatanim.errors.RenormalizedWarning` (smaller deviations, e.g. from values
#: printed with 6 decimals, are normalised silently). Every key is normalised.
RENORMALIZE_TOLERANCE = 1e-5

QUAT_COLUMNS = ("w", "x", "y", "z")
TRANSLATION_COLUMNS = ("tx", "ty", "tz")
SCALE_COLUMNS = ("sx", "sy", "sz")
MATRIX3_COLUMNS = tuple(f"m{row}{column}" for row in range(3) for column in range(3))
MATRIX4_COLUMNS = tuple(f"m{row}{column}" for row in range(4) for column in range(4))

#: Header names taken as Euler-angle columns when they appear beside quaternion or
#: matrix columns (a file mixing representations is an error).
EULER_NAMES = frozenset(
    "angle1 angle2 angle3 yaw pitch roll heading attitude bank rx ry rz rotx roty rotz "
    "xrotation yrotation zrotation alpha beta gamma phi theta psi".split()
)

_MATRIX_NAME = re.compile(r"m\d\d")


def display_name(path: str) -> str:
    """The name of ``path`` in messages: the path as given, ``<stdin>`` for ``-``."""
    return "<stdin>" if path == "-" else str(path)


def _stem(path: str) -> str:
    if path == "-":
        return "stdin"
    return os.path.splitext(os.path.basename(path))[0] or "clip"


# --------------------------------------------------------------------------- reading


@contextlib.contextmanager
def _open_text(path: str) -> Iterator[io.TextIOBase]:
    """Open ``path`` (``-`` = stdin) read-only as text for :mod:`csv`.

    UTF-8 with an optional byte-order mark; undecodable bytes become lone
    surrogates (``errors="surrogateescape"``) so that they are reported with
    their line by the cell checks instead of failing somewhere in a buffer.
    """
    if path == "-":
        raw = sys.stdin.buffer
    else:
        raw = open_input(path, "CSV")
    stream = io.TextIOWrapper(raw, encoding="utf-8-sig", errors="surrogateescape", newline="")
    try:
        yield stream
    finally:
        if path == "-":
            stream.detach()
        else:
            stream.close()


def _check_text(text: str, what: str, where: str) -> None:
    """Raise if ``text`` holds bytes that were not valid UTF-8."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        shown = text.encode("utf-8", "surrogateescape")
        shown = shown if len(shown) <= SHOWN_LENGTH else shown[:SHOWN_LENGTH - 3] + b"..."
        raise InputError(f"{what} is not valid UTF-8 text ({shown!r}); expected UTF-8 text", where) from None


@dataclass
class _Spec:
    """Which columns to read and how: canonical name -> column index."""

    numeric: dict[str, int] = field(default_factory=dict)
    text: dict[str, int] = field(default_factory=dict)
    node: int | None = None
    strip_nodes: bool = True


@dataclass
class _Header:
    name: str
    line: int
    cells: list[str]  # trimmed, as written
    keys: list[str]  # trimmed, lower case

    def index(self) -> dict[str, int]:
        """Lower-case name -> column index; duplicates are an error."""
        seen: dict[str, int] = {}
        for position, key in enumerate(self.keys):
            if not key:
                continue
            if key in seen:
                raise InputError(
                    f"duplicate column {_quote(self.cells[position])} (columns {seen[key] + 1} and {position + 1}); "
                    "expected each column once",
                    self.where,
                )
            seen[key] = position
        return seen

    @property
    def where(self) -> str:
        return f"{self.name}:{self.line}"

    def listing(self) -> str:
        return _listing([_display(cell) if cell else "(unnamed)" for cell in self.cells])


def _display(text: str) -> str:
    """``text`` for a message: control characters escaped, at most :data:`SHOWN_LENGTH` characters."""
    shown = text if text.isprintable() else repr(text)[1:-1]
    return shown if len(shown) <= SHOWN_LENGTH else shown[:SHOWN_LENGTH - 1] + "…"


def _quote(text: str) -> str:
    """``'text'`` for a message (see :func:`_display`)."""
    return repr(text if len(text) <= SHOWN_LENGTH else text[:SHOWN_LENGTH - 1] + "…")


def _listing(names: Sequence[str]) -> str:
    """``a, b, c`` — at most :data:`LISTED_COLUMNS` names, then how many in all."""
    shown = list(names[:LISTED_COLUMNS])
    more = f", … ({len(names)} in all)" if len(names) > LISTED_COLUMNS else ""
    return ", ".join(shown) + more


def _chunks(reader, name: str, size: int) -> Iterator[tuple[np.ndarray, list[list[str]]]]:
    """``(lines, rows)`` for up to ``size`` non-blank rows at a time.

    ``lines`` holds the 1-based line on which each row starts. Rows are
    fetched with :func:`itertools.islice` (no Python step per row); only a
    chunk with quoted line breaks needs its lines counted cell by cell.
    Syntax errors of :mod:`csv` (e.g. a cell over the field size limit)
    become :class:`~quatanim.errors.InputError` with their line.
    """
    while True:
        before = reader.line_num
        rows: list[list[str]] = []
        try:
            rows.extend(itertools.islice(reader, size))  # keeps the rows read before an error
        except csv.Error as error:
            raise _syntax_error(error, name, before + 1 + int(_spans(rows).sum()), reader.line_num) from None
        if not rows:
            return
        if reader.line_num - before == len(rows):
            lines = np.arange(before + 1, before + 1 + len(rows), dtype=np.int64)
        else:  # some cells hold quoted line breaks
            spans = _spans(rows)
            lines = before + 1 + np.concatenate([[0], np.cumsum(spans[:-1])])
        lengths = np.fromiter(map(len, rows), np.int64, len(rows))
        blank = lengths == 0
        for index in np.flatnonzero(lengths == 1):
            blank[index] = not rows[index][0].strip()
        if blank.any():
            keep = np.flatnonzero(~blank)
            rows = [rows[index] for index in keep]
            lines = lines[keep]
        if rows:
            yield lines, rows


def _spans(rows: list[list[str]]) -> np.ndarray:
    """Lines each row takes in the file (more than 1 when quoted cells hold line breaks)."""
    return np.fromiter((1 + sum(cell.count("\n") for cell in row) for row in rows), np.int64, len(rows))


def _syntax_error(error: csv.Error, name: str, row_line: int, line: int) -> InputError:
    """A :mod:`csv` syntax error as an :class:`InputError` naming its line."""
    text = str(error)
    if "unexpected end of data" in text:
        return InputError("a quoted cell is never closed (the '\"' runs to the end of the file); "
                          "expected a closing '\"'", f"{name}:{row_line}")
    if "expected after" in text:
        return InputError("text after the closing '\"' of a quoted cell; expected a comma or the end of the line "
                          "after a closing '\"'", f"{name}:{line}")
    return InputError(f"not valid CSV ({text}); expected comma-separated cells", f"{name}:{line}")


#: What a header that is one single column was probably separated with.
_OTHER_SEPARATORS = {";": "';'", "\t": "tabs", "|": "'|'"}


def _check_header(cells: list[str], name: str, line: int) -> None:
    """Refuse headers that show the file is not UTF-8 CSV (UTF-16, another separator, an open quote)."""
    where = f"{name}:{line}"
    if cells and cells[0][:2] in ("\udcff\udcfe", "\udcfe\udcff"):
        raise InputError("the file is UTF-16 text (it starts with a UTF-16 byte-order mark); "
                         "expected UTF-8 text (save the CSV as UTF-8)", where)
    for cell in cells:
        _check_text(cell, "the header", where)
        if "\n" in cell or "\r" in cell:
            raise InputError(
                f"the header cell {_quote(cell)} spans several lines (an unclosed '\"'?); "
                "expected a header row on one line",
                where,
            )
    if len(cells) == 1:
        for separator, described in _OTHER_SEPARATORS.items():
            if separator in cells[0]:
                raise InputError(
                    f"the header {_quote(cells[0])} is a single column; expected comma-separated columns "
                    f"such as time,w,x,y,z (the file seems to use {described})",
                    where,
                )


def _not_a_number(cell: str, column: str, where: str) -> InputError:
    shown = cell.strip()
    if not shown:
        return InputError(f"column {_quote(column)} is empty; expected a decimal number", where)
    _check_text(shown, f"column {_quote(column)}", where)
    return InputError(f"column {_quote(column)} is not a number ({_quote(shown)}); expected a decimal number", where)


def _numbers(cells: list[str], column: str, lines: list[int], name: str) -> np.ndarray:
    """Parse one column of one chunk to float64, locating the first bad cell on failure."""
    try:
        values = np.array(cells, dtype=np.float64)
    except ValueError:
        for cell, line in zip(cells, lines):
            try:
                float(cell)
            except ValueError:
                raise _not_a_number(cell, column, f"{name}:{line}") from None
        values = np.array([float(cell) for cell in cells], dtype=np.float64)
    if values.ndim != 1:  # pragma: no cover - defensive
        raise InputError(f"column {_quote(column)} could not be read as numbers; expected one number per cell", name)
    finite = np.isfinite(values)
    if not finite.all():
        index = int(np.argmin(finite))
        raise InputError(
            f"column {_quote(column)} is not finite ({_quote(cells[index].strip())}); expected a finite decimal number",
            f"{name}:{lines[index]}",
        )
    return values


@dataclass
class _Columns:
    """What :func:`_scan` read: numeric columns, text columns and node codes."""

    name: str
    header: _Header
    lines: np.ndarray
    numeric: dict[str, np.ndarray]
    text: dict[str, list[str]]
    nodes: np.ndarray | None
    node_names: list[str]

    def __len__(self) -> int:
        return self.lines.size


def _scan(path: str, plan: Callable[[_Header, list[str]], _Spec]) -> _Columns:
    """Stream the CSV at ``path`` and parse the columns ``plan`` chooses.

    ``plan(header, first_row)`` returns a :class:`_Spec` (it may raise for
    missing or mixed columns and warn about ignored ones).
    """
    name = display_name(path)
    with _open_text(path) as stream:
        reader = csv.reader(stream, strict=True, skipinitialspace=True)
        first = next(_chunks(reader, name, 1), None)
        if first is None:
            raise InputError("empty file; expected a header row such as 'time,w,x,y,z' and rows of values", f"{name}:1")
        header_line, cells = int(first[0][0]), [cell.strip() for cell in first[1][0]]
        _check_header(cells, name, header_line)
        header = _Header(name, header_line, cells, [cell.lower() for cell in cells])
        width = len(cells)

        chunks = _chunks(reader, name, max(1, min(CHUNK_ROWS, CHUNK_CELLS // width)))
        chunk = next(chunks, None)
        if chunk is None:
            raise InputError(
                f"the header ({header.listing()}) has no rows below it; expected at least one row of values",
                header.where,
            )
        spec = plan(header, chunk[1][0])

        numeric: dict[str, list[np.ndarray]] = {key: [] for key in spec.numeric}
        text: dict[str, list[str]] = {key: [] for key in spec.text}
        codes: list[np.ndarray] = []
        node_index: dict[str, int] = {}
        all_lines: list[np.ndarray] = []

        while chunk is not None:
            lines, rows = chunk
            lengths = np.fromiter(map(len, rows), np.int64, len(rows))
            wrong = np.flatnonzero(lengths != width)
            if wrong.size:
                index = int(wrong[0])
                count = int(lengths[index])
                raise InputError(
                    f"row has {count} cell{'s' if count != 1 else ''} but the header has {width}; "
                    "expected one cell per column",
                    f"{name}:{lines[index]}",
                )
            for key, column in spec.numeric.items():
                numeric[key].append(_numbers([row[column] for row in rows], header.cells[column], lines, name))
            for key, column in spec.text.items():
                values = [row[column] for row in rows]
                _check_column_text(values, header.cells[column], lines, name)
                text[key].extend(values)
            if spec.node is not None:
                codes.append(_node_codes([row[spec.node] for row in rows], spec.strip_nodes, node_index,
                                         header.cells[spec.node], lines, name))
            all_lines.append(lines)
            chunk = next(chunks, None)

    def join(parts):
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    return _Columns(
        name=name,
        header=header,
        lines=join(all_lines),
        numeric={key: join(parts) for key, parts in numeric.items()},
        text=text,
        nodes=join(codes) if spec.node is not None else None,
        node_names=list(node_index),
    )


def _check_column_text(values: list[str], column: str, lines: np.ndarray, name: str) -> None:
    try:
        "".join(values).encode("utf-8")
    except UnicodeEncodeError:
        for value, line in zip(values, lines):
            _check_text(value, f"column {_quote(column)}", f"{name}:{line}")


def _node_codes(cells: list[str], strip: bool, index: dict[str, int], column: str,
                lines: np.ndarray, name: str) -> np.ndarray:
    """Node of each row as an index into ``index`` (name -> code, in order of first appearance; updated)."""
    names = np.array(cells, dtype=str) if cells else np.zeros(0, dtype=str)
    if strip:
        names = np.char.strip(names)
    unique, first, inverse = np.unique(names, return_index=True, return_inverse=True)
    codes = np.empty(unique.size, dtype=np.int64)
    for position in np.argsort(first, kind="stable"):  # one step per distinct name, not per row
        node = str(unique[position])
        code = index.get(node)
        if code is None:
            where = f"{name}:{lines[first[position]]}"
            if not node.strip():
                raise InputError(f"column {_quote(column)} is empty; expected a node name", where)
            _check_text(node, f"column {_quote(column)}", where)
            code = index[node] = len(index)
        codes[position] = code
    return codes[inverse.ravel()]


# ---------------------------------------------------------------- column layouts


def _group(index: dict[str, int], names: Sequence[str], header: _Header, what: str, required: bool) -> bool:
    """True when all of ``names`` are present; raise when only some are (or none and ``required``)."""
    present = [column for column in names if column in index]
    if len(present) == len(names):
        return True
    if not present and not required:
        return False
    missing = next(column for column in names if column not in index)
    raise InputError(
        f"missing column {missing!r}; expected {what} columns {', '.join(names)} together "
        f"(the header has: {header.listing()})",
        header.where,
    )


def _warn_ignored(header: _Header, used: set[int], reads: str) -> None:
    ignored = [position for position in range(len(header.cells)) if position not in used]
    if ignored:
        shown = _listing([_quote(header.cells[p]) if header.cells[p] else f"(unnamed column {p + 1})" for p in ignored])
        warnings.warn(
            f"{header.where}: ignoring column{'s' if len(ignored) > 1 else ''} {shown}; quatanim reads {reads}",
            IgnoredDataWarning,
            stacklevel=4,
        )


def _representations(index: dict[str, int]) -> dict[str, list[str]]:
    """Rotation representations the header names: quaternion, matrix, Euler."""
    found = {}
    quat = [column for column in QUAT_COLUMNS if column in index]
    if "w" in index:
        found["quaternion"] = quat
    matrix = [column for column in index if _MATRIX_NAME.fullmatch(column)]
    if matrix:
        found["matrix"] = matrix
    euler = [column for column in index if column in EULER_NAMES]
    if euler:
        found["Euler angle"] = euler
    return found


def _refuse_mix(header: _Header, found: dict[str, list[str]], expected: str) -> None:
    if len(found) > 1:
        raise InputError(f"the file mixes {_kinds(found)}; expected only {expected} columns", header.where)


def _kinds(found: dict[str, list[str]]) -> str:
    """``quaternion columns (w, x, y, z) and matrix columns (m00)``."""
    return " and ".join(f"{kind} columns ({_listing(columns)})" for kind, columns in found.items())


def _passthrough(index: dict[str, int], spec: _Spec) -> set[int]:
    used = set()
    if "time" in index:
        spec.text["time"] = index["time"]
        used.add(index["time"])
    if "node" in index:
        spec.node = index["node"]
        spec.strip_nodes = False
        used.add(index["node"])
    return used


def _hint(found: dict[str, list[str]]) -> str:
    if "matrix" in found:
        return " (for matrices run `quatanim convert matrix-to-quat` first)"
    if "Euler angle" in found:
        return " (for Euler angles run `quatanim convert euler-to-quat --order …` first)"
    return ""


def _quat_plan(transform: bool, keys: bool):
    """Plan for files with ``w, x, y, z``: keyframes (``keys``) or convert tables."""

    def plan(header: _Header, first_row: list[str]) -> _Spec:
        index = header.index()
        found = _representations(index)
        if not _group_present(index, QUAT_COLUMNS):
            missing = next(column for column in QUAT_COLUMNS if column not in index)
            raise InputError(
                f"missing column {missing!r}; expected quaternion columns w, x, y, z{_hint(found)} "
                f"(the header has: {header.listing()})",
                header.where,
            )
        _refuse_mix(header, found, "quaternion")
        spec = _Spec()
        if keys:
            if "time" not in index:
                raise InputError(
                    f"missing column 'time'; expected a 'time' column with the key times in seconds "
                    f"(the header has: {header.listing()})",
                    header.where,
                )
            spec.numeric["time"] = index["time"]
            used = {index["time"]}
            if "node" in index:
                spec.node = index["node"]
                used.add(index["node"])
        else:
            used = _passthrough(index, spec)
        for column in QUAT_COLUMNS:
            spec.numeric[column] = index[column]
            used.add(index[column])
        reads = "node, time, w, x, y, z" if keys else "time, node, w, x, y, z"
        if transform or keys:
            reads += ", tx, ty, tz, sx, sy, sz"
            for names, what in ((TRANSLATION_COLUMNS, "translation"), (SCALE_COLUMNS, "scale")):
                if _group(index, names, header, what, required=False):
                    for column in names:
                        spec.numeric[column] = index[column]
                        used.add(index[column])
        _warn_ignored(header, used, reads)
        return spec

    return plan


def _group_present(index: dict[str, int], names: Sequence[str]) -> bool:
    return all(column in index for column in names)


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _euler_plan(header: _Header, first_row: list[str]) -> _Spec:
    index = header.index()
    found = _representations(index)
    if _group_present(index, QUAT_COLUMNS) or "matrix" in found:
        kinds = {kind: columns for kind, columns in found.items() if kind != "Euler angle"}
        raise InputError(
            f"the file has {_kinds(kinds)}; expected three Euler angle columns (and optionally time, node)",
            header.where,
        )
    spec = _Spec()
    used = _passthrough(index, spec)
    candidates = [p for p in range(len(header.cells)) if p not in used and header.keys[p]]
    numeric = [p for p in candidates if p < len(first_row) and _is_number(first_row[p])]
    if len(numeric) != 3:
        listed = _listing([_quote(header.cells[p]) for p in numeric]) or "none"
        raise InputError(
            f"found {len(numeric)} numeric column{'s' if len(numeric) != 1 else ''} besides time and node ({listed}); "
            "expected exactly three Euler angle columns (first, second, third rotation of --order)",
            header.where,
        )
    for number, position in enumerate(numeric, start=1):
        spec.numeric[f"angle{number}"] = position
        used.add(position)
    _warn_ignored(header, used, "time, node and three angle columns")
    return spec


def _matrix_plan(header: _Header, first_row: list[str]) -> _Spec:
    index = header.index()
    found = _representations(index)
    matrix = found.get("matrix", [])
    if not matrix:
        raise InputError(
            f"missing matrix columns; expected m00 … m22 (9) or m00 … m33 (16), m<row><column> "
            f"(the header has: {header.listing()})",
            header.where,
        )
    _refuse_mix(header, found, "matrix")
    names = set(matrix)
    if names == set(MATRIX3_COLUMNS):
        columns = MATRIX3_COLUMNS
    elif names == set(MATRIX4_COLUMNS):
        columns = MATRIX4_COLUMNS
    else:
        wanted = MATRIX3_COLUMNS if names <= set(MATRIX3_COLUMNS) else MATRIX4_COLUMNS
        missing = [column for column in wanted if column not in names]
        extra = sorted(names - set(wanted))
        detail = f"missing {', '.join(missing)}" if missing else f"unexpected {', '.join(extra)}"
        raise InputError(
            f"found {len(names)} matrix columns ({detail}); expected m00 … m22 (9) or m00 … m33 (16)",
            header.where,
        )
    spec = _Spec()
    used = _passthrough(index, spec)
    for column in columns:
        spec.numeric[column] = index[column]
        used.add(index[column])
    _warn_ignored(header, used, "time, node and m00 … m22 or m00 … m33")
    return spec


# ------------------------------------------------------------------ value checks


def _unit_quats(columns: _Columns) -> tuple[np.ndarray, np.ndarray]:
    """Stack ``w, x, y, z`` to ``(n, 4)``, refuse zero keys, normalise (warning when off).

    Returns the unit quaternions and ``|q|`` of each key as read, shape ``(n,)``.
    """
    quats = np.stack([columns.numeric.pop(c) for c in QUAT_COLUMNS], axis=-1)
    norms = np.sqrt(np.einsum("...i,...i->...", quats, quats))
    overflow = np.flatnonzero(np.isinf(norms))  # |q|² beyond float64 though |q| is not (|q| > 1e154)
    if overflow.size:
        scale = np.abs(quats[overflow]).max(axis=-1)
        scaled = quats[overflow] / scale[:, None]
        norms[overflow] = scale * np.sqrt(np.einsum("...i,...i->...", scaled, scaled))
    zero = norms < ZERO_NORM
    if zero.any():
        index = int(np.argmax(zero))
        shown = ", ".join(repr(float(v)) for v in quats[index])
        raise InputError(
            f"zero quaternion (w, x, y, z) = ({shown}); expected a non-zero quaternion (a rotation)",
            f"{columns.name}:{columns.lines[index]}",
        )
    deviation = np.abs(norms - 1.0)
    off = deviation > RENORMALIZE_TOLERANCE
    if off.any():
        worst = int(np.argmax(deviation))
        count = int(off.sum())
        warnings.warn(
            f"{columns.name}:{columns.lines[int(np.argmax(off))]}: {count} key{'s' if count > 1 else ''} with "
            f"|q| off 1 by more than {RENORMALIZE_TOLERANCE:g} (largest {deviation[worst]:.3g}, line "
            f"{columns.lines[worst]}) renormalised; expected unit quaternions",
            RenormalizedWarning,
            stacklevel=3,
        )
    quats /= norms[:, None]
    return quats, norms


def _vectors(columns: _Columns, names: Sequence[str]) -> np.ndarray | None:
    if names[0] not in columns.numeric:
        return None
    return np.stack([columns.numeric.pop(c) for c in names], axis=-1)


# ------------------------------------------------------------------ keyframes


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


def read(path: str, **options) -> Asset:
    """Read a keyframe CSV into an :class:`~quatanim.track.Asset`.

    Parameters
    ----------
    path : str
        The file, or ``"-"`` for standard input.

    Returns
    -------
    Asset
        ``format="csv"``, one clip named after the file's stem, with per node a
        ``rotation`` track (``LINEAR``, i.e. slerp) and ``translation`` /
        ``scale`` tracks when the file has those columns; ``source`` is a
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

    Examples
    --------
    >>> asset = read("samples/walk_cycle.csv")          # doctest: +SKIP
    >>> asset.clips[0].tracks[0].values.shape            # doctest: +SKIP
    (9, 4)
    """
    columns = _scan(path, _quat_plan(transform=True, keys=True))
    name = columns.name
    quats, norms = _unit_quats(columns)
    times = columns.numeric["time"]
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
            f"column 'time' is not increasing ({float(times[row])!r} after {float(times[previous])!r} on line "
            f"{lines[previous]}); "
            f"expected strictly increasing key times{node}",
            f"{name}:{lines[row]}",
        )
    bounds = np.flatnonzero(~same_node) + 1
    tracks = []
    for code, rows in enumerate(np.split(order, bounds)):
        target = targets[code]
        meta = {"lines": (int(lines[rows[0]]), int(lines[rows[-1]])), "rows": lines[rows]}
        key_times = times[rows]
        tracks.append(Track(target, "rotation", key_times, quats[rows], "LINEAR", where=name,
                            meta={**meta, "norms": norms[rows]}))
        if translation is not None:
            tracks.append(Track(target, "translation", key_times, translation[rows], "LINEAR", where=name, meta=dict(meta)))
        if scale is not None:
            tracks.append(Track(target, "scale", key_times, scale[rows], "LINEAR", where=name, meta=dict(meta)))
    layout = CsvLayout(
        header=tuple(columns.header.cells),
        node=columns.nodes is not None,
        translation=translation is not None,
        scale=scale is not None,
    )
    logger.info("%s: %d keys, %d node(s)", name, times.size, len(targets))
    return Asset(clips=[Clip(_stem(path), tracks)], path=path, format="csv", source=layout)


# ------------------------------------------------------------------ tables


@dataclass(frozen=True, eq=False)
class Table:
    """Rows of a ``convert`` input: values plus the columns passed through.

    Attributes
    ----------
    name : str
        The file as named in messages.
    lines : ndarray, shape (n,), or None
        Line of each row in the file (1-based, header = 1); None for rows
        that have no line (glTF keys, see ``keys``).
    passthrough : list of (str, list of str or ndarray)
        Columns written before the converted ones: ``time`` and ``node``
        cells as written, in their input column order (or, for keyframe
        files, ``animation``, ``node`` and ``time`` values).
    values : ndarray
        ``(n, 4)`` unit quaternions, ``(n, 3)`` angles, ``(n, 3, 3)`` or ``(n, 4, 4)`` matrices.
    translation, scale : ndarray, shape (n, 3), or None
        ``tx, ty, tz`` / ``sx, sy, sz`` when present (quaternion tables).
    nodes : ndarray of int, shape (n,), or None
        Node of each row (index into ``node_names``) when there is a ``node``
        column (for keyframe files: the track of each row).
    node_names : list of str
    keys, places : ndarray of int, shape (n,), and list of str, or None
        Without ``lines``: the key index of each row within its track and
        each track's location (``places[nodes[row]]``, a glTF path such as
        ``animations[0].channels[2]``); rows are then located as
        ``file: animations[0].channels[2] key 4``.
    """

    name: str
    lines: np.ndarray | None
    passthrough: list[tuple[str, object]]
    values: np.ndarray
    translation: np.ndarray | None = None
    scale: np.ndarray | None = None
    nodes: np.ndarray | None = None
    node_names: list[str] = field(default_factory=list)
    keys: np.ndarray | None = None
    places: list[str] | None = None

    def __len__(self) -> int:
        return len(self.values)

    def location(self, row: int) -> str:
        """Where row ``row`` is, for a message: ``file:line`` or ``file: <track> key k``."""
        if self.lines is not None:
            return f"{self.name}:{int(self.lines[row])}"
        return f"{self.name}: {self._place(row)}"

    def _place(self, row: int) -> str:
        return f"{self.places[self.nodes[row]]} key {int(self.keys[row])}"

    def listing(self, rows: Sequence[int]) -> str:
        """``line 3, 4`` / ``lines 3, 4, … (12 in all)`` for ``rows``, or their track keys."""
        if self.lines is not None:
            return _lines_listing(self.lines[rows])
        return _first_rows(rows, self._place)


def _table(columns: _Columns, values: np.ndarray, **extra) -> Table:
    header = columns.header
    passthrough = []
    for position, key in enumerate(header.keys):
        if key == "time" and "time" in columns.text:
            passthrough.append(("time", columns.text["time"]))
        elif key == "node" and columns.nodes is not None:
            names = np.array(columns.node_names, dtype=object)
            passthrough.append(("node", names[columns.nodes].tolist()))
    return Table(columns.name, columns.lines, passthrough, values, nodes=columns.nodes,
                 node_names=columns.node_names, **extra)


def refuse_keyframe_file(path: str, expected: str) -> None:
    """Raise :class:`InputError` when ``path``'s suffix names a keyframe format other than CSV (BVH, glTF).

    Tables are CSV only; ``expected`` says what table was wanted, e.g.
    ``"a CSV table of Euler angles"``.
    """
    from . import input_format

    if path == "-" or os.path.splitext(path)[1].lower() == ".csv":
        return
    try:
        fmt = input_format(path)
    except InputError:  # an unknown suffix: read as CSV
        return
    kind = {"bvh": "BVH", "gltf": "glTF", "glb": "GLB"}.get(fmt, fmt)
    raise InputError(f"a {kind} file (by its suffix) holds keyframes, not a table; expected {expected} in a "
                     f".csv file or '-' ({kind} rotations are read by quat-to-euler, quat-to-matrix and resample)",
                     display_name(path))


def read_quats(path: str, transform: bool = False) -> Table:
    """Read a quaternion table (``w, x, y, z``; ``time``, ``node`` passed through).

    With ``transform=True`` the optional ``tx, ty, tz`` and ``sx, sy, sz``
    columns are read too (``quat-to-matrix``); otherwise they are ignored
    with a warning. Keys are normalised (see :data:`RENORMALIZE_TOLERANCE`).
    For BVH and glTF rotations use :func:`quatanim.io.table.read_rotations`.
    """
    refuse_keyframe_file(path, "a CSV table of quaternions w, x, y, z")
    columns = _scan(path, _quat_plan(transform=transform, keys=False))
    quats, _ = _unit_quats(columns)
    return _table(columns, quats, translation=_vectors(columns, TRANSLATION_COLUMNS),
                  scale=_vectors(columns, SCALE_COLUMNS))


def read_euler(path: str) -> Table:
    """Read an Euler-angle table: the three numeric columns besides ``time`` / ``node``, shape (n, 3)."""
    refuse_keyframe_file(path, "a CSV table of Euler angles (three angle columns; time and node optional)")
    columns = _scan(path, _euler_plan)
    angles = np.stack([columns.numeric[f"angle{k}"] for k in (1, 2, 3)], axis=-1)
    return _table(columns, angles)


def read_matrices(path: str) -> Table:
    """Read a matrix table, ``m<row><column>``: values ``(n, 3, 3)`` or ``(n, 4, 4)``.

    Only the layout is checked here; whether each matrix is a rotation (or a
    translation · rotation · scale) is :func:`quatanim.convert.from_matrix` /
    :func:`~quatanim.convert.from_transform`'s job, run through :func:`apply`
    so that its errors name the line.
    """
    refuse_keyframe_file(path, "a CSV table of matrices m00 … m22 or m00 … m33")
    columns = _scan(path, _matrix_plan)
    size = 4 if "m33" in columns.numeric else 3
    names = MATRIX4_COLUMNS if size == 4 else MATRIX3_COLUMNS
    matrices = np.stack([columns.numeric[c] for c in names], axis=-1).reshape(-1, size, size)
    return _table(columns, matrices)


def _node_groups(table: Table) -> list[np.ndarray]:
    if table.nodes is None:
        return [np.arange(len(table))]
    order = np.argsort(table.nodes, kind="stable")
    bounds = np.flatnonzero(np.diff(table.nodes[order])) + 1
    return np.split(order, bounds)


def apply(table: Table, function: Callable, *arrays, per_node: bool = False, **options):
    """Call ``function(*arrays, **options)`` on a table's rows, naming lines in its errors and warnings.

    ``arrays`` have one entry per row (axis 0). With ``per_node=True`` the
    function runs once per node (the rows of a node in file order), so that a
    sequence operation such as continuous Euler unwrapping follows each node.

    An :class:`~quatanim.errors.InputError` from ``function`` is re-raised as
    ``file:line: …`` for the row it names (its ``index`` attribute, as
    :mod:`quatanim.convert` sets it), or else for the first row that fails
    (found by bisection over prefixes); the message is the one the function
    gives for that row alone. Warnings are re-issued prefixed with the file,
    with the rows they name (``rows`` / ``index`` attributes) given as lines.
    """
    groups = [np.arange(len(table))] if not per_node else _node_groups(table)
    results = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for rows in groups:
            part = [np.asarray(array)[rows] for array in arrays] if len(groups) > 1 else list(arrays)
            caught_before = len(caught)
            results.append(_located(table, rows, function, part, options))
            for record in caught[caught_before:]:
                record.rows_map = rows
    reissued = []
    for record in caught:
        text = _relocate_warning(table, record)
        if (text, record.category) not in reissued:
            reissued.append((text, record.category))
    for text, category in reissued:
        warnings.warn(text, category, stacklevel=2)
    if len(groups) == 1:
        return results[0]
    first = results[0]
    if isinstance(first, tuple):
        return tuple(_assemble(len(table), groups, [result[k] for result in results]) for k in range(len(first)))
    return _assemble(len(table), groups, results)


#: Rows (lines, keys) a warning names before it counts the rest.
LISTED_ROWS = 5


def _first_rows(items: Sequence, text: Callable = str, unit: str = "") -> str:
    """``3, 4, 5, 6, 7, ... (12<unit> in all)``: the first :data:`LISTED_ROWS` items, then the count."""
    shown = ", ".join(text(item) for item in items[:LISTED_ROWS])
    return shown + (f", ... ({len(items)}{unit} in all)" if len(items) > LISTED_ROWS else "")


def _lines_listing(lines: Sequence[int]) -> str:
    return f"line{'s' if len(lines) != 1 else ''} {_first_rows(lines, lambda line: str(int(line)))}"


def _relocate_warning(table: Table, record) -> str:
    """The text of a caught warning with the file, and its row indices as file lines."""
    message = record.message
    text = str(message)
    rows_map = getattr(record, "rows_map", np.arange(len(table)))
    rows = getattr(message, "rows", None)
    index = getattr(message, "index", None)
    if rows is not None and len(rows):
        rows = [int(row) for row in np.asarray(rows).ravel()]
        old = f"({_first_rows(rows, unit=' rows')})"  # as quatanim.convert lists them
        rows = rows_map[rows]
        if old in text:
            text = text.replace(old, f"({table.listing(rows)})", 1)
            return f"{table.name}: {text}"
        return f"{table.location(rows[0])}: {text}"
    if isinstance(index, tuple) and len(index) >= 1:
        where = table.location(rows_map[index[0]])
        old = f" at row {index[0]}" if len(index) == 1 else f" at index {index}"
        if old in text:
            return f"{where}: {text.replace(old, '', 1)}"
        return f"{where}: {text}"
    return f"{table.name}: {text}"


def _assemble(count: int, groups, parts) -> np.ndarray:
    out = np.empty((count,) + parts[0].shape[1:], dtype=parts[0].dtype)
    for rows, part in zip(groups, parts):
        out[rows] = part
    return out


def _quiet_call(function: Callable, arrays: list, options: dict) -> InputError | None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            function(*arrays, **options)
        except InputError as failure:
            return failure
    return None


def _located(table: Table, rows: np.ndarray, function: Callable, arrays: list, options: dict):
    try:
        return function(*arrays, **options)
    except InputError as error:
        failure = error
    arrays = [np.asarray(array) for array in arrays]
    index = getattr(failure, "index", None)
    if isinstance(index, tuple) and len(index) >= 1 and 0 <= index[0] < len(rows):
        position = int(index[0])
    else:
        # Bisection: the smallest prefix that fails ends with the first failing row.
        low, high = 0, len(rows)
        if _quiet_call(function, arrays, options) is None:  # pragma: no cover - not reproducible
            raise InputError(failure.reason, table.name)
        while high - low > 1:
            middle = (low + high) // 2
            if _quiet_call(function, [array[:middle] for array in arrays], options) is not None:
                high = middle
            else:
                low = middle
        position = high - 1
    single = _quiet_call(function, [array[position] for array in arrays], options)
    reason = single.reason if single is not None else failure.reason
    raise InputError(reason, table.location(rows[position]))


# ------------------------------------------------------------------ writing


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
    from .arrays import clip_rows, written_clips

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
