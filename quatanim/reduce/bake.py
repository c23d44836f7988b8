"""Baking a clip's curves into glTF ``CUBICSPLINE`` keys within a tolerance: :func:`bake_cubic`.

The reduction of :mod:`quatanim.reduce` with the cubic method, offered the keys
and (with ``fps``) a frame grid as candidate key times.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InputError
from ..track import Clip
from .error import _unique
from .pipeline import _reduce
from .report import ReduceReport
from .settings import DEFAULTS

__all__ = ["bake_cubic"]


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
