#!/usr/bin/env python
"""``make bench``: quatanim's resampling against its peers, on the same data, in one run.

Workloads (seeded, built by ``bench_workloads.py``; keys are a random walk with steps
up to 120 degrees and a quarter of the keys stored with flipped sign):

- W1 one long track: 1 track x 10,000 keys at irregular times over 1000 s, 1000 fps (1,000,001 frames)
- W2 rig: 100 tracks x 1,000 keys, each track its own irregular times over 40 s, 60 fps
- W3 many tiny tracks: 10,000 tracks x 4 keys over 2 s, 30 fps

What each implementation is given (all get the same key arrays and the same
frame-time array, computed once outside the timings):

- quatanim: ``quatanim.sample_tracks(key_times, key_quats, frames, method=...)``, the raw keys
  (flipped signs included), all tracks in one call; returns ``(m, tracks, 4)``.
- scipy ``Slerp`` / ``RotationSpline``: one object per track built from
  ``Rotation.from_quat(keys in x,y,z,w)``, called on the frames, ``.as_quat()``.
- numpy-quaternion slerp: per track ``unflip_rotors``, ``searchsorted``, then
  ``quaternion.slerp(R[i], R[i+1], t[i], t[i+1], frames)``.
- numpy-quaternion squad: per track ``quaternion.squad(R, t, frames, unflip_input_rotors=True)``.
  Its construction is Shoemake's with classic control points for evenly spaced keys (and its own
  interval-ratio scaling for uneven keys), so squad *agreement* is checked on evenly spaced copies
  of the workloads; the squad *timings* use the workloads as they are.
- memory floor: ``np.empty((m, tracks, 4)).fill(1.0)``, writing the output's size once.

quatanim also runs with ``QUATANIM_THREADS=1`` as an informational row (by default it may use
two threads on large batches; the peers use one).

Timings are the median of ``--runs`` runs (default 5) after ``--warmup`` runs, timed in
interleaved rounds (every implementation once per round), and include building the curves. Peers keep their results in their own formats (no conversion is timed).
Peak memory is tracemalloc's peak over one separate call. Subprocess timings (start-up, GLB
end to end) run without ``OPENBLAS_CORETYPE`` / ``OPENBLAS_L2_SIZE``; when either is set this
script re-executes itself without them (``--keep-openblas-env`` to keep them).

Usage: ``python tests/bench/bench.py [--json PATH] [--runs N] [--quick] [--workloads W1,W2]
[--size full|tiny] [--skip-scale] [--skip-cli] [--skip-batch] [--skip-e2e] [--skip-meshopt] [--skip-reduce]
[--skip-compress] [--skip-skin] [--skip-plot] [--profile] [--strict]``; ``--profile`` prints
the slowest lines of quatanim's code per row (``bench_profile.py``), the scale section
(``bench_scale.py``) prints the manual's "how cost grows" paragraph (docs/performance.md), and the GLB case
(``bench_gltf.py``) also reports the reduction row of issue 7; ``bench_reduce.py`` times ``quatanim reduce``
against glTF-Transform's ``resample`` on a smooth 100-node rig (issue 15); ``bench_compress.py`` measures
``quatanim compress``, ``gltfpack -c`` and ``gltf-transform optimize --compress meshopt`` on real CMU
motion capture and the rig: ratio to raw, world error by an independent player, time (issue 20);
``bench_skin.py`` compares ``quatanim compress --shell skin`` with ``gltfpack -c`` on skinned characters (the Khronos
RiggedFigure and RiggedSimple, a character around each CMU clip) at gltfpack's own vertex error (issue 27);
``bench_plot.py`` draws the overview pictures of 100 nodes x 100,000 frames (issue 22: time and memory). Exit status 0 unless an agreement
check fails (or, with ``--strict``, a target fails).
"""

from __future__ import annotations

import os
import sys

OPENBLAS_VARIABLES = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
_REEXEC_MARK = "QUATANIM_BENCH_REMOVED_ENV"


def clean_environment() -> dict:
    """``os.environ`` without the OpenBLAS tuning variables (for the benchmark's own processes)."""
    return {key: value for key, value in os.environ.items() if key not in OPENBLAS_VARIABLES}


