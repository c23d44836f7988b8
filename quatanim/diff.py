"""How much two animation files differ, channel by channel, as they are played: ``quatanim diff``.

Every step of a pipeline (re-export, resample, reduce, quantise, gltfpack)
changes the curves a little; :func:`diff_assets` says how much, per channel:

- **Matching.** Animations are paired by name, then the ones left by index (so
  two files with one animation each always pair). Within a pair, channels are
  matched by node name (glTF's ``node<i>`` when unnamed; a CSV without a
  ``node`` column matches a single node of the other file) and path. Channels and
  animations found in one file only are listed (``only_in_a``, ``only_in_b``).
- **Playing.** Both files are evaluated *as played*: each track with its own
  interpolation (STEP, LINEAR = slerp for rotations, CUBICSPLINE) through the
  curve engine (:func:`quatanim.resample.play_tracks`, method ``auto``),
  holding the first/last key outside its own keys, as glTF does.
- **Grid.** By default every key time of either file (over the pair's matched
  channels) plus the midpoint between each two consecutive ones, so a
  difference between keys is seen as well as one at them; with ``fps``, the
  frames ``start + k/fps`` over both files' time range
  (:func:`quatanim.resample.frame_times`).
- **Measures.** Rotations: the geodesic angle between the two rotations
  (degrees, ``q ≡ -q``; :func:`quatanim.quat.angle`). With ``distance=D``: the
  displacement ``2 r sin(angle / 2)`` of the point at the end of the joint's
  chain, ``r = D +`` the bone lengths down the chain, exactly as
  ``reduce --distance`` measures it (:func:`quatanim.reduce.chain_levers`,
  from the hierarchy of A, or of B when A has none). Translation, scale and
  weights: the largest absolute difference of a component. Per channel the
  largest value (``max``), the mean over the grid (``mean``) and the time of
  the largest (``at``, the first such time).
- **World space** (``shell``): every node's world transform in both files, as each of the
  chosen players plays them (``player``: :data:`quatanim.choices.PLAYERS`, or ``both``: the
  glTF specification's normalised slerp, and three.js r187, which keeps a decoded
  quaternion's norm; :mod:`quatanim.skeleton`). Per node and time the larger error of the
  players; each node says which player gave its largest.
- **Time ranges.** A channel whose first or last key time differs between the
  files by more than :data:`TIME_TOLERANCE` (relative to the time, at least
  1 s) is listed in ``ranges_differ``; its values are still compared over both
  ranges, the shorter one holding its end keys.

:meth:`DiffReport.failures` turns the report into a gate (``--tolerance``).

Examples
--------
>>> from quatanim.track import Asset, Clip, Track
>>> a = Asset([Clip("walk", [Track("hip", "rotation", [0.0, 1.0], [[1.0, 0, 0, 0]] * 2)])], "a.csv", "csv")
>>> quarter = [math.sqrt(0.5), 0, 0, math.sqrt(0.5)]       # 90° about z
>>> b = Asset([Clip("walk", [Track("hip", "rotation", [0.0, 1.0], [[1.0, 0, 0, 0], quarter])])], "b.csv", "csv")
>>> channel = diff_assets(a, b).channels[0]
>>> round(channel.max, 9), round(channel.mean, 9), channel.at, channel.unit  # grid 0, 0.5, 1 s
(90.0, 45.0, 1.0, 'deg')
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from .choices import COMMAND_DEFAULTS, DIFF_PLAYERS, PLAYERS
from .errors import InputError
from .track import Asset, Clip, Track

__all__ = ["DEFAULTS", "TIME_TOLERANCE", "UNITS", "ChannelDiff", "WorldDiff", "SkinDiff", "Missing", "DiffReport",
           "diff_assets", "compare", "grid"]

#: Defaults of :func:`diff_assets` and of the picture of the worst channels, reused by ``quatanim diff``.
DEFAULTS = {"fps": None, "distance": None, "shell": None, "player": COMMAND_DEFAULTS["diff"]["player"],
            "skin": False, "plot_channels": 3}

#: First/last key times closer than this (seconds, times ``max(1, |t|)``) are the same: float32
#: storage moves a time by at most 6e-8 of it.
TIME_TOLERANCE = 1e-6

#: The unit of ``max`` and ``mean`` per path (rotations: degrees; with a distance: file units;
#: ``pointer``: a KHR_animation_pointer property, in its own unit).
UNITS = {"rotation": "deg", "translation": "units", "scale": "scale", "weights": "weight", "pointer": "value"}
DISTANCE_UNIT = "units"

#: At most this many samples (grid times x channels) are evaluated at once, to bound the memory.
PASS_SAMPLES = 2_000_000


@dataclass
class ChannelDiff:
    """The difference of one channel found in both files.

    ``max``, ``mean`` are in ``unit`` (degrees for rotations, file units for
    rotations measured at a distance and for translations, plain numbers for
    scale and weights); ``at`` is the time (s) of the largest. ``times`` and
    ``errors`` are the grid and the difference at each grid time, in ``unit``.
    """

    animation: str
    node: str
    path: str
    max: float
    mean: float
    at: float
    unit: str
    track_a: Track = field(repr=False)
    track_b: Track = field(repr=False)
    times: np.ndarray = field(repr=False)
    errors: np.ndarray = field(repr=False)
    lever: float | None = None

    @property
    def ranges(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``((start, end) in A, (start, end) in B)``, seconds."""
        return self.track_a.duration, self.track_b.duration

    @property
    def ranges_differ(self) -> bool:
        return any(abs(x - y) > TIME_TOLERANCE * max(1.0, abs(x)) for x, y in zip(*self.ranges))

    @property
    def label(self) -> str:
        return f"{self.animation} {self.node} {self.path}"

    def to_dict(self) -> dict:
        return {"animation": self.animation, "node": self.node, "path": self.path, "max": float(self.max),
                "mean": float(self.mean), "at": float(self.at), "unit": self.unit}


