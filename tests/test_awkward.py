"""Valid but awkward inputs that must work (hardening issue), and resource limits.

CRLF line ends, a UTF-8 byte-order mark, quoted headers, extra unknown columns (ignored with a
warning), a million keys, keys exactly 180° apart, keys with |q| slightly off 1, a single
keyframe, identical consecutive keys; glTF with several scenes, animations targeting nodes in
other scenes, nodes animated by more than one animation. Then memory: a large CSV is read
holding at most a small multiple of its size (tracemalloc on 20 MB; 1 GB with ``--slow``).

Outputs are reopened independently (numpy for CSV, our own GLB parser for glTF) and compared
with closed forms: all rotations here are about one axis, where slerp is linear in the angle.
"""

from __future__ import annotations

import base64
import json
import math
import os
import resource
import struct
import subprocess
import sys
import time
import tracemalloc

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))

#: Key times and angles about z (degrees) of the reference keyframes.
TIMES = [0.0, 0.5, 1.0, 1.5]
ANGLES = [0.0, 40.0, 90.0, 120.0]


def about_z(degrees) -> np.ndarray:
    half = np.radians(np.asarray(degrees, dtype=np.float64)) / 2
    zero = np.zeros_like(half)
    return np.stack([np.cos(half), zero, zero, np.sin(half)], axis=-1)


def keyframe_csv(header="time,w,x,y,z", newline="\n", extra=None) -> str:
    rows = [header]
    for t, q in zip(TIMES, about_z(ANGLES)):
        cells = [repr(t)] + [repr(float(v)) for v in q]
        if extra is not None:
            cells.append(extra)
        rows.append(",".join(cells))
    return newline.join(rows) + newline


def read_csv_output(path) -> tuple[list[str], np.ndarray]:
    with open(path, encoding="utf-8") as stream:
        header = stream.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def same_rotation(a, b, atol=1e-12) -> bool:
    """q and -q are the same rotation."""
    a, b = np.asarray(a), np.asarray(b)
    return bool(np.all(np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1)) <= atol))


def resample(run_cli, tmp_path, data: bytes, *options, name="keys.csv", output="out.csv", fps="4"):
    source = tmp_path / name
    source.write_bytes(data)
    result = run_cli(["resample", name, "--fps", fps, *options, "-o", output], cwd=tmp_path)
    assert result.exception is None and "Traceback" not in result.stderr, result.stderr
    return result, tmp_path / output


# --- the reference and its variants ---------------------------------------------------------------


def test_reference_matches_closed_form(run_cli, tmp_path):
    result, out = resample(run_cli, tmp_path, keyframe_csv().encode())
    assert (result.status, result.stderr) == (0, "")
    header, values = read_csv_output(out)
    assert header == ["time", "w", "x", "y", "z"]
    frames = np.arange(7) / 4
    np.testing.assert_allclose(values[:, 0], frames, rtol=0, atol=1e-15)
    angles = np.interp(frames, TIMES, ANGLES)
    assert same_rotation(values[:, 1:], about_z(angles))


VARIANTS = {
    "crlf": lambda: keyframe_csv(newline="\r\n").encode(),
    "utf8_bom": lambda: b"\xef\xbb\xbf" + keyframe_csv().encode(),
    "quoted_header": lambda: keyframe_csv(header='"time","w","x","y","z"').encode(),
    "bom_crlf_quoted": lambda: b"\xef\xbb\xbf" + keyframe_csv(header='"time","w","x","y","z"', newline="\r\n").encode(),
    "header_case_and_spaces": lambda: keyframe_csv(header="Time , W,X ,y,  Z").encode(),
    "columns_reordered": lambda: _reordered(),
    "no_final_newline": lambda: keyframe_csv().rstrip("\n").encode(),
    "blank_lines": lambda: keyframe_csv().replace("\n", "\n\n").encode(),
}


