"""Meshes as drawn (quatanim.skinning: skin_vertices, skin_errors, skin_bounds) and the glTF reader's mesh arrays.

References: three.js r187's own ``SkinnedMesh.getVertexPosition`` (tests/three_skin.mjs) on the Khronos
skinned assets and on a character built around a real CMU clip; the spec written out by hand (a
vertex between two joints); the independent spec player (tests/world_player.py) composing the joints,
skinned here vertex by vertex in the most straightforward manner; hypothesis for the LBS bound.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import quatanim
from quatanim.errors import InputError, SkinWeightWarning
from quatanim.skeleton import Skeleton, shell_error, skeleton_of, world_transforms
from quatanim.skinning import Mesh, meshes_of, skin_bounds, skin_errors, skin_vertices
from quatanim.track import Clip, Track

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import mocap_sample  # noqa: E402
import world_player  # noqa: E402
from khronos_assets import khronos  # noqa: E402
from skinned_mesh import skinned_glb, trim_bvh  # noqa: E402

SAMPLES = HERE.parent / "samples"


def cmu_character(folder: Path, **options) -> Path:
    """A skinned character around the first real CMU clip (skips without the clips)."""
    names = mocap_sample.cmu_clip_names()
    if not names:
        pytest.skip(mocap_sample.MOCAP_HOW)
    bvh = folder / "cmu.bvh"
    bvh.write_text(trim_bvh(mocap_sample.cmu_clip_text(names[0]), 120))
    out = folder / "cmu_character.glb"
    skinned_glb(bvh, out, **options)
    return out


@pytest.fixture(scope="module")
def walk_character(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("character") / "walk.glb"
    skinned_glb(SAMPLES / "walk.bvh", out, metres_per_unit=0.01, morph=True, weights="uint8", second_animation=True)
    return out


# --------------------------------------------------------------------------- the reader's arrays


@pytest.mark.parametrize("weights, divisor", [("float", None), ("uint8", 255), ("uint16", 65535)])
def test_weights_are_decoded_as_the_spec_says(tmp_path, weights, divisor):
    out = tmp_path / "c.glb"
    skinned_glb(SAMPLES / "walk.bvh", out, metres_per_unit=0.01, weights=weights)
    mesh = meshes_of(quatanim.load(str(out)))[0]
    assert mesh.skinned and mesh.influences.shape == mesh.weights.shape == (mesh.positions.shape[0], 4)
    np.testing.assert_allclose(mesh.weights.sum(axis=1), 1.0, atol=1e-6)  # the builder rounds to sum exactly
    if divisor is not None:
        np.testing.assert_allclose(mesh.weights * divisor, np.round(mesh.weights * divisor), atol=1e-9)
    assert mesh.inverse_binds.shape == (len(mesh.joints), 4, 4)


def _document(joints_type=5121, weights_type=5126, normalized=False, second_set=False):
    """A hand-built glTF: one joint at (0, 1, 0), a rigid triangle on it and a skinned triangle."""
    import base64
    import json

    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float32)
    joints = np.array([[0, 1, 0, 0]] * 3, dtype=np.uint8 if joints_type == 5121 else np.uint16)
    if weights_type == 5126:
        weights = np.array([[0.5, 0.5, 0, 0]] * 3, dtype=np.float32)
    else:
        weights = np.array([[128, 127, 0, 0]] * 3, dtype=np.uint8)
    blobs = [positions.tobytes(), joints.tobytes(), weights.tobytes()]
    if second_set:
        blobs += [np.zeros((3, 4), dtype=np.uint8).tobytes(), np.zeros((3, 4), dtype=np.float32).tobytes()]
    data, views, offset = b"", [], 0
    for blob in blobs:
        views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(blob)})
        data += blob + b"\0" * (-len(blob) % 4)
    accessors = [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                 {"bufferView": 1, "componentType": joints_type, "count": 3, "type": "VEC4"},
                 {"bufferView": 2, "componentType": weights_type, "count": 3, "type": "VEC4",
                  **({"normalized": True} if normalized else {})}]
    attributes = {"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 2}
    if second_set:
        accessors += [{"bufferView": 3, "componentType": 5121, "count": 3, "type": "VEC4"},
                      {"bufferView": 4, "componentType": 5126, "count": 3, "type": "VEC4"}]
        attributes.update(JOINTS_1=3, WEIGHTS_1=4)
    document = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 2, 3]}],
                "nodes": [{"name": "a", "translation": [0, 1, 0], "children": [1]},
                          {"name": "b", "translation": [0, 1, 0]},
                          {"name": "skinned", "mesh": 0, "skin": 0, "translation": [5, 5, 5]},
                          {"name": "rigid", "mesh": 1, "translation": [0, 0, 2]}],
                "meshes": [{"name": "tri", "primitives": [{"attributes": attributes}]},
                           {"name": "plain", "primitives": [{"attributes": {"POSITION": 0}}]}],
                "skins": [{"joints": [0, 1]}], "accessors": accessors, "bufferViews": views,
                "buffers": [{"byteLength": len(data),
                             "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}]}
    return json.dumps(document).encode()


def test_a_vertex_between_two_joints_is_drawn_as_the_spec_writes_it():
    from quatanim.io.gltf import parse

    asset = parse(_document(), "hand.gltf")
    skinned, rigid = meshes_of(asset)
    skeleton = skeleton_of(asset)
    # no inverseBindMatrices: identity. Joint a at (0,1,0), b at (0,2,0): v' = 0.5 (v + a) + 0.5 (v + b),
    # and the skinned node's own translation (5, 5, 5) is ignored.
    drawn = skin_vertices(skeleton, skinned, None, [0.0])[0]
    np.testing.assert_allclose(drawn, skinned.positions + [0.0, 1.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(skin_vertices(skeleton, rigid, None, [0.0])[0], rigid.positions + [0, 0, 2])
    bounds = skin_bounds(skeleton, [skinned, rigid])
    assert bounds.radii["a"] == pytest.approx(1.0) and bounds.radii["b"] == pytest.approx(1.0)
    assert bounds.radii["rigid"] == pytest.approx(1.0) and bounds.radii["skinned"] == 0.0


def test_a_second_joints_and_weights_set_is_read_and_normalised_weights_decode():
    from quatanim.io.gltf import parse

    mesh = meshes_of(parse(_document(weights_type=5121, normalized=True, second_set=True), "two.gltf"))[0]
    assert mesh.influences.shape == (3, 8)
    np.testing.assert_allclose(mesh.weights[0, :2], [128 / 255, 127 / 255])


@pytest.mark.parametrize("kwargs, message", [(dict(weights_type=5121), "normalized"),
                                             (dict(joints_type=5126), "componentType")])
def test_joints_and_weights_of_types_the_spec_forbids_are_refused(kwargs, message):
    from quatanim.io.gltf import parse

    with pytest.raises(InputError, match=message):
        meshes_of(parse(_document(**kwargs), "bad.gltf"))


def test_weights_that_do_not_sum_to_one_warn_and_shrink_the_share():
    from quatanim.io.gltf import parse
    import json

    document = json.loads(_document())
    asset = parse(json.dumps(document).encode(), "x.gltf")
    mesh = meshes_of(asset)[0]
    mesh.weights = mesh.weights * 1.2  # sums 1.2
    with pytest.warns(SkinWeightWarning, match="do not sum to 1"):
        bounds = skin_bounds(skeleton_of(asset), [mesh])
    assert bounds.shares["a"] == pytest.approx(1 / 1.2)
    mesh.weights = mesh.weights / 1.2 * 1.001  # within 2e-3: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", SkinWeightWarning)
        skin_bounds(skeleton_of(asset), [mesh])


def test_a_file_without_mesh_has_none():
    assert meshes_of(quatanim.load(str(SAMPLES / "walk.bvh"))) == []


# --------------------------------------------------------------------------- against independent players


def _straightforward_skin(player: world_player.Player, mesh: Mesh, node_names, times, animation) -> np.ndarray:
    """LBS vertex by vertex from the spec player's world matrices: Σ_i w_i · world_{j_i} · IBM_{j_i} · v."""
    worlds = player.world(times, animation)  # (T, N, 4, 4)
    nodes = [node_names.index(name) for name in mesh.joints]
    out = np.zeros((len(times), mesh.positions.shape[0], 3))
    for t in range(len(times)):
        for v, position in enumerate(mesh.positions):
            point = np.append(position, 1.0)
            for joint, weight in zip(mesh.influences[v], mesh.weights[v]):
                if weight:
                    out[t, v] += weight * (worlds[t, nodes[joint]] @ mesh.inverse_binds[joint] @ point)[:3]
    return out


