"""quatanim.skeleton: forward kinematics against a reference written from the glTF spec, and the shell error
against sampling the sphere and hand-derived values."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from quatanim import io
from quatanim.resample import play_tracks
from quatanim.skeleton import (Skeleton, descendants, local_pose, shell_error, skeleton_of, world_transforms)

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def reference_world(document_nodes, local, t):
    """World matrices of glTF nodes at one time, in the most straightforward manner (spec 5.25, 3.7.3):
    a recursive walk from each scene root, world = parent · T · R · S, 4x4 matrices."""
    worlds = {}

    def local_matrix(i):
        node = document_nodes[i]
        if "matrix" in node:
            return np.array(node["matrix"], dtype=float).reshape(4, 4).T
        translation, rotation, scale = local(i, t)
        m = np.eye(4)
        m[:3, :3] = Rotation.from_quat(rotation).as_matrix() @ np.diag(scale)  # scipy: x, y, z, w
        m[:3, 3] = translation
        return m

    children = {c for n in document_nodes for c in n.get("children", [])}

    def walk(i, parent):
        worlds[i] = parent @ local_matrix(i)
        for c in document_nodes[i].get("children", []):
            walk(c, worlds[i])

    for root in range(len(document_nodes)):
        if root not in children:
            walk(root, np.eye(4))
    return worlds


def test_world_transforms_of_a_gltf_rig_match_the_spec_reference():
    asset = io.load(str(SAMPLES / "rig.glb"))
    nodes = asset.source.json["nodes"]
    clip = asset.clips[0]
    times = np.linspace(*clip.time_range, 7)
    names = asset.source.node_names
    played = dict(zip([(t.target, t.path) for t in clip.tracks], play_tracks(clip.tracks, times)))

    def local(i, k):
        node = nodes[i]
        name = names[i]
        translation = played.get((name, "translation"), [node.get("translation", [0, 0, 0])] * times.size)[k]
        w, x, y, z = played.get((name, "rotation"), [[1, 0, 0, 0]] * times.size)[k] if (name, "rotation") in played \
            else (node.get("rotation", [0, 0, 0, 1])[3], *node.get("rotation", [0, 0, 0, 1])[:3])
        scale = played.get((name, "scale"), [node.get("scale", [1, 1, 1])] * times.size)[k]
        return translation, [x, y, z, w], scale

    world = world_transforms(skeleton_of(asset), clip, times)
    assert world.names == names
    for k in range(times.size):
        expected = reference_world(nodes, local, k)
        for i in range(len(nodes)):
            assert np.allclose(world.linear[k, i], expected[i][:3, :3], atol=1e-12)
            assert np.allclose(world.origin[k, i], expected[i][:3, 3], atol=1e-12)


def test_a_matrix_node_and_rest_rotation_and_scale():
    quarter = [0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)]  # x, y, z, w: 90° about z

    class Source:
        json = {"nodes": [{"name": "root", "children": [1], "rotation": quarter, "scale": [2, 2, 2]},
                          {"name": "arm", "children": [2], "translation": [1, 0, 0]},
                          {"name": "hand", "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.5, 0, 0, 1]}]}
        node_names = ["root", "arm", "hand"]

    from quatanim.track import Asset

    world = world_transforms(skeleton_of(Asset([], "x.gltf", "gltf", Source())))
    # root turns x onto y and doubles: arm at (0, 2, 0), hand 0.5 further along the arm's x: (0, 3, 0)
    assert np.allclose(world.origin[0, 1], [0, 2, 0]) and np.allclose(world.origin[0, 2], [0, 3, 0])
    assert np.allclose(world.linear[0, 2], [[0, -2, 0], [2, 0, 0], [0, 0, 2]])


def test_bvh_end_sites_are_points_that_move_with_their_joint():
    asset = io.load(str(SAMPLES / "walk.bvh"))
    skeleton = skeleton_of(asset)
    assert skeleton.sites, "walk.bvh has End Sites"
    joint, offset, name = skeleton.sites[0]
    assert name == f"{skeleton.names[joint]}_end"
    clip = asset.clips[0]
    times = clip.tracks[0].times[:5]
    world = world_transforms(skeleton, clip, times)
    site = len(skeleton.names)
    assert world.names[site] == name
    expected = world.origin[:, joint] + np.einsum("tij,j->ti", world.linear[:, joint], offset)
    assert np.allclose(world.origin[:, site], expected)
    # every point's parent chain: the site is moved by the root
    assert site in descendants(skeleton)[0]


def test_bvh_world_positions_against_hand_composed_euler_angles():
    """A BVH joint's world position from its channels, composed by hand with scipy (ZXY intrinsic = 'ZXY')."""
    text = """HIERARCHY
ROOT hip
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT knee
  {
    OFFSET 0 -4 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -3 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 10 20 30 40 50 60
0 0 0 0 0 0 90 0 0
"""
    from quatanim.io import bvh

    asset = bvh.parse(text, "two.bvh")
    skeleton = skeleton_of(asset)
    world = world_transforms(skeleton, asset.clips[0], [0.0, 0.5])
    hip = Rotation.from_euler("ZXY", [10, 20, 30], degrees=True)
    knee = Rotation.from_euler("ZXY", [40, 50, 60], degrees=True)
    knee_position = np.array([1, 2, 3]) + hip.apply([0, -4, 0])
    end = knee_position + (hip * knee).apply([0, -3, 0])
    assert np.allclose(world.origin[0, 1], knee_position) and np.allclose(world.origin[0, 2], end)
    # second frame: the knee bent 90° about z carries the end site from (0, -7, 0) to (3, -4, 0)
    assert np.allclose(world.origin[1, 2], [3, -4, 0])


