"""Reducing tracks, clips and assets: the entry points of :mod:`quatanim.reduce`.

:func:`reduce_track`, :func:`reduce_clip` and :func:`reduce_asset` choose what to
reduce and hand every chosen track to one vectorised pass
(:func:`quatanim.reduce.pipeline._reduce`); the package's docstring says how the
error is measured and the keys are chosen.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

from ..skeleton import Skeleton, skeleton_of
from ..track import Asset, Clip, Track, select_clips
from .pipeline import _reduce
from .report import ReduceReport
from .settings import DEFAULTS

__all__ = ["reduce_track", "reduce_clip", "reduce_asset"]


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
