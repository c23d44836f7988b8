"""BVH (Biovision hierarchy) motion capture files, as input.

A BVH file has two parts. ``HIERARCHY`` declares the skeleton: ``ROOT`` and
nested ``JOINT`` blocks, each with an ``OFFSET x y z`` (the joint's position in
its parent's frame), a ``CHANNELS n name...`` line and an optional
``End Site`` (a leaf with only an offset). ``MOTION`` gives ``Frames: F``,
``Frame Time: dt`` (seconds) and then ``F`` rows of numbers, one per channel,
in the order the channels were declared across the hierarchy.

Rotation channels
-----------------
Angles are in degrees. A joint whose channels read ``Zrotation Xrotation
Yrotation`` with values ``(z, x, y)`` has the local rotation

    M = Rz(z) · Rx(x) · Ry(y)        (column vectors, v_parent = M v_joint + offset)

the product of the axis rotations *in the order the file lists them*. That is
an **intrinsic** sequence in scipy's notation: ``from_euler([z, x, y], "ZXY")``
(uppercase, axes as listed, angles as listed). It is what Blender's importer
(which reverses the order for its extrinsic ``Euler``) and three.js's
``BVHLoader`` (which post-multiplies in channel order) compute.

Hand example: ``Zrotation 90 Xrotation 90``. ``Rx(90°)`` takes ``+y`` to
``+z``, and ``Rz(90°)`` leaves ``+z`` alone, so ``M (0, 1, 0) = (0, 0, 1)``.
The other order, ``Rx · Rz``, would give ``(-1, 0, 0)``. A single
``Zrotation 90`` is the quaternion ``(cos 45°, 0, 0, sin 45°)``.

The quaternions are made hemisphere-consistent along the frames
(:func:`quatanim.quat.unflip`): BVH stores angles, not quaternions, so an angle
wrapping from 179° to -179° must not turn into a sign flip between frames.

Joints with one or two rotation channels get the missing axes appended with
angle zero (which does not change the rotation); joints with none get no
rotation track.

Position channels
-----------------
``Xposition Yposition Zposition`` (any order, on the root or on every joint)
become a translation track with ``(x, y, z)`` reassembled from the channels.
As in three.js and in files that animate every joint's position, the animated
position *replaces* the joint's ``OFFSET`` (axes without a channel keep the
offset's value). The offsets stay available in :class:`Skeleton`.

Output
------
One :class:`~quatanim.track.Clip` named after the file stem, with per joint a
``rotation`` track (and a ``translation`` track where the joint has position
channels), key times as :func:`frame_rate` says, interpolation ``LINEAR``. Each track's
``meta`` holds ``joint`` (index), ``channels_line``, ``rows`` (the file line of
each key, for messages), ``rest`` (the joint's ``OFFSET`` as ``translation``,
identity ``rotation`` and unit ``scale``: what a joint without position
channels keeps, e.g. in ``--matrices`` output), and for three rotation
channels ``euler`` (the angles
as read, degrees, shape ``(F, 3)``) and ``euler_order``. ``Asset.source`` is a
:class:`Skeleton`.

Frame times
-----------
Capture tools write the frame time rounded: ``Frame Time: 0.0333333`` for 30 fps,
``0.008333`` for 120 fps. Placing frame ``i`` at ``i * 0.0333333`` drifts off the 30 fps grid
by about 1e-6 of a frame per frame. So when the value written equals ``1/N`` for an integer
``N`` rounded to the number of decimals written (0.0333333 is 1/30 to 7 decimals, 0.008333 is
1/120 to 6, 0.0417 is 1/24 to 4), frame ``i`` is at ``i / N`` exactly; otherwise (0.0334, say)
it is at ``i * frame_time``. The clip's ``meta`` holds ``frame_time`` (as written),
``frame_rate`` (``N``, or ``1 / frame_time``) and ``info`` (what ``quatanim inspect`` shows).

The ``MOTION`` block is parsed in one vectorised call; a file that fails to
parse is scanned again line by line only to report where and why.
"""

