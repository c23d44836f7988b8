"""Tests for quatanim.cli.progress: a bar on a terminal's stderr after a delay, never otherwise."""

from __future__ import annotations

import io
import subprocess
import sys

import pytest

from quatanim.cli import options
from quatanim.cli.progress import enabled, progress


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def terminal(monkeypatch):
    """A function that replaces stderr by a fake terminal and stdout by a buffer (that must stay empty).

    Called from the test body: pytest re-installs its own capture streams between
    fixture setup and the test call, which would undo a patch made in the fixture.
    """

    def install():
        stderr, stdout = FakeTerminal(), io.StringIO()
        monkeypatch.setattr(sys, "stderr", stderr)
        monkeypatch.setattr(sys, "stdout", stdout)
        monkeypatch.setattr(options.state, "quiet", False)
        return stderr, stdout

    return install


def test_bar_on_a_terminal_after_the_delay(terminal):
    stderr, stdout = terminal()
    assert enabled()
    seen = list(progress(range(50), "Checking", delay=0.0))
    assert seen == list(range(50))
    text = stderr.getvalue()
    assert "Checking" in text and "100%" in text
    assert stdout.getvalue() == ""


def test_manual_updates_with_a_length(terminal):
    stderr, _ = terminal()
    with progress(10, "Reducing", delay=0.0) as bar:
        for _ in range(5):
            bar.update(2)
    assert "Reducing" in stderr.getvalue()


def test_short_work_shows_nothing(terminal):
    stderr, stdout = terminal()
    assert list(progress([1, 2, 3], "Checking")) == [1, 2, 3]  # default delay: 1 s
    assert stderr.getvalue() == "" and stdout.getvalue() == ""


def test_quiet_shows_nothing(terminal, monkeypatch):
    stderr, stdout = terminal()
    monkeypatch.setattr(options.state, "quiet", True)
    assert not enabled()
    assert list(progress(range(20), "Checking", delay=0.0)) == list(range(20))
    assert stderr.getvalue() == "" and stdout.getvalue() == ""


def test_not_a_terminal_shows_nothing(monkeypatch):
    stderr, stdout = io.StringIO(), io.StringIO()  # patched in the test body, see `terminal`
    monkeypatch.setattr(sys, "stderr", stderr)
    monkeypatch.setattr(sys, "stdout", stdout)
    monkeypatch.setattr(options.state, "quiet", False)
    assert not enabled()
    assert list(progress(range(20), "Checking", delay=0.0)) == list(range(20))
    assert stderr.getvalue() == "" and stdout.getvalue() == ""


def test_unsized_iterables_pass_through(terminal):
    stderr, _ = terminal()
    assert list(progress(iter(range(5)), "Checking", delay=0.0)) == list(range(5))
    assert stderr.getvalue() == ""


def test_bar_closed_when_the_loop_stops_early(terminal):
    stderr, _ = terminal()
    bar = progress(range(10), "Checking", delay=0.0)
    for index in bar:
        if index == 3:
            break
    del bar
    assert "Checking" in stderr.getvalue()


def test_check_command_with_stderr_a_pipe_prints_no_bar(tmp_path):
    # A long check (delay forced to 0) whose stderr is a pipe: no bar bytes at all.
    path = tmp_path / "clean.bvh"
    path.write_text("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n}\nMOTION\nFrames: 3\n"
                    "Frame Time: 0.1\n0\n10\n20\n")
    code = ("import quatanim.cli.progress as p; p.PROGRESS_DELAY = 0.0; "
            "p.progress.__init__.__kwdefaults__['delay'] = 0.0; "
            "from quatanim.cli import main; main(['check', %r])" % str(path))
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stderr == f"{path}: no problems found\n"  # the summary line only, no bar


@pytest.mark.skipif(not hasattr(__import__("os"), "openpty"), reason="needs a pseudo-terminal")
@pytest.mark.parametrize("quiet", [False, True])
def test_check_command_on_a_real_terminal_draws_on_stderr_only(tmp_path, quiet):
    """stderr a pseudo-terminal, stdout a pipe: the bar goes to the terminal (unless -q), never to stdout."""
    import os

    path = tmp_path / "chain.bvh"  # five joints: the bar shows while tracks remain
    joints = "".join(f"JOINT J{j}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n" for j in range(4))
    path.write_text("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n" + joints + "}\n" * 5
                    + "MOTION\nFrames: 3\nFrame Time: 0.1\n" + "0 0 0 0 0\n10 10 10 10 10\n20 20 20 20 20\n")
    argv = ["check", str(path), "--json"] + (["-q"] if quiet else [])
    code = ("import quatanim.cli.progress as p; p.PROGRESS_DELAY = 0.0; "
            "p.progress.__init__.__kwdefaults__['delay'] = 0.0; "
            "from quatanim.cli import main; main(%r)" % argv)
    controller, terminal_end = os.openpty()
    try:
        result = subprocess.run([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=terminal_end, timeout=60)
        os.close(terminal_end)
        chunks = []
        while True:
            try:
                chunk = os.read(controller, 65536)
            except OSError:  # EIO: the terminal's other end is closed and drained
                break
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(controller)
    shown = b"".join(chunks).decode("utf-8", "replace")
    assert result.returncode == 0
    assert b"Checking" not in result.stdout and b"%" not in result.stdout
    assert __import__("json").loads(result.stdout)  # stdout is the JSON report only
    assert ("Checking" in shown) is (not quiet), shown
