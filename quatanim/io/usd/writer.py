"""Writing a USD stage: ``SkelRoot`` + ``Skeleton`` + ``SkelAnimation``, or ``Xform`` prims without a hierarchy.

With a node hierarchy (:func:`quatanim.skeleton.skeleton_of`: glTF nodes, a BVH skeleton, a USD
stage's prims and joints) the stage is::

    /Root                 SkelRoot (the default prim)
    /Root/Skeleton        Skeleton: joints (paths from the hierarchy, parents first), jointNames (the
                          node names as they were), restTransforms (each node's rest TRS, local),
                          bindTransforms (the rest pose in skeleton space)
    /Root/Skeleton/Animation
                          SkelAnimation bound by skel:animationSource: the joints with a track,
                          translations / rotations / scales time-sampled at the keys

Without one (a CSV of orientation tracks) each target is an ``Xform`` under ``/Root`` with
``translate``, ``orient`` and ``scale`` ops, each time-sampled at its own track's keys.

usd-core interpolates time samples linearly (rotations by shortest-path slerp), as quatanim plays
LINEAR tracks: every attribute of the SkelAnimation is sampled at the union of its tracks' keys,
where splitting a LINEAR segment changes nothing. STEP and CUBICSPLINE tracks are written at their
keys with a warning (USD would interpolate them linearly between).

Stage metadata: ``timeCodesPerSecond`` and ``framesPerSecond`` are the clip's frame rate (``--fps``
of ``resample``; else the input's), ``startTimeCode``/``endTimeCode`` its first and last key,
``upAxis`` Y (a USD input's own axis), ``metersPerUnit`` from the input: 1 for glTF and CSV, the
stage's for USD, ``units`` (``--units``) for BVH, where it is required.
"""

from __future__ import annotations

import os
import tempfile
import warnings

import numpy as np

from ..._log import get_logger
from ...errors import IgnoredDataWarning, InputError
from ...track import Asset, Clip
from .stage import UNITS, pxr_modules

logger = get_logger(__name__)

#: A time code this close to a whole number is written as the whole number (frame k of k / fps).
WHOLE_CODE = 1e-9
#: Frame rate of a stage whose clip and input say none.
DEFAULT_FPS = 24.0
#: Paths of the tracks a stage holds.
PATHS = ("translation", "rotation", "scale")


def write(asset: Asset, path: str, fmt: str | None = None, *, units: str | None = None, overwrite: bool = False,
          inputs=(), matrices: bool = False, compress=None, quantize=None, **ignored) -> None:
    """Write ``asset``'s clip as a USD stage at ``path`` (``.usda``, ``.usdc``, ``.usd``, ``.usdz``), atomically.

    Parameters
    ----------
    asset : Asset
    path : str
        The output (``-``: standard output, with ``fmt``).
    fmt : {"usda", "usdc", "usdz"}, optional
        Default: by the suffix (``.usd`` is ``usdc``).
    units : {"m", "cm", "mm", "in", "ft"}, optional
        The input's length unit (``metersPerUnit``); required for BVH input.
    overwrite, inputs
        As for every writer (:func:`quatanim.io.atomic.open_output`).

    Raises
    ------
    DependencyError
        usd-core is not installed.
    OptionError
        A BVH input without ``units``.
    InputError
        ``matrices``, ``compress`` or ``quantize`` (USD stores none of them); no track to write.
    OutputError
        The file cannot be written (nothing is left at ``path``).
    """
    from ...errors import OptionError
    from ..atomic import write_bytes

    pxr_modules(path, "writing USD")
    if matrices or compress or quantize:
        given = "--matrices" if matrices else "--compress" if compress else "--quantize"
        raise InputError(f"{given} is not for USD output (a stage holds translate, rotate and scale samples); "
                         "expected a USD output without it", path)
    fmt = fmt or {".usda": "usda", ".usdz": "usdz"}.get(os.path.splitext(path)[1].lower(), "usdc")
    if units is None and asset.format == "bvh":
        raise OptionError("a BVH file's length units are unknown; expected --units m, cm, mm, in or ft for a USD "
                          "output (its metersPerUnit)", asset.path)
    clip = _chosen_clip(asset, path)
    from pxr import UsdUtils

    delegate = UsdUtils.CoalescingDiagnosticDelegate()  # usd-core's warnings go to the log, not to stderr
    try:
        data = _stage_bytes(asset, clip, path, fmt, units)
    finally:
        for diagnostic in delegate.TakeUncoalescedDiagnostics():
            logger.info("%s: usd-core: %s", path, diagnostic.commentary)
    protected = tuple(inputs) + ((asset.path,) if asset.path and asset.path != "-" else ())
    write_bytes(path, data, inputs=protected, overwrite=overwrite)


