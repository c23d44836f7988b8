"""'How cost grows': time and memory per output sample and per key, for the manual (docs/performance.md).

Model: ``cost = fixed + per_sample * (frames x tracks) + per_key * (total keys)``.
``per_sample`` comes from one rig at two frame rates (keys fixed), ``per_key``
from two key counts at one frame rate (frames fixed; both at most one key per frame); the fixed part is what
is left of the base case. The fitted model is then checked against a measured
rig ten times larger (10x the tracks: 10x the samples and 10x the keys).
Memory is tracemalloc's peak, fitted the same way.
"""

from __future__ import annotations

import statistics

import bench_workloads as wl

#: size -> (tracks, keys per track, duration s, fps) for base, more frames, more keys, 10x rig.
#: The key-count case has fewer keys than the base (keys stay sparser than frames, as exported
#: animation is: at most one key per frame).
CASES = {
    "full": dict(base=(100, 1_000, 40.0, 60.0), frames=(100, 1_000, 40.0, 600.0),
                 keys=(100, 250, 40.0, 60.0), rig10=(1_000, 1_000, 40.0, 60.0)),
    "tiny": dict(base=(4, 40, 4.0, 30.0), frames=(4, 40, 4.0, 300.0),
                 keys=(4, 10, 4.0, 30.0), rig10=(40, 40, 4.0, 30.0)),
}

LABELS = dict(base="base rig (W2)", frames="10x the frames", keys="1/4 of the keys", rig10="10x the tracks")


def _fit(values: dict, cases: dict) -> dict:
    base, frames, keys = cases["base"], cases["frames"], cases["keys"]
    per_sample = (values["frames"] - values["base"]) / (frames.samples - base.samples)
    per_key = (values["keys"] - values["base"]) / (keys.keys - base.keys)
    fixed = values["base"] - per_sample * base.samples - per_key * base.keys
    rig = cases["rig10"]
    predicted = fixed + per_sample * rig.samples + per_key * rig.keys
    return dict(per_sample=per_sample, per_key=per_key, fixed=fixed, predicted_rig10=predicted,
                measured_rig10=values["rig10"])


def measure(size: str, runs: int, warmup: int, time_runs, peak_memory) -> dict:
    """Time and peak memory of every case; timed in interleaved rounds (round r runs every case and
    method once), so a change of load during the run hits all cases alike."""
    cases = {}
    for seed, (label, (tracks, keys, duration, fps)) in enumerate(CASES[size].items()):
        cases[label] = wl.make_workload(label, LABELS[label], tracks, keys, duration, fps, 500 + seed)
    data = dict(cases={label: dict(tracks=w.tracks, keys=w.keys, frames=int(w.frames.size), samples=w.samples)
                       for label, w in cases.items()}, methods={}, runs=runs)
    methods = ("slerp", "squad")
    samples = {(method, label): [] for method in methods for label in cases}
    peaks = {method: {} for method in methods}
    for method in methods:
        for label, workload in cases.items():
            time_runs(lambda: wl.quatanim_sample(workload, method), 0, warmup)
            peaks[method][label] = peak_memory(lambda: wl.quatanim_sample(workload, method))
    for _ in range(runs):
        for method in methods:
            for label, workload in cases.items():
                run_times, result = time_runs(lambda: wl.quatanim_sample(workload, method), 1, 0)
                del result
                samples[(method, label)] += run_times
    for method in methods:
        times = {label: statistics.median(samples[(method, label)]) for label in cases}
        data["methods"][method] = dict(times_s=times, peak_bytes=peaks[method], time=_fit(times, cases),
                                       memory=_fit(peaks[method], cases))
    data["text"] = render(data)
    return data


