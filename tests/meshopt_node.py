"""meshoptimizer's own codec, the ``meshoptimizer`` npm package pinned in ``tests/validator``, for tests.

The reference for quatanim's meshopt decoder: :func:`decode_views` runs
``MeshoptDecoder.decodeGltfBuffer`` (the WebAssembly decoder three.js and Babylon.js run; node
has WebAssembly SIMD, so its SIMD build) on many buffer views in one ``node`` process;
:func:`decode_gltf` finds and decodes every EXT_/KHR_meshopt_compression view of a file, parsing
the file itself (json and struct, not quatanim's reader). :func:`encode_filters` and
:func:`encode_views` run the same package's ``MeshoptEncoder`` (meshopt_encodeFilter* and the
vertex codec), the reference for quatanim's encoder.

``make test`` installs the package with ``npm ci``. When node or the package is missing, every
function here skips the calling test locally with the reason and fails it under CI (``CI`` set),
as :func:`gltf_validator.require_validator` does: the reference tests never skip in CI.

    decoded, = decode_views([{"source": data, "count": 40, "stride": 8, "mode": "ATTRIBUTES",
                              "filter": "QUATERNION"}])   # 320 bytes
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import struct
import subprocess
import urllib.parse

import numpy as np

from gltf_validator import VALIDATOR_DIR, skip_or_fail

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "meshopt_node.js")
PACKAGE = os.path.join(VALIDATOR_DIR, "node_modules", "meshoptimizer", "package.json")
MODES = ("ATTRIBUTES", "TRIANGLES", "INDICES")
FILTERS = ("NONE", "OCTAHEDRAL", "QUATERNION", "EXPONENTIAL", "COLOR")
EXP_MODES = {"separate": "Separate", "shared-vector": "SharedVector", "shared-component": "SharedComponent",
             "clamped": "Clamped"}
EXTENSIONS = ("KHR_meshopt_compression", "EXT_meshopt_compression")


class ReferenceDecodeError(ValueError):
    """meshoptimizer refused a view (``Malformed buffer data: N``, or an argument it asserts on)."""


def missing_reason() -> str | None:
    """Why the reference cannot run here, or None when it can."""
    if shutil.which("node") is None:
        return "node is not installed (needed for meshoptimizer's reference decoder)"
    if not os.path.exists(PACKAGE):
        return "the meshoptimizer npm package is not installed; run `make test` (npm ci in tests/validator)"
    return None


def require_reference() -> None:
    """Skip (locally) or fail (in CI) the calling test when node or the npm package is missing."""
    skip_or_fail(missing_reason(), "meshoptimizer's reference decoder")


def _run(op: str, items: list[dict], inputs: list[bytes], scalar: bool = False) -> tuple[dict, list]:
    """One node process for ``items``: (response header, per item output bytes or ReferenceDecodeError)."""
    require_reference()
    header = {"op": op, "scalar": scalar, "items": [{**item, "length": len(data)} for item, data in zip(items, inputs)]}
    request = json.dumps(header).encode() + b"\n" + b"".join(inputs)
    done = subprocess.run(["node", SCRIPT], input=request, capture_output=True, timeout=600)
    if done.returncode != 0:
        raise RuntimeError(f"meshoptimizer's reference (node {SCRIPT}) failed with status {done.returncode}: "
                           f"{done.stderr.decode(errors='replace')}")
    newline = done.stdout.index(b"\n")
    response = json.loads(done.stdout[:newline])
    offset, outputs = newline + 1, []
    for index, result in enumerate(response["items"]):
        if "error" in result:
            outputs.append(ReferenceDecodeError(f"item {index}: {result['error']}"))
            continue
        outputs.append(done.stdout[offset:offset + result["length"]])
        offset += result["length"]
    return response, outputs


def _finish(outputs: list, errors: str) -> list:
    if errors == "raise":
        for output in outputs:
            if isinstance(output, Exception):
                raise output
    return outputs


def _check_view(index: int, count: int, stride: int, mode: str, filter_name: str) -> None:
    """The argument rules meshoptimizer asserts on (its release build would not check them)."""
    where = f"request {index}"
    if mode not in MODES:
        raise ValueError(f"{where}: mode {mode!r}; expected one of {', '.join(MODES)}")
    if filter_name not in FILTERS:
        raise ValueError(f"{where}: filter {filter_name!r}; expected one of {', '.join(FILTERS)}")
    if count < 0:
        raise ValueError(f"{where}: count {count}; expected at least 0")
    if mode == "ATTRIBUTES" and not (0 < stride <= 256 and stride % 4 == 0):
        raise ValueError(f"{where}: stride {stride}; expected a multiple of 4 up to 256 for ATTRIBUTES")
    if mode != "ATTRIBUTES" and (stride not in (2, 4) or filter_name != "NONE"):
        raise ValueError(f"{where}: {mode} takes stride 2 or 4 and filter NONE, got {stride} and {filter_name}")
    if mode == "TRIANGLES" and count % 3:
        raise ValueError(f"{where}: TRIANGLES count {count}; expected a multiple of 3")
    strides = {"OCTAHEDRAL": (4, 8), "QUATERNION": (8,), "COLOR": (4, 8)}.get(filter_name)
    if (strides and stride not in strides) or (filter_name == "EXPONENTIAL" and stride % 4):
        raise ValueError(f"{where}: filter {filter_name} with stride {stride}")


def decode_views(requests: list[dict], errors: str = "raise", scalar: bool = False) -> list:
    """Decode buffer views with ``MeshoptDecoder.decodeGltfBuffer`` (meshoptimizer's npm package), in one node process.

    Parameters
    ----------
    requests : list of dict
        ``{"source": bytes, "count": int, "stride": int, "mode": "ATTRIBUTES" | "TRIANGLES" | "INDICES",
        "filter": "NONE" | "OCTAHEDRAL" | "QUATERNION" | "EXPONENTIAL" | "COLOR"}`` (``filter``
        optional, NONE): the extension object's fields and the compressed bytes.
    errors : {"raise", "return"}
        What a view meshoptimizer refuses gives: a :class:`ReferenceDecodeError` raised, or one in
        its place in the list.
    scalar : bool
        Decode with the package's WebAssembly build without SIMD (what runs where WebAssembly SIMD is
        missing) instead of the SIMD build node and browsers run.

    Returns
    -------
    list of bytes
        ``count * stride`` decoded bytes per request, in order.
    """
    items, inputs = [], []
    for index, request in enumerate(requests):
        count, stride = int(request["count"]), int(request["stride"])
        mode, filter_name = request.get("mode", "ATTRIBUTES"), request.get("filter") or "NONE"
        _check_view(index, count, stride, mode, filter_name)
        items.append({"count": count, "stride": stride, "mode": mode, "filter": filter_name})
        inputs.append(bytes(request["source"]))
    if not items:
        return []
    return _finish(_run("decode", items, inputs, scalar)[1], errors)


def reference_info() -> dict:
    """``{"version": the npm package's version, "simd": whether its SIMD decoder runs here}``."""
    response, _ = _run("decode", [], [])
    return {"version": response["version"], "simd": response["simd"]}


def encode_filters(requests: list[dict]) -> list[bytes]:
    """Encode values with ``MeshoptEncoder.encodeFilter*`` (meshopt_encodeFilterOct/Quat/Exp/Color), in one process.

    Each request: ``{"filter": "OCTAHEDRAL" | "QUATERNION" | "EXPONENTIAL" | "COLOR", "values": (n, k)
    array (k = 4, or stride / 4 for EXPONENTIAL; taken as float32), "stride": int, "bits": int,
    "mode": "separate" | "shared-vector" | "shared-component" | "clamped"}`` (``mode`` for
    EXPONENTIAL only, default meshoptimizer's SharedVector). Returns ``n * stride`` bytes each.
    """
    items, inputs = [], []
    for request in requests:
        values = np.ascontiguousarray(request["values"], dtype="<f4")
        item = {"filter": request["filter"], "count": int(values.shape[0]), "stride": int(request["stride"]),
                "bits": int(request["bits"])}
        if request.get("mode") is not None:
            item["mode"] = EXP_MODES[request["mode"]]
        items.append(item)
        inputs.append(values.tobytes())
    return _finish(_run("encode_filter", items, inputs)[1], "raise")


def encode_views(requests: list[dict]) -> list[bytes]:
    """Compress elements with ``MeshoptEncoder`` (``{"data": (count, stride) uint8, "mode", "version", "level"}``)."""
    items, inputs = [], []
    for request in requests:
        data = np.ascontiguousarray(request["data"], dtype=np.uint8)
        items.append({"count": int(data.shape[0]), "stride": int(data.shape[1]),
                      "mode": request.get("mode", "ATTRIBUTES"), "version": int(request.get("version", 0)),
                      "level": int(request.get("level", 2))})
        inputs.append(data.tobytes())
    return _finish(_run("encode", items, inputs)[1], "raise")


# --------------------------------------------------------------------------- whole files


def _read_gltf(path: str) -> tuple[dict, bytes | None]:
    """The JSON document and the GLB binary chunk (None for .gltf), parsed from the file's bytes."""
    with open(path, "rb") as handle:
        data = handle.read()
    if data[:4] != b"glTF":
        return json.loads(data), None
    _, _, length = struct.unpack_from("<4sII", data, 0)
    document, binary, offset = None, None, 12
    while offset + 8 <= length:
        chunk_length, chunk_type = struct.unpack_from("<II", data, offset)
        chunk = data[offset + 8:offset + 8 + chunk_length]
        if chunk_type == 0x4E4F534A:  # JSON
            document = json.loads(chunk)
        elif chunk_type == 0x004E4942 and binary is None:  # BIN
            binary = chunk
        offset += 8 + chunk_length
    return document, binary


def _buffer_bytes(path: str, document: dict, binary: bytes | None, index: int) -> bytes:
    buffer = document["buffers"][index]
    uri = buffer.get("uri")
    if uri is None:
        if binary is None:
            raise ValueError(f"{path}: buffers[{index}] has no uri and the file has no GLB binary chunk")
        return binary
    if uri.startswith("data:"):
        return base64.b64decode(uri.split(",", 1)[1])
    with open(os.path.join(os.path.dirname(os.path.abspath(path)), urllib.parse.unquote(uri)), "rb") as handle:
        return handle.read()


def compressed_views(path: str) -> dict[int, dict]:
    """Every EXT_/KHR_meshopt_compression buffer view of a .gltf/.glb as a :func:`decode_views` request.

    ``{bufferView index: {"source", "count", "stride", "mode", "filter"}}``, read from the file with
    json and struct (GLB chunks, external ``.bin`` files and data URIs), not with quatanim's reader.
    """
    document, binary = _read_gltf(path)
    requests, buffers = {}, {}
    for index, view in enumerate(document.get("bufferViews", [])):
        extension = next((view["extensions"][name] for name in EXTENSIONS if name in view.get("extensions", {})), None)
        if extension is None:
            continue
        buffer = extension["buffer"]
        if buffer not in buffers:
            buffers[buffer] = _buffer_bytes(path, document, binary, buffer)
        start = extension.get("byteOffset", 0)
        requests[index] = {"source": buffers[buffer][start:start + extension["byteLength"]],
                           "count": extension["count"], "stride": extension["byteStride"],
                           "mode": extension["mode"], "filter": extension.get("filter", "NONE")}
    return requests


def decode_gltf(path: str, scalar: bool = False) -> dict[int, bytes]:
    """Every EXT_/KHR_meshopt_compression buffer view of a .gltf/.glb, decoded by meshoptimizer.

    Returns ``{bufferView index: decoded bytes}`` (``count * byteStride`` bytes each, as the
    extension says; the view's own ``byteLength`` may be larger, gltfpack pads to 4 bytes). The
    file is parsed here (:func:`compressed_views`), not with quatanim's reader.
    """
    requests = compressed_views(path)
    return dict(zip(requests, decode_views(list(requests.values()), scalar=scalar)))
