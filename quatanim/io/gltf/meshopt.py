"""EXT_meshopt_compression's attribute codec and filters, in NumPy.

:func:`decode_attributes` undoes mode 0 (``ATTRIBUTES``, bitstream version 0,
header ``0xa0``) and :func:`unfilter` the ``NONE``, ``OCTAHEDRAL``,
``QUATERNION`` and ``EXPONENTIAL`` filters, as the extension's specification
(Appendix A and B) defines them; :func:`encode_attributes` and
:func:`filter_quaternions` are the reverse, for ``--compress meshopt``.

The bitstream, in short: a header byte, then blocks of up to
``min((8192 / stride) & ~15, 256)`` elements; in each block, for every byte
position of the element, 2-bit modes for each group of 16 elements (all zero,
2-bit or 4-bit deltas with a sentinel for a full byte that follows, or 16 full
bytes), then the groups; a delta is the zigzag-coded difference to the same
byte of the previous element, starting from the baseline element stored at
the end of the stream.

Decoding is vectorised: only finding where each group starts is sequential
(a group's length depends on its content); that walk follows data blocks on
a table of where a data block starting at each byte would end, computed for
every position at once, and everything else (unpacking, unzigzagging, the
running sums, the filters) is array code over every byte. Encoding needs no
walk at all. ``tests/bench/bench_meshopt.py`` measures both against
meshoptimizer's C++ codec.

Errors are :class:`ValueError` with what was wrong; the reader names the
buffer view.
"""

from __future__ import annotations

import numpy as np

#: Header byte of attribute bitstream version 0 (EXT_meshopt_compression).
ATTRIBUTES_HEADER = 0xA0
#: Elements per group, and the largest tail (baseline element padded to this).
GROUP = 16
TAIL = 32
FILTERS = ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL")

_SHIFTS2 = np.array([6, 4, 2, 0], dtype=np.uint8)  # 2-bit deltas, most significant first
_SHIFTS4 = np.array([4, 0], dtype=np.uint8)
#: Zero bytes appended for lookups past the end of a stream while walking speculatively.
_PAD = 512