@dataclass
class WorldDiff:
    """The world-space shell error of one node (or End Site) of a pair of animations.

    ``max`` and ``p99`` (the 99th percentile over the grid) in file units; ``at``
    is the time (s) of the largest. ``times`` and ``errors`` are the grid and the
    error at each grid time: the largest over the players measured. ``player`` is
    the one that gave ``max`` (the first of :data:`quatanim.choices.PLAYERS` on a
    tie), ``by_player`` each player's own largest.
    """

    animation: str
    node: str
    max: float
    p99: float
    at: float
    times: np.ndarray = field(repr=False)
    errors: np.ndarray = field(repr=False)
    unit: str = "file units"
    player: str = PLAYERS[0]
    by_player: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"animation": self.animation, "node": self.node, "max": float(self.max), "p99": float(self.p99),
                "at": float(self.at), "unit": self.unit, "player": self.player,
                "max_by_player": {name: float(value) for name, value in self.by_player.items()}}


@dataclass
class SkinDiff:
    """How far apart two animations draw the vertices of one mesh (``diff --skin``).

    ``max`` and ``p99`` (the 99th percentile over every vertex and grid time) in file units (glTF:
    metres); ``at`` the time (s) and ``vertex`` the index (primitives concatenated) of the largest;
    ``player`` the player that gave the largest (``normalised``: the glTF specification's; ``three``:
    three.js r187's). ``times`` and ``errors`` are the grid and the largest displacement of any
    vertex at each grid time (that player's).
    """

    animation: str
    mesh: str
    max: float
    p99: float
    at: float
    vertex: int
    player: str
    times: np.ndarray = field(repr=False)
    errors: np.ndarray = field(repr=False)
    unit: str = "file units"

    def to_dict(self) -> dict:
        return {"animation": self.animation, "mesh": self.mesh, "max": float(self.max), "p99": float(self.p99),
                "at": float(self.at), "vertex": int(self.vertex), "unit": self.unit, "player": self.player}


