"""One writer per output folder: the lock a batch run holds on its ``--out-dir`` while it writes.

A run that writes (``resample``, ``reduce``, ``convert`` with ``--out-dir``) holds
:data:`LOCK_NAME`, a file beside the manifest, from before it reads the manifest
until it has saved it for the last time. The file says who holds it, as one JSON
object: ``{"pid": 4242, "host": "build-3", "started": "2026-12-21T10:04:05+00:00",
"command": "resample"}``.

How it is held
--------------
The file is opened (created when missing) and locked with ``fcntl.flock``
(``LOCK_EX | LOCK_NB``). The kernel releases that lock when the process ends in
any way, even ``kill -9``; on NFS the client passes it to the server, so runs on
different hosts see each other's locks where the mount supports locking. A run
that got the lock checks that the path still names the file it locked (a run
that finished may have removed it in between; it then starts over) and writes
its own pid, host and start time into it. When it is done it removes the file,
then unlocks. A file left behind therefore means a run that did not finish.

What a second run does
----------------------
- The lock is held (``flock`` refuses): another run is writing. The second run
  tries again every :data:`POLL_SECONDS` for up to ``wait`` seconds, then raises
  :class:`OutDirLocked`: ``DIR is being written by another quatanim run (pid N on
  HOST since T); wait for it or use another --out-dir``. It has written nothing.
- The lock is free but the file names a run of *this* host whose process is gone
  (a killed run): the lock is taken over with a :class:`LockWarning`.
- The lock is free but the file names a process of this host that is alive
  (its pid was reused, or the file system does not lock): refused as above.
- The file names *another* host: refused as above, with a hint at
  ``--force-unlock``. This host cannot tell whether that run is alive (a mount
  without working locks shows a free lock either way), so it never breaks such a
  lock on its own. ``force_unlock=True`` takes over any lock whose ``flock`` is
  free, with a :class:`LockWarning`; a lock whose ``flock`` is held belongs to a
  run that is writing and is never broken.
- A file system without ``flock`` (``ENOLCK``, ``EOPNOTSUPP``): the file's pid
  and host decide alone, as above.

Dask runs: the client (the process calling :func:`quatanim.batch.run`) holds the
lock; workers never open it. ``check`` and ``inspect`` write nothing and take no
lock.
"""

from __future__ import annotations

import errno
import json
import os
import socket
import time
import warnings

from .._log import get_logger
from ..errors import QuatanimError, QuatanimWarning

#: The lock file, beside the manifest (:data:`quatanim.batch.manifest.MANIFEST_NAME`).
LOCK_NAME = ".quatanim-lock"
#: Seconds between two attempts while waiting for a lock held by another run.
POLL_SECONDS = 0.1
#: A held lock whose file is still empty (its holder is between creating and writing it) is read
#: again for up to this long before the message says "an unknown process".
EMPTY_SECONDS = 1.0
#: errno values of a file system that has no ``flock``: the file's contents decide alone.
NO_FLOCK = {errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL}

logger = get_logger(__name__)


class OutDirLocked(QuatanimError):
    """Another quatanim run is writing the output folder; nothing was written.

    Attributes
    ----------
    directory : str
        The ``--out-dir``.
    holder : dict
        The lock file's contents: ``pid``, ``host``, ``started`` (what is known of them).

    Parameters
    ----------
    directory : str
        The output folder.
    holder : dict
        Who holds its lock.
    hint : str
        Appended to the message (what else the user can do).

    Examples
    --------
    >>> import tempfile
    >>> from quatanim import batch
    >>> folder = tempfile.mkdtemp()
    >>> with Lock(folder, "resample"):       # as another run would hold it
    ...     batch.run(["samples/walk.bvh"], "resample", {"fps": 30}, out_dir=folder)
    Traceback (most recent call last):
    ...
    quatanim.batch.lock.OutDirLocked: ... is being written by another quatanim run (pid ... on ... since ...); wait for it or use another --out-dir
    """

    def __init__(self, directory: str, holder: dict, hint: str = ""):
        self.directory = directory
        self.holder = holder
        super().__init__(f"{directory} is being written by another quatanim run ({describe(holder)}); wait for it "
                         f"or use another --out-dir{hint}")


class LockWarning(QuatanimWarning):
    """A lock left by a run that did not finish was taken over (its process is gone, or ``--force-unlock``)."""


def describe(holder: dict) -> str:
    """``pid N on HOST since T`` (question marks for what the file does not say)."""
    return f"pid {holder.get('pid', '?')} on {holder.get('host', '?')} since {holder.get('started', '?')}"


def _host() -> str:
    return socket.gethostname()


def _alive(pid) -> bool:
    """True unless ``pid`` is certainly not a running process of this host."""
    if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 0:
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # someone else's process: alive
    return True


def _read(fd: int) -> dict | None:
    """The holder written in the open lock file; None when the file is empty; ``{}`` when unreadable."""
    try:
        size = os.fstat(fd).st_size
        data = os.pread(fd, max(size, 1), 0)
    except OSError:
        return {}
    if not data.strip():
        return None
    try:
        holder = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        return {}
    return holder if isinstance(holder, dict) else {}


