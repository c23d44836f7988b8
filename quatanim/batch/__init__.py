"""Many files in one run: ``quatanim.batch.run(inputs, command, options, out_dir=…)``.

The same per-file work as the CLI commands (:mod:`quatanim.batch.tasks`), run
over files and directories (:mod:`quatanim.batch.inputs`), skipping outputs
that are up to date (:mod:`quatanim.batch.manifest`), in this process, in
local worker processes, or on a Dask cluster (:mod:`quatanim.batch.executors`).

>>> from quatanim import batch
>>> result = batch.run(["assets/"], "resample", {"fps": 30}, out_dir="build/30fps", jobs=4)  # doctest: +SKIP
>>> print(result.summary())  # doctest: +SKIP
120 written, 3 up to date, 1 failed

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
}

__all__ = ["run", "plan", "BatchResult", "FileResult", "Job", "BatchUsageError", "SchedulerError", "Manifest",
           "MANIFEST_NAME", "available_cpus", "default_format", "write_report"]


__getattr__ = lazy_getattr(__name__, _EXPORTS, globals())


def __dir__():
    return sorted(set(globals()) | set(__all__))
