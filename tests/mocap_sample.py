"""Motion capture for the tests and ``make bench``: a synthetic capture-like BVH, and real CMU clips.

* :func:`mocap_bvh`: a dense, capture-like BVH for the plot and diff tests: 19 joints, 455 frames at
  30 fps. Deterministic (seeded). Each joint turns by a few slow sines plus smoothed noise, as
  captured motion does; the wrists add quick flicks (steep rises of the angular speed), the kind of
  data on which a plot made for a handful of keys turns into a black band.
* :func:`cmu_clip_names`, :func:`cmu_clip_text`, :func:`write_cmu_clip`: 24 real clips of the CMU
  Graphics Lab motion capture database (gzip-compressed BVH, 3 s each at 120 fps; where they come
  from, their licence, units and how they are made: ``tests/mocap/README.md``). They are data
  fetched from a public repository, so they are not committed here: :func:`mocap_dir` finds them in
  ``$QUATANIM_MOCAP_DIR`` or in a ``shared/mocap`` folder beside or above the repository (the
  steering repository's ``shared/``, which CI lays beside the clone). Their file unit is the metre
  (:data:`CMU_CLIP_METRES_PER_UNIT`), so ACL's 0.01 cm error at a 3 cm shell is
  :data:`CMU_CLIP_ERROR` at :data:`CMU_CLIP_SHELL` in file units.
"""

from __future__ import annotations

import gzip
import os
from pathlib import Path

import numpy as np

#: The repository root.
ROOT = Path(__file__).resolve().parents[1]
#: Metres per file unit of the CMU clips (see tests/mocap/README.md: the source scaled them to metres).
CMU_CLIP_METRES_PER_UNIT = 1.0
#: ACL's default precision, 0.01 cm, and shell distance, 3 cm, in the clips' file units.
CMU_CLIP_ERROR = 0.0001 / CMU_CLIP_METRES_PER_UNIT
CMU_CLIP_SHELL = 0.03 / CMU_CLIP_METRES_PER_UNIT
#: Metres per unit of the CMU MotionBuilder-friendly BVH conversion (Hahne, cgspeed), which keeps the
#: ASF's lengths: the CMU FAQ's (1 / 0.45) * 2.54 / 100. Not the unit of the clips used here (see README).
CMU_ASF_METRES_PER_UNIT = (1.0 / 0.45) * 2.54 / 100.0
#: Where to find the clips when they are elsewhere.
MOCAP_DIR_VARIABLE = "QUATANIM_MOCAP_DIR"
#: How to get them, for skip messages.
MOCAP_HOW = ("the CMU clips are not here: set QUATANIM_MOCAP_DIR to a folder of cmu_*.bvh.gz or lay them in "
             "shared/mocap (tests/mocap/README.md says how to make them with tests/mocap/trim_clips.py)")


def mocap_dir() -> Path | None:
    """The folder holding ``cmu_*.bvh.gz``: ``$QUATANIM_MOCAP_DIR``, else the first ``shared/mocap`` beside
    the repository or above it that has them; None when there is none."""
    candidates = [Path(os.environ[MOCAP_DIR_VARIABLE])] if os.environ.get(MOCAP_DIR_VARIABLE) else []
    candidates += [parent / "shared" / "mocap" for parent in ROOT.parents]
    for folder in candidates:
        if any(folder.glob("cmu_*.bvh.gz")):
            return folder
    return None


def cmu_clip_names() -> list[str]:
    """The clips' names (``"cmu_60_01"``, ...), sorted; empty when :func:`mocap_dir` finds none."""
    folder = mocap_dir()
    return sorted(path.name[: -len(".bvh.gz")] for path in folder.glob("cmu_*.bvh.gz")) if folder else []


def cmu_clip_text(name: str) -> str:
    """The BVH text of clip ``name``."""
    return gzip.decompress((mocap_dir() / f"{name}.bvh.gz").read_bytes()).decode("ascii")


def write_cmu_clip(name: str, folder) -> Path:
    """Write clip ``name`` as ``folder/<name>.bvh``; returns its path."""
    path = Path(folder) / f"{name}.bvh"
    path.write_text(cmu_clip_text(name))
    return path


#: name, parent, offset
JOINTS = [
    ("Hips", None, (0.0, 95.0, 0.0)),
    ("Spine", "Hips", (0.0, 10.0, 0.0)),
    ("Chest", "Spine", (0.0, 15.0, 0.0)),
    ("Neck", "Chest", (0.0, 20.0, 0.0)),
    ("Head", "Neck", (0.0, 8.0, 1.0)),
    ("LeftShoulder", "Chest", (4.0, 17.0, 0.0)),
    ("LeftArm", "LeftShoulder", (12.0, 0.0, 0.0)),
    ("LeftForeArm", "LeftArm", (26.0, 0.0, 0.0)),
    ("LeftWrist", "LeftForeArm", (24.0, 0.0, 0.0)),
    ("RightShoulder", "Chest", (-4.0, 17.0, 0.0)),
    ("RightArm", "RightShoulder", (-12.0, 0.0, 0.0)),
    ("RightForeArm", "RightArm", (-26.0, 0.0, 0.0)),
    ("RightWrist", "RightForeArm", (-24.0, 0.0, 0.0)),
    ("LeftUpLeg", "Hips", (9.0, -5.0, 0.0)),
    ("LeftLeg", "LeftUpLeg", (0.0, -42.0, 0.0)),
    ("LeftFoot", "LeftLeg", (0.0, -42.0, 0.0)),
    ("RightUpLeg", "Hips", (-9.0, -5.0, 0.0)),
    ("RightLeg", "RightUpLeg", (0.0, -42.0, 0.0)),
    ("RightFoot", "RightLeg", (0.0, -42.0, 0.0)),
]


