"""A whole file: its clips compressed, written, read back and measured (:func:`compress_asset`)."""

from __future__ import annotations

import time
import warnings
from dataclasses import replace
from typing import Mapping

import numpy as np

from ..errors import InputError
from ..track import Asset, Clip, select_clips
from .settings import DEFAULTS, PLAYERS


def working_asset(asset: Asset):
    """``asset`` as a glTF asset (BVH and CSV are converted in memory as ``resample -o .glb`` would)."""
    from ..io.gltf import GltfSource, parse
    from ..io.gltf.writer import encode

    if isinstance(asset.source, GltfSource):
        return asset
    data, _ = encode(asset, "converted.glb", "glb")
    return parse(data, asset.path or "-")


def default_shell(asset: Asset, shell: float | None) -> float:
    """``shell``, or glTF's default; BVH and CSV (units unknown) must give one (an InputError)."""
    if shell is not None:
        return shell
    if asset.format == "csv":
        raise InputError("a CSV has no node hierarchy and no length units; expected --shell D (the shell "
                         "radius in the file's units: each node is then a root of its own)", asset.path)
    if asset.format not in ("gltf", "glb"):
        raise InputError(f"a {asset.format.upper()} file's length units are unknown; expected --shell D (the "
                         "shell radius in the file's units)", asset.path)
    return DEFAULTS["shell"]


def working_skeleton(asset: Asset, work: Asset):
    """The skeleton of ``work`` with the End Sites of ``asset`` (a BVH's, which its glTF lacks)."""
    from ..skeleton import skeleton_of

    skeleton, source = skeleton_of(work), skeleton_of(asset)
    if source is not None and source.sites and not skeleton.sites:
        index = {name: i for i, name in enumerate(skeleton.names)}
        sites = [(index[source.names[p]], offset, name) for p, offset, name in source.sites
                 if source.names[p] in index]
        skeleton = replace(skeleton, sites=sites, ends={})
    return skeleton


def with_rest_writes(work: Asset, results) -> object:
    """``work``'s glTF source with the held values the clips chose written into their nodes."""
    from ..io.gltf.container import copy_json
    from ..io.gltf.spec import WXYZ_TO_XYZW

    writes = {key: value for _, r in results for key, value in r.rest_writes.items()}
    if not writes:
        return work.source
    document = copy_json(work.source.json)
    for (target, path), value in writes.items():
        node = document["nodes"][work.source.node_names.index(target)]
        node[path] = [float(v) for v in (value[WXYZ_TO_XYZW] if path == "rotation" else value)]
    return replace(work.source, json=document)


def compress_clips(asset, work, skeleton, bounds, animations, use_meshopt, subdivisions, players):
    """``(results, clips)``: ``(reference, ClipResult)`` per compressed clip, and the output's clips."""
    from .clip import compress_clip

    by_name = {clip.name: clip for clip in work.clips}
    results, clips = [], list(work.clips)
    for i in select_clips(asset, animations):
        reference = asset.clips[i]
        if not reference.tracks:
            continue
        template = by_name.get(reference.name) or (work.clips[i] if i < len(work.clips) else Clip(reference.name, []))
        result = compress_clip(skeleton, reference, template, bounds, use_meshopt=use_meshopt,
                               rest_write=len(work.clips) == 1, subdivisions=subdivisions, players=players)
        results.append((reference, result))
        meta = {**template.meta, "reduced": True, "resampled": True}
        if template in work.clips:
            position = work.clips.index(template)
            clips[position] = Clip(result.name, result.tracks, {**meta, "index": template.meta.get("index", position)})
        else:
            clips.append(Clip(result.name, result.tracks, meta))
    return results, clips


def smallest(asset, work, skeleton, bounds, animations, use_meshopt, subdivisions, players, fmt, path,
             bytes_in: int):
    """``(data, stats, results)`` of the smallest file found: with meshopt (when asked), else without it (a tiny
    animation: meshopt's headers can outweigh it), else the input's storage as it was (``stats["kept"]``)."""
    from ..io.gltf.spec import animation_bytes
    from ..io.gltf.writer import encode

    for meshopt in (True, False) if use_meshopt else (False,):
        with warnings.catch_warnings():
            if not meshopt and use_meshopt:
                warnings.simplefilter("ignore")  # the second pass: what the input warns of, it said already
            results, clips = compress_clips(asset, work, skeleton, bounds, animations, meshopt, subdivisions,
                                            players)
        output = replace(work, clips=clips, source=with_rest_writes(work, results))
        data, stats = encode(output, path, fmt, None, "meshopt" if meshopt else None, group_views=True)
        if animation_bytes(stats["document"]) <= bytes_in:
            return data, stats, results
    data, stats = encode(work, path, fmt)
    return data, {**stats, "kept": True}, results


