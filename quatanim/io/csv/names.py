"""Which header column is which: column names as people and capture tools write them (issue 21).

Names are matched case-insensitively, and ``_``, ``.``, ``:``, ``-`` and spaces are ignored, so
``Quat.W``, ``quat_w``, ``QUAT W`` and ``quatw`` are one name. The roles and their names:

=========  ==============================================================================
time       ``time``, ``t``, ``seconds``, ``time (seconds)``, ``time_s``, ``timestamp``
frame      ``frame``: a frame number; without a time column the key time is
           ``frame / frame_rate`` (``--frame-rate``); beside one it is recognised and unused
node       ``node``
w x y z    ``w``, ``x``, ``y``, ``z``, bare or with a prefix ``q``, ``quat``, ``quaternion``,
           ``rot``, ``rotation``, ``orientation`` (``qw``, ``Rotation.W``, ``orientation:x``),
           in any column order; ``q0, q1, q2, q3`` are ``w, x, y, z`` (scalar first, as
           aerospace and IMU logs write them)
tx ty tz   ``tx``, ``px``, ``pos_x``, ``position.x``, ``translation.x`` (and ``y``, ``z``)
sx sy sz   ``sx``, ``scale.x`` (and ``y``, ``z``)
=========  ==============================================================================

Bare ``x, y, z`` belong to the quaternion when the header has a ``w`` (bare or prefixed);
without one they could be a translation or a quaternion missing its ``w``, and a reader that
wants a quaternion refuses such a header, listing the columns. Two columns that name one role
(``w`` and ``qw``, ``time`` and ``t``) are an error listing both: never a guess.

``columns`` (``--columns w=QW,x=QX,y=QY,z=QZ,time=T``) names the column of a role explicitly,
by its name in the header (as written, else case-insensitively); a role named so is not
matched by the rules above, and the columns it names are not matched for any other role.
"""

from __future__ import annotations

import re
from typing import Mapping

from ...choices import CSV_COLUMN_ROLES
from ...errors import InputError
from .parse import _Header, _quote

#: Prefixes of quaternion, translation and scale component names (the empty prefix: bare ``w``).
QUATERNION_PREFIXES = ("q", "quat", "quaternion", "rot", "rotation", "orientation")
TRANSLATION_PREFIXES = ("t", "p", "pos", "position", "translation")
SCALE_PREFIXES = ("s", "scale")
#: Names of the time column (compacted: lower case, without ``_ . : -`` and spaces).
TIME_NAMES = ("time", "t", "seconds", "time(seconds)", "times", "timestamp")

_IGNORED = re.compile(r"[\s_.:\-]+")


def compact(name: str) -> str:
    """``name`` lower case without ``_``, ``.``, ``:``, ``-`` and spaces: ``'Rotation.W'`` -> ``'rotationw'``."""
    return _IGNORED.sub("", name.strip().lower())


def _name_roles() -> dict[str, str]:
    roles = {name: "time" for name in TIME_NAMES}
    roles.update(frame="frame", node="node", w="w")
    for prefix in QUATERNION_PREFIXES:
        roles.update({prefix + axis: axis for axis in "wxyz"})
    roles.update({f"q{index}": axis for index, axis in enumerate("wxyz")})
    for prefix in TRANSLATION_PREFIXES:
        roles.update({prefix + axis: "t" + axis for axis in "xyz"})
    for prefix in SCALE_PREFIXES:
        roles.update({prefix + axis: "s" + axis for axis in "xyz"})
    return roles


#: Compacted header name -> role (bare ``x``, ``y``, ``z`` are not here: see :func:`resolve`).
NAME_ROLES = _name_roles()

_DESCRIBED = {"time": "the key time", "frame": "the frame number", "node": "the node", "w": "the quaternion's w",
              "x": "the quaternion's x", "y": "the quaternion's y", "z": "the quaternion's z"}


def _described(role: str) -> str:
    if role in _DESCRIBED:
        return _DESCRIBED[role]
    return f"{'translation' if role[0] == 't' else 'scale'} {role[1]}"


