"""The smallest standard glTF animation within a world-space error bound: ``quatanim compress``.

Viewers show world-space motion, so the bound is stated there, as ACL (the
animation compressor of Unreal Engine) states it: as the output is played (the
values a viewer decodes from its quantised storage, with its written
interpolation), every node's world transform, and every BVH End Site's, at every
time differs from the input's as played by at most ``error`` at a shell of radius
``shell`` around the joint (:func:`quatanim.skeleton.shell_error`: the largest
displacement of any point of that sphere, exact). The check runs on a dense grid:
every key time of the input and the output and :data:`DEFAULTS` ``["subdivisions"]``
points inside each interval between them.

How the file is made small (each choice measured, none assumed):

- every kept track of a clip is stored at the clip's frames (the input's key times),
  sharing one time accessor, so that meshopt's attribute codec sees regular rows;
- per track the storage is chosen among float32, meshopt's ``QUATERNION`` filter at
  16 down to 4 bits (rotations) and its ``EXPONENTIAL`` filter with coarser steps
  (translations), one held key, or no track at all (the node's rest value, or the
  held value written into the node when the file has one animation); without meshopt,
  float32, normalized SHORT/BYTE rotations and the same held forms
  (:mod:`.candidates`, sizes from the encoder itself);
- the budget is split over the hierarchy by :func:`.plan.allocate` (a joint moves
  everything below it, so deep joints get less than leaves), then inflated as far as the
  exact world error allows (:func:`compress_clip`); the compressed views group the
  tracks of one filter into one stream.

The result is written through :mod:`quatanim.io.gltf` (the rest of a glTF input is
kept; BVH, CSV and USD inputs become a new glTF with one gizmo node per joint), read back
with quatanim's reader, and measured again: the reported maximum and 99th percentile
are those of the file as written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..track import Asset, Clip, Track, select_clips

__all__ = ["DEFAULTS", "CompressReport", "compress_asset", "compress_clip"]

#: Defaults of :func:`compress_asset`, shown by ``quatanim compress --help``.
DEFAULTS = {"shell": 0.03, "subdivisions": 3, "meshopt": True}
#: The inflation search: growth factor, its largest value, and bisection steps.
INFLATE_GROWTH = 2.0
INFLATE_MAX = 1024.0
INFLATE_STEPS = 4
#: Passes of the exact, track-by-track coarsening after the budget split (:func:`_refine`).
REFINE_PASSES = 2
#: Keep every n-th frame of a rotation track, for these n, as candidates too, at QUATERNION bit depths
#: up to DECIMATION_BITS: a budget loose enough for fewer keys is one that coarse storage also fits. (Measured
#: on the 24 CMU clips at 0.01 cm: never chosen; on smooth synthetic curves it is.)
DECIMATION = (2,)
DECIMATION_BITS = 12
#: A track whose held value keeps every point it moves within this share of the bound is only held
#: (no encoding of its other storages is measured).
STATIC_SHARE = 1e-3
#: The exact error may use this fraction of the bound (room for float32 rounding between
#: quatanim's evaluation and a viewer's).
SAFETY = 0.999
#: Output key times are refined (midpoints added) where interpolating between them uses more than this
#: share of the bound, for at most this many rounds.
REFINE_SHARE = 0.25
REFINE_ROUNDS = 12
#: Paths whose storage is chosen; other tracks (weights, pointers) are kept as they are.
PATHS = ("rotation", "translation", "scale")


@dataclass
class ClipResult:
    """What :func:`compress_clip` chose for one clip."""

    name: str
    tracks: list[Track]
    rest_writes: dict[tuple[str, str], np.ndarray]
    choices: dict[tuple[str, str], object]
    times: np.ndarray
    grid: np.ndarray
    frames: int
    animated: int
    point_names: list[str]
    errors: np.ndarray = field(repr=False)  # (grid, points) exact world error of the plan
    inflation: float = 1.0


@dataclass
class CompressReport:
    """The record ``quatanim compress`` prints and writes (``--report``) for one file."""

    bytes_in: int
    bytes_out: int
    raw_bytes: int
    error_bound: float
    shell: float
    max_error: float
    p99_error: float
    nodes: list[dict]
    file_bytes: int = 0
    seconds: float = 0.0

    @property
    def ratio_raw(self) -> float:
        return self.raw_bytes / self.bytes_out if self.bytes_out else math.inf

    def to_dict(self) -> dict:
        return {"bytes_in": self.bytes_in, "bytes_out": self.bytes_out, "raw_bytes": self.raw_bytes,
                "ratio_raw": (round(self.ratio_raw, 4) if math.isfinite(self.ratio_raw) else None),
                "error_bound": self.error_bound, "shell": self.shell, "max_error": self.max_error,
                "p99_error": self.p99_error, "file_bytes": self.file_bytes, "nodes": self.nodes}

    @classmethod
    def from_dict(cls, record: dict) -> "CompressReport":
        """The report of :meth:`to_dict`'s fields (a batch record carries them)."""
        names = ("bytes_in", "bytes_out", "raw_bytes", "error_bound", "shell", "max_error", "p99_error", "nodes",
                 "file_bytes")
        return cls(**{name: record[name] for name in names if name in record})

    def summary(self) -> str:
        ratio = f"{self.ratio_raw:.1f}x" if math.isfinite(self.ratio_raw) else "all"
        return (f"animation {self.bytes_in:,} -> {self.bytes_out:,} bytes ({ratio} of raw); world error max "
                f"{self.max_error:.4g}, p99 {self.p99_error:.4g} (bound {self.error_bound:g} at shell {self.shell:g})")


