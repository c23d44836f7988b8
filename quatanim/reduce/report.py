"""What a reduction did, per channel: :class:`ChannelReport` and :class:`ReduceReport`."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..skeleton import displacement


@dataclass
class ChannelReport:
    """Keys and error of one reduced channel.

    Errors are radians for rotations and file units for translation and scale.
    ``tolerance`` is the bound applied to this channel (for rotations with a
    ``distance`` and a hierarchy, the joint's share of the chain budget).
    ``lever`` is the distance from the joint to the farthest chain end used to
    turn its angle into a displacement (``distance`` plus bone lengths).
    """

    clip: str
    target: str
    path: str
    interpolation: str
    keys_before: int
    keys_after: int
    max_error: float
    mean_error: float
    tolerance: float
    reduced: bool = True
    lever: float | None = None
    source_interpolation: str = ""

    @property
    def within_tolerance(self) -> bool:
        return not self.reduced or self.max_error <= self.tolerance * (1.0 + 1e-9)

    @property
    def displacement(self) -> float | None:
        """``2 lever sin(max_error / 2)`` for rotations with a distance."""
        if self.lever is None or self.path != "rotation":
            return None
        return float(displacement(self.max_error, self.lever))

    def to_dict(self) -> dict:
        data = {
            "clip": self.clip, "node": self.target, "path": self.path, "interpolation": self.interpolation,
            "input_interpolation": self.source_interpolation or self.interpolation,
            "keys_before": self.keys_before, "keys_after": self.keys_after, "reduced": self.reduced,
            "max_error": self.max_error, "mean_error": self.mean_error, "tolerance": self.tolerance,
            "within_tolerance": self.within_tolerance,
        }
        if self.path == "rotation":
            data["unit"] = "rad"
            data["max_error_deg"] = math.degrees(self.max_error)
            data["mean_error_deg"] = math.degrees(self.mean_error)
            data["tolerance_deg"] = math.degrees(self.tolerance)
        else:
            data["unit"] = "file units"
        if self.lever is not None and self.path == "rotation":
            data["lever"] = self.lever
            data["displacement"] = self.displacement
        return data


@dataclass
class ReduceReport:
    """What :func:`reduce_clip` / :func:`reduce_asset` / :func:`bake_cubic` did, per channel.

    Attributes
    ----------
    channels : list of ChannelReport
    settings : dict
        ``tolerance`` (radians), ``method``, ``distance``, ``position_tolerance``,
        ``scale_tolerance``, ``quantize``, ``reference``.
    chain_error : float or None
        With ``distance``: the largest bound on the displacement of a chain end,
        ``max_C Σ_i 2 r_iC sin(ε_i / 2)`` over the chains, from the errors reached.
    displacement_tolerance : float or None
        With ``distance``: ``2 D sin(tolerance / 2)``.
    seconds : float
        Time taken.
    """

    channels: list[ChannelReport]
    settings: dict
    chain_error: float | None = None
    displacement_tolerance: float | None = None
    seconds: float = 0.0

    @property
    def keys_before(self) -> int:
        return sum(c.keys_before for c in self.channels)

    @property
    def keys_after(self) -> int:
        return sum(c.keys_after for c in self.channels)

    def max_error(self, path: str = "rotation") -> float:
        """Largest error over the channels of ``path`` (0 when there are none)."""
        return max((c.max_error for c in self.channels if c.path == path), default=0.0)

    def mean_error(self, path: str = "rotation") -> float:
        """Mean error over the channels of ``path``, weighted by their key counts before."""
        chosen = [c for c in self.channels if c.path == path and c.reduced]
        weight = sum(c.keys_before for c in chosen)
        return sum(c.mean_error * c.keys_before for c in chosen) / weight if weight else 0.0

    @property
    def within_tolerance(self) -> bool:
        return all(c.within_tolerance for c in self.channels)

    def to_dict(self) -> dict:
        settings = dict(self.settings)
        settings["tolerance_deg"] = math.degrees(settings["tolerance"])
        data = {
            "settings": settings,
            "keys_before": self.keys_before,
            "keys_after": self.keys_after,
            "max_error": {path: self.max_error(path) for path in ("rotation", "translation", "scale")
                          if any(c.path == path for c in self.channels)},
            "mean_error": {path: self.mean_error(path) for path in ("rotation", "translation", "scale")
                           if any(c.path == path for c in self.channels)},
            "within_tolerance": self.within_tolerance,
            "seconds": self.seconds,
            "channels": [c.to_dict() for c in self.channels],
        }
        if "rotation" in data["max_error"]:
            data["max_error_deg"] = math.degrees(data["max_error"]["rotation"])
        if self.chain_error is not None:
            data["chain_error"] = self.chain_error
            data["displacement_tolerance"] = self.displacement_tolerance
        return data

    def summary(self) -> str:
        """A plain-text table: keys before/after and errors per channel, then totals."""
        s = self.settings
        lines = []
        rows = [("clip", "node", "channel", "keys", "kept", "max error", "mean error")]
        for c in self.channels:
            if c.path == "rotation":
                err = (f"{math.degrees(c.max_error):.4g}°", f"{math.degrees(c.mean_error):.4g}°")
            else:
                err = (f"{c.max_error:.4g}", f"{c.mean_error:.4g}")
            kept = str(c.keys_after) if c.reduced else f"{c.keys_after} (kept)"
            how = c.interpolation
            if c.source_interpolation and c.source_interpolation != c.interpolation:
                how = f"{c.source_interpolation}->{c.interpolation}"
            rows.append((c.clip, c.target, f"{c.path} {how}", str(c.keys_before), kept) + err)
        widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
        for r in rows:
            lines.append("  ".join(cell.ljust(w) if k < 3 else cell.rjust(w) for k, (cell, w) in
                                   enumerate(zip(r, widths))).rstrip())
        before, after = self.keys_before, self.keys_after
        saved = 100.0 * (1.0 - after / before) if before else 0.0
        total = (f"{before} -> {after} keys ({saved:.1f}% fewer); method {s['method']}, "
                 f"tolerance {math.degrees(s['tolerance']):.4g}°")
        if any(c.path == "rotation" for c in self.channels):
            total += (f"; rotation max {math.degrees(self.max_error()):.4g}°, "
                      f"mean {math.degrees(self.mean_error()):.4g}°")
        if s.get("quantize"):
            total += f" (including {s['quantize']} quantisation)"
        if self.chain_error is not None:
            total += (f"; chain ends moved at most {self.chain_error:.4g} "
                      f"(bound {self.displacement_tolerance:.4g} at distance {s['distance']:.4g})")
        lines.append(total)
        lines.append(f"{self.seconds:.2f} s")
        return "\n".join(lines)

