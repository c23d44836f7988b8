"""``quatanim.batch.run``: one command over many files, incremental, in processes or on a Dask cluster."""

from __future__ import annotations

import json
import os
import time

from .._version import __version__
from . import inputs as discovery
from .executors import Dask, Inline, Processes, available_cpus, connect
from .inputs import BatchUsageError, Job
from .lock import Lock
from .manifest import Manifest

#: commands :func:`run` knows, and whether each writes an output per input
COMMANDS = {"resample": True, "reduce": True, "convert": True, "check": False, "inspect": False, "compress": True}
#: statuses of a file in the report
WRITTEN, UP_TO_DATE, FAILED = "written", "up-to-date", "failed"
#: status of a file of a command that writes nothing (check, inspect) when it was read
DONE = "done"
#: options that never change an output (so they are not part of the manifest's identity)
NOT_RESULT_OPTIONS = ("overwrite",)
#: largest number of files sent to a worker at once; chunks are smaller when there are few files
MAX_CHUNK = 16
#: the manifest is saved at most this often while files complete (and always at the end)
SAVE_INTERVAL = 1.0
#: input suffix -> the default output format of resample and reduce (BVH cannot be written: CSV)
DEFAULT_FORMATS = {".csv": "csv", ".gltf": "gltf", ".glb": "glb", ".bvh": "csv", ".usda": "usda", ".usdc": "usdc",
                   ".usd": "usdc", ".usdz": "usdz"}


class FileResult:
    """What happened to one input of a batch.

    Attributes
    ----------
    input, output : str
        Paths as given (``output`` is None for ``check`` and ``inspect``).
    status : {"written", "up-to-date", "failed", "done"}
        ``done``: read and reported (``check``, ``inspect``).
    error : str or None
        The one-line message (what the CLI prints after ``Error:``).
    seconds : float
        Time spent on the file (0 when up to date).
    tracks, keys_in, frames_out, keys_out : int or None
        Counts: tracks processed, keys read, frames written (``resample``) or keys written
        (``reduce``, ``convert``: rows).
    warnings : list of str
        One line per warning, without the ``Warning:`` prefix.
    data : dict
        The command's own results: ``findings`` (check), ``summary`` (inspect), ``reduce``.

    Parameters
    ----------
    job : Job
        The input (and output) it is about.
    status : {"written", "up-to-date", "failed", "done"}
    record : dict
        What the task returned (:func:`quatanim.batch.tasks.run_one`): counts, ``error``,
        ``seconds``, ``warnings`` and the command's own data.

    Examples
    --------
    >>> import quatanim
    >>> result = quatanim.resample_file("samples/walk_cycle.csv", "walk30.csv", fps=30)
    >>> result.status, result.ok, result.tracks, result.keys_in, result.frames_out
    ('written', True, 1, 9, 34)
    >>> sorted(result.as_dict())
    ['error', 'frames_out', 'input', 'keys_in', 'output', 'seconds', 'status', 'tracks', 'warnings']
    """

    __slots__ = ("index", "input", "output", "status", "error", "seconds", "tracks", "keys_in", "frames_out",
                 "keys_out", "warnings", "data")
    COUNTS = ("tracks", "keys_in", "frames_out", "keys_out")

    def __init__(self, job: Job, status: str, record: dict):
        self.index, self.input, self.output = job.index, job.input, job.output
        self.status = status
        self.error = record.get("error")
        self.seconds = float(record.get("seconds", 0.0))
        for name in self.COUNTS:
            setattr(self, name, record.get(name))
        self.warnings = list(record.get("warnings", ()))
        self.data = {key: value for key, value in record.items()
                     if key not in self.COUNTS and key not in ("ok", "error", "seconds", "warnings",
                                                               "input_sha256", "output_sha256", "resources",
                                                               "input_stat", "output_stat", "resource_stats")}

    @property
    def ok(self) -> bool:
        """True unless the file failed."""
        return self.status != FAILED

    def as_dict(self) -> dict:
        """The report's record: input, output, status, error, seconds, counts, warnings."""
        record = {"input": self.input, "output": self.output, "status": self.status, "error": self.error,
                  "seconds": round(self.seconds, 6), "tracks": self.tracks, "keys_in": self.keys_in}
        if self.frames_out is not None or self.keys_out is None:
            record["frames_out"] = self.frames_out
        if self.keys_out is not None:
            record["keys_out"] = self.keys_out
        record["warnings"] = self.warnings
        if "reduce" in self.data:
            record["reduce"] = self.data["reduce"]
        if "compress" in self.data:  # quatanim compress: its measured sizes and errors in the record itself
            record.update(self.data["compress"])
        return record

    def __repr__(self) -> str:
        return f"FileResult({self.input!r}, {self.status!r})"


