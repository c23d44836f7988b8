"""A small axis gizmo mesh: three coloured arrows along a node's x, y and z axes.

When quatanim writes glTF from CSV or BVH keyframes there is no geometry to
look at, only nodes. Each node then instantiates this mesh so that any glTF
viewer shows the motion: a red arrow along +x, a green one along +y and a blue
one along +z (the usual RGB = XYZ convention), meeting at a small grey cube at
the node's origin.

The geometry is built with trimesh (imported on first use) and returned as
plain arrays ready to be packed into a glTF buffer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: RGBA colour of the arrows along x, y and z, and of the cube at the origin.
AXIS_COLORS = ((0.85, 0.1, 0.1, 1.0), (0.1, 0.7, 0.1, 1.0), (0.1, 0.25, 0.9, 1.0))
ORIGIN_COLOR = (0.6, 0.6, 0.6, 1.0)

#: Proportions relative to ``size`` (the arrow length).
SHAFT_RADIUS = 0.04
HEAD_RADIUS = 0.1
HEAD_LENGTH = 0.25
CUBE_SIZE = 0.12

#: Number of segments around the shaft and the head (low poly: it is a marker).
SECTIONS = 12


@dataclass(frozen=True)
class GizmoMesh:
    """Triangle mesh arrays in glTF's layout.

    Attributes
    ----------
    positions : ndarray, shape (n, 3), float32
    normals : ndarray, shape (n, 3), float32
        Unit vertex normals.
    colors : ndarray, shape (n, 4), float32
        Linear RGBA vertex colours (glTF ``COLOR_0``).
    indices : ndarray, shape (3 m,), uint16
        Counter-clockwise triangles (glTF's front face).
    """

    positions: np.ndarray
    normals: np.ndarray
    colors: np.ndarray
    indices: np.ndarray


def axis_gizmo(size: float = 1.0) -> GizmoMesh:
    """Build the gizmo with arrows of length ``size`` along +x, +y and +z.

    Parameters
    ----------
    size : float
        Arrow length in scene units (metres in glTF); the cube and the radii scale with it.

    Returns
    -------
    GizmoMesh
        About 200 vertices; deterministic for a given ``size``.

    Examples
    --------
    >>> mesh = axis_gizmo(0.1)
    >>> bool(mesh.positions[:, 0].max() <= 0.1 + 1e-6)
    True
    """
    import trimesh

    parts = []
    colors = []
    # Rotations taking the +z axis (trimesh's primitive axis) onto +x, +y and +z.
    to_axis = (
        trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]),
        trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]),
        np.eye(4),
    )
    shaft_length = size * (1.0 - HEAD_LENGTH)
    for axis, rotation in enumerate(to_axis):
        shaft = trimesh.creation.cylinder(radius=size * SHAFT_RADIUS, height=shaft_length, sections=SECTIONS)
        shaft.apply_translation([0.0, 0.0, shaft_length / 2])
        head = trimesh.creation.cone(radius=size * HEAD_RADIUS, height=size * HEAD_LENGTH, sections=SECTIONS)
        head.apply_translation([0.0, 0.0, shaft_length])
        for part in (shaft, head):
            part.apply_transform(rotation)
            parts.append(part)
            colors.append(np.tile(AXIS_COLORS[axis], (len(part.vertices), 1)))
    cube = trimesh.creation.box(extents=[size * CUBE_SIZE] * 3)
    parts.append(cube)
    colors.append(np.tile(ORIGIN_COLOR, (len(cube.vertices), 1)))

    # Flat-shade each part (unmerged vertices per face) so that normals are the
    # face normals: crisp edges, and no averaged normals across the cone's tip.
    positions, normals, vertex_colors, indices = [], [], [], []
    offset = 0
    for part, color in zip(parts, colors):
        faces = np.asarray(part.faces)
        corners = np.asarray(part.vertices)[faces].reshape(-1, 3)
        face_normals = np.asarray(part.face_normals)
        positions.append(corners)
        normals.append(np.repeat(face_normals, 3, axis=0))
        vertex_colors.append(np.repeat(color[faces[:, 0]], 3, axis=0))
        indices.append(offset + np.arange(corners.shape[0]))
        offset += corners.shape[0]
    normals = np.concatenate(normals)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return GizmoMesh(
        positions=np.concatenate(positions).astype(np.float32),
        normals=normals.astype(np.float32),
        colors=np.concatenate(vertex_colors).astype(np.float32),
        indices=np.concatenate(indices).astype(np.uint16),
    )
