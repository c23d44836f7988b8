"""Writing glTF 2.0 and GLB: samplers from tracks, a new asset for CSV/BVH input, quantisation.

:func:`write` serialises through :mod:`.container`; an asset read from glTF is
rewritten by :mod:`.rewriter` (everything quatanim did not change is kept), any
other asset is built anew with gizmo nodes (:func:`build_new`). See
:mod:`quatanim.io.gltf` for the decisions.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..._log import get_logger
from ...errors import IgnoredDataWarning, InputError, RenormalizedWarning
from ... import quantize as _quantize
from ...track import Asset, Track
from ..atomic import open_output
from . import meshopt
from .container import PLACEHOLDER, Blob, Placeholder, serialise
from .reader import GltfSource
from .spec import (COMPONENT_DTYPES, FLOAT, FLOAT32_MAX, NORMALIZED_DIVISORS, PATH_TYPES, SIGNED_TYPES, WXYZ_TO_XYZW,
                   XYZW_TO_WXYZ)

logger = get_logger(__name__)

#: ``compress`` values :func:`write` accepts.
COMPRESSIONS = ("meshopt",)
#: Bits per component of rotations stored through meshopt's QUATERNION filter.
MESHOPT_QUATERNION_BITS = 16
#: A bound on the rotation angle (radians) the QUATERNION filter moves a unit quaternion: three
#: components rounded to 16-bit integers scaled by sqrt(2), the fourth recomputed, all four
#: rounded again to normalized SHORT (chord < 2/32767 including the renormalisation players do).
MESHOPT_ROTATION_ERROR = 4.0 * float(np.arcsin(1.0 / 32767.0))
#: What a decoded key's norm ``s`` adds for a player that composes it as decoded (three.js: ``s² R + (1 - s²) I``,
#: which moves a point ``r`` away by up to ``|1 - s²| |R - I| r <= 2 |1 - s²| r``): the four components are
#: rounded to 1/32767 each, so ``|s - 1| <= 1/32767`` and ``2 |1 - s²| <= 4.0001 / 32767``.
MESHOPT_NORM_ERROR = 4.0001 / 32767.0

#: ``quantize`` option -> (componentType, dtype, largest magnitude).
QUANTIZE = {"int16": (5122, "<i2", 32767), "int8": (5120, "<i1", 127)}
#: LINEAR/STEP rotation values further than this from unit length are normalised with a warning.
UNIT_TOLERANCE = 1e-3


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
          inputs=(), quantize: str | None = None, compress: str | None = None, **ignored) -> dict:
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
    compress : {None, "meshopt"}
        Store the rewritten animation data EXT_meshopt_compression-compressed (ATTRIBUTES mode;
        LINEAR/STEP rotations through the QUATERNION filter at 16 bits, the rest lossless).

    Returns
    -------
    dict
        ``{"encoder_error": radians}``: the largest angle by which compression moved a rotation key
        (measured; at most :data:`MESHOPT_ROTATION_ERROR`), 0 without ``compress``.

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
    if compress not in (None, *COMPRESSIONS):
        raise InputError(f"unknown compress {compress!r}; expected one of {', '.join(COMPRESSIONS)}", path)
    if fmt is None:
        fmt = "gltf" if path.lower().endswith(".gltf") else "glb"
    if fmt not in ("gltf", "glb"):
        raise InputError(f"unknown glTF format {fmt!r}; expected 'gltf' or 'glb'", path)
    data, stats = encode(asset, path, fmt, quantize, compress)
    source = asset.source
    protected = (source.path, *source.resources) if isinstance(source, GltfSource) else (
        (asset.path,) if asset.path else ())
    with open_output(path, "wb", inputs=tuple(inputs) + tuple(p for p in protected if p), overwrite=overwrite) as stream:
        stream.write(data)
    return {"encoder_error": float(stats.get("encoder_error", 0.0))}


def encode(asset: Asset, path: str, fmt: str, quantize: str | None = None, compress: str | None = None,
           group_views: bool = False) -> tuple[bytes, dict]:
    """The bytes :func:`write` writes at ``path`` (``fmt`` ``"gltf"`` or ``"glb"``), and its stats
    (``encoder_error``, ``document``: the JSON written). ``group_views`` puts each animation's
    compressed accessors of one filter and stride into one buffer view."""
    source = asset.source
    stats: dict = {}
    if isinstance(source, GltfSource):
        from .rewriter import rewrite  # it builds on AnimationData below

        document, binary = rewrite(asset, source, quantize, path, compress, stats, group_views=group_views)
    else:
        document, binary = build_new(asset, quantize, compress, stats, group_views=group_views)
    stats["document"] = document
    return serialise(document, binary, fmt), stats


def output_type(track: Track) -> str:
    """The accessor type of a track's sampler output: by path, or by width for ``pointer`` tracks."""
    if track.path == "pointer":
        return "SCALAR" if track.values.shape[1] == 1 else f"VEC{track.values.shape[1]}"
    return PATH_TYPES[track.path]


