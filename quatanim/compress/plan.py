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
different joints rarely line up, so :func:`quatanim.compress.compress_clip` searches
for the largest factor by which the budget can be inflated while the *exact* world error
(every point composed through the hierarchy, :func:`quatanim.skeleton.world_errors`) of
the chosen storages stays within the bound.
"""

from __future__ import annotations

import numpy as np

#: A move must save at least this many bytes to be taken.
MIN_SAVING = 1


def allocate(contributions: np.ndarray, sizes: np.ndarray, budget: float, points: list[np.ndarray],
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
    points : list of ndarray
        Unused points may be left out of ``contributions``' last axis; kept for the report.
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
    finite = np.isfinite(contributions).all(axis=2) & np.isfinite(sizes)
    for _ in range(count * options + 1):
        current = contributions[rows, chosen]  # (K, P)
        after = total[None, None, :] - current[:, None, :] + contributions  # (K, S, P)
        with np.errstate(invalid="ignore"):
            feasible = finite & np.all(after <= budget, axis=2)
        saved = sizes[rows, chosen][:, None] - sizes
        feasible &= saved >= MIN_SAVING
        if not feasible.any():
            break
        used = np.max(np.where(np.isfinite(contributions), contributions - current[:, None, :], 0.0), axis=2)
        score = np.where(feasible, saved / np.maximum(used / budget, 1e-12), -np.inf)
        k, s = np.unravel_index(int(np.argmax(score)), score.shape)
        total = total - current[k] + contributions[k, s]
        chosen[k] = s
    return chosen
