"""``quatanim diff A B --skin`` (quatanim.diff: SkinDiff, skin_max; issue 27).

Reference: three.js r187's own ``getVertexPosition`` (tests/three_skin.mjs) draws both files on the
grid the report used; the report agrees within 10% and never reports less. Also: the JSON document,
the gate of ``--tolerance-distance``, the picture, and a file without mesh.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import quatanim
from quatanim.diff import diff_assets
from quatanim.skinning import meshes_of

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import mocap_sample  # noqa: E402
from khronos_assets import khronos  # noqa: E402
from skinned_mesh import skinned_glb, trim_bvh  # noqa: E402

SAMPLES = HERE.parent / "samples"


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """A walk character and its compression at a 3 cm shell (vertices far from their joints move more)."""
    from quatanim.compress import compress_asset

    folder = tmp_path_factory.mktemp("pair")
    source = folder / "walk.glb"
    skinned_glb(SAMPLES / "walk.bvh", source, metres_per_unit=0.01, second_animation=True, weights="uint16")
    data, _ = compress_asset(quatanim.load(str(source)), 0.0001, 0.03)
    out = folder / "walk_small.glb"
    out.write_bytes(data)
    return source, out


def three_max(a: Path, b: Path, report) -> dict:
    """Per (animation, mesh), the largest vertex displacement three.js draws on the report's grid."""
    from three_skin import three_vertices

    asset = quatanim.load(str(a))
    names = [clip.name for clip in asset.clips]
    grids = [next(s.times for s in report.skin if s.animation == name) for name in names]
    drawn_a, drawn_b = three_vertices(a, grids), three_vertices(b, grids)
    found = {}
    for index, name in enumerate(names):
        for node, vertices in drawn_a[index].items():
            label = next(m.name for m in meshes_of(asset) if
                         asset.source.node_names.index(m.node) == node)
            found[name, label] = float(np.linalg.norm(vertices - drawn_b[index][node], axis=-1).max())
    return found


def _agrees_with_three(a: Path, b: Path):
    both = diff_assets(quatanim.load(str(a)), quatanim.load(str(b)), skin=True)
    three_only = diff_assets(quatanim.load(str(a)), quatanim.load(str(b)), skin=True, player="three")
    seen = three_max(a, b, both)
    assert seen
    for entry, alone in zip(both.skin, three_only.skin):
        drawn = seen[entry.animation, entry.mesh]
        assert entry.max >= drawn * (1 - 1e-9), "diff --skin reported less than three.js draws"
        assert abs(alone.max - drawn) <= 0.10 * drawn + 1e-12, (alone.max, drawn)


def test_diff_skin_agrees_with_three_js_and_never_reports_less(pair):
    _agrees_with_three(*pair)


def test_diff_skin_agrees_with_three_js_on_a_cmu_character(tmp_path):
    from quatanim.compress import compress_asset

    names = mocap_sample.cmu_clip_names()
    if not names:
        pytest.skip(mocap_sample.MOCAP_HOW)
    bvh = tmp_path / "cmu.bvh"
    bvh.write_text(trim_bvh(mocap_sample.cmu_clip_text(names[-1]), 120))
    source = tmp_path / "cmu.glb"
    skinned_glb(bvh, source)
    out = tmp_path / "cmu_small.glb"
    out.write_bytes(compress_asset(quatanim.load(str(source)), 0.0001, 0.03)[0])
    _agrees_with_three(source, out)


@pytest.mark.parametrize("name", ["RiggedFigure", "RiggedSimple"])
def test_diff_skin_agrees_with_three_js_on_the_khronos_characters(tmp_path, name):
    from quatanim.compress import compress_asset

    source = khronos(name)
    out = tmp_path / f"{name}.glb"
    out.write_bytes(compress_asset(quatanim.load(str(source)), 0.001, 0.03)[0])
    _agrees_with_three(source, out)


def test_the_json_document_and_the_gate(run_cli, pair, tmp_path):
    a, b = pair
    result = run_cli(["diff", str(a), str(b), "--skin", "--json"])
    assert result.status == 0, result.stderr
    document = json.loads(result.stdout)
    assert document["skin"] and {"mesh", "max", "p99", "at", "vertex", "unit", "player"} <= set(document["skin"][0])
    assert document["skin_max"] == max(entry["max"] for entry in document["skin"])
    assert {entry["animation"] for entry in document["skin"]} == {"walk", "walk_tail"}  # every animation
    assert all(entry["player"] in ("normalised", "three") for entry in document["skin"])
    assert all(0 <= entry["p99"] <= entry["max"] for entry in document["skin"])
    worst = document["skin_max"]
    assert worst > 0
    over = run_cli(["diff", str(a), str(b), "--skin", "--tolerance-distance", f"{worst * 0.9:.9g}", "-q"])
    assert over.status == 1
    over = run_cli(["diff", str(a), str(b), "--skin", "--tolerance-distance", f"{worst * 0.9:.9g}"])
    assert over.status == 1 and "gate failed: skin" in over.stderr
    under = run_cli(["diff", str(a), str(b), "--skin", "--tolerance-distance", f"{worst * 1.1:.9g}",
                     "--allow-missing"])
    assert under.status == 0, under.stderr


def test_the_same_file_differs_by_nothing(run_cli, pair):
    result = run_cli(["diff", str(pair[0]), str(pair[0]), "--skin", "--json", "--tolerance-distance", "1e-12"])
    assert result.status == 0 and json.loads(result.stdout)["skin_max"] == 0.0


def test_the_plot_draws_each_mesh_with_the_tolerance(run_cli, pair, tmp_path):
    picture = tmp_path / "skin.png"
    result = run_cli(["diff", str(pair[0]), str(pair[1]), "--skin", "--plot", str(picture),
                      "--tolerance-distance", "0.0001"])
    assert result.status in (0, 1) and picture.exists() and picture.stat().st_size > 1000


def test_a_file_without_mesh_is_refused(run_cli):
    result = run_cli(["diff", str(SAMPLES / "walk.bvh"), str(SAMPLES / "walk.bvh"), "--skin"])
    assert result.status == 1 and "mesh" in result.stderr
