"""Rewriting a glTF input: changed animations replaced, everything else kept verbatim.

:func:`rewrite` returns the output document and buffer 0 for an asset read by
:mod:`.reader`: the samplers of changed clips are rebuilt from their tracks
(:class:`~.samplers.AnimationData`), accessors and buffer views only they used
are dropped, the rest renumbered, and every buffer merged into one -- unless
the input uses an extension whose references cannot be remapped, in which
case nothing is dropped and new data is appended.
"""

from __future__ import annotations

import os

from ..._log import get_logger
from ...errors import InputError
from ...track import Asset, Clip, Track
from .container import PLACEHOLDER, Blob, Placeholder, copy_json
from .reader import POINTER_EXTENSION, GltfSource
from .spec import COMPRESSION_EXTENSIONS, as_dict, is_index, items
from .samplers import AnimationData

logger = get_logger(__name__)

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
HANDLED_EXTENSIONS = frozenset({"KHR_draco_mesh_compression", "EXT_mesh_gpu_instancing", *COMPRESSION_EXTENSIONS})


def compression(view: dict) -> tuple[str | None, dict | None]:
    """``(name, object)`` of a buffer view's meshopt compression extension, or ``(None, None)``."""
    extensions = as_dict(view.get("extensions"))
    for name in COMPRESSION_EXTENSIONS:
        if isinstance(extensions.get(name), dict):
            return name, extensions[name]
    return None, None


def _drop_unused_compression(doc: dict) -> None:
    """Remove a meshopt extension from extensionsUsed/Required when no buffer view uses it any more."""
    used = {name for view in items(doc, "bufferViews") for name in [compression(view)[0]] if name}
    for key in ("extensionsUsed", "extensionsRequired"):
        names = doc.get(key)
        if isinstance(names, list):
            doc[key] = [n for n in names if n not in COMPRESSION_EXTENSIONS or n in used]
            if not doc[key]:
                del doc[key]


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




def _accessor_sites(document: dict):
    """``(container, key)`` of every reference to an accessor this module knows about."""
    for mesh in items(document, "meshes"):
        for primitive in items(mesh, "primitives"):
            attributes = as_dict(primitive.get("attributes"))
            yield from ((attributes, k) for k in attributes)
            if "indices" in primitive:
                yield primitive, "indices"
            for target in items(primitive, "targets"):
                yield from ((target, k) for k in target)
    for skin in items(document, "skins"):
        if "inverseBindMatrices" in skin:
            yield skin, "inverseBindMatrices"
    for animation in items(document, "animations"):
        for sampler in items(animation, "samplers"):
            yield from ((sampler, k) for k in ("input", "output") if k in sampler)
    for node in items(document, "nodes"):
        instancing = as_dict(as_dict(node.get("extensions")).get("EXT_mesh_gpu_instancing"))
        attributes = as_dict(instancing.get("attributes"))
        yield from ((attributes, k) for k in attributes)


def _view_sites(document: dict):
    """``(container, key)`` of every reference to a buffer view this module knows about."""
    for accessor in items(document, "accessors"):
        if "bufferView" in accessor:
            yield accessor, "bufferView"
        sparse = as_dict(accessor.get("sparse"))
        for part in (as_dict(sparse.get("indices")), as_dict(sparse.get("values"))):
            if "bufferView" in part:
                yield part, "bufferView"
    for image in items(document, "images"):
        if "bufferView" in image:
            yield image, "bufferView"
    for mesh in items(document, "meshes"):
        for primitive in items(mesh, "primitives"):
            draco = as_dict(as_dict(primitive.get("extensions")).get("KHR_draco_mesh_compression"))
            if "bufferView" in draco:
                yield draco, "bufferView"


def _referenced(sites) -> set[int]:
    return {container[key] for container, key in sites if is_index(container[key])}


def _renumber(sites, keep: list[int]) -> None:
    new_index = {old: new for new, old in enumerate(keep)}
    for container, key in sites:
        if is_index(container[key]) and container[key] in new_index:
            container[key] = new_index[container[key]]


def rewrite(asset: Asset, source: GltfSource, quantize: str | None, output: str, compress: str | None = None,
            stats: dict | None = None, group_views: bool = False) -> tuple[dict, bytes]:
    """The output document and buffer 0 for ``asset`` read from glTF, to be written at ``output``."""
    rewriter = Rewriter(asset, source, quantize, compress, group_views)
    document, binary = rewriter.run()
    if stats is not None:
        stats["encoder_error"] = rewriter.data.encoder_error
    if source.path == "-":  # relative image URIs of piped JSON are left as they are
        return document, binary
    return relocate_uris(document, source.base_dir, output), binary


