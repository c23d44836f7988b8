"""Reading glTF 2.0 and GLB: the JSON document decoded into tracks, validated once.

:func:`read` and :func:`parse` return an :class:`~quatanim.track.Asset` whose
``source`` is a :class:`GltfSource`, which :mod:`.writer` needs to rewrite the
file. See :mod:`quatanim.io.gltf` for what is read and how it is reported.
"""

from __future__ import annotations

import copy
import json
import os
import re
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import FormatError, IgnoredDataWarning, InputError
from ...quat import ZERO_NORM
from ...track import INTERPOLATIONS, Clip, Track, Asset
from . import meshopt
from .container import decode_data_uri, parse_json, split_glb
from .spec import (COMPONENT_DTYPES, COMPRESSION_EXTENSIONS, FLOAT, NORMALIZED_DIVISORS, PATH_TYPES, REST_DEFAULTS,
                   SIGNED_TYPES, TYPE_WIDTHS, XYZW_TO_WXYZ, as_dict, describe, is_index)

#: Largest element count accepted for an accessor without a buffer view (all
#: zeros plus sparse substitutions): there are no bytes to check the count against.
MAX_IMPLICIT_ELEMENTS = 1 << 24

_REQUIRED = object()

#: The extension whose channels target a JSON pointer instead of a node and path.
POINTER_EXTENSION = "KHR_animation_pointer"
#: Defaults of animatable float / vector properties that a file may leave out
#: (glTF 2.0 core and the KHR extensions Blender and three.js animate).
POINTER_DEFAULTS = {
    "baseColorFactor": [1.0, 1.0, 1.0, 1.0], "emissiveFactor": [0.0, 0.0, 0.0], "metallicFactor": 1.0,
    "roughnessFactor": 1.0, "alphaCutoff": 0.5, "strength": 1.0, "intensity": 1.0, "color": [1.0, 1.0, 1.0],
    "innerConeAngle": 0.0, "outerConeAngle": 0.7853981633974483, "emissiveStrength": 1.0, "ior": 1.5, "transmissionFactor": 0.0,
    "clearcoatFactor": 0.0, "clearcoatRoughnessFactor": 0.0, "sheenColorFactor": [0.0, 0.0, 0.0],
    "sheenRoughnessFactor": 0.0, "specularFactor": 1.0, "specularColorFactor": [1.0, 1.0, 1.0],
    "thicknessFactor": 0.0, "attenuationColor": [1.0, 1.0, 1.0], "iridescenceFactor": 0.0,
    "iridescenceIor": 1.3, "anisotropyStrength": 0.0, "anisotropyRotation": 0.0, "dispersion": 0.0,
}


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
        External files read so far (``.bin`` buffers: those of the animations once read, every
        one once the file was written out), never to be overwritten.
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
    node_names: list[str] = field(default_factory=list)
    clip_tracks: dict[int, list[Track]] = field(default_factory=dict)
    untouched: dict[int, list[int]] = field(default_factory=dict)
    _loader: Any = None
    _document: Any = None
    _geometry: Any = None

    @property
    def resources(self) -> tuple[str, ...]:
        return tuple(self._loader.resources) if self._loader is not None else ()

    @property
    def has_bin_chunk(self) -> bool:
        """True for a GLB with a BIN chunk (buffer 0's data)."""
        return self._loader is not None and self._loader.bin_chunk is not None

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

    @property
    def geometry(self):
        """The file's meshes, skins and morph targets as plain arrays (:func:`.meshes.read_geometry`,
        read on first use; None for a source without a document loader)."""
        if self._geometry is None and self._loader is not None:
            from .meshes import read_geometry

            self._geometry = read_geometry(self._loader)
        return self._geometry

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
    from ..inputs import open_input

    with open_input(path, "glTF/GLB") as stream:
        data = stream.read()
    return parse(data, path)


def parse(data: bytes, path: str = "<gltf>") -> Asset:
    """Parse glTF JSON or GLB bytes; see :func:`read`. ``path`` is used for messages and relative URIs."""
    is_glb = data[:4] == b"glTF" or path.lower().endswith(".glb")
    if is_glb:
        json_bytes, bin_chunk = split_glb(data, path)
    else:
        json_bytes, bin_chunk = data, None
    document = parse_json(json_bytes, path)
    loader = _Loader(document, path, bin_chunk)
    clips, node_names, clip_tracks, untouched = loader.animations()
    source = GltfSource(
        json=document, path=path, base_dir=os.path.dirname(os.path.abspath(path)), node_names=node_names,
        clip_tracks=clip_tracks, untouched=untouched, _loader=loader,
    )
    loader.source = source
    return Asset(clips=clips, path=path, format="glb" if is_glb else "gltf", source=source)



