"""Files in, files out, from a build script: :func:`load`, :func:`save` and one function per command.

Each function does what its ``quatanim`` command does to one file and returns
what the command reports instead of printing it:

================= ============================ =============================================
function          command                      returns
================= ============================ =============================================
:func:`load`      (reads any input)            :class:`~quatanim.track.Asset`
:func:`save`      (writes any output)          the writer's report (a dict for glTF), or None
resample_file     ``quatanim resample``        :class:`~quatanim.batch.FileResult` (``--report``)
reduce_file       ``quatanim reduce``          :class:`~quatanim.reduce.ReduceReport`
convert_file      ``quatanim convert``         :class:`~quatanim.batch.FileResult` (``--report``)
check_file        ``quatanim check``           list of :class:`~quatanim.check.Finding`
inspect_file      ``quatanim inspect``         dict (the ``--json`` document)
diff_files        ``quatanim diff``            :class:`~quatanim.diff.DiffReport`
================= ============================ =============================================

and :func:`quatanim.batch.run` runs any of them over many files. The CLI runs
these same functions (``quatanim resample IN -o OUT`` is :func:`resample_file`),
so a script writes the same bytes and gets the same report as the command.

Arguments have the command's option names (``--input-format`` is
``input_format``, the repeatable ``--animation`` is ``animations``) and its
defaults, defined once in :data:`quatanim.choices.COMMAND_DEFAULTS`. Angles are
radians, or strings with their unit as on the command line (``"0.1deg"``).
Every function that reads keyframes takes the readers' options as the commands
do: ``input_format`` (``"motive"`` for an OptiTrack Motive export), ``columns``
(``--columns``: ``{"w": "QW", "time": "T"}`` or ``"w=QW,time=T"``) and
``frame_rate`` (``--frame-rate``: a CSV of frame numbers is timed
``frame / frame_rate``).
Options that only choose how results are shown (``--json``, ``--report``,
``-q``) are not arguments: the data is returned.

Errors are quatanim's exceptions: :class:`~quatanim.errors.UsageError` for
arguments that cannot go together (before anything is read),
:class:`~quatanim.errors.InputError` for bad input data,
:class:`~quatanim.errors.OutputError` for a failed write. Outputs are written
atomically, as the CLI writes them: a failed call leaves no partial file.
Warnings are Python warnings, subclasses of
:class:`~quatanim.errors.QuatanimWarning`, so ``warnings.catch_warnings()``
and ``python -W error`` treat them as usual.

Importing this module does not import numpy; each function imports what it
needs when it runs.
"""

from __future__ import annotations

import os

from . import choices, usage
from ._feedback import FEEDBACK as _FEEDBACK, feedback as _feedback  # noqa: F401 - the CLI sets it
from .errors import NoMeshError, UsageError
# check and inspect: their per-file work lives beside them (the batch engine runs it too)
from .examine import check_file, inspect_file

__all__ = ["load", "save", "resample_file", "reduce_file", "convert_file", "check_file", "inspect_file",
           "diff_files"]

_RESAMPLE = choices.COMMAND_DEFAULTS["resample"]
_REDUCE = choices.COMMAND_DEFAULTS["reduce"]
_CONVERT = choices.COMMAND_DEFAULTS["convert"]
_DIFF = choices.COMMAND_DEFAULTS["diff"]
_READ = choices.READ_DEFAULTS
_COMPRESS = choices.COMMAND_DEFAULTS["compress"]


def _output_format(output: str, format, formats) -> str:
    from .errors import InputError
    from .io import output_format

    usage.one_of(format, formats, "--format")
    try:
        chosen = output_format(output, format)
    except InputError as error:
        raise UsageError(str(error), ("-o", "--output")) from None
    return usage.one_of(chosen, formats, "--format")


#: The reader options (``--input-format``, ``--columns``, ``--frame-rate``), checked, as the tasks take them.
_reading = usage.reading


def _load(path, reading: dict):
    from .batch.tasks import load_input

    return load_input(os.fspath(path), reading)


