"""EXT_/KHR_meshopt_compression's filters, decoded exactly as meshoptimizer's WebAssembly decoder does.

:func:`unfilter` undoes ``OCTAHEDRAL``, ``QUATERNION``, ``EXPONENTIAL`` and ``COLOR`` with the
float32 arithmetic of meshoptimizer's ``vertexfilter.cpp`` as built for WebAssembly SIMD (the
``meshoptimizer`` npm package's decoder, which three.js and Babylon.js run; tested byte for byte
against it): every product, sum, quotient and square root rounded to float32 in the same order,
and results rounded the way that build rounds, by adding ``1.5 * 2**23`` and keeping the low bits
of the sum (round half to even, wrapping modulo the component's range). That differs from the
specification's formulation (and meshoptimizer's scalar build) in the last unit now and then: the
``QUATERNION`` filter reconstructs in unscaled integers (``w = sqrt(2 s^2 - x^2 - y^2 - z^2)``,
then one scale ``32767 / sqrt(2) / s``), not by scaling first.

:func:`filter_quaternions` and :func:`filter_exponential` are the encoders, ports of
``meshopt_encodeFilterQuat`` and ``meshopt_encodeFilterExp`` (same float32 steps, same words).
"""

from __future__ import annotations

import numpy as np

#: The filters of EXT_meshopt_compression, and of KHR_meshopt_compression (which adds COLOR).
EXT_FILTERS = ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL")
FILTERS = (*EXT_FILTERS, "COLOR")
#: Exponent modes of :func:`filter_exponential` (meshoptimizer's meshopt_EncodeExp* modes).
EXP_MODES = ("separate", "shared-vector", "shared-component", "clamped")

_F32 = np.float32
#: ``3 << 22``: adding it to a float32 of magnitude below 2**22 leaves its rounded integer in the low mantissa bits.
_SNAP = _F32(3 << 22)
#: ``32767.f / sqrtf(2.f)``, rounded to float32 as the C source computes it.
_QUAT_SCALE = _F32(32767) / np.sqrt(_F32(2))
#: The smallest exponent meshopt_encodeFilterExp gives a component (tiny values and zeros).
_MIN_EXP = -100


def _snap(values: np.ndarray, mask: int) -> np.ndarray:
    """``bits(values + 1.5 * 2**23) & mask``: the WebAssembly build's rounding float -> int, in float32."""
    with np.errstate(invalid="ignore", over="ignore"):
        return (values + _SNAP).view(np.uint32) & np.uint32(mask)


def _signed(values: np.ndarray, dtype) -> np.ndarray:
    return values.astype(dtype).astype(_F32)