def _stage_bytes(asset: Asset, clip: Clip, path: str, fmt: str, units: str | None) -> bytes:
    """The file's bytes: the stage of ``clip`` built in memory and serialised as ``fmt``."""
    Usd, UsdGeom = pxr_modules(path, "writing USD")[:2]
    stage = Usd.Stage.CreateInMemory()
    fps = _fps(asset, clip)
    codes = _Stage(stage, fps, path).build(asset, clip)
    stage.SetTimeCodesPerSecond(fps)
    stage.SetFramesPerSecond(fps)
    stage.SetStartTimeCode(float(codes[0]))
    stage.SetEndTimeCode(float(codes[-1]))
    source = asset.source
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if getattr(getattr(source, "info", None), "up_axis", "Y") == "Z"
                           else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, _meters(asset, units))
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Root"))
    from ..._version import __version__

    stage.GetRootLayer().customLayerData = {"creator": f"quatanim {__version__}"}
    return _serialised(stage, fmt)


def _chosen_clip(asset: Asset, path: str) -> Clip:
    clips = [clip for clip in asset.clips if any(t.path in PATHS for t in clip.tracks)]
    if not clips:
        raise InputError("no rotation, translation or scale track to write; expected an animation", asset.path)
    changed = [clip for clip in clips if clip.meta.get("resampled") or clip.meta.get("reduced")]
    clip = (changed or clips)[0]
    skipped = [c.name for c in clips if c is not clip]
    if skipped:
        warnings.warn(f"{path}: a USD skeleton binds one animation: wrote {clip.name!r}, skipped "
                      f"{', '.join(map(repr, skipped))} (choose one with --animation)", IgnoredDataWarning,
                      stacklevel=3)
    return clip


def _fps(asset: Asset, clip: Clip) -> float:
    for value in (clip.meta.get("fps"), getattr(getattr(asset.source, "info", None), "time_codes_per_second", None),
                  clip.meta.get("frame_rate")):
        if isinstance(value, (int, float)) and np.isfinite(value) and value > 0:
            return float(value)
    return DEFAULT_FPS


def _meters(asset: Asset, units: str | None) -> float:
    if units is not None:
        if units not in UNITS:
            raise InputError(f"unknown units {units!r}; expected one of {', '.join(UNITS)}")
        return UNITS[units]
    return float(getattr(asset.source, "meters_per_unit", 1.0))


def _serialised(stage, fmt: str) -> bytes:
    """The stage's root layer as the bytes of a ``fmt`` file (usdz: a package with a binary root layer)."""
    from pxr import UsdUtils

    with tempfile.TemporaryDirectory(prefix="quatanim-usd-") as directory:
        layer = os.path.join(directory, "stage.usda" if fmt == "usda" else "stage.usdc")
        if not stage.GetRootLayer().Export(layer):
            raise InputError("usd-core could not serialise the stage")
        if fmt == "usdz":
            package = os.path.join(directory, "stage.usdz")
            if not UsdUtils.CreateNewARKitUsdzPackage(layer, package):
                raise InputError("usd-core could not build the .usdz package")
            layer = package
        with open(layer, "rb") as stream:
            return stream.read()


def _identifiers(names, Tf) -> list[str]:
    """Valid, unique USD prim names for ``names`` (``Tf.MakeValidIdentifier``, ``_2``… on clashes)."""
    seen, result = set(), []
    for name in names:
        base = Tf.MakeValidIdentifier(str(name)) or "node"
        candidate, k = base, 2
        while candidate in seen:
            candidate, k = f"{base}_{k}", k + 1
        seen.add(candidate)
        result.append(candidate)
    return result


