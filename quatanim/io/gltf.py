"""glTF 2.0 (``.gltf``) and GLB (``.glb``) animations in and out.

This is the only module that knows glTF's ``(x, y, z, w)`` quaternion order;
everything it hands to the rest of quatanim is ``(w, x, y, z)``.

Reading
-------
:func:`read` returns an :class:`~quatanim.track.Asset` with one
:class:`~quatanim.track.Clip` per animation (``name`` = the animation's name or
``animation<i>``, ``meta = {"index": i}``) and one :class:`~quatanim.track.Track`
per channel (``target`` = the node's name, or ``node<i>`` when the node has no
unique name; ``where = "animations[a].channels[c]"``; ``meta`` holds the
``node``, ``channel`` and ``sampler`` indices, and ``rest``: the node's own
``translation``, ``rotation`` ``(w, x, y, z)`` and ``scale``, which channels
the node lacks keep, e.g. in ``--matrices`` output). ``CUBICSPLINE`` outputs, stored
as ``(in-tangent, value, out-tangent)`` triplets, are split into
``in_tangents``, ``values`` and ``out_tangents``.

Accessors are decoded as the specification says: explicit little-endian
dtypes, ``byteOffset`` and ``byteStride``, sparse substitution, and
normalized integers (``max(c / 127, -1)``, ``max(c / 32767, -1)``, ``c / 255``,
``c / 65535``). Sizes are checked against the bytes actually present *before*
anything is allocated, so an accessor claiming billions of elements fails at
once with a message naming it.

Channels without a target node, or with a path defined by an extension (such
as ``KHR_animation_pointer``'s ``pointer``), are the specification's business:
they are kept untouched (sampler and accessors preserved on writing), listed in
``clip.meta["untouched"]`` and reported with an
:class:`~quatanim.errors.IgnoredDataWarning`.

Errors are :class:`~quatanim.errors.FormatError` (not glTF/GLB at all: bad
magic, truncated, invalid JSON) or :class:`~quatanim.errors.InputError` (a
glTF element is wrong), and name the file and the element:
``rig.glb: animations[0].samplers[2].input: key time 0.5 comes after 0.5 at
key 3 (accessors[7]); expected strictly increasing key times``. Rotation keys
that are the zero quaternion are rejected too (glTF requires unit quaternions).

Writing
-------
:func:`write` has two modes.

*From glTF input* (``asset.source`` is the :class:`GltfSource` from
:func:`read`) it writes a copy of the input document. Each clip that was
changed (``meta["resampled"]``, ``meta["reduced"]`` or ``meta["modified"]``
set, or tracks that are not the ones :func:`read` made) gets its channels'
samplers replaced by new ones built from its tracks, each with its own
interpolation. Tracks of a clip that share key times share a single input
accessor (a resampled animation's frame grid is stored once). Everything else
-- meshes, materials, textures, images, skins, cameras, scenes, node order and
names, extensions, extras, other animations, untouched channels -- is kept
verbatim from the input JSON. Accessors and buffer views that only the
replaced samplers used are dropped, the rest are renumbered, and all buffers
are merged into one compact buffer (buffer views keep their alignment).

*From any other input* (CSV, BVH) it builds a new asset: one node per distinct
track target, named after it, each showing a small axis gizmo mesh
(:mod:`quatanim.io.gizmo`), and one animation per clip. With a skeleton in
``asset.source`` (``names``, ``parents``, ``offsets``, as :mod:`quatanim.io.bvh`
provides) the nodes form that hierarchy, with the offsets as rest
translations; otherwise the nodes are siblings in one scene, spread along +x
when they have no translation track so that their gizmos do not overlap.

Decisions
---------
* Buffers of a ``.gltf`` output are embedded as one base64 ``data:`` URI.
  The output is then a single, self-contained file written atomically (a
  ``.gltf`` plus a ``.bin`` cannot be replaced in one rename). ``.glb`` output
  stores them in its BIN chunk. Images that the input references by a relative
  URI stay external; their URIs are rewritten relative to the output's
  directory so that they still resolve.
* ``quantize="int16"|"int8"`` stores rotation outputs as normalized SHORT/BYTE.
  glTF 2.0 core allows these component types for rotation outputs (the
  animation output table of the specification lists float, snorm8, unorm8,
  snorm16 and unorm16); ``KHR_mesh_quantization`` only extends *mesh
  attributes*, so it is not declared (declaring it required would make loaders
  without it refuse the file for nothing). Each key is rounded to the
  representable quaternion nearest to it among those within
  :data:`quatanim.quantize.QUANTIZED_UNIT_TOLERANCE` of unit length (the validator rejects
  rotations further than 0.00769 from unit length, which plain rounding of
  int8 can exceed). :func:`quantized` returns the values a viewer decodes, for
  error bounds.
* When the input uses an extension this module does not know, references from
  inside that extension to accessors, buffer views or buffers cannot be
  remapped. Then nothing is dropped or renumbered: the old data stays (unused)
  and the new data is appended to buffer 0.
"""

from __future__ import annotations

import base64
import binascii
import copy
import json
import logging
import os
import struct
import urllib.parse
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import FormatError, IgnoredDataWarning, InputError, RenormalizedWarning
from .. import quantize as _quantize
from ..quantize import QUANTIZED_UNIT_TOLERANCE  # noqa: F401  (re-exported: the module docstring and tests name it)
from ..quat import ZERO_NORM
from ..track import INTERPOLATIONS, Asset, Clip, Track
from .atomic import open_output

logger = logging.getLogger(__name__)