def block_elements(stride: int) -> int:
    """Elements per attribute block: ``min((8192 / stride) & ~15, 256)``."""
    return min((8192 // stride) & ~15, 256)


def _sentinel_table(bits: int) -> np.ndarray:
    """For each byte value, how many of its ``bits``-bit fields have all bits set."""
    values = np.arange(256)
    mask = (1 << bits) - 1
    return sum(((values >> shift) & mask) == mask for shift in range(0, 8, bits)).astype(np.int32)


_SENTINELS = {2: _sentinel_table(2), 4: _sentinel_table(4)}


def _group_lengths(buf: np.ndarray) -> np.ndarray:
    """``(4 * (n + pad),)``: the length of a group of mode m starting at byte p, at ``m * (n + pad) + p``.

    Modes 1 and 2 store 4 (8) bytes of packed 2-bit (4-bit) deltas, then one
    byte for each delta equal to the sentinel (all bits set) among them; mode 0
    stores nothing and mode 3 sixteen bytes. Zero-padded past the end.
    """
    width = buf.size + _PAD
    lengths = np.zeros((4, width), dtype=np.int32)
    for mode, bits, packed in ((1, 2, 4), (2, 4, 8)):
        run = np.zeros(width + packed + 1, dtype=np.int32)
        np.cumsum(_SENTINELS[bits][buf], out=run[1:buf.size + 1])
        run[buf.size + 1:] = run[buf.size]
        lengths[mode] = packed + run[packed:packed + width] - run[:width]
    lengths[3] = 16
    return lengths.ravel()


def _walk(buf: np.ndarray, lengths: np.ndarray, starts: np.ndarray, groups: int, record: bool = True):
    """Walk data blocks of ``groups`` groups starting at each of ``starts`` (vectorised over them).

    Returns ``(group starts (n, groups), modes (n, groups), ends (n,))``, the
    first two None unless ``record``. A data block reaches at most
    ``4 + 16 * 24`` bytes past its start, inside the padding of ``lengths``.
    """
    width = buf.size + _PAD
    padded = np.concatenate((buf, np.zeros(_PAD, dtype=np.uint8)))
    header_bytes = (groups + 3) // 4
    starts = starts.astype(np.int32)
    headers = [padded[starts + b].astype(np.int32) for b in range(header_bytes)]
    position = starts + np.int32(header_bytes)
    group_starts = np.empty((groups, starts.size), dtype=np.int32) if record else None
    modes = np.empty((groups, starts.size), dtype=np.int32) if record else None
    for j in range(groups):
        mode = (headers[j >> 2] >> ((j & 3) << 1)) & 3
        if record:
            group_starts[j] = position
            modes[j] = mode
        mode *= width
        mode += position
        position += lengths.take(mode)
    if record:
        return group_starts.T, modes.T, position
    return None, None, position


def _unzigzag(codes: np.ndarray) -> np.ndarray:
    """``(v & 1) ? ~(v >> 1) : (v >> 1)`` on uint8."""
    return (codes >> 1) ^ (np.uint8(0) - (codes & 1))


def decode_attributes(data, count: int, stride: int) -> np.ndarray:
    """Decode an ``ATTRIBUTES`` stream to ``count`` elements of ``stride`` bytes.

    Parameters
    ----------
    data : bytes-like
        The compressed bytes (``byteLength`` of the extension object).
    count, stride : int
        The extension's ``count`` and ``byteStride`` (a multiple of 4, at most 256).

    Returns
    -------
    ndarray of uint8, shape (count, stride)

    Raises
    ------
    ValueError
        Not a version-0 stream, or truncated / overlong data.
    """
    buf = np.frombuffer(data, dtype=np.uint8)
    if stride <= 0 or stride > 256 or stride % 4:
        raise ValueError(f"byteStride {stride}; expected a multiple of 4 up to 256 for ATTRIBUTES")
    if buf.size < 1 or buf[0] != ATTRIBUTES_HEADER:
        found = f"0x{int(buf[0]):02x}" if buf.size else "no data"
        more = " (version 1, KHR_meshopt_compression's codec)" if buf.size and buf[0] == 0xA1 else ""
        raise ValueError(f"attribute stream header is {found}{more}; expected 0xa0 (EXT_meshopt_compression "
                         "bitstream version 0)")
    tail = max(stride, TAIL)
    if buf.size < 1 + tail:
        raise ValueError(f"{buf.size} bytes; expected at least {1 + tail} (header and tail)")
    if count == 0:
        return np.zeros((0, stride), dtype=np.uint8)
    baseline = buf[buf.size - stride:]
    end = buf.size - tail  # groups and headers live in [1, end)

    # Where each group starts: a group's length depends on its content, so the
    # walk is sequential. It is done per data block (one byte of every element
    # of a block): the end of a data block that would start at position p is
    # computed for every p at once, then the chain of data blocks is followed.
    lengths = _group_lengths(buf)
    per_block = block_elements(stride)
    full_blocks, rest = divmod(count, per_block)
    full_groups = per_block // GROUP
    chain = []
    position = 1
    if full_blocks:
        ends = _walk(buf, lengths, np.arange(end), full_groups, record=False)[2]
        for _ in range(full_blocks * stride):
            if position >= end:
                raise ValueError("stream ends inside a block; expected more data (truncated?)")
            chain.append(position)
            position = int(ends[position])
    starts_parts, modes_parts = [], []
    if chain:
        group_starts, group_modes, _ = _walk(buf, lengths, np.array(chain), full_groups)
        starts_parts.append(group_starts.ravel())
        modes_parts.append(group_modes.ravel())
    if rest:
        groups = (rest + GROUP - 1) // GROUP
        for _ in range(stride):
            if position >= end:
                raise ValueError("stream ends inside a block; expected more data (truncated?)")
            group_starts, group_modes, ends = _walk(buf, lengths, np.array([position]), groups)
            starts_parts.append(group_starts.ravel())
            modes_parts.append(group_modes.ravel())
            position = int(ends[0])
    if position != end:
        problem = "stream ends inside a block" if position > end else f"{end - position} bytes are left over"
        raise ValueError(f"{problem} before the tail; expected the blocks to fill the stream up to it")
    starts = np.concatenate(starts_parts)
    modes = np.concatenate(modes_parts)

    start = starts
    mode = modes
    codes = np.zeros((start.size, GROUP), dtype=np.uint8)
    lanes = np.arange(GROUP)
    for which, width, shifts, sentinel, packed in ((1, 2, _SHIFTS2, 3, 4), (2, 4, _SHIFTS4, 15, 8)):
        chosen = np.flatnonzero(mode == which)
        if not chosen.size:
            continue
        at = start[chosen]
        bytes_ = buf[at[:, None] + np.arange(packed)]  # (n, packed)
        values = ((bytes_[:, :, None] >> shifts) & sentinel).reshape(-1, GROUP)
        escaped = values == sentinel
        rank = np.cumsum(escaped, axis=1) - 1
        extra = buf[np.minimum(at[:, None] + packed + np.maximum(rank, 0), buf.size - 1)]
        codes[chosen] = np.where(escaped, extra, values)
    verbatim = np.flatnonzero(mode == 3)
    if verbatim.size:
        codes[verbatim] = buf[start[verbatim, None] + lanes]
    deltas = _unzigzag(codes)

    # Groups are ordered (block, byte, group): a block's deltas are (byte, element).
    full = full_blocks * stride * full_groups
    parts = [deltas[:full].reshape(full_blocks, stride, per_block).transpose(0, 2, 1).reshape(-1, stride)]
    if rest:
        parts.append(deltas[full:].reshape(stride, -1)[:, :rest].T)
    out = np.concatenate(parts) if rest else parts[0].copy()
    out[0] += baseline
    return np.cumsum(out, axis=0, dtype=np.uint8)


def unfilter(data: np.ndarray, filter_name: str) -> np.ndarray:
    """Apply a decoding filter to ``(count, stride)`` decoded bytes; returns bytes of the same shape.

    ``OCTAHEDRAL`` (stride 4 or 8), ``QUATERNION`` (stride 8) and
    ``EXPONENTIAL`` (stride a multiple of 4) as in Appendix B, computed in
    float32; results are rounded half away from zero.
    """
    if filter_name in (None, "NONE"):
        return data
    count, stride = data.shape
    if filter_name == "OCTAHEDRAL":
        if stride not in (4, 8):
            raise ValueError(f"OCTAHEDRAL filter with byteStride {stride}; expected 4 or 8")
        dtype, top = (np.int8, 127.0) if stride == 4 else (np.dtype("<i2"), 32767.0)
        values = data.view(dtype).reshape(count, 4)
        one = values[:, 2].astype(np.float32)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = values[:, 0] / one
            y = values[:, 1] / one
        z = np.float32(1.0) - np.abs(x) - np.abs(y)
        t = np.minimum(z, np.float32(0.0))
        x = x - np.copysign(t, x)
        y = y - np.copysign(t, y)
        length = np.sqrt(x * x + y * y + z * z)
        with np.errstate(divide="ignore", invalid="ignore"):
            xyz = np.stack((x, y, z), axis=1) / length[:, None]
        out = values.copy()
        out[:, :3] = _round(np.nan_to_num(xyz) * np.float32(top))
        return out.view(np.uint8).reshape(count, stride)
    if filter_name == "QUATERNION":
        if stride != 8:
            raise ValueError(f"QUATERNION filter with byteStride {stride}; expected 8")
        values = data.view("<i2").reshape(count, 4).astype(np.int32)
        one = (values[:, 3] | 3).astype(np.float32)
        scale = np.float32(1.0 / np.sqrt(2.0)) / one
        xyz = values[:, :3].astype(np.float32) * scale[:, None]
        w = np.sqrt(np.maximum(np.float32(0.0), np.float32(1.0) - np.sum(xyz * xyz, axis=1, dtype=np.float32)))
        largest = values[:, 3] & 3
        out = np.empty((count, 4), dtype="<i2")
        rows = np.arange(count)
        for k in range(3):
            out[rows, (largest + k + 1) % 4] = _round(xyz[:, k] * np.float32(32767.0))
        out[rows, largest] = _round(w * np.float32(32767.0))
        return out.view(np.uint8).reshape(count, stride)
    if filter_name == "EXPONENTIAL":
        if stride % 4:
            raise ValueError(f"EXPONENTIAL filter with byteStride {stride}; expected a multiple of 4")
        words = data.view("<i4").reshape(count, stride // 4)
        exponent = words >> 24
        mantissa = (words << 8) >> 8
        floats = np.ldexp(mantissa.astype(np.float32), exponent.astype(np.int32)).astype("<f4")
        return floats.view(np.uint8).reshape(count, stride)
    raise ValueError(f"unknown filter {filter_name!r}; expected one of {', '.join(FILTERS)}")


def _round(values: np.ndarray) -> np.ndarray:
    """Round half away from zero (as meshoptimizer's decoders do)."""
    return np.trunc(values + np.copysign(np.float32(0.5), values)).astype(np.int32)


# --------------------------------------------------------------------------- encoding


def encode_attributes(data: np.ndarray) -> bytes:
    """Encode ``(count, stride)`` bytes as an ``ATTRIBUTES`` version-0 stream (inverse of :func:`decode_attributes`).

    Each group takes the shortest of its four encodings (ties to the lower mode); the baseline is
    the first element, so its own deltas are zero. Vectorised: the length of every group is known
    from its deltas, so every header and group is written at its offset in one pass.
    """
    data = np.ascontiguousarray(data, dtype=np.uint8)
    count, stride = data.shape
    if stride <= 0 or stride > 256 or stride % 4:
        raise ValueError(f"element size {stride}; expected a multiple of 4 up to 256 for ATTRIBUTES")
    baseline = data[0] if count else np.zeros(stride, dtype=np.uint8)
    tail = (bytes(max(0, TAIL - stride)) + baseline.tobytes())
    if not count:
        return bytes([ATTRIBUTES_HEADER]) + tail
    per_block = block_elements(stride)
    previous = np.vstack((data[:1], data[:-1]))
    delta = data - previous
    codes = (delta << 1) ^ (np.uint8(0) - (delta >> 7))  # zigzag of int8
    # Lay the codes out as groups in stream order (block, byte, group): pad each block to whole groups.
    blocks = np.arange(0, count, per_block)
    sizes = np.minimum(per_block, count - blocks)
    groups_per_block = (sizes + GROUP - 1) // GROUP
    parts = []
    for first, size, groups in zip(blocks.tolist(), sizes.tolist(), groups_per_block.tolist()):
        block = np.zeros((groups * GROUP, stride), dtype=np.uint8)
        block[:size] = codes[first:first + size]
        parts.append(block.T.reshape(stride * groups, GROUP))
    lanes = np.concatenate(parts)  # (G, 16)
    over2 = (lanes >= 3).sum(axis=1)
    over4 = (lanes >= 15).sum(axis=1)
    cost = np.stack((np.where(lanes.any(axis=1), 1 << 20, 0), 4 + over2, 8 + over4, np.full(over2.shape, 16)), axis=1)
    mode = np.argmin(cost, axis=1)
    length = cost[np.arange(mode.size), mode]
    # Items in stream order: per data block (block, byte) a header of ceil(groups / 4) bytes, then its groups.
    data_blocks = np.repeat(groups_per_block, stride)  # groups of each data block
    header_bytes = (data_blocks + 3) // 4
    block_of_group = np.repeat(np.arange(data_blocks.size), data_blocks)
    first_group = np.concatenate(([0], np.cumsum(data_blocks)))[:-1]
    # total bytes before each group: headers up to and including its data block + earlier groups
    group_start = np.concatenate(([0], np.cumsum(length)))[:-1] + np.cumsum(header_bytes)[block_of_group]
    header_start = np.concatenate(([0], np.cumsum(length)))[first_group] + np.concatenate(([0], np.cumsum(header_bytes)))[:-1]
    total = int(length.sum() + header_bytes.sum())
    out = np.zeros(total, dtype=np.uint8)
    # headers
    index_in_block = np.arange(mode.size) - first_group[block_of_group]
    np.add.at(out, header_start[block_of_group] + index_in_block // 4, (mode << ((index_in_block % 4) * 2)).astype(np.uint8))
    # verbatim groups
    full = np.flatnonzero(mode == 3)
    out[group_start[full, None] + np.arange(GROUP)] = lanes[full]
    for which, bits, sentinel, packed in ((1, 2, 3, 4), (2, 4, 15, 8)):
        chosen = np.flatnonzero(mode == which)
        if not chosen.size:
            continue
        values = lanes[chosen]
        small = np.minimum(values, sentinel).reshape(chosen.size, packed, 8 // bits)
        shifts = (8 - bits * (np.arange(8 // bits) + 1)).astype(np.uint8)
        bytes_ = np.bitwise_or.reduce(small << shifts, axis=2).astype(np.uint8)
        start = group_start[chosen]
        out[start[:, None] + np.arange(packed)] = bytes_
        escaped = values >= sentinel
        rank = np.cumsum(escaped, axis=1) - 1
        rows, cols = np.nonzero(escaped)
        out[start[rows] + packed + rank[rows, cols]] = values[rows, cols]
    return bytes([ATTRIBUTES_HEADER]) + out.tobytes() + tail


def filter_quaternions(quats: np.ndarray, bits: int = 16) -> np.ndarray:
    """Encode unit quaternions ``(n, 4)`` in glTF order ``(x, y, z, w)`` for the ``QUATERNION`` filter.

    The largest component is dropped (made positive by the double cover), the
    other three stored as ``bits``-bit signed integers scaled by ``sqrt(2)``,
    and the fourth integer holds ``(1 << (bits - 1)) - 1`` with the dropped
    index in its two low bits. Returns int16 ``(n, 4)``.
    """
    quats = np.asarray(quats, dtype=np.float64)
    if not 4 <= bits <= 16:
        raise ValueError(f"bits {bits}; expected 4 to 16")
    largest = np.argmax(np.abs(quats), axis=1)
    rows = np.arange(quats.shape[0])
    sign = np.where(quats[rows, largest] < 0, -1.0, 1.0)
    top = (1 << (bits - 1)) - 1
    out = np.empty((quats.shape[0], 4), dtype=np.int16)
    for k in range(3):
        component = quats[rows, (largest + k + 1) % 4] * sign * np.sqrt(2.0)
        out[:, k] = np.clip(np.round(component * top), -top, top).astype(np.int16)
    out[:, 3] = ((top & ~3) | largest).astype(np.int16)
    return out
