"""Many files in one run: ``quatanim.batch.run(inputs, command, options, out_dir=…)``.

The same per-file work as the CLI commands (:mod:`quatanim.batch.tasks`), run
over files and directories (:mod:`quatanim.batch.inputs`), skipping outputs
that are up to date (:mod:`quatanim.batch.manifest`), in this process, in
local worker processes, or on a Dask cluster (:mod:`quatanim.batch.executors`).

>>> from quatanim import batch
>>> result = batch.run(["samples/rig.glb", "samples/walk.bvh"], "resample", {"fps": 30}, out_dir="build/30fps",
...                    jobs=2)
>>> print(result.summary())
2 written, 0 up to date, 0 failed

A second run finds every output up to date (the manifest in ``out_dir``);
while a run writes, it holds the folder's lock (:mod:`quatanim.batch.lock`).

Importing this package does not import numpy; the tasks import what their
command needs when they run.
"""

from __future__ import annotations

from .._lazy import lazy_getattr

# public name -> submodule that defines it. Loaded on first use, so that a single-file command
# (which runs quatanim.batch.tasks) does not pay for the manifest's hashlib and json.
_EXPORTS = {
    "SchedulerError": "executors", "available_cpus": "executors",
    "BatchUsageError": "inputs", "Job": "inputs",
    "MANIFEST_NAME": "manifest", "Manifest": "manifest",
    "BatchResult": "runner", "FileResult": "runner", "default_format": "runner", "plan": "runner",
    "run": "runner", "write_report": "runner",
    "LOCK_NAME": "lock", "OutDirLocked": "lock",
}

__all__ = ["run", "plan", "BatchResult", "FileResult", "Job", "BatchUsageError", "SchedulerError", "Manifest",
           "MANIFEST_NAME", "available_cpus", "default_format", "write_report", "OutDirLocked", "LOCK_NAME"]


__getattr__ = lazy_getattr(__name__, _EXPORTS, globals())


def __dir__():
    return sorted(set(globals()) | set(__all__))
