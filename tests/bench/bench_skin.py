#!/usr/bin/env python
"""The skinned-mesh case of ``make bench`` (issue 27): ``quatanim compress --shell skin`` against ``gltfpack -c``
at gltfpack's own vertex error.

Inputs: the Khronos RiggedFigure and RiggedSimple (``../shared/khronos``, when present) and a skinned
character built around each real CMU clip (``tests/skinned_mesh.py``: a tube per bone, two blended
influences per vertex; the clip resampled to 30 fps first, gltfpack's own default rate, so that its
resampling takes nothing away).

Per input:

1. ``gltfpack -i base.glb -o gltfpack.glb -c``; its **vertex error** E is measured as ``quatanim diff
   base.glb gltfpack.glb --skin`` measures it: every vertex of the base's meshes skinned with each file's
   animation (joints matched by name, so gltfpack's re-encoded mesh does not count), at every key time
   and the midpoints, the max over the glTF spec's player and three.js's;
2. ``quatanim compress base.glb -o quatanim.glb --error E --shell skin``, then the same measure (it must
   be within E);
3. **animation bytes** of both (``bench_compress.animation_bytes``: the stored bytes of the views the
   animation samplers use) and **time** (wall time of the process, median of ``--runs``).

Printed: per input both byte counts, the ratio gltfpack / quatanim (target >= 1.5x), both errors and
times; then the totals. Standalone: ``python tests/bench/bench_skin.py [--clips N] [--runs N] [--json P]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tests"))

import bench_compress  # noqa: E402
import bench_e2e  # noqa: E402
import mocap_sample  # noqa: E402
from khronos_assets import khronos_path  # noqa: E402
from skinned_mesh import skinned_glb  # noqa: E402

#: Issue 27: at gltfpack's own vertex error, at least this many times fewer animation bytes.
RATIO_TARGET = 1.5
KHRONOS = ("RiggedFigure", "RiggedSimple")
BASE_FPS = 30


def log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def vertex_error(base: Path, other: Path) -> tuple[float, str]:
    """``diff --skin``'s skin_max of ``other`` against ``base`` (both players), and the player of the max."""
    import quatanim
    from quatanim.diff import diff_assets

    report = diff_assets(quatanim.load(str(base)), quatanim.load(str(other)), skin=True)
    worst = max(report.skin, key=lambda entry: entry.max)
    return float(worst.max), worst.player


def inputs(folder: Path, clips: int | None) -> list:
    found = [(name, path) for name in KHRONOS if (path := khronos_path(name)) is not None]
    names = mocap_sample.cmu_clip_names()
    for name in names[:clips] if clips else names:
        bvh = mocap_sample.write_cmu_clip(name, folder)
        base = folder / f"{name}-skinned.glb"
        skinned_glb(bvh, base, fps=BASE_FPS)
        found.append((name, base))
    return found


