"""The node hierarchy an input describes, at rest: :class:`Skeleton` and :func:`skeleton_of`.

glTF nodes (rest TRS or ``matrix``, ``children``), a BVH skeleton (``OFFSET``\\ s, ``End
Site``\\ s as leaf points) and USD prims and joints are read here into one plain description;
:mod:`quatanim.skeleton` composes it into world transforms and measures world error, and the
writers (:mod:`quatanim.io.usd`) lay it out in other formats. CSV has no hierarchy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..track import Asset

__all__ = ["Skeleton", "skeleton_of"]


@dataclass
class Skeleton:
    """A node hierarchy at rest.

    Parameters
    ----------
    names : list of str
        Node names (glTF: the name, or ``node<i>`` when unnamed; BVH: joint names).
    parents : list of int
        Parent index of each node, -1 for a root.
    offsets : ndarray, shape (J, 3)
        Rest translation of each node in its parent's frame (glTF ``translation``,
        the 4th column of a ``matrix``; BVH ``OFFSET``).
    ends : dict of int -> float
        Length of a segment beyond a node that ends a chain (a BVH ``End Site``).
    rotations : ndarray, shape (J, 4), optional
        Rest rotations ``(w, x, y, z)`` (identity by default).
    scales : ndarray, shape (J, 3), optional
        Rest scales (ones by default).
    matrices : dict of int -> ndarray, shape (4, 4)
        Nodes given by a glTF ``matrix`` (never animated: glTF forbids it): their local transform.
    sites : list of (int, ndarray shape (3,), str)
        Leaf points that are not nodes (BVH ``End Site``\\ s): parent node, offset, name
        (``<joint>_end``, as Blender names them).
    """

    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    ends: dict[int, float] = field(default_factory=dict)
    rotations: np.ndarray | None = None
    scales: np.ndarray | None = None
    matrices: dict[int, np.ndarray] = field(default_factory=dict)
    sites: list[tuple[int, np.ndarray, str]] = field(default_factory=list)

    def __post_init__(self):
        n = len(self.names)
        self.parents = [int(p) if 0 <= int(p) < n and int(p) != i else -1 for i, p in enumerate(self.parents)]
        self.offsets = np.asarray(self.offsets, dtype=np.float64).reshape(n, 3)
        if self.rotations is None:
            self.rotations = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        if self.scales is None:
            self.scales = np.ones((n, 3))
        self.rotations = np.asarray(self.rotations, dtype=np.float64).reshape(n, 4)
        self.scales = np.asarray(self.scales, dtype=np.float64).reshape(n, 3)
        if self.sites and not self.ends:
            self.ends = {int(p): float(np.linalg.norm(o)) for p, o, _ in self.sites}

    @property
    def point_names(self) -> list[str]:
        """The names of :class:`World`'s points: the nodes, then the sites."""
        return list(self.names) + [name for _, _, name in self.sites]

    @property
    def point_parents(self) -> np.ndarray:
        """Parent of every point (nodes, then sites), -1 for roots."""
        return np.array(list(self.parents) + [p for p, _, _ in self.sites], dtype=np.int64)

    def levels(self) -> list[np.ndarray]:
        """Node indices grouped by depth (roots first); a cycle in ``parents`` is an InputError."""
        n = len(self.names)
        depth = np.full(n, -1)
        for start in range(n):
            path, k = [], start
            while k >= 0 and depth[k] < 0:
                if k in path:
                    raise InputError(f"the node hierarchy has a cycle through {self.names[k]!r}; expected a tree")
                path.append(k)
                k = self.parents[k]
            base = depth[k] if k >= 0 else -1
            for offset, node in enumerate(reversed(path)):
                depth[node] = base + 1 + offset
        return [np.flatnonzero(depth == d) for d in range(int(depth.max()) + 1)] if n else []


def skeleton_of(asset: Asset) -> Skeleton | None:
    """The node hierarchy of ``asset`` (glTF nodes, a BVH skeleton, USD prims and joints), or None (CSV: none)."""
    source = asset.source
    if source is None:
        return None
    document = getattr(source, "json", None)
    if isinstance(document, dict):
        return _gltf_skeleton(document, getattr(source, "node_names", None))
    names = getattr(source, "names", None)
    parents = getattr(source, "parents", None)
    offsets = getattr(source, "offsets", None)
    if names is None or parents is None or offsets is None:
        return None
    offsets = np.asarray(offsets, dtype=np.float64).reshape(-1, 3)
    sites = [(int(k), np.asarray(v, dtype=np.float64).reshape(3), f"{names[int(k)]}_end")
             for k, v in sorted((getattr(source, "end_sites", None) or {}).items())]
    rotations, scales = getattr(source, "rotations", None), getattr(source, "scales", None)  # USD: rest TRS
    return Skeleton(list(names), [int(p) for p in parents], offsets, sites=sites, rotations=rotations, scales=scales)


def _gltf_skeleton(document: dict, node_names) -> Skeleton:
    nodes = document.get("nodes") if isinstance(document.get("nodes"), list) else []
    names = list(node_names or [f"node{i}" for i in range(len(nodes))])
    n = len(nodes)
    parents = [-1] * n
    offsets, rotations, scales = np.zeros((n, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), np.ones((n, 3))
    matrices = {}
    for i, node in enumerate(nodes):
        if not isinstance(node, dict):
            continue
        for child in node.get("children") or []:
            if isinstance(child, int) and 0 <= child < n and child != i:
                parents[child] = i
        matrix = node.get("matrix")
        if _numbers(matrix, 16):
            m = np.asarray(matrix, dtype=np.float64).reshape(4, 4).T  # column-major in glTF
            matrices[i] = m
            offsets[i] = m[:3, 3]
            continue
        if _numbers(node.get("translation"), 3):
            offsets[i] = node["translation"]
        if _numbers(node.get("rotation"), 4):
            x, y, z, w = node["rotation"]
            rotations[i] = (w, x, y, z)
        if _numbers(node.get("scale"), 3):
            scales[i] = node["scale"]
    return Skeleton(names, parents, offsets, rotations=rotations, scales=scales, matrices=matrices)


def _numbers(value, count: int) -> bool:
    return (isinstance(value, list) and len(value) == count
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value))