def test_local_pose_overrides_replace_a_track():
    asset = io.load(str(SAMPLES / "rig.glb"))
    skeleton, clip = skeleton_of(asset), asset.clips[0]
    target = next(t for t in clip.tracks if t.path == "rotation")
    times = np.linspace(*clip.time_range, 5)
    identity = np.tile([1.0, 0, 0, 0], (5, 1))
    _, rotation, _ = local_pose(skeleton, clip, times, {(target.target, "rotation"): identity})
    assert np.allclose(rotation[:, skeleton.names.index(target.target)], identity)


# --- shell error -------------------------------------------------------------------------------------


def sphere(count=20000):
    """A Fibonacci sphere: nearly uniform unit vectors."""
    k = np.arange(count) + 0.5
    polar = np.arccos(1 - 2 * k / count)
    azimuth = math.pi * (1 + 5**0.5) * k
    return np.stack((np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)), axis=-1)


def sampled(la, oa, lb, ob, shell, directions):
    points = shell * directions
    return float(np.max(np.linalg.norm(points @ (la - lb).T + (oa - ob), axis=1)))


def test_shell_error_hand_derived_cases():
    eye, zero = np.eye(3), np.zeros(3)
    assert shell_error(eye, zero, eye, [0.3, -0.4, 0], 5.0) == pytest.approx(0.5)
    turn = Rotation.from_rotvec([0, 0, 0.2]).as_matrix()
    assert shell_error(eye, zero, turn, zero, 2.0) == pytest.approx(2 * 2 * math.sin(0.1))
    # offset along the axis adds in quadrature; across it, linearly
    assert shell_error(eye, zero, turn, [0, 0, 0.1], 2.0) == pytest.approx(math.hypot(4 * math.sin(0.1), 0.1))
    assert shell_error(eye, zero, turn, [0.1, 0, 0], 2.0) == pytest.approx(4 * math.sin(0.1) + 0.1)
    assert shell_error(turn, [1, 2, 3], turn, [1, 2, 3], 2.0) == 0.0
    half = Rotation.from_rotvec([0, math.pi, 0]).as_matrix()  # θ = π: the axis from R + I
    assert shell_error(eye, zero, half, [0, 0.25, 0], 1.0) == pytest.approx(math.hypot(2.0, 0.25))


rotations = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3)
vectors = st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(rotations, rotations, vectors, st.floats(0.0, 3.0))
def test_rigid_shell_error_is_the_sphere_maximum(ra, rb, offset, shell):
    la, lb = Rotation.from_rotvec(ra).as_matrix(), Rotation.from_rotvec(rb).as_matrix()
    oa, ob = np.zeros(3), np.asarray(offset)
    exact = float(shell_error(la, oa, lb, ob, shell))
    seen = sampled(la, oa, lb, ob, shell, sphere())
    assert seen <= exact + 1e-9
    assert exact <= seen + 2e-3 * (shell + np.linalg.norm(ob)) + 1e-9  # the sampling's resolution
    upper = shell * np.linalg.norm(la - lb, 2) + np.linalg.norm(ob)
    assert exact <= upper + 1e-9


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0), min_size=9, max_size=9), vectors, st.floats(0.0, 3.0))
def test_general_shell_error_is_the_sphere_maximum(entries, offset, shell):
    la = np.eye(3) + np.asarray(entries).reshape(3, 3)  # any linear part: scale, shear
    lb = np.diag([1.0, 2.0, 0.5])
    oa, ob = np.asarray(offset), np.zeros(3)
    exact = float(shell_error(la, oa, lb, ob, shell))
    seen = sampled(la, oa, lb, ob, shell, sphere())
    assert seen <= exact * (1 + 1e-9) + 1e-9
    assert exact <= seen + 3e-3 * (shell * np.linalg.norm(la - lb, 2) + np.linalg.norm(oa)) + 1e-9
    assert exact <= shell * np.linalg.norm(la - lb, 2) + np.linalg.norm(oa) + 1e-9


def test_general_shell_error_degenerate_case():
    """Mᵀb orthogonal to the top eigenvector (the 'hard case' of the trust-region problem)."""
    m = np.diag([3.0, 1.0, 0.0])
    b = np.array([0.0, 0.5, 0.0])
    exact = float(shell_error(np.eye(3) + m, b, np.eye(3), np.zeros(3), 1.0))
    assert exact == pytest.approx(sampled(np.eye(3) + m, b, np.eye(3), np.zeros(3), 1.0, sphere(200000)), rel=1e-4)


def test_shell_error_is_vectorised_and_broadcasts():
    rng = np.random.default_rng(3)
    la = Rotation.random(12, random_state=4).as_matrix().reshape(3, 4, 3, 3)
    lb = Rotation.random(12, random_state=5).as_matrix().reshape(3, 4, 3, 3)
    oa, ob = rng.normal(size=(3, 4, 3)), rng.normal(size=(3, 4, 3))
    batch = shell_error(la, oa, lb, ob, 0.7)
    assert batch.shape == (3, 4)
    single = [float(shell_error(la[i, j], oa[i, j], lb[i, j], ob[i, j], 0.7)) for i in range(3) for j in range(4)]
    assert np.allclose(batch.ravel(), single, rtol=0, atol=1e-15)


def test_skeleton_cycle_is_an_input_error():
    from quatanim.errors import InputError

    with pytest.raises(InputError, match="cycle"):
        Skeleton(["a", "b"], [1, 0], np.zeros((2, 3))).levels()
