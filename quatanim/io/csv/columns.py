"""What the header's columns mean: quaternion, Euler and matrix column plans, and the checked arrays they give."""

from __future__ import annotations

import warnings
from typing import Sequence

import numpy as np

from ...errors import IgnoredDataWarning, InputError, RenormalizedWarning
from ...quat import ZERO_NORM
from .parse import (
    EULER_NAMES, MATRIX3_COLUMNS, MATRIX4_COLUMNS, QUAT_COLUMNS, RENORMALIZE_TOLERANCE, SCALE_COLUMNS,
    TRANSLATION_COLUMNS, _Columns, _Header, _MATRIX_NAME, _Spec, _listing, _quote,
)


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
        if keys and spec.node is not None:  # several nodes: empty cells say a node lacks a channel
            spec.optional = tuple(names for names in (QUAT_COLUMNS, TRANSLATION_COLUMNS, SCALE_COLUMNS)
                                  if names[0] in spec.numeric)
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
        worst = int(np.nanargmax(deviation))  # NaN: a row without a rotation key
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
