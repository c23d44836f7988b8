"""Lint keyframe orientations: problems a pipeline should stop on, with their location.

:func:`check_asset` looks at every track of an :class:`~quatanim.track.Asset`
and returns a list of :class:`Finding`; :func:`check_file` reads a file first
and also reports what the reader could only refuse or warn about. Nothing is
changed, nothing is printed. (``check`` sits above ``io`` in the import
order: it reads files; ``cli/check.py`` is its command.)

Findings and their severity
---------------------------
``error`` findings make ``quatanim check`` exit 1; ``warning`` findings do
too under ``--strict``. Errors are what makes a file invalid or makes
conforming players disagree; warnings are what is valid but risky for tools.

==================== ======== ================================================
code                 severity what
==================== ======== ================================================
TIMES_NOT_INCREASING error    key times that do not strictly increase (the
                              reader refuses the file; reported, then stop)
NON_UNIT             error    rotation keys with ``| |q| - 1 | >`` :data:`UNIT_TOLERANCE`
                              (the Khronos validator's limit)
NODE_ROTATION_NON_UNIT error  a glTF node's own ``rotation`` off unit length
LARGE_STEP           error    consecutive keys ``max_step`` or more apart
                              (default 180°: which way to turn is then decided
                              by rounding, so slerp and viewers may differ)
CUBIC_OFF_SPHERE     error    a CUBICSPLINE rotation curve whose un-normalised
                              value strays from the unit sphere by more than
                              :data:`CUBIC_TOLERANCE` between keys
ANIMATED_NODE_MATRIX error    an animated glTF node that also has ``matrix``
                              (glTF forbids it: players ignore one of them)
CUBIC_TOO_FEW_KEYS   error    a CUBICSPLINE glTF sampler with fewer than two keys
                              (validator: ``..._INPUT_ACCESSOR_TOO_FEW_ELEMENTS``)
SAMPLER_COUNT        error    a glTF sampler whose output count is not its key
                              count (x 3 for CUBICSPLINE, x targets for weights)
SAMPLER_INPUT_BOUNDS error    a glTF sampler input accessor without ``min`` and
                              ``max``, which glTF requires
ACCESSOR_FORMAT      error    a sampler accessor whose type or component type
                              glTF does not allow for the input or the path
                              (e.g. a rotation in unnormalized SHORT)
HEMISPHERE_FLIP      warning  consecutive stored keys with a negative dot
                              product: viewers take the short way, tools that
                              interpolate the stored values the long way
GIMBAL_LOCK          warning  Euler input (BVH channels) whose middle angle is
                              within :data:`GIMBAL_MARGIN` of its singular value
<reader warning>     warning  a warning of the reader (``RENORMALIZED``,
                              ``IGNORED_DATA``, …), with its own location
==================== ======== ================================================

One finding is made per track and problem, located at the first offending key;
``keys`` lists every offending key index and the message counts them.

Locations are ``file:line`` where the reader recorded lines per key
(``Track.meta["rows"]``: BVH, and CSV where available), else the track's
``where`` (a glTF path such as ``animations[0].channels[2]``) followed by
``key k (t=… s)``.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .choices import COMMAND_DEFAULTS
from .errors import InputError, QuatanimWarning
from .quat import angle
from .track import Asset, Track

#: ``| |q| - 1 |`` above this is not unit length: the Khronos glTF-Validator's
#: ``unitLengthThresholdVec4`` (``lib/src/errors.dart``; "slightly greater than the
#: maximum error from signed 8-bit quantization"), compared as the validator does,
#: on the norm ``sqrt(w² + x² + y² + z²)``, for node rotations (``ROTATION_NON_UNIT``)
#: and rotation sampler outputs (``ACCESSOR_ANIMATION_SAMPLER_OUTPUT_NON_NORMALIZED_QUATERNION``).
UNIT_TOLERANCE = 0.00769

#: Steps within this (radians) below ``max_step`` count as reaching it: a half turn
#: stored in float32 comes out a few 1e-7 rad short of π, and the direction of
#: travel of such a step is decided by that rounding.
STEP_ROUNDING = 1e-5

#: Largest tolerated ``| |p(t)| - 1 |`` of a CUBICSPLINE rotation curve between keys.
#: Players normalise the Hermite value, so small excursions are harmless; beyond 10 %
#: the tangents are not those of a rotation curve (e.g. not scaled by the key
#: interval) and the normalised motion differs from what was authored.
CUBIC_TOLERANCE = 0.1

#: Samples per key interval when measuring a CUBICSPLINE curve's distance from the sphere.
CUBIC_SAMPLES = 32

#: An Euler middle angle within this (radians, 1°) of its singular value (±90° for
#: Tait-Bryan sequences, 0° or 180° for proper Euler ones) is near gimbal lock: the
#: first and third angles there change up to 1/sin(1°) ≈ 57 times faster than the rotation.
GIMBAL_MARGIN = math.radians(1.0)

#: Defaults of :func:`check_asset`, reused by ``quatanim check``.
DEFAULTS = {"max_step": COMMAND_DEFAULTS["check"]["max_step"], "cubic_tolerance": CUBIC_TOLERANCE, "gimbal_margin": GIMBAL_MARGIN}

#: Severity of each finding code; reader warnings are ``warning``.
SEVERITIES = {
    "TIMES_NOT_INCREASING": "error",
    "NON_UNIT": "error",
    "NODE_ROTATION_NON_UNIT": "error",
    "LARGE_STEP": "error",
    "CUBIC_OFF_SPHERE": "error",
    "ANIMATED_NODE_MATRIX": "error",
    "CUBIC_TOO_FEW_KEYS": "error",
    "SAMPLER_COUNT": "error",
    "SAMPLER_INPUT_BOUNDS": "error",
    "ACCESSOR_FORMAT": "error",
    "HEMISPHERE_FLIP": "warning",
    "GIMBAL_LOCK": "warning",
}


@dataclass(frozen=True)
class Finding:
    """One problem found by :func:`check_asset`.

    Attributes
    ----------
    location : str
        ``file:line``, or a glTF path with the key: ``animations[0].channels[2] key 4 (t=0.133 s)``.
    code : str
        A key of :data:`SEVERITIES`, or a reader warning's code.
    message : str
        What is wrong and what was expected.
    severity : {"error", "warning"}
    keys : tuple of int
        Every offending key index of the track (empty when not about keys).
    """

    location: str
    code: str
    message: str
    severity: str
    keys: tuple[int, ...] = field(default=())

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"location": self.location, "code": self.code, "severity": self.severity,
                "message": self.message, "keys": list(self.keys)}

    def __str__(self) -> str:
        return f"{self.location}: {self.severity} {self.code}: {self.message}"


def failed(findings: Iterable[Finding], strict: bool = False) -> bool:
    """True when ``findings`` hold an error (or, with ``strict``, any finding)."""
    return any(strict or finding.severity == "error" for finding in findings)


def check_file(path: str, fmt: str | None = None, *, progress: Callable | None = None, columns=None,
               frame_rate: float | None = None, **limits) -> list[Finding]:
    """Read ``path`` and check it; see :func:`check_asset` for ``limits``.

    ``columns`` and ``frame_rate`` are the CSV reader's (:func:`quatanim.io.csv.read`).

    Reader warnings become ``warning`` findings (instead of being printed).
    A reader's refusal of key times that do not strictly increase becomes a
    ``TIMES_NOT_INCREASING`` finding at the reader's location and nothing else
    is checked (the file cannot be read further). Any other reader error is
    raised as usual.
    """
    from .io import load

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", QuatanimWarning)
        try:
            asset = load(path, fmt, columns=columns, frame_rate=frame_rate)
        except InputError as error:
            structural = _sampler_findings_of_file(path, fmt)
            if structural:  # what the validator rejects, found in the JSON: report it instead
                return structural
            if "increasing" not in error.reason:
                raise
            return [Finding(error.where or str(path), "TIMES_NOT_INCREASING", error.reason, "error")]
    findings = [_from_warning(record.message, path) for record in caught if issubclass(record.category, QuatanimWarning)]
    for record in caught:
        if not issubclass(record.category, QuatanimWarning):
            warnings.warn_explicit(record.message, record.category, record.filename, record.lineno)
    return findings + check_asset(asset, progress=progress, **limits)


def check_asset(
    asset: Asset,
    max_step: float = DEFAULTS["max_step"],
    cubic_tolerance: float = DEFAULTS["cubic_tolerance"],
    gimbal_margin: float = DEFAULTS["gimbal_margin"],
    *,
    progress: Callable[[Sequence[Track]], Iterable[Track]] | None = None,
) -> list[Finding]:
    """Check every rotation track of ``asset``.

    Parameters
    ----------
    asset : Asset
    max_step : float
        Radians, > 0. Consecutive keys whose rotation differs by this or more
        (within :data:`STEP_ROUNDING`) are a ``LARGE_STEP``. The angle is the
        geodesic one, ``2 atan2(|vec(p* q)|, |w(p* q)|)`` in ``[0, π]``, so the
        default ``π`` reports half turns, whose direction is a coin toss.
    cubic_tolerance : float
        Largest ``| |p(t)| - 1 |`` of a CUBICSPLINE rotation curve.
    gimbal_margin : float
        Radians; see :data:`GIMBAL_MARGIN`.
    progress : callable, optional
        Wraps the sequence of tracks for iteration (a CLI progress bar).

    Returns
    -------
    list of Finding
        In track order, then node findings (glTF); empty when all is well.

    Examples
    --------
    A half turn between two keys is reported, with the key and time:

    >>> from quatanim.track import Asset, Clip, Track
    >>> track = Track("hip", "rotation", [0, 1], [[1, 0, 0, 0], [0, 0, 0, 1]], where="walk.csv")
    >>> [f.code for f in check_asset(Asset([Clip("walk", [track])], "walk.csv", "csv"))]
    ['LARGE_STEP']
    """
    if not (math.isfinite(max_step) and max_step > 0):
        raise InputError(f"expected `max_step` to be a finite angle > 0 (radians), got {max_step!r}")
    tracks = [track for clip in asset.clips for track in clip.tracks if track.path == "rotation"]
    findings: list[Finding] = []
    for track in progress(tracks) if progress is not None else tracks:
        findings += _check_rotation_track(track, max_step, cubic_tolerance, gimbal_margin)
    findings += _check_gltf_nodes(asset)
    document = getattr(asset.source, "json", None)
    if asset.format in ("gltf", "glb") and isinstance(document, dict):
        findings += gltf_sampler_findings(document)
    return findings


# --------------------------------------------------------------------------- per track


def _location(track: Track, key: int) -> str:
    rows = track.meta.get("rows")
    where = track.where or track.target
    if rows is not None and len(rows) == track.times.size:
        file = where.rsplit(":", 1)[0] if re.search(r":\d+$", where) else where
        return f"{file}:{int(rows[key])}"
    return f"{where} key {key} (t={track.times[key]:.6g} s)"


def _keys_text(keys: np.ndarray, track: Track) -> str:
    shown = ", ".join(f"{int(k)} at {track.times[k]:.6g} s" for k in keys[:3])
    more = f" and {keys.size - 3} more" if keys.size > 3 else ""
    return f"key{'s' if keys.size > 1 else ''} {shown}{more}"


def _finding(track: Track, code: str, keys: np.ndarray, message: str) -> Finding:
    keys = np.asarray(keys, dtype=np.int64)
    label = f"{track.target!r} {track.path}"
    return Finding(_location(track, int(keys[0])), code, f"{label}: {message}", SEVERITIES[code],
                   tuple(int(k) for k in keys))


def _check_rotation_track(track: Track, max_step: float, cubic_tolerance: float, gimbal_margin: float) -> list[Finding]:
    findings = []
    quats = track.values
    norms = np.sqrt(np.sum(quats * quats, axis=-1))
    raw = track.meta.get("norms")
    if raw is not None and len(raw) == quats.shape[0]:
        norms = np.asarray(raw, dtype=np.float64)
    deviation = np.abs(norms - 1.0)
    off = np.flatnonzero(deviation > UNIT_TOLERANCE)
    if off.size:
        worst = int(np.argmax(deviation))
        findings.append(_finding(track, "NON_UNIT", off, (
            f"{off.size} of {quats.shape[0]} keys are not unit length ({_keys_text(off, track)}; largest "
            f"| |q| - 1 | = {deviation[worst]:.3g} at key {worst}); expected | |q| - 1 | <= {UNIT_TOLERANCE:g}, "
            "the Khronos validator's limit")))

    if quats.shape[0] >= 2:
        previous, following = quats[:-1], quats[1:]
        steps = angle(previous, following)
        large = np.flatnonzero(steps >= max_step - STEP_ROUNDING)
        if large.size:
            findings.append(_finding(track, "LARGE_STEP", large, (
                f"{large.size} step{'s' if large.size > 1 else ''} of {math.degrees(max_step):g}° or more, from "
                f"{_keys_text(large, track)} to the next key (largest {np.degrees(steps[large].max()):.6g}°); "
                f"expected consecutive keys less than {math.degrees(max_step):g}° apart (slerp and viewers may "
                "turn different ways at a half turn): add keys in between")))
        dots = np.sum(previous * following, axis=-1)
        flips = np.flatnonzero(dots < 0.0) + 1
        if flips.size:
            findings.append(_finding(track, "HEMISPHERE_FLIP", flips, (
                f"{flips.size} key{'s' if flips.size > 1 else ''} stored in the opposite hemisphere of the "
                f"previous one ({_keys_text(flips, track)}; dot product {dots[flips[0] - 1]:.3g}); q and -q are "
                "the same rotation, but interpolating the stored values goes the long way round; expected "
                "non-negative dot products between consecutive keys (quatanim resample writes them so)")))

    if track.interpolation == "CUBICSPLINE" and quats.shape[0] >= 2:
        findings += _check_cubic(track, cubic_tolerance)

    euler = track.meta.get("euler")
    order = track.meta.get("euler_order")
    if euler is not None and order and len(euler) == quats.shape[0]:  # (a resampled track keeps stale meta)
        findings += _check_gimbal(track, np.asarray(euler, dtype=np.float64), order,
                                  bool(track.meta.get("euler_degrees", False)), gimbal_margin)
    return findings


def hermite_norms(times, values, in_tangents, out_tangents, samples: int = CUBIC_SAMPLES) -> np.ndarray:
    """``|p(s)|`` of glTF's cubic Hermite curve, sampled ``samples`` times per key interval.

    ``p`` is the curve a viewer evaluates before normalising (glTF's
    ``CUBICSPLINE``, :func:`quatanim.curves.hermite_batch` without ``normalize``),
    at ``s = 0, 1/samples, …`` of every key interval.

    Returns
    -------
    ndarray, shape (n - 1, samples)
    """
    from .curves import build_batch

    times = np.asarray(times, dtype=np.float64)
    n = times.size
    columns = [np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(n, -1).T)
               for a in (values, in_tangents, out_tangents)]
    batch = build_batch("hermite", times, columns[0], np.array([0, n]), in_tangents=columns[1],
                        out_tangents=columns[2])
    segments = np.repeat(np.arange(n - 1), samples)
    u = np.tile(np.arange(samples, dtype=np.float64) / samples, n - 1)
    curve = batch.evaluate(segments, u)
    return np.sqrt(np.einsum("ij,ij->i", curve, curve)).reshape(n - 1, samples)


def _check_cubic(track: Track, tolerance: float) -> list[Finding]:
    deviation = np.abs(hermite_norms(track.times, track.values, track.in_tangents, track.out_tangents) - 1.0)
    per_interval = deviation.max(axis=1)
    bad = np.flatnonzero(per_interval > tolerance)
    if not bad.size:
        return []
    worst = int(np.argmax(per_interval))
    return [_finding(track, "CUBIC_OFF_SPHERE", bad, (
        f"the CUBICSPLINE curve leaves the unit sphere in {bad.size} key interval{'s' if bad.size > 1 else ''} "
        f"starting at {_keys_text(bad, track)} (largest | |p(t)| - 1 | = {per_interval[worst]:.3g} after key "
        f"{worst}); expected at most {tolerance:g}: tangents of a rotation curve, in units per second"))]


def _check_gimbal(track: Track, euler: np.ndarray, order: str, degrees: bool, margin: float) -> list[Finding]:
    middle = np.radians(euler[:, 1]) if degrees else euler[:, 1]
    proper = order[0].lower() == order[2].lower()
    # Tait-Bryan: singular at cos(middle) = 0; proper Euler: at sin(middle) = 0.
    distance = np.abs(np.sin(middle)) if proper else np.abs(np.cos(middle))
    locked = np.flatnonzero(distance < math.sin(margin))
    if not locked.size:
        return []
    singular = "0° or 180°" if proper else "±90°"
    return [_finding(track, "GIMBAL_LOCK", locked, (
        f"{locked.size} frame{'s' if locked.size > 1 else ''} near gimbal lock ({_keys_text(locked, track)}; "
        f"middle angle {np.degrees(middle[locked[0]]):.6g}° of order {order}); expected the middle angle more "
        f"than {math.degrees(margin):g}° from {singular}, where the first and third angles are not unique"))]


# --------------------------------------------------------------------------- glTF nodes


def _gltf_nodes(source) -> list[dict]:
    """The ``nodes`` of the glTF JSON the reader kept in ``Asset.source`` (no pygltflib needed)."""
    document = getattr(source, "json", None)
    nodes = document.get("nodes") if isinstance(document, dict) else None
    return [node if isinstance(node, dict) else {} for node in nodes] if isinstance(nodes, list) else []


def _check_gltf_nodes(asset: Asset) -> list[Finding]:
    if asset.format not in ("gltf", "glb"):
        return []
    nodes = _gltf_nodes(asset.source)
    if not nodes:
        return []
    findings = []
    for index, node in enumerate(nodes):
        rotation = node.get("rotation")
        if isinstance(rotation, list) and len(rotation) == 4 and all(
                isinstance(c, (int, float)) and not isinstance(c, bool) for c in rotation):
            length = math.sqrt(sum(float(c) * float(c) for c in rotation))
            if abs(length - 1.0) > UNIT_TOLERANCE:
                findings.append(Finding(f"nodes[{index}].rotation", "NODE_ROTATION_NON_UNIT", (
                    f"node {node.get('name') or index!r} has |rotation| = {length:.6g}; expected "
                    f"| |q| - 1 | <= {UNIT_TOLERANCE:g}"), SEVERITIES["NODE_ROTATION_NON_UNIT"]))
    names = {node.get("name"): index for index, node in enumerate(nodes)}
    animated: dict[int, str] = {}
    for clip in asset.clips:
        for track in clip.tracks:
            index = track.meta.get("node")
            if not isinstance(index, (int, np.integer)):
                index = names.get(track.target)
            if index is not None and 0 <= int(index) < len(nodes):
                animated.setdefault(int(index), track.where or track.target)
    for index, where in sorted(animated.items()):
        if nodes[index].get("matrix") is not None:
            findings.append(Finding(f"nodes[{index}].matrix", "ANIMATED_NODE_MATRIX", (
                f"node {nodes[index].get('name') or index!r} is animated ({where}) and also has a "
                "`matrix`; expected translation/rotation/scale only (glTF 2.0: a node targeted by an animation "
                "must not have a matrix)"),
                SEVERITIES["ANIMATED_NODE_MATRIX"]))
    return findings


# --------------------------------------------------------------------------- glTF samplers

#: Output accessor type of each channel path, and the component types glTF 2.0 allows (normalized
#: integers only where marked): the animation output table of the specification.
_OUTPUT_FORMATS = {
    "translation": ("VEC3", {5126: False}),
    "scale": ("VEC3", {5126: False}),
    "rotation": ("VEC4", {5126: False, 5120: True, 5121: True, 5122: True, 5123: True}),
    "weights": ("SCALAR", {5126: False, 5120: True, 5121: True, 5122: True, 5123: True}),
}


def gltf_sampler_findings(document: dict) -> list[Finding]:
    """What the Khronos validator rejects in the animation samplers of a glTF JSON document.

    Only the JSON is needed (accessor counts, types and bounds): the rules
    hold for files the reader refuses. Channels with a node path (or a
    ``KHR_animation_pointer`` to one) are checked; one finding per sampler
    and rule, located at ``animations[a].samplers[s]``.
    """
    def array(value, key):
        items = value.get(key) if isinstance(value, dict) else None
        return items if isinstance(items, list) else []

    accessors = array(document, "accessors")
    findings: list[Finding] = []

    def accessor(index):
        if isinstance(index, int) and not isinstance(index, bool) and 0 <= index < len(accessors) \
                and isinstance(accessors[index], dict):
            return accessors[index]
        return None

    for a, animation in enumerate(array(document, "animations")):
        samplers = array(animation, "samplers")
        seen = set()
        for channel in array(animation, "channels"):
            if not isinstance(channel, dict):
                continue
            s = channel.get("sampler")
            target = channel.get("target") if isinstance(channel.get("target"), dict) else {}
            path = target.get("path")
            if path == "pointer":
                pointer = (((target.get("extensions") or {}).get("KHR_animation_pointer") or {}).get("pointer") or "")
                match = re.fullmatch(r"/nodes/\d+/(translation|rotation|scale|weights)", str(pointer))
                path = match.group(1) if match else None
            if path not in _OUTPUT_FORMATS or not isinstance(s, int) or not 0 <= s < len(samplers) or s in seen:
                continue
            seen.add(s)
            sampler = samplers[s] if isinstance(samplers[s], dict) else {}
            where = f"animations[{a}].samplers[{s}]"
            findings += _sampler_findings(sampler, where, path, accessor(sampler.get("input")),
                                          accessor(sampler.get("output")), sampler.get("input"), sampler.get("output"))
    return findings


def _sampler_findings(sampler: dict, where: str, path: str, times, outputs, input_index, output_index) -> list:
    findings = []

    def add(code, message):
        findings.append(Finding(where, code, message, SEVERITIES[code]))

    interpolation = sampler.get("interpolation", "LINEAR")
    if times is not None:
        if times.get("type") != "SCALAR" or times.get("componentType") != 5126 or times.get("normalized"):
            add("ACCESSOR_FORMAT", f"input accessors[{input_index}] is {times.get('type')} of componentType "
                                   f"{times.get('componentType')}; expected SCALAR FLOAT (5126) key times")
        if "min" not in times or "max" not in times:
            add("SAMPLER_INPUT_BOUNDS", f"input accessors[{input_index}] has no min/max; expected both (glTF "
                                        "requires the bounds of animation key times)")
    if outputs is not None:
        kind, components = _OUTPUT_FORMATS[path]
        component = outputs.get("componentType")
        normalized = bool(outputs.get("normalized", False))
        if outputs.get("type") != kind or component not in components or components[component] != normalized:
            allowed = ", ".join(f"{c}{' normalized' if n else ''}" for c, n in components.items())
            add("ACCESSOR_FORMAT", f"{path} output accessors[{output_index}] is {outputs.get('type')} of "
                                   f"componentType {component}{' normalized' if normalized else ''}; expected "
                                   f"{kind} of {allowed}")
    keys = times.get("count") if times is not None else None
    count = outputs.get("count") if outputs is not None else None
    if not isinstance(keys, int) or not isinstance(count, int):
        return findings
    per_key = 3 if interpolation == "CUBICSPLINE" else 1
    if interpolation == "CUBICSPLINE" and keys < 2:
        add("CUBIC_TOO_FEW_KEYS", f"CUBICSPLINE with {keys} key; expected at least 2 (a constant channel is "
                                  "LINEAR or STEP with one key)")
    if path == "weights":
        if keys and count % (keys * per_key):
            add("SAMPLER_COUNT", f"output has {count} elements for {keys} keys; expected a multiple of "
                                 f"{per_key * keys} (one weight per morph target per {'tangent/value ' if per_key == 3 else ''}key)")
    elif count != keys * per_key:
        add("SAMPLER_COUNT", f"output has {count} elements for {keys} keys; expected {keys * per_key}"
                             + (" (in-tangent, value, out-tangent per key)" if per_key == 3 else ""))
    return findings


def _sampler_findings_of_file(path: str, fmt: str | None) -> list[Finding]:
    """:func:`gltf_sampler_findings` of a glTF/GLB file the reader refused (nothing for other formats)."""
    from .errors import QuatanimError
    from .io import input_format

    try:
        if path == "-" or input_format(path, fmt) not in ("gltf", "glb"):
            return []
        from .io.gltf.container import parse_json, split_glb

        with open(path, "rb") as stream:
            data = stream.read()
        json_bytes = split_glb(data, path)[0] if data[:4] == b"glTF" else data
        return [replace(f, location=f"{path}: {f.location}") for f in gltf_sampler_findings(parse_json(json_bytes, path))]
    except (OSError, QuatanimError):
        return []


# --------------------------------------------------------------------------- reader warnings


def _code(category: type) -> str:
    name = category.__name__.removesuffix("Warning") or "READER"
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).upper()


def _from_warning(warning: Warning, path: str) -> Finding:
    text = str(warning)
    head, separator, rest = text.partition(": ")
    if separator and head and not re.search(r"\s", head):
        location, message = head, rest
    else:
        location, message = str(path), text
    return Finding(location, _code(type(warning)), message, "warning")