def _fold(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Octahedral fold-over for ``z < 0``: ``x += t`` (``-t`` where x's sign bit is set), ``t = min(z, 0)``.

    The minimum is taken on the float's bits as int32, as the SIMD code does: ``t`` is ``z`` wherever
    its sign bit is set (``-0.0`` included), else ``+0``.
    """
    t = np.where(np.signbit(z), z, _F32(0))
    return x + np.where(np.signbit(x), -t, t), y + np.where(np.signbit(y), -t, t)


def _unfilter_octahedral(data: np.ndarray) -> np.ndarray:
    """8- or 16-bit ``(x, y, z, w)``: ``z' = z - |x| - |y|``, folded, normalised to ``127`` / ``32767``.

    The 8-bit z is read signed, the 16-bit z as its low 15 bits (as the SIMD build reads them); w
    is kept.
    """
    count, stride = data.shape
    if stride not in (4, 8):
        raise ValueError(f"OCTAHEDRAL filter with byteStride {stride}; expected 4 or 8")
    if stride == 4:
        values, top, mask = data.view(np.int8).reshape(count, 4), _F32(127), 0xFF
        z = _signed(values[:, 2], np.int32)
    else:
        values, top, mask = data.view("<i2").reshape(count, 4), _F32(32767), 0xFFFF
        z = (values[:, 2].astype(np.int32) & 0x7FFF).astype(_F32)
    x, y = _signed(values[:, 0], np.int32), _signed(values[:, 1], np.int32)
    z = z - (np.abs(x) + np.abs(y))
    x, y = _fold(x, y, z)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = top / np.sqrt(x * x + (y * y + z * z))
        xyz = np.stack((x * scale, y * scale, z * scale), axis=1)
    out = values.copy()
    out[:, :3] = _snap(xyz, mask).astype(np.uint8 if stride == 4 else np.dtype("<u2")).view(values.dtype)
    return out.view(np.uint8).reshape(count, stride)


def _unfilter_quaternion(data: np.ndarray) -> np.ndarray:
    """16-bit ``(a, b, c, s | index)``: the three smallest components and the fourth rebuilt, in unscaled integers.

    ``s = stored | 3`` is the integer that means ``1 / sqrt(2)``; ``w = sqrt(max(0, 2 s^2 - (a^2 +
    (b^2 + c^2))))``, then every component times ``32767 / sqrt(2) / s``; the components go to
    ``index + 1``, ``+ 2``, ``+ 3`` and w to ``index`` (mod 4).
    """
    count, stride = data.shape
    if stride != 8:
        raise ValueError(f"QUATERNION filter with byteStride {stride}; expected 8")
    values = data.view("<i2").reshape(count, 4).astype(np.int32)
    s = (values[:, 3] | 3).astype(_F32)
    x, y, z = (values[:, k].astype(_F32) for k in range(3))
    squares = s * s
    ww = (squares + squares) - (x * x + (y * y + z * z))
    w = np.sqrt(np.where(np.signbit(ww), _F32(0), ww))
    scale = _QUAT_SCALE / s
    words = _snap(np.stack((w * scale, x * scale, y * scale, z * scale), axis=1), 0xFFFF).astype(np.uint16)
    index = values[:, 3] & 3
    out = np.empty((count, 4), dtype="<u2")
    rows = np.arange(count)
    for k in range(4):
        out[rows, (index + k) & 3] = words[:, k]
    return out.view(np.uint8).reshape(count, stride)


def _unfilter_exponential(data: np.ndarray) -> np.ndarray:
    """32-bit words ``e << 24 | m`` (both signed): ``float(bits((e + 127) << 23)) * float(m)`` in float32.

    ``e = -127`` gives ``±0`` and ``e = -128`` infinities (the exponent bits wrap), as in meshoptimizer.
    """
    count, stride = data.shape
    if stride % 4:
        raise ValueError(f"EXPONENTIAL filter with byteStride {stride}; expected a multiple of 4")
    words = data.view("<i4").reshape(count, stride // 4)
    power = ((words >> 24) + 127).astype(np.uint32) << np.uint32(23)
    mantissa = ((words << 8) >> 8).astype(_F32)
    with np.errstate(invalid="ignore", over="ignore"):
        floats = (power.view(_F32) * mantissa).astype("<f4")
    return floats.view(np.uint8).reshape(count, stride)


def _unfilter_color(data: np.ndarray) -> np.ndarray:
    """The ``COLOR`` filter: K-bit YCoCg and a (K-1)-bit alpha to 8- or 16-bit unsigned normalized RGBA.

    The alpha component's highest set bit is bit K-1, so ``as = (1 << K) - 1`` is its bits smeared
    down; ``r = y + (co - cg)``, ``g = y + cg``, ``b = y - (co + cg)`` (co, cg signed), alpha
    extended by one bit (``((a << 1) & as) | (a & 1)``), each times ``INTN_MAX / as`` (float32).
    """
    count, stride = data.shape
    if stride not in (4, 8):
        raise ValueError(f"COLOR filter with byteStride {stride}; expected 4 or 8")
    unsigned, signed, top = (np.uint8, np.int8, 0xFF) if stride == 4 else (np.dtype("<u2"), np.dtype("<i2"), 0xFFFF)
    values = data.view(unsigned).reshape(count, 4).astype(np.int32)
    chroma = data.view(signed).reshape(count, 4)[:, 1:3].astype(np.int32)
    y, co, cg, alpha = values[:, 0], chroma[:, 0], chroma[:, 1], values[:, 3]
    smeared = alpha.copy()
    for shift in (1, 2, 4, 8):
        smeared |= smeared >> shift
    alpha = ((alpha << 1) & smeared) | (alpha & 1)
    with np.errstate(divide="ignore"):
        scale = _F32(top) / smeared.astype(_F32)
    rgba = np.stack((y + (co - cg), y + cg, y - (co + cg), alpha), axis=1).astype(_F32)
    with np.errstate(invalid="ignore"):
        scaled = rgba * scale[:, None]
    return _snap(scaled, top).astype(unsigned).view(np.uint8).reshape(count, stride)


_DECODERS = {"OCTAHEDRAL": _unfilter_octahedral, "QUATERNION": _unfilter_quaternion,
             "EXPONENTIAL": _unfilter_exponential, "COLOR": _unfilter_color}


def unfilter(data: np.ndarray, filter_name: str) -> np.ndarray:
    """Apply a decoding filter to ``(count, stride)`` decoded bytes; returns bytes of the same shape.

    ``OCTAHEDRAL`` (stride 4 or 8), ``QUATERNION`` (stride 8), ``EXPONENTIAL`` (stride a multiple
    of 4) and ``COLOR`` (stride 4 or 8), byte for byte as meshoptimizer's WebAssembly SIMD decoder
    (npm ``meshoptimizer`` 1.3) produces them; ``NONE`` (or None) returns ``data`` itself.

    Raises
    ------
    ValueError
        An unknown filter, or a stride the filter does not take.
    """
    if filter_name in (None, "NONE"):
        return data
    decoder = _DECODERS.get(filter_name)
    if decoder is None:
        raise ValueError(f"unknown filter {filter_name!r}; expected one of {', '.join(FILTERS)}")
    return decoder(np.ascontiguousarray(data, dtype=np.uint8))


# --------------------------------------------------------------------------- encoding


def _quantize_snorm(values: np.ndarray, bits: int) -> np.ndarray:
    """meshopt_quantizeSnorm in float32: ``int(clamp(v, -1, 1) * (2^(bits-1) - 1) ± 0.5)``, truncated."""
    half = np.where(values >= 0, _F32(0.5), _F32(-0.5))
    clamped = np.minimum(np.maximum(values, _F32(-1)), _F32(1))
    return np.trunc(clamped * _F32((1 << (bits - 1)) - 1) + half).astype(np.int32)


def filter_quaternions(quats: np.ndarray, bits: int = 16) -> np.ndarray:
    """Encode unit quaternions for the ``QUATERNION`` filter, exactly as ``meshopt_encodeFilterQuat``.

    Parameters
    ----------
    quats : array_like, shape (n, 4)
        Quaternions in glTF order ``(x, y, z, w)``, taken as float32 (as the C function takes them).
    bits : int
        Bits per stored component, 4 to 16.

    Returns
    -------
    ndarray of int16, shape (n, 4)
        ``(a, b, c, top & ~3 | index)``: the component of largest magnitude (the first of equals)
        at ``index`` is dropped, made positive by the double cover; the next three (cyclically)
        are stored as ``quantizeSnorm(q * sqrt(2) * sign, bits)``, ``top = 2^(bits-1) - 1``.

    Notes
    -----
    Error bound (unit input, ``q`` or ``-q``): the three stored components decode within
    ``d = 1 / (2 sqrt(2) top)`` of the input's, the rebuilt one (at least 1/2) within ``3 d`` to
    first order and ``6 d + 6 d^2`` at most, plus the decoder's rounding to 1/32767 each.

    Raises
    ------
    ValueError
        ``bits`` outside 4..16, a shape other than ``(n, 4)``, or non-finite values.
    """
    if not 4 <= int(bits) <= 16:
        raise ValueError(f"bits {bits}; expected 4 to 16")
    quats = np.asarray(quats, dtype=np.float64)
    if quats.ndim != 2 or quats.shape[1] != 4:
        raise ValueError(f"Expected quaternions of shape (n, 4), got {quats.shape}")
    if not np.isfinite(quats).all():
        raise ValueError("Expected finite quaternions for the QUATERNION filter, got NaN or infinity")
    q = quats.astype(_F32)
    largest = np.argmax(np.abs(q), axis=1)
    rows = np.arange(q.shape[0])
    sign = np.where(q[rows, largest] < 0, _F32(-1), _F32(1))
    out = np.empty((q.shape[0], 4), dtype=np.int16)
    for k in range(3):
        out[:, k] = _quantize_snorm(q[rows, (largest + k + 1) & 3] * np.sqrt(_F32(2)) * sign, bits)
    out[:, 3] = (((1 << (bits - 1)) - 1) & ~3) | largest
    return out


def filter_quaternions_unit(quats: np.ndarray, bits=16, budget="key"):
    """:func:`filter_quaternions`, each key's three components rounded for a decoded norm nearest 1.

    The decoder rebuilds the fourth component and rounds all four to 1/32767, so the decoded
    quaternion is ``1 ± ~2e-5`` off unit length; a viewer that does not normalise (three.js) plays
    that as world error. Among the 8 roundings (floor or ceil) of the three stored components,
    :func:`quatanim.quantize.unit_rounding` picks the one whose decoded quaternion (decoded as
    :func:`unfilter` decodes it, bit for bit with meshoptimizer) is nearest unit length, while its
    rotation stays within ``budget`` of the input's (radians, or ``"key"``: each key's own angle under
    plain rounding, the default; ``"track"``: the worst over the keys). Same input, output and errors
    as :func:`filter_quaternions`; ``bits`` may be a sequence of depths (a list of arrays is returned,
    all rounded in one pass).
    """
    from ...quantize import unit_rounding

    depths = [int(bits)] if np.ndim(bits) == 0 else [int(b) for b in bits]
    plains = [filter_quaternions(quats, depth) for depth in depths]  # validates; fourth words (top | index) kept
    q = np.asarray(quats, dtype=np.float64).astype(_F32)
    largest = plains[0][:, 3].astype(np.int64) & 3
    rows = np.arange(q.shape[0])
    sign = np.where(q[rows, largest] < 0, _F32(-1), _F32(1))
    unit = np.stack([np.minimum(np.maximum(q[rows, (largest + k + 1) & 3] * np.sqrt(_F32(2)) * sign, _F32(-1)),
                                _F32(1)) for k in range(3)], axis=1)
    tops = np.repeat(np.array([(1 << (d - 1)) - 1 for d in depths], dtype=np.float64), q.shape[0])[:, None]
    scaled = np.concatenate([(unit * _F32((1 << (d - 1)) - 1)).astype(np.float64) for d in depths])
    words = np.repeat(np.concatenate([plain[:, 3] for plain in plains]), 9)  # 9 roundings tried per key
    limits = np.repeat(tops, 9, axis=0)
    exact = q.astype(np.float64)
    exact = np.tile(exact / np.linalg.norm(exact, axis=1, keepdims=True), (len(depths), 1))

    def decode(ints: np.ndarray) -> np.ndarray:
        stored = np.empty((ints.shape[0], 4), dtype=np.int16)
        stored[:, :3] = np.clip(ints, -limits, limits)
        stored[:, 3] = words
        return unfilter(stored.view(np.uint8).reshape(-1, 8), "QUATERNION").view("<i2").astype(np.float64) / 32767.0

    if isinstance(budget, str) and budget == "track" and len(depths) > 1:
        return [filter_quaternions_unit(quats, depth, budget) for depth in depths]
    ints = np.clip(unit_rounding(scaled, decode, exact, budget), -tops, tops).astype(np.int16)
    found = []
    for i, plain in enumerate(plains):
        out = plain.copy()
        out[:, :3] = ints[i * q.shape[0]:(i + 1) * q.shape[0]]
        found.append(out)
    return found[0] if np.ndim(bits) == 0 else found


def _exponents(values: np.ndarray) -> np.ndarray:
    """meshoptimizer's optlog2: the float32 exponent field minus 126 (zeros and denormals: -126)."""
    return ((values.view(np.uint32) >> np.uint32(23)) & np.uint32(0xFF)).astype(np.int32) - 126


def filter_exponential(values: np.ndarray, bits: int, mode: str = "shared-component") -> np.ndarray:
    """Encode floats for the ``EXPONENTIAL`` filter, exactly as ``meshopt_encodeFilterExp``.

    Each component ``v`` becomes a word ``e << 24 | (m & 0xffffff)`` that the filter decodes to
    ``m * 2^e``: ``m = int(v * 2^-e ± 0.5)`` (truncated, at most ``2^23 - 1``), a ``bits``-bit
    signed mantissa, and ``e = E - (bits - 1)`` for a per-component exponent ``E`` at least
    ``frexp``'s exponent of ``v``, chosen by ``mode``:

    - ``"separate"``: each value's own (the best precision); a zero keeps the previous row's;
    - ``"shared-vector"``: the largest of each row (element);
    - ``"shared-component"``: the largest of each column over all rows (the default: one
      exponent per column compresses best, and suits translations and scales of one track);
    - ``"clamped"``: each value's own, but at least 0 (values below 1 get an absolute step).

    ``E`` is never below -100 (meshoptimizer's floor), and must stay at most ``125 + bits`` (values
    below ``2^(125 + bits)``, so any float32 from 3 bits up), where meshoptimizer's exponent byte
    would wrap.

    Parameters
    ----------
    values : array_like, shape (n, k)
        ``k`` components per element (byteStride ``4 k``, ``k`` at most 64), taken as float32.
    bits : int
        Mantissa bits, 1 to 24.
    mode : {"separate", "shared-vector", "shared-component", "clamped"}

    Returns
    -------
    ndarray of int32, shape (n, k)

    Notes
    -----
    Error bound: every decoded component is within half a step of its exponent of the float32
    input, ``|m * 2^e - v| <= 2^(e - 1) = 2^(E - bits)``, so relative to the largest value that
    shares ``E``, ``2^-bits`` of ``2^E`` (for float64 input add float32's own rounding, ``2^-24``
    relative).

    Raises
    ------
    ValueError
        ``bits`` outside 1..24, an unknown mode, a shape other than ``(n, k)`` with ``1 <= k <= 64``,
        non-finite values, or values too large for ``bits`` (above).
    """
    bits = int(bits)
    if not 1 <= bits <= 24:
        raise ValueError(f"bits {bits}; expected 1 to 24")
    if mode not in EXP_MODES:
        raise ValueError(f"exponent mode {mode!r}; expected one of {', '.join(EXP_MODES)}")
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or not 1 <= values.shape[1] <= 64:
        raise ValueError(f"Expected values of shape (n, k) with k from 1 to 64, got {values.shape}")
    if not np.isfinite(values).all():
        raise ValueError("Expected finite values for the EXPONENTIAL filter, got NaN or infinity")
    with np.errstate(over="ignore"):
        v = values.astype(_F32)
    if not np.isfinite(v).all():
        raise ValueError("Expected values within float32's range for the EXPONENTIAL filter")
    e = _exponents(v)
    if mode == "shared-component":
        exponent = np.broadcast_to(np.maximum(e.max(axis=0, initial=_MIN_EXP), _MIN_EXP), v.shape)
    elif mode == "shared-vector":
        exponent = np.broadcast_to(np.maximum(e.max(axis=1, initial=_MIN_EXP), _MIN_EXP)[:, None], v.shape)
    elif mode == "clamped":
        exponent = np.maximum(e, 0)
    else:  # separate: zeros inherit the previous row's exponent (0 before the first non-zero)
        own = np.maximum(e, _MIN_EXP)
        rows = np.where(v != 0, np.arange(v.shape[0])[:, None], -1)
        last = np.maximum.accumulate(rows, axis=0)
        exponent = np.where(last >= 0, np.take_along_axis(own, np.maximum(last, 0), axis=0), 0)
    if exponent.size and exponent.max() > 125 + bits:
        raise ValueError(f"values of magnitude 2^{125 + bits} and above cannot take {bits}-bit mantissas: the "
                         "exponent would not fit its byte (meshopt_encodeFilterExp writes 0 or NaN for them); "
                         "expected smaller values or more bits")
    exponent = exponent - (bits - 1)
    scale = ((127 - exponent).astype(np.uint32) << np.uint32(23)).view(_F32)  # optexp2(-exp)
    half = np.where(v >= 0, _F32(0.5), _F32(-0.5))
    mantissa = np.minimum(np.trunc(v * scale + half).astype(np.int64), (1 << 23) - 1)
    words = (mantissa & 0xFFFFFF) | ((exponent.astype(np.int64) & 0xFF) << 24)
    return words.astype(np.uint32).view(np.int32)