def test_the_normalised_player_skins_as_the_spec_player_composes(walk_character):
    asset = quatanim.load(str(walk_character))
    mesh = meshes_of(asset)[0]
    reference = world_player.load_player(walk_character)
    times = np.linspace(0.0, asset.clips[0].time_range[1], 5)
    expected = _straightforward_skin(reference, replace_targets(mesh), asset.source.node_names, times, 0)
    drawn = skin_vertices(skeleton_of(asset), replace_targets(mesh), asset.clips[0], times)
    np.testing.assert_allclose(drawn, expected, atol=1e-6)  # float32 keys, as both read them


def replace_targets(mesh: Mesh) -> Mesh:
    """The mesh without its morph targets (the spec player composes nodes only)."""
    from dataclasses import replace

    return replace(mesh, targets=np.zeros((0, 0, 3)), default_weights=np.zeros(0))


def _against_three(path: Path, atol: float):
    from three_skin import three_vertices

    asset = quatanim.load(str(path))
    skeleton = skeleton_of(asset)
    meshes = meshes_of(asset)
    assert meshes
    per_animation = []
    for clip in asset.clips:
        start, end = clip.time_range
        per_animation.append(np.linspace(start, end + 0.05, 13))  # past the end: held
    drawn = three_vertices(path, per_animation)
    for a, clip in enumerate(asset.clips):
        for mesh in meshes:
            node = asset.source.node_names.index(mesh.node)
            ours = skin_vertices(skeleton, mesh, clip, per_animation[a], "three")
            np.testing.assert_allclose(ours, drawn[a][node], atol=atol, err_msg=f"{path.name} {clip.name} {mesh.name}")


