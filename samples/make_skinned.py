"""Build ``samples/skinned_walk.glb``: a small skinned character walking (the example of ``docs/guides/skin.md``).

    python samples/make_skinned.py            # or: make samples

``samples/walk.bvh`` (7 joints, centimetres) is converted by quatanim to metres and given what a
character file has: one mesh, a tube around every bone (216 vertices), skinned to the skeleton with
two blended influences per vertex (normalized ``UNSIGNED_BYTE`` weights), inverse bind matrices from
the rest pose, and a morph target (a breathing bulge) animated by a weights channel. The builder is
``tests/skinned_mesh.py`` (the skin tests build their characters with it). Deterministic: the same
bytes on every run.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from skinned_mesh import skinned_glb  # noqa: E402

if __name__ == "__main__":
    out = HERE / "skinned_walk.glb"
    data = skinned_glb(HERE / "walk.bvh", out, metres_per_unit=0.01, weights="uint8", morph=True)
    print(f"wrote {out.relative_to(HERE.parent)} ({len(data):,} bytes)")
