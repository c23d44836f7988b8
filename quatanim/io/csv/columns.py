"""What the header's columns mean: quaternion, Euler and matrix column plans, and the checked arrays they give."""

from __future__ import annotations

import warnings
from typing import Mapping, Sequence

import numpy as np

from ...errors import IgnoredDataWarning, InputError, OptionError, RenormalizedWarning
from ...quat import ZERO_NORM
from .parse import (
    EULER_NAMES, MATRIX3_COLUMNS, MATRIX4_COLUMNS, QUAT_COLUMNS, RENORMALIZE_TOLERANCE, SCALE_COLUMNS,
    TRANSLATION_COLUMNS, _Columns, _Header, _MATRIX_NAME, _Spec, _listing, _quote,
)
from .names import listed_time_names, resolve


def _group(roles: dict[str, int], names: Sequence[str], header: _Header, what: str, required: bool) -> bool:
    """True when all of ``names`` are present; raise when only some are (or none and ``required``)."""
    present = [column for column in names if column in roles]
    if len(present) == len(names):
        return True
    if not present and not required:
        return False
    missing = next(column for column in names if column not in roles)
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


def _representations(header: _Header, roles: dict[str, int]) -> dict[str, list[str]]:
    """Rotation representations the header names: quaternion (by role), matrix, Euler (among the other columns)."""
    found = {}
    if "w" in roles:
        found["quaternion"] = [column for column in QUAT_COLUMNS if column in roles]
    assigned = set(roles.values())
    others = [key for position, key in enumerate(header.keys) if key and position not in assigned]
    matrix = [key for key in others if _MATRIX_NAME.fullmatch(key)]
    if matrix:
        found["matrix"] = matrix
    euler = [key for key in others if key in EULER_NAMES]
    if euler:
        found["Euler angle"] = euler
    return found


def _refuse_mix(header: _Header, found: dict[str, list[str]], expected: str) -> None:
    if len(found) > 1:
        raise InputError(f"the file mixes {_kinds(found)}; expected only {expected} columns", header.where)


def _kinds(found: dict[str, list[str]]) -> str:
    """``quaternion columns (w, x, y, z) and matrix columns (m00)``."""
    return " and ".join(f"{kind} columns ({_listing(columns)})" for kind, columns in found.items())


#: Roles a convert table passes through unchanged (as text), in their input column order.
PASSTHROUGH_ROLES = ("time", "frame", "node")


def _passthrough(roles: dict[str, int], spec: _Spec) -> set[int]:
    used = set()
    for role in ("time", "frame"):
        if role in roles:
            spec.text[role] = roles[role]
            used.add(roles[role])
    if "node" in roles:
        spec.node = roles["node"]
        spec.strip_nodes = False
        used.add(roles["node"])
    spec.roles = {role: position for role, position in roles.items() if role in PASSTHROUGH_ROLES}
    return used


def _hint(found: dict[str, list[str]]) -> str:
    if "matrix" in found:
        return " (for matrices run `quatanim convert matrix-to-quat` first)"
    if "Euler angle" in found:
        return " (for Euler angles run `quatanim convert euler-to-quat --order …` first)"
    return ""


def _quat_plan(transform: bool, keys: bool, columns: Mapping[str, str] | None = None,
               frame_rate: float | None = None):
    """Plan for files with ``w, x, y, z``: keyframes (``keys``) or convert tables.

    Columns are found by :func:`quatanim.io.csv.names.resolve` (``columns``: ``--columns``).
    Keyframes need a time column, or a ``frame`` column and ``frame_rate``.
    """

    def plan(header: _Header, first_row: list[str]) -> _Spec:
        header.index()  # the same name twice is an error
        roles = resolve(header, columns, quaternion=True)
        found = _representations(header, roles)
        if not all(column in roles for column in QUAT_COLUMNS):
            missing = next(column for column in QUAT_COLUMNS if column not in roles)
            raise InputError(
                f"missing column {missing!r}; expected quaternion columns w, x, y, z{_hint(found)} "
                f"(the header has: {header.listing()})",
                header.where,
            )
        _refuse_mix(header, found, "quaternion")
        spec = _Spec()
        if keys:
            used = {_key_times(header, roles, spec, frame_rate)}
            if "frame" in roles:  # beside a time column: a frame number, recognised and not needed
                used.add(roles["frame"])
            if "node" in roles:
                spec.node = roles["node"]
                used.add(roles["node"])
            spec.roles = dict(roles)
        else:
            used = _passthrough(roles, spec)
        for column in QUAT_COLUMNS:
            spec.numeric[column] = roles[column]
            used.add(roles[column])
        reads = "node, time, w, x, y, z" if keys else "time, node, w, x, y, z"
        if transform or keys:
            reads += ", tx, ty, tz, sx, sy, sz"
            for names, what in ((TRANSLATION_COLUMNS, "translation"), (SCALE_COLUMNS, "scale")):
                if _group(roles, names, header, what, required=False):
                    for column in names:
                        spec.numeric[column] = roles[column]
                        used.add(roles[column])
        if keys and spec.node is not None:  # several nodes: empty cells say a node lacks a channel
            spec.optional = tuple(names for names in (QUAT_COLUMNS, TRANSLATION_COLUMNS, SCALE_COLUMNS)
                                  if names[0] in spec.numeric)
        _warn_ignored(header, used, reads)
        return spec

    return plan


