"""Deterministic benchmark workloads, the peers' calls and the agreement checks.

Shared by ``tests/bench/bench.py`` (``make bench``) and ``tests/test_bench_smoke.py``.
Nothing here imports quatanim at module level, and nothing here uses quatanim to
build a reference: key generation, the frame grid, the angle metric and the
squad control points used to classify segments are written out independently.

Quaternions are ``(w, x, y, z)`` float64 like quatanim's; scipy's scalar-last
order appears only inside the scipy peers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Largest random-walk step between consecutive keys (radians of rotation).
MAX_STEP = np.deg2rad(120.0)

#: Fraction of keys stored with the opposite sign (q and -q are one rotation).
FLIP_FRACTION = 0.25

#: Key intervals are drawn uniformly in [1 - SPREAD, 1 + SPREAD] times the mean.
INTERVAL_SPREAD = 0.75

#: A frame more than this off the grid's last step is appended (as quatanim does).
GRID_TOLERANCE = 1e-9


@dataclass
class Workload:
    """One benchmark case: many tracks, each with its own key times, sampled on one grid.

    ``key_times[i]`` has shape ``(n_i,)``, ``key_quats[i]`` shape ``(n_i, 4)``
    (w, x, y, z, some keys sign-flipped) and ``frames`` shape ``(m,)``.
    """

    name: str
    description: str
    key_times: list
    key_quats: list
    frames: np.ndarray
    fps: float
    meta: dict = field(default_factory=dict)

    @property
    def tracks(self) -> int:
        return len(self.key_times)

    @property
    def keys(self) -> int:
        return int(sum(len(t) for t in self.key_times))

    @property
    def samples(self) -> int:
        """Output quaternions: frames x tracks."""
        return int(self.frames.size * self.tracks)

    @property
    def output_bytes(self) -> int:
        """Size of the float64 output ``(m, tracks, 4)``."""
        return self.samples * 4 * 8

    def evenly_spaced(self) -> "Workload":
        """The same key values at evenly spaced times over each track's own range."""
        times = [np.linspace(t[0], t[-1], t.size) for t in self.key_times]
        return Workload(self.name + "-even", self.description + " (keys evenly spaced)",
                        times, self.key_quats, self.frames, self.fps, dict(self.meta))


# ---------------------------------------------------------------------------
# Independent quaternion helpers (not quatanim's)


def hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p q`` of ``(..., 4)`` arrays, scalar first."""
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack([
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ], axis=-1)


def rotation_angle(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Angle of the rotation taking ``p`` to ``q`` (radians), q ≡ -q aware.

    ``4 atan2(|p - s q|, |p + s q|)`` with ``s = sign(p · q)``: accurate to an ulp
    for tiny angles, where ``2 arccos|p · q|`` would lose half the digits.
    """
    p = p / np.linalg.norm(p, axis=-1, keepdims=True)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    sign = np.where(np.sum(p * q, axis=-1) < 0.0, -1.0, 1.0)[..., None]
    q = sign * q
    return 4.0 * np.arctan2(np.linalg.norm(p - q, axis=-1), np.linalg.norm(p + q, axis=-1))


def grid(start: float, end: float, fps: float) -> np.ndarray:
    """Frame times ``start + k / fps`` (each computed directly), ``end`` appended when off grid."""
    count = int(np.floor((end - start) * fps + GRID_TOLERANCE))
    times = start + np.arange(count + 1) / fps
    if end - times[-1] > GRID_TOLERANCE:
        times = np.append(times, end)
    return times


def random_walk(rng: np.random.Generator, tracks: int, keys: int,
                max_step: float = MAX_STEP, flip_fraction: float = FLIP_FRACTION) -> np.ndarray:
    """``(tracks, keys, 4)`` unit quaternions: a random walk with steps up to ``max_step``.

    Each step rotates by an angle uniform in ``[0, max_step]`` about a uniformly
    random axis (applied on the body side); then ``flip_fraction`` of the keys
    are negated, so the stored signs jump as real exported files do.
    """
    start = rng.normal(size=(tracks, 4))
    start /= np.linalg.norm(start, axis=-1, keepdims=True)
    axes = rng.normal(size=(tracks, keys - 1, 3))
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    half = rng.uniform(0.0, max_step, size=(tracks, keys - 1, 1)) / 2.0
    steps = np.concatenate([np.cos(half), np.sin(half) * axes], axis=-1)
    quats = np.empty((tracks, keys, 4))
    quats[:, 0] = start
    for k in range(1, keys):  # builder only, not timed
        quats[:, k] = hamilton(quats[:, k - 1], steps[:, k - 1])
    quats /= np.linalg.norm(quats, axis=-1, keepdims=True)
    flips = rng.random((tracks, keys)) < flip_fraction
    quats[flips] *= -1.0
    return quats


