"""Reading a USD stage's animation through usd-core: UsdSkel skeletons and xformOp-animated prims.

Everything is evaluated by usd-core (composition, time samples, their interpolation,
``xformOpOrder``, ``!resetXformStack!``, skeleton binding and joint mapping); this module only
chooses *where* to sample and turns the local matrices it gets into tracks:

- nodes are the transformable prims that matter to the animation: every ``Skeleton``, every prim
  whose transform is time-varying, their transformable ancestors and the non-geometry
  transformable prims below them (a static ``Xform`` under an animated one still moves), and each
  skeleton's joints (children of the ``Skeleton`` prim's node, in joint order);
- a node's local transform at a time code is ``UsdGeom.Xformable.GetLocalTransformation`` (a prim)
  or ``UsdSkel.SkeletonQuery.ComputeJointLocalTransforms`` (joints: the bound animation remapped to
  the skeleton's joint order, ``restTransforms`` for joints it leaves undriven), split into
  ``T · R · S`` (:func:`~quatanim.io.usd.stage.decompose`);
- the key times are the attribute's time samples (bounded by ``startTimeCode``/``endTimeCode``
  when authored, with keys added at those bounds). quatanim plays keys LINEAR (slerp for
  rotations), which is what usd-core does between samples of a ``SkelAnimation`` or a single
  ``translate``/``orient``/one-axis rotation op. It is not what composing several interpolated ops
  gives (``rotateXYZ`` with two angles moving, a pivot, a ``transform`` matrix): so every interval
  is probed at :data:`PROBES` through usd-core, and one whose played value differs by more than
  :data:`PROBE_TOLERANCE` gets a key at every whole time code inside it (the frames a DCC shows).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from ..._log import get_logger
from ...errors import InputError
from ...track import Asset, Clip, Track
from .stage import StageInfo, column_matrices, decompose, open_stage, pxr_modules, stage_info

logger = get_logger(__name__)

#: Fractions of each key interval where usd-core's value is compared with quatanim's playback.
PROBES = (0.25, 0.5, 0.75)
#: Largest difference of a local matrix entry (relative to max(1, |entry|)) between usd-core and
#: quatanim's playback inside an interval before it gets keys at every time code.
PROBE_TOLERANCE = 1e-6
#: Key intervals whose rotation turns more than this (radians) get keys at every time code too: near a
#: half turn the way round is not the keys' to say (usd-core interpolates angles, a slerp takes the short way).
LONG_STEP = np.radians(120.0)
#: A translation or scale whose keys all lie within this (relative) of the first is held, not a track.
CONSTANT_TOLERANCE = 1e-6


@dataclass
class UsdSource:
    """What :func:`read` keeps of a stage: the node hierarchy at rest and the stage metadata.

    ``names``, ``parents``, ``offsets`` (rest translations), ``rotations`` and ``scales`` are what
    :func:`quatanim.skeleton.skeleton_of` composes; ``prims`` is each node's prim path (a joint's is
    the skeleton's path and the joint token), ``joints`` maps a joint node to ``(skeleton, token)``.
    """

    path: str
    info: StageInfo
    names: list[str]
    parents: list[int]
    offsets: np.ndarray
    rotations: np.ndarray
    scales: np.ndarray
    prims: list[str]
    joints: dict[int, tuple[str, str]] = field(default_factory=dict)
    skeletons: list[str] = field(default_factory=list)

    @property
    def meters_per_unit(self) -> float:
        return self.info.meters_per_unit

    @property
    def axis_root(self):
        """``(scale, rotation)`` of the root a glTF output needs to be in metres with +Y up, or None."""
        return self.info.to_metres_y_up


@dataclass
class _Node:
    name: str
    prim: str
    parent: int
    evaluate: object = None          # code -> (4, 4) column matrix; None for joints (their skeleton evaluates)
    codes: np.ndarray | None = None  # time codes of its samples (animated prims)
    joint: tuple[str, str] | None = None


def read(path: str, **options) -> Asset:
    """Read the animation of a USD stage (``.usd``, ``.usda``, ``.usdc``, ``.usdz``); see the module docstring.

    Returns
    -------
    Asset
        ``format="usd"``, one clip named after the file's stem (tracks LINEAR, times
        ``code / timeCodesPerSecond``), ``source`` a :class:`UsdSource`, the clip's ``meta["info"]``
        the stage metadata (``inspect`` shows it).

    Raises
    ------
    DependencyError
        usd-core is not installed.
    FormatError
        usd-core cannot open the file (not USD, truncated, a syntax error).
    InputError
        No animation; a ``SkelAnimation`` that no skeleton binds; a transform with shear or a zero
        scale; a skeleton usd-core cannot evaluate. The message names the file and the prim.
    """
    Usd, UsdGeom, UsdSkel, _, _, _, _ = pxr_modules(path)
    from pxr import UsdUtils

    delegate = UsdUtils.CoalescingDiagnosticDelegate()  # usd-core's warnings go to the log, not to stderr
    try:
        stage = open_stage(path)
        info = stage_info(stage, path)
        return _Reader(stage, info, path).asset()
    finally:
        for diagnostic in delegate.TakeUncoalescedDiagnostics():
            logger.info("%s: usd-core: %s", path, diagnostic.commentary)


class _Reader:
    def __init__(self, stage, info: StageInfo, path: str):
        self.Usd, self.UsdGeom, self.UsdSkel = pxr_modules(path)[:3]
        self.stage, self.info, self.path = stage, info, path

    def where(self, prim) -> str:
        return f"{self.path}: {prim}"

    def _rest_code(self, codes) -> float:
        """Where a node's held value is read: ``startTimeCode`` when authored, else its first sample (or 0)."""
        if self.info.start is not None:
            return self.info.start
        return float(codes[0]) if codes is not None and len(codes) else 0.0

    # -- which prims are nodes

    def _prims(self):
        UsdGeom, UsdSkel = self.UsdGeom, self.UsdSkel
        prims = [prim for prim in self.stage.Traverse() if prim.IsA(UsdGeom.Xformable)]
        moving = {prim.GetPath() for prim in prims if UsdGeom.Xformable(prim).TransformMightBeTimeVarying()}
        keep = set(moving) | {prim.GetPath() for prim in prims if prim.IsA(UsdSkel.Skeleton)}
        for prim in prims:  # what moves with them: transformable prims below that are not geometry
            if not prim.IsA(UsdGeom.Gprim) and any(prim.GetPath().HasPrefix(p) for p in moving):
                keep.add(prim.GetPath())
        for path in list(keep):  # and everything above that transforms them
            parent = path.GetParentPath()
            while not parent.IsAbsoluteRootPath() and parent != parent.GetParentPath():
                prim = self.stage.GetPrimAtPath(parent)
                if prim and prim.IsA(UsdGeom.Xformable):
                    keep.add(parent)
                parent = parent.GetParentPath()
        return [prim for prim in prims if prim.GetPath() in keep], moving

    def asset(self) -> Asset:
        Usd, UsdGeom, UsdSkel = self.Usd, self.UsdGeom, self.UsdSkel
        prims, moving = self._prims()
        cache = UsdSkel.Cache()
        for prim in self.stage.Traverse():
            if prim.IsA(UsdSkel.Root):
                cache.Populate(UsdSkel.Root(prim), Usd.PrimDefaultPredicate)
        nodes: list[_Node] = []
        index_of: dict = {}
        skeletons = []  # (node index of the skeleton prim, query, joint node indices)
        bound = set()
        for prim in prims:
            xformable = UsdGeom.Xformable(prim)
            parent = -1
            if not xformable.GetResetXformStack():
                above = prim.GetPath().GetParentPath()
                while above not in index_of and not above.IsAbsoluteRootPath() and above != above.GetParentPath():
                    above = above.GetParentPath()
                parent = index_of.get(above, -1)
            index_of[prim.GetPath()] = len(nodes)
            codes = np.array(xformable.GetTimeSamples(), dtype=np.float64) if prim.GetPath() in moving else None
            nodes.append(_Node(prim.GetName(), str(prim.GetPath()), parent,
                               evaluate=self._local(xformable), codes=codes))
            if prim.IsA(UsdSkel.Skeleton):
                query = cache.GetSkelQuery(UsdSkel.Skeleton(prim))
                joints = self._joints(prim, query, nodes, index_of[prim.GetPath()])
                skeletons.append((index_of[prim.GetPath()], query, joints))
                animation = query.GetAnimQuery()
                if animation:
                    bound.add(str(animation.GetPrim().GetPath()))
        for prim in self.stage.Traverse():
            if prim.IsA(UsdSkel.Animation) and str(prim.GetPath()) not in bound:
                raise InputError(f"SkelAnimation {prim.GetPath()} is bound to no Skeleton; expected a Skeleton (or "
                                 "an ancestor of one) whose skel:animationSource targets it", self.path)
        names = _unique_names(nodes)
        count = len(nodes)
        offsets, rotations, scales = np.zeros((count, 3)), np.tile([1.0, 0.0, 0.0, 0.0], (count, 1)), np.ones((count, 3))
        tracks: list[Track] = []
        for i, node in enumerate(nodes):
            if node.joint is None:
                self._prim_tracks(i, node, names, (offsets, rotations, scales), tracks)
        for skeleton_node, query, joints in skeletons:
            self._joint_tracks(nodes[skeleton_node].prim, query, joints, names, (offsets, rotations, scales), tracks)
        if not tracks:
            raise InputError("no animation: no SkelAnimation bound to a Skeleton and no time-sampled xformOp; "
                             "expected an animated stage", self.path)
        source = UsdSource(self.path, self.info, names, [n.parent for n in nodes], offsets, rotations, scales,
                           [n.prim for n in nodes], {i: n.joint for i, n in enumerate(nodes) if n.joint},
                           [nodes[k].prim for k, _, _ in skeletons])
        stem = os.path.splitext(os.path.basename(self.path))[0]
        meta = {"frame_rate": self.info.time_codes_per_second, "info": _info(self.info, len(skeletons))}
        return Asset([Clip(stem, tracks, meta)], self.path, "usd", source)

    def _local(self, xformable):
        def evaluate(code):
            return column_matrices(xformable.GetLocalTransformation(self.Usd.TimeCode(float(code))))[None]
        return evaluate

    def _joints(self, prim, query, nodes: list, skeleton_node: int) -> list[int]:
        topology = query.GetTopology()
        valid, reason = topology.Validate()
        if not valid:
            raise InputError(f"Skeleton {prim.GetPath()}: invalid joint hierarchy ({reason}); expected each joint's "
                             "parent listed before it", self.path)
        parents = list(topology.GetParentIndices())
        first = len(nodes)
        skeleton = self.UsdSkel.Skeleton(prim)
        tokens = [str(token) for token in query.GetJointOrder()]
        given = list(skeleton.GetJointNamesAttr().Get() or [])
        names = [str(n) for n in given] if len(given) == len(tokens) and len(set(given)) == len(given) else [
            token.rsplit("/", 1)[-1] for token in tokens]
        for token, name, parent in zip(tokens, names, parents):
            nodes.append(_Node(name, f"{prim.GetPath()}/{token}", skeleton_node if parent < 0 else first + parent,
                               joint=(str(prim.GetPath()), token)))
        return list(range(first, len(nodes)))

    # -- key times and tracks

    def _bounded(self, codes) -> np.ndarray:
        codes = np.unique(np.asarray(codes, dtype=np.float64))
        start, end = self.info.start, self.info.end
        if start is not None:
            codes = np.union1d(codes[codes >= start], [start])
        if end is not None:
            codes = np.union1d(codes[codes <= end], [end])
        if codes.size == 0:
            codes = np.array([self._rest_code(None)])
        return codes

    def _sampled(self, evaluate, codes, where: str):
        """Codes and ``(t, q, s)`` at them, with whole time codes added where LINEAR playback strays."""
        from ...quat import angle, unflip

        codes = self._bounded(codes)
        matrices = np.stack([evaluate(code) for code in codes])  # (n, J, 4, 4)
        for _ in range(2):
            translation, rotation, scale = decompose(matrices, where, codes)
            rotation = unflip(rotation, axis=0)
            if codes.size < 2:
                break
            probes = (codes[:-1, None] + np.diff(codes)[:, None] * np.array(PROBES)).ravel()
            expected = np.stack([evaluate(code) for code in probes])
            played = _played(codes, translation, rotation, scale, probes)
            scale_of = np.maximum(1.0, np.abs(expected))
            bad = (np.abs(played - expected) / scale_of).reshape(codes.size - 1, len(PROBES), -1).max(axis=(1, 2))
            steps = angle(rotation[:-1], rotation[1:]).max(axis=-1)
            bad = np.flatnonzero((bad > PROBE_TOLERANCE) | (steps > LONG_STEP))
            extra = [np.arange(np.floor(codes[k]) + 1, np.ceil(codes[k + 1])) for k in bad]
            extra = np.setdiff1d(np.concatenate(extra) if extra else np.zeros(0), codes)
            if not extra.size:
                if bad.size:
                    logger.info("%s: %d interval(s) shorter than a time code do not play as usd-core composes them",
                                where, bad.size)
                break
            logger.info("%s: keys at every time code in %d interval(s) (usd-core composes ops that LINEAR keys "
                        "cannot follow between samples)", where, bad.size)
            codes = np.union1d(codes, extra)
            matrices = np.stack([evaluate(code) for code in codes])
        return codes, translation, rotation, scale

    def _emit(self, name: str, prim: str, codes, values, rest, index: int, always_rotate: bool, tracks: list):
        times = self.info.seconds(codes)
        for path, array, store in zip(("translation", "rotation", "scale"), values, rest):
            if path == "rotation":
                constant = np.abs(array - array[0]).max() <= CONSTANT_TOLERANCE and not always_rotate
            else:
                constant = np.abs(array - array[0]).max() <= CONSTANT_TOLERANCE * max(1.0, np.abs(array).max())
            store[index] = array[0]
            if not constant and times.size:
                tracks.append(Track(name, path, times, array, "LINEAR", where=f"{self.path}: {prim}",
                                    meta={"prim": prim, "codes": codes}))

    def _prim_tracks(self, i: int, node: _Node, names, rest, tracks: list) -> None:
        where = self.where(node.prim)
        if node.codes is None or node.codes.size < 2:
            for store, value in zip(rest, decompose(node.evaluate(self._rest_code(node.codes)), where)):
                store[i] = value[0]
            return
        codes, translation, rotation, scale = self._sampled(node.evaluate, node.codes, where)
        self._emit(names[i], node.prim, codes, (translation[:, 0], rotation[:, 0], scale[:, 0]), rest, i, False,
                   tracks)

    def _joint_tracks(self, skeleton_prim: str, query, joints: list[int], names, rest, tracks: list) -> None:
        Usd = self.Usd
        where = self.where(skeleton_prim)

        def evaluate(code, at_rest=False):
            local = query.ComputeJointLocalTransforms(Usd.TimeCode(float(code)), at_rest)
            if local is None or len(local) != len(joints):
                raise InputError(f"Skeleton {skeleton_prim}: usd-core cannot compute its joint transforms (restTransforms "
                                 "missing or of the wrong length, or an animation that does not match); expected a "
                                 "rest pose for every joint", self.path)
            return column_matrices(local)

        animation = query.GetAnimQuery()
        driven = set()
        codes = np.zeros(0)
        if animation:
            tokens = [str(token) for token in query.GetJointOrder()]
            driven = {tokens.index(str(t)) for t in animation.GetJointOrder() if str(t) in tokens}
            codes = np.array(animation.GetJointTransformTimeSamples(), dtype=np.float64)
        time = self._rest_code(codes)
        if query.HasRestPose():
            translation, rotation, scale = decompose(evaluate(time, True), where)
        else:
            translation, rotation, scale = decompose(evaluate(time), where)
        for k, node in enumerate(joints):
            for store, value in zip(rest, (translation, rotation, scale)):
                store[node] = value[k]
        if not driven:
            return
        codes, translation, rotation, scale = self._sampled(evaluate, codes, where)
        for k, node in enumerate(joints):
            if k in driven:
                self._emit(names[node], f"{skeleton_prim}/{query.GetJointOrder()[k]}", codes,
                           (translation[:, k], rotation[:, k], scale[:, k]), rest, node, True, tracks)


