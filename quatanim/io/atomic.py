"""Writing outputs so that nothing is ever lost.

:func:`open_output` is the one way quatanim writes a file. For a regular file
(or a path that does not exist yet) it writes a temporary file beside the
target and renames it into place only when everything was written, so a failed
or interrupted run leaves an existing output exactly as it was and no
temporary file behind. ``-`` means standard output; targets that are not
regular files (``/dev/null``, a pipe, a terminal) are written directly.
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import stat
import sys
import tempfile
from typing import IO, Iterator, Sequence

from ..errors import OutputError


def _describe(error: OSError) -> str:
    return os.strerror(error.errno) if error.errno else str(error)


def same_file(a: str, b: str) -> bool:
    """True when ``a`` and ``b`` name the same existing file (also through a hard link)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_not_input(path: str, inputs: Sequence[str], overwrite: bool = False) -> None:
    """Refuse to write over one of the ``inputs`` unless ``overwrite`` is true."""
    if path == "-" or overwrite:
        return
    for source in inputs:
        if source and source != "-" and same_file(path, source):
            raise OutputError(
                f"{path}: output is the input file {source!r}; refusing to overwrite it (pass --overwrite to replace it)"
            )


@contextlib.contextmanager
def open_output(
    path: str, mode: str = "wb", *, inputs: Sequence[str] = (), overwrite: bool = False
) -> Iterator[IO]:
    """Open ``path`` for writing, atomically where the target is a regular file.

    Parameters
    ----------
    path : str
        Target path, or ``"-"`` for standard output.
    mode : {"wb", "w"}
        Binary or text (UTF-8, ``\\n`` line ends).
    inputs : sequence of str
        Input paths: writing over one of them is refused unless ``overwrite``.
    overwrite : bool
        Allow the output to replace an input (still through a temporary file).

    Raises
    ------
    OutputError
        The directory does not exist, permission is denied, the device is full...
        The message names ``path``.
    """
    binary = "b" in mode
    check_not_input(path, inputs, overwrite)
    if path == "-":
        stream = sys.stdout.buffer if binary else sys.stdout
        try:
            yield stream
            stream.flush()
        except OSError as error:
            raise OutputError(f"<stdout>: cannot write: {_describe(error)}") from None
        return

    try:
        target_stat = os.stat(path)
    except FileNotFoundError:
        target_stat = None
    except OSError as error:
        raise OutputError(f"{path}: cannot write: {_describe(error)}") from None

    if target_stat is not None and not stat.S_ISREG(target_stat.st_mode):
        if stat.S_ISDIR(target_stat.st_mode):
            raise OutputError(f"{path}: is a directory; expected a file path")
        # A device, pipe or socket: there is nothing to rename over, write directly.
        try:
            with open(path, mode, **({} if binary else {"encoding": "utf-8", "newline": "\n"})) as stream:
                yield stream
        except OSError as error:
            raise OutputError(f"{path}: cannot write: {_describe(error)}") from None
        return

    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise OutputError(f"{path}: cannot write: directory {os.path.dirname(path) or '.'!r} does not exist")
    try:
        handle, temporary = tempfile.mkstemp(dir=directory, prefix=f".{os.path.basename(path)}.", suffix=".tmp")
    except OSError as error:
        raise OutputError(f"{path}: cannot write: {_describe(error)}") from None
    try:
        raw = os.fdopen(handle, "wb")
        stream = raw if binary else io.TextIOWrapper(raw, encoding="utf-8", newline="\n")
        with stream:
            yield stream
            stream.flush()
            os.fsync(raw.fileno())
        if target_stat is not None:
            os.chmod(temporary, stat.S_IMODE(target_stat.st_mode))
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, path)
    except OSError as error:
        _remove(temporary)
        if error.errno == errno.ENOSPC:
            raise OutputError(f"{path}: cannot write: no space left on device") from None
        raise OutputError(f"{path}: cannot write: {_describe(error)}") from None
    except BaseException:
        _remove(temporary)
        raise


def write_bytes(path: str, data: bytes, *, inputs: Sequence[str] = (), overwrite: bool = False) -> None:
    """Write ``data`` to ``path`` through :func:`open_output`."""
    with open_output(path, "wb", inputs=inputs, overwrite=overwrite) as stream:
        stream.write(data)


def _remove(path: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(path)
