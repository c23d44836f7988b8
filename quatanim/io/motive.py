"""OptiTrack Motive CSV exports, as input.

Motive (the software of OptiTrack optical capture systems) exports a take as CSV with a
header of several rows::

    Format Version,1.23,Take Name,walk,...,Export Frame Rate,120.000000,...,Rotation Type,Quaternion,Length Units,Meters,...

    ,Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Marker,...
    ,Name,Wand,Wand,Wand,Wand,Wand,Wand,Wand,Wand,Wand:Marker1,...
    ,ID,1,1,1,1,1,1,1,1,2,...
    ,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error,Position,...
    Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,X,...
    0,0.000000,0.01,0.70,0.02,0.71,0.10,1.20,0.30,0.0001,...

The first line holds ``key,value`` pairs (the metadata); then, after a blank line, rows
labelled in their first or second cell (``Type``, ``Name``, ``ID`` and, in some versions,
``Parent``), the row of components (``Rotation``, ``Position``, …) and the row of axes that
starts with ``Frame,Time (Seconds)``. A file is recognised by its first line
(:func:`quatanim.io.is_motive`), whatever its suffix says, or read as Motive with
``--input-format motive``.

What quatanim takes from it
---------------------------
- Each **rigid body** (``Type`` ``Rigid Body``) becomes one node named by its ``Name``, with a
  ``rotation`` track from its ``Rotation`` columns and a ``translation`` track from its
  ``Position`` columns (values in the file's ``Length Units``, not converted). Key times are
  the ``Time (Seconds)`` column: ``frame / Export Frame Rate`` exactly when every time cell is
  that to the 6 decimals Motive writes (``0.008333`` is frame 1 at 120 fps: the keys then sit
  on a 120 fps grid, as the BVH reader's frame-time rule does), else the times as written.
- ``Rotation Type`` ``Quaternion``: the columns are Motive's ``X, Y, Z, W`` (matched by the
  axis row, in any order) and become quatanim's ``(w, x, y, z)``. An Euler type (``XYZ``,
  ``XZY``, ``YXZ``, ``YZX``, ``ZXY``, ``ZYX``): the ``X``, ``Y``, ``Z`` columns are the angles
  about those axes in degrees, composed in the stated order as an **intrinsic** sequence
  (scipy's uppercase ``from_euler(order, [angle of order[0], …], degrees=True)``: the first
  axis's rotation is applied last to a vector, ``R = R_order[0] · R_order[1] · R_order[2]``).
  Keys converted from angles are made hemisphere-consistent along the frames.
- An **empty cell** is a missing key for that body and channel (Motive writes a body's cells
  empty in frames where it was occluded): the track has no key there, never a zero or an
  interpolated value, so a resampled track interpolates across the gap as its curve says
  (and holds its first or last key outside its keys, as glTF clamps). A group partly empty
  on one row (``X`` empty, ``W`` not) is an error at its line.
- **Markers**, rigid body markers, bone markers, skeleton bones and marker quality columns
  are skipped, with one :class:`~quatanim.errors.IgnoredDataWarning` counting the columns
  skipped; the rigid bodies' own ``Mean Marker Error`` columns (in every export) are skipped
  without one.
- The metadata is kept: ``Asset.source`` is a :class:`MotiveSource`, and the clip's
  ``meta["info"]`` holds ``length_units``, ``rotation_type``, the frame rates and the take
  name (``quatanim inspect`` prints it; the JSON frames writer keeps ``length_units``).
- An ``Export Frame Rate`` that disagrees with the time column (the times advance by more
  than 1% of a frame more or less than ``1 / rate`` per frame number) is reported with a
  warning; the times of the time column are used.

Errors (:class:`~quatanim.errors.InputError`) are located ``file:line`` as for CSV.
"""

from __future__ import annotations

import csv
import itertools
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import IgnoredDataWarning, InputError
from ..track import Asset, Clip, Track
from .csv.columns import unit_quats
from .csv.parse import _chunks, _check_text, _numbers, _open_text, _quote, _stem, display_name, logger

#: Header row labels Motive writes before the component and axis rows.
LABELS = ("Type", "Name", "ID", "Parent")
#: Header rows read before giving up on finding the axis row ``Frame,Time (Seconds),…``.
MAX_HEADER_ROWS = 16
#: ``Rotation Type`` values: quaternions, or an intrinsic Euler sequence in degrees.
EULER_TYPES = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
#: The export frame rate disagrees with the time column when the times per frame number are off
#: ``1 / rate`` by more than this fraction of a frame.
RATE_TOLERANCE = 0.01
#: Motive writes times to at most 6 decimals: a time within this of ``frame / rate`` is that.
TIME_ROUNDING = 0.5e-6
#: Columns skipped without a warning: the rigid bodies' own quality statistic, part of every export.
QUIET_SKIPPED = ("Mean Marker Error",)
#: Rows parsed at a time.
CHUNK_ROWS = 65536


