"""Tests of quatanim.reduce: the error bound holds when the output is played independently.

Every reduced curve is evaluated here straight from the formulas a player uses
(``tests/reference_curves.py``: the glTF specification's slerp and Hermite, the
manual's squad rule, docs/math.md; independent of quatanim.curves) on a grid far denser than
the one the reduction checks, against the original curve evaluated the same
way, and the geodesic angle is measured with scipy.
"""

from __future__ import annotations

import json
import math
import os
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import reference_curves
from quatanim import reduce as R
from quatanim.curves import Squad
from quatanim.errors import InputError
from quatanim.track import Asset, Clip, Track

SAMPLES = os.path.join(os.path.dirname(__file__), os.pardir, "samples")
#: Points of the independent check grid per second (the reduction checks 8 per key interval + 8 per segment).
DENSE = 4000
#: Slack for float rounding in the independent evaluation (radians / units), far below every tolerance used.
SLACK = 1e-9


# --------------------------------------------------------------------------------------------------
# Independent players
# --------------------------------------------------------------------------------------------------


def _rot(q):
    return Rotation.from_quat(np.asarray(q)[:, [1, 2, 3, 0]])


def play(track: Track, t, squad=False):
    """A track as a viewer plays it (``squad`` for keys meant for squad playback): the glTF
    specification's formulas and the manual's squad rule (docs/math.md) (tests/reference_curves.py), so the
    bound is checked independently of quatanim.curves as well as of the reduction."""
    return reference_curves.play(track, np.asarray(t, dtype=np.float64), squad)


def angle(p, q):
    """Geodesic angle between rotations (scipy), q ≡ -q."""
    return (_rot(p).inv() * _rot(q)).magnitude()


def dense_times(*tracks):
    t0 = min(t.times[0] for t in tracks)
    t1 = max(t.times[-1] for t in tracks)
    grid = np.linspace(t0, t1, max(int(DENSE * (t1 - t0)), 2000))
    keys = np.concatenate([t.times for t in tracks])
    # also just beside every key, where corners are
    eps = 1e-7
    return np.unique(np.concatenate([grid, keys, np.clip(keys - eps, t0, t1), np.clip(keys + eps, t0, t1)]))


def true_error(original: Track, reduced: Track, squad_original=False, squad_reduced=False, decode=None):
    t = dense_times(original, reduced)
    ref = play(original, t, squad_original)
    if decode is not None:
        reduced = decode(reduced)
    out = play(reduced, t, squad_reduced)
    if original.path == "rotation":
        return float(angle(ref, out).max())
    return float(np.linalg.norm(ref - out, axis=1).max())


# --------------------------------------------------------------------------------------------------
# Curves to reduce
# --------------------------------------------------------------------------------------------------


def random_walk(rng, n, max_step, flip=0.2):
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    steps = Rotation.from_rotvec(axes * rng.uniform(0, max_step, n)[:, None])
    rotations = [Rotation.identity()]
    for k in range(1, n):
        rotations.append(rotations[-1] * steps[k])
    q = Rotation.concatenate(rotations).as_quat()[:, [3, 0, 1, 2]]
    q[rng.random(n) < flip] *= -1  # stored with flipped signs: the same rotations
    return q


def irregular_times(rng, n, duration):
    times = np.sort(rng.uniform(0, duration, n))
    times[0], times[-1] = 0.0, duration
    return np.unique(times)


def smooth_track(rng, duration=4.0, fps=30, target="joint"):
    """A dense bake (LINEAR frames) of a smooth squad curve through a few far-apart keys."""
    keys = random_walk(rng, 7, 1.2, flip=0)
    frames = np.linspace(0, duration, int(duration * fps) + 1)
    return Track(target, "rotation", frames, Squad(np.linspace(0, duration, 7), keys)(frames))


def walk_track(rng, n=200, max_step=0.2, target="joint"):
    times = irregular_times(rng, n, n / 20)
    return Track(target, "rotation", times, random_walk(rng, times.size, max_step))


def cubic_track(rng, n=12, target="joint"):
    """A glTF CUBICSPLINE rotation with moderate random tangents (a curve in R^4, normalised)."""
    times = irregular_times(rng, n, 3.0)
    values = random_walk(rng, times.size, 0.6, flip=0)
    tangents = rng.normal(scale=0.3, size=(2, times.size, 4))
    return Track(target, "rotation", times, values, "CUBICSPLINE", tangents[0], tangents[1])


