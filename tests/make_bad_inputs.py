"""Write the corpus of hand-made bad inputs, ``tests/bad_inputs/``, and its ``expected.json``.

Each case is one small file named for the mistake it contains, the command to run on it and
the one stderr line that command must print. The expected lines were written from the error
contract of the hardening issue and from what a user needs to fix the file:

    Error: <where>: <what was wrong>; <what was expected>

where ``<where>`` is the file and line for CSV and BVH (``walk.csv:17``; the header is line
1) and the file and element for glTF (``rig.gltf: animations[0].samplers[0].input``). They
were not copied from the program's output. Where the program's own wording turned out to say
the same (or more) it was reviewed and adopted; those cases carry ``"reviewed": true``.

Run ``python tests/make_bad_inputs.py`` to rewrite the corpus (deterministic: the same bytes
every time); ``tests/test_bad_inputs.py`` checks that the committed files match this script.
"""

from __future__ import annotations

import base64
import json
import os
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
CORPUS = os.path.join(HERE, "bad_inputs")

#: Command templates; ``{input}`` is the corpus file (relative, run from the corpus directory)
#: and ``{output}`` a path in an empty temporary directory.
RESAMPLE_CSV = ["resample", "{input}", "--fps", "30", "-o", "{output}/out.csv"]
RESAMPLE_GLB = ["resample", "{input}", "--fps", "30", "-o", "{output}/out.glb"]

CASES: list[dict] = []


#: Cases whose expected line is the program's wording, adopted after review because it says what
#: the contract asks (where, what was wrong, what was expected) at least as well as ours did.
REVIEWED = {
    "bvh_empty_file.bvh", "bvh_motion_row_too_short.bvh", "bvh_fewer_rows_than_frames.bvh",
    "csv_matrix_reflection.csv", "csv_matrix_with_shear.csv", "csv_nul_byte_in_row.csv", "gltf_missing_bin_file.gltf",
}


def case(name: str, data: bytes, expected: str, args=None, status: int = 1, note: str = "") -> None:
    """Register a corpus file. ``expected`` is the whole stderr line; ``{corpus}`` stands for the corpus directory."""
    if args is None:
        args = RESAMPLE_GLB if name.endswith((".gltf", ".glb")) else RESAMPLE_CSV
    CASES.append({"file": name, "data": data, "args": args, "status": status, "stderr": expected, "note": note,
                  "reviewed": name in REVIEWED})


def json_position(data: bytes) -> str:
    """``line L column C: <message>`` of the first JSON syntax error, as Python's json module locates it."""
    try:
        json.loads(data)
    except json.JSONDecodeError as error:
        return f"line {error.lineno} column {error.colno}: {error.msg}"
    raise AssertionError("expected invalid JSON")


def text(*lines: str) -> bytes:
    return "".join(line + "\n" for line in lines).encode("utf-8")


# ----------------------------------------------------------------------------------- CSV

GOOD_ROWS = ("0,1,0,0,0", "0.5,0.7071067811865476,0,0,0.7071067811865476", "1,0,0,0,1")

case("csv_empty_file.csv", b"",
     "Error: csv_empty_file.csv:1: empty file; expected a header row such as 'time,w,x,y,z' and rows of values")
case("csv_only_blank_lines.csv", b"\n  \n\n",
     "Error: csv_only_blank_lines.csv:1: empty file; expected a header row such as 'time,w,x,y,z' and rows of values")
case("csv_header_without_rows.csv", text("time,w,x,y,z"),
     "Error: csv_header_without_rows.csv:1: the header (time, w, x, y, z) has no rows below it; "
     "expected at least one row of values")
case("csv_missing_time_column.csv", text("w,x,y,z", "1,0,0,0", "0,0,0,1"),
     "Error: csv_missing_time_column.csv:1: missing column 'time'; expected a time column with the key times "
     "in seconds (time, t, seconds, time (seconds), time_s, timestamp), or a 'frame' column with --frame-rate "
     "(the header has: w, x, y, z)",
     note="resample requires a time column (or frame numbers and --frame-rate)")
case("csv_missing_w_column.csv", text("time,qx,qy,qz", "0,0,0,0", "1,0,0,1"),
     "Error: csv_missing_w_column.csv:1: missing column 'w'; expected quaternion columns w, x, y, z "
     "(the header has: time, qx, qy, qz)")
