"""glTF 2.0 (``.gltf``) and GLB (``.glb``) animations in and out.

This is the only module that knows glTF's ``(x, y, z, w)`` quaternion order;
everything it hands to the rest of quatanim is ``(w, x, y, z)``.

The package follows the shape of the format; ``from quatanim.io import gltf``
and ``gltf.read`` / ``gltf.write`` / ``gltf.quantized`` are its public face:

* :mod:`.spec` -- component and accessor types, paths, quaternion order;
* :mod:`.container` -- GLB chunks, the JSON document, data URIs, serialising;
* :mod:`.reader` -- accessors and animations decoded into tracks;
* :mod:`.samplers` -- samplers from tracks: accessors, quantisation, meshopt's filter;
* :mod:`.writer` -- ``.gltf``/``.glb`` out: a new asset, or the input rewritten;
* :mod:`.rewriter` -- a glTF input rewritten with its changed animations.

Nothing here imports pygltflib, except :attr:`GltfSource.document` on first use.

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

*From any other input* (CSV, BVH, USD) it builds a new asset: one node per distinct
track target, named after it, each showing a small axis gizmo mesh
(:mod:`quatanim.io.gizmo`), and one animation per clip. With a skeleton in
``asset.source`` (``names``, ``parents``, ``offsets``, as :mod:`quatanim.io.bvh`
provides; ``rotations`` and ``scales`` too from :mod:`quatanim.io.usd`) the nodes form that
hierarchy, with the offsets as rest translations; otherwise the nodes are siblings in one
scene, spread along +x when they have no translation track so that their gizmos do not
overlap. A USD stage not in metres or not +Y up (``source.axis_root``) gets one more root
node, ``usd_stage_to_gltf``, whose scale (``metersPerUnit``) and rotation (-90° about x for +Z
up) put the world positions in glTF's metres, +Y up.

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

from ...quantize import QUANTIZED_UNIT_TOLERANCE  # noqa: F401  (re-exported: the module docstring and tests name it)
from .container import BUFFER_MIME, CHUNK_BIN, CHUNK_JSON, GLB_HEADER, GLB_MAGIC, GLB_VERSION, MAX_JSON_DEPTH  # noqa: F401
from .reader import MAX_IMPLICIT_ELEMENTS, GltfSource, parse, read  # noqa: F401
from .rewriter import HANDLED_EXTENSIONS, SAFE_EXTENSIONS  # noqa: F401
from .spec import (COMPONENT_DTYPES, COMPRESSION_EXTENSIONS, FLOAT, FLOAT32_MAX, NORMALIZED_DIVISORS,  # noqa: F401
                   PATH_TYPES, REST_DEFAULTS, SIGNED_TYPES, TYPE_WIDTHS, WXYZ_TO_XYZW, XYZW_TO_WXYZ)
from .writer import QUANTIZE, UNIT_TOLERANCE, dequantize, quantize_rotations, quantized, write  # noqa: F401
