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