TOL = math.radians(0.5)


# --------------------------------------------------------------------------------------------------
# The bound, independently
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("method", ["slerp", "cubic", "squad"])
def test_bound_on_random_walks_and_smooth_bakes(seed, method):
    rng = np.random.default_rng(seed)
    tracks = [walk_track(rng, target="a"), smooth_track(rng, target="b"), walk_track(rng, 80, 0.05, target="c")]
    reference = "squad" if method == "squad" else "auto"
    clip, report = R.reduce_clip(Clip("c", tracks), TOL, method, reference=reference)
    for original, reduced, channel in zip(tracks, clip.tracks, report.channels):
        error = true_error(original, reduced, squad_original=method == "squad", squad_reduced=method == "squad")
        assert error <= TOL + SLACK, (method, original.target, math.degrees(error))
        assert channel.max_error <= TOL * (1 + 1e-9)
        # the report is honest: it is the worst error, found to within the independent grid's resolution
        assert abs(channel.max_error - error) < 0.05 * TOL
        if channel.reduced:
            assert reduced.interpolation == ("CUBICSPLINE" if method == "cubic" else "LINEAR")
        else:  # kept as it was: the output would not have been smaller
            assert reduced is original and method == "cubic"
    smooth_before = tracks[1].times.size
    assert clip.tracks[1].times.size < smooth_before / 3  # a smooth bake shrinks a lot


def test_cubic_needs_far_fewer_keys_than_slerp_on_smooth_curves():
    rng = np.random.default_rng(5)
    track = smooth_track(rng, duration=6.0, fps=60)
    slerp = R.reduce_track(track, math.radians(0.1), "slerp")
    cubic = R.reduce_track(track, math.radians(0.1), "cubic")
    assert cubic.times.size * 2 < slerp.times.size < track.times.size
    assert true_error(track, cubic) <= math.radians(0.1) + SLACK


@pytest.mark.parametrize("method", ["slerp", "cubic"])
def test_bound_on_a_cubicspline_original(method):
    rng = np.random.default_rng(11)
    track = cubic_track(rng)
    reduced = R.reduce_track(track, math.radians(0.2), method, never_larger=False)
    assert true_error(track, reduced) <= math.radians(0.2) + SLACK
    if method == "slerp":  # a smooth sparse curve needs keys between its keys
        assert reduced.times.size > track.times.size
        assert R.reduce_track(track, math.radians(0.2), method) is track  # unless kept as it was


