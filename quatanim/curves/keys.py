"""Validation of key times and values, and the long-arc warning text (see :mod:`quatanim.curves`)."""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import InputError, LongArcWarning, RenormalizedWarning
from ..quat import as_quats
from ..track import check_finite, check_times

#: Input quaternions whose norm differs from 1 by more than this are reported
#: with a :class:`~quatanim.errors.RenormalizedWarning`; all are normalised.
#: Float32 glTF data and CSV files with 6 decimals stay well inside it.
UNIT_TOLERANCE = 1e-5


def _as_times(times, name: str = "times", where: str | None = None) -> np.ndarray:
    """Key times as a float64 ``(n,)`` array, finite and strictly increasing, ``n >= 1``."""
    try:
        times = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"expected `{name}` to be numeric, got {error}", where) from None
    if times.ndim != 1 or times.size == 0:
        raise InputError(f"expected `{name}` to have shape (n,) with n >= 1, got {times.shape}", where)
    check_times(times, name, where=where)
    return times


def quat_norms(quats: np.ndarray, axis: int = -1) -> np.ndarray:
    """``|q|`` along the component ``axis``, also for finite quaternions whose ``|q|²`` overflows."""
    with np.errstate(over="ignore"):
        if axis == 0:
            norms = np.sqrt(np.einsum("i...,i...->...", quats, quats))
        elif axis == -1:
            norms = np.sqrt(np.einsum("...i,...i->...", quats, quats))
        else:
            norms = np.sqrt(np.sum(np.square(quats), axis=axis))
    huge = ~np.isfinite(norms)
    if np.any(huge):
        biggest = np.max(np.abs(quats), axis=axis, keepdims=True)
        scaled = np.sqrt(np.sum(np.square(quats / biggest), axis=axis)) * np.squeeze(biggest, axis=axis)
        norms = np.where(huge, scaled, norms)
    return norms


def _normalized(quats: np.ndarray, name: str, where: str | None, stacklevel: int = 2) -> np.ndarray:
    """``quats / |quats|``, warning when a norm is off by more than :data:`UNIT_TOLERANCE`."""
    norms = quat_norms(quats)
    off = np.abs(norms - 1.0) > UNIT_TOLERANCE
    if np.any(off):
        index = tuple(int(i) for i in np.argwhere(off)[0])
        prefix = f"{where}: " if where else ""
        warnings.warn(
            f"{prefix}{int(np.count_nonzero(off))} of the `{name}` are not unit quaternions "
            f"(first at index {index}, norm {norms[index]:.9g}); they were normalised",
            RenormalizedWarning,
            stacklevel=stacklevel + 1,
        )
    return quats / norms[..., None]


def _as_keys(times, values, quaternions: bool, where: str | None, name: str = "values", normalize: bool = True,
             stacklevel: int = 2):
    """Validate keys; return ``(times (n,), values (n, tracks, k), value_shape)``.

    Quaternion keys are normalised unless ``normalize`` is false."""
    times = _as_times(times, where=where)
    n = times.size
    if quaternions:
        values = as_quats(values, name, where)
    else:
        try:
            values = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise InputError(f"expected `{name}` to be numeric, got {error}", where) from None
    expected = f"({n}, 4) or ({n}, tracks, 4)" if quaternions else f"({n},), ({n}, k) or ({n}, tracks, k)"
    if values.ndim == 0 or values.shape[0] != n or values.ndim > 3 or (quaternions and values.ndim < 2):
        raise InputError(f"expected `{name}` to have shape {expected} for {n} key times, got {values.shape}", where)
    if not quaternions:
        check_finite(values, name, where=where)
    value_shape = values.shape[1:]
    width = value_shape[-1] if value_shape else 1
    values = values.reshape(n, -1, width)
    if quaternions and normalize:
        values = _normalized(values, name, where, stacklevel + 1)
    return times, values, value_shape


def _as_query(times) -> tuple[np.ndarray, bool]:
    """Query times as a finite float64 ``(m,)`` array and whether a scalar was given."""
    try:
        query = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"expected the times to sample at to be numeric, got {error}") from None
    scalar = query.ndim == 0
    if query.ndim > 1:
        raise InputError(f"expected the times to sample at to have shape (m,) or be a scalar, got {query.shape}")
    query = query.reshape(-1)
    if not np.all(np.isfinite(query)):
        index = int(np.argmax(~np.isfinite(query)))
        raise InputError(f"expected the times to sample at to be finite, got {query[index]} at index {index}")
    return query, scalar


def long_arc_message(times: np.ndarray, offsets: np.ndarray, long_arcs: np.ndarray, label=None) -> str:
    """The text of a :class:`~quatanim.errors.LongArcWarning` for a batch's ``long_arcs``.

    ``label(track)`` names a track for the message (e.g. ``"'hip' rotation: "``).
    """
    first = int(long_arcs[0])
    track = int(np.searchsorted(offsets, first, side="right")) - 1
    key = first - int(offsets[track])
    more = f" ({long_arcs.size} pairs in all)" if long_arcs.size > 1 else ""
    return (f"{label(track) if label else ''}keys {key} and {key + 1} (at {times[first]:g} s and "
            f"{times[first + 1]:g} s) are 180° apart{more}; the direction of travel follows their stored signs")


def _warn_long_arcs(batch, where: str | None, label=None, stacklevel: int = 3) -> None:
    if batch.long_arcs.size:
        prefix = f"{where}: " if where else ""
        warnings.warn(prefix + long_arc_message(batch.times, batch.layout.offsets, batch.long_arcs, label),
                      LongArcWarning, stacklevel=stacklevel + 1)

