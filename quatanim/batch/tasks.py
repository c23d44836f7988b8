"""The work of each command on one file: the same in the CLI, in worker processes and on Dask workers.

Every function here takes ``(input, output, options)`` and returns a small
dict of counts for the report (``tracks``, ``keys_in``, ``frames_out`` or
``keys_out``, and for ``check``/``inspect`` the findings or the summary).
It imports only what its command needs, inside the function, so that a
worker resampling CSV files never loads pygltflib or scipy.

``progress`` (a CLI progress bar factory) and ``echo`` (a line printer for
messages on stderr) are given by the CLI for a single file; worker runs pass
neither, and the report carries what a user needs.

:func:`run_chunk` runs a list of files in a worker and returns one record per
file; it never raises for a file's error, so one bad file never costs the
others of its chunk.
"""

from __future__ import annotations

import os
import time

from .. import choices

#: Test-only hook: when this environment variable names a file ``MARKER`` and ``MARKER.arm`` exists,
#: the first task (in any process) to create ``MARKER.claim`` writes its process id into ``MARKER.pid``
#: and turns on :mod:`quatanim.io.atomic`'s mid-write pause for its output (which writes the
#: temporary file's path into ``MARKER`` and waits), so that a test can kill the worker process
#: while a partial output exists. Later tasks find the claim taken and do not pause.
TEST_PAUSE_VARIABLE = "QUATANIM_TEST_BATCH_PAUSE"
#: Set in a worker process that was told to stop (SIGINT/SIGTERM): it starts no further file.
STOPPING = False


def reading_options(options: dict) -> dict:
    """The reader options among a command's ``options``: ``input_format``, ``columns``, ``frame_rate``
    (``--input-format``, ``--columns``, ``--frame-rate``; :data:`quatanim.choices.READ_DEFAULTS`)."""
    return {name: options.get(name, default) for name, default in choices.READ_DEFAULTS.items()}


def load_input(input: str, options: dict):
    """:func:`quatanim.io.load` with the reader options a command was given (:func:`reading_options`)."""
    from .. import io

    reading = reading_options(options)
    return io.load(input, reading.pop("input_format"), **reading)


def resample_file(input: str, output: str, options: dict, *, progress=None, echo=None) -> dict:
    """``quatanim resample`` of one file: read, resample the chosen clips, write ``output``."""
    import math
    from dataclasses import replace

    from .. import io
    from ..resample import resample_clip
    from ..track import select_clips

    fps, method, loop = options["fps"], options.get("method", "auto"), options.get("loop", False)
    start, end = options.get("start"), options.get("end")
    to, tolerance = options.get("to", "linear"), options.get("tolerance")
    asset = load_input(input, options)
    clips = list(asset.clips)
    chosen = select_clips(asset, options.get("animations") or ())
    tracks = keys_in = frames_out = 0
    for index in progress(chosen, "Resampling") if progress else chosen:
        tracks += len(clips[index].tracks)
        keys_in += sum(int(track.times.size) for track in clips[index].tracks)
        if to == "cubic":
            from ..reduce import bake_cubic

            frames, report = bake_cubic(clips[index], tolerance, fps, method if method in ("slerp", "squad")
                                        else "auto", start=start, end=end, loop=loop, float32=True)
            if echo is not None:
                channels = sum(c.reduced for c in report.channels)
                echo(f"{clips[index].name}: {channels} channel(s) x {report.settings['frames']} frames baked "
                     f"into {report.keys_after} CUBICSPLINE keys; max rotation error "
                     f"{math.degrees(report.max_error()):.4g}°")
            frames_out += int(report.settings["frames"])
        else:
            frames = resample_clip(clips[index], fps, method=method, start=start, end=end, loop=loop)
            frames_out += int(frames.tracks[0].times.size) if frames.tracks else 0
        meta = {**frames.meta, "resampled": True, "index": index, "fps": fps, "method": method, "loop": loop}
        clips[index] = replace(frames, meta=meta)
    written = io.save(replace(asset, clips=clips), output, options.get("format"),
                      matrices=options.get("matrices", False), overwrite=options.get("overwrite", False),
                      inputs=[input], compress=options.get("compress"), **_units(options))
    record = {"tracks": tracks, "keys_in": keys_in, "frames_out": frames_out, "resources": _resources(asset)}
    return {**record, **_compression(options, written, echo)}


