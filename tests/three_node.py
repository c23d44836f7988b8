"""three.js itself (the ``three`` npm package pinned in ``tests/validator``, r187) playing glTF files, for tests.

The oracle of quatanim's ``three`` player (``quatanim.skeleton``, ``player="three"``):
:func:`world_matrices` runs ``tests/three_player.mjs``, which parses the file with three's
``GLTFLoader`` (meshopt views through meshoptimizer's ``MeshoptDecoder``), plays an animation
with an ``AnimationMixer`` (the clip's action at weight 1, ``mixer.setTime(t)``) and returns every
node's ``matrixWorld`` after ``scene.updateMatrixWorld(true)``. Nodes are matched by their glTF
index (three renames them: ``PropertyBinding.sanitizeNodeName``), then named by the caller's names.

One node process serves many files and times (:func:`play_many`): starting node and importing three
dominate a call. When node, three or meshoptimizer is missing the calling test skips locally with the
reason and fails under CI (``CI`` set), as :mod:`meshopt_node` does.

    worlds = world_matrices("samples/rig.glb", [0.0, 0.5])   # {"hip": (2, 4, 4), ...}
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess

import numpy as np

from gltf_validator import VALIDATOR_DIR, skip_or_fail

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "three_player.mjs")
PACKAGES = ("three", "meshoptimizer")


def missing_reason() -> str | None:
    """Why three.js cannot run here, or None when it can."""
    if shutil.which("node") is None:
        return "node is not installed (needed for three.js, the three player's oracle)"
    for package in PACKAGES:
        if not os.path.exists(os.path.join(VALIDATOR_DIR, "node_modules", package, "package.json")):
            return f"the {package} npm package is not installed; run `make test` (npm ci in tests/validator)"
    return None


def require_three() -> None:
    """Skip (locally) or fail (in CI) the calling test when three.js cannot run."""
    skip_or_fail(missing_reason(), "three.js")


def play_many(requests: list[tuple[str, int | None, np.ndarray]]) -> list[dict[int, np.ndarray]]:
    """World matrices as three.js plays them, in one node process.

    Parameters
    ----------
    requests : list of (path, animation, times)
        ``animation`` is the index in the file's ``animations`` (None: the rest pose).

    Returns
    -------
    list of dict int -> ndarray, shape (T, 4, 4)
        Per request, per glTF node index in the default scene, ``matrixWorld`` (column vectors).
    """
    require_three()
    files: dict[str, list[int]] = {}
    for k, (path, _, _) in enumerate(requests):
        files.setdefault(os.path.abspath(path), []).append(k)
    order = [k for ks in files.values() for k in ks]
    body = {"files": [{"path": path, "requests": [
        {"animation": requests[k][1], "times": [float(t) for t in np.asarray(requests[k][2]).reshape(-1)]}
        for k in ks]} for path, ks in files.items()]}
    done = subprocess.run(["node", SCRIPT], input=json.dumps(body).encode(), capture_output=True, timeout=600)
    if done.returncode != 0:
        raise RuntimeError(f"three.js (node {SCRIPT}) failed with status {done.returncode}: "
                           f"{done.stderr.decode(errors='replace')[-2000:]}")
    newline = done.stdout.index(b"\n")
    header = json.loads(done.stdout[:newline])
    offset = newline + 1
    answers: dict[int, dict[int, np.ndarray]] = {}
    ks_iter = iter(order)
    for (path, ks), file in zip(files.items(), header["files"]):
        if "error" in file:
            raise RuntimeError(f"three.js could not play {path}: {file['error']}")
        nodes = file["nodes"]
        for result in file["results"]:
            k = next(ks_iter)
            size = result["count"] * len(nodes) * 16 * 8
            flat = np.frombuffer(done.stdout, dtype="<f8", count=size // 8, offset=offset)
            offset += size
            # three's elements are column-major: reshaped row-major they are the transpose
            matrices = flat.reshape(result["count"], len(nodes), 4, 4).transpose(0, 1, 3, 2)
            answers[k] = {node: matrices[:, j] for j, node in enumerate(nodes)}
    return [answers[k] for k in range(len(requests))]


def world_matrices(path, times, animation: int | None = 0, names=None) -> dict[str, np.ndarray]:
    """``{node name: (T, 4, 4)}``: every node of the default scene, as three.js plays ``animation`` at ``times``.

    ``names`` (per node index) default to the file's node names (``node<i>`` when unnamed).
    """
    by_index, = play_many([(str(path), animation, np.asarray(times, dtype=float))])
    if names is None:
        names = node_names(path)
    return {names[i]: matrices for i, matrices in by_index.items()}


def node_names(path) -> list[str]:
    """The ``name`` of every node of a glTF file (``node<i>`` when it has none), read with json and struct."""
    with open(path, "rb") as handle:
        data = handle.read()
    if data[:4] == b"glTF":
        length = int.from_bytes(data[12:16], "little")
        document = json.loads(data[20:20 + length])
    else:
        document = json.loads(data)
    return [node.get("name") or f"node{i}" for i, node in enumerate(document.get("nodes", []))]