def _written(command: str, input: str, output: str, options: dict):
    """Run the command's task (:mod:`quatanim.batch.tasks`) on one file; its record and library summary.

    Warnings are recorded for the record and issued again, so that the caller's filters decide
    (``-W error`` has already raised them as exceptions: the filters stay in force inside).
    """
    import time
    import warnings

    from .batch import tasks
    from .batch.inputs import Job
    from .batch.runner import FileResult

    started = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        counts = tasks.TASKS[command](input, output, options, progress=_FEEDBACK["progress"],
                                      echo=_FEEDBACK["echo"])
    seconds = time.perf_counter() - started
    for item in caught:
        warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)
    summary = counts.pop("_summary", None)
    record = {**counts, "seconds": seconds, "warnings": [tasks._describe_warning(item) for item in caught]}
    name = os.path.basename(input) if input != "-" else "-"
    return FileResult(Job(0, input, name, output), "written", record), summary


def load(path: str, format: str | None = _READ["input_format"], *, columns=_READ["columns"],
         frame_rate: float | None = _READ["frame_rate"]):
    """Read a keyframe file (CSV, OptiTrack Motive CSV, glTF/GLB, BVH, USD) into an :class:`~quatanim.track.Asset`.

    Parameters
    ----------
    path : str or os.PathLike
        The file; ``"-"`` reads standard input (its format sniffed unless ``format`` is given).
    format : {"csv", "motive", "gltf", "glb", "bvh", "usd"}, optional
        Read as this format instead of by the suffix (``--input-format``); a ``.csv`` whose first
        line is a Motive export's (``Format Version,…``) is read as ``"motive"``; ``.usd``,
        ``.usda``, ``.usdc`` and ``.usdz`` are ``"usd"`` (needs ``quatanim[usd]``).
    columns : mapping or str, optional
        CSV: the header name of a role, ``{"w": "QW", "x": "QX"}`` or ``"w=QW,x=QX"``
        (``--columns``; roles in :data:`quatanim.choices.CSV_COLUMN_ROLES`); other columns are
        found by name.
    frame_rate : float, optional
        CSV with a ``frame`` column and no time column: frames per second (``--frame-rate``).

    Returns
    -------
    Asset
        Its clips (animations) of tracks, and the source document (glTF) for a later :func:`save`.

    Raises
    ------
    UsageError
        ``format`` is not one of the input formats, ``columns`` not ``ROLE=NAME`` items, or
        ``frame_rate`` not a finite number > 0.
    OptionError
        The file needs an option it was not given (``frame_rate`` for frame numbers; the CLI's
        exit status 2). An :class:`~quatanim.errors.InputError`.
    InputError
        The file cannot be read or is not valid (``FormatError``: not the format it claims); the
        message names the file and line or glTF element.

    Examples
    --------
    >>> import quatanim
    >>> asset = quatanim.load("samples/walk_cycle.csv")
    >>> clip = asset.clips[0]
    >>> clip.name, clip.tracks[0].path, clip.tracks[0].times.size
    ('walk_cycle', 'rotation', 9)
    """
    return _load(path, _reading(format, columns, frame_rate))


def save(asset, path: str, format: str | None = None, **options):
    """Write ``asset`` to ``path`` atomically (a temporary file renamed into place), as the CLI writes.

    Parameters
    ----------
    asset : Asset
        What to write; a glTF output of an asset read from glTF keeps everything else of that file.
    path : str or os.PathLike
        The output; ``"-"`` writes to standard output.
    format : {"csv", "npy", "json", "gltf", "glb", "usda", "usdc", "usdz"}, optional
        The output format when the suffix does not say it (``.usd`` is ``usdc``).
    **options
        The writer's options: ``overwrite`` (allow ``path`` to be one of ``inputs``), ``inputs``
        (paths that must not be replaced), ``matrices`` (CSV, ``.npy``, ``.json``: 4x4 transforms),
        ``quantize`` and ``compress`` (glTF, as ``reduce --quantize`` and ``--compress``), ``units``
        (USD: the input's length unit, ``"cm"``…; required for BVH).

    Returns
    -------
    dict or None
        What the writer measured (glTF: ``encoder_error``, the largest rotation change of
        ``compress``, radians), else None.

    Raises
    ------
    UsageError
        The format is unknown or cannot be told from the suffix.
    OutputError
        The file cannot be written (nothing is left at ``path``, an existing file is unchanged).
    InputError
        The asset cannot be stored in that format.

    Examples
    --------
    >>> import quatanim
    >>> asset = quatanim.load("samples/walk_cycle.csv")
    >>> quatanim.save(asset, "walk.glb")
    {'encoder_error': 0.0}
    >>> [clip.tracks[0].times.size for clip in quatanim.load("walk.glb").clips]
    [9]
    """
    from . import io

    path = os.fspath(path)
    chosen = _output_format(path, format, tuple(io.WRITERS))
    return io.save(asset, path, chosen, **options)