@pytest.mark.parametrize("name", ["SimpleSkin", "RiggedSimple", "RiggedFigure"])
def test_the_three_player_draws_every_vertex_as_three_js(name):
    _against_three(khronos(name), 1e-5)


def test_the_three_player_draws_the_character_as_three_js(walk_character):
    _against_three(walk_character, 1e-6)  # morph targets, normalized uint8 weights, two animations


def test_the_three_player_draws_a_cmu_character_as_three_js(tmp_path):
    _against_three(cmu_character(tmp_path, weights="uint16"), 1e-6)


# --------------------------------------------------------------------------- the LBS bound


def _random_rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), sum_to=st.sampled_from([1.0, 0.9, 1.3]), spread=st.floats(0.0, 0.6))
def test_the_lbs_bound_holds_on_generated_weights_and_poses(seed, sum_to, spread):
    """|Δv| <= Σ_j w_j e_j(r_j) <= s · max_j e_j(r_j) for every vertex, with r_j from skin_bounds."""
    rng = np.random.default_rng(seed)
    joints = 4
    skeleton = Skeleton([f"j{i}" for i in range(joints)], [-1, 0, 1, 1], rng.normal(size=(joints, 3)),
                        rotations=np.array([_random_rotation(rng) for _ in range(joints)]))
    rest = world_transforms(skeleton, None, [0.0])
    inverse = np.tile(np.eye(4), (joints, 1, 1))
    for j in range(joints):
        world = np.eye(4)
        world[:3, :3], world[:3, 3] = rest.linear[0, j], rest.origin[0, j]
        inverse[j] = np.linalg.inv(world)
    count = 40
    influences = np.stack([rng.permutation(joints) for _ in range(count)])
    weights = rng.dirichlet(np.ones(joints), size=count) * sum_to
    weights[rng.random(weights.shape) < 0.3] = 0.0  # some zero weights: not counted in r_j
    weights[:, 0] += 1e-3
    weights *= sum_to / weights.sum(axis=1, keepdims=True)
    mesh = Mesh("m", "j0", rng.normal(size=(count, 3)) * 2.0, joints=list(skeleton.names), inverse_binds=inverse,
                influences=influences, weights=weights)

    def pose(perturb):
        tracks = []
        for j, name in enumerate(skeleton.names):
            q = skeleton.rotations[j] + perturb * rng.normal(size=4)
            tracks.append(Track(name, "rotation", [0.0], [q / np.linalg.norm(q)]))
            tracks.append(Track(name, "translation", [0.0], [skeleton.offsets[j] + perturb * rng.normal(size=3)]))
        return Clip("pose", tracks)

    clip_a, clip_b = pose(spread), pose(spread)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SkinWeightWarning)
        bounds = skin_bounds(skeleton, [mesh])
    moved = np.linalg.norm(skin_vertices(skeleton, mesh, clip_a, [0.0])[0] -
                           skin_vertices(skeleton, mesh, clip_b, [0.0])[0], axis=1)
    world_a, world_b = world_transforms(skeleton, clip_a, [0.0]), world_transforms(skeleton, clip_b, [0.0])
    errors = np.array([shell_error(world_a.linear[0, j], world_a.origin[0, j], world_b.linear[0, j],
                                   world_b.origin[0, j], bounds.radii[name]) for j, name in enumerate(skeleton.names)])
    blend = mesh.blend()  # (V, J)
    assert np.all(moved <= blend @ errors + 1e-9)
    assert np.all(moved <= weights.sum(axis=1) * errors.max() + 1e-9)
    # the shares: every joint within E · share keeps every vertex within E
    largest = float(np.max(errors / np.array([bounds.shares[n] for n in skeleton.names])))
    assert moved.max() <= largest + 1e-9