def irregular_times(rng: np.random.Generator, tracks: int, keys: int, duration: float) -> np.ndarray:
    """``(tracks, keys)`` strictly increasing times from exactly 0 to exactly ``duration``."""
    gaps = rng.uniform(1.0 - INTERVAL_SPREAD, 1.0 + INTERVAL_SPREAD, size=(tracks, keys - 1))
    times = np.concatenate([np.zeros((tracks, 1)), np.cumsum(gaps, axis=1)], axis=1)
    times *= duration / times[:, -1:]
    times[:, -1] = duration
    return times


def make_workload(name: str, description: str, tracks: int, keys: int, duration: float,
                  fps: float, seed: int) -> Workload:
    rng = np.random.default_rng(seed)
    quats = random_walk(rng, tracks, keys)
    times = irregular_times(rng, tracks, keys, duration)
    return Workload(name, description, [times[i] for i in range(tracks)],
                    [quats[i] for i in range(tracks)], grid(0.0, duration, fps), fps,
                    dict(tracks=tracks, keys_per_track=keys, duration=duration, fps=fps, seed=seed))


#: Workload sizes: (tracks, keys per track, duration s, fps, seed).
SIZES = {
    "full": {
        "W1": (1, 10_000, 1000.0, 1000.0, 1),
        "W2": (100, 1_000, 40.0, 60.0, 2),
        "W3": (10_000, 4, 2.0, 30.0, 3),
    },
    "tiny": {
        "W1": (1, 200, 20.0, 100.0, 1),
        "W2": (5, 50, 4.0, 60.0, 2),
        "W3": (50, 4, 2.0, 30.0, 3),
    },
}

DESCRIPTIONS = {
    "W1": "one long track",
    "W2": "rig",
    "W3": "many tiny tracks",
}


def build(name: str, size: str = "full") -> Workload:
    tracks, keys, duration, fps, seed = SIZES[size][name]
    description = (f"{DESCRIPTIONS[name]}: {tracks:,} track(s) x {keys:,} keys at irregular times "
                   f"over {duration:g} s, {fps:g} fps")
    workload = make_workload(name, description, tracks, keys, duration, fps, seed)
    workload.description += f" = {workload.frames.size:,} frames"
    return workload


# ---------------------------------------------------------------------------
# Peers. Each returns its results in its own native form (not timed: converting
# them to quatanim's (m, tracks, 4) layout), so every peer gets the benefit of
# the doubt.


def memory_floor(workload: Workload):
    """Write an array of the output's size once: ``np.empty((m, tracks, 4))`` then ``fill``."""
    out = np.empty((workload.frames.size, workload.tracks, 4))
    out.fill(1.0)
    return out


def scipy_slerp(workload: Workload):
    """scipy ``Slerp`` per track: ``Slerp(t, Rotation.from_quat(xyzw))(frames).as_quat()``."""
    from scipy.spatial.transform import Rotation, Slerp

    frames = workload.frames
    return [Slerp(times, Rotation.from_quat(quats[:, [1, 2, 3, 0]]))(frames).as_quat()
            for times, quats in zip(workload.key_times, workload.key_quats)]


#: RotationSpline (informational, no target) takes ~3 ms per tiny track: on workloads with more
#: tracks than this it is timed on the first SPLINE_SUBSET tracks and the time scaled up.
SPLINE_SUBSET = 1_000


def scipy_rotation_spline(workload: Workload):
    """scipy ``RotationSpline`` per track (a C2 spline in rotation vectors; timing only).

    Only the first :data:`SPLINE_SUBSET` tracks; ``scipy_rotation_spline.scale(workload)``
    is the factor that turns its time into the whole workload's (tracks are alike in size).
    """
    from scipy.spatial.transform import Rotation, RotationSpline

    frames = workload.frames
    return [RotationSpline(times, Rotation.from_quat(quats[:, [1, 2, 3, 0]]))(frames).as_quat()
            for times, quats in zip(workload.key_times[:SPLINE_SUBSET], workload.key_quats[:SPLINE_SUBSET])]


