"""Tests of quatanim.io.csv: keyframe and table reading (strict, located errors), exact writing."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from quatanim.errors import IgnoredDataWarning, InputError, RenormalizedWarning
from quatanim.io import csv as csv_io
from quatanim.io.csv import parse as csv_parse  # the reader's chunk size lives there
from quatanim.track import Asset, Clip, Track

SAMPLES = Path(__file__).resolve().parent.parent / "samples"


def write(tmp_path, text, name="keys.csv", mode="w"):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8", newline="")
    return str(path)


def same_rotation(p, q, atol=1e-12):
    """q and -q are the same rotation: compare up to sign, per row."""
    p, q = np.asarray(p), np.asarray(q)
    d = np.abs(np.sum(p * q, axis=-1))
    return np.allclose(d, 1.0, atol=atol)


def tracks_by(asset):
    return {(t.target, t.path): t for t in asset.clips[0].tracks}


# ------------------------------------------------------------------ the samples


def test_walk_cycle_sample():
    asset = csv_io.read(str(SAMPLES / "walk_cycle.csv"))
    assert asset.format == "csv" and asset.source.node is False
    (clip,) = asset.clips
    assert clip.name == "walk_cycle"
    (track,) = clip.tracks
    assert (track.target, track.path, track.interpolation) == ("walk_cycle", "rotation", "LINEAR")
    assert np.allclose(np.linalg.norm(track.values, axis=1), 1.0, atol=1e-15)
    steps = np.diff(track.times)
    assert steps.max() - steps.min() > 0.05  # irregular key times
    assert np.array_equal(track.values[0], track.values[-1])  # the loop closes


def test_spinning_top_sample_has_keys_on_opposite_hemispheres():
    (track,) = csv_io.read(str(SAMPLES / "spinning_top.csv")).clips[0].tracks
    dots = np.sum(track.values[1:] * track.values[:-1], axis=1)
    assert (dots < 0).sum() == 2  # the two gaps of 216 degrees of spin
    assert (dots > 0.8).sum() == len(dots) - 3


def test_rig_sample_nodes_in_order_of_first_appearance():
    asset = csv_io.read(str(SAMPLES / "rig.csv"))
    layout = asset.source
    assert (layout.node, layout.translation, layout.scale) == (True, True, True)
    clip = asset.clips[0]
    assert clip.targets() == ["root", "spine", "chest", "head"]
    by = tracks_by(asset)
    assert by[("head", "rotation")].times.size == 8
    assert np.array_equal(by[("spine", "translation")].times, by[("spine", "rotation")].times)
    assert by[("chest", "scale")].values[:, 0].max() > 1.0


# ------------------------------------------------------------------ awkward but valid


PLAIN = "time,w,x,y,z\n0,1,0,0,0\n0.5,0.7071067811865476,0.7071067811865476,0,0\n"


@pytest.mark.parametrize(
    "text",
    [
        PLAIN.replace("\n", "\r\n"),
        "\ufeff" + PLAIN,
        '"time", "w","x",  "y","z"\n0,1,0,0,0\n0.5,0.7071067811865476,0.7071067811865476,0,0\n',
        " Time , W ,X,y,  Z\n0,1,0,0,0\n0.5,0.7071067811865476,0.7071067811865476,0,0\n",
        "x,w,time,z,y\n0,1,0,0,0\n0.7071067811865476,0.7071067811865476,0.5,0,0\n",
        "\n" + PLAIN.replace("\n0.5", "\n\n\n0.5") + "\n\n",
        "time,w,x,y,z\n 0 , 1 ,0,0,0\n0.5,  0.7071067811865476,0.7071067811865476,0,0\n",
    ],
    ids=["crlf", "bom", "quoted-header", "case-and-spaces", "any-order", "blank-lines", "spaces-in-cells"],
)
def test_awkward_layouts_read_like_the_plain_file(tmp_path, text):
    expected = csv_io.read(write(tmp_path, PLAIN, "plain.csv")).clips[0].tracks[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        track = csv_io.read(write(tmp_path, text)).clips[0].tracks[0]
    assert np.array_equal(track.times, expected.times)
    assert np.array_equal(track.values, expected.values)


def test_bom_and_crlf_together(tmp_path):
    data = ("\ufeff" + PLAIN).replace("\n", "\r\n").encode("utf-8")
    track = csv_io.read(write(tmp_path, data)).clips[0].tracks[0]
    assert track.times.tolist() == [0.0, 0.5]


def test_unknown_columns_ignored_with_a_warning(tmp_path):
    path = write(tmp_path, "time,w,x,y,z,comment,\n0,1,0,0,0,start,\n1,1,0,0,0,end,\n")
    with pytest.warns(IgnoredDataWarning) as record:
        asset = csv_io.read(path)
    assert len(record) == 1
    assert str(record[0].message) == (
        f"{path}:1: ignoring columns 'comment', (unnamed column 7); "
        "quatanim reads node, time, w, x, y, z, tx, ty, tz, sx, sy, sz"
    )
    assert asset.clips[0].tracks[0].times.tolist() == [0.0, 1.0]


def test_rows_of_a_node_need_not_be_contiguous(tmp_path):
    path = write(tmp_path, "node,time,w,x,y,z\nb,0,1,0,0,0\na,0,0,1,0,0\nb,1,0,0,1,0\n b ,2,0,0,0,1\na,3,1,0,0,0\n")
    asset = csv_io.read(path)
    by = tracks_by(asset)
    assert asset.clips[0].targets() == ["b", "a"]  # order of first appearance
    assert by[("b", "rotation")].times.tolist() == [0.0, 1.0, 2.0]  # " b " is "b": names are trimmed
    assert by[("a", "rotation")].times.tolist() == [0.0, 3.0]
    assert np.array_equal(by[("b", "rotation")].values, [[1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def test_stdin_is_named_stdin(tmp_path, monkeypatch):
    import io

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(PLAIN.encode())))
    asset = csv_io.read("-")
    assert asset.clips[0].name == "stdin" and asset.path == "-"
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"time,w,x,y,z\n0,1,0,0,zz\n")))
    with pytest.raises(InputError, match=r"^<stdin>:2: column 'z' is not a number \('zz'\)"):
        csv_io.read("-")


def test_keys_slightly_off_unit_are_normalised_silently(tmp_path):
    q = np.array([1.0, 2.0, 3.0, 4.0]) / np.sqrt(30.0) * (1.0 + 5e-6)
    path = write(tmp_path, "time,w,x,y,z\n0," + ",".join(map(repr, q.tolist())) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        (track,) = csv_io.read(path).clips[0].tracks
    assert np.allclose(track.values, np.array([[1.0, 2.0, 3.0, 4.0]]) / np.sqrt(30.0), atol=1e-15)


def test_keys_off_unit_are_renormalised_with_a_warning(tmp_path):
    path = write(tmp_path, "time,w,x,y,z\n0,1,0,0,0\n1,0,0,0,1.02\n2,0,2,0,0\n")
    with pytest.warns(RenormalizedWarning) as record:
        (track,) = csv_io.read(path).clips[0].tracks
    assert str(record[0].message) == (
        f"{path}:3: 2 keys with |q| off 1 by more than 1e-05 (largest 1, line 4) renormalised; "
        "expected unit quaternions"
    )
    assert np.array_equal(track.values, [[1, 0, 0, 0], [0, 0, 0, 1], [0, 1, 0, 0]])


def test_per_key_rows_and_norms_in_track_meta(tmp_path):
    # Blank line 4 and a quoted line break (rows 6-7) shift the file lines; nodes interleave.
    text = ('node,time,w,x,y,z,tx,ty,tz\n'
            'a,0,2,0,0,0,0,0,0\n'
            'b,0,1,0,0,0,0,0,0\n'
            '\n'
            'a,1,0,0.6,0.8,0,0,0,0\n'
            '"b\n",1,0,0,0,1.5,0,0,0\n'
            'b,2,0,0,3,4,0,0,0\n')
    with pytest.warns(RenormalizedWarning):
        by = tracks_by(csv_io.read(write(tmp_path, text)))
    assert sorted(by) == [("a", "rotation"), ("a", "translation"), ("b", "rotation"), ("b", "translation")]
    a, b = by[("a", "rotation")], by[("b", "rotation")]
    assert a.meta["rows"].tolist() == [2, 5] and b.meta["rows"].tolist() == [3, 6, 8]
    assert a.meta["rows"].dtype.kind == "i"
    assert np.allclose(a.meta["norms"], [2.0, 1.0], rtol=0, atol=1e-15)
    assert np.allclose(b.meta["norms"], [1.0, 1.5, 5.0], rtol=0, atol=1e-15)
    assert np.allclose(np.linalg.norm(b.values, axis=1), 1.0, atol=1e-15)  # the values are normalised
    assert by[("b", "translation")].meta["rows"].tolist() == [3, 6, 8]
    assert "norms" not in by[("b", "translation")].meta


def test_per_key_meta_across_chunks(tmp_path, monkeypatch):
    monkeypatch.setattr(csv_parse, "CHUNK_ROWS", 3)
    rows = [f"{'ab'[k % 2]},{k // 2},{1 + k / 100!r},0,0,0" for k in range(10)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RenormalizedWarning)
        by = tracks_by(csv_io.read(write(tmp_path, "node,time,w,x,y,z\n" + "\n".join(rows) + "\n")))
    assert by[("a", "rotation")].meta["rows"].tolist() == [2, 4, 6, 8, 10]
    assert by[("b", "rotation")].meta["rows"].tolist() == [3, 5, 7, 9, 11]
    assert np.allclose(by[("b", "rotation")].meta["norms"], [1.01, 1.03, 1.05, 1.07, 1.09], rtol=0, atol=1e-15)


def test_translation_and_scale_columns(tmp_path):
    path = write(tmp_path, "time,w,x,y,z,sx,sy,sz,tx,ty,tz\n0,1,0,0,0,1,2,3,4,5,6\n")
    by = tracks_by(csv_io.read(path))
    assert by[("keys", "translation")].values.tolist() == [[4, 5, 6]]
    assert by[("keys", "scale")].values.tolist() == [[1, 2, 3]]


def test_quoted_line_break_counts_lines(tmp_path):
    path = write(tmp_path, 'node,time,w,x,y,z\n"left\nhand",0,1,0,0,0\nhead,0,1,0,0,0\nhead,x,1,0,0,0\n')
    with pytest.raises(InputError) as caught:
        csv_io.read(path)
    assert str(caught.value) == f"{path}:5: column 'time' is not a number ('x'); expected a decimal number"


# ------------------------------------------------------------------ bad keyframe files


BAD_KEYS = [
    ("", "1: empty file; expected a header row such as 'time,w,x,y,z' and rows of values"),
    ("\n\n", "1: empty file; expected a header row such as 'time,w,x,y,z' and rows of values"),
    ("time,w,x,y,z\n", "1: the header (time, w, x, y, z) has no rows below it; expected at least one row of values"),
    ("time,w,x,y,z\n0,1,0,0,0\n1,abc,0,0,0\n", "3: column 'w' is not a number ('abc'); expected a decimal number"),
    ("time,W,x,y,z\n0,,0,0,0\n", "2: column 'W' is empty; expected a decimal number"),
    ("time,w,x,y,z\n0,1,0,0,0\n1,nan,0,0,0\n", "3: column 'w' is not finite ('nan'); expected a finite decimal number"),
    ("time,w,x,y,z\ninf,1,0,0,0\n", "2: column 'time' is not finite ('inf'); expected a finite decimal number"),
    ("time,w,x,y,z\n0,1,0,0\n", "2: row has 4 cells but the header has 5; expected one cell per column"),
    ("time,w,x,y,z\n0,1,0,0,0,7\n", "2: row has 6 cells but the header has 5; expected one cell per column"),
    ("time,w,x,y,z\n0,0,0,0,0\n",
     "2: zero quaternion (w, x, y, z) = (0.0, 0.0, 0.0, 0.0); expected a non-zero quaternion (a rotation)"),
    ("time,w,x,y,z\n0,1,0,0,0\n0,1,0,0,0\n",
     "3: column 'time' is not increasing (0.0 after 0.0 on line 2); expected strictly increasing key times"),
    ("node,time,w,x,y,z\na,1,1,0,0,0\nb,0,1,0,0,0\na,0.5,1,0,0,0\n",
     "4: column 'time' is not increasing (0.5 after 1.0 on line 2); expected strictly increasing key times of node 'a'"),
    ("node,time,w,x,y,z\na,0,1,0,0,0\n  ,1,1,0,0,0\n", "3: column 'node' is empty; expected a node name"),
    ("w,x,y,z\n1,0,0,0\n",
     "1: missing column 'time'; expected a time column with the key times in seconds (time, t, seconds, "
     "time (seconds), time_s, timestamp), or a 'frame' column with --frame-rate (the header has: w, x, y, z)"),
    ("time,x,y,z\n0,0,0,0\n", "1: " + "ambiguous header: 'x' (column 2), 'y' (column 3), 'z' (column 4) could be a translation or a quaternion without w; expected a w column beside x, y, z for a quaternion, or --columns to say which (e.g. --columns w=NAME,x=x,y=y,z=z or tx=x,ty=y,tz=z) (the header has: time, x, y, z)"),
    ("time,qx,qy,qz\n0,0,0,0\n",
     "1: missing column 'w'; expected quaternion columns w, x, y, z (the header has: time, qx, qy, qz)"),
    ("time,w,x,y,z,W\n0,1,0,0,0,1\n", "1: duplicate column 'W' (columns 2 and 6); expected each column once"),
    ("time,w,x,y,z,yaw,pitch,roll\n0,1,0,0,0,0,0,0\n",
     "1: the file mixes quaternion columns (w, x, y, z) and Euler angle columns (yaw, pitch, roll); "
     "expected only quaternion columns"),
    ("time,w,x,y,z,m00\n0,1,0,0,0,1\n",
     "1: the file mixes quaternion columns (w, x, y, z) and matrix columns (m00); expected only quaternion columns"),
    ("time,m00,m01,m02,m10,m11,m12,m20,m21,m22\n0,1,0,0,0,1,0,0,0,1\n",
     "1: missing column 'w'; expected quaternion columns w, x, y, z (for matrices run `quatanim convert "
     "matrix-to-quat` first) (the header has: time, m00, m01, m02, m10, m11, m12, m20, m21, m22)"),
    ("time,w,x,y,z,tx,ty\n0,1,0,0,0,1,2\n",
     "1: missing column 'tz'; expected translation columns tx, ty, tz together (the header has: time, w, x, y, z, tx, ty)"),
    (b"time,w,x,y,z\n0,\xff1,0,0,0\n", "2: column 'w' is not valid UTF-8 text (b'\\xff1'); expected UTF-8 text"),
    (b"time,w,x,y,\xfe\n0,1,0,0,0\n", "1: the header is not valid UTF-8 text (b'\\xfe'); expected UTF-8 text"),
    (b"node,time,w,x,y,z\n\xfe,0,1,0,0,0\n", "2: column 'node' is not valid UTF-8 text (b'\\xfe'); expected UTF-8 text"),
    ('time,"w\nx",y,z\n0,1,0,0\n',
     "1: the header cell 'w\\nx' spans several lines (an unclosed '\"'?); expected a header row on one line"),
    ('time,"w,x,y,z\n0,1,0,0,0\n',
     "1: a quoted cell is never closed (the '\"' runs to the end of the file); expected a closing '\"'"),
    ('time,w,x,y,z\n0,1,0,0,0\n\n1,"1\n",0,0,0\n2,"1,0,0,0\n3,1,0,0,0\n',
     "6: a quoted cell is never closed (the '\"' runs to the end of the file); expected a closing '\"'"),
    ('time,w,x,y,z\n0,"1"5,0,0,0\n',
     "2: text after the closing '\"' of a quoted cell; expected a comma or the end of the line after a closing '\"'"),
    ("time;w;x,y;z\n0;1;0;0;0\n", "1: the header mixes separators (',' and ';'); expected one separator: commas, "
                                   "semicolons or tabs"),
    ("time;w;x;y;z\n0;1;0;0;0\n0,5,1,0,0,0\n", "3: row has 1 cell but the header has 5 (the header is "
                                                 "';'-separated; this row seems to use ','); expected one cell per column"),
    ("time|w|x|y|z\n0|1|0|0|0\n", "1: the header 'time|w|x|y|z' is a single column; expected columns separated "
                                   "with commas, semicolons or tabs such as time,w,x,y,z (the file seems to use '|')"),
    ("time,w,x,y,z\n0,1,0,0,0\n".encode("utf-16"), "1: the file is UTF-16 text (it starts with a UTF-16 byte-order "
                                                   "mark); expected UTF-8 text (save the CSV as UTF-8)"),
    ("time,w,x,y,z\n0,1,0,0,0\n1," + "1234567890" * 5 + "x,0,0,0\n",
     "3: column 'w' is not a number ('123456789012345678901234567890123456789…'); expected a decimal number"),
]


@pytest.mark.parametrize("text, message", BAD_KEYS, ids=[f"bad-{k}" for k in range(len(BAD_KEYS))])
def test_bad_keyframe_files(tmp_path, text, message):
    path = write(tmp_path, text)
    before = Path(path).read_bytes()
    with pytest.raises(InputError) as caught:
        csv_io.read(path)
    assert str(caught.value) == f"{path}:{message}"
    assert Path(path).read_bytes() == before


def test_missing_file(tmp_path):
    path = str(tmp_path / "missing.csv")
    with pytest.raises(InputError) as caught:
        csv_io.read(path)
    assert str(caught.value) == f"{path}: cannot read: no such file or directory; expected an existing, readable CSV file"


def test_oversized_cell_is_an_error_not_a_hang(tmp_path):
    path = write(tmp_path, "time,w,x,y,z\n0,1,0,0," + '"' + "9" * 200_000 + '"\n')
    with pytest.raises(InputError, match=r":2: not valid CSV \(field larger than field limit"):
        csv_io.read(path)


# ------------------------------------------------------------------ chunk boundaries


def test_errors_and_nodes_across_chunks(tmp_path, monkeypatch):
    monkeypatch.setattr(csv_parse, "CHUNK_ROWS", 7)
    rows = [f"{'ab'[k % 2]},{k // 2},1,0,0,0" for k in range(40)]
    path = write(tmp_path, "node,time,w,x,y,z\n" + "\n".join(rows) + "\n")
    asset = csv_io.read(path)
    by = tracks_by(asset)
    assert by[("a", "rotation")].times.tolist() == list(range(20))
    assert by[("b", "rotation")].times.tolist() == list(range(20))
    rows[30] = "a,15,1,0,zero,0"
    path = write(tmp_path, "node,time,w,x,y,z\n" + "\n".join(rows) + "\n")
    with pytest.raises(InputError, match=r":32: column 'y' is not a number \('zero'\)"):
        csv_io.read(path)
    rows[30] = ",15,1,0,0,0"
    path = write(tmp_path, "node,time,w,x,y,z\n" + "\n".join(rows) + "\n")
    with pytest.raises(InputError, match=r":32: column 'node' is empty"):
        csv_io.read(path)


# ------------------------------------------------------------------ convert tables


def test_read_euler_takes_the_three_numeric_columns_in_file_order(tmp_path):
    path = write(tmp_path, "roll,node,label,yaw,time,pitch\n1,a,x,2,0.0,3\n4,b,y,5,1e-3,6\n")
    with pytest.warns(IgnoredDataWarning, match=r"ignoring column 'label'"):
        table = csv_io.read_euler(path)
    assert table.values.tolist() == [[1, 2, 3], [4, 5, 6]]
    assert table.passthrough == [("node", ["a", "b"]), ("time", ["0.0", "1e-3"])]
    assert table.lines.tolist() == [2, 3]


@pytest.mark.parametrize(
    "text, message",
    [
        ("time,a,b\n0,1,2\n", "found 2 numeric columns besides time and node ('a', 'b'); expected exactly three "
                              "Euler angle columns (first, second, third rotation of --order)"),
        ("a,b,c,d\n0,1,2,3\n", "found 4 numeric columns besides time and node ('a', 'b', 'c', 'd'); expected "
                               "exactly three Euler angle columns (first, second, third rotation of --order)"),
        ("time,w,x,y,z\n0,1,0,0,0\n", "the file has quaternion columns (w, x, y, z); expected three Euler angle "
                                      "columns (and optionally time, node)"),
        ("yaw,pitch,roll,m00\n0,1,2,3\n", "the file has matrix columns (m00); expected three Euler angle columns "
                                          "(and optionally time, node)"),
    ],
)
def test_bad_euler_tables(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(InputError) as caught:
        csv_io.read_euler(path)
    assert str(caught.value) == f"{path}:1: {message}"


def test_read_matrices_rows_and_columns(tmp_path):
    names = [f"m{r}{c}" for r in range(4) for c in range(4)]
    matrix = np.arange(16.0).reshape(4, 4)
    order = np.random.default_rng(3).permutation(16)
    header = ",".join(names[k] for k in order)
    row = ",".join(repr(matrix.ravel().tolist()[k]) for k in order)
    table = csv_io.read_matrices(write(tmp_path, f"{header}\n{row}\n"))
    assert np.array_equal(table.values[0], matrix)  # m<row><column>


@pytest.mark.parametrize(
    "header, message",
    [
        ("m00,m01,m02,m10,m11,m12,m20,m21",
         "found 8 matrix columns (missing m22); expected m00 … m22 (9) or m00 … m33 (16)"),
        ("m00,m01,m02,m10,m11,m12,m20,m21,m22,m03",
         "found 10 matrix columns (missing m13, m23, m30, m31, m32, m33); expected m00 … m22 (9) or m00 … m33 (16)"),
        ("time,a,b", "missing matrix columns; expected m00 … m22 (9) or m00 … m33 (16), m<row><column> "
                     "(the header has: time, a, b)"),
    ],
)
def test_bad_matrix_tables(tmp_path, header, message):
    cells = ",".join("0" for _ in header.split(","))
    path = write(tmp_path, f"{header}\n{cells}\n")
    with pytest.raises(InputError) as caught:
        csv_io.read_matrices(path)
    assert str(caught.value) == f"{path}:1: {message}"


def test_apply_names_the_line_of_the_failing_row(tmp_path):
    path = write(tmp_path, "node,v\na,1\nb,2\n\na,-3\nb,4\n")
    columns = csv_io._scan(path, lambda header, first: csv_io._Spec(numeric={"v": 1}, node=0))
    table = csv_io._table(columns, columns.numeric["v"])

    def positive(values):  # no `index` attribute: found by bisection
        if np.any(np.asarray(values) <= 0):
            raise InputError("expected values > 0")
        return np.asarray(values) * 2

    with pytest.raises(InputError) as caught:
        csv_io.apply(table, positive, table.values)
    assert str(caught.value) == f"{path}:5: expected values > 0"
    table_ok = csv_io._table(columns, np.abs(columns.numeric["v"]))
    result = csv_io.apply(table_ok, positive, table_ok.values, per_node=True)
    assert result.tolist() == [2, 4, 6, 8]


# ------------------------------------------------------------------ writing


def test_written_numbers_round_trip_exactly(tmp_path):
    rng = np.random.default_rng(7)
    quats = rng.normal(size=(200, 4))
    quats /= np.linalg.norm(quats, axis=1)[:, None]
    quats[0] = [1.0, 0.0, 0.0, 0.0]
    times = np.cumsum(rng.uniform(1e-3, 0.2, size=200))
    translation = rng.normal(scale=1e3, size=(200, 3))
    track = Track("joint", "rotation", times, quats)
    moved = Track("joint", "translation", times, translation)
    asset = Asset([Clip("c", [track, moved])], path=None, format="gltf")
    out = str(tmp_path / "out.csv")
    csv_io.write(asset, out)
    text = Path(out).read_text()
    assert text.splitlines()[0] == "node,time,w,x,y,z,tx,ty,tz"
    assert text.splitlines()[1].startswith(f"joint,{float(times[0])!r},1.0,0.0,0.0,0.0,")
    back = tracks_by(csv_io.read(out))
    assert np.array_equal(back[("joint", "rotation")].times, times)
    # unit keys come back bit for bit (up to the renormalisation's last ulp)
    assert np.allclose(back[("joint", "rotation")].values, quats, rtol=0, atol=4e-16)
    assert np.array_equal(back[("joint", "translation")].values, translation)


def test_write_keeps_the_csv_layout(tmp_path):
    source = write(tmp_path, "time,w,x,y,z\n0,1,0,0,0\n1,0,1,0,0\n", "in.csv")
    out = str(tmp_path / "out.csv")
    csv_io.write(csv_io.read(source), out)
    assert Path(out).read_text() == "time,w,x,y,z\n0.0,1.0,0.0,0.0,0.0\n1.0,0.0,1.0,0.0,0.0\n"


def test_write_refuses_to_overwrite_the_input(tmp_path):
    source = write(tmp_path, "time,w,x,y,z\n0,1,0,0,0\n", "in.csv")
    before = Path(source).read_bytes()
    from quatanim.errors import OutputError

    with pytest.raises(OutputError):
        csv_io.write(csv_io.read(source), source, inputs=[source])
    assert Path(source).read_bytes() == before


# ------------------------------------------------------------------ memory


def _peak_read(path: str) -> tuple[int, int]:
    program = (
        "import resource, sys\n"
        "import numpy, quatanim.io.csv as c, quatanim.track\n"
        "base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "asset = c.read(sys.argv[1])\n"
        "print(base, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    out = subprocess.run([sys.executable, "-c", program, path], capture_output=True, text=True, check=True)
    base, peak = map(int, out.stdout.split())
    return base * 1024, peak * 1024


def _big_csv(path: Path, rows: int) -> int:
    rng = np.random.default_rng(11)
    with open(path, "w") as stream:
        stream.write("node,time,w,x,y,z\n")
        block = 100_000
        for start in range(0, rows, block):
            count = min(block, rows - start)
            quats = rng.normal(size=(count, 4))
            quats /= np.linalg.norm(quats, axis=1)[:, None]
            times = (start + np.arange(count)) // 4 / 30.0
            nodes = np.array(["hip", "knee", "ankle", "toe"])[np.arange(start, start + count) % 4]
            lines = (f"{n},{t!r},{q[0]!r},{q[1]!r},{q[2]!r},{q[3]!r}" for n, t, q in zip(nodes, times.tolist(), quats.tolist()))
            stream.write("\n".join(lines) + "\n")
    return os.path.getsize(path)


def test_large_file_is_read_within_a_small_multiple_of_its_size(tmp_path):
    size = _big_csv(tmp_path / "big.csv", 300_000)
    base, peak = _peak_read(str(tmp_path / "big.csv"))
    assert peak - base < 3 * size, (size, peak - base)


@pytest.mark.slow
def test_one_gigabyte_file(tmp_path):
    size = _big_csv(tmp_path / "big.csv", 11_000_000)
    assert size > 1e9
    base, peak = _peak_read(str(tmp_path / "big.csv"))
    assert peak - base < 3 * size, (size, peak - base)


@pytest.mark.parametrize("scale", [1e160, 1e300])
def test_huge_finite_keys_are_renormalised_not_zeroed(tmp_path, scale):
    # |q|² overflows float64; |q| = 5 * scale does not.
    path = write(tmp_path, f"time,w,x,y,z\n0,1,0,0,0\n1,{3 * scale!r},0,0,{4 * scale!r}\n")
    with pytest.warns(RenormalizedWarning, match=r"largest [0-9.]+e\+[0-9]+, line 3"):
        (track,) = csv_io.read(path).clips[0].tracks
    assert np.allclose(track.values[1], [0.6, 0.0, 0.0, 0.8], rtol=0, atol=1e-15)
    assert np.allclose(track.meta["norms"] / scale, [1 / scale, 5.0], rtol=1e-15, atol=0)
