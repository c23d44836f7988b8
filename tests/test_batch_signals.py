"""SIGTERM / SIGINT during a batch with worker processes: exit 143 / 130, no temporary file, no partial
output, and a manifest that is right about every output it names (the next run redoes the rest)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quatanim.batch import tasks
from quatanim.batch.manifest import MANIFEST_NAME

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
WAIT_SECONDS = 60

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses POSIX signals and fork")


def _default_signals():
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_DFL)


@pytest.mark.parametrize("signum, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_interrupted_batch_leaves_complete_outputs_only(tmp_path, signum, status):
    assets = tmp_path / "assets"
    assets.mkdir()
    for index in range(8):
        shutil.copy(SAMPLES / "rig.csv", assets / f"rig{index}.csv")
    out = tmp_path / "out"
    marker = tmp_path / "paused"
    Path(str(marker) + ".arm").write_text("")
    env = {**os.environ, tasks.TEST_PAUSE_VARIABLE: str(marker)}
    process = subprocess.Popen([sys.executable, "-m", "quatanim", "resample", str(assets), "--fps", "30",
                                "--out-dir", str(out), "--jobs", "2"], env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, preexec_fn=_default_signals)
    try:
        deadline = time.monotonic() + WAIT_SECONDS
        while not marker.exists() and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert marker.exists(), process.communicate(timeout=WAIT_SECONDS)
        partial = Path(marker.read_text())
        assert partial.exists()  # a worker is in the middle of writing an output
        process.send_signal(signum)
        _, stderr = process.communicate(timeout=WAIT_SECONDS)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == status, stderr.decode()
    name = signal.Signals(signum).name
    assert stderr.decode().splitlines()[-1] == f"Error: interrupted by {name}; unfinished output was discarded"
    assert not partial.exists()
    assert not [p for p in out.rglob("*.tmp")]
    entries = json.loads((out / MANIFEST_NAME).read_text())["outputs"] if (out / MANIFEST_NAME).exists() else {}
    written = sorted(p.name for p in out.glob("*.csv"))
    for relative, entry in entries.items():
        assert entry["output_sha256"] == hashlib.sha256((out / relative).read_bytes()).hexdigest()
    again = subprocess.run([sys.executable, "-m", "quatanim", "resample", str(assets), "--fps", "30",
                            "--out-dir", str(out), "--jobs", "2"], capture_output=True, text=True,
                           timeout=WAIT_SECONDS)
    assert again.returncode == 0, again.stderr
    assert again.stderr.splitlines()[-1] == f"{8 - len(entries)} written, {len(entries)} up to date, 0 failed"
    assert len(written) >= len(entries)
