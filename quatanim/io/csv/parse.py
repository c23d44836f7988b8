"""Reading CSV text: the header, strict quoting, chunks of rows parsed to float64 columns, located errors."""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import os
import re
import sys
from dataclasses import dataclass, field
from typing import Callable, Iterator, Sequence

import numpy as np

from ..._log import get_logger
from ...errors import InputError
from ..inputs import open_input


logger = get_logger(__package__)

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
    #: Groups of ``numeric`` keys (e.g. ``tx, ty, tz``) whose cells may all be empty on a
    #: row (the row has no key for that channel; read as NaN); partly empty is an error.
    optional: tuple[tuple[str, ...], ...] = ()
    #: Role -> column position, as :func:`quatanim.io.csv.names.resolve` found them.
    roles: dict[str, int] = field(default_factory=dict)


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
    return InputError(f"not valid CSV ({text}); expected separated cells", f"{name}:{line}")


#: What a header that is one single column was probably separated with.
_OTHER_SEPARATORS = {"|": "'|'"}
#: Separators a header may use, and how messages name them. A file separated with ``;`` or tabs
#: may write its numbers with a decimal comma (:class:`_Locale`).
SEPARATORS = {",": "','", ";": "';'", "\t": "tabs"}
#: How messages say a file is separated.
SEPARATED = {",": "comma-separated", ";": "';'-separated", "\t": "tab-separated"}
#: Quoted text of a header line (its separators do not count).
_QUOTED = re.compile(r'"[^"]*"?')
#: The first cell of an OptiTrack Motive export (:mod:`quatanim.io.motive`).
MOTIVE_SIGNATURE = "Format Version"


def _separator(line: str, name: str, number: int) -> str:
    """The separator of a header ``line``: ``,`` unless it is ``;`` or tabs alone (outside quotes).

    A header with two of them (outside quotes) is an error at its line: the file mixes separators.
    """
    bare = _QUOTED.sub("", line)
    found = [separator for separator in SEPARATORS if separator in bare]
    if len(found) > 1:
        shown = " and ".join(SEPARATORS[separator] for separator in found)
        raise InputError(f"the header mixes separators ({shown}); expected one separator: commas, semicolons "
                         "or tabs", f"{name}:{number}")
    return found[0] if found else ","


def _header_lines(stream, name: str) -> tuple[list[str], str]:
    """Read up to the header (the first non-blank line); return the lines read and the file's separator."""
    lines = []
    number = 0
    for line in iter(stream.readline, ""):
        lines.append(line)
        number += 1
        if line.strip():
            return lines, _separator(line, name, number)
    return lines, ","


class _Locale:
    """The decimal mark of a file separated with ``;`` or tabs: ``.`` or ``,``, the first one written.

    A number written with the other mark later is an error at its line; cells are given to
    :func:`_numbers` with ``,`` replaced by ``.``.
    """

    def __init__(self, separator: str):
        self.separator = separator
        self.mark: str | None = None
        self.where: str | None = None

    def cells(self, cells: list[str], column: str, lines, name: str) -> list[str]:
        joined = "\x00".join(cells)
        marks = [mark for mark in (".", ",") if mark in joined]
        if not marks:
            return cells
        if self.mark is None:
            first = {mark: next(i for i, cell in enumerate(cells) if mark in cell) for mark in marks}
            self.mark = min(first, key=first.get)
            self.where = f"line {lines[first[self.mark]]}"
        other = "," if self.mark == "." else "."
        if other in joined:
            index = next(i for i, cell in enumerate(cells) if other in cell)
            raise InputError(
                f"column {_quote(column)} is {_quote(cells[index].strip())}, with {other!r} as decimal mark, but the "
                f"file uses {self.mark!r} ({self.where}); expected one decimal mark throughout a "
                f"{SEPARATED[self.separator]} file", f"{name}:{lines[index]}")
        if self.mark == ",":
            return [cell.replace(",", ".") for cell in cells]
        return cells


def _check_header(cells: list[str], name: str, line: int) -> None:
    """Refuse headers that show the file is not UTF-8 CSV (UTF-16, another separator, an open quote)."""
    where = f"{name}:{line}"
    if cells and cells[0].strip() == MOTIVE_SIGNATURE:
        raise InputError("the file is an OptiTrack Motive export (its first line is 'Format Version,…'); expected "
                         "a table with one header row (Motive exports are read as keyframes: resample, inspect, "
                         "convert quat-to-euler, --input-format motive)", where)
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
                    f"the header {_quote(cells[0])} is a single column; expected columns separated with commas, "
                    "semicolons or tabs "
                    f"such as time,w,x,y,z (the file seems to use {described})",
                    where,
                )


def _not_a_number(cell: str, column: str, where: str) -> InputError:
    shown = cell.strip()
    if not shown:
        return InputError(f"column {_quote(column)} is empty; expected a decimal number", where)
    _check_text(shown, f"column {_quote(column)}", where)
    return InputError(f"column {_quote(column)} is not a number ({_quote(shown)}); expected a decimal number", where)


