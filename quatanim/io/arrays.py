"""Frames as NumPy arrays (``.npy``) and as self-describing JSON (``.json``).

Both writers take the clips of an asset that were resampled
(``clip.meta["resampled"]``), or every clip when none was (keys written as
they are), and lay each clip out as *rows*: for each node (in order of first
appearance), its key or frame times and the values of its channels. This
module also provides that layout to the CSV writer (:func:`clip_rows`).

``.npy``
    One array for one clip: ``(frames, nodes, 4)`` quaternions ``(w, x, y, z)``,
    or ``(frames, nodes, 4, 4)`` transforms ``T·R·S`` with ``matrices=True``
    (column vectors, ``v' = M v``, ``M[..., row, column]``). Nodes are in
    order of first appearance (the CSV ``node`` column's order, glTF
    channel order); a node without a rotation (or translation, scale) channel
    keeps its rest value there: the ``rest`` pose its tracks' ``meta`` carry
    (glTF node TRS, BVH joint offset), identity when they carry none. All nodes must share one time grid (resampled
    clips always do) and exactly one clip must be written: for a glTF file
    with several animations choose one with ``--animation`` or write ``.json``.

``.json``
    A document any language can read without knowing quatanim::

        {
          "format": "quatanim-frames",
          "version": 1,
          "source": "samples/rig.csv",
          "conventions": {...},
          "clips": [
            {
              "name": "rig",
              "resampled": true, "fps": 30.0, "method": "slerp",
              "length_units": "Meters",           (an OptiTrack Motive input's, when it says)
              "times": [0.0, 0.0333, ...],
              "tracks": [
                {"node": "hip", "path": "rotation", "values": [[w, x, y, z], ...]},
                {"node": "hip", "path": "translation", "values": [[x, y, z], ...]},
                ...
              ]
            }
          ]
        }

    ``times`` is per clip when all its tracks share them (always after
    resampling), otherwise per track. With ``matrices=True`` each node has one
    track with ``"path": "matrix"`` and ``values`` of shape ``(frames, 4, 4)``
    (nested row lists). Floats are written in the shortest form that reads
    back as the same float64.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import IgnoredDataWarning, InputError
from ..track import Asset, Clip
from .atomic import open_output

#: Channels written, their width and the value of a node that lacks one.
CHANNELS = {
    "rotation": (4, np.array([1.0, 0.0, 0.0, 0.0])),
    "translation": (3, np.zeros(3)),
    "scale": (3, np.ones(3)),
}

JSON_FORMAT = "quatanim-frames"
JSON_VERSION = 1
JSON_CONVENTIONS = {
    "time": "seconds",
    "rotation": "unit quaternion [w, x, y, z]: scalar first, Hamilton product, active rotation",
    "matrix": "4x4 transform T*R*S as a list of rows (values[frame][row][column]), column vectors v' = M v",
}


def written_clips(asset: Asset) -> list[Clip]:
    """The clips a writer writes: the resampled ones, or all when none was resampled."""
    resampled = [clip for clip in asset.clips if clip.meta.get("resampled")]
    clips = resampled or list(asset.clips)
    if not clips:
        raise InputError("there are no animations to write; expected at least one clip", asset.path)
    return clips


@dataclass
class Rows:
    """A clip laid out as rows: one row per node and time, in time order, nodes in first-appearance order.

    Attributes
    ----------
    times : ndarray, shape (rows,)
    codes : ndarray of int, shape (rows,)
        Node of each row, an index into ``targets``.
    targets : list of str
    channels : dict of str to ndarray, shape (rows, k)
        ``rotation``, ``translation``, ``scale`` values; NaN where the row's
        node has no such channel.
    grid : ndarray, shape (frames,), or None
        The shared time grid when every node has the same times.
    rest : dict of str to ndarray, shape (nodes, k)
        Per node, the value of each channel it lacks: ``track.meta["rest"]``
        (a glTF node's own TRS, a BVH joint's offset), else identity.
    """

    times: np.ndarray
    codes: np.ndarray
    targets: list[str]
    channels: dict[str, np.ndarray]
    grid: np.ndarray | None
    rest: dict[str, np.ndarray] | None = None

    @property
    def count(self) -> int:
        return self.times.size

    def has(self, path: str) -> bool:
        return path in self.channels and not np.isnan(self.channels[path]).all()

    def channel(self, path: str) -> np.ndarray:
        """``(rows, k)`` values of ``path``, NaN where missing (all NaN if no node has it)."""
        width, _ = CHANNELS[path]
        if path in self.channels:
            return self.channels[path]
        return np.full((self.count, width), np.nan)

    def filled(self, path: str) -> np.ndarray:
        """``(rows, k)`` values of ``path`` with missing ones replaced by the node's rest value."""
        _, default = CHANNELS[path]
        values = self.channel(path)
        fill = self.rest[path][self.codes] if self.rest is not None and path in self.rest else default
        return np.where(np.isnan(values), fill, values)

    def node_column(self) -> list[str]:
        return np.array(self.targets, dtype=object)[self.codes].tolist()

    def matrices(self) -> np.ndarray:
        """``(rows, 4, 4)`` transforms ``T·R·S`` (missing channels keep the node's rest value)."""
        from ..convert import to_transform

        return to_transform(self.filled("translation"), self.filled("rotation"), self.filled("scale"))

    def frames(self, path: str) -> np.ndarray:
        """``(frames, nodes, k)`` values of ``path`` on the shared grid, rest values where missing."""
        width, _ = CHANNELS[path]
        return self._by_frame(self.filled(path))

    def frame_matrices(self) -> np.ndarray:
        """``(frames, nodes, 4, 4)`` transforms on the shared grid."""
        return self._by_frame(self.matrices())

    def _by_frame(self, values: np.ndarray) -> np.ndarray:
        if self.grid is None:
            raise InputError("the nodes have different key times; expected one time grid (resample first)")
        # Rows are sorted by time with nodes in order inside each frame.
        return values.reshape((self.grid.size, len(self.targets)) + values.shape[1:])


