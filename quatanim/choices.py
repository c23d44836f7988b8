"""Method names and defaults shared by the library and the command line, in one numpy-free module.

:mod:`quatanim.resample` and :mod:`quatanim.reduce` re-export these as their ``METHODS`` and
``DEFAULTS``; the CLI's ``--method`` choices and defaults read them from here, so ``--help`` and
usage errors never import numpy (issue 13) and every default is defined once.
"""

from __future__ import annotations

from typing import Any

#: ``auto``: each track's own interpolation (glTF's STEP, LINEAR, CUBICSPLINE;
#: CSV keys are LINEAR, i.e. slerp); ``slerp``: slerp rotations, straight lines
#: for vectors; ``squad``: squad rotations, C1 cubics for vectors; ``step``: hold.
RESAMPLE_METHODS = ("auto", "slerp", "squad", "step")

#: Defaults of :func:`quatanim.resample.resample_clip`, reused by the ``resample`` command.
RESAMPLE_DEFAULTS: dict[str, Any] = {"method": "auto", "loop": False}

#: Output interpolations of :func:`quatanim.reduce.reduce_clip`.
REDUCE_METHODS = ("slerp", "squad", "cubic")

#: Defaults of the reduction, shared with the ``quatanim reduce`` command.
REDUCE_DEFAULTS: dict[str, Any] = {
    "method": "slerp",
    # Check points per original key interval (including the key itself).
    "samples": 8,
    # Evenly spaced check points inside every kept segment.
    "segment_samples": 8,
    "reference": "auto",
    "distance": None,
    "position_tolerance": None,
    "scale_tolerance": None,
    "quantize": None,
}

#: What ``--columns ROLE=NAME`` may name in a CSV (:mod:`quatanim.io.csv.names`): the key time
#: (or frame number), the node, the quaternion ``w, x, y, z`` (scalar first), translation and scale.
CSV_COLUMN_ROLES = ("time", "frame", "node", "w", "x", "y", "z", "tx", "ty", "tz", "sx", "sy", "sz")
