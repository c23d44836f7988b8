"""What the glTF 2.0 specification fixes, and small helpers on parsed JSON values.

Component and accessor types, the normalized-integer divisors, the channel
paths and their output types, glTF's ``(x, y, z, w)`` quaternion order: shared
by the reader, the writer and the rewriter.
"""

from __future__ import annotations

import numpy as np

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

#: glTF <-> quatanim component order of quaternions.
XYZW_TO_WXYZ = [3, 0, 1, 2]
WXYZ_TO_XYZW = [1, 2, 3, 0]

#: Buffer-view compression extensions: their views' bytes are not the data.
COMPRESSION_EXTENSIONS = ("EXT_meshopt_compression", "KHR_meshopt_compression")


def describe(value) -> str:
    """A JSON value described for a message: ``the string 'x'``, ``an array``, ``null``."""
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



def items(document: dict, key: str) -> list[dict]:
    """The objects of the array ``document[key]`` (nothing when it is not an array)."""
    value = document.get(key)
    return [item for item in value if isinstance(item, dict)] if isinstance(value, list) else []


def as_dict(value) -> dict:
    """``value`` when it is an object, else an empty dict."""
    return value if isinstance(value, dict) else {}


def is_index(value) -> bool:
    """True for a JSON integer (not a boolean)."""
    return isinstance(value, int) and not isinstance(value, bool)


def animation_bytes(document: dict) -> int:
    """Bytes of animation data as stored: the buffer views the animation samplers' accessors use.

    Each view counted once, at its stored length: a view compressed with
    EXT_/KHR_meshopt_compression at the length of its compressed stream (its
    fallback bytes are not stored data), sparse accessors' index and value views
    included. JSON is not counted.
    """
    accessors = document.get("accessors") if isinstance(document.get("accessors"), list) else []
    views = document.get("bufferViews") if isinstance(document.get("bufferViews"), list) else []
    used: set[int] = set()
    for animation in items(document, "animations"):
        for sampler in items(animation, "samplers"):
            for key in ("input", "output"):
                index = sampler.get(key)
                if not (is_index(index) and 0 <= index < len(accessors)) or not isinstance(accessors[index], dict):
                    continue
                accessor = accessors[index]
                sparse = as_dict(accessor.get("sparse"))
                for view in (accessor.get("bufferView"), as_dict(sparse.get("indices")).get("bufferView"),
                             as_dict(sparse.get("values")).get("bufferView")):
                    if is_index(view) and 0 <= view < len(views):
                        used.add(view)
    total = 0
    for index in used:
        view = as_dict(views[index])
        extensions = as_dict(view.get("extensions"))
        compressed = next((as_dict(extensions[name]) for name in COMPRESSION_EXTENSIONS if name in extensions), None)
        length = (compressed or view).get("byteLength", 0)
        total += length if is_index(length) else 0
    return total