def _reordered() -> bytes:
    lines = keyframe_csv().splitlines()
    out = []
    for line in lines:
        t, w, x, y, z = line.split(",")
        out.append(",".join([z, y, x, w, t]))
    return ("\n".join(out) + "\n").encode()


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_csv_variants_give_the_reference_output(run_cli, tmp_path, variant):
    reference_dir = tmp_path / "reference"
    reference_dir.mkdir()
    _, reference = resample(run_cli, reference_dir, keyframe_csv().encode())
    result, out = resample(run_cli, tmp_path, VARIANTS[variant]())
    assert (result.status, result.stderr) == (0, "")
    if variant == "columns_reordered":
        _, a = read_csv_output(reference)
        header, b = read_csv_output(out)
        assert header == ["time", "w", "x", "y", "z"]
        np.testing.assert_array_equal(a, b)
    else:
        assert out.read_bytes() == reference.read_bytes()


def test_extra_unknown_columns_ignored_with_a_warning(run_cli, tmp_path):
    reference_dir = tmp_path / "reference"
    reference_dir.mkdir()
    _, reference = resample(run_cli, reference_dir, keyframe_csv().encode())
    data = keyframe_csv(header="time,w,x,y,z,comment", extra="hello").encode()
    result, out = resample(run_cli, tmp_path, data)
    assert result.status == 0
    assert len(result.stderr_lines) == 1
    assert result.stderr_lines[0].startswith("Warning: keys.csv:1: ") and "'comment'" in result.stderr_lines[0]
    assert out.read_bytes() == reference.read_bytes()

    quiet, _ = resample(run_cli, tmp_path, data, "-q", output="quiet.csv")
    assert (quiet.status, quiet.stderr) == (0, "")
    strict, _ = resample(run_cli, tmp_path, data, "--strict", output="strict.csv")
    assert strict.status == 1
    assert len(strict.stderr_lines) == 1 and strict.stderr_lines[0].startswith("Error: keys.csv:1: ")
    assert not (tmp_path / "strict.csv").exists()


# --- awkward key values --------------------------------------------------------------------------


def write_keys(times, quats) -> bytes:
    rows = ["time,w,x,y,z"] + [",".join(repr(float(v)) for v in [t, *q]) for t, q in zip(times, quats)]
    return ("\n".join(rows) + "\n").encode()


@pytest.mark.parametrize("method", ["slerp", "squad"])
def test_keys_exactly_180_degrees_apart(run_cli, tmp_path, method):
    """A stated, deterministic direction, and a warning (LongArcWarning) saying a choice was made.

    quatanim.curves.Slerp documents the rule: keys are made hemisphere-consistent (each key's
    sign gives a non-negative dot product with the previous one); at exactly 180° (dot 0) the
    arc is the one the stored signs give. Here (1,0,0,0) -> (0,0,0,1) turns +90° about +z at
    the middle, and (1,0,0,0) -> (0,0,0,-1) turns -90°.
    """
    for sign, name in ((1.0, "plus"), (-1.0, "minus")):
        data = write_keys([0.0, 1.0], [[1, 0, 0, 0], [0, 0, 0, sign]])
        outputs = []
        for attempt in range(2):
            result, out = resample(run_cli, tmp_path, data, "--method", method, name=f"{name}.csv",
                                   output=f"{name}{attempt}.csv", fps="2")
            assert result.status == 0, result.stderr
            warnings = [line for line in result.stderr_lines if line.startswith("Warning: ")]
            assert any("180" in line for line in warnings), (
                f"expected a warning that keys are 180° apart (LongArcWarning), got {result.stderr_lines}"
            )
            outputs.append(out.read_bytes())
        assert outputs[0] == outputs[1], "the direction must be deterministic"
        _, values = read_csv_output(tmp_path / f"{name}0.csv")
        middle = values[1, 1:]
        assert same_rotation(middle, about_z(90.0 * sign), atol=1e-12)


def test_keys_slightly_off_unit_are_renormalised_with_a_warning(run_cli, tmp_path):
    quats = about_z(ANGLES) * np.array([1.0, 1.002, 1.0, 0.999])[:, None]
    result, out = resample(run_cli, tmp_path, write_keys(TIMES, quats), fps="2")
    assert result.status == 0
    assert len(result.stderr_lines) == 1 and result.stderr_lines[0].startswith("Warning: keys.csv:")
    _, values = read_csv_output(out)
    np.testing.assert_allclose(np.linalg.norm(values[:, 1:], axis=1), 1.0, rtol=0, atol=1e-15)
    assert same_rotation(values[:, 1:], about_z(ANGLES))


