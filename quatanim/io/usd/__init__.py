"""USD (Pixar's Universal Scene Description) animation in and out, through usd-core (``quatanim[usd]``).

usd-core (the ``pxr`` modules) is the only correct way to read USD: layers, composition, time
samples and their interpolation are its business. It is imported inside the functions, on first
use: ``quatanim --help`` and every run that touches no USD file never load it. Without it a USD
input or output is a :class:`~quatanim.errors.DependencyError` naming ``pip install 'quatanim[usd]'``.

* :mod:`.stage` -- usd-core on demand, stages opened with errors naming the file, stage metadata
  (``timeCodesPerSecond``, ``startTimeCode``/``endTimeCode``, ``metersPerUnit``, ``upAxis``),
  local matrices split into translation, rotation and scale;
* :mod:`.reader` -- every UsdSkel ``Skeleton`` with its bound ``SkelAnimation``, and every prim with
  time-sampled xformOps, as tracks sampled through usd-core (:func:`read`);
* :mod:`.writer` -- a ``SkelRoot`` + ``Skeleton`` + ``SkelAnimation`` stage (or ``Xform`` prims when
  the input has no hierarchy), ``.usda``, ``.usdc``, ``.usd`` or ``.usdz``, written atomically and
  checked with ``UsdUtils.ComplianceChecker`` (:func:`write`).

Time codes are seconds times ``timeCodesPerSecond``. A stage in other units than metres or with +Z
up keeps its units and axes in quatanim (world transforms are the stage's); a glTF written from it
gets one root node that converts to metres and +Y up (:attr:`UsdSource.axis_root`).
"""

from __future__ import annotations

from .stage import INSTALL, SUFFIXES, UNITS

__all__ = ["read", "write", "INSTALL", "SUFFIXES", "UNITS", "FORMATS"]

#: Output formats: ASCII, binary crate, and a zipped package (binary root layer).
FORMATS = ("usda", "usdc", "usdz")


def read(path: str, **options):
    """Read a stage's animation (see :func:`quatanim.io.usd.reader.read`)."""
    from .reader import read as read_stage

    return read_stage(path, **options)


def write(asset, path: str, fmt: str | None = None, **options):
    """Write ``asset`` as a USD stage (see :func:`quatanim.io.usd.writer.write`)."""
    from .writer import write as write_stage

    return write_stage(asset, path, fmt, **options)