def _played(codes, translation, rotation, scale, probes) -> np.ndarray:
    """Local matrices ``(m, J, 4, 4)`` that quatanim plays from LINEAR keys at ``codes``, at ``probes``."""
    import warnings

    from ...convert import to_transform
    from ...errors import QuatanimWarning
    from ...curves.play import play_tracks

    joints = translation.shape[1]
    tracks = [Track(str(j), path, codes, values[:, j], "LINEAR")
              for j in range(joints) for path, values in (("translation", translation), ("rotation", rotation),
                                                          ("scale", scale))]
    with warnings.catch_warnings():  # a probe, not the tracks read: long arcs there get whole time codes
        warnings.simplefilter("ignore", QuatanimWarning)
        played = play_tracks(tracks, probes)
    t = np.stack(played[0::3], axis=1)
    q = np.stack(played[1::3], axis=1)
    s = np.stack(played[2::3], axis=1)
    return to_transform(t, q, s)


def _unique_names(nodes: list) -> list[str]:
    """Each node's name (the last path component, a joint's ``jointNames`` entry); the full path where names clash."""
    from collections import Counter

    counts = Counter(node.name for node in nodes)
    return [node.name if counts[node.name] == 1 else node.prim for node in nodes]


def _info(info: StageInfo, skeletons: int) -> dict:
    root = info.to_metres_y_up
    result = {"time_codes_per_second": info.time_codes_per_second, "meters_per_unit": info.meters_per_unit,
              "up_axis": info.up_axis}
    if info.start is not None:
        result["start_time_code"] = info.start
    if info.end is not None:
        result["end_time_code"] = info.end
    result["skeletons"] = skeletons
    if root is not None:
        result["gltf_root"] = (f"scale {root[0]:g}" + (", Z up to Y up" if info.up_axis == "Z" else ""))
    return result