class _Stage:
    """Builds the prims of one clip on an in-memory stage."""

    def __init__(self, stage, fps: float, path: str):
        self.stage, self.fps, self.path = stage, fps, path
        self.Usd, self.UsdGeom, self.UsdSkel, self.Sdf, self.Gf, self.Vt, self.Tf = pxr_modules(path, "writing USD")

    def codes(self, times) -> np.ndarray:
        codes = np.asarray(times, dtype=np.float64) * self.fps
        whole = np.round(codes)
        return np.where(np.abs(codes - whole) <= WHOLE_CODE * np.maximum(1.0, np.abs(codes)), whole, codes)

    def build(self, asset: Asset, clip: Clip) -> np.ndarray:
        from ..hierarchy import skeleton_of

        skeleton = skeleton_of(asset)
        tracks = [t for t in clip.tracks if t.path in PATHS]
        loose = [t for t in tracks if t.interpolation != "LINEAR"]
        if loose:
            kinds = sorted({t.interpolation for t in loose})
            warnings.warn(f"{self.path}: {len(loose)} {'/'.join(kinds)} track(s) written as time samples at their "
                          "keys, which USD interpolates linearly (resample to frames first for the same motion)",
                          IgnoredDataWarning, stacklevel=4)
        if skeleton is None:
            return self.xforms(tracks)
        known = set(skeleton.names)
        extra = sorted({t.target for t in tracks if t.target not in known})
        if extra:
            warnings.warn(f"{self.path}: tracks of {', '.join(map(repr, extra))} have no node in the hierarchy and "
                          "are skipped", IgnoredDataWarning, stacklevel=4)
        return self.skeleton(skeleton, [t for t in tracks if t.target in known])

    # -- no hierarchy: one Xform per target

    def xforms(self, tracks) -> np.ndarray:
        UsdGeom = self.UsdGeom
        UsdGeom.Xform.Define(self.stage, "/Root")
        targets = list(dict.fromkeys(t.target for t in tracks))
        every = []
        for target, name in zip(targets, _identifiers(targets, self.Tf)):
            xform = UsdGeom.Xform.Define(self.stage, f"/Root/{name}")
            if name != target:
                xform.GetPrim().SetDisplayName(str(target))
            by_path = {t.path: t for t in tracks if t.target == target}
            for path in PATHS:  # xformOpOrder translate, orient, scale: T · R · S
                track = by_path.get(path)
                if track is None:
                    continue
                precision = UsdGeom.XformOp.PrecisionDouble
                op = {"translation": xform.AddTranslateOp, "rotation": xform.AddOrientOp,
                      "scale": xform.AddScaleOp}[path](precision)
                codes = self.codes(track.times)
                every.append(codes)
                values = _unit(track.values) if path == "rotation" else track.values
                for code, value in zip(codes, values):
                    op.Set(self.Gf.Quatd(*map(float, value)) if path == "rotation" else self.Gf.Vec3d(*map(float, value)),
                           self.Usd.TimeCode(float(code)))
        return np.unique(np.concatenate(every))

    # -- a hierarchy: SkelRoot, Skeleton, SkelAnimation

    def skeleton(self, skeleton, tracks) -> np.ndarray:
        from ...curves.play import play_tracks

        UsdSkel, Vt, Gf = self.UsdSkel, self.Vt, self.Gf
        order = _depth_first(skeleton.parents)
        names = [skeleton.names[i] for i in order]
        parents = [skeleton.parents[i] for i in order]
        position = {node: k for k, node in enumerate(order)}
        identifiers = _identifiers_per_parent(names, [position[p] if p >= 0 else -1 for p in parents], self.Tf)
        tokens: list[str] = []
        for k, node in enumerate(order):
            parent = skeleton.parents[node]
            tokens.append(identifiers[k] if parent < 0 else f"{tokens[position[parent]]}/{identifiers[k]}")
        local = _matrices(Vt, _local_rest(skeleton)[order])
        UsdSkel.Root.Define(self.stage, "/Root")
        skel = UsdSkel.Skeleton.Define(self.stage, "/Root/Skeleton")
        skel.CreateJointsAttr(tokens)
        skel.CreateJointNamesAttr([str(n) for n in names])
        skel.CreateRestTransformsAttr(local)
        # the bind pose is the rest pose in world space, composed down the joint paths by usd-core
        skel.CreateBindTransformsAttr(UsdSkel.ConcatJointTransforms(UsdSkel.Topology(tokens), local))
        binding = UsdSkel.BindingAPI.Apply(skel.GetPrim())

        animated = [node for node in order if any(t.target == skeleton.names[node] for t in tracks)]
        animation = UsdSkel.Animation.Define(self.stage, "/Root/Skeleton/Animation")
        binding.CreateAnimationSourceRel().SetTargets([animation.GetPath()])
        animation.CreateJointsAttr([tokens[position[node]] for node in animated])
        rests = {"translation": skeleton.offsets, "rotation": skeleton.rotations, "scale": skeleton.scales}
        attributes = {"translation": (animation.CreateTranslationsAttr(), Vt.Vec3fArray, np.float32),
                      "rotation": (animation.CreateRotationsAttr(), Vt.QuatfArray, np.float32),
                      "scale": (animation.CreateScalesAttr(), Vt.Vec3hArray, np.float16)}
        every = []
        for path, (attribute, kind, dtype) in attributes.items():
            own = [t for t in tracks if t.path == path]
            if not own:  # held: the rest values, as the attribute's default (usd-core needs all three)
                attribute.Set(kind.FromNumpy(np.ascontiguousarray(_stored(path, rests[path][animated]), dtype=dtype)))
                continue
            times = np.unique(np.concatenate([t.times for t in own]))
            values = np.broadcast_to(rests[path][animated], (times.size, len(animated), rests[path].shape[1])).copy()
            index = {skeleton.names[node]: k for k, node in enumerate(animated)}
            for track, played in zip(own, play_tracks(own, times) if own else []):
                values[:, index[track.target]] = played
            values = _stored(path, values)
            codes = self.codes(times)
            every.append(codes)
            for code, value in zip(codes, values):
                attribute.Set(kind.FromNumpy(np.ascontiguousarray(value, dtype=dtype)), self.Usd.TimeCode(float(code)))
        return np.unique(np.concatenate(every))