#: Accessor componentType -> explicit little-endian numpy dtype.
COMPONENT_DTYPES = {5120: "<i1", 5121: "<u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
#: Divisor of each normalized integer componentType; signed ones are also clamped at -1.
NORMALIZED_DIVISORS = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
SIGNED_TYPES = (5120, 5122)
FLOAT = 5126
#: Largest finite float32: accessors cannot store larger magnitudes.
FLOAT32_MAX = float(np.finfo(np.float32).max)
#: Accessor type -> number of components.
TYPE_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
#: glTF's node TRS defaults, ``rotation`` as (w, x, y, z): what a node without them has.
REST_DEFAULTS = {"translation": np.zeros(3), "rotation": np.array([1.0, 0.0, 0.0, 0.0]), "scale": np.ones(3)}
#: Channel target path -> accessor type of its sampler output.
PATH_TYPES = {"translation": "VEC3", "rotation": "VEC4", "scale": "VEC3", "weights": "SCALAR"}

GLB_MAGIC = 0x46546C67  # b"glTF"
GLB_VERSION = 2
GLB_HEADER = 12
CHUNK_JSON = 0x4E4F534A  # b"JSON"
CHUNK_BIN = 0x004E4942  # b"BIN\0"

#: Largest element count accepted for an accessor without a buffer view (all
#: zeros plus sparse substitutions): there are no bytes to check the count against.
MAX_IMPLICIT_ELEMENTS = 1 << 24

#: Deepest JSON nesting accepted (glTF itself needs about 8 levels; the rest is extras).
MAX_JSON_DEPTH = 64

#: ``quantize`` option -> (componentType, dtype, largest magnitude).
QUANTIZE = {"int16": (5122, "<i2", 32767), "int8": (5120, "<i1", 127)}
#: LINEAR/STEP rotation values further than this from unit length are normalised with a warning.
UNIT_TOLERANCE = 1e-3

#: glTF <-> quatanim component order of quaternions.
XYZW_TO_WXYZ = [3, 0, 1, 2]
WXYZ_TO_XYZW = [1, 2, 3, 0]

#: Extensions known not to reference accessors, buffer views or buffers (so
#: renumbering those is safe). Names starting with ``KHR_materials_`` are also safe.
SAFE_EXTENSIONS = frozenset({
    "KHR_texture_transform", "KHR_lights_punctual", "KHR_texture_basisu", "KHR_mesh_quantization",
    "KHR_animation_pointer", "KHR_xmp_json_ld", "KHR_node_visibility", "KHR_materials_variants",
    "EXT_texture_webp", "EXT_texture_avif", "EXT_lights_image_based", "MSFT_texture_dds", "MSFT_lod",
    "KHR_techniques_webgl", "ADOBE_materials_thin_transparency", "KHR_implicit_shapes",
    "KHR_physics_rigid_bodies", "KHR_interactivity", "KHR_audio_emitter",
})
#: Extensions whose references this module remaps.
HANDLED_EXTENSIONS = frozenset({"KHR_draco_mesh_compression", "EXT_mesh_gpu_instancing"})
#: Buffer-view compression extensions: their views' bytes are not the data.
COMPRESSION_EXTENSIONS = ("EXT_meshopt_compression", "KHR_meshopt_compression")

#: Data URI prefix of embedded buffers.
BUFFER_MIME = "data:application/octet-stream;base64,"

_REQUIRED = object()


# --------------------------------------------------------------------------
# The source document kept for writing
# --------------------------------------------------------------------------


@dataclass(eq=False)
class GltfSource:
    """What :func:`read` keeps of a glTF file so that :func:`write` can preserve it.

    Attribute access falls through to :attr:`document` (the pygltflib
    ``GLTF2``), so ``asset.source.nodes`` works as on a pygltflib document.

    Attributes
    ----------
    json : dict
        The input's JSON exactly as parsed: the writer copies it verbatim.
    path : str
        The file read.
    base_dir : str
        Directory that relative URIs resolve against.
    resources : tuple of str
        External files that were read (``.bin``), never to be overwritten.
    node_names : list of str
        The track target used for each node (its name, or ``node<i>``).
    clip_tracks : dict of int -> list of Track
        The tracks :func:`read` made per animation, to tell changed clips apart.
    untouched : dict of int -> list of int
        Per animation, the channels kept as they are (no node, extension path).
    """

    json: dict
    path: str | None
    base_dir: str
    resources: tuple[str, ...] = ()
    node_names: list[str] = field(default_factory=list)
    clip_tracks: dict[int, list[Track]] = field(default_factory=dict)
    untouched: dict[int, list[int]] = field(default_factory=dict)
    _loader: Any = None
    _document: Any = None

    @property
    def document(self):
        """The input as a ``pygltflib.GLTF2`` (built on first use)."""
        if self._document is None:
            import pygltflib

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    self._document = pygltflib.GLTF2.from_dict(copy.deepcopy(self.json))
                except Exception as error:  # pygltflib raises whatever dataclasses_json does
                    raise FormatError(f"pygltflib cannot represent this document ({error})", self.path) from None
        return self._document

    def buffer(self, index: int) -> bytes:
        """The bytes of ``buffers[index]`` (read on first use)."""
        return self._loader.buffer(index)

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self.document, name)


# --------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------


def read(path: str, **options) -> Asset:
    """Read a ``.gltf`` or ``.glb`` file.

    Parameters
    ----------
    path : str
        The file. A ``.gltf``'s external buffers are resolved relative to it.
    **options
        Ignored (accepted for the common reader signature).

    Returns
    -------
    Asset
        ``format`` ``"glb"`` for binary input, else ``"gltf"``; ``source`` a :class:`GltfSource`.

    Raises
    ------
    FormatError
        Not a glTF/GLB file: unreadable, truncated, bad magic or version, invalid JSON.
    InputError
        An element is invalid; the message names it (``animations[0].samplers[2].input``).
    """
    from . import open_input

    with open_input(path, "glTF/GLB") as stream:
        data = stream.read()
    return parse(data, path)


def parse(data: bytes, path: str = "<gltf>") -> Asset:
    """Parse glTF JSON or GLB bytes; see :func:`read`. ``path`` is used for messages and relative URIs."""
    is_glb = data[:4] == b"glTF" or path.lower().endswith(".glb")
    if is_glb:
        json_bytes, bin_chunk = _split_glb(data, path)
    else:
        json_bytes, bin_chunk = data, None
    document = _parse_json(json_bytes, path)
    loader = _Loader(document, path, bin_chunk)
    clips, node_names, clip_tracks, untouched = loader.animations()
    source = GltfSource(
        json=document, path=path, base_dir=os.path.dirname(os.path.abspath(path)), node_names=node_names,
        clip_tracks=clip_tracks, untouched=untouched, _loader=loader,
    )
    loader.source = source
    return Asset(clips=clips, path=path, format="glb" if is_glb else "gltf", source=source)


def _split_glb(data: bytes, path: str) -> tuple[bytes, bytes | None]:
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


def _parse_json(data: bytes, path: str) -> dict:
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
        raise FormatError(f"invalid glTF: the JSON is {_kind(document)}; expected an object", path)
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


def _kind(value) -> str:
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, str):
        return f"the string {value!r}"
    if value is None:
        return "null"
    return f"the number {value!r}"


