"""Keyframe reduction with a guaranteed error bound, and compact smooth (CUBICSPLINE) curves.

Resampling makes files big; :func:`reduce_clip` makes them small again
without visible change. Unlike a per-component tolerance, the bound is stated
as the *geodesic angle* between the reduced curve, evaluated the way the output
will be played, and the original curve, evaluated with its own interpolation:

* ``method="slerp"``: the output keys are played with shortest-path slerp
  (glTF ``LINEAR``), vectors with linear interpolation;
* ``method="squad"``: the output keys are played with :class:`quatanim.curves.Squad`
  (vectors with :class:`quatanim.curves.Cubic`), as ``quatanim resample --method
  squad`` plays a CSV;
* ``method="cubic"``: glTF ``CUBICSPLINE`` samplers (Hermite in R⁴, normalised
  for rotations) whose tangents are fitted to the original curve, so a viewer
  plays a smooth curve from far fewer keys than a ``LINEAR`` bake.

``STEP`` channels stay ``STEP`` (a jump cannot be played by an interpolating
curve); their held values are reduced under the same bound.

Example: ``samples/walk_cycle.csv`` played with squad and baked at 60 fps is
67 frames; ``reduce_clip(clip, np.radians(0.1))`` keeps 51 of them (37 with
``method="squad"``), and no instant of the reduced curve, at a frame or
between frames, is further than 0.1° from the baked one. A smooth squad curve
through 7 keys baked at 60 fps for 6 s (361 frames) keeps 83 keys with
``slerp`` and 17 with ``cubic`` at 0.1°.

Algorithm
---------
Top-down refinement (Douglas-Peucker-like insertion), vectorised across all
segments of all tracks at once. The *candidates* are the original key times
(the frames, for :func:`bake_cubic`).

1. Every track starts with its first and last key.
2. Each iteration evaluates every segment still *pending*, splits the ones
   over the tolerance at their worst point and marks the others final. The
   error at a point is the geodesic angle between the reference ``r`` and the
   output ``o`` as played (from the stored values: float32 for glTF, or the
   decoded integers with ``quantize``), ``4 asin(|r - s o| / 2)`` with
   ``s = sign(r·o)``, accurate near zero.
3. A split goes at the worst candidate over the bound; when no candidate is
   over it but another point is, at that point. A new key takes the
   reference value there (and, for ``cubic``, the reference's one-sided
   derivatives as in/out tangents, per second, as glTF stores them: at an
   original ``LINEAR`` key the curve has a corner, and glTF's separate in- and
   out-tangents keep it). ``squad`` segments depend on their neighbours' keys
   (Shoemake's inner control points), so a split there re-opens the two
   neighbouring segments.
4. Two stages: first the checks are the candidates inside each segment only
   (cheap), then, starting from that result, every kept segment is checked
   on the dense grid: its two keys, the :data:`DEFAULTS` ``["samples"]``
   sub-samples of each candidate interval inside it, and
   ``["segment_samples"]`` evenly spaced points of the segment itself, so even
   a segment between two adjacent candidates is checked inside. Every local
   maximum of the error within :data:`REFINE_BAND` of the tolerance is then
   evaluated again at the vertex of the parabola through it and its
   neighbours, so that a peak between check points is found (an independent
   check at 4000 points per second finds errors within 0.1% of the reported
   ones).
5. When the dense stage wants a key between candidates, that point becomes a
   candidate and the track is refined again from scratch (at most
   :data:`DISCOVERY_ROUNDS` times). Every key then comes from a candidate, and
   a curve reduced again replays exactly the same decisions (its candidates
   are the keys chosen, with the same errors): reducing is idempotent.

A channel whose every check point is within tolerance of its first value
collapses to one key (two when it spans its clip's time range alone, so the
clip keeps its duration). Where the output would store as many numbers as the
input or more, the input channel is kept as it is (``never_larger``). Keys at
original keys are the input's keys exactly (slerp, squad and STEP outputs).

Errors: rotations as angles (radians); translation and scale as the Euclidean
distance between the reference and output vectors, in the file's units.
Without ``position_tolerance`` / ``scale_tolerance`` those channels are reduced
losslessly: only keys that interpolation reproduces to
:data:`LOSSLESS_TOLERANCE` (relative to the channel's magnitude;
:data:`FLOAT32_LOSSLESS` with float32 storage) are removed.

Distance and hierarchies
------------------------
``distance=D`` measures a rotation error as the displacement of a point at
distance ``D`` from the joint, ``2 D sin(angle / 2)``, and the tolerance ``θ``
becomes the displacement bound ``T = 2 D sin(θ / 2)`` at the end of every
chain of the node hierarchy (``D`` beyond the chain's last joint). A rotation
error ``ε_i`` at joint ``i`` moves the end of a chain ``C`` by at most
``2 r_iC sin(ε_i / 2)``, with ``r_iC = D +`` the bone lengths from ``i`` to the
end of ``C`` (whatever the pose, by the triangle inequality); errors along a
chain add up, so ``C``'s budget is split evenly over its ``n_C`` animated
rotation joints. Each joint gets the smallest angle its chains allow,
``ε_i = min_C 2 asin(T / (2 n_C r_iC))``, and then every chain end stays within
``T`` (the report gives the bound reached, ``chain_error``). Bone lengths are
the node offsets (the largest key of a translation channel where there is
one); scale channels are not accounted for. Without a hierarchy (CSV), each
node is its own chain and the angle bound is the tolerance itself.

Quantisation
------------
``quantize="int16"|"int8"`` evaluates the output on the values a viewer decodes
from normalized SHORT/BYTE rotation outputs (``max(c / 32767, -1)``, then
normalised) -- rounded as :func:`quatanim.io.gltf.quantize_rotations` rounds
them -- so the reported maximum error includes the quantisation error and the
bound still holds. A stored key can be off by up to :func:`quantization_error`
(0.0035° for int16, 0.9° for int8); a smaller tolerance is refused. CUBICSPLINE
tangents are clamped to [-1, 1] (normalized integers hold no more) and the
curve is refined where that matters.

Modules
-------
``reduction`` (:func:`reduce_track`, :func:`reduce_clip`, :func:`reduce_asset`), ``bake``
(:func:`bake_cubic`), ``pipeline`` (the one vectorised pass they share), ``search`` (the
key search), ``played`` (curves as played and stored), ``error`` (the error measure),
``storage`` (normalized integers and float32), ``settings`` (defaults and limits),
``report`` (:class:`ReduceReport`).
"""

from __future__ import annotations

from ..skeleton import Skeleton, chain_levers, displacement, skeleton_of
from .bake import bake_cubic
from .reduction import reduce_asset, reduce_clip, reduce_track
from .report import ChannelReport, ReduceReport
from .settings import (CHUNK_POINTS, DEFAULTS, DISCOVERY_ROUNDS, FD_STEP, FLOAT32_FLOOR, FLOAT32_LOSSLESS, FLOAT32_MAX,
                       LOSSLESS_TOLERANCE, MAX_TIME, METHODS, MIN_SPLIT, PROGRESS_STEPS, QUANTIZE, REFERENCES,
                       REFINE_BAND, SUBDIVISION_LIMIT, ToleranceWarning)
from .storage import QUANTIZE_SCALES, quantization_error, quantized_rotations

__all__ = ["reduce_track", "reduce_clip", "reduce_asset", "bake_cubic", "ReduceReport", "ChannelReport",
           "Skeleton", "skeleton_of", "chain_levers", "displacement", "quantization_error", "quantized_rotations", "ToleranceWarning",
           "DEFAULTS", "METHODS", "QUANTIZE", "REFERENCES"]
