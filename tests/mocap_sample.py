"""A dense, capture-like BVH for the plot and diff tests: 19 joints, 455 frames at 30 fps.

Deterministic (seeded). Each joint turns by a few slow sines plus smoothed noise, as captured
motion does; the wrists add quick flicks (steep rises of the angular speed), the kind of data on
which a plot made for a handful of keys turns into a black band.
"""

from __future__ import annotations

import numpy as np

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
