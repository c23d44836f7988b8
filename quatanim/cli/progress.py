"""A progress bar on stderr for long work, and nothing otherwise.

:class:`progress` wraps :func:`click.progressbar`. The bar is drawn only when
all of these hold:

- standard error is a terminal (never into a pipe, a file or a CI log),
- ``-q`` was not given (:data:`quatanim.cli.options.state`.quiet),
- the work has been running for :data:`PROGRESS_DELAY` seconds and is not done:
  short runs never show a bar, so there is no guessing in advance which
  inputs are "large".

It never writes to standard output, which may be carrying data (``-o -``).
Otherwise it is a plain pass-through, cheap enough for loops over channels::

    for track in progress(tracks, "Checking"):
        ...

    with progress(total_keys, "Reducing") as bar:
        ...
        bar.update(len(keys))
"""

from __future__ import annotations

import sys
import time
from typing import Iterable, Iterator

import click

from .options import state

#: Seconds of work before the bar appears (work finishing sooner shows none).
PROGRESS_DELAY = 1.0


def enabled() -> bool:
    """True when a bar may be drawn: stderr is a terminal and ``-q`` was not given."""
    if state.quiet:
        return False
    stream = sys.stderr
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError):  # closed or replaced by something without isatty
        return False


class progress:
    """Iterate ``items`` (or count to ``length``) with a delayed progress bar on stderr.

    Parameters
    ----------
    items : iterable or int
        What to iterate, or the total number of steps for manual :meth:`update`.
        A bar needs to know the total: an iterable without ``len`` never shows one.
    label : str
        Shown left of the bar.
    delay : float
        Seconds before the bar may appear (:data:`PROGRESS_DELAY`).

    Iterating advances the bar by one step per item, after the loop body for
    that item has run, and closes it at the end. As a context manager it
    yields itself; call :meth:`update` with the steps done.
    """

    def __init__(self, items: Iterable | int, label: str, *, delay: float = PROGRESS_DELAY):
        if isinstance(items, int):
            self._items: Iterable = range(items)
            self.length: int | None = items
        else:
            self._items = items
            self.length = len(items) if hasattr(items, "__len__") else None
        self.label = label
        self.delay = delay
        self._show = enabled() and bool(self.length)
        self._start = time.monotonic()
        self._done = 0
        self._bar = None

    def __iter__(self) -> Iterator:
        try:
            for item in self._items:
                yield item
                self.update(1)
        finally:
            self.close()

    def __enter__(self) -> "progress":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def update(self, steps: int = 1) -> None:
        """Record ``steps`` more steps done; draws the bar once the delay has passed."""
        self._done += steps
        if not self._show:
            return
        if self._bar is None:
            if time.monotonic() - self._start < self.delay or self._done >= self.length:
                return
            self._bar = click.progressbar(length=self.length, label=self.label, file=sys.stderr)
            self._bar.__enter__()
            self._bar.update(self._done)
        else:
            self._bar.update(steps)

    def close(self) -> None:
        """Finish the bar (if one is shown) and end its line."""
        if self._bar is not None:
            bar, self._bar = self._bar, None
            bar.__exit__(None, None, None)