def _check(error: float, shell: float) -> None:
    for name, value in (("error", error), ("shell", shell)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise InputError(f"expected `{name}` to be a finite length > 0, got {value!r}")


def _dense(times: np.ndarray, subdivisions: int) -> np.ndarray:
    """``times`` and ``subdivisions`` evenly spaced points inside each interval between them."""
    if times.size < 2:
        return times.copy()
    steps = np.arange(subdivisions + 1) / (subdivisions + 1)
    inside = times[:-1, None] + np.diff(times)[:, None] * steps[None, :]
    return np.append(inside.ravel(), times[-1])


def _chord(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    from ..quat import angle

    return 2.0 * np.sin(0.5 * angle(a, b))


def _local_error(path: str, reference: np.ndarray, played: np.ndarray) -> np.ndarray:
    if path == "rotation":
        return _chord(reference, played)
    if path == "translation":
        return np.linalg.norm(reference - played, axis=-1)
    return np.max(np.abs(reference - played), axis=-1)


def compress_clip(skeleton, reference: Clip, template: Clip, error: float, shell: float, *,
                  use_meshopt: bool = DEFAULTS["meshopt"], rest_write: bool = False,
                  subdivisions: int = DEFAULTS["subdivisions"]) -> ClipResult:
    """Choose every track's storage for one clip (see the module docstring).

    Parameters
    ----------
    skeleton : quatanim.skeleton.Skeleton
        The hierarchy both the input and the output are played on.
    reference : Clip
        The input as read (its tracks played with their own interpolation).
    template : Clip
        The same clip as the output file's reader sees it (glTF node and channel indices in
        its tracks' ``meta``); its tracks are matched to ``reference``'s by target and path.
    error, shell : float
        The bound and the shell radius, file units.
    use_meshopt : bool
        Choose among meshopt's filters (else float32, normalized integers, held values).
    rest_write : bool
        A held value may be written into its node (the file has no other animation).

    Returns
    -------
    ClipResult
    """
    from ..resample import play_tracks
    from ..skeleton import descendants, rigid_hierarchy, world_errors, world_transforms
    from .candidates import (FRAME_KINDS, Candidate, _encoded_size, candidates, held_candidates,
                             quaternion_candidates)
    from .plan import allocate

    index = {name: i for i, name in enumerate(skeleton.names)}
    chosen_tracks = [t for t in reference.tracks if t.path in PATHS and t.target in index
                     and index[t.target] not in skeleton.matrices]
    kept = [t for t in reference.tracks if t not in chosen_tracks]
    templates = {(t.target, t.path): t for t in template.tracks}
    if not chosen_tracks:
        raise InputError(f"animation {reference.name!r} has no rotation, translation or scale track of a node; "
                         "expected an animated hierarchy")
    frames = _frames(skeleton, reference, chosen_tracks, error, shell, subdivisions)
    grid = np.union1d(_dense(frames, subdivisions), np.concatenate([t.times for t in chosen_tracks]))
    at_frames = play_tracks(chosen_tracks, frames)
    at_grid = play_tracks(chosen_tracks, grid)
    world = world_transforms(skeleton, reference, grid)
    rigid = rigid_hierarchy(skeleton, reference) or None
    below = descendants(skeleton)
    point_count = len(world.names)
    parents = np.asarray(skeleton.parents)

    # every candidate of every track, played at the grid
    lists = []
    coarse = 2.0 * error
    reach = np.array([np.linalg.norm(world.origin[:, below[n]] - world.origin[:, n][:, None], axis=-1).max()
                      for n in range(len(skeleton.names))]) + shell  # farthest point each node moves
    for k, (track, values) in enumerate(zip(chosen_tracks, at_frames)):
        node = index[track.target]
        rest = {"rotation": skeleton.rotations[node], "translation": skeleton.offsets[node],
                "scale": skeleton.scales[node]}[track.path]
        held = held_candidates(track, values, rest, rest_write)
        lever = reach[node] if track.path != "translation" else 1.0
        if float(_local_error(track.path, at_grid[k], np.broadcast_to(held[0].constant, at_grid[k].shape)).max()
                 * lever) <= STATIC_SHARE * error:
            lists.append(held)  # a track that does not move as far as the bound can see: held, never encoded
            continue
        options = candidates(track, values, rest, use_meshopt, coarse, rest_write)
        if (use_meshopt and track.path == "rotation" and track.interpolation != "STEP"
                and frames.size >= 4 * max(DECIMATION, default=1)):
            for step in DECIMATION:  # every n-th frame (and the last): fewer keys where the budget allows
                pick = np.unique(np.append(np.arange(0, frames.size, step), frames.size - 1))
                keys = _encoded_size(frames[pick].astype(np.float32)[:, None], use_meshopt)
                for option in quaternion_candidates(values[pick], range(DECIMATION_BITS, 3, -1)):
                    option.times, option.bytes = frames[pick], option.bytes + keys
                    options.append(option)
        lists.append(options)
    played_tracks, owners = [], []
    for k, (track, options) in enumerate(zip(chosen_tracks, lists)):
        interpolation = "STEP" if track.interpolation == "STEP" else "LINEAR"
        for s, option in enumerate(options):
            if option.kind in FRAME_KINDS:
                played_tracks.append(Track(track.target, track.path, frames if option.times is None else option.times,
                                           option.values, interpolation))
                owners.append((k, s))
        if track.times.size != frames.size or track.interpolation == "CUBICSPLINE":
            # the track as it is (its own keys, interpolation and tangents, float32)
            as_stored = _float32(track)
            options.insert(0, Candidate("input", 32, _stored_bytes(as_stored, frames, use_meshopt), as_stored.values))
            owners = [(j, t + 1 if j == k else t) for j, t in owners]
            played_tracks.append(as_stored)
            owners.append((k, 0))
    played = {}
    if played_tracks:
        import warnings

        from ..errors import LongArcWarning, RenormalizedWarning

        with warnings.catch_warnings():  # the candidates: what they would say of the input, it said already
            warnings.simplefilter("ignore", RenormalizedWarning)
            warnings.simplefilter("ignore", LongArcWarning)
            for (k, s), values in zip(owners, play_tracks(played_tracks, grid)):
                played[k, s] = values
    for k, options in enumerate(lists):
        for s, option in enumerate(options):
            if (k, s) not in played:
                played[k, s] = np.broadcast_to(option.constant, at_grid[k].shape)
            option.error = _local_error(chosen_tracks[k].path, at_grid[k], played[k, s])

    # contributions: the largest error each candidate adds at each point it moves
    widest = max(len(options) for options in lists)
    contributions = np.full((len(lists), widest, point_count), np.inf)
    sizes = np.full((len(lists), widest), np.inf)
    for k, (track, options) in enumerate(zip(chosen_tracks, lists)):
        node = index[track.target]
        points = below[node]
        if track.path == "translation":
            parent = parents[node]
            if parent >= 0:
                scale = np.sqrt(np.linalg.eigvalsh(np.einsum("tji,tjk->tik", world.linear[:, parent],
                                                             world.linear[:, parent]))[:, -1])
            else:
                scale = np.ones(grid.size)
            lever = np.broadcast_to(scale, (points.size, grid.size))
        else:
            lever = np.linalg.norm(world.origin[:, points] - world.origin[:, node][:, None], axis=-1).T + shell
        for s, option in enumerate(options):
            contributions[k, s] = 0.0
            contributions[k, s, points] = np.max(option.error[None, :] * lever, axis=1)
            sizes[k, s] = option.bytes

    def exact(choice) -> np.ndarray:
        overrides = {(chosen_tracks[k].target, chosen_tracks[k].path): played[k, int(s)] for k, s in enumerate(choice)}
        return world_errors(skeleton, reference, skeleton, None, grid, shell, overrides_b=overrides, world_a=world,
                            rigid=rigid)[1]

    def size(choice) -> float:
        return float(sum(sizes[k, int(s)] for k, s in enumerate(choice)))

    limit = SAFETY * error
    best = None  # (bytes, choice, errors, factor)
    factor, passed, failed = 1.0, None, None
    for _ in range(60):  # grow (or shrink) the inflation until the exact error decides, then bisect
        choice = allocate(contributions, sizes, limit * factor)
        errors = exact(choice)
        ok = float(errors.max(initial=0.0)) <= limit
        if ok:
            if best is None or size(choice) < best[0]:
                best = (size(choice), choice, errors, factor)
            passed = factor if passed is None else max(passed, factor)
        else:
            failed = factor if failed is None else min(failed, factor)
        if failed is None:
            if factor >= INFLATE_MAX:
                break
            factor *= INFLATE_GROWTH
        elif passed is None:
            if factor < 1e-6:
                break
            factor /= INFLATE_GROWTH
        else:
            break
    if best is not None and failed is not None and passed is not None:
        low, high = passed, failed
        for _ in range(INFLATE_STEPS):
            middle = math.sqrt(low * high)
            choice = allocate(contributions, sizes, limit * middle)
            errors = exact(choice)
            if float(errors.max(initial=0.0)) <= limit:
                low = middle
                if size(choice) < best[0]:
                    best = (size(choice), choice, errors, middle)
            else:
                high = middle
    if best is None:
        most_exact = np.zeros(len(lists), dtype=np.int64)
        worst = float(exact(most_exact).max(initial=0.0))
        raise InputError(f"animation {reference.name!r}: even float32 keys at the input's key times move a point "
                         f"by {worst:.4g} at shell {shell:g}, more than the bound {error:g}; expected a larger "
                         "--error (the input's own curves between keys cannot be kept closer at its frames)")
    _, choice, errors, factor = best
    choice, errors = _refine(skeleton, chosen_tracks, lists, played, sizes, choice, world, grid, shell, limit, index,
                             rigid)

    tracks, rest_writes, choices = [], {}, {}
    for k, s in enumerate(choice):
        track, option = chosen_tracks[k], lists[k][int(s)]
        choices[track.target, track.path] = option
        if option.kind == "rest":
            continue
        if option.kind == "rest-write":
            rest_writes[track.target, track.path] = option.constant
            continue
        base = templates.get((track.target, track.path), track)
        if option.kind == "input":
            tracks.append(base)
            continue
        times = frames[:1] if option.kind == "constant" else frames if option.times is None else option.times
        interpolation = "STEP" if track.interpolation == "STEP" and option.kind != "constant" else "LINEAR"
        meta = {key: value for key, value in base.meta.items() if key in ("node", "channel", "sampler", "pointer")}
        meta["stored"] = option.stored
        tracks.append(Track(track.target, track.path, times, option.values, interpolation, where=track.where,
                            meta=meta))
    tracks += [templates.get((t.target, t.path), t) for t in kept]
    animated = len({t.target for t in chosen_tracks})
    return ClipResult(reference.name, tracks, rest_writes, choices, frames, grid, int(frames.size), animated,
                      world.names, errors, factor)


def _refine(skeleton, tracks, lists, played, sizes, choice, world, grid, shell, limit, index, rigid=None):
    """Coarsen tracks one at a time while the exact world error stays within ``limit``.

    For each track, largest first, the cheapest of its cheaper candidates that keeps the bound is found
    by bisection over them ordered by bytes (each trial recomposes only the node's subtree:
    :class:`quatanim.skeleton.WorldCache`); :data:`REFINE_PASSES` passes.
    """
    from ..skeleton import WorldCache, local_pose

    choice = np.array(choice, dtype=np.int64)
    overrides = {(t.target, t.path): played[k, int(choice[k])] for k, t in enumerate(tracks)}
    cache = WorldCache(skeleton, local_pose(skeleton, None, grid, overrides), world, shell, rigid)
    for _ in range(REFINE_PASSES):
        changed = False
        for k in sorted(range(len(tracks)), key=lambda k: -sizes[k, choice[k]]):
            node, path = index[tracks[k].target], tracks[k].path
            cheaper = sorted((s for s in range(len(lists[k])) if sizes[k, s] <= sizes[k, choice[k]] - 1),
                             key=lambda s: (sizes[k, s], s))
            low, high = 0, len(cheaper)
            while low < high:
                middle = (low + high) // 2
                if cache.trial(node, path, played[k, cheaper[middle]]) <= limit:
                    high = middle
                else:
                    low = middle + 1
            if high < len(cheaper):
                cache.trial(node, path, played[k, cheaper[high]])
                cache.commit()
                choice[k] = cheaper[high]
                changed = True
        if not changed:
            break
    return choice, cache.errors


def _frames(skeleton, reference: Clip, tracks: list[Track], error: float, shell: float, subdivisions: int):
    """The clip's output key times: the input's key times (float32, as glTF stores them), with midpoints
    added where straight interpolation between them (CUBICSPLINE input, sparse keys on a curve) would take a
    point more than :data:`REFINE_SHARE` of the bound from the input's curve (at most :data:`REFINE_ROUNDS`)."""
    from ..resample import play_tracks
    from ..skeleton import world_errors

    frames = np.unique(np.concatenate([t.times for t in tracks]).astype(np.float32)).astype(np.float64)
    if all(t.interpolation != "CUBICSPLINE" for t in tracks) or frames.size < 2:
        return frames
    for _ in range(REFINE_ROUNDS):
        grid = _dense(frames, subdivisions)
        played = play_tracks([t.replace(times=frames, values=v, interpolation="STEP" if t.interpolation == "STEP"
                                        else "LINEAR", in_tangents=None, out_tangents=None)
                              for t, v in zip(tracks, play_tracks(tracks, frames))], grid)
        overrides = {(t.target, t.path): v for t, v in zip(tracks, played)}
        worst = world_errors(skeleton, reference, skeleton, None, grid, shell, overrides_b=overrides)[1].max(axis=1)
        over = np.flatnonzero(worst > REFINE_SHARE * error)
        if not over.size:
            break
        intervals = np.unique(np.clip(np.searchsorted(frames, grid[over], side="right") - 1, 0, frames.size - 2))
        middles = (0.5 * (frames[intervals] + frames[intervals + 1])).astype(np.float32).astype(np.float64)
        grown = np.union1d(frames, middles)
        if grown.size == frames.size:
            break
        frames = grown
    return frames


def _float32(track: Track) -> Track:
    """``track`` with its times and values as float32 would store them (a glTF input's already are)."""
    f = (lambda a: None if a is None else np.asarray(a, dtype=np.float32).astype(np.float64))
    return track.replace(times=f(track.times), values=f(track.values), in_tangents=f(track.in_tangents),
                         out_tangents=f(track.out_tangents), meta={})


def _stored_bytes(track: Track, frames: np.ndarray, use_meshopt: bool) -> int:
    """The bytes of ``track`` stored as float32 (its own time accessor unless its times are the frames)."""
    from .candidates import _encoded_size

    values = track.values.astype(np.float32)
    if track.interpolation == "CUBICSPLINE":
        values = np.stack((track.in_tangents, track.values, track.out_tangents), axis=1).reshape(
            -1, track.values.shape[1]).astype(np.float32)
    size = _encoded_size(values, use_meshopt)
    if not np.array_equal(track.times, frames):
        size += _encoded_size(track.times.astype(np.float32)[:, None], use_meshopt)
    return size


def _working_asset(asset: Asset):
    """``asset`` as a glTF asset (BVH and CSV are converted in memory as ``resample -o .glb`` would)."""
    from ..io.gltf import GltfSource, parse
    from ..io.gltf.writer import encode

    if isinstance(asset.source, GltfSource):
        return asset
    data, _ = encode(asset, "converted.glb", "glb")
    return parse(data, asset.path or "-")


def compress_asset(asset: Asset, error: float, shell: float | None = None, *, animations=(),
                   use_meshopt: bool = DEFAULTS["meshopt"], fmt: str = "glb", path: str = "out.glb",
                   subdivisions: int = DEFAULTS["subdivisions"]) -> tuple[bytes, CompressReport]:
    """The bytes of the smallest glTF of ``asset`` within ``error`` at ``shell``, and the measured report.

    Parameters
    ----------
    asset : Asset
        glTF/GLB, BVH or CSV (each CSV node becomes a root node).
    error : float
        The world-space bound, file units (glTF and USD: metres; a USD stage in other units or Z up is
        measured in the glTF it becomes, under the root node that converts it to metres, +Y up).
    shell : float, optional
        Shell radius, file units; default :data:`DEFAULTS` ``["shell"]`` (3 cm) for glTF and USD.
        Required for BVH and CSV, whose units are unknown.
    animations : sequence of str or int
        The animations to compress (default all); the others are kept as they are.
    use_meshopt : bool
        EXT_meshopt_compression (default); False: quantisation only.
    fmt, path : str
        Output format (``"glb"`` or ``"gltf"``) and the path it will be written at (relative URIs).

    Returns
    -------
    (bytes, CompressReport)

    Raises
    ------
    InputError
        No animation; a BVH or CSV without ``shell``; ``error`` or ``shell`` not positive;
        a bound the input's own keys cannot meet.

    Examples
    --------
    >>> from quatanim import io
    >>> data, report = compress_asset(io.load("samples/rig.glb"), 0.0001)   # doctest: +SKIP
    >>> report.max_error <= 0.0001                                          # doctest: +SKIP
    True
    """
    import time

    from ..io.gltf import parse
    from ..io.gltf.spec import animation_bytes
    from ..io.gltf.writer import encode
    from ..skeleton import skeleton_of, world_errors

    began = time.perf_counter()
    if shell is None:
        if asset.format == "csv":
            raise InputError("a CSV has no node hierarchy and no length units; expected --shell D (the shell "
                             "radius in the file's units: each node is then a root of its own)", asset.path)
        if asset.format not in ("gltf", "glb", "usd"):  # a USD stage's glTF is in metres (its axis root)
            raise InputError(f"a {asset.format.upper()} file's length units are unknown; expected --shell D (the "
                             "shell radius in the file's units)", asset.path)
        shell = DEFAULTS["shell"]
    _check(error, shell)
    if not any(clip.tracks for clip in asset.clips):
        raise InputError("the file has no animation; expected at least one animated node", asset.path)
    work = _working_asset(asset)
    skeleton = skeleton_of(work)
    source_skeleton = skeleton_of(asset)
    if source_skeleton is not None and source_skeleton.sites and not skeleton.sites:
        index = {name: i for i, name in enumerate(skeleton.names)}
        sites = [(index[source_skeleton.names[p]], offset, name) for p, offset, name in source_skeleton.sites
                 if source_skeleton.names[p] in index]
        skeleton = replace(skeleton, sites=sites, ends={})
    chosen = select_clips(asset, animations)
    by_name = {clip.name: clip for clip in work.clips}
    results, clips = [], list(work.clips)
    rest_write = len(work.clips) == 1
    for i in chosen:
        reference = asset.clips[i]
        if not reference.tracks:
            continue
        template = by_name.get(reference.name) or (work.clips[i] if i < len(work.clips) else Clip(reference.name, []))
        result = compress_clip(skeleton, reference, template, error, shell, use_meshopt=use_meshopt,
                               rest_write=rest_write, subdivisions=subdivisions)
        results.append((i, reference, result))
        position = work.clips.index(template) if template in work.clips else None
        meta = {**template.meta, "reduced": True, "resampled": True}
        if position is None:
            clips.append(Clip(result.name, result.tracks, meta))
        else:
            clips[position] = Clip(result.name, result.tracks, {**meta, "index": template.meta.get("index", position)})
    source = work.source
    writes = {key: value for _, _, r in results for key, value in r.rest_writes.items()}
    if writes:
        from ..io.gltf.container import copy_json
        from ..io.gltf.spec import WXYZ_TO_XYZW

        document = copy_json(source.json)
        for (target, path), value in writes.items():
            node = document["nodes"][source.node_names.index(target)]
            node[path] = [float(v) for v in (value[WXYZ_TO_XYZW] if path == "rotation" else value)]
        source = replace(source, json=document)
    output = replace(work, clips=clips, source=source)
    data, stats = encode(output, path, fmt, None, "meshopt" if use_meshopt else None, group_views=True)

    # measured again on the file as written: decoded by quatanim's reader, played, composed
    written = parse(data, path)
    written_skeleton = skeleton_of(written)
    if skeleton.sites:
        written_skeleton = replace(written_skeleton, sites=skeleton.sites, ends={})
    written_clips = {clip.name: clip for clip in written.clips}
    all_errors, nodes = [], {}
    raw = 0
    import warnings

    from ..errors import RenormalizedWarning

    for i, reference, result in results:
        with warnings.catch_warnings():  # quantised keys are a few 1e-5 off unit length: viewers normalise
            warnings.simplefilter("ignore", RenormalizedWarning)
            names, errors = world_errors(skeleton, reference, written_skeleton, written_clips.get(result.name),
                                         result.grid, shell)
        all_errors.append(errors.ravel())
        raw += 40 * result.animated * result.frames
        for column, name in enumerate(names):
            entry = nodes.setdefault(name, {"node": name, "max_error": 0.0})
            entry["max_error"] = max(entry["max_error"], float(errors[:, column].max(initial=0.0)))
        for (target, path), option in result.choices.items():
            if target in nodes:
                nodes[target][path] = option.describe()
    values = np.concatenate(all_errors) if all_errors else np.zeros(1)
    report = CompressReport(
        bytes_in=animation_bytes(work.source.json), bytes_out=animation_bytes(stats["document"]), raw_bytes=raw,
        error_bound=float(error), shell=float(shell), max_error=float(values.max(initial=0.0)),
        p99_error=float(np.percentile(values, 99)), nodes=list(nodes.values()), file_bytes=len(data),
        seconds=time.perf_counter() - began)
    if report.max_error > error:
        raise InputError(f"internal check failed: the written file moves a point by {report.max_error:.6g}, more "
                         f"than the bound {error:g}; please report this file")
    return data, report