def resample_file(input: str, output: str, *, fps: float, method: str = _RESAMPLE["method"],
                  start: float | None = _RESAMPLE["start"], end: float | None = _RESAMPLE["end"],
                  loop: bool = _RESAMPLE["loop"], matrices: bool = _RESAMPLE["matrices"],
                  format: str | None = _RESAMPLE["format"], animations=_RESAMPLE["animations"],
                  to: str = _RESAMPLE["to"], tolerance=_RESAMPLE["tolerance"], compress: str | None = _RESAMPLE["compress"],
                  input_format: str | None = _RESAMPLE["input_format"], columns=_RESAMPLE["columns"],
                  frame_rate: float | None = _RESAMPLE["frame_rate"], units: str | None = _RESAMPLE["units"],
                  overwrite: bool = _RESAMPLE["overwrite"]):
    """Resample the keyframes of ``input`` at ``fps`` and write ``output``: ``quatanim resample``.

    Frame times are ``start + k / fps`` (start and end default to the first and last key over
    the tracks resampled; an end more than 1e-9 s off the grid is appended); all tracks of a clip
    share the grid. Clips not named in ``animations`` are written unchanged.

    Parameters
    ----------
    input : str
        A CSV, glTF/GLB, BVH or USD file (``"-"``: standard input, not USD).
    output : str
        ``.csv``, ``.npy``, ``.json``, ``.gltf`` or ``.glb`` (or say ``format``); ``"-"`` is stdout.
    fps : float
        Frames per second, finite and > 0.
    method : {"auto", "slerp", "squad", "step"}
        ``auto``: each track's own interpolation; see :data:`quatanim.choices.RESAMPLE_METHODS`.
    start, end : float, optional
        First and last frame time, seconds.
    loop : bool
        Treat the keys as a cycle (squad takes the end keys' neighbours from the other end).
    matrices : bool
        Write per-frame 4x4 transforms ``T·R·S`` (CSV, ``.npy``, ``.json`` outputs only).
    format : {"csv", "npy", "json", "gltf", "glb"}, optional
        Output format when the suffix does not say.
    animations : sequence of str or int
        Resample only these animations (names or indices); all when empty.
    to : {"linear", "cubic"}
        ``cubic``: glTF CUBICSPLINE keys within ``tolerance`` (:func:`quatanim.reduce.bake_cubic`).
    tolerance : float or str, optional
        With ``to="cubic"``: the largest rotation error, radians or ``"0.1deg"``.
    compress : {"meshopt"}, optional
        glTF output: store the animation data ``EXT_meshopt_compression``-compressed.
    input_format : {"csv", "motive", "gltf", "glb", "bvh", "usd"}, optional
        Read the input as this format instead of by its suffix.
    columns, frame_rate : optional
        The CSV reader's ``--columns`` and ``--frame-rate``, as :func:`load` takes them.
    units : {"m", "cm", "mm", "in", "ft"}, optional
        USD output: the input's length unit (the stage's ``metersPerUnit``); required for BVH.
    overwrite : bool
        Allow ``output`` to be ``input`` (still written atomically).

    Returns
    -------
    FileResult
        The file's record, as ``--report`` writes it (``result.as_dict()``): ``tracks``,
        ``keys_in``, ``frames_out``, ``warnings`` (one line each), ``seconds``; with ``compress``
        also ``result.data["meshopt_error"]`` (radians, measured).

    Raises
    ------
    UsageError
        Arguments that cannot go together (``matrices`` with a glTF output, ``to="cubic"``
        without ``tolerance``…) or out of range; nothing was read.
    InputError
        The input is not valid, or an animation named is not in it.
    OutputError
        The output cannot be written, or is the input without ``overwrite``.

    Examples
    --------
    >>> import quatanim
    >>> result = quatanim.resample_file("samples/walk_cycle.csv", "walk30.csv", fps=30, method="squad")
    >>> result.keys_in, result.frames_out          # 9 keys over 1.1 s -> frames 0, 1/30, ..., 33/30
    (9, 34)
    >>> quatanim.load("walk30.csv").clips[0].tracks[0].times[:3].round(4).tolist()
    [0.0, 0.0333, 0.0667]
    """
    options = {"fps": usage.positive(fps, "--fps", required=True),
               "method": usage.one_of(method, choices.RESAMPLE_METHODS, "--method"),
               "start": usage.finite(start, "--start"), "end": usage.finite(end, "--end"), "loop": bool(loop),
               "matrices": bool(matrices), "animations": _animations(animations),
               "to": usage.one_of(to, choices.RESAMPLE_TO, "--to"),
               "tolerance": usage.angle_option(tolerance, "--tolerance"),
               "format": format, **_reading(input_format, columns, frame_rate),
               "compress": usage.one_of(compress, choices.COMPRESSIONS, "--compress")}
    usage.start_end(options["start"], options["end"])
    input, output = os.fspath(input), os.fspath(output)
    chosen = _output_format(output, format, choices.RESAMPLE_FORMATS)
    usage.resample_output(chosen, matrices=options["matrices"], to=options["to"], tolerance=options["tolerance"],
                          method=options["method"], compress=options["compress"])
    usage.usd_units(chosen, input, options["input_format"], units)
    return _written("resample", input, output, {**options, "format": chosen, "units": units,
                                                "overwrite": bool(overwrite)})[0]


