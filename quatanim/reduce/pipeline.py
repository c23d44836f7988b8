"""From clips to jobs, batched runs of the search, and reduced clips with their report."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from .._log import get_logger
from ..errors import InputError
from ..track import Clip, Track
from ..skeleton import chain_error as _chain_error, chains as _chains
from .error import _unique
from .report import ChannelReport, ReduceReport
from .search import _Refiner
from .settings import (_CODES, _LINEAR, _OUTPUT_INTERPOLATION, _SQUAD, _STEP, DISCOVERY_ROUNDS,
                       FLOAT32_LOSSLESS, FLOAT32_MAX, LOSSLESS_TOLERANCE, MAX_TIME, PROGRESS_STEPS,
                       ToleranceWarning, _check_settings)
from .storage import _Storage, quantization_error
from .played import Reference

logger = get_logger(__name__)


@dataclass
class _Job:
    """One track to reduce, with its settings."""

    clip: int
    track: Track
    tolerance: float
    mode: str
    code: int
    lever: float | None = None
    knots: np.ndarray | None = None
    secondary: np.ndarray | None = None


def _code(track: Track, reference: str, method: str) -> int:
    if track.interpolation == "STEP":
        return _STEP
    if reference == "squad":
        return _SQUAD
    if reference == "slerp":
        return _LINEAR
    played = track.meta.get("reduced")
    if isinstance(played, dict) and played.get("method") == "squad":  # keys reduced for squad are played so
        return _SQUAD
    return _CODES[track.interpolation]


def _run(jobs: list[_Job], storage: _Storage, samples: int, segment_samples: int, loop: bool,
         required: dict[int, np.ndarray] | None = None, progress: "_Progress | None" = None) -> dict[int, tuple]:
    """Reduce every job, batched by (rotation or vector, output mode); returns per job index its results.

    A track whose dense check wants a key where no candidate is gets that point
    as a candidate and is refined again, up to :data:`DISCOVERY_ROUNDS` times
    (after that such keys are inserted directly). Then every key comes from a
    candidate, and reducing the result again replays the same decisions.
    """
    groups: dict[tuple, list[int]] = {}
    for i, job in enumerate(jobs):
        groups.setdefault((job.track.path == "rotation", job.mode), []).append(i)
    out = {}
    for (rotation, mode), members in groups.items():
        snap = any(jobs[i].knots is not None for i in members)
        knots = {i: jobs[i].knots if jobs[i].knots is not None else jobs[i].track.times for i in members}
        pending = list(members)
        # Vectors are handled divided by a power of two near their magnitude: exact, and values near the
        # float64 limits (a translation of 1e308) neither overflow in differences nor lose their small keys.
        scale = {i: 1.0 if rotation else _power_of_two(jobs[i].track) for i in members}
        scaled = {i: jobs[i].track if scale[i] == 1.0 else _scaled(jobs[i].track, scale[i]) for i in members}
        for round_ in range(DISCOVERY_ROUNDS + 1):
            tracks = [scaled[i] for i in pending]
            reference = Reference(tracks, [jobs[i].code for i in pending], rotation, loop)
            refiner = _Refiner(reference, mode, np.array([jobs[i].tolerance / scale[i] for i in pending]), storage,
                               samples, segment_samples, [knots[i] for i in pending], snap=snap,
                               discover=round_ < DISCOVERY_ROUNDS, secondary=[jobs[i].secondary for i in pending])
            wanted = None if required is None else [required.get(i) for i in pending]
            if progress is not None:
                refiner.on_settled = progress.add
            result = refiner.run(wanted)
            found: dict[int, list[float]] = {}
            for k, time in refiner.discovered:
                found.setdefault(pending[k], []).append(time)
            for k, i in enumerate(pending):
                if i in found:
                    knots[i] = _unique(np.concatenate((knots[i], found[i])))
                    continue
                c = scale[i]
                tin, tout = result.in_tangents[k], result.out_tangents[k]
                values = result.values[k] * c
                if c != 1.0 and mode != "cubic":  # keys at original keys: the given values, exactly
                    at = np.isin(result.times[k], jobs[i].track.times)
                    index = np.searchsorted(jobs[i].track.times, result.times[k][at])
                    values[at] = jobs[i].track.values[index]
                if tin is not None and c != 1.0:
                    with np.errstate(over="ignore"):
                        tin, tout = tin * c, tout * c
                    if not (np.all(np.isfinite(tin)) and np.all(np.isfinite(tout))):
                        raise InputError("CUBICSPLINE tangents of this channel overflow float64 (its values change by "
                                         "more than 1.8e308 per second); expected smaller values or another method",
                                         jobs[i].track.where or jobs[i].track.target)
                out[i] = (result.times[k], values, tin, tout,
                          float(result.max_error[k]) * c, float(result.mean_error[k]) * c, bool(result.constant[k]))
            pending = [i for i in pending if i in found]
            if not pending:
                break
            logger.debug("refining %d track(s) again with %d new candidate times", len(pending),
                         sum(len(v) for v in found.values()))
    return out


def _power_of_two(track: Track) -> float:
    """``2^k`` near the largest magnitude of a vector track's values and tangents (1 for small ones)."""
    largest = float(np.max(np.abs(track.values)))
    for tangents in (track.in_tangents, track.out_tangents):
        if tangents is not None and tangents.size:
            largest = max(largest, float(np.max(np.abs(tangents))))
    if not 0.0 < largest < np.inf:
        return 1.0
    exponent = int(np.frexp(largest)[1])
    return 1.0 if -64 <= exponent <= 64 else float(np.ldexp(1.0, exponent - 1))  # largest / scale in [1, 2)