def _units(options: dict) -> dict:
    """``units`` (``--units``, for a USD output's metersPerUnit) when given: the other writers take no such option."""
    return {"units": options["units"]} if options.get("units") else {}


def _compression(options: dict, written, echo, bound: float | None = None) -> dict:
    """The measured error of ``--compress meshopt`` for the record, and its line on stderr."""
    if not options.get("compress") or not isinstance(written, dict):
        return {}
    import math

    error = written.get("encoder_error", 0.0)
    if echo is not None:
        line = (f"meshopt: rotation keys moved by at most {math.degrees(error):.3g}° (measured) by the QUATERNION "
                "filter (16 bits)")
        if bound is not None:
            line += f"; with the reduction's error, within {math.degrees(bound + error):.4g}° of the input"
        echo(line)
    return {"meshopt_error": error}


def _resources(asset) -> list:
    """Other files the reader used (a ``.gltf``'s external buffers), which the output depends on too."""
    return [os.path.abspath(path) for path in getattr(asset.source, "resources", ())]


def node_rules(asset, options: dict, names=None) -> tuple[dict, dict]:
    """``--error-for`` / ``--shell-for`` patterns resolved to ``{node: value}`` on ``asset``'s node names
    (:func:`quatanim.usage.per_node`: a pattern that matches no node is a usage error)."""
    from .. import usage

    if not options.get("error_for") and not options.get("shell_for"):
        return {}, {}
    if names is None:
        from ..skeleton import skeleton_of

        skeleton = skeleton_of(asset)
        names = skeleton.names if skeleton is not None else sorted({t.target for c in asset.clips for t in c.tracks})
    return (usage.per_node(usage.node_values(options.get("error_for"), "--error-for"), names, "--error-for"),
            usage.per_node(usage.node_values(options.get("shell_for"), "--shell-for"), names, "--shell-for"))


def reduce_file(input: str, output: str, options: dict, *, progress=None, echo=None) -> dict:
    """``quatanim reduce`` of one file; the record carries the reduction summary (``reduce``)."""
    from dataclasses import replace

    from .. import io
    from ..reduce import reduce_asset

    fmt = io.output_format(output, options.get("format"))
    gltf = fmt in ("gltf", "glb")
    stored32 = gltf or fmt in choices.USD_FORMATS  # float32 keys (USD: translations float3, rotations quatf)
    asset = load_input(input, options)
    tolerance, quantize, storage_error = options["tolerance"], options.get("quantize"), 0.0
    if options.get("compress") and quantize != "int8":
        # The QUATERNION filter stores the keys (as normalized SHORT) and may move each by up to
        # MESHOPT_ROTATION_ERROR, and a player that does not normalise (three.js) by MESHOPT_NORM_ERROR
        # more: the reduction keeps that much of every joint's bound free for it (with --distance, of
        # each joint's share of its chains' budget; a joint whose share cannot hold it stays float32).
        from ..io.gltf.writer import MESHOPT_NORM_ERROR, MESHOPT_ROTATION_ERROR

        quantize, storage_error = None, MESHOPT_ROTATION_ERROR + MESHOPT_NORM_ERROR
    error_for, shell_for = node_rules(asset, options)
    reduced, summary = reduce_asset(
        asset, tolerance, options.get("method", "slerp"), animations=options.get("animations") or (),
        distance=options.get("distance"), position_tolerance=options.get("position_tolerance"),
        scale_tolerance=options.get("scale_tolerance"), quantize=quantize, float32=stored32,
        shared_keys=not gltf, progress=progress, storage_error=storage_error, error_for=error_for or None,
        shell_for=shell_for or None,
    )
    if not gltf:  # a CSV / JSON output holds the reduced clips only
        reduced = replace(reduced, clips=[clip for clip in reduced.clips if clip.meta.get("reduced")])
    written = io.save(reduced, output, fmt, overwrite=options.get("overwrite", False), inputs=[input],
                      quantize=options.get("quantize"), compress=options.get("compress"), **_units(options))
    return {"tracks": len(summary.channels), "keys_in": summary.keys_before, "keys_out": summary.keys_after,
            "reduce": summary.to_dict(), "_summary": summary, "resources": _resources(asset),
            **_compression(options, written, echo, summary.max_error())}


