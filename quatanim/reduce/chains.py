"""Node hierarchies and each joint's share of a chain's displacement budget."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..track import Asset, Clip


@dataclass
class Skeleton:
    """A node hierarchy: ``names``, ``parents`` (index, -1 for roots), ``offsets`` (J, 3).

    ``ends`` adds, per joint index, the length of a segment beyond it that ends a
    chain (a BVH ``End Site``).
    """

    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    ends: dict[int, float] = field(default_factory=dict)


def skeleton_of(asset: Asset) -> Skeleton | None:
    """The node hierarchy of ``asset`` (glTF nodes, a BVH skeleton), or None (CSV: no hierarchy)."""
    source = asset.source
    if source is None:
        return None
    document = getattr(source, "json", None)
    if isinstance(document, dict):  # glTF: nodes with children, rest translations (or matrices)
        nodes = document.get("nodes") or []
        names = list(getattr(source, "node_names", None) or [f"node{i}" for i in range(len(nodes))])
        parents = [-1] * len(nodes)
        offsets = np.zeros((len(nodes), 3))
        for i, node in enumerate(nodes):
            if not isinstance(node, dict):
                continue
            for child in node.get("children") or []:
                if isinstance(child, int) and 0 <= child < len(nodes) and child != i:
                    parents[child] = i
            if isinstance(node.get("translation"), list) and len(node["translation"]) == 3:
                offsets[i] = node["translation"]
            elif isinstance(node.get("matrix"), list) and len(node["matrix"]) == 16:
                offsets[i] = node["matrix"][12:15]  # column-major: the 4th column
        return Skeleton(names, parents, offsets)
    names = getattr(source, "names", None)
    parents = getattr(source, "parents", None)
    offsets = getattr(source, "offsets", None)
    if names is None or parents is None or offsets is None:
        return None
    ends = {int(k): float(np.linalg.norm(v)) for k, v in (getattr(source, "end_sites", None) or {}).items()}
    return Skeleton(list(names), [int(p) for p in parents], np.asarray(offsets, dtype=np.float64).reshape(-1, 3), ends)


def _chains(clip: Clip, tolerance: float, distance: float, skeleton: Skeleton | None):
    """Per rotation target: (angle tolerance, lever, [(chain id, r_iC)]) and the chain counts.

    See the module docstring ("Distance and hierarchies").
    """
    budget = 2.0 * distance * math.sin(tolerance / 2.0)
    rotated = {t.target for t in clip.tracks if t.path == "rotation"}
    joints: dict[str, list[tuple[int, float]]] = {name: [] for name in rotated}
    counts: list[int] = []
    index = {name: i for i, name in enumerate(skeleton.names)} if skeleton is not None else {}
    if skeleton is not None:
        n = len(skeleton.names)
        lengths = np.linalg.norm(skeleton.offsets, axis=1)
        for track in clip.tracks:  # animated bone lengths: the longest key
            if track.path == "translation" and track.target in index:
                lengths[index[track.target]] = max(lengths[index[track.target]],
                                                   float(np.max(np.linalg.norm(track.values, axis=1))))
        has_child = [False] * n
        for i, p in enumerate(skeleton.parents):
            if 0 <= p < n:
                has_child[p] = True
        for leaf in (i for i in range(n) if not has_child[i]):
            path = []
            k, guard = leaf, 0
            while 0 <= k < n and guard <= n:
                path.append(k)
                k, guard = skeleton.parents[k], guard + 1
            animated = [k for k in path if skeleton.names[k] in rotated]
            if not animated:
                continue
            chain = len(counts)
            counts.append(len(animated))
            reach = distance + skeleton.ends.get(leaf, 0.0)  # from joint path[i] to the chain end
            for k in path:  # leaf first, going up
                if skeleton.names[k] in rotated:
                    joints[skeleton.names[k]].append((chain, reach))
                reach += lengths[k]
    for name in rotated:  # not in the hierarchy: a chain of its own
        if not joints[name]:
            joints[name].append((len(counts), distance))
            counts.append(1)
    result = {}
    for name, links in joints.items():
        angles = [2.0 * math.asin(min(1.0, budget / (2.0 * counts[c] * r))) for c, r in links]
        result[name] = (min(angles), max(r for _, r in links), links)
    return result, counts, budget


def chain_levers(clip: Clip, distance: float, skeleton: Skeleton | None) -> dict[str, float]:
    """Per rotation target of ``clip``: its lever at ``distance``, as ``reduce(..., distance=D)`` uses it.

    The lever is ``D`` plus the bone lengths from the joint to the farthest end of
    its chains (``D`` alone without a hierarchy); see the module docstring,
    "Distance and hierarchies". :func:`displacement` turns an angle into the
    displacement of that chain end.
    """
    chains, _, _ = _chains(clip, 0.0, float(distance), skeleton)
    return {name: lever for name, (_, lever, _) in chains.items()}


def displacement(angle, lever):
    """``2 lever sin(angle / 2)``: how far a rotation error ``angle`` (radians) moves a point ``lever`` away."""
    return 2.0 * np.asarray(lever, dtype=np.float64) * np.sin(np.asarray(angle, dtype=np.float64) / 2.0)


def _chain_error(chains, errors: dict[str, float], counts) -> float:
    total = [0.0] * len(counts)
    for name, (_, _, links) in chains.items():
        for chain, reach in links:
            total[chain] += 2.0 * reach * math.sin(errors.get(name, 0.0) / 2.0)
    return max(total, default=0.0)

