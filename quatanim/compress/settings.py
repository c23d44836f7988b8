"""The defaults and tuning constants of ``quatanim compress``, in one place (no numpy: the CLI reads them)."""

from __future__ import annotations

#: Defaults of :func:`quatanim.compress.compress_asset`, shown by ``quatanim compress --help``.
DEFAULTS = {"shell": 0.03, "subdivisions": 3, "meshopt": True}
#: The players the bound is measured with, the max kept (:mod:`quatanim.skeleton`): the glTF spec's
#: (normalised slerp, what Babylon.js, Blender and gltfpack's viewer do) and three.js r187's.
PLAYERS = ("normalised", "three")
#: The inflation search: growth factor, its largest value, and bisection steps.
INFLATE_GROWTH = 2.0
INFLATE_MAX = 1024.0
INFLATE_STEPS = 4
#: Passes of the exact, track-by-track coarsening after the budget split (:func:`.search.refine`; a second
#: pass saved no byte on the CMU clips).
REFINE_PASSES = 1
#: Keep every n-th frame of a rotation track, for these n, as candidates too, at QUATERNION bit depths
#: up to DECIMATION_BITS: a budget loose enough for fewer keys is one that coarse storage also fits. (Measured
#: on the 24 CMU clips at 0.01 cm: never chosen; on smooth synthetic curves it is.)
DECIMATION = (2,)
DECIMATION_BITS = 12
#: A track whose held value keeps every point it moves within this share of the bound is only held
#: (no encoding of its other storages is measured).
STATIC_SHARE = 1e-3
#: A candidate that alone moves its own node's shell by more than this share of the node's bound is
#: dropped before it is measured further (errors of other joints would have to cancel it).
PRUNE_SHARE = 2.0
#: The exact error may use this fraction of the bound (room for float32 rounding between
#: quatanim's evaluation and a viewer's).
SAFETY = 0.999
#: Output key times are refined (midpoints added) where interpolating between them uses more than this
#: share of the bound, for at most this many rounds.
REFINE_SHARE = 0.25
REFINE_ROUNDS = 12
#: Paths whose storage is chosen; other tracks (weights, pointers) are kept as they are.
PATHS = ("rotation", "translation", "scale")