def test_near_half_turn_steps():
    """Keys 170-179.9° apart: each segment must keep going the short way, as the original does."""
    rng = np.random.default_rng(3)
    n = 40
    times = irregular_times(rng, n, 4.0)
    axes = rng.normal(size=(times.size, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    steps = Rotation.from_rotvec(axes * np.radians(rng.uniform(170, 179.9, times.size))[:, None])
    rotations = [Rotation.identity()]
    for k in range(1, times.size):
        rotations.append(rotations[-1] * steps[k])
    quats = Rotation.concatenate(rotations).as_quat()[:, [3, 0, 1, 2]]
    track = Track("spin", "rotation", times, quats)
    for method in ("slerp", "cubic"):
        reduced = R.reduce_track(track, math.radians(0.5), method)
        assert true_error(track, reduced) <= math.radians(0.5) + SLACK, method


def test_spinning_about_one_axis_keeps_only_what_it_needs():
    """A steady spin (2 turns, keys 30° apart) is one slerp per half turn at most."""
    times = np.linspace(0, 2, 25)
    angles = times * 2 * np.pi
    quats = np.stack([np.cos(angles / 2), 0 * angles, 0 * angles, np.sin(angles / 2)], axis=1)
    track = Track("top", "rotation", times, quats)
    reduced = R.reduce_track(track, math.radians(0.01))
    assert true_error(track, reduced) <= math.radians(0.01) + SLACK
    assert reduced.times.size <= 9


def test_nearly_constant_stretches():
    """Holds with 0.01° noise between moves: the holds shrink to their ends, the moves stay within the bound."""
    rng = np.random.default_rng(8)
    frames = np.linspace(0, 6, 361)
    target = np.where(frames < 2, 0.0, np.where(frames < 3, (frames - 2) * 1.5, np.where(frames < 5, 1.5, 1.5 + (frames - 5))))
    noise = Rotation.from_rotvec(rng.normal(scale=np.radians(0.01) / np.sqrt(3), size=(frames.size, 3)))
    rotations = Rotation.from_rotvec(np.outer(target, [0.0, 1.0, 0.0])) * noise
    track = Track("arm", "rotation", frames, rotations.as_quat()[:, [3, 0, 1, 2]])
    reduced = R.reduce_track(track, math.radians(0.1))
    assert true_error(track, reduced) <= math.radians(0.1) + SLACK
    assert reduced.times.size < 30


def test_step_tracks_stay_step_and_hold_within_the_bound():
    rng = np.random.default_rng(4)
    times = np.arange(30) / 10
    quats = random_walk(rng, 30, 0.3)
    quats[10:20] = quats[10]  # a held stretch
    track = Track("switch", "rotation", times, quats, "STEP")
    reduced = R.reduce_track(track, math.radians(0.5), "cubic")
    assert reduced.interpolation == "STEP"
    assert true_error(track, reduced) <= math.radians(0.5) + SLACK
    assert reduced.times.size <= 21


# --------------------------------------------------------------------------------------------------
# Constant channels, idempotence
# --------------------------------------------------------------------------------------------------


def test_constant_channels_collapse():
    frames = np.linspace(0, 2, 121)
    still = np.tile([0.5, 0.5, 0.5, 0.5], (frames.size, 1))
    wobble = Rotation.from_rotvec(np.outer(1e-4 * np.sin(frames * 9), [1, 0, 0])).as_quat()[:, [3, 0, 1, 2]]
    moving = np.stack([np.cos(frames / 2), np.sin(frames / 2), 0 * frames, 0 * frames], axis=1)  # 115° in all
    clip = Clip("c", [Track("still", "rotation", frames, still), Track("wobble", "rotation", frames, wobble),
                      Track("move", "rotation", frames, moving),
                      Track("still", "translation", frames, np.tile([1.0, 2.0, 3.0], (frames.size, 1)))])
    reduced, report = R.reduce_clip(clip, math.radians(0.1))
    counts = {(t.target, t.path): t.times.size for t in reduced.tracks}
    assert counts[("still", "rotation")] == 1
    assert counts[("wobble", "rotation")] == 1
    assert counts[("still", "translation")] == 1
    assert counts[("move", "rotation")] == 2  # a steady turn
    alone, _ = R.reduce_clip(Clip("c", [clip.tracks[0]]), math.radians(0.1))
    assert alone.tracks[0].times.tolist() == [0.0, 2.0]  # alone it keeps the clip's duration
    assert report.channels[0].keys_before == 121 and report.channels[0].keys_after == 1


@pytest.mark.parametrize("method", ["slerp", "cubic", "squad"])
def test_reducing_twice_changes_nothing(method):
    rng = np.random.default_rng(21)
    tracks = [walk_track(rng, 150, 0.1, "a"), smooth_track(rng, target="b"), walk_track(rng, 60, 0.02, "c")]
    reference = "squad" if method == "squad" else "auto"
    once, _ = R.reduce_clip(Clip("c", tracks), TOL, method, reference=reference)
    twice, report = R.reduce_clip(once, TOL, method, reference=reference)
    for a, b in zip(once.tracks, twice.tracks):
        assert np.array_equal(a.times, b.times), (method, a.target)
        assert np.allclose(a.values, b.values, atol=1e-12)
        if a.interpolation == "CUBICSPLINE":
            assert np.allclose(a.in_tangents, b.in_tangents, atol=1e-6)
            assert np.allclose(a.out_tangents, b.out_tangents, atol=1e-6)
    assert report.keys_before == report.keys_after


# --------------------------------------------------------------------------------------------------
# Storage: float32 and quantised rotations
# --------------------------------------------------------------------------------------------------


def test_quantized_rotations_match_the_gltf_writer():
    from quatanim.io import gltf
    rng = np.random.default_rng(0)
    quats = Rotation.random(500, random_state=1).as_quat()[:, [3, 0, 1, 2]]
    quats[::3] *= -1
    for kind in R.QUANTIZE:
        assert np.array_equal(R.quantized_rotations(quats, kind), gltf.quantized(quats, kind))
        worst = angle(quats, R.quantized_rotations(quats, kind)).max()
        assert worst <= R.quantization_error(kind)
    del rng


def _decoded(quantize):
    def decode(track: Track) -> Track:
        values = R.quantized_rotations(track.values, quantize)
        if track.interpolation != "CUBICSPLINE":
            values = values / np.linalg.norm(values, axis=1)[:, None]
            return track.replace(values=values)
        scale = R.QUANTIZE_SCALES[quantize]
        tangents = [np.maximum(np.round(np.clip(t, -1, 1) * scale) / scale, -1.0)
                    for t in (track.in_tangents, track.out_tangents)]
        return track.replace(values=values, in_tangents=tangents[0], out_tangents=tangents[1])
    return decode


@pytest.mark.parametrize("method", ["slerp", "cubic"])
@pytest.mark.parametrize("quantize,tolerance", [("int16", 0.05), ("int8", 2.0)])
def test_quantized_output_stays_within_the_bound(method, quantize, tolerance):
    rng = np.random.default_rng(2)
    track = smooth_track(rng, duration=3.0)
    tolerance = math.radians(tolerance)
    reduced = R.reduce_track(track, tolerance, method, quantize=quantize)
    error = true_error(track, reduced, decode=_decoded(quantize))
    assert error <= tolerance + SLACK
    if method == "cubic":
        assert np.all(np.abs(reduced.in_tangents) <= 1) and np.all(np.abs(reduced.out_tangents) <= 1)
    # without counting the quantisation the same keys would look better than they are
    assert R.reduce_track(track, tolerance, method, never_larger=False).times.size <= reduced.times.size


def test_float32_storage_is_part_of_the_check():
    rng = np.random.default_rng(6)
    track = smooth_track(rng)
    reduced = R.reduce_track(track, math.radians(0.05), "cubic", float32=True)

    def as_float32(t):
        f = lambda a: None if a is None else a.astype(np.float32).astype(np.float64)
        return t.replace(times=f(t.times), values=f(t.values), in_tangents=f(t.in_tangents),
                         out_tangents=f(t.out_tangents))

    assert true_error(track, reduced, decode=as_float32) <= math.radians(0.05) + 1e-6


def test_a_tolerance_below_the_quantisation_step_is_refused():
    track = smooth_track(np.random.default_rng(1))
    with pytest.raises(InputError, match=r"int8 can be off by up to 0\.9\d*°, more than the tolerance 0\.5°"):
        R.reduce_track(track, math.radians(0.5), quantize="int8")


# --------------------------------------------------------------------------------------------------
# Translation and scale
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["slerp", "cubic", "squad"])
def test_vector_channels_within_their_tolerances(method):
    frames = np.linspace(0, 3, 181)
    position = np.stack([np.sin(frames * 2), 0.3 * frames, np.cos(frames) * 0.5], axis=1)
    scale = np.stack([1 + 0.1 * np.sin(frames), np.ones_like(frames), np.ones_like(frames)], axis=1)
    clip = Clip("c", [Track("n", "translation", frames, position), Track("n", "scale", frames, scale)])
    reduced, report = R.reduce_clip(clip, TOL, method, position_tolerance=1e-3, scale_tolerance=1e-4)
    squad = method == "squad"
    for original, out, tolerance in zip(clip.tracks, reduced.tracks, (1e-3, 1e-4)):
        assert true_error(original, out, squad_reduced=squad) <= tolerance + SLACK
        assert out.times.size < original.times.size / 2
    assert report.max_error("translation") <= 1e-3


def test_vector_channels_are_lossless_by_default():
    frames = np.linspace(0, 2, 61)
    line = np.stack([frames, 2 * frames, -frames], axis=1)         # straight: two keys reproduce it
    bend = np.stack([frames, frames**2, 0 * frames], axis=1)      # curved: every key matters
    clip = Clip("c", [Track("a", "translation", frames, line), Track("b", "translation", frames, bend)])
    reduced, _ = R.reduce_clip(clip, TOL)
    assert reduced.tracks[0].times.size == 2
    assert reduced.tracks[1].times.size == frames.size
    assert np.allclose(reference_curves.gltf_linear(reduced.tracks[1].times, reduced.tracks[1].values, frames, rotation=False), bend, atol=1e-12)


def test_shared_keys_give_each_node_one_set_of_times():
    rng = np.random.default_rng(9)
    rotation = smooth_track(rng, target="n")
    frames = rotation.times
    translation = Track("n", "translation", frames, np.stack([np.sin(3 * frames), 0 * frames, 0 * frames], axis=1))
    clip = Clip("c", [rotation, translation])
    for method in ("slerp", "squad"):
        reduced, _ = R.reduce_clip(clip, TOL, method, position_tolerance=1e-3, shared_keys=True,
                                   reference="squad" if method == "squad" else "auto")
        a, b = reduced.tracks
        assert np.array_equal(a.times, b.times)
        squad = method == "squad"
        assert true_error(rotation, a, squad, squad) <= TOL + SLACK
        assert true_error(translation, b, squad, squad) <= 1e-3 + SLACK


# --------------------------------------------------------------------------------------------------
# Distance and hierarchies
# --------------------------------------------------------------------------------------------------


def test_distance_without_hierarchy_is_the_angle_bound_reported_as_a_displacement():
    rng = np.random.default_rng(12)
    track = walk_track(rng, 100, 0.1)
    clip, report = R.reduce_clip(Clip("c", [track]), TOL, distance=2.0)
    plain, _ = R.reduce_clip(Clip("c", [track]), TOL)
    assert np.array_equal(clip.tracks[0].times, plain.tracks[0].times)
    channel = report.channels[0]
    assert channel.displacement == pytest.approx(2 * 2.0 * math.sin(channel.max_error / 2))
    assert report.displacement_tolerance == pytest.approx(2 * 2.0 * math.sin(TOL / 2))
    assert report.chain_error <= report.displacement_tolerance


def _chain_end(tracks_by_joint, offsets, distance, t):
    """World position of the point ``distance`` beyond the last joint of a chain (independent FK)."""
    position = np.zeros((t.size, 3))
    world = Rotation.identity(t.size)
    for joint, offset in zip(tracks_by_joint, offsets):
        position = position + world.apply(np.tile(offset, (t.size, 1)))
        world = world * _rot(play(joint, t))
    return position + world.apply(np.tile([0.0, distance, 0.0], (t.size, 1)))


def test_chain_end_moves_less_than_the_displacement_bound():
    """Three joints in a chain (0.5 and 0.3 long): the hand's error stays within 2 D sin(tol/2)."""
    rng = np.random.default_rng(13)
    frames = np.linspace(0, 3, 91)
    names = ["shoulder", "elbow", "wrist"]
    tracks = [smooth_track(rng, 3.0, 30, name) for name in names]
    offsets = np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.3, 0.0]])
    skeleton = R.Skeleton(names + ["root"], [3, 0, 1, -1], np.vstack([offsets, [[0, 0, 0]]]))
    distance = 0.1
    tolerance = math.radians(1.0)
    clip, report = R.reduce_clip(Clip("arm", tracks), tolerance, distance=distance, skeleton=skeleton)
    bound = 2 * distance * math.sin(tolerance / 2)
    t = np.linspace(0, 3, 30001)
    hand = _chain_end(tracks, offsets, distance, t)
    hand_reduced = _chain_end(clip.tracks, offsets, distance, t)
    moved = np.linalg.norm(hand - hand_reduced, axis=1).max()
    assert moved <= bound + SLACK
    assert report.chain_error <= bound * (1 + 1e-9)
    # joints near the root get the smallest angles (the longest levers)
    shares = [c.tolerance for c in report.channels]
    assert shares[0] < shares[1] < shares[2] < tolerance
    assert moved > 0.2 * bound  # the budget is used, not wasted


