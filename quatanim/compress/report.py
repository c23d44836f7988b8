"""What ``quatanim compress`` reports: the file as written, decoded and played again by every player."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np


@dataclass
class CompressReport:
    """The record ``quatanim compress`` prints and writes (``--report``) for one file.

    ``max_error``, ``p99_error`` and every node's ``max_error`` are the max over ``players``; each node's
    entry also carries its ``bound`` and ``shell`` (per-node bounds), and the player that gave its max.
    """

    bytes_in: int
    bytes_out: int
    raw_bytes: int
    error_bound: float
    shell: float
    max_error: float
    p99_error: float
    nodes: list[dict]
    file_bytes: int = 0
    seconds: float = 0.0
    players: list = field(default_factory=lambda: ["normalised"])

    @property
    def ratio_raw(self) -> float:
        return self.raw_bytes / self.bytes_out if self.bytes_out else math.inf

    def to_dict(self) -> dict:
        return {"bytes_in": self.bytes_in, "bytes_out": self.bytes_out, "raw_bytes": self.raw_bytes,
                "ratio_raw": (round(self.ratio_raw, 4) if math.isfinite(self.ratio_raw) else None),
                "error_bound": self.error_bound, "shell": self.shell, "max_error": self.max_error,
                "p99_error": self.p99_error, "file_bytes": self.file_bytes, "players": list(self.players),
                "nodes": self.nodes}

    @classmethod
    def from_dict(cls, record: dict) -> "CompressReport":
        """The report of :meth:`to_dict`'s fields (a batch record carries them)."""
        names = ("bytes_in", "bytes_out", "raw_bytes", "error_bound", "shell", "max_error", "p99_error", "nodes",
                 "file_bytes", "players")
        return cls(**{name: record[name] for name in names if name in record})

    def summary(self) -> str:
        ratio = f"{self.ratio_raw:.1f}x" if math.isfinite(self.ratio_raw) else "all"
        return (f"animation {self.bytes_in:,} -> {self.bytes_out:,} bytes ({ratio} of raw); world error max "
                f"{self.max_error:.4g}, p99 {self.p99_error:.4g} (bound {self.error_bound:g} at shell {self.shell:g})")


def measure_written(data: bytes, path: str, skeleton, results, bounds, players) -> tuple[np.ndarray, dict]:
    """Every (time, point) error of the written file (max over ``players``, file units), and per node its
    entry: max error, the player of that max, bound and shell. ``results`` are ``(reference, ClipResult)``."""
    from ..errors import RenormalizedWarning
    from ..io.gltf import parse
    from ..skeleton import skeleton_of, world_errors

    written = parse(data, path)
    written_skeleton = skeleton_of(written)
    if skeleton.sites:
        written_skeleton = replace(written_skeleton, sites=skeleton.sites, ends={})
    clips = {clip.name: clip for clip in written.clips}
    column = {name: i for i, name in enumerate(skeleton.point_names)}
    values, nodes = [], {}
    for reference, result in results:
        worst, which = None, None
        for player in players:
            with warnings.catch_warnings():  # quantised keys are a few 1e-5 off unit length
                warnings.simplefilter("ignore", RenormalizedWarning)
                names, errors = world_errors(skeleton, reference, written_skeleton, clips.get(result.name),
                                             result.grid, bounds.shell, **({} if player == "normalised"
                                                                           else {"player": player}))
            if worst is None:
                worst, which = errors, np.zeros(errors.shape, dtype=np.int64)
            else:
                which = np.where(errors > worst, players.index(player), which)
                worst = np.maximum(worst, errors)
        values.append(worst.ravel())
        for j, name in enumerate(names):
            peak = int(np.argmax(worst[:, j])) if worst.shape[0] else 0
            value = float(worst[:, j].max(initial=0.0))
            entry = nodes.setdefault(name, {"node": name, "max_error": 0.0, **bounds.describe(column[name])})
            if value >= entry["max_error"]:
                entry["max_error"] = value
                entry["player"] = players[int(which[peak, j])] if worst.shape[0] else players[0]
        for (target, track_path), option in result.choices.items():
            if target in nodes:
                nodes[target][track_path] = option.describe()
    return (np.concatenate(values) if values else np.zeros(1)), nodes
