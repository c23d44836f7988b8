"""The stored axis gizmo (quatanim/io/gizmo.bin) against trimesh, which built it."""

from __future__ import annotations

import numpy as np
import pytest

from quatanim.io import gizmo

trimesh = pytest.importorskip("trimesh")


def test_stored_mesh_is_trimesh_at_unit_size_bit_for_bit():
    stored = gizmo.axis_gizmo(1.0)
    built = gizmo.build_with_trimesh(1.0)
    for name in ("positions", "normals", "colors", "indices"):
        a, b = getattr(stored, name), getattr(built, name)
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert a.tobytes() == b.tobytes(), name


@pytest.mark.parametrize("size", [0.1, 0.3, 0.0123, 2.5, 47.0])
def test_scaled_mesh_matches_trimesh_at_that_size(size):
    """Positions are trimesh's to the bit (float32); normals differ only in float64 noise (~1e-17)
    of components whose exact value is 0 (trimesh computes them from the scaled vertices)."""
    stored = gizmo.axis_gizmo(size)
    built = gizmo.build_with_trimesh(size)
    assert stored.positions.tobytes() == built.positions.tobytes()
    np.testing.assert_allclose(stored.normals, built.normals, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(stored.colors, built.colors)
    np.testing.assert_array_equal(stored.indices, built.indices)


def test_stored_mesh_is_a_closed_arrow_set_at_small_sizes():
    """Below a size of ~0.005 trimesh drops cap triangles (area < 1e-8); the stored mesh keeps them."""
    mesh = gizmo.axis_gizmo(0.001)
    corners = mesh.positions[mesh.indices].reshape(-1, 3, 3).astype(np.float64)
    assert corners.shape[0] == 228
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    face_normals = mesh.normals[mesh.indices].reshape(-1, 3, 3)[:, 0]
    assert np.all(np.sum(cross * face_normals, axis=1) > 0)  # counter-clockwise, none degenerate
    np.testing.assert_allclose(mesh.positions.max(axis=0), 0.001, rtol=1e-6)