if __name__ == "__main__" and "--keep-openblas-env" not in sys.argv:
    _removed = {key: os.environ[key] for key in OPENBLAS_VARIABLES if key in os.environ}
    if _removed and _REEXEC_MARK not in os.environ:
        _env = clean_environment()
        _env[_REEXEC_MARK] = ",".join(f"{k}={v}" for k, v in _removed.items())
        os.execve(sys.executable, [sys.executable, *sys.argv], _env)

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_workloads as wl  # noqa: E402
import bench_gltf as gltf_case  # noqa: E402
import bench_scale as scale_mode  # noqa: E402
import bench_reduce as reduce_case  # noqa: E402
import bench_profile  # noqa: E402
import bench_batch  # noqa: E402
import bench_e2e  # noqa: E402
import bench_meshopt  # noqa: E402
import bench_compress  # noqa: E402
import bench_skin  # noqa: E402
import bench_plot  # noqa: E402

#: Agreement expected between quatanim slerp and scipy Slerp (radians).
SLERP_AGREEMENT = 1e-12
#: Agreement expected between quatanim squad and numpy-quaternion squad on evenly spaced keys,
#: in segments where both follow the same path (radians).
SQUAD_AGREEMENT = 1e-10


def log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------
# Measuring


def time_runs(function, runs: int, warmup: int):
    """Call ``function()`` ``warmup`` times, then ``runs`` timed times; return (times, last result)."""
    result = None
    for _ in range(warmup):
        result = function()
        result = None
    times = []
    for _ in range(runs):
        result = None
        gc.collect()
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return times, result


def peak_memory(function) -> int:
    """tracemalloc's peak (bytes) over one call of ``function()``, result included."""
    gc.collect()
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        result = function()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    del result
    return peak


@dataclass
class Row:
    workload: str
    method: str
    implementation: str
    given: str
    samples: int
    times: list = field(default_factory=list)
    peak_bytes: int | None = None
    note: str = ""
    profile: dict | None = None

    @property
    def median(self) -> float | None:
        return statistics.median(self.times) if self.times else None

    def as_dict(self) -> dict:
        median = self.median
        return dict(workload=self.workload, method=self.method, implementation=self.implementation,
                    given=self.given, samples=self.samples, runs=len(self.times), times_s=self.times,
                    median_s=median, min_s=min(self.times) if self.times else None,
                    samples_per_s=self.samples / median if median else None,
                    peak_bytes=self.peak_bytes, note=self.note, profile=self.profile)


#: Calls traced per quatanim row by ``--profile`` (line times are summed over them).
PROFILE_CALLS = 3


def profile_call(function, top: int = 10) -> list:
    """Line timings of quatanim's code over :data:`PROFILE_CALLS` calls of ``function()``."""
    import quatanim

    def calls():
        for _ in range(PROFILE_CALLS):
            function()

    profile = bench_profile.line_times(calls, Path(quatanim.__file__).parent, top)
    profile["total"] /= PROFILE_CALLS
    for row in profile["lines"] + profile["functions"]:
        row["seconds"] /= PROFILE_CALLS
        if "hits" in row:
            row["hits"] //= PROFILE_CALLS
    return profile


def quatanim_available():
    """``(sample_tracks, frame_times)`` or ``(None, reason)`` while the resample module is unwritten."""
    try:
        import quatanim

        return quatanim.sample_tracks, quatanim.frame_times
    except (ImportError, AttributeError) as error:
        return None, f"n/a (not implemented yet: {error})"


# ---------------------------------------------------------------------------
# The in-process workloads


PEERS = {
    "slerp": [
        ("quatanim", "sample_tracks(..., method='slerp'), all tracks in one call",
         lambda w: wl.quatanim_sample(w, "slerp")),
        ("quatanim, 1 thread", "the same with QUATANIM_THREADS=1 (informational; the peers run in one thread)",
         lambda w: wl.quatanim_sample(w, "slerp", threads=1)),
        ("scipy Slerp", "one Slerp per track", wl.scipy_slerp),
        ("numpy-quaternion slerp", "per track: unflip_rotors + searchsorted + quaternion.slerp", wl.nq_slerp),
        ("memory floor", "np.empty(output shape).fill(1.0)", wl.memory_floor),
    ],
    "squad": [
        ("quatanim", "sample_tracks(..., method='squad'), all tracks in one call",
         lambda w: wl.quatanim_sample(w, "squad")),
        ("quatanim, 1 thread", "the same with QUATANIM_THREADS=1 (informational)",
         lambda w: wl.quatanim_sample(w, "squad", threads=1)),
        ("numpy-quaternion squad", "per track: quaternion.squad(R, t, frames, unflip_input_rotors=True)",
         wl.nq_squad),
        ("scipy RotationSpline", "one RotationSpline per track (a different, C2 curve; on W3 timed on "
         f"the first {wl.SPLINE_SUBSET:,} tracks and scaled)", wl.scipy_rotation_spline),
    ],
}


