"""Writing glTF 2.0 and GLB: samplers from tracks, a new asset for CSV/BVH input, quantisation.

:func:`write` serialises through :mod:`.container`; an asset read from glTF is
rewritten by :mod:`.rewriter` (everything quatanim did not change is kept), any
other asset is built anew with gizmo nodes (:func:`build_new`). Both store their
samplers through :mod:`.samplers`. See :mod:`quatanim.io.gltf` for the decisions.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..._log import get_logger
from ...errors import IgnoredDataWarning, InputError
from ...track import Asset
from ..atomic import open_output
from .container import Blob, Placeholder, serialise
from .reader import GltfSource
# The samplers both this writer and the rewriter write; their names stay importable from here.
from .samplers import (MESHOPT_NORM_ERROR, MESHOPT_QUATERNION_BITS, MESHOPT_ROTATION_ERROR, QUANTIZE, UNIT_TOLERANCE,  # noqa: F401
                       AnimationData, dequantize, output_type, quantize_rotations, quantized)
from .spec import FLOAT, WXYZ_TO_XYZW

logger = get_logger(__name__)

#: ``compress`` values :func:`write` accepts.
COMPRESSIONS = ("meshopt",)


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
        from .rewriter import rewrite  # it builds on AnimationData too (.samplers)

        document, binary = rewrite(asset, source, quantize, path, compress, stats, group_views=group_views)
    else:
        document, binary = build_new(asset, quantize, compress, stats, group_views=group_views)
    stats["document"] = document
    return serialise(document, binary, fmt), stats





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


#: The name of the root node that converts a USD stage's units and up axis to glTF's metres and +Y up.
AXIS_ROOT_NAME = "usd_stage_to_gltf"


def _rest(source, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Rest rotations ``(w, x, y, z)`` and scales of a skeleton-like source (a USD stage's), identity by default."""
    rotations = getattr(source, "rotations", None) if not isinstance(source, dict) else None
    scales = getattr(source, "scales", None) if not isinstance(source, dict) else None
    rotations = np.tile([1.0, 0.0, 0.0, 0.0], (count, 1)) if rotations is None else np.asarray(rotations, np.float64)
    scales = np.ones((count, 3)) if scales is None else np.asarray(scales, np.float64)
    return rotations.reshape(count, 4), scales.reshape(count, 3)


def _median(values: np.ndarray) -> float:
    """``np.median`` of a 1-D array of finite numbers, written out: ``np.median`` imports
    ``numpy.ma`` on first use (about 30 ms of start-up for one number)."""
    ordered = np.sort(values)
    middle = ordered.size // 2
    return float(ordered[middle] if ordered.size % 2 else (ordered[middle - 1] + ordered[middle]) / 2.0)


def build_new(asset: Asset, quantize: str | None, compress: str | None = None,
              stats: dict | None = None, group_views: bool = False) -> tuple[dict, bytes]:
    from ..._version import __version__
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
        rest_rotations, rest_scales = _rest(asset.source, len(names))
        for name, offset, rotation, scale in zip(names, offsets, rest_rotations, rest_scales):
            node = {"name": name, "mesh": 0}
            if np.any(offset):
                node["translation"] = [float(x) for x in offset]
            if np.any(rotation != (1.0, 0.0, 0.0, 0.0)):
                node["rotation"] = [float(x) for x in rotation[WXYZ_TO_XYZW]]
            if np.any(scale != 1.0):
                node["scale"] = [float(x) for x in scale]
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
    axis_root = getattr(asset.source, "axis_root", None)
    if axis_root is not None:  # a USD stage in other units or Z up: one root shows it in metres, +Y up
        scale, rotation = axis_root
        node = {"name": AXIS_ROOT_NAME, "children": roots, "scale": [float(scale)] * 3}
        if np.any(np.asarray(rotation) != (1.0, 0.0, 0.0, 0.0)):
            node["rotation"] = [float(x) for x in np.asarray(rotation)[WXYZ_TO_XYZW]]
        roots = [len(nodes)]
        nodes.append(node)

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
