"""Draw the manual's pictures of a whole skeleton: docs/images/overview.png and docs/images/diff_overview.png.

``make samples`` runs it (``python samples/make_images.py``). The input is the capture-like clip of the
plot tests (``tests/mocap_sample.py``: 19 joints, 455 frames at 30 fps, deterministic; the wrists add
quick flicks), written to a temporary folder as ``capture.bvh``. The pictures are what these commands
draw (run through ``python -m quatanim``, exactly as the manual shows them, docs/guides/pictures.md):

    quatanim plot capture.bvh -o overview.png
    quatanim resample capture.bvh --fps 10 -o capture10.glb
    quatanim diff capture.bvh capture10.glb --tolerance 2deg --plot diff_overview.png

(the gate fails, exit status 1: at 10 fps the wrists' flicks are lost). Each PNG is then stored with a
256-colour palette (Pillow, which matplotlib installs), which keeps it under 150 kB and looks the same.
Needs matplotlib (``pip install 'quatanim[plot]'``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
IMAGES = os.path.join(ROOT, "docs", "images")
#: Largest size of a picture of the manual (bytes).
MAX_BYTES = 150_000


def quatanim(*args: str, expect=(0,)) -> None:
    done = subprocess.run([sys.executable, "-m", "quatanim", *args], capture_output=True, text=True)
    if done.returncode not in expect:
        raise SystemExit(f"quatanim {' '.join(args)} exited with {done.returncode}:\n{done.stderr}")


def palette(path: str) -> None:
    """Store ``path`` with a 256-colour palette (no dithering: flat colours stay flat)."""
    from PIL import Image

    with Image.open(path) as image:
        quantized = image.convert("RGB").quantize(colors=256, method=Image.Quantize.MEDIANCUT,
                                                  dither=Image.Dither.NONE)
    quantized.save(path, optimize=True)
    size = os.path.getsize(path)
    if size > MAX_BYTES:
        raise SystemExit(f"{path} is {size:,} bytes; expected at most {MAX_BYTES:,} for the README")


def main() -> None:
    sys.path.insert(0, os.path.join(ROOT, "tests"))
    from mocap_sample import mocap_bvh

    os.makedirs(IMAGES, exist_ok=True)
    overview = os.path.join(IMAGES, "overview.png")
    difference = os.path.join(IMAGES, "diff_overview.png")
    with tempfile.TemporaryDirectory(prefix="quatanim-images-") as folder:
        capture = os.path.join(folder, "capture.bvh")
        low = os.path.join(folder, "capture10.glb")
        with open(capture, "w") as out:
            out.write(mocap_bvh())
        for path in (overview, difference):
            if os.path.exists(path):
                os.remove(path)
        quatanim("plot", capture, "-o", overview)
        quatanim("resample", capture, "--fps", "10", "-o", low, "-q")
        quatanim("diff", capture, low, "--tolerance", "2deg", "--plot", difference, "-q", expect=(1,))
    for path in (overview, difference):
        palette(path)
        print(f"wrote {os.path.relpath(path, ROOT)} ({os.path.getsize(path) / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
