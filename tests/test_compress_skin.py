"""``quatanim compress --shell skin`` and ``--error-for`` / ``--shell-for`` (quatanim.compress.skin; issue 27).

The bound is checked where it shows: every vertex of the compressed character, over every animation,
as three.js r187 draws it (its own ``getVertexPosition``, tests/three_skin.mjs) and as the spec player
(tests/world_player.py, skinned here with plain numpy) draws it, against the input drawn the same
way. Characters: the Khronos RiggedFigure and RiggedSimple (when ``../shared/khronos`` has them), a walk
built around ``samples/walk.bvh`` (two animations, a morph target, uint8 weights) and one around a real
CMU clip.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import quatanim
from quatanim.skinning import meshes_of

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import mocap_sample  # noqa: E402
import world_player  # noqa: E402
from khronos_assets import khronos  # noqa: E402
from skinned_mesh import skinned_glb, trim_bvh  # noqa: E402

SAMPLES = HERE.parent / "samples"
ERROR = 0.0001  # ACL's 0.01 cm, in metres


@pytest.fixture(scope="module")
def walk_character(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("walk") / "walk.glb"
    skinned_glb(SAMPLES / "walk.bvh", out, metres_per_unit=0.01, morph=True, weights="uint8", second_animation=True)
    return out


def cmu_character(folder: Path) -> Path:
    names = mocap_sample.cmu_clip_names()
    if not names:
        pytest.skip(mocap_sample.MOCAP_HOW)
    bvh = folder / "cmu.bvh"  # one second of a real clip (120 frames): the test's time goes to three.js
    bvh.write_text(trim_bvh(mocap_sample.cmu_clip_text(names[len(names) // 2]), 120))
    base = folder / "cmu_base.glb"
    skinned_glb(bvh, base)
    return base


def spec_vertices(path: Path, times, animation: int) -> dict[int, np.ndarray]:
    """Per skinned mesh node, the vertices as the spec player draws them: Σ w · world · IBM · v (numpy, here)."""
    player = world_player.load_player(path)
    document, buffers = world_player.read_gltf(str(path))
    views = world_player._meshopt_views(str(path), document, buffers)
    worlds = player.world(np.asarray(times), animation)
    found = {}
    for index, node in enumerate(document["nodes"]):
        if "mesh" not in node or "skin" not in node:
            continue
        skin = document["skins"][node["skin"]]
        inverse = world_player.read_accessor(document, buffers, views, skin["inverseBindMatrices"])
        inverse = inverse.reshape(-1, 4, 4).transpose(0, 2, 1)
        parts = []
        for primitive in document["meshes"][node["mesh"]]["primitives"]:
            attributes = primitive["attributes"]
            positions = world_player.read_accessor(document, buffers, views, attributes["POSITION"])
            joints = world_player.read_accessor(document, buffers, views, attributes["JOINTS_0"]).astype(int)
            weights = world_player.read_accessor(document, buffers, views, attributes["WEIGHTS_0"])
            skinning = worlds[:, np.asarray(skin["joints"])] @ inverse  # (T, J, 4, 4)
            blended = np.einsum("vk,tvkab->tvab", weights, skinning[:, joints])
            homogeneous = np.hstack([positions, np.ones((len(positions), 1))])
            parts.append(np.einsum("tvab,vb->tva", blended, homogeneous)[..., :3])
        found[index] = np.concatenate(parts, axis=1)
    return found


def grids(path: Path) -> list[np.ndarray]:
    player = world_player.load_player(path)
    return [world_player.dense_times(player.key_times(a), inner=3) for a in range(len(player.animations))]


def assert_every_vertex_within(source: Path, out: Path, error: float, spec: bool = True) -> float:
    """Every vertex of every mesh of ``out``, every animation, within ``error`` of ``source``'s: in three.js and
    (skinned meshes without morph targets) in the spec player. Returns the largest seen."""
    from three_skin import three_vertices

    times = grids(source)
    worst = 0.0
    drawn_a, drawn_b = three_vertices(source, times), three_vertices(out, times)
    for a, t in enumerate(times):
        for node, vertices in drawn_a[a].items():
            moved = float(np.linalg.norm(vertices - drawn_b[a][node], axis=-1).max())
            assert moved <= error, f"three.js: {out.name} animation {a} mesh node {node}: {moved:.6g} > {error:g}"
            worst = max(worst, moved)
        if spec:
            spec_a, spec_b = spec_vertices(source, t, a), spec_vertices(out, t, a)
            for node in spec_a:
                moved = float(np.linalg.norm(spec_a[node] - spec_b[node], axis=-1).max())
                assert moved <= error, f"spec player: {out.name} animation {a} node {node}: {moved:.6g} > {error:g}"
                worst = max(worst, moved)
    return worst


def compress_skin(run_cli, source: Path, folder: Path, *extra) -> tuple[Path, dict]:
    out, report = folder / f"{source.stem}_skin.glb", folder / f"{source.stem}_skin.json"
    result = run_cli(["compress", str(source), "-o", str(out), "--error", str(ERROR), "--shell", "skin",
                      "--report", str(report), "-q", *extra])
    assert result.status == 0, result.stderr
    document = json.loads(report.read_text())
    return out, document["files"][0] if "files" in document else document


def test_the_walk_character_keeps_every_vertex_within_the_bound(run_cli, tmp_path, walk_character):
    out, record = compress_skin(run_cli, walk_character, tmp_path)
    assert record["skin"]["skin_max"] <= ERROR
    seen = assert_every_vertex_within(walk_character, out, ERROR, spec=False)  # morph targets: three.js only
    assert seen <= record["skin"]["skin_max"] * (1 + 1e-6) + 1e-12  # the check did not report less


def test_a_cmu_character_keeps_every_vertex_within_the_bound(run_cli, tmp_path):
    source = cmu_character(tmp_path)
    out, record = compress_skin(run_cli, source, tmp_path)
    assert_every_vertex_within(source, out, ERROR)
    assert record["bytes_out"] < record["bytes_in"]


@pytest.mark.parametrize("name", ["RiggedFigure", "RiggedSimple"])
def test_the_khronos_characters_keep_every_vertex_within_the_bound(run_cli, tmp_path, name):
    source = khronos(name)
    out, _ = compress_skin(run_cli, source, tmp_path)
    assert_every_vertex_within(source, out, ERROR)


def test_the_radius_comes_from_the_mesh_and_every_node_has_its_bound(run_cli, tmp_path, walk_character):
    _, record = compress_skin(run_cli, walk_character, tmp_path, "--error-for", "Left*=0.00005")
    nodes = {entry["node"]: entry for entry in record["nodes"]}
    assert nodes["LeftLeg"]["bound"] == pytest.approx(0.00005) and nodes["Spine"]["bound"] == pytest.approx(ERROR)
    assert nodes["body"]["shell"] == 0.0  # the skinned mesh's own node moves no vertex
    # the leg's tube reaches ~45 cm below the knee (and a 1.5 cm bulge): far beyond a fixed 3 cm shell
    assert nodes["LeftLeg"]["shell"] > 0.4
    for entry in nodes.values():
        assert entry["max_error"] <= entry["bound"] * (1 + 1e-9)


def test_a_tighter_bound_for_the_feet_costs_bytes_and_holds(run_cli, tmp_path, walk_character):
    _, loose = compress_skin(run_cli, walk_character, tmp_path)
    folder = tmp_path / "tight"
    folder.mkdir()
    out, tight = compress_skin(run_cli, walk_character, folder, "--error-for", "*Leg=0.00001")
    assert tight["bytes_out"] >= loose["bytes_out"]
    nodes = {entry["node"]: entry for entry in tight["nodes"]}
    assert nodes["LeftLeg"]["max_error"] <= 0.00001 * (1 + 1e-9)


# --------------------------------------------------------------------------- usage errors: exit 2, nothing written


def _meshless(tmp_path: Path) -> Path:
    """samples/rig.glb without its meshes: an animation-only glTF."""
    from quatanim.io.gltf.container import parse_json, serialise, split_glb

    json_bytes, binary = split_glb((SAMPLES / "rig.glb").read_bytes(), "rig.glb")
    document = parse_json(json_bytes, "rig.glb")
    for node in document["nodes"]:
        node.pop("mesh", None)
    document.pop("meshes", None)
    out = tmp_path / "meshless.glb"
    out.write_bytes(serialise(document, binary, "glb"))
    assert meshes_of(quatanim.load(str(out))) == []
    return out


@pytest.mark.parametrize("case, args, message", [
    ("meshless", ["--error", "0.0001", "--shell", "skin"], "has none"),
    ("bvh", ["--error", "0.01", "--shell", "skin"], "has none"),
    ("walk", ["--error", "0.0001", "--error-for", "*foot*=0.00001"], "'*foot*' matches no node"),
    ("walk", ["--error", "0.0001", "--shell-for", "Nope=0.1"], "'Nope' matches no node"),
    ("walk", ["--error", "0.0001", "--error-for", "*Foot*"], "PATTERN=VALUE"),
    ("walk", ["--error", "0.0001", "--error-for", "*Leg=abc"], "PATTERN=VALUE"),
    ("walk", ["--error", "0.0001", "--shell", "skinny"], "or 'skin'"),
])
def test_usage_errors_exit_2_and_write_nothing(run_cli, tmp_path, walk_character, case, args, message):
    source = {"meshless": lambda: _meshless(tmp_path), "bvh": lambda: SAMPLES / "walk.bvh",
              "walk": lambda: walk_character}[case]()
    out = tmp_path / "o.glb"
    result = run_cli(["compress", str(source), "-o", str(out), *args])
    assert result.status == 2, result.stderr
    assert message in result.stderr and not out.exists()
    if "matches no node" in message:
        assert "Hips" in result.stderr  # it lists some node names


def test_the_api_refuses_a_meshless_file_before_writing(tmp_path):
    from quatanim.errors import UsageError

    out = tmp_path / "o.glb"
    with pytest.raises(UsageError, match="has none"):
        quatanim.compress_file(str(_meshless(tmp_path)), str(out), error=ERROR, shell="skin")
    assert not out.exists()