def render(data: dict) -> str:
    cases = data["cases"]
    lines = [f"How cost grows (quatanim.sample_tracks, this machine, median of {data['runs']} interleaved runs; "
             "paste into docs/performance.md):", ""]
    slerp, squad = data["methods"]["slerp"], data["methods"]["squad"]
    base, rig = cases["base"], cases["rig10"]

    def us(x):
        return f"{x * 1e6:.3g} µs"

    def ns(x):
        return f"{x * 1e9:.3g} ns"

    def off(fit):
        error = fit["predicted_rig10"] / fit["measured_rig10"] - 1.0
        return f"{abs(error) * 100:.0f}% {'high' if error > 0 else 'low'}"

    def fixed_time(fit):
        return f"{fit['fixed'] * 1e3:.2f} ms" if fit["fixed"] > 0 else f"≈ 0 (fit {fit['fixed'] * 1e3:.1f} ms)"

    def fixed_memory(fit):
        return f"{fit['fixed'] / 2**20:.2f} MiB" if fit["fixed"] > 0 else f"≈ 0 (fit {fit['fixed'] / 2**20:.2f} MiB)"

    lines.append(
        f"Resampling cost is linear in two things: the output samples (frames × tracks) and the keys. "
        f"Measured on one rig ({base['tracks']:,} tracks × {base['keys'] // base['tracks']:,} keys) at two frame "
        f"rates and at two key counts, slerp costs about {ns(slerp['time']['per_sample'])} and "
        f"{slerp['memory']['per_sample']:.0f} bytes of peak memory per output sample "
        f"(the float64 output itself is 32 bytes), plus {us(slerp['time']['per_key'])} and "
        f"{slerp['memory']['per_key']:.0f} bytes per key for building the curve; squad costs "
        f"{ns(squad['time']['per_sample'])} and {squad['memory']['per_sample']:.0f} bytes per sample, "
        f"{us(squad['time']['per_key'])} and {squad['memory']['per_key']:.0f} bytes per key. "
        f"To predict a rig, add up samples × per-sample + keys × per-key: for "
        f"{rig['tracks']:,} tracks × {rig['keys'] // rig['tracks']:,} keys at the same rate "
        f"({rig['samples']:,} samples) this predicts {slerp['time']['predicted_rig10'] * 1e3:.0f} ms for slerp "
        f"(measured {slerp['time']['measured_rig10'] * 1e3:.0f} ms: {off(slerp['time'])}) and "
        f"{squad['time']['predicted_rig10'] * 1e3:.0f} ms for squad "
        f"(measured {squad['time']['measured_rig10'] * 1e3:.0f} ms: {off(squad['time'])}), with a peak of "
        f"{slerp['memory']['predicted_rig10'] / 2**20:.0f} MiB predicted "
        f"({slerp['memory']['measured_rig10'] / 2**20:.0f} MiB measured) for slerp. Memory is dominated by "
        f"the output (32 bytes per sample) and the per-key tables; peak memory is tracemalloc's.")
    lines.append("")
    lines.append("| case | tracks | keys | frames | samples | slerp time | slerp peak | squad time | squad peak |")
    lines.append("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for label, case in cases.items():
        lines.append(
            f"| {LABELS[label]} | {case['tracks']:,} | {case['keys']:,} | {case['frames']:,} | {case['samples']:,} "
            f"| {slerp['times_s'][label] * 1e3:.1f} ms | {slerp['peak_bytes'][label] / 2**20:.1f} MiB "
            f"| {squad['times_s'][label] * 1e3:.1f} ms | {squad['peak_bytes'][label] / 2**20:.1f} MiB |")
    lines.append("")
    lines.append("| per | slerp time | slerp memory | squad time | squad memory |")
    lines.append("| --- | ---: | ---: | ---: | ---: |")
    lines.append(f"| output sample (frame × track) | {ns(slerp['time']['per_sample'])} | "
                 f"{slerp['memory']['per_sample']:.0f} B | {ns(squad['time']['per_sample'])} | "
                 f"{squad['memory']['per_sample']:.0f} B |")
    lines.append(f"| key | {us(slerp['time']['per_key'])} | {slerp['memory']['per_key']:.0f} B | "
                 f"{us(squad['time']['per_key'])} | {squad['memory']['per_key']:.0f} B |")
    lines.append(f"| fixed (per call) | {fixed_time(slerp['time'])} | {fixed_memory(slerp['memory'])} | "
                 f"{fixed_time(squad['time'])} | {fixed_memory(squad['memory'])} |")
    return "\n".join(lines)