def _stored(path: str, values: np.ndarray) -> np.ndarray:
    """Values as a Vt array takes them: unit rotations with the imaginary part first (``GfQuatf``)."""
    return _unit(values)[..., [1, 2, 3, 0]] if path == "rotation" else values


def _unit(quats: np.ndarray) -> np.ndarray:
    return quats / np.linalg.norm(quats, axis=-1, keepdims=True)


def _depth_first(parents) -> list[int]:
    """Node indices parents first, each subtree together (UsdSkel lists a joint after its parent)."""
    children: dict[int, list[int]] = {}
    for node, parent in enumerate(parents):
        children.setdefault(parent, []).append(node)
    order, stack = [], list(reversed(children.get(-1, [])))
    while stack:
        node = stack.pop()
        order.append(node)
        stack.extend(reversed(children.get(node, [])))
    return order


def _identifiers_per_parent(names, parents, Tf) -> list[str]:
    """Valid prim names, unique among the children of one parent (a joint path must be unique)."""
    result = [""] * len(names)
    groups: dict[int, list[int]] = {}
    for k, parent in enumerate(parents):
        groups.setdefault(parent, []).append(k)
    for members in groups.values():
        for k, identifier in zip(members, _identifiers([names[k] for k in members], Tf)):
            result[k] = identifier
    return result


def _local_rest(skeleton) -> np.ndarray:
    """Each node's rest transform ``T · R · S`` (or its glTF ``matrix``), column vectors ``(J, 4, 4)``."""
    from ...convert import to_transform

    local = to_transform(skeleton.offsets, skeleton.rotations, skeleton.scales)
    for node, matrix in skeleton.matrices.items():
        local[node] = matrix
    return local


def _matrices(Vt, columns: np.ndarray):
    """Column-vector transforms as a ``VtMatrix4dArray`` (USD: row vectors, translation in the last row)."""
    return Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(np.swapaxes(columns, -1, -2)))