def _now() -> str:
    """The local time as ISO 8601 with its UTC offset: ``2026-12-21T10:04:05+01:00``."""
    text = time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime())
    return text[:-2] + ":" + text[-2:] if text[-5:-4] in "+-" else text


class Lock:
    """The lock of one output folder, held from :meth:`acquire` to :meth:`release` (or as a ``with`` block).

    Parameters
    ----------
    directory : str
        The output folder (it must exist).
    command : str, optional
        Written into the lock file, for whoever finds it.

    Examples
    --------
    >>> import tempfile
    >>> from quatanim.batch.lock import Lock, LOCK_NAME
    >>> folder = tempfile.mkdtemp()
    >>> with Lock(folder, "resample"):
    ...     os.path.exists(os.path.join(folder, LOCK_NAME))
    True
    >>> os.path.exists(os.path.join(folder, LOCK_NAME))
    False
    """

    def __init__(self, directory: str, command: str | None = None):
        self.directory = os.fspath(directory)
        self.path = os.path.join(self.directory, LOCK_NAME)
        self.command = command
        self._fd: int | None = None

    def __enter__(self) -> "Lock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()

    def acquire(self, wait: float = 0.0, force_unlock: bool = False) -> "Lock":
        """Take the lock, waiting up to ``wait`` seconds for a run that holds it.

        Raises
        ------
        OutDirLocked
            Another run holds the lock (still after ``wait``), or a lock of another host (or of a live
            process of this host) is in the way and ``force_unlock`` is not given.
        OSError
            The lock file cannot be created or written.
        """
        deadline = time.monotonic() + max(0.0, float(wait))
        empty_since = None
        told = False
        while True:
            holder, hint = self._try(force_unlock)
            if holder is None:
                return self
            if holder == {} and not hint:  # held, but its holder has not written the file yet
                empty_since = empty_since if empty_since is not None else time.monotonic()
                if time.monotonic() - empty_since < EMPTY_SECONDS:
                    time.sleep(POLL_SECONDS / 4)
                    continue
            if time.monotonic() >= deadline:
                raise OutDirLocked(self.directory, holder, hint)
            if not told:
                logger.info("%s is being written by another quatanim run (%s); waiting up to %g s", self.directory,
                            describe(holder), wait)
                told = True
            time.sleep(min(POLL_SECONDS, max(0.0, deadline - time.monotonic())))

    def _try(self, force_unlock: bool) -> tuple[dict | None, str]:
        """One attempt: ``(None, "")`` when taken, else ``(holder, hint)`` of the run in the way."""
        import fcntl

        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                locking = True
            except BlockingIOError:
                return _read(fd) or {}, ""
            except OSError as error:
                if error.errno not in NO_FLOCK:
                    raise
                locking = False  # no flock here: the file alone decides
            try:
                if os.fstat(fd).st_ino != os.stat(self.path).st_ino:
                    return self._try(force_unlock)  # a finished run removed the file we opened: start over
            except FileNotFoundError:
                return self._try(force_unlock)
            previous = _read(fd)
            if previous is not None:
                hint = self._refusal(previous, locking, force_unlock)
                if hint is not None:
                    return previous, hint
                if previous:
                    why = "--force-unlock" if force_unlock and not self._stale(previous) else "its process is gone"
                    warnings.warn(f"{self.directory}: taking over the lock of a quatanim run that did not finish "
                                  f"({describe(previous)}; {why})", LockWarning, stacklevel=4)
            me = {"pid": os.getpid(), "host": _host(), "started": _now()}
            if self.command:
                me["command"] = self.command
            data = (json.dumps(me) + "\n").encode("utf-8")
            os.ftruncate(fd, 0)
            os.pwrite(fd, data, 0)
            self._fd, fd = fd, None
            return None, ""
        finally:
            if fd is not None:
                os.close(fd)

    @staticmethod
    def _stale(holder: dict) -> bool:
        """The file names a process of this host that is gone."""
        return holder.get("host") == _host() and not _alive(holder.get("pid"))

    def _refusal(self, previous: dict, locking: bool, force_unlock: bool) -> str | None:
        """None when a free lock whose file names ``previous`` may be taken, else the hint of the refusal."""
        if not previous or self._stale(previous):
            return None  # unreadable (no one to ask), or a killed run of this host
        if previous.get("host") != _host():
            if force_unlock:
                return None
            return (f"; if no quatanim run on {previous.get('host', '?')} is writing it any more, --force-unlock "
                    "takes the lock over")
        # A live process of this host, yet the lock is free: a reused pid, or no flock on this file system.
        return None if force_unlock and locking else ""

    def release(self) -> None:
        """Remove the lock file (when it is still ours) and unlock; nothing when not held."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            try:
                if os.stat(self.path).st_ino == os.fstat(fd).st_ino:
                    os.unlink(self.path)
            except OSError:
                pass
        finally:
            try:  # explicitly: worker processes forked while it was held share the open file
                import fcntl

                fcntl.flock(fd, fcntl.LOCK_UN)
            except OSError:
                pass
            os.close(fd)

    @property
    def held(self) -> bool:
        return self._fd is not None