def convert_file(input: str, output: str, options: dict, *, progress=None, echo=None) -> dict:
    """``quatanim convert <conversion>`` of one table; ``options["conversion"]`` names it."""
    from ..io import csv as csv_io

    conversion = options["conversion"]
    overwrite = options.get("overwrite", False)
    if conversion == "euler-to-quat":
        from ..convert import from_euler

        table = csv_io.read_euler(input)
        quats = csv_io.apply(table, from_euler, table.values, order=options["order"], degrees=options["degrees"])
        columns = list(zip(csv_io.QUAT_COLUMNS, quats.T))
    elif conversion == "quat-to-euler":
        from ..convert import to_euler
        from ..io.table import read_rotations

        table = read_rotations(input, columns=options.get("columns"))
        angles = csv_io.apply(table, to_euler, table.values, order=options["order"], degrees=options["degrees"],
                              continuous=options["continuous"], per_node=True)
        columns = list(zip(("angle1", "angle2", "angle3"), angles.T))
    elif conversion == "matrix-to-quat":
        from ..convert import from_matrix, from_transform

        table = csv_io.read_matrices(input)
        if table.values.shape[-1] == 4:
            translation, quats, scale = csv_io.apply(table, from_transform, table.values)
            columns = [*zip(csv_io.QUAT_COLUMNS, quats.T), *zip(csv_io.TRANSLATION_COLUMNS, translation.T),
                       *zip(csv_io.SCALE_COLUMNS, scale.T)]
        else:
            quats = csv_io.apply(table, from_matrix, table.values)
            columns = list(zip(csv_io.QUAT_COLUMNS, quats.T))
    elif conversion == "quat-to-matrix":
        from ..convert import to_matrix, to_transform
        from ..io.table import read_rotations

        table = read_rotations(input, transform=True, columns=options.get("columns"))
        if table.translation is None and table.scale is None:
            matrices, names = to_matrix(table.values), csv_io.MATRIX3_COLUMNS
        else:
            matrices, names = to_transform(table.translation, table.values, table.scale), csv_io.MATRIX4_COLUMNS
        columns = list(zip(names, matrices.reshape(len(table), -1).T))
    else:
        raise ValueError(f"unknown conversion {conversion!r}")
    csv_io.write_table(output, table, columns, inputs=[input], overwrite=overwrite)
    tracks = len(table.node_names) if table.nodes is not None else 1
    return {"tracks": tracks, "keys_in": len(table), "keys_out": len(table)}


def check_file(input: str, output, options: dict, *, progress=None, echo=None) -> dict:
    """``quatanim check`` of one file: its findings (as dicts) and whether it fails the gate."""
    from ..check import failed
    from ..examine import check_file as check

    findings = check(input, max_step=options["max_step"], **reading_options(options))
    errors = sum(f.severity == "error" for f in findings)
    return {"findings": [f.as_dict() for f in findings], "errors": errors, "warning_count": len(findings) - errors,
            "bad": failed(findings, strict=options.get("strict", False)), "finding_lines": [str(f) for f in findings]}


def inspect_file(input: str, output, options: dict, *, progress=None, echo=None) -> dict:
    """``quatanim inspect`` of one file: the summary document and its table."""
    from .. import inspect as library
    from ..examine import inspect_file as summarize

    summary = summarize(input, unit_tolerance=options["unit_tolerance"], **reading_options(options))
    tracks = sum(len(animation["channels"]) for animation in summary["animations"])
    return {"summary": summary, "table": library.format_table(summary), "tracks": tracks}


