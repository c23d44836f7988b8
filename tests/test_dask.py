"""quatanim.batch on a real Dask cluster: a distributed.LocalCluster of 2 worker processes on 127.0.0.1.

The reference is a local run of the same batch (``jobs=1``, in this process): outputs, manifest and
report must be equal, also when a worker process is killed in the middle of a file.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import threading
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")

from quatanim import batch  # noqa: E402
from quatanim.batch import tasks  # noqa: E402
from quatanim.batch.manifest import HASHES_NAME, MANIFEST_NAME  # noqa: E402

SAMPLES = Path(__file__).resolve().parent.parent / "samples"
BAD = Path(__file__).resolve().parent / "bad_inputs"
WAIT_SECONDS = 60


@pytest.fixture(scope="module")
def pause_marker(tmp_path_factory) -> Path:
    """The test pause hook's marker; set in the environment before the workers start, armed per test."""
    return tmp_path_factory.mktemp("pause") / "paused"


@pytest.fixture(scope="module")
def cluster(pause_marker):
    previous = os.environ.get(tasks.TEST_PAUSE_VARIABLE)
    os.environ[tasks.TEST_PAUSE_VARIABLE] = str(pause_marker)
    try:
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                      dashboard_address=None, silence_logs=50) as local:
            yield local
    finally:
        if previous is None:
            os.environ.pop(tasks.TEST_PAUSE_VARIABLE, None)
        else:
            os.environ[tasks.TEST_PAUSE_VARIABLE] = previous


@pytest.fixture
def assets(tmp_path) -> Path:
    root = tmp_path / "assets"
    (root / "walk").mkdir(parents=True)
    for index in range(3):
        shutil.copy(SAMPLES / "rig.csv", root / f"rig{index}.csv")
    shutil.copy(SAMPLES / "walk_cycle.csv", root / "walk" / "cycle.csv")
    shutil.copy(SAMPLES / "rig.glb", root / "walk" / "rig.glb")
    shutil.copy(SAMPLES / "multi_animation.glb", root / "walk" / "multi.glb")
    shutil.copy(BAD / "csv_nan_in_w.csv", root / "walk" / "bad.csv")
    return root


def outputs(directory: Path) -> dict:
    """Every file's bytes, but the hash cache (its file times and absolute paths differ from run to run)."""
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*"))
            if p.is_file() and p.name != HASHES_NAME}


def comparable(report_path: Path, out: Path) -> dict:
    report = json.loads(report_path.read_text())
    for record in report["files"]:
        record["seconds"] = None
        record["output"] = os.path.relpath(record["output"], out)
    return report


def manifest_outputs(out: Path) -> dict:
    entries = json.loads((out / MANIFEST_NAME).read_text())["outputs"]
    return {key: {k: v for k, v in entry.items()} for key, entry in entries.items()}


def run_both(assets, tmp_path, scheduler, options=None, command="resample"):
    options = options or {"fps": 30}
    local = batch.run([assets], command, options, out_dir=tmp_path / "local", jobs=1,
                      report=tmp_path / "local.json")
    remote = batch.run([assets], command, options, out_dir=tmp_path / "dask", scheduler=scheduler,
                       report=tmp_path / "dask.json")
    return local, remote


