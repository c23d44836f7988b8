"""The many-files case of ``make bench`` (issue 12): one run over many inputs, incremental, and on Dask.

Builds, with pygltflib directly (``bench_gltf.build_glb``, not with quatanim):

- 200 small GLBs, each 3 rotation channels x 50 keys at irregular times over 2 s;
- 12 rig GLBs, each 100 nodes x 1,000 keys over 40 s (the W2 rig of the GLB case, 12 seeds).

and times whole processes (interpreter start-up included; bytecode cached: ``PYTHONDONTWRITEBYTECODE``
is removed for them and each command runs once untimed first):

- one ``quatanim resample FILE --fps 30 -o OUT`` process per file, on a sample of the 200 files
  (the median is the per-file cost of the caller's own loop);
- ``quatanim resample DIR --fps 30 --out-dir OUT --jobs 1`` and ``--jobs 2`` over all 200 files
  (fresh output directories, so every file is written);
- the same ``--jobs 1`` command again with nothing changed (every output up to date);
- the 12 rigs at 60 fps with ``--jobs 2``, and with ``--scheduler`` on a ``dask scheduler`` and
  ``dask worker --nworkers 2 --nthreads 1`` started on 127.0.0.1 (the cluster's own start-up is not timed).

Targets (ratios measured in the same run):

- per-file cost at ``--jobs 1`` at most 1/5 of one process per file;
- ``--jobs 2`` at least 1.6x faster than ``--jobs 1``;
- a second unchanged run at most 1/10 of the first;
- the rigs on the 2-worker cluster within 1.3x of ``--jobs 2``.
"""

from __future__ import annotations

import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

import bench_gltf
import bench_workloads as wl

SMALL_FILES = 200
SMALL_TRACKS, SMALL_KEYS, SMALL_DURATION = 3, 50, 2.0
RIG_FILES, RIG_TRACKS, RIG_KEYS, RIG_DURATION = 12, 100, 1_000, 40.0
#: per-process runs sampled for the "one process per file" cost
PROCESS_SAMPLE = 10
TINY = dict(small_files=12, rig_files=2, rig_tracks=5, rig_keys=50, process_sample=2)

TARGETS = (
    ("per_file", "200 small GLBs at 30 fps, --jobs 1: per-file cost vs one `quatanim resample` process per file",
     "<= 0.2x", lambda r: r <= 0.2),
    ("jobs2", "the same, --jobs 2 vs --jobs 1 (speed-up)", ">= 1.6x faster", lambda r: r >= 1.6),
    ("second_run", "second run with nothing changed vs the first run", "<= 0.1x", lambda r: r <= 0.1),
    ("dask", "12 rig GLBs at 60 fps on `dask scheduler` + `dask worker --nworkers 2` vs --jobs 2",
     "<= 1.3x", lambda r: r <= 1.3),
)


def _workload(tracks: int, keys: int, duration: float, seed: int):
    rng = np.random.default_rng(seed)
    quats = wl.random_walk(rng, tracks, keys)
    times = wl.irregular_times(rng, tracks, keys, duration)
    return SimpleNamespace(tracks=tracks, key_times=list(times), key_quats=list(quats))


def build(directory: Path, size: str) -> dict:
    sizes = TINY if size == "tiny" else {}
    small = directory / "small"
    rigs = directory / "rigs"
    small.mkdir()
    rigs.mkdir()
    count = sizes.get("small_files", SMALL_FILES)
    for index in range(count):
        bench_gltf.build_glb(_workload(SMALL_TRACKS, SMALL_KEYS, SMALL_DURATION, 1000 + index),
                             small / f"clip_{index:03d}.glb")
    rig_count = sizes.get("rig_files", RIG_FILES)
    for index in range(rig_count):
        bench_gltf.build_glb(_workload(sizes.get("rig_tracks", RIG_TRACKS), sizes.get("rig_keys", RIG_KEYS),
                                       RIG_DURATION, 2000 + index), rigs / f"rig_{index:02d}.glb")
    return dict(small=small, rigs=rigs, small_files=count, rig_files=rig_count,
                process_sample=sizes.get("process_sample", PROCESS_SAMPLE))


