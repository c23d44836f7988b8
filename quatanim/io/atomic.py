"""Writing outputs so that nothing is ever lost.

:func:`open_output` is the one way quatanim writes a file. For a regular file
(or a path that does not exist yet) it writes a temporary file beside the
target and renames it into place only when everything was written, so a failed
or interrupted run leaves an existing output exactly as it was and no
temporary file behind. ``-`` means standard output; targets that are not
regular files (``/dev/full``, a pipe, a terminal, ``/dev/stdout``) are written
directly, since there is nothing to rename over.

Errors name the path, what went wrong and what was expected::

    out/walk.csv: cannot write: directory 'out' does not exist; expected an existing directory
    /dev/full: cannot write: no space left on device; expected a device with enough free space

Interruption (``KeyboardInterrupt``, or the CLI's SIGTERM handler raising a
``BaseException``) removes the temporary file on the way out. Creating the
temporary file is done with SIGINT and SIGTERM blocked, so a signal arriving
at that moment cannot leave an unregistered temporary file behind.

Testing hook: when the environment variable ``QUATANIM_TEST_PAUSE`` names a
file, the first write to a temporary file is flushed, the temporary file's
path is written to that file, and the write then waits (up to a minute, or
until a file of that name plus ``.release`` exists) so that a test can send a
signal, or start another run, at a known point in the middle of writing.
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import signal
import stat
import sys
import threading
import time
from typing import IO, Iterator, Sequence

from ..errors import OutputError

#: Environment variable naming the marker file of the mid-write pause (tests only).
TEST_PAUSE_VARIABLE = "QUATANIM_TEST_PAUSE"
#: Longest wait of the test pause, in seconds (a test that forgets its signal still ends).
TEST_PAUSE_SECONDS = 60.0
#: Temporary files are ``.<target name>.<random>.tmp``; the target name is cut to this many
#: characters so the temporary name stays within the file system's name limit.
TEMPORARY_NAME_STEM = 100
TEMPORARY_SUFFIX = ".tmp"

#: Flush each output to the device (fsync) before renaming it into place. :mod:`quatanim.batch` turns
#: this off in its workers: the rename alone keeps outputs whole when a process dies, and a batch's
#: manifest records each output's hash, so one that a power failure left incomplete is redone.
FSYNC = True

#: What was wrong and what was expected, for the usual write errors.
_WRITE_ERRORS = {
    errno.ENOSPC: ("no space left on device", "expected a device with enough free space"),
    errno.EDQUOT: ("disk quota exceeded", "expected enough quota for the output"),
    errno.EFBIG: ("file too large", "expected room for the output within the file size limit"),
    errno.EACCES: ("permission denied", "expected a directory and file you may write"),
    errno.EPERM: ("operation not permitted", "expected a directory and file you may write"),
    errno.EROFS: ("read-only file system", "expected a writable file system"),
    errno.ENOENT: ("no such file or directory", "expected an existing directory"),
    errno.ENOTDIR: ("a component of the path is not a directory", "expected an existing directory"),
    errno.ENAMETOOLONG: ("file name too long", "expected a shorter file name"),
    errno.EIO: ("input/output error", "expected a working device"),
}


def _cannot_write(path: str, error: OSError) -> OutputError:
    if error.errno in _WRITE_ERRORS:
        what, expected = _WRITE_ERRORS[error.errno]
    else:
        what = (error.strerror or str(error) or type(error).__name__).rstrip(".")
        what = what[:1].lower() + what[1:]
        expected = "expected a writable output path"
    return OutputError(f"{path}: cannot write: {what}; {expected}")


def same_file(a: str, b: str) -> bool:
    """True when ``a`` and ``b`` name the same existing file (also through a hard or symbolic link)."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def check_not_input(path: str, inputs: Sequence[str], overwrite: bool = False) -> None:
    """Refuse to write over one of the ``inputs`` unless ``overwrite`` is true.

    Raises
    ------
    OutputError
        ``path`` is one of ``inputs``, a hard link to one, or a symbolic link to one.
    """
    if path == "-" or overwrite:
        return
    for source in inputs:
        if source and source != "-" and same_file(path, source):
            raise OutputError(
                f"{path}: output is the input file {source!r}; expected a different output path, "
                "or --overwrite to replace the input"
            )


