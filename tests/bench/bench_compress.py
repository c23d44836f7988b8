#!/usr/bin/env python
"""The world-space compression case of ``make bench`` (issue 20): ``quatanim compress`` against its peers.

Inputs: the 24 real CMU motion-capture clips of ``tests/mocap`` (BVH, 120 fps, metres) and the
generated rig of ``bench_e2e.py`` (100 nodes x 1,000 LINEAR rotation keys over 40 s). Each is first
made the baseline the issue names, ``quatanim resample INPUT --fps 30 -o base.glb``; then every tool
compresses ``base.glb``:

- ``quatanim compress base.glb -o out.glb --error E --shell D`` (E, D: ACL's 0.01 cm and 3 cm in file
  units, 0.0001 and 0.03 here: both inputs are in metres);
- ``gltfpack -i base.glb -o out.glb -c`` (gltfpack 1.3: quantised, meshopt-compressed, resampled at its
  default 30 Hz);
- ``gltf-transform optimize base.glb out.glb --compress meshopt`` (glTF-Transform 4.5.1, its defaults).

While ``quatanim compress --help`` fails (the command is not written yet) its rows say "not available".

Measured per file, the same way for every tool:

- **ratio** = raw / animation bytes. *raw* is ACL's: 10 float32 (40 bytes) per animated node (a node
  targeted by a translation, rotation or scale channel of ``base.glb``) per frame of ``base.glb``.
  *Animation bytes* are the bytes stored in the file for the buffer views that the animation
  samplers' accessors (input, output, and the views of sparse indices/values) use, each view counted
  once: for a view with ``EXT_meshopt_compression``/``KHR_meshopt_compression`` its compressed
  ``byteLength`` (the extension's), else the view's ``byteLength``. The JSON is not counted.
- **worst** and **p99** world error: the shell error (largest distance between the images of a point
  3 cm from the joint) of every node matched by name between ``base.glb`` and the output, both played
  by ``tests/world_player.py`` (an independent player written from the glTF spec, meshoptimizer's
  own decoder for the compressed views), at the base's frames and 3 points inside each frame
  interval; worst is the maximum over nodes and times, p99 the 99th percentile of all (node, time)
  values; per tool the worst over files and the median of the files' p99.
- **worst error per player**: the same measure as three.js r187 plays both files (``tests/three_node.py``:
  GLTFLoader, meshoptimizer's decoder, an AnimationMixer; float32), beside the spec player's;
- **time**: wall time of the whole process, median of ``runs`` interleaved runs after one untimed run
  (which also writes quatanim's bytecode cache; the timed processes run without
  ``PYTHONDONTWRITEBYTECODE``, as a user's install); and the batch, ``quatanim compress DIR --out-dir OUT``
  over the CMU bases, against gltfpack's processes per file added up, interleaved with them in the same run
  (issue 26), and per clip against ACL's 6.6 ms (:data:`ACL_SECONDS`).

ACL's ratio, 19.72:1 on the same clips, is the figure ACL 2.1's own ``acl_compressor -stats`` gives (issue 26,
:data:`ACL_RATIO`); ACL writes its own format, not glTF, so it is cited, not run here.

Printed per tool: median and total (sum raw / sum bytes) ratio, worst error, median p99, median and
total time; then quatanim / gltfpack for size (total ratio) and time (median per file).

Standalone: ``python tests/bench/bench_compress.py [--clips N] [--runs N] [--size full|tiny] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT / "tests"))

import bench_e2e  # noqa: E402
import mocap_sample  # noqa: E402
import world_player  # noqa: E402

NODE_BIN = ROOT / "tests" / "validator" / "node_modules" / ".bin"
GLTFPACK = NODE_BIN / "gltfpack"
GLTF_TRANSFORM = NODE_BIN / "gltf-transform"
#: ACL's defaults in metres; both inputs here are in metres.
ERROR_M, SHELL_M = 0.0001, 0.03
#: Points measured inside each frame interval of the base.
INNER_POINTS = 3
BASE_FPS = 30
TOOLS = ("quatanim", "gltfpack", "gltf-transform",
         "reduce 0.1deg", "reduce 0.1deg int16 meshopt", "reduce 0.19deg distance int16 meshopt")
#: The issue's table rows for ``quatanim reduce``: measured once per file (size and error), not timed.
UNTIMED = {"reduce 0.1deg", "reduce 0.1deg int16 meshopt", "reduce 0.19deg distance int16 meshopt"}
#: Issue 20's targets: quatanim's total ratio at least this times gltfpack's; time per file at most gltfpack's.
RATIO_TARGET, TIME_TARGET = 1.5, 1.0
#: ACL 2.1 (Unreal Engine's animation codec) on the same 24 CMU clips, as its own tool measures it
#: (``acl_compressor -stats``, built from source; issue 26): ratio raw / compressed and time per clip.
ACL_RATIO, ACL_SECONDS = 19.72, 0.0066
#: Issue 26's targets: ratio at least this times ACL's; a batch no slower than gltfpack's processes added up;
#: one process at most this times gltfpack's.
ACL_RATIO_TARGET, BATCH_TARGET, PROCESS_TARGET = 1.25, 1.0, 2.0
SIZES = {"full": dict(clips=None, rig=bench_e2e.RIG, runs=3),
         "tiny": dict(clips=2, rig=dict(bench_e2e.RIG, nodes=4, keys=50, duration=2.0), runs=1)}


def log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def animation_bytes(path) -> int:
    """Stored bytes of the buffer views the animation samplers' accessors use (see the module docstring)."""
    document, _ = world_player.read_gltf(str(path))
    views = set()
    for animation in document.get("animations", []):
        for sampler in animation["samplers"]:
            for index in (sampler["input"], sampler["output"]):
                accessor = document["accessors"][index]
                if "bufferView" in accessor:
                    views.add(accessor["bufferView"])
                sparse = accessor.get("sparse")
                if sparse:
                    views.update((sparse["indices"]["bufferView"], sparse["values"]["bufferView"]))
    total = 0
    for index in views:
        view = document["bufferViews"][index]
        extensions = view.get("extensions") or {}
        extension = extensions.get(world_player.MESHOPT[0]) or extensions.get(world_player.MESHOPT[1])
        total += int(extension["byteLength"] if extension else view["byteLength"])
    return total


