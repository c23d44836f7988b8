"""Fuzzing every reader and writer through the CLI: any input gets an answer, nothing is lost.

Hypothesis mutates valid CSV and glTF/GLB samples — truncation, byte flips, wrong counts and
offsets in accessors, huge counts, NaN/inf, negative and duplicate times, non-UTF-8 text, BOMs,
CRLF line ends, empty files, enormous numbers of columns — and runs a random command on each
(``resample`` to every output format, ``inspect``, ``convert``, now and then ``check``). For
every case:

- the exit status is 0, 1 or 2 (``main`` never lets an exception escape);
- no traceback, no "internal error" (an exception quatanim did not mean to raise);
- stderr holds only ``Warning: …`` lines, plus exactly one ``Error: …`` line on failure;
- a failed run leaves no output file (an existing one is byte-for-byte unchanged) and no
  temporary file;
- the input's bytes are unchanged.

The CLI runs in this process (``quatanim.cli.main``), one fresh directory per case, so that
CI runs >= 2,000 cases in well under two minutes; ``--slow`` runs ten times as many, with a
random seed (CI uses a fixed one, so a failure there is reproducible). The number of cases
actually run is printed at the end of the session.
"""

from __future__ import annotations

import base64
import copy
import hashlib
import json
import os
import shutil
import signal
import struct
import tempfile
from collections import Counter

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

HERE = os.path.dirname(os.path.abspath(__file__))
SAMPLES = os.path.join(os.path.dirname(HERE), "samples")

#: Examples per test in CI; ``--slow`` multiplies them.
CSV_EXAMPLES = 1100
GLTF_EXAMPLES = 1000
SLOW_FACTOR = 10
#: A case running longer than this is a failure (a hang, or work out of proportion to the input).
CASE_SECONDS = 20

#: Cases run, by suite and exit status (printed by conftest's terminal summary).
COUNTS: Counter = Counter()
FINISHED: set[str] = set()

TRACEBACK = "Traceback (most recent call last)"


class CaseTimeout(BaseException):
    """Raised by the alarm when one case runs too long (a BaseException: main must not swallow it)."""


def _on_alarm(signum, frame):
    raise CaseTimeout()


def _read(name: str) -> bytes:
    with open(os.path.join(SAMPLES, name), "rb") as stream:
        return stream.read()


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@pytest.fixture(scope="module")
def case_root():
    base = "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None
    root = tempfile.mkdtemp(prefix="quatanim-fuzz-", dir=base)
    yield root
    shutil.rmtree(root, ignore_errors=True)