class _Loader:
    """Decodes the parts of a glTF document quatanim reads, validating each once."""

    def __init__(self, document: dict, path: str, bin_chunk: bytes | None):
        self.doc = document
        self.path = path
        self.bin_chunk = bin_chunk
        self.base_dir = os.path.dirname(os.path.abspath(path))
        self.buffers: dict[int, bytes] = {}
        self.resources: list[str] = []
        self.source = None

    # -- small validated accessors of the JSON ---------------------------------

    def fail(self, where: str, message: str, error=InputError):
        raise error(message, f"{self.path}: {where}")

    def array(self, key: str) -> list:
        value = self.doc.get(key, [])
        if not isinstance(value, list):
            self.fail(key, f"is {_kind(value)}; expected an array")
        return value

    def obj(self, value, where: str) -> dict:
        if not isinstance(value, dict):
            self.fail(where, f"is {_kind(value)}; expected an object")
        return value

    def integer(self, obj: dict, key: str, where: str, default=_REQUIRED, minimum: int = 0) -> int:
        if key not in obj:
            if default is _REQUIRED:
                self.fail(where, f"has no `{key}`; expected an integer >= {minimum}")
            return default
        value = obj[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(f"{where}.{key}", f"is {_kind(value)}; expected an integer >= {minimum}")
        return value

    def ref(self, obj: dict, key: str, where: str, collection: str) -> int:
        index = self.integer(obj, key, where)
        size = len(self.array(collection))
        if index >= size:
            self.fail(f"{where}.{key}", f"refers to {collection}[{index}], but the file has {size} {collection}; "
                                        f"expected an index below {size}")
        return index

    # -- buffers, buffer views, accessors -------------------------------------

    def buffer(self, index: int) -> bytes:
        if index in self.buffers:
            return self.buffers[index]
        where = f"buffers[{index}]"
        buffers = self.array("buffers")
        if not 0 <= index < len(buffers):
            self.fail(where, f"is referenced, but the file has {len(buffers)} buffers; expected an index below "
                             f"{len(buffers)}")
        buffer = self.obj(buffers[index], where)
        declared = self.integer(buffer, "byteLength", where, minimum=1)
        uri = buffer.get("uri")
        if uri is None:
            if index != 0 or self.bin_chunk is None:
                self.fail(where, "has no `uri` and there is no GLB BIN chunk for it; "
                                 "expected a uri (only buffer 0 of a GLB may use the BIN chunk)")
            data = self.bin_chunk
            origin = "the GLB BIN chunk"
        elif not isinstance(uri, str):
            self.fail(f"{where}.uri", f"is {_kind(uri)}; expected a string")
        elif uri.startswith("data:"):
            data = _decode_data_uri(uri, lambda message: self.fail(f"{where}.uri", message))
            origin = "its data URI"
        else:
            file = self.resolve(uri, f"{where}.uri")
            try:
                with open(file, "rb") as stream:
                    data = stream.read()
            except OSError as error:
                reason = os.strerror(error.errno) if error.errno else str(error)
                self.fail(f"{where}.uri", f"cannot read {uri!r} ({file}): {reason}; expected the buffer file "
                                          f"next to {os.path.basename(self.path)}")
            self.resources.append(file)
            origin = repr(uri)
        if len(data) < declared:
            self.fail(where, f"declares byteLength {declared} but {origin} has {len(data)} bytes; "
                             "expected at least byteLength bytes")
        self.buffers[index] = data
        return data

    def resolve(self, uri: str, where: str) -> str:
        """The local file a relative URI refers to."""
        parsed = urllib.parse.urlsplit(uri)
        if parsed.scheme or uri.startswith("/") or parsed.netloc:
            self.fail(where, f"{uri!r} is not a relative path; expected a file path relative to the glTF file "
                             "or a data: URI")
        return os.path.join(self.base_dir, urllib.parse.unquote(parsed.path))

    def view(self, index: int, where: str) -> tuple[memoryview, int | None]:
        """``(bytes of bufferViews[index], byteStride or None)``, bounds checked."""
        views = self.array("bufferViews")
        if index >= len(views):
            self.fail(where, f"refers to bufferViews[{index}], but the file has {len(views)} bufferViews; "
                             f"expected an index below {len(views)}")
        vat = f"bufferViews[{index}]"
        view = self.obj(views[index], vat)
        extensions = view.get("extensions")
        if isinstance(extensions, dict) and any(name in extensions for name in COMPRESSION_EXTENSIONS):
            self.fail(vat, "is compressed (EXT_meshopt_compression); expected uncompressed animation data "
                           "(decompress the file first, e.g. with gltf-transform)")
        buffer_index = self.ref(view, "buffer", vat, "buffers")
        offset = self.integer(view, "byteOffset", vat, default=0)
        length = self.integer(view, "byteLength", vat, minimum=1)
        stride = self.integer(view, "byteStride", vat, default=None, minimum=4)
        data = self.buffer(buffer_index)
        if offset + length > len(data):
            self.fail(vat, f"byteOffset {offset} + byteLength {length} = {offset + length} reaches past the end of "
                           f"buffers[{buffer_index}] ({len(data)} bytes); expected the view inside its buffer")
        return memoryview(data)[offset:offset + length], stride

    def accessor(self, index: int, expect_type: str | None = None, where: str = "") -> np.ndarray:
        """Decode ``accessors[index]`` to float64, shape ``(count, width)``."""
        at = f"accessors[{index}]"
        accessor = self.obj(self.array("accessors")[index], at)
        component, dtype, width, count = self.accessor_header(index, expect_type, where)
        normalized = accessor.get("normalized", False)
        if not isinstance(normalized, bool):
            self.fail(f"{at}.normalized", f"is {_kind(normalized)}; expected true or false")
        if normalized and component not in NORMALIZED_DIVISORS:
            self.fail(f"{at}.normalized", f"is true for componentType {component}; expected normalized only for "
                                          "BYTE, UNSIGNED_BYTE, SHORT or UNSIGNED_SHORT")
        element = width * dtype.itemsize
        if "bufferView" in accessor:
            view_index = self.integer(accessor, "bufferView", at)
            data, stride = self.view(view_index, f"{at}.bufferView")
            offset = self.integer(accessor, "byteOffset", at, default=0)
            stride = stride or element
            if stride < element:
                self.fail(f"bufferViews[{view_index}].byteStride", f"is {stride} but accessors[{index}] has "
                                                                   f"{element}-byte elements; expected at least {element}")
            needed = offset + stride * (count - 1) + element
            if needed > len(data):
                self.fail(at, f"{count} elements of {element} bytes from byteOffset {offset} (stride {stride}) need "
                              f"{needed} bytes, but bufferViews[{view_index}] has {len(data)}; expected the "
                              "accessor to fit inside its buffer view")
            raw = np.ndarray((count, width), dtype=dtype, buffer=data, offset=offset, strides=(stride, dtype.itemsize))
            values = raw.astype(np.float64)
        else:
            if count > MAX_IMPLICIT_ELEMENTS:
                self.fail(f"{at}.count", f"is {count} without a bufferView; expected at most "
                                         f"{MAX_IMPLICIT_ELEMENTS} implicit (zero) elements")
            values = np.zeros((count, width))
        if "sparse" in accessor:
            self.apply_sparse(accessor, index, dtype, width, count, values)
        if normalized:
            values /= NORMALIZED_DIVISORS[component]
            if component in SIGNED_TYPES:
                np.maximum(values, -1.0, out=values)
        if component == FLOAT and not np.all(np.isfinite(values)):
            bad = tuple(int(i) for i in np.argwhere(~np.isfinite(values))[0])
            self.fail(at, f"element {bad[0]} component {bad[1]} is {values[bad]}; expected finite numbers")
        return values

    def accessor_header(self, index: int, expect_type: str | None, where: str):
        """Validate an accessor's componentType, type and count (no data read)."""
        at = f"accessors[{index}]"
        accessor = self.obj(self.array("accessors")[index], at)
        component = accessor.get("componentType")
        if not _is_index(component) or component not in COMPONENT_DTYPES:
            self.fail(f"{at}.componentType", f"is {_kind(component)}; expected one of "
                                             f"{', '.join(map(str, COMPONENT_DTYPES))}")
        kind = accessor.get("type")
        if not isinstance(kind, str) or kind not in TYPE_WIDTHS:
            self.fail(f"{at}.type", f"is {_kind(kind)}; expected one of {', '.join(TYPE_WIDTHS)}")
        if expect_type is not None and kind != expect_type:
            self.fail(where, f"accessors[{index}] has type {kind}; expected {expect_type}")
        count = self.integer(accessor, "count", at, minimum=1)
        return component, np.dtype(COMPONENT_DTYPES[component]), TYPE_WIDTHS[kind], count

    def apply_sparse(self, accessor: dict, index: int, dtype, width: int, count: int, values: np.ndarray) -> None:
        at = f"accessors[{index}].sparse"
        sparse = self.obj(accessor["sparse"], at)
        number = self.integer(sparse, "count", at, minimum=1)
        if number > count:
            self.fail(f"{at}.count", f"is {number}, more than the accessor's count {count}; expected at most {count}")
        indices = self.obj(sparse.get("indices"), f"{at}.indices")
        index_type = indices.get("componentType")
        if not _is_index(index_type) or index_type not in (5121, 5123, 5125):
            self.fail(f"{at}.indices.componentType", f"is {_kind(index_type)}; expected 5121, 5123 or 5125")
        positions = self.packed(indices, f"{at}.indices", np.dtype(COMPONENT_DTYPES[index_type]), number, 1)[:, 0]
        if np.any(np.diff(positions.astype(np.int64)) <= 0):
            self.fail(f"{at}.indices", "are not strictly increasing; expected strictly increasing element indices")
        if positions[-1] >= count:
            self.fail(f"{at}.indices", f"contain {int(positions[-1])}; expected indices below the count {count}")
        replacements = self.packed(self.obj(sparse.get("values"), f"{at}.values"), f"{at}.values", dtype, number, width)
        values[positions.astype(np.intp)] = replacements

    def packed(self, part: dict, where: str, dtype, count: int, width: int) -> np.ndarray:
        """Tightly packed ``(count, width)`` elements of a sparse indices/values block."""
        view_index = self.integer(part, "bufferView", where)
        data, _ = self.view(view_index, f"{where}.bufferView")
        offset = self.integer(part, "byteOffset", where, default=0)
        needed = offset + count * width * dtype.itemsize
        if needed > len(data):
            self.fail(where, f"{count} elements from byteOffset {offset} need {needed} bytes, but "
                             f"bufferViews[{view_index}] has {len(data)}; expected them to fit in the view")
        return np.frombuffer(data, dtype=dtype, count=count * width, offset=offset).reshape(count, width).astype(np.float64)

    # -- animations -----------------------------------------------------------

    def node_names(self) -> list[str]:
        nodes = self.array("nodes")
        names = []
        for i, node in enumerate(nodes):
            name = self.obj(node, f"nodes[{i}]").get("name")
            names.append(name if isinstance(name, str) and name else None)
        counts: dict[str, int] = {}
        for name in names:
            if name is not None:
                counts[name] = counts.get(name, 0) + 1
        labels = [name if name is not None and counts[name] == 1 else f"node{i}" for i, name in enumerate(names)]
        seen: dict[str, int] = {}
        for i, label in enumerate(labels):
            if label in seen:  # a node literally named "node3" and node 3 without a name
                labels[i] = f"{label}#{i}"
            seen[labels[i]] = i
        return labels

    def rest_pose(self, node: int) -> dict[str, np.ndarray]:
        """``nodes[node]``'s own TRS, the values a channel the node lacks keeps.

        ``{"translation": (3,), "rotation": (4,) (w, x, y, z), "scale": (3,)}``;
        glTF's defaults (zero, identity, one) where the node has none. A
        ``matrix`` (which the specification forbids on animated nodes) is
        decomposed when it is a translation · rotation · scale, else ignored.
        """
        at = f"nodes[{node}]"
        obj = self.obj(self.array("nodes")[node], at)
        rest = {path: default.copy() for path, default in REST_DEFAULTS.items()}
        if "matrix" in obj and not any(key in obj for key in REST_DEFAULTS):
            matrix = self.numbers(obj["matrix"], f"{at}.matrix", 16)
            from ..convert import from_transform

            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    # glTF stores the 4x4 column-major.
                    translation, rotation, scale = from_transform(matrix.reshape(4, 4).T)
            except InputError:
                return rest
            return {"translation": translation, "rotation": rotation, "scale": scale}
        for path, width in (("translation", 3), ("rotation", 4), ("scale", 3)):
            if path in obj:
                rest[path] = self.numbers(obj[path], f"{at}.{path}", width)
        rotation = rest["rotation"][XYZW_TO_WXYZ] if "rotation" in obj else rest["rotation"]
        size = float(np.sqrt(np.sum(rotation * rotation)))
        if size < ZERO_NORM:
            self.fail(f"{at}.rotation", "is the zero quaternion; expected a unit quaternion (x, y, z, w)")
        rest["rotation"] = rotation / size
        return rest

    def numbers(self, value, where: str, count: int) -> np.ndarray:
        if (not isinstance(value, list) or len(value) != count
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
            shown = json.dumps(value) if isinstance(value, list) and len(value) <= 16 else _kind(value)
            self.fail(where, f"is {shown[:120]}; expected an array of {count} numbers")
        array = np.array(value, dtype=np.float64)
        if not np.all(np.isfinite(array)):
            self.fail(where, f"holds {', '.join(repr(v) for v in value)}; expected finite numbers")
        return array

    def animations(self):
        names = self.node_names()
        rests: dict[int, dict[str, np.ndarray]] = {}
        clips, clip_tracks, untouched, ignored = [], {}, {}, []
        for a, animation in enumerate(self.array("animations")):
            at = f"animations[{a}]"
            animation = self.obj(animation, at)
            channels = animation.get("channels", [])
            samplers = animation.get("samplers", [])
            if not isinstance(channels, list):
                self.fail(f"{at}.channels", f"is {_kind(channels)}; expected an array")
            if not isinstance(samplers, list):
                self.fail(f"{at}.samplers", f"is {_kind(samplers)}; expected an array")
            decoded: dict[int, tuple] = {}
            tracks, kept = [], []
            for c, channel in enumerate(channels):
                cat = f"{at}.channels[{c}]"
                channel = self.obj(channel, cat)
                sampler = self.integer(channel, "sampler", cat)
                if sampler >= len(samplers):
                    self.fail(f"{cat}.sampler", f"refers to samplers[{sampler}], but {at} has {len(samplers)} "
                                                f"samplers; expected an index below {len(samplers)}")
                target = self.obj(channel.get("target"), f"{cat}.target")
                path = target.get("path")
                if not isinstance(path, str):
                    self.fail(f"{cat}.target.path", f"is {_kind(path)}; expected a string")
                if "node" not in target or path not in PATH_TYPES:
                    kept.append(c)
                    ignored.append(f"{cat} ({f'path {path!r}' if path not in PATH_TYPES else 'no target node'})")
                    continue
                node = self.ref(target, "node", f"{cat}.target", "nodes")
                key = (sampler, path)
                if key not in decoded:
                    decoded[key] = self.sampler(a, sampler, samplers[sampler], path)
                interpolation, times, values, in_tangents, out_tangents = decoded[key]
                if node not in rests:
                    rests[node] = self.rest_pose(node)
                tracks.append(Track(
                    target=names[node], path=path, times=times, values=values, interpolation=interpolation,
                    in_tangents=in_tangents, out_tangents=out_tangents, where=cat,
                    meta={"node": node, "channel": c, "sampler": sampler, "rest": rests[node]},
                ))
            name = animation.get("name")
            meta = {"index": a}
            if kept:
                meta["untouched"] = kept
            clips.append(Clip(name=name if isinstance(name, str) and name else f"animation{a}", tracks=tracks, meta=meta))
            clip_tracks[a] = list(tracks)
            untouched[a] = kept
        if ignored:
            warnings.warn(
                f"{self.path}: kept unchanged and not resampled (channels without a target node or with an "
                f"extension-defined path): {', '.join(ignored)}", IgnoredDataWarning, stacklevel=4,
            )
        return clips, names, clip_tracks, untouched

    def sampler(self, a: int, s: int, sampler, path: str):
        """Decode ``animations[a].samplers[s]`` for a channel with target ``path``."""
        sat = f"animations[{a}].samplers[{s}]"
        sampler = self.obj(sampler, sat)
        interpolation = sampler.get("interpolation", "LINEAR")
        if interpolation not in INTERPOLATIONS:
            self.fail(f"{sat}.interpolation", f"is {_kind(interpolation)}; expected one of {', '.join(INTERPOLATIONS)}")
        input_index = self.ref(sampler, "input", sat, "accessors")
        output_index = self.ref(sampler, "output", sat, "accessors")
        component, _, _, key_count = self.accessor_header(input_index, "SCALAR", f"{sat}.input")
        if component != FLOAT:
            self.fail(f"{sat}.input", f"accessors[{input_index}] has componentType {component}; expected 5126 (FLOAT) times")
        _, _, width, output_count = self.accessor_header(output_index, PATH_TYPES[path], f"{sat}.output")
        per_key = 3 if interpolation == "CUBICSPLINE" else 1
        if path == "weights":
            if output_count % (key_count * per_key):
                self.fail(f"{sat}.output", f"accessors[{output_index}] has {output_count} elements, not a multiple of "
                                           f"{per_key} x {key_count} keys; expected one weight per morph target per "
                                           f"{'tangent/value ' if per_key == 3 else ''}key")
            width = output_count // (key_count * per_key)
        elif output_count != key_count * per_key:
            if per_key == 3:
                self.fail(f"{sat}.output", f"CUBICSPLINE output accessors[{output_index}] has {output_count} elements "
                                           f"for {key_count} key times; expected 3 x {key_count} = {3 * key_count} "
                                           "(in-tangent, value, out-tangent per key)")
            self.fail(f"{sat}.output", f"accessors[{output_index}] has {output_count} elements for {key_count} key "
                                       f"times; expected {key_count}")
        times = self.accessor(input_index)[:, 0]
        steps = np.diff(times)
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0)) + 1
            self.fail(f"{sat}.input", f"key time {float(times[k])!r} comes after {float(times[k - 1])!r} at key {k} "
                                      f"(accessors[{input_index}]); expected strictly increasing key times")
        values = self.accessor(output_index).reshape(key_count, per_key, width)
        if path == "rotation":
            keys = values[:, per_key // 2]
            zero = np.sqrt(np.sum(keys * keys, axis=1)) < ZERO_NORM
            if np.any(zero):
                k = int(np.argmax(zero))
                shown = ", ".join(f"{x:g}" for x in keys[k])
                self.fail(f"{sat}.output", f"key {k} is the zero quaternion ({shown}); expected unit quaternions")
            values = values[..., XYZW_TO_WXYZ]
        if per_key == 3:
            return interpolation, times, values[:, 1], values[:, 0], values[:, 2]
        return interpolation, times, values[:, 0], None, None


def _decode_data_uri(uri: str, fail) -> bytes:
    header, comma, payload = uri.partition(",")
    if not comma:
        fail("is a data URI without a comma; expected data:[<mediatype>][;base64],<data>")
    if header.endswith(";base64"):
        try:
            return base64.b64decode(payload, validate=True)
        except (binascii.Error, ValueError):
            fail("holds invalid base64 data; expected a base64-encoded buffer")
    return urllib.parse.unquote_to_bytes(payload)


# --------------------------------------------------------------------------
# Quantisation
# --------------------------------------------------------------------------


def quantize_rotations(quats, quantize: str) -> np.ndarray:
    """Round unit quaternions to normalized ``int16``/``int8`` (see :func:`quatanim.quantize.quantize_rotations`)."""
    return _quantize.quantize_rotations(quats, quantize).astype(QUANTIZE[quantize][1])


def dequantize(values, component_type: int) -> np.ndarray:
    """Decode normalized integers as glTF specifies (``max(c / 127, -1)``, ``c / 255``, ...)."""
    decoded = np.asarray(values, dtype=np.float64) / NORMALIZED_DIVISORS[component_type]
    return np.maximum(decoded, -1.0) if component_type in SIGNED_TYPES else decoded


def quantized(quats, quantize: str | None) -> np.ndarray:
    """The rotations a viewer decodes after :func:`write` stores ``quats`` with ``quantize``.

    Parameters
    ----------
    quats : array_like, shape (n, 4)
        Unit quaternions ``(w, x, y, z)``.
    quantize : {None, "int16", "int8"}

    Returns
    -------
    ndarray, shape (n, 4)
        ``(w, x, y, z)``; float32-rounded for ``None``.
    """
    quats = np.asarray(quats, dtype=np.float64)
    if quantize is None:
        return quats.astype(np.float32).astype(np.float64)
    component = QUANTIZE[quantize][0]
    xyzw = quats[..., WXYZ_TO_XYZW].reshape(-1, 4)
    return dequantize(quantize_rotations(xyzw, quantize), component)[:, XYZW_TO_WXYZ].reshape(quats.shape)


# --------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------


def write(asset: Asset, path: str, fmt: str | None = None, matrices: bool = False, overwrite: bool = False,
          inputs=(), quantize: str | None = None, **ignored) -> None:
    """Write ``asset`` as ``.gltf`` (JSON with an embedded buffer) or ``.glb``.

    Parameters
    ----------
    asset : Asset
        From :func:`read` (changed clips are rewritten, the rest of the file is
        kept) or from any other reader (a new file with gizmo nodes is built).
    path : str
        Output file (``-`` for stdout). Written atomically through
        :func:`quatanim.io.atomic.open_output`.
    fmt : {"gltf", "glb"}, optional
        Default: by the suffix of ``path`` (``.gltf``, else GLB).
    matrices : bool
        Not available for glTF (it stores TRS channels): raises InputError.
    overwrite : bool
        Allow ``path`` to be the input file.
    inputs : sequence of str
        Input files never to be overwritten (the asset's own files are added).
    quantize : {None, "int16", "int8"}
        Store rotation outputs as normalized SHORT / BYTE.

    Raises
    ------
    InputError
        ``matrices`` requested, a bad ``quantize``, negative key times, a track
        whose target node does not exist.
    OutputError
        The file could not be written (nothing is left behind).
    """
    if matrices:
        raise InputError("per-frame matrices cannot be written as glTF; expected glTF output without --matrices "
                         "(glTF animates translation, rotation and scale)", path)
    if quantize not in (None, *QUANTIZE):
        raise InputError(f"unknown quantize {quantize!r}; expected one of {', '.join(QUANTIZE)}", path)
    if fmt is None:
        fmt = "gltf" if path.lower().endswith(".gltf") else "glb"
    if fmt not in ("gltf", "glb"):
        raise InputError(f"unknown glTF format {fmt!r}; expected 'gltf' or 'glb'", path)
    source = asset.source
    if isinstance(source, GltfSource):
        document, binary = _Rewriter(asset, source, quantize).run()
        document = _relocate_uris(document, source.base_dir, path)
        protected = (source.path, *source.resources)
    else:
        document, binary = _build_new(asset, quantize)
        protected = (asset.path,) if asset.path else ()
    data = _serialise(document, binary, fmt)
    with open_output(path, "wb", inputs=tuple(inputs) + tuple(p for p in protected if p), overwrite=overwrite) as stream:
        stream.write(data)


def _serialise(document: dict, binary: bytes, fmt: str) -> bytes:
    """glTF JSON (buffer 0 as a data URI) or a GLB container (buffer 0 in the BIN chunk)."""
    document = dict(document)
    buffers = [dict(b) for b in document.get("buffers", [])]
    if binary:
        buffers[0]["byteLength"] = len(binary)
        if fmt == "gltf":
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


class _Blob:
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


class _AnimationData:
    """Writes samplers for tracks: accessors appended to a document, bytes to a pending block.

    All new accessors of one animation go into one buffer view (each accessor
    4-byte aligned); :meth:`finish` places that view in the output buffer.
    """

    def __init__(self, document: dict, quantize: str | None):
        self.doc = document
        self.quantize = quantize
        self.pending: list[tuple[list[dict], bytes]] = []  # (new accessor objects, bytes) per animation

    def samplers(self, tracks: list[Track]) -> list[dict]:
        """One sampler per track; tracks with equal float32 times share one input accessor."""
        block = _Blob()
        accessors: list[dict] = []
        inputs: dict[bytes, int] = {}
        converted: dict[int, tuple] = {}  # id(track.times) -> (float32 times, key): resampled tracks share one array
        samplers = []
        for track in tracks:
            cached = converted.get(id(track.times))
            if cached is not None and cached[0] is track.times:
                times, key = cached[1], cached[2]
            else:
                original = track.times
                times, track = _float32_keys(track)
                key = times.tobytes()
                if track.times is original:
                    converted[id(original)] = (original, times, key)
            if key not in inputs:
                inputs[key] = self.add_accessor(block, accessors, times[:, None], FLOAT, "SCALAR", False,
                                                bounds=([float(times[0])], [float(times[-1])]))
            data, component, normalized = self.output(track)
            output = self.add_accessor(block, accessors, data, component, PATH_TYPES[track.path], normalized)
            samplers.append({"input": inputs[key], "interpolation": track.interpolation, "output": output})
        if accessors:
            self.pending.append((accessors, block.bytes()))
        return samplers

    def add_accessor(self, block: _Blob, accessors: list, data: np.ndarray, component: int, kind: str,
                     normalized: bool, bounds=None) -> int:
        offset = block.add(np.ascontiguousarray(data, dtype=COMPONENT_DTYPES[component]).tobytes())
        accessor = {"bufferView": None, "byteOffset": offset, "componentType": component, "count": int(data.shape[0]),
                    "type": kind}
        if normalized:
            accessor["normalized"] = True
        if bounds is not None:
            accessor["min"], accessor["max"] = bounds
        self.doc.setdefault("accessors", []).append(accessor)
        accessors.append(accessor)
        return len(self.doc["accessors"]) - 1

    def output(self, track: Track) -> tuple[np.ndarray, int, bool]:
        """The output accessor data ``(elements, width)``, its componentType and normalized flag."""
        values = track.values
        if track.path == "rotation" and track.interpolation != "CUBICSPLINE":
            values = _unit_rotations(values, track)
        if track.interpolation == "CUBICSPLINE":
            in_tangents = track.in_tangents.copy()
            out_tangents = track.out_tangents.copy()
            in_tangents[0] = 0.0  # unused by the spline; the specification asks for zeros
            out_tangents[-1] = 0.0
            stacked = np.stack((in_tangents, values, out_tangents), axis=1)  # (n, 3, k)
        else:
            stacked = values[:, None, :]
        if track.path == "rotation":
            stacked = stacked[..., WXYZ_TO_XYZW]
        width = 1 if track.path == "weights" else stacked.shape[-1]
        flat = stacked.reshape(-1, width)
        if track.path == "rotation" and self.quantize:
            component, _, scale = QUANTIZE[self.quantize]
            if track.interpolation == "CUBICSPLINE":
                tangents = stacked[:, [0, 2]]
                if np.any(np.abs(tangents) > 1.0):
                    warnings.warn(
                        f"{track.where or track.target}: CUBICSPLINE tangents exceed ±1 and cannot be stored as "
                        f"normalized {self.quantize}; this rotation channel is written as float32",
                        IgnoredDataWarning, stacklevel=5,
                    )
                    return self.float32(flat, track), FLOAT, False
                ints = np.round(stacked * scale)
                ints[:, 1] = quantize_rotations(stacked[:, 1], self.quantize)
                return ints.reshape(-1, 4), component, True
            return quantize_rotations(flat, self.quantize), component, True
        return self.float32(flat, track), FLOAT, False

    @staticmethod
    def float32(values: np.ndarray, track: Track) -> np.ndarray:
        return _to_float32(values, "values overflow float32; expected magnitudes below 3.4e38", track)

    def finish(self, blob: _Blob) -> None:
        """Place the pending animation data in ``blob``, one buffer view per animation."""
        views = self.doc.setdefault("bufferViews", [])
        for accessors, data in self.pending:
            offset = blob.add(data, alignment=4)
            views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data)})
            for accessor in accessors:  # objects, not indices: compaction may renumber accessors
                accessor["bufferView"] = len(views) - 1
        self.pending = []


