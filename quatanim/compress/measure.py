"""Measuring candidates: local errors on the dense grid, and the exact world error for every player.

The grid (:func:`dense`) is every key time of the input and the output and
:data:`.settings.DEFAULTS` ``["subdivisions"]`` points inside each interval. A :class:`Measure`
holds the input's world transforms on it, once per player (:mod:`quatanim.skeleton`: the
glTF spec's normalised player, three.js's), and gives the exact world error of a choice of
storages as the largest share of each point's bound over the players (:meth:`Measure.shares`),
or a :class:`quatanim.skeleton.WorldCache` per player for track-by-track searches.
"""

from __future__ import annotations

import warnings

import numpy as np

from .settings import REFINE_ROUNDS, REFINE_SHARE


def dense(times: np.ndarray, subdivisions: int) -> np.ndarray:
    """``times`` and ``subdivisions`` evenly spaced points inside each interval between them."""
    if times.size < 2:
        return times.copy()
    steps = np.arange(subdivisions + 1) / (subdivisions + 1)
    inside = times[:-1, None] + np.diff(times)[:, None] * steps[None, :]
    return np.append(inside.ravel(), times[-1])


def local_error(path: str, reference: np.ndarray, played: np.ndarray) -> np.ndarray:
    """How far one local value moves a point at unit lever: rotations the chord ``2 sin(θ/2)`` (a player
    that does not normalise adds the norm error ``|1 - |q|²|``: it composes ``s u`` as ``s² R + (1 - s²) I``;
    :func:`.clip.play_candidates` adds it), vectors the distance (scale: the largest component difference)."""
    if path == "rotation":
        from ..quat import angle

        return 2.0 * np.sin(0.5 * angle(reference, played))
    if path == "translation":
        return np.linalg.norm(reference - played, axis=-1)
    return np.max(np.abs(reference - played), axis=-1)


def _player(player: str) -> dict:
    return {} if player == "normalised" else {"player": player}


def play(tracks, times, player: str = "normalised") -> list:
    """:func:`quatanim.resample.play_tracks` as ``player`` plays (quantised keys are off unit length by
    design: the renormalisation and long-arc warnings are the input's to give, not the candidates')."""
    from ..errors import LongArcWarning, RenormalizedWarning
    from ..resample import play_tracks

    if not tracks:
        return []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RenormalizedWarning)
        warnings.simplefilter("ignore", LongArcWarning)
        return play_tracks(tracks, times, **_player(player))


class Measure:
    """The input's world on ``grid`` per player, and exact world errors of storages against it."""

    def __init__(self, skeleton, reference, grid: np.ndarray, bounds, players):
        from ..skeleton import rigid_hierarchy, world_transforms

        self.skeleton, self.reference, self.grid, self.bounds = skeleton, reference, grid, bounds
        self.players = tuple(players)
        self.rigid = rigid_hierarchy(skeleton, reference) or None
        self.worlds = {p: world_transforms(skeleton, reference, grid, **_player(p)) for p in self.players}

    def shares(self, overrides: dict, limit: float | None = None) -> np.ndarray:
        """``(T, P)``: the largest share of each point's bound over the players, with ``overrides[player]``
        (``(node, path) -> values at the grid``) instead of the input's tracks (an upper bound where
        three.js's near-rotations make the exact maximum costly: :func:`quatanim.skeleton.shell_error`).
        With ``limit``, the first player whose share exceeds it ends the measure: the shares so far (their
        max is over ``limit`` already, which is all a search that fails there needs)."""
        from ..skeleton import world_errors

        worst = None
        for player in self.players:
            with warnings.catch_warnings():
                from ..errors import RenormalizedWarning

                warnings.simplefilter("ignore", RenormalizedWarning)
                errors = world_errors(self.skeleton, self.reference, self.skeleton, None, self.grid,
                                      self.bounds.shell, overrides_b=overrides[player], world_a=self.worlds[player],
                                      rigid=self.rigid, upper=True, **_player(player))[1]
            shares = self.bounds.share(errors)
            worst = shares if worst is None else np.maximum(worst, shares)
            if limit is not None and float(worst.max(initial=0.0)) > limit:
                break
        return worst

    def caches(self, overrides: dict) -> list:
        """A :class:`quatanim.skeleton.WorldCache` per player, weighted by ``1 / bound``."""
        from ..skeleton import WorldCache, local_pose

        return [WorldCache(self.skeleton, local_pose(self.skeleton, None, self.grid, overrides[p], **_player(p)),
                           self.worlds[p], self.bounds.shell, self.rigid, weights=1.0 / self.bounds.error,
                           upper=True, **_player(p)) for p in self.players]


def output_frames(skeleton, reference, tracks, bounds, subdivisions: int) -> np.ndarray:
    """The clip's output key times: the input's key times (float32, as glTF stores them), with midpoints
    added where straight interpolation between them (CUBICSPLINE input, sparse keys on a curve) would take a
    point more than :data:`.settings.REFINE_SHARE` of its bound from the input's curve (at most
    :data:`.settings.REFINE_ROUNDS` rounds; the normalised player)."""
    from ..skeleton import world_errors

    frames = np.unique(np.concatenate([t.times for t in tracks]).astype(np.float32)).astype(np.float64)
    if all(t.interpolation != "CUBICSPLINE" for t in tracks) or frames.size < 2:
        return frames
    for _ in range(REFINE_ROUNDS):
        grid = dense(frames, subdivisions)
        played = play([t.replace(times=frames, values=v, interpolation="STEP" if t.interpolation == "STEP"
                                 else "LINEAR", in_tangents=None, out_tangents=None)
                       for t, v in zip(tracks, play(tracks, frames))], grid)
        overrides = {(t.target, t.path): v for t, v in zip(tracks, played)}
        errors = world_errors(skeleton, reference, skeleton, None, grid, bounds.shell, overrides_b=overrides)[1]
        over = np.flatnonzero(bounds.share(errors).max(axis=1) > REFINE_SHARE)
        if not over.size:
            break
        intervals = np.unique(np.clip(np.searchsorted(frames, grid[over], side="right") - 1, 0, frames.size - 2))
        middles = (0.5 * (frames[intervals] + frames[intervals + 1])).astype(np.float32).astype(np.float64)
        grown = np.union1d(frames, middles)
        if grown.size == frames.size:
            break
        frames = grown
    return frames
