"""Where the Khronos glTF sample assets are for the tests and ``make bench`` (laid in ``shared/khronos``).

:func:`khronos_dir` is ``$QUATANIM_KHRONOS_DIR``, else the first ``shared/khronos`` beside the
repository or above it (``../shared/khronos`` from the root); :func:`khronos` the path of one embedded
``.gltf``, skipping the test with the reason when it is absent.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VARIABLE = "QUATANIM_KHRONOS_DIR"


def khronos_dir() -> Path | None:
    if os.environ.get(VARIABLE):
        return Path(os.environ[VARIABLE])
    for parent in ROOT.parents:
        if (parent / "shared" / "khronos").is_dir():
            return parent / "shared" / "khronos"
    return None


def khronos_path(name: str) -> Path | None:
    """``<name>.gltf`` in :func:`khronos_dir`, or None."""
    folder = khronos_dir()
    path = None if folder is None else folder / f"{name}.gltf"
    return path if path is not None and path.exists() else None


def khronos(name: str) -> Path:
    """``<name>.gltf``, or skip the calling test."""
    import pytest

    path = khronos_path(name)
    if path is None:
        pytest.skip(f"the Khronos sample {name}.gltf is not in ../shared/khronos (or ${VARIABLE})")
    return path
