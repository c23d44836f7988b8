"""Run every hand-made bad input in ``tests/bad_inputs/`` and hold the CLI to its error contract.

For each file, ``expected.json`` gives the command, the exit status and the exact stderr line
(written from the contract, see ``tests/make_bad_inputs.py``). Two tests per file:

- ``test_bad_input_contract``: exit status as expected, never a traceback or an internal error,
  exactly one stderr line of the form ``Error: <file>[:<line>][: <element>]: <what>; <expected>``,
  nothing written (no output, no temporary file), the input's bytes unchanged.
- ``test_bad_input_message``: the stderr line is exactly the expected one.

The runs are in-process (``quatanim.cli.main``), from the corpus directory, so messages name
the files as a user would type them.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
import time
import tracemalloc

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
CORPUS = os.path.join(HERE, "bad_inputs")
with open(os.path.join(CORPUS, "expected.json"), encoding="utf-8") as _stream:
    EXPECTED: dict[str, dict] = json.load(_stream)

#: The shape every error line must have: the file (with a line number for text formats),
#: what was wrong, then "; " and what was expected.
CONTRACT = re.compile(r"^Error: (?P<file>[^:\s]+)(:\d+)?: .+; .+$")
#: Cases that must fail before allocating their claimed size: at most this long and this much memory.
FAST_SECONDS = 5.0
FAST_BYTES = 64 << 20


def digest(path: str) -> str:
    with open(path, "rb") as stream:
        return hashlib.sha256(stream.read()).hexdigest()


def run_case(run_cli, name: str, tmp_path, measure: bool = False):
    case = EXPECTED[name]
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    argv = [arg.replace("{input}", name).replace("{output}", str(out_dir)) for arg in case["args"]]
    before = digest(os.path.join(CORPUS, name))
    listing = sorted(os.listdir(CORPUS))
    if measure:
        tracemalloc.start()
    start = time.perf_counter()
    try:
        result = run_cli(argv, cwd=CORPUS)
    finally:
        elapsed = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1] if measure else 0
        if measure:
            tracemalloc.stop()
    assert digest(os.path.join(CORPUS, name)) == before, f"{name}: the input was modified"
    assert sorted(os.listdir(CORPUS)) == listing, "files appeared in (or vanished from) the corpus directory"
    assert os.listdir(out_dir) == [], f"{name}: something was written: {os.listdir(out_dir)}"
    return case, result, elapsed, peak


def test_corpus_is_big_enough():
    files = sorted(name for name in os.listdir(CORPUS) if name != "expected.json")
    assert len(files) >= 40
    assert set(files) == set(EXPECTED), "every corpus file needs an entry in expected.json (and vice versa)"
    for prefix in ("csv_", "gltf_", "glb_"):
        assert sum(name.startswith(prefix) for name in files) >= 8, f"expected more {prefix}* cases"


def test_corpus_matches_its_generator(tmp_path):
    """The committed files are exactly what tests/make_bad_inputs.py writes."""
    sys.path.insert(0, HERE)
    try:
        import make_bad_inputs
    finally:
        sys.path.remove(HERE)
    names = make_bad_inputs.write(str(tmp_path))
    for name in names + ["expected.json"]:
        assert digest(str(tmp_path / name)) == digest(os.path.join(CORPUS, name)), (
            f"{name} differs from the generator; run python tests/make_bad_inputs.py"
        )


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_input_contract(run_cli, tmp_path, name):
    measure = "fail fast" in EXPECTED[name].get("note", "")
    case, result, elapsed, peak = run_case(run_cli, name, tmp_path, measure=measure)
    assert result.exception is None, f"main let {result.exception!r} escape"
    assert "Traceback" not in result.stderr
    assert "internal error" not in result.stderr, result.stderr
    assert result.status == case["status"], result.stderr
    lines = result.stderr_lines
    assert len(lines) == 1, f"expected one stderr line, got {lines}"
    match = CONTRACT.match(lines[0])
    assert match, f"not 'Error: <where>: <what>; <expected>': {lines[0]}"
    assert match.group("file") == name, f"the message must name the file: {lines[0]}"
    assert result.stdout == b""
    if measure:
        assert elapsed < FAST_SECONDS, f"took {elapsed:.1f} s; expected to fail fast"
        assert peak < FAST_BYTES, f"allocated {peak / 1e6:.0f} MB; expected to fail before allocating"


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_input_message(run_cli, tmp_path, name):
    case, result, _, _ = run_case(run_cli, name, tmp_path)
    assert result.stderr_lines == [case["stderr"].replace("{corpus}", CORPUS)]