def run_workload(workload, runs: int, warmup: int, have_quatanim: bool, results: dict, profile: bool = False):
    """Time every implementation on ``workload``: warm-ups first, then ``runs`` interleaved rounds.

    Interleaving (round r times every implementation once) makes the ratios robust to the
    load of a shared machine changing during the run.
    """
    rows, active = [], []
    for method, peers in PEERS.items():
        for name, given, function in peers:
            row = Row(workload.name, method, name, given, workload.samples)
            rows.append(row)
            if name.startswith("quatanim") and not have_quatanim:
                row.note = "n/a (quatanim.sample_tracks not implemented yet)"
                continue
            log(f"  {workload.name} {method:5s} {name}: warm-up, peak memory ...")
            try:
                time_runs(lambda: function(workload), 0, warmup)
                row.peak_bytes = peak_memory(lambda: function(workload))
                if profile and name == "quatanim":
                    row.profile = profile_call(lambda: function(workload))
            except Exception as error:  # a peer or quatanim failing is reported, not fatal
                row.note = f"failed: {type(error).__name__}: {error}"
                continue
            active.append((row, method, name, function))
    for round_ in range(runs):
        log(f"  {workload.name} round {round_ + 1}/{runs} ...")
        for row, method, name, function in active:
            if row.note.startswith("failed"):
                continue
            try:
                times, result = time_runs(lambda: function(workload), 1, 0)
            except Exception as error:
                row.note, row.times = f"failed: {type(error).__name__}: {error}", []
                continue
            row.times += times
            if round_ == runs - 1 and name != "memory floor":
                results[(workload.name, method, name)] = result
            del result
    for row, method, name, function in active:
        scale = getattr(function, "scale", None)
        if row.times and scale is not None and scale(workload) != 1.0:
            factor = scale(workload)
            row.times = [t * factor for t in row.times]
            row.note = (f"timed on {workload.tracks / factor:,.0f} of {workload.tracks:,} tracks, x{factor:g}; "
                        "peak memory of the subset")
    return rows


def agreement_checks(workloads_by_name: dict, results: dict, have_quatanim: bool) -> list:
    """Compare outputs; returns a list of dicts with name, value, expected, ok."""
    checks = []
    if not have_quatanim:
        return [dict(name="agreement", value=None, expected="", ok=None,
                     note="n/a (quatanim.sample_tracks not implemented yet)")]
    import quatanim

    for name, workload in workloads_by_name.items():
        meta = workload.meta
        frames = quatanim.frame_times(0.0, meta["duration"], meta["fps"])
        same = frames.shape == workload.frames.shape and bool(np.array_equal(frames, workload.frames))
        checks.append(dict(name=f"{name} quatanim.frame_times == start + k/fps grid",
                           value=float(np.max(np.abs(frames - workload.frames))) if frames.shape == workload.frames.shape else None,
                           expected="identical arrays", ok=same,
                           note=f"{frames.size:,} vs {workload.frames.size:,} frames"))
        ours = results.get((name, "slerp", "quatanim"))
        scipy_result = results.get((name, "slerp", "scipy Slerp"))
        if ours is not None and scipy_result is not None:
            value = wl.max_angle(ours, wl.to_wxyz("scipy", scipy_result))
            checks.append(dict(name=f"{name} slerp: quatanim vs scipy Slerp, max angle (rad)", value=value,
                               expected=f"< {SLERP_AGREEMENT:g}", ok=value < SLERP_AGREEMENT, note=""))
        nq_result = results.get((name, "slerp", "numpy-quaternion slerp"))
        if ours is not None and nq_result is not None:
            value = wl.max_angle(ours, wl.to_wxyz("nq", nq_result))
            checks.append(dict(name=f"{name} slerp: quatanim vs numpy-quaternion slerp, max angle (rad)",
                               value=value, expected=f"< {SLERP_AGREEMENT:g}", ok=value < SLERP_AGREEMENT,
                               note="numpy-quaternion computes (q2 q1^-1)^t q1 via log/exp"))
        # squad on evenly spaced copies (untimed)
        even = workload.evenly_spaced()
        try:
            ours_squad = wl.quatanim_sample(even, "squad")
        except Exception as error:
            checks.append(dict(name=f"{name}-even squad: quatanim vs numpy-quaternion squad", value=None,
                               expected="", ok=None, note=f"n/a: {type(error).__name__}: {error}"))
            continue
        theirs = wl.to_wxyz("nq", wl.nq_squad(even))
        report = wl.squad_segment_report(even, ours_squad, theirs)
        value = report["max_angle_unambiguous"]
        checks.append(dict(
            name=f"{name}-even squad: quatanim vs numpy-quaternion squad, max angle (rad) where both take the same path",
            value=value, expected=f"< {SQUAD_AGREEMENT:g}", ok=value < SQUAD_AGREEMENT,
            note=(f"first/last segments {report['max_angle_first_last']:.2e}, interior "
                  f"{report['max_angle_interior_unambiguous']:.2e}; {report['ambiguous_segments']:,} of "
                  f"{report['segments']:,} segments have s_i.s_i+1 < 0 or a negative outer dot, where the "
                  f"two may choose signs differently: max angle over all frames "
                  f"{report['max_angle_all']:.3g} rad (informational)"),
            report=report))
    return checks