def run_case(run_cli, root: str, suite: str, files: dict[str, bytes], argv: list[str], output,
             existing: bool, stdin: bytes = b"") -> None:
    """Write ``files`` into a fresh directory, run ``argv`` there and check every promise.

    ``output`` is the output file name, a tuple of them (``reduce --report``), or None.
    """
    outputs = () if output is None else (output,) if isinstance(output, str) else tuple(output)
    directory = tempfile.mkdtemp(dir=root)
    try:
        for name, data in files.items():
            with open(os.path.join(directory, name), "wb") as stream:
                stream.write(data)
            os.chmod(os.path.join(directory, name), 0o444)
        sentinel = b"existing output, must survive a failed run\n"
        if existing:
            for name in outputs:
                with open(os.path.join(directory, name), "wb") as stream:
                    stream.write(sentinel)
        previous = signal.signal(signal.SIGALRM, _on_alarm)
        signal.setitimer(signal.ITIMER_REAL, CASE_SECONDS)
        try:
            result = run_cli(argv, stdin=stdin, cwd=directory)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
        COUNTS[suite, result.status] += 1
        describe = f"quatanim {' '.join(argv)}\nstderr: {result.stderr[-2000:]}"

        assert not isinstance(result.exception, CaseTimeout), f"took more than {CASE_SECONDS} s: {describe}"
        assert result.exception is None, f"main let {result.exception!r} escape: {describe}"
        assert result.status in (0, 1, 2), describe
        assert TRACEBACK not in result.stderr, describe
        assert "internal error" not in result.stderr, describe
        assert "internal warning" not in result.stderr, describe
        lines = result.stderr_lines
        command = next(arg for arg in argv if not arg.startswith("-"))
        # check prints its findings' summary on stderr, reduce its table of keys kept
        if command != "check" and not (command == "reduce" and result.status == 0):
            errors = [line for line in lines if line.startswith("Error: ")]
            others = [line for line in lines if not line.startswith(("Error: ", "Warning: "))]
            assert not others, f"stray stderr lines {others}: {describe}"
            assert len(errors) == (0 if result.status == 0 else 1), describe
        for name, data in files.items():
            with open(os.path.join(directory, name), "rb") as stream:
                assert digest(stream.read()) == digest(data), f"input {name} was modified: {describe}"
        present = set(os.listdir(directory)) - set(files)
        temporaries = [name for name in present if name.endswith(".tmp")]
        assert not temporaries, f"temporary files left: {temporaries}: {describe}"
        for name in outputs:
            path = os.path.join(directory, name)
            if result.status != 0:
                if existing:
                    with open(path, "rb") as stream:
                        assert stream.read() == sentinel, f"a failed run changed the existing output: {describe}"
                else:
                    assert not os.path.exists(path), f"a failed run left an output: {describe}"
            elif command != "check":
                assert os.path.exists(path), f"success without output {name}: {describe}"
        unexpected = present - set(outputs)
        assert not unexpected, f"unexpected files {sorted(unexpected)}: {describe}"
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def fuzz_settings(slow: bool, examples: int):
    return settings(
        max_examples=examples * (SLOW_FACTOR if slow else 1),
        deadline=None,
        derandomize=not slow,
        database=None,
        suppress_health_check=list(HealthCheck),
        print_blob=True,
    )


GLOBAL_FLAGS = st.sampled_from([[], [], [], ["-q"], ["--strict"], ["-q", "--strict"]])


# ======================================================================================= CSV

CSV_SAMPLES = {
    "walk_cycle.csv": _read("walk_cycle.csv"),
    "rig.csv": _read("rig.csv"),
    "spinning_top.csv": _read("spinning_top.csv"),
}

#: Cell values that break parsers, or nearly do.
SPECIAL_CELLS = [
    "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "", " ", "abc", "1e999", "-1e999", "1e308", "-1e308",
    "1e-320", "-0", "0", "0.0", "0x1p3", "1_0", "\u0661", "+1", ".5", "5.", "1e", "--1", "1,5", '"1"', "'1'",
    "\x00", "\u00e4", "9" * 400, "-1", "1e20", "-1e20", "1e-20", "1e9", "1e15", "  0.5  ", "\t1", "TRUE",
]
HEADER_NAMES = ["time", "Time", " TIME ", "w", "W", "x", "y", "z", "node", "tx", "ty", "tz", "sx", "sy", "sz",
                "yaw", "pitch", "roll", "m00", "m22", "angle1", "", "extra", '"w"', "time ", "wx", "t",
                # issue 21's names: prefixes, q0..q3, translations, time names, frame numbers
                "qw", "qx", "qy", "qz", "Quat.W", "quat_x", "Rotation.Y", "orientation:z", "rot-w", "q0", "q1", "q3",
                "pos_x", "position.y", "px", "Time (Seconds)", "timestamp", "seconds", "time_s", "frame", "Frame",
                "rotx", "Format Version"]
#: Whole-header restylings (issue 21): each canonical name -> the name in that style.
HEADER_STYLES = [
    {"time": "Time", "w": "Quat.W", "x": "Quat.X", "y": "Quat.Y", "z": "Quat.Z"},
    {"time": "t", "w": "qw", "x": "qx", "y": "qy", "z": "qz", "tx": "pos_x", "ty": "pos_y", "tz": "pos_z"},
    {"time": "Time (Seconds)", "w": "q0", "x": "q1", "y": "q2", "z": "q3", "tx": "px", "ty": "py", "tz": "pz"},
    {"time": "frame", "w": "rotation_w", "x": "rotation_x", "y": "rotation_y", "z": "rotation_z"},
    {"time": "timestamp", "w": "orientation:w", "x": "orientation:x", "y": "orientation:y", "z": "orientation:z",
     "tx": "position.x", "ty": "position.y", "tz": "position.z"},
]


