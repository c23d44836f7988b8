"""tests/world_player.py, the independent player that measures world-space error (issue 20).

Against hand-derived values (a two-bone chain, each interpolation mode, clamping, CUBICSPLINE
tangents scaled by the key interval, normalized integers, byteStride, sparse), scipy's rotations
(matrices, slerp, BVH Euler orders), quatanim's own readers as an agreement check on the samples and
the gltfpack corpus (local values as played, and world matrices composed here with scipy), real CMU
clips (BVH forward kinematics against ``quatanim resample``'s glTF at the frames), and closed forms
of the shell error (translation |d|, rotation 2 D sin(theta/2), both, theta near pi; never above
D sigma_max(dL) + |dt|).
"""

from __future__ import annotations

import base64
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

import world_player as wp
from mocap_sample import CMU_CLIP_SHELL, MOCAP_HOW, cmu_clip_names, mocap_bvh, write_cmu_clip

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "corpus"


# --------------------------------------------------------------------------- a tiny glTF builder


class Doc:
    """A .gltf document with one embedded buffer; ``add`` appends an accessor (and its view)."""

    def __init__(self, nodes, scene_nodes=(0,)):
        self.document = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(scene_nodes)}],
                         "nodes": nodes, "accessors": [], "bufferViews": [], "animations": []}
        self.blob = bytearray()

    def add(self, array, dtype="<f4", kind=None, normalized=False, stride=None, component=None):
        array = np.asarray(array)
        flat = array.reshape(array.shape[0], -1)
        width = flat.shape[1]
        raw = flat.astype(dtype)
        element = raw.dtype.itemsize * width
        if stride:
            padded = np.zeros((flat.shape[0], stride), np.uint8)
            padded[:, :element] = np.frombuffer(raw.tobytes(), np.uint8).reshape(flat.shape[0], element)
            data = padded.tobytes()
        else:
            data = raw.tobytes()
        self.blob += b"\0" * (-len(self.blob) % 4)
        view = {"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data)}
        if stride:
            view["byteStride"] = stride
        self.document["bufferViews"].append(view)
        self.blob += data
        codes = {"<f4": 5126, "<i1": 5120, "<u1": 5121, "<i2": 5122, "<u2": 5123, "<u4": 5125}
        accessor = {"bufferView": len(self.document["bufferViews"]) - 1, "componentType": component or codes[dtype],
                    "count": int(flat.shape[0]), "type": kind or {1: "SCALAR", 3: "VEC3", 4: "VEC4", 16: "MAT4"}[width]}
        if normalized:
            accessor["normalized"] = True
        self.document["accessors"].append(accessor)
        return len(self.document["accessors"]) - 1

    def animate(self, channels):
        """``channels``: list of (node, path, times, values, interpolation)."""
        samplers, targets = [], []
        for node, path, times, values, interpolation in channels:
            samplers.append({"input": self.add(np.asarray(times, float)), "output": self.add(values),
                             "interpolation": interpolation})
            targets.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": path}})
        self.document["animations"].append({"samplers": samplers, "channels": targets})

    def write(self, path: Path) -> Path:
        self.document["buffers"] = [{"byteLength": len(self.blob), "uri": "data:application/octet-stream;base64,"
                                     + base64.b64encode(bytes(self.blob)).decode()}]
        path.write_text(json.dumps(self.document))
        return path


def z_quat(degrees):
    """(x, y, z, w) of a rotation about +z."""
    half = np.radians(degrees) / 2
    return np.array([0.0, 0.0, np.sin(half), np.cos(half)])


def chain(tmp_path, interpolation="LINEAR"):
    """Root at (0, 1, 0) turning about z from 0 to 90 degrees over 1 s; a child 2 along its +y."""
    doc = Doc([{"name": "root", "translation": [0, 1, 0], "children": [1]},
               {"name": "tip", "translation": [0, 2, 0]}])
    values = np.array([z_quat(0), z_quat(90)])
    if interpolation == "CUBICSPLINE":
        values = np.stack([np.zeros_like(values), values, np.zeros_like(values)], axis=1).reshape(-1, 4)
    doc.animate([(0, "rotation", [0.0, 1.0], values, interpolation)])
    return wp.load_player(doc.write(tmp_path / f"chain-{interpolation}.gltf"))


# --------------------------------------------------------------------------- hand-derived playback


def test_two_bone_chain_by_hand(tmp_path):
    player = chain(tmp_path)
    world = player.world([-1.0, 0.0, 0.5, 1.0, 7.0])
    tip = world[:, 1, :3, 3]
    r2 = np.sqrt(2.0)
    np.testing.assert_allclose(tip, [[0, 3, 0], [0, 3, 0], [-r2, 1 + r2, 0], [-2, 1, 0], [-2, 1, 0]], atol=1e-12)
    np.testing.assert_allclose(world[:, 0, :3, 3], [[0, 1, 0]] * 5, atol=1e-15)
    # the tip's frame turns with the root: its x axis is the root's
    np.testing.assert_allclose(world[3, 1, :3, 0], [0, 1, 0], atol=1e-12)
    assert player.node_names == ["root", "tip"] and list(player.parents) == [-1, 0]
    np.testing.assert_array_equal(player.key_times(0), [0.0, 1.0])


def test_step_holds_and_cubicspline_with_zero_tangents(tmp_path):
    step = chain(tmp_path, "STEP").world([0.0, 0.5, 0.999, 1.0, 2.0])[:, 1, :3, 3]
    np.testing.assert_allclose(step, [[0, 3, 0]] * 3 + [[-2, 1, 0]] * 2, atol=1e-12)
    # zero tangents: Hermite weights 1/2, 1/2 at the middle, normalised: the 45 degree rotation
    cubic = chain(tmp_path, "CUBICSPLINE").world([0.5])[0, 1, :3, 3]
    np.testing.assert_allclose(cubic, [-np.sqrt(2), 1 + np.sqrt(2), 0], atol=1e-12)


def test_cubicspline_tangents_are_scaled_by_the_key_interval(tmp_path):
    """x: v0 = 0, out-tangent b0 = 2, v1 = 1, a1 = 0, keys at 0 and 2 (t_d = 2). At t = 1 (s = 1/2):
    h00 v0 + t_d h10 b0 + h01 v1 + t_d h11 a1 = 0 + 2 * 1/8 * 2 + 1/2 * 1 + 0 = 1."""
    doc = Doc([{"name": "n"}])
    values = np.array([[0, 0, 0], [0, 0, 0], [2, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 0]], float)
    doc.animate([(0, "translation", [0.0, 2.0], values, "CUBICSPLINE")])
    player = wp.load_player(doc.write(tmp_path / "cubic.gltf"))
    x = player.local([0.0, 1.0, 2.0, 3.0])["translation"][:, 0, 0]
    np.testing.assert_allclose(x, [0.0, 1.0, 1.0, 1.0], atol=1e-7)


def test_normalized_integers_strides_and_sparse(tmp_path):
    doc = Doc([{"name": "a"}, {"name": "b"}, {"name": "c"}], scene_nodes=(0, 1, 2))
    # SHORT normalised: -32768 clamps to -1 (spec: max(c / 32767, -1)); stride 12 for 8-byte elements
    shorts = np.array([[0, 0, 32767, 0], [0, 0, -32768, 0]], np.int16)
    doc.animate([(0, "rotation", [0.0, 1.0], np.zeros((2, 4)), "STEP")])
    doc.document["animations"][0]["samplers"][0]["output"] = doc.add(shorts, "<i2", normalized=True, stride=12)
    # UNSIGNED_BYTE normalised scale: 255 -> 1, 51 -> 0.2
    doc.animate([(1, "scale", [0.0], np.zeros((1, 3)), "LINEAR")])
    doc.document["animations"][1]["samplers"][0]["output"] = doc.add(np.array([[255, 51, 0]], np.uint8), "<u1",
                                                                      normalized=True)
    # BYTE normalised translation: -128 clamps to -1, 127 is 1 (not normalised afterwards, unlike rotations)
    doc.animate([(2, "translation", [0.0], np.zeros((1, 3)), "LINEAR")])
    doc.document["animations"][2]["samplers"][0]["output"] = doc.add(np.array([[-128, 127, 64]], np.int8), "<i1",
                                                                      normalized=True)
    player = wp.load_player(doc.write(tmp_path / "ints.gltf"))
    np.testing.assert_array_equal(player.local([0.0], 2)["translation"][0, 2], [-1.0, 1.0, 64 / 127])
    rotation = player.local([0.0, 1.0])["rotation"][:, 0]
    np.testing.assert_allclose(rotation, [[0, 0, 1, 0], [0, 0, -1, 0]], atol=1e-12)
    np.testing.assert_allclose(player.local([0.0], 1)["scale"][0, 1], [1.0, 0.2, 0.0], atol=1e-12)

    # sparse: zeros, then values at indices 1 and 3
    doc2 = Doc([{"name": "n"}])
    times = doc2.add(np.array([0.0, 1.0, 2.0, 3.0]))
    indices = doc2.add(np.array([1, 3], np.uint16), "<u2")
    values = doc2.add(np.array([[5.0, 0, 0], [7.0, 0, 0]]))
    sparse_accessor = {"componentType": 5126, "count": 4, "type": "VEC3",
                       "sparse": {"count": 2, "indices": {"bufferView": doc2.document["accessors"][indices]["bufferView"],
                                                          "componentType": 5123},
                                  "values": {"bufferView": doc2.document["accessors"][values]["bufferView"]}}}
    doc2.document["accessors"].append(sparse_accessor)
    doc2.document["animations"].append({"samplers": [{"input": times, "output": 3, "interpolation": "STEP"}],
                                        "channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}]})
    sparse = wp.load_player(doc2.write(tmp_path / "sparse.gltf"))
    np.testing.assert_allclose(sparse.local([0.0, 1.0, 2.0, 3.0])["translation"][:, 0, 0], [0, 5, 0, 7])


def test_matrix_nodes_and_glb_container(tmp_path):
    matrix = np.eye(4)
    matrix[:3, 3] = [1.0, 2.0, 3.0]
    doc = Doc([{"name": "m", "matrix": matrix.T.ravel().tolist(), "children": [1]},
               {"name": "child", "translation": [0, 0, 1], "rotation": list(z_quat(90)), "scale": [2, 2, 2]}])
    doc.add(np.zeros((1, 3)))     # a buffer with some bytes
    gltf = doc.write(tmp_path / "m.gltf")
    # the same document as GLB (BIN chunk instead of the data URI)
    document = json.loads(gltf.read_text())
    blob = bytes(doc.blob) + b"\0" * (-len(doc.blob) % 4)
    document["buffers"] = [{"byteLength": len(doc.blob)}]
    text = json.dumps(document).encode()
    text += b" " * (-len(text) % 4)
    glb = tmp_path / "m.glb"
    glb.write_bytes(b"glTF" + (2).to_bytes(4, "little") + (28 + len(text) + len(blob)).to_bytes(4, "little")
                    + len(text).to_bytes(4, "little") + b"JSON" + text + len(blob).to_bytes(4, "little") + b"BIN\0" + blob)
    for path in (gltf, glb):
        world = wp.load_player(path).world([0.0], None)[0]
        np.testing.assert_allclose(world[1, :3, 3], [1, 2, 4])
        np.testing.assert_allclose(world[1, :3, :3], 2 * Rotation.from_euler("z", 90, degrees=True).as_matrix(),
                                   atol=1e-12)


# --------------------------------------------------------------------------- against scipy


def test_rotation_matrices_and_slerp_match_scipy(tmp_path):
    rng = np.random.default_rng(20)
    quats = Rotation.random(50, random_state=rng).as_quat()
    np.testing.assert_allclose(wp.quaternion_matrices(quats), Rotation.from_quat(quats).as_matrix(), atol=1e-12)
    times = np.sort(rng.uniform(0, 10, 12))
    times[0], times[-1] = 0.0, 10.0
    keys = Rotation.random(12, random_state=rng).as_quat()
    keys[::3] *= -1      # stored with flipped signs: the spec's slerp takes the short way all the same
    channel = wp.Channel(0, "rotation", times, keys, "LINEAR")
    at = rng.uniform(0, 10, 400)
    ours = Rotation.from_quat(wp.sample(channel, at))
    theirs = Slerp(times, Rotation.from_quat(keys))(at)
    assert np.max((ours.inv() * theirs).magnitude()) < 1e-9


@pytest.mark.parametrize("written, expected", [
    ("0.0333333", np.arange(5) / 30), ("0.008333", np.arange(5) / 120), ("0.0083333", np.arange(5) / 120),
    ("0.0417", np.arange(5) / 24), ("0.0334", np.arange(5) * 0.0334), ("0.5", np.arange(5) * 0.5),
    ("0.04", np.arange(5) / 25), ("0.125", np.arange(5) / 8)])
def test_bvh_frame_times_follow_the_readme_rule(written, expected):
    """Frame i at i/N when Frame Time is 1/N rounded to its decimals (the manual, docs/formats.md "BVH"), by hand."""
    np.testing.assert_array_equal(wp.bvh_frame_times(5, written), expected)


@pytest.mark.parametrize("order", ["ZXY", "XYZ", "ZYX", "YXZ"])
def test_bvh_rotation_order_position_channels_and_end_sites(tmp_path, order):
    rng = np.random.default_rng(7)
    angles = rng.uniform(-170, 170, (4, 2, 3))
    channels = " ".join(f"{axis}rotation" for axis in order)
    lines = ["HIERARCHY", "ROOT hips", "{", "OFFSET 1 2 3", f"CHANNELS 6 Xposition Yposition Zposition {channels}",
             "JOINT knee", "{", "OFFSET 0 -4 0", f"CHANNELS 3 {channels}", "End Site", "{", "OFFSET 0 -3 0", "}", "}",
             "}", "MOTION", "Frames: 4", "Frame Time: 0.5"]
    positions = rng.uniform(-1, 1, (4, 3))
    for frame in range(4):
        lines.append(" ".join(f"{v:.10f}" for v in [*positions[frame], *angles[frame, 0], *angles[frame, 1]]))
    path = tmp_path / "x.bvh"
    path.write_text("\n".join(lines) + "\n")
    player = wp.load_player(path)
    assert player.node_names == ["hips", "knee", wp.end_site_name("knee")] == ["hips", "knee", "knee_end"]
    world = player.world(np.arange(4) * 0.5)
    hips = Rotation.from_euler(order, angles[:, 0], degrees=True)     # intrinsic, in the listed order
    knee = Rotation.from_euler(order, angles[:, 1], degrees=True)
    np.testing.assert_allclose(world[:, 0, :3, 3], positions, atol=1e-9)       # positions replace the offset
    np.testing.assert_allclose(world[:, 0, :3, :3], hips.as_matrix(), atol=1e-9)
    np.testing.assert_allclose(world[:, 1, :3, 3], positions + hips.apply([0, -4, 0]), atol=1e-9)
    end = positions + hips.apply([0, -4, 0]) + (hips * knee).apply([0, -3, 0])
    np.testing.assert_allclose(world[:, 2, :3, 3], end, atol=1e-9)
    # between frames: slerp of the local rotations, lerp of the positions
    middle = player.world([0.25])[0]
    expected = Slerp([0, 0.5], hips[:2])([0.25])
    np.testing.assert_allclose(middle[0, :3, :3], expected.as_matrix()[0], atol=1e-9)
    np.testing.assert_allclose(middle[0, :3, 3], positions[:2].mean(axis=0), atol=1e-9)


# --------------------------------------------------------------------------- agreement with quatanim


def _quatanim_locals(path, times):
    """``{(node name, path): (T, k) values}`` as quatanim plays the file (rotations w, x, y, z)."""
    import quatanim.io
    from quatanim.resample import play_tracks

    asset = quatanim.io.load(str(path))
    tracks = [t for t in asset.clips[0].tracks if t.path in wp.TRS_PATHS]
    return {(t.target, t.path): v for t, v in zip(tracks, play_tracks(tracks, times, method="auto"))}


#: The rotation angle (rad) within which quatanim and this player (meshoptimizer's decoder) agree.
#: Measured: 1.7e-9 (rig.glb), 4.6e-7 (gltfpack's normalised int16 keys, slerped unnormalised as the spec
#: says vs normalised first); -cc and KHR allow one QUATERNION-filter unit in 12 bits (issue 20: quatanim's
#: decoder scales before reconstructing w, meshoptimizer 1.x after: up to 0.0033 degrees, 5.8e-5 rad).
AGREEMENT = {"rig.glb": 1e-8, "rig_c.glb": 1e-6, "rig_cc.glb": 1e-4, "rig_khr.glb": 1e-4}


@pytest.mark.parametrize("name", sorted(AGREEMENT))
def test_agrees_with_quatanim_on_the_samples_and_gltfpack_corpus(name):
    path = ROOT / "samples" / name if name == "rig.glb" else CORPUS / name
    player = wp.load_player(path)
    times = wp.dense_times(player.key_times(0), 3)
    times = np.concatenate([[-0.5], times, [times[-1] + 0.5]])
    local = player.local(times, 0)
    theirs = _quatanim_locals(path, times)
    index = {n: i for i, n in enumerate(player.node_names)}
    assert theirs
    for (node, kind), values in theirs.items():
        ours = local[kind][:, index[node]]
        if kind == "rotation":
            angle = (Rotation.from_quat(ours).inv() * Rotation.from_quat(values[:, [1, 2, 3, 0]])).magnitude()
            assert angle.max() < AGREEMENT[name], (node, angle.max())
        else:
            np.testing.assert_allclose(ours, values, atol=1e-6, err_msg=f"{node} {kind}")
    # world: the hierarchy composed here with scipy from quatanim's local values
    world = player.world(times, 0)
    rest = player.local(times, None)
    expected = np.zeros_like(world)
    for node in player.order:
        t = rest["translation"][:, node].copy()
        q = rest["rotation"][:, node].copy()
        s = rest["scale"][:, node].copy()
        name_ = player.node_names[node]
        t = theirs.get((name_, "translation"), t)
        q = theirs[(name_, "rotation")][:, [1, 2, 3, 0]] if (name_, "rotation") in theirs else q
        s = theirs.get((name_, "scale"), s)
        m = np.zeros((times.size, 4, 4))
        m[:, :3, :3] = Rotation.from_quat(q).as_matrix() * s[:, None, :]
        m[:, :3, 3], m[:, 3, 3] = t, 1.0
        if node in player.matrix and not any(c.node == node for c in player.animations[0]):
            m[:] = player.matrix[node]
        parent = player.parents[node]
        expected[:, node] = m if parent < 0 else expected[:, parent] @ m
    assert np.max(np.abs(world - expected)) < 5 * AGREEMENT[name]


@pytest.mark.parametrize("clip", ["synthetic", 0, 1])
def test_bvh_forward_kinematics_agrees_with_quatanim_resample_at_the_frames(tmp_path, clip):
    """A BVH played here vs ``quatanim resample --fps 30``'s glTF of it, at the glTF's frames (which are
    BVH sample times, so the two must agree to float32 storage): the synthetic capture of
    mocap_sample.py and two real CMU clips (tests/mocap/README.md)."""
    if clip == "synthetic":
        source = tmp_path / "synthetic.bvh"
        source.write_text(mocap_bvh(frames=120, frame_time=1 / 120))
    else:
        names = cmu_clip_names()
        if len(names) <= clip:
            pytest.skip(MOCAP_HOW)
        source = write_cmu_clip(names[clip], tmp_path)
    base = tmp_path / "base.glb"
    done = subprocess.run([sys.executable, "-m", "quatanim", "resample", str(source), "--fps", "30", "-o", str(base)],
                          capture_output=True)
    assert done.returncode == 0, done.stderr.decode()
    bvh, gltf = wp.load_player(source), wp.load_player(base)
    times = gltf.key_times(0)
    errors = wp.shell_error(bvh, gltf, times, CMU_CLIP_SHELL)
    assert len(errors) == len(gltf.node_names) == sum(not n.endswith("_end") for n in bvh.node_names)
    node, worst, _ = wp.max_error(errors)
    extent = np.max(np.abs(bvh.world(times)[:, :, :3, 3]))      # float32 storage: relative rounding
    assert worst < 1e-6 * (1.0 + extent), (node, worst, extent)
    # between the 30 fps frames the 120 fps capture moves: the player sees that
    assert wp.max_error(wp.shell_error(bvh, gltf, wp.dense_times(times, 3), CMU_CLIP_SHELL))[1] > 1e-4


# --------------------------------------------------------------------------- the shell error


def rigid(rotation: Rotation, translation) -> np.ndarray:
    out = np.zeros(rotation.as_matrix().shape[:-2] + (4, 4))
    out[..., :3, :3] = rotation.as_matrix()
    out[..., :3, 3] = translation
    out[..., 3, 3] = 1.0
    return out


D = 0.03


def test_shell_error_pure_translation_is_its_length():
    rng = np.random.default_rng(1)
    base = Rotation.random(20, random_state=rng)
    shift = rng.normal(size=(20, 3))
    a, b = rigid(base, np.zeros(3)), rigid(base, shift)
    np.testing.assert_allclose(wp.shell_distance(a, b, D), np.linalg.norm(shift, axis=-1), rtol=1e-12)
    np.testing.assert_allclose(wp.sphere_shell_max(a, b, D), np.linalg.norm(shift, axis=-1), rtol=1e-12)


def test_shell_error_pure_rotation_is_2D_sin_half_angle():
    rng = np.random.default_rng(2)
    theta = np.concatenate([rng.uniform(0, np.pi, 30), [1e-9, np.pi - 1e-9, np.pi]])
    axes = rng.normal(size=(theta.size, 3))
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    base = Rotation.random(theta.size, random_state=rng)
    origin = rng.normal(size=(theta.size, 3))
    a = rigid(base, origin)
    b = rigid(base * Rotation.from_rotvec(axes * theta[:, None]), origin)
    exact = 2 * D * np.sin(theta / 2)
    np.testing.assert_allclose(wp.rigid_shell_max(a, b, D), exact, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(wp.shell_distance(a, b, D), exact, rtol=1e-9, atol=1e-15)
    sampled = wp.sphere_shell_max(a, b, D)
    assert np.all(sampled <= exact * (1 + 1e-12)) and np.all(sampled >= exact * 0.99)


def test_shell_error_rotation_and_translation_combined():
    theta = 0.3
    a = rigid(Rotation.identity(), [0, 0, 0])
    turn = Rotation.from_rotvec([0, 0, theta])
    chord = 2 * D * np.sin(theta / 2)
    # along the axis: the two add in quadrature
    np.testing.assert_allclose(wp.shell_distance(a, rigid(turn, [0, 0, 0.01]), D), np.hypot(chord, 0.01), rtol=1e-12)
    # across the axis: they add
    np.testing.assert_allclose(wp.shell_distance(a, rigid(turn, [0.01, 0, 0]), D), chord + 0.01, rtol=1e-12)
    # random rigid pairs: the derived maximum is attained (a dense sphere comes within 1e-3) and never beaten
    rng = np.random.default_rng(3)
    a = rigid(Rotation.random(40, random_state=rng), rng.normal(scale=0.02, size=(40, 3)))
    b = rigid(Rotation.random(40, random_state=rng), rng.normal(scale=0.02, size=(40, 3)))
    exact = wp.rigid_shell_max(a, b, D)
    dense = wp.sphere_shell_max(a, b, D, wp.fibonacci_sphere(40000))
    assert np.all(dense <= exact * (1 + 1e-12)) and np.all(dense >= exact * (1 - 1e-3))
    assert np.all(exact <= wp.shell_upper_bound(a, b, D) * (1 + 1e-12))


def test_sphere_maximum_never_exceeds_the_closed_form_bound():
    rng = np.random.default_rng(4)
    a = np.tile(np.eye(4), (200, 1, 1))
    b = np.tile(np.eye(4), (200, 1, 1))
    a[:, :3, :] += rng.normal(scale=0.3, size=(200, 3, 4))    # any affine: scale, shear, reflection
    b[:, :3, :] += rng.normal(scale=0.3, size=(200, 3, 4))
    bound = wp.shell_upper_bound(a, b, D)
    for points in (64, 256, 4096):
        assert np.all(wp.sphere_shell_max(a, b, D, wp.fibonacci_sphere(points)) <= bound * (1 + 1e-12))
    assert not np.any(wp.is_rigid(a))
    np.testing.assert_array_equal(wp.shell_distance(a, b, D), wp.sphere_shell_max(a, b, D))


def test_fibonacci_sphere_is_unit_and_even():
    points = wp.fibonacci_sphere(500)
    np.testing.assert_allclose(np.linalg.norm(points, axis=-1), 1.0, atol=1e-12)
    assert np.all(np.abs(points.mean(axis=0)) < 0.01)


def test_shell_error_between_files_by_name_and_helpers(tmp_path):
    a = chain(tmp_path)
    b = chain(tmp_path, "STEP")
    times = np.array([0.0, 0.5, 1.0])
    errors = wp.shell_error(a, b, times, 0.5)
    assert set(errors) == {"root", "tip"}
    # at 0.5 the LINEAR root is 45 degrees ahead of the STEP root
    np.testing.assert_allclose(errors["root"], [0, 2 * 0.5 * np.sin(np.pi / 8), 0], atol=1e-12)
    tip_offset = np.linalg.norm([-np.sqrt(2), np.sqrt(2) - 2])     # tip origins 2 * 2 sin(22.5 deg) apart
    np.testing.assert_allclose(errors["tip"][1], tip_offset + 2 * 0.5 * np.sin(np.pi / 8), rtol=1e-6)  # float32 keys
    node, worst, at = wp.max_error(errors)
    assert (node, at) == ("tip", 1) and worst == errors["tip"][1]
    assert wp.p99_error(errors) <= worst and wp.p99_error(errors) > 0
    assert wp.max_error({}) == (None, 0.0, None) and wp.p99_error({}) == 0.0
    assert set(wp.shell_error(a, b, times, 0.5, match="index")) == {"root", "tip"}
    with pytest.raises(ValueError):
        wp.shell_error(a, b, times, 0.5, match="nope")
    np.testing.assert_allclose(wp.dense_times([0.0, 1.0, 3.0], 3), [0, 0.25, 0.5, 0.75, 1, 1.5, 2, 2.5, 3])


def test_bad_inputs_say_which_file(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n}\n")
    with pytest.raises(wp.PlayerError, match="bad.bvh: no MOTION"):
        wp.load_player(bad)
    doc = Doc([{"name": "same"}, {"name": "same"}], scene_nodes=(0, 1))
    doc.add(np.zeros((1, 3)))
    twins = wp.load_player(doc.write(tmp_path / "twins.gltf"))
    with pytest.raises(wp.PlayerError, match="not unique"):
        wp.shell_error(twins, twins, [0.0], 0.1)
    with pytest.raises(wp.PlayerError, match="no animation 3"):
        twins.world([0.0], 3)
    glb = tmp_path / "v1.glb"
    glb.write_bytes(b"glTF" + (1).to_bytes(4, "little") + (12).to_bytes(4, "little"))
    with pytest.raises(wp.PlayerError, match="GLB version 1"):
        wp.load_player(glb)


def test_the_player_does_not_use_quatanim():
    source = (ROOT / "tests" / "world_player.py").read_text()
    assert "import quatanim" not in source and "from quatanim" not in source
