"""Where the per-file tasks run: this process, local worker processes, or a Dask cluster.

Each executor takes chunks of ``(index, input, output)`` and yields, as chunks
finish (in any order), lists of ``(index, record)`` from
:func:`quatanim.batch.tasks.run_chunk`. :meth:`submit` is called again after
each finished chunk, so at most :attr:`slots` chunks are queued or running
and a ``--fail-fast`` stop starts nothing new.
"""

from __future__ import annotations

import gc
import os
import time

from ..errors import QuatanimError
from . import tasks

#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 5.0
#: How many times Dask may lose a worker running a chunk before the chunk's files fail.
ALLOWED_FAILURES = 3
DASK_INSTALL = "pip install 'quatanim[dask]'"
#: Seconds an interrupted run gives its worker processes to remove their unfinished outputs.
STOP_SECONDS = 2.0


class SchedulerError(QuatanimError):
    """The Dask scheduler cannot be used (dask missing, not answering, no workers).

    Raised before anything is written; the message says what to install or start.

    Examples
    --------
    >>> from quatanim import batch
    >>> batch.run(["samples/walk.bvh"], "inspect", {"unit_tolerance": 1e-3}, scheduler="not an address")
    Traceback (most recent call last):
    ...
    quatanim.batch.executors.SchedulerError: ...
    """