def raw_bytes(base: world_player.Player) -> int:
    """10 float32 per animated node per frame of the base."""
    return 40 * len(base.animated_nodes(0)) * int(base.key_times(0).size)


def measure_errors(base: world_player.Player, output_path, shell: float) -> dict:
    """Worst and p99 shell error of ``output_path`` against ``base``, at the base's frames and between."""
    output = world_player.load_player(output_path)
    times = world_player.dense_times(base.key_times(0), INNER_POINTS)
    errors = world_player.shell_error(base, output, times, shell)
    node, worst, at = world_player.max_error(errors)
    return dict(max_error=worst, p99_error=world_player.p99_error(errors), worst_node=node,
                worst_time=float(times[at]) if at is not None else None, nodes_compared=len(errors),
                nodes_in_base=len(base.node_names), times_checked=int(times.size))


def run(argv: list, env: dict, cwd: Path) -> float:
    return bench_e2e.run([str(a) for a in argv], env, cwd)


def quatanim_compress_available(command: list, env: dict) -> str | None:
    """None when ``quatanim compress --help`` works, else why not."""
    done = subprocess.run(command + ["compress", "--help"], env=env, capture_output=True)
    if done.returncode == 0:
        return None
    last = (done.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[-1]
    return f"not available (`quatanim compress --help` exited {done.returncode}: {last[:120]})"


def tool_commands(command: list, error: float, shell: float) -> dict:
    return {
        "quatanim": lambda base, out: command + ["compress", base, "-o", out, "--error", f"{error:g}",
                                                 "--shell", f"{shell:g}"],
        "gltfpack": lambda base, out: [GLTFPACK, "-i", base, "-o", out, "-c"],
        "gltf-transform": lambda base, out: [GLTF_TRANSFORM, "optimize", base, out, "--compress", "meshopt"],
        "reduce 0.1deg": lambda base, out: command + ["reduce", base, "-o", out, "--tolerance", "0.1deg", "-q"],
        "reduce 0.1deg int16 meshopt": lambda base, out: command + [
            "reduce", base, "-o", out, "--tolerance", "0.1deg", "--quantize", "int16", "--compress", "meshopt", "-q"],
        "reduce 0.19deg distance int16 meshopt": lambda base, out: command + [
            "reduce", base, "-o", out, "--tolerance", "0.19deg", "--distance", f"{shell:g}", "--quantize", "int16",
            "--compress", "meshopt", "-q"],
    }


def prepare_inputs(folder: Path, size: str, command: list, env: dict, clips: int | None) -> list:
    """``[(name, base.glb path)]``: every clip and the rig, resampled to the 30 fps baseline."""
    config = SIZES[size]
    names = mocap_sample.cmu_clip_names()
    limit = clips if clips is not None else config["clips"]
    names = names[:limit] if limit else names
    inputs = []
    for name in names:
        source = mocap_sample.write_cmu_clip(name, folder)
        inputs.append((name, source))
    rig = folder / "rig.glb"
    bench_e2e.build_rig(rig, **config["rig"])
    inputs.append(("rig", rig))
    bases = []
    for name, source in inputs:
        base = folder / f"{name}-base.glb"
        run(command + ["resample", source, "--fps", str(BASE_FPS), "-o", base], env, folder)
        bases.append((name, base))
    return bases


def measure(size: str = "full", runs: int | None = None, command: list | None = None, env: dict | None = None,
            clips: int | None = None) -> dict:
    """Run every tool on every input; returns the per-file records, per-tool summaries and targets."""
    import os

    command = command or [sys.executable, "-m", "quatanim"]
    env = bench_e2e.timed_environment(dict(os.environ) if env is None else env)
    runs = runs or SIZES[size]["runs"]
    result = dict(error=ERROR_M, shell=SHELL_M, unit="metre (file units of every input)", runs=runs,
                  base=f"quatanim resample INPUT --fps {BASE_FPS} -o base.glb", files=[], tools={}, notes={})
    missing = {tool: None for tool in UNTIMED}
    missing |= {"quatanim": quatanim_compress_available(command, env),
               "gltfpack": None if GLTFPACK.exists() else f"not available ({GLTFPACK} missing: make install)",
               "gltf-transform": None if GLTF_TRANSFORM.exists() else
               f"not available ({GLTF_TRANSFORM} missing: make install)"}
    result["notes"] = {tool: note for tool, note in missing.items() if note}
    if not mocap_sample.cmu_clip_names():
        result["notes"]["mocap"] = mocap_sample.MOCAP_HOW + "; measuring the generated rig only"
    commands = tool_commands(command, ERROR_M, SHELL_M)
    with tempfile.TemporaryDirectory(prefix="quatanim-compress-") as folder:
        folder = Path(folder)
        log(f"  compress: building {size} inputs ...")
        bases = prepare_inputs(folder, size, command, env, clips)
        active = [tool for tool in TOOLS if not missing[tool] and tool not in UNTIMED]
        records = {}
        for name, base_path in bases:
            base = world_player.load_player(base_path)
            record = dict(file=name, nodes=len(base.node_names), animated_nodes=len(base.animated_nodes(0)),
                          frames=int(base.key_times(0).size), raw_bytes=raw_bytes(base),
                          base_animation_bytes=animation_bytes(base_path), tools={})
            for tool in TOOLS:
                if missing[tool]:
                    record["tools"][tool] = dict(note=missing[tool])
                    continue
                out = folder / f"{name}-{tool}.glb"
                argv = commands[tool](base_path, out)
                entry = dict(command=" ".join(str(a) for a in argv).replace(str(folder) + "/", ""), times_s=[])
                try:
                    run(argv, env, folder)   # untimed: bytecode and page caches, and the output measured
                    entry["bytes"] = animation_bytes(out)
                    entry["ratio"] = record["raw_bytes"] / entry["bytes"] if entry["bytes"] else None
                    entry.update(measure_errors(base, out, SHELL_M))
                except (RuntimeError, OSError, ValueError, KeyError, IndexError) as error:
                    entry["note"] = f"failed: {type(error).__name__}: {error}"
                record["tools"][tool] = entry
            records[name] = (record, base_path)
            result["files"].append(record)
            log(f"  compress: {name} measured")
        three_errors(records, folder)
        batch = batch_times(records, folder, command, env, runs, missing)
        for _ in range(runs):
            for name, (record, base_path) in records.items():
                for tool in active:
                    entry = record["tools"][tool]
                    if "note" in entry:
                        continue
                    out = folder / f"{name}-{tool}.glb"
                    entry["times_s"].append(run(commands[tool](base_path, out), env, folder))
        for record, _ in records.values():
            for entry in record["tools"].values():
                if entry.get("times_s"):
                    entry["seconds"] = statistics.median(entry["times_s"])
    result["tools"] = {tool: summarise(result["files"], tool, missing[tool]) for tool in TOOLS}
    result["batch"] = batch
    result["comparison"] = compare(result["tools"])
    result["targets"] = targets(result)
    return result


def three_errors(records: dict, folder: Path) -> None:
    """Each output's worst error as three.js plays it and its base (one node process for all): ``three_max_error``."""
    import three_node

    reason = three_node.missing_reason()
    pending = []
    for name, (record, base_path) in records.items():
        base = world_player.load_player(base_path)
        times = world_player.dense_times(base.key_times(0), INNER_POINTS)
        for tool, entry in record["tools"].items():
            out = folder / f"{name}-{tool}.glb"
            if "max_error" in entry and out.exists():
                if reason:
                    entry["three_note"] = reason
                else:
                    pending.append((entry, base_path, out, times))
    if not pending:
        return
    played = three_node.play_many([request for _, base, out, times in pending
                                   for request in ((str(base), 0, times), (str(out), 0, times))])
    for k, (entry, base, out, _) in enumerate(pending):
        names_a, names_b = three_node.node_names(base), three_node.node_names(out)
        a = {names_a[i]: m for i, m in played[2 * k].items()}
        b = {names_b[i]: m for i, m in played[2 * k + 1].items()}
        entry["three_max_error"] = max((float(world_player.shell_distance(a[n], b[n], SHELL_M).max())
                                        for n in a if n in b), default=0.0)


def batch_times(records: dict, folder: Path, command: list, env: dict, runs: int, missing: dict) -> dict:
    """``quatanim compress DIR --out-dir OUT`` over the CMU bases against gltfpack's processes on the same files
    added up, interleaved (median of ``runs``; issue 26)."""
    import shutil

    clips = [(name, base) for name, (_, base) in records.items() if name != "rig"]
    if not clips or missing["quatanim"] or missing["gltfpack"]:
        return {"note": "no CMU clips, quatanim compress or gltfpack"}
    inputs = folder / "batch-in"
    inputs.mkdir(exist_ok=True)
    for name, base in clips:
        shutil.copyfile(base, inputs / f"{name}.glb")
    argv = command + ["compress", inputs, "--out-dir", folder / "batch-out", "--error", f"{ERROR_M:g}", "--shell",
                      f"{SHELL_M:g}", "--force", "-q"]
    run(argv, env, folder)  # untimed
    quatanim, gltfpack = [], []
    for _ in range(runs):
        quatanim.append(run(argv, env, folder))
        gltfpack.append(sum(run([GLTFPACK, "-i", base, "-o", folder / f"{name}-batch-gltfpack.glb", "-c"], env, folder)
                            for name, base in clips))
    q, g = statistics.median(quatanim), statistics.median(gltfpack)
    return dict(files=len(clips), quatanim_s=q, gltfpack_s=g, ratio=q / g, per_clip_s=q / len(clips),
                vs_acl=q / len(clips) / ACL_SECONDS,
                command=" ".join(str(a) for a in argv).replace(str(folder) + "/", ""))


def summarise(files: list, tool: str, missing: str | None) -> dict:
    if missing:
        return dict(note=missing)
    entries = [(f, f["tools"][tool]) for f in files if "ratio" in f["tools"][tool]]
    failed = [f["file"] for f in files if "note" in f["tools"][tool]]
    summary = dict(files=len(entries), failed=failed)
    if not entries:
        summary["note"] = "no file measured"
        return summary
    for label, chosen in (("mocap", [e for e in entries if e[0]["file"] != "rig"]),
                          ("rig", [e for e in entries if e[0]["file"] == "rig"]), ("all", entries)):
        if not chosen:
            continue
        ratios = [e["ratio"] for _, e in chosen]
        times = [e["seconds"] for _, e in chosen if "seconds" in e]
        summary[label] = dict(
            files=len(chosen), median_ratio=statistics.median(ratios),
            total_ratio=sum(f["raw_bytes"] for f, _ in chosen) / sum(e["bytes"] for _, e in chosen),
            raw_bytes=sum(f["raw_bytes"] for f, _ in chosen), bytes=sum(e["bytes"] for _, e in chosen),
            worst_error=max(e["max_error"] for _, e in chosen),
            worst_three=max((e["three_max_error"] for _, e in chosen if "three_max_error" in e), default=None),
            worst_file=max(chosen, key=lambda item: item[1]["max_error"])[0]["file"],
            median_p99=statistics.median(e["p99_error"] for _, e in chosen),
            max_p99=max(e["p99_error"] for _, e in chosen),
            median_seconds=statistics.median(times) if times else None, total_seconds=sum(times) if times else None)
    return summary


def compare(tools: dict) -> dict:
    """quatanim / gltfpack: total ratio (size) and median time per file, on the mocap clips and overall."""
    out = {}
    for label in ("mocap", "all"):
        q, g = tools.get("quatanim", {}).get(label), tools.get("gltfpack", {}).get(label)
        if q and g:
            out[label] = dict(size=q["total_ratio"] / g["total_ratio"],
                              time=q["median_seconds"] / g["median_seconds"] if q["median_seconds"] and
                              g["median_seconds"] else None)
    return out


def targets(result: dict) -> list:
    comparison = result["comparison"].get("mocap")
    quatanim = result["tools"].get("quatanim", {}).get("mocap")
    note = result["notes"].get("quatanim") or result["notes"].get("gltfpack") or result["notes"].get("mocap") or ""
    rows = []
    for what, goal, value, ok in (
            (f"`quatanim compress` ratio vs `gltfpack -c` (total over the CMU clips)", f">= {RATIO_TARGET:g}x",
             comparison and comparison["size"], lambda r: r >= RATIO_TARGET),
            ("`quatanim compress` worst world error / bound (CMU clips, independent player)", "<= 1x",
             quatanim and quatanim["worst_error"] / result["error"], lambda r: r <= 1.0),
            ("`quatanim compress` time per file vs `gltfpack -c` (median, whole process)", f"<= {TIME_TARGET:g}x",
             comparison and comparison["time"], lambda r: r <= TIME_TARGET),
            (f"`quatanim compress` ratio vs ACL 2.1's {ACL_RATIO} (total over the CMU clips; acl_compressor -stats, "
             "issue 26)", f">= {ACL_RATIO_TARGET:g}x", quatanim and quatanim["total_ratio"] / ACL_RATIO,
             lambda r: r >= ACL_RATIO_TARGET),
            ("`quatanim compress` worst world error / bound as three.js r187 plays it (CMU clips)", "<= 1x",
             quatanim and quatanim.get("worst_three") is not None and quatanim["worst_three"] / result["error"] or None,
             lambda r: r <= 1.0),
            ("`quatanim compress DIR --out-dir` vs gltfpack's processes per file added up (CMU clips)",
             f"<= {BATCH_TARGET:g}x", result.get("batch", {}).get("ratio"), lambda r: r <= BATCH_TARGET),
            ("`quatanim compress` one process vs gltfpack's (median per file)", f"<= {PROCESS_TARGET:g}x",
             comparison and comparison["time"], lambda r: r <= PROCESS_TARGET)):
        status = "n/a" if value is None else ("PASS" if ok(value) else "FAIL")
        rows.append(dict(what=what, target=goal, ratio=value, status=status, note="" if value is not None else note))
    return rows


def _cm(value_m: float | None) -> str:
    return "n/a" if value_m is None else f"{value_m * 100:.4f} cm"


def describe(result: dict) -> list:
    lines = [f"World-space compression (issue 20): {sum(f['file'] != 'rig' for f in result['files'])} CMU clips "
             f"+ the generated rig; base = `{result['base']}`; bound {result['error']:g} at shell {result['shell']:g} "
             f"(0.01 cm at 3 cm, file units: metres); errors by tests/world_player.py at the base's frames and "
             f"{INNER_POINTS} points between; time: median of {result['runs']} whole-process runs after one untimed run."]
    header = (f"  {'tool':38s} {'set':6s} {'files':>5s} {'ratio med':>9s} {'ratio tot':>9s} {'worst':>12s} "
              f"{'worst three':>12s} {'p99 med':>12s} {'time med':>9s} {'time tot':>9s} {'bytes':>9s}")
    lines.append(header)
    for tool in TOOLS:
        summary = result["tools"][tool]
        if "note" in summary and not any(k in summary for k in ("mocap", "rig")):
            lines.append(f"  {tool:38s} {summary['note']}")
            continue
        for label in ("mocap", "rig"):
            row = summary.get(label)
            if not row:
                continue
            med = "n/a" if row["median_seconds"] is None else f"{row['median_seconds'] * 1e3:.0f} ms"
            tot = "n/a" if row["total_seconds"] is None else f"{row['total_seconds']:.2f} s"
            lines.append(f"  {tool:38s} {label:6s} {row['files']:5d} {row['median_ratio']:9.2f} {row['total_ratio']:9.2f} "
                         f"{_cm(row['worst_error']):>12s} {_cm(row.get('worst_three')):>12s} "
                         f"{_cm(row['median_p99']):>12s} {med:>9s} {tot:>9s} {row['bytes']:9d}")
        if summary.get("failed"):
            lines.append(f"  {tool:38s} failed on: {', '.join(summary['failed'][:4])}"
                         f"{' ...' if len(summary['failed']) > 4 else ''} ({len(summary['failed'])} files)")
    for label, values in result["comparison"].items():
        time_text = "n/a" if values["time"] is None else f"{values['time']:.2f}x"
        lines.append(f"  quatanim / gltfpack ({label}): size (total ratio) {values['size']:.2f}x, time per file {time_text}")
    quatanim = result["tools"].get("quatanim", {}).get("mocap")
    if quatanim:
        lines.append(f"  quatanim / ACL 2.1 ({ACL_RATIO}:1, acl_compressor -stats, issue 26): size "
                     f"{quatanim['total_ratio'] / ACL_RATIO:.2f}x")
    batch = result.get("batch") or {}
    if "ratio" in batch:
        lines.append(f"  batch `{batch['command']}`: {batch['quatanim_s']:.2f} s for {batch['files']} clips "
                     f"({batch['per_clip_s'] * 1e3:.0f} ms per clip, {batch['vs_acl']:.0f}x ACL's "
                     f"{ACL_SECONDS * 1e3:.1f} ms); gltfpack's processes added up {batch['gltfpack_s']:.2f} s: "
                     f"{batch['ratio']:.2f}x")
    for key in ("quatanim", "mocap"):
        if key in result["notes"]:
            lines.append(f"  {key}: {result['notes'][key]}")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", choices=sorted(SIZES), default="full")
    parser.add_argument("--runs", type=int, default=None)
    parser.add_argument("--clips", type=int, default=None, help="only the first N clips")
    parser.add_argument("--json", metavar="PATH")
    args = parser.parse_args(argv)
    script = Path(sys.executable).parent / "quatanim"
    command = [str(script)] if script.exists() else [sys.executable, "-m", "quatanim"]
    start = time.perf_counter()
    result = measure(args.size, args.runs, command, clips=args.clips)
    print("\n".join(describe(result)))
    for target in result["targets"]:
        value = "n/a" if target["ratio"] is None else f"{target['ratio']:.2f}x"
        print(f"  {target['status']:4s}  {target['what']}  {target['target']}  measured {value}")
    log(f"  compress bench: {time.perf_counter() - start:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
