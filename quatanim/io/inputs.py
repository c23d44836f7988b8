"""What an input is and how it is opened: a readable file, or standard input sniffed by its first bytes.

:func:`open_input` opens a file read-only (an OS error becomes an
:class:`~quatanim.errors.InputError` naming it); :func:`sniff` tells GLB, glTF JSON,
an OptiTrack Motive export and CSV apart from the first bytes of a pipe, and
:func:`is_motive` / :func:`file_is_motive` recognise a Motive export by its first
line. :func:`quatanim.io.load` uses them to choose a reader.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys

from ..errors import InputError

#: How an OptiTrack Motive CSV export starts (after an optional UTF-8 byte-order mark).
MOTIVE_SIGNATURE = b"Format Version,"
#: Bytes of standard input looked at by :func:`sniff` before deciding.
SNIFF_BYTES = 4


def is_motive(head: bytes) -> bool:
    """True when ``head``, the first bytes of a file, is the start of an OptiTrack Motive CSV export."""
    text = head[3:] if head[:3] == b"\xef\xbb\xbf" else head
    return text.startswith(MOTIVE_SIGNATURE)


def file_is_motive(path: str) -> bool:
    """True when the file at ``path`` is a Motive export by its first line (False when it cannot be read)."""
    try:
        with open(path, "rb") as stream:
            return is_motive(stream.read(len(MOTIVE_SIGNATURE) + 3))
    except OSError:
        return False


def open_input(path: str, kind: str, mode: str = "rb", **kwargs):
    """Open an input file read-only; an OS error becomes an :class:`InputError` naming ``path``.

    ``kind`` says what was expected (``"CSV"``, ``"glTF/GLB"``, ``"BVH"``) in the message:
    ``walk.csv: cannot read: no such file or directory; expected an existing, readable CSV file``.
    """
    try:
        return open(path, mode, **kwargs)
    except OSError as error:
        reason = os.strerror(error.errno) if error.errno else str(error)
        reason = reason[:1].lower() + reason[1:]
        raise InputError(f"cannot read: {reason}; expected an existing, readable {kind} file", path) from None


def sniff(head: bytes) -> str:
    """The format of data read from a pipe, from its first bytes.

    The GLB magic ``glTF`` means ``"glb"``; a ``{`` first (after an optional
    UTF-8 byte-order mark and whitespace) means glTF JSON, ``"gltf"``;
    ``Format Version,`` an OptiTrack Motive export, ``"motive"``; anything
    else is ``"csv"``.
    """
    if head[:4] == b"glTF":
        return "glb"
    if is_motive(head):
        return "motive"
    text = head[3:] if head[:3] == b"\xef\xbb\xbf" else head
    return "gltf" if text.lstrip(b" \t\r\n")[:1] == b"{" else "csv"


def stdin_is_plain_csv() -> bool:
    """True when standard input starts as plain CSV (not GLB, glTF JSON nor a Motive export), from its
    first :data:`SNIFF_BYTES` bytes peeked without consuming them: the CSV reader can stream it then."""
    peek = getattr(sys.stdin.buffer, "peek", None)
    head = peek(SNIFF_BYTES) if peek is not None else b""
    could_be_motive = MOTIVE_SIGNATURE.startswith(head.lstrip(b"\xef\xbb\xbf")[:len(MOTIVE_SIGNATURE)])
    return len(head) >= SNIFF_BYTES and sniff(head) == "csv" and bool(head.strip()) and not could_be_motive


@contextlib.contextmanager
def stdin_bytes(data: bytes):
    """Standard input replaced by ``data`` (already read, to sniff it) while a reader reads ``-``."""
    saved = sys.stdin
    sys.stdin = io.TextIOWrapper(io.BytesIO(data), encoding="utf-8", newline="")
    try:
        yield
    finally:
        sys.stdin = saved