@dataclass
class Missing:
    """An animation (``node`` and ``path`` None) or a channel found in one file only."""

    animation: str
    node: str | None = None
    path: str | None = None

    @property
    def label(self) -> str:
        return f"animation {self.animation!r}" if self.node is None else f"{self.animation} {self.node} {self.path}"

    def to_dict(self) -> dict:
        return {"animation": self.animation, "node": self.node, "path": self.path}


@dataclass
class DiffReport:
    """What :func:`diff_assets` found: matched channels and what is in one file only."""

    channels: list[ChannelDiff]
    only_in_a: list[Missing]
    only_in_b: list[Missing]
    a: str = "A"
    b: str = "B"
    distance: float | None = None
    world: list[WorldDiff] | None = None
    shell: float | None = None
    #: The two assets compared (A, B), for pictures that need their hierarchies.
    assets: tuple = field(default=(), repr=False)
    #: The players the world errors are the largest of (with ``shell``), and the skin's (with ``skin``).
    players: tuple = PLAYERS
    skin: list[SkinDiff] | None = None

    @property
    def skin_max(self) -> float | None:
        """The largest vertex displacement over every mesh and player (None without ``skin``)."""
        if self.skin is None:
            return None
        return max((s.max for s in self.skin), default=0.0)

    @property
    def world_max(self) -> float | None:
        """The largest world-space shell error over every node and player (None without ``shell``)."""
        if self.world is None:
            return None
        return max((w.max for w in self.world), default=0.0)

    def to_dict(self) -> dict:
        """The ``--json`` document: ``channels``, ``only_in_a``, ``only_in_b``, ``ranges_differ``; with a
        shell also ``world`` (per node: ``animation``, ``node``, ``max``, ``p99``, ``at``, ``unit``, the
        ``player`` that gave ``max`` and ``max_by_player``), ``world_max`` (over every node and player),
        ``shell`` and ``players``."""
        document = {
            "channels": [channel.to_dict() for channel in self.channels],
            "only_in_a": [missing.to_dict() for missing in self.only_in_a],
            "only_in_b": [missing.to_dict() for missing in self.only_in_b],
            "ranges_differ": [{"animation": c.animation, "node": c.node, "path": c.path,
                               "a": list(c.ranges[0]), "b": list(c.ranges[1])}
                              for c in self.channels if c.ranges_differ],
        }
        if self.world is not None:
            document["world"] = [w.to_dict() for w in self.world]
            document["world_max"] = float(self.world_max)
            document["shell"] = float(self.shell)
            document["players"] = list(self.players)
        if self.skin is not None:
            document["skin"] = [s.to_dict() for s in self.skin]
            document["skin_max"] = float(self.skin_max)
            document["players"] = list(self.players)
        return document

    def bound(self, channel: ChannelDiff, tolerance: float | None = None,
              tolerance_distance: float | None = None) -> float | None:
        """The gate's bound for ``channel`` in its unit, or None when the channel is not gated.

        Rotations: ``tolerance`` (radians) in degrees; measured at a distance ``D``,
        ``tolerance_distance``, else ``2 D sin(tolerance / 2)`` as ``reduce`` bounds
        a chain end. Translation, scale, weights: ``tolerance_distance``.
        """
        if channel.path == "rotation" and self.distance is None:
            return None if tolerance is None else math.degrees(tolerance)
        if channel.path == "rotation" and tolerance_distance is None and tolerance is not None:
            from .reduce import displacement

            return float(displacement(tolerance, self.distance))
        return tolerance_distance

    def failures(self, tolerance: float | None = None, tolerance_distance: float | None = None,
                 allow_missing: bool = False) -> list[str]:
        """Why the gate fails (empty when it passes): channels over their bound, channels missing.

        With no tolerance at all there is no gate (always empty). A channel or an
        animation in one file only fails it unless ``allow_missing``.
        """
        if tolerance is None and tolerance_distance is None:
            return []
        reasons = []
        if self.world is not None and tolerance_distance is not None and self.world_max > tolerance_distance:
            worst = max(self.world, key=lambda w: w.max)
            reasons.append(f"world {worst.animation} {worst.node}: shell error {worst.max:.7g} at {worst.at:.6g} s "
                           f"in the {worst.player} player exceeds {tolerance_distance:.7g} (shell {self.shell:g})")
        if self.skin is not None and tolerance_distance is not None and self.skin_max > tolerance_distance:
            worst = max(self.skin, key=lambda s: s.max)
            reasons.append(f"skin {worst.animation} {worst.mesh}: vertex {worst.vertex} moves {worst.max:.7g} at "
                           f"{worst.at:.6g} s ({worst.player} player), more than {tolerance_distance:.7g}")
        for channel in self.channels:
            bound = self.bound(channel, tolerance, tolerance_distance)
            if bound is not None and channel.max > bound:
                reasons.append(f"{channel.label}: {_amount(channel.max, channel.unit, 7)} at {channel.at:.6g} s "
                               f"exceeds {_amount(bound, channel.unit, 7)}")
        if not allow_missing:
            reasons += [f"{missing.label}: only in {self.a}" for missing in self.only_in_a]
            reasons += [f"{missing.label}: only in {self.b}" for missing in self.only_in_b]
        return reasons

    def worst(self, count: int = DEFAULTS["plot_channels"], tolerance: float | None = None,
              tolerance_distance: float | None = None) -> list[ChannelDiff]:
        """The ``count`` channels that differ most: by ``max / bound`` where the gate bounds them,
        else the rotations by ``max`` (the other channels when there is no rotation)."""
        bounded = [(c.max / b if b else math.inf, c) for c in self.channels
                   if (b := self.bound(c, tolerance, tolerance_distance)) is not None]
        if not bounded:
            rotations = [c for c in self.channels if c.path == "rotation"] or self.channels
            bounded = [(c.max, c) for c in rotations]
        ranked = sorted(bounded, key=lambda item: -item[0])
        return [channel for _, channel in ranked[:count]]

    def format_table(self) -> str:
        """The report as a table (one row per matched channel), then what is in one file only."""
        headers = ("animation", "node", "path", "max", "mean", "at (s)")
        rows = [(c.animation, c.node, c.path, _amount(c.max, c.unit), _amount(c.mean, c.unit), f"{c.at:.6g}")
                for c in self.channels]
        lines = [f"{self.a} -> {self.b}"]
        if rows:
            widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]

            def line(cells):
                return "  ".join(cell.rjust(w) if i >= 3 else cell.ljust(w)
                                 for i, (cell, w) in enumerate(zip(cells, widths))).rstrip()

            lines.append(line(headers))
            lines.extend(line(row) for row in rows)
        else:
            lines.append("no channel is in both files")
        if self.world is not None:
            lines.append(f"world space, shell {self.shell:g} (file units), the largest of the "
                         f"{' and '.join(self.players)} player{'s' if len(self.players) > 1 else ''}:")
            rows = [(w.animation, w.node, f"{w.max:.4g}", f"{w.p99:.4g}", f"{w.at:.6g}", w.player) for w in self.world]
            headers = ("animation", "node", "max", "p99", "at (s)", "player")
            widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]
            for cells in (headers, *rows):
                lines.append("  ".join(cell.rjust(w) if 2 <= i <= 4 else cell.ljust(w)
                                       for i, (cell, w) in enumerate(zip(cells, widths))).rstrip())
        if self.skin is not None:
            lines.append("meshes as drawn, vertex displacement (file units):")
            rows = [(s.animation, s.mesh, f"{s.max:.4g}", f"{s.p99:.4g}", f"{s.at:.6g}", str(s.vertex), s.player)
                    for s in self.skin]
            headers = ("animation", "mesh", "max", "p99", "at (s)", "vertex", "player")
            widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]
            for cells in (headers, *rows):
                lines.append("  ".join(cell.rjust(w) if 2 <= i <= 5 else cell.ljust(w)
                                       for i, (cell, w) in enumerate(zip(cells, widths))).rstrip())
        lines += [f"only in {self.a}: {missing.label}" for missing in self.only_in_a]
        lines += [f"only in {self.b}: {missing.label}" for missing in self.only_in_b]
        groups: dict[tuple, list[ChannelDiff]] = {}  # one line for an animation whose channels all moved alike
        for c in self.channels:
            if c.ranges_differ:
                groups.setdefault((c.animation, c.ranges), []).append(c)
        for (animation, ((sa, ea), (sb, eb))), members in groups.items():
            count = sum(c.animation == animation for c in self.channels)
            labels = [f"{animation} (all {count} channels)"] if len(members) == count > 1 else [
                c.label for c in members]
            lines += [f"time range differs: {label}: {sa:.9g}-{ea:.9g} s in {self.a}, {sb:.9g}-{eb:.9g} s in {self.b}"
                      for label in labels]
        return "\n".join(lines)

    def summary(self) -> str:
        """One line: channels compared and the largest rotation difference."""
        rotations = [c for c in self.channels if c.path == "rotation"]
        text = f"{len(self.channels)} channel{'s' if len(self.channels) != 1 else ''} compared"
        if rotations:
            worst = max(rotations, key=lambda c: c.max)
            text += (f"; largest rotation difference {_amount(worst.max, worst.unit)} "
                     f"({worst.animation} {worst.node} at {worst.at:.6g} s)")
        if self.world:
            worst = max(self.world, key=lambda w: w.max)
            text += (f"; world shell error max {worst.max:.4g} ({worst.animation} {worst.node} at {worst.at:.6g} s, "
                     f"{worst.player} player), p99 {max(w.p99 for w in self.world):.4g} at shell {self.shell:g}")
        if self.skin:
            worst = max(self.skin, key=lambda s: s.max)
            text += (f"; vertices max {worst.max:.4g} ({worst.animation} {worst.mesh} vertex {worst.vertex} at "
                     f"{worst.at:.6g} s, {worst.player} player)")
        missing = len(self.only_in_a) + len(self.only_in_b)
        if missing:
            text += f"; {missing} in one file only"
        return text