def hierarchy_lines() -> list[str]:
    """The ``HIERARCHY`` section of :data:`JOINTS` (channels ``Zrotation Xrotation Yrotation``; the root also
    translates), joints depth first in the order of :data:`JOINTS`."""
    lines = ["HIERARCHY"]

    def emit(index: int, depth: int) -> None:
        name, parent, offset = JOINTS[index]
        pad = "\t" * depth
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}\tOFFSET {offset[0]:.2f} {offset[1]:.2f} {offset[2]:.2f}")
        rotation = "Zrotation Xrotation Yrotation"
        lines.append(f"{pad}\tCHANNELS {'6 Xposition Yposition Zposition ' if parent is None else '3 '}{rotation}")
        children = [i for i, (_, p, _) in enumerate(JOINTS) if p == name]
        for child in children:
            emit(child, depth + 1)
        if not children:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET 0.00 -5.00 0.00", f"{pad}\t}}"])
        lines.append(pad + "}")

    emit(0, 0)
    return lines


def mocap_bvh(frames: int = 455, frame_time: float = 1.0 / 30.0, seed: int = 16) -> str:
    """The text of the BVH file (channels ``Zrotation Xrotation Yrotation``; the root also translates)."""
    rng = np.random.default_rng(seed)
    time = np.arange(frames) * frame_time
    lines = hierarchy_lines()
    columns = [np.zeros(frames), 95.0 + 2.0 * np.sin(2 * np.pi * time), 110.0 * time]
    kernel = np.hanning(9) / np.hanning(9).sum()
    for name, _, _ in JOINTS:
        for _axis in range(3):
            amplitude = rng.uniform(3.0, 25.0)
            angle = np.zeros(frames)
            for _ in range(3):
                angle += amplitude / 3 * np.sin(2 * np.pi * rng.uniform(0.1, 1.2) * time + rng.uniform(0, 2 * np.pi))
            angle += np.convolve(rng.normal(0.0, 1.5, frames), kernel, mode="same")
            if name.endswith("Wrist"):  # quick flicks: 40-70° in a few frames
                for start in rng.choice(frames - 12, 6, replace=False):
                    rise = rng.uniform(40.0, 70.0) * rng.choice([-1.0, 1.0])
                    angle[start:] += rise * np.clip((np.arange(frames - start)) / rng.integers(3, 8), 0, 1)
            columns.append(angle)
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {frame_time:.7f}"]
    table = np.column_stack(columns)
    lines += [" ".join(f"{value:.4f}" for value in row) for row in table]
    return "\n".join(lines) + "\n"


def one_joint_bvh(moving: str = "LeftForeArm", speed: float = 45.0, frames: int = 51, frame_time: float = 0.04, bend: tuple[str, int, float] | None = None) -> str:
    """The 19 joints of :data:`JOINTS`, all still except ``moving``, which turns about its x axis at
    ``speed`` °/s (its ``Xrotation`` channel is ``speed * t``). ``bend = (joint, frame, degrees)`` adds
    ``degrees`` to that joint's ``Xrotation`` at that frame: a rotation by exactly that angle.
    """
    time = np.arange(frames) * frame_time
    columns = [np.zeros(frames), np.full(frames, 95.0), np.zeros(frames)]
    for name, _, _ in JOINTS:
        x = speed * time if name == moving else np.zeros(frames)
        if bend is not None and bend[0] == name:
            x = x.copy()
            x[bend[1]] += bend[2]
        columns += [np.zeros(frames), x, np.zeros(frames)]
    lines = hierarchy_lines() + ["MOTION", f"Frames: {frames}", f"Frame Time: {frame_time:.7f}"]
    lines += [" ".join(f"{value:.6f}" for value in row) for row in np.column_stack(columns)]
    return "\n".join(lines) + "\n"


def five_keys_csv() -> str:
    """A 5-key rotation clip with uneven spacing (the other end: a handful of keys)."""
    rows = ["time,w,x,y,z"]
    for t, (angle, axis) in zip((0.0, 0.4, 1.0, 1.3, 2.0),
                                ((0, (0, 0, 1)), (70, (0, 0, 1)), (120, (0, 1, 0)), (150, (1, 0, 0)), (200, (0, 0, 1)))):
        half = np.radians(angle) / 2
        axis = np.asarray(axis, dtype=float)
        w, (x, y, z) = np.cos(half), np.sin(half) * axis
        rows.append(f"{t},{w:.12f},{x:.12f},{y:.12f},{z:.12f}")
    return "\n".join(rows) + "\n"
