"""Readers and writers, one module per file format, chosen by suffix.

``load(path)`` returns an :class:`~quatanim.track.Asset`; ``save(asset, path)``
writes one. ``-`` as input is standard input, whose format is sniffed
(:func:`sniff`: GLB, glTF JSON, an OptiTrack Motive export, else CSV) unless one is given. A
``.csv`` file whose first line is a Motive export's (``Format Version,…``) is read by
:mod:`quatanim.io.motive`. Each format module exposes ``read(path, **options) -> Asset`` and
``write(asset, path, **options)``; only :mod:`quatanim.io.gltf` knows glTF's
``(x, y, z, w)`` order. Modules are imported on first use; :mod:`quatanim.io.usd` (``.usd``,
``.usda``, ``.usdc``, ``.usdz``) imports usd-core only when it reads or writes. What an input is and
how it is opened (sniffing, Motive's first line, standard input) is :mod:`quatanim.io.inputs`.
"""

from __future__ import annotations

import importlib
import os
import sys

from ..choices import INPUT_FORMATS  # noqa: F401 - the formats an input can be read as (--input-format)
from ..errors import IgnoredDataWarning, InputError
# What an input is (sniffed from its first bytes) and how it is opened.
from .inputs import (MOTIVE_SIGNATURE, SNIFF_BYTES, file_is_motive, is_motive, open_input,  # noqa: F401
                     sniff, stdin_bytes, stdin_is_plain_csv)

#: suffix -> (format name, module)
READERS = {".csv": ("csv", "csv"), ".gltf": ("gltf", "gltf"), ".glb": ("glb", "gltf"), ".bvh": ("bvh", "bvh"),
           ".usd": ("usd", "usd"), ".usda": ("usd", "usd"), ".usdc": ("usd", "usd"), ".usdz": ("usd", "usd")}
#: format name -> module
WRITERS = {"csv": "csv", "npy": "arrays", "json": "arrays", "gltf": "gltf", "glb": "gltf", "usda": "usd",
           "usdc": "usd", "usdz": "usd"}
#: format name -> reader module
READER_MODULES = {"csv": "csv", "motive": "motive", "gltf": "gltf", "glb": "gltf", "bvh": "bvh", "usd": "usd"}
#: Reader options only CSV keyframe files take (``--columns``, ``--frame-rate``); other readers are
#: not given them (a warning says so when one was set).
CSV_OPTIONS = ("columns", "frame_rate")
#: suffix -> format name, for outputs
OUTPUT_SUFFIXES = {".csv": "csv", ".npy": "npy", ".json": "json", ".gltf": "gltf", ".glb": "glb", ".usda": "usda",
                   ".usdc": "usdc", ".usd": "usdc", ".usdz": "usdz"}


def input_format(path: str, fmt: str | None = None) -> str:
    """The input format of ``path``: ``fmt`` if given, else by suffix; ``-`` is CSV (:func:`load` sniffs it)."""
    if fmt:
        if fmt not in INPUT_FORMATS:
            raise InputError(f"unknown input format {fmt!r}; expected one of {', '.join(INPUT_FORMATS)}", path)
        return fmt
    if path == "-":
        return "csv"
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in READERS:
        raise InputError(f"cannot tell the format from the suffix {suffix or '(none)'!r}; expected one of {', '.join(READERS)}", path)
    return READERS[suffix][0]


def output_format(path: str, fmt: str | None = None) -> str:
    """The output format: ``fmt`` if given, else by suffix; ``-`` is CSV."""
    if fmt:
        return fmt
    if path == "-":
        return "csv"
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in OUTPUT_SUFFIXES:
        raise InputError(
            f"cannot tell the output format from the suffix {suffix or '(none)'!r}; "
            f"expected one of {', '.join(OUTPUT_SUFFIXES)} or --format", path
        )
    return OUTPUT_SUFFIXES[suffix]


def _module(name: str):
    return importlib.import_module(f".{name}", __name__)


def load(path: str, fmt: str | None = None, **options):
    """Read ``path`` into an :class:`~quatanim.track.Asset`; ``fmt`` overrides the suffix.

    A CSV input (by suffix or ``fmt``) whose first line is an OptiTrack Motive
    export's is read as ``"motive"``. ``-`` reads standard input: as ``fmt``
    when given, else as :func:`sniff` says. glTF JSON from stdin must embed its
    buffers (``data:`` URIs): an external URI is an :class:`InputError` naming
    it. ``options`` go to the reader; :data:`CSV_OPTIONS` (``columns``,
    ``frame_rate``) only to the CSV reader, with an
    :class:`~quatanim.errors.IgnoredDataWarning` when one is set for another
    format.
    """
    if path == "-" and fmt not in ("csv", "motive"):
        return _load_stdin(fmt, **options)
    fmt = input_format(path, fmt)
    if fmt == "csv" and path != "-" and file_is_motive(path):
        fmt = "motive"
    return _read(fmt, path, options)


def _read(fmt: str, path: str, options: dict):
    if fmt != "csv":
        given = [name for name in CSV_OPTIONS if options.get(name) is not None]
        if given:
            import warnings

            shown = " and ".join("--" + name.replace("_", "-") for name in given)
            kind = {"motive": "an OptiTrack Motive export", "bvh": "a BVH file", "usd": "a USD stage"}.get(
                fmt, f"a {fmt} file")
            warnings.warn(f"{_display(path)}: {shown} not used: the input is {kind}; expected them for CSV "
                          "keyframe files", IgnoredDataWarning, stacklevel=3)
        options = {key: value for key, value in options.items() if key not in CSV_OPTIONS}
    return _module(READER_MODULES[fmt]).read(path, **options)


def _display(path: str) -> str:
    return "<stdin>" if path == "-" else str(path)


def _load_stdin(fmt: str | None, **options):
    if fmt is None and stdin_is_plain_csv():
        return _module("csv").read("-", **options)  # stream it: nothing was consumed
    data = sys.stdin.buffer.read()
    fmt = input_format("-", fmt or sniff(data))
    if fmt in ("gltf", "glb"):
        return _module("gltf").parse(data, "-")
    if fmt in ("bvh", "usd"):
        kind = {"bvh": "BVH", "usd": "USD"}[fmt]
        raise InputError(f"{kind} is read from files, not from standard input; expected a file path", "-")
    with stdin_bytes(data):
        return _read(fmt, "-", options)


def save(asset, path: str, fmt: str | None = None, **options):
    """Write ``asset`` to ``path`` (``-`` = stdout) in ``fmt`` (default: by suffix); returns the writer's report."""
    fmt = output_format(path, fmt)
    return _module(WRITERS[fmt]).write(asset, path, fmt=fmt, **options)
