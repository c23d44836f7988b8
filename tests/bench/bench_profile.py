"""Line timings of quatanim's own code, for ``bench.py --profile``.

cProfile cannot see NumPy's ufuncs (``np.tan``, ``np.multiply``, …): their time
lands in the calling Python function. This tracer times every line executed in
files under ``quatanim/`` (exclusive of time in other traced quatanim lines, but
inclusive of the NumPy calls made on that line), so the top lines name the
NumPy kernel that dominates. Tracing adds about a microsecond per line event;
the hot paths are vectorised, so their lines are few and the shares hold.
"""

from __future__ import annotations

import linecache
import sys
import time
from pathlib import Path


def line_times(function, root: Path, top: int = 12) -> dict:
    """Run ``function()`` under the line tracer.

    Returns ``dict(total=seconds, lines=[...], functions=[...])``: the ``top`` lines and the
    ``top`` functions of quatanim's code by exclusive time (NumPy calls included).
    """
    root = str(root.resolve())
    totals: dict = {}
    hits: dict = {}
    stack: list = []          # [code, current line, time the line started]

    by_function: dict = {}

    def flush(entry, now):
        key = (entry[0].co_filename, entry[1])
        totals[key] = totals.get(key, 0.0) + now - entry[2]
        name = (entry[0].co_filename, entry[0].co_name)
        by_function[name] = by_function.get(name, 0.0) + now - entry[2]

    def local(frame, event, arg):
        now = time.perf_counter()
        entry = stack[-1]
        if event == "line":
            flush(entry, now)
            entry[1] = frame.f_lineno
            hits[(entry[0].co_filename, entry[1])] = hits.get((entry[0].co_filename, entry[1]), 0) + 1
            entry[2] = time.perf_counter()
        elif event == "return":
            flush(entry, now)
            stack.pop()
            if stack:
                stack[-1][2] = time.perf_counter()
        return local

    def tracer(frame, event, arg):
        if event != "call" or not frame.f_code.co_filename.startswith(root):
            return None
        now = time.perf_counter()
        if stack:
            flush(stack[-1], now)
        stack.append([frame.f_code, frame.f_lineno, time.perf_counter()])
        return local

    sys.settrace(tracer)
    try:
        start = time.perf_counter()
        result = function()
        total = time.perf_counter() - start
    finally:
        sys.settrace(None)
    del result
    rows = []
    for (filename, line), seconds in totals.items():
        source = linecache.getline(filename, line).strip()
        rows.append(dict(where=f"{Path(filename).relative_to(Path(root).parent)}:{line}", source=source[:90],
                         seconds=seconds, hits=hits.get((filename, line), 0), share=seconds / total))
    rows.sort(key=lambda row: row["seconds"], reverse=True)
    functions = [dict(where=f"{Path(filename).name}:{name}", seconds=seconds, share=seconds / total)
                 for (filename, name), seconds in by_function.items()]
    functions.sort(key=lambda row: row["seconds"], reverse=True)
    return dict(total=total, lines=rows[:top], functions=functions[:top])
