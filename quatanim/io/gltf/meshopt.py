"""EXT_meshopt_compression's and KHR_meshopt_compression's attribute codec and filters, in NumPy.

:func:`decode_attributes` undoes mode 0 (``ATTRIBUTES``) in both bitstream versions: 0 (header
``0xa0``, EXT_meshopt_compression's, which KHR_meshopt_compression also allows) and 1 (header
``0xa1``, KHR_meshopt_compression's), accepting and refusing exactly the streams meshoptimizer's
decoder accepts and refuses; :func:`encode_attributes` is the reverse (version 0), for
``--compress meshopt``. The filters (:func:`unfilter`, and the encoders :func:`filter_quaternions`
and :func:`filter_exponential`) live in :mod:`.meshopt_filters` and are re-exported here. Both
decode byte for byte as the ``meshoptimizer`` npm package (1.3) does; ``tests/test_meshopt_reference.py``
checks that against it.

The bitstream, in short: a header byte, then blocks of up to
``min((8192 / stride) & ~15, 256)`` elements; in each block (version 1: after 2-bit control
modes for every byte position of the element), for every byte position, a data block: 2-bit modes
for each group of 16 elements, then the groups, each stored with a bit width the mode and the
control choose (version 0: 0, 2, 4 or 8; version 1 control 0: 0, 1, 2 or 4, control 1: 1, 2, 4
or 8); 1-, 2- and 4-bit deltas have a sentinel (all bits set) for a full byte that follows.
Version 1 controls 2 and 3 store a data block as all zeros or as literal bytes. The bytes are
deltas to the previous element, starting from the baseline element stored in the tail: byte-wise
zigzag differences (version 0, and version 1's channel mode 0), or, per 4-byte channel as the
tail's channel mode bytes say, 16-bit zigzag differences (mode 1) or rotated 32-bit XORs (mode 2).

Decoding is vectorised: only finding where each data block starts is sequential (a group's
length depends on its content); that walk follows data blocks on a table of where a data block
starting at each byte would end, computed for every position at once, and everything else
(unpacking, unzigzagging, the running sums and XORs, the filters) is array code over every byte.
Encoding needs no walk at all. ``tests/bench/bench_meshopt.py`` measures both against
meshoptimizer's C++ codec.

Errors are :class:`ValueError` with what was wrong; the reader names the buffer view.
"""

from __future__ import annotations

import numpy as np

from .meshopt_filters import (EXP_MODES, EXT_FILTERS, FILTERS, filter_exponential, filter_quaternions,  # noqa: F401
                              filter_quaternions_unit,
                              unfilter)

#: Header byte of attribute bitstream version 0 (EXT_meshopt_compression); version v is ``0xa0 | v``.
ATTRIBUTES_HEADER = 0xA0
#: Elements per group, and the smallest tail (baseline element, and version 1's channel modes, padded to it).
GROUP = 16
TAIL = 32
TAIL_V1 = 24

#: Bit width of a group for each 2-bit group mode: version 0, and version 1 by control mode (0 and 1).
_WIDTHS_V0 = (0, 2, 4, 8)
_WIDTHS_V1 = ((0, 1, 2, 4), (1, 2, 4, 8))
#: Where 1-bit (least significant first), 2-bit and 4-bit (most significant first) deltas sit in their bytes.
_SHIFTS = {1: np.arange(8, dtype=np.uint8), 2: np.array([6, 4, 2, 0], dtype=np.uint8),
           4: np.array([4, 0], dtype=np.uint8)}
#: Zero bytes appended for lookups past the end of a stream while walking speculatively.
_PAD = 512
_LANES = np.arange(GROUP)


