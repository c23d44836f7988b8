"""quatanim: keyframe orientations in, quaternion curves built, frames out.

Files: :func:`load` and :func:`save`, and one function per command that works on
paths (:func:`resample_file`, :func:`reduce_file`, :func:`convert_file`,
:func:`check_file`, :func:`inspect_file`, :func:`diff_files`; see
:mod:`quatanim.api`); many files: :func:`quatanim.batch.run`.

Quaternions are float64 arrays of shape ``(..., 4)``, scalar first ``(w, x, y, z)``.
Public names are loaded lazily so that ``import quatanim`` (and the CLI's
start-up) does not pay for numpy until a function is used.
"""

from __future__ import annotations

from ._lazy import lazy_getattr
from ._version import __version__

# public name -> module that defines it
_EXPORTS = {
    # quaternion algebra
    "multiply": "quat", "conjugate": "quat", "norm": "quat", "normalize": "quat",
    "inverse": "quat", "rotate": "quat", "dot": "quat", "exp": "quat", "log": "quat",
    "power": "quat", "angle": "quat", "unflip": "quat", "identity": "quat",
    # conversions
    "from_euler": "convert", "to_euler": "convert", "from_matrix": "convert",
    "to_matrix": "convert", "from_transform": "convert", "to_transform": "convert",
    "from_axis_angle": "convert", "to_axis_angle": "convert",
    "from_rotvec": "convert", "to_rotvec": "convert",
    # curves
    "Slerp": "curves", "Squad": "curves", "Step": "curves", "Linear": "curves",
    "CubicSpline": "curves", "Cubic": "curves",
    # tracks and resampling
    "Track": "track", "Clip": "track", "Asset": "track",
    "frame_times": "resample", "sample_tracks": "resample", "resample_clip": "resample",
    # keyframe reduction
    "reduce_track": "reduce", "reduce_clip": "reduce", "reduce_asset": "reduce", "bake_cubic": "reduce",
    # files in, files out: one function per command (issue 23)
    "load": "api", "save": "api", "resample_file": "api", "reduce_file": "api", "convert_file": "api",
    "check_file": "api", "inspect_file": "api", "diff_files": "api", "compress_file": "api",
    # errors and warnings
    "QuatanimError": "errors", "InputError": "errors", "FormatError": "errors", "UsageError": "errors",
    "OutputError": "errors", "QuatanimWarning": "errors", "GimbalLockWarning": "errors",
    "RenormalizedWarning": "errors", "LongArcWarning": "errors", "ClampWarning": "errors",
    "IgnoredDataWarning": "errors", "SkinWeightWarning": "errors",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


__getattr__ = lazy_getattr(__name__, _EXPORTS, globals())


def __dir__():
    return __all__