@dataclass(frozen=True)
class MotiveSource:
    """What a Motive export says about itself, kept in ``Asset.source``.

    Attributes
    ----------
    metadata : dict of str to str
        The first line's ``key, value`` pairs as written (``Format Version``,
        ``Take Name``, ``Export Frame Rate``, ``Length Units``, …).
    bodies : list of str
        The rigid bodies read, in column order (each one node).
    rotation_type : str
        ``Quaternion`` or an Euler order (:data:`EULER_TYPES`).
    length_units : str or None
        ``Length Units`` as written (``Meters``, ``Millimeters``, …): the unit of the
        translation values, which are not converted.
    skipped : dict of str to int
        Columns skipped, by kind (``Marker``, ``Rigid Body Marker``, ``Mean Marker Error``, …).
    """

    metadata: dict[str, str]
    bodies: list[str]
    rotation_type: str = "Quaternion"
    length_units: str | None = None
    skipped: dict[str, int] = field(default_factory=dict)


@dataclass
class _Body:
    name: str
    ident: str
    rotation: dict[str, int] = field(default_factory=dict)  # axis -> column
    position: dict[str, int] = field(default_factory=dict)


def read(path: str, **options) -> Asset:
    """Read an OptiTrack Motive CSV export into an :class:`~quatanim.track.Asset`.

    Parameters
    ----------
    path : str
        The file, or ``"-"`` for standard input.

    Returns
    -------
    Asset
        ``format="motive"``, one clip named after the file's stem with, per rigid
        body, a ``rotation`` and a ``translation`` track (``LINEAR``) holding the
        frames where the body was tracked; ``source`` a :class:`MotiveSource`. Each
        track's ``meta`` holds ``rows`` (the file line of each key) and ``lines``;
        rotation tracks from quaternions also ``norms`` (``|q|`` as written).

    Raises
    ------
    InputError
        Located ``file:line``: not a Motive export, a header without the rows
        described in the module docstring, a rigid body without its ``X, Y, Z(, W)``
        columns, an unknown ``Rotation Type``, a number that is not one, times that
        do not increase, a partly empty group, or no rigid body with a tracked frame.

    Examples
    --------
    >>> asset = read("take.csv")                            # doctest: +SKIP
    >>> [track.target for track in asset.clips[0].tracks]   # doctest: +SKIP
    ['Wand', 'Wand', 'Head', 'Head']
    """
    name = display_name(path)
    with _open_text(path) as stream:
        reader = csv.reader(stream, strict=True)
        rows = _chunks(reader, name, 1)
        metadata, meta_line = _metadata(next(rows, None), name)
        header, axes_line = _header_rows(rows, name)
        rotation_type = _rotation_type(metadata, name, meta_line)
        bodies, skipped = _layout(header, name, axes_line, rotation_type)
        used = [0, 1] + sorted(column for body in bodies
                               for column in (*body.rotation.values(), *body.position.values()))
        values, lines = _values(_chunks(reader, name, CHUNK_ROWS), used, header, name)
    if lines.size == 0:
        raise InputError("the header has no rows below it; expected at least one frame", f"{name}:{axes_line}")
    _warn_skipped(skipped, name, axes_line)
    times = values[1]
    _check_times(times, lines, header["axes"][1] or "Time (Seconds)", name)
    _check_rate(metadata, values[0], times, lines, name, meta_line)
    times = _frame_times(metadata, values[0], times)

    tracks = []
    for body in bodies:
        tracks.extend(_body_tracks(body, values, times, lines, rotation_type, name))
    if not tracks:
        raise InputError(f"no rigid body has a tracked frame (every Rotation and Position cell is empty); expected "
                         f"at least one frame with a rigid body's values", f"{name}:{axes_line}")
    info = {"length_units": metadata.get("Length Units"), "rotation_type": rotation_type,
            "export_frame_rate": _rate(metadata.get("Export Frame Rate")),
            "capture_frame_rate": _rate(metadata.get("Capture Frame Rate")),
            "take_name": metadata.get("Take Name"), "format_version": metadata.get("Format Version")}
    info = {key: value for key, value in info.items() if value not in (None, "")}
    source = MotiveSource(metadata, [body.name for body in bodies], rotation_type, metadata.get("Length Units"),
                          skipped)
    logger.info("%s: Motive export, %d frames, %d rigid bodies", name, times.size, len(bodies))
    clip = Clip(_stem(path), tracks, meta={"info": info, "length_units": info.get("length_units")})
    return Asset(clips=[clip], path=path, format="motive", source=source)