scipy_rotation_spline.scale = lambda workload: max(1.0, workload.tracks / SPLINE_SUBSET)


def nq_slerp(workload: Workload):
    """numpy-quaternion slerp per track.

    ``quaternion.unflip_rotors`` (its slerp does not take the short way by
    itself), ``searchsorted`` for each frame's segment, then
    ``quaternion.slerp(R[i], R[i+1], t[i], t[i+1], frames)`` — its public
    wrapper around the C ufunc ``np.slerp_vectorized``.
    """
    import quaternion

    frames = workload.frames
    results = []
    for times, quats in zip(workload.key_times, workload.key_quats):
        rotors = quaternion.unflip_rotors(quaternion.as_quat_array(quats), axis=0)
        index = np.clip(np.searchsorted(times, frames, side="right") - 1, 0, times.size - 2)
        results.append(quaternion.slerp(rotors[index], rotors[index + 1],
                                        times[index], times[index + 1], frames))
    return results


def nq_squad(workload: Workload):
    """numpy-quaternion ``quaternion.squad(R_in, t_in, t_out, unflip_input_rotors=True)`` per track."""
    import quaternion

    frames = workload.frames
    return [quaternion.squad(quaternion.as_quat_array(quats), times, frames, unflip_input_rotors=True)
            for times, quats in zip(workload.key_times, workload.key_quats)]


def quatanim_sample(workload: Workload, method: str, threads: int | None = None):
    """``quatanim.sample_tracks(key_times, key_quats, frames, method=method)`` -> ``(m, tracks, 4)``.

    ``threads`` sets ``QUATANIM_THREADS`` for the call (quatanim reads it at each call;
    ``None`` leaves quatanim's default, which uses up to 2 threads on large batches).
    """
    import os

    import quatanim

    if threads is None:
        return quatanim.sample_tracks(workload.key_times, workload.key_quats, workload.frames, method=method)
    saved = os.environ.get("QUATANIM_THREADS")
    os.environ["QUATANIM_THREADS"] = str(threads)
    try:
        return quatanim.sample_tracks(workload.key_times, workload.key_quats, workload.frames, method=method)
    finally:
        if saved is None:
            del os.environ["QUATANIM_THREADS"]
        else:
            os.environ["QUATANIM_THREADS"] = saved


def to_wxyz(peer: str, results) -> np.ndarray:
    """A peer's native results as one ``(m, tracks, 4)`` w-first array (for comparisons only)."""
    if peer == "floor":
        return results
    if isinstance(results, np.ndarray):
        return results
    if peer.startswith("scipy"):
        return np.stack([r[:, [3, 0, 1, 2]] for r in results], axis=1)
    import quaternion

    return np.stack([quaternion.as_float_array(r) for r in results], axis=1)


# ---------------------------------------------------------------------------
# Agreement


def max_angle(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(rotation_angle(a, b))) if a.size else 0.0


def classic_control_points(quats: np.ndarray) -> np.ndarray:
    """Shoemake's inner control points for evenly spaced keys, ends ``s_0 = a_0``, ``s_{n-1} = a_{n-1}``.

    ``s_i = a_i exp(-(log(a_i^-1 a_{i+1}) + log(a_i^-1 a_{i-1})) / 4)`` on
    hemisphere-consistent keys; used only to classify segments below.
    Returns ``(keys, points)``: the unflipped keys and their control points, both ``(n, 4)``.
    """
    keys = quats.copy()
    for k in range(1, len(keys)):
        if np.dot(keys[k - 1], keys[k]) < 0.0:
            keys[k] *= -1.0
    conj = keys * np.array([1.0, -1.0, -1.0, -1.0])

    def log(q):
        vector = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
        half = np.arctan2(vector, q[..., :1])
        scale = np.where(vector > 1e-300, half / np.maximum(vector, 1e-300), 1.0)
        return q[..., 1:] * scale

    def exp(v):
        half = np.linalg.norm(v, axis=-1, keepdims=True)
        scale = np.where(half > 1e-300, np.sin(half) / np.maximum(half, 1e-300), 1.0)
        return np.concatenate([np.cos(half), v * scale], axis=-1)

    points = keys.copy()
    if len(keys) > 2:
        inner = conj[1:-1]
        tangent = log(hamilton(inner, keys[2:])) + log(hamilton(inner, keys[:-2]))
        points[1:-1] = hamilton(keys[1:-1], exp(-tangent / 4.0))
    return keys, points


