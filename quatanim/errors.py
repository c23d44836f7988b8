"""Exception and warning types raised by quatanim.

Every error a user can cause is a :class:`QuatanimError`. Data errors are also
``ValueError`` so that generic callers can catch them the usual way. The CLI
prints ``Error: <message>`` for any of them and exits with status 1.

Messages say *where* (file and row/column, or a glTF path such as
``animations[0].samplers[2].output``), *what* was wrong and *what was
expected*: ``walk.csv:17: column 'w' is not a number ('abc'); expected a
decimal number``.
"""

from __future__ import annotations


class QuatanimError(Exception):
    """Base class for every error quatanim raises on purpose.

    Catch it to handle anything a user's data or arguments can cause; its message is the one
    line the CLI prints after ``Error:``.

    Examples
    --------
    >>> import quatanim
    >>> try:
    ...     quatanim.load("samples/missing.csv")
    ... except quatanim.QuatanimError as error:
    ...     print(error)
    samples/missing.csv: cannot read: no such file or directory; expected an existing, readable CSV file
    """


class InputError(QuatanimError, ValueError):
    """Input data (an array, a CSV cell, a glTF element) is invalid.

    Parameters
    ----------
    message : str
        What was wrong and what was expected.
    where : str, optional
        The location, e.g. ``"walk.csv:17"`` or ``"animations[0].samplers[2]"``.
        It is prefixed to the message as ``"<where>: "``.

    Examples
    --------
    >>> error = InputError("column 'w' is not a number ('abc'); expected a decimal number", "walk.csv:17")
    >>> str(error), error.where, isinstance(error, ValueError)
    ("walk.csv:17: column 'w' is not a number ('abc'); expected a decimal number", 'walk.csv:17', True)
    """

    def __init__(self, message: str, where: str | None = None):
        self.where = where
        self.reason = message
        super().__init__(f"{where}: {message}" if where else message)


class OptionError(InputError):
    """The input needs an option it was not given, e.g. ``--frame-rate`` for a CSV whose times are frame numbers.

    An :class:`InputError` located at the file (``keys.csv:1: …``) whose message names the
    option; the CLI reports it as a usage error (exit status 2).
    """


class FormatError(InputError):
    """A file is not in the format it claims to be (bad magic, truncated, invalid JSON).

    Examples
    --------
    >>> import quatanim
    >>> with open("not_a.glb", "wb") as stream:
    ...     _ = stream.write(b"hello, world")
    >>> quatanim.load("not_a.glb")
    Traceback (most recent call last):
    ...
    quatanim.errors.FormatError: not_a.glb: GLB header: ...
    """


class UsageError(QuatanimError, ValueError):
    """Arguments that cannot go together or are out of range (the CLI's usage errors, exit status 2).

    Raised by :mod:`quatanim.api` before anything is read or written. The message names options
    as the command line does (``--to cubic needs --tolerance …``); ``options`` lists them.

    Parameters
    ----------
    message : str
        What was wrong and what was expected.
    options : tuple of str, optional
        The options concerned, e.g. ``("--tolerance",)``.

    Examples
    --------
    >>> import quatanim
    >>> quatanim.resample_file("samples/rig.glb", "rig.glb", fps=30, matrices=True)
    Traceback (most recent call last):
    ...
    quatanim.errors.UsageError: --matrices writes per-frame 4x4 transforms to CSV, .npy or .json; ...
    """

    def __init__(self, message: str, options: tuple = ()):
        self.options = tuple(options)
        super().__init__(message)


class NoMeshError(UsageError):
    """``--shell skin`` on a file that draws no mesh (a usage error, exit status 2).

    Raised before anything is written: the radii of ``--shell skin`` come from the meshes the file
    draws, so a BVH, a CSV or an animation-only glTF has none to give.

    Examples
    --------
    >>> print(NoMeshError("walk.bvh"))  # doctest: +ELLIPSIS
    walk.bvh: --shell skin takes each joint's radius from the meshes the file draws, and this file has none ...
    """

    def __init__(self, path, option: str = "--shell"):
        super().__init__(f"{path}: {option} skin takes each joint's radius from the meshes the file draws, and this "
                         "file has none (no node with a mesh: a BVH, a CSV or an animation-only glTF); give a length, "
                         f"e.g. {option} 0.03", (option,))


class OutputError(QuatanimError, OSError):
    """An output could not be written (permission, full device, missing directory).

    Nothing is left at the output's path: outputs are written to a temporary file and renamed.

    Examples
    --------
    >>> import quatanim
    >>> asset = quatanim.load("samples/walk_cycle.csv")
    >>> quatanim.save(asset, "no/such/folder/walk.csv")
    Traceback (most recent call last):
    ...
    quatanim.errors.OutputError: no/such/folder/walk.csv: cannot write: ...
    """


