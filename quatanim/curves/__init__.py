"""Keyframe curves: built from key times and values, called on times.

Every curve is built from key ``times`` of shape ``(n,)`` and key values of
shape ``(n, k)``, or ``(n, tracks, k)`` for many tracks that share their key
times, and called on times of shape ``(m,)`` to give ``(m, k)`` (``(m, tracks,
k)``); a scalar time gives one value of shape ``(k,)`` (``(tracks, k)``).
Times before the first key or after the last clamp to that key, as glTF does;
a single key is a constant curve.

================  ==========================================================
:class:`Slerp`    rotations, constant angular speed between keys (C0)
:class:`Squad`    rotations, Shoemake's squad with time-scaled tangents (C1)
:class:`Step`     anything, holds the previous key
:class:`Linear`   vectors, straight lines between keys (C0)
:class:`Cubic`    vectors, the C1 Hermite counterpart of :class:`Squad`
:class:`CubicSpline`  glTF's ``CUBICSPLINE`` Hermite with explicit tangents
================  ==========================================================

Quaternions are ``(w, x, y, z)``. Rotation keys are validated with
:func:`quatanim.quat.as_quats` and normalised (with a
:class:`~quatanim.errors.RenormalizedWarning` when a norm is more than
:data:`UNIT_TOLERANCE` from 1).

How it is fast
--------------
Everything a segment needs (its start time, angular rate, arc direction,
squad control points, polynomial coefficients) is computed once per key when
the curve is built, in a table with one column per key (the segment starting
there; a track's last key holds a constant segment, and kernels clamp the
segment parameter at 0 so the first segment also serves earlier times). The
table is built in groups of whole tracks (:data:`BLOCK_KEYS` keys) so that the
intermediates stay in cache. Sampling sorted times needs one search of the key
times into the frame times (arithmetic on a uniform grid, checked exactly);
each sample's segment then comes from per-segment frame counts: with many
samples per segment the table's columns are ``np.repeat``-ed, with few they
are gathered by index. Samples are evaluated block by block
(:data:`BLOCK_SAMPLES`; gathered tiles :data:`GATHER_BLOCKS` times as many) in a component-major ``(rows, samples)`` layout and
written into component planes ``(k, tracks, m)``; the ``(m, tracks, k)`` result
is a view of those planes (``out[..., 0]`` is contiguous, ``out`` is not
C-contiguous: writing interleaved components cost about a tenth of the time
on a 100-track rig). Sines and cosines come
from one ``tan`` of the half angle (``s = 2τ/(1+τ²)``, ``c = (1-τ²)/(1+τ²)``):
one call instead of a ``sin`` and a ``cos``. Without AVX-512, NumPy's float64
``tan``, ``sin``, ``cos`` and ``arctan`` call the C library element by element
(measured with NumPy 2.4 on the 2-core AVX2 development VM: about 11-17, 10, 10
and 14 ns per element, against about 0.4 ns for a multiply), so squad's three
``tan`` and one ``arctan`` per sample are about half of its sampling time. The same
machinery (:class:`Batch`) samples many tracks with different key times in one
pass. :func:`quatanim.resample.sample_tracks` (and ``resample``) use :func:`sample_keys`,
which never builds the whole table: it builds and samples groups of whole
tracks (:data:`GROUP_SAMPLES` samples) one after the other, each group's table
in a per-thread work buffer that later groups and calls reuse (see
:func:`_scratch`: touching fresh memory costs a page fault per 4 KB page,
about as much as the arithmetic on it), and samples it while it is in cache.
There is no Python loop per key, frame or track, only per block or group.

Threads: blocks are independent and write disjoint slices of the output (and
table groups disjoint columns of the table, :func:`sample_keys`' groups disjoint
tracks of the output), and NumPy releases the GIL in its
ufuncs and in ``np.take``, so gathered blocks and table groups of batches of at
least :data:`THREAD_MIN_WORK` samples (or keys) are shared between
``min(2, os.cpu_count())`` threads, with results bit-identical to one thread.
Repeated blocks stay in the calling thread (``np.repeat`` holds the GIL) unless
their runs are long (:data:`REPEAT_THREAD_SAMPLES` samples per segment). Set the environment variable
``QUATANIM_THREADS=1`` to keep all work in the calling thread (or ``N`` for
``N`` threads); see :func:`thread_count`.

Evaluating at points
--------------------
Every other module plays curves through this package (reduction, check,
plot, resample): :func:`build_batch` makes the :class:`Batch` of any kind from
flat keys, :meth:`Batch.evaluate` evaluates it at ``(segment, parameter)`` or
``(segment, time)`` points, :meth:`Batch.evaluate_times` at ``(track, time)``
pairs (e.g. sorted dense times per track), :meth:`Batch.derivative` gives
one-sided time derivatives of a segment's formula (tangents fitted to a
curve), :attr:`Batch.spans` the segment durations and :attr:`Batch.table` the
per-segment constants; :func:`segment_windows` picks the keys a batch of just
some segments needs (a squad segment's neighbours).

Modules
-------
``threads`` (thread pool, work buffers), ``keys`` (validation), ``arcs`` (great-arc
arithmetic, element-wise :func:`slerp` and :func:`squad`), ``batch`` (:class:`Batch`:
sampling and point evaluation), ``rotations`` (slerp and squad tables and kernels,
:func:`sample_keys`), ``vectors`` (step, linear, Hermite, C1 cubic), ``build``
(:func:`build_batch`, :func:`segment_windows`), ``classes`` (the curve classes), ``three``
(:func:`three_sample`: the keys as three.js r187 plays them, for the ``three`` player of
:mod:`quatanim.skeleton`).

Examples
--------
>>> import numpy as np
>>> from quatanim.curves import Slerp
>>> half_turn_z = [[1, 0, 0, 0], [0, 0, 0, 1]]
>>> Slerp([0.0, 1.0], half_turn_z)(0.5).round(6)  # 90 degrees about z
array([0.707107, 0.      , 0.      , 0.707107])
"""

from __future__ import annotations

from .arcs import TINY, slerp, squad
from .build import KINDS, NEIGHBOURS, build_batch, segment_windows
from .batch import BLOCK_KEYS, BLOCK_SAMPLES, GATHER_BLOCKS, REPEAT_MIN_SAMPLES, REPEAT_THREAD_SAMPLES, Batch
from .classes import Cubic, CubicSpline, Linear, Slerp, Squad, Step
from .keys import UNIT_TOLERANCE, long_arc_message, quat_norms
from .rotations import GROUP_SAMPLES, LONG_ARC, REPEATED_GROUPS, sample_keys, slerp_batch, squad_batch
from .three import THREE_KINDS, THREE_LERP_DOT, three_sample
from .threads import THREAD_MIN_WORK, _run_chunks, _scratch, thread_count
from .vectors import SAFE_EXPONENT, cubic_batch, hermite_batch, linear_batch, step_batch

__all__ = [
    "Slerp", "Squad", "Step", "Linear", "Cubic", "CubicSpline",
    "slerp", "squad", "Batch", "UNIT_TOLERANCE", "thread_count",
    "build_batch", "segment_windows", "KINDS", "three_sample", "THREE_KINDS",
]