class AnimationData:
    """Writes samplers for tracks: accessors appended to a document, bytes to a pending block.

    All new accessors of one animation go into one buffer view (each accessor
    4-byte aligned); :meth:`finish` places that view in the output buffer.
    """

    def __init__(self, document: dict, quantize: str | None, compress: str | None = None, group_views: bool = False):
        self.doc = document
        self.quantize = quantize
        self.compress = compress
        #: With ``compress``: one view per animation and (filter, stride) instead of one per accessor,
        #: so that the meshopt stream of similar tracks runs on (``quatanim compress``).
        self.group_views = group_views
        self.calls = 0
        self.pending: list[tuple[list[dict], bytes]] = []  # (new accessor objects, bytes) per animation
        self.compressed: list[tuple[dict, np.ndarray, str]] = []  # (accessor, (count, stride) bytes, filter)
        #: Largest rotation angle (radians) by which meshopt encoding moved a key (0 without ``compress``).
        self.encoder_error = 0.0

    def samplers(self, tracks: list[Track]) -> list[dict]:
        """One sampler per track; tracks with equal float32 times share one input accessor."""
        block = Blob()
        accessors: list[dict] = []
        inputs: dict[bytes, int] = {}
        converted: dict[int, tuple] = {}  # id(track.times) -> (float32 times, key): resampled tracks share one array
        samplers = []
        self.calls += 1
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
            if track.interpolation == "CUBICSPLINE" and times.size < 2:
                # glTF requires two keys for CUBICSPLINE; one key plays the same as LINEAR.
                track = track.replace(interpolation="LINEAR", in_tangents=None, out_tangents=None)
            if key not in inputs:
                inputs[key] = self.add_accessor(block, accessors, times[:, None], FLOAT, "SCALAR", False,
                                                bounds=([float(times[0])], [float(times[-1])]))
            data, component, normalized, filter_name = self.output(track)
            output = self.add_accessor(block, accessors, data, component, output_type(track), normalized,
                                       filter_name=filter_name)
            samplers.append({"input": inputs[key], "interpolation": track.interpolation, "output": output})
        if accessors:
            self.pending.append((accessors, block.bytes()))
        return samplers

    def add_accessor(self, block: Blob, accessors: list, data: np.ndarray, component: int, kind: str,
                     normalized: bool, bounds=None, filter_name: str = "NONE") -> int:
        stored = np.ascontiguousarray(data, dtype=COMPONENT_DTYPES[component])
        accessor = {"bufferView": None, "componentType": component, "count": int(data.shape[0]), "type": kind}
        if self.compress:  # a view of its own (or of its group), compressed by finish()
            self.compressed.append((accessor, stored.reshape(stored.shape[0], -1).view(np.uint8), filter_name,
                                    self.calls if self.group_views else None))
        else:
            accessor["byteOffset"] = block.add(stored.tobytes())
        if normalized:
            accessor["normalized"] = True
        if bounds is not None:
            accessor["min"], accessor["max"] = bounds
        self.doc.setdefault("accessors", []).append(accessor)
        if not self.compress:
            accessors.append(accessor)
        return len(self.doc["accessors"]) - 1

    def output(self, track: Track) -> tuple[np.ndarray, int, bool, str]:
        """The output accessor data ``(elements, width)``, componentType, normalized flag and meshopt filter.

        With ``compress="meshopt"``, LINEAR/STEP rotations (not ``quantize="int8"``) are stored for
        the QUATERNION filter (16 bits): normalized SHORT once decoded. A track whose
        ``meta["stored"]`` holds its encoding (``data``, ``component``, ``normalized``, ``filter``:
        :mod:`quatanim.compress` chose it) is written as it says.
        """
        stored = track.meta.get("stored")
        if stored is not None:
            return stored["data"], stored["component"], stored["normalized"], stored["filter"]
        if (self.compress and track.path == "rotation" and track.interpolation != "CUBICSPLINE"
                and self.quantize != "int8"):
            xyzw = _unit_rotations(track.values, track)[:, WXYZ_TO_XYZW]
            stored = meshopt.filter_quaternions_unit(xyzw, MESHOPT_QUATERNION_BITS)
            decoded = dequantize(meshopt.unfilter(stored.view(np.uint8).reshape(-1, 8), "QUATERNION")
                                 .view("<i2").reshape(-1, 4), 5122)
            decoded /= np.linalg.norm(decoded, axis=1, keepdims=True)
            dots = np.abs(np.sum(decoded * xyzw, axis=1))
            self.encoder_error = max(self.encoder_error, float(2 * np.arccos(np.clip(dots, 0.0, 1.0)).max()))
            return stored, 5122, True, "QUATERNION"
        return (*self.plain_output(track), "NONE")

    def plain_output(self, track: Track) -> tuple[np.ndarray, int, bool]:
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

    def finish(self, blob: Blob, fallback: Placeholder | None = None) -> None:
        """Place the pending animation data in ``blob``, one buffer view per animation.

        Compressed accessors get a view each: the EXT_meshopt_compression stream in
        ``blob``, the uncompressed layout in ``fallback`` (a buffer without data).
        """
        views = self.doc.setdefault("bufferViews", [])
        groups: dict[tuple, list] = {}
        for accessor, data, filter_name, group in self.compressed:
            key = (group, filter_name, data.shape[1]) if group is not None else (id(accessor),)
            groups.setdefault(key, []).append((accessor, data, filter_name))
        for members in groups.values():
            data = members[0][1] if len(members) == 1 else np.concatenate([m[1] for m in members])
            filter_name = members[0][2]
            first = 0
            for accessor, part, _ in members:
                if len(members) > 1:
                    accessor["byteOffset"] = first * int(part.shape[1])
                first += int(part.shape[0])
            encoded = meshopt.encode_attributes(data)
            extension = {"buffer": 0, "byteOffset": blob.add(encoded, alignment=4), "byteLength": len(encoded),
                         "byteStride": int(data.shape[1]), "mode": "ATTRIBUTES", "count": int(data.shape[0])}
            if filter_name != "NONE":
                extension["filter"] = filter_name
            views.append({"buffer": PLACEHOLDER, "byteOffset": fallback.add(data.nbytes), "byteLength": int(data.nbytes),
                          "extensions": {fallback.name: extension}})
            for accessor, _, _ in members:
                accessor["bufferView"] = len(views) - 1
        self.compressed = []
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