def _animations(animations) -> list:
    if isinstance(animations, (str, int)):
        animations = [animations]
    return [str(item) for item in animations or ()]


def reduce_file(input: str, output: str, *, tolerance, method: str = _REDUCE["method"],
                distance: float | None = _REDUCE["distance"],
                position_tolerance: float | None = _REDUCE["position_tolerance"],
                scale_tolerance: float | None = _REDUCE["scale_tolerance"], quantize: str | None = _REDUCE["quantize"],
                format: str | None = _REDUCE["format"], animations=_REDUCE["animations"],
                compress: str | None = _REDUCE["compress"], error_for=_REDUCE["error_for"],
                shell_for=_REDUCE["shell_for"], input_format: str | None = _REDUCE["input_format"],
                columns=_REDUCE["columns"], frame_rate: float | None = _REDUCE["frame_rate"],
                units: str | None = _REDUCE["units"], overwrite: bool = _REDUCE["overwrite"]):
    """Remove keys of ``input`` while the curve, as played, stays within ``tolerance``: ``quatanim reduce``.

    The bound is checked the way ``output`` will be played (slerp for glTF LINEAR, squad, or
    glTF CUBICSPLINE) against the input's own curves, on a dense grid inside every kept segment.

    Parameters
    ----------
    input : str
        A CSV, glTF/GLB, BVH or USD file.
    output : str
        ``.csv``, ``.json``, ``.gltf`` or ``.glb`` (or say ``format``).
    tolerance : float or str
        The largest rotation error (geodesic angle): radians, or ``"0.1deg"``.
    method : {"slerp", "squad", "cubic"}
        How the output is played; ``cubic`` needs a glTF output, ``squad`` a CSV or JSON one.
    distance : float, optional
        Measure rotation error as the displacement of a point this far (file units) from the joint.
    position_tolerance, scale_tolerance : float, optional
        Largest translation and scale error (file units); lossless without them.
    quantize : {"int16", "int8"}, optional
        glTF: store rotation outputs as normalized integers (the bound includes their error).
    format : {"csv", "json", "gltf", "glb"}, optional
        Output format when the suffix does not say.
    animations : sequence of str or int
        Reduce only these animations; all when empty.
    compress : {"meshopt"}, optional
        glTF: ``EXT_meshopt_compression`` (its error is kept within the tolerance).
    error_for, shell_for : sequence of str or mapping, optional
        With ``distance``: per node, the displacement bound of its chains and the distance beyond a
        chain's end (file units), as ``PATTERN=VALUE`` strings or ``{pattern: value}`` (case-sensitive
        globs on node names, the first match wins; a pattern that matches no node is a UsageError).
    input_format : {"csv", "motive", "gltf", "glb", "bvh", "usd"}, optional
        Read the input as this format instead of by its suffix.
    columns, frame_rate : optional
        The CSV reader's ``--columns`` and ``--frame-rate``, as :func:`load` takes them.
    units : {"m", "cm", "mm", "in", "ft"}, optional
        USD output: the input's length unit (``metersPerUnit``); required for BVH.
    overwrite : bool
        Allow ``output`` to be ``input``.

    Returns
    -------
    ReduceReport
        Keys before and after and the error reached, per channel: ``report.summary()`` is what the
        command prints, ``report.to_dict()`` what its ``--report`` writes (with ``input`` and
        ``output`` added there).

    Raises
    ------
    UsageError
        Arguments that cannot go together (``method="cubic"`` with a CSV output, a tolerance within
        float32's or the quantisation's own error…); nothing was read.
    InputError
        The input is not valid.
    OutputError
        The output cannot be written.

    Examples
    --------
    >>> import quatanim
    >>> report = quatanim.reduce_file("samples/rig.glb", "rig_small.glb", tolerance="0.5deg")
    >>> report.keys_after < report.keys_before
    True
    >>> import math
    >>> bool(report.max_error() <= math.radians(0.5))
    True
    """
    tolerance = usage.angle_option(tolerance, "--tolerance", required=True)
    options = {"tolerance": tolerance, "method": usage.one_of(method, choices.REDUCE_METHODS, "--method"),
               "distance": usage.positive(distance, "--distance"),
               "position_tolerance": usage.positive(position_tolerance, "--position-tolerance"),
               "scale_tolerance": usage.positive(scale_tolerance, "--scale-tolerance"),
               "quantize": usage.one_of(quantize, choices.QUANTIZATIONS, "--quantize"),
               "animations": _animations(animations), "format": format,
               **_reading(input_format, columns, frame_rate),
               "compress": usage.one_of(compress, choices.COMPRESSIONS, "--compress"),
               "error_for": usage.node_values(error_for, "--error-for"),
               "shell_for": usage.node_values(shell_for, "--shell-for")}
    input, output = os.fspath(input), os.fspath(output)
    usage.node_bounds_need_distance(options["distance"], options["error_for"], options["shell_for"])
    usage.reduce_quantize(options["quantize"], tolerance)
    chosen = _output_format(output, format, choices.REDUCE_FORMATS)
    usage.reduce_output(chosen, method=options["method"], quantize=options["quantize"], tolerance=tolerance,
                        compress=options["compress"])
    usage.usd_units(chosen, input, options["input_format"], units)
    return _written("reduce", input, output, {**options, "format": chosen, "units": units,
                                              "overwrite": bool(overwrite)})[1]


