"""What a glTF file draws: mesh vertices, skins and morph targets, decoded to plain arrays.

:func:`read_geometry` is what :attr:`GltfSource.geometry <quatanim.io.gltf.GltfSource.geometry>`
returns (read on first use: animation-only work never pays for it). It reads, as the glTF 2.0
specification defines them (3.7.3 "Skins", 3.7.2.2 "Morph Targets"):

- every node that has a ``mesh``: the ``POSITION`` of all its primitives, concatenated in
  primitive order (a vertex is numbered within that concatenation);
- with a ``skin`` on the node: ``JOINTS_n`` / ``WEIGHTS_n`` (every set present: 0, 1, ...; joints
  ``UNSIGNED_BYTE`` or ``UNSIGNED_SHORT``, weights ``FLOAT`` or normalized ``UNSIGNED_BYTE`` /
  ``UNSIGNED_SHORT``), the skin's ``joints`` (node indices), ``inverseBindMatrices`` (identity when
  absent) and ``skeleton``;
- morph targets' ``POSITION`` deltas, and the default weights (the node's ``weights``, else the
  mesh's, else zeros).

Accessors are decoded by the reader's own accessor code (strides, sparse, normalized integers,
meshopt-compressed views). Nothing here composes or plays: :mod:`quatanim.skeleton` does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .spec import describe

__all__ = ["MeshArrays", "SkinArrays", "Geometry", "read_geometry"]

#: Component types the specification allows for JOINTS_n and WEIGHTS_n.
JOINT_COMPONENTS = (5121, 5123)
WEIGHT_COMPONENTS = (5126, 5121, 5123)


@dataclass
class SkinArrays:
    """``skins[index]``: ``joints`` (J,) node indices, ``inverse_binds`` (J, 4, 4) (column vectors),
    ``skeleton`` (a node index or None), ``name``."""

    index: int
    name: str
    joints: np.ndarray
    inverse_binds: np.ndarray
    skeleton: int | None = None


@dataclass
class MeshArrays:
    """One node's mesh as stored (see the module docstring).

    Attributes
    ----------
    node : int
        The node that instantiates the mesh.
    mesh : int
    name : str
        The mesh's name, else ``mesh<i>``.
    positions : ndarray, shape (V, 3)
    joints, weights : ndarray, shape (V, 4 n), optional
        Every ``JOINTS_n`` / ``WEIGHTS_n`` set side by side (None without a skin); joints index
        the skin's ``joints``.
    skin : int, optional
    targets : ndarray, shape (K, V, 3)
        Morph targets' position deltas (zeros where a target has no ``POSITION``).
    default_weights : ndarray, shape (K,)
    """

    node: int
    mesh: int
    name: str
    positions: np.ndarray
    joints: np.ndarray | None = None
    weights: np.ndarray | None = None
    skin: int | None = None
    targets: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    default_weights: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class Geometry:
    """Every mesh instance and skin of a file."""

    meshes: list[MeshArrays]
    skins: dict[int, SkinArrays]


def _numbers(value) -> bool:
    return isinstance(value, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)


def read_geometry(loader) -> Geometry:
    """The meshes and skins of the document ``loader`` (the reader's accessor decoder) reads."""
    nodes = loader.array("nodes")
    meshes = loader.array("meshes")
    skins: dict[int, SkinArrays] = {}
    found = []
    for n, node in enumerate(nodes):
        node = loader.obj(node, f"nodes[{n}]")
        if "mesh" not in node:
            continue
        m = loader.ref(node, "mesh", f"nodes[{n}]", "meshes")
        skin = loader.ref(node, "skin", f"nodes[{n}]", "skins") if "skin" in node else None
        if skin is not None and skin not in skins:
            skins[skin] = _skin(loader, skin)
        mesh = loader.obj(meshes[m], f"meshes[{m}]")
        built = _mesh(loader, n, m, mesh, skin is not None)
        if built is None:
            continue
        built.skin = skin if built.joints is not None else None
        weights = node.get("weights") if _numbers(node.get("weights")) else mesh.get("weights")
        if _numbers(weights) and len(weights) == built.targets.shape[0]:
            built.default_weights = np.asarray(weights, dtype=np.float64)
        found.append(built)
    return Geometry(found, skins)


def _skin(loader, index: int) -> SkinArrays:
    at = f"skins[{index}]"
    skin = loader.obj(loader.array("skins")[index], at)
    joints = skin.get("joints")
    count = len(loader.array("nodes"))
    if not isinstance(joints, list) or not joints or not all(isinstance(j, int) and not isinstance(j, bool)
                                                             and 0 <= j < count for j in joints):
        loader.fail(f"{at}.joints", f"is {describe(joints)}; expected a non-empty array of node indices below {count}")
    if "inverseBindMatrices" in skin:
        accessor = loader.ref(skin, "inverseBindMatrices", at, "accessors")
        values = loader.accessor(accessor, "MAT4", f"{at}.inverseBindMatrices")
        if values.shape[0] < len(joints):
            loader.fail(f"{at}.inverseBindMatrices", f"accessors[{accessor}] has {values.shape[0]} matrices for "
                                                     f"{len(joints)} joints; expected one per joint")
        inverse = values[:len(joints)].reshape(-1, 4, 4).transpose(0, 2, 1)  # column-major in glTF
    else:
        inverse = np.tile(np.eye(4), (len(joints), 1, 1))
    root = skin.get("skeleton")
    name = skin.get("name")
    return SkinArrays(index, name if isinstance(name, str) and name else f"skin{index}",
                      np.asarray(joints, dtype=np.int64), inverse,
                      root if isinstance(root, int) and not isinstance(root, bool) and 0 <= root < count else None)


def _mesh(loader, node: int, index: int, mesh: dict, skinned: bool) -> MeshArrays | None:
    at = f"meshes[{index}]"
    primitives = mesh.get("primitives")
    if not isinstance(primitives, list):
        loader.fail(f"{at}.primitives", f"is {describe(primitives)}; expected an array")
    positions, joints, weights, targets = [], [], [], []
    sets = None
    for p, primitive in enumerate(primitives):
        pat = f"{at}.primitives[{p}]"
        primitive = loader.obj(primitive, pat)
        attributes = loader.obj(primitive.get("attributes", {}), f"{pat}.attributes")
        if "POSITION" not in attributes:
            continue
        position = loader.accessor(loader.ref(attributes, "POSITION", f"{pat}.attributes", "accessors"), "VEC3",
                                   f"{pat}.attributes.POSITION")
        positions.append(position)
        count = position.shape[0]
        if skinned:
            found = 0
            while f"JOINTS_{found}" in attributes and f"WEIGHTS_{found}" in attributes:
                found += 1
            sets = found if sets is None else min(sets, found)
            joint_sets, weight_sets = [], []
            for s in range(found):
                joint_sets.append(_attribute(loader, attributes, f"JOINTS_{s}", pat, count, JOINT_COMPONENTS))
                weight_sets.append(_attribute(loader, attributes, f"WEIGHTS_{s}", pat, count, WEIGHT_COMPONENTS))
            joints.append(joint_sets)
            weights.append(weight_sets)
        deltas = []
        for t, target in enumerate(primitive.get("targets") or []):
            target = loader.obj(target, f"{pat}.targets[{t}]")
            if "POSITION" in target:
                deltas.append(loader.accessor(loader.ref(target, "POSITION", f"{pat}.targets[{t}]", "accessors"),
                                              "VEC3", f"{pat}.targets[{t}].POSITION"))
            else:
                deltas.append(np.zeros((count, 3)))
        targets.append(deltas)
    if not positions:
        return None
    name = mesh.get("name")
    label = name if isinstance(name, str) and name else f"mesh{index}"
    built = MeshArrays(node, index, label, np.concatenate(positions))
    if skinned and sets:
        built.joints = np.concatenate([np.hstack(j[:sets]) for j in joints]).astype(np.int64)
        built.weights = np.concatenate([np.hstack(w[:sets]) for w in weights])
    width = max(len(d) for d in targets)
    if width:
        built.targets = np.concatenate([np.stack(d + [np.zeros((pos.shape[0], 3))] * (width - len(d)))
                                        for d, pos in zip(targets, positions)], axis=1)
        built.default_weights = np.zeros(width)
    return built


def _attribute(loader, attributes: dict, name: str, where: str, count: int, components) -> np.ndarray:
    index = loader.ref(attributes, name, f"{where}.attributes", "accessors")
    accessor = loader.obj(loader.array("accessors")[index], f"accessors[{index}]")
    component = accessor.get("componentType")
    at = f"{where}.attributes.{name}"
    if component not in components:
        loader.fail(at, f"accessors[{index}] has componentType {describe(component)}; expected one of "
                        f"{', '.join(map(str, components))}")
    if name.startswith("WEIGHTS") and component != 5126 and accessor.get("normalized") is not True:
        loader.fail(at, f"accessors[{index}] holds integer weights without `normalized: true`; expected normalized "
                        "UNSIGNED_BYTE or UNSIGNED_SHORT (or FLOAT)")
    values = loader.accessor(index, "VEC4", at)
    if values.shape[0] != count:
        loader.fail(at, f"accessors[{index}] has {values.shape[0]} elements for {count} vertices; expected {count}")
    return values