def _to_float32(values: np.ndarray, message: str, track: Track) -> np.ndarray:
    """``values`` as float32, refusing (before casting: numpy would warn) magnitudes float32 cannot hold."""
    if np.any(np.abs(values) > FLOAT32_MAX):
        raise InputError(message, track.where or track.target)
    return values.astype(np.float32)


def _float32_keys(track: Track) -> tuple[np.ndarray, Track]:
    """The track's key times in float32 (glTF's only time type) and the track without collapsed keys.

    Keys closer than float32 can tell apart (e.g. a frame grid's appended end,
    ``1.2`` next to the float32 time ``1.2000000476837158`` read from a file)
    would make the times non-increasing; of each such run the last key is
    kept (the value from that instant on).
    """
    where = track.where or track.target
    times = _to_float32(track.times, "key times overflow float32; expected times below 3.4e38", track)
    if times[0] < 0:
        raise InputError(f"key time {float(track.times[0])!r} is negative; expected times >= 0 for glTF output "
                         "(glTF animations start at t = 0: shift the keys, or resample with --start 0 or later)", where)
    keep = np.append(np.diff(times) > 0, True)
    if keep.all():
        return times, track
    logger.info("%s: %d keys closer than float32 resolution merged", where, int((~keep).sum()))
    changes = {"times": track.times[keep], "values": track.values[keep]}
    if track.interpolation == "CUBICSPLINE":
        changes.update(in_tangents=track.in_tangents[keep], out_tangents=track.out_tangents[keep])
    return times[keep], track.replace(**changes)