def test_skeleton_of_a_bvh_like_source():
    from quatanim.skeleton import chains as chains_of

    class Source:
        names = ["hips", "spine", "head"]
        parents = [-1, 0, 1]
        offsets = np.array([[0, 0, 0], [0, 1, 0], [0, 0.5, 0]])
        end_sites = {2: np.array([0, 0.2, 0])}

    skeleton = R.skeleton_of(Asset([], "x.bvh", "bvh", Source()))
    assert skeleton.parents == [-1, 0, 1] and skeleton.ends == {2: pytest.approx(0.2)}
    tracks = [Track(name, "rotation", [0.0, 1.0], [[1, 0, 0, 0], [1, 0, 0, 0]]) for name in Source.names]
    chains, counts, budget = chains_of(Clip("c", tracks), 0.01, 1.0, skeleton)
    assert counts == [3]
    # hips reach: D + end site + head + spine offsets
    assert chains["hips"][1] == pytest.approx(1.0 + 0.2 + 0.5 + 1.0)
    assert chains["head"][1] == pytest.approx(1.2)


def test_skeleton_of_gltf_nodes():
    class Source:
        json = {"nodes": [{"name": "root", "children": [1]}, {"name": "arm", "translation": [0, 2, 0], "children": [2]},
                          {"name": "hand", "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0.5, 0, 1]}]}
        node_names = ["root", "arm", "hand"]

    skeleton = R.skeleton_of(Asset([], "x.gltf", "gltf", Source()))
    assert skeleton.parents == [-1, 0, 1]
    assert np.allclose(skeleton.offsets, [[0, 0, 0], [0, 2, 0], [0, 0.5, 0]])
    assert R.skeleton_of(Asset([], "x.csv", "csv", None)) is None


# --------------------------------------------------------------------------------------------------
# The reference curve is the one quatanim.curves plays (with the loop setting)
# --------------------------------------------------------------------------------------------------


def test_squad_reference_is_curves_squad_on_uneven_keys():
    from quatanim.reduce.played import Reference
    from quatanim.reduce.settings import _SQUAD

    rng = np.random.default_rng(14)
    times = irregular_times(rng, 12, 3.0)
    quats = random_walk(rng, times.size, 1.0)
    track = Track("j", "rotation", times, quats)
    reference = Reference([track], [_SQUAD], True)
    t = np.linspace(0, 3, 3001)
    j = reference.locate(np.zeros(t.size, dtype=int), t)
    ours = reference.evaluate(j, t).T
    assert angle(ours, Squad(times, quats)(t)).max() < 1e-12
    looped = Reference([track], [_SQUAD], True, loop=True)
    assert angle(looped.evaluate(j, t).T, Squad(times, quats, loop=True)(t)).max() < 1e-12


def test_vector_squad_reference_is_curves_cubic():
    from quatanim.curves import Cubic
    from quatanim.reduce.played import Reference
    from quatanim.reduce.settings import _SQUAD

    rng = np.random.default_rng(15)
    times = irregular_times(rng, 9, 2.0)
    values = rng.normal(size=(times.size, 3))
    reference = Reference([Track("j", "translation", times, values)], [_SQUAD], False)
    t = np.linspace(0, 2, 999)
    ours = reference.evaluate(reference.locate(np.zeros(t.size, dtype=int), t), t).T
    assert np.allclose(ours, Cubic(times, values)(t), atol=1e-12)


# --------------------------------------------------------------------------------------------------
# Baking squad into CUBICSPLINE
# --------------------------------------------------------------------------------------------------


def test_bake_cubic_from_squad_keys_at_a_frame_rate():
    rng = np.random.default_rng(16)
    times = irregular_times(rng, 8, 4.0)
    keys = Track("j", "rotation", times, random_walk(rng, times.size, 1.0))
    position = Track("j", "translation", times, rng.normal(size=(times.size, 3)))
    baked, report = R.bake_cubic(Clip("c", [keys, position]), math.radians(0.1), fps=60, position_tolerance=1e-3)
    rotation, translation = baked.tracks
    assert rotation.interpolation == translation.interpolation == "CUBICSPLINE"
    on_frames = np.abs(rotation.times * 60 - np.round(rotation.times * 60)) < 1e-6
    assert np.all(on_frames | np.isin(rotation.times, times))  # keys are frames or keys of the input
    assert rotation.times.size < report.settings["frames"] / 4
    assert np.array_equal(translation.times, times)  # the C1 cubic is exact on its own keys
    assert true_error(keys, rotation, squad_original=True) <= math.radians(0.1) + SLACK
    assert true_error(position, translation, squad_original=True) <= 1e-3 + SLACK
    assert baked.meta["resampled"] and baked.meta["fps"] == 60
    assert report.max_error() <= math.radians(0.1)


# --------------------------------------------------------------------------------------------------
# Samples
# --------------------------------------------------------------------------------------------------


def _sample_paths():
    if not os.path.isdir(SAMPLES):
        return []
    return sorted(os.path.join(SAMPLES, name) for name in os.listdir(SAMPLES)
                  if name.endswith((".csv", ".glb", ".gltf", ".bvh")))


@pytest.mark.parametrize("path", _sample_paths(), ids=os.path.basename)
@pytest.mark.parametrize("method", ["slerp", "cubic"])
def test_bound_on_the_samples(path, method):
    from quatanim import io

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        asset = io.load(path)
    tolerance = math.radians(0.2)
    reduced, report = R.reduce_asset(asset, tolerance, method, position_tolerance=1e-3, scale_tolerance=1e-3)
    checked = 0
    for clip, out in zip(asset.clips, reduced.clips):
        for original, track in zip(clip.tracks, out.tracks):
            if original.path == "weights" or original.times.size < 2:
                continue
            bound = {"rotation": tolerance, "translation": 1e-3, "scale": 1e-3}[original.path]
            assert true_error(original, track) <= bound + SLACK, (path, original.target, original.path)
            checked += 1
    assert checked
    assert report.within_tolerance
    json.dumps(report.to_dict())


# --------------------------------------------------------------------------------------------------
# Reports and settings
# --------------------------------------------------------------------------------------------------


def test_report_lists_every_channel_and_serialises():
    rng = np.random.default_rng(17)
    clip = Clip("walk", [walk_track(rng, 50, 0.1, "hip"),
                         Track("face", "weights", [0.0, 1.0], [[0.0, 1.0], [1.0, 0.0]])])
    reduced, report = R.reduce_clip(clip, TOL)
    data = json.loads(json.dumps(report.to_dict()))
    assert [c["node"] for c in data["channels"]] == ["hip", "face"]
    assert data["channels"][1]["reduced"] is False and data["channels"][1]["keys_after"] == 2
    assert data["keys_before"] == 52 and data["keys_after"] == report.keys_after
    assert data["settings"]["tolerance_deg"] == pytest.approx(0.5)
    assert data["max_error_deg"] <= 0.5
    text = report.summary()
    assert "hip" in text and "rotation LINEAR" in text and "keys" in text
    assert reduced.meta["reduced"] is True and reduced.tracks[1] is clip.tracks[1]


@pytest.mark.parametrize("kwargs,message", [
    ({"tolerance": 0.0}, "expected `tolerance` to be a finite angle > 0"),
    ({"tolerance": -1.0}, "expected `tolerance` to be a finite angle > 0"),
    ({"tolerance": float("nan")}, "expected `tolerance` to be a finite angle > 0"),
    ({"method": "bezier"}, "unknown method 'bezier'; expected one of slerp, squad, cubic"),
    ({"quantize": "int4"}, "unknown quantize 'int4'"),
    ({"distance": 0.0}, "expected `distance` to be a finite number > 0"),
    ({"position_tolerance": -1.0}, "expected `position_tolerance` to be a finite number > 0"),
])
def test_bad_settings(kwargs, message):
    track = walk_track(np.random.default_rng(0), 10, 0.1)
    settings = {"tolerance": TOL, **kwargs}
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        R.reduce_track(track, **settings)


def test_tolerances_below_the_storage_precision_are_refused_or_bounded():
    track = smooth_track(np.random.default_rng(1))
    with pytest.raises(InputError, match="float32 can be off by about 2.4e-7 rad"):
        R.reduce_track(track, 1e-8, "cubic", float32=True)
    # exact storage: a tiny tolerance keeps the keys it needs and stops (never past SUBDIVISION_LIMIT)
    reduced = R.reduce_track(track, 1e-10, "cubic", never_larger=False)
    assert reduced.times.size <= track.times.size * (R.SUBDIVISION_LIMIT + 1)


def test_progress_is_reported_up_to_the_total():
    rng = np.random.default_rng(18)
    calls = []
    clip = Clip("c", [walk_track(rng, 200, 0.1, "a"), smooth_track(rng, target="b")])
    asset = Asset([clip], "x.csv", "csv", None)
    R.reduce_asset(asset, TOL, progress=lambda done, total: calls.append((done, total)))
    assert calls and calls[-1] == (R.PROGRESS_STEPS, R.PROGRESS_STEPS)
    done = [d for d, _ in calls]
    assert done == sorted(done) and len(calls) > 2


def test_absurd_key_times_are_an_input_error():
    track = Track("j", "rotation", [-1e308, 0.0, 1.0], [[1, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]], where="in.csv")
    with pytest.raises(InputError, match=r"in\.csv: key times reach -1e\+308 s; expected times within ±1e\+09 s"):
        R.reduce_track(track, TOL)


@pytest.mark.parametrize("method", ["slerp", "cubic", "squad"])
def test_a_fast_key_pair_a_few_microseconds_apart(method):
    """A 1° jump over 3.5 µs inside a slow walk (300,000°/s): the bound still holds around it."""
    rng = np.random.default_rng(1003)
    track = walk_track(rng, 60, 0.02)
    times = np.sort(np.append(track.times, track.times[35] + 3.5e-6))
    jump = Rotation.from_rotvec([np.radians(1.0), 0, 0])
    quats = np.insert(track.values, 36, (_rot(track.values[35:36]) * jump).as_quat()[:, [3, 0, 1, 2]], axis=0)
    track = Track("j", "rotation", times, quats)
    reduced = R.reduce_track(track, math.radians(2.0), method, never_larger=False,
                             reference="squad" if method == "squad" else "auto")
    squad = method == "squad"
    assert true_error(track, reduced, squad, squad) <= math.radians(2.0) + SLACK


@pytest.mark.parametrize("method", ["slerp", "cubic", "squad"])
def test_vectors_near_the_float64_limits(method):
    frames = np.linspace(0, 1, 11)
    big = np.stack([1e308 * (1 - 2 * frames), np.zeros_like(frames), 1e-300 * frames], axis=1)
    clip = Clip("c", [Track("n", "translation", frames, big)])
    if method == "cubic":  # its tangents (-2e308 per second) do not fit in float64
        with pytest.raises(InputError, match="tangents of this channel overflow float64"):
            R.reduce_clip(clip, TOL, method, position_tolerance=1e300)
        clip = Clip("c", [Track("n", "translation", frames, big / 4)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy overflow warnings, no unmet bound
        reduced, report = R.reduce_clip(clip, TOL, method, position_tolerance=1e300)
    track = reduced.tracks[0]
    assert track.times.size == 2 and np.all(np.isfinite(track.values))
    assert np.array_equal(track.values, clip.tracks[0].values[[0, -1]]) or method == "cubic"
    assert math.isfinite(report.max_error("translation"))
    json.dumps(report.to_dict(), allow_nan=False)
    with pytest.raises(InputError, match="values overflow float32"):
        R.reduce_clip(clip, TOL, method, position_tolerance=1e300, float32=True)


@pytest.mark.parametrize("method", ["slerp", "squad", "cubic"])
def test_chunks_and_threads_give_the_same_keys_bit_for_bit(method, monkeypatch):
    from quatanim.curves import threads
    from quatanim.reduce import search

    rng = np.random.default_rng(31)
    clip = Clip("c", [walk_track(rng, 150, 0.1, target=f"j{i}") for i in range(4)])
    one, _ = R.reduce_clip(clip, TOL, method)
    monkeypatch.setattr(search, "CHUNK_POINTS", 97)          # many chunks ...
    monkeypatch.setattr(threads, "THREAD_MIN_WORK", 1)        # ... shared between two threads
    monkeypatch.setenv("QUATANIM_THREADS", "2")
    two, _ = R.reduce_clip(clip, TOL, method)
    for a, b in zip(one.tracks, two.tracks):
        assert np.array_equal(a.times, b.times) and np.array_equal(a.values, b.values)
        if method == "cubic":
            assert np.array_equal(a.in_tangents, b.in_tangents) and np.array_equal(a.out_tangents, b.out_tangents)