@pytest.mark.parametrize("scale", [1e200, 1e300])
def test_keys_far_from_unit_but_finite_are_renormalised(run_cli, tmp_path, scale):
    """|q|² overflows float64 though |q| does not: still the same rotation, renormalised with a warning."""
    quats = about_z(ANGLES)
    quats[2] *= scale
    result, out = resample(run_cli, tmp_path, write_keys(TIMES, quats), fps="2")
    assert result.status == 0, result.stderr
    assert [line.startswith("Warning: keys.csv:") for line in result.stderr_lines] == [True]
    assert "internal" not in result.stderr and "inf" not in result.stderr
    _, values = read_csv_output(out)
    assert same_rotation(values[:, 1:], about_z(ANGLES))


@pytest.mark.parametrize("method", ["slerp", "squad", "step"])
def test_extreme_finite_translations(run_cli, tmp_path, method):
    """Translations of ±1e308 are finite float64: interpolating them must not overflow to NaN.

    (a + u (b - a) overflows for a = 1e308, b = -1e308; a (1 - u) + b u does not.)
    """
    data = b"time,w,x,y,z,tx,ty,tz\n0,1,0,0,0,1e308,0,0\n1,1,0,0,0,-1e308,0,0\n"
    result, out = resample(run_cli, tmp_path, data, "--method", method, fps="4")
    assert "internal warning" not in result.stderr, result.stderr
    assert result.status == 0, result.stderr
    _, values = read_csv_output(out)
    assert np.all(np.isfinite(values))
    if method == "slerp":
        np.testing.assert_allclose(values[:, 5], 1e308 * (1 - 2 * np.arange(5) / 4), rtol=1e-12, atol=1e295)


def test_translation_too_large_for_glb(run_cli, tmp_path):
    """float64 values beyond float32 cannot go into a glTF accessor: a clear error, no numpy warning."""
    data = b"time,w,x,y,z,tx,ty,tz\n0,1,0,0,0,1e300,0,0\n1,1,0,0,0,0,0,0\n"
    result, out = resample(run_cli, tmp_path, data, fps="4", output="out.glb")
    assert result.status == 1
    assert "internal warning" not in result.stderr, result.stderr
    assert len(result.stderr_lines) == 1 and result.stderr_lines[0].startswith("Error: keys.csv")
    assert not out.exists()


def test_keys_within_print_precision_of_unit_are_silent(run_cli, tmp_path):
    quats = np.round(about_z(ANGLES), 6)
    result, _ = resample(run_cli, tmp_path, write_keys(TIMES, quats), fps="2")
    assert (result.status, result.stderr) == (0, "")


@pytest.mark.parametrize("method", ["auto", "slerp", "squad", "step"])
def test_single_keyframe(run_cli, tmp_path, method):
    key = about_z(33.0)
    result, out = resample(run_cli, tmp_path, write_keys([0.25], [key]), "--method", method, fps="30")
    assert result.status == 0, result.stderr
    _, values = read_csv_output(out)
    assert values.shape == (1, 5)
    assert values[0, 0] == 0.25 and same_rotation(values[0, 1:], key)

    ranged, out = resample(run_cli, tmp_path, write_keys([0.25], [key]), "--method", method, "--start", "0",
                           "--end", "1", fps="10", output="ranged.csv")
    assert ranged.status == 0, ranged.stderr
    _, values = read_csv_output(out)
    np.testing.assert_allclose(values[:, 0], np.arange(11) / 10, atol=1e-15)
    assert same_rotation(values[:, 1:], np.broadcast_to(key, (11, 4)))


@pytest.mark.parametrize("method", ["slerp", "squad", "step"])
def test_identical_consecutive_keys(run_cli, tmp_path, method):
    """No NaN, unit length, exact at the keys; slerp and step hold the repeated key between them.

    (Squad need not: its C1 tangents at the repeated keys come from the neighbours, so the curve
    may move between two identical keys, as any C1 spline through them does.)
    """
    key = about_z(-71.0)
    quats = np.array([about_z(0.0), key, key, key, about_z(10.0)])
    result, out = resample(run_cli, tmp_path, write_keys([0, 1, 2, 3, 4], quats), "--method", method, fps="8")
    assert (result.status, result.stderr) == (0, "")
    _, values = read_csv_output(out)
    assert np.all(np.isfinite(values))
    np.testing.assert_allclose(np.linalg.norm(values[:, 1:], axis=1), 1.0, atol=1e-12)
    at_keys = values[::8]
    assert same_rotation(at_keys[:, 1:], quats, atol=1e-12)
    if method != "squad":
        held = (values[:, 0] >= 1) & (values[:, 0] <= 3)
        assert same_rotation(values[held, 1:], np.broadcast_to(key, (int(held.sum()), 4)), atol=1e-12)


