"""The glTF containers: GLB chunks, the JSON document, data URIs, and a growing binary buffer.

:func:`split_glb` checks a GLB and returns its JSON and BIN chunks,
:func:`parse_json` the JSON document (UTF-8, no NaN/Infinity, bounded nesting,
glTF 2.0), :func:`decode_data_uri` a ``data:`` buffer; :func:`serialise` is the
reverse: a document and buffer 0 as ``.gltf`` JSON (embedded base64 buffer) or
GLB. :func:`sniff` tells GLB bytes from glTF JSON (for input read from a pipe).
"""

from __future__ import annotations

import binascii
import json
import struct

from ...errors import FormatError, InputError
from .spec import describe

GLB_MAGIC = 0x46546C67  # b"glTF"
GLB_VERSION = 2
GLB_HEADER = 12
CHUNK_JSON = 0x4E4F534A  # b"JSON"
CHUNK_BIN = 0x004E4942  # b"BIN\0"

#: Deepest JSON nesting accepted (glTF itself needs about 8 levels; the rest is extras).
MAX_JSON_DEPTH = 64

#: Data URI prefix of embedded buffers.
BUFFER_MIME = "data:application/octet-stream;base64,"


def split_glb(data: bytes, path: str) -> tuple[bytes, bytes | None]:
    """Check a GLB container and return its JSON chunk and BIN chunk (or None)."""
    if len(data) < GLB_HEADER:
        raise FormatError(f"truncated GLB: {len(data)} bytes; expected at least the {GLB_HEADER}-byte header", path)
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != GLB_MAGIC:
        raise FormatError(f"GLB header: bad magic {data[:4]!r}; expected b'glTF'", path)
    if version != GLB_VERSION:
        raise FormatError(f"GLB header: container version {version}; expected {GLB_VERSION} (glTF 2.0)", path)
    if length > len(data):
        raise FormatError(f"truncated GLB: the header declares {length} bytes but the file has {len(data)}; "
                          f"expected the complete file of {length} bytes", path)
    if length < len(data):
        raise FormatError(
            f"GLB header: declares a length of {length} bytes but the file has {len(data)}; expected them to match", path
        )
    offset = GLB_HEADER
    chunks = []
    while offset < length:
        if offset + 8 > length:
            raise FormatError(f"truncated GLB: chunk {len(chunks)} header at byte {offset} is cut off; expected "
                              "8 bytes of chunk length and type", path)
        chunk_length, chunk_type = struct.unpack_from("<II", data, offset)
        start = offset + 8
        if start + chunk_length > length:
            raise FormatError(
                f"truncated GLB: chunk {len(chunks)} at byte {offset} declares {chunk_length} bytes but only "
                f"{length - start} remain; expected the chunk to end inside the file", path,
            )
        chunks.append((chunk_type, data[start:start + chunk_length]))
        offset = start + chunk_length + (-chunk_length % 4)
    if not chunks or chunks[0][0] != CHUNK_JSON:
        raise FormatError("GLB: the first chunk is not the JSON chunk; expected a JSON chunk right after the header", path)
    bin_chunk = chunks[1][1] if len(chunks) > 1 and chunks[1][0] == CHUNK_BIN else None
    return chunks[0][1], bin_chunk


def _reject_constant(name):
    raise ValueError(f"{name} is not valid JSON")


