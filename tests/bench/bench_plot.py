"""The overview pictures at real sizes (issue 22): 100 nodes x 100,000 frames, time and memory.

A seeded capture-like clip (``full``: 100 nodes in a hierarchy, 100,000 frames at 60 fps, one
rotation track per node, smooth sines plus noise; ``tiny``: 6 nodes x 600 frames) is held in
memory as a reader would return it (an :class:`~quatanim.track.Asset` with a BVH-like skeleton),
then drawn once each, in this process, to a PNG:

- ``quatanim plot`` without ``--node``: :func:`quatanim.plot.plot_overview` (angular speed
  strips, and the detail panels of the node that turns most, slerp and squad);
- ``quatanim diff --plot``: :func:`quatanim.plot.plot_diff_overview` of the clip against a copy with
  one key bent, the report made by :func:`quatanim.diff.diff_assets` beforehand (not timed: it is
  ``diff``'s cost, not the picture's).

Each is timed once (wall clock) and measured once more under tracemalloc (the peak of Python and
NumPy allocations during the call, above the clip already in memory); the process's peak resident
size at the end is printed too (``ru_maxrss``: the clip, matplotlib and its Agg buffers included).
The issue's target: under a minute each, within the memory of a 2-core CI machine. Run alone:
``python tests/bench/bench_plot.py [--size tiny]``; ``make bench`` runs it unless ``--skip-plot``.
"""

from __future__ import annotations

import gc
import os
import resource
import sys
import tempfile
import time
import tracemalloc
from types import SimpleNamespace

import numpy as np

SIZES = {"full": (100, 100_000), "tiny": (6, 600)}
FPS = 60.0
#: The issue's bound on each picture (seconds).
TARGET_SECONDS = 60.0


def build(nodes: int, frames: int, seed: int = 22):
    """A capture-like asset: ``nodes`` joints (a tree of five-joint chains), ``frames`` frames at :data:`FPS`."""
    from quatanim.convert import from_rotvec
    from quatanim.track import Asset, Clip, Track

    rng = np.random.default_rng(seed)
    times = np.arange(frames) / FPS
    parents = [-1] + [int(rng.integers(0, i)) if i % 5 == 0 else i - 1 for i in range(1, nodes)]
    names = [f"joint{i:03d}" for i in range(nodes)]
    tracks = []
    for i in range(nodes):  # one joint at a time: the rotation vectors of one track (frames x 3) at once
        frequencies = rng.uniform(0.1, 1.5, size=3)
        phases = rng.uniform(0, 2 * np.pi, size=3)
        amplitude = rng.uniform(0.05, 0.8)
        rotvecs = amplitude * np.sin(times[:, None] * frequencies * 2 * np.pi + phases)
        rotvecs += 0.002 * rng.standard_normal((frames, 3))
        tracks.append(Track(names[i], "rotation", times, from_rotvec(rotvecs), where="bench"))
    source = SimpleNamespace(names=names, parents=parents, offsets=np.ones((nodes, 3)))
    return Asset([Clip("take", tracks)], "take.bvh", "bvh", source)


def bent_copy(asset):
    """``asset`` with one key of its middle node turned by 1 degree about x."""
    from quatanim.quat import multiply
    from quatanim.track import Asset, Clip

    clip = asset.clips[0]
    index = len(clip.tracks) // 2
    track = clip.tracks[index]
    values = track.values.copy()
    key = values.shape[0] // 3
    half = np.radians(1.0) / 2
    values[key] = multiply(values[key], np.array([np.cos(half), np.sin(half), 0.0, 0.0]))
    tracks = list(clip.tracks)
    tracks[index] = track.replace(values=values)
    return Asset([Clip(clip.name, tracks)], "bent.bvh", "bvh", asset.source)


def _measure(function) -> tuple[float, int]:
    gc.collect()
    started = time.perf_counter()
    function()
    seconds = time.perf_counter() - started
    gc.collect()
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        function()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return seconds, peak


def measure(size: str = "full") -> dict:
    """Seconds and tracemalloc peaks (bytes) of the two pictures at ``size``."""
    import matplotlib  # noqa: F401  (the plot extra; ImportError when it is not installed)

    from quatanim.diff import diff_assets
    from quatanim.plot import plot_diff_overview, plot_overview

    nodes, frames = SIZES[size]
    asset = build(nodes, frames)
    bent = bent_copy(asset)
    report = diff_assets(asset, bent)
    result = {"nodes": nodes, "frames": frames, "clip_bytes": int(sum(t.values.nbytes + t.times.nbytes
                                                                    for t in asset.clips[0].tracks))}
    with tempfile.TemporaryDirectory() as directory:
        overview_png = os.path.join(directory, "overview.png")
        diff_png = os.path.join(directory, "diff.png")
        result["overview_s"], result["overview_peak_bytes"] = _measure(
            lambda: plot_overview(asset.clips[0], overview_png, asset, overwrite=True))
        result["overview_png_bytes"] = os.path.getsize(overview_png)
        result["diff_s"], result["diff_peak_bytes"] = _measure(
            lambda: plot_diff_overview(report, diff_png, tolerance=np.radians(0.5), assets=(asset,), overwrite=True))
        result["diff_png_bytes"] = os.path.getsize(diff_png)
    scale = 1024 if sys.platform != "darwin" else 1
    result["max_rss_bytes"] = int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale)
    return result


def describe(result: dict) -> list[str]:
    """Lines for the bench report."""
    mb = 1e6
    lines = [f"Overview pictures, {result['nodes']} nodes x {result['frames']:,} frames "
             f"(the clip: {result['clip_bytes'] / mb:.0f} MB in memory):"]
    for key, what in (("overview", "plot (no --node): angular speed strips + detail panels"),
                      ("diff", "diff --plot: difference strips + detail panels")):
        seconds = result[f"{key}_s"]
        verdict = "ok" if seconds < TARGET_SECONDS else "SLOW"
        lines.append(f"  {what}: {seconds:.2f} s ({verdict}, target < {TARGET_SECONDS:.0f} s), peak "
                     f"{result[f'{key}_peak_bytes'] / mb:.0f} MB above the clip (tracemalloc), PNG "
                     f"{result[f'{key}_png_bytes'] / 1e3:.0f} kB")
    lines.append(f"  process peak resident size: {result['max_rss_bytes'] / mb:.0f} MB (clip, report, matplotlib)")
    return lines


if __name__ == "__main__":
    print("\n".join(describe(measure("tiny" if "tiny" in sys.argv else "full"))))
