"""CSV keyframes and CSV tables: reading them strictly, writing them exactly.

Two kinds of CSV go through this module.

*Keyframe files* (``quatanim resample`` and every command that takes a
keyframe file) are read by :func:`read` into an :class:`~quatanim.track.Asset`
with one :class:`~quatanim.track.Clip` named after the file's stem::

    node,time,w,x,y,z,tx,ty,tz,sx,sy,sz
    hip,0.0,1.0,0.0,0.0,0.0,0.0,0.95,0.0,1.0,1.0,1.0
    ...

``time`` and ``w, x, y, z`` are required; ``node`` (several tracks in one
file), ``tx, ty, tz`` (translation) and ``sx, sy, sz`` (scale) are optional,
each group all or none. In a file with ``node``, a row whose cells of one
whole group are empty has no key for that channel (quatanim writes nodes
without a channel so); a partly empty group, or a row with every group
empty, is an error. Rows of one node need not be contiguous: rows are
grouped by ``node`` in order of first appearance, and within a node the
``time`` cells must be strictly increasing in file order (quatanim never
re-sorts keys silently). Node names are trimmed and must not be empty. A file
without ``node`` holds one node, named after the file's stem (``stdin`` for
``-``). Quaternions are scalar first; every key is normalised, and keys whose
norm is off 1 by more than :data:`RENORMALIZE_TOLERANCE` are reported with a
:class:`~quatanim.errors.RenormalizedWarning`.

*Tables* (``quatanim convert``) are read by :func:`read_quats`,
:func:`read_euler` and :func:`read_matrices`; ``time`` and ``node`` are
optional there and passed through unchanged (as text). Quaternions are
``w, x, y, z``; matrices ``m00 … m22`` or ``m00 … m33`` (``m<row><column>``,
column vectors ``v' = M v``); Euler angles are the three remaining numeric
columns, in file order, the angles of the sequence's first, second and third
rotation.

Both kinds share the rules of the format:

- A header row names the columns; names are matched as :mod:`.names` says
  (case-insensitively, ignoring ``_ . : -`` and spaces, with the prefixes and
  aliases capture tools write: ``qw``, ``Quat.W``, ``q0`` … ``q3`` = ``w, x, y,
  z``, ``pos_x``, ``t``, ``Time (Seconds)``, ``frame`` with a frame rate), in any
  order; ``columns`` (``--columns``) names them explicitly; an ambiguous header
  is an error listing the candidates. Quoted headers, a UTF-8 byte-order mark
  and CRLF line ends are accepted; blank lines are skipped.
- A header separated with ``;`` or tabs makes the file so separated, and its
  numbers may then use ``,`` as decimal mark (the first mark written holds for
  the file); a header mixing separators, a row written with another one and a
  number with the other mark are errors at their line.
- Quoting is strict: spaces before an opening quote are skipped, but text
  after a closing quote, a quote never closed and UTF-16 text are errors. A
  file whose first line is an OptiTrack Motive export's is refused as a table
  (:func:`quatanim.io.load` reads it with :mod:`quatanim.io.motive`).
- Columns quatanim does not use are ignored with an
  :class:`~quatanim.errors.IgnoredDataWarning`. Missing or duplicate columns,
  a row with more or fewer cells than the header, non-numeric, NaN or
  infinite cells, zero quaternions, empty node names, an empty file, a header
  without rows and a file mixing two rotation representations (quaternion
  and Euler or matrix columns) raise :class:`~quatanim.errors.InputError`
  located as ``file:line`` (1-based line in the file, the header is line 1):
  ``walk.csv:17: column 'w' is not a number ('abc'); expected a decimal number``.
- Reading streams the rows and converts them to float64 arrays in chunks of
  :data:`CHUNK_ROWS`, so a large file is held as about 8 bytes per numeric
  cell (less than its text) plus one chunk of text.

Numbers are written in Python's shortest round-trip form (``repr``), so a
float64 written and read back is the same float64.

The package reads bottom to top: :mod:`.parse` (text, header, separators and
decimal marks, chunks, located errors), :mod:`.names` (which column is which),
:mod:`.columns` (what the columns mean), :mod:`.keyframes` (:func:`read`),
:mod:`.tables` (``convert``'s tables) and :mod:`.writing`. Everything is
importable from ``quatanim.io.csv`` as before.
"""

from __future__ import annotations

from .parse import (  # noqa: F401
    CHUNK_CELLS, CHUNK_ROWS, EULER_NAMES, LISTED_COLUMNS, MATRIX3_COLUMNS, MATRIX4_COLUMNS, QUAT_COLUMNS,
    RENORMALIZE_TOLERANCE, SCALE_COLUMNS, SHOWN_LENGTH, TRANSLATION_COLUMNS, display_name, _Spec, _scan,
)
from .keyframes import CsvLayout, read  # noqa: F401
from .tables import (  # noqa: F401
    LISTED_ROWS, Table, apply, read_euler, read_matrices, read_quats, refuse_keyframe_file, _table,
)
from .writing import write, write_rows, write_table  # noqa: F401
