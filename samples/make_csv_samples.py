"""Write the CSV keyframe samples: walk_cycle.csv, spinning_top.csv and rig.csv.

Run from anywhere (``python samples/make_csv_samples.py``); the files are
written beside this script and are the same bytes on every run. Only numpy
is used (not quatanim), so the samples do not depend on the code they test.

Each sample is an analytic motion sampled at hand-picked, irregular key
times, written as unit quaternions ``(w, x, y, z)`` (scalar first, Hamilton,
column vectors) with 6 decimals, as a typical exporter would. What each one
shows is described in ``samples/README.md``.
"""

from __future__ import annotations

import csv
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DECIMALS = 6


def axis_angle(axis, degrees):
    """Quaternions ``(cos(a/2), sin(a/2) n)`` for angles in degrees (array) about a fixed axis."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    half = np.deg2rad(np.asarray(degrees, dtype=float)) / 2.0
    return np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * axis], axis=-1)


def multiply(p, q):
    """Hamilton product ``p q`` of ``(..., 4)`` arrays."""
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def fmt(value: float) -> str:
    """``value`` with :data:`DECIMALS` decimals, trailing zeros dropped (``0.5``, ``1.0``, never ``-0.0``)."""
    text = f"{value:.{DECIMALS}f}".rstrip("0")
    text = text + "0" if text.endswith(".") else text
    return "0.0" if float(text) == 0 else text


def write(name: str, header, rows) -> None:
    with open(os.path.join(HERE, name), "w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream, lineterminator="\n")
        writer.writerow(header)
        for row in rows:
            writer.writerow([cell if isinstance(cell, str) else fmt(cell) for cell in row])


def walk_cycle() -> None:
    """A hip joint through one 1.1 s walk cycle, keyed at irregular times; the last key repeats the first."""
    period = 1.1
    times = np.array([0.0, 0.14, 0.26, 0.47, 0.55, 0.69, 0.83, 0.95, 1.1])
    phase = 2.0 * np.pi * times / period
    flexion = 28.0 * np.sin(phase)  # swing forward and back, about x
    abduction = 5.0 * np.sin(2.0 * phase + 0.6)  # side to side twice per cycle, about z
    twist = 7.0 * np.cos(phase)  # turn of the pelvis, about y
    quats = multiply(multiply(axis_angle([0, 1, 0], twist), axis_angle([0, 0, 1], abduction)),
                     axis_angle([1, 0, 0], flexion))
    quats[-1] = quats[0]  # the cycle closes exactly
    write("walk_cycle.csv", ["time", "w", "x", "y", "z"], [[t, *q] for t, q in zip(times, quats)])


def spinning_top() -> None:
    """A top spinning at 540°/s about its tilted axis, which precesses slowly.

    Keys every 0.1 s (54° of spin) except two gaps of 0.4 s (216°). The
    quaternions follow the spin continuously, ``q(θ) = (cos θ/2, sin θ/2 n)``
    without sign flips, so across the gaps consecutive keys have a negative
    dot product.
    """
    times = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.8, 0.9, 1.0, 1.1, 1.5, 1.6, 1.7, 1.8, 2.0])
    spin = 540.0 * times
    precession = 40.0 * times
    tilt = np.full_like(times, 15.0)
    quats = multiply(multiply(axis_angle([0, 0, 1], precession), axis_angle([1, 0, 0], tilt)),
                     axis_angle([0, 0, 1], spin))
    write("spinning_top.csv", ["time", "w", "x", "y", "z"], [[t, *q] for t, q in zip(times, quats)])


def rig() -> None:
    """Four nodes of a character rig over 2 s, each keyed at its own times, rows in time order."""
    nodes = {
        # node: key times
        "root": np.array([0.0, 0.5, 1.0, 1.5, 2.0]),
        "spine": np.array([0.0, 0.3, 0.7, 1.2, 1.6, 2.0]),
        "chest": np.array([0.0, 0.4, 0.9, 1.3, 2.0]),
        "head": np.array([0.0, 0.25, 0.6, 0.8, 1.1, 1.45, 1.75, 2.0]),
    }
    rows = []
    for node, times in nodes.items():
        phase = 2.0 * np.pi * times / 2.0
        ones = np.ones_like(times)
        if node == "root":  # walks forward along z, yaws a little, bobs up and down
            quats = axis_angle([0, 1, 0], 8.0 * np.sin(phase))
            translation = np.stack([0.02 * np.sin(phase), 0.95 + 0.03 * np.cos(2 * phase), 0.7 * times], axis=-1)
            scale = np.stack([ones, ones, ones], axis=-1)
        elif node == "spine":  # twists and leans
            quats = multiply(axis_angle([0, 1, 0], -12.0 * np.sin(phase)), axis_angle([1, 0, 0], 6.0 + 3.0 * np.cos(phase)))
            translation = np.stack([0 * ones, 0.1 * ones, 0 * ones], axis=-1)
            scale = np.stack([ones, ones, ones], axis=-1)
        elif node == "chest":  # breathes: scale in x and z
            quats = axis_angle([1, 0, 0], -4.0 * np.sin(phase))
            translation = np.stack([0 * ones, 0.25 * ones, 0 * ones], axis=-1)
            breath = 1.0 + 0.04 * np.sin(2 * phase) ** 2
            scale = np.stack([breath, ones, breath], axis=-1)
        else:  # head looks left and right and nods
            quats = multiply(axis_angle([0, 1, 0], 35.0 * np.sin(phase)), axis_angle([1, 0, 0], 10.0 * np.sin(3 * phase)))
            translation = np.stack([0 * ones, 0.3 * ones, 0.02 * ones], axis=-1)
            scale = np.stack([ones, ones, ones], axis=-1)
        for k, t in enumerate(times):
            rows.append((t, list(nodes).index(node), [node, t, *quats[k], *translation[k], *scale[k]]))
    rows.sort(key=lambda item: (item[0], item[1]))
    header = ["node", "time", "w", "x", "y", "z", "tx", "ty", "tz", "sx", "sy", "sz"]
    write("rig.csv", header, [row for _, _, row in rows])


if __name__ == "__main__":
    walk_cycle()
    spinning_top()
    rig()
