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

from .executors import SchedulerError, available_cpus
from .inputs import BatchUsageError, Job
from .manifest import MANIFEST_NAME, Manifest
from .runner import BatchResult, FileResult, default_format, plan, run, write_report

__all__ = ["run", "plan", "BatchResult", "FileResult", "Job", "BatchUsageError", "SchedulerError", "Manifest",
           "MANIFEST_NAME", "available_cpus", "default_format", "write_report"]