def squad_segment_report(workload: Workload, ours: np.ndarray, theirs: np.ndarray) -> dict:
    """Compare two squad evaluations segment by segment on an evenly spaced workload.

    A segment is *unambiguous* when every slerp inside Shoemake's formula
    ``slerp(2t(1-t), slerp(t, a_i, a_{i+1}), slerp(t, s_i, s_{i+1}))`` has a
    non-negative dot product at every frame: there the literal ``(q p^-1)^t p``
    and the short way coincide, so two correct implementations must agree to
    rounding. numpy-quaternion's slerp takes the short way *per call* (it negates
    ``q`` when ``|p - q| > sqrt 2``), so where ``s_i . s_{i+1} < 0`` or the outer
    dot is negative it picks the sign frame by frame (the outer choice can even
    switch inside a segment, a jump in its curve), while an implementation that
    fixes the control points' signs once per key may differ there. Those
    segments are counted and reported separately.
    """
    frames = workload.frames
    report = dict(segments=0, ambiguous_segments=0, max_angle_all=0.0, max_angle_unambiguous=0.0,
                  max_angle_first_last=0.0, max_angle_interior_unambiguous=0.0)
    for track, (times, quats) in enumerate(zip(workload.key_times, workload.key_quats)):
        keys, points = classic_control_points(quats)
        n = len(times)
        index = np.clip(np.searchsorted(times, frames, side="right") - 1, 0, n - 2)
        tau = (frames - times[index]) / (times[index + 1] - times[index])
        angle = rotation_angle(ours[:, track], theirs[:, track])
        inner_dot = np.sum(points[:-1] * points[1:], axis=-1)
        outer = slerp_path(keys[index], keys[index + 1], tau)
        inner = slerp_path(points[index], points[index + 1], tau, shortest=True)
        outer_dot = np.sum(outer * inner, axis=-1)
        bad_frame = (inner_dot < 0.0)[index] | (outer_dot < 0.0)
        bad_by_segment = np.zeros(n - 1, dtype=bool)
        bad_by_segment[index[bad_frame]] = True
        report["segments"] += n - 1
        report["ambiguous_segments"] += int(bad_by_segment.sum())
        good = ~bad_by_segment[index]
        ends = (index == 0) | (index == n - 2)
        report["max_angle_all"] = max(report["max_angle_all"], float(angle.max()))
        for key, mask in (("max_angle_unambiguous", good), ("max_angle_first_last", good & ends),
                          ("max_angle_interior_unambiguous", good & ~ends)):
            if mask.any():
                report[key] = max(report[key], float(angle[mask].max()))
    return report


def slerp_path(p: np.ndarray, q: np.ndarray, t: np.ndarray, shortest: bool = False) -> np.ndarray:
    """Slerp of ``(..., 4)`` arrays on the 4D great circle; literal ``(q p^-1)^t p`` unless ``shortest``.

    With ``shortest=True``, ``q`` is negated where ``p . q < 0`` (numpy-quaternion's choice).
    """
    dot = np.sum(p * q, axis=-1)
    if shortest:
        q = np.where((dot < 0.0)[..., None], -q, q)
        dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    small = np.sin(theta) < 1e-12
    s = np.where(small, 1.0, np.sin(theta))
    w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / s)
    w1 = np.where(small, t, np.sin(t * theta) / s)
    return w0[..., None] * p + w1[..., None] * q


def shoemake_squad(workload: Workload) -> np.ndarray:
    """Straightforward squad with classic control points, every slerp the short way: ``(m, tracks, 4)``.

    The reference that numpy-quaternion's ``squad`` is checked against on evenly spaced keys.
    """
    frames = workload.frames
    out = np.empty((frames.size, workload.tracks, 4))
    for track, (times, quats) in enumerate(zip(workload.key_times, workload.key_quats)):
        keys, points = classic_control_points(quats)
        index = np.clip(np.searchsorted(times, frames, side="right") - 1, 0, times.size - 2)
        tau = (frames - times[index]) / (times[index + 1] - times[index])
        outer = slerp_path(keys[index], keys[index + 1], tau, shortest=True)
        inner = slerp_path(points[index], points[index + 1], tau, shortest=True)
        out[:, track] = slerp_path(outer, inner, 2 * tau * (1 - tau), shortest=True)
    return out
