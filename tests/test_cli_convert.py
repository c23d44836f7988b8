"""`quatanim convert`: the four commands against scipy (test-only oracle), pass-through, errors.

Most runs are in-process (the ``run_cli`` fixture of conftest: ``quatanim.cli.main`` with
in-memory stdio, catching SystemExit); a few go through ``python -m quatanim`` to check the real
exit statuses. Outputs are reopened with the library's CSV reader.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quatanim.io import csv as csv_io

ORDERS = [a + b + c for a in "xyz" for b in "xyz" for c in "xyz" if a != b and b != c]
ALL_ORDERS = ORDERS + [order.upper() for order in ORDERS]
assert len(ALL_ORDERS) == 24


def put(path: Path, header, rows) -> str:
    lines = [",".join(header)] + [",".join(c if isinstance(c, str) else repr(float(c)) for c in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def random_quats(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1)[:, None]


def same_rotation(p, q, atol=1e-12):
    return np.allclose(np.abs(np.sum(np.asarray(p) * np.asarray(q), axis=-1)), 1.0, atol=atol)


def read_output(path, kind="quats"):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if kind == "quats":
            return csv_io.read_quats(str(path), transform=True)
        if kind == "matrices":
            return csv_io.read_matrices(str(path))
        return csv_io.read_euler(str(path))


def ok(result):
    assert result.status == 0, result.stderr
    assert result.exception is None
    return result


def wrapped_difference(a, b):
    """a - b in degrees, wrapped into [-180, 180)."""
    return (np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0


# ------------------------------------------------------------------ against scipy


@pytest.mark.parametrize("order", ALL_ORDERS)
def test_euler_to_quat_matches_scipy(run_cli, tmp_path, order):
    rng = np.random.default_rng(ALL_ORDERS.index(order))  # str hash() is salted per process
    angles = rng.uniform(-180, 180, size=(20, 3))
    angles[:, 1] = rng.uniform(-85, 85, size=20) if len(set(order.lower())) == 3 else rng.uniform(5, 175, size=20)
    source = put(tmp_path / "angles.csv", ["a", "b", "c"], angles)
    out = tmp_path / "quats.csv"
    ok(run_cli(["convert", "euler-to-quat", source, "--order", order, "-o", out]))
    expected = Rotation.from_euler(order, angles, degrees=True).as_quat(scalar_first=True)
    assert out.read_text().splitlines()[0] == "w,x,y,z"
    assert same_rotation(read_output(out).values, expected)


@pytest.mark.parametrize("order", ["ZYX", "xyz", "ZXZ", "yxy"])
def test_euler_to_quat_radians(run_cli, tmp_path, order):
    rng = np.random.default_rng(5)
    angles = rng.uniform(-3, 3, size=(10, 3))
    angles[:, 1] = rng.uniform(0.1, 1.4, size=10)
    source = put(tmp_path / "angles.csv", ["yaw", "pitch", "roll"], angles)
    out = tmp_path / "quats.csv"
    ok(run_cli(["convert", "euler-to-quat", source, "--order", order, "--radians", "-o", out]))
    expected = Rotation.from_euler(order, angles).as_quat(scalar_first=True)
    assert same_rotation(read_output(out).values, expected)


@pytest.mark.parametrize("order", ALL_ORDERS)
def test_quat_to_euler_no_continuous_matches_scipy(run_cli, tmp_path, order):
    rng = np.random.default_rng(100 + ALL_ORDERS.index(order))
    quats = random_quats(rng, 25)
    source = put(tmp_path / "quats.csv", ["w", "x", "y", "z"], quats)
    out = tmp_path / "angles.csv"
    ok(run_cli(["convert", "quat-to-euler", source, "--order", order, "--no-continuous", "-o", out]))
    assert out.read_text().splitlines()[0] == "angle1,angle2,angle3"
    angles = read_output(out, "euler").values
    expected = Rotation.from_quat(quats, scalar_first=True).as_euler(order, degrees=True)
    assert np.allclose(wrapped_difference(angles, expected), 0.0, atol=1e-9)
    assert np.all(angles[:, [0, 2]] > -180.0) and np.all(angles[:, [0, 2]] <= 180.0)
    low, high = (-90.0, 90.0) if len(set(order.lower())) == 3 else (0.0, 180.0)  # Tait-Bryan / proper Euler
    assert np.all(angles[:, 1] >= low) and np.all(angles[:, 1] <= high)


def test_quat_to_euler_continuous_is_smooth_per_node(run_cli, tmp_path):
    times = np.linspace(0.0, 4.0, 81)
    spin = Rotation.from_rotvec(np.outer(times * 2.5, [0.2, 0.3, 0.93]))  # several turns about a tilted axis
    other = Rotation.from_euler("ZYX", np.column_stack([-200 * times, 10 * np.sin(times), 0 * times]), degrees=True)
    rows = []
    for k, t in enumerate(times):  # two nodes interleaved row by row
        rows.append(["top", repr(float(t)), *spin[k].as_quat(scalar_first=True)])
        rows.append(["base", repr(float(t)), *other[k].as_quat(scalar_first=True)])
    source = put(tmp_path / "spin.csv", ["node", "time", "w", "x", "y", "z"], rows)
    out = tmp_path / "angles.csv"
    ok(run_cli(["convert", "quat-to-euler", source, "--order", "ZYX", "-o", out]))
    table = read_output(out, "euler")
    assert out.read_text().splitlines()[0] == "node,time,angle1,angle2,angle3"
    nodes = np.array(dict(table.passthrough)["node"])
    for node, rotations in (("top", spin), ("base", other)):
        angles = table.values[nodes == node]
        assert np.abs(np.diff(angles, axis=0)).max() < 45.0  # no 179 -> -179 jumps, no flips
        back = Rotation.from_euler("ZYX", angles, degrees=True).as_quat(scalar_first=True)
        assert same_rotation(back, rotations.as_quat(scalar_first=True), atol=1e-10)
    base = table.values[nodes == "base"]
    assert base[-1, 0] < -700.0  # unwrapped through two turns, not wrapped to (-180, 180]


def test_matrix_to_quat_matches_scipy_including_180_degrees(run_cli, tmp_path):
    rng = np.random.default_rng(8)
    rotations = Rotation.random(20, random_state=9).as_matrix()
    exact = np.array([np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0]),
                      [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]])  # 180° about x, y, z, (1,1,0)/√2
    near = Rotation.from_rotvec(np.pi * (1 - 1e-9) * np.array([[0.6, 0.0, 0.8], [0.0, -0.28, 0.96]])).as_matrix()
    matrices = np.concatenate([rotations, exact, near])
    names = [f"m{r}{c}" for r in range(3) for c in range(3)]
    source = put(tmp_path / "m.csv", ["time"] + names,
                 [[repr(0.1 * k)] + list(m.ravel()) for k, m in enumerate(matrices)])
    out = tmp_path / "q.csv"
    ok(run_cli(["convert", "matrix-to-quat", source, "-o", out]))
    assert out.read_text().splitlines()[0] == "time,w,x,y,z"
    quats = read_output(out).values
    assert same_rotation(quats, Rotation.from_matrix(matrices).as_quat(scalar_first=True), atol=1e-12)
    assert same_rotation(quats[20:24], [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0.5**0.5, 0.5**0.5, 0]])
    del rng


def test_matrix_to_quat_decomposes_4x4(run_cli, tmp_path):
    rng = np.random.default_rng(12)
    quats = random_quats(rng, 10)
    translation = rng.normal(size=(10, 3))
    scale = rng.uniform(0.2, 3.0, size=(10, 3))
    matrices = np.zeros((10, 4, 4))
    matrices[:, :3, :3] = Rotation.from_quat(quats, scalar_first=True).as_matrix() * scale[:, None, :]
    matrices[:, :3, 3] = translation
    matrices[:, 3, 3] = 1.0
    names = [f"m{r}{c}" for r in range(4) for c in range(4)]
    source = put(tmp_path / "m.csv", names, matrices.reshape(10, 16))
    out = tmp_path / "q.csv"
    ok(run_cli(["convert", "matrix-to-quat", source, "-o", out]))
    assert out.read_text().splitlines()[0] == "w,x,y,z,tx,ty,tz,sx,sy,sz"
    table = read_output(out)
    assert same_rotation(table.values, quats)
    assert np.allclose(table.translation, translation, atol=1e-15)
    assert np.allclose(table.scale, scale, rtol=1e-13)


def test_quat_to_matrix_3x3_and_4x4(run_cli, tmp_path):
    rng = np.random.default_rng(13)
    quats = random_quats(rng, 12)
    source = put(tmp_path / "q.csv", ["node", "w", "x", "y", "z"], [["j", *q] for q in quats])
    out = tmp_path / "m.csv"
    ok(run_cli(["convert", "quat-to-matrix", source, "-o", out]))
    assert out.read_text().splitlines()[0] == "node," + ",".join(f"m{r}{c}" for r in range(3) for c in range(3))
    matrices = read_output(out, "matrices").values
    assert np.allclose(matrices, Rotation.from_quat(quats, scalar_first=True).as_matrix(), atol=1e-15)

    translation = rng.normal(size=(12, 3))
    scale = rng.uniform(0.5, 2.0, size=(12, 3))
    source = put(tmp_path / "trs.csv", ["w", "x", "y", "z", "tx", "ty", "tz", "sx", "sy", "sz"],
                 np.column_stack([quats, translation, scale]))
    ok(run_cli(["convert", "quat-to-matrix", source, "-o", out]))
    matrices = read_output(out, "matrices").values
    assert matrices.shape == (12, 4, 4)
    points = rng.normal(size=(12, 3))  # M p = t + R (s * p), column vectors
    expected = translation + Rotation.from_quat(quats, scalar_first=True).apply(scale * points)
    got = np.einsum("nij,nj->ni", matrices, np.column_stack([points, np.ones(12)]))[:, :3]
    assert np.allclose(got, expected, atol=1e-13)


def test_round_trips(run_cli, tmp_path):
    rng = np.random.default_rng(14)
    quats = random_quats(rng, 30)
    source = put(tmp_path / "q.csv", ["w", "x", "y", "z"], quats)
    ok(run_cli(["convert", "quat-to-matrix", source, "-o", tmp_path / "m.csv"]))
    ok(run_cli(["convert", "matrix-to-quat", tmp_path / "m.csv", "-o", tmp_path / "q2.csv"]))
    assert same_rotation(read_output(tmp_path / "q2.csv").values, quats, atol=1e-14)
    ok(run_cli(["convert", "quat-to-euler", source, "--order", "zxz", "-o", tmp_path / "e.csv"]))
    ok(run_cli(["convert", "euler-to-quat", tmp_path / "e.csv", "--order", "zxz", "-o", tmp_path / "q3.csv"]))
    assert same_rotation(read_output(tmp_path / "q3.csv").values, quats, atol=1e-13)


# ------------------------------------------------------------------ columns, streams


def test_time_and_node_pass_through_unchanged_and_first(run_cli, tmp_path):
    source = tmp_path / "in.csv"
    source.write_text("Roll,Time,pitch,NODE,yaw\n10,00:00:01,20,left arm,30\n1,1e-3,2,\"a, b\",3\n")
    ok(result := run_cli(["convert", "euler-to-quat", source, "--order", "XYZ"]))
    lines = result.stdout.decode().splitlines()
    assert lines[0] == "time,node,w,x,y,z"
    assert lines[1].startswith("00:00:01,left arm,")
    assert lines[2].startswith('1e-3,"a, b",')
    expected = Rotation.from_euler("XYZ", [[10, 20, 30], [1, 2, 3]], degrees=True).as_quat(scalar_first=True)
    got = np.array([[float(v) for v in line.split(",")[-4:]] for line in lines[1:]])
    assert same_rotation(got, expected)


def test_stdin_to_stdout(run_cli):
    result = ok(run_cli(["convert", "quat-to-euler", "-", "--order", "ZYX"], stdin=b"w,x,y,z\n1,0,0,0\n0,0,0,1\n"))
    assert result.stdout.decode() == "angle1,angle2,angle3\n0.0,0.0,0.0\n180.0,0.0,0.0\n"


def test_numbers_written_round_trip_float64(run_cli, tmp_path):
    rng = np.random.default_rng(15)
    quats = random_quats(rng, 50)
    source = put(tmp_path / "q.csv", ["w", "x", "y", "z"], quats)
    ok(run_cli(["convert", "quat-to-matrix", source, "-o", tmp_path / "m.csv"]))
    expected = Rotation.from_quat(quats, scalar_first=True).as_matrix().reshape(50, 9)
    text = (tmp_path / "m.csv").read_text().splitlines()[1:]
    written = np.array([[float(v) for v in line.split(",")] for line in text])
    assert np.allclose(written, expected, atol=2e-16)
    # every cell is the shortest repr of its float: no trailing noise
    assert all(repr(float(cell)) == cell for line in text for cell in line.split(","))


def test_gimbal_lock_warning_names_lines_and_strict_fails(run_cli, tmp_path):
    source = put(tmp_path / "q.csv", ["w", "x", "y", "z"],
                 [[1, 0, 0, 0], *Rotation.from_euler("ZYX", [[30, 90, 0]], degrees=True).as_quat(scalar_first=True)])
    result = ok(run_cli(["convert", "quat-to-euler", source, "--order", "ZYX", "-o", tmp_path / "e.csv"]))
    (line,) = result.stderr_lines
    assert line.startswith(f"Warning: {source}: gimbal lock for order 'ZYX': 1 row (line 3) is within 1e-07 rad")
    out = tmp_path / "strict.csv"
    result = run_cli(["convert", "quat-to-euler", source, "--order", "ZYX", "--strict", "-o", out])
    assert result.status == 1
    assert result.stderr_lines[-1].startswith(f"Error: {source}: gimbal lock")
    assert not out.exists()


# ------------------------------------------------------------------ bad input


Q_HEADER = "time,w,x,y,z\n"

BAD_INPUTS = [
    ("quat-to-euler", "", "1: empty file; expected a header row such as 'time,w,x,y,z' and rows of values"),
    ("quat-to-euler", Q_HEADER, "1: the header (time, w, x, y, z) has no rows below it; expected at least one row of values"),
    ("quat-to-euler", Q_HEADER + "0,1,0,0,0\n1,abc,0,0,0\n",
     "3: column 'w' is not a number ('abc'); expected a decimal number"),
    ("quat-to-matrix", Q_HEADER + "0,1,0,0,0\n1,1,0,inf,0\n",
     "3: column 'y' is not finite ('inf'); expected a finite decimal number"),
    ("quat-to-euler", Q_HEADER + "0,1,0,NaN,0\n",
     "2: column 'y' is not finite ('NaN'); expected a finite decimal number"),
    ("euler-to-quat", "a,b,c\n1,2,3\n4,-inf,6\n", "3: column 'b' is not finite ('-inf'); expected a finite decimal number"),
    ("matrix-to-quat", "m00,m01,m02,m10,m11,m12,m20,m21,m22\n1,0,0,0,1,0,0,0,nan\n",
     "2: column 'm22' is not finite ('nan'); expected a finite decimal number"),
    ("matrix-to-quat", "m00,m01,m02,m10,m11,m12,m20,m21,m22,m11\n1,0,0,0,1,0,0,0,1,1\n",
     "1: duplicate column 'm11' (columns 5 and 10); expected each column once"),
    ("matrix-to-quat", "m00,m01,m02,m10,m11,m12,m20,m21,m22\n",
     "1: the header (m00, m01, m02, m10, m11, m12, m20, m21, m22) has no rows below it; expected at least one row of values"),
    ("quat-to-matrix", Q_HEADER + "0,0,0,0,0\n",
     "2: zero quaternion (w, x, y, z) = (0.0, 0.0, 0.0, 0.0); expected a non-zero quaternion (a rotation)"),
    ("quat-to-euler", "time,x,y,z\n0,1,2,3\n", "1: " + "ambiguous header: 'x' (column 2), 'y' (column 3), 'z' (column 4) could be a translation or a quaternion without w; expected a w column beside x, y, z for a quaternion, or --columns to say which (e.g. --columns w=NAME,x=x,y=y,z=z or tx=x,ty=y,tz=z) (the header has: time, x, y, z)"),
    ("quat-to-euler", "w,x,y,z,x\n1,0,0,0,0\n", "1: duplicate column 'x' (columns 2 and 5); expected each column once"),
    ("quat-to-euler", "w,x,y,z,roll\n1,0,0,0,0\n",
     "1: the file mixes quaternion columns (w, x, y, z) and Euler angle columns (roll); expected only quaternion columns"),
    ("quat-to-euler", Q_HEADER + "0,1,0,0\n", "2: row has 4 cells but the header has 5; expected one cell per column"),
    ("euler-to-quat", "time,a,b\n0,1,2\n",
     "1: found 2 numeric columns besides time and node ('a', 'b'); expected exactly three Euler angle columns "
     "(first, second, third rotation of --order)"),
    ("euler-to-quat", "a,b,c\n1,2,3\n4,5,x\n", "3: column 'c' is not a number ('x'); expected a decimal number"),
    ("euler-to-quat", "node,a,b,c\n,1,2,3\n", "2: column 'node' is empty; expected a node name"),
    ("matrix-to-quat", "m00,m01,m02,m10,m11,m12,m20,m21\n1,0,0,0,1,0,0,0\n",
     "1: found 8 matrix columns (missing m22); expected m00 … m22 (9) or m00 … m33 (16)"),
    ("matrix-to-quat", "m00,m01,m02,m10,m11,m12,m20,m21,m22\n1,0,0,0,1,0,0,0,1\n1,0,0,0,-1,0,0,0,1\n",
     "3: matrix is a reflection or singular (det=-1); expected a rotation (det = +1)"),
    ("matrix-to-quat", "m00,m01,m02,m10,m11,m12,m20,m21,m22\n2,0,0,0,1,0,0,0,1\n",
     "2: matrix is not orthonormal (max|MᵀM - I| = 3, e.g. scaled or sheared); expected a rotation "
     "(max|MᵀM - I| <= 0.01)"),
    ("matrix-to-quat", ",".join(f"m{r}{c}" for r in range(4) for c in range(4)) + "\n"
     + "1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1\n" + "1,0.5,0,1,0,1,0,2,0,0,1,3,0,0,0,1\n",
     "3: 4x4 matrix has shear (its 3x3 columns are not orthogonal: max|cos| = 0.447); expected translation · "
     "rotation · scale (columns orthogonal within 0.0001)"),
    ("matrix-to-quat", "time,w,x,y,z,m00\n0,1,0,0,0,1\n",
     "1: the file mixes quaternion columns (w, x, y, z) and matrix columns (m00); expected only matrix columns"),
]


@pytest.mark.parametrize("command, text, message", BAD_INPUTS, ids=[f"{c}-{k}" for k, (c, _, _) in enumerate(BAD_INPUTS)])
def test_bad_input_one_error_line_exit_1_no_output(run_cli, tmp_path, command, text, message):
    source = tmp_path / "in.csv"
    source.write_text(text)
    before = source.read_bytes()
    out = tmp_path / "out.csv"
    extra = ["--order", "XYZ"] if "euler" in command else []
    result = run_cli(["convert", command, source, *extra, "-o", out])
    assert result.status == 1
    assert result.stderr_lines[-1] == f"Error: {source}:{message}"
    assert [line for line in result.stderr_lines if line.startswith("Error:")] == [result.stderr_lines[-1]]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.csv"]
    assert source.read_bytes() == before


def test_existing_output_is_kept_on_error(run_cli, tmp_path):
    source = tmp_path / "in.csv"
    source.write_text("w,x,y,z\n1,0,0,nope\n")
    out = tmp_path / "out.csv"
    out.write_text("previous\n")
    result = run_cli(["convert", "quat-to-matrix", source, "-o", out])
    assert result.status == 1
    assert out.read_text() == "previous\n"


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["euler-to-quat", "IN"], "Error: Missing option '--order'"),
        (["euler-to-quat", "IN", "--order", "XXY"], "Error: Invalid value for '--order'"),
        (["quat-to-euler", "IN", "--order", "XyZ"], "Error: Invalid value for '--order'"),
        (["quat-to-euler", "IN", "--order", "ZYXZ"], "Error: Invalid value for '--order'"),
        (["quat-to-matrix", "IN", "--order", "ZYX"], "Error: No such option '--order'"),
        (["quat-to-euler", "--order", "ZYX"], "Error: Missing argument 'INPUT'"),
    ],
)
def test_usage_errors_exit_2_no_output(run_cli, tmp_path, argv, expected):
    source = tmp_path / "in.csv"
    source.write_text("a,b,c\n1,2,3\n")
    out = tmp_path / "out.csv"
    argv = [str(source) if a == "IN" else a for a in argv]
    result = run_cli(["convert", *argv, "-o", out])
    assert result.status == 2, result.stderr
    assert result.stderr_lines[-1].startswith(expected)
    assert not out.exists()


def test_real_exit_statuses_through_python_m(tmp_path):
    source = tmp_path / "in.csv"
    source.write_text("w,x,y,z\n1,0,0,0\n")
    base = [sys.executable, "-m", "quatanim", "convert"]
    done = subprocess.run(base + ["quat-to-euler", str(source), "--order", "ZYX"], capture_output=True, text=True)
    assert (done.returncode, done.stdout, done.stderr) == (0, "angle1,angle2,angle3\n0.0,0.0,0.0\n", "")
    done = subprocess.run(base + ["quat-to-euler", str(source), "--order", "ZZY"], capture_output=True, text=True)
    assert done.returncode == 2 and done.stdout == ""
    source.write_text("w,x,y,z\n1,0,0\n")
    done = subprocess.run(base + ["quat-to-matrix", str(source), "-o", str(tmp_path / "m.csv")],
                          capture_output=True, text=True)
    assert done.returncode == 1
    assert done.stderr == f"Error: {source}:2: row has 3 cells but the header has 4; expected one cell per column\n"
    assert not (tmp_path / "m.csv").exists()


def test_command_modules_import_only_click_at_module_level():
    code = "import sys, quatanim.cli.convert, quatanim.cli.resample; print('numpy' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


# ------------------------------------------------------------------ keyframe files (BVH, glTF) as input

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def read_rows(path):
    """Header and columns of a written CSV: text columns as lists, the rest as float arrays."""
    import csv

    with open(path, newline="") as stream:
        header, *rows = list(csv.reader(stream))
    columns = {}
    for k, name in enumerate(header):
        cells = [row[k] for row in rows]
        columns[name] = cells if name in ("animation", "node") else np.array(cells, dtype=np.float64)
    return header, columns


def library_tracks(sample):
    """(animation, node, times, unit quaternions) of every rotation track, read by the library."""
    from quatanim import io

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        asset = io.load(str(sample))
    return [(clip.name, track.target, track.times, track.values / np.linalg.norm(track.values, axis=1)[:, None])
            for clip in asset.clips for track in clip.tracks if track.path == "rotation"]


@pytest.mark.parametrize("sample, order", [("walk.bvh", "ZXY"), ("multi_animation.glb", "xyz"),
                                           ("interpolations.gltf", "YXZ")])
def test_quat_to_euler_of_keyframe_files_matches_the_library(run_cli, tmp_path, sample, order):
    from quatanim.convert import to_euler

    out = tmp_path / "angles.csv"
    ok(run_cli(["convert", "quat-to-euler", SAMPLES / sample, "--order", order, "-o", out]))
    header, columns = read_rows(out)
    tracks = library_tracks(SAMPLES / sample)
    several = len({clip for clip, *_ in tracks}) > 1
    assert header == (["animation"] if several else []) + ["node", "time", "angle1", "angle2", "angle3"]
    angles = np.column_stack([columns["angle1"], columns["angle2"], columns["angle3"]])
    animation = columns.get("animation", [tracks[0][0]] * len(columns["node"]))
    seen = 0
    for clip, node, times, quats in tracks:
        mine = np.array([(a, n) == (clip, node) for a, n in zip(animation, columns["node"])])
        assert np.array_equal(columns["time"][mine], times)
        expected = to_euler(quats, order, degrees=True, continuous=True)
        assert np.allclose(angles[mine], expected, rtol=0, atol=1e-12)
        seen += mine.sum()
    assert seen == len(columns["node"])
    if several:  # clips in file order, time order inside a clip
        names = list(dict.fromkeys(clip for clip, *_ in tracks))
        rank = np.array([names.index(a) for a in animation])
        assert np.all(np.diff(rank) >= 0)
        assert all(np.all(np.diff(columns["time"][rank == r]) >= 0) for r in range(len(names)))


def test_quat_to_matrix_of_a_glb_matches_the_library(run_cli, tmp_path):
    from quatanim.convert import to_matrix

    out = tmp_path / "m.csv"
    ok(run_cli(["convert", "quat-to-matrix", SAMPLES / "rig.glb", "-o", out]))
    header, columns = read_rows(out)
    assert header == ["animation", "node", "time"] + [f"m{r}{c}" for r in range(3) for c in range(3)]
    matrices = np.column_stack([columns[f"m{r}{c}"] for r in range(3) for c in range(3)]).reshape(-1, 3, 3)
    for clip, node, times, quats in library_tracks(SAMPLES / "rig.glb"):
        mine = np.array([(a, n) == (clip, node) for a, n in zip(columns["animation"], columns["node"])])
        assert np.array_equal(columns["time"][mine], times)
        assert np.allclose(matrices[mine], to_matrix(quats), rtol=0, atol=1e-15)


#: A hand-written BVH, one order (ZXY) on both joints: the root spins 35° a frame in Z past 180°, the
#: arm turns -50° a frame in Z and its Y runs from -170° down through -180°, so only continuous
#: unwrapping gives the file's angles back.
def hand_bvh(frames=12):
    k = np.arange(frames)
    root = np.column_stack([35.0 * k, 20.0 * np.sin(k / 2), 30.0 * np.cos(k / 3)])
    arm = np.column_stack([-50.0 * k, 10.0 + k, -170.0 - 15.0 * k])
    positions = np.column_stack([k * 0.1, np.ones(frames), np.zeros(frames)])
    lines = ["HIERARCHY", "ROOT Root", "{", "  OFFSET 0 0 0",
             "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
             "  JOINT Arm", "  {", "    OFFSET 0 1 0", "    CHANNELS 3 Zrotation Xrotation Yrotation",
             "    End Site", "    {", "      OFFSET 0 1 0", "    }", "  }", "}",
             "MOTION", f"Frames: {frames}", "Frame Time: 0.04"]
    data = np.column_stack([positions, root, arm])
    lines += [" ".join(f"{v:.4f}" for v in row) for row in data]
    return "\n".join(lines) + "\n", np.round(root, 4), np.round(arm, 4)


def test_quat_to_euler_with_the_bvh_order_gives_the_file_angles_back(run_cli, tmp_path):
    text, root, arm = hand_bvh()
    source = tmp_path / "spin.bvh"
    source.write_text(text)
    out = tmp_path / "angles.csv"
    ok(run_cli(["convert", "quat-to-euler", source, "--order", "ZXY", "-o", out]))
    header, columns = read_rows(out)
    assert header == ["node", "time", "angle1", "angle2", "angle3"]
    assert columns["node"] == ["Root", "Arm"] * len(root)  # per frame, joints in file order
    assert np.allclose(columns["time"][::2], 0.04 * np.arange(len(root)), rtol=0, atol=1e-12)
    angles = np.column_stack([columns["angle1"], columns["angle2"], columns["angle3"]])
    assert np.allclose(angles[0::2], root, rtol=0, atol=1e-9)
    assert np.allclose(angles[1::2], arm, rtol=0, atol=1e-9)
    assert angles[0::2][-1, 0] > 360.0 and angles[1::2][-1, 2] < -300.0  # unwrapped, as in the file


@pytest.mark.parametrize("command, extra, kind", [
    ("euler-to-quat", ["--order", "ZXY"], "Euler angles"),
    ("matrix-to-quat", [], "matrices"),
])
@pytest.mark.parametrize("sample", ["walk.bvh", "rig.glb", "interpolations.gltf"])
def test_euler_and_matrix_input_must_be_csv(run_cli, tmp_path, command, extra, kind, sample):
    out = tmp_path / "out.csv"
    result = run_cli(["convert", command, SAMPLES / sample, *extra, "-o", out])
    assert result.status == 1
    label = {"bvh": "BVH", "glb": "GLB", "gltf": "glTF"}[sample.rsplit(".", 1)[1]]
    (line,) = result.stderr_lines
    assert line.startswith(f"Error: {SAMPLES / sample}: a {label} file (by its suffix) holds keyframes, not a "
                           f"table; expected a CSV table of {kind}")
    assert line.endswith(f"in a .csv file or '-' ({label} rotations are read by quat-to-euler, quat-to-matrix "
                         "and resample)")
    assert not out.exists()


def test_convert_output_help_does_not_mention_format(run_cli):
    for command in ("euler-to-quat", "quat-to-euler", "matrix-to-quat", "quat-to-matrix"):
        result = ok(run_cli(["convert", command, "--help"]))
        text = result.stdout.decode()
        assert "--format" not in text
        assert "Output CSV file; '-' writes to stdout." in " ".join(text.split())


def test_top_level_help_has_an_example_per_command():
    """`quatanim --help` (and `python -m quatanim --help`) shows an example line for every command."""
    from quatanim.cli import COMMANDS

    done = subprocess.run([sys.executable, "-m", "quatanim", "--help"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == ""
    examples = [line.split()[1] for line in done.stdout.splitlines() if line.strip().startswith("quatanim ")]
    assert set(COMMANDS) <= set(examples), set(COMMANDS) - set(examples)
    version = subprocess.run([sys.executable, "-m", "quatanim", "--version"], capture_output=True, text=True)
    from quatanim import __version__

    assert (version.returncode, version.stdout.strip()) == (0, f"quatanim, version {__version__}")