def _scaled(track: Track, scale: float) -> Track:
    f = lambda a: None if a is None else a / scale
    return track.replace(values=f(track.values), in_tangents=f(track.in_tangents), out_tangents=f(track.out_tangents))


#: A rotation joint whose share of the bound is at most this many times the storage's error is stored as
#: float32 (the root of a long chain, at a small distance): the storage would leave its share no room.
STORAGE_SHARE_LIMIT = 2.0
#: A bound on the angle float32 storage moves a unit quaternion (each component within 2^-24 relative).
FLOAT32_ROTATION_ERROR = 4.0 * 2.0**-24


def float32_rotations(values: np.ndarray) -> dict:
    """The writer's ``meta["stored"]`` for rotations ``(n, 4)`` (w, x, y, z) kept as unit float32."""
    from ..io.gltf.spec import FLOAT, WXYZ_TO_XYZW

    unit = values / np.linalg.norm(values, axis=1, keepdims=True)
    return {"data": unit[:, WXYZ_TO_XYZW].astype(np.float32), "component": FLOAT, "normalized": False,
            "filter": "NONE"}


def _reduce(clips: list[Clip], tolerance, method, distance, position_tolerance, scale_tolerance, quantize,
            float32, reference, skeleton, shared_keys, samples, segment_samples, loop=False, knots=None,
            clip_names=None, keep_smaller=True, progress=None, storage_error=0.0, error_for=None, shell_for=None):
    """Shared body of :func:`reduce_clip`, :func:`reduce_asset` and :func:`bake_cubic`."""
    import time as _time

    began = _time.perf_counter()
    tolerance = _check_settings(tolerance, method, distance, position_tolerance, scale_tolerance, quantize,
                                reference, samples, segment_samples, float32)
    storage = _Storage(float32=bool(float32), quantize=quantize)
    jobs: list[_Job] = []
    passthrough: list[tuple[int, int]] = []
    placement: list[list] = []
    chain_data = []
    exact: set[tuple[int, str]] = set()  # (clip, joint) stored as float32: its share cannot hold the storage's error
    for c, clip in enumerate(clips):
        chains = counts = budget = None
        if distance is not None:
            chains, counts, budget = _chains(clip, tolerance, float(distance), skeleton, error_for, shell_for)
        chain_data.append((chains, counts, budget))
        slots = []
        for k, track in enumerate(clip.tracks):
            if track.path in ("weights", "pointer") or track.times.size < 2:  # pointer: KHR_animation_pointer, kept
                slots.append(("keep", len(passthrough)))
                passthrough.append((c, k))
                continue
            if float32 and np.max(np.abs(track.values)) > FLOAT32_MAX:
                raise InputError(f"values overflow float32; expected magnitudes below {FLOAT32_MAX:.3g} for glTF "
                                 f"(got {float(np.max(np.abs(track.values))):.3g})", track.where or track.target)
            if np.max(np.abs(track.times)) > MAX_TIME:
                raise InputError(
                    f"key times reach {float(track.times[np.argmax(np.abs(track.times))])!r} s; expected times within "
                    f"±{MAX_TIME:g} s (the reduction compares times to a precision of about 1e-6 s)",
                    track.where or track.target)
            if track.path == "rotation":
                tol, lever = tolerance, None
                if chains is not None:
                    tol, lever, _ = chains[track.target]
                if storage_error:  # the storage moves every key by up to this, in every joint's share
                    if tol <= STORAGE_SHARE_LIMIT * storage_error:
                        exact.add((c, track.target))  # a joint whose share cannot hold it: float32 storage
                        tol -= FLOAT32_ROTATION_ERROR
                    else:
                        tol -= storage_error
                if tol <= quantization_error(quantize):
                    raise InputError(
                        f"{track.where or track.target}: the share of the chain budget for joint {track.target!r} "
                        f"is {math.degrees(tol):.3g}°, below what {quantize} storage can hold "
                        f"({math.degrees(quantization_error(quantize)):.3g}°); expected a larger tolerance or "
                        "distance, or int16")
            else:
                given = position_tolerance if track.path == "translation" else scale_tolerance
                lossless = FLOAT32_LOSSLESS if float32 else LOSSLESS_TOLERANCE
                tol = float(given) if given is not None else lossless * (1.0 + float(np.max(np.abs(track.values))))
                lever = None
            mode = "step" if track.interpolation == "STEP" else method
            slots.append(("job", len(jobs)))
            jobs.append(_Job(c, track, tol, mode, _code(track, reference, method), lever,
                             *((None, None) if knots is None else knots(clip, track))))
        placement.append(slots)

    meter = None
    if progress is not None:  # two stages check each second of every track once
        meter = _Progress(progress, 2.0 * sum(float(j.track.times[-1] - j.track.times[0]) for j in jobs))
    held = sorted({f"{j.track.target}/{j.track.path}" for j in jobs if j.mode == "step"})
    if shared_keys and held:
        warnings.warn(f"STEP channels ({', '.join(held[:5])}{' ...' if len(held) > 5 else ''}) are reduced as held "
                      "values: their keys stay within the bound when played with step (e.g. 'quatanim resample "
                      "--method step'), not with slerp", ToleranceWarning, stacklevel=3)
    results = _run(jobs, storage, samples, segment_samples, loop, progress=meter)
    if meter is not None:
        meter.finish()
    originals = set()
    if keep_smaller and quantize is None:
        # Never make a channel bigger: where the output would store as much as the input or more (a
        # sparse CUBICSPLINE played as slerp, a LINEAR channel without redundant keys as CUBICSPLINE), or
        # misses the bound, keep the input channel as it is (exact).
        for i, job in enumerate(jobs):
            track = job.track
            same = job.code == _CODES.get(track.interpolation) and (not shared_keys or track.interpolation == "LINEAR")
            unmet = results[i][4] > job.tolerance * (1.0 + 1e-9)  # a bound not reached: the input is exact
            if same and (unmet or _stored_size(results[i][0].size, _OUTPUT_INTERPOLATION[job.mode],
                                               track.values.shape[1]) >=
                         _stored_size(track.times.size, track.interpolation, track.values.shape[1])):
                results[i] = (track.times, track.values, track.in_tangents, track.out_tangents, 0.0, 0.0, False)
                originals.add(i)
    if shared_keys:
        results = _share_keys(jobs, results, storage, samples, segment_samples, loop)

    out_clips, channels = [], []
    for c, clip in enumerate(clips):
        name = clip_names[c] if clip_names else clip.name
        chains, counts, budget = chain_data[c]
        built: list[Track] = []
        job_ids = [slot[1] for slot in placement[c] if slot[0] == "job"]
        collapse = set() if shared_keys else _collapsible(jobs, results, job_ids)
        errors: dict[str, float] = {}
        for (kind, index), track in zip(placement[c], clip.tracks):
            if kind == "keep":
                if track.interpolation == "CUBICSPLINE" and track.times.size < 2:
                    # glTF needs two keys for CUBICSPLINE: a single key plays the same as LINEAR
                    track = track.replace(interpolation="LINEAR", in_tangents=None, out_tangents=None)
                built.append(track)
                channels.append(ChannelReport(name, track.target, track.path, track.interpolation,
                                              track.times.size, track.times.size, 0.0, 0.0, 0.0, reduced=False,
                                              source_interpolation=track.interpolation))
                continue
            job = jobs[index]
            times, values, tin, tout, max_error, mean_error, constant = results[index]
            if index in originals and np.array_equal(times, track.times):
                built.append(track)
                channels.append(ChannelReport(name, track.target, track.path, track.interpolation, track.times.size,
                                              track.times.size, 0.0, 0.0, job.tolerance, reduced=False,
                                              lever=job.lever, source_interpolation=track.interpolation))
                continue
            if index in collapse:
                times, values = times[:1], values[:1]
                tin = tin[:1] if tin is not None else None
                tout = tout[:1] if tout is not None else None
            interpolation = _OUTPUT_INTERPOLATION[job.mode]
            if interpolation == "CUBICSPLINE" and (constant or times.size < 2):
                # A constant channel holds its value: LINEAR with one or two keys plays it exactly, is
                # smaller, and glTF allows no CUBICSPLINE sampler with fewer than two keys.
                interpolation, tin, tout = "LINEAR", None, None
            meta = dict(track.meta)
            meta["reduced"] = {"method": job.mode, "tolerance": job.tolerance, "max_error": max_error}
            if track.path == "rotation" and (c, track.target) in exact and interpolation != "CUBICSPLINE":
                meta["stored"] = float32_rotations(values)
            built.append(track.replace(times=times, values=values, interpolation=interpolation,
                                       in_tangents=tin, out_tangents=tout, meta=meta))
            channels.append(ChannelReport(name, track.target, track.path, interpolation, track.times.size,
                                          times.size, max_error, mean_error, job.tolerance, lever=job.lever,
                                          source_interpolation=track.interpolation))
            if track.path == "rotation":
                errors[track.target] = max(errors.get(track.target, 0.0), max_error)
        out_clips.append(replace(clip, tracks=built, meta={**clip.meta, "reduced": True}))
    chain_error = displacement = None
    if distance is not None:
        chain_error = max((_chain_error(chains, {ch.target: ch.max_error + (FLOAT32_ROTATION_ERROR if (c, ch.target)
                                                                         in exact else storage_error)
                                                 for ch in channels
                                                 if ch.clip == (clip_names[c] if clip_names else clips[c].name)
                                                 and ch.path == "rotation"}, counts)
                           for c, (chains, counts, _) in enumerate(chain_data)), default=0.0)
        displacement = 2.0 * float(distance) * math.sin(tolerance / 2.0)
    settings = {"tolerance": tolerance, "method": method, "distance": distance,
                "position_tolerance": position_tolerance, "scale_tolerance": scale_tolerance,
                "quantize": quantize, "reference": reference, "samples": int(samples),
                "segment_samples": int(segment_samples)}
    if distance is not None and (error_for or shell_for):  # each node's bound: the tightest of its chains
        settings["error_for"], settings["shell_for"] = dict(error_for or {}), dict(shell_for or {})
        bounds: dict[str, float] = {}
        for chains, _, budgets in chain_data:
            for name, (_, _, links) in chains.items():
                bounds[name] = min([bounds.get(name, math.inf)] + [budgets[c] for c, _ in links])
        settings["node_bounds"] = bounds
    report = ReduceReport(channels, settings, chain_error, displacement, _time.perf_counter() - began)
    unmet = [c for c in channels if not c.within_tolerance]
    if unmet:
        listing = ", ".join(f"{c.target}/{c.path} ({c.max_error:.3g} > {c.tolerance:.3g})" for c in unmet[:5])
        paths = {c.path for c in unmet}
        hint = "a larger tolerance" if paths == {"rotation"} else (
            "a larger tolerance (translation and scale: --position-tolerance / --scale-tolerance; "
            "without them they are reduced losslessly, which interpolation cannot reach here)")
        warnings.warn(f"{len(unmet)} channel(s) could not be brought within the tolerance: {listing}"
                      + (" ..." if len(unmet) > 5 else "") + f"; the report gives the errors reached. Expected {hint}",
                      ToleranceWarning, stacklevel=3)
    return out_clips, report


