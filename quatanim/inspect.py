"""Key statistics of an asset's animations: what ``quatanim inspect`` prints.

:func:`summarize` takes any :class:`~quatanim.track.Asset` (CSV, glTF, BVH) and
returns a JSON-ready dictionary: per animation its channels (node, path,
interpolation, key count, time range) and, for rotation channels, the numbers
that reveal trouble before it shows on screen:

``max_step_deg``
    The largest rotation between consecutive keys,
    ``2 atan2(|vec(q_k* q_{k+1})|, |w(q_k* q_{k+1})|)`` in degrees (``q`` and
    ``-q`` count as the same rotation). Steps near 180° have no well-defined
    direction of travel.
``max_speed_deg_per_s``
    The largest of ``step_k / (t_{k+1} - t_k)``: the mean angular speed over
    the fastest key interval.
``hemisphere_flips``
    Consecutive keys with a negative dot product. Harmless for glTF's slerp,
    which takes the short way, but a sign of data that was not made
    hemisphere-consistent (naive lerp or squad on it goes the long way round).
``non_unit_keys``
    Keys whose length is off 1 by more than ``unit_tolerance``
    (:data:`UNIT_TOLERANCE`), with ``max_norm_error`` the worst ``| |q| - 1 |``.

:func:`format_table` renders the summary as a compact table for people;
``json.dumps(summary)`` is the form for scripts.

Example
-------
>>> import numpy as np
>>> from quatanim.track import Asset, Clip, Track
>>> keys = np.array([[1, 0, 0, 0], [np.cos(0.5), np.sin(0.5), 0, 0]])
>>> asset = Asset([Clip("spin", [Track("top", "rotation", [0.0, 0.5], keys)])], "top.csv", "csv")
>>> round(summarize(asset)["animations"][0]["channels"][0]["max_step_deg"], 3)
57.296
"""

from __future__ import annotations

import numpy as np

from .choices import COMMAND_DEFAULTS
from .quat import ZERO_NORM, angle
from .track import Asset, Track

#: Keys whose length differs from 1 by more than this are counted as not unit length
#: (:data:`quatanim.choices.COMMAND_DEFAULTS`, shared with ``quatanim inspect --unit-tolerance``).
UNIT_TOLERANCE = COMMAND_DEFAULTS["inspect"]["unit_tolerance"]

#: Defaults of :func:`summarize`, shown by the CLI.
DEFAULTS = {"unit_tolerance": UNIT_TOLERANCE}


def rotation_statistics(times, quats, unit_tolerance: float = UNIT_TOLERANCE) -> dict:
    """Step, speed, flip and unit-length statistics of one rotation track.

    Parameters
    ----------
    times : array_like, shape (n,)
        Strictly increasing key times.
    quats : array_like, shape (n, 4)
        Keys ``(w, x, y, z)``, not necessarily unit length.
    unit_tolerance : float
        Allowed ``| |q| - 1 |``.

    Returns
    -------
    dict
        ``max_step_deg``, ``max_step_key`` (index of the later key of the
        largest step), ``max_speed_deg_per_s``, ``hemisphere_flips``,
        ``non_unit_keys``, ``zero_keys`` and ``max_norm_error``. Step and speed
        are ``None`` with fewer than two usable keys.
    """
    times = np.asarray(times, dtype=np.float64)
    quats = np.asarray(quats, dtype=np.float64)
    norms = np.sqrt(np.einsum("...i,...i->...", quats, quats))
    zero = norms < ZERO_NORM
    norm_error = np.abs(norms - 1.0)
    result = {
        "max_step_deg": None,
        "max_step_key": None,
        "max_speed_deg_per_s": None,
        "hemisphere_flips": int(np.sum(np.einsum("...i,...i->...", quats[:-1], quats[1:]) < 0)),
        "non_unit_keys": int(np.sum(norm_error > unit_tolerance)),
        "zero_keys": int(np.sum(zero)),
        "max_norm_error": float(norm_error.max()) if norm_error.size else 0.0,
    }
    usable = ~(zero[:-1] | zero[1:])
    if quats.shape[0] < 2 or not np.any(usable):
        return result
    safe = np.where(zero[:, None], [1.0, 0.0, 0.0, 0.0], quats)
    steps = np.where(usable, angle(safe[:-1], safe[1:]), -np.inf)
    k = int(np.argmax(steps))
    speeds = np.where(usable, steps / np.diff(times), -np.inf)
    result["max_step_deg"] = float(np.degrees(steps[k]))
    result["max_step_key"] = k + 1
    result["max_speed_deg_per_s"] = float(np.degrees(np.max(speeds)))
    return result


def channel_summary(track: Track, unit_tolerance: float = UNIT_TOLERANCE) -> dict:
    """One channel's row: node, path, interpolation, keys, time range (and rotation statistics)."""
    start, end = track.duration
    row = {
        "node": track.target,
        "path": track.path,
        "interpolation": track.interpolation,
        "keys": int(track.times.size),
        "start": start,
        "end": end,
    }
    if track.where:
        row["where"] = track.where
    if track.path == "rotation":
        row.update(rotation_statistics(track.times, track.values, unit_tolerance))
    return row