# ----------------------------------------------------------------------------- header


def _metadata(first, name: str) -> tuple[dict[str, str], int]:
    if first is None:
        raise InputError("empty file; expected an OptiTrack Motive export starting with 'Format Version,…'",
                         f"{name}:1")
    line, cells = int(first[0][0]), [cell.strip() for cell in first[1][0]]
    where = f"{name}:{line}"
    for cell in cells:
        _check_text(cell, "the first line", where)
    if not cells or cells[0].lstrip("\ufeff") != "Format Version":
        shown = _quote(",".join(cells)[:40])
        raise InputError(f"the first line is {shown}; expected an OptiTrack Motive export, whose first line is "
                         "'Format Version,<version>,Take Name,…'", where)
    metadata = {}
    for key, value in itertools.zip_longest(cells[0::2], cells[1::2], fillvalue=""):
        if key:
            metadata[key.lstrip("\ufeff")] = value
    return metadata, line


def _header_rows(rows, name: str) -> tuple[dict[str, list[str]], int]:
    """The labelled rows (``Type``, ``Name``, …), the component row and the axis row, padded to one width."""
    labelled: dict[str, list[str]] = {}
    unlabelled: list[list[str]] = []
    for _ in range(MAX_HEADER_ROWS):
        chunk = next(rows, None)
        if chunk is None:
            break
        line, cells = int(chunk[0][0]), [cell.strip() for cell in chunk[1][0]]
        for cell in cells:
            _check_text(cell, "the header", f"{name}:{line}")
        if cells[0] == "Frame":
            width = len(cells)
            if width < 2 or not cells[1].lower().startswith("time"):
                raise InputError(f"the axis row starts {_quote(','.join(cells[:2]))}; expected "
                                 "'Frame,Time (Seconds),…'", f"{name}:{line}")
            if "Type" not in labelled or "Name" not in labelled or not unlabelled:
                missing = [label for label in ("Type", "Name") if label not in labelled]
                missing += [] if unlabelled else ["the component row (',,Rotation,…,Position,…')"]
                raise InputError(f"the header has no {' or '.join(missing)} row; expected the rows Type, Name, ID "
                                 "and the components (Rotation, Position) above 'Frame,Time (Seconds),…'",
                                 f"{name}:{line}")
            header = {label: _pad(row, width) for label, row in labelled.items()}
            header["components"] = _pad(unlabelled[-1], width)
            header["axes"] = cells
            return header, line
        label = cells[0] or (cells[1] if len(cells) > 1 else "")
        if label in LABELS:
            labelled[label] = cells
        elif not label:
            unlabelled.append(cells)
        # other labelled rows (a later version's) are not needed
    raise InputError("no axis row 'Frame,Time (Seconds),X,Y,Z,…' in the header; expected a Motive export with "
                     "its header information (Type, Name, ID, components and axes rows)", f"{name}:1")


def _pad(cells: list[str], width: int) -> list[str]:
    return (cells + [""] * width)[:width]


