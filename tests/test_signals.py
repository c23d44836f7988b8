"""SIGINT and SIGTERM: no partial output, no temporary file, exit status 130 / 143.

Deterministic, no sleep races: the child is stopped at a known point before the signal is sent.

- Mid-write: ``QUATANIM_TEST_PAUSE=<marker>`` makes :func:`quatanim.io.atomic.open_output` flush its
  first write, write the temporary file's path to ``<marker>`` and wait. The test waits for the
  marker, checks that the partial temporary file exists, then signals.
- Mid-read: the child reads a CSV from a pipe the test keeps open; the test waits until the child
  has installed its handlers (``SigCgt`` in ``/proc/<pid>/status``), then signals. Wherever the
  child is by then (blocked reading, or just before), the outcome must be the same.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from quatanim.io import atomic

OLD = b"previous output, must survive\n"
STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}
WAIT_SECONDS = 60

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc and POSIX signals")


def _default_signals():
    # A test run started in the background may have SIGINT ignored; quatanim keeps an ignored
    # signal ignored (as it should), so give the child the default dispositions.
    for signum in STATUS:
        signal.signal(signum, signal.SIG_DFL)


def wait_for(condition, what: str):
    deadline = time.monotonic() + WAIT_SECONDS
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.005)


def handlers_installed(pid: int) -> bool:
    """True once ``pid`` catches SIGTERM (quatanim.cli.main installs SIGINT's handler first)."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) & (1 << (signal.SIGTERM - 1)))
    except FileNotFoundError:
        return False
    return False


def start(argv, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=_default_signals,
                            **kwargs)


def finish(process: subprocess.Popen) -> tuple[int, str]:
    if process.stdin is not None and not process.stdin.closed:
        process.stdin.close()
    process.stdin = None
    _, stderr = process.communicate(timeout=WAIT_SECONDS)
    return process.returncode, stderr.decode()


def leftovers(directory) -> list[str]:
    return sorted(name for name in os.listdir(directory) if name.endswith(atomic.TEMPORARY_SUFFIX))


def interrupt_mid_write(argv, output, marker, signum, cwd=None):
    """Run ``argv`` with the pause hook, signal once a partial temporary file exists; return (status, stderr)."""
    process = start(argv, env={**os.environ, atomic.TEST_PAUSE_VARIABLE: str(marker)}, cwd=cwd)
    try:
        wait_for(lambda: marker.exists() or process.poll() is not None, "the mid-write pause")
        assert process.poll() is None, f"the child ended before writing: {finish(process)}"
        temporary = marker.read_text()
        assert os.path.dirname(temporary) == os.path.dirname(os.path.realpath(output)), (
            "the temporary file must be in the target's directory"
        )
        assert os.path.getsize(temporary) > 0, "expected a partial temporary file at the pause"
        process.send_signal(signum)
        status, stderr = finish(process)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert not os.path.exists(temporary), "the temporary file must be removed"
    return status, stderr


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_mid_write_keeps_existing_output(tmp_path, fake_driver, signum):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    output = out_dir / "walk30.csv"
    output.write_bytes(OLD)
    status, stderr = interrupt_mid_write(
        [*fake_driver, "fake", "ok", "-o", str(output), "--size", "100000"], output, tmp_path / "marker", signum
    )
    assert status == STATUS[signum]
    assert stderr.splitlines() == [
        f"Error: interrupted by {signal.Signals(signum).name}; unfinished output was discarded"
    ]
    assert output.read_bytes() == OLD
    assert sorted(os.listdir(out_dir)) == ["walk30.csv"]


def test_signal_mid_write_new_output_not_created(tmp_path, fake_driver):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    output = out_dir / "new.csv"
    status, _ = interrupt_mid_write(
        [*fake_driver, "fake", "ok", "-o", str(output), "--size", "1000"], output, tmp_path / "marker",
        signal.SIGTERM,
    )
    assert status == 143
    assert os.listdir(out_dir) == []


def test_two_signals_at_once_still_clean(tmp_path, fake_driver):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    output = out_dir / "o.csv"
    output.write_bytes(OLD)
    marker = tmp_path / "marker"
    process = start([*fake_driver, "fake", "ok", "-o", str(output)],
                    env={**os.environ, atomic.TEST_PAUSE_VARIABLE: str(marker)})
    wait_for(lambda: marker.exists(), "the mid-write pause")
    process.send_signal(signal.SIGTERM)
    process.send_signal(signal.SIGINT)
    status, stderr = finish(process)
    assert status in (130, 143)
    assert len(stderr.splitlines()) == 1 and "Traceback" not in stderr
    assert output.read_bytes() == OLD
    assert sorted(os.listdir(out_dir)) == ["o.csv"]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_while_reading_stdin(tmp_path, fake_driver, signum):
    output = tmp_path / "o.csv"
    output.write_bytes(OLD)
    process = start([*fake_driver, "fake", "read-stdin", "-o", str(output)], stdin=subprocess.PIPE)
    try:
        process.stdin.write(b"time,w,x,y,z\n0,1,0,0,0\n")
        process.stdin.flush()
        wait_for(lambda: handlers_installed(process.pid), "the signal handlers")
        process.send_signal(signum)
        status, stderr = finish(process)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert status == STATUS[signum]
    assert stderr.splitlines() == [
        f"Error: interrupted by {signal.Signals(signum).name}; unfinished output was discarded"
    ]
    assert output.read_bytes() == OLD
    assert leftovers(tmp_path) == []


def test_ignored_sigint_stays_ignored(tmp_path, fake_driver):
    """Started with SIGINT ignored (``nohup``, a background job), quatanim does not take it back."""

    def ignore_sigint():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)

    output = tmp_path / "o.csv"
    process = subprocess.Popen([*fake_driver, "fake", "read-stdin", "-o", str(output)], stdin=subprocess.PIPE,
                               stderr=subprocess.PIPE, preexec_fn=ignore_sigint)
    wait_for(lambda: handlers_installed(process.pid), "the signal handlers")
    process.send_signal(signal.SIGINT)
    process.stdin.write(b"data\n")
    _, stderr = finish(process)
    assert process.returncode == 0, stderr
    assert output.read_bytes() == b"data\n"