# ---------------------------------------------------------------------------
# Subprocess measurements


def quatanim_command() -> list:
    script = Path(sys.executable).parent / "quatanim"
    return [str(script)] if script.exists() else [sys.executable, "-m", "quatanim"]


def subprocess_times(command: list, runs: int, env: dict, cwd=None) -> list:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        done = subprocess.run(command, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        times.append(time.perf_counter() - start)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(command)} exited {done.returncode}: "
                               f"{done.stderr.decode(errors='replace').strip().splitlines()[-1:]}")
    return times


def startup(runs: int) -> dict:
    env = clean_environment()
    help_command = quatanim_command() + ["--help"]
    click_command = [sys.executable, "-c", "import click"]
    help_times, click_times = [], []
    subprocess_times(help_command, 1, env)  # warm the page cache and .pyc files
    subprocess_times(click_command, 1, env)
    for _ in range(runs):  # interleaved, so load changes hit both alike
        help_times += subprocess_times(help_command, 1, env)
        click_times += subprocess_times(click_command, 1, env)
    return dict(help_command=" ".join(help_command), help_times_s=help_times,
                click_times_s=click_times, help_median_s=statistics.median(help_times),
                click_median_s=statistics.median(click_times))


# ---------------------------------------------------------------------------
# Report


def fmt_seconds(value) -> str:
    if value is None:
        return "n/a"
    if value < 1e-3:
        return f"{value * 1e6:.0f} us"
    if value < 1.0:
        return f"{value * 1e3:.2f} ms"
    return f"{value:.3f} s"


def fmt_bytes(value) -> str:
    if value is None:
        return "n/a"
    return f"{value / 2**20:.1f} MiB"


def print_table(rows: list, out) -> None:
    by_key = {(r.workload, r.method, r.implementation): r for r in rows}
    header = (f"{'workload':8s} {'method':6s} {'implementation':24s} {'median':>10s} {'min':>10s} "
              f"{'samples/s':>10s} {'peak mem':>10s} {'vs quatanim':>12s}")
    print(header, file=out)
    print("-" * len(header), file=out)
    for row in rows:
        median = row.median
        ours = by_key.get((row.workload, row.method, "quatanim"))
        ratio = ""
        if ours is not None and ours.median and median and row.implementation != "quatanim":
            ratio = f"{median / ours.median:.1f}x slower" if median >= ours.median else \
                f"{ours.median / median:.1f}x faster"
        rate = f"{row.samples / median:.3g}" if median else "n/a"
        print(f"{row.workload:8s} {row.method:6s} {row.implementation:24s} {fmt_seconds(median):>10s} "
              f"{fmt_seconds(min(row.times) if row.times else None):>10s} {rate:>10s} "
              f"{fmt_bytes(row.peak_bytes):>10s} {ratio:>12s}"
              + (f"  {row.note}" if row.note else ""), file=out)


