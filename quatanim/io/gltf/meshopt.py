"""EXT_meshopt_compression's and KHR_meshopt_compression's attribute codec and filters, in NumPy.

:func:`decode_attributes` undoes mode 0 (``ATTRIBUTES``) in both bitstream versions: 0 (header
``0xa0``, EXT_meshopt_compression's, which KHR_meshopt_compression also allows) and 1 (header
``0xa1``, KHR_meshopt_compression's); :func:`unfilter` the ``NONE``, ``OCTAHEDRAL``, ``QUATERNION``,
``EXPONENTIAL`` and ``COLOR`` filters, as the KHR extension's specification (Appendix A and B)
defines them; :func:`encode_attributes` and :func:`filter_quaternions` are the reverse (version 0),
for ``--compress meshopt``.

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

#: Header byte of attribute bitstream version 0 (EXT_meshopt_compression); version v is ``0xa0 | v``.
ATTRIBUTES_HEADER = 0xA0
#: Elements per group, and the smallest tail (baseline element, and version 1's channel modes, padded to it).
GROUP = 16
TAIL = 32
TAIL_V1 = 24
#: The filters of EXT_meshopt_compression, and of KHR_meshopt_compression (which adds COLOR).
EXT_FILTERS = ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL")
FILTERS = (*EXT_FILTERS, "COLOR")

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
    """Version 1's channel mode bytes, checked: 0 (bytes), 1 (16-bit) or 2 with a rotation in the high bits."""
    mode = tail & 0x0F
    bad = np.flatnonzero((mode > 2) | ((mode < 2) & (tail >> 4 != 0)))
    if bad.size:
        channel = int(bad[0])
        raise ValueError(f"channel mode byte 0x{int(tail[channel]):02x} for bytes {4 * channel}..{4 * channel + 3}; "
                         "expected 0x00 (byte deltas), 0x01 (2-byte deltas) or 0xR2 (4-byte XOR deltas "
                         "rotated by R)")
    return tail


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
        channels = np.flatnonzero((modes & 0x0F) == mode)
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


def unfilter(data: np.ndarray, filter_name: str) -> np.ndarray:
    """Apply a decoding filter to ``(count, stride)`` decoded bytes; returns bytes of the same shape.

    ``OCTAHEDRAL`` (stride 4 or 8), ``QUATERNION`` (stride 8), ``EXPONENTIAL``
    (stride a multiple of 4) and ``COLOR`` (stride 4 or 8) as in Appendix B,
    computed in float32; results are rounded half away from zero.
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
    if filter_name == "COLOR":
        return _unfilter_color(data)
    raise ValueError(f"unknown filter {filter_name!r}; expected one of {', '.join(FILTERS)}")


def _unfilter_color(data: np.ndarray) -> np.ndarray:
    """The ``COLOR`` filter: K-bit YCoCg and a (K-1)-bit alpha to 8- or 16-bit unsigned normalized RGBA.

    The alpha component's highest set bit is bit K-1, so ``as = (1 << K) - 1`` is its bits smeared
    down; ``r = y + co - cg``, ``g = y + cg``, ``b = y - co - cg`` (co, cg signed), alpha extended by
    one bit (``((a << 1) & as) | (a & 1)``), each scaled by ``INTN_MAX / as``.
    """
    count, stride = data.shape
    if stride not in (4, 8):
        raise ValueError(f"COLOR filter with byteStride {stride}; expected 4 or 8")
    unsigned, signed, top = (np.uint8, np.int8, 255) if stride == 4 else (np.dtype("<u2"), np.dtype("<i2"), 65535)
    values = data.view(unsigned).reshape(count, 4).astype(np.int64)
    chroma = data.view(signed).reshape(count, 4)[:, 1:3].astype(np.int64)
    y, co, cg, alpha = values[:, 0], chroma[:, 0], chroma[:, 1], values[:, 3]
    scale = alpha.copy()
    for shift in (1, 2, 4, 8):
        scale |= scale >> shift
    alpha = ((alpha << 1) & scale) | (alpha & 1)
    rgba = np.stack((y + co - cg, y + cg, y - co - cg, alpha), axis=1).astype(np.float32)
    with np.errstate(divide="ignore"):
        factor = np.where(scale > 0, np.float32(top) / scale.astype(np.float32), np.float32(0.0))
    out = _round(rgba * factor[:, None].astype(np.float32)) & top  # stored modulo 2^N, as C's cast does
    return out.astype(unsigned).view(np.uint8).reshape(count, stride)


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


def exponential_words(values: np.ndarray, exponents) -> tuple[np.ndarray, np.ndarray]:
    """Encode ``(n, k)`` values for the ``EXPONENTIAL`` filter with a given exponent per component.

    The filter stores each component as a 32-bit word, a signed 8-bit exponent ``e``
    above a signed 24-bit mantissa ``m``, and decodes it to ``m · 2^e`` (exactly, in
    float32). With the exponent of each component fixed over all elements (as
    meshoptimizer's encoder does in its shared-component mode), ``m = round(v / 2^e)``
    is off by at most ``2^(e-1)`` per component, and equal mantissas in a row leave the
    attribute codec nothing to store.

    Parameters
    ----------
    values : array_like, shape (n, k)
    exponents : array_like of int, shape (k,) or scalar
        Each at least what keeps ``|m| < 2^23``.

    Returns
    -------
    (words, decoded)
        ``words`` int32 ``(n, k)`` (little-endian when stored), ``decoded`` float64 ``(n, k)``: what a
        decoder gives.
    """
    values = np.asarray(values, dtype=np.float64)
    exponents = np.broadcast_to(np.asarray(exponents, dtype=np.int64), values.shape[1:])
    if np.any(exponents < -128) or np.any(exponents > 127):
        raise ValueError("exponents must be within -128..127")
    mantissas = np.rint(np.ldexp(values, -exponents)).astype(np.int64)
    if np.any(np.abs(mantissas) >= 1 << 23):
        raise ValueError("a mantissa does not fit in 24 bits; expected a larger exponent")
    words = ((exponents << 24) | (mantissas & 0xFFFFFF)).astype(np.int64)
    words = ((words + (1 << 31)) % (1 << 32) - (1 << 31)).astype(np.int32)
    return words, np.ldexp(mantissas.astype(np.float64), exponents)