def compress_file(input: str, output: str, options: dict, *, progress=None, echo=None) -> dict:
    """``quatanim compress`` of one file: the record carries the measured sizes and errors (``compress``)."""
    from ..errors import InputError
    from .. import io
    from ..compress import compress_asset
    from ..io.atomic import open_output

    from .. import usage
    from ..compress.skin import node_bounds, skin_check, summary as skin_summary

    fmt = io.output_format(output, options.get("format"))
    asset = load_input(input, options)
    error, shell = options["error"], options.get("shell")
    error_for, shell_for = node_rules(asset, options)
    error_for, shell_for, bounds = node_bounds(asset, error, shell, error_for, shell_for)
    per_node = {"error_for": error_for, "shell_for": shell_for} if error_for or shell_for else {}
    data, report = compress_asset(asset, error, None if shell == usage.SKIN_SHELL else shell,
                                  animations=options.get("animations") or (), use_meshopt=options.get("meshopt", True),
                                  fmt=fmt, path=output, **per_node)
    checked = None
    if bounds is not None:  # the bound is on the mesh: measure the file as drawn, once, before writing it
        from ..io.gltf import parse
        from ..track import select_clips

        checked = skin_check(asset, parse(data, output), set(select_clips(asset, options.get("animations") or ())))
        if checked["skin_max"] > error:
            raise InputError(f"internal check failed: the written file moves vertex {checked['vertex']} of mesh "
                             f"{checked['mesh']!r} by {checked['skin_max']:.6g} ({checked['player']} player), more "
                             f"than the bound {error:g}; please report this file")
    protected = [input, *getattr(asset.source, "resources", ())]
    with open_output(output, "wb", inputs=protected, overwrite=options.get("overwrite", False)) as stream:
        stream.write(data)
    if echo is not None:
        echo(skin_summary(report, checked))
    record = report.to_dict()
    if checked is not None:
        record["shell_mode"] = "skin"
        record["skin"] = checked
    tracks = sum(1 for node in record["nodes"] for key in ("rotation", "translation", "scale") if key in node)
    return {"tracks": tracks, "keys_in": None, "compress": record, "resources": _resources(asset), "_summary": report}


#: command name (as given to :func:`quatanim.batch.run`) -> function
TASKS = {"resample": resample_file, "reduce": reduce_file, "convert": convert_file, "check": check_file,
         "inspect": inspect_file, "compress": compress_file}


#: modules each command's task imports whatever the input (the readers are added by suffix)
_COMMAND_MODULES = {
    "resample": ("quatanim.resample", "quatanim.track"),
    "reduce": ("quatanim.reduce",),
    "convert": ("quatanim.convert", "quatanim.io.csv", "quatanim.io.table"),
    "check": ("quatanim.check",),
    "inspect": ("quatanim.inspect",),
    "compress": ("quatanim.compress", "quatanim.skeleton", "quatanim.resample"),
}
_READER_MODULES = {".csv": "quatanim.io.csv", ".gltf": "quatanim.io.gltf", ".glb": "quatanim.io.gltf",
                   ".bvh": "quatanim.io.bvh", **{suffix: "quatanim.io.usd.reader" for suffix in
                                                 (".usd", ".usda", ".usdc", ".usdz")}}


def preload(command: str, paths=(), formats=()) -> None:
    """Import what ``command`` needs for ``paths`` (inputs) and output ``formats``, before forking workers.

    Forked workers then start with the modules loaded instead of each importing them.
    """
    import importlib

    names = list(_COMMAND_MODULES.get(command, ()))
    names += sorted({_READER_MODULES[suffix] for suffix in {os.path.splitext(p)[1].lower() for p in paths}
                     if suffix in _READER_MODULES})
    writers = {"csv": "quatanim.io.csv", "npy": "quatanim.io.arrays", "json": "quatanim.io.arrays",
               "gltf": "quatanim.io.gltf", "glb": "quatanim.io.gltf",
               **{fmt: "quatanim.io.usd.writer" for fmt in choices.USD_FORMATS}}
    names += sorted({writers[fmt] for fmt in formats if fmt in writers})
    for name in dict.fromkeys(names):
        importlib.import_module(name)