def compress_asset(asset: Asset, error: float, shell: float | None = None, *, animations=(),
                   use_meshopt: bool = DEFAULTS["meshopt"], fmt: str = "glb", path: str = "out.glb",
                   subdivisions: int = DEFAULTS["subdivisions"], error_for: Mapping[str, float] | None = None,
                   shell_for: Mapping[str, float] | None = None, players=PLAYERS):
    """The bytes of the smallest glTF of ``asset`` within the bound, and the measured report.

    Parameters
    ----------
    asset : Asset
        glTF/GLB, BVH or CSV (each CSV node becomes a root node).
    error : float
        The world-space bound, file units (glTF: metres).
    shell : float, optional
        Shell radius, file units; default :data:`DEFAULTS` ``["shell"]`` (3 cm) for glTF.
        Required for BVH and CSV, whose units are unknown.
    animations : sequence of str or int
        The animations to compress (default all); the others are kept as they are.
    use_meshopt : bool
        EXT_meshopt_compression (default); False: quantisation only.
    fmt, path : str
        Output format (``"glb"`` or ``"gltf"``) and the path it will be written at (relative URIs).
    error_for, shell_for : mapping of str to float, optional
        Per-node bound (> 0) and shell radius (>= 0: the node's own position still counts) by node or End
        Site name, overriding ``error`` and ``shell``; an End Site takes its joint's unless named.
    players : sequence of str
        The players the bound holds for (default :data:`PLAYERS`).

    Returns
    -------
    (bytes, CompressReport)
        The report's errors are the max over ``players``; each node's entry has its bound.

    Raises
    ------
    InputError
        No animation; a BVH or CSV without ``shell``; ``error`` or ``shell`` not positive; an unknown
        node name; a bound the input's own keys cannot meet.

    Examples
    --------
    >>> from quatanim import io
    >>> data, report = compress_asset(io.load("samples/rig.glb"), 0.0001)   # doctest: +SKIP
    >>> report.max_error <= 0.0001                                          # doctest: +SKIP
    True
    """
    from ..io.gltf.spec import animation_bytes
    from .bounds import check_length, resolve
    from .report import CompressReport, measure_written

    began = time.perf_counter()
    shell = default_shell(asset, shell)
    error, shell = check_length("error", error), check_length("shell", shell)
    players = list(players)
    if not any(clip.tracks for clip in asset.clips):
        raise InputError("the file has no animation; expected at least one animated node", asset.path)
    work = working_asset(asset)
    skeleton = working_skeleton(asset, work)
    bounds = resolve(skeleton, error, shell, error_for, shell_for)
    bytes_in = animation_bytes(work.source.json)
    data, stats, results = smallest(asset, work, skeleton, bounds, animations, use_meshopt, subdivisions, players,
                                    fmt, path, bytes_in)
    values, nodes = measure_written(data, path, skeleton, results, bounds, players)
    for entry in nodes.values() if stats.get("kept") else ():
        entry.update({key: {"storage": "input", "bits": 32, "keys": None} for key in ("rotation", "translation",
                                                                                       "scale") if key in entry})
    over = [entry for entry in nodes.values() if entry["max_error"] > entry["bound"]]
    if over:
        raise InputError(f"internal check failed: the written file moves {over[0]['node']!r} by "
                         f"{over[0]['max_error']:.6g}, more than its bound {over[0]['bound']:g}; please report "
                         "this file")
    raw = sum(40 * result.animated * result.frames for _, result in results)
    return data, CompressReport(
        bytes_in=bytes_in, bytes_out=animation_bytes(stats["document"]), raw_bytes=raw, error_bound=error,
        shell=shell, max_error=float(values.max(initial=0.0)), p99_error=float(np.percentile(values, 99)),
        nodes=list(nodes.values()), file_bytes=len(data), seconds=time.perf_counter() - began, players=players)