def clip_rows(clip: Clip, asset: Asset | None = None) -> Rows:
    """Lay out ``clip`` as :class:`Rows` (see there).

    Raises
    ------
    InputError
        When the channels of one node have different key times (a CSV row
        holds all channels of a node at one time), or a node has two channels
        of the same kind.
    """
    where = asset.path if asset is not None else None
    targets = clip.targets()
    per_target: dict[str, dict[str, np.ndarray]] = {target: {} for target in targets}
    times_of: dict[str, np.ndarray] = {}
    rest_of: dict[str, dict] = {}
    skipped = []
    for track in clip.tracks:
        if track.path not in CHANNELS:
            skipped.append(f"{track.target}/{track.path}")
            continue
        if isinstance(track.meta.get("rest"), dict):
            rest_of.setdefault(track.target, track.meta["rest"])
        channels = per_target[track.target]
        if track.path in channels:
            raise InputError(
                f"clip {clip.name!r} animates the {track.path} of node {track.target!r} twice; "
                "expected one channel per node and path",
                where,
            )
        if track.target in times_of and not np.array_equal(times_of[track.target], track.times):
            raise InputError(
                f"clip {clip.name!r}: the channels of node {track.target!r} have different key times; "
                "expected one set of times per node (resample the clip first, e.g. --fps 30)",
                where,
            )
        times_of[track.target] = track.times
        channels[track.path] = track.values
    if skipped:
        warnings.warn(
            f"{where or clip.name}: ignoring {', '.join(skipped)}; only rotation, translation and scale are written",
            IgnoredDataWarning,
            stacklevel=3,
        )
    targets = [target for target in targets if target in times_of]
    if not targets:
        raise InputError(f"clip {clip.name!r} has no rotation, translation or scale channel to write", where)

    times = np.concatenate([times_of[target] for target in targets])
    codes = np.concatenate([np.full(times_of[target].size, code) for code, target in enumerate(targets)])
    order = np.argsort(times, kind="stable")
    channels = {}
    for path, (width, _) in CHANNELS.items():
        if not any(path in per_target[target] for target in targets):
            continue
        parts = [per_target[target].get(path, np.full((times_of[target].size, width), np.nan)) for target in targets]
        channels[path] = np.concatenate(parts)[order]
    first = times_of[targets[0]]
    shared = all(np.array_equal(times_of[target], first) for target in targets)
    rest = {path: np.stack([np.asarray(rest_of.get(target, {}).get(path, default), dtype=np.float64)
                            for target in targets])
            for path, (_, default) in CHANNELS.items()}
    return Rows(times[order], codes[order], targets, channels, first if shared else None, rest)