from __future__ import annotations

import io
import os
import re
from dataclasses import dataclass, field
from decimal import ROUND_CEILING, ROUND_FLOOR, ROUND_HALF_EVEN, ROUND_HALF_UP, Decimal, InvalidOperation

import numpy as np

from ..errors import FormatError
from ..track import Asset, Clip, Track

#: Channel name (lowercase) -> (kind, axis).
CHANNEL_NAMES = {
    f"{axis}{kind}": (kind, axis) for kind in ("position", "rotation") for axis in "xyz"
}

_FRAMES = re.compile(r"^\s*Frames\s*:\s*(\S*)\s*$", re.IGNORECASE)
_FRAME_TIME = re.compile(r"^\s*Frame\s+Time\s*:\s*(\S*)\s*$", re.IGNORECASE)


@dataclass
class Skeleton:
    """The ``HIERARCHY`` of a BVH file.

    Attributes
    ----------
    names : list of str
        Joint names in file order (``ROOT`` first).
    parents : list of int
        Index of each joint's parent in ``names``; ``-1`` for a root.
    offsets : ndarray, shape (J, 3)
        Each joint's ``OFFSET`` in its parent's frame.
    end_sites : dict of int -> ndarray, shape (3,)
        ``End Site`` offsets by the index of the joint that carries them.
    channels : list of tuple of str
        Each joint's channel names as written.
    channel_lines : list of int
        The line of each joint's ``CHANNELS`` (or ``JOINT``) declaration, for messages.
    frame_time : float
        Seconds between frames, as written.
    frame_count : int
    frame_rate : float or None
        ``N`` when ``frame_time`` is ``1/N`` rounded to the decimals written (frame ``i``
        is then at ``i / N``, see :func:`frame_rate`), else None.
    """

    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    end_sites: dict[int, np.ndarray] = field(default_factory=dict)
    channels: list[tuple[str, ...]] = field(default_factory=list)
    channel_lines: list[int] = field(default_factory=list)
    frame_time: float = 0.0
    frame_count: int = 0
    frame_rate: float | None = None

    @property
    def rotation_orders(self) -> list[str | None]:
        """The intrinsic Euler order of each joint's rotation channels (``None`` without any)."""
        orders = []
        for channels in self.channels:
            axes = "".join(CHANNEL_NAMES[c.lower()][1].upper() for c in channels if c.lower().endswith("rotation"))
            orders.append(axes or None)
        return orders


def read(path: str, **options) -> Asset:
    """Read a BVH file into an :class:`~quatanim.track.Asset`.

    Parameters
    ----------
    path : str
        The file (``"-"`` is not supported: BVH is read from files).

    Returns
    -------
    Asset
        ``format="bvh"``, one clip, ``source`` a :class:`Skeleton`.

    Raises
    ------
    FormatError
        The file is not BVH, or a keyword, count or number is wrong; the
        message says ``file:line``, what was found and what was expected.
    """
    from .inputs import open_input

    with open_input(path, "BVH", "r", encoding="utf-8", errors="replace", newline=None) as stream:
        text = stream.read()
    return parse(text, path)


def parse(text: str, path: str = "<bvh>") -> Asset:
    """Parse BVH ``text`` (``path`` names it in messages and the clip); see :func:`read`."""
    lines = text.split("\n")
    skeleton, motion_line = _parse_hierarchy(lines, path)
    frames, frame_time, data, rows, time_text = _parse_motion(lines, motion_line, skeleton, path)
    rate = frame_rate(time_text)
    skeleton.frame_time = frame_time
    skeleton.frame_count = frames
    skeleton.frame_rate = rate
    times = np.arange(frames, dtype=np.float64) / rate if rate is not None else np.arange(frames) * frame_time
    tracks = _tracks(skeleton, data, rows, times, path)
    stem = os.path.splitext(os.path.basename(path))[0]
    info = {"frame_time": time_text, "frame_rate": float(rate) if rate is not None else 1.0 / frame_time,
            "frame_times": f"i/{rate:g}" if rate is not None else f"i*{time_text}"}
    meta = {"frame_time": frame_time, "frame_rate": info["frame_rate"], "info": info}
    return Asset(clips=[Clip(name=stem, tracks=tracks, meta=meta)], path=path, format="bvh", source=skeleton)