def _env(environment: dict) -> dict:
    env = dict(environment)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.pop("QUATANIM_SCHEDULER", None)
    return env


def _time(command: list, env: dict, ok_statuses=(0,)) -> float:
    start = time.perf_counter()
    done = subprocess.run(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    seconds = time.perf_counter() - start
    if done.returncode not in ok_statuses:
        raise RuntimeError(f"{' '.join(map(str, command))} exited {done.returncode}: "
                           f"{done.stderr.decode(errors='replace').strip().splitlines()[-1:]}")
    return seconds


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class _Cluster:
    """``dask scheduler`` and ``dask worker --nworkers 2`` on 127.0.0.1, stopped on exit."""

    def __init__(self, env: dict, workers: int = 2):
        self.env, self.workers = env, workers
        self.processes: list = []
        self.address = f"tcp://127.0.0.1:{_free_port()}"

    def __enter__(self) -> "_Cluster":
        dask = str(Path(sys.executable).parent / "dask")
        port = self.address.rsplit(":", 1)[1]
        logs = subprocess.DEVNULL
        self.processes.append(subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", port,
                                                "--no-dashboard"], env=self.env, stdout=logs, stderr=logs))
        self.processes.append(subprocess.Popen([dask, "worker", self.address, "--nworkers", str(self.workers),
                                                "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"],
                                               env=self.env, stdout=logs, stderr=logs))
        from distributed import Client

        deadline = time.monotonic() + 60
        with Client(self.address, timeout=30) as client:
            while len(client.scheduler_info()["workers"]) < self.workers:
                if time.monotonic() > deadline:
                    raise RuntimeError("the dask workers did not start within 60 s")
                time.sleep(0.1)
        return self

    def __exit__(self, *exc_info) -> None:
        for process in reversed(self.processes):
            process.terminate()
        for process in reversed(self.processes):
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()