def _amount(value: float, unit: str, digits: int = 4) -> str:
    return f"{value:.{digits}g}°" if unit == "deg" else f"{value:.{digits}g}"


def display_name(path: str | None, fallback: str) -> str:
    """A file's name without its directories (``-`` for stdin), for reports and titles."""
    if not path:
        return fallback
    return path if path == "-" else os.path.basename(path)


# ---------------------------------------------------------------------------
# Matching


def _pair_clips(a: Asset, b: Asset) -> list[tuple[int, int]]:
    """Pairs ``(i, j)`` of clips: by name first, then the remaining ones by index."""
    pairs, used_a, used_b = [], set(), set()
    names_b: dict[str, int] = {}
    for j, clip in enumerate(b.clips):
        names_b.setdefault(clip.name, j)
    for i, clip in enumerate(a.clips):
        j = names_b.get(clip.name)
        if j is not None and j not in used_b:
            pairs.append((i, j))
            used_a.add(i)
            used_b.add(j)
    for i in range(min(len(a.clips), len(b.clips))):
        if i not in used_a and i not in used_b:
            pairs.append((i, i))
            used_a.add(i)
            used_b.add(i)
    return sorted(pairs)


def _channels(clip: Clip, names: dict[str, str] | None = None) -> dict[tuple[str, str], Track]:
    """``(node, path) -> track``, the first of duplicates (glTF forbids two channels with one target).

    ``names`` renames nodes (:func:`node_names`)."""
    channels: dict[tuple[str, str], Track] = {}
    for track in clip.tracks:
        channels.setdefault(((names or {}).get(track.target, track.target), track.path), track)
    return channels


