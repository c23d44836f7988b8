"""diff --shell --player normalised|three|both: which player gave each node's largest error, the max over the
chosen players (never below either), the gate on it, and the three player's errors against three.js itself.

The files: a CMU clip written as glTF as it is (A) and ``quatanim compress`` of it with meshopt (B), where the
decoded quaternions are 1 +- ~2e-5 long and the two players part.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import quatanim
import three_node
from mocap_sample import CMU_CLIP_ERROR, CMU_CLIP_SHELL, MOCAP_HOW, cmu_clip_names, write_cmu_clip
from quatanim import io
from quatanim.choices import COMMAND_DEFAULTS, DIFF_PLAYERS, PLAYERS
from quatanim.diff import DEFAULTS as DIFF_DEFAULTS
from quatanim.errors import UsageError
from quatanim.skeleton import shell_error

SHELL = CMU_CLIP_SHELL


@pytest.fixture(scope="module")
def clip_pair(tmp_path_factory):
    names = cmu_clip_names()
    if not names:
        pytest.skip(MOCAP_HOW)
    folder = tmp_path_factory.mktemp("players")
    source = write_cmu_clip(names[0], folder)
    a, b = folder / "a.glb", folder / "b.glb"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        io.save(io.load(str(source)), str(a))
        quatanim.compress_file(str(source), str(b), error=CMU_CLIP_ERROR, shell=SHELL)
    return a, b


@pytest.fixture(scope="module")
def reports(clip_pair):
    a, b = clip_pair
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {player: quatanim.diff_files(str(a), str(b), shell=SHELL, player=player) for player in DIFF_PLAYERS}


def test_the_players_of_diff_are_both_by_default():
    assert DIFF_PLAYERS == (*PLAYERS, "both")
    assert DIFF_DEFAULTS["player"] == COMMAND_DEFAULTS["diff"]["player"] == "both"


def test_each_world_entry_names_its_player(reports):
    for player, report in reports.items():
        document = report.to_dict()
        measured = list(PLAYERS) if player == "both" else [player]
        assert document["players"] == measured
        for entry in document["world"]:
            assert set(entry) == {"animation", "node", "max", "p99", "at", "unit", "player", "max_by_player"}
            assert entry["player"] in measured and list(entry["max_by_player"]) == measured
            assert entry["max"] == entry["max_by_player"][entry["player"]] == max(entry["max_by_player"].values())
        assert document["world_max"] == max(entry["max"] for entry in document["world"])


def test_the_max_over_both_players_is_never_below_either(reports):
    both = {w.node: w for w in reports["both"].world}
    singles = {player: {w.node: w for w in reports[player].world} for player in PLAYERS}
    assert set(both) == set(singles["normalised"]) == set(singles["three"])
    for node, entry in both.items():
        for player in PLAYERS:
            single = singles[player][node]
            assert entry.max >= single.max and entry.p99 >= single.p99
            assert np.all(entry.errors >= single.errors)
            assert entry.by_player[player] == single.max
        assert entry.max == max(singles[p][node].max for p in PLAYERS)
    assert reports["both"].world_max == max(reports[p].world_max for p in PLAYERS)
    # the players really part here: three.js is worse by far more than float32 noise (1e-7 of a 1.3 m figure)
    gaps = [singles["three"][node].max - singles["normalised"][node].max for node in both]
    assert max(gaps) > 1e-6
    assert any(entry.player == "three" for entry in both.values())


def test_the_three_players_errors_are_three_js_s(clip_pair, reports):
    # the shell error of the world matrices three.js itself plays, at diff's grid, against diff --player three
    a, b = clip_pair
    world = {w.node: w for w in reports["three"].world}
    times = next(iter(world.values())).times
    played_a, played_b = three_node.play_many([(str(a), 0, times), (str(b), 0, times)])
    names_a, names_b = three_node.node_names(a), three_node.node_names(b)
    index_b = {names_b[i]: i for i in played_b}
    checked = 0
    for i, matrices in played_a.items():
        name = names_a[i]
        if name not in world or name not in index_b:
            continue
        other = played_b[index_b[name]]
        expected = shell_error(matrices[:, :3, :3], matrices[:, :3, 3], other[:, :3, :3], other[:, :3, 3], SHELL)
        np.testing.assert_allclose(world[name].errors, expected, rtol=1e-6, atol=1e-12)
        checked += 1
    assert checked == len(world) > 20


def test_the_gate_holds_the_largest_of_the_chosen_players(clip_pair, reports, run_cli):
    a, b = clip_pair
    low, high = sorted(reports[p].world_max for p in PLAYERS)
    between = (low + high) / 2
    worse = max(PLAYERS, key=lambda p: reports[p].world_max)
    better = next(p for p in PLAYERS if p != worse)
    statuses = {}
    for player in DIFF_PLAYERS:
        done = run_cli(["diff", a, b, "--shell", SHELL, "--player", player, "--tolerance-distance", between,
                        "--allow-missing"])
        statuses[player] = done.status
        if done.status:
            assert f"in the {worse} player exceeds" in done.stderr
    assert statuses == {worse: 1, better: 0, "both": 1}
    done = run_cli(["diff", a, b, "--shell", SHELL, "--tolerance-distance", high * 1.01, "--allow-missing", "-q"])
    assert done.status == 0


def test_the_table_says_which_player(clip_pair, run_cli):
    a, b = clip_pair
    done = run_cli(["diff", a, b, "--shell", SHELL])
    assert done.status == 0
    lines = done.stdout.decode().splitlines()
    title = next(i for i, line in enumerate(lines) if line.startswith("world space"))
    assert "normalised and three players" in lines[title]
    assert lines[title + 1].split()[-1] == "player"
    assert {line.split()[-1] for line in lines[title + 2:] if not line.startswith("only in")} <= set(PLAYERS)
    assert " player)" in done.stderr  # the summary names the player of the largest


def test_a_bad_player_is_a_usage_error(clip_pair, run_cli):
    a, b = clip_pair
    done = run_cli(["diff", a, b, "--shell", SHELL, "--player", "babylon"])
    assert done.status == 2 and "--player" in done.stderr and done.stdout == b""
    with pytest.raises(UsageError, match="--player"):
        quatanim.diff_files(str(a), str(b), shell=SHELL, player="Three")


def test_diff_help_says_what_the_players_are(run_cli):
    done = run_cli(["diff", "--help"])
    text = " ".join(done.stdout.decode().split())
    assert "--player [normalised|three|both]" in text and "three.js r187" in text and "glTF specification" in text