class BatchResult:
    """The results of :func:`run`, one per input in input order (files never started are left out).

    Parameters
    ----------
    command : str
        The command that was run.
    results : list of FileResult
        In input order.
    not_started : int
        Files that ``fail_fast`` left unstarted.

    Examples
    --------
    >>> from quatanim import batch
    >>> result = batch.run(["samples/walk_cycle.csv", "samples/walk.bvh"], "check", {"max_step": 3.14159})
    >>> result.summary(), result.ok, [r.status for r in result.results]
    ('2 read, 0 failed', True, ['done', 'done'])
    """

    def __init__(self, command: str, results: list, not_started: int = 0):
        self.command = command
        self.results = results
        self.not_started = not_started

    def count(self, status: str) -> int:
        """How many files have ``status`` (``"written"``, ``"up-to-date"``, ``"failed"``, ``"done"``)."""
        return sum(result.status == status for result in self.results)

    @property
    def ok(self) -> bool:
        """True when no file failed (and none was left unstarted)."""
        return not self.not_started and all(result.ok for result in self.results)

    def summary(self) -> str:
        """``120 written, 3 up to date, 1 failed`` (and how many ``--fail-fast`` left unstarted)."""
        if COMMANDS.get(self.command, True):
            text = f"{self.count(WRITTEN)} written, {self.count(UP_TO_DATE)} up to date, {self.count(FAILED)} failed"
        else:
            text = f"{self.count(DONE)} read, {self.count(FAILED)} failed"
        if self.not_started:
            text += f", {self.not_started} not started"
        return text

    def report(self, options: dict | None = None) -> dict:
        """The ``--report`` document: ``{"quatanim", "command", "summary", "files": [record, …]}``."""
        return {"quatanim": __version__, "command": self.command,
                "summary": {WRITTEN: self.count(WRITTEN), UP_TO_DATE: self.count(UP_TO_DATE),
                            FAILED: self.count(FAILED), "not_started": self.not_started},
                "files": [result.as_dict() for result in self.results]}


def default_format(command: str, input: str) -> str:
    """The output format of ``input`` when none is asked for: its own (CSV for BVH, and for ``convert``).

    Parameters
    ----------
    command : str
        ``resample``, ``reduce`` or ``convert``.
    input : str
        The input's path (only its suffix counts).

    Returns
    -------
    str
        ``csv``, ``gltf``, ``glb``, or for a USD stage ``usda``, ``usdc`` (also ``.usd``), ``usdz``.

    Raises
    ------
    Nothing
        An unknown suffix gives ``csv`` (the reader then says what is wrong).

    Examples
    --------
    >>> default_format("resample", "rig.GLB"), default_format("resample", "walk.bvh"), default_format("convert", "a.glb")
    ('glb', 'csv', 'csv')
    """
    if command == "convert":
        return "csv"
    if command == "compress":
        return "gltf" if input.lower().endswith(".gltf") else "glb"
    return DEFAULT_FORMATS.get(os.path.splitext(input)[1].lower(), "csv")


def plan(inputs, command: str, *, out_dir: str | None = None, format: str | None = None,
         overwrite: bool = False) -> list[Job]:
    """The jobs of a batch: every input found in ``inputs`` and, with ``out_dir``, its output.

    Directories are searched recursively for the suffixes quatanim reads, in sorted order; each
    output keeps its input's path relative to its argument, with the suffix of ``format``.

    Parameters
    ----------
    inputs : sequence of str
        Files and directories.
    command : {"resample", "reduce", "convert", "check", "inspect"}
    out_dir : str, optional
        Where the outputs go (required for the commands that write).
    format : str, optional
        The output format of every file (default: :func:`default_format`).
    overwrite : bool
        Allow an output to be one of the inputs.

    Returns
    -------
    list of Job
        In input order; :func:`run` takes them as its ``inputs``.

    Raises
    ------
    InputError
        A directory holds no file quatanim reads.
    BatchUsageError
        See :func:`quatanim.batch.inputs.plan`.

    Examples
    --------
    >>> [(job.input, job.output) for job in plan(["samples/walk_cycle.csv", "samples/walk.bvh"], "resample",
    ...                                          out_dir="build")]
    [('samples/walk_cycle.csv', 'build/walk_cycle.csv'), ('samples/walk.bvh', 'build/walk.csv')]
    """
    if command not in COMMANDS:
        raise ValueError(f"unknown command {command!r}; expected one of {', '.join(COMMANDS)}")
    jobs = discovery.discover(inputs, out_dir)
    if COMMANDS[command]:
        if out_dir is None:
            raise BatchUsageError(f"{command} of several files needs --out-dir DIR for the outputs")
        discovery.plan(jobs, out_dir, lambda job: format or default_format(command, job.input), overwrite)
    return jobs


