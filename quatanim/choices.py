"""Method names and defaults shared by the library and the command line, in one numpy-free module.

:mod:`quatanim.resample` and :mod:`quatanim.reduce` re-export these as their ``METHODS`` and
``DEFAULTS``; the CLI's ``--method`` choices and defaults read them from here, so ``--help`` and
usage errors never import numpy (issue 13) and every default is defined once.
"""

from __future__ import annotations

import math
from typing import Any

#: ``auto``: each track's own interpolation (glTF's STEP, LINEAR, CUBICSPLINE;
#: CSV keys are LINEAR, i.e. slerp); ``slerp``: slerp rotations, straight lines
#: for vectors; ``squad``: squad rotations, C1 cubics for vectors; ``step``: hold.
RESAMPLE_METHODS = ("auto", "slerp", "squad", "step")

#: Defaults of :func:`quatanim.resample.resample_clip`, reused by the ``resample`` command.
RESAMPLE_DEFAULTS: dict[str, Any] = {"method": "auto", "loop": False}

#: How a file is played (:mod:`quatanim.skeleton`'s ``player``): ``normalised`` as the glTF
#: specification says (slerp of unit quaternions: Babylon.js, Blender, gltfpack's viewer);
#: ``three`` as three.js r187 does (its ``slerpFlat`` normalises only nearly equal keys, and
#: ``Matrix4.compose`` uses the quaternion as decoded, so a key of norm ``s`` scales and shears).
PLAYERS = ("normalised", "three")
#: The player of the library's functions when none is named.
DEFAULT_PLAYER = "normalised"
#: ``diff --player``: one player, or ``both`` (each error the larger of the two).
DIFF_PLAYERS = (*PLAYERS, "both")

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

#: Output formats of ``quatanim resample`` / :func:`quatanim.resample_file` (``format``).
RESAMPLE_FORMATS = ("csv", "npy", "json", "gltf", "glb", "usda", "usdc", "usdz")
#: Output formats of ``quatanim reduce`` / :func:`quatanim.reduce_file`.
REDUCE_FORMATS = ("csv", "json", "gltf", "glb", "usda", "usdc", "usdz")
#: Formats an input can be read as (``--input-format``, ``input_format=``); ``motive`` is an
#: OptiTrack Motive CSV export (:mod:`quatanim.io.motive`).
INPUT_FORMATS = ("csv", "motive", "gltf", "glb", "bvh", "usd")
#: USD output formats (``quatanim.io.usd``): ASCII, binary crate (also ``.usd``), zipped package.
USD_FORMATS = ("usda", "usdc", "usdz")
#: ``--units``: the length unit of a BVH (or CSV) input, for a USD output's ``metersPerUnit``.
LENGTH_UNITS = ("m", "cm", "mm", "in", "ft")
#: ``resample --to``: LINEAR/STEP frames, or glTF CUBICSPLINE keys within a tolerance.
RESAMPLE_TO = ("linear", "cubic")
#: ``--compress``: glTF buffer view compression.
COMPRESSIONS = ("meshopt",)
#: ``reduce --quantize``: glTF rotation outputs as normalized integers.
QUANTIZATIONS = ("int16", "int8")
#: ``quatanim convert`` subcommands / :func:`quatanim.convert_file` ``conversion``.
CONVERSIONS = ("euler-to-quat", "quat-to-euler", "matrix-to-quat", "quat-to-matrix")

#: What ``--columns ROLE=NAME`` may name in a CSV (:mod:`quatanim.io.csv.names`): the key time
#: (or frame number), the node, the quaternion ``w, x, y, z`` (scalar first), translation and scale.
CSV_COLUMN_ROLES = ("time", "frame", "node", "w", "x", "y", "z", "tx", "ty", "tz", "sx", "sy", "sz")

#: Defaults of the reading options of every command that reads keyframe files (``--input-format``,
#: ``--columns``, ``--frame-rate``; :func:`quatanim.cli.options.input_format_option`): ``columns``
#: maps a role of :data:`CSV_COLUMN_ROLES` to a header name, ``frame_rate`` turns a CSV's frame
#: numbers into times (``frame / frame_rate``).
READ_DEFAULTS: dict[str, Any] = {"input_format": None, "columns": None, "frame_rate": None}

#: Defaults of every option of the file commands that is not required, by command: the CLI's
#: options and the keyword arguments of :mod:`quatanim.api` (``resample_file``…) read them here,
#: and ``tests/test_api.py`` checks that both say the same. Angles are radians.
COMMAND_DEFAULTS: dict[str, dict[str, Any]] = {
    "resample": {"method": RESAMPLE_DEFAULTS["method"], "start": None, "end": None, "loop": RESAMPLE_DEFAULTS["loop"],
                 "matrices": False, "format": None, "animations": (), "to": "linear", "tolerance": None,
                 "compress": None, "units": None, **READ_DEFAULTS, "overwrite": False},
    "reduce": {"method": REDUCE_DEFAULTS["method"], "distance": REDUCE_DEFAULTS["distance"],
               "position_tolerance": REDUCE_DEFAULTS["position_tolerance"],
               "scale_tolerance": REDUCE_DEFAULTS["scale_tolerance"], "quantize": REDUCE_DEFAULTS["quantize"],
               "format": None, "animations": (), "compress": None, "units": None, "error_for": (), "shell_for": (),
               **READ_DEFAULTS, "overwrite": False},
    # --columns: quat-to-euler and quat-to-matrix (the CSV tables whose quaternion columns are found by name)
    "convert": {"order": None, "degrees": True, "continuous": True, "columns": READ_DEFAULTS["columns"],
                "overwrite": False},
    # quatanim.check.DEFAULTS["max_step"]: a half turn, whose direction of travel is a coin toss
    "check": {"max_step": math.pi, **READ_DEFAULTS},
    # quatanim.inspect.UNIT_TOLERANCE
    "inspect": {"unit_tolerance": 1e-3, **READ_DEFAULTS},
    # quatanim.diff.DEFAULTS
    "diff": {"fps": None, "distance": None, "shell": None, "player": "both", "skin": False, **READ_DEFAULTS},
    # quatanim.compress.DEFAULTS: the shell is 0.03 for glTF input when not given (required for BVH)
    # shell: a length, or "skin" (each node's radius from the meshes); error_for / shell_for: per-node bounds
    "compress": {"shell": None, "meshopt": True, "animations": (), "format": None, "error_for": (), "shell_for": (),
                 **READ_DEFAULTS, "overwrite": False},
}

#: ``compress --shell skin``: each node's radius from the meshes the file draws.
SKIN_SHELL = "skin"
