"""A small axis gizmo mesh: three coloured arrows along a node's x, y and z axes.

When quatanim writes glTF from CSV or BVH keyframes there is no geometry to
look at, only nodes. Each node then instantiates this mesh so that any glTF
viewer shows the motion: a red arrow along +x, a green one along +y and a blue
one along +z (the usual RGB = XYZ convention), meeting at a small grey cube at
the node's origin.

The geometry was built once with trimesh (:func:`build_with_trimesh`: its
cylinder, cone and box primitives, flat shaded) at unit size and is stored
beside this module (``gizmo.bin``); :func:`axis_gizmo` scales it. Importing
trimesh, which imports SciPy when SciPy is installed, took about 0.9 s of CPU
(1.5 s of wall time on a busy machine) for a 684-vertex mesh; reading the
stored 24 KiB takes well under a millisecond. ``python -m quatanim.io.gizmo``
rebuilds the file (trimesh needed), and ``tests/test_io_gizmo.py`` checks it
against trimesh.
"""

from __future__ import annotations

import os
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

#: The stored unit-size mesh: float64 positions ``(n, 3)`` then float32 unit normals ``(n, 3)``,
#: little-endian, one vertex per triangle corner (flat shaded), triangles in vertex order.
STORED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "gizmo.bin")

#: Corners per part in the stored order: shaft and head along x, y, z, then the cube.
PART_CORNERS = (144, 72, 144, 72, 144, 72, 36)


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


_unit: tuple | None = None


def _stored() -> tuple[np.ndarray, np.ndarray]:
    """``(positions float64, normals float32)`` of the unit gizmo, read once."""
    global _unit
    if _unit is None:
        with open(STORED, "rb") as stream:
            data = stream.read()
        count = sum(PART_CORNERS)
        positions = np.frombuffer(data, "<f8", count * 3).reshape(count, 3)
        normals = np.frombuffer(data, "<f4", count * 3, offset=count * 24).reshape(count, 3)
        _unit = (positions, normals)
    return _unit


def _part_colors() -> np.ndarray:
    colors = [AXIS_COLORS[part // 2] for part in range(6)] + [ORIGIN_COLOR]
    return np.repeat(np.asarray(colors, dtype=np.float32), PART_CORNERS, axis=0)


def axis_gizmo(size: float = 1.0) -> GizmoMesh:
    """The gizmo with arrows of length ``size`` along +x, +y and +z.

    Parameters
    ----------
    size : float
        Arrow length in scene units (metres in glTF); the cube and the radii scale with it.

    Returns
    -------
    GizmoMesh
        684 vertices (228 flat-shaded triangles); deterministic for a given ``size``.

    Examples
    --------
    >>> mesh = axis_gizmo(0.1)
    >>> bool(mesh.positions[:, 0].max() <= 0.1 + 1e-6)
    True
    """
    positions, normals = _stored()
    return GizmoMesh(
        positions=(positions * size).astype(np.float32),
        normals=normals.copy(),
        colors=_part_colors(),
        indices=np.arange(positions.shape[0], dtype=np.uint16),
    )


def build_with_trimesh(size: float = 1.0, dtype=np.float32) -> GizmoMesh:
    """Build the gizmo with trimesh's primitives (how :data:`STORED` was made; trimesh needed).

    Arrays are returned in ``dtype`` (float64 to store them). trimesh drops triangles of area
    below 1e-8 (its merge tolerance), so below a size of about 0.005 its caps go missing;
    the stored mesh keeps them at every size.
    """
    import trimesh

    parts = []
    # Rotations taking the +z axis (trimesh's primitive axis) onto +x, +y and +z.
    to_axis = (
        trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]),
        trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]),
        np.eye(4),
    )
    shaft_length = size * (1.0 - HEAD_LENGTH)
    for rotation in to_axis:
        shaft = trimesh.creation.cylinder(radius=size * SHAFT_RADIUS, height=shaft_length, sections=SECTIONS)
        shaft.apply_translation([0.0, 0.0, shaft_length / 2])
        head = trimesh.creation.cone(radius=size * HEAD_RADIUS, height=size * HEAD_LENGTH, sections=SECTIONS)
        head.apply_translation([0.0, 0.0, shaft_length])
        for part in (shaft, head):
            part.apply_transform(rotation)
            parts.append(part)
    parts.append(trimesh.creation.box(extents=[size * CUBE_SIZE] * 3))

    # Flat-shade each part (unmerged vertices per face) so that normals are the
    # face normals: crisp edges, and no averaged normals across the cone's tip.
    positions, normals = [], []
    for part in parts:
        faces = np.asarray(part.faces)
        positions.append(np.asarray(part.vertices)[faces].reshape(-1, 3))
        normals.append(np.repeat(np.asarray(part.face_normals), 3, axis=0))
    normals = np.concatenate(normals)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    positions = np.concatenate(positions)
    return GizmoMesh(positions=positions.astype(dtype), normals=normals.astype(dtype),
                     colors=_part_colors(), indices=np.arange(positions.shape[0], dtype=np.uint16))


def write_stored(path: str = STORED) -> None:
    """Rebuild :data:`STORED` with trimesh (``python -m quatanim.io.gizmo``)."""
    mesh = build_with_trimesh(1.0, np.float64)
    if mesh.positions.shape[0] != sum(PART_CORNERS):
        raise RuntimeError(f"trimesh built {mesh.positions.shape[0]} corners; expected {sum(PART_CORNERS)}")
    with open(path, "wb") as stream:
        stream.write(mesh.positions.astype("<f8").tobytes() + mesh.normals.astype("<f4").tobytes())


if __name__ == "__main__":
    write_stored()