class _Loader:
    """Decodes the parts of a glTF document quatanim reads, validating each once."""

    def __init__(self, document: dict, path: str, bin_chunk: bytes | None):
        self.doc = document
        self.path = path
        self.bin_chunk = bin_chunk
        self.base_dir = os.path.dirname(os.path.abspath(path))
        self.buffers: dict[int, bytes] = {}
        self.decoded: dict[int, memoryview] = {}  # meshopt-compressed buffer views, decoded
        self.resources: list[str] = []
        self.source = None

    # -- small validated accessors of the JSON ---------------------------------

    def fail(self, where: str, message: str, error=InputError):
        raise error(message, f"{self.path}: {where}")

    def array(self, key: str) -> list:
        value = self.doc.get(key, [])
        if not isinstance(value, list):
            self.fail(key, f"is {describe(value)}; expected an array")
        return value

    def obj(self, value, where: str) -> dict:
        if not isinstance(value, dict):
            self.fail(where, f"is {describe(value)}; expected an object")
        return value

    def integer(self, obj: dict, key: str, where: str, default=_REQUIRED, minimum: int = 0) -> int:
        if key not in obj:
            if default is _REQUIRED:
                self.fail(where, f"has no `{key}`; expected an integer >= {minimum}")
            return default
        value = obj[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(f"{where}.{key}", f"is {describe(value)}; expected an integer >= {minimum}")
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
            self.fail(f"{where}.uri", f"is {describe(uri)}; expected a string")
        elif uri.startswith("data:"):
            data = decode_data_uri(uri, lambda message: self.fail(f"{where}.uri", message))
            origin = "its data URI"
        else:
            if self.path == "-":
                self.fail(f"{where}.uri", f"is the external file {uri!r}, which glTF read from standard input "
                                          "cannot refer to; expected buffers embedded as data: URIs (or pass the "
                                          "file's path, or pipe a GLB)")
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
        import urllib.parse  # only for files with external resources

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
        compressed = [name for name in COMPRESSION_EXTENSIONS if isinstance(extensions, dict) and name in extensions]
        self.ref(view, "buffer", vat, "buffers")
        length = self.integer(view, "byteLength", vat, minimum=1)
        stride = self.integer(view, "byteStride", vat, default=None, minimum=4)
        if compressed:
            return self.decompressed(index, view, compressed[0], length, stride), stride
        buffer_index = self.ref(view, "buffer", vat, "buffers")
        offset = self.integer(view, "byteOffset", vat, default=0)
        data = self.buffer(buffer_index)
        if offset + length > len(data):
            self.fail(vat, f"byteOffset {offset} + byteLength {length} = {offset + length} reaches past the end of "
                           f"buffers[{buffer_index}] ({len(data)} bytes); expected the view inside its buffer")
        return memoryview(data)[offset:offset + length], stride

    def decompressed(self, index: int, view: dict, name: str, length: int, stride: int | None) -> memoryview:
        """The bytes of a meshopt-compressed ``bufferViews[index]``, decoded once (:mod:`.meshopt`)."""
        if index in self.decoded:
            return self.decoded[index]
        at = f"bufferViews[{index}].extensions.{name}"
        extension = self.obj(view["extensions"][name], at)
        buffer_index = self.ref(extension, "buffer", at, "buffers")
        offset = self.integer(extension, "byteOffset", at, default=0)
        compressed_length = self.integer(extension, "byteLength", at, minimum=1)
        element = self.integer(extension, "byteStride", at, minimum=1)
        count = self.integer(extension, "count", at, minimum=1)
        mode = extension.get("mode")
        filter_name = extension.get("filter", "NONE")
        if mode != "ATTRIBUTES":
            self.fail(f"{at}.mode", f"is {describe(mode)}; expected 'ATTRIBUTES' for animation data (TRIANGLES and "
                                    "INDICES compress mesh indices)")
        # EXT_meshopt_compression is KHR_meshopt_compression without bitstream version 1 and the COLOR filter.
        khr = name == "KHR_meshopt_compression"
        filters = meshopt.FILTERS if khr else meshopt.EXT_FILTERS
        if not isinstance(filter_name, str) or filter_name not in filters:
            self.fail(f"{at}.filter", f"is {describe(filter_name)}; expected one of {', '.join(filters)}")
        if stride is not None and stride != element:
            self.fail(at, f"byteStride {element} differs from the bufferView's byteStride {stride}; expected them "
                          "to match")
        if element * count != length:
            self.fail(at, f"count {count} x byteStride {element} = {count * element} bytes, but the bufferView's "
                          f"byteLength is {length}; expected them to match")
        data = self.buffer(buffer_index)
        if offset + compressed_length > len(data):
            self.fail(at, f"byteOffset {offset} + byteLength {compressed_length} reaches past the end of "
                          f"buffers[{buffer_index}] ({len(data)} bytes); expected the data inside its buffer")
        try:
            elements = meshopt.decode_attributes(memoryview(data)[offset:offset + compressed_length], count, element,
                                                 versions=(0, 1) if khr else (0,))
            elements = meshopt.unfilter(elements, filter_name)
        except ValueError as error:
            self.fail(at, f"cannot be decoded: {error}")
        self.decoded[index] = memoryview(elements.tobytes())
        return self.decoded[index]

    def accessor(self, index: int, expect_type: str | None = None, where: str = "") -> np.ndarray:
        """Decode ``accessors[index]`` to float64, shape ``(count, width)``."""
        at = f"accessors[{index}]"
        accessor = self.obj(self.array("accessors")[index], at)
        component, dtype, width, count = self.accessor_header(index, expect_type, where)
        normalized = accessor.get("normalized", False)
        if not isinstance(normalized, bool):
            self.fail(f"{at}.normalized", f"is {describe(normalized)}; expected true or false")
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
        if not is_index(component) or component not in COMPONENT_DTYPES:
            self.fail(f"{at}.componentType", f"is {describe(component)}; expected one of "
                                             f"{', '.join(map(str, COMPONENT_DTYPES))}")
        kind = accessor.get("type")
        if not isinstance(kind, str) or kind not in TYPE_WIDTHS:
            self.fail(f"{at}.type", f"is {describe(kind)}; expected one of {', '.join(TYPE_WIDTHS)}")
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
        if not is_index(index_type) or index_type not in (5121, 5123, 5125):
            self.fail(f"{at}.indices.componentType", f"is {describe(index_type)}; expected 5121, 5123 or 5125")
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
            from ...convert import from_transform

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
            shown = json.dumps(value) if isinstance(value, list) and len(value) <= 16 else describe(value)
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
                self.fail(f"{at}.channels", f"is {describe(channels)}; expected an array")
            if not isinstance(samplers, list):
                self.fail(f"{at}.samplers", f"is {describe(samplers)}; expected an array")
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
                    self.fail(f"{cat}.target.path", f"is {describe(path)}; expected a string")
                pointer = self.pointer(target) if path == "pointer" else None
                pointed = _node_pointer(pointer, len(names)) if pointer is not None else None
                if pointed is not None:
                    node, path = pointed
                elif pointer is not None:
                    expect = _pointer_type(self.doc, pointer)
                    if expect is None:
                        kept.append(c)
                        ignored.append(f"{cat} (pointer {pointer!r}: not a number or vector in this file)")
                        continue
                    key = (sampler, expect)
                    if key not in decoded:
                        decoded[key] = self.sampler(a, sampler, samplers[sampler], "pointer", expect)
                    interpolation, times, values, in_tangents, out_tangents = decoded[key]
                    tracks.append(Track(
                        target=pointer, path="pointer", times=times, values=values, interpolation=interpolation,
                        in_tangents=in_tangents, out_tangents=out_tangents, where=cat,
                        meta={"pointer": pointer, "channel": c, "sampler": sampler},
                    ))
                    continue
                elif "node" not in target or path not in PATH_TYPES:
                    kept.append(c)
                    ignored.append(f"{cat} ({f'path {path!r}' if path not in PATH_TYPES else 'no target node'})")
                    continue
                else:
                    node = self.ref(target, "node", f"{cat}.target", "nodes")
                key = (sampler, path)
                if key not in decoded:
                    decoded[key] = self.sampler(a, sampler, samplers[sampler], path)
                interpolation, times, values, in_tangents, out_tangents = decoded[key]
                if node not in rests:
                    rests[node] = self.rest_pose(node)
                stored = self.unit_tolerance(samplers[sampler]) if path == "rotation" else None
                tracks.append(Track(
                    target=names[node], path=path, times=times, values=values, interpolation=interpolation,
                    in_tangents=in_tangents, out_tangents=out_tangents, where=cat,
                    meta={"node": node, "channel": c, "sampler": sampler, "rest": rests[node],
                          **({"pointer": pointer} if pointer is not None else {}),
                          **({"unit_tolerance": stored} if stored is not None else {})},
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

    def unit_tolerance(self, sampler: dict) -> float | None:
        """How far from unit length rotation keys stored in this sampler's output may be, as stored:
        ``1/D`` for a normalized BYTE (D = 127) or SHORT (D = 32767) accessor, else None.

        Rounding the four components to steps of ``1/D`` moves a unit quaternion's norm by at
        most ``|e| <= 1/D``: such keys (quantised ones, or those meshopt's QUATERNION filter
        rebuilt, as gltfpack writes them: norms 1 ± 2e-5) are unit quaternions as stored, and
        resampling normalises them without a warning (``meta["unit_tolerance"]``).
        """
        accessors = self.array("accessors")
        index = sampler.get("output")
        if not is_index(index) or index >= len(accessors) or not isinstance(accessors[index], dict):
            return None
        accessor = accessors[index]
        component = accessor.get("componentType")
        if component == FLOAT and self.exponential_view(accessor.get("bufferView")):
            # meshopt's EXPONENTIAL filter rounds float components to a power-of-two step:
            # steps as fine as a SHORT's keep norms within 1/32767, as a SHORT's rounding does
            return 1.0 / NORMALIZED_DIVISORS[5122]
        if accessor.get("normalized") is not True or component not in SIGNED_TYPES:
            return None
        return 1.0 / NORMALIZED_DIVISORS[component]

    def exponential_view(self, view) -> bool:
        """True when buffer view ``view`` is meshopt-compressed with the EXPONENTIAL filter."""
        views = self.array("bufferViews")
        if not is_index(view) or view >= len(views) or not isinstance(views[view], dict):
            return False
        extensions = as_dict(views[view].get("extensions"))
        return any(as_dict(extensions.get(name)).get("filter") == "EXPONENTIAL" for name in COMPRESSION_EXTENSIONS)

    def pointer(self, target: dict) -> str | None:
        """The JSON pointer of a ``KHR_animation_pointer`` target, or None."""
        extension = as_dict(as_dict(target.get("extensions")).get(POINTER_EXTENSION))
        pointer = extension.get("pointer")
        return pointer if isinstance(pointer, str) and pointer.startswith("/") else None

    def sampler(self, a: int, s: int, sampler, path: str, expect: str | None = None):
        """Decode ``animations[a].samplers[s]`` for a channel with target ``path`` (output type ``expect``)."""
        sat = f"animations[{a}].samplers[{s}]"
        sampler = self.obj(sampler, sat)
        interpolation = sampler.get("interpolation", "LINEAR")
        if interpolation not in INTERPOLATIONS:
            self.fail(f"{sat}.interpolation", f"is {describe(interpolation)}; expected one of {', '.join(INTERPOLATIONS)}")
        input_index = self.ref(sampler, "input", sat, "accessors")
        output_index = self.ref(sampler, "output", sat, "accessors")
        component, _, _, key_count = self.accessor_header(input_index, "SCALAR", f"{sat}.input")
        if component != FLOAT:
            self.fail(f"{sat}.input", f"accessors[{input_index}] has componentType {component}; expected 5126 (FLOAT) times")
        _, _, width, output_count = self.accessor_header(output_index, expect or PATH_TYPES[path], f"{sat}.output")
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



#: ``/nodes/<i>/<path>`` pointers: animated exactly like the core channel paths.
_NODE_POINTER = re.compile(r"^/nodes/(0|[1-9][0-9]*)/(rotation|translation|scale|weights)$")


def _node_pointer(pointer: str, nodes: int) -> tuple[int, str] | None:
    """``(node, path)`` of a pointer to a node's TRS or weights (an existing node), else None."""
    match = _NODE_POINTER.match(pointer)
    if match is None or int(match.group(1)) >= nodes:
        return None
    return int(match.group(1)), match.group(2)


def resolve_pointer(document: dict, pointer: str):
    """The value a JSON pointer (RFC 6901) designates in ``document``; raises KeyError when there is none."""
    value = document
    for token in pointer.split("/")[1:]:
        token = token.replace("~1", "/").replace("~0", "~")
        if isinstance(value, dict) and token in value:
            value = value[token]
        elif isinstance(value, list) and token.isdigit() and int(token) < len(value):
            value = value[int(token)]
        else:
            raise KeyError(pointer)
    return value


def _pointer_type(document: dict, pointer: str) -> str | None:
    """The accessor type of a pointer to a float or vector property (``SCALAR``, ``VEC2``-``VEC4``), else None.

    The property must exist in the file, or be a known float property of an
    existing object (its default then applies); booleans, integers used as
    indices, strings and objects are not animated by quatanim.
    """
    try:
        value = resolve_pointer(document, pointer)
    except KeyError:
        parent, _, leaf = pointer.rpartition("/")
        try:
            owner = resolve_pointer(document, parent)
        except KeyError:
            return None
        if not isinstance(owner, dict) or leaf not in POINTER_DEFAULTS:
            return None
        value = POINTER_DEFAULTS[leaf]
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return "SCALAR"
    if (isinstance(value, list) and 2 <= len(value) <= 4
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        return f"VEC{len(value)}"
    return None