def _layout(header: dict[str, list[str]], name: str, line: int,
            rotation_type: str) -> tuple[list[_Body], dict[str, int]]:
    """The rigid bodies and their columns, and the other columns counted by kind."""
    types, names, components, axes = header["Type"], header["Name"], header["components"], header["axes"]
    ids = header.get("ID", [""] * len(axes))
    bodies: dict[tuple[str, str], _Body] = {}
    skipped: dict[str, int] = {}
    for column in range(2, len(axes)):
        kind, component, axis = types[column], components[column], axes[column].upper()
        if kind == "Rigid Body" and component in ("Rotation", "Position") and axis in ("X", "Y", "Z", "W"):
            key = (names[column], ids[column])
            body = bodies.setdefault(key, _Body(names[column], ids[column]))
            channel = body.rotation if component == "Rotation" else body.position
            if axis in channel:
                raise InputError(f"rigid body {_quote(body.name)} has two {component} {axis} columns (columns "
                                 f"{channel[axis] + 1} and {column + 1}); expected one per axis", f"{name}:{line}")
            channel[axis] = column
        elif kind or component or axis or names[column]:
            what = component if kind == "Rigid Body" and component else (kind or component or "unlabelled")
            skipped[what] = skipped.get(what, 0) + 1
    seen: dict[str, str] = {}
    for body in bodies.values():
        if not body.name:
            raise InputError("a rigid body has an empty Name; expected a name for each rigid body", f"{name}:{line}")
        if body.name in seen:
            raise InputError(f"two rigid bodies are named {_quote(body.name)} (IDs {seen[body.name]} and "
                             f"{body.ident}); expected one name per rigid body (rename one in Motive)",
                             f"{name}:{line}")
        seen[body.name] = body.ident
        for channel, what, wanted in ((body.rotation, "Rotation", "XYZW" if rotation_type == "Quaternion" else "XYZ"),
                                      (body.position, "Position", "XYZ")):
            if channel and sorted(channel) != sorted(wanted):
                kind = f" and Rotation Type is {rotation_type}" if what == "Rotation" else ""
                raise InputError(f"rigid body {_quote(body.name)} has {what} columns {', '.join(sorted(channel))}"
                                 f"{kind}; expected {what} {', '.join(wanted)}", f"{name}:{line}")
    if not bodies:
        found = ", ".join(f"{kind} ({count})" for kind, count in skipped.items()) or "no data columns"
        raise InputError(f"the export has no rigid body columns (it has {found}); expected Rigid Body Rotation and "
                         "Position columns (export with Rigid Bodies on)", f"{name}:{line}")
    return list(bodies.values()), skipped


def _rotation_type(metadata: dict[str, str], name: str, line: int) -> str:
    written = metadata.get("Rotation Type", "Quaternion")
    if written.lower() == "quaternion":
        return "Quaternion"
    if written.upper() in EULER_TYPES:
        return written.upper()
    raise InputError(f"Rotation Type is {_quote(written)}; expected Quaternion or an Euler order "
                     f"({', '.join(EULER_TYPES)})", f"{name}:{line}")


def _rate(text: str | None) -> float | None:
    try:
        rate = float(text)
    except (TypeError, ValueError):
        return None
    return rate if np.isfinite(rate) and rate > 0 else None


# ----------------------------------------------------------------------------- values


def _column_name(header: dict[str, list[str]], column: int) -> str:
    if column < 2:
        return header["axes"][column] or ("Frame", "Time (Seconds)")[column]
    return f"{header['Name'][column]} {header['components'][column]} {header['axes'][column]}"


def _values(chunks, used: list[int], header: dict[str, list[str]],
            name: str) -> tuple[dict[int, np.ndarray], np.ndarray]:
    """Column -> float64 values (NaN for an empty body cell) for the ``used`` columns, and each row's line."""
    width = len(header["axes"])
    parts: dict[int, list[np.ndarray]] = {column: [] for column in used}
    all_lines = []
    for lines, rows in chunks:
        lengths = np.fromiter(map(len, rows), np.int64, len(rows))
        wrong = np.flatnonzero(lengths != width)
        if wrong.size:
            count = int(lengths[wrong[0]])
            raise InputError(f"row has {count} cell{'s' if count != 1 else ''} but the axis row has {width}; "
                             "expected one cell per column", f"{name}:{lines[wrong[0]]}")
        for column in used:
            parts[column].append(_numbers([row[column] for row in rows], _column_name(header, column), lines, name,
                                          empty_ok=column >= 2))
        all_lines.append(lines)
    if not all_lines:
        return {column: np.zeros(0) for column in used}, np.zeros(0, dtype=np.int64)
    return {column: np.concatenate(values) for column, values in parts.items()}, np.concatenate(all_lines)


def _check_times(times: np.ndarray, lines: np.ndarray, column: str, name: str) -> None:
    bad = np.flatnonzero(np.diff(times) <= 0)
    if bad.size:
        row = int(bad[0]) + 1
        raise InputError(f"column {_quote(column)} is not increasing ({float(times[row])!r} after "
                         f"{float(times[row - 1])!r} on line {lines[row - 1]}); expected strictly increasing times",
                         f"{name}:{lines[row]}")


def _check_rate(metadata: dict[str, str], frames: np.ndarray, times: np.ndarray, lines: np.ndarray, name: str,
                line: int) -> None:
    """Warn when ``Export Frame Rate`` disagrees with how the times advance per frame number."""
    rate = _rate(metadata.get("Export Frame Rate"))
    if rate is None or times.size < 2:
        return
    expected = times[0] + (frames - frames[0]) / rate
    off = np.abs(times - expected) * rate > RATE_TOLERANCE
    if off.any():
        first = int(np.argmax(off))
        span = frames[-1] - frames[0]
        implied = f"{span / (times[-1] - times[0]):.5g}" if span > 0 else "?"
        warnings.warn(
            f"{name}:{line}: Export Frame Rate is {metadata['Export Frame Rate']} but the time column advances at "
            f"{implied} frames per second (line {lines[first]}: frame {frames[first]:g} at {times[first]:g} s, "
            f"{expected[first]:g} s at {rate:g} fps); the times of the time column are used",
            IgnoredDataWarning, stacklevel=3)