def parse_json(data: bytes, path: str) -> dict:
    if not data.strip():
        raise FormatError("empty file; expected a glTF JSON document", path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise FormatError(f"invalid JSON: not UTF-8 text (byte {error.start}); expected a glTF JSON document", path) from None
    if text.startswith("\ufeff"):
        text = text[1:]
    try:
        document = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as error:
        raise FormatError(
            f"invalid JSON at line {error.lineno} column {error.colno}: {error.msg}; expected a glTF JSON document", path
        ) from None
    except (ValueError, RecursionError) as error:
        raise FormatError(f"invalid JSON: {error}; expected a glTF JSON document", path) from None
    if not isinstance(document, dict):
        raise FormatError(f"invalid glTF: the JSON is {describe(document)}; expected an object", path)
    if _depth(document) > MAX_JSON_DEPTH:
        raise FormatError(f"invalid glTF: the JSON nests deeper than {MAX_JSON_DEPTH} levels; expected a glTF "
                          "document (about 8 levels, plus extras)", path)
    asset = document.get("asset")
    version = asset.get("version") if isinstance(asset, dict) else None
    if version is None:
        raise InputError("asset.version: missing; expected '2.0' (only glTF 2.0 is supported)", path)
    if not isinstance(version, str) or version.split(".")[0] != "2":
        raise InputError(f"asset.version is {version!r}; expected '2.0' (only glTF 2.0 is supported)", path)
    return document


def _depth(value) -> int:
    """Nesting depth of a parsed JSON value (iterative: deep input must not exhaust the stack)."""
    deepest, stack = 0, [(value, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            item = list(item.values())
        if isinstance(item, list):
            deepest = max(deepest, depth)
            if depth <= MAX_JSON_DEPTH:
                stack.extend((child, depth + 1) for child in item if isinstance(child, (dict, list)))
    return deepest



def copy_json(value):
    """A deep copy of a parsed JSON value (dicts, lists and immutable scalars only).

    Five times faster than :func:`copy.deepcopy`, which keeps a memo for shared and
    recursive objects that parsed JSON cannot hold. The depth is bounded by
    :func:`parse_json`'s ``MAX_JSON_DEPTH`` check.
    """
    kind = type(value)
    if kind is dict:
        return {key: copy_json(item) for key, item in value.items()}
    if kind is list:
        return [copy_json(item) for item in value]
    return value


def decode_data_uri(uri: str, fail) -> bytes:
    header, comma, payload = uri.partition(",")
    if not comma:
        fail("is a data URI without a comma; expected data:[<mediatype>][;base64],<data>")
    if header.endswith(";base64"):
        import base64  # here and below: a GLB without data URIs does not import them

        try:
            return base64.b64decode(payload, validate=True)
        except (binascii.Error, ValueError):
            fail("holds invalid base64 data; expected a base64-encoded buffer")
    import urllib.parse

    return urllib.parse.unquote_to_bytes(payload)


def serialise(document: dict, binary: bytes, fmt: str) -> bytes:
    """glTF JSON (buffer 0 as a data URI) or a GLB container (buffer 0 in the BIN chunk)."""
    document = dict(document)
    buffers = [dict(b) for b in document.get("buffers", [])]
    if binary:
        buffers[0]["byteLength"] = len(binary)
        if fmt == "gltf":
            import base64

            buffers[0]["uri"] = BUFFER_MIME + base64.b64encode(binary).decode("ascii")
        else:
            buffers[0].pop("uri", None)
    if buffers:
        document["buffers"] = buffers
    if fmt == "gltf":
        return (json.dumps(document, indent=1, ensure_ascii=False, allow_nan=False) + "\n").encode("utf-8")
    text = json.dumps(document, separators=(",", ":"), ensure_ascii=False, allow_nan=False).encode("utf-8")
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<II", len(text), CHUNK_JSON) + text
    if binary:
        padded = binary + b"\0" * (-len(binary) % 4)
        chunks += struct.pack("<II", len(padded), CHUNK_BIN) + padded
    return struct.pack("<III", GLB_MAGIC, GLB_VERSION, GLB_HEADER + len(chunks)) + chunks


#: Stands for the placeholder buffer's index until the output's buffers are known.
PLACEHOLDER = object()


class Placeholder:
    """The byte layout of a meshopt fallback buffer that holds no data (``{"byteLength": n}``)."""

    def __init__(self, name: str = "EXT_meshopt_compression"):
        self.size = 0
        self.name = name

    def add(self, length) -> int:
        """Room for ``length`` bytes, 4-byte aligned; returns its byteOffset."""
        offset = self.size + (-self.size % 4)
        self.size = offset + (length if isinstance(length, int) and not isinstance(length, bool) else 0)
        return offset

    def place(self, document: dict) -> None:
        """Append the placeholder buffer to ``document`` and point the views waiting for it at it."""
        if not self.size:
            return
        buffers = document.setdefault("buffers", [])
        if not buffers:
            buffers.append({"byteLength": 0})
        for view in document.get("bufferViews", []):
            if isinstance(view, dict) and view.get("buffer") is PLACEHOLDER:
                view["buffer"] = len(buffers)
        buffers.append({"byteLength": self.size, "extensions": {self.name: {"fallback": True}}})
        for key in ("extensionsUsed", "extensionsRequired"):  # the fallback holds no data: required
            names = document.setdefault(key, [])
            if self.name not in names:
                names.append(self.name)


class Blob:
    """A growing binary buffer with aligned appends."""

    def __init__(self, start: bytes = b""):
        self.parts = [start] if start else []
        self.size = len(start)

    def add(self, data: bytes, alignment: int = 4, phase: int = 0) -> int:
        """Append ``data`` at an offset ``≡ phase (mod alignment)``; return the offset."""
        pad = (phase - self.size) % alignment
        if pad:
            self.parts.append(b"\0" * pad)
            self.size += pad
        offset = self.size
        self.parts.append(bytes(data))
        self.size += len(data)
        return offset

    def bytes(self) -> bytes:
        return b"".join(self.parts)