case("csv_xyz_without_w.csv", text("time,x,y,z", "0,0,0,0", "1,0,0,1"),
     "Error: csv_xyz_without_w.csv:1: ambiguous header: 'x' (column 2), 'y' (column 3), 'z' (column 4) could be "
     "a translation or a quaternion without w; expected a w column beside x, y, z for a quaternion, or --columns "
     "to say which (e.g. --columns w=NAME,x=x,y=y,z=z or tx=x,ty=y,tz=z) (the header has: time, x, y, z)",
     note="issue 21: never a guess")
case("csv_two_w_columns.csv", text("time,w,x,y,z,qw", "0,1,0,0,0,1"),
     "Error: csv_two_w_columns.csv:1: ambiguous header: columns 'w' (column 2) and 'qw' (column 6) all name the "
     "quaternion's w; expected one column for w (choose it with --columns w=NAME)")
case("csv_frame_without_frame_rate.csv", text("frame,qw,qx,qy,qz", "0,1,0,0,0", "30,0,0,0,1"),
     "Error: csv_frame_without_frame_rate.csv:1: the header has a frame column ('frame') but no time column; "
     "expected --frame-rate F to give the times (time = frame / F), or a time column in seconds",
     status=2, note="a usage error naming the option (issue 21)")
case("csv_duplicate_column_x.csv", text("time,w,x,x,y,z", "0,1,0,0,0,0"),
     "Error: csv_duplicate_column_x.csv:1: duplicate column 'x' (columns 3 and 4); expected each column once")
case("csv_row_with_too_many_cells.csv", text("time,w,x,y,z", GOOD_ROWS[0], GOOD_ROWS[1] + ",7", GOOD_ROWS[2]),
     "Error: csv_row_with_too_many_cells.csv:3: row has 6 cells but the header has 5; expected one cell per column")
case("csv_row_with_too_few_cells.csv", text("time,w,x,y,z", GOOD_ROWS[0], GOOD_ROWS[1], "1,0,0,0"),
     "Error: csv_row_with_too_few_cells.csv:4: row has 4 cells but the header has 5; expected one cell per column")
case("csv_nan_in_w.csv", text("time,w,x,y,z", GOOD_ROWS[0], "0.5,nan,0,0,0", GOOD_ROWS[2]),
     "Error: csv_nan_in_w.csv:3: column 'w' is not finite ('nan'); expected a finite decimal number")
case("csv_inf_in_time.csv", text("time,w,x,y,z", GOOD_ROWS[0], "inf,1,0,0,0"),
     "Error: csv_inf_in_time.csv:3: column 'time' is not finite ('inf'); expected a finite decimal number")
case("csv_number_too_large_in_x.csv", text("time,w,x,y,z", GOOD_ROWS[0], "0.5,1,1e999,0,0"),
     "Error: csv_number_too_large_in_x.csv:3: column 'x' is not finite ('1e999'); expected a finite decimal number")
case("csv_text_in_x.csv", text("time,w,x,y,z", GOOD_ROWS[0], "0.5,1,abc,0,0"),
     "Error: csv_text_in_x.csv:3: column 'x' is not a number ('abc'); expected a decimal number")
case("csv_time_with_unit_suffix.csv", text("time,w,x,y,z", "0s,1,0,0,0", "0.5s,1,0,0,0"),
     "Error: csv_time_with_unit_suffix.csv:2: column 'time' is not a number ('0s'); expected a decimal number")
case("csv_empty_cell_in_y.csv", text("time,w,x,y,z", GOOD_ROWS[0], "0.5,1,0,,0"),
     "Error: csv_empty_cell_in_y.csv:3: column 'y' is empty; expected a decimal number")
case("csv_zero_quaternion.csv", text("time,w,x,y,z", GOOD_ROWS[0], "0.5,0,0,0,0", GOOD_ROWS[2]),
     "Error: csv_zero_quaternion.csv:3: zero quaternion (w, x, y, z) = (0.0, 0.0, 0.0, 0.0); "
     "expected a non-zero quaternion (a rotation)")
case("csv_duplicate_time.csv", text("time,w,x,y,z", GOOD_ROWS[0], GOOD_ROWS[1], "0.5,1,0,0,0"),
     "Error: csv_duplicate_time.csv:4: column 'time' is not increasing (0.5 after 0.5 on line 3); "
     "expected strictly increasing key times")
