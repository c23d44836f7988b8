"""EXT_meshopt_compression decoding and encoding (issue 14): quatanim's NumPy codec vs meshoptimizer's C++.

A rotation view of 200,000 keys (``full``; 20,000 with ``tiny``) stored for the QUATERNION filter
(normalized SHORT, 8-byte elements), compressed by meshoptimizer, is decoded by
``quatanim.io.gltf.meshopt`` and by the ``meshopt`` PyPI binding, in the same run, median of a few
runs each; encoding likewise. The ratio is what the manual (docs/performance.md) quotes to explain the choice of a NumPy
decoder. Run alone: ``python tests/bench/bench_meshopt.py [--size tiny]``.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np


def _view(keys: int) -> np.ndarray:
    from quatanim.io.gltf import meshopt as codec

    t = np.linspace(0.0, keys / 60.0, keys)
    rng = np.random.default_rng(14)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = 1.5 * np.sin(t * 0.7) + 0.01 * rng.normal(size=keys)
    xyzw = np.concatenate([np.sin(angle / 2)[:, None] * axis, np.cos(angle / 2)[:, None]], axis=1)
    return codec.filter_quaternions(xyzw, 16).view(np.uint8).reshape(keys, 8)


def _median(function, runs: int) -> float:
    times = []
    for _ in range(runs):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def measure(size: str = "full", runs: int = 5) -> dict:
    """Times (seconds) of decoding and encoding one view with each implementation."""
    from quatanim.io.gltf import meshopt as codec

    keys = 200_000 if size == "full" else 20_000
    data = _view(keys)
    result = {"keys": keys, "raw_bytes": int(data.nbytes)}
    try:
        import meshopt
    except ImportError:
        meshopt = None
    encoded = codec.encode_attributes(data)
    result["encoded_bytes"] = len(encoded)
    result["numpy_decode_s"] = _median(lambda: codec.decode_attributes(encoded, keys, 8), runs)
    result["numpy_encode_s"] = _median(lambda: codec.encode_attributes(data), max(1, runs // 2))
    if meshopt is not None:
        result["meshopt_decode_s"] = _median(lambda: meshopt.decode_vertex_buffer(encoded, keys, 8), runs)
        result["meshopt_encode_s"] = _median(lambda: meshopt.encode_vertex_buffer_level(data, 0, version=0), runs)
    return result


def describe(result: dict) -> list[str]:
    """Lines for the bench report."""
    lines = [f"meshopt ATTRIBUTES, {result['keys']} rotation keys ({result['raw_bytes'] / 1e6:.2g} MB -> "
             f"{result['encoded_bytes'] / 1e6:.2g} MB):"]
    for what in ("decode", "encode"):
        ours = result[f"numpy_{what}_s"]
        line = f"  {what}: quatanim (NumPy) {ours * 1e3:.1f} ms ({result['raw_bytes'] / ours / 1e6:.3g} MB/s)"
        peer = result.get(f"meshopt_{what}_s")
        if peer:
            line += f", meshoptimizer (meshopt binding, C++) {peer * 1e3:.2f} ms: {ours / peer:.0f}x slower"
        lines.append(line)
    return lines


if __name__ == "__main__":
    print("\n".join(describe(measure("tiny" if "tiny" in sys.argv else "full"))))