def _unit_rotations(values: np.ndarray, track: Track) -> np.ndarray:
    norms = np.linalg.norm(values, axis=1)
    if np.any(norms < 1e-12):
        k = int(np.argmax(norms < 1e-12))
        raise InputError(f"rotation key {k} is the zero quaternion; expected unit quaternions", track.where or track.target)
    worst = float(np.max(np.abs(norms - 1.0)))
    if worst > UNIT_TOLERANCE:
        warnings.warn(f"{track.where or track.target}: rotation keys up to {worst:.3g} off unit length were normalised "
                      "for glTF", RenormalizedWarning, stacklevel=6)
    return values / norms[:, None]


# -- rewriting a glTF input ------------------------------------------------------


def _is_modified(clip: Clip, source: GltfSource, index: int) -> bool:
    if any(clip.meta.get(flag) for flag in ("resampled", "reduced", "modified")):
        return True
    original = source.clip_tracks.get(index)
    return original is None or len(original) != len(clip.tracks) or any(
        new is not old for new, old in zip(clip.tracks, original)
    )


def _used_extensions(value, found: set) -> set:
    """Names of every extension object anywhere in a JSON value."""
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            extensions = item.get("extensions")
            if isinstance(extensions, dict):
                found.update(extensions)
            stack.extend(item.values())
        elif isinstance(item, list):
            stack.extend(item)
    return found