def _identity(command: str, options: dict, fmt: str | None, strict: bool) -> dict:
    """The options that change an output, as the manifest stores them (JSON types only)."""
    chosen = {key: value for key, value in options.items() if key not in NOT_RESULT_OPTIONS}
    return json.loads(json.dumps({"command": command, "format": fmt, "strict": strict, **chosen}, sort_keys=True,
                                 default=str))


def _chunks(items: list, workers: int, largest: int):
    """Chunks of ``items``, each about a quarter of an even share of what is left (1 to ``largest``).

    Big chunks while much is left keep the per-chunk cost small; chunks shrink towards the end so
    that the workers finish together.
    """
    start = 0
    while start < len(items):
        size = max(1, min(largest, (len(items) - start) // (4 * workers)))
        yield items[start:start + size]
        start += size


def _remove_stale_temporaries(jobs: list) -> None:
    """Remove temporary files of this batch's outputs left by a worker that was killed mid-write."""
    from ..io.atomic import TEMPORARY_NAME_STEM, TEMPORARY_SUFFIX

    by_directory: dict[str, set] = {}
    for job in jobs:
        name = os.path.basename(job.output)
        by_directory.setdefault(os.path.dirname(job.output) or ".", set()).add("." + name[:TEMPORARY_NAME_STEM] + ".")
    for directory, prefixes in by_directory.items():
        try:
            names = os.listdir(directory)
        except OSError:
            continue
        for name in names:
            if name.endswith(TEMPORARY_SUFFIX) and name.startswith(".") and any(map(name.startswith, prefixes)):
                try:
                    os.unlink(os.path.join(directory, name))
                except OSError:
                    pass


def run(inputs, command: str, options: dict | None = None, *, out_dir: str | None = None,
        format: str | None = None, jobs: int | None = None, executor: str = "auto", scheduler=None,
        force: bool = False, fail_fast: bool = False, strict: bool = False, overwrite: bool = False,
        report: str | None = None, on_result=None, wait: float = 0.0, force_unlock: bool = False) -> BatchResult:
    """Run ``command`` on every file of ``inputs``; return what happened to each.

    Parameters
    ----------
    inputs : sequence of str, or of :class:`~quatanim.batch.inputs.Job`
        Files and directories (searched recursively, sorted), or jobs from :func:`plan`.
    command : {"resample", "reduce", "convert", "check", "inspect"}
    options : dict
        The command's options, as :mod:`quatanim.batch.tasks` reads them (``fps``, ``method``…;
        ``convert`` also ``conversion``). Angles are radians.
    out_dir : str
        Where outputs go (required for commands that write), mirroring each input's path
        relative to its argument; it also holds the manifest.
    format : str, optional
        Output format for every file (default: each input's own; CSV for BVH and ``convert``).
    jobs : int, optional
        Worker processes (default: the CPUs this process may use). 1 runs in this process.
    executor : {"auto", "inline", "processes"}
        ``auto``: in this process for one job or one file, else processes.
    scheduler : str or distributed.Client, optional
        Run on a Dask cluster instead (``tcp://host:8786``, or a client). Workers must see the
        inputs and ``out_dir`` at the same paths; this process writes the manifest and report.
    force : bool
        Redo every output, even those the manifest says are up to date.
    fail_fast : bool
        Start no new file after the first failure.
    strict : bool
        quatanim's warnings fail their file.
    overwrite : bool
        Allow an output to replace an input.
    report : str, optional
        Write the JSON report there (``-`` for stdout).
    on_result : callable, optional
        Called with each :class:`FileResult`, in input order, as soon as it and all before it are done.
    wait : float
        Seconds to wait for another run that is writing ``out_dir`` (default 0: fail at once).
        A command that writes holds the lock of ``out_dir`` (:mod:`quatanim.batch.lock`) while it runs.
    force_unlock : bool
        Take over a lock left in ``out_dir`` by a run on another host (with a warning).

    Returns
    -------
    BatchResult
        Results in input order; results, outputs, manifest and report do not depend on ``jobs``
        or the executor (apart from ``seconds``).

    Raises
    ------
    BatchUsageError, InputError, SchedulerError
        Before anything is written: the batch cannot run as asked.
    OutDirLocked
        Before anything is written: another run is writing ``out_dir`` (still after ``wait`` seconds).

    Examples
    --------
    >>> from quatanim import batch
    >>> inputs = ["samples/walk_cycle.csv", "samples/rig.glb"]
    >>> result = batch.run(inputs, "resample", {"fps": 30, "method": "squad"}, out_dir="build/30fps", jobs=1)
    >>> result.summary(), [r.output for r in result.results]
    ('2 written, 0 up to date, 0 failed', ['build/30fps/walk_cycle.csv', 'build/30fps/rig.glb'])
    >>> batch.run(inputs, "resample", {"fps": 30, "method": "squad"}, out_dir="build/30fps").summary()
    '0 written, 2 up to date, 0 failed'
    """
    options = dict(options or {})
    if options.get("overwrite"):
        overwrite = True
    planned = (list(inputs) if inputs and all(isinstance(item, Job) for item in inputs)
               else plan(inputs, command, out_dir=out_dir, format=format, overwrite=overwrite))
    writes = COMMANDS[command]
    client = connect(scheduler) if scheduler is not None else None  # before anything is written
    manifest = None
    lock = None
    if writes:
        try:
            os.makedirs(out_dir, exist_ok=True)
            lock = Lock(out_dir, command).acquire(wait, force_unlock)
            manifest = Manifest.load(out_dir)
        except BaseException:
            if lock is not None:
                lock.release()
            if client is not None and client is not scheduler:
                client.close()
            raise
    try:
        return _run(planned, command, options, manifest, client, scheduler, executor, jobs, strict, force,
                    fail_fast, overwrite, report, on_result)
    finally:
        if lock is not None:
            lock.release()


def _run(planned, command, options, manifest, client, scheduler, executor, jobs, strict, force, fail_fast,
         overwrite, report, on_result) -> BatchResult:
    """:func:`run` once the output folder is locked and its manifest read."""
    writes = COMMANDS[command]
    results, todo = _skip_up_to_date(planned, manifest, command, options, strict, force)
    by_index = {job.index: job for job in planned}
    emitted = 0
    order = [job.index for job in planned]

    def emit() -> None:
        nonlocal emitted
        while emitted < len(order) and order[emitted] in results:
            if on_result is not None:
                on_result(results[order[emitted]])
            emitted += 1

    emit()
    pool = _executor(command, options, strict, client, scheduler, executor, jobs, todo)
    remote = isinstance(pool, Dask)
    largest = 1 if (fail_fast or isinstance(pool, Inline)) else MAX_CHUNK
    chunks = _chunks([(job.index, os.path.abspath(job.input) if remote else job.input,
                       (os.path.abspath(job.output) if remote else job.output) if job.output else None)
                      for job in todo], pool.workers, largest)
    stop = False
    finished = False
    last_save = time.monotonic()
    try:
        for chunk in chunks:
            pool.submit(chunk)
            if pool.pending() >= pool.slots:
                break
        while pool.pending():
            for index, record in pool.next_done():
                job = by_index[index]
                if remote:
                    record = _local_paths(record, job)
                status = FAILED if not record.get("ok") else WRITTEN if writes else DONE
                record["warnings"] = [_name_file(line, job.input) for line in record.get("warnings", ())]
                if status == FAILED:
                    record["error"] = _name_file(record.get("error") or "failed", job.input)
                    stop = stop or fail_fast
                results[index] = FileResult(job, status, record)
                if manifest is not None and status == WRITTEN and record.get("output_sha256"):
                    manifest.record(job.output, _entry(job, record, _identity(command, options, job.format, strict)),
                                    {job.input: record.get("input_stat"), job.output: record.get("output_stat"),
                                     **(record.get("resource_stats") or {})})
                elif manifest is not None and status == FAILED:
                    manifest.forget(job.output)
            if manifest is not None and manifest.dirty and time.monotonic() - last_save >= SAVE_INTERVAL:
                manifest.save()
                last_save = time.monotonic()
            emit()
            if not stop:
                for chunk in chunks:
                    pool.submit(chunk)
                    if pool.pending() >= pool.slots:
                        break
        finished = True
    finally:
        pool.close(cancel=not finished)
        if manifest is not None:
            manifest.save()
        if not finished and isinstance(pool, Processes) and writes:
            _remove_stale_temporaries(todo)  # of workers stopped mid-write (all have exited by now)
    if writes and todo:
        _remove_stale_temporaries(todo)
    emit()
    ordered = [results[index] for index in order if index in results]
    batch = BatchResult(command, ordered, not_started=len(order) - len(ordered))
    if report is not None:
        write_report(report, batch, [job.input for job in planned], overwrite=overwrite)
    return batch


def _skip_up_to_date(planned, manifest, command, options, strict, force):
    """Results of the jobs the manifest says are up to date, and the jobs left to do."""
    results: dict[int, FileResult] = {}
    todo: list[Job] = []
    identities: dict = {}  # per output format
    for job in planned:
        entry = None
        if manifest is not None and not force:
            if job.format not in identities:
                identities[job.format] = _identity(command, options, job.format, strict)
            entry = manifest.up_to_date(job.output, job.input, identities[job.format], __version__)
        if entry is not None:
            results[job.index] = FileResult(job, UP_TO_DATE, {**entry.get("record", {}), "seconds": 0.0})
        else:
            todo.append(job)
    return results, todo


def _executor(command, options, strict, client, scheduler, executor, jobs, todo):
    """Dask with a client; in this process for one job or one file; else worker processes."""
    if client is not None:
        return Dask(command, options, strict, client, own_client=client is not scheduler)
    if executor == "inline" or (executor == "auto" and (len(todo) <= 1 or (jobs or available_cpus()) <= 1)):
        return Inline(command, options, strict)
    formats = {job.format for job in todo if job.format}
    return Processes(command, options, strict, max(1, jobs or available_cpus()),
                     preload=([job.input for job in todo], formats))


def _entry(job: Job, record: dict, identity: dict) -> dict:
    """The manifest entry of a written output."""
    return {"input": job.input, "input_sha256": record.get("input_sha256"), "options": identity,
            "quatanim": __version__, "output_sha256": record["output_sha256"],
            "resources": record.get("resources") or {},
            "record": {key: record.get(key) for key in (*FileResult.COUNTS, "warnings") if record.get(key) is not None}}


def _name_file(message: str, input: str) -> str:
    """``FILE: message`` unless the message already starts with the file."""
    return message if message.startswith(input) else f"{input}: {message}"


def _local_paths(record: dict, job: Job) -> dict:
    """A Dask worker's record with the absolute paths it was given put back as the user gave them."""
    replacements = [(os.path.abspath(job.input), job.input)]
    if job.output:
        replacements.append((os.path.abspath(job.output), job.output))

    def local(text):
        for absolute, given in replacements:
            text = text.replace(absolute, given)
        return text

    record = dict(record)
    if record.get("error"):
        record["error"] = local(record["error"])
    record["warnings"] = [local(line) for line in record.get("warnings", ())]
    return record


def write_report(path: str, batch: BatchResult, inputs=(), overwrite: bool = False) -> None:
    """Write :meth:`BatchResult.report` as JSON to ``path`` (atomically; ``-`` is stdout).

    Parameters
    ----------
    path : str
        The report file, or ``"-"``.
    batch : BatchResult
    inputs : sequence of str
        Files the report must not replace (unless ``overwrite``).
    overwrite : bool

    Returns
    -------
    None

    Raises
    ------
    OutputError
        The file cannot be written, or is one of ``inputs``.

    Examples
    --------
    >>> import json
    >>> from quatanim import batch
    >>> result = batch.run(["samples/walk.bvh"], "inspect", {"unit_tolerance": 1e-3})
    >>> write_report("inspect.json", result)
    >>> json.load(open("inspect.json"))["summary"]
    {'written': 0, 'up-to-date': 0, 'failed': 0, 'not_started': 0}
    """
    from ..io.atomic import open_output

    with open_output(path, "w", inputs=list(inputs), overwrite=overwrite) as stream:
        stream.write(json.dumps(batch.report(), indent=2, allow_nan=False) + "\n")
