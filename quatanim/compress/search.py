"""Searching storages against the exact world error: the inflation of the budget, then track by track.

:func:`inflate` finds the largest factor by which :func:`.plan.allocate`'s budget can be
inflated while the exact error (every point composed through the hierarchy, every player) stays
within the bound; :func:`refine` then coarsens tracks one at a time while it still holds. Errors are
shares of each point's bound (:class:`.bounds.Bounds`): the limit is :data:`.settings.SAFETY`.
"""

from __future__ import annotations

import math

import numpy as np

from .plan import allocate
from .settings import INFLATE_GROWTH, INFLATE_MAX, INFLATE_STEPS, REFINE_PASSES, SAFETY


def inflate(contributions: np.ndarray, sizes: np.ndarray, exact) -> tuple | None:
    """``(bytes, choice, shares, factor)`` of the smallest choice found within the bound, or None.

    ``exact(choice, limit)`` is the ``(T, P)`` share of the bound of a choice (one candidate index per track),
    or any shares whose max is over ``limit`` when the choice's is. A choice met again (two factors can
    allocate the same) is not measured again.
    The factor grows (or shrinks) by :data:`.settings.INFLATE_GROWTH` until the exact error decides,
    then :data:`.settings.INFLATE_STEPS` bisections.
    """
    best, measured = None, {}

    def attempt(factor: float) -> bool:
        nonlocal best
        choice = allocate(contributions, sizes, SAFETY * factor)
        key = choice.tobytes()
        if key not in measured:
            measured[key] = exact(choice, SAFETY)
        shares = measured[key]
        if float(shares.max(initial=0.0)) > SAFETY:
            return False
        size = float(sizes[np.arange(choice.size), choice].sum())
        if best is None or size < best[0]:
            best = (size, choice, shares, factor)
        return True

    factor, passed, failed = 1.0, None, None
    for _ in range(60):
        if attempt(factor):
            passed = factor if passed is None else max(passed, factor)
        else:
            failed = factor if failed is None else min(failed, factor)
        if failed is None:
            if factor >= INFLATE_MAX:
                break
            factor *= INFLATE_GROWTH
        elif passed is None:
            if factor < 1e-6:
                break
            factor /= INFLATE_GROWTH
        else:
            break
    if best is not None and failed is not None and passed is not None:
        low, high = passed, failed
        for _ in range(INFLATE_STEPS):
            middle = math.sqrt(low * high)
            low, high = (middle, high) if attempt(middle) else (low, middle)
    return best


def refine(tracks, node_index, lists, played, sizes, choice, caches) -> tuple[np.ndarray, np.ndarray]:
    """Coarsen tracks one at a time while the exact error of every player stays within the bound.

    For each track, largest first, the cheapest of its cheaper candidates that keeps the bound is found
    by bisection over them ordered by bytes (each trial recomposes only the node's subtree:
    :class:`quatanim.skeleton.WorldCache`, one per player, ``played[player][k, s]`` the candidate played
    at the grid by that player); :data:`.settings.REFINE_PASSES` passes. Returns the choice and its
    ``(T, P)`` shares (the max over the players).
    """
    choice = np.array(choice, dtype=np.int64)
    players = list(played)

    def trial(k: int, s: int):
        """The caches' pending changes if candidate ``s`` of track ``k`` keeps the bound for every player (the
        first player over it ends the trial), else None."""
        node, path = node_index[tracks[k].target], tracks[k].path
        for cache, player in zip(caches, players):
            if cache.trial(node, path, played[player][k, s]) > SAFETY:
                return None
        return [cache.pending for cache in caches]

    for _ in range(REFINE_PASSES):
        changed = False
        for k in sorted(range(len(tracks)), key=lambda k: -sizes[k, choice[k]]):
            cheaper = sorted((s for s in range(len(lists[k])) if sizes[k, s] <= sizes[k, choice[k]] - 1),
                             key=lambda s: (sizes[k, s], s))
            low, high, kept = 0, len(cheaper), None
            while low < high:
                middle = (low + high) // 2
                pending = trial(k, cheaper[middle])
                if pending is not None:
                    high, kept = middle, pending
                else:
                    low = middle + 1
            if kept is not None:
                for cache, pending in zip(caches, kept):
                    cache.commit(pending)
                choice[k] = cheaper[high]
                changed = True
        if not changed:
            break
    shares = caches[0].errors
    for cache in caches[1:]:
        shares = np.maximum(shares, cache.errors)
    return choice, shares
