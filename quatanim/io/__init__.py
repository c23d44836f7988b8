"""Readers and writers, one module per file format, chosen by suffix.

``load(path)`` returns an :class:`~quatanim.track.Asset`; ``save(asset, path)``
writes one. ``-`` as input is standard input, whose format is sniffed
(:func:`sniff`: GLB, glTF JSON, else CSV) unless one is given. Each format module exposes ``read(path, **options) -> Asset`` and
``write(asset, path, **options)``; only :mod:`quatanim.io.gltf` knows glTF's
``(x, y, z, w)`` order. Modules are imported on first use.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import os
import sys

from ..errors import InputError

#: suffix -> (format name, module)
READERS = {".csv": ("csv", "csv"), ".gltf": ("gltf", "gltf"), ".glb": ("glb", "gltf"), ".bvh": ("bvh", "bvh")}
#: format name -> module
WRITERS = {"csv": "csv", "npy": "arrays", "json": "arrays", "gltf": "gltf", "glb": "gltf"}
#: Formats an input can be read as (``--input-format``).
from ..choices import INPUT_FORMATS  # noqa: E402 - defined once, numpy-free
#: suffix -> format name, for outputs
OUTPUT_SUFFIXES = {".csv": "csv", ".npy": "npy", ".json": "json", ".gltf": "gltf", ".glb": "glb"}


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


def sniff(head: bytes) -> str:
    """The format of data read from a pipe, from its first bytes.

    The GLB magic ``glTF`` means ``"glb"``; a ``{`` first (after an optional
    UTF-8 byte-order mark and whitespace) means glTF JSON, ``"gltf"``;
    anything else is ``"csv"``.
    """
    if head[:4] == b"glTF":
        return "glb"
    text = head[3:] if head[:3] == b"\xef\xbb\xbf" else head
    return "gltf" if text.lstrip(b" \t\r\n")[:1] == b"{" else "csv"


#: Bytes of standard input looked at by :func:`sniff` before deciding.
SNIFF_BYTES = 4


def load(path: str, fmt: str | None = None, **options):
    """Read ``path`` into an :class:`~quatanim.track.Asset`; ``fmt`` overrides the suffix.

    ``-`` reads standard input: as ``fmt`` when given, else as :func:`sniff`
    says. glTF JSON from stdin must embed its buffers (``data:`` URIs): an
    external URI is an :class:`InputError` naming it.
    """
    if path == "-" and fmt != "csv":
        return _load_stdin(fmt, **options)
    fmt = input_format(path, fmt)
    module = {"csv": "csv", "gltf": "gltf", "glb": "gltf", "bvh": "bvh"}[fmt]
    return _module(module).read(path, **options)


def _load_stdin(fmt: str | None, **options):
    raw = sys.stdin.buffer
    peek = getattr(raw, "peek", None)
    head = peek(SNIFF_BYTES) if peek is not None else b""
    if fmt is None and len(head) >= SNIFF_BYTES and sniff(head) == "csv" and head.strip():
        return _module("csv").read("-", **options)  # stream it: nothing was consumed
    data = raw.read()
    fmt = input_format("-", fmt or sniff(data))
    if fmt in ("gltf", "glb"):
        return _module("gltf").parse(data, "-")
    if fmt == "bvh":
        raise InputError("BVH is read from files, not from standard input; expected a .bvh path", "-")
    with _stdin_bytes(data):
        return _module("csv").read("-", **options)


@contextlib.contextmanager
def _stdin_bytes(data: bytes):
    """Standard input replaced by ``data`` (already read, to sniff it) while a reader reads ``-``."""
    saved = sys.stdin
    sys.stdin = io.TextIOWrapper(io.BytesIO(data), encoding="utf-8", newline="")
    try:
        yield
    finally:
        sys.stdin = saved


def save(asset, path: str, fmt: str | None = None, **options):
    """Write ``asset`` to ``path`` (``-`` = stdout) in ``fmt`` (default: by suffix); returns the writer's report."""
    fmt = output_format(path, fmt)
    return _module(WRITERS[fmt]).write(asset, path, fmt=fmt, **options)
