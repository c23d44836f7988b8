"""The bound of every point: one error and shell for all, or per node (``error_for``, ``shell_for``).

A point is a node of the skeleton or a BVH End Site (:attr:`quatanim.skeleton.Skeleton.point_names`).
An End Site takes its joint's value unless it is named itself. Inside the search every error is
divided by its point's bound (:meth:`Bounds.share`), so "within the bound" is "at most 1" everywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class Bounds:
    """Per point (nodes, then End Sites): the error bound and the shell radius, file units."""

    names: list
    error: np.ndarray  # (P,)
    shell: np.ndarray  # (P,)

    def share(self, errors: np.ndarray) -> np.ndarray:
        """``errors`` (..., P) in file units as shares of each point's bound."""
        return errors / self.error

    def describe(self, point: int) -> dict:
        """The report's entry of one point's bound."""
        return {"bound": float(self.error[point]), "shell": float(self.shell[point])}


def check_length(name: str, value, zero: bool = False) -> float:
    """``value`` as a float, or an InputError: a finite length > 0 (>= 0 with ``zero``)."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not zero):
        raise InputError(f"expected `{name}` to be a finite length {'>=' if zero else '>'} 0, got {value!r}")
    return float(value)


def resolve(skeleton, error: float, shell: float, error_for: Mapping[str, float] | None = None,
            shell_for: Mapping[str, float] | None = None) -> Bounds:
    """Each point's bound and shell: its own entry, else its joint's (an End Site), else ``error``/``shell``.

    Raises
    ------
    InputError
        A value that is not a finite length (bounds > 0, shells >= 0), or a name no node or End Site has.
    """
    names = skeleton.point_names
    joints = list(skeleton.names) + [skeleton.names[p] for p, _, _ in skeleton.sites]
    columns = []
    for label, default, overrides, zero in (("error", error, error_for, False), ("shell", shell, shell_for, True)):
        overrides = dict(overrides or {})
        unknown = sorted(set(overrides) - set(names))
        if unknown:
            raise InputError(f"`{label}_for` names {', '.join(map(repr, unknown[:5]))}, which no node or End Site "
                             f"has; expected names of the file's nodes")
        values = [overrides.get(name, overrides.get(joint, default)) for name, joint in zip(names, joints)]
        columns.append(np.array([check_length(f"{label}_for[{name!r}]", v, zero) for name, v in zip(names, values)]))
    return Bounds(list(names), columns[0], columns[1])
