"""The bound at the mesh: ``compress --shell skin``, per-node bounds, and the check of the file as drawn.

:func:`node_bounds` turns the command's options into what :func:`quatanim.compress.compress_asset`
takes per node: ``shell_for`` (node -> shell radius) and ``error_for`` (node -> bound).

- ``--shell skin``: the radius of each node is the farthest vertex it moves, in its frame
  (:func:`quatanim.skinning.skin_bounds`: ``max |IBM_j · v|`` over the vertices a joint influences,
  ``max |v|`` for a rigid mesh, 0 for a node that moves none), and its bound is ``E`` times its share
  (``1 / max(1, s)`` for weight sums ``s`` above 1). The proof that every drawn vertex then stays within
  ``E`` is in :func:`~quatanim.skinning.skin_bounds`; ``compress`` keeps morph weight tracks as stored, so
  the weights take no part of ``E`` and the joints all of it. A vertex that several joints move is
  bounded by the weighted mean of their bounds (``Σ_j w_j E_j``), so ``--error-for`` on a hand bounds the
  vertices the hand moves alone, and those it shares with the forearm in proportion.
- ``--error-for PATTERN=E`` / ``--shell-for PATTERN=D``: the nodes a glob matches (first match wins) take
  ``E`` / ``D`` (with ``--shell skin``, ``D`` replaces the mesh's radius; ``E`` is then scaled by the
  share too).

:func:`skin_check` measures the written file once at the mesh: every vertex skinned on the grid (every
key time of both files and three points between each two) with both players, against the input.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["node_bounds", "skin_check", "summary", "INNER_POINTS"]

#: Points between two key times where :func:`skin_check` skins the vertices.
INNER_POINTS = 3


def node_bounds(asset, error: float, shell, error_for: dict | None = None, shell_for: dict | None = None):
    """``(error_for, shell_for, bounds)`` for :func:`~quatanim.compress.compress_asset` (see the module docstring).

    ``shell`` is a length or ``"skin"``; ``error_for`` / ``shell_for`` are the user's, resolved to node
    names. ``bounds`` is the :class:`~quatanim.skinning.SkinBounds` with ``"skin"`` (else None).

    Raises
    ------
    UsageError
        ``shell="skin"`` on a file that draws no mesh.
    """
    from ..choices import SKIN_SHELL
    from ..errors import NoMeshError
    from ..skeleton import skeleton_of
    from ..skinning import meshes_of, skin_bounds

    error_for, shell_for = dict(error_for or {}), dict(shell_for or {})
    if shell != SKIN_SHELL:
        return error_for, shell_for, None
    meshes = meshes_of(asset)
    if not meshes:
        raise NoMeshError(asset.path or "-")
    skeleton = skeleton_of(asset)
    bounds = skin_bounds(skeleton, meshes, asset.clips, asset.path)
    shells = {**bounds.radii, **shell_for}
    errors = {name: error_for.get(name, error) * share for name, share in bounds.errors(1.0).items()}
    return errors, shells, bounds


def skin_check(source, written, animations=None) -> dict:
    """The largest vertex displacement of ``written`` against ``source``, as drawn by both players.

    Returns ``{"skin_max", "mesh", "animation", "player", "vertex", "at"}`` (file units), measured on every
    mesh of ``source`` and every animation both files have (``animations``: the indices to check).
    """
    from ..choices import PLAYERS
    from ..skeleton import skeleton_of
    from ..skinning import meshes_of, skin_errors

    meshes = meshes_of(source)
    skeleton_a, skeleton_b = skeleton_of(source), skeleton_of(written)
    by_name = {clip.name: clip for clip in written.clips}
    worst = {"skin_max": 0.0, "mesh": None, "animation": None, "player": None, "vertex": None, "at": None}
    for index, clip in enumerate(source.clips):
        if animations is not None and index not in animations:
            continue
        other = by_name.get(clip.name)
        if other is None:
            raise InputError(f"animation {clip.name!r} is missing from the written file; please report this file")
        keys = [t.times for t in (*clip.tracks, *other.tracks)]
        if not keys:
            continue
        times = _dense(np.unique(np.concatenate(keys)))
        for mesh in meshes:
            for player in PLAYERS:
                errors = skin_errors(skeleton_a, clip, skeleton_b, other, mesh, times, player)
                flat = int(np.argmax(errors))
                if errors.size and errors.ravel()[flat] > worst["skin_max"]:
                    t, v = np.unravel_index(flat, errors.shape)
                    worst = {"skin_max": float(errors.ravel()[flat]), "mesh": mesh.name, "animation": clip.name,
                             "player": player, "vertex": int(v), "at": float(times[t])}
    return worst


def _dense(times: np.ndarray) -> np.ndarray:
    if times.size < 2:
        return times
    steps = np.arange(INNER_POINTS + 1) / (INNER_POINTS + 1)
    inside = times[:-1, None] + np.diff(times)[:, None] * steps[None, :]
    return np.append(inside.ravel(), times[-1])


def summary(report, checked: dict | None) -> str:
    """The line ``compress`` prints for one file: the report's, saying with ``--shell skin`` that the shells are
    the meshes' radii and how far the vertices moved (``checked``: :func:`skin_check`'s, or None)."""
    line = report.summary()
    if checked is None:
        return line
    return (line.replace(f" at shell {report.shell:g})", " at each joint's mesh radius)")
            + f"; vertices as drawn max {checked['skin_max']:.4g}")