def _single_clip(asset: Asset) -> Clip:
    clips = written_clips(asset)
    if len(clips) > 1:
        names = ", ".join(f"{clip.meta.get('index', k)} ({clip.name!r})" for k, clip in enumerate(clips))
        raise InputError(
            f".npy holds the frames of one animation, but {len(clips)} are to be written ({names}); "
            "expected one: choose it with --animation NAME|INDEX, or write .json or .csv",
            asset.path,
        )
    return clips[0]


def _frames(clip: Clip, asset: Asset) -> Rows:
    rows = clip_rows(clip, asset)
    if rows.grid is None:
        raise InputError(
            f"clip {clip.name!r}: its nodes have different key times; expected one time grid for "
            ".npy frames (resample it, e.g. --fps 30)",
            asset.path,
        )
    return rows


def _array(asset: Asset, matrices: bool) -> np.ndarray:
    rows = _frames(_single_clip(asset), asset)
    return rows.frame_matrices() if matrices else rows.frames("rotation")


def _document(asset: Asset, matrices: bool) -> dict:
    clips = []
    for clip in written_clips(asset):
        rows = clip_rows(clip, asset)
        entry: dict = {"name": clip.name}
        for key in ("index", "resampled", "fps", "method", "loop", "length_units"):
            value = clip.meta.get(key)
            if isinstance(value, (bool, int, float, str)):
                entry[key] = value
        tracks = []
        shared = rows.grid is not None
        transforms = rows.matrices() if matrices else None
        if shared:
            entry["times"] = rows.grid.tolist()
        for code, target in enumerate(rows.targets):
            mine = rows.codes == code
            times = rows.times[mine]
            if matrices:
                items = [("matrix", transforms[mine])]
            else:
                items = [(path, rows.channels[path][mine]) for path in CHANNELS
                         if path in rows.channels and not np.isnan(rows.channels[path][mine]).any()]
            for path, values in items:
                track = {"node": target, "path": path}
                if not shared:
                    track["times"] = times.tolist()
                track["values"] = values.tolist()
                tracks.append(track)
        entry["tracks"] = tracks
        clips.append(entry)
    return {
        "format": JSON_FORMAT,
        "version": JSON_VERSION,
        "source": asset.path,
        "conventions": JSON_CONVENTIONS,
        "clips": clips,
    }


def write(asset: Asset, path: str, fmt: str = "npy", matrices: bool = False, overwrite: bool = False,
          inputs: Sequence[str] = (), **ignored) -> None:
    """Write an asset's frames as ``.npy`` (``fmt="npy"``) or JSON (``fmt="json"``); see the module docstring.

    Everything is computed before the output is opened, so a refused asset
    leaves no file behind.
    """
    if fmt == "npy":
        array = np.ascontiguousarray(_array(asset, matrices), dtype="<f8")
        with open_output(path, "wb", inputs=inputs, overwrite=overwrite) as stream:
            np.save(stream, array, allow_pickle=False)
    elif fmt == "json":
        text = json.dumps(_document(asset, matrices), separators=(",", ":"), allow_nan=False)
        with open_output(path, "w", inputs=inputs, overwrite=overwrite) as stream:
            stream.write(text)
            stream.write("\n")
    else:
        raise InputError(f"unknown array format {fmt!r}; expected npy or json", path)