def evaluate_targets(rows: list, workloads_by_name: dict, startup_result, gltf_result) -> list:
    by_key = {(r.workload, r.method, r.implementation): r for r in rows}

    def median(workload, method, implementation):
        row = by_key.get((workload, method, implementation))
        return row.median if row else None

    targets = []

    def add(what, target, ratio, ok_when, note=""):
        if ratio is None:
            status = "n/a"
        else:
            status = "PASS" if ok_when(ratio) else "FAIL"
        targets.append(dict(what=what, target=target, ratio=ratio, status=status, note=note))

    def fastest(workload, method, implementation):
        row = by_key.get((workload, method, implementation))
        return min(row.times) if row and row.times else None

    def speedup(workload, method, peer):
        ours, theirs = median(workload, method, "quatanim"), median(workload, method, peer)
        return theirs / ours if ours and theirs else None

    def note_min(numerator, denominator):
        """The same ratio from the fastest runs (informational: less sensitive to load)."""
        a, b = fastest(*numerator), fastest(*denominator)
        return f"from fastest runs {a / b:.2f}x" if a and b else ""

    for name, goal in (("W1", 20), ("W2", 15), ("W3", 60)):
        add(f"slerp {name} vs scipy Slerp" + (" (per-track loop)" if name != "W1" else ""), f">= {goal}x faster",
            speedup(name, "slerp", "scipy Slerp"), lambda r, goal=goal: r >= goal,
            note=note_min((name, "slerp", "scipy Slerp"), (name, "slerp", "quatanim")))
    ours, floor = median("W1", "slerp", "quatanim"), median("W1", "slerp", "memory floor")
    add("slerp W1 time vs memory floor", "<= 10x the floor", ours / floor if ours and floor else None,
        lambda r: r <= 10, note=note_min(("W1", "slerp", "quatanim"), ("W1", "slerp", "memory floor")))
    for name in ("W1", "W2"):
        add(f"squad {name} vs numpy-quaternion squad", ">= 5x faster",
            speedup(name, "squad", "numpy-quaternion squad"), lambda r: r >= 5,
            note=note_min((name, "squad", "numpy-quaternion squad"), (name, "squad", "quatanim")))
        squad, slerp = median(name, "squad", "quatanim"), median(name, "slerp", "quatanim")
        add(f"squad {name} vs quatanim slerp {name}", "<= 2.5x slerp's time",
            squad / slerp if squad and slerp else None, lambda r: r <= 2.5,
            note=note_min((name, "squad", "quatanim"), (name, "slerp", "quatanim")))
    add("squad W3 vs numpy-quaternion squad", ">= 25x faster", speedup("W3", "squad", "numpy-quaternion squad"),
        lambda r: r >= 25, note=note_min(("W3", "squad", "numpy-quaternion squad"), ("W3", "squad", "quatanim")))
    row = by_key.get(("W1", "slerp", "quatanim"))
    w1 = workloads_by_name.get("W1")
    add("peak memory W1 slerp vs float64 output size", "<= 2.5x",
        row.peak_bytes / w1.output_bytes if row and row.peak_bytes and w1 else None, lambda r: r <= 2.5,
        note=f"output {fmt_bytes(w1.output_bytes)}" if w1 else "")
    if startup_result and "help_median_s" in startup_result:
        add("`quatanim --help` start-up vs `python -c \"import click\"`", "<= 1.5x",
            startup_result["help_median_s"] / startup_result["click_median_s"], lambda r: r <= 1.5,
            note=(f"{fmt_seconds(startup_result['help_median_s'])} vs "
                  f"{fmt_seconds(startup_result['click_median_s'])}"))
    else:
        add("`quatanim --help` start-up vs `python -c \"import click\"`", "<= 1.5x", None, None,
            note=(startup_result or {}).get("note", "skipped"))
    if gltf_result and gltf_result.get("ratio") is not None:
        add(gltf_result["what"], "<= 2x", gltf_result["ratio"], lambda r: r <= 2, note=gltf_result["note"])
    else:
        add(gltf_case.WHAT, "<= 2x", None, None,
            note=(gltf_result or {}).get("note", "skipped"))
    return targets


def print_targets(targets: list, out) -> None:
    width = max(len(t["what"]) for t in targets)
    for t in targets:
        ratio = "n/a" if t["ratio"] is None else f"{t['ratio']:.2f}x"
        print(f"  {t['status']:4s}  {t['what']:{width}s}  {t['target']:21s} measured {ratio:>8s}"
              + (f"  ({t['note']})" if t["note"] else ""), file=out)