def test_a_million_keys(run_cli, tmp_path):
    """One track of 1,000,000 keys (1000 s at 1 kHz, a spin repeating each second) at 10 fps."""
    count = 1_000_000
    period = 1000
    cycle = about_z(360.0 * np.arange(period) / period)
    suffixes = [",".join(repr(float(v)) for v in q) for q in cycle]
    times = (np.arange(count) / 1000.0).tolist()
    path = tmp_path / "million.csv"
    with open(path, "w") as stream:
        stream.write("time,w,x,y,z\n")
        stream.writelines(f"{t!r},{suffixes[k % period]}\n" for k, t in enumerate(times))
    start = time.perf_counter()
    result = run_cli(["resample", "million.csv", "--fps", "10", "-o", "out.csv"], cwd=tmp_path)
    elapsed = time.perf_counter() - start
    assert (result.status, result.stderr) == (0, ""), result.stderr
    _, values = read_csv_output(tmp_path / "out.csv")
    assert values.shape == (10_001, 5)  # frames j/10 for j = 0 … 9999, then the last key time 999.999
    frames = values[:-1, 0]
    np.testing.assert_array_equal(frames, np.arange(values.shape[0] - 1) / 10)
    expected = about_z(36.0 * (np.arange(values.shape[0] - 1) % 10))
    assert same_rotation(values[:-1, 1:], expected, atol=1e-12)
    print(f"\n1,000,000 keys resampled in {elapsed:.1f} s")
    assert elapsed < 120


# --- glTF: scenes, nodes outside them, several animations per node -------------------------------


def _pack(values) -> bytes:
    return np.asarray(values, dtype="<f4").tobytes()