def convert_file(input: str, output: str, conversion: str, *, order: str | None = _CONVERT["order"],
                 degrees: bool = _CONVERT["degrees"], continuous: bool = _CONVERT["continuous"],
                 columns=_CONVERT["columns"], overwrite: bool = _CONVERT["overwrite"]):
    """Convert a CSV table between Euler angles, quaternions and matrices: ``quatanim convert``.

    Columns are found by name (``w,x,y,z``; ``m00``…``m22`` or ``m00``…``m33``; Euler angles
    are the three numeric columns besides ``time`` and ``node``); ``time`` and ``node`` are
    passed through. ``quat-to-euler`` and ``quat-to-matrix`` also read the rotation tracks of
    ``.bvh``, ``.gltf`` and ``.glb`` files, as rows ``[animation,]node,time``.

    Parameters
    ----------
    input : str
        The table (``"-"``: standard input).
    output : str
        The CSV written (``"-"``: standard output).
    conversion : {"euler-to-quat", "quat-to-euler", "matrix-to-quat", "quat-to-matrix"}
        The subcommand.
    order : str, optional
        Euler sequence as scipy spells it (``"ZYX"`` intrinsic, ``"xyz"`` extrinsic); required by
        the two Euler conversions.
    degrees : bool
        Euler angles in degrees (else radians), as ``--degrees/--radians``.
    continuous : bool
        ``quat-to-euler``: unwrap each angle along the rows of a node (``--continuous``).
    columns : mapping or str, optional
        ``quat-to-euler`` and ``quat-to-matrix``: the header names of the quaternion (and
        translation, scale, time, node) columns, as :func:`load` takes them (``--columns``).
    overwrite : bool
        Allow ``output`` to be ``input``.

    Returns
    -------
    FileResult
        The file's record, as ``--report`` writes it: ``tracks`` (nodes), ``keys_in`` and
        ``keys_out`` (rows), ``warnings``.

    Raises
    ------
    UsageError
        An unknown conversion, an Euler conversion without a valid ``order``, or ``columns`` for a
        conversion that does not read quaternions.
    InputError
        The table's columns or values are not what the conversion reads.
    OutputError
        The output cannot be written.

    Examples
    --------
    >>> import quatanim
    >>> result = quatanim.convert_file("samples/walk_cycle.csv", "angles.csv", "quat-to-euler", order="ZYX")
    >>> result.keys_out
    9
    >>> open("angles.csv").readline().strip()
    'time,angle1,angle2,angle3'
    """
    usage.one_of(conversion, choices.CONVERSIONS, "conversion")
    if conversion is None:
        raise UsageError(f"expected a conversion, one of {', '.join(choices.CONVERSIONS)}", ("conversion",))
    options: dict = {"conversion": conversion}
    if "euler" in conversion:
        if order is None:
            raise UsageError(f"{conversion} needs --order (an Euler sequence such as ZYX)", ("--order",))
        options.update(order=usage.euler_order(order), degrees=bool(degrees))
        if conversion == "quat-to-euler":
            options["continuous"] = bool(continuous)
    columns = usage.columns(columns)
    if columns is not None:
        if not conversion.startswith("quat-to-"):
            raise UsageError(f"--columns names quaternion columns; {conversion} reads none (its columns are "
                             "found by name)", ("--columns",))
        options["columns"] = columns
    return _written("convert", os.fspath(input), os.fspath(output), {**options, "overwrite": bool(overwrite)})[0]