def _unnamed(asset: Asset) -> bool:
    """A CSV without a ``node`` column: its one node is named after the file, not by the file."""
    return asset.format == "csv" and getattr(asset.source, "node", True) is False


def node_names(a: Asset, clip_a: Clip, b: Asset, clip_b: Clip) -> dict[str, str]:
    """B's node names that stand for A's: ``{B's node: A's node}``.

    Nodes match by name, except that a CSV without a ``node`` column (one node,
    named after the file) matches the other file's node when that animation has
    a single node.
    """
    if _unnamed(a) or _unnamed(b):
        targets_a, targets_b = clip_a.targets(), clip_b.targets()
        if len(targets_a) == 1 and len(targets_b) == 1:
            return {targets_b[0]: targets_a[0]}
    return {}


def grid(tracks, fps: float | None = None) -> np.ndarray:
    """The times :func:`diff_assets` compares ``tracks`` at (see the module docstring), shape (m,)."""
    if fps is not None:
        from .resample import frame_times

        return frame_times(min(t.times[0] for t in tracks), max(t.times[-1] for t in tracks), fps)
    keys = np.unique(np.concatenate([t.times for t in tracks]))
    times = np.empty(2 * keys.size - 1)
    times[0::2] = keys
    times[1::2] = 0.5 * (keys[1:] + keys[:-1])
    return times


