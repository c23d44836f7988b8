"""Keyframe reduction with a guaranteed error bound, and compact smooth (CUBICSPLINE) curves.

Resampling makes files big; :func:`reduce_clip` makes them small again
without visible change. Unlike a per-component tolerance, the bound is stated
as the *geodesic angle* between the reduced curve, evaluated the way the output
will be played, and the original curve, evaluated with its own interpolation:

* ``method="slerp"``: the output keys are played with shortest-path slerp
  (glTF ``LINEAR``), vectors with linear interpolation;
* ``method="squad"``: the output keys are played with :class:`quatanim.curves.Squad`
  (vectors with :class:`quatanim.curves.Cubic`), as ``quatanim resample --method
  squad`` plays a CSV;
* ``method="cubic"``: glTF ``CUBICSPLINE`` samplers (Hermite in R⁴, normalised
  for rotations) whose tangents are fitted to the original curve, so a viewer
  plays a smooth curve from far fewer keys than a ``LINEAR`` bake.

``STEP`` channels stay ``STEP`` (a jump cannot be played by an interpolating
curve); their held values are reduced under the same bound.

Example: ``samples/walk_cycle.csv`` played with squad and baked at 60 fps is
67 frames; ``reduce_clip(clip, np.radians(0.1))`` keeps 51 of them (37 with
``method="squad"``), and no instant of the reduced curve, at a frame or
between frames, is further than 0.1° from the baked one. A smooth squad curve
through 7 keys baked at 60 fps for 6 s (361 frames) keeps 83 keys with
``slerp`` and 17 with ``cubic`` at 0.1°.

Algorithm
---------
Top-down refinement (Douglas-Peucker-like insertion), vectorised across all
segments of all tracks at once. The *candidates* are the original key times
(the frames, for :func:`bake_cubic`).

1. Every track starts with its first and last key.
2. Each iteration evaluates every segment still *pending*, splits the ones
   over the tolerance at their worst point and marks the others final. The
   error at a point is the geodesic angle between the reference ``r`` and the
   output ``o`` as played (from the stored values: float32 for glTF, or the
   decoded integers with ``quantize``), ``4 asin(|r - s o| / 2)`` with
   ``s = sign(r·o)``, accurate near zero.
3. A split goes at the worst candidate over the bound; when no candidate is
   over it but another point is, at that point. A new key takes the
   reference value there (and, for ``cubic``, the reference's one-sided
   derivatives as in/out tangents, per second, as glTF stores them: at an
   original ``LINEAR`` key the curve has a corner, and glTF's separate in- and
   out-tangents keep it). ``squad`` segments depend on their neighbours' keys
   (Shoemake's inner control points), so a split there re-opens the two
   neighbouring segments.
4. Two stages: first the checks are the candidates inside each segment only
   (cheap), then, starting from that result, every kept segment is checked
   on the dense grid: its two keys, the :data:`DEFAULTS` ``["samples"]``
   sub-samples of each candidate interval inside it, and
   ``["segment_samples"]`` evenly spaced points of the segment itself, so even
   a segment between two adjacent candidates is checked inside. Every local
   maximum of the error within :data:`REFINE_BAND` of the tolerance is then
   evaluated again at the vertex of the parabola through it and its
   neighbours, so that a peak between check points is found (an independent
   check at 4000 points per second finds errors within 0.1% of the reported
   ones).
5. When the dense stage wants a key between candidates, that point becomes a
   candidate and the track is refined again from scratch (at most
   :data:`DISCOVERY_ROUNDS` times). Every key then comes from a candidate, and
   a curve reduced again replays exactly the same decisions (its candidates
   are the keys chosen, with the same errors): reducing is idempotent.

A channel whose every check point is within tolerance of its first value
collapses to one key (two when it spans its clip's time range alone, so the
clip keeps its duration). Where the output would store as many numbers as the
input or more, the input channel is kept as it is (``never_larger``). Keys at
original keys are the input's keys exactly (slerp, squad and STEP outputs).

Errors: rotations as angles (radians); translation and scale as the Euclidean
distance between the reference and output vectors, in the file's units.
Without ``position_tolerance`` / ``scale_tolerance`` those channels are reduced
losslessly: only keys that interpolation reproduces to
:data:`LOSSLESS_TOLERANCE` (relative to the channel's magnitude;
:data:`FLOAT32_LOSSLESS` with float32 storage) are removed.

Distance and hierarchies
------------------------
``distance=D`` measures a rotation error as the displacement of a point at
distance ``D`` from the joint, ``2 D sin(angle / 2)``, and the tolerance ``θ``
becomes the displacement bound ``T = 2 D sin(θ / 2)`` at the end of every
chain of the node hierarchy (``D`` beyond the chain's last joint). A rotation
error ``ε_i`` at joint ``i`` moves the end of a chain ``C`` by at most
``2 r_iC sin(ε_i / 2)``, with ``r_iC = D +`` the bone lengths from ``i`` to the
end of ``C`` (whatever the pose, by the triangle inequality); errors along a
chain add up, so ``C``'s budget is split evenly over its ``n_C`` animated
rotation joints. Each joint gets the smallest angle its chains allow,
``ε_i = min_C 2 asin(T / (2 n_C r_iC))``, and then every chain end stays within
``T`` (the report gives the bound reached, ``chain_error``). Bone lengths are
the node offsets (the largest key of a translation channel where there is
one); scale channels are not accounted for. Without a hierarchy (CSV), each
node is its own chain and the angle bound is the tolerance itself.

Quantisation
------------
``quantize="int16"|"int8"`` evaluates the output on the values a viewer decodes
from normalized SHORT/BYTE rotation outputs (``max(c / 32767, -1)``, then
normalised) -- rounded as :func:`quatanim.io.gltf.quantize_rotations` rounds
them -- so the reported maximum error includes the quantisation error and the
bound still holds. A stored key can be off by up to :func:`quantization_error`
(0.0035° for int16, 0.9° for int8); a smaller tolerance is refused. CUBICSPLINE
tangents are clamped to [-1, 1] (normalized integers hold no more) and the
curve is refined where that matters.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from ..errors import InputError
from ..track import Asset, Clip, Track, select_clips
from ..skeleton import Skeleton, chain_levers, displacement, skeleton_of
from .error import _unique
from .pipeline import _reduce
from .report import ChannelReport, ReduceReport
from .settings import (CHUNK_POINTS, DEFAULTS, DISCOVERY_ROUNDS, FD_STEP, FLOAT32_FLOOR, FLOAT32_LOSSLESS, FLOAT32_MAX,
                       LOSSLESS_TOLERANCE, MAX_TIME, METHODS, MIN_SPLIT, PROGRESS_STEPS, QUANTIZE, REFERENCES,
                       REFINE_BAND, SUBDIVISION_LIMIT, ToleranceWarning)
from .storage import QUANTIZE_SCALES, quantization_error, quantized_rotations

__all__ = ["reduce_track", "reduce_clip", "reduce_asset", "bake_cubic", "ReduceReport", "ChannelReport",
           "Skeleton", "skeleton_of", "chain_levers", "displacement", "quantization_error", "quantized_rotations", "ToleranceWarning",
           "DEFAULTS", "METHODS", "QUANTIZE", "REFERENCES"]


def reduce_track(track: Track, tolerance: float, method: str = DEFAULTS["method"], *, distance: float | None = None,
                 position_tolerance: float | None = None, scale_tolerance: float | None = None,
                 quantize: str | None = None, float32: bool = False, reference: str = DEFAULTS["reference"],
                 samples: int = DEFAULTS["samples"], segment_samples: int = DEFAULTS["segment_samples"],
                 never_larger: bool = True) -> Track:
    """Remove keys of one track while its curve stays within ``tolerance`` of the original.

    Parameters
    ----------
    track : Track
    tolerance : float
        Largest rotation error, radians (geodesic angle; with ``distance`` see
        the module docstring).
    method : {"slerp", "squad", "cubic"}
        How the output is played (see the module docstring). ``STEP`` tracks stay ``STEP``.
    distance : float, optional
        Measure rotation errors as displacements at this distance from the joint.
    position_tolerance, scale_tolerance : float, optional
        Largest Euclidean error of translation / scale keys, in the file's units
        (default: lossless, :data:`LOSSLESS_TOLERANCE`).
    quantize : {None, "int16", "int8"}
        Evaluate rotations as stored in normalized integers.
    float32 : bool
        Evaluate values as stored in float32 (glTF float accessors).
    reference : {"auto", "slerp", "squad"}
        The original curve: ``auto`` = the track's own interpolation, else its
        keys played with slerp (linear) or squad (C1 cubic).
    samples, segment_samples : int
        Check grid density (see :data:`DEFAULTS`).
    never_larger : bool
        Keep the input track as it is where the output would store as many
        numbers or more (a sparse ``CUBICSPLINE`` played as slerp needs keys
        between its keys; a ``LINEAR`` track without redundant keys costs three
        times as much as ``CUBICSPLINE``), or would miss the bound. Not with
        ``quantize`` (the input's stored form is not checked then).

    Returns
    -------
    Track
        ``LINEAR`` (slerp and squad), ``CUBICSPLINE`` (cubic) or ``STEP``; keys
        are a subset of the original keys where the original is piecewise
        geodesic, plus points of the original curve where it is not.

    Raises
    ------
    InputError
        ``tolerance`` (or another tolerance) is not a finite number > 0; an unknown ``method``,
        ``reference`` or ``quantize``; values that overflow float32 with ``float32=True``.

    Examples
    --------
    >>> import numpy as np
    >>> from quatanim.track import Track
    >>> times = np.linspace(0, 1, 101)
    >>> half = times[:, None] * np.pi / 4                     # a steady turn about z
    >>> quats = np.hstack([np.cos(half), 0 * half, 0 * half, np.sin(half)])
    >>> reduce_track(Track("joint", "rotation", times, quats), np.radians(0.1)).times
    array([0., 1.])
    """
    clips, _ = _reduce([Clip("track", [track])], tolerance, method, distance, position_tolerance,
                       scale_tolerance, quantize, float32, reference, None, False, samples, segment_samples,
                       keep_smaller=never_larger)
    return clips[0].tracks[0]


def reduce_clip(clip: Clip, tolerance: float, method: str = DEFAULTS["method"], *, distance: float | None = None,
                position_tolerance: float | None = None, scale_tolerance: float | None = None,
                quantize: str | None = None, float32: bool = False, reference: str = DEFAULTS["reference"],
                skeleton: Skeleton | None = None, shared_keys: bool = False,
                samples: int = DEFAULTS["samples"], segment_samples: int = DEFAULTS["segment_samples"],
                never_larger: bool = True) -> tuple[Clip, ReduceReport]:
    """Reduce every track of ``clip`` (all in one vectorised pass); see :func:`reduce_track`.

    Parameters
    ----------
    clip : Clip
    tolerance, method, distance, position_tolerance, scale_tolerance, quantize, float32, reference
        As :func:`reduce_track`.
    skeleton : Skeleton, optional
        The node hierarchy for ``distance`` (:func:`skeleton_of`).
    shared_keys : bool
        Give all channels of a node the same key times (CSV rows hold them all).
    samples, segment_samples, never_larger
        As :func:`reduce_track`.

    Returns
    -------
    (Clip, ReduceReport)
        The clip with ``meta["reduced"] = True``; weights channels and single
        keys are kept as they are. The report has keys before and after and the error reached
        per channel (:meth:`ReduceReport.summary`, :meth:`ReduceReport.to_dict`).

    Raises
    ------
    InputError
        ``tolerance`` (or another tolerance) is not a finite number > 0; an unknown ``method``,
        ``reference`` or ``quantize``; values that overflow float32 with ``float32=True``.

    Examples
    --------
    >>> import numpy as np, quatanim
    >>> clip = quatanim.load("samples/rig.csv").clips[0]
    >>> reduced, report = reduce_clip(clip, np.radians(0.5))
    >>> report.keys_before, report.keys_after <= report.keys_before, bool(report.max_error() <= np.radians(0.5))
    (72, True, True)
    """
    clips, report = _reduce([clip], tolerance, method, distance, position_tolerance, scale_tolerance, quantize,
                            float32, reference, skeleton, shared_keys, samples, segment_samples,
                            keep_smaller=never_larger)
    return clips[0], report


def reduce_asset(asset: Asset, tolerance: float, method: str = DEFAULTS["method"], *, animations=(),
                 distance: float | None = None, position_tolerance: float | None = None,
                 scale_tolerance: float | None = None, quantize: str | None = None, float32: bool = False,
                 reference: str = DEFAULTS["reference"], shared_keys: bool = False,
                 samples: int = DEFAULTS["samples"], segment_samples: int = DEFAULTS["segment_samples"],
                 never_larger: bool = True, storage_error: float = 0.0,
                 progress: Callable[[int, int], None] | None = None, error_for: dict[str, float] | None = None,
                 shell_for: dict[str, float] | None = None) -> tuple[Asset, ReduceReport]:
    """Reduce the clips of ``asset`` chosen by ``animations`` (names or indices; all when empty).

    All tracks of all chosen clips are reduced in one pass. The hierarchy for
    ``distance`` comes from the asset (:func:`skeleton_of`). For CSV input with
    ``method="squad"`` and ``reference="auto"``, the original keys are also
    played with squad (a CSV does not say how it is played; quatanim plays
    both with the method asked for). Clips not chosen are kept as they are.
    ``progress(done, total)``, if given, is called as the work advances (a
    progress bar). ``storage_error`` (radians) is how far the output's storage may
    move each rotation key after the reduction (meshopt's QUATERNION filter): every
    joint's bound, its share of a chain's budget with ``distance``, is reduced by it,
    so the chain ends keep the bound in world space; a joint whose share cannot hold it
    (at most :data:`quatanim.reduce.pipeline.STORAGE_SHARE_LIMIT` times it: the root of a long
    chain) keeps its rotations as float32 instead (``meta["stored"]``). With ``distance``, ``error_for``
    and ``shell_for`` (node name -> file units; ``--error-for`` / ``--shell-for`` resolved by
    :func:`quatanim.usage.per_node`) set per node the displacement bound of the chains through
    it and the distance beyond a chain's end node (:func:`quatanim.skeleton.chains`); the report's
    ``settings["node_bounds"]`` gives each joint's bound. The other parameters are those
    of :func:`reduce_clip`.

    Parameters
    ----------
    asset : Asset
    tolerance : float
        Largest rotation error, radians.
    method : {"slerp", "squad", "cubic"}
        How the output is played.
    animations : sequence of str or int
        The clips to reduce (names or indices); all when empty.
    distance, position_tolerance, scale_tolerance, quantize, float32, reference, shared_keys
        As :func:`reduce_clip` (``float32=True`` for a glTF output).
    samples, segment_samples, never_larger
        As :func:`reduce_track`.
    progress : callable, optional
        ``progress(done, total)``.

    Returns
    -------
    (Asset, ReduceReport)

    Raises
    ------
    InputError
        ``tolerance`` (or another tolerance) is not a finite number > 0; an unknown ``method``,
        ``reference`` or ``quantize``; values that overflow float32 with ``float32=True``.
        An animation named in ``animations`` is not in the asset.

    Examples
    --------
    >>> import numpy as np, quatanim
    >>> small, report = reduce_asset(quatanim.load("samples/rig.glb"), np.radians(0.1), float32=True)
    >>> quatanim.save(small, "rig_small.glb")
    {'encoder_error': 0.0}
    >>> report.keys_after < report.keys_before
    True
    """
    chosen = select_clips(asset, animations)
    if reference == "auto" and asset.format == "csv" and method == "squad":
        reference = "squad"
    skeleton = skeleton_of(asset) if distance is not None else None
    clips = list(asset.clips)
    reduced, report = _reduce([clips[i] for i in chosen], tolerance, method, distance, position_tolerance,
                              scale_tolerance, quantize, float32, reference, skeleton, shared_keys, samples,
                              segment_samples, keep_smaller=never_larger, progress=progress,
                              storage_error=storage_error, error_for=error_for, shell_for=shell_for)
    for i, clip in zip(chosen, reduced):
        clips[i] = replace(clip, meta={**clip.meta, "index": clip.meta.get("index", i)})
    return replace(asset, clips=clips), report


def bake_cubic(clip: Clip, tolerance: float, fps: float | None = None, method: str = "squad", *,
               start: float | None = None, end: float | None = None, loop: bool = False,
               position_tolerance: float | None = None, scale_tolerance: float | None = None,
               quantize: str | None = None, float32: bool = False, samples: int = DEFAULTS["samples"],
               segment_samples: int = DEFAULTS["segment_samples"]) -> tuple[Clip, ReduceReport]:
    """Bake a clip's curves into compact glTF ``CUBICSPLINE`` form within ``tolerance``.

    The curve played from the keys (``method="squad"``: Shoemake's squad and the
    C1 cubic for vectors, as ``quatanim resample --method squad`` plays them;
    ``"slerp"``: slerp and straight lines; ``"auto"``: each track's own
    interpolation) is the reference. The candidate key times are the keys
    themselves (the reference's breakpoints: a C1 cubic through vector keys is
    reproduced exactly there) and, with ``fps``, the frames ``start + k/fps``
    (:func:`quatanim.resample.frame_times`, the clip's key range by default),
    so the result needs far fewer keys than the ``LINEAR`` bake at that rate
    while a viewer's normalised Hermite stays within ``tolerance`` of the
    reference everywhere. ``STEP`` tracks stay ``STEP``.

    Parameters
    ----------
    clip : Clip
    tolerance : float
        Largest rotation error of the baked curve, radians.
    fps : float, optional
        Also offer the frames ``start + k/fps`` as key times.
    method : {"squad", "slerp", "auto"}
        How the keys are played (the reference).
    start, end : float, optional
        The frames' range (default: the clip's key range).
    loop : bool
        Play the keys as a cycle.
    position_tolerance, scale_tolerance, quantize, float32, samples, segment_samples
        As :func:`reduce_track`.

    Returns
    -------
    (Clip, ReduceReport)
        ``clip.meta`` gets ``reduced`` and ``resampled`` set (it replaces the
        clip's samplers in a glTF output), ``fps`` and ``method``; the report
        gives the maximum error reached.

    Raises
    ------
    InputError
        An unknown ``method``; ``tolerance`` not a finite number > 0; ``fps``, ``start`` or ``end``
        not finite (or ``fps`` not > 0).

    Examples
    --------
    >>> import numpy as np, quatanim
    >>> clip = quatanim.load("samples/walk_cycle.csv").clips[0]
    >>> baked, report = bake_cubic(clip, np.radians(0.1), fps=60)
    >>> baked.tracks[0].interpolation, bool(report.max_error() <= np.radians(0.1))
    ('CUBICSPLINE', True)
    >>> baked.tracks[0].times.size < report.settings["frames"]    # fewer keys than the 60 fps frames
    True
    """
    if method not in ("squad", "slerp", "auto"):
        raise InputError(f"unknown method {method!r}; expected squad, slerp or auto")
    knots = None
    if fps is not None:
        from ..resample import frame_times

        first, last = clip.time_range
        frames = frame_times(first if start is None else start, last if end is None else end, fps)

        def knots(clip_, track):
            lo, hi = max(track.times[0], frames[0]), min(track.times[-1], frames[-1])
            if hi <= lo:
                return np.array([lo]), None
            between = frames[(frames > lo) & (frames < hi)]
            inside = _unique(np.concatenate((between, track.times[(track.times > lo) & (track.times < hi)])))
            return np.concatenate(([lo], inside, [hi])), between

    reference = {"squad": "squad", "slerp": "slerp", "auto": "auto"}[method]
    clips, report = _reduce([clip], tolerance, "cubic", None, position_tolerance, scale_tolerance, quantize,
                            float32, reference, None, False, samples, segment_samples, loop=loop, knots=knots,
                            keep_smaller=False)
    baked = clips[0]
    meta = {**baked.meta, "reduced": True, "resampled": True, "method": method}
    if fps is not None:
        meta["fps"] = fps
        report.settings["fps"] = fps
        report.settings["frames"] = int(frames.size)
    return replace(baked, meta=meta), report