def frame_rate(frame_time: str) -> int | None:
    """``N`` when the ``Frame Time`` text is ``1/N`` for an integer ``N`` rounded to its decimals, else None.

    ``"0.0333333"`` -> 30 (1/30 to 7 decimals), ``"0.008333"`` -> 120, ``"0.0417"`` -> 24 (1/24 =
    0.041666… is 0.0417 to 4 decimals), ``"0.04"`` -> 25, ``"0.0334"`` -> None. Rounding half up
    and half to even are both accepted; of two such ``N`` (possible only with few decimals) the
    one whose ``1/N`` is nearer the value written is taken.

    >>> frame_rate("0.0333333"), frame_rate("0.008333"), frame_rate("0.0334")
    (30, 120, None)
    """
    try:
        written = Decimal(frame_time.strip())
    except InvalidOperation:
        return None
    if not written.is_finite() or written <= 0:
        return None
    quantum = Decimal(1).scaleb(written.as_tuple().exponent)
    estimate = 1 / written
    matches = []
    for n in {int(estimate.to_integral_value(rounding=mode)) for mode in (ROUND_FLOOR, ROUND_CEILING)}:
        if n < 1:
            continue
        exact = Decimal(1) / Decimal(n)
        if any(exact.quantize(quantum, rounding=mode) == written for mode in (ROUND_HALF_UP, ROUND_HALF_EVEN)):
            matches.append((abs(exact - written), n))
    return min(matches)[1] if matches else None


# --------------------------------------------------------------------------- hierarchy


class _Tokens:
    """The whitespace-separated words of ``HIERARCHY`` with their 1-based line numbers."""

    def __init__(self, lines: list[str], path: str):
        self.words: list[tuple[str, int]] = []
        for number, line in enumerate(lines, start=1):  # up to MOTION only: rows are parsed in bulk
            words = line.split()
            self.words.extend((word, number) for word in words)
            if words and words[0].upper() == "MOTION":
                break
        self.position = 0
        self.path = path
        self.end_line = len(lines)

    def next(self, expected: str) -> tuple[str, int]:
        if self.position >= len(self.words):
            raise FormatError(f"unexpected end of file; expected {expected}", f"{self.path}:{self.end_line}")
        word, line = self.words[self.position]
        self.position += 1
        return word, line

    def rest_of_line(self, line: int, stop: str) -> list[str]:
        """Consume the words left on ``line`` up to (not including) ``stop``."""
        taken = []
        while self.position < len(self.words):
            word, number = self.words[self.position]
            if number != line or word == stop:
                break
            taken.append(word)
            self.position += 1
        return taken

    def number(self, expected: str) -> float:
        word, line = self.next(expected)
        try:
            value = float(word)
        except ValueError:
            raise FormatError(f"{word[:40]!r} is not a number; expected {expected}", f"{self.path}:{line}") from None
        if not np.isfinite(value):
            raise FormatError(f"{word!r} is not finite; expected {expected}", f"{self.path}:{line}")
        return value

    def expect(self, keyword: str) -> int:
        word, line = self.next(repr(keyword))
        if word != keyword:
            raise FormatError(f"found {word[:40]!r}; expected {keyword!r}", f"{self.path}:{line}")
        return line


