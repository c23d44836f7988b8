"""The npm peer tools pinned in ``tests/validator`` (gltfpack, glTF-Transform's CLI) for tests.

``make test`` installs them with ``npm ci`` beside the Khronos validator. :func:`node_tool`
returns a command's path; when it is missing the calling test skips locally and fails in CI,
as :func:`gltf_validator.require_validator` does.
"""

from __future__ import annotations

import os
import shutil

from gltf_validator import VALIDATOR_DIR, skip_or_fail

BIN_DIR = os.path.join(VALIDATOR_DIR, "node_modules", ".bin")


def node_tool(name: str) -> str:
    """Path of the npm command ``name`` (``gltfpack``, ``gltf-transform``), or skip/fail the test."""
    path = os.path.join(BIN_DIR, name)
    reason = None
    if shutil.which("node") is None:
        reason = f"node is not installed (needed for {name})"
    elif not os.path.exists(path):
        reason = f"{name} is not installed; run `make test` (npm ci in tests/validator)"
    skip_or_fail(reason, name)
    return path
