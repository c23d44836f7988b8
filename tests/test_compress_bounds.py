"""compress.bounds: per-node bounds and shells (``error_for``, ``shell_for``), checked by the independent
player (tests/world_player.py) node by node at each node's own shell; End Sites follow their joint."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from quatanim import io
from quatanim.compress import compress_asset, resolve
from quatanim.errors import InputError
from quatanim.skeleton import Skeleton

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mocap_sample  # noqa: E402
import world_player  # noqa: E402


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bounds")
    bvh = folder / "m.bvh"
    bvh.write_text(mocap_sample.mocap_bvh(frames=90))
    from quatanim.cli import main

    with pytest.raises(SystemExit):
        main(["resample", str(bvh), "--fps", "30", "-o", str(folder / "base.glb"), "-q"])
    return folder / "base.glb"


def test_each_node_keeps_its_own_bound_at_its_own_shell(base, tmp_path):
    error, shell = 0.05, 3.0  # centimetres
    error_for = {"LeftWrist": 0.002, "Head": 0.2}
    shell_for = {"LeftWrist": 0.0, "RightWrist": 10.0}
    data, report = compress_asset(io.load(str(base)), error, shell, error_for=error_for, shell_for=shell_for)
    out = tmp_path / "out.glb"
    out.write_bytes(data)
    a, b = world_player.load_player(base), world_player.load_player(out)
    times = world_player.dense_times(a.key_times(0), inner=3)
    by_shell = {d: world_player.shell_error(a, b, times, d) for d in {shell, *shell_for.values()}}
    nodes = {entry["node"]: entry for entry in report.nodes}
    for name in a.node_names:
        seen = float(by_shell[shell_for.get(name, shell)][name].max())
        assert seen <= error_for.get(name, error), name
        assert nodes[name]["bound"] == error_for.get(name, error) and nodes[name]["shell"] == shell_for.get(name, shell)
        assert seen <= nodes[name]["max_error"] * (1 + 1e-5) + 1e-12, name  # the report is never below the player
    # a tight bound costs bytes: the same file with the default bound everywhere is smaller
    assert compress_asset(io.load(str(base)), error, shell)[1].bytes_out < report.bytes_out


def test_end_sites_follow_their_joint_unless_named():
    skeleton = Skeleton(["a", "b"], [-1, 0], [[0, 0, 0], [0, 1, 0]],
                        sites=[(1, np.array([0.0, 1.0, 0.0]), "b_end"), (0, np.array([1.0, 0, 0]), "a_end")])
    bounds = resolve(skeleton, 0.1, 2.0, {"b": 0.01, "a_end": 0.5}, {"b": 0.0})
    assert bounds.names == ["a", "b", "b_end", "a_end"]
    assert bounds.error.tolist() == [0.1, 0.01, 0.01, 0.5]
    assert bounds.shell.tolist() == [2.0, 0.0, 0.0, 2.0]


@pytest.mark.parametrize("error_for, shell_for, message", [
    ({"nobody": 0.1}, None, "no node or End Site"),
    ({"a": 0.0}, None, "finite length > 0"),
    (None, {"a": -1.0}, "finite length >= 0"),
    (None, {"a": float("nan")}, "finite length >= 0"),
])
def test_bad_per_node_values_are_input_errors(error_for, shell_for, message):
    skeleton = Skeleton(["a"], [-1], [[0, 0, 0]])
    with pytest.raises(InputError, match=message):
        resolve(skeleton, 0.1, 1.0, error_for, shell_for)