class _HierarchyParser:
    """Recursive descent over ``ROOT``/``JOINT``/``End Site`` blocks."""

    def __init__(self, lines: list[str], path: str):
        self.tokens = _Tokens(lines, path)
        self.path = path
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[tuple[float, ...]] = []
        self.channels: list[tuple[str, ...]] = []
        self.channel_lines: list[int] = []
        self.end_sites: dict[int, np.ndarray] = {}
        self.first_line: dict[str, int] = {}

    def where(self, line: int) -> str:
        return f"{self.path}:{line}"

    def parse(self) -> tuple[Skeleton, int]:
        word, line = self.tokens.next("HIERARCHY")
        if word.lstrip("\ufeff").upper() != "HIERARCHY":
            raise FormatError(f"found {word[:40]!r}; expected a BVH file starting with HIERARCHY", self.where(line))
        while True:
            word, line = self.tokens.next("ROOT or MOTION")
            keyword = word.upper()
            if keyword == "ROOT":
                self.joint(line, parent=-1)
            elif keyword == "MOTION":
                if not self.names:
                    raise FormatError("MOTION before any ROOT; expected a ROOT joint", self.where(line))
                break
            else:
                raise FormatError(f"unexpected {word[:40]!r}; expected ROOT or MOTION", self.where(line))
        skeleton = Skeleton(
            names=self.names, parents=self.parents,
            offsets=np.array(self.offsets, dtype=np.float64).reshape(-1, 3),
            end_sites=self.end_sites, channels=self.channels, channel_lines=self.channel_lines,
        )
        return skeleton, line

    def joint(self, line: int, parent: int) -> None:
        name = " ".join(self.tokens.rest_of_line(line, "{"))  # names may contain spaces
        if not name:
            raise FormatError("joint has no name; expected 'JOINT <name>'", self.where(line))
        if name in self.first_line:
            raise FormatError(f"joint name {name!r} is used twice (first at line {self.first_line[name]}); "
                              "expected unique joint names", self.where(line))
        self.first_line[name] = line
        index = len(self.names)
        self.names.append(name)
        self.parents.append(parent)
        self.offsets.append((0.0, 0.0, 0.0))
        self.channels.append(())
        self.channel_lines.append(line)
        self.body(index)

    def body(self, index: int | None, site_of: int = -1) -> None:
        """``{ OFFSET ... CHANNELS ... children }`` of joint ``index``, or of an End Site (``None``)."""
        self.tokens.expect("{")
        allowed = "OFFSET or '}'" if index is None else "OFFSET, CHANNELS, JOINT, End Site or '}'"
        seen_offset = False
        while True:
            word, line = self.tokens.next(allowed)
            keyword = word.upper()
            if keyword == "}":
                if not seen_offset:
                    raise FormatError("block has no OFFSET; expected 'OFFSET x y z' before '}'", self.where(line))
                return
            if keyword == "OFFSET":
                offset = tuple(self.tokens.number("three OFFSET values") for _ in range(3))
                if index is None:
                    self.end_sites[site_of] = np.array(offset)
                else:
                    self.offsets[index] = offset
                seen_offset = True
            elif keyword == "CHANNELS" and index is not None:
                self.channels[index] = self.channel_list()
                self.channel_lines[index] = line
            elif keyword == "JOINT" and index is not None:
                self.joint(line, parent=index)
            elif keyword == "END" and index is not None:
                site, site_line = self.tokens.next("'Site'")
                if site.upper() != "SITE":
                    raise FormatError(f"found {site[:40]!r}; expected 'End Site'", self.where(site_line))
                if index in self.end_sites:
                    raise FormatError("a second End Site in one joint; expected at most one", self.where(line))
                self.body(None, site_of=index)
            else:
                raise FormatError(f"unexpected {word[:40]!r}; expected {allowed}", self.where(line))

    def channel_list(self) -> tuple[str, ...]:
        count, line = self.tokens.next("the number of channels")
        if not count.isdigit() or int(count) > 6:
            raise FormatError(f"{count[:40]!r} is not a channel count; expected an integer from 0 to 6",
                              self.where(line))
        names: list[str] = []
        for _ in range(int(count)):
            name, line = self.tokens.next(f"{count} channel names")
            if name.lower() not in CHANNEL_NAMES:
                raise FormatError(
                    f"{name[:40]!r} is not a channel name; expected {count} of Xposition, Yposition, Zposition, "
                    "Xrotation, Yrotation, Zrotation", self.where(line))
            if name.lower() in (n.lower() for n in names):
                raise FormatError(f"channel {name!r} appears twice; expected each channel at most once",
                                  self.where(line))
            names.append(name)
        return tuple(names)


