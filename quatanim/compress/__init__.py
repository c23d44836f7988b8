"""The smallest standard glTF animation within a world-space error bound: ``quatanim compress``.

What the bound means
--------------------
Viewers show world-space motion, so the bound is stated there, as ACL (the animation
compressor of Unreal Engine) states it: as the output is played (the values a viewer decodes
from its quantised storage, with its written interpolation), every node's world transform, and
every BVH End Site's, at every time differs from the input's as played by at most ``error`` at a
shell of radius ``shell`` around the joint (:func:`quatanim.skeleton.shell_error`: the largest
displacement of any point of that sphere, exact). It holds for each player of
:data:`.settings.PLAYERS` (the glTF spec's normalised slerp, which Babylon.js, Blender and
gltfpack's viewer follow, and three.js r187's, which composes the quaternion as decoded): the
error measured is the max over them. The check runs on a dense grid: every key time of the
input and the output and :data:`DEFAULTS` ``["subdivisions"]`` points inside each interval. A
node may have its own bound and shell (``error_for``, ``shell_for``; an End Site follows its joint
unless named).

How the package is organised
----------------------------
- :mod:`.settings`: defaults and tuning constants;
- :mod:`.bounds`: each point's bound and shell (:class:`.bounds.Bounds`);
- :mod:`.candidates`: the storages of one track (float32, meshopt's ``QUATERNION`` filter at 16
  down to 4 bits and ``EXPONENTIAL`` filter, normalized SHORT/BYTE without meshopt, one held
  key, no track, the input's own storage), sizes from the encoder itself, integers rounded for a
  decoded norm nearest 1;
- :mod:`.measure`: the grid, local errors, candidates played by every player, the exact world
  error (:class:`.measure.Measure`);
- :mod:`.plan`: contributions and the greedy split of the budget over the hierarchy (a joint
  moves everything below it, so deep joints get less than leaves);
- :mod:`.search`: the budget inflated as far as the exact world error allows, then track-by-track
  coarsening;
- :mod:`.clip`: one clip (:func:`compress_clip`); :mod:`.asset`: a file, written through
  :mod:`quatanim.io.gltf` (every kept track shares one time accessor so meshopt sees regular
  rows; the compressed views group the tracks of one filter into one stream; never more animation
  bytes than the input); :mod:`.report`: the file as written read back and measured again, the
  reported maximum and 99th percentile being those of that file.
"""

from __future__ import annotations

from .asset import compress_asset
from .bounds import Bounds, resolve
from .clip import ClipResult, compress_clip
from .report import CompressReport
from .settings import DEFAULTS, PLAYERS

__all__ = ["DEFAULTS", "PLAYERS", "Bounds", "ClipResult", "CompressReport", "compress_asset", "compress_clip",
           "resolve"]
