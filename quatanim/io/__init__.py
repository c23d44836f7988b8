"""Readers and writers, one module per file format, chosen by suffix.

``load(path)`` returns an :class:`~quatanim.track.Asset`; ``save(asset, path)``
writes one. Each format module exposes ``read(path, **options) -> Asset`` and
``write(asset, path, **options)``; only :mod:`quatanim.io.gltf` knows glTF's
``(x, y, z, w)`` order. Modules are imported on first use.
"""

from __future__ import annotations

import importlib
import os

from ..errors import InputError

#: suffix -> (format name, module)
READERS = {".csv": ("csv", "csv"), ".gltf": ("gltf", "gltf"), ".glb": ("glb", "gltf"), ".bvh": ("bvh", "bvh")}
#: format name -> module
WRITERS = {"csv": "csv", "npy": "arrays", "json": "arrays", "gltf": "gltf", "glb": "gltf"}
#: suffix -> format name, for outputs
OUTPUT_SUFFIXES = {".csv": "csv", ".npy": "npy", ".json": "json", ".gltf": "gltf", ".glb": "glb"}


def input_format(path: str, fmt: str | None = None) -> str:
    """The input format of ``path``: ``fmt`` if given, else by suffix; ``-`` is CSV."""
    if fmt:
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


def open_input(path: str, kind: str, mode: str = "rb", **kwargs):
    """Open an input file read-only; an OS error becomes an :class:`InputError` naming ``path``.

    ``kind`` says what was expected (``"CSV"``, ``"glTF/GLB"``, ``"BVH"``) in the message:
    ``walk.csv: cannot read: no such file or directory; expected an existing, readable CSV file``.
    """
    try:
        return open(path, mode, **kwargs)
    except OSError as error:
        reason = os.strerror(error.errno) if error.errno else str(error)
        reason = reason[:1].lower() + reason[1:]
        raise InputError(f"cannot read: {reason}; expected an existing, readable {kind} file", path) from None


def _module(name: str):
    return importlib.import_module(f".{name}", __name__)


def load(path: str, fmt: str | None = None, **options):
    """Read ``path`` (``-`` = CSV on stdin) into an :class:`~quatanim.track.Asset`."""
    fmt = input_format(path, fmt)
    module = {"csv": "csv", "gltf": "gltf", "glb": "gltf", "bvh": "bvh"}[fmt]
    return _module(module).read(path, **options)


def save(asset, path: str, fmt: str | None = None, **options) -> None:
    """Write ``asset`` to ``path`` (``-`` = stdout) in ``fmt`` (default: by suffix)."""
    fmt = output_format(path, fmt)
    _module(WRITERS[fmt]).write(asset, path, fmt=fmt, **options)