def _key_times(header: _Header, roles: dict[str, int], spec: _Spec, frame_rate: float | None) -> int:
    """Choose the key times of a keyframe file (``spec.numeric["time"]`` or ``["frame"]``); the column used."""
    if "time" in roles:
        if frame_rate is not None:
            warnings.warn(f"{header.where}: --frame-rate {frame_rate:g} is not used: the times are the column "
                          f"{_quote(header.cells[roles['time']])}; expected --frame-rate only for a file with a "
                          "'frame' column and no time column", IgnoredDataWarning, stacklevel=5)
        spec.numeric["time"] = roles["time"]
        return roles["time"]
    if "frame" in roles:
        if frame_rate is None:
            raise OptionError(
                f"the header has a frame column ({_quote(header.cells[roles['frame']])}) but no time column; "
                "expected --frame-rate F to give the times (time = frame / F), or a time column in seconds",
                header.where,
            )
        if not (np.isfinite(frame_rate) and frame_rate > 0):
            raise InputError(f"expected a frame rate that is finite and > 0, got {frame_rate!r}", header.where)
        spec.numeric["frame"] = roles["frame"]
        return roles["frame"]
    raise InputError(
        f"missing column 'time'; expected a time column with the key times in seconds ({listed_time_names()}), "
        f"or a 'frame' column with --frame-rate (the header has: {header.listing()})",
        header.where,
    )


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _euler_plan(header: _Header, first_row: list[str]) -> _Spec:
    header.index()
    roles = resolve(header, quaternion=False)
    found = _representations(header, roles)
    if all(column in roles for column in QUAT_COLUMNS) or "matrix" in found:
        kinds = {kind: columns for kind, columns in found.items() if kind != "Euler angle"}
        raise InputError(
            f"the file has {_kinds(kinds)}; expected three Euler angle columns (and optionally time, node)",
            header.where,
        )
    spec = _Spec()
    used = _passthrough(roles, spec)
    candidates = [p for p in range(len(header.cells)) if p not in used and header.keys[p]]
    numeric = [p for p in candidates if p < len(first_row) and _is_number(first_row[p].replace(",", "."))]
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
    roles = resolve(header, quaternion=False)
    found = _representations(header, {role: p for role, p in roles.items() if role in QUAT_COLUMNS + PASSTHROUGH_ROLES})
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
    used = _passthrough(roles, spec)
    for column in columns:
        spec.numeric[column] = index[column]
        used.add(index[column])
    _warn_ignored(header, used, "time, node and m00 … m22 or m00 … m33")
    return spec


# ------------------------------------------------------------------ value checks


def _unit_quats(columns: _Columns) -> tuple[np.ndarray, np.ndarray]:
    """Stack ``w, x, y, z`` to ``(n, 4)`` and :func:`unit_quats` them."""
    quats = np.stack([columns.numeric.pop(c) for c in QUAT_COLUMNS], axis=-1)
    return unit_quats(quats, columns.lines, columns.name)


def unit_quats(quats: np.ndarray, lines: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Refuse zero keys and normalise ``quats`` (n, 4), warning when some are off unit length.

    ``lines`` (n,) locate the keys in file ``name``. Returns the unit quaternions and ``|q|``
    of each key as read, shape ``(n,)``.
    """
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
            f"{name}:{lines[index]}",
        )
    deviation = np.abs(norms - 1.0)
    off = deviation > RENORMALIZE_TOLERANCE
    if off.any():
        worst = int(np.nanargmax(deviation))  # NaN: a row without a rotation key
        count = int(off.sum())
        warnings.warn(
            f"{name}:{lines[int(np.argmax(off))]}: {count} key{'s' if count > 1 else ''} with "
            f"|q| off 1 by more than {RENORMALIZE_TOLERANCE:g} (largest {deviation[worst]:.3g}, line "
            f"{lines[worst]}) renormalised; expected unit quaternions",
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
