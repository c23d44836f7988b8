"""The parts of USD both directions share: usd-core on demand, stages opened with errors that say where,
stage metadata (time codes, units, up axis) and matrices split into translation, rotation and scale.

Nothing here imports ``pxr`` at module level: :func:`pxr_modules` does, on first use, and turns
a missing usd-core into a :class:`~quatanim.errors.DependencyError` that names the extra.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ...errors import DependencyError, FormatError, InputError

#: What to install for USD support.
INSTALL = "pip install 'quatanim[usd]'"
#: Suffixes usd-core opens and writes.
SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
#: ``--units`` names -> metres per unit (a USD stage's ``metersPerUnit``).
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
#: A column shorter than this (relative to the longest) makes the transform non-invertible.
SINGULAR_TOLERANCE = 1e-12


def pxr_modules(path: str, doing: str = "reading USD"):
    """``(Usd, UsdGeom, UsdSkel, Sdf, Gf, Vt, Tf)`` from usd-core; a DependencyError naming the extra without it."""
    try:
        from pxr import Gf, Sdf, Tf, Usd, UsdGeom, UsdSkel, Vt
    except ImportError:
        raise DependencyError(f"{path}: {doing} needs Pixar's usd-core, which is not installed; expected "
                              f"{INSTALL}") from None
    return Usd, UsdGeom, UsdSkel, Sdf, Gf, Vt, Tf


def tf_message(error: Exception) -> str:
    """The readable part of a ``pxr.Tf.ErrorException`` (its last quoted reason), on one line."""
    text = " ".join(str(error).split())
    reasons = [part.rsplit(" : ", 1)[-1].strip(" '") for part in text.split("Error in ") if " : " in part]
    return (reasons[0] if reasons else text)[:300]


#: The first bytes of each USD file kind, for a file whose suffix does not say (``--input-format usd``).
SIGNATURES = {b"#usda": ".usda", b"PXR-USDC": ".usdc", b"PK\x03\x04": ".usdz"}


def open_stage(path: str):
    """The composed stage of the file at ``path``; an unreadable or truncated file is a FormatError naming it.

    usd-core tells a layer's format by its suffix; a file with another suffix (read with
    ``--input-format usd``) is opened as its first bytes say (:data:`SIGNATURES`).
    """
    import shutil
    import tempfile

    from .. import open_input

    with open_input(path, "USD") as stream:  # the usual message for a missing or unreadable file
        head = stream.read(8)
    if os.path.splitext(str(path))[1].lower() in SUFFIXES:
        return _open(path, path)
    suffix = next((kind for magic, kind in SIGNATURES.items() if head.startswith(magic)), None)
    if suffix is None:
        raise FormatError("the file does not start as a USD file does (#usda, PXR-USDC or a zip package); expected "
                          "a .usd, .usda, .usdc or .usdz stage", path)
    import atexit

    directory = tempfile.mkdtemp(prefix="quatanim-usd-")  # kept while the process runs: usd-core reads lazily
    atexit.register(shutil.rmtree, directory, True)
    copy = os.path.join(directory, "stage" + suffix)
    shutil.copyfile(path, copy)
    return _open(copy, path)


def _open(actual: str, path: str):
    Usd = pxr_modules(path)[0]
    try:
        stage = Usd.Stage.Open(os.fspath(actual), Usd.Stage.LoadAll)
    except Exception as error:  # pxr.Tf.ErrorException: not USD, truncated, a parse error
        raise FormatError(f"usd-core cannot open it: {tf_message(error)}; expected a readable .usd, .usda, .usdc "
                          "or .usdz stage", path) from None
    if stage is None:
        raise FormatError("usd-core cannot open it; expected a readable .usd, .usda, .usdc or .usdz stage", path)
    return stage


@dataclass(frozen=True)
class StageInfo:
    """The stage metadata quatanim uses.

    Attributes
    ----------
    time_codes_per_second : float
        ``timeCodesPerSecond`` (usd-core's value: 24 when not authored).
    start, end : float or None
        ``startTimeCode`` and ``endTimeCode`` where authored.
    meters_per_unit : float
        ``metersPerUnit`` (usd-core's fallback 0.01 when not authored).
    up_axis : {"Y", "Z"}
    authored : tuple of str
        Which of those the root layer authors.
    """

    time_codes_per_second: float
    start: float | None
    end: float | None
    meters_per_unit: float
    up_axis: str
    authored: tuple = ()

    def seconds(self, codes) -> np.ndarray:
        """Time codes as seconds (``code / timeCodesPerSecond``)."""
        return np.asarray(codes, dtype=np.float64) / self.time_codes_per_second

    @property
    def to_metres_y_up(self) -> tuple[float, np.ndarray] | None:
        """``(scale, rotation (w, x, y, z))`` of a node that shows this stage in metres with +Y up, or None."""
        if self.meters_per_unit == 1.0 and self.up_axis == "Y":
            return None
        half = np.sqrt(0.5)
        rotation = np.array([half, -half, 0.0, 0.0]) if self.up_axis == "Z" else np.array([1.0, 0.0, 0.0, 0.0])
        return self.meters_per_unit, rotation


def stage_info(stage, path: str) -> StageInfo:
    """:class:`StageInfo` of ``stage``; a ``timeCodesPerSecond`` that is not > 0 is an InputError."""
    Usd, UsdGeom = pxr_modules(path)[:2]
    layer = stage.GetRootLayer()
    rate = float(stage.GetTimeCodesPerSecond())
    if not np.isfinite(rate) or rate <= 0:
        raise InputError(f"timeCodesPerSecond is {rate:g}; expected a number > 0", path)
    start = float(layer.startTimeCode) if layer.HasStartTimeCode() else None
    end = float(layer.endTimeCode) if layer.HasEndTimeCode() else None
    if start is not None and end is not None and end < start:
        raise InputError(f"endTimeCode {end:g} is before startTimeCode {start:g}; expected start <= end", path)
    authored = tuple(name for name, has in (("timeCodesPerSecond", layer.HasTimeCodesPerSecond()),
                                            ("startTimeCode", start is not None), ("endTimeCode", end is not None),
                                            ("metersPerUnit", UsdGeom.StageHasAuthoredMetersPerUnit(stage)),
                                            ("upAxis", stage.HasAuthoredMetadata("upAxis"))) if has)
    return StageInfo(rate, start, end, float(UsdGeom.GetStageMetersPerUnit(stage)),
                     str(UsdGeom.GetStageUpAxis(stage)), authored)


def decompose(matrices, where: str, codes=None):
    """Split local transforms into translation, rotation and scale: ``M = T · R · diag(S)``.

    Parameters
    ----------
    matrices : array_like, shape (..., 4, 4)
        Column-vector transforms (USD's row-vector ``GfMatrix4d`` transposed).
    where : str
        The file and prim, for errors.
    codes : array_like, shape (n,), optional
        The time code of each matrix (leading axis), for errors.

    Returns
    -------
    (translation (..., 3), rotation (..., 4) ``(w, x, y, z)``, scale (..., 3))
        A mirror (negative determinant) is a negative x scale.

    Raises
    ------
    InputError
        A column of zero length (non-invertible) or columns that are not orthogonal (shear).
    """
    from ...convert import SHEAR_TOLERANCE, from_matrix

    matrices = np.asarray(matrices, dtype=np.float64)
    linear = matrices[..., :3, :3]
    scale = np.linalg.norm(linear, axis=-2)
    largest = np.max(scale, axis=-1, keepdims=True)
    singular = ~(scale > SINGULAR_TOLERANCE * np.maximum(largest, 1.0))
    if np.any(singular):
        raise InputError(f"the transform{_at(singular.any(axis=-1), codes)} is not invertible (a zero scale); "
                         "expected an invertible transform", where)
    unit = linear / scale[..., None, :]
    gram = np.einsum("...ji,...jk->...ik", unit, unit)
    off = np.abs(gram - np.eye(3)).max(axis=(-2, -1))
    if np.any(off > SHEAR_TOLERANCE):
        raise InputError(f"the transform{_at(off > SHEAR_TOLERANCE, codes)} has shear (its axes are "
                         f"{np.degrees(np.arccos(1 - off.max())):.3g}° from orthogonal); expected translate, rotate "
                         "and scale (no non-uniform scale under a rotation)", where)
    mirror = np.linalg.det(unit) < 0
    scale[..., 0] = np.where(mirror, -scale[..., 0], scale[..., 0])
    unit[..., :, 0] = np.where(mirror[..., None], -unit[..., :, 0], unit[..., :, 0])
    return matrices[..., :3, 3].copy(), from_matrix(unit), scale


def _at(mask, codes) -> str:
    if codes is None or not np.any(mask):
        return ""
    index = np.unravel_index(int(np.argmax(mask)), np.shape(mask))[0]
    return f" at time code {float(np.asarray(codes).reshape(-1)[index]):g}"


def column_matrices(gf_matrices) -> np.ndarray:
    """``GfMatrix4d`` values (row vectors, translation in the last row) as column-vector arrays ``(..., 4, 4)``."""
    return np.swapaxes(np.asarray(gf_matrices, dtype=np.float64), -1, -2)
