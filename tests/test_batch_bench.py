"""Smoke test of the many-files bench (tests/bench/bench_batch.py): what it builds and how it reports.

Never asserts a timing. The workloads are read back with pygltflib (not quatanim) and checked
against what the bench says it builds: 3 rotation channels x 50 keys per small file.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "bench"))

import bench_batch  # noqa: E402


def test_small_files_are_what_the_bench_says(tmp_path):
    from pygltflib import GLTF2

    data = bench_batch.build(tmp_path, "tiny")
    files = sorted(data["small"].iterdir())
    assert len(files) == data["small_files"] == bench_batch.TINY["small_files"]
    gltf = GLTF2.load(str(files[0]))
    [animation] = gltf.animations
    assert len(animation.channels) == bench_batch.SMALL_TRACKS == 3
    assert {channel.target.path for channel in animation.channels} == {"rotation"}
    counts = {gltf.accessors[sampler.input].count for sampler in animation.samplers}
    assert counts == {bench_batch.SMALL_KEYS}
    assert files[0].read_bytes() != files[1].read_bytes()  # one seed per file
    again = tmp_path / "again"
    again.mkdir()
    assert bench_batch.build(again, "tiny") and (again / "small" / files[0].name).read_bytes() == files[0].read_bytes()


def test_targets_report_ratios_and_missing_rows():
    rows = bench_batch.targets({"ratios": {"per_file": 0.05, "jobs2": 1.2, "second_run": 0.1}, "notes": {}})
    assert [row["status"] for row in rows] == ["PASS", "FAIL", "PASS", "n/a"]
    assert all(row["status"] == "n/a" and row["note"] == "skipped" for row in bench_batch.targets(None))


@pytest.mark.slow
def test_bench_batch_runs_end_to_end_at_tiny_size():
    import os

    script = Path(sys.executable).parent / "quatanim"
    found = bench_batch.measure("tiny", 1, [str(script)], dict(os.environ))
    assert set(found["ratios"]) == {"per_file", "jobs2", "second_run", "dask"}
    assert all(np.isfinite(value) and value > 0 for value in found["ratios"].values())