def _writes_directly(path: str, target_stat: os.stat_result | None) -> bool:
    """Targets with nothing to rename over: devices, pipes, sockets, ``/dev/stdout``, ``/proc/self/fd/N``."""
    if target_stat is not None and not stat.S_ISREG(target_stat.st_mode):
        return True
    absolute = os.path.abspath(path)
    return absolute in ("/dev/stdout", "/dev/stderr") or absolute.startswith(("/dev/fd/", "/proc/"))


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM until the block is done (main thread only, where Python runs handlers)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class _BinaryStream:
    """What binary writers get: the file, but not an ``io.BufferedWriter`` instance.

    numpy writes arrays to a real file object with ``ndarray.tofile``, whose errors carry no
    errno ("3856 requested and 240 written"), so a full disk could not be told from anything
    else. Through this wrapper numpy calls :meth:`write`, and a failure is the ``OSError``
    with its errno (ENOSPC, EFBIG, EIO) that :func:`open_output` turns into a clear message.
    """

    def __init__(self, stream: IO):
        self._stream = stream

    def write(self, data):
        return self._stream.write(data)

    def __getattr__(self, name):
        return getattr(self._stream, name)


class _PauseAfterFirstWrite:
    """The ``QUATANIM_TEST_PAUSE`` hook: a stream that stops after its first write."""

    def __init__(self, stream: IO, temporary: str, marker: str):
        self._stream = stream
        self._temporary = temporary
        self._marker = marker
        self._paused = False

    def write(self, data):
        count = self._stream.write(data)
        if not self._paused:
            self._paused = True
            self._stream.flush()
            with open(self._marker + ".part", "w", encoding="utf-8") as marker:
                marker.write(self._temporary)
            os.replace(self._marker + ".part", self._marker)
            deadline = time.monotonic() + TEST_PAUSE_SECONDS
            while time.monotonic() < deadline and not os.path.exists(self._marker + ".release"):
                time.sleep(0.01)
        return count

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _text_options(binary: bool) -> dict:
    return {} if binary else {"encoding": "utf-8", "newline": "\n"}


