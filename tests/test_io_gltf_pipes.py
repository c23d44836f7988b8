"""glTF and GLB through pipes: ``-`` as input is sniffed, ``--input-format`` overrides, ``--format gltf|glb``.

Outputs written to stdout are parsed with the tests' own GLB splitter and validated; results
through a pipe must be byte-identical to the same command on the file.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from gltf_validator import assert_valid
from quatanim import io
from quatanim.io import gltf
from test_io_gltf import sample

CORPUS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def data_of(path: str) -> bytes:
    with open(path, "rb") as stream:
        return stream.read()


@pytest.mark.parametrize("head, expected", [
    (b"glTF\x02\x00\x00\x00", "glb"), (b"{\"asset\"", "gltf"), (b"\xef\xbb\xbf \n {", "gltf"), (b"  \t{", "gltf"),
    (b"time,w,x,y,z\n", "csv"), (b"", "csv"), (b"glTf", "csv"), (b"[1, 2]", "csv"),
])
def test_sniff(head, expected):
    assert io.sniff(head) == expected


@pytest.mark.parametrize("name", ["rig.glb", "quantized.gltf"])
def test_piped_gltf_resamples_like_the_file(name, tmp_path, run_cli):
    path = sample(name)
    from_file, from_pipe = str(tmp_path / "file.glb"), str(tmp_path / "pipe.glb")
    assert run_cli(["resample", path, "--fps", "24", "-o", from_file]).status == 0
    result = run_cli(["resample", "-", "--fps", "24", "-o", from_pipe], stdin=data_of(path))
    assert result.status == 0, result.stderr
    assert data_of(from_pipe) == data_of(from_file)


def test_glb_to_stdout_with_format(tmp_path, run_cli):
    path = os.path.join(CORPUS, "rig_cc.glb")
    result = run_cli(["resample", "-", "--fps", "12", "--format", "glb", "-o", "-"], stdin=data_of(path))
    assert result.status == 0, result.stderr
    assert result.stdout[:4] == b"glTF"
    out = tmp_path / "stdout.glb"
    out.write_bytes(result.stdout)
    assert_valid(str(out), baseline={str(out): {"NODE_SKINNED_MESH_NON_ROOT", "NODE_SKINNED_MESH_LOCAL_TRANSFORMS"}})
    assert [clip.name for clip in gltf.read(str(out)).clips] == [clip.name for clip in gltf.read(path).clips]
    # --format gltf to stdout: one JSON document with the buffer embedded.
    result = run_cli(["reduce", "-", "--tolerance", "0.5deg", "--format", "gltf", "-o", "-", "-q"], stdin=data_of(path))
    assert result.status == 0, result.stderr
    document = json.loads(result.stdout)
    assert document["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")


def test_piped_json_with_an_external_buffer_names_the_uri(run_cli):
    result = run_cli(["inspect", "-"], stdin=data_of(sample("interpolations.gltf")))
    assert result.status == 1 and result.stdout == b""
    assert result.stderr_lines[-1].startswith("Error: ")
    assert "'interpolations.bin'" in result.stderr and "data: URIs" in result.stderr


def test_csv_on_stdin_is_still_csv(run_cli):
    csv_text = data_of(sample("walk_cycle.csv"))
    piped = run_cli(["resample", "-", "--fps", "10"], stdin=csv_text)
    assert piped.status == 0, piped.stderr
    assert piped.stdout == run_cli(["resample", sample("walk_cycle.csv"), "--fps", "10"]).stdout


def test_input_format_overrides_the_suffix(tmp_path, run_cli):
    odd = tmp_path / "rig.bin"
    odd.write_bytes(data_of(sample("rig.glb")))
    result = run_cli(["inspect", str(odd)])
    assert result.status != 0  # by suffix it is nothing known
    for argv in (["inspect", "--input-format", "glb", str(odd)], ["check", "--input-format", "glb", str(odd)]):
        result = run_cli(argv)
        assert result.status == 0, result.stderr
    table = tmp_path / "walk.txt"
    table.write_bytes(data_of(sample("walk_cycle.csv")))
    out = run_cli(["resample", "--input-format", "csv", str(table), "--fps", "10"])
    assert out.status == 0 and out.stdout == run_cli(["resample", sample("walk_cycle.csv"), "--fps", "10"]).stdout
    # GLB bytes forced to be read as CSV fail as CSV, not as glTF.
    forced = run_cli(["inspect", "--input-format", "csv", "-"], stdin=data_of(sample("rig.glb")))
    assert forced.status == 1 and "glTF" not in forced.stderr_lines[-1].split(":")[0]


def test_a_real_pipe(tmp_path):
    """Through an OS pipe (stdin is a buffered reader there: sniffed by peeking)."""
    command = [sys.executable, "-m", "quatanim"]
    with open(sample("rig.glb"), "rb") as source:
        done = subprocess.run([*command, "check", "-"], stdin=source, capture_output=True, timeout=120)
    assert done.returncode == 0, done.stderr
    with open(sample("walk_cycle.csv"), "rb") as source:
        done = subprocess.run([*command, "inspect", "-"], stdin=source, capture_output=True, timeout=120)
    assert done.returncode == 0 and b"stdin" in done.stdout, done.stderr