def awkward_gltf() -> tuple[dict, dict]:
    """Two scenes, a node in the second scene only, a node in no scene, three animations.

    Returns (document, {(animation, node, path): (times, values in glTF order)}).
    """
    channels = {
        ("first", 1, "rotation"): ([0.0, 1.0, 2.0], [[0, 0, 0, 1], [0, 0, 0.38268343, 0.9238795], [0, 0, 0.70710677, 0.70710677]]),
        ("second", 0, "rotation"): ([0.0, 0.5], [[0, 0, 0, 1], [0.5, 0.5, 0.5, 0.5]]),
        ("second", 1, "rotation"): ([0.25, 0.75], [[0, 0, 0.70710677, 0.70710677], [0, 0, 0, 1]]),
        ("third", 2, "translation"): ([0.0, 1.0], [[0, 0, 0], [1, 2, 3]]),
        ("third", 1, "rotation"): ([0.0, 3.0], [[0, 0, 0, 1], [0, 0.70710677, 0, 0.70710677]]),
    }
    data, views, accessors, animations = b"", [], [], {}
    for (animation, node, path), (times, values) in channels.items():
        samplers_channels = animations.setdefault(animation, ([], []))
        for array, kind in ((times, "SCALAR"), (values, "VEC4" if path == "rotation" else "VEC3")):
            chunk = _pack(array)
            views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(chunk)})
            accessor = {"bufferView": len(views) - 1, "componentType": 5126, "count": len(array), "type": kind}
            if kind == "SCALAR":
                accessor.update(min=[min(times)], max=[max(times)])
            accessors.append(accessor)
            data += chunk
        samplers, chans = samplers_channels
        samplers.append({"input": len(accessors) - 2, "output": len(accessors) - 1, "interpolation": "LINEAR"})
        chans.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": path}})
    document = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"name": "main", "nodes": [0]}, {"name": "other", "nodes": [1]}],
        "nodes": [{"name": "in_main"}, {"name": "in_other"}, {"name": "in_none"}],
        "buffers": [{"byteLength": len(data),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
        "bufferViews": views,
        "accessors": accessors,
        "animations": [{"name": name, "samplers": s, "channels": c} for name, (s, c) in animations.items()],
    }
    return document, channels


def parse_glb(data: bytes) -> tuple[dict, bytes]:
    """An independent GLB reader: (JSON, BIN chunk)."""
    magic, version, length = struct.unpack_from("<III", data)
    assert (magic, version, length) == (0x46546C67, 2, len(data))
    json_length, json_type = struct.unpack_from("<II", data, 12)
    assert json_type == 0x4E4F534A
    document = json.loads(data[20:20 + json_length])
    offset = 20 + json_length
    binary = b""
    if offset < len(data):
        bin_length, bin_type = struct.unpack_from("<II", data, offset)
        assert bin_type == 0x004E4942
        binary = data[offset + 8: offset + 8 + bin_length]
    return document, binary


def read_accessor(document, binary, index) -> np.ndarray:
    accessor = document["accessors"][index]
    assert accessor["componentType"] == 5126 and "sparse" not in accessor
    view = document["bufferViews"][accessor["bufferView"]]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[accessor["type"]]
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    stride = view.get("byteStride", 4 * width)
    rows = [np.frombuffer(binary, "<f4", width, start + k * stride) for k in range(accessor["count"])]
    return np.array(rows, dtype=np.float64)


def test_gltf_scenes_other_scene_nodes_and_shared_nodes(run_cli, tmp_path):
    document, channels = awkward_gltf()
    (tmp_path / "awkward.gltf").write_text(json.dumps(document))
    result = run_cli(["resample", "awkward.gltf", "--fps", "4", "-o", "out.glb"], cwd=tmp_path)
    assert (result.status, result.stderr) == (0, ""), result.stderr
    out, binary = parse_glb((tmp_path / "out.glb").read_bytes())
    assert out["scenes"] == document["scenes"] and out["scene"] == 0
    assert [node.get("name") for node in out["nodes"]] == ["in_main", "in_other", "in_none"]
    assert [animation["name"] for animation in out["animations"]] == ["first", "second", "third"]
    seen = set()
    for animation in out["animations"]:
        grids = {sampler["input"] for sampler in animation["samplers"]}
        assert len(grids) == 1, "one frame grid per animation, stored once"
        for channel in animation["channels"]:
            key = (animation["name"], channel["target"]["node"], channel["target"]["path"])
            seen.add(key)
            sampler = animation["samplers"][channel["sampler"]]
            assert sampler.get("interpolation", "LINEAR") == "LINEAR"
            frames = read_accessor(out, binary, sampler["input"])[:, 0]
            values = read_accessor(out, binary, sampler["output"])
            times, keys = channels[key]
            first = min(t for (a, _, _), (ts, _) in channels.items() if a == animation["name"] for t in ts)
            np.testing.assert_allclose(frames, first + np.arange(len(frames)) / 4, atol=1e-6)
            for t, value in zip(times, np.asarray(keys, dtype=np.float64)):
                at = np.flatnonzero(np.abs(frames - t) < 1e-6)
                if at.size:  # the key falls on the frame grid: the frame holds the key
                    if key[2] == "rotation":
                        assert same_rotation(values[at[0]], value, atol=1e-6)
                    else:
                        np.testing.assert_allclose(values[at[0]], value, atol=1e-6)
    assert seen == set(channels)


def test_sample_with_a_node_in_several_animations(run_cli, tmp_path):
    source = os.path.join(os.path.dirname(HERE), "samples", "multi_animation.glb")
    result = run_cli(["resample", source, "--fps", "30", "-o", str(tmp_path / "out.glb")])
    assert (result.status, result.stderr) == (0, ""), result.stderr
    before, _ = parse_glb(open(source, "rb").read())
    after, _ = parse_glb((tmp_path / "out.glb").read_bytes())
    targets = lambda doc: sorted((a["name"], c["target"]["node"], c["target"]["path"])
                                 for a in doc["animations"] for c in a["channels"])
    assert targets(after) == targets(before)


# --- memory -------------------------------------------------------------------------------------

#: Memory of a CSV read grows by at most this much per byte of file (the arrays read are 8 bytes
#: per number, about 0.8x the text of a typical row, plus copies while assembling tracks) ...
MEMORY_FACTOR = 2.5
#: ... on top of a bounded amount for the chunk of text being parsed (quatanim.io.csv.CHUNK_ROWS).
MEMORY_CHUNK_BYTES = 64 << 20


def big_csv(path, size_bytes: int) -> int:
    """Write a two-node keyframe CSV of about ``size_bytes``; return its size."""
    period = 997
    cycle = about_z(360.0 * np.arange(period) / period)
    suffixes = [",".join(repr(float(v)) for v in q) for q in cycle]
    row_size = len(f"node_a,{1234.567!r},{suffixes[1]}\n")
    count = max(1, size_bytes // row_size // 2)
    block = 100_000
    with open(path, "w") as stream:
        stream.write("node,time,w,x,y,z\n")
        for start in range(0, count, block):
            times = (np.arange(start, min(count, start + block)) / 1000.0).tolist()
            stream.writelines(f"node_a,{t!r},{suffixes[(start + k) % period]}\nnode_b,{t!r},"
                              f"{suffixes[(start + k + 5) % period]}\n" for k, t in enumerate(times))
    return os.path.getsize(path)


def test_large_csv_read_memory(tmp_path):
    """quatanim.io.load of 8 and 24 MB CSVs (tracemalloc): memory grows <= MEMORY_FACTOR x the size.

    Two sizes separate the growth per byte (what a 1 GB file costs) from the fixed chunk.
    """
    from quatanim.io import load

    measured = []
    for megabytes in (8, 24):
        path = tmp_path / f"big{megabytes}.csv"
        size = big_csv(path, megabytes << 20)
        tracemalloc.start()
        try:
            asset = load(str(path))
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        keys = sum(track.times.size for track in asset.clips[0].tracks)
        del asset
        os.unlink(path)
        measured.append((size, peak))
        print(f"\n{size / 1e6:.0f} MB CSV, {keys} keys: peak {peak / 1e6:.0f} MB ({peak / size:.2f}x)")
    (small, small_peak), (large, large_peak) = measured
    growth = (large_peak - small_peak) / (large - small)
    print(f"growth {growth:.2f} bytes per byte of CSV")
    assert growth <= MEMORY_FACTOR
    assert large_peak <= MEMORY_FACTOR * large + MEMORY_CHUNK_BYTES


#: End to end (read, build the curves, sample, write), ``resample`` holds the keys a second
#: time as per-segment curve tables (angle, axis, end keys per key): a larger, still fixed multiple.
RESAMPLE_MEMORY_FACTOR = 4.0

_RSS_PROGRAM = """
import resource, sys
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
if sys.argv[1] == "load":
    from quatanim.io import load
    load(sys.argv[2])
    status = 0
else:
    from quatanim.cli import main
    try:
        main(sys.argv[1:])
    except SystemExit as exit_:
        status = exit_.code
print(status, base, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def _rss_growth(*argv) -> int:
    # The child imports the modules first, so that its base RSS includes them.
    preamble = "import numpy, click, quatanim.io.csv, quatanim.track, quatanim.cli\n"
    result = subprocess.run([sys.executable, "-c", preamble + _RSS_PROGRAM, *argv], capture_output=True,
                            text=True, timeout=3600)
    status, base, peak = (int(v) for v in result.stdout.split())
    assert status == 0, result.stderr
    return (peak - base) * 1024


@pytest.mark.slow
def test_one_gigabyte_csv(tmp_path):
    """A 1 GB CSV in a subprocess (peak RSS growth): read <= MEMORY_FACTOR x size (+ one chunk);
    ``quatanim resample`` end to end <= RESAMPLE_MEMORY_FACTOR x size."""
    path = tmp_path / "huge.csv"
    size = big_csv(path, 1 << 30)
    read = _rss_growth("load", str(path))
    print(f"\n{size / 1e9:.2f} GB CSV: reading grows RSS by {read / 1e9:.2f} GB ({read / size:.2f}x)")
    whole = _rss_growth("resample", str(path), "--fps", "1", "-o", str(tmp_path / "out.csv"))
    print(f"resample end to end grows RSS by {whole / 1e9:.2f} GB ({whole / size:.2f}x)")
    assert read <= MEMORY_FACTOR * size + MEMORY_CHUNK_BYTES
    assert whole <= RESAMPLE_MEMORY_FACTOR * size
