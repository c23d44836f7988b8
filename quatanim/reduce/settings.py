"""Settings of the reduction: methods, defaults, limits, and their validation."""

from __future__ import annotations

import math

import numpy as np

from ..choices import REDUCE_DEFAULTS as DEFAULTS, REDUCE_METHODS as METHODS
from ..errors import InputError, QuatanimWarning
from .storage import quantization_error

#: Rotation storage of :func:`reduce_clip` with ``quantize``.
QUANTIZE = ("int16", "int8")
#: Reference curves: ``auto`` = each track's own interpolation.
REFERENCES = ("auto", "slerp", "squad")



#: Without ``position_tolerance`` / ``scale_tolerance``: error allowed relative to ``1 + max |value|``.
LOSSLESS_TOLERANCE = 1e-9
#: The same for float32 storage (glTF), whose rounding alone is up to about 1e-7 relative.
FLOAT32_LOSSLESS = 1e-6
#: Segments shorter than ``MIN_SPLIT * max(1, |t|)`` seconds are not split further
#: (keeps key times apart in float32; a bound not met then is reported).
MIN_SPLIT = 1e-5
#: Step of the finite differences giving tangents, relative to the key interval.
FD_STEP = 1e-4
#: In the fine stage, every local maximum of the error above ``(1 - REFINE_BAND)`` times
#: the tolerance is refined at the vertex of the parabola through it and its neighbours,
#: so that a peak between two check points is not missed.
REFINE_BAND = 0.1
#: Between two candidates, a segment is split at most until it is this many times shorter than the
#: original key interval it lies in (a bound that storage precision cannot meet is then reported).
SUBDIVISION_LIMIT = 64
#: Smallest rotation tolerance (radians) with float32 storage: float32 values can be off by
#: ``2 asin(2^-23)`` ≈ 2.4e-7 rad on their own.
FLOAT32_FLOOR = 1e-6
#: Largest float32 value.
FLOAT32_MAX = float(np.finfo(np.float32).max)
#: Largest key time magnitude (seconds) the reduction accepts: all tracks are laid end to end on one
#: float64 time axis, which must still resolve about a microsecond.
MAX_TIME = 1e9
#: Resolution of the ``progress(done, total)`` callback.
PROGRESS_STEPS = 1000
#: Check points evaluated at a time (bounds memory, keeps the working set in cache).
CHUNK_POINTS = 1 << 18
#: Rounds of adding candidate times where the dense check wants keys between candidates.
DISCOVERY_ROUNDS = 4

_STEP, _LINEAR, _CUBIC, _SQUAD = 0, 1, 2, 3
_CODES = {"STEP": _STEP, "LINEAR": _LINEAR, "CUBICSPLINE": _CUBIC}


class ToleranceWarning(QuatanimWarning):
    """A channel could not be reduced to within the tolerance (the report gives the error reached)."""



def _check_settings(tolerance, method, distance, position_tolerance, scale_tolerance, quantize, reference,
                    samples, segment_samples, float32=False) -> float:
    try:
        tolerance = float(tolerance)
    except (TypeError, ValueError):
        raise InputError(f"expected `tolerance` to be a number of radians, got {tolerance!r}") from None
    if not math.isfinite(tolerance) or tolerance <= 0:
        raise InputError(f"expected `tolerance` to be a finite angle > 0 (radians), got {tolerance!r}")
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    if reference not in REFERENCES:
        raise InputError(f"unknown reference {reference!r}; expected one of {', '.join(REFERENCES)}")
    if quantize is not None and quantize not in QUANTIZE:
        raise InputError(f"unknown quantize {quantize!r}; expected one of {', '.join(QUANTIZE)}")
    for name, value in (("distance", distance), ("position_tolerance", position_tolerance),
                        ("scale_tolerance", scale_tolerance)):
        if value is not None and (not math.isfinite(float(value)) or float(value) <= 0):
            raise InputError(f"expected `{name}` to be a finite number > 0, got {value!r}")
    if int(samples) < 1 or int(segment_samples) < 0:
        raise InputError(f"expected `samples` >= 1 and `segment_samples` >= 0, got {samples} and {segment_samples}")
    if float32 and tolerance <= FLOAT32_FLOOR:
        raise InputError(
            f"a rotation stored as float32 can be off by about 2.4e-7 rad on its own; expected a tolerance above "
            f"{FLOAT32_FLOOR:g} rad ({math.degrees(FLOAT32_FLOOR):.2g}°), got {tolerance:.3g} rad")
    if tolerance <= quantization_error(quantize):
        raise InputError(
            f"a rotation stored as {quantize} can be off by up to {math.degrees(quantization_error(quantize)):.3g}°, "
            f"more than the tolerance {math.degrees(tolerance):.3g}°; expected a larger tolerance"
            + (" or int16" if quantize == "int8" else "")
        )
    return tolerance


_OUTPUT_INTERPOLATION = {"step": "STEP", "slerp": "LINEAR", "squad": "LINEAR", "cubic": "CUBICSPLINE"}