def _items(document: dict, key: str):
    value = document.get(key)
    return [item for item in value if isinstance(item, dict)] if isinstance(value, list) else []


def _dict(value) -> dict:
    return value if isinstance(value, dict) else {}


def _is_index(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _accessor_sites(document: dict):
    """``(container, key)`` of every reference to an accessor this module knows about."""
    for mesh in _items(document, "meshes"):
        for primitive in _items(mesh, "primitives"):
            attributes = _dict(primitive.get("attributes"))
            yield from ((attributes, k) for k in attributes)
            if "indices" in primitive:
                yield primitive, "indices"
            for target in _items(primitive, "targets"):
                yield from ((target, k) for k in target)
    for skin in _items(document, "skins"):
        if "inverseBindMatrices" in skin:
            yield skin, "inverseBindMatrices"
    for animation in _items(document, "animations"):
        for sampler in _items(animation, "samplers"):
            yield from ((sampler, k) for k in ("input", "output") if k in sampler)
    for node in _items(document, "nodes"):
        instancing = _dict(_dict(node.get("extensions")).get("EXT_mesh_gpu_instancing"))
        attributes = _dict(instancing.get("attributes"))
        yield from ((attributes, k) for k in attributes)


def _view_sites(document: dict):
    """``(container, key)`` of every reference to a buffer view this module knows about."""
    for accessor in _items(document, "accessors"):
        if "bufferView" in accessor:
            yield accessor, "bufferView"
        sparse = _dict(accessor.get("sparse"))
        for part in (_dict(sparse.get("indices")), _dict(sparse.get("values"))):
            if "bufferView" in part:
                yield part, "bufferView"
    for image in _items(document, "images"):
        if "bufferView" in image:
            yield image, "bufferView"
    for mesh in _items(document, "meshes"):
        for primitive in _items(mesh, "primitives"):
            draco = _dict(_dict(primitive.get("extensions")).get("KHR_draco_mesh_compression"))
            if "bufferView" in draco:
                yield draco, "bufferView"


def _referenced(sites) -> set[int]:
    return {container[key] for container, key in sites if _is_index(container[key])}


def _renumber(sites, keep: list[int]) -> None:
    new_index = {old: new for new, old in enumerate(keep)}
    for container, key in sites:
        if _is_index(container[key]) and container[key] in new_index:
            container[key] = new_index[container[key]]


class _Rewriter:
    """Builds the output document and buffer for an asset read from glTF."""

    def __init__(self, asset: Asset, source: GltfSource, quantize: str | None):
        self.asset = asset
        self.source = source
        self.doc = copy.deepcopy(source.json)
        self.data = _AnimationData(self.doc, quantize)
        used = _used_extensions(self.doc, set())
        for key in ("extensionsUsed", "extensionsRequired"):
            if isinstance(self.doc.get(key), list):
                used.update(name for name in self.doc[key] if isinstance(name, str))
        unknown = {name for name in used if name not in SAFE_EXTENSIONS | HANDLED_EXTENSIONS
                   and not name.startswith("KHR_materials_")}
        self.conservative = bool(unknown)
        if unknown:
            logger.info("unknown extensions %s: keeping all accessors, buffer views and buffers", sorted(unknown))

    def run(self) -> tuple[dict, bytes]:
        doc = self.doc
        original = self.source.json
        n_accessors = len(original["accessors"]) if isinstance(original.get("accessors"), list) else 0
        n_views = len(original["bufferViews"]) if isinstance(original.get("bufferViews"), list) else 0
        animations = doc.get("animations") if isinstance(doc.get("animations"), list) else []
        emptied = []
        for clip in self.asset.clips:
            index = clip.meta.get("index")
            if _is_index(index) and 0 <= index < len(animations) and index in self.source.clip_tracks:
                if _is_modified(clip, self.source, index):
                    self.replace(animations[index], clip, index)
                    if not animations[index]["channels"]:
                        emptied.append(index)
            else:
                animations.append(self.new_animation(clip))
                doc["animations"] = animations
        if emptied:  # every channel was removed: an animation needs at least one
            doc["animations"] = [anim for a, anim in enumerate(animations) if a not in emptied]
            if not doc["animations"]:
                del doc["animations"]
        if self.conservative:
            return self.append_only()
        return self.compact(n_accessors, n_views)

    def node_index(self, track: Track) -> int:
        names = self.source.node_names
        node = track.meta.get("node")
        if _is_index(node) and 0 <= node < len(names) and names[node] == track.target:
            return node
        if track.target in names:
            return names.index(track.target)
        shown = ", ".join(repr(n) for n in names[:10]) + (", ..." if len(names) > 10 else "")
        raise InputError(f"no node named {track.target!r} in the glTF file; expected one of {shown or 'none'}",
                         track.where or self.source.path)

    def replace(self, animation: dict, clip: Clip, index: int) -> None:
        """Swap the samplers of ``animation`` for ones built from ``clip``'s tracks."""
        channels = animation.get("channels") if isinstance(animation.get("channels"), list) else []
        samplers = animation.get("samplers") if isinstance(animation.get("samplers"), list) else []
        untouched = set(self.source.untouched.get(index, []))
        by_channel: dict[int, Track] = {}
        extra: list[Track] = []
        for track in clip.tracks:
            channel = track.meta.get("channel")
            if _is_index(channel) and channel < len(channels) and channel not in untouched and channel not in by_channel:
                by_channel[channel] = track
            else:
                extra.append(track)
        new_samplers: list[dict] = []
        kept_sampler: dict[int, int] = {}
        plan: list[tuple[dict, Track | None]] = []  # (channel template, track or None if untouched)
        for c, channel in enumerate(channels):
            if c in untouched:
                s = channel["sampler"]
                if s not in kept_sampler:
                    kept_sampler[s] = len(new_samplers)
                    new_samplers.append(samplers[s])
                plan.append(({**channel, "sampler": kept_sampler[s]}, None))
            elif c in by_channel:
                plan.append((channel, by_channel[c]))
        plan.extend(({}, track) for track in extra)
        tracks = [track for _, track in plan if track is not None]
        built = iter(self.data.samplers(tracks))
        new_channels = []
        for template, track in plan:
            if track is None:
                new_channels.append(template)
                continue
            sampler = next(built)
            new_channels.append(self.channel(template, track, len(new_samplers)))
            new_samplers.append(sampler)
        animation["channels"] = new_channels
        animation["samplers"] = new_samplers

    def channel(self, template: dict, track: Track, sampler: int) -> dict:
        channel = dict(template)
        channel["sampler"] = sampler
        target = dict(_dict(template.get("target")))
        target["node"] = self.node_index(track)
        target["path"] = track.path
        channel["target"] = target
        return channel

    def new_animation(self, clip: Clip) -> dict:
        samplers = self.data.samplers(clip.tracks)
        channels = [self.channel({}, track, s) for s, track in enumerate(clip.tracks)]
        animation = {"channels": channels, "samplers": samplers}
        if clip.name:
            animation["name"] = clip.name
        return animation

    def compact(self, n_accessors: int, n_views: int) -> tuple[dict, bytes]:
        """Drop what only the replaced samplers used; merge all buffers into one.

        An accessor is dropped when the input referenced it and the output no
        longer does; a buffer view likewise (through accessors, sparse blocks,
        images, Draco). Objects the input already left unreferenced are kept.
        """
        doc = self.doc
        original = self.source.json
        accessors = doc.get("accessors") if isinstance(doc.get("accessors"), list) else []
        dropped = _referenced(_accessor_sites(original)) - _referenced(_accessor_sites(doc))
        keep = [i for i in range(len(accessors)) if not (i < n_accessors and i in dropped)]
        _renumber(list(_accessor_sites(doc)), keep)
        if accessors:
            doc["accessors"] = [accessors[i] for i in keep]
        dropped_views = _referenced(_view_sites(original)) - _referenced(_view_sites(doc))
        old_views = original.get("bufferViews") if isinstance(original.get("bufferViews"), list) else []
        kept_views = [v for v in range(n_views) if v not in dropped_views]
        # Merge the kept views of every buffer into one buffer; each view keeps
        # its byteOffset modulo 4, so the accessors inside stay aligned.
        blob = _Blob()
        new_views = []
        for v in kept_views:
            view = copy.deepcopy(old_views[v])
            if not isinstance(view, dict):
                new_views.append(view)
                continue
            offset = view.get("byteOffset", 0)
            length = view.get("byteLength", 0)
            offset = offset if _is_index(offset) else 0
            length = length if _is_index(length) else 0
            buffer_index = view.get("buffer")
            data = self.source.buffer(buffer_index) if _is_index(buffer_index) else b""
            new_offset = blob.add(data[offset:offset + length], alignment=4, phase=offset % 4)
            view["buffer"] = 0
            if new_offset or "byteOffset" in view:
                view["byteOffset"] = new_offset
            new_views.append(view)
        _renumber(list(_view_sites(doc)), kept_views)
        doc["bufferViews"] = new_views
        self.data.finish(blob)
        old_buffers = original.get("buffers") if isinstance(original.get("buffers"), list) else []
        first = _dict(old_buffers[0]) if old_buffers else {}
        if blob.size:
            doc["buffers"] = [{**{k: v for k, v in first.items() if k not in ("uri", "byteLength")},
                               "byteLength": blob.size}]
        else:
            doc.pop("buffers", None)
        for key in ("accessors", "bufferViews"):
            if key in doc and not doc[key]:
                del doc[key]
        return doc, blob.bytes()

    def append_only(self) -> tuple[dict, bytes]:
        """Keep every accessor, view and buffer at its index; new data goes at the end of buffer 0."""
        doc = self.doc
        buffers = doc.get("buffers") if isinstance(doc.get("buffers"), list) else []
        start = self.source.buffer(0)[: _dict(buffers[0]).get("byteLength", 0)] if buffers else b""
        blob = _Blob(start)
        self.data.finish(blob)
        if blob.size:
            if not buffers:
                buffers = [{}]
            buffers[0] = {k: v for k, v in buffers[0].items() if k != "uri"}
            buffers[0]["byteLength"] = blob.size
            doc["buffers"] = buffers
        return doc, blob.bytes()


def _relocate_uris(document: dict, base_dir: str, output: str) -> dict:
    """Rewrite relative image and buffer URIs so that they resolve from the output's directory."""
    if output == "-":
        return document
    out_dir = os.path.dirname(os.path.abspath(output))
    if os.path.realpath(out_dir) == os.path.realpath(base_dir):
        return document
    for key in ("images", "buffers"):
        for item in _items(document, key):
            uri = item.get("uri")
            if not isinstance(uri, str) or uri.startswith("data:"):
                continue
            parsed = urllib.parse.urlsplit(uri)
            if parsed.scheme or parsed.netloc or uri.startswith("/"):
                continue
            target = os.path.join(base_dir, urllib.parse.unquote(parsed.path))
            relative = os.path.relpath(target, out_dir).replace(os.sep, "/")
            item["uri"] = urllib.parse.quote(relative, safe="/")
    return document


# -- a new asset from CSV / BVH tracks ---------------------------------------------

#: Arrow length of the gizmo relative to the median bone length (skeletons).
GIZMO_BONE_FRACTION = 0.3
#: Arrow length without a skeleton, and the spacing of nodes without translation tracks.
GIZMO_SIZE = 0.1
NODE_SPACING = 0.3


def _skeleton(source):
    """``(names, parents, offsets)`` from a skeleton-like source, or None."""
    if source is None:
        return None
    get = source.get if isinstance(source, dict) else (lambda key: getattr(source, key, None))
    names, parents, offsets = get("names") or get("joints"), get("parents"), get("offsets")
    if names is None or parents is None or offsets is None:
        return None
    names = [str(n) for n in names]
    offsets = np.asarray(offsets, dtype=np.float64).reshape(-1, 3)
    if len(parents) != len(names) or len(offsets) != len(names):
        return None
    resolved = []
    for i, parent in enumerate(parents):
        if isinstance(parent, str):
            parent = names.index(parent) if parent in names else -1
        parent = -1 if parent is None or not 0 <= int(parent) < len(names) or int(parent) == i else int(parent)
        resolved.append(parent)
    return names, resolved, offsets


def _build_new(asset: Asset, quantize: str | None) -> tuple[dict, bytes]:
    from .. import __version__
    from .gizmo import axis_gizmo

    tracks = [track for clip in asset.clips for track in clip.tracks]
    weights = [t for t in tracks if t.path == "weights"]
    if weights:
        warnings.warn(f"{asset.path}: morph target weights tracks are skipped in a new glTF (its gizmo meshes have "
                      f"no morph targets): {', '.join(sorted({t.target for t in weights}))}", IgnoredDataWarning,
                      stacklevel=3)
    targets = list(dict.fromkeys(t.target for t in tracks if t.path != "weights"))
    skeleton = _skeleton(asset.source)
    nodes: list[dict] = []
    roots: list[int] = []
    if skeleton is not None:
        names, parents, offsets = skeleton
        for name, offset in zip(names, offsets):
            node = {"name": name, "mesh": 0}
            if np.any(offset):
                node["translation"] = [float(x) for x in offset]
            nodes.append(node)
        for i, parent in enumerate(parents):
            if parent < 0:
                roots.append(i)
            else:
                nodes[parent].setdefault("children", []).append(i)
        lengths = np.linalg.norm(offsets, axis=1)
        size = GIZMO_BONE_FRACTION * float(np.median(lengths[lengths > 0])) if np.any(lengths > 0) else GIZMO_SIZE
    else:
        names = []
        size = GIZMO_SIZE
    index = {name: i for i, name in enumerate(names)}
    translated = {t.target for t in tracks if t.path == "translation"}
    spread = 0
    for target in targets:
        if target in index:
            continue
        node = {"name": target, "mesh": 0}
        if target not in translated:
            if spread:
                node["translation"] = [spread * NODE_SPACING * size / GIZMO_SIZE, 0.0, 0.0]
            spread += 1
        index[target] = len(nodes)
        roots.append(len(nodes))
        nodes.append(node)
    if not nodes:
        nodes.append({"name": "gizmo", "mesh": 0})
        roots.append(0)

    document = {
        "asset": {"version": "2.0", "generator": f"quatanim {__version__}"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "materials": [{"name": "gizmo", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0],
                                                                 "metallicFactor": 0.0, "roughnessFactor": 0.8}}],
        "meshes": [],
        "accessors": [],
        "bufferViews": [],
        "buffers": [{}],
    }
    blob = _Blob()
    mesh = axis_gizmo(size)
    attributes = {}
    for name, array, target in (("POSITION", mesh.positions, 34962), ("NORMAL", mesh.normals, 34962),
                                ("COLOR_0", mesh.colors, 34962), (None, mesh.indices, 34963)):
        data = np.ascontiguousarray(array)
        offset = blob.add(data.tobytes())
        document["bufferViews"].append({"buffer": 0, "byteOffset": offset, "byteLength": data.nbytes, "target": target})
        accessor = {"bufferView": len(document["bufferViews"]) - 1,
                    "componentType": 5123 if name is None else FLOAT, "count": int(data.shape[0]),
                    "type": "SCALAR" if name is None else f"VEC{data.shape[1]}"}
        if name == "POSITION":
            accessor["min"] = [float(x) for x in data.min(axis=0)]
            accessor["max"] = [float(x) for x in data.max(axis=0)]
        document["accessors"].append(accessor)
        if name is None:
            indices = len(document["accessors"]) - 1
        else:
            attributes[name] = len(document["accessors"]) - 1
    document["meshes"].append({"name": "axis gizmo", "primitives": [
        {"attributes": attributes, "indices": indices, "material": 0, "mode": 4}]})

    writer = _AnimationData(document, quantize)
    animations = []
    for clip in asset.clips:
        clip_tracks = [t for t in clip.tracks if t.path != "weights"]
        if not clip_tracks:
            continue
        samplers = writer.samplers(clip_tracks)
        channels = [{"sampler": s, "target": {"node": index[t.target], "path": t.path}}
                    for s, t in enumerate(clip_tracks)]
        animations.append({"name": clip.name, "channels": channels, "samplers": samplers})
    writer.finish(blob)
    if animations:
        document["animations"] = animations
    document["buffers"][0]["byteLength"] = blob.size
    return document, blob.bytes()