def _parse_hierarchy(lines: list[str], path: str) -> tuple[Skeleton, int]:
    """The skeleton and the (1-based) line of ``MOTION``."""
    return _HierarchyParser(lines, path).parse()


# --------------------------------------------------------------------------- motion


def _header_value(lines: list[str], index: int, pattern: re.Pattern, expected: str, path: str) -> tuple[str, int]:
    """Find the next non-blank line from ``index`` (0-based) and match ``pattern``."""
    while index < len(lines) and not lines[index].strip():
        index += 1
    if index >= len(lines):
        raise FormatError(f"unexpected end of file; expected {expected}", f"{path}:{len(lines)}")
    match = pattern.match(lines[index])
    if not match:
        raise FormatError(f"found {lines[index].strip()[:60]!r}; expected {expected}", f"{path}:{index + 1}")
    return match.group(1), index


def _parse_motion(lines: list[str], motion_line: int, skeleton: Skeleton, path: str):
    frames_text, index = _header_value(lines, motion_line, _FRAMES, "'Frames: <count>'", path)
    frames_line = index + 1
    if not frames_text.isdigit():
        raise FormatError(f"frame count {frames_text[:40]!r} is not a whole number; expected 'Frames: <count>'",
                          f"{path}:{frames_line}")
    frames = int(frames_text)
    if frames < 1:
        raise FormatError("the file has 0 frames; expected 'Frames: <count>' with a count >= 1", f"{path}:{frames_line}")
    time_text, index = _header_value(lines, index + 1, _FRAME_TIME, "'Frame Time: <seconds>'", path)
    time_line = index + 1
    try:
        frame_time = float(time_text)
    except ValueError:
        raise FormatError(f"frame time {time_text[:40]!r} is not a number; expected 'Frame Time: <seconds>'",
                          f"{path}:{time_line}") from None
    if not np.isfinite(frame_time) or frame_time <= 0:
        raise FormatError(f"frame time is {time_text}; expected a finite number of seconds > 0", f"{path}:{time_line}")

    width = sum(len(c) for c in skeleton.channels)
    first = index + 1  # 0-based index of the first line after 'Frame Time'
    block = "\n".join(lines[first:])
    rows = np.arange(first + 1, first + 1 + frames)  # 1-based line numbers when there are no blank lines
    if width == 0:
        data = np.zeros((frames, 0))
    else:
        try:
            data = np.loadtxt(io.StringIO(block), dtype=np.float64, ndmin=2, comments=None)
        except ValueError:
            data = None
        if data is None or data.shape[1] != width or data.shape[0] != frames or not np.all(np.isfinite(data)):
            _scan_motion(lines, first, width, frames, frames_line, path)
        if re.search(r"\n[ \t\r]*\n[ \t\r]*\S", block):  # blank lines between rows: number rows exactly
            rows = np.array([number for number, line in enumerate(lines[first:], start=first + 1) if line.strip()])
    return frames, frame_time, data, rows, time_text