def diff_files(a: str, b: str, *, fps: float | None = _DIFF["fps"], distance: float | None = _DIFF["distance"],
               shell: float | None = _DIFF["shell"], player: str = _DIFF["player"], skin: bool = _DIFF["skin"],
               input_format: str | None = _DIFF["input_format"], columns=_DIFF["columns"],
               frame_rate: float | None = _DIFF["frame_rate"]):
    """Compare ``a`` and ``b`` channel by channel, each played with its own interpolation: ``quatanim diff``.

    Parameters
    ----------
    a, b : str
        CSV, glTF/GLB, BVH or USD files.
    fps : float, optional
        Compare at ``start + k / fps``; by default at every key time of either file and the
        midpoints between them.
    distance : float, optional
        Measure rotations as the displacement of a point this far beyond the end of each joint's
        chain (file units), as ``reduce --distance`` does.
    shell : float, optional
        Also compare every node in world space (``--shell``): the largest displacement of a point
        this far from the joint (file units), per node, in ``report.world``; the ``failures``
        gate then holds its largest to ``tolerance_distance``.
    player : {"normalised", "three", "both"}
        How ``shell`` and ``skin`` play both files (``--player``): the glTF specification (unit
        quaternions slerped), three.js r187 (quaternions as decoded), or ``both`` (each error the
        larger; each node of ``report.world`` names the player that gave its largest).
    skin : bool
        Also draw every vertex of every mesh (skinned or rigid) with both files' animations
        (``--skin``): per mesh the largest displacement, in ``report.skin``; the gate then holds
        ``report.skin_max`` to ``tolerance_distance``.
    input_format : {"csv", "motive", "gltf", "glb", "bvh"}, optional
        Read both inputs as this format instead of by their suffixes.
    columns, frame_rate : optional
        The CSV reader's ``--columns`` and ``--frame-rate`` (for both), as :func:`load` takes them.

    Returns
    -------
    DiffReport
        ``report.to_dict()`` is the ``diff --json`` document; ``report.format_table()`` the table
        the command prints; ``report.failures(tolerance, tolerance_distance, allow_missing)`` the
        reasons the ``--tolerance`` gate fails (empty when it passes).

    Raises
    ------
    UsageError
        ``fps``, ``distance`` or ``shell`` is not a finite number > 0, ``player`` is not one of the
        players (or a reader option is out of range).
    InputError
        A file cannot be read or is not valid.

    Examples
    --------
    >>> import quatanim
    >>> quatanim.resample_file("samples/rig.glb", "rig60.glb", fps=60).frames_out > 0
    True
    >>> report = quatanim.diff_files("samples/rig.glb", "rig60.glb")
    >>> import math
    >>> report.failures(tolerance=math.radians(1.0))   # within 1° everywhere: the gate passes
    []
    >>> len(report.failures(tolerance=math.radians(0.01)))  # not within 0.01°: between the frames
    5
    """
    from .diff import diff_assets

    fps, distance = usage.positive(fps, "--fps"), usage.positive(distance, "--distance")
    shell = usage.positive(shell, "--shell")
    player = usage.one_of(player, choices.DIFF_PLAYERS, "--player")
    reading = _reading(input_format, columns, frame_rate)
    return diff_assets(_load(a, reading), _load(b, reading), fps=fps, distance=distance, shell=shell, player=player,
                       skin=bool(skin))