def test_in_process_run_restores_handlers(run_cli, fake_command, tmp_path):
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    run_cli(["fake", "ok", "-o", tmp_path / "o.csv"])
    run_cli(["fake", "input-error"])
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


# --- the real command on a large input ---------------------------------------------------------------


def large_keyframes(path, count=50_000):
    with open(path, "w") as stream:
        stream.write("node,time,w,x,y,z\n")
        for k in range(count):
            stream.write(f"n{k % 4},{k // 4 * 0.01!r},1.0,0.0,0.0,0.0\n")


@pytest.mark.parametrize("suffix", [".csv", ".glb", ".npy"])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_resample_interrupted_mid_write(tmp_path, signum, suffix):
    """``quatanim resample`` of 50,000 keys (4 nodes, 125 s) at 240 fps, signalled after its first write."""
    try:
        import quatanim.cli.resample  # noqa: F401
    except ModuleNotFoundError:
        pytest.skip("quatanim/cli/resample.py not written yet")
    source = tmp_path / "big.csv"
    large_keyframes(source)
    before = source.read_bytes()
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    output = out_dir / f"frames{suffix}"
    output.write_bytes(OLD)
    status, stderr = interrupt_mid_write(
        [sys.executable, "-m", "quatanim", "resample", str(source), "--fps", "240", "-o", str(output)],
        output, tmp_path / "marker", signum,
    )
    assert status == STATUS[signum], stderr
    assert stderr.splitlines() == [
        f"Error: interrupted by {signal.Signals(signum).name}; unfinished output was discarded"
    ]
    assert output.read_bytes() == OLD
    assert sorted(os.listdir(out_dir)) == [output.name]
    assert source.read_bytes() == before