def _frame_times(metadata: dict[str, str], frames: np.ndarray, times: np.ndarray) -> np.ndarray:
    """``frame / rate`` exactly when every time cell is that rounded as Motive writes it, else ``times``.

    Motive writes ``Time (Seconds)`` as ``frame / Export Frame Rate`` to at most 6 decimals
    (``0.008333`` for frame 1 at 120 fps); read as written, a 120 fps resample would put its
    frames off the keys and append the last key 3e-7 s after the grid's last frame.
    """
    rate = _rate(metadata.get("Export Frame Rate"))
    if rate is None:
        return times
    exact = frames / rate
    if np.all(np.abs(times - exact) <= TIME_ROUNDING * (1.0 + 1e-9)):
        return exact
    return times


def _warn_skipped(skipped: dict[str, int], name: str, line: int) -> None:
    skipped = {kind: number for kind, number in skipped.items() if kind not in QUIET_SKIPPED}
    count = sum(skipped.values())
    if count:
        kinds = ", ".join(f"{kind}: {number}" for kind, number in skipped.items())
        warnings.warn(f"{name}:{line}: skipping {count} column{'s' if count != 1 else ''} ({kinds}); quatanim reads "
                      "the Rotation and Position of rigid bodies", IgnoredDataWarning, stacklevel=3)


def _present(body: _Body, channel: dict[str, int], what: str, values: dict[int, np.ndarray], lines: np.ndarray,
             name: str) -> np.ndarray:
    """Rows where the channel has all its cells; a row with some of them empty is an error."""
    axes = sorted(channel, key=channel.get)
    empty = np.stack([np.isnan(values[channel[axis]]) for axis in axes])
    full, none = ~empty.any(axis=0), empty.all(axis=0)
    partial = ~(full | none)
    if partial.any():
        row = int(np.argmax(partial))
        blank = next(axis for axis in axes if empty[axes.index(axis), row])
        filled = next(axis for axis in axes if not empty[axes.index(axis), row])
        raise InputError(f"rigid body {_quote(body.name)}: {what} {blank} is empty but {what} {filled} is not; "
                         f"expected all of its {what} cells or none (an occluded frame)", f"{name}:{lines[row]}")
    return full


def _body_tracks(body: _Body, values: dict[int, np.ndarray], times: np.ndarray, lines: np.ndarray,
                 rotation_type: str, name: str) -> list[Track]:
    from ..convert import from_euler
    from ..quat import unflip

    tracks = []
    if body.rotation:
        present = _present(body, body.rotation, "Rotation", values, lines, name)
        rows = np.flatnonzero(present)
        if rows.size:
            meta = {"rows": lines[rows], "lines": (int(lines[rows[0]]), int(lines[rows[-1]]))}
            if rotation_type == "Quaternion":
                quats = np.stack([values[body.rotation[axis]][rows] for axis in "WXYZ"], axis=-1)
                quats, norms = unit_quats(quats, lines[rows], name)
                meta["norms"] = norms
            else:
                angles = np.stack([values[body.rotation[axis]][rows] for axis in rotation_type], axis=-1)
                quats = unflip(from_euler(angles, rotation_type, degrees=True), axis=0)
                meta.update(euler=angles, euler_order=rotation_type, euler_degrees=True)
            tracks.append(Track(body.name, "rotation", times[rows], quats, "LINEAR", where=name, meta=meta))
    if body.position:
        present = _present(body, body.position, "Position", values, lines, name)
        rows = np.flatnonzero(present)
        if rows.size:
            positions = np.stack([values[body.position[axis]][rows] for axis in "XYZ"], axis=-1)
            meta = {"rows": lines[rows], "lines": (int(lines[rows[0]]), int(lines[rows[-1]]))}
            tracks.append(Track(body.name, "translation", times[rows], positions, "LINEAR", where=name, meta=meta))
    if not tracks:
        warnings.warn(f"{name}: rigid body {_quote(body.name)} has no tracked frame (all its cells are empty); it has "
                      "no tracks", IgnoredDataWarning, stacklevel=3)
    return tracks
