"""Python side of ``tests/three_skin.mjs``: every vertex of every mesh as three.js r187 draws it (test-only).

:func:`three_vertices` runs the node script on a glTF/GLB and returns, per animation, per mesh node,
the vertices ``(T, V, 3)`` (world space; a mesh's primitives concatenated in primitive order, as
:mod:`quatanim.io.gltf.meshes` numbers them). Skips the test when node or three is missing
(``three_node.require_three``: locally skip, in CI fail).
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from three_node import require_three

SCRIPT = Path(__file__).resolve().parent / "three_skin.mjs"


def three_vertices(path, times_per_animation) -> list[dict[int, np.ndarray]]:
    """Per animation (``times_per_animation[a]``, seconds), ``{mesh node index: (T, V, 3)}`` from three.js."""
    require_three()
    times = [[float(t) for t in np.asarray(ts).ravel()] for ts in times_per_animation]
    with tempfile.TemporaryDirectory() as folder:
        wanted, out = os.path.join(folder, "times.json"), os.path.join(folder, "out.bin")
        with open(wanted, "w") as stream:
            json.dump({"animations": times}, stream)
        done = subprocess.run(["node", str(SCRIPT), str(path), wanted, out], capture_output=True, text=True,
                              timeout=600)
        if done.returncode:
            raise RuntimeError(f"three_skin.mjs failed on {path}: {done.stderr[-2000:]}")
        data = Path(out).read_bytes()
    (length,) = struct.unpack_from("<I", data)
    header = json.loads(data[4:4 + length])
    values = np.frombuffer(data, dtype="<f8", offset=4 + length)
    meshes = header["meshes"]
    per_time = sum(m["count"] for m in meshes) * 3
    found, position = [], 0
    for ts in times:
        block = values[position:position + per_time * len(ts)].reshape(len(ts), per_time)
        position += per_time * len(ts)
        by_node: dict[int, list[np.ndarray]] = {}
        column = 0
        for mesh in meshes:
            width = mesh["count"] * 3
            by_node.setdefault(mesh["node"], []).append(block[:, column:column + width].reshape(len(ts), -1, 3))
            column += width
        found.append({node: np.concatenate(parts, axis=1) for node, parts in by_node.items()})
    return found