def test_radii_hold_every_vertex_a_joint_moves(walk_character):
    asset = quatanim.load(str(walk_character))
    mesh = meshes_of(asset)[0]
    bounds = skin_bounds(skeleton_of(asset), [mesh], asset.clips)
    for j, name in enumerate(mesh.joints):
        members = ((mesh.influences == j) & (mesh.weights > 0)).any(axis=1)
        local = mesh.positions[members] @ mesh.inverse_binds[j, :3, :3].T + mesh.inverse_binds[j, :3, 3]
        radius = float(np.linalg.norm(local, axis=1).max(initial=0.0))
        assert bounds.radii[name] >= radius - 1e-12
        # the morph target (a bulge of half the tube radius, weight up to 1) widens it by at most that much
        assert bounds.radii[name] <= radius + 0.015 * 1.0001 + 1e-12
    assert bounds.radii["body"] == 0.0  # the skinned mesh's own node moves no vertex


def test_skin_errors_are_zero_for_the_same_animation(walk_character):
    asset = quatanim.load(str(walk_character))
    skeleton = skeleton_of(asset)
    errors = skin_errors(skeleton, asset.clips[0], skeleton, asset.clips[0], meshes_of(asset)[0],
                         np.linspace(0, 1, 7), "three")
    assert errors.shape == (7, meshes_of(asset)[0].positions.shape[0]) and errors.max() == 0.0


def test_a_joint_missing_in_the_other_file_is_named():
    skeleton = Skeleton(["a"], [-1], [[0.0, 0.0, 0.0]])
    mesh = Mesh("m", "elsewhere", np.zeros((1, 3)))
    with pytest.raises(InputError, match="'elsewhere'"):
        skin_vertices(skeleton, mesh, None, [0.0])


def test_the_skinned_sample_is_what_its_script_writes_and_valid(tmp_path):
    from gltf_validator import assert_valid

    out = tmp_path / "skinned_walk.glb"
    skinned_glb(SAMPLES / "walk.bvh", out, metres_per_unit=0.01, weights="uint8", morph=True)
    assert out.read_bytes() == (SAMPLES / "skinned_walk.glb").read_bytes()
    assert_valid(str(SAMPLES / "skinned_walk.glb"))


def test_the_morph_split_of_the_bound():
    """A weight error Δw on a target whose largest delta is 0.1 moves a vertex by at most 0.1 · Δw (rigid joints:
    gain 1); the joints share what is left of E."""
    skeleton = Skeleton(["bone"], [-1], [[0.0, 0.0, 0.0]])
    targets = np.zeros((1, 2, 3))
    targets[0, 1] = [0.0, 0.1, 0.0]
    mesh = Mesh("m", "bone", np.array([[1.0, 0, 0], [0, 0, 1.0]]), joints=["bone"],
                inverse_binds=np.eye(4)[None], influences=np.array([[0], [0]]), weights=np.array([[1.0], [1.0]]),
                targets=targets, default_weights=np.array([1.0]))
    bounds = skin_bounds(skeleton, [mesh])
    assert bounds.gain == pytest.approx(1.0)
    assert bounds.radii["bone"] == pytest.approx(1.1)  # |v| + |w| |δ| at the second vertex
    used = bounds.morph_displacement({"m": np.array([0.5])})
    assert used == pytest.approx(0.05)
    assert bounds.errors(0.1, used)["bone"] == pytest.approx(0.05)
    with pytest.raises(InputError, match="whole bound"):
        bounds.errors(0.05, used)
    # and the drawn vertex moves by exactly |Δw| · |δ| when only the weight changes
    weights = Track("m", "weights", [0.0], [[1.0]])
    other = Track("m", "weights", [0.0], [[0.5]])
    mesh.node = "bone"
    a = skin_vertices(skeleton, mesh, Clip("a", [weights.replace(target="bone")]), [0.0])
    b = skin_vertices(skeleton, mesh, Clip("b", [other.replace(target="bone")]), [0.0])
    assert float(np.linalg.norm(a - b, axis=-1).max()) == pytest.approx(used)