def _rows(data: bytes) -> list[list[str]]:
    return [line.split(",") for line in data.decode("utf-8").splitlines()]


@st.composite
def csv_documents(draw) -> bytes:
    """A sample CSV with 1-4 structural mutations, an encoding, then maybe byte-level damage."""
    name = draw(st.sampled_from(sorted(CSV_SAMPLES)))
    rows = _rows(CSV_SAMPLES[name])
    width = len(rows[0])
    for _ in range(draw(st.sampled_from([0, 0, 1, 1, 1, 2, 3]))):
        kind = draw(st.sampled_from([
            "cell", "cell", "cell", "time-dup", "time-neg", "time-huge", "swap", "delete-row", "dup-row",
            "delete-cell", "add-cell", "delete-col", "dup-col", "rename", "quote-header", "wide", "node",
            "off-norm", "long", "blank", "only-header", "restyle", "restyle", "xyzw",
        ]))
        body = len(rows) - 1
        r = draw(st.integers(1, max(1, body))) if body >= 1 else 0
        c = draw(st.integers(0, max(0, len(rows[0]) - 1)))
        if kind == "cell" and body >= 1 and c < len(rows[r]):
            rows[r][c] = draw(st.sampled_from(SPECIAL_CELLS))
        elif kind in ("time-dup", "time-neg", "time-huge") and body >= 2 and rows[0] and "time" in rows[0]:
            t = rows[0].index("time")
            if t < len(rows[r]) and t < len(rows[r - 1 if r > 1 else 1]):
                if kind == "time-dup":
                    rows[r][t] = rows[r - 1 if r > 1 else 1][t]
                elif kind == "time-neg":
                    rows[r][t] = "-" + rows[r][t].lstrip("-")
                else:
                    rows[r][t] = draw(st.sampled_from(["1e9", "1e12", "1e300", "3.4e38", "86400"]))
        elif kind == "swap" and body >= 2:
            other = draw(st.integers(1, body))
            rows[r], rows[other] = rows[other], rows[r]
        elif kind == "delete-row" and body >= 1:
            del rows[r]
        elif kind == "dup-row" and body >= 1:
            rows.insert(r, list(rows[r]))
        elif kind == "delete-cell" and body >= 1 and rows[r]:
            del rows[r][min(c, len(rows[r]) - 1)]
        elif kind == "add-cell" and body >= 1:
            rows[r].append(draw(st.sampled_from(["0", "", "x"])))
        elif kind == "delete-col":
            for row in rows:
                if c < len(row):
                    del row[c]
        elif kind == "dup-col":
            for row in rows:
                if c < len(row):
                    row.insert(c, row[c])
        elif kind == "rename" and rows[0]:
            rows[0][min(c, len(rows[0]) - 1)] = draw(st.sampled_from(HEADER_NAMES))
        elif kind == "quote-header":
            rows[0] = [f'"{cell}"' for cell in rows[0]]
        elif kind == "wide":
            extra = draw(st.sampled_from([1, 3, 100, 5000]))
            rows[0] = rows[0] + [f"extra{k}" for k in range(extra)]
            for row in rows[1:]:
                row.extend(["0"] * extra)
        elif kind == "node" and "node" not in rows[0]:
            names = draw(st.lists(st.sampled_from(["a", "b", "", " ", "\u00e4", '"a,b"', "a b", "node"]),
                                  min_size=1, max_size=3))
            rows[0].insert(0, "node")
            for k, row in enumerate(rows[1:]):
                row.insert(0, names[k % len(names)])
        elif kind == "off-norm" and body >= 1 and "w" in rows[0]:
            factor = draw(st.sampled_from([1.0001, 0.999, 1.5, 1e-300, 1e300, 0.0, -1.0]))
            for column in ("w", "x", "y", "z"):
                if column in rows[0]:
                    k = rows[0].index(column)
                    if k < len(rows[r]):
                        try:
                            rows[r][k] = repr(float(rows[r][k]) * factor)
                        except ValueError:
                            pass
        elif kind == "long" and body >= 2 and "time" in rows[0] and "node" not in rows[0]:
            t = rows[0].index("time")
            template = rows[1:]
            count = draw(st.sampled_from([200, 3000]))
            new = []
            for k in range(count):
                row = list(template[k % len(template)])
                if t < len(row):
                    row[t] = repr(k * 0.01)
                new.append(row)
            rows = [rows[0]] + new
        elif kind == "blank" and body >= 1:
            rows.insert(r, [draw(st.sampled_from(["", "  ", "\t"]))])
        elif kind == "only-header":
            rows = rows[:1]
        elif kind == "restyle":
            style = draw(st.sampled_from(HEADER_STYLES))
            rows[0] = [style.get(name, name) for name in rows[0]]
        elif kind == "xyzw" and all(c in rows[0] for c in "wxyz"):  # the quaternion scalar last
            positions = [rows[0].index(c) for c in "wxyz"]
            for row in rows:
                if max(positions) < len(row):
                    values = [row[p] for p in positions]
                    for p, value in zip(positions, values[1:] + values[:1]):
                        row[p] = value
    newline = draw(st.sampled_from(["\n"] * 4 + ["\r\n"] * 2 + ["\r"]))
    # separators (issue 21): ';' with decimal commas or points, tabs, now and then one row another way
    separator = draw(st.sampled_from([","] * 6 + [";", ";", "\t"]))
    decimal = draw(st.sampled_from([".", ","])) if separator != "," else "."
    lines = [separator.join(cell.replace(".", decimal) if index else cell for cell in row)
             for index, row in enumerate(rows)]
    if separator != "," and len(lines) > 2 and draw(st.booleans()):
        lines[draw(st.integers(1, len(lines) - 1))] = ",".join(rows[1])
    text = newline.join(lines) + draw(st.sampled_from([newline, "", newline * 3]))
    encoding = draw(st.sampled_from(["utf-8"] * 8 + ["utf-8-sig"] * 2 + ["utf-16", "latin-1-bytes"]))
    if encoding == "latin-1-bytes":
        data = text.encode("utf-8")
        position = draw(st.integers(0, max(0, len(data) - 1)))
        data = data[:position] + b"\xe4\xff" + data[position:]
    else:
        data = text.encode(encoding, "surrogateescape") if encoding != "utf-16" else text.encode("utf-16")
    return damage(draw, data)


