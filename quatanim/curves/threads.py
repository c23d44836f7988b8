"""Threads and per-thread work buffers of the batched curves (see :mod:`quatanim.curves`)."""

from __future__ import annotations

import itertools
import os
import threading

import numpy as np

#: Work (samples, or keys of a table build) below which a batch stays in the
#: calling thread: two threads pay off only once a chunk takes well over the
#: ~50 µs it costs to hand it to the pool.
THREAD_MIN_WORK = 100_000


# ---------------------------------------------------------------------------
# Threads
#
# NumPy's ufuncs and ``np.take`` release the GIL (``np.repeat`` does not), so independent
# gathered tiles and table groups of a batch (which write disjoint slices of a preallocated output) run
# in parallel threads. Every tile is computed exactly as in one thread, so the
# results are bit-identical. ``QUATANIM_THREADS`` (read at each call) sets the
# number of threads; the default is ``min(2, os.cpu_count())``;
# ``QUATANIM_THREADS=1`` keeps everything in the calling thread.

_pool = None
_pool_size = 0
_pool_pid = None
_pool_lock = threading.Lock()


def thread_count() -> int:
    """Threads the batched curves use: ``QUATANIM_THREADS`` if set (at least 1; a value that is
    not an integer means 1), else ``min(2, os.cpu_count())``."""
    value = os.environ.get("QUATANIM_THREADS", "").strip()
    if value:
        try:
            return max(1, int(value))
        except ValueError:
            return 1
    return max(1, min(2, os.cpu_count() or 1))


def _run_chunks(tasks: list, work: int) -> list:
    """Call every ``task()`` and return their results, in the order of the list.

    With more than one thread and ``work >= THREAD_MIN_WORK`` the calling
    thread and the helpers of a lazily created, reused pool take tasks from
    one shared counter until none are left (so a helper that gets no CPU time
    costs nothing: the calling thread simply runs more tasks).
    """
    threads = min(thread_count(), len(tasks))
    if threads <= 1 or work < THREAD_MIN_WORK:
        return [task() for task in tasks]
    from concurrent.futures import ThreadPoolExecutor, wait      # here: keeps `import quatanim` light

    global _pool, _pool_size, _pool_pid
    with _pool_lock:
        # a forked child inherits the pool object but not its threads: it makes its own
        if _pool is None or _pool_size < threads - 1 or _pool_pid != os.getpid():
            _pool = ThreadPoolExecutor(max_workers=threads - 1, thread_name_prefix="quatanim")
            _pool_size, _pool_pid = threads - 1, os.getpid()
        pool = _pool
    results = [None] * len(tasks)
    counter = itertools.count()             # next() on it is atomic under the GIL
    failed = []

    def run():
        for index in counter:
            if index >= len(tasks) or failed:
                return
            try:
                results[index] = tasks[index]()
            except BaseException:
                failed.append(True)
                raise

    errors = np.geterr()                    # the caller's floating-point error handling, for the helpers

    def helper():
        with np.errstate(**errors):
            run()

    futures = [pool.submit(helper) for _ in range(threads - 1)]
    try:
        run()
    finally:
        for future in futures:
            future.cancel()                 # a helper that has not started yet is not waited for
        wait(futures)                       # no task outlives the call, even when one failed
    for future in futures:
        if not future.cancelled():
            future.result()                 # a helper's exception
    return results


#: Largest buffer (float64 entries) :func:`_scratch` keeps per thread and name (8 MB).
SCRATCH_KEEP = 1 << 20

_scratch_buffers = threading.local()


def _scratch(name: str, size: int) -> np.ndarray:
    """A float64 work buffer of ``size`` entries, private to the calling thread and reused by later
    calls with the same ``name`` (up to :data:`SCRATCH_KEEP` entries; larger ones are fresh).

    Touching freshly allocated memory costs a page fault per 4 KB page (about 1 µs each on a
    VM, more than the arithmetic on it), so the per-group tables and gather buffers of the
    batched passes are reused. The contents are arbitrary: callers overwrite them.
    """
    if size > SCRATCH_KEEP:
        return np.empty(size)
    buffer = getattr(_scratch_buffers, name, None)
    if buffer is None or buffer.size < size:
        buffer = np.empty(max(size, min(1 << 15, SCRATCH_KEEP)))
        setattr(_scratch_buffers, name, buffer)
    return buffer[:size]