def test_dask_run_equals_a_local_run(cluster, assets, tmp_path):
    local, remote = run_both(assets, tmp_path, cluster.scheduler_address)
    assert remote.summary() == local.summary() == "6 written, 0 up to date, 1 failed"
    assert outputs(tmp_path / "dask") == outputs(tmp_path / "local")  # manifest included
    assert comparable(tmp_path / "dask.json", tmp_path / "dask") == comparable(tmp_path / "local.json",
                                                                               tmp_path / "local")
    # the failure message names the file as given, not the absolute path the worker was sent
    assert remote.results[3].error == local.results[3].error
    again = batch.run([assets], "resample", {"fps": 30}, out_dir=tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert again.summary() == "0 written, 6 up to date, 1 failed"


def test_dask_with_a_client_and_relative_paths(cluster, assets, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as client:
        result = batch.run(["assets/walk"], "reduce", {"tolerance": 0.01}, out_dir="small", scheduler=client)
        assert client.status == "running"  # a client given by the caller stays open
    assert [r.status for r in result.results] == ["failed", "written", "written", "written"]
    assert result.results[0].error.startswith("assets/walk/bad.csv:3:")
    local = batch.run(["assets/walk"], "reduce", {"tolerance": 0.01}, out_dir="small-local", jobs=1)
    assert outputs(tmp_path / "small") == outputs(tmp_path / "small-local")


def test_a_worker_killed_mid_file_loses_nothing(cluster, assets, tmp_path, pause_marker):
    """The first file a worker starts pauses (test hook) with its output half written to a temporary
    file; the test kills that worker process with SIGKILL; the scheduler reruns the chunk on another
    worker. Outputs, manifest and report equal a local run's, and no temporary file is left."""
    pid_file = Path(str(pause_marker) + ".pid")
    for leftover in (pause_marker, pid_file, Path(str(pause_marker) + ".claim")):
        leftover.unlink(missing_ok=True)
    Path(str(pause_marker) + ".arm").write_text("")
    killed = []

    def kill_the_paused_worker():
        deadline = time.monotonic() + WAIT_SECONDS
        while not (pause_marker.exists() and pid_file.exists()) and time.monotonic() < deadline:
            time.sleep(0.01)
        if pause_marker.exists():
            partial = Path(pause_marker.read_text())
            killed.append((int(pid_file.read_text()), partial.exists()))
            os.kill(killed[0][0], signal.SIGKILL)

    killer = threading.Thread(target=kill_the_paused_worker, daemon=True)
    killer.start()
    try:
        remote = batch.run([assets], "resample", {"fps": 30}, out_dir=tmp_path / "dask",
                           scheduler=cluster.scheduler_address, report=tmp_path / "dask.json")
    finally:
        killer.join(timeout=WAIT_SECONDS)
        Path(str(pause_marker) + ".arm").unlink(missing_ok=True)
    assert killed, "no worker reached the pause"
    assert killed[0][1], "the paused worker had no partial output when it was killed"
    local = batch.run([assets], "resample", {"fps": 30}, out_dir=tmp_path / "local", jobs=1,
                      report=tmp_path / "local.json")
    assert remote.summary() == local.summary()
    assert outputs(tmp_path / "dask") == outputs(tmp_path / "local")
    assert not [p for p in (tmp_path / "dask").rglob("*.tmp")]
    assert comparable(tmp_path / "dask.json", tmp_path / "dask") == comparable(tmp_path / "local.json",
                                                                               tmp_path / "local")


def test_cli_scheduler_option(cluster, assets, tmp_path, run_cli):
    result = run_cli(["resample", assets, "--fps", "24", "--out-dir", tmp_path / "dask",
                      "--scheduler", cluster.scheduler_address])
    assert result.status == 1  # walk/bad.csv
    assert result.stderr_lines[-1] == "6 written, 0 up to date, 1 failed"
    local = run_cli(["resample", assets, "--fps", "24", "--out-dir", tmp_path / "local", "-j", "1"])
    assert local.stderr == result.stderr.replace(str(tmp_path / "dask"), str(tmp_path / "local"))
    assert outputs(tmp_path / "dask") == outputs(tmp_path / "local")
    checked = run_cli(["check", assets, "--json", "--scheduler", cluster.scheduler_address])
    assert json.loads(checked.stdout) == json.loads(run_cli(["check", assets, "--json", "-j", "1"]).stdout)


def test_a_scheduler_without_workers_is_an_error_not_a_hang(tmp_path, monkeypatch):
    from quatanim.batch import executors

    monkeypatch.setattr(executors, "CONNECT_TIMEOUT", 0.5)
    with distributed.LocalCluster(n_workers=0, processes=True, host="127.0.0.1", dashboard_address=":0",
                                  silence_logs=50) as empty:
        with pytest.raises(batch.SchedulerError, match="has no workers"):
            batch.run([SAMPLES / "rig.csv"], "resample", {"fps": 30}, out_dir=tmp_path / "out",
                      scheduler=empty.scheduler_address)
    assert not (tmp_path / "out" / "rig.csv").exists()