def _column(header: _Header, position: int) -> str:
    return f"{_quote(header.cells[position])} (column {position + 1})"


def _named(header: _Header, role: str, name: str) -> int:
    """The position of the column ``--columns role=name`` names."""
    wanted = name.strip()
    for matches in ([p for p, cell in enumerate(header.cells) if cell == wanted],
                    [p for p, cell in enumerate(header.cells) if cell.lower() == wanted.lower()]):
        if len(matches) == 1:
            return matches[0]
        if len(matches) > 1:
            raise InputError(f"--columns {role}={name} matches {len(matches)} columns "
                             f"({', '.join(_column(header, p) for p in matches)}); expected one column of that name",
                             header.where)
    raise InputError(f"--columns {role}={name}: the header has no column {_quote(wanted)} (the header has: "
                     f"{header.listing()}); expected a column name as written in the header", header.where)


def resolve(header: _Header, columns: Mapping[str, str] | None = None, quaternion: bool = True) -> dict[str, int]:
    """Role -> column position for ``header``, by the rules of this module.

    Parameters
    ----------
    header : _Header
    columns : mapping of str to str, optional
        Explicit ``role -> header name`` (``--columns``); roles as in
        :data:`quatanim.choices.CSV_COLUMN_ROLES`.
    quaternion : bool
        The reader wants a quaternion: bare ``x, y, z`` without a ``w`` are then an
        error (they could be a translation). Otherwise they are left unassigned
        (an Euler-angle table's columns, say).

    Raises
    ------
    InputError
        At the header's line: two columns for one role, ambiguous bare ``x, y, z``,
        or a ``columns`` entry naming no column (or an unknown role).
    """
    roles: dict[str, int] = {}
    taken: dict[int, str] = {}
    for role, name in (columns or {}).items():
        if role not in CSV_COLUMN_ROLES:
            raise InputError(f"--columns names an unknown role {role!r}; expected roles among "
                             f"{', '.join(CSV_COLUMN_ROLES)}", header.where)
        position = _named(header, role, name)
        if position in taken:
            raise InputError(f"--columns names {_column(header, position)} for both {taken[position]} and {role}; "
                             "expected one role per column", header.where)
        roles[role] = position
        taken[position] = role
    candidates: dict[str, list[int]] = {}
    bare: dict[str, list[int]] = {}
    for position, cell in enumerate(header.cells):
        if position in taken or not cell:
            continue
        key = compact(cell)
        if key in ("x", "y", "z"):
            bare.setdefault(key, []).append(position)
            continue
        role = NAME_ROLES.get(key)
        if role is not None and role not in roles:
            candidates.setdefault(role, []).append(position)
    if bare:
        if "w" in roles or "w" in candidates:
            for axis, positions in bare.items():
                if axis not in roles:
                    candidates[axis] = sorted(candidates.get(axis, []) + positions)
        elif quaternion:
            shown = ", ".join(_column(header, p) for positions in bare.values() for p in positions)
            raise InputError(
                f"ambiguous header: {shown} could be a translation or a quaternion without w; expected a w "
                f"column beside x, y, z for a quaternion, or --columns to say which (e.g. --columns "
                f"w=NAME,x=x,y=y,z=z or tx=x,ty=y,tz=z) (the header has: {header.listing()})",
                header.where,
            )
    for role, positions in candidates.items():
        if len(positions) > 1:
            shown = " and ".join(_column(header, p) for p in positions)
            raise InputError(f"ambiguous header: columns {shown} all name {_described(role)}; expected one column "
                             f"for {role} (choose it with --columns {role}=NAME)", header.where)
        roles[role] = positions[0]
    return roles


def listed_time_names() -> str:
    """The time names as a user writes them, for messages."""
    return "time, t, seconds, time (seconds), time_s, timestamp"


__all__ = ["NAME_ROLES", "QUATERNION_PREFIXES", "TRANSLATION_PREFIXES", "SCALE_PREFIXES", "TIME_NAMES", "compact",
           "resolve", "listed_time_names"]
