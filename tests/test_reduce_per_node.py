"""``reduce --distance`` with ``--error-for`` / ``--shell-for`` (per-node chain bounds; issue 27), and the
option parser they share with ``compress`` (quatanim.usage.node_values / per_node).

The bound is checked in world space by the independent spec player (tests/world_player.py): the sphere
of radius ``D + |End Site|`` around a chain's last joint (it holds every point ``D`` beyond the chain's end)
moves by no more than the chain's bound.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from quatanim import usage
from quatanim.errors import UsageError

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import world_player  # noqa: E402

SAMPLES = HERE.parent / "samples"
WALK = SAMPLES / "walk.bvh"  # centimetres; LeftLeg's End Site is 45.2 cm below the knee
END = float(np.hypot(45.0, 4.0))


def _reduce(run_cli, tmp_path, *extra):
    out, report = tmp_path / "walk.glb", tmp_path / "walk.json"
    result = run_cli(["reduce", str(WALK), "-o", str(out), "--tolerance", "2deg", "--distance", "10",
                      "--report", str(report), "-q", *extra])
    assert result.status == 0, result.stderr
    return out, json.loads(report.read_text())


def _leaf_error(out: Path, node: str, shell: float) -> float:
    a, b = world_player.load_player(WALK), world_player.load_player(out)
    times = world_player.dense_times(a.key_times(0), inner=3)
    errors = world_player.shell_error(a, b, times, shell)
    return float(np.max(errors[node]))


def test_a_tighter_bound_for_one_chain_holds_in_world_space(run_cli, tmp_path):
    _, loose = _reduce(run_cli, tmp_path)
    folder = tmp_path / "tight"
    folder.mkdir()
    out, tight = _reduce(run_cli, folder, "--error-for", "LeftLeg=0.02")
    bounds = tight["settings"]["node_bounds"]
    assert bounds["LeftLeg"] == bounds["LeftUpLeg"] == bounds["Hips"] == pytest.approx(0.02)  # on its chain
    default = 2 * 10 * np.sin(np.radians(2) / 2)
    assert bounds["RightLeg"] == pytest.approx(default) and bounds["Head"] == pytest.approx(default)
    assert _leaf_error(out, "LeftLeg", 10 + END) <= 0.02 * (1 + 1e-6)
    assert tight["keys_after"] > loose["keys_after"]  # the tighter chain keeps more keys


def test_a_longer_distance_for_one_chain_raises_its_levers(run_cli, tmp_path):
    _, report = _reduce(run_cli, tmp_path, "--shell-for", "Right*=40")
    levers = {(c["node"], c["path"]): c.get("lever") for c in report["channels"]}
    assert levers["RightLeg", "rotation"] == pytest.approx(40 + END)
    assert levers["LeftLeg", "rotation"] == pytest.approx(10 + END)
    assert report["settings"]["node_bounds"]["RightLeg"] == pytest.approx(2 * 40 * np.sin(np.radians(2) / 2))


@pytest.mark.parametrize("args, message", [
    (["--distance", "10", "--error-for", "leftleg=0.01"], "'leftleg' matches no node"),  # case-sensitive
    (["--distance", "10", "--shell-for", "Foo*=3"], "'Foo*' matches no node"),
    (["--error-for", "LeftLeg=0.01"], "expected --distance D too"),
    (["--distance", "10", "--error-for", "LeftLeg=0"], "PATTERN=VALUE"),
    (["--distance", "10", "--error-for", "=0.1"], "PATTERN=VALUE"),
])
def test_usage_errors_exit_2_and_write_nothing(run_cli, tmp_path, args, message):
    out = tmp_path / "o.glb"
    result = run_cli(["reduce", str(WALK), "-o", str(out), "--tolerance", "2deg", *args])
    assert result.status == 2, result.stderr
    assert message in result.stderr and not out.exists()
    if "matches no node" in message:
        assert "Hips" in result.stderr


def test_the_first_matching_pattern_wins():
    rules = usage.node_values(["*Leg=1", "Left*=2", "*=3"], "--error-for")
    assert usage.per_node(rules, ["LeftLeg", "LeftArm", "Hips"], "--error-for") == {
        "LeftLeg": 1.0, "LeftArm": 2.0, "Hips": 3.0}


def test_patterns_are_globs_on_whole_names_and_a_shell_may_be_zero():
    rules = usage.node_values({"Hand?": 0.0, "[AB]*": 1.0}, "--shell-for")
    assert usage.per_node(rules, ["HandL", "Hand", "Arm", "Bone"], "--shell-for") == {
        "HandL": 0.0, "Arm": 1.0, "Bone": 1.0}
    with pytest.raises(UsageError, match="matches no node"):
        usage.per_node(usage.node_values(["Hand=1"], "--error-for"), ["HandL"], "--error-for")
