"""One writer per output folder (issue 23): the lock a batch run holds on its --out-dir.

The runs are real processes (``python -m quatanim``). They are made to overlap deterministically with
the test pause hook (:data:`quatanim.batch.tasks.TEST_PAUSE_VARIABLE`): the first run stops in the middle
of writing its first output, holding the lock, until the test creates ``MARKER.release``. Nothing here
measures time: a run that waits is known to be waiting from its own log line (``-v``).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quatanim.batch import tasks
from quatanim.batch.lock import LOCK_NAME, Lock, LockWarning, OutDirLocked

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
WAIT_SECONDS = 60

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses fcntl.flock and POSIX signals")


@pytest.fixture
def assets(tmp_path) -> Path:
    root = tmp_path / "assets"
    root.mkdir()
    for index in range(3):
        shutil.copy(SAMPLES / "rig.csv", root / f"rig{index}.csv")
    return root


def everything(directory: Path) -> dict:
    """Every file under ``directory`` (hidden ones too) with its bytes."""
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def quatanim(*argv, env=None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "quatanim", *map(str, argv)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def run(*argv, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "quatanim", *map(str, argv)], env=env, capture_output=True,
                          text=True, timeout=WAIT_SECONDS)


class Paused:
    """A batch run stopped in the middle of writing its first output (it holds the out-dir's lock)."""

    def __init__(self, tmp_path: Path, *argv):
        self.marker = tmp_path / "paused"
        Path(f"{self.marker}.arm").write_text("")
        self.env = {**os.environ, tasks.TEST_PAUSE_VARIABLE: str(self.marker)}
        self.process = quatanim(*argv, env=self.env)
        deadline = time.monotonic() + WAIT_SECONDS
        while not self.marker.exists() and self.process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert self.marker.exists(), self.process.communicate(timeout=WAIT_SECONDS)
        self.partial = Path(self.marker.read_text())
        assert self.partial.exists()  # the run is in the middle of its write

    def release(self) -> tuple[int, str]:
        Path(f"{self.marker}.release").write_text("")
        _, stderr = self.process.communicate(timeout=WAIT_SECONDS)
        return self.process.returncode, stderr

    def kill(self) -> None:
        self.process.kill()
        self.process.communicate(timeout=WAIT_SECONDS)

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.communicate(timeout=WAIT_SECONDS)


def holder(out: Path) -> dict:
    return json.loads((out / LOCK_NAME).read_text())


def locked_message(out: Path, pid, host, started) -> str:
    return (f"Error: {out} is being written by another quatanim run (pid {pid} on {host} since {started}); "
            "wait for it or use another --out-dir")


def test_two_concurrent_runs_one_succeeds_the_other_writes_nothing(tmp_path, assets):
    out = tmp_path / "build"
    first = Paused(tmp_path, "resample", assets, "--fps", "30", "--out-dir", out, "--jobs", "1")
    try:
        lock = holder(out)
        assert (lock["pid"], lock["host"], lock["command"]) == (first.process.pid, socket.gethostname(), "resample")
        assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d[+-]\d\d:\d\d", lock["started"])
        before = everything(out)
        second = run("resample", assets, "--fps", "60", "--out-dir", out, "--jobs", "1")
        assert second.returncode == 1
        assert second.stderr.splitlines() == [locked_message(out, first.process.pid, socket.gethostname(),
                                                             lock["started"])]
        assert everything(out) == before  # the loser wrote nothing, not even the lock
        status, stderr = first.release()
    finally:
        first.close()
    assert status == 0, stderr
    assert stderr.splitlines()[-1] == "3 written, 0 up to date, 0 failed"
    assert not (out / LOCK_NAME).exists()
    # what the winner wrote is a 30 fps run's, file for file
    reference = tmp_path / "reference"
    assert run("resample", assets, "--fps", "30", "--out-dir", reference).returncode == 0
    assert {k: v for k, v in everything(out).items() if k.endswith(".csv")} == \
           {k: v for k, v in everything(reference).items() if k.endswith(".csv")}


def test_wait_waits_for_the_first_run_then_proceeds(tmp_path, assets):
    out = tmp_path / "build"
    first = Paused(tmp_path, "resample", assets, "--fps", "30", "--out-dir", out, "--jobs", "1")
    second = None
    try:
        second = quatanim("-v", "resample", assets, "--fps", "60", "--out-dir", out, "--jobs", "1", "--wait",
                          WAIT_SECONDS)
        waiting = f"INFO: {out} is being written by another quatanim run (pid {first.process.pid} on "
        lines = []
        for line in second.stderr:  # its own word that it is waiting for the first run
            lines.append(line)
            if line.startswith(waiting) and line.rstrip().endswith(f"waiting up to {WAIT_SECONDS:g} s"):
                break
        else:
            pytest.fail("".join(lines))
        assert second.poll() is None  # still waiting: the first run holds the folder
        status, stderr = first.release()
        assert status == 0, stderr
        rest = second.stderr.read()
        assert second.wait(timeout=WAIT_SECONDS) == 0, rest
    finally:
        first.close()
        if second is not None and second.poll() is None:
            second.kill()
            second.communicate()
    assert rest.splitlines()[-1] == "3 written, 0 up to date, 0 failed"  # the second run's options redo all
    reference = tmp_path / "reference"
    assert run("resample", assets, "--fps", "60", "--out-dir", reference).returncode == 0
    assert {k: v for k, v in everything(out).items() if k.endswith(".csv")} == \
           {k: v for k, v in everything(reference).items() if k.endswith(".csv")}
    assert not (out / LOCK_NAME).exists()


def test_wait_gives_up_after_its_seconds(tmp_path, assets):
    out = tmp_path / "build"
    first = Paused(tmp_path, "resample", assets, "--fps", "30", "--out-dir", out, "--jobs", "1")
    try:
        before = everything(out)
        second = run("reduce", assets, "--tolerance", "0.1deg", "--out-dir", out, "--wait", "0.3")
        assert second.returncode == 1
        assert second.stderr.splitlines() == [locked_message(out, first.process.pid, socket.gethostname(),
                                                             holder(out)["started"])]
        assert everything(out) == before
        assert first.release()[0] == 0
    finally:
        first.close()


def test_a_killed_run_lock_is_taken_over_with_a_warning(tmp_path, assets):
    out = tmp_path / "build"
    first = Paused(tmp_path, "resample", assets, "--fps", "30", "--out-dir", out, "--jobs", "1")
    try:
        stale = holder(out)
        first.kill()  # SIGKILL: no clean-up at all; the lock file stays, the kernel drops its flock
    finally:
        first.close()
    assert holder(out) == stale
    again = run("resample", assets, "--fps", "30", "--out-dir", out, "--jobs", "1")
    assert again.returncode == 0, again.stderr
    assert again.stderr.splitlines() == [
        f"Warning: {out}: taking over the lock of a quatanim run that did not finish (pid {stale['pid']} on "
        f"{stale['host']} since {stale['started']}; its process is gone)",
        "3 written, 0 up to date, 0 failed"]
    assert not (out / LOCK_NAME).exists()
    assert not list(out.rglob("*.tmp"))  # the killed run's partial output was removed too


FOREIGN = {"pid": 4242, "host": "render-farm-7.invalid", "started": "2026-12-21T10:04:05+00:00",
           "command": "resample"}


def test_a_lock_of_another_host_is_refused_until_force_unlock(tmp_path, assets):
    out = tmp_path / "build"
    out.mkdir()
    (out / LOCK_NAME).write_text(json.dumps(FOREIGN) + "\n")
    before = everything(out)
    refused = run("resample", assets, "--fps", "30", "--out-dir", out)
    assert refused.returncode == 1
    assert refused.stderr.splitlines() == [
        locked_message(out, 4242, "render-farm-7.invalid", FOREIGN["started"])
        + "; if no quatanim run on render-farm-7.invalid is writing it any more, --force-unlock takes the lock over"]
    assert everything(out) == before
    forced = run("resample", assets, "--fps", "30", "--out-dir", out, "--force-unlock")
    assert forced.returncode == 0, forced.stderr
    assert forced.stderr.splitlines() == [
        f"Warning: {out}: taking over the lock of a quatanim run that did not finish (pid 4242 on "
        f"render-farm-7.invalid since {FOREIGN['started']}; --force-unlock)",
        "3 written, 0 up to date, 0 failed"]
    assert not (out / LOCK_NAME).exists()


def test_force_unlock_never_breaks_a_run_that_is_writing(tmp_path, assets):
    out = tmp_path / "build"
    first = Paused(tmp_path, "resample", assets, "--fps", "30", "--out-dir", out, "--jobs", "1")
    try:
        before = everything(out)
        second = run("resample", assets, "--fps", "60", "--out-dir", out, "--force-unlock")
        assert second.returncode == 1
        assert second.stderr.splitlines()[0].startswith(f"Error: {out} is being written by another quatanim run")
        assert everything(out) == before
        assert first.release()[0] == 0
    finally:
        first.close()


# -- the lock itself, in this process ------------------------------------------------------------


def test_lock_in_process_holds_and_releases(tmp_path):
    first = Lock(tmp_path, "reduce").acquire()
    try:
        assert holder(tmp_path)["pid"] == os.getpid()
        with pytest.raises(OutDirLocked) as refused:
            Lock(tmp_path).acquire(wait=0.2)  # another open file of this process: flock says no as well
        assert refused.value.holder == holder(tmp_path)
        assert isinstance(refused.value, __import__("quatanim").QuatanimError)
    finally:
        first.release()
    assert not (tmp_path / LOCK_NAME).exists()
    with Lock(tmp_path):  # free again
        pass


def test_a_live_process_of_this_host_is_not_taken_over_without_force(tmp_path):
    """The flock is free but the file names a running process of this host (a reused pid, or no flock)."""
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        alive = {"pid": sleeper.pid, "host": socket.gethostname(), "started": "2026-01-01T00:00:00+00:00"}
        (tmp_path / LOCK_NAME).write_text(json.dumps(alive))
        with pytest.raises(OutDirLocked, match=rf"\(pid {sleeper.pid} on .* since 2026-01-01T00:00:00\+00:00\); "
                                               r"wait for it or use another --out-dir$"):
            Lock(tmp_path).acquire()
        with pytest.warns(LockWarning, match="--force-unlock"):
            Lock(tmp_path).acquire(force_unlock=True).release()
    finally:
        sleeper.kill()
        sleeper.wait()


def test_an_empty_or_unreadable_lock_file_with_a_free_lock_is_taken_silently(tmp_path, recwarn):
    for content in ("", "not json"):
        (tmp_path / LOCK_NAME).write_text(content)
        Lock(tmp_path).acquire().release()
    assert not [w for w in recwarn if issubclass(w.category, LockWarning)]


def test_batch_run_raises_before_writing_and_check_and_inspect_take_no_lock(tmp_path, assets):
    from quatanim import batch

    from conftest import run_cli_in_process

    out = tmp_path / "build"
    batch.run([str(assets)], "resample", {"fps": 30}, out_dir=str(out), jobs=1)
    with Lock(out, "resample"):
        before = everything(out)
        with pytest.raises(OutDirLocked):
            batch.run([str(assets)], "resample", {"fps": 60}, out_dir=str(out), jobs=1, force=True)
        assert everything(out) == before
        # reading commands do not look at the lock
        assert run_cli_in_process(["check", out]).status == 0
        assert run_cli_in_process(["inspect", out, "--json"]).status == 0


def test_dask_client_holds_the_lock_and_workers_never_open_it(tmp_path, assets):
    distributed = pytest.importorskip("distributed")
    from quatanim import batch

    out = tmp_path / "build"
    seen = []

    def on_result(result):
        seen.append(holder(out)["pid"])

    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=50) as cluster:
        workers = {info["pid"] if "pid" in info else None for info in cluster.scheduler_info["workers"].values()}
        result = batch.run([str(assets)], "resample", {"fps": 30}, out_dir=str(out), scheduler=cluster.scheduler_address,
                           on_result=on_result)
    assert result.ok and result.count("written") == 3
    assert seen == [os.getpid()] * 3 and os.getpid() not in workers
    assert not (out / LOCK_NAME).exists()
    source = Path(tasks.__file__).read_text() + Path(tasks.__file__).with_name("executors.py").read_text()
    assert "lock" not in source.lower().replace("block", "")  # the workers' code never touches the lock