def block_elements(stride: int) -> int:
    """Elements per attribute block: ``min((8192 / stride) & ~15, 256)``."""
    return min((8192 // stride) & ~15, 256)


def _sentinel_table(bits: int) -> np.ndarray:
    """For each byte value, how many of its ``bits``-bit fields have all bits set."""
    values = np.arange(256)
    mask = (1 << bits) - 1
    return sum(((values >> shift) & mask) == mask for shift in range(0, 8, bits)).astype(np.int32)


_SENTINELS = {bits: _sentinel_table(bits) for bits in (1, 2, 4)}


def _group_lengths(buf: np.ndarray, widths) -> dict[int, np.ndarray]:
    """For each of ``widths`` (bits), ``(n + pad,)``: the length of a group of that width starting at byte p.

    A 1-, 2- or 4-bit group stores 2, 4 or 8 bytes of packed deltas, then one byte for each delta
    equal to the sentinel (all bits set) among them; width 0 stores nothing and width 8 sixteen
    bytes. Zero-padded past the end.
    """
    width = buf.size + _PAD
    lengths = {0: np.zeros(width, dtype=np.int32), 8: np.full(width, GROUP, dtype=np.int32)}
    for bits in {1, 2, 4} & set(widths):
        packed = 2 * bits
        run = np.zeros(width + packed + 1, dtype=np.int32)
        np.cumsum(_SENTINELS[bits][buf], out=run[1:buf.size + 1])
        run[buf.size + 1:] = run[buf.size]
        lengths[bits] = packed + run[packed:packed + width] - run[:width]
    return lengths


def _walk(buf: np.ndarray, lengths: np.ndarray, starts: np.ndarray, groups: int, record: bool = True):
    """Walk data blocks of ``groups`` groups starting at each of ``starts`` (vectorised over them).

    ``lengths`` is ``(4 * (n + pad),)``: the length of a group of mode m at byte p at
    ``m * (n + pad) + p``. Returns ``(group starts (n, groups), modes (n, groups), ends (n,))``,
    the first two None unless ``record``. A data block reaches at most ``4 + 16 * 24`` bytes past
    its start, inside the padding of ``lengths``.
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
    """``(v & 1) ? ~(v >> 1) : (v >> 1)``, in the codes' unsigned type."""
    return (codes >> 1) ^ (codes.dtype.type(0) - (codes & 1))


def _header(buf: np.ndarray, versions: tuple[int, ...]) -> int:
    """The bitstream version of an ``ATTRIBUTES`` stream, if one of ``versions``."""
    header = int(buf[0]) if buf.size else None
    version = header & 0x0F if header is not None and header & 0xF0 == ATTRIBUTES_HEADER else None
    if version in versions:
        return version
    allowed = " or ".join(f"0x{ATTRIBUTES_HEADER | v:02x}" for v in versions)
    found = "no data" if header is None else f"0x{header:02x}"
    if version == 1:
        found += " (version 1, KHR_meshopt_compression's codec)"
    elif version is not None:
        found += f" (version {version})"
    which = "bitstream version 0" if versions == (0,) else "bitstream version 0 or 1"
    raise ValueError(f"attribute stream header is {found}; expected {allowed} ({which})")


def _channel_modes(tail: np.ndarray) -> np.ndarray:
    """Version 1's channel mode bytes, checked: low 2 bits 0 (bytes), 1 (16-bit) or 2 (XOR, rotation in the high 4 bits).

    Bits 2 and 3 (and the high bits of modes 0 and 1) are ignored, as meshoptimizer's decoder ignores
    them; mode 3 is refused. Returns the bytes with bits 2 and 3 cleared.
    """
    bad = np.flatnonzero(tail & 3 == 3)
    if bad.size:
        channel = int(bad[0])
        raise ValueError(f"channel mode byte 0x{int(tail[channel]):02x} for bytes {4 * channel}..{4 * channel + 3}; "
                         "expected low bits 0 (byte deltas), 1 (2-byte deltas) or 2 (4-byte XOR deltas, "
                         "rotated by the high 4 bits)")
    return tail & 0xF3


def decode_attributes(data, count: int, stride: int, versions: tuple[int, ...] = (0, 1)) -> np.ndarray:
    """Decode an ``ATTRIBUTES`` stream to ``count`` elements of ``stride`` bytes.

    Parameters
    ----------
    data : bytes-like
        The compressed bytes (``byteLength`` of the extension object).
    count, stride : int
        The extension's ``count`` and ``byteStride`` (a multiple of 4, at most 256).
    versions : tuple of int
        The bitstream versions to accept: ``(0,)`` for EXT_meshopt_compression, ``(0, 1)`` for
        KHR_meshopt_compression.

    Returns
    -------
    ndarray of uint8, shape (count, stride)

    Raises
    ------
    ValueError
        Not a stream of an accepted version, invalid channel modes, or truncated / overlong data.
    """
    buf = np.frombuffer(data, dtype=np.uint8)
    if stride <= 0 or stride > 256 or stride % 4:
        raise ValueError(f"byteStride {stride}; expected a multiple of 4 up to 256 for ATTRIBUTES")
    version = _header(buf, versions)
    channels = stride // 4
    tail_size = stride + (channels if version else 0)
    tail = max(tail_size, TAIL_V1 if version else TAIL)
    if buf.size < 1 + tail:
        raise ValueError(f"{buf.size} bytes; expected at least {1 + tail} (header and tail)")
    if count == 0:
        if buf.size != 1 + tail:
            raise ValueError(f"{buf.size - 1 - tail} bytes are left over before the tail of a stream of no "
                             "elements; expected only the header and the tail")
        return np.zeros((0, stride), dtype=np.uint8)
    baseline = buf[buf.size - tail_size:buf.size - tail_size + stride]
    modes = _channel_modes(buf[buf.size - channels:]) if version else np.zeros(channels, dtype=np.uint8)
    end = buf.size - tail  # control bytes, headers and groups live in [1, end)

    per_block = block_elements(stride)
    full_blocks, rest = divmod(count, per_block)
    blocks = full_blocks + (1 if rest else 0)
    least = blocks * (channels if version else stride)  # control bytes (version 1), header bytes (version 0)
    if least > end - 1:
        raise ValueError(f"{end - 1} bytes of blocks cannot hold {count} elements (at least {least}); "
                         "expected more data (truncated?)")
    rows = _WIDTHS_V1 if version else (_WIDTHS_V0,)
    lengths = _group_lengths(buf, {bits for row in rows for bits in row})
    tables = [np.concatenate([lengths[bits] for bits in row]) for row in rows]
    starts, controls = _walk_data_blocks(buf, tables, end, version, stride, full_blocks, rest)
    codes = _data_block_codes(buf, tables, starts, controls, version, stride, full_blocks, rest)

    # Data blocks are ordered (block, byte): a block's codes are (byte, element).
    full = full_blocks * stride * per_block
    parts = [codes[:full].reshape(full_blocks, stride, per_block).transpose(0, 2, 1).reshape(-1, stride)]
    if rest:
        parts.append(codes[full:].reshape(stride, -1)[:, :rest].T)
    codes = np.concatenate(parts) if rest else parts[0].copy()
    return _undelta(codes, baseline, modes)


def _walk_data_blocks(buf: np.ndarray, tables: list, end: int, version: int, stride: int, full_blocks: int, rest: int):
    """``(start, control)`` of every data block, in stream order: the sequential part of decoding.

    The end of a full-block data block that would start at position p is computed for every p at
    once (per control mode met), then the chain of data blocks is followed; the last, partial
    block's data blocks are walked one by one. Version 0 has control 0 throughout. ``tables``
    holds, per control mode, the group lengths :func:`_walk` takes.
    """
    per_block = block_elements(stride)
    full_groups = per_block // GROUP
    control_bytes = stride // 4 if version else 0
    full_ends: dict[int, np.ndarray] = {}
    shifts = np.array([0, 2, 4, 6], dtype=np.uint8)
    blocks = full_blocks + (1 if rest else 0)
    starts = np.empty(blocks * stride, dtype=np.int64)
    controls = np.zeros(blocks * stride, dtype=np.int8)
    position = 1
    for block in range(blocks):
        size = per_block if block < full_blocks else rest
        if version:
            if position + control_bytes > end:
                raise ValueError("stream ends inside a block; expected more data (truncated?)")
            packed = buf[position:position + control_bytes]
            controls[block * stride:(block + 1) * stride] = ((packed[:, None] >> shifts) & 3).ravel()
            position += control_bytes
        for k, control in enumerate(controls[block * stride:(block + 1) * stride].tolist()):
            starts[block * stride + k] = position
            if control == 2:  # all zero: nothing stored
                continue
            if control == 3:  # literal: a byte each element
                position += size
                if position > end:
                    raise ValueError("stream ends inside a literal data block; expected more data (truncated?)")
                continue
            if position >= end:
                raise ValueError("stream ends inside a block; expected more data (truncated?)")
            if size == per_block:
                if control not in full_ends:
                    full_ends[control] = _walk(buf, tables[control], np.arange(end), full_groups, record=False)[2]
                position = int(full_ends[control][position])
            else:
                position = int(_walk(buf, tables[control], np.array([position]), -(-size // GROUP), False)[2][0])
    if position != end:
        problem = "stream ends inside a block" if position > end else f"{end - position} bytes are left over"
        raise ValueError(f"{problem} before the tail; expected the blocks to fill the stream up to it")
    return starts, controls


def _data_block_codes(buf, tables, starts, controls, version, stride, full_blocks, rest) -> np.ndarray:
    """The delta codes of every data block, concatenated (each padded to whole groups)."""
    per_block = block_elements(stride)
    rest_padded = -(-rest // GROUP) * GROUP
    sizes = np.where(np.arange(starts.size) < full_blocks * stride, per_block, rest)
    padded = np.where(sizes == per_block, per_block, rest_padded)
    offsets = np.concatenate(([0], np.cumsum(padded)[:-1]))
    codes = np.zeros(int(padded.sum()), dtype=np.uint8)
    rows = codes.reshape(-1, GROUP)  # every data block is whole groups: a group is a row
    widths = _WIDTHS_V1 if version else (_WIDTHS_V0,)
    group_starts, group_bits, group_dests = [], [], []
    for control, row in enumerate(widths):
        for size in {per_block, rest} - {0}:
            chosen = np.flatnonzero((controls == control) & (sizes == size))
            if not chosen.size:
                continue
            groups = -(-size // GROUP)
            at, mode, _ = _walk(buf, tables[control], starts[chosen], groups)
            group_starts.append(at.ravel())
            group_bits.append(np.array(row)[mode].ravel())
            group_dests.append((offsets[chosen, None] // GROUP + np.arange(groups)).ravel())
    if group_starts:
        at, bits, dest = (np.concatenate(parts) for parts in (group_starts, group_bits, group_dests))
        for width in (1, 2, 4):
            chosen = np.flatnonzero(bits == width)
            if not chosen.size:
                continue
            where, packed, sentinel = at[chosen], 2 * width, (1 << width) - 1
            values = ((buf[where[:, None] + np.arange(packed)][:, :, None] >> _SHIFTS[width]) & sentinel)
            values = values.reshape(-1, GROUP)
            escaped = values == sentinel
            rank = np.cumsum(escaped, axis=1) - 1
            extra = buf[np.minimum(where[:, None] + packed + np.maximum(rank, 0), buf.size - 1)]
            rows[dest[chosen]] = np.where(escaped, extra, values)
        verbatim = np.flatnonzero(bits == 8)
        if verbatim.size:
            rows[dest[verbatim]] = buf[at[verbatim, None] + _LANES]
    for size in {per_block, rest} - {0}:
        literal = np.flatnonzero((controls == 3) & (sizes == size))
        if literal.size:
            lanes = np.arange(size)
            codes[offsets[literal, None] + lanes] = buf[starts[literal, None] + lanes]
    return codes


def _undelta(codes: np.ndarray, baseline: np.ndarray, modes: np.ndarray) -> np.ndarray:
    """Elements from ``(count, stride)`` delta codes, the baseline and each 4-byte channel's mode.

    Mode 0: a running sum of unzigzagged bytes; mode 1: of unzigzagged little-endian 16-bit
    values; mode 2 (high 4 bits r): a running XOR of the 32-bit codes rotated left by ``32 - r``.
    """
    if not modes.any():
        codes = _unzigzag(codes)
        codes[0] += baseline
        return np.cumsum(codes, axis=0, dtype=np.uint8, out=np.empty(codes.shape, dtype=np.uint8))
    count, stride = codes.shape
    out = np.empty((count, stride), dtype=np.uint8)
    for mode, dtype in ((0, np.uint8), (1, np.dtype("<u2")), (2, np.dtype("<u4"))):
        channels = np.flatnonzero((modes & 3) == mode)
        if not channels.size:
            continue
        columns = (4 * channels[:, None] + np.arange(4)).ravel()
        values = np.ascontiguousarray(codes[:, columns]).view(dtype)
        first = np.ascontiguousarray(baseline[columns]).view(dtype)
        if mode < 2:
            values = _unzigzag(values)
            values[0] += first
            values = np.cumsum(values, axis=0, dtype=dtype)
        else:
            turn = ((32 - (modes[channels].astype(np.uint32) >> 4)) & 31).astype(np.uint32)
            values = (values << turn) | (values >> ((32 - turn) & 31))
            values[0] ^= first
            values = np.bitwise_xor.accumulate(values, axis=0)
        out[:, columns] = values.view(np.uint8).reshape(count, -1)
    return out


# --------------------------------------------------------------------------- encoding


def _attribute_groups(data: np.ndarray) -> tuple:
    """``(data, tail, groups)`` of ``(count, stride)`` bytes: the checked bytes, the stream's tail and, for
    ``count > 0``, ``(lanes, mode, length, groups_per_block)``: every group's 16 zigzagged delta codes in
    stream order (block, byte, group), its shortest mode (ties to the lower) and its length in bytes."""
    data = np.ascontiguousarray(data, dtype=np.uint8)
    count, stride = data.shape
    if stride <= 0 or stride > 256 or stride % 4:
        raise ValueError(f"element size {stride}; expected a multiple of 4 up to 256 for ATTRIBUTES")
    baseline = data[0] if count else np.zeros(stride, dtype=np.uint8)
    tail = (bytes(max(0, TAIL - stride)) + baseline.tobytes())
    if not count:
        return data, tail, None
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
    return data, tail, (lanes, mode, length, groups_per_block)


def attributes_size(data: np.ndarray) -> int:
    """``len(encode_attributes(data))``, without writing the stream (a search that compares sizes)."""
    data, tail, groups = _attribute_groups(data)
    if groups is None:
        return 1 + len(tail)
    _, _, length, groups_per_block = groups
    header_bytes = (np.repeat(groups_per_block, data.shape[1]) + 3) // 4
    return 1 + int(length.sum() + header_bytes.sum()) + len(tail)


def encode_attributes(data: np.ndarray) -> bytes:
    """Encode ``(count, stride)`` bytes as an ``ATTRIBUTES`` version-0 stream (inverse of :func:`decode_attributes`).

    Each group takes the shortest of its four encodings (ties to the lower mode); the baseline is
    the first element, so its own deltas are zero. Vectorised: the length of every group is known
    from its deltas, so every header and group is written at its offset in one pass.
    """
    data, tail, groups = _attribute_groups(data)
    if groups is None:
        return bytes([ATTRIBUTES_HEADER]) + tail
    lanes, mode, length, groups_per_block = groups
    stride = data.shape[1]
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