def measure(size: str, runs: int, command: list, environment: dict) -> dict:
    """Time the cases; return the medians, the ratios and a printable summary."""
    env = _env(environment)
    results: dict = {"times": {}, "ratios": {}, "notes": {}}
    with tempfile.TemporaryDirectory(prefix="quatanim-bench-batch-") as scratch:
        root = Path(scratch)
        data = build(root, size)
        small, rigs = data["small"], data["rigs"]
        files = sorted(small.iterdir())
        sample = files[:: max(1, len(files) // data["process_sample"])][: data["process_sample"]]

        def batch(source, out, *options) -> list:
            return command + ["resample", str(source), "--fps", "30", "--out-dir", str(out), "-q", *options]

        def fresh(name: str) -> Path:
            out = root / name
            shutil.rmtree(out, ignore_errors=True)
            return out

        # warm: bytecode, page cache
        _time(command + ["resample", str(files[0]), "--fps", "30", "-o", str(root / "warm.glb")], env)
        _time(batch(small, fresh("warm"), "--jobs", "2"), env)
        per_process, jobs1, jobs2, second = [], [], [], []
        for _ in range(runs):  # interleaved rounds: load changes hit every case alike
            for path in sample:
                per_process.append(_time(command + ["resample", str(path), "--fps", "30", "-o",
                                                    str(root / "one.glb")], env))
            out = fresh("jobs1")
            jobs1.append(_time(batch(small, out, "--jobs", "1"), env))
            second.append(_time(batch(small, out, "--jobs", "1"), env))
            jobs2.append(_time(batch(small, fresh("jobs2"), "--jobs", "2"), env))
        count = data["small_files"]
        times = results["times"]
        times.update(process_per_file=statistics.median(per_process), jobs1=statistics.median(jobs1),
                     jobs2=statistics.median(jobs2), second_run=statistics.median(second))
        times["jobs1_per_file"] = times["jobs1"] / count
        results["ratios"]["per_file"] = times["jobs1_per_file"] / times["process_per_file"]
        results["ratios"]["jobs2"] = times["jobs1"] / times["jobs2"]
        results["ratios"]["second_run"] = times["second_run"] / times["jobs1"]
        fastest = results["fastest"] = {}  # the same ratios from the fastest runs (less sensitive to load)
        fastest["per_file"] = min(jobs1) / count / min(per_process)
        fastest["jobs2"] = min(jobs1) / min(jobs2)
        fastest["second_run"] = min(second) / min(jobs1)

        def rig_batch(out, *options) -> list:
            return command + ["resample", str(rigs), "--fps", "60", "--out-dir", str(out), "-q", "--force",
                              *options]

        try:
            import distributed  # noqa: F401
        except ImportError:
            results["notes"]["dask"] = "distributed not installed (pip install 'quatanim[dask]')"
        else:
            try:
                with _Cluster(env) as cluster:
                    _time(rig_batch(root / "rig-warm", "--jobs", "2"), env)
                    _time(rig_batch(root / "rig-warm-dask", "--scheduler", cluster.address), env)
                    local, remote = [], []
                    for _ in range(runs):
                        local.append(_time(rig_batch(root / "rig-local", "--jobs", "2"), env))
                        remote.append(_time(rig_batch(root / "rig-dask", "--scheduler", cluster.address), env))
                imports = [_time([sys.executable, "-c", "import distributed"], env) for _ in range(runs + 1)][1:]
                times.update(rigs_jobs2=statistics.median(local), rigs_dask=statistics.median(remote),
                             import_distributed=statistics.median(imports))
                results["ratios"]["dask"] = times["rigs_dask"] / times["rigs_jobs2"]
                results["fastest"]["dask"] = min(remote) / min(local)
            except Exception as error:  # noqa: BLE001 - reported, the rest of the bench goes on
                results["notes"]["dask"] = f"failed: {error}"
        results["files"] = dict(small=count, rigs=data["rig_files"], process_sample=len(sample), runs=runs)
    results["summary"] = describe(results)
    return results


def targets(results: dict | None) -> list:
    """Rows for bench.py's target table."""
    rows = []
    for key, what, target, ok in TARGETS:
        ratio = (results or {}).get("ratios", {}).get(key)
        note = (results or {}).get("notes", {}).get(key, "" if results else "skipped")
        fastest = (results or {}).get("fastest", {}).get(key)
        if fastest is not None:
            note = f"from fastest runs {fastest:.2f}x" + (f"; {note}" if note else "")
        rows.append(dict(what=what, target=target, ratio=ratio,
                         status="n/a" if ratio is None else ("PASS" if ok(ratio) else "FAIL"), note=note))
    return rows


def describe(results: dict) -> str:
    times, files = results["times"], results.get("files", {})
    parts = [f"one process per file {times['process_per_file'] * 1e3:.0f} ms (median of "
             f"{files.get('process_sample')} files x {files.get('runs')} runs)",
             f"--jobs 1 {times['jobs1']:.2f} s for {files.get('small')} files "
             f"({times['jobs1_per_file'] * 1e3:.1f} ms per file)",
             f"--jobs 2 {times['jobs2']:.2f} s", f"second run {times['second_run']:.3f} s"]
    if "rigs_dask" in times:
        parts.append(f"{files.get('rigs')} rigs: --jobs 2 {times['rigs_jobs2']:.2f} s, dask {times['rigs_dask']:.2f} s "
                     f"(of which `python -c \"import distributed\"` {times['import_distributed']:.2f} s on the client)")
    return "; ".join(parts)


if __name__ == "__main__":  # python tests/bench/bench_batch.py [--tiny] [--runs N]
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tiny", action="store_true")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    script = Path(sys.executable).parent / "quatanim"
    found = measure("tiny" if args.tiny else "full", args.runs,
                    [str(script)] if script.exists() else [sys.executable, "-m", "quatanim"], dict(os.environ))
    print(found["summary"])
    for row in targets(found):
        ratio = "n/a" if row["ratio"] is None else f"{row['ratio']:.2f}x"
        print(f"  {row['status']:4s}  {row['what']}  {row['target']}  measured {ratio}"
              + (f"  ({row['note']})" if row["note"] else ""))