def _pause_for_test() -> None:
    marker = os.environ.get(TEST_PAUSE_VARIABLE)
    if not marker or not os.path.exists(marker + ".arm"):
        return
    try:
        handle = os.open(marker + ".claim", os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.close(handle)
    from ..io import atomic

    with open(marker + ".pid.part", "w", encoding="utf-8") as stream:
        stream.write(str(os.getpid()))
    os.replace(marker + ".pid.part", marker + ".pid")
    os.environ[atomic.TEST_PAUSE_VARIABLE] = marker


def run_one(command: str, input: str, output: str | None, options: dict, strict: bool = False) -> dict:
    """Run ``command`` on one file; return its record (never raises for the file's own errors).

    The record has ``ok``, ``seconds``, ``warnings`` (one line each, as the CLI prints them, without
    the ``Warning:`` prefix), the task's counts, and on failure ``error`` (the one-line message).
    With ``strict``, quatanim's warnings are errors, as ``--strict`` makes them.
    """
    import warnings

    from ..errors import QuatanimError, QuatanimWarning

    started = time.perf_counter()
    record: dict = {"ok": True}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if strict:
            warnings.simplefilter("error", QuatanimWarning)
        try:
            if output is not None and output != "-":
                from .manifest import fingerprint

                record["input_sha256"], record["input_stat"] = fingerprint(input)
                directory = os.path.dirname(output)
                if directory:
                    os.makedirs(directory, exist_ok=True)
            _pause_for_test()
            counts = TASKS[command](input, output, options)
            counts.pop("_summary", None)  # library objects stay in the process that made them
            record.update(counts)
        except (QuatanimError, QuatanimWarning, OSError) as error:
            record.update(ok=False, error=describe_error(error))
        except MemoryError:
            record.update(ok=False, error="out of memory; expected an input small enough for this machine")
        except Exception as error:  # a bug: say so, as the CLI does, but let the other files go on
            record.update(ok=False, error=f"internal error ({type(error).__name__}: {_one_line(error)}); rerun "
                                          "with --debug or QUATANIM_DEBUG=1 and report the traceback")
    if record["ok"] and output is not None and output != "-":
        from .manifest import fingerprint

        record["output_sha256"], record["output_stat"] = fingerprint(output)
        resources = {path: fingerprint(path) for path in record.get("resources", ())}
        record["resources"] = {path: digest for path, (digest, _) in resources.items()}
        record["resource_stats"] = {path: stat for path, (_, stat) in resources.items()}
    record["warnings"] = [_describe_warning(item) for item in caught]
    record["seconds"] = time.perf_counter() - started
    return record


def run_chunk(command: str, items: list, options: dict, strict: bool = False, parallel: bool = False) -> list:
    """:func:`run_one` over ``items`` of ``(index, input, output)``; returns ``(index, record)`` pairs.

    Outputs are renamed into place without a per-file fsync (:data:`quatanim.io.atomic.FSYNC`: the
    manifest's hashes catch an output a power failure cut short). With ``parallel`` (worker processes,
    Dask workers: files already run side by side) the process keeps to one thread per file
    (``QUATANIM_THREADS=1`` unless set).
    """
    from ..io import atomic

    if parallel:
        os.environ.setdefault("QUATANIM_THREADS", "1")
    previous, atomic.FSYNC = atomic.FSYNC, False
    results = []
    try:
        for index, input, output in items:
            if STOPPING:
                raise SystemExit(1)
            results.append((index, run_one(command, input, output, options, strict)))
        return results
    finally:
        atomic.FSYNC = previous


def _one_line(text) -> str:
    return " ".join(str(text).split())


def describe_error(error: BaseException) -> str:
    """The one-line message the CLI prints after ``Error:`` for ``error``."""
    from ..errors import QuatanimError

    if isinstance(error, OSError) and not isinstance(error, QuatanimError):
        what = (error.strerror or str(error)).rstrip(".")
        where = os.fsdecode(error.filename) if error.filename is not None else "quatanim"
        return _one_line(f"{where}: {what[:1].lower() + what[1:]}; expected a readable input and a writable output")
    return _one_line(error)


def _describe_warning(item) -> str:
    from ..errors import QuatanimWarning

    if issubclass(item.category, QuatanimWarning):
        return _one_line(item.message)
    return (f"internal warning ({item.category.__name__}: {_one_line(item.message)}); rerun with --debug or "
            "QUATANIM_DEBUG=1 and report it")