class _Progress:
    """Seconds of curve checked so far, reported as ``progress(done, total)`` in :data:`PROGRESS_STEPS` steps."""

    def __init__(self, callback: Callable[[int, int], None], seconds: float):
        self.callback = callback
        self.seconds = max(seconds, 1e-300)
        self.done = 0.0
        self.reported = -1

    def add(self, seconds: float) -> None:
        self.done += seconds
        step = min(int(PROGRESS_STEPS * self.done / self.seconds), PROGRESS_STEPS - 1)
        if step > self.reported:
            self.reported = step
            self.callback(step, PROGRESS_STEPS)

    def finish(self) -> None:
        self.callback(PROGRESS_STEPS, PROGRESS_STEPS)


def _stored_size(keys: int, interpolation: str, width: int) -> int:
    """Numbers a glTF sampler stores: a time and a value per key, plus two tangents for CUBICSPLINE."""
    return keys * (1 + width * (3 if interpolation == "CUBICSPLINE" else 1))


def _collapsible(jobs, results, job_ids) -> set[int]:
    """Constant channels that can drop to one key without changing their clip's time range."""
    constant = [i for i in job_ids if results[i][6]]
    others = [i for i in job_ids if not results[i][6]]
    if not constant or not others:
        return set()
    start = min(results[i][0][0] for i in others)
    end = max(results[i][0][-1] for i in others)
    return {i for i in constant if results[i][0][0] >= start and results[i][0][-1] <= end}


def _share_keys(jobs, results, storage, samples, segment_samples, loop, rounds: int = 8):
    """Give all channels of a node the same key times (a CSV row holds them all), keeping the bound."""
    for _ in range(rounds):
        union: dict[tuple, np.ndarray] = {}
        for i, job in enumerate(jobs):
            key = (job.clip, job.track.target)
            times = results[i][0]
            union[key] = times if key not in union else _unique(np.concatenate((union[key], times)))
        required = {}
        for i, job in enumerate(jobs):
            wanted = union[(job.clip, job.track.target)]
            if not np.array_equal(results[i][0], wanted):
                required[i] = wanted
        if not required:
            return results
        subset = sorted(required)
        again = _run([jobs[i] for i in subset], storage, samples, segment_samples, loop,
                     {k: required[i] for k, i in enumerate(subset)})
        for k, i in enumerate(subset):
            results[i] = again[k]
    raise InputError("could not give the channels of each node the same key times; expected this to converge")