@contextlib.contextmanager
def open_output(
    path: str, mode: str = "wb", *, inputs: Sequence[str] = (), overwrite: bool = False
) -> Iterator[IO]:
    """Open ``path`` for writing, atomically where the target is a regular file.

    Parameters
    ----------
    path : str
        Target path, or ``"-"`` for standard output. A symbolic link is followed:
        the file it points to is replaced and the link kept.
    mode : {"wb", "w"}
        Binary or text (UTF-8, ``\\n`` line ends).
    inputs : sequence of str
        Input paths: writing over one of them (or a hard link to one) is refused
        unless ``overwrite``.
    overwrite : bool
        Allow the output to replace an input (still through a temporary file).

    Raises
    ------
    OutputError
        The output is an input, the directory does not exist, permission is
        denied, the device is full... The message names ``path``. Any existing
        file at ``path`` is then unchanged and no temporary file is left.
    BrokenPipeError
        Standard output was closed by its reader (the CLI stops quietly).

    Examples
    --------
    >>> with open_output("walk30.csv", "w", inputs=["walk.csv"]) as stream:  # doctest: +SKIP
    ...     stream.write("time,w,x,y,z\\n")
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"expected mode 'wb' or 'w', got {mode!r}")
    binary = mode == "wb"
    check_not_input(path, inputs, overwrite)
    if path == "-":
        yield from _write_stdout(binary)
        return

    try:
        target_stat = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        target_stat = None
    except OSError as error:
        raise _cannot_write(path, error) from None
    if target_stat is not None and stat.S_ISDIR(target_stat.st_mode):
        raise OutputError(f"{path}: cannot write: is a directory; expected a file path")
    if _writes_directly(path, target_stat):
        yield from _write_directly(path, mode, binary)
        return
    yield from _write_replacing(path, binary, target_stat)


def _write_stdout(binary: bool) -> Iterator[IO]:
    stream = sys.stdout.buffer if binary else sys.stdout
    try:
        yield _BinaryStream(stream) if binary else stream
        stream.flush()
    except BrokenPipeError:
        raise
    except OutputError:
        raise
    except OSError as error:
        raise _cannot_write("<stdout>", error) from None


def _write_directly(path: str, mode: str, binary: bool) -> Iterator[IO]:
    try:
        stream = open(path, mode, **_text_options(binary))
    except OSError as error:
        raise _cannot_write(path, error) from None
    try:
        yield _BinaryStream(stream) if binary else stream
        stream.close()  # flushes: a full device reports ENOSPC here
    except OutputError:
        raise
    except OSError as error:
        raise _cannot_write(path, error) from None
    finally:
        with contextlib.suppress(OSError, ValueError):
            stream.close()


#: How a temporary file is opened: created here, never an existing file or a link, not inherited.
_TEMPORARY_FLAGS = (os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
                    | getattr(os, "O_BINARY", 0))


def _create_temporary(directory: str, prefix: str) -> tuple[int, str]:
    """``(descriptor, path)`` of a new file ``<prefix><random><TEMPORARY_SUFFIX>`` in ``directory``, mode 0600.

    What ``tempfile.mkstemp`` does, without importing :mod:`tempfile` (with :mod:`random` and
    :mod:`shutil`, about 15 ms of every command's start-up).
    """
    for _ in range(100):
        path = os.path.join(directory, f"{prefix}{os.urandom(6).hex()}{TEMPORARY_SUFFIX}")
        try:
            return os.open(path, _TEMPORARY_FLAGS, 0o600), path
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "no unused temporary file name", directory)


def _write_replacing(path: str, binary: bool, target_stat: os.stat_result | None) -> Iterator[IO]:
    # Replace the file a symbolic link points to, not the link.
    real_path = os.path.realpath(path) if os.path.islink(path) else path
    directory = os.path.dirname(os.path.abspath(real_path))
    if not os.path.isdir(directory):
        shown = os.path.dirname(path) or "."
        if os.path.exists(directory):
            raise OutputError(f"{path}: cannot write: {shown!r} is not a directory; expected an existing directory")
        raise OutputError(f"{path}: cannot write: directory {shown!r} does not exist; expected an existing directory")
    prefix = "." + os.path.basename(real_path)[:TEMPORARY_NAME_STEM] + "."
    temporary = None
    try:
        with _signals_deferred():
            handle, temporary = _create_temporary(directory, prefix)
        raw = os.fdopen(handle, "wb")
        stream = raw if binary else io.TextIOWrapper(raw, encoding="utf-8", newline="\n")
        with stream:
            given = _BinaryStream(stream) if binary else stream
            marker = os.environ.get(TEST_PAUSE_VARIABLE)
            yield _PauseAfterFirstWrite(given, temporary, marker) if marker else given
            stream.flush()
            if FSYNC:
                os.fsync(raw.fileno())
        if target_stat is not None:
            os.chmod(temporary, stat.S_IMODE(target_stat.st_mode))
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(temporary, 0o666 & ~umask)
        os.replace(temporary, real_path)
        temporary = None
    except OutputError:
        raise
    except OSError as error:
        raise _cannot_write(path, error) from None
    finally:
        if temporary is not None:
            _remove(temporary)


def write_bytes(path: str, data: bytes, *, inputs: Sequence[str] = (), overwrite: bool = False) -> None:
    """Write ``data`` to ``path`` through :func:`open_output`."""
    with open_output(path, "wb", inputs=inputs, overwrite=overwrite) as stream:
        stream.write(data)


def _remove(path: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(path)