case("csv_decreasing_time.csv", text("time,w,x,y,z", GOOD_ROWS[0], GOOD_ROWS[2], "0.5,1,0,0,0"),
     "Error: csv_decreasing_time.csv:4: column 'time' is not increasing (0.5 after 1.0 on line 3); "
     "expected strictly increasing key times")
case("csv_time_decreasing_within_node.csv",
     text("node,time,w,x,y,z", "a,0,1,0,0,0", "b,0,1,0,0,0", "a,1,1,0,0,0", "b,2,1,0,0,0", "a,0.5,1,0,0,0"),
     "Error: csv_time_decreasing_within_node.csv:6: column 'time' is not increasing (0.5 after 1.0 on line 4); "
     "expected strictly increasing key times of node 'a'")
case("csv_empty_node_name.csv", text("node,time,w,x,y,z", "hip,0,1,0,0,0", "  ,0.5,1,0,0,0"),
     "Error: csv_empty_node_name.csv:3: column 'node' is empty; expected a node name")
case("csv_node_name_not_utf8.csv", b"node,time,w,x,y,z\nh\xe4ft,0,1,0,0,0\n",
     "Error: csv_node_name_not_utf8.csv:2: column 'node' is not valid UTF-8 text (b'h\\xe4ft'); expected UTF-8 text",
     note="Latin-1 'hoft' with a-umlaut")
case("csv_header_not_utf8.csv", b"time,w,x,y,z,n\xe4me\n0,1,0,0,0,a\n",
     "Error: csv_header_not_utf8.csv:1: the header is not valid UTF-8 text (b'n\\xe4me'); expected UTF-8 text")
case("csv_utf16_encoded.csv", "time,w,x,y,z\n0,1,0,0,0\n".encode("utf-16"),
     "Error: csv_utf16_encoded.csv:1: the file is UTF-16 text (it starts with a UTF-16 byte-order mark); "
     "expected UTF-8 text (save the CSV as UTF-8)",
     note="what spreadsheet programs write for 'Unicode text'")
case("csv_nul_byte_in_row.csv", b"time,w,x,y,z\n0,1\x00,0,0,0\n",
     "Error: csv_nul_byte_in_row.csv:2: column 'w' is not a number ('1\\x00'); expected a decimal number")
case("csv_mixes_quaternion_and_euler_columns.csv", text("time,w,x,y,z,yaw,pitch,roll", "0,1,0,0,0,0,0,0"),
     "Error: csv_mixes_quaternion_and_euler_columns.csv:1: the file mixes quaternion columns (w, x, y, z) and "
     "Euler angle columns (yaw, pitch, roll); expected only quaternion columns")
case("csv_translation_without_tz.csv", text("time,w,x,y,z,tx,ty", "0,1,0,0,0,0,0"),
     "Error: csv_translation_without_tz.csv:1: missing column 'tz'; expected translation columns tx, ty, tz "
     "together (the header has: time, w, x, y, z, tx, ty)")
case("csv_semicolon_mixed_decimal_marks.csv",
     text("time;w;x;y;z", "0;1;0;0;0", "0,5;0.7071067811865476;0;0;0,7071067811865476"),
     "Error: csv_semicolon_mixed_decimal_marks.csv:3: column 'w' is '0.7071067811865476', with '.' as decimal mark, "
     "but the file uses ',' (line 3); expected one decimal mark throughout a ';'-separated file",
     note="European spreadsheet export, edited by hand (a ';' file with decimal commas is read)")
case("csv_header_mixes_separators.csv", text("time;w;x,y;z", "0;1;0;0;0"),
     "Error: csv_header_mixes_separators.csv:1: the header mixes separators (',' and ';'); expected one "
     "separator: commas, semicolons or tabs")
case("csv_row_with_another_separator.csv", text("time\tw\tx\ty\tz", "0\t1\t0\t0\t0", "1,1,0,0,0"),
     "Error: csv_row_with_another_separator.csv:3: row has 1 cell but the header has 5 (the header is "
     "tab-separated; this row seems to use ','); expected one cell per column")
case("csv_unterminated_quote.csv", text("time,w,x,y,z", GOOD_ROWS[0], '"0.5,1,0,0,0', GOOD_ROWS[2]),
     "Error: csv_unterminated_quote.csv:3: a quoted cell is never closed (the '\"' runs to the end of the file); "
     "expected a closing '\"'")

