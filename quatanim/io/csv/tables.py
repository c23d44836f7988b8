"""CSV tables for ``quatanim convert``: :class:`Table`, the readers of quaternion, Euler and matrix tables, and :func:`apply`."""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from ...errors import InputError
from .parse import (
    MATRIX3_COLUMNS, MATRIX4_COLUMNS, SCALE_COLUMNS, TRANSLATION_COLUMNS, _Columns, _scan, display_name,
)
from .columns import _euler_plan, _matrix_plan, _quat_plan, _unit_quats, _vectors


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
    passthrough = []
    by_position = {position: role for role, position in columns.roles.items()}
    for position in sorted(by_position):
        role = by_position[position]
        if role in ("time", "frame") and role in columns.text:
            passthrough.append((role, columns.text[role]))
        elif role == "node" and columns.nodes is not None:
            names = np.array(columns.node_names, dtype=object)
            passthrough.append(("node", names[columns.nodes].tolist()))
    return Table(columns.name, columns.lines, passthrough, values, nodes=columns.nodes,
                 node_names=columns.node_names, **extra)


def refuse_keyframe_file(path: str, expected: str) -> None:
    """Raise :class:`InputError` when ``path``'s suffix names a keyframe format other than CSV (BVH, glTF).

    Tables are CSV only; ``expected`` says what table was wanted, e.g.
    ``"a CSV table of Euler angles"``.
    """
    from .. import input_format

    if path == "-" or os.path.splitext(path)[1].lower() == ".csv":
        return
    try:
        fmt = input_format(path)
    except InputError:  # an unknown suffix: read as CSV
        return
    kind = {"bvh": "BVH", "gltf": "glTF", "glb": "GLB", "usd": "USD"}.get(fmt, fmt)
    raise InputError(f"a {kind} file (by its suffix) holds keyframes, not a table; expected {expected} in a "
                     f".csv file or '-' ({kind} rotations are read by quat-to-euler, quat-to-matrix and resample)",
                     display_name(path))


def read_quats(path: str, transform: bool = False, columns: Mapping[str, str] | None = None) -> Table:
    """Read a quaternion table (``w, x, y, z``; ``time``, ``frame``, ``node`` passed through).

    Columns are found by name as :mod:`quatanim.io.csv.names` says (``qw``,
    ``Quat.X``, ``q0`` … ``q3``, any order); ``columns`` names them explicitly
    (``{"w": "QW", ...}``, ``--columns``). Passed-through columns are written
    under the names ``time``, ``frame`` and ``node``.

    With ``transform=True`` the optional ``tx, ty, tz`` and ``sx, sy, sz``
    columns are read too (``quat-to-matrix``); otherwise they are ignored
    with a warning. Keys are normalised (see :data:`RENORMALIZE_TOLERANCE`).
    For BVH and glTF rotations use :func:`quatanim.io.table.read_rotations`.
    """
    refuse_keyframe_file(path, "a CSV table of quaternions w, x, y, z")
    plan = _quat_plan(transform=transform, keys=False, columns=columns)
    columns = _scan(path, plan)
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