def environment(removed: str, load_before) -> dict:
    import numpy

    info = dict(python=sys.version.split()[0], platform=platform.platform(), cpus=os.cpu_count(),
                numpy=numpy.__version__, load_average_before=list(load_before))
    try:
        blas = numpy.show_config(mode="dicts")["Build Dependencies"]["blas"]
        info["blas"] = f"{blas.get('name')} {blas.get('version')} ({blas.get('openblas configuration', '')})"
    except Exception:  # older numpy
        info["blas"] = "unknown"
    from importlib import metadata

    for key, distribution in (("scipy", "scipy"), ("quaternion", "numpy-quaternion"),
                              ("pygltflib", "pygltflib"), ("click", "click")):
        try:
            info[key] = metadata.version(distribution)
        except metadata.PackageNotFoundError:
            info[key] = "not installed"
    info["thread_variables"] = {key: os.environ[key] for key in
                                ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS") if key in os.environ}
    info["quatanim_threads"] = os.environ.get("QUATANIM_THREADS",
                                              "unset (quatanim's default: up to min(2, CPUs) threads on large batches)")
    kept = {key: os.environ[key] for key in OPENBLAS_VARIABLES if key in os.environ}
    info["openblas_variables_removed"] = removed or (
        "none (kept: " + ",".join(f"{k}={v}" for k, v in kept.items()) + ")" if kept else "none were set")
    try:
        import threadpoolctl

        info["threadpools"] = threadpoolctl.threadpool_info()
    except ImportError:
        info["threadpools"] = "threadpoolctl not installed (NumPy's elementwise kernels used here are single-threaded)"
    return info


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", metavar="PATH", help="also write the results as JSON")
    parser.add_argument("--runs", type=int, default=5, help="timed runs per measurement (median reported)")
    parser.add_argument("--warmup", type=int, default=1, help="untimed runs before the timed ones")
    parser.add_argument("--quick", action="store_true", help="3 runs, no scale section (for development)")
    parser.add_argument("--size", choices=sorted(wl.SIZES), default="full", help="workload sizes")
    parser.add_argument("--workloads", default="W1,W2,W3", help="comma-separated subset of W1,W2,W3")
    parser.add_argument("--skip-scale", action="store_true", help="skip the 'how cost grows' section")
    parser.add_argument("--skip-cli", action="store_true", help="skip the subprocess measurements")
    parser.add_argument("--skip-batch", action="store_true",
                        help="skip the many-files rows: --out-dir, --jobs, second run, Dask (bench_batch.py)")
    parser.add_argument("--skip-e2e", action="store_true",
                        help="skip the end-to-end rows against gltfpack (bench_e2e.py)")
    parser.add_argument("--skip-meshopt", action="store_true",
                        help="skip the meshopt codec rows: NumPy vs meshoptimizer's C++ (bench_meshopt.py)")
    parser.add_argument("--skip-reduce", action="store_true", help="skip `quatanim reduce` vs glTF-Transform")
    parser.add_argument("--skip-compress", action="store_true",
                        help="skip `quatanim compress` vs gltfpack -c and gltf-transform optimize (bench_compress.py)")
    parser.add_argument("--skip-skin", action="store_true",
                        help="skip `compress --shell skin` vs gltfpack -c on skinned characters (bench_skin.py)")
    parser.add_argument("--skip-plot", action="store_true",
                        help="skip the overview pictures: 100 nodes x 100,000 frames, time and memory (bench_plot.py)")
    parser.add_argument("--profile", action="store_true",
                        help="time each line of quatanim's code over one call per quatanim row; print the slowest")
    parser.add_argument("--strict", action="store_true", help="exit 1 when a target fails")
    parser.add_argument("--keep-openblas-env", action="store_true",
                        help="do not re-execute without OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE")
    args = parser.parse_args(argv)
    if args.quick:
        args.runs, args.skip_scale = min(args.runs, 3), True
    out = sys.stdout
    load_before = os.getloadavg()
    env_info = environment(os.environ.get(_REEXEC_MARK, ""), load_before)
    sample_tracks, frame_times_or_reason = quatanim_available()
    have_quatanim = sample_tracks is not None

    names = [name.strip() for name in args.workloads.split(",") if name.strip()]
    workloads_by_name = {}
    rows, results = [], {}
    for name in names:
        log(f"building {name} ...")
        workload = wl.build(name, args.size)
        workloads_by_name[name] = workload
        rows += run_workload(workload, args.runs, args.warmup, have_quatanim, results, args.profile)
    log("agreement checks ...")
    checks = agreement_checks(workloads_by_name, results, have_quatanim)
    results.clear()

    startup_result = gltf_result = None
    if not args.skip_cli:
        log("start-up ...")
        try:
            startup_result = startup(max(args.runs, 5) * 4 if args.size == "full" else 2)
        except Exception as error:
            startup_result = dict(note=f"failed: {error}")
        log("GLB end to end ...")
        gltf_result = gltf_case.measure(args.size, max(args.runs, 5) if args.size == "full" else 1,
                                        quatanim_command(), clean_environment())
    batch_result = None
    if not args.skip_cli and not args.skip_batch:
        log("many files: --jobs, second run, Dask ...")
        try:
            batch_result = bench_batch.measure(args.size, 3 if args.size == "full" else 1, quatanim_command(),
                                               clean_environment())
        except Exception as error:  # noqa: BLE001 - reported as n/a rows
            batch_result = dict(notes={key: f"failed: {error}" for key, *_ in bench_batch.TARGETS})
    e2e_result = None
    if not args.skip_cli and not args.skip_e2e:
        log("end to end vs gltfpack ...")
        e2e_result = bench_e2e.measure(args.size, max(args.runs, 7) if args.size == "full" else 1,
                                       quatanim_command(), clean_environment())
    reduce_result = None
    if not args.skip_cli and not args.skip_reduce:
        log("reduce vs glTF-Transform ...")
        tiny = args.size != "full"
        reduce_result = reduce_case.measure(1 if tiny else max(args.runs, 5), quatanim_command(),
                                            clean_environment(), *((5, 240) if tiny else ()))
    compress_result = None
    if not args.skip_cli and not args.skip_compress:
        log("world-space compression vs gltfpack and glTF-Transform ...")
        compress_result = bench_compress.measure(args.size, 1 if args.size != "full" else None, quatanim_command(),
                                                 clean_environment())
    skin_result = None
    if not args.skip_cli and not args.skip_skin:
        log("skinned characters: compress --shell skin vs gltfpack ...")
        skin_result = bench_skin.measure(1, 1 if args.size != "full" else None, quatanim_command(),
                                         clean_environment())
    scale_result = None
    if not args.skip_scale and have_quatanim:
        log("scale ...")
        scale_result = scale_mode.measure(args.size, args.runs, args.warmup, time_runs, peak_memory)
    load_after = os.getloadavg()
    env_info["load_average_after"] = list(load_after)
    targets = evaluate_targets(rows, workloads_by_name, startup_result, gltf_result)
    targets += e2e_result["targets"] if e2e_result else []
    targets.append(reduce_case.target(reduce_result))
    targets += compress_result["targets"] if compress_result else []
    targets += bench_skin.targets(skin_result) if skin_result else []

    print("quatanim benchmark", file=out)
    print(f"  python {env_info['python']}, numpy {env_info['numpy']}, scipy {env_info['scipy']}, "
          f"numpy-quaternion {env_info['quaternion']}, pygltflib {env_info['pygltflib']}; "
          f"{env_info['cpus']} CPUs", file=out)
    print(f"  BLAS: {env_info['blas']}; thread variables: {env_info['thread_variables'] or 'none'}; "
          f"OPENBLAS_CORETYPE/OPENBLAS_L2_SIZE removed: {env_info['openblas_variables_removed']}", file=out)
    print(f"  QUATANIM_THREADS: {env_info['quatanim_threads']}; scipy and numpy-quaternion run in one thread",
          file=out)
    print(f"  load average (1, 5, 15 min): before {tuple(round(x, 2) for x in load_before)}, "
          f"after {tuple(round(x, 2) for x in load_after)}; median of {args.runs} runs after "
          f"{args.warmup} warm-up", file=out)
    print("", file=out)
    for workload in workloads_by_name.values():
        print(f"  {workload.name}: {workload.description}; output {fmt_bytes(workload.output_bytes)}", file=out)
    print("", file=out)
    print_table(rows, out)
    print("", file=out)
    print("What each implementation was given:", file=out)
    for method, peers in PEERS.items():
        for name, given, _ in peers:
            print(f"  {method:5s} {name:24s} {given}", file=out)
    print("", file=out)
    print("Agreement:", file=out)
    failed_agreement = False
    for check in checks:
        value = "n/a" if check["value"] is None else f"{check['value']:.3g}"
        status = "n/a" if check["ok"] is None else ("ok" if check["ok"] else "FAIL")
        failed_agreement |= check["ok"] is False
        print(f"  {status:4s} {check['name']}: {value} (expected {check['expected']})"
              + (f"\n       {check['note']}" if check.get("note") else ""), file=out)
    print("  squad agreement: both are Shoemake's squad with the classic control points for evenly\n"
          "  spaced keys and s_0 = a_0, s_n-1 = a_n-1 at the ends, so they agree to rounding wherever\n"
          "  the three slerps inside the formula have non-negative dot products. numpy-quaternion's\n"
          "  slerp takes the short way per call (it negates q2 when |q1 - q2| > sqrt 2), deciding the\n"
          "  outer slerp's sign frame by frame; quatanim fixes the control points' signs once per key.\n"
          "  Where s_i . s_i+1 < 0 or the outer dot turns negative (possible with 120-degree steps) the\n"
          "  two can differ; those segments are counted, not required to agree.", file=out)
    print("", file=out)
    if startup_result and "help_median_s" in startup_result:
        print(f"Start-up: `{startup_result['help_command']}` {fmt_seconds(startup_result['help_median_s'])}, "
              f"`python -c \"import click\"` {fmt_seconds(startup_result['click_median_s'])} "
              f"(median of {len(startup_result['help_times_s'])} each, interleaved)", file=out)
    if gltf_result:
        print(f"GLB: {gltf_result.get('summary', gltf_result.get('note', ''))}", file=out)
        for line in gltf_case.describe_reduce(gltf_result.get("reduce")):
            print(line, file=out)
    if batch_result and batch_result.get("summary"):
        print(f"Many files: {batch_result['summary']}", file=out)
    targets += bench_batch.targets(batch_result) if not args.skip_cli and not args.skip_batch else []
    if e2e_result:
        print("\n".join(bench_e2e.describe(e2e_result)), file=out)
    if not args.skip_meshopt:
        print("\n".join(bench_meshopt.describe(bench_meshopt.measure(args.size, max(1, min(args.runs, 5))))), file=out)
    plot_result = None
    if not args.skip_plot:
        log("overview pictures ...")
        try:
            plot_result = bench_plot.measure(args.size)
            print("\n".join(bench_plot.describe(plot_result)), file=out)
        except ImportError as error:  # matplotlib is the optional plot extra
            plot_result = dict(note=f"skipped: {error}")
            print(f"Overview pictures: {plot_result['note']}", file=out)
    if reduce_result:
        print(f"Reduce vs glTF-Transform: {reduce_result.get('summary', reduce_result.get('note', ''))}", file=out)
    if compress_result:
        print("\n".join(bench_compress.describe(compress_result)), file=out)
    if skin_result:
        print("\n".join(bench_skin.describe(skin_result)), file=out)
    print("", file=out)
    print("Targets:", file=out)
    print_targets(targets, out)
    profiled = [row for row in rows if row.profile]
    if profiled:
        print("", file=out)
        print(f"Profiles ({PROFILE_CALLS} traced calls of each quatanim row, per call: the slowest lines of"
              " quatanim's code, time including the NumPy calls on the line; tracing inflates the total a"
              " little):", file=out)
        for row in profiled:
            print(f"  {row.workload} {row.method} (median {fmt_seconds(row.median)}, traced "
                  f"{fmt_seconds(row.profile['total'])}); by function:", file=out)
            print("    " + ", ".join(f"{entry['where']} {entry['share'] * 100:.0f}%"
                                     for entry in row.profile["functions"][:6]), file=out)
            print("    slowest lines:", file=out)
            for entry in row.profile["lines"]:
                print(f"    {entry['share'] * 100:5.1f}% {entry['seconds'] * 1e3:8.2f} ms {entry['hits']:5d}x "
                      f"{entry['where']:26s} {entry['source']}", file=out)
    if scale_result:
        print("", file=out)
        print(scale_result["text"], file=out)

    if args.json:
        document = dict(environment=env_info, workloads={
            name: dict(description=w.description, tracks=w.tracks, keys=w.keys, frames=int(w.frames.size),
                       samples=w.samples, output_bytes=w.output_bytes, meta=w.meta)
            for name, w in workloads_by_name.items()},
            runs=args.runs, warmup=args.warmup, size=args.size,
            given={f"{method}/{name}": given for method, peers in PEERS.items() for name, given, _ in peers},
            rows=[row.as_dict() for row in rows], agreement=checks, startup=startup_result,
            gltf=gltf_result, batch=batch_result, e2e=e2e_result, reduce=reduce_result, compress=compress_result,
            skin=skin_result,
            plot=plot_result,
            targets=targets, scale=scale_result)
        Path(args.json).write_text(json.dumps(document, indent=2, default=_json_default) + "\n")
        log(f"wrote {args.json}")
    if failed_agreement:
        return 1
    if args.strict and any(t["status"] == "FAIL" for t in targets):
        return 1
    return 0


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


if __name__ == "__main__":
    sys.exit(main())