class DependencyError(QuatanimError):
    """An optional part of quatanim is needed and its extra is not installed (``usd-core`` for USD).

    The message names the ``pip install`` that provides it; the CLI prints it as one
    ``Error:`` line (exit status 1).

    Examples
    --------
    >>> str(DependencyError("shot.usda: reading USD needs usd-core; expected pip install 'quatanim[usd]'"))
    "shot.usda: reading USD needs usd-core; expected pip install 'quatanim[usd]'"
    """


class QuatanimWarning(UserWarning):
    """Base class of quatanim's warnings; ``--strict`` turns them into errors, ``-q`` hides them.

    Every warning quatanim issues is a subclass, issued with :func:`warnings.warn`, so the usual
    filters apply: ``warnings.simplefilter("error", quatanim.QuatanimWarning)`` makes them
    exceptions (as ``--strict`` does), ``python -W error`` too (``-W error::UserWarning`` for
    them and other user warnings only: ``-W`` cannot name a class outside the standard library).

    Examples
    --------
    >>> import warnings, quatanim
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always", quatanim.QuatanimWarning)
    ...     frames = quatanim.resample_file("samples/walk_cycle.csv", "walk.csv", fps=10, start=-1.0)
    >>> [type(w.message).__name__ for w in caught]
    ['ClampWarning']
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("error", quatanim.QuatanimWarning)
    ...     quatanim.resample_file("samples/walk_cycle.csv", "walk.csv", fps=10, start=-1.0)
    Traceback (most recent call last):
    ...
    quatanim.errors.ClampWarning: clip 'walk_cycle': the range [-1, 1.1] s reaches outside the keys [0, 1.1] s; ...
    """


class GimbalLockWarning(QuatanimWarning):
    """An Euler decomposition is at (or within 1e-7 rad of) gimbal lock.

    The first and third angles are then not determined separately; quatanim sets the third to 0
    (or continues it from the previous row with ``continuous=True``).

    Examples
    --------
    >>> import warnings, quatanim
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     angles = quatanim.to_euler(quatanim.from_euler([0, 90, 0], "ZYX", degrees=True), "ZYX")
    >>> caught[0].category.__name__
    'GimbalLockWarning'
    """


class RenormalizedWarning(QuatanimWarning):
    """Input quaternions or matrices were not unit / orthonormal and were corrected.

    Examples
    --------
    >>> import warnings, quatanim
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     curve = quatanim.Slerp([0.0, 1.0], [[2.0, 0, 0, 0], [1.0, 0, 0, 0]])
    >>> caught[0].category.__name__
    'RenormalizedWarning'
    """


class LongArcWarning(QuatanimWarning):
    """Consecutive keys are 180 degrees (or more) apart, so the direction of travel is a choice.

    Examples
    --------
    >>> import warnings, quatanim
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     curve = quatanim.Slerp([0.0, 1.0], [[1.0, 0, 0, 0], [0.0, 0, 0, 1.0]])  # a half turn about z
    >>> caught[0].category.__name__
    'LongArcWarning'
    """


class ClampWarning(QuatanimWarning):
    """A requested time range reaches outside the key range and was clamped.

    The first or last key is held there, as glTF players do.

    Examples
    --------
    >>> import warnings, quatanim
    >>> clip = quatanim.load("samples/walk_cycle.csv").clips[0]
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     frames = quatanim.resample_clip(clip, 30, end=2.0)
    >>> caught[0].category.__name__, frames.time_range
    ('ClampWarning', (0.0, 2.0))
    """


class SkinWeightWarning(QuatanimWarning):
    """A skinned vertex's weights do not sum to 1 within 2e-3 (:data:`quatanim.skinning.WEIGHT_SUM_TOLERANCE`).

    glTF requires them to; the skin bound of ``compress --shell skin`` then uses the actual sum
    (:func:`quatanim.skinning.skin_bounds`).

    Examples
    --------
    >>> import warnings, numpy as np
    >>> from quatanim.skeleton import Skeleton
    >>> from quatanim.skinning import Mesh, skin_bounds
    >>> skeleton = Skeleton(["bone"], [-1], [[0.0, 0.0, 0.0]])
    >>> mesh = Mesh("m", "bone", np.array([[1.0, 0, 0]]), joints=["bone"], inverse_binds=np.eye(4)[None],
    ...             influences=np.array([[0]]), weights=np.array([[1.2]]))
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     bounds = skin_bounds(skeleton, [mesh])
    >>> caught[0].category.__name__, round(bounds.shares["bone"], 4)
    ('SkinWeightWarning', 0.8333)
    """


class IgnoredDataWarning(QuatanimWarning):
    """Input data that quatanim does not use (unknown columns, extension channels) was kept or skipped.

    Examples
    --------
    >>> import warnings, quatanim
    >>> with open("extra.csv", "w") as stream:
    ...     _ = stream.write("time,w,x,y,z,comment\\n0,1,0,0,0,7\\n1,1,0,0,0,8\\n")
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     asset = quatanim.load("extra.csv")
    >>> caught[0].category.__name__, str(caught[0].message)
    ('IgnoredDataWarning', "extra.csv:1: ignoring column 'comment'; quatanim reads ...")
    """
