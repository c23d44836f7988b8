"""``quatanim diff A B`` end to end: the table, the JSON document scripts rely on, the gate's exit statuses."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from quatanim import io

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def write_csv(path, rows, header="node,time,w,x,y,z"):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in row) for row in rows) + "\n")
    return path


def about_z(degrees):
    half = math.radians(degrees) / 2
    return (math.cos(half), 0.0, 0.0, math.sin(half))


@pytest.fixture
def pair(tmp_path):
    """Two CSVs: 'hip' identical; 'knee' turned by 0.5° at t = 1 in B; 'ankle' only in A."""
    a_rows, b_rows = [], []
    for t, d in ((0.0, 0.0), (1.0, 30.0), (2.0, 45.0)):
        a_rows.append(("hip", t, *about_z(d)))
        b_rows.append(("hip", t, *about_z(d)))
        a_rows.append(("knee", t, *about_z(2 * d)))
        b_rows.append(("knee", t, *about_z(2 * d + (0.5 if t == 1.0 else 0.0))))
        a_rows.append(("ankle", t, *about_z(d)))
    return write_csv(tmp_path / "a.csv", a_rows), write_csv(tmp_path / "b.csv", b_rows)


def test_a_file_against_itself_exits_0_with_zeros(run_cli):
    source = SAMPLES / "rig.glb"
    result = run_cli(["diff", source, source, "--tolerance", "1e-9deg", "--json"])
    assert result.status == 0, result.stderr
    document = json.loads(result.stdout)
    assert set(document) >= {"channels", "only_in_a", "only_in_b"}
    assert document["only_in_a"] == document["only_in_b"] == []
    assert len(document["channels"]) == sum(len(clip.tracks) for clip in io.load(str(source)).clips) == 9
    for channel in document["channels"]:
        assert list(channel) == ["animation", "node", "path", "max", "mean", "at", "unit"]
        assert channel["max"] == channel["mean"] == 0.0
        assert channel["unit"] == {"rotation": "deg", "translation": "units", "scale": "scale",
                                   "weights": "weight"}[channel["path"]]


def test_json_document_names_the_channels_and_what_is_missing(run_cli, pair):
    a, b = pair
    result = run_cli(["diff", a, b, "--json"])
    assert result.status == 0, result.stderr  # no tolerance: a report, not a gate
    document = json.loads(result.stdout)
    knee = next(c for c in document["channels"] if c["node"] == "knee")
    assert knee == {"animation": "a", "node": "knee", "path": "rotation", "max": pytest.approx(0.5, abs=1e-9),
                    "mean": pytest.approx(knee["mean"]), "at": 1.0, "unit": "deg"}
    # Grid 0, 0.5, 1, 1.5, 2 s: 0.5° at the key, slerp carries about half of it to the midpoints.
    assert 0.5 * 1.9 / 5 < knee["mean"] < 0.5 * 2.1 / 5
    hip = next(c for c in document["channels"] if c["node"] == "hip")
    assert hip["max"] == 0.0
    assert document["only_in_a"] == [{"animation": "a", "node": "ankle", "path": "rotation"}]
    assert document["only_in_b"] == []


def test_the_table(run_cli, pair):
    a, b = pair
    result = run_cli(["diff", a, b])
    assert result.status == 0
    lines = result.stdout.decode().splitlines()
    assert lines[0] == "a.csv -> b.csv"
    assert lines[1].split() == ["animation", "node", "path", "max", "mean", "at", "(s)"]
    assert lines[3].split()[:4] == ["a", "knee", "rotation", "0.5°"] and lines[3].split()[-1] == "1"
    assert lines[-1] == "only in a.csv: a ankle rotation"
    assert "2 channels compared; largest rotation difference 0.5° (a knee at 1 s); 1 in one file only" in result.stderr


@pytest.mark.parametrize("args, status, needle", [
    (["--tolerance", "0.4deg"], 1, "gate failed: a knee rotation: 0.5° at 1 s exceeds 0.4°"),
    (["--tolerance", "0.6deg"], 1, "gate failed: a ankle rotation: only in a.csv"),
    (["--tolerance", "0.6deg", "--allow-missing"], 0, None),
    (["--tolerance", "0.4deg", "--allow-missing"], 1, "exceeds 0.4°"),
    (["--tolerance-distance", "1", "--allow-missing"], 0, None),  # rotations are not gated by a distance
    (["--tolerance", "0.6deg", "--allow-missing", "--fps", "3"], 0, None),
])
def test_the_gate(run_cli, pair, args, status, needle):
    a, b = pair
    result = run_cli(["diff", a, b, *args])
    assert result.status == status, result.stderr
    if needle:
        assert needle in result.stderr
    else:
        assert "gate failed" not in result.stderr
    assert result.stdout.decode().startswith("a.csv -> b.csv")  # the report is printed either way


def test_quiet_keeps_only_the_data(run_cli, pair):
    a, b = pair
    result = run_cli(["diff", a, b, "--tolerance", "0.4deg", "-q", "--json"])
    assert result.status == 1 and result.stderr == ""
    json.loads(result.stdout)


def test_translation_gate_and_distance(run_cli, tmp_path):
    header = "node,time,w,x,y,z,tx,ty,tz"
    a = write_csv(tmp_path / "a.csv", [("hip", 0, 1, 0, 0, 0, 0, 0, 0), ("hip", 1, *about_z(10), 1, 0, 0)], header)
    b = write_csv(tmp_path / "b.csv", [("hip", 0, 1, 0, 0, 0, 0, 0, 0), ("hip", 1, *about_z(11), 1, 0.002, 0)],
                  header)
    result = run_cli(["diff", a, b, "--tolerance-distance", "0.001", "--json"])
    assert result.status == 1
    translation = next(c for c in json.loads(result.stdout)["channels"] if c["path"] == "translation")
    assert translation["max"] == pytest.approx(0.002) and translation["unit"] == "units"
    # --distance 0.5: a 1° difference moves a point 0.5 away (no hierarchy in CSV) by 2 · 0.5 · sin(0.5°).
    result = run_cli(["diff", a, b, "--distance", "0.5", "--tolerance-distance", "0.01", "--json"])
    rotation = next(c for c in json.loads(result.stdout)["channels"] if c["path"] == "rotation")
    assert rotation["unit"] == "units" and rotation["max"] == pytest.approx(math.sin(math.radians(0.5)), rel=1e-9)
    assert result.status == 0, result.stderr
    # With --tolerance only, the bound is reduce's 2 D sin(tolerance / 2) = 0.5 sin(…) · 2 for 1.5°: passes.
    assert run_cli(["diff", a, b, "--distance", "0.5", "--tolerance", "1.5deg", "--allow-missing"]).status == 0
    assert run_cli(["diff", a, b, "--distance", "0.5", "--tolerance", "0.9deg"]).status == 1


@pytest.mark.parametrize("args, needle", [
    (["--tolerance", "abc"], "--tolerance"),
    (["--tolerance", "0deg"], "expected an angle > 0"),
    (["--fps", "0"], "expected a finite number > 0"),
    (["--tolerance-distance", "-1"], "expected a finite number > 0"),
    (["--distance", "nan"], "expected a finite number > 0"),
])
def test_usage_errors(run_cli, pair, args, needle):
    a, b = pair
    result = run_cli(["diff", a, b, *args])
    assert result.status == 2, result.stderr
    assert needle in result.stderr


def test_bad_input_is_one_error_line(run_cli, pair, tmp_path):
    a, _ = pair
    result = run_cli(["diff", a, tmp_path / "missing.glb"])
    assert result.status == 1
    assert result.stderr_lines == [result.stderr_lines[0]] and result.stderr.startswith("Error: ")
    assert "missing.glb" in result.stderr and result.stdout == b""


def test_inputs_are_not_modified_and_a_subprocess_run(tmp_path):
    source = tmp_path / "walk.bvh"
    shutil.copy(SAMPLES / "walk.bvh", source)
    before = source.read_bytes()
    result = subprocess.run([sys.executable, "-m", "quatanim", "diff", str(source), str(source), "--tolerance",
                             "0.01deg"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "8 channels compared" in result.stderr
    assert source.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["walk.bvh"]


def test_gltf_against_reduce_output_passes_its_own_tolerance(run_cli, tmp_path):
    """reduce --tolerance 0.1deg checks its bound on a grid that contains diff's: the gate passes."""
    source = SAMPLES / "rig.glb"
    reduced = tmp_path / "small.glb"
    assert run_cli(["reduce", source, "--tolerance", "0.1deg", "-o", reduced, "-q"]).status == 0
    result = run_cli(["diff", source, reduced, "--tolerance", "0.1deg", "--json"])
    assert result.status == 0, result.stderr
    worst = max(c["max"] for c in json.loads(result.stdout)["channels"] if c["unit"] == "deg")
    assert 0 < worst <= 0.1
    assert run_cli(["diff", source, reduced, "--tolerance", f"{worst * 0.99}deg"]).status == 1