def compress_file(input: str, output: str, *, error: float, shell: float | None = _COMPRESS["shell"],
                  meshopt: bool = _COMPRESS["meshopt"], animations=_COMPRESS["animations"],
                  format: str | None = _COMPRESS["format"], error_for=_COMPRESS["error_for"],
                  shell_for=_COMPRESS["shell_for"], input_format: str | None = _COMPRESS["input_format"],
                  columns=_COMPRESS["columns"], frame_rate: float | None = _COMPRESS["frame_rate"],
                  overwrite: bool = _COMPRESS["overwrite"]):
    """Write the smallest glTF animation of ``input`` within a world-space bound: ``quatanim compress``.

    Every node's (and BVH End Site's) world transform, as a viewer plays ``output``, stays within
    ``error`` of the input's at a shell of radius ``shell`` around the joint, at and between keys
    (:mod:`quatanim.compress`); measured again on the file as written.

    Parameters
    ----------
    input : str
        glTF/GLB, BVH or CSV.
    output : str
        The ``.glb`` or ``.gltf`` written (atomically).
    error : float
        The bound, file units (glTF: metres; 0.0001 is ACL's 0.01 cm).
    shell : float or "skin", optional
        Shell radius, file units: 0.03 for glTF input when not given; required for BVH and CSV.
        ``"skin"``: each node's radius from the meshes the file draws (the farthest vertex it moves,
        :func:`quatanim.skinning.skin_bounds`), so that every drawn vertex stays within ``error``.
    meshopt : bool
        EXT_meshopt_compression (``--no-meshopt`` is False: quantisation only).
    animations : sequence of str or int
        The animations to compress (default all).
    format : {"glb", "gltf"}, optional
        Output format when the suffix does not say.
    error_for, shell_for : sequence of str or mapping, optional
        Per node, the bound and the shell radius (file units), as ``PATTERN=VALUE`` strings or
        ``{pattern: value}`` (case-sensitive globs on node names, the first match wins; a pattern that
        matches no node is a UsageError). With ``shell="skin"``, ``shell_for`` replaces a node's radius.
    input_format, columns, frame_rate : optional
        Reader options, as :func:`load` takes them.
    overwrite : bool
        Allow ``output`` to be ``input``.

    Returns
    -------
    CompressReport
        ``report.summary()`` is the line the command prints, ``report.to_dict()`` the measured sizes
        and errors its ``--report`` record carries.

    Raises
    ------
    UsageError
        ``error`` or ``shell`` not a finite number > 0, ``shell`` missing for BVH, a non-glTF output;
        nothing was read.
    InputError
        The input is not valid, has no animation, or is a CSV without ``shell``.
    OutputError
        The output cannot be written.

    Examples
    --------
    >>> import quatanim
    >>> report = quatanim.compress_file("samples/rig.glb", "rig_web.glb", error=0.0001)
    >>> bool(report.max_error <= 0.0001), report.bytes_out < report.bytes_in
    (True, True)
    """
    error = usage.positive(error, "--error")
    if error is None:
        raise UsageError("expected `error`: the world-space bound (file units)")
    shell = usage.shell_option(shell)
    input, output = os.fspath(input), os.fspath(output)
    reading = _reading(input_format, columns, frame_rate)
    kind = reading.get("input_format") or os.path.splitext(input)[1].lower().lstrip(".")
    if shell == usage.SKIN_SHELL and kind in ("bvh", "csv", "motive"):
        raise NoMeshError(input)
    if shell is None and kind == "bvh":
        raise UsageError(f"{input}: a BVH file's length units are unknown; --shell D is required (the shell radius "
                         "in the file's units; glTF defaults to 0.03 m)")
    chosen = _output_format(output, format, ("gltf", "glb"))
    options = {"error": error, "shell": shell, "meshopt": bool(meshopt), "animations": _animations(animations),
               "format": chosen, **reading, "overwrite": bool(overwrite),
               "error_for": usage.node_values(error_for, "--error-for"),
               "shell_for": usage.node_values(shell_for, "--shell-for")}
    return _written("compress", input, output, options)[1]
