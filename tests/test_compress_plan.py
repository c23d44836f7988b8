"""compress.plan.allocate: the greedy split of a budget, against exhaustive search on small cases."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings, strategies as st

from quatanim.compress.plan import allocate


def exhaustive(contributions, sizes, budget):
    best = None
    for choice in itertools.product(*[range(contributions.shape[1])] * contributions.shape[0]):
        total = sum(contributions[k, s] for k, s in enumerate(choice))
        if np.all(total <= budget):
            cost = sum(sizes[k, s] for k, s in enumerate(choice))
            best = cost if best is None else min(best, cost)
    return best


def test_a_chain_and_a_leaf_share_the_budget():
    # track 0 (a root) moves both points, track 1 (a leaf) only the second
    contributions = np.array([[[0, 0.0], [0.3, 0.3], [0.9, 0.9]], [[0, 0], [0, 0.5], [0, 2.0]]])
    sizes = np.array([[100, 50, 10], [100, 40, 5.0]])
    choice = allocate(contributions, sizes, 1.0)
    assert choice.tolist() == [1, 1]  # 0.3 + 0.5 <= 1; the root at 0.9 would leave the leaf no room


def test_a_track_that_moves_nothing_is_dropped_and_the_others_still_move():
    contributions = np.array([[[0.0, 0.0], [0.0, 0.0]], [[0, 0.1], [0, 0.6]], [[0.2, 0], [0.7, 0]]])
    sizes = np.array([[10, 0], [20, 5], [20, 5.0]])
    assert allocate(contributions, sizes, 1.0).tolist() == [1, 1, 1]


def random_case(rng, tracks=3, options=4, points=3):
    errors = np.sort(rng.uniform(0, 0.6, (tracks, options)), axis=1)
    errors[:, 0] = 0.0
    reach = rng.uniform(0.5, 1.5, (tracks, points)) * (rng.uniform(size=(tracks, points)) < 0.7)
    contributions = errors[:, :, None] * reach[:, None, :]
    sizes = np.sort(rng.uniform(1, 100, (tracks, options)), axis=1)[:, ::-1].copy()
    return contributions, sizes


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_greedy_is_always_feasible(seed):
    contributions, sizes = random_case(np.random.default_rng(seed))
    choice = allocate(contributions, sizes, 1.0)
    total = sum(contributions[k, s] for k, s in enumerate(choice))
    assert np.all(total <= 1.0 + 1e-12)


def test_greedy_is_close_to_the_optimum_on_average():
    """A heuristic, not an approximation guarantee (hypothesis found a case at 2.3x the optimum): over
    300 seeded cases it is measured at 1.02x on average, 1.17x at the 95th percentile."""
    ratios = []
    for seed in range(300):
        contributions, sizes = random_case(np.random.default_rng(seed))
        choice = allocate(contributions, sizes, 1.0)
        ratios.append(sum(sizes[k, s] for k, s in enumerate(choice)) / exhaustive(contributions, sizes, 1.0))
    assert np.mean(ratios) <= 1.05 and np.percentile(ratios, 95) <= 1.25