def _scan_motion(lines: list[str], first: int, width: int, frames: int, frames_line: int, path: str) -> None:
    """Slow path, only on error: find the first bad motion row and raise with its line."""
    count = 0
    for number, line in enumerate(lines[first:], start=first + 1):
        words = line.split()
        if not words:
            continue
        count += 1
        if len(words) != width:
            raise FormatError(f"motion row has {len(words)} values; expected {width} (one per channel declared "
                              f"in HIERARCHY)", f"{path}:{number}")
        for column, word in enumerate(words, start=1):
            try:
                value = float(word)
            except ValueError:
                raise FormatError(f"value {column} is {word[:40]!r}, not a number; expected a decimal number",
                                  f"{path}:{number}") from None
            if not np.isfinite(value):
                raise FormatError(f"value {column} is {word!r}; expected a finite number", f"{path}:{number}")
    raise FormatError(f"the file has {count} motion rows; expected {frames} as declared by 'Frames:' at line "
                      f"{frames_line}", f"{path}:{len(lines)}")


# --------------------------------------------------------------------------- tracks


def _tracks(skeleton: Skeleton, data: np.ndarray, rows: np.ndarray, times: np.ndarray, path: str) -> list[Track]:
    from ..convert import from_euler
    from ..quat import unflip

    frames = data.shape[0]
    channel_lines = skeleton.channel_lines

    # Column layout: where each joint's rotation and position channels are.
    start = 0
    rotation_columns: dict[int, tuple[str, list[int]]] = {}
    position_columns: dict[int, list[tuple[int, int]]] = {}
    for joint, names in enumerate(skeleton.channels):
        axes, columns, positions = "", [], []
        for offset, name in enumerate(names):
            kind, axis = CHANNEL_NAMES[name.lower()]
            if kind == "rotation":
                axes += axis.upper()
                columns.append(start + offset)
            else:
                positions.append(("xyz".index(axis), start + offset))
        start += len(names)
        if axes:
            rotation_columns[joint] = (axes, columns)
        if positions:
            position_columns[joint] = positions

    # One from_euler call per distinct channel order, over all frames and joints with it.
    by_order: dict[str, list[int]] = {}
    for joint, (axes, _) in rotation_columns.items():
        by_order.setdefault(_padded_order(axes), []).append(joint)
    rotations: dict[int, np.ndarray] = {}
    for order, joints in by_order.items():
        angles = np.zeros((frames, len(joints), 3))
        for slot, joint in enumerate(joints):
            columns = rotation_columns[joint][1]
            angles[:, slot, : len(columns)] = data[:, columns]
        # Same rotations, consecutive frames on the same side of the 4-sphere: an angle
        # wrapping from 179 to -179 degrees must not become a stored sign flip.
        quats = unflip(from_euler(angles, order, degrees=True), axis=0)
        for slot, joint in enumerate(joints):
            rotations[joint] = quats[:, slot]

    tracks = []
    for joint, name in enumerate(skeleton.names):
        rest = {"translation": skeleton.offsets[joint].astype(np.float64), "rotation": np.array([1.0, 0.0, 0.0, 0.0]),
                "scale": np.ones(3)}
        base = {"joint": joint, "channels_line": channel_lines[joint], "rows": rows, "rest": rest}
        if joint in position_columns:
            values = np.repeat(skeleton.offsets[joint][None, :], frames, axis=0)
            for axis, column in position_columns[joint]:
                values[:, axis] = data[:, column]
            tracks.append(Track(name, "translation", times, values, "LINEAR", where=path, meta=dict(base)))
        if joint in rotations:
            axes, columns = rotation_columns[joint]
            meta = dict(base)
            if len(axes) == 3:
                meta.update(euler=data[:, columns], euler_order=axes, euler_degrees=True)
            tracks.append(Track(name, "rotation", times, rotations[joint], "LINEAR", where=path, meta=meta))
    return tracks


def _padded_order(axes: str) -> str:
    """Complete a 1- or 2-axis channel order to three axes (the added angles are zero)."""
    for axis in "XYZ":
        if len(axes) == 3:
            break
        if axis not in axes:
            axes += axis
    return axes
