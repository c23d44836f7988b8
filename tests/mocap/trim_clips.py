#!/usr/bin/env python
"""Make the CMU clips (``cmu_SS_TT.bvh.gz``) from a fetched copy of the source repository (README.md here).

Usage: ``python tests/mocap/trim_clips.py SOURCE_GIT_DIR --out FOLDER`` (then point
``QUATANIM_MOCAP_DIR`` at ``FOLDER``, or lay it as ``shared/mocap``).

``SOURCE_GIT_DIR`` is a clone (or bare git directory) of beemsoft/webxr-handtracking-playground at
commit :data:`SOURCE_COMMIT`. For every clip of :data:`CLIPS` the script reads
``public/shared/bvh/<subject>/<clip>_scaled.bvh`` at that commit with ``git show``, keeps the
``HIERARCHY`` block byte for byte, keeps the ``Frame Time`` line, and keeps the motion rows
``FIRST_FRAME .. FIRST_FRAME + FRAMES - 1`` (0-based, rows unchanged: same numbers, same text),
rewriting only the ``Frames:`` count. The result is gzip-compressed with mtime 0 (reproducible bytes).
"""

from __future__ import annotations

import argparse
import gzip
import subprocess
from pathlib import Path

SOURCE_REPOSITORY = "beemsoft/webxr-handtracking-playground"
SOURCE_COMMIT = "c75be0627feb6cd30ed1e269a7b4a32f26e99404"
#: 0-based motion row to start at (row 0 of the Daz-friendly release is its added T-pose; 1 s in at 120 fps).
FIRST_FRAME = 120
#: rows kept per clip: 3 s at the native 120 fps, both ends included (so that the clip ends on, or within
#: 1 ms of, a 30 fps frame: the 30 fps baseline then has no short last interval).
FRAMES = 361
#: CMU subject 60 (salsa, lead) and 61 (salsa, follow), trials 1-13 but 8 (over 4 MiB: not in the fetched
#: copy): 24 clips.
CLIPS = [f"{subject}_{trial:02d}" for subject in (60, 61) for trial in range(1, 14) if trial != 8]


def trim(text: str, first: int = FIRST_FRAME, frames: int = FRAMES) -> str:
    """The BVH ``text`` with only motion rows ``first .. first + frames - 1``."""
    head, motion = text.split("MOTION", 1)
    lines = motion.strip("\r\n").splitlines()
    count = next(line for line in lines if line.strip().startswith("Frames:"))
    frame_time = next(line for line in lines if line.strip().startswith("Frame Time:"))
    rows = [line for line in lines[lines.index(frame_time) + 1:] if line.strip()]
    declared = int(count.split(":")[1])
    if declared != len(rows):
        raise ValueError(f"{declared} frames declared, {len(rows)} rows")
    if first + frames > len(rows):
        raise ValueError(f"only {len(rows)} rows; cannot keep {first}..{first + frames - 1}")
    kept = rows[first:first + frames]
    return head + "MOTION\n" + f"Frames: {len(kept)}\n" + frame_time.strip() + "\n" + "\n".join(kept) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", help="git directory of the fetched source repository")
    parser.add_argument("--out", required=True, help="folder to write cmu_*.bvh.gz into")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for clip in CLIPS:
        subject = clip.split("_")[0]
        blob = f"{SOURCE_COMMIT}:public/shared/bvh/{subject}/{clip}_scaled.bvh"
        text = subprocess.run(["git", "--git-dir" if Path(args.source, "HEAD").exists() else "-C", args.source,
                               "show", blob], check=True, capture_output=True).stdout.decode("ascii")
        data = trim(text).encode("ascii")
        (out / f"cmu_{clip}.bvh.gz").write_bytes(gzip.compress(data, compresslevel=9, mtime=0))
        print(f"cmu_{clip}.bvh.gz  {len(data):,} bytes of BVH")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