def summarize(asset: Asset, unit_tolerance: float = UNIT_TOLERANCE) -> dict:
    """Summarise every animation and channel of ``asset``.

    Parameters
    ----------
    asset : Asset
        From any reader.
    unit_tolerance : float
        Keys with ``| |q| - 1 |`` above this count as not unit length.

    Returns
    -------
    dict
        ``{"file", "format", "animations": [{"index", "name", "start", "end",
        "channels": [...], "info"?, "untouched_channels"?}], "document"?}``; glTF input
        adds ``document`` (counts of nodes, meshes, scenes, ...). ``info`` is what the
        reader says about the clip (``clip.meta["info"]``): for BVH the frame time
        as written, the frame rate used and where frame ``i`` is (``i/30``); for an
        OptiTrack Motive export its length units, rotation type, frame rates and
        take. Only JSON types, no NaN.
    """
    if not np.isfinite(unit_tolerance) or unit_tolerance < 0:
        from .errors import InputError

        raise InputError(f"expected `unit_tolerance` to be a finite number >= 0, got {unit_tolerance}")
    animations = []
    for index, clip in enumerate(asset.clips):
        start, end = clip.time_range
        entry = {
            "index": clip.meta.get("index", index),
            "name": clip.name,
            "start": float(start),
            "end": float(end),
            "channels": [channel_summary(track, unit_tolerance) for track in clip.tracks],
        }
        info = clip.meta.get("info")
        if isinstance(info, dict) and info:
            entry["info"] = {str(key): value for key, value in info.items()
                             if isinstance(value, (str, int, float)) and not isinstance(value, bool)}
        if clip.meta.get("untouched"):
            entry["untouched_channels"] = [f"animations[{entry['index']}].channels[{c}]" for c in clip.meta["untouched"]]
        animations.append(entry)
    summary = {"file": asset.path, "format": asset.format, "unit_tolerance": unit_tolerance, "animations": animations}
    document = getattr(asset.source, "json", None)
    if isinstance(document, dict):
        summary["document"] = {
            key: len(document[key]) for key in ("scenes", "nodes", "meshes", "skins", "materials", "cameras",
                                                "accessors", "bufferViews", "buffers")
            if isinstance(document.get(key), list)
        }
        used = document.get("extensionsUsed")
        if isinstance(used, list) and used:
            summary["document"]["extensionsUsed"] = [str(name) for name in used]
    return summary


def _number(value, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def format_table(summary: dict) -> str:
    """The summary as a compact human-readable table (one block per animation)."""
    animations = summary["animations"]
    plural = "s" if len(animations) != 1 else ""
    lines = [f"{summary['file']} ({summary['format']}): {len(animations)} animation{plural}"]
    document = summary.get("document")
    if document:
        lines.append("  " + ", ".join(f"{key}: {value if not isinstance(value, list) else ' '.join(value)}"
                                      for key, value in document.items()))
    headers = ("node", "path", "interp", "keys", "start", "end", "max step°", "max °/s", "flips", "non-unit")
    for animation in animations:
        channels = animation["channels"]
        lines.append("")
        lines.append(f"animation {animation['index']} {animation['name']!r}: {animation['start']:.3f}-"
                     f"{animation['end']:.3f} s, {len(channels)} channel{'s' if len(channels) != 1 else ''}")
        if animation.get("info"):
            lines.append("  " + ", ".join(f"{key.replace('_', ' ')}: {value:g}" if isinstance(value, float)
                                          else f"{key.replace('_', ' ')}: {value}"
                                          for key, value in animation["info"].items()))
        rows = []
        for c in channels:
            rotation = c["path"] == "rotation"
            rows.append((
                c["node"], c["path"], c["interpolation"], str(c["keys"]), f"{c['start']:.3f}", f"{c['end']:.3f}",
                _number(c.get("max_step_deg"), 2) if rotation else "",
                _number(c.get("max_speed_deg_per_s"), 1) if rotation else "",
                str(c["hemisphere_flips"]) if rotation else "",
                str(c["non_unit_keys"]) if rotation else "",
            ))
        if rows:
            widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
            right = {3, 4, 5, 6, 7, 8, 9}

            def line(cells):
                return "  " + "  ".join(cell.rjust(w) if i in right else cell.ljust(w)
                                        for i, (cell, w) in enumerate(zip(cells, widths))).rstrip()

            lines.append(line(headers))
            lines.extend(line(row) for row in rows)
        for where in animation.get("untouched_channels", []):
            lines.append(f"  {where}: kept as is (no target node or an extension-defined path)")
    lines.append("")
    lines.append(f"max step: largest rotation between consecutive keys; flips: consecutive keys with a negative "
                 f"dot product; non-unit: | |q| - 1 | > {summary['unit_tolerance']:g}")
    return "\n".join(lines)