# convert tables
CONVERT_M2Q = ["convert", "matrix-to-quat", "{input}", "-o", "{output}/out.csv"]
CONVERT_E2Q = ["convert", "euler-to-quat", "{input}", "--order", "ZYX", "-o", "{output}/out.csv"]
CONVERT_Q2E = ["convert", "quat-to-euler", "{input}", "--order", "ZYX", "-o", "{output}/out.csv"]
M3 = ",".join(f"m{r}{c}" for r in range(3) for c in range(3))
M4 = ",".join(f"m{r}{c}" for r in range(4) for c in range(4))
case("csv_matrix_reflection.csv", text("time," + M3, "0,1,0,0,0,1,0,0,0,1", "1,-1,0,0,0,1,0,0,0,1"),
     "Error: csv_matrix_reflection.csv:3: matrix is a reflection or singular (det=-1); expected a rotation "
     "(det = +1)", args=CONVERT_M2Q)
case("csv_matrix_missing_m22.csv", text("m00,m01,m02,m10,m11,m12,m20,m21", "1,0,0,0,1,0,0,0"),
     "Error: csv_matrix_missing_m22.csv:1: found 8 matrix columns (missing m22); expected m00 … m22 (9) or "
     "m00 … m33 (16)", args=CONVERT_M2Q)
case("csv_matrix_with_shear.csv", text(M4, "1,0.5,0,0,0,1,0,0,0,0,1,0,0,0,0,1"),
     "Error: csv_matrix_with_shear.csv:2: 4x4 matrix has shear (its 3x3 columns are not orthogonal: "
     "max|cos| = 0.447); expected translation · rotation · scale (columns orthogonal within 0.0001)",
     args=CONVERT_M2Q)
case("csv_euler_two_angle_columns.csv", text("time,yaw,pitch", "0,10,20"),
     "Error: csv_euler_two_angle_columns.csv:1: found 2 numeric columns besides time and node ('yaw', 'pitch'); "
     "expected exactly three Euler angle columns (first, second, third rotation of --order)", args=CONVERT_E2Q)
case("csv_euler_text_angle.csv", text("time,a,b,c", "0,10,20,30", "1,10,twenty,30"),
     "Error: csv_euler_text_angle.csv:3: column 'b' is not a number ('twenty'); expected a decimal number",
     args=CONVERT_E2Q)
case("csv_quat_to_euler_zero_quaternion.csv", text("w,x,y,z", "1,0,0,0", "0,0,0,0"),
     "Error: csv_quat_to_euler_zero_quaternion.csv:3: zero quaternion (w, x, y, z) = (0.0, 0.0, 0.0, 0.0); "
     "expected a non-zero quaternion (a rotation)", args=CONVERT_Q2E)


# ---------------------------------------------------------------------------------- glTF

#: Key times and glTF rotations (x, y, z, w): 0°, 90° and 180° about z.
TIMES = [0.0, 0.5, 1.0]
ROTATIONS_XYZW = [[0, 0, 0, 1], [0, 0, 0.70710677, 0.70710677], [0, 0, 1, 0]]


def pack(values, fmt="<f") -> bytes:
    flat = [v for row in values for v in (row if isinstance(row, (list, tuple)) else [row])]
    return b"".join(struct.pack(fmt, v) for v in flat)