def damage(draw, data: bytes) -> bytes:
    """Byte-level damage: none (mostly), truncation, byte flips, insertions, or an empty file."""
    kind = draw(st.sampled_from(["none"] * 10 + ["truncate", "flip", "insert", "empty"]))
    if kind == "truncate" and len(data) > 1:
        return data[: draw(st.integers(1, len(data) - 1))]
    if kind == "flip" and data:
        data = bytearray(data)
        for _ in range(draw(st.integers(1, 8))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
        return bytes(data)
    if kind == "insert":
        position = draw(st.integers(0, len(data)))
        return data[:position] + draw(st.binary(min_size=1, max_size=16)) + data[position:]
    if kind == "empty":
        return b""
    return data


@st.composite
def csv_commands(draw):
    """``(argv, output, from_stdin)`` for a CSV input named ``in.csv``."""
    kind = draw(st.sampled_from(["resample"] * 6 + ["inspect", "inspect-json", "q2e", "q2m", "stdin", "check",
                                                    "reduce"]))
    flags = draw(GLOBAL_FLAGS)
    fps = draw(st.sampled_from(["30", "24", "0.5", "1000", "7.3"]))
    method = draw(st.sampled_from(["auto", "slerp", "squad", "step"]))
    if kind == "resample":
        output = "out." + draw(st.sampled_from(["csv", "csv", "npy", "json", "glb", "gltf"]))
        extra = draw(st.sampled_from([[], [], ["--loop"], ["--matrices"], ["--start", "0.2", "--end", "0.9"],
                                      ["--frame-rate", "30"], ["--columns", "w=w,x=x,y=y,z=z"],
                                      ["--columns", "time=Time,w=QW"], ["--input-format", "motive"]]))
        if "--matrices" in extra and output.endswith(("glb", "gltf")):
            extra = []
        return [*flags, "resample", "in.csv", "--fps", fps, "--method", method, *extra, "-o", output], output, False
    if kind == "stdin":
        return [*flags, "resample", "-", "--fps", fps, "--method", method], None, True
    if kind == "reduce":
        argv, outputs = reduce_command(draw, "in.csv", ["csv", "csv", "json", "glb"])
        return [*flags, *argv], outputs, False
    if kind == "inspect":
        return [*flags, "inspect", "in.csv"], None, False
    if kind == "inspect-json":
        return [*flags, "inspect", "in.csv", "--json"], None, False
    if kind == "check":
        return [*flags, "check", "in.csv"], None, False
    sub = "quat-to-euler" if kind == "q2e" else "quat-to-matrix"
    order = ["--order", draw(st.sampled_from(["ZYX", "xyz", "ZXZ"]))] if kind == "q2e" else []
    return [*flags, "convert", sub, "in.csv", *order, "-o", "out.csv"], "out.csv", False


def fuzz_csv_commands(run_cli, case_root, slow, suite: str, examples: int, documents) -> None:
    """Run the CSV commands (:func:`csv_commands`) on ``documents`` as ``in.csv`` (or stdin)."""
    @fuzz_settings(slow, examples)
    @given(data=documents, command=csv_commands(), existing=st.booleans())
    def one(data, command, existing):
        argv, output, from_stdin = command
        run_case(run_cli, case_root, suite, {"in.csv": data}, argv, output, existing,
                 stdin=data if from_stdin else b"")

    one()
    FINISHED.add(suite)


def test_fuzz_csv(run_cli, case_root, slow):
    fuzz_csv_commands(run_cli, case_root, slow, "csv", CSV_EXAMPLES, csv_documents())


# ====================================================================================== Motive

#: A small OptiTrack Motive export (two rigid bodies, a marker, an occluded frame), as Motive lays it out.
MOTIVE_SAMPLE = "\r\n".join([
    "Format Version,1.23,Take Name,t,Take Notes,,Capture Frame Rate,120.000000,Export Frame Rate,120.000000,"
    "Rotation Type,Quaternion,Length Units,Meters,Coordinate Space,Global",
    "",
    ",Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,"
    "Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Marker,Marker,Marker",
    ",Name,A,A,A,A,A,A,A,A,B,B,B,B,B,B,B,B,A:M1,A:M1,A:M1",
    ",ID,1,1,1,1,1,1,1,1,2,2,2,2,2,2,2,2,3,3,3",
    ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error,Rotation,Rotation,Rotation,"
    "Rotation,Position,Position,Position,Mean Marker Error,Position,Position,Position",
    "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,X,Y,Z,W,X,Y,Z,,X,Y,Z",
    "0,0.000000,0,0,0,1,0.1,0.2,0.3,0.0001,0,0.707107,0,0.707107,1,1,1,0.0001,0,0,0",
    "1,0.008333,,,,,,,,,0,0.71,0,0.70,1,1,1.1,0.0001,,,",
    "2,0.016667,0,0,0.382683,0.92388,0.2,0.2,0.3,0.0001,0,0.72,0,0.69,1,1,1.2,0.0001,0,0,0",
    "3,0.025000,0,0,0.707107,0.707107,0.3,0.2,0.3,0.0001,,,,,,,,,0,0,0",
]) + "\r\n"
MOTIVE_EXAMPLES = 300


@st.composite
def motive_documents(draw) -> bytes:
    """The Motive sample with a few cell, row or header mutations, then maybe byte-level damage."""
    rows = [line.split(",") for line in MOTIVE_SAMPLE.split("\r\n")]
    for _ in range(draw(st.sampled_from([0, 1, 1, 2, 3]))):
        r = draw(st.integers(0, len(rows) - 2))
        if not rows[r] or rows[r] == [""]:
            continue
        c = draw(st.integers(0, len(rows[r]) - 1))
        kind = draw(st.sampled_from(["cell", "cell", "delete-cell", "delete-row", "dup-row", "rotation-type",
                                     "rate"]))
        if kind == "cell":
            rows[r][c] = draw(st.sampled_from(SPECIAL_CELLS + ["Rigid Body", "Rotation", "W", "Frame", "XYZ"]))
        elif kind == "delete-cell":
            del rows[r][c]
        elif kind == "delete-row" and r > 0:
            del rows[r]
        elif kind == "dup-row":
            rows.insert(r, list(rows[r]))
        elif kind == "rotation-type":
            rows[0][11] = draw(st.sampled_from(["XYZ", "ZYX", "Quaternion", "quaternion", "Matrix", ""]))
        elif kind == "rate":
            rows[0][9] = draw(st.sampled_from(["60.000000", "0", "-1", "nan", "abc", ""]))
    return damage(draw, "\r\n".join(",".join(row) for row in rows).encode("utf-8"))


def test_fuzz_motive(run_cli, case_root, slow):
    fuzz_csv_commands(run_cli, case_root, slow, "motive", MOTIVE_EXAMPLES, motive_documents())


# ====================================================================================== glTF


def split_glb(data: bytes) -> tuple[dict, bytes]:
    """(JSON, BIN) of a well-formed GLB (the samples)."""
    json_length = struct.unpack_from("<I", data, 12)[0]
    document = json.loads(data[20:20 + json_length])
    rest = 20 + json_length
    binary = b""
    if rest + 8 <= len(data):
        bin_length = struct.unpack_from("<I", data, rest)[0]
        binary = data[rest + 8: rest + 8 + bin_length]
    return document, binary


def join_glb(document: dict, binary: bytes, lengths_wrong: bool = False) -> bytes:
    json_chunk = json.dumps(document, separators=(",", ":")).encode("utf-8")
    json_chunk += b" " * (-len(json_chunk) % 4)
    body = struct.pack("<II", len(json_chunk), 0x4E4F534A) + json_chunk
    if binary:
        padded = binary + b"\0" * (-len(binary) % 4)
        body += struct.pack("<II", len(padded), 0x004E4942) + padded
    return b"glTF" + struct.pack("<II", 2, 12 + len(body) + (4 if lengths_wrong else 0)) + body


def embedded(document: dict, binary: bytes) -> dict:
    """The document with buffer 0 as a base64 data URI holding ``binary``."""
    document = copy.deepcopy(document)
    document["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(binary).decode()
    return document


def _gltf_base(name: str) -> tuple[dict, bytes]:
    if name.endswith(".glb"):
        return split_glb(_read(name))
    document = json.loads(_read(name))
    uri = document["buffers"][0]["uri"]
    if uri.startswith("data:"):
        binary = base64.b64decode(uri.partition(",")[2])
    else:
        binary = _read(uri)
    document["buffers"][0].pop("uri")
    return document, binary


GLTF_BASES = {name: _gltf_base(name) for name in
              ("rig.glb", "multi_animation.glb", "sparse.glb", "quantized.gltf", "interpolations.gltf")}

#: Values put in place of a JSON member: wrong types, edge integers, huge counts, plausible enums.
JSON_VALUES = [
    None, True, False, -1, 0, 1, 2, 3, 4, 5, 7, 16, 255, 2 ** 31 - 1, 2 ** 31, 2 ** 32, 3_000_000_000, 2 ** 53,
    10 ** 30, -(2 ** 31), 0.5, 1.5, -0.0, 1e300, "", "x", "LINEAR", "STEP", "CUBICSPLINE", "SMOOTH", "rotation",
    "translation", "scale", "weights", "pointer", "VEC4", "VEC3", "VEC2", "SCALAR", "MAT4", 5126, 5123, 5121,
    5120, 5122, 5125, 5124, [], {}, [0], [1, 2], {"a": 1}, "data:,", "data:application/octet-stream;base64,AAAA",
    "missing.bin", "../outside.bin", "/etc/passwd", "http://example.com/x.bin",
]
#: Top-level members whose insides are mutated (the parts the readers decode).
MUTATED_MEMBERS = ("accessors", "bufferViews", "buffers", "animations", "nodes", "asset", "scenes")


def json_paths(value, path=()) -> list[tuple]:
    """Every (path to a member or item) below ``value``."""
    found = []
    if isinstance(value, dict):
        for key, item in value.items():
            if path or key in MUTATED_MEMBERS:
                found.append(path + (key,))
                found.extend(json_paths(item, path + (key,)))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            found.append(path + (index,))
            found.extend(json_paths(item, path + (index,)))
    return found


def _parent(document, path):
    for key in path[:-1]:
        document = document[key]
    return document


@st.composite
def gltf_files(draw) -> tuple[dict[str, bytes], str]:
    """({file name: bytes}, input name): a mutated glTF sample as .glb, .gltf + data URI or .gltf + .bin."""
    name = draw(st.sampled_from(sorted(GLTF_BASES)))
    document, binary = GLTF_BASES[name]
    document = copy.deepcopy(document)
    # JSON mutations
    for _ in range(draw(st.sampled_from([0, 1, 1, 1, 2, 3]))):
        paths = json_paths(document)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _parent(document, path)
        key = path[-1]
        action = draw(st.sampled_from(["replace", "replace", "tweak", "tweak", "delete"]))
        current = parent[key]
        if action == "tweak" and isinstance(current, int) and not isinstance(current, bool):
            parent[key] = draw(st.sampled_from([current + 1, current - 1, current + 4, current * 1000, -current,
                                                current + 2 ** 31, 0]))
        elif action == "delete":
            del parent[key]
        else:
            parent[key] = copy.deepcopy(draw(st.sampled_from(JSON_VALUES)))
    # binary mutations
    binary = bytearray(binary)
    kind = draw(st.sampled_from(["none", "none", "flip", "float", "truncate"]))
    if kind == "flip" and binary:
        for _ in range(draw(st.integers(1, 16))):
            binary[draw(st.integers(0, len(binary) - 1))] = draw(st.integers(0, 255))
    elif kind == "float" and len(binary) >= 4:
        special = draw(st.sampled_from([float("nan"), float("inf"), -float("inf"), -1.0, 0.0, 3e38, 1e-45, 1e9]))
        for _ in range(draw(st.integers(1, 4))):
            offset = 4 * draw(st.integers(0, len(binary) // 4 - 1))
            binary[offset:offset + 4] = struct.pack("<f", special)
    elif kind == "truncate" and len(binary) > 1:
        del binary[draw(st.integers(1, len(binary) - 1)):]
    binary = bytes(binary)
    # container
    container = draw(st.sampled_from(["glb", "glb", "gltf-data", "gltf-bin"]))
    buffers = document.get("buffers")
    has_buffer0 = isinstance(buffers, list) and buffers and isinstance(buffers[0], dict)
    if container == "glb":
        files = {"in.glb": join_glb(document, binary, lengths_wrong=draw(st.integers(0, 19)) == 11)}
    elif container == "gltf-data" and has_buffer0:
        files = {"in.gltf": json.dumps(embedded(document, binary), indent=1).encode()}
    else:
        if has_buffer0:
            document = copy.deepcopy(document)
            document["buffers"][0]["uri"] = "in.bin"
        files = {"in.gltf": json.dumps(document, indent=1).encode(), "in.bin": binary}
    main_name = next(iter(files))
    files[main_name] = damage(draw, files[main_name])
    return files, main_name


def reduce_command(draw, source: str, suffixes: list[str]):
    """``quatanim reduce`` with a random tolerance, method and output (and maybe --report)."""
    output = "out." + draw(st.sampled_from(suffixes))
    method = draw(st.sampled_from(["slerp", "slerp", "squad", "cubic"]))
    if (method == "cubic") != output.endswith(("glb", "gltf")) and method != "slerp":
        method = "slerp"  # cubic needs a glTF output, squad a CSV one (usage errors otherwise)
    tolerance = draw(st.sampled_from(["0.1deg", "1deg", "0.002rad", "5", "1e-9deg", "179deg"]))
    argv = ["reduce", source, "--tolerance", tolerance, "--method", method, "-o", output]
    argv += draw(st.sampled_from([[], [], ["--position-tolerance", "0.01"], ["--distance", "0.5"]]))
    if output.endswith(("glb", "gltf")):
        argv += draw(st.sampled_from([[], [], ["--quantize", "int16"], ["--quantize", "int8"]]))
    outputs = [output]
    if draw(st.integers(0, 4)) == 3:
        argv += ["--report", "report.json"]
        outputs.append("report.json")
    return argv, tuple(outputs)


@st.composite
def gltf_commands(draw, source: str):
    kind = draw(st.sampled_from(["resample"] * 6 + ["inspect", "csv", "check", "convert", "reduce"]))
    flags = draw(GLOBAL_FLAGS)
    fps = draw(st.sampled_from(["30", "24", "60", "0.5", "1000"]))
    method = draw(st.sampled_from(["auto", "auto", "slerp", "squad", "step"]))
    if kind == "resample":
        output = "out." + draw(st.sampled_from(["glb", "glb", "gltf"]))
        return [*flags, "resample", source, "--fps", fps, "--method", method, "-o", output], output
    if kind == "csv":
        output = "out." + draw(st.sampled_from(["csv", "npy", "json"]))
        extra = draw(st.sampled_from([[], ["--matrices"]]))
        return [*flags, "resample", source, "--fps", fps, "--method", method, *extra, "-o", output], output
    if kind == "inspect":
        return [*flags, "inspect", source, *draw(st.sampled_from([[], ["--json"]]))], None
    if kind == "reduce":
        argv, outputs = reduce_command(draw, source, ["glb", "glb", "gltf", "csv"])
        return [*flags, *argv], outputs
    if kind == "convert":
        sub = draw(st.sampled_from([["quat-to-euler", "--order", "ZYX"], ["quat-to-matrix"]]))
        return [*flags, "convert", sub[0], source, *sub[1:], "-o", "out.csv"], "out.csv"
    return [*flags, "check", source], None


def test_fuzz_gltf(run_cli, case_root, slow):
    @fuzz_settings(slow, GLTF_EXAMPLES)
    @given(data=st.data(), existing=st.booleans())
    def one(data, existing):
        files, source = data.draw(gltf_files())
        argv, output = data.draw(gltf_commands(source))
        run_case(run_cli, case_root, "gltf", files, argv, output, existing)

    one()
    FINISHED.add("gltf")


def test_fuzz_case_count(slow):
    """Runs after the fuzz tests (file order): at least 2,000 cases were really executed."""
    if FINISHED != {"csv", "motive", "gltf"}:
        pytest.skip("the fuzz tests did not all run")
    total = sum(COUNTS.values())
    by_status = Counter()
    for (_, status), count in COUNTS.items():
        by_status[status] += count
    print(f"\nfuzz cases run: {total} ({dict(sorted(COUNTS.items(), key=str))})")
    assert total >= (CSV_EXAMPLES + MOTIVE_EXAMPLES + GLTF_EXAMPLES) * (SLOW_FACTOR if slow else 1) * 0.95
    assert total >= 2000
    # The mutations must exercise both outcomes, or they test nothing.
    assert by_status[0] > total * 0.1 and by_status[1] > total * 0.2, by_status