def compare(tracks_a, tracks_b, times) -> list[np.ndarray]:
    """Play each pair of tracks at ``times`` and measure how far apart they are at each time.

    Parameters
    ----------
    tracks_a, tracks_b : sequence of Track
        Pairs of tracks of the same path and width, each played as its file defines it.
    times : ndarray, shape (m,)

    Returns
    -------
    list of ndarray, each shape (m,)
        Rotations: the geodesic angle in radians (:func:`quatanim.quat.angle`, ``q ≡ -q``);
        other paths: the largest absolute difference of a component.
    """
    from .quat import angle
    from .resample import play_tracks

    times = np.asarray(times, dtype=np.float64)
    found: list[np.ndarray | None] = [None] * len(tracks_a)
    step = max(1, PASS_SAMPLES // max(1, times.size))
    for first in range(0, len(tracks_a), step):  # bounded memory: a few channels per pass on long grids
        played_a = play_tracks(tracks_a[first:first + step], times)
        played_b = play_tracks(tracks_b[first:first + step], times)
        by_shape: dict[tuple[bool, int], list[int]] = {}
        for index, track in enumerate(tracks_a[first:first + step]):
            by_shape.setdefault((track.path == "rotation", played_a[index].shape[1]), []).append(index)
        for (rotation, _), members in by_shape.items():
            a = np.stack([played_a[m] for m in members], axis=1)
            b = np.stack([played_b[m] for m in members], axis=1)
            errors = angle(a, b) if rotation else np.max(np.abs(a - b), axis=-1)
            for column, m in enumerate(members):
                found[first + m] = errors[:, column]
    return found


# ---------------------------------------------------------------------------
# The comparison


def diff_assets(a: Asset, b: Asset, fps: float | None = DEFAULTS["fps"],
                distance: float | None = DEFAULTS["distance"], shell: float | None = DEFAULTS["shell"],
                player: str = DEFAULTS["player"], skin: bool = DEFAULTS["skin"]) -> DiffReport:
    """Compare two assets channel by channel, as they are played.

    Parameters
    ----------
    a, b : Asset
        Any readers' results (:func:`quatanim.io.load`); ``a`` is the reference.
    fps : float, optional
        Compare at frame times ``start + k/fps`` over both files' time range
        instead of at every key time and midpoint.
    distance : float, optional
        Measure rotations as the displacement of a point ``distance`` beyond the
        end of each joint's chain (file units), as ``reduce --distance`` does.
    shell : float, optional
        Also measure every node's world transform (and every BVH End Site) in both
        files: the largest displacement of a point at ``shell`` from the joint
        (:func:`quatanim.skeleton.shell_error`, exact over the whole sphere), at every
        key time of either file, the midpoints between them and, with ``fps``, the
        frames (:attr:`DiffReport.world`). Each file is composed on its own hierarchy
        (a file without one, CSV, on the other's); nodes are matched by name.
    player : {"normalised", "three", "both"}
        How both files are played for ``shell`` and ``skin`` (:mod:`quatanim.skeleton`): the glTF
        specification's normalised slerp, three.js r187 (quaternions as decoded), or both,
        each error the larger of the two.
    skin : bool
        Also draw every vertex of every mesh (skinned or rigid) with both animations, on the same grid,
        with each player (:attr:`DiffReport.skin`, :func:`quatanim.skinning.skin_errors`). The meshes
        are A's (B's when A has none); the joints are matched by name in B's hierarchy, so a file whose
        mesh was re-encoded is measured on its animation.

    Returns
    -------
    DiffReport
        Channels in A's order (animations, then tracks), then what is in one
        file only.

    Raises
    ------
    InputError
        ``fps`` or ``distance`` not finite and positive, an unknown ``player``; a channel whose
        values have a different number of components in the two files (morph weights).
    """
    from .skeleton import chain_levers, displacement, skeleton_of

    if player not in DIFF_PLAYERS:
        raise InputError(f"unknown player {player!r}; expected one of {', '.join(DIFF_PLAYERS)}")
    players = PLAYERS if player == "both" else (player,)
    for name, value in (("fps", fps), ("distance", distance), ("shell", shell)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InputError(f"expected `{name}` to be finite and positive, got {value!r}")
    name_a, name_b = display_name(a.path, "A"), display_name(b.path, "B")
    if name_a == name_b:
        name_a, name_b = a.path or "A", b.path or "B"
    skeleton_asset = None
    if distance is not None:
        skeleton_asset = a if skeleton_of(a) is not None or skeleton_of(b) is None else b
        skeleton = skeleton_of(skeleton_asset)
    channels: list[ChannelDiff] = []
    only_a: list[Missing] = []
    only_b: list[Missing] = []
    pairs = _pair_clips(a, b)
    paired_a, paired_b = {i for i, _ in pairs}, {j for _, j in pairs}
    only_a += [Missing(clip.name) for i, clip in enumerate(a.clips) if i not in paired_a]
    only_b += [Missing(clip.name) for j, clip in enumerate(b.clips) if j not in paired_b]
    for i, j in pairs:
        clip_a, clip_b = a.clips[i], b.clips[j]
        tracks_a, tracks_b = _channels(clip_a), _channels(clip_b, node_names(a, clip_a, b, clip_b))
        only_a += [Missing(clip_a.name, *key) for key in tracks_a if key not in tracks_b]
        only_b += [Missing(clip_a.name, *key) for key in tracks_b if key not in tracks_a]
        keys = [key for key in tracks_a if key in tracks_b]
        if not keys:
            continue
        for key in keys:
            width_a, width_b = tracks_a[key].values.shape[1], tracks_b[key].values.shape[1]
            if width_a != width_b:
                raise InputError(f"animation {clip_a.name!r} node {key[0]!r} {key[1]}: {width_a} components in "
                                 f"{name_a}, {width_b} in {name_b}; expected the same number to compare them")
        levers = {}
        if distance is not None:
            clip = clip_a if skeleton_asset is a else clip_b
            levers = chain_levers(clip, distance, skeleton)
        times = grid([tracks_a[k] for k in keys] + [tracks_b[k] for k in keys], fps)
        compared = compare([tracks_a[k] for k in keys], [tracks_b[k] for k in keys], times)
        found = dict(zip(keys, compared))
        for key in keys:
            node, path = key
            errors, unit, lever = found[key], UNITS[path], None
            if path == "rotation":
                if distance is not None:
                    lever = levers.get(node, float(distance))
                    errors, unit = displacement(errors, lever), DISTANCE_UNIT
                else:
                    errors = np.degrees(errors)
            worst = int(np.argmax(errors))
            channels.append(ChannelDiff(clip_a.name, node, path, float(errors[worst]), float(np.mean(errors)),
                                        float(times[worst]), unit, tracks_a[key], tracks_b[key], times, errors,
                                        lever))
    world = None if shell is None else _world(a, b, pairs, fps, float(shell), players)
    skins = _skin(a, b, pairs, fps, players) if skin else None
    return DiffReport(channels, only_a, only_b, name_a, name_b, distance, world, shell, (a, b), players, skins)


def _world(a: Asset, b: Asset, pairs, fps: float | None, shell: float, players=PLAYERS) -> list[WorldDiff]:
    """Per paired animation and shared node: the shell error over the world grid (see :func:`diff_assets`)."""
    from .skeleton import skeleton_of, world_errors

    skeleton_a, skeleton_b = skeleton_of(a), skeleton_of(b)
    if skeleton_a is None and skeleton_b is None:
        raise InputError("a world-space comparison (shell) needs a node hierarchy (glTF nodes, a BVH skeleton); "
                         f"neither {a.path or 'A'} nor {b.path or 'B'} has one (CSV)")
    skeleton_a, skeleton_b = skeleton_a or skeleton_b, skeleton_b or skeleton_a
    found = []
    for i, j in pairs:
        clip_a, clip_b = a.clips[i], b.clips[j]
        animated = [t for t in (*clip_a.tracks, *clip_b.tracks) if t.path in ("rotation", "translation", "scale")]
        if not animated:
            continue
        times = grid(animated)
        if fps is not None:
            times = np.union1d(times, grid(animated, fps))
        by_player = {}
        for player in players:
            names, by_player[player] = world_errors(skeleton_a, clip_a, skeleton_b, clip_b, times, shell,
                                                    player=player)
        errors = np.max(np.stack(list(by_player.values())), axis=0)
        for column, node in enumerate(names):
            series = errors[:, column]
            worst = int(np.argmax(series))
            largest = {player: float(found_by[:, column].max(initial=0.0)) for player, found_by in by_player.items()}
            found.append(WorldDiff(clip_a.name, node, float(series[worst]), float(np.percentile(series, 99)),
                                   float(times[worst]), times, series, player=max(largest, key=largest.get),
                                   by_player=largest))
    return found


def _skin(a: Asset, b: Asset, pairs, fps: float | None, players=None) -> list[SkinDiff]:
    """Per paired animation and mesh: the vertex displacement over the world grid (see :func:`diff_assets`)."""
    from .skeleton import skeleton_of
    from .skinning import meshes_of, skin_errors

    meshes = meshes_of(a) or meshes_of(b)
    if not meshes:
        raise InputError(f"--skin draws the meshes of the files; neither {a.path or 'A'} nor {b.path or 'B'} has a "
                         "mesh (expected a glTF with a mesh on a node: skinned or under an animated node)")
    skeleton_a, skeleton_b = skeleton_of(a), skeleton_of(b)
    if skeleton_a is None or skeleton_b is None:
        raise InputError("--skin needs both files' node hierarchies; expected two glTF files (a BVH or CSV has no "
                         "mesh to match)")
    players = tuple(players) if players else PLAYERS
    found = []
    for i, j in pairs:
        clip_a, clip_b = a.clips[i], b.clips[j]
        animated = [t for t in (*clip_a.tracks, *clip_b.tracks) if t.path in ("rotation", "translation", "scale",
                                                                            "weights")]
        if not animated:
            continue
        times = grid(animated)
        if fps is not None:
            times = np.union1d(times, grid(animated, fps))
        for mesh in meshes:
            best, p99 = None, 0.0
            for player in players:  # the max over the players, and so is the p99
                errors = skin_errors(skeleton_a, clip_a, skeleton_b, clip_b, mesh, times, player)
                flat = int(np.argmax(errors))
                worst = float(errors.ravel()[flat])
                p99 = max(p99, float(np.percentile(errors, 99)))
                if best is None or worst > best.max:
                    t, v = np.unravel_index(flat, errors.shape)
                    best = SkinDiff(clip_a.name, mesh.name, worst, 0.0, float(times[t]), int(v), player, times,
                                    errors.max(axis=1))
            best.p99 = p99
            found.append(best)
    return found
