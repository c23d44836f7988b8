"""The rotation keys of any keyframe file as a ``convert`` table.

``quatanim convert quat-to-euler`` and ``quat-to-matrix`` read a CSV table of
quaternions (:func:`quatanim.io.csv.read_quats`) or any keyframe file
:func:`quatanim.io.load` reads by suffix (``.bvh``, ``.gltf``, ``.glb``).
:func:`rotation_table` lays out an asset's rotation tracks as table rows::

    animation,node,time,w,x,y,z        (animation only when the file has several clips)
    walk,Hips,0.0,0.9961946980917455,...

Rows are per clip (in file order), in time order within a clip, and at one
time in track order (glTF channel order, BVH joint order). Translation and
scale tracks are not part of the table (their keys need not share the
rotation's times). Each track is one node of the table, so continuous Euler
unwrapping follows each track on its own. Rows are located in messages by
their file line where the reader recorded one per key (BVH, CSV:
``meta["rows"]``), else by track and key (``rig.glb: animations[0].channels[1]
key 4``).
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import InputError
from ..quat import normalize
from ..track import Asset
from .csv import Table, display_name, read_quats

#: Suffixes read as keyframe files rather than as CSV tables.
KEYFRAME_SUFFIXES = (".bvh", ".gltf", ".glb", ".usd", ".usda", ".usdc", ".usdz")


def rotation_table(asset: Asset) -> Table:
    """Lay out the rotation tracks of ``asset`` as a :class:`~quatanim.io.csv.Table`.

    Parameters
    ----------
    asset : Asset
        Any reader's result.

    Returns
    -------
    Table
        ``values`` ``(n, 4)``: the keys of every rotation track of every clip,
        normalised (glTF stores quantised and float32 keys slightly off unit
        length; ``quatanim check`` is the place to report them);
        ``passthrough``: ``animation`` (when ``asset`` has more than one clip),
        ``node`` (the track's target) and ``time`` (float seconds).

    Raises
    ------
    InputError
        When the asset has no rotation track.

    Examples
    --------
    >>> from quatanim.track import Asset, Clip, Track
    >>> track = Track("hip", "rotation", [0.0, 1.0], [[1, 0, 0, 0], [0, 1, 0, 0]])
    >>> table = rotation_table(Asset([Clip("walk", [track])], "walk.bvh", "bvh"))
    >>> [name for name, _ in table.passthrough], table.values.shape
    (['node', 'time'], (2, 4))
    """
    name = display_name(asset.path) if asset.path is not None else "<asset>"
    tracks = [(number, clip, track) for number, clip in enumerate(asset.clips)
              for track in clip.tracks if track.path == "rotation"]
    if not tracks:
        raise InputError("has no rotation tracks; expected at least one animated rotation to convert", name)

    counts = np.array([track.times.size for _, _, track in tracks])
    codes = np.repeat(np.arange(len(tracks)), counts)
    times = np.concatenate([track.times for _, _, track in tracks])
    # Clips stay in file order; inside a clip, rows go by time, then by track.
    order = np.lexsort((codes, times, np.repeat([number for number, _, _ in tracks], counts)))
    keys = (np.arange(codes.size) - np.repeat(np.cumsum(counts) - counts, counts))[order]
    rows = [track.meta.get("rows") for _, _, track in tracks]
    lines = None
    if all(r is not None and len(r) == track.times.size for r, (_, _, track) in zip(rows, tracks)):
        lines = np.concatenate([np.asarray(r, dtype=np.int64) for r in rows])[order]

    passthrough: list[tuple[str, object]] = []
    if len(asset.clips) > 1:
        clip_names = np.array([clip.name for _, clip, _ in tracks], dtype=object)
        passthrough.append(("animation", clip_names[codes[order]].tolist()))
    targets = np.array([track.target for _, _, track in tracks], dtype=object)
    passthrough.append(("node", targets[codes[order]].tolist()))
    passthrough.append(("time", times[order]))
    return Table(
        name=name,
        lines=lines,
        passthrough=passthrough,
        values=normalize(np.concatenate([track.values for _, _, track in tracks])[order]),
        nodes=codes[order],
        node_names=targets.tolist(),
        keys=keys,
        places=[track.where or track.target for _, _, track in tracks],
    )


def read_rotations(path: str, transform: bool = False, columns=None) -> Table:
    """Read quaternions for ``convert``: a CSV table, or the rotation tracks of a keyframe file.

    ``.bvh``, ``.gltf``, ``.glb`` and USD files, and CSV files that are OptiTrack
    Motive exports (by their first line, :func:`quatanim.io.is_motive`),
    are read with :func:`quatanim.io.load` and laid out by
    :func:`rotation_table`; any other path (``-`` included) is a CSV table read
    by :func:`~quatanim.io.csv.read_quats` (``transform`` and ``columns`` as there).
    """
    from . import file_is_motive, load

    if path != "-" and (os.path.splitext(path)[1].lower() in KEYFRAME_SUFFIXES or file_is_motive(path)):
        return rotation_table(load(path))
    return read_quats(path, transform=transform, columns=columns)