def test_csvs_without_a_node_column_match_their_single_node(run_cli, tmp_path):
    a = write_csv(tmp_path / "take.csv", [(0, *about_z(0)), (1, *about_z(30))], "time,w,x,y,z")
    b = write_csv(tmp_path / "take_v2.csv", [(0, *about_z(0)), (1, *about_z(31))], "time,w,x,y,z")
    result = run_cli(["diff", a, b, "--json", "--tolerance", "0.5deg"])
    assert result.status == 1
    document = json.loads(result.stdout)
    assert document["only_in_a"] == document["only_in_b"] == []
    (channel,) = document["channels"]
    assert (channel["animation"], channel["node"], channel["at"]) == ("take", "take", 1.0)
    assert channel["max"] == pytest.approx(1.0, abs=1e-9)
    named = write_csv(tmp_path / "named.csv", [("hip", 0, *about_z(0)), ("hip", 1, *about_z(30))])
    other = write_csv(tmp_path / "other.csv", [("knee", 0, *about_z(0)), ("knee", 1, *about_z(30))])
    document = json.loads(run_cli(["diff", named, other, "--json"]).stdout)  # both named: no guessing
    assert [m["node"] for m in document["only_in_a"]] == ["hip"]


def test_quatanim_resample_against_gltfpacks(run_cli, tmp_path):
    """The issue's pipeline question: how much did gltfpack (12-bit rotations, 30 Hz) change the motion?"""
    from node_tools import node_tool

    ours = tmp_path / "walk30.glb"
    assert run_cli(["resample", SAMPLES / "walk.bvh", "--fps", "30", "-o", ours, "-q"]).status == 0
    packed = tmp_path / "packed.glb"
    done = subprocess.run([node_tool("gltfpack"), "-i", str(ours), "-o", str(packed)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    result = run_cli(["diff", ours, packed, "--json", "--tolerance", "0.5deg", "--allow-missing"])
    assert result.status == 0, result.stderr
    rotations = [c for c in json.loads(result.stdout)["channels"] if c["unit"] == "deg"]
    assert len(rotations) == 7
    # 12-bit components are off by up to 1/4094 each, |dq| <= 2/4094, so the angle 2 |dq| <= 0.056°.
    assert all(0 < c["max"] < 0.06 for c in rotations)


@pytest.mark.parametrize("argv, status", [
    (["diff", "--help"], 0),
    (["diff", "a.csv"], 2),
    (["diff", "a.csv", "b.csv", "--tolerance", "abc"], 2),
    (["plot", "a.csv"], 2),
    (["plot", "a.csv", "-o", "c.png", "--method", "cubic"], 2),
])
def test_help_and_usage_errors_do_not_load_numpy(tmp_path, argv, status):
    from test_imports import NEVER, NUMERICAL, UNUSED_LIBRARIES, assert_not_loaded, loaded

    assert_not_loaded(loaded(tmp_path, *argv, status=status), NUMERICAL + UNUSED_LIBRARIES + NEVER)


@pytest.mark.parametrize("name", ["walk.bvh", "rig.csv", "multi_animation.glb", "interpolations.gltf"])
def test_diff_loads_only_what_it_uses(tmp_path, name):
    from test_imports import NEVER, UNUSED_LIBRARIES, assert_not_loaded, loaded

    source = str(SAMPLES / name)
    modules = loaded(tmp_path, "diff", source, source, "--tolerance", "0.1deg")
    assert "numpy" in modules
    assert_not_loaded(modules, UNUSED_LIBRARIES + NEVER)


CORPUS = Path(__file__).resolve().parent / "corpus"


def test_meshopt_compressed_glb_plays_as_its_plain_twin(run_cli):
    """gltfpack -c of the rig against gltfpack without -c: the same motion, read through io.load."""
    result = run_cli(["diff", CORPUS / "rig_plain.glb", CORPUS / "rig_c.glb", "--json", "-q",
                      "--tolerance", "1e-9deg", "--tolerance-distance", "1e-12"])
    assert result.status == 0, result.stderr
    document = json.loads(result.stdout)
    assert len(document["channels"]) == 9 and document["only_in_a"] == document["only_in_b"] == []
    assert all(c["max"] == 0 for c in document["channels"])


def test_animation_pointer_channels_are_compared(run_cli, tmp_path):
    source = CORPUS / "pointer.gltf"
    result = run_cli(["diff", source, source, "--json"])
    assert result.status == 0, result.stderr
    pointers = [c for c in json.loads(result.stdout)["channels"] if c["path"] == "pointer"]
    assert {c["node"] for c in pointers} >= {"/cameras/0/perspective/yfov"}
    assert all(c["unit"] == "value" and c["max"] == 0 for c in pointers)


def test_input_format_reads_inputs_whose_suffix_does_not_say(run_cli, tmp_path):
    """A CSV saved as .txt: refused by its suffix, read with --input-format csv (both inputs)."""
    a, b = tmp_path / "a" / "walk_cycle.txt", tmp_path / "b" / "walk_cycle.txt"  # same stem: same clip name
    a.parent.mkdir()
    b.parent.mkdir()
    shutil.copy(SAMPLES / "walk_cycle.csv", a)
    shutil.copy(SAMPLES / "walk_cycle.csv", b)
    refused = run_cli(["diff", str(a), str(b)])
    assert refused.status == 1 and "cannot tell the format from the suffix '.txt'" in refused.stderr
    read = run_cli(["diff", str(a), str(b), "--input-format", "csv", "--tolerance", "1e-9deg", "--json"])
    assert read.status == 0, read.stderr
    same = run_cli(["diff", str(SAMPLES / "walk_cycle.csv"), str(SAMPLES / "walk_cycle.csv"), "--json"])
    assert json.loads(read.stdout)["channels"] == json.loads(same.stdout)["channels"]
    wrong = run_cli(["diff", str(a), str(b), "--input-format", "glb"])
    assert wrong.status == 1 and wrong.stderr.startswith("Error: ")
