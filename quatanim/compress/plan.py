"""Choosing each track's storage so that the file is smallest while every point keeps the bound.

The error a track's storage adds moves every point below its node. Through a rigid
hierarchy the world-space shell error of a point is at most the sum over its ancestors
``k`` (itself included) of ``chord_k(t) · (r_kj(t) + D)`` for rotations (``r_kj`` the
distance from ``k`` to the point, ``chord = 2 sin(θ/2)`` of the angle a storage moves
``k``'s rotation) and ``|δ_k(t)|`` for translations (times the parent's scale): a telescoping
sum of one-joint perturbations, each bounded by :func:`quatanim.skeleton.shell_error_bound`.
Its maximum over time, per track and point, is the *contribution* matrix ``C[track,
candidate, point]``.

:func:`allocate` is a greedy split of the budget over the hierarchy: starting from the
most exact storage of every track, it repeatedly takes the move (a track to a cheaper
candidate) that saves the most measured bytes per unit of budget it uses, among the
moves that keep every point's sum within the budget. A joint with a deep subtree uses
budget at every point below it, a leaf only at its own: the split follows from the
bytes and the levers, not from a formula. The sum is an upper bound: errors of
different joints rarely line up, so :func:`.search.inflate` searches
for the largest factor by which the budget can be inflated while the *exact* world error
(every point composed through the hierarchy, :func:`quatanim.skeleton.world_errors`) of
the chosen storages stays within the bound.
"""

from __future__ import annotations

import numpy as np

#: A move must save at least this many bytes to be taken.
MIN_SAVING = 1


def contributions(skeleton, world, tracks, lists, bounds) -> tuple[np.ndarray, np.ndarray]:
    """``C[track, candidate, point]`` as shares of each point's bound, and the candidates' bytes ``(K, S)``.

    ``world`` is the input's :class:`quatanim.skeleton.World` on the grid; each candidate's
    ``error`` is its local error there (:func:`.measure.local_error`). A rotation's lever to a point is
    its distance plus the point's shell; a translation's is the parent's largest stretch (1 when rigid).
    """
    from ..skeleton import descendants

    index = {name: i for i, name in enumerate(skeleton.names)}
    below, parents = descendants(skeleton), np.asarray(skeleton.parents)
    widest = max(len(options) for options in lists)
    found = np.full((len(lists), widest, len(world.names)), np.inf)
    sizes = np.full((len(lists), widest), np.inf)
    for k, (track, options) in enumerate(zip(tracks, lists)):
        node = index[track.target]
        points = below[node]
        if track.path == "translation":
            parent = parents[node]
            scale = np.ones(world.times.size)
            if parent >= 0:
                gram = np.einsum("tji,tjk->tik", world.linear[:, parent], world.linear[:, parent])
                scale = np.sqrt(np.linalg.eigvalsh(gram)[:, -1])
            lever = np.broadcast_to(scale, (points.size, world.times.size))
        else:
            distance = np.linalg.norm(world.origin[:, points] - world.origin[:, node][:, None], axis=-1).T
            lever = distance + bounds.shell[points][:, None]
        lever = lever / bounds.error[points][:, None]
        errors = np.stack([option.error for option in options])  # (S, T)
        found[k, :len(options)] = 0.0
        found[k, :len(options), points] = np.max(errors[:, None, :] * lever[None], axis=2).T
        sizes[k, :len(options)] = [option.bytes for option in options]
    return found, sizes


def allocate(contributions: np.ndarray, sizes: np.ndarray, budget: float,
             start: np.ndarray | None = None) -> np.ndarray:
    """The candidate of each track: greedy on saved bytes per budget used (see the module docstring).

    Parameters
    ----------
    contributions : ndarray, shape (K, S, P)
        Per track and candidate, the largest error it adds at each point (``inf`` where a
        candidate does not exist, 0 at points the track does not move).
    sizes : ndarray, shape (K, S)
        Bytes of each candidate (``inf`` where it does not exist).
    budget : float
        Every point's sum must stay within it.
    start : ndarray of int, shape (K,), optional
        The starting candidates (default: 0, the most exact).

    Returns
    -------
    ndarray of int, shape (K,)
    """
    count, options, _ = contributions.shape
    rows = np.arange(count)
    chosen = np.zeros(count, dtype=np.int64) if start is None else start.astype(np.int64).copy()
    total = contributions[rows, chosen].sum(axis=0)  # (P,)
    if np.any(total > budget):
        return chosen
    # the points each track moves (where it adds anything), and each track with those sharing a point with it
    exists = np.isfinite(contributions)
    moves = np.any((contributions != 0) & exists, axis=1)  # (K, P)
    sharing = (moves.astype(np.int64) @ moves.T.astype(np.int64) > 0) | np.eye(count, dtype=bool)
    finite = np.isfinite(sizes)
    best_score = np.full(count, -np.inf)
    best_option = np.zeros(count, dtype=np.int64)

    def evaluate(tracks: np.ndarray) -> None:
        """Each track's best move from the current state, all at once: the points a track does not move
        add 0 to every one of its candidates, so the whole point axis gives the same answer."""
        options_k = contributions[tracks]  # (A, S, P)
        current = options_k[np.arange(tracks.size), chosen[tracks]]  # (A, P)
        with np.errstate(invalid="ignore"):
            feasible = finite[tracks] & np.all(total - current[:, None, :] + options_k <= budget, axis=2)
            saved = sizes[tracks, chosen[tracks]][:, None] - sizes[tracks]
            feasible &= saved >= MIN_SAVING
            used = np.max(np.where(exists[tracks], options_k - current[:, None, :], 0.0), axis=2,
                          initial=0.0)
            score = np.where(feasible, saved / np.maximum(used / budget, 1e-12), -np.inf)
        best_option[tracks] = np.argmax(score, axis=1)
        best_score[tracks] = score[np.arange(tracks.size), best_option[tracks]]

    evaluate(rows)
    for _ in range(count * options + 1):
        k = int(np.argmax(best_score))
        if not np.isfinite(best_score[k]):
            break
        s = best_option[k]
        total = total - contributions[k, chosen[k]] + contributions[k, s]
        chosen[k] = s
        evaluate(np.flatnonzero(sharing[k]))
    return chosen