def available_cpus() -> int:
    """The CPUs this process may run on (``os.sched_getaffinity``; ``os.cpu_count`` elsewhere).

    Returns
    -------
    int
        At least 1; the default of ``jobs`` (``--jobs``).

    Raises
    ------
    Nothing
        Where neither is known, 1.

    Examples
    --------
    >>> available_cpus() >= 1
    True
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


class Inline:
    """Run every chunk in this process, one after the other."""

    slots = 1
    workers = 1

    def __init__(self, command: str, options: dict, strict: bool):
        self.command, self.options, self.strict = command, options, strict
        self._queue: list = []

    def submit(self, chunk) -> None:
        self._queue.append(chunk)

    def pending(self) -> int:
        return len(self._queue)

    def next_done(self) -> list:
        chunk = self._queue.pop(0)
        return tasks.run_chunk(self.command, chunk, self.options, self.strict)

    def close(self, cancel: bool = False) -> None:
        self._queue.clear()


class _Stop(SystemExit):
    """Raised in a worker process by SIGINT/SIGTERM: unwinds the file being written (its temporary file
    is removed on the way out); a second signal then ends the process. A ``SystemExit``, so that an
    idle worker ends quietly (no traceback from multiprocessing)."""


def _stop(signum, frame):
    import signal

    for other in (signal.SIGINT, signal.SIGTERM):
        signal.signal(other, signal.SIG_DFL)
    tasks.STOPPING = True  # no further file starts in this process
    raise _Stop(signum)


def _init_worker() -> None:
    import signal

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _stop)


class Processes:
    """Run chunks in ``jobs`` local worker processes (forked where the platform allows: cheap to start)."""

    def __init__(self, command: str, options: dict, strict: bool, jobs: int, preload=((), ())):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else None
        context = multiprocessing.get_context(method)
        tasks.preload(command, *preload)
        # Forked workers share this process's memory copy-on-write; their garbage collections
        # would write to (and so copy) every page of objects made here (the modules just
        # imported) unless those are frozen first, as the gc module's documentation advises.
        # Undone in close() unless something else had frozen objects already.
        self._froze = method == "fork" and gc.get_freeze_count() == 0
        if self._froze:
            gc.freeze()
        self.command, self.options, self.strict = command, options, strict
        self.workers = jobs
        self.slots = 2 * jobs
        self._pool = ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=_init_worker)
        self._futures: set = set()
        self._done: list = []

    def submit(self, chunk) -> None:
        self._futures.add(self._pool.submit(tasks.run_chunk, self.command, chunk, self.options, self.strict, True))

    def pending(self) -> int:
        return len(self._futures) + len(self._done)

    def next_done(self) -> list:
        from concurrent.futures import FIRST_COMPLETED, wait

        if not self._done:
            done, _ = wait(self._futures, return_when=FIRST_COMPLETED)
            self._futures -= done
            self._done.extend(done)
        return self._done.pop().result()

    def close(self, cancel: bool = False) -> None:
        if cancel:
            for future in self._futures:
                future.cancel()
            processes = list(getattr(self._pool, "_processes", {}).values())
            self._pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:  # a run being interrupted: stop the files being written
                if process.is_alive():
                    process.terminate()
            deadline = time.monotonic() + STOP_SECONDS
            for process in processes:
                process.join(timeout=max(0.0, deadline - time.monotonic()))
                if process.is_alive():  # unwound its file (first signal) but still waiting for work
                    process.kill()
                    process.join(timeout=STOP_SECONDS)
        else:
            self._pool.shutdown(wait=True)
        if self._froze:
            gc.unfreeze()
            self._froze = False


def connect(scheduler):
    """A ``distributed.Client`` for ``scheduler`` (an address, or a client, returned as is).

    Raises
    ------
    SchedulerError
        dask is not installed (the message names the install command), or the scheduler does
        not answer within :data:`CONNECT_TIMEOUT` seconds.
    """
    if not isinstance(scheduler, str):
        return scheduler
    try:
        import distributed
    except ImportError:
        raise SchedulerError(f"--scheduler needs Dask's distributed scheduler, which is not installed; "
                             f"install it with: {DASK_INSTALL}") from None
    try:
        return distributed.Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError) as error:
        raise SchedulerError(f"{scheduler}: the Dask scheduler did not answer within {CONNECT_TIMEOUT:g} s; "
                             "expected a running 'dask scheduler' at that address (README: 'On a Dask "
                             "cluster')") from None
    except (ValueError, TypeError) as error:
        reason = " ".join(str(error).split()) or type(error).__name__
        raise SchedulerError(f"{scheduler}: not a Dask scheduler address ({reason}); expected e.g. "
                             "tcp://10.0.0.5:8786") from None


class Dask:
    """Run chunks as tasks on a Dask distributed cluster (workers must see the same paths).

    A chunk lost with its worker is rerun elsewhere by the scheduler (up to
    :data:`ALLOWED_FAILURES` times); outputs are renamed into place only when
    complete, so a rerun finds no half-written file.
    """

    def __init__(self, command: str, options: dict, strict: bool, client, own_client: bool = False):
        from distributed import as_completed

        self.client = client
        self._own_client = own_client
        try:
            client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as error:
            address = getattr(client.scheduler, "address", "the scheduler")
            self.close()
            raise SchedulerError(f"{address}: the Dask scheduler has no workers (none joined within "
                                 f"{CONNECT_TIMEOUT:g} s); expected 'dask worker {address}' processes") from error
        self.command, self.options, self.strict = command, options, strict
        try:
            workers = self.client.scheduler_info().get("workers", {})
        except Exception:  # noqa: BLE001 - an old or busy scheduler: assume one slot per worker
            workers = {}
        threads = sum(int(info.get("nthreads", 1)) for info in workers.values())
        self.workers = max(1, threads)
        self.slots = 2 * self.workers
        self._completed = as_completed([], loop=self.client.loop, with_results=False)
        self._count = 0
        self._chunks: dict = {}

    def submit(self, chunk) -> None:
        future = self.client.submit(tasks.run_chunk, self.command, chunk, self.options, self.strict, True,
                                    pure=False)
        self._chunks[future.key] = chunk
        self._completed.add(future)
        self._count += 1

    def pending(self) -> int:
        return self._count

    def next_done(self) -> list:
        future = next(self._completed)
        self._count -= 1
        chunk = self._chunks.pop(future.key)
        try:
            return future.result()
        except Exception as error:  # noqa: BLE001 - KilledWorker, a worker that cannot import quatanim...
            message = " ".join(str(error).split())
            reason = (f"its Dask worker died {ALLOWED_FAILURES} or more times while running it"
                      if type(error).__name__ == "KilledWorker" else f"{type(error).__name__}: {message}")
            return [(index, {"ok": False, "error": f"{input}: not processed: {reason}; expected a worker that "
                                                    "stays up and sees the same files", "warnings": [],
                             "seconds": 0.0}) for index, input, _ in chunk]

    def close(self, cancel: bool = False) -> None:
        if cancel:
            futures = list(self._completed.futures) if hasattr(self._completed, "futures") else []
            if futures:
                try:
                    self.client.cancel(futures)
                except Exception:  # noqa: BLE001 - closing anyway
                    pass
        if self._own_client:
            try:
                self.client.close(timeout=CONNECT_TIMEOUT)
            except Exception:  # noqa: BLE001 - nothing more to do with a scheduler that went away
                pass