def _numbers(cells: list[str], column: str, lines: list[int], name: str, empty_ok: bool = False) -> np.ndarray:
    """Parse one column of one chunk to float64, locating the first bad cell on failure.

    With ``empty_ok``, empty cells are read as NaN (a literal ``nan`` cell is still an error).
    """
    empty = None
    try:
        values = np.array(cells, dtype=np.float64)
    except ValueError:
        if empty_ok:
            empty = np.char.strip(np.array(cells, dtype=str)) == ""
        for index, (cell, line) in enumerate(zip(cells, lines)):
            if empty is not None and empty[index]:
                continue
            try:
                float(cell)
            except ValueError:
                raise _not_a_number(cell, column, f"{name}:{line}") from None
        values = np.full(len(cells), np.nan)
        keep = range(len(cells)) if empty is None else np.flatnonzero(~empty)
        values[keep] = [float(cells[index]) for index in keep]
    if values.ndim != 1:  # pragma: no cover - defensive
        raise InputError(f"column {_quote(column)} could not be read as numbers; expected one number per cell", name)
    finite = np.isfinite(values)
    if empty is not None:
        finite |= empty
    if not finite.all():
        index = int(np.argmin(finite))
        raise InputError(
            f"column {_quote(column)} is not finite ({_quote(cells[index].strip())}); expected a finite decimal number",
            f"{name}:{lines[index]}",
        )
    return values


def _check_groups(spec: _Spec, chunk: dict[str, np.ndarray], header: _Header, lines: np.ndarray, name: str) -> None:
    """Refuse rows where an optional group is partly empty, or every optional group is empty."""
    if not spec.optional:
        return
    empties = []
    for group in spec.optional:
        masks = np.stack([np.isnan(chunk[key]) for key in group])
        empty = masks.all(axis=0)
        partial = masks.any(axis=0) & ~empty
        if partial.any():
            row = int(np.argmax(partial))
            shown = [header.cells[spec.numeric[key]] for key in group]
            blank = next(c for c, m in zip(shown, masks[:, row]) if m)
            filled = next(c for c, m in zip(shown, masks[:, row]) if not m)
            raise InputError(f"column {_quote(blank)} is empty but {_quote(filled)} is not; "
                             f"expected all of {','.join(shown)} or none", f"{name}:{lines[row]}")
        empties.append(empty)
    none = np.logical_and.reduce(empties)
    if none.any():
        row = int(np.argmax(none))
        groups = " or all of ".join(",".join(header.cells[spec.numeric[key]] for key in group) for group in spec.optional)
        raise InputError(f"row has no values (all its value cells are empty); expected all of {groups}",
                         f"{name}:{lines[row]}")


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
    roles: dict[str, int] = field(default_factory=dict)

    def __len__(self) -> int:
        return self.lines.size


def _scan(path: str, plan: Callable[[_Header, list[str]], _Spec]) -> _Columns:
    """Stream the CSV at ``path`` and parse the columns ``plan`` chooses.

    ``plan(header, first_row)`` returns a :class:`_Spec` (it may raise for
    missing or mixed columns and warn about ignored ones).
    """
    name = display_name(path)
    with _open_text(path) as stream:
        head, separator = _header_lines(stream, name)
        reader = csv.reader(itertools.chain(head, stream), delimiter=separator, strict=True, skipinitialspace=True)
        locale = _Locale(separator) if separator != "," else None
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
                    f"row has {count} cell{'s' if count != 1 else ''} but the header has {width}"
                    f"{_other_separator(rows[index], separator)}; expected one cell per column",
                    f"{name}:{lines[index]}",
                )
            optional = {key for group in spec.optional for key in group}
            for key, column in spec.numeric.items():
                cells = [row[column] for row in rows]
                if locale is not None:
                    cells = locale.cells(cells, header.cells[column], lines, name)
                numeric[key].append(_numbers(cells, header.cells[column], lines, name, empty_ok=key in optional))
            _check_groups(spec, {key: parts[-1] for key, parts in numeric.items()}, header, lines, name)
            for key, column in spec.text.items():
                values = [row[column] for row in rows]
                _check_column_text(values, header.cells[column], lines, name)
                if locale is not None and key in ("time", "frame"):  # numbers passed through, written with '.'
                    values = locale.cells(values, header.cells[column], lines, name)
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
        roles=dict(spec.roles),
    )


def _other_separator(row: list[str], separator: str) -> str:
    """`` (the header is ';'-separated; this row seems to use ',')`` for a one-cell row, else nothing."""
    if len(row) != 1:
        return ""
    for other, shown in SEPARATORS.items():
        if other != separator and other in row[0]:
            return f" (the header is {SEPARATED[separator]}; this row seems to use {shown})"
    return ""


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
