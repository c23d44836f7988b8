"""Tracks and clips: the keyframe data every reader produces and every writer consumes.

A :class:`Track` is one animated property of one node: key ``times`` ``(n,)``
and ``values`` ``(n, k)`` (rotations are ``(w, x, y, z)``, ``k = 4``), with the
interpolation the keys are meant to be played with, in glTF's vocabulary:
``STEP``, ``LINEAR`` (slerp for rotations) or ``CUBICSPLINE`` (Hermite, with
``in_tangents`` and ``out_tangents``). A :class:`Clip` is a named list of
tracks: one glTF animation, or all tracks of a CSV file.

Tracks are validated once, on creation; code downstream trusts them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .errors import InputError

#: Target paths and the number of components of each value (``weights`` and ``pointer`` vary).
#: ``pointer`` is a glTF ``KHR_animation_pointer`` channel to a float or vector property
#: (``target`` is the JSON pointer): resampled component-wise like translation.
PATH_WIDTHS = {"rotation": 4, "translation": 3, "scale": 3, "weights": None, "pointer": None}

INTERPOLATIONS = ("STEP", "LINEAR", "CUBICSPLINE")


@dataclass(frozen=True, eq=False)
class Track:
    """One animated property of one node.

    Parameters
    ----------
    target : str
        The node's name (CSV ``node`` column, glTF node name).
    path : {"rotation", "translation", "scale", "weights", "pointer"}
    times : array_like, shape (n,)
        Strictly increasing, finite key times in seconds.
    values : array_like, shape (n, k)
        Key values; rotations as ``(w, x, y, z)``.
    interpolation : {"STEP", "LINEAR", "CUBICSPLINE"}
    in_tangents, out_tangents : array_like, shape (n, k), optional
        Required for ``CUBICSPLINE`` (glTF's ``a_k`` and ``b_k``, per second).
    where : str, optional
        Where the track came from, for error messages (``"walk.csv"``,
        ``"animations[0].channels[3]"``).
    meta : dict
        Reader-specific data (glTF node, channel and sampler indices).

    Raises
    ------
    InputError
        An unknown path or interpolation; times that are not finite and strictly increasing;
        values or tangents of the wrong shape, or not finite; ``CUBICSPLINE`` without tangents.

    Examples
    --------
    >>> track = Track("hip", "rotation", [0.0, 0.5, 1.0], [[1, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]])
    >>> track.values.shape, track.interpolation, track.duration
    ((3, 4), 'LINEAR', (0.0, 1.0))
    >>> Track("hip", "rotation", [0.0, 0.0], [[1, 0, 0, 0]] * 2)
    Traceback (most recent call last):
    ...
    quatanim.errors.InputError: expected `times` to be strictly increasing, got 0.0 after 0.0 at key 1
    """

    target: str
    path: str
    times: np.ndarray
    values: np.ndarray
    interpolation: str = "LINEAR"
    in_tangents: np.ndarray | None = None
    out_tangents: np.ndarray | None = None
    where: str | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        where = self.where
        if self.path not in PATH_WIDTHS:
            raise InputError(f"unknown target path {self.path!r}; expected one of {', '.join(PATH_WIDTHS)}", where)
        if self.interpolation not in INTERPOLATIONS:
            raise InputError(
                f"unknown interpolation {self.interpolation!r}; expected one of {', '.join(INTERPOLATIONS)}", where
            )
        times = np.asarray(self.times, dtype=np.float64)
        values = np.asarray(self.values, dtype=np.float64)
        if times.ndim != 1 or times.size == 0:
            raise InputError(f"expected `times` to have shape (n,) with n >= 1, got {times.shape}", where)
        if values.ndim == 1:
            values = values[:, None]
        if values.ndim != 2 or values.shape[0] != times.size:
            raise InputError(f"expected `values` to have shape ({times.size}, k), got {values.shape}", where)
        width = PATH_WIDTHS[self.path]
        if width is not None and values.shape[1] != width:
            raise InputError(f"expected {width} components for {self.path}, got {values.shape[1]}", where)
        check_times(times, where=where)
        check_finite(values, "values", where=where)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)
        if self.interpolation == "CUBICSPLINE":
            for name in ("in_tangents", "out_tangents"):
                tangents = getattr(self, name)
                if tangents is None:
                    raise InputError(f"CUBICSPLINE needs `{name}`", where)
                tangents = np.asarray(tangents, dtype=np.float64).reshape(values.shape)
                check_finite(tangents, name, where=where)
                object.__setattr__(self, name, tangents)

    @property
    def duration(self) -> tuple[float, float]:
        """``(first, last)`` key time."""
        return float(self.times[0]), float(self.times[-1])

    def replace(self, **changes) -> "Track":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)


@dataclass(frozen=True, eq=False)
class Clip:
    """A named set of tracks played together (a glTF animation, a CSV file).

    Parameters
    ----------
    name : str
        The animation's name (glTF ``animations[i].name``, or ``animation<i>``; a CSV file's stem).
    tracks : list of Track
        Its tracks, in file order; several may share a target (one per path).
    meta : dict
        Reader- and writer-specific data (``resampled``, ``fps``, glTF indices).

    Examples
    --------
    >>> clip = Clip("wave", [Track("arm", "rotation", [0.0, 2.0], [[1, 0, 0, 0]] * 2),
    ...                      Track("arm", "translation", [0.5, 1.0], [[0, 0, 0]] * 2)])
    >>> clip.time_range, clip.targets()
    ((0.0, 2.0), ['arm'])
    """

    name: str
    tracks: list[Track]
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def time_range(self) -> tuple[float, float]:
        """First and last key time over all tracks."""
        if not self.tracks:
            return 0.0, 0.0
        return float(min(t.times[0] for t in self.tracks)), float(max(t.times[-1] for t in self.tracks))

    def targets(self) -> list[str]:
        """Target names in order of first appearance."""
        return list(dict.fromkeys(t.target for t in self.tracks))


def check_times(times: np.ndarray, name: str = "times", where: str | None = None) -> None:
    """Raise unless ``times`` is finite and strictly increasing."""
    if not np.all(np.isfinite(times)):
        index = int(np.argmax(~np.isfinite(times)))
        raise InputError(f"expected `{name}` to be finite, got {float(times[index])} at key {index}", where)
    steps = np.diff(times)
    if np.any(steps <= 0):
        index = int(np.argmax(steps <= 0)) + 1
        raise InputError(
            f"expected `{name}` to be strictly increasing, got {float(times[index])!r} after {float(times[index - 1])!r} at key {index}",
            where,
        )


def check_finite(values: np.ndarray, name: str = "values", where: str | None = None) -> None:
    """Raise unless every entry of ``values`` is finite."""
    if not np.all(np.isfinite(values)):
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(values))[0])
        raise InputError(f"expected `{name}` to be finite, got {values[index]} at index {index}", where)


@dataclass(frozen=True, eq=False)
class Asset:
    """Everything a reader got from one input file.

    Parameters
    ----------
    clips : list of Clip
        glTF: one per animation; CSV and BVH: one.
    path : str or None
        The file it came from (``"-"`` for stdin).
    format : str
        ``"csv"``, ``"gltf"``, ``"glb"`` or ``"bvh"``.
    source : object
        The format's own document, kept so a writer can preserve everything
        quatanim does not touch (a :class:`quatanim.io.gltf.GltfSource` holding the JSON for glTF, the
        column layout for CSV, the skeleton for BVH).

    Examples
    --------
    >>> import quatanim
    >>> asset = quatanim.load("samples/rig.glb")
    >>> asset.format, [clip.name for clip in asset.clips]
    ('glb', ['walk', 'idle'])
    >>> made = Asset([Clip("idle", [Track("root", "rotation", [0.0], [[1, 0, 0, 0]])])], "idle.csv", "csv")
    >>> quatanim.save(made, "idle.csv")
    >>> open("idle.csv").read().splitlines()
    ['node,time,w,x,y,z', 'root,0.0,1.0,0.0,0.0,0.0']
    """

    clips: list[Clip]
    path: str | None
    format: str
    source: Any = None


def select_clips(asset: Asset, animations) -> list[int]:
    """Indices of the clips named or numbered in ``animations`` (all when empty).

    Each entry is a clip name or a decimal index; an unknown one raises
    :class:`~quatanim.errors.InputError` listing what the file has.
    """
    if not animations:
        return list(range(len(asset.clips)))
    chosen = []
    names = [clip.name for clip in asset.clips]
    for item in animations:
        item = str(item)
        if item in names:
            index = names.index(item)
        elif item.isdigit() and int(item) < len(asset.clips):
            index = int(item)
        else:
            available = ", ".join(f"{i} ({n!r})" for i, n in enumerate(names)) or "none"
            raise InputError(f"no animation {item!r}; the file has: {available}", asset.path)
        if index not in chosen:
            chosen.append(index)
    return chosen
