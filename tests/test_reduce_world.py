"""reduce --distance keeps its promise in world space: with meshopt storage, every chain end (a sphere of
radius D around each leaf joint and End Site) moves by at most 2 D sin(tolerance/2), measured through the
hierarchy by quatanim.skeleton on the file as written."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from quatanim import io
from quatanim.skeleton import skeleton_of, world_errors

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mocap_sample import mocap_bvh  # noqa: E402


@pytest.mark.parametrize("extra", [["--quantize", "int16", "--compress", "meshopt"], ["--compress", "meshopt"], []])
def test_chain_ends_stay_within_the_displacement_bound(tmp_path, run_cli, extra):
    bvh = tmp_path / "m.bvh"
    bvh.write_text(mocap_bvh(frames=150))
    base, small = tmp_path / "base.glb", tmp_path / "small.glb"
    assert run_cli(["resample", str(bvh), "--fps", "30", "-o", str(base), "-q"]).status == 0
    result = run_cli(["reduce", str(base), "--tolerance", "5deg", "--distance", "3", *extra, "-o", str(small), "-q"])
    assert result.status == 0, result.stderr
    a, b = io.load(str(base)), io.load(str(small))
    skeleton = skeleton_of(a)
    leaves = [name for i, name in enumerate(skeleton.names) if i not in skeleton.parents]
    keys = np.unique(np.concatenate([t.times for t in a.clips[0].tracks]))
    times = np.union1d(keys, keys[:-1] + 0.5 * np.diff(keys))
    names, errors = world_errors(skeleton, a.clips[0], skeleton_of(b), b.clips[0], times, 3.0)
    at_leaves = errors[:, [names.index(n) for n in leaves]]
    bound = 2 * 3.0 * math.sin(math.radians(5) / 2)
    assert at_leaves.max() <= bound * (1 + 1e-6)
    assert at_leaves.max() > 0.1 * bound  # the budget is used


def centimetre_bvh(text: str) -> str:
    """A BVH in metres scaled to centimetres: every OFFSET and the root's three position channels x100."""
    import re

    head, motion = text.split("MOTION", 1)
    head = re.sub(r"OFFSET\s+(\S+)\s+(\S+)\s+(\S+)",
                  lambda m: "OFFSET " + " ".join(f"{100 * float(v):.6f}" for v in m.groups()), head)
    lines = motion.strip().split("\n")
    frames = [line.split() for line in lines[2:]]
    rows = [" ".join([f"{100 * float(v):.6f}" for v in row[:3]] + row[3:]) for row in frames]
    return head + "MOTION\n" + "\n".join(lines[:2] + rows) + "\n"


@pytest.mark.skipif(not __import__("mocap_sample").cmu_clip_names(), reason="no CMU clips (../shared/mocap)")
def test_real_mocap_in_centimetres_at_3cm_and_019deg_with_int16_meshopt_keeps_every_leaf_in_both_players(
        tmp_path, run_cli):
    """Issue 26: refused before ("joint_Root" cannot meet its share); the root's rotation is kept float32."""
    import mocap_sample
    import world_player

    bvh = tmp_path / "cm.bvh"
    bvh.write_text(centimetre_bvh(mocap_sample.cmu_clip_text(mocap_sample.cmu_clip_names()[0])))
    small = tmp_path / "small.glb"
    result = run_cli(["reduce", str(bvh), "--tolerance", "0.19deg", "--distance", "3", "--quantize", "int16",
                      "--compress", "meshopt", "-o", str(small), "-q"])
    assert result.status == 0, result.stderr
    bound = 2 * 3.0 * math.sin(math.radians(0.19) / 2)
    a, b = io.load(str(bvh)), io.load(str(small))
    skeleton = skeleton_of(a)
    keys = np.unique(np.concatenate([t.times for t in a.clips[0].tracks]))
    times = np.union1d(keys, keys[:-1] + 0.5 * np.diff(keys))
    for player in ("normalised", "three"):  # End Sites included: quatanim's players
        names, errors = world_errors(skeleton, a.clips[0], skeleton_of(b), b.clips[0], times, 3.0, player=player)
        ends = [names.index(n) for n in names if n.endswith("_end")]
        assert ends and errors[:, ends].max() <= bound, player
    # the tests' own player (leaf joints, matched by name)
    pa, pb = world_player.load_player(bvh), world_player.load_player(small)
    leaves = [name for i, name in enumerate(skeleton.names) if i not in skeleton.parents]
    errors = world_player.shell_error(pa, pb, times, 3.0)
    assert max(float(errors[name].max()) for name in leaves) <= bound