def measure(runs: int = 1, clips: int | None = None, command: list | None = None, env: dict | None = None) -> dict:
    import os

    command = command or [sys.executable, "-m", "quatanim"]
    env = bench_e2e.timed_environment(dict(os.environ) if env is None else env)
    result = dict(files=[], notes={}, target=RATIO_TARGET, runs=runs)
    if not bench_compress.GLTFPACK.exists():
        result["notes"]["gltfpack"] = f"not available ({bench_compress.GLTFPACK} missing: make install)"
        return result
    if not mocap_sample.cmu_clip_names():
        result["notes"]["mocap"] = mocap_sample.MOCAP_HOW
    with tempfile.TemporaryDirectory(prefix="quatanim-skin-") as folder:
        folder = Path(folder)
        for name, base in inputs(folder, clips):
            record = dict(file=name)
            try:
                packed, small = folder / f"{name}-gltfpack.glb", folder / f"{name}-quatanim.glb"
                pack = [str(bench_compress.GLTFPACK), "-i", str(base), "-o", str(packed), "-c"]
                times = [bench_e2e.run(pack, env, folder) for _ in range(runs)]
                error, player = vertex_error(base, packed)
                record.update(gltfpack_bytes=bench_compress.animation_bytes(packed), gltfpack_error=error,
                              gltfpack_player=player, gltfpack_seconds=statistics.median(times))
                argv = command + ["compress", str(base), "-o", str(small), "--error", f"{error:.9g}", "--shell",
                                  "skin", "-q"]
                times = [bench_e2e.run(argv, env, folder) for _ in range(runs)]
                mine, player = vertex_error(base, small)
                record.update(quatanim_bytes=bench_compress.animation_bytes(small), quatanim_error=mine,
                              quatanim_player=player, quatanim_seconds=statistics.median(times))
                record["ratio"] = record["gltfpack_bytes"] / record["quatanim_bytes"]
                record["within"] = mine <= error
            except (RuntimeError, OSError, ValueError, KeyError) as failure:
                record["note"] = f"failed: {type(failure).__name__}: {failure}"
            result["files"].append(record)
            log(f"  skin: {name} measured")
    done = [r for r in result["files"] if "ratio" in r]
    if done:
        result["total_ratio"] = sum(r["gltfpack_bytes"] for r in done) / sum(r["quatanim_bytes"] for r in done)
        result["median_ratio"] = statistics.median(r["ratio"] for r in done)
        result["time_ratio"] = (statistics.median(r["quatanim_seconds"] for r in done) /
                                statistics.median(r["gltfpack_seconds"] for r in done))
        result["all_within"] = all(r["within"] for r in done)
        result["met"] = result["total_ratio"] >= RATIO_TARGET and result["all_within"]
    return result


def targets(result: dict) -> list:
    """The rows of ``make bench``'s Targets: the ratio at gltfpack's error, every output within it."""
    note = "; ".join(result.get("notes", {}).values())
    rows = []
    for what, goal, value, ok in (
            ("`compress --shell skin` vs `gltfpack -c` animation bytes at gltfpack's vertex error (total)",
             f">= {RATIO_TARGET:g}x", result.get("total_ratio"), lambda r: r >= RATIO_TARGET),
            ("`compress --shell skin` within gltfpack's vertex error on every input (both players)", "all",
             None if "all_within" not in result else float(result["all_within"]), lambda r: r == 1.0)):
        status = "n/a" if value is None else ("PASS" if ok(value) else "FAIL")
        rows.append(dict(what=what, target=goal, ratio=value, status=status, note="" if value is not None else note))
    return rows


def describe(result: dict) -> list:
    lines = ["", "## Skinned meshes: quatanim compress --shell skin vs gltfpack -c, at gltfpack's vertex error"]
    lines += [f"note: {key}: {value}" for key, value in result.get("notes", {}).items()]
    header = (f"{'file':<18}{'gltfpack B':>11}{'quatanim B':>11}{'ratio':>7}  {'E (gltfpack)':>12}"
              f"{'quatanim':>11}  {'t gltfpack':>10}{'t quatanim':>11}")
    lines.append(header)
    for r in result["files"]:
        if "note" in r:
            lines.append(f"{r['file']:<18}{r['note']}")
            continue
        lines.append(f"{r['file']:<18}{r['gltfpack_bytes']:>11,}{r['quatanim_bytes']:>11,}{r['ratio']:>6.2f}x  "
                     f"{r['gltfpack_error']:>12.4g}{r['quatanim_error']:>11.4g}  {r['gltfpack_seconds']:>9.3f}s"
                     f"{r['quatanim_seconds']:>10.3f}s")
    if "total_ratio" in result:
        lines.append(f"total: gltfpack/quatanim animation bytes {result['total_ratio']:.2f}x (median "
                     f"{result['median_ratio']:.2f}x; target >= {RATIO_TARGET}x: "
                     f"{'met' if result['met'] else 'NOT met'}); every output within gltfpack's error: "
                     f"{result['all_within']}; time quatanim/gltfpack (median per file) {result['time_ratio']:.1f}x")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=None, help="CMU clips (default all)")
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    result = measure(args.runs, args.clips)
    print("\n".join(describe(result)))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