def base_document(times=TIMES, rotations=ROTATIONS_XYZW, interpolation="LINEAR", uri: str | None = "data"):
    """A valid one-node, one-channel glTF: (document, buffer bytes). ``uri``: "data", None (GLB) or a file name."""
    data = pack(times) + pack(rotations)
    document = {
        "asset": {"version": "2.0", "generator": "tests/make_bad_inputs.py"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "spinner"}],
        "buffers": [{"byteLength": len(data)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 4 * len(times)},
            {"buffer": 0, "byteOffset": 4 * len(times), "byteLength": 16 * len(rotations)},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(times), "type": "SCALAR",
             "min": [min(times)], "max": [max(times)]},
            {"bufferView": 1, "componentType": 5126, "count": len(rotations), "type": "VEC4"},
        ],
        "animations": [{
            "name": "spin",
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}],
            "samplers": [{"input": 0, "output": 1, "interpolation": interpolation}],
        }],
    }
    if uri == "data":
        document["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(data).decode()
    elif uri is not None:
        document["buffers"][0]["uri"] = uri
    return document, data


def gltf_bytes(document) -> bytes:
    return (json.dumps(document, indent=1) + "\n").encode("utf-8")


def glb_bytes(document, binary: bytes, magic=b"glTF", version=2) -> bytes:
    json_chunk = json.dumps(document, separators=(",", ":")).encode("utf-8")
    json_chunk += b" " * (-len(json_chunk) % 4)
    binary = binary + b"\0" * (-len(binary) % 4)
    body = struct.pack("<II", len(json_chunk), 0x4E4F534A) + json_chunk + struct.pack("<II", len(binary), 0x004E4942) + binary
    return magic + struct.pack("<II", version, 12 + len(body)) + body


def gltf_case(name, expected, edit=None, note="", **base):
    document, _ = base_document(**base)
    if edit is not None:
        edit(document)
    case(name, gltf_bytes(document), expected, note=note)


def with_buffer(document, data: bytes) -> None:
    document["buffers"][0] = {"byteLength": len(data),
                              "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}


# GLB container
glb_document, glb_binary = base_document(uri=None)
GOOD_GLB = glb_bytes(glb_document, glb_binary)
case("glb_empty_file.glb", b"",
     "Error: glb_empty_file.glb: truncated GLB: 0 bytes; expected at least the 12-byte header")
case("glb_wrong_magic.glb", b"gLTF" + GOOD_GLB[4:],
     "Error: glb_wrong_magic.glb: GLB header: bad magic b'gLTF'; expected b'glTF'")
case("glb_container_version_1.glb", glb_bytes(glb_document, glb_binary, version=1),
     "Error: glb_container_version_1.glb: GLB header: container version 1; expected 2 (glTF 2.0)")
case("glb_truncated_in_bin_chunk.glb", GOOD_GLB[:-20],
     f"Error: glb_truncated_in_bin_chunk.glb: truncated GLB: the header declares {len(GOOD_GLB)} bytes but the file "
     f"has {len(GOOD_GLB) - 20}; expected the complete file of {len(GOOD_GLB)} bytes")
case("glb_truncated_header.glb", GOOD_GLB[:7],
     "Error: glb_truncated_header.glb: truncated GLB: 7 bytes; expected at least the 12-byte header")
case("glb_trailing_garbage.glb", GOOD_GLB + b"garbage!",
     f"Error: glb_trailing_garbage.glb: GLB header: declares a length of {len(GOOD_GLB)} bytes but the file has "
     f"{len(GOOD_GLB) + 8}; expected them to match")
_json_length = struct.unpack_from("<I", GOOD_GLB, 12)[0]
case("glb_json_chunk_length_past_end.glb",
     GOOD_GLB[:12] + struct.pack("<I", len(GOOD_GLB)) + GOOD_GLB[16:],
     f"Error: glb_json_chunk_length_past_end.glb: truncated GLB: chunk 0 at byte 12 declares {len(GOOD_GLB)} bytes "
     f"but only {len(GOOD_GLB) - 20} remain; expected the chunk to end inside the file")


def _first_chunk_bin() -> bytes:
    binary = glb_binary + b"\0" * (-len(glb_binary) % 4)
    body = struct.pack("<II", len(binary), 0x004E4942) + binary
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body


case("glb_first_chunk_is_bin.glb", _first_chunk_bin(),
     "Error: glb_first_chunk_is_bin.glb: GLB: the first chunk is not the JSON chunk; expected a JSON chunk right "
     "after the header")


def _glb_with_json(json_text: bytes) -> bytes:
    json_text += b" " * (-len(json_text) % 4)
    body = struct.pack("<II", len(json_text), 0x4E4F534A) + json_text
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body


_BAD_JSON = b'{"asset": {"version": "2.0"},}'
case("glb_json_chunk_invalid.glb", _glb_with_json(_BAD_JSON),
     f"Error: glb_json_chunk_invalid.glb: invalid JSON at {json_position(_BAD_JSON)}; expected a glTF JSON document")

# glTF JSON
case("gltf_empty_file.gltf", b"",
     "Error: gltf_empty_file.gltf: empty file; expected a glTF JSON document")
_TRAILING_COMMA = b'{\n "asset": {"version": "2.0"},\n "nodes": [{"name": "a"},]\n}\n'
case("gltf_trailing_comma.gltf", _TRAILING_COMMA,
     f"Error: gltf_trailing_comma.gltf: invalid JSON at {json_position(_TRAILING_COMMA)}; expected a glTF JSON "
     "document")
case("gltf_json_is_an_array.gltf", b"[]\n",
     "Error: gltf_json_is_an_array.gltf: invalid glTF: the JSON is an array; expected an object")
case("gltf_missing_asset_version.gltf", b'{"asset": {"generator": "hand"}, "nodes": []}\n',
     "Error: gltf_missing_asset_version.gltf: asset.version: missing; expected '2.0' (only glTF 2.0 is supported)")
case("gltf_version_1.gltf", b'{"asset": {"version": "1.0"}}\n',
     "Error: gltf_version_1.gltf: asset.version is '1.0'; expected '2.0' (only glTF 2.0 is supported)")
_NOT_UTF8 = gltf_bytes(base_document()[0]).replace(b'"spinner"', b'"sp\xefnner"')
case("gltf_not_utf8.gltf", _NOT_UTF8,
     f"Error: gltf_not_utf8.gltf: invalid JSON: not UTF-8 text (byte {_NOT_UTF8.index(bytes([0xEF]))}); expected a glTF "
     "JSON document")
gltf_case("gltf_animations_not_an_array.gltf",
          "Error: gltf_animations_not_an_array.gltf: animations: is an object; expected an array",
          lambda d: d.__setitem__("animations", {"spin": d["animations"][0]}))

# buffers, views, accessors
gltf_case("gltf_accessor_past_buffer_view.gltf",
          "Error: gltf_accessor_past_buffer_view.gltf: accessors[1]: 3 elements of 16 bytes from byteOffset 16 "
          "(stride 16) need 64 bytes, but bufferViews[1] has 48; expected the accessor to fit inside its buffer view",
          lambda d: d["accessors"][1].__setitem__("byteOffset", 16))
gltf_case("gltf_buffer_view_past_buffer.gltf",
          "Error: gltf_buffer_view_past_buffer.gltf: bufferViews[1]: byteOffset 12 + byteLength 64 = 76 reaches past "
          "the end of buffers[0] (60 bytes); expected the view inside its buffer",
          lambda d: d["bufferViews"][1].__setitem__("byteLength", 64))
gltf_case("gltf_buffer_shorter_than_byte_length.gltf",
          "Error: gltf_buffer_shorter_than_byte_length.gltf: buffers[0]: declares byteLength 100 but its data URI "
          "has 60 bytes; expected at least byteLength bytes",
          lambda d: d["buffers"][0].__setitem__("byteLength", 100))
gltf_case("gltf_missing_bin_file.gltf",
          "Error: gltf_missing_bin_file.gltf: buffers[0].uri: cannot read 'gltf_missing_bin_file.bin' "
          "({corpus}/gltf_missing_bin_file.bin): No such file or directory; expected the buffer file next to "
          "gltf_missing_bin_file.gltf",
          uri="gltf_missing_bin_file.bin")
gltf_case("gltf_bad_base64_data_uri.gltf",
          "Error: gltf_bad_base64_data_uri.gltf: buffers[0].uri: holds invalid base64 data; expected a "
          "base64-encoded buffer",
          lambda d: d["buffers"][0].__setitem__("uri", "data:application/octet-stream;base64,AAAA*not*base64"))
gltf_case("gltf_http_buffer_uri.gltf",
          "Error: gltf_http_buffer_uri.gltf: buffers[0].uri: 'https://example.com/keys.bin' is not a relative path; "
          "expected a file path relative to the glTF file or a data: URI",
          uri="https://example.com/keys.bin")
gltf_case("gltf_byte_stride_too_small.gltf",
          "Error: gltf_byte_stride_too_small.gltf: bufferViews[1].byteStride: is 8 but accessors[1] has 16-byte "
          "elements; expected at least 16",
          lambda d: d["bufferViews"][1].__setitem__("byteStride", 8))
gltf_case("gltf_negative_byte_offset.gltf",
          "Error: gltf_negative_byte_offset.gltf: accessors[1].byteOffset: is the number -4; expected an integer >= 0",
          lambda d: d["accessors"][1].__setitem__("byteOffset", -4))
gltf_case("gltf_component_type_unknown.gltf",
          "Error: gltf_component_type_unknown.gltf: accessors[1].componentType: is the number 1234; expected one of "
          "5120, 5121, 5122, 5123, 5125, 5126",
          lambda d: d["accessors"][1].__setitem__("componentType", 1234))


def _billions(d):
    for accessor in d["accessors"]:
        accessor["count"] = 3_000_000_000


gltf_case("gltf_accessor_count_billions.gltf",
          "Error: gltf_accessor_count_billions.gltf: accessors[0]: 3000000000 elements of 4 bytes from byteOffset 0 "
          "(stride 4) need 12000000000 bytes, but bufferViews[0] has 12; expected the accessor to fit inside its "
          "buffer view",
          _billions, note="must fail fast, without allocating")


def _billions_implicit(d):
    _billions(d)
    del d["accessors"][0]["bufferView"]


gltf_case("gltf_accessor_count_billions_without_buffer_view.gltf",
          "Error: gltf_accessor_count_billions_without_buffer_view.gltf: accessors[0].count: is 3000000000 without a "
          "bufferView; expected at most 16777216 implicit (zero) elements",
          _billions_implicit, note="must fail fast, without allocating")

# samplers and channels
gltf_case("gltf_sampler_input_decreasing.gltf",
          "Error: gltf_sampler_input_decreasing.gltf: animations[0].samplers[0].input: key time 0.5 comes after 1.0 "
          "at key 2 (accessors[0]); expected strictly increasing key times",
          times=[0.0, 1.0, 0.5])
gltf_case("gltf_sampler_input_duplicate_time.gltf",
          "Error: gltf_sampler_input_duplicate_time.gltf: animations[0].samplers[0].input: key time 0.5 comes after "
          "0.5 at key 2 (accessors[0]); expected strictly increasing key times",
          times=[0.0, 0.5, 0.5])
gltf_case("gltf_sampler_input_infinite_time.gltf",
          "Error: gltf_sampler_input_infinite_time.gltf: accessors[0]: element 2 component 0 is inf; expected finite "
          "numbers",
          lambda d: d["accessors"][0].pop("max"), times=[0.0, 0.5, float("inf")])
gltf_case("gltf_nan_in_rotation_output.gltf",
          "Error: gltf_nan_in_rotation_output.gltf: accessors[1]: element 1 component 2 is nan; expected finite numbers",
          rotations=[[0, 0, 0, 1], [0, 0, float("nan"), 0.70710677], [0, 0, 1, 0]])
gltf_case("gltf_rotation_zero_quaternion.gltf",
          "Error: gltf_rotation_zero_quaternion.gltf: animations[0].samplers[0].output: key 1 is the zero quaternion "
          "(0, 0, 0, 0); expected unit quaternions",
          rotations=[[0, 0, 0, 1], [0, 0, 0, 0], [0, 0, 1, 0]])
gltf_case("gltf_cubicspline_output_not_3x.gltf",
          "Error: gltf_cubicspline_output_not_3x.gltf: animations[0].samplers[0].output: CUBICSPLINE output "
          "accessors[1] has 3 elements for 3 key times; expected 3 x 3 = 9 (in-tangent, value, out-tangent per key)",
          interpolation="CUBICSPLINE")
gltf_case("gltf_linear_output_count_mismatch.gltf",
          "Error: gltf_linear_output_count_mismatch.gltf: animations[0].samplers[0].output: accessors[1] has 2 "
          "elements for 3 key times; expected 3",
          lambda d: d["accessors"][1].__setitem__("count", 2))
gltf_case("gltf_unknown_interpolation.gltf",
          "Error: gltf_unknown_interpolation.gltf: animations[0].samplers[0].interpolation: is the string 'SMOOTH'; "
          "expected one of STEP, LINEAR, CUBICSPLINE",
          interpolation="SMOOTH")
gltf_case("gltf_rotation_output_is_vec3.gltf",
          "Error: gltf_rotation_output_is_vec3.gltf: animations[0].samplers[0].output: accessors[1] has type VEC3; "
          "expected VEC4",
          lambda d: d["accessors"][1].update(type="VEC3", count=3))
gltf_case("gltf_input_times_unsigned_short.gltf",
          "Error: gltf_input_times_unsigned_short.gltf: animations[0].samplers[0].input: accessors[0] has "
          "componentType 5123; expected 5126 (FLOAT) times",
          lambda d: d["accessors"][0].__setitem__("componentType", 5123))
gltf_case("gltf_channel_node_missing.gltf",
          "Error: gltf_channel_node_missing.gltf: animations[0].channels[0].target.node: refers to nodes[5], but the "
          "file has 1 nodes; expected an index below 1",
          lambda d: d["animations"][0]["channels"][0]["target"].__setitem__("node", 5))
gltf_case("gltf_channel_sampler_missing.gltf",
          "Error: gltf_channel_sampler_missing.gltf: animations[0].channels[0].sampler: refers to samplers[3], but "
          "animations[0] has 1 samplers; expected an index below 1",
          lambda d: d["animations"][0]["channels"][0].__setitem__("sampler", 3))
gltf_case("gltf_sampler_input_accessor_missing.gltf",
          "Error: gltf_sampler_input_accessor_missing.gltf: animations[0].samplers[0].input: refers to accessors[9], "
          "but the file has 2 accessors; expected an index below 2",
          lambda d: d["animations"][0]["samplers"][0].__setitem__("input", 9))


def _sparse_not_increasing(d):
    times_rotations = pack(TIMES) + pack(ROTATIONS_XYZW)
    indices = struct.pack("<BB", 2, 1) + b"\0\0"
    values = pack([[0, 0, 0, 1], [0, 0, 0, 1]])
    data = times_rotations + indices + values
    with_buffer(d, data)
    d["bufferViews"] += [{"buffer": 0, "byteOffset": len(times_rotations), "byteLength": 2},
                         {"buffer": 0, "byteOffset": len(times_rotations) + 4, "byteLength": 32}]
    d["accessors"][1]["sparse"] = {"count": 2, "indices": {"bufferView": 2, "componentType": 5121},
                                   "values": {"bufferView": 3}}


gltf_case("gltf_sparse_indices_not_increasing.gltf",
          "Error: gltf_sparse_indices_not_increasing.gltf: accessors[1].sparse.indices: are not strictly increasing; "
          "expected strictly increasing element indices",
          _sparse_not_increasing)


# ----------------------------------------------------------------------------------- BVH

BVH_HIERARCHY = (
    "HIERARCHY", "ROOT Hips", "{", "\tOFFSET 0 0 0", "\tCHANNELS 6 Xposition Yposition Zposition Zrotation "
    "Xrotation Yrotation", "\tEnd Site", "\t{", "\t\tOFFSET 0 10 0", "\t}", "}",
)
case("bvh_empty_file.bvh", b"",
     "Error: bvh_empty_file.bvh:1: unexpected end of file; expected HIERARCHY")
case("bvh_motion_row_too_short.bvh",
     text(*BVH_HIERARCHY, "MOTION", "Frames: 2", "Frame Time: 0.04", "0 0 0 0 0 0", "0 0 0 0 0"),
     "Error: bvh_motion_row_too_short.bvh:15: motion row has 5 values; expected 6 (one per channel declared "
     "in HIERARCHY)")
case("bvh_frame_time_zero.bvh",
     text(*BVH_HIERARCHY, "MOTION", "Frames: 1", "Frame Time: 0", "0 0 0 0 0 0"),
     "Error: bvh_frame_time_zero.bvh:13: frame time is 0; expected a finite number of seconds > 0")
case("bvh_fewer_rows_than_frames.bvh",
     text(*BVH_HIERARCHY, "MOTION", "Frames: 3", "Frame Time: 0.04", "0 0 0 0 0 0", "0 0 0 0 0 0"),
     "Error: bvh_fewer_rows_than_frames.bvh:16: the file has 2 motion rows; expected 3 as declared by 'Frames:' "
     "at line 12")


# ----------------------------------------------------------------------------------- write

def write(directory: str = CORPUS) -> list[str]:
    """Write every case and ``expected.json`` into ``directory``; return the file names."""
    os.makedirs(directory, exist_ok=True)
    expected = {}
    for item in CASES:
        with open(os.path.join(directory, item["file"]), "wb") as stream:
            stream.write(item["data"])
        expected[item["file"]] = {key: item[key] for key in ("args", "status", "stderr", "note", "reviewed")
                                  if item[key] not in ("", False)}
    with open(os.path.join(directory, "expected.json"), "w", encoding="utf-8", newline="\n") as stream:
        json.dump(expected, stream, indent=1, ensure_ascii=False)
        stream.write("\n")
    return [item["file"] for item in CASES]


if __name__ == "__main__":
    names = write(sys.argv[1] if len(sys.argv) > 1 else CORPUS)
    print(f"wrote {len(names)} bad inputs and expected.json to {sys.argv[1] if len(sys.argv) > 1 else CORPUS}")
