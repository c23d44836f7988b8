"""Which files a batch reads and where each one's output goes.

:func:`discover` expands the arguments: a file is itself; a directory is every
file under it, recursively, whose suffix quatanim reads (``.csv``, ``.gltf``,
``.glb``, ``.bvh``, ``.usd``, ``.usda``, ``.usdc``, ``.usdz``, any case), in sorted order of their relative paths.
Hidden files and directories (names starting with ``.``) and the output
directory itself are skipped, so ``quatanim resample assets/ --out-dir
assets/60fps`` does not read its own outputs on the next run.

:func:`plan` gives each input its output under ``out_dir``: the input's path
relative to the argument it came from (a file argument: its name), with the
output format's suffix. Two inputs that would write the same output, or an
output that is one of the inputs, are refused before anything runs.
"""

from __future__ import annotations

import os

from ..errors import InputError, UsageError

#: input suffixes a directory is searched for (lower case)
READ_SUFFIXES = (".csv", ".gltf", ".glb", ".bvh", ".usd", ".usda", ".usdc", ".usdz")
#: output format -> suffix
FORMAT_SUFFIXES = {"csv": ".csv", "npy": ".npy", "json": ".json", "gltf": ".gltf", "glb": ".glb", "usda": ".usda",
                   "usdc": ".usdc", "usdz": ".usdz"}


class BatchUsageError(UsageError):
    """The batch as asked cannot run (colliding outputs, an output over an input, ``--out-dir`` a file).

    The CLI reports it as a usage error (exit status 2); nothing has been read or written.

    Examples
    --------
    >>> from quatanim import batch
    >>> batch.plan(["samples/rig.csv", "samples/rig.glb"], "resample", out_dir="build", format="csv")
    Traceback (most recent call last):
    ...
    quatanim.batch.inputs.BatchUsageError: samples/rig.csv and samples/rig.glb would both write build/rig.csv; ...
    """


class Job:
    """One input of a batch: where it came from and what it writes.

    Attributes
    ----------
    index : int
        Position in the batch (results and the report keep this order).
    input : str
        The input path (as found: the argument, or the argument joined with the relative path).
    relative : str
        The input's path relative to the argument it came from.
    output : str or None
        The output path (None for commands that write nothing: ``check``, ``inspect``).
    format : str or None
        The output format.

    Parameters
    ----------
    index, input, relative, output, format
        The attributes, as above.

    Examples
    --------
    >>> from quatanim import batch
    >>> batch.plan(["samples/"], "inspect")[:2]
    [Job(0, 'samples/interpolations.gltf', output=None), Job(1, 'samples/multi_animation.glb', output=None)]
    """

    __slots__ = ("index", "input", "relative", "output", "format")

    def __init__(self, index: int, input: str, relative: str, output: str | None = None, format: str | None = None):
        self.index, self.input, self.relative, self.output, self.format = index, input, relative, output, format

    def __repr__(self) -> str:
        return f"Job({self.index}, {self.input!r}, output={self.output!r})"


def _inside(path: str, directory: str | None) -> bool:
    if directory is None:
        return False
    path, directory = os.path.realpath(path), os.path.realpath(directory)
    return path == directory or path.startswith(directory.rstrip(os.sep) + os.sep)


def _walk(top: str, skip: str | None) -> list[str]:
    """Relative paths of the readable files under ``top``, sorted by their components.

    As ``os.walk`` (symbolic links to directories are not followed, unreadable
    directories are passed over), with one ``scandir`` per directory.
    """
    found = []
    pending = [("", top)]
    while pending:
        relative, directory = pending.pop()
        try:
            with os.scandir(directory) as entries:
                entries = list(entries)
        except OSError:
            continue
        for entry in entries:
            name = entry.name
            if name.startswith("."):
                continue
            try:
                is_directory = entry.is_dir()
            except OSError:
                continue
            if is_directory:
                if not entry.is_symlink() and not _inside(entry.path, skip):
                    pending.append((relative + name + os.sep, entry.path))
            elif os.path.splitext(name)[1].lower() in READ_SUFFIXES:
                found.append(relative + name)
    return sorted(found, key=lambda relative: relative.split(os.sep))


def discover(arguments, out_dir: str | None = None) -> list[Job]:
    """The inputs named by ``arguments`` (files and directories), in order.

    Raises
    ------
    InputError
        A directory holds no file quatanim reads.
    """
    jobs: list[Job] = []
    for argument in arguments:
        argument = os.fspath(argument)
        if argument != "-" and os.path.isdir(argument):
            relatives = _walk(argument, out_dir)
            if not relatives:
                raise InputError(f"no file quatanim reads ({', '.join(READ_SUFFIXES)}) in this directory or "
                                 "below it; expected a directory of keyframe files", argument)
            jobs += [Job(len(jobs) + i, os.path.join(argument, relative), relative)
                     for i, relative in enumerate(relatives)]
        else:
            jobs.append(Job(len(jobs), argument, os.path.basename(argument) or argument))
    return jobs


def output_path(out_dir: str, relative: str, fmt: str) -> str:
    """``out_dir/relative`` with the suffix of ``fmt`` in place of the input's."""
    stem = os.path.splitext(relative)[0]
    return os.path.join(out_dir, stem + FORMAT_SUFFIXES[fmt])


def plan(jobs: list[Job], out_dir: str, formats, overwrite: bool = False) -> list[Job]:
    """Give each job its output under ``out_dir``; ``formats(job)`` is the output format of a job.

    Raises
    ------
    BatchUsageError
        ``out_dir`` is not a directory, ``-`` (stdin) is among the inputs, two inputs would write
        the same output, or an output would replace an input (unless ``overwrite``).
    """
    if os.path.exists(out_dir) and not os.path.isdir(out_dir):
        raise BatchUsageError(f"{out_dir}: --out-dir is an existing file; expected a directory (it is created "
                              "when missing)")
    taken: dict[str, Job] = {}
    cwd = os.getcwd()

    def absolute(path: str) -> str:  # os.path.abspath without a getcwd per call
        return os.path.normcase(os.path.normpath(os.path.join(cwd, path)))

    for job in jobs:
        if job.input == "-":
            raise BatchUsageError("'-' (stdin) cannot be one of the inputs of --out-dir; expected files or "
                                  "directories")
        job.format = formats(job)
        job.output = output_path(out_dir, job.relative, job.format)
        key = absolute(job.output)
        if key in taken:
            raise BatchUsageError(f"{taken[key].input} and {job.input} would both write {job.output}; expected "
                                  "inputs whose outputs differ (rename one, or run them into different --out-dir)")
        taken[key] = job
    if not overwrite:
        inputs = {absolute(job.input): job for job in jobs}
        identities = {}
        for job in jobs:
            identity = _identity(job.input)
            if identity is not None:
                identities.setdefault(identity, job)
        for key, job in taken.items():
            source = inputs.get(key) or identities.get(_identity(job.output))
            if source is not None:
                which = "its own input" if source is job else f"the input {source.input}"
                raise BatchUsageError(f"{job.input}: its output {job.output} would replace {which}; expected an "
                                      "--out-dir apart from the inputs (or --overwrite)")
    return jobs


def _identity(path: str):
    """``(device, inode)`` of an existing file (through symbolic links), else None."""
    try:
        status = os.stat(path)
    except (OSError, ValueError):
        return None
    return status.st_dev, status.st_ino