class Rewriter:
    """Builds the output document and buffer for an asset read from glTF."""

    def __init__(self, asset: Asset, source: GltfSource, quantize: str | None, compress: str | None = None,
                 group_views: bool = False):
        self.asset = asset
        self.source = source
        self.doc = copy_json(source.json)
        self.data = AnimationData(self.doc, quantize, compress, group_views)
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
            if is_index(index) and 0 <= index < len(animations) and index in self.source.clip_tracks:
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
        if is_index(node) and 0 <= node < len(names) and names[node] == track.target:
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
            if is_index(channel) and channel < len(channels) and channel not in untouched and channel not in by_channel:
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
        target = dict(as_dict(template.get("target")))
        pointer = track.meta.get("pointer")
        if track.path == "pointer" or (pointer is not None and target.get("path") == "pointer"):
            if target.get("path") != "pointer":  # a pointer track without its channel: a new one
                target = {"path": "pointer", "extensions": {POINTER_EXTENSION: {"pointer": pointer or track.target}}}
            channel["target"] = target
            return channel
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
        # its byteOffset modulo 4, so the accessors inside stay aligned. A
        # meshopt-compressed view keeps its compressed bytes verbatim (in the
        # merged buffer) and its uncompressed layout in a placeholder buffer
        # without data, or its fallback bytes when the input had them.
        blob = Blob()
        fallback = Placeholder()
        for view in old_views:
            name = compression(view)[0] if isinstance(view, dict) else None
            fallback.name = name or fallback.name
        new_views = []
        for v in kept_views:
            view = copy_json(old_views[v])
            if not isinstance(view, dict):
                new_views.append(view)
                continue
            name, extension = compression(view)
            if extension is not None:
                self.move(extension, blob)
                if not self.has_data(view.get("buffer")):
                    view["byteOffset"] = fallback.add(view.get("byteLength", 0))
                    view["buffer"] = PLACEHOLDER
                    new_views.append(view)
                    continue
            self.move(view, blob)
            new_views.append(view)
        _renumber(list(_view_sites(doc)), kept_views)
        doc["bufferViews"] = new_views
        self.data.finish(blob, fallback)
        old_buffers = original.get("buffers") if isinstance(original.get("buffers"), list) else []
        first = as_dict(old_buffers[0]) if old_buffers else {}
        if blob.size:
            doc["buffers"] = [{**{k: v for k, v in first.items() if k not in ("uri", "byteLength")},
                               "byteLength": blob.size}]
        else:
            doc.pop("buffers", None)
        fallback.place(doc)
        _drop_unused_compression(doc)
        for key in ("accessors", "bufferViews"):
            if key in doc and not doc[key]:
                del doc[key]
        return doc, blob.bytes()

    def move(self, part: dict, blob: Blob) -> None:
        """Copy the bytes ``part`` (a buffer view or its meshopt extension) refers to into ``blob``, as buffer 0."""
        offset = part.get("byteOffset", 0)
        length = part.get("byteLength", 0)
        offset = offset if is_index(offset) else 0
        length = length if is_index(length) else 0
        buffer_index = part.get("buffer")
        data = self.source.buffer(buffer_index) if is_index(buffer_index) else b""
        new_offset = blob.add(data[offset:offset + length], alignment=4, phase=offset % 4)
        part["buffer"] = 0
        if new_offset or "byteOffset" in part:
            part["byteOffset"] = new_offset

    def has_data(self, index) -> bool:
        """True unless ``buffers[index]`` is a placeholder without bytes (no uri, not the GLB BIN chunk)."""
        buffers = self.source.json.get("buffers")
        if not is_index(index) or not isinstance(buffers, list) or index >= len(buffers):
            return False
        buffer = as_dict(buffers[index])
        return "uri" in buffer or (index == 0 and self.source.has_bin_chunk)

    def append_only(self) -> tuple[dict, bytes]:
        """Keep every accessor, view and buffer at its index; new data goes at the end of buffer 0."""
        doc = self.doc
        buffers = doc.get("buffers") if isinstance(doc.get("buffers"), list) else []
        start = self.source.buffer(0)[: as_dict(buffers[0]).get("byteLength", 0)] if buffers else b""
        blob = Blob(start)
        fallback = Placeholder()
        self.data.finish(blob, fallback)
        fallback.place(doc)
        if blob.size:
            if not buffers:
                buffers = [{}]
            buffers[0] = {k: v for k, v in buffers[0].items() if k != "uri"}
            buffers[0]["byteLength"] = blob.size
            doc["buffers"] = buffers
        return doc, blob.bytes()


def relocate_uris(document: dict, base_dir: str, output: str) -> dict:
    """Rewrite relative image and buffer URIs so that they resolve from the output's directory."""
    if output == "-":
        return document
    out_dir = os.path.dirname(os.path.abspath(output))
    if os.path.realpath(out_dir) == os.path.realpath(base_dir):
        return document
    for key in ("images", "buffers"):
        for item in items(document, key):
            uri = item.get("uri")
            if not isinstance(uri, str) or uri.startswith("data:"):
                continue
            import urllib.parse  # only for files with external resources

            parsed = urllib.parse.urlsplit(uri)
            if parsed.scheme or parsed.netloc or uri.startswith("/"):
                continue
            target = os.path.join(base_dir, urllib.parse.unquote(parsed.path))
            relative = os.path.relpath(target, out_dir).replace(os.sep, "/")
            item["uri"] = urllib.parse.quote(relative, safe="/")
    return document