def _median(values: np.ndarray) -> float:
    """``np.median`` of a 1-D array of finite numbers, written out: ``np.median`` imports
    ``numpy.ma`` on first use (about 30 ms of start-up for one number)."""
    ordered = np.sort(values)
    middle = ordered.size // 2
    return float(ordered[middle] if ordered.size % 2 else (ordered[middle - 1] + ordered[middle]) / 2.0)


def build_new(asset: Asset, quantize: str | None, compress: str | None = None,
              stats: dict | None = None, group_views: bool = False) -> tuple[dict, bytes]:
    from ... import __version__
    from ..gizmo import axis_gizmo

    tracks = [track for clip in asset.clips for track in clip.tracks]
    weights = [t for t in tracks if t.path == "weights"]
    if weights:
        warnings.warn(f"{asset.path}: morph target weights tracks are skipped in a new glTF (its gizmo meshes have "
                      f"no morph targets): {', '.join(sorted({t.target for t in weights}))}", IgnoredDataWarning,
                      stacklevel=3)
    pointers = [t for t in tracks if t.path == "pointer"]
    if pointers:
        warnings.warn(f"{asset.path}: KHR_animation_pointer tracks are skipped in a new glTF (the properties they "
                      f"animate are not in it): {', '.join(sorted({t.target for t in pointers}))}", IgnoredDataWarning,
                      stacklevel=3)
    targets = list(dict.fromkeys(t.target for t in tracks if t.path not in ("weights", "pointer")))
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
        size = GIZMO_BONE_FRACTION * _median(lengths[lengths > 0]) if np.any(lengths > 0) else GIZMO_SIZE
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
    blob = Blob()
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

    writer = AnimationData(document, quantize, compress, group_views)
    animations = []
    for clip in asset.clips:
        clip_tracks = [t for t in clip.tracks if t.path not in ("weights", "pointer")]
        if not clip_tracks:
            continue
        samplers = writer.samplers(clip_tracks)
        channels = [{"sampler": s, "target": {"node": index[t.target], "path": t.path}}
                    for s, t in enumerate(clip_tracks)]
        animations.append({"name": clip.name, "channels": channels, "samplers": samplers})
    fallback = Placeholder()
    writer.finish(blob, fallback)
    if stats is not None:
        stats["encoder_error"] = writer.encoder_error
    if animations:
        document["animations"] = animations
    document["buffers"][0]["byteLength"] = blob.size
    fallback.place(document)
    return document, blob.bytes()
