"""Which arguments the file commands accept together, checked before anything is read.

One definition for both fronts: :mod:`quatanim.api` raises the
:class:`~quatanim.errors.UsageError` as it is, the CLI turns it into a usage
error (exit status 2, ``Invalid value for '--tolerance': …`` when it names
options). Messages name options as the command line spells them. Nothing here
imports numpy except the reduction's floors (:func:`reduce_output`), which need
:mod:`quatanim.reduce` and are only checked when a reduction is about to run.
"""

from __future__ import annotations

import math

from .choices import LENGTH_UNITS, SKIN_SHELL, USD_FORMATS  # noqa: F401 - SKIN_SHELL: compress --shell skin
from .errors import UsageError


def _library():
    from . import reduce as library

    return library


def start_end(start, end) -> None:
    """``start`` after ``end``."""
    if start is not None and end is not None and start > end:
        raise UsageError(f"expected --start <= --end, got --start {start} and --end {end}", ("--start", "--end"))


def resample_output(chosen: str, *, matrices: bool = False, to: str = "linear", tolerance=None,
                    method: str = "auto", compress=None) -> None:
    """The options of ``resample`` that depend on the output format ``chosen``."""
    if matrices and chosen in ("gltf", "glb", *USD_FORMATS):
        raise UsageError(f"--matrices writes per-frame 4x4 transforms to CSV, .npy or .json; a {chosen} output "
                         "stores rotation channels (drop --matrices, or write e.g. -o frames.npy)")
    if to == "linear":
        if tolerance is not None:
            raise UsageError("--tolerance is for --to cubic (LINEAR frames are exact)")
    else:
        if chosen not in ("gltf", "glb"):
            raise UsageError(f"--to cubic writes glTF CUBICSPLINE samplers; a {chosen} output holds frames "
                             "(write .gltf/.glb)")
        if tolerance is None:
            raise UsageError("--to cubic needs --tolerance (the largest rotation error, e.g. 0.1deg)")
        if method == "step":
            raise UsageError("--to cubic bakes a smooth curve; --method step holds keys (use auto, slerp or squad)")
    compression(chosen, compress)


def compression(chosen: str, compress, tolerance=None) -> None:
    """``--compress`` needs a glTF output, and room for its error in a tolerance."""
    if not compress:
        return
    if chosen not in ("gltf", "glb"):
        raise UsageError(f"--compress meshopt compresses glTF buffer views; a {chosen} output has none "
                         "(write .gltf/.glb or --format glb)")
    # quatanim.io.gltf.writer.MESHOPT_ROTATION_ERROR, without importing numpy here.
    floor = 4.0 * math.asin(1.0 / 32767.0)
    if tolerance is not None and tolerance <= 2 * floor:
        raise UsageError(f"meshopt's QUATERNION filter can move a rotation by up to {math.degrees(floor):.3g}°; "
                         f"expected a tolerance above {math.degrees(2 * floor):.3g}°", ("--tolerance",))


def reduce_quantize(quantize, tolerance: float) -> None:
    """A tolerance within the error of the quantisation asked for."""
    floor = _library().quantization_error(quantize)
    if quantize and tolerance <= floor:
        raise UsageError(f"a rotation stored as {quantize} can be off by up to {math.degrees(floor):.3g}°; expected a "
                         f"tolerance above that (got {math.degrees(tolerance):.3g}°)"
                         + ("; or use --quantize int16" if quantize == "int8" else ""), ("--tolerance",))


def reduce_output(chosen: str, *, method: str, quantize, tolerance: float, compress=None) -> None:
    """The options of ``reduce`` that depend on the output format ``chosen``."""
    gltf = chosen in ("gltf", "glb")
    if method == "cubic" and not gltf:
        raise UsageError(f"--method cubic writes glTF CUBICSPLINE samplers (values and tangents); a {chosen} output "
                         "holds keys only (write .gltf/.glb, or use --method slerp or squad)")
    if method == "squad" and chosen in USD_FORMATS:
        raise UsageError(f"--method squad keys are meant to be played with squad; a {chosen} stage plays time "
                         "samples linearly (use --method slerp)")
    if method == "squad" and gltf:
        raise UsageError("--method squad keeps keys to be played with squad, which glTF cannot say; for a smooth "
                         "glTF use --method cubic (CUBICSPLINE fitted to the curve), or --method slerp")
    if quantize and not gltf:
        raise UsageError(f"--quantize stores glTF rotation outputs as normalized integers; a {chosen} output has no "
                         "such storage (write .gltf/.glb)")
    floor = _library().FLOAT32_FLOOR if gltf else None
    if gltf and tolerance <= floor:
        raise UsageError(f"glTF stores rotations as float32, which can be off by about 2.4e-7 rad on its own; "
                         f"expected a tolerance above {floor:g} rad ({math.degrees(floor):.2g}°)", ("--tolerance",))
    compression(chosen, compress, tolerance)


def usd_units(chosen: str, input: str, input_format, units) -> None:
    """A USD output of a BVH input needs ``--units`` (a stage says its ``metersPerUnit``; BVH does not)."""
    import os

    one_of(units, LENGTH_UNITS, "--units")
    kind = input_format or os.path.splitext(str(input))[1].lower().lstrip(".")
    if chosen in USD_FORMATS and kind == "bvh" and units is None:
        raise UsageError(f"{input}: a BVH file's length units are unknown; a {chosen} output needs --units "
                         f"{'|'.join(LENGTH_UNITS)} (the stage's metersPerUnit)", ("--units",))


def euler_order(order: str) -> str:
    """An Euler sequence as scipy spells it: three of x, y, z, one case, no axis twice in a row."""
    if (
        not isinstance(order, str)
        or len(order) != 3
        or not (order.isupper() or order.islower())
        or set(order.lower()) - set("xyz")
        or order[0].lower() == order[1].lower()
        or order[1].lower() == order[2].lower()
    ):
        raise UsageError(f"expected three of x, y, z, all uppercase (intrinsic) or all lowercase (extrinsic), "
                         f"no axis twice in a row (e.g. ZYX, xyz, ZXZ); got {order!r}", ("--order",))
    return order


def one_of(value, choices, option: str):
    """``value`` when it is one of ``choices`` (None passes: the option's default)."""
    if value is not None and value not in choices:
        raise UsageError(f"expected {option} to be one of {', '.join(map(str, choices))}, got {value!r}", (option,))
    return value


def positive(value, option: str, *, required: bool = False):
    """A finite number > 0 (None passes unless ``required``)."""
    if value is None and not required:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise UsageError(f"expected {option} to be a finite number > 0, got {value!r}", (option,))
    return float(value)


def finite(value, option: str):
    """A finite number, or None."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UsageError(f"expected {option} to be a finite number, got {value!r}", (option,))
    return float(value)


def reading(input_format, csv_columns, frame_rate) -> dict:
    """The reader options (``--input-format``, ``--columns``, ``--frame-rate``), checked, as the tasks take them."""
    from .choices import INPUT_FORMATS

    return {"input_format": one_of(input_format, INPUT_FORMATS, "--input-format"),
            "columns": columns(csv_columns), "frame_rate": positive(frame_rate, "--frame-rate")}


def columns(value, option: str = "--columns") -> dict | None:
    """``--columns``: which CSV header column holds which role, as ``{"w": "QW", "x": "QX"}`` (None: by name).

    ``value`` is None, a mapping ``role -> header name``, or the command line's ``ROLE=NAME``
    items: one string ``"w=QW,x=QX"`` or several (the option is repeatable). Roles are those of
    :data:`quatanim.choices.CSV_COLUMN_ROLES`, each named once; whether the header has such a
    column is the reader's question (:mod:`quatanim.io.csv.names`).

    >>> columns("w=QW, x=QX") == columns(["w=QW", "x=QX"]) == columns({"W": "QW", "x": "QX"})
    True
    >>> columns(["w=QW", "x=QX"])
    {'w': 'QW', 'x': 'QX'}
    """
    from .choices import CSV_COLUMN_ROLES

    if value is None:
        return None
    if isinstance(value, str):
        value = [value]
    if hasattr(value, "items"):
        items = [(str(role), name, f"{role}={name}") for role, name in value.items()]
    else:
        items = []
        for text in value:
            if not isinstance(text, str):
                raise UsageError(f"expected {option} as ROLE=NAME items such as w=QW,x=QX, got {text!r}", (option,))
            for item in text.split(","):
                if item.strip():
                    role, equals, name = item.partition("=")
                    items.append((role if equals else "", name if equals else "", item.strip()))
    mapping: dict = {}
    for role, name, item in items:
        role = role.strip().lower()
        if not isinstance(name, str) or not role or not name.strip():
            raise UsageError(f"expected ROLE=NAME items such as w=QW,x=QX, got {item!r}", (option,))
        name = name.strip()
        if role not in CSV_COLUMN_ROLES:
            raise UsageError(f"unknown role {role!r} in {item!r}; expected roles among {', '.join(CSV_COLUMN_ROLES)}",
                             (option,))
        if role in mapping:
            raise UsageError(f"{role} is named twice ({mapping[role]!r} and {name!r}); expected each role once",
                             (option,))
        mapping[role] = name
    return mapping or None


#: Units an angle string may end with, in radians per unit.
ANGLE_UNITS = {"deg": math.pi / 180.0, "°": math.pi / 180.0, "rad": 1.0}


def parse_angle(text) -> float:
    """An angle in radians from ``"180deg"``, ``"180°"``, ``"3.14rad"`` or a plain number (degrees), as typed.

    Raises ``ValueError`` (with the accepted forms) for anything else, NaN or infinity.
    """
    if isinstance(text, (int, float)):
        value, unit = float(text), ""
    else:
        stripped = str(text).strip().lower()
        unit = next((u for u in ANGLE_UNITS if stripped.endswith(u)), "")
        number = stripped[: len(stripped) - len(unit)].strip()
        try:
            value = float(number)
        except ValueError:
            raise ValueError(f"expected an angle such as 180deg, 3.14rad or 90 (degrees), got {text!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"expected a finite angle, got {text!r}")
    return value * ANGLE_UNITS.get(unit, math.pi / 180.0)


def angle_option(value, option: str, *, required: bool = False):
    """An angle argument of :mod:`quatanim.api`: a number of radians, or a string with its unit, > 0.

    A string must say its unit (``"0.1deg"``, ``"0.002rad"``, ``"0.1°"``): in Python a bare number is
    radians, so a bare ``"0.1"`` (degrees on the command line) would be ambiguous and is refused.
    """
    if value is None and not required:
        return None
    if isinstance(value, str):
        stripped = value.strip().lower()
        if not stripped.endswith(tuple(ANGLE_UNITS)):
            raise UsageError(f"expected {option} to be a number of radians or a string with its unit ('0.1deg', "
                             f"'0.002rad'), got {value!r}", (option,))
        try:
            value = parse_angle(value)
        except ValueError as error:
            raise UsageError(f"{option}: {error}", (option,)) from None
    return positive(value, option, required=True)


#: How many node names a "matches no node" message lists.
LISTED_NAMES = 8


def node_values(items, option: str) -> tuple[tuple[str, float], ...]:
    """``--error-for PATTERN=E`` / ``--shell-for PATTERN=D`` items (repeatable) as ``((pattern, value), ...)``.

    ``items`` is the command line's strings, or a mapping ``pattern -> value`` from Python. The value
    follows the last ``=``; it must be a finite number >= 0 (a shell may be 0, an error must be > 0 when
    ``option`` is an error: checked by :func:`per_node`'s caller through ``positive``). Order is kept:
    the first pattern that matches a node wins (:func:`per_node`).

    >>> node_values(["*Foot*=0.00002", "*Hand*=5e-5"], "--error-for")
    (('*Foot*', 2e-05), ('*Hand*', 5e-05))
    """
    if not items:
        return ()
    if hasattr(items, "items"):
        pairs = [(str(pattern), value, f"{pattern}={value}") for pattern, value in items.items()]
    else:
        pairs = []
        for item in [items] if isinstance(items, str) else items:
            if isinstance(item, tuple) and len(item) == 2:  # already parsed (the CLI's callback)
                pairs.append((str(item[0]), item[1], f"{item[0]}={item[1]}"))
                continue
            pattern, equals, value = str(item).rpartition("=")
            if not equals or not pattern:
                raise UsageError(f"expected {option} PATTERN=VALUE (a glob on node names, e.g. '*Foot*=0.00002'), "
                                 f"got {item!r}", (option,))
            pairs.append((pattern, value, item))
    found = []
    for pattern, value, item in pairs:
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if isinstance(value, bool) or not math.isfinite(number) or number < 0 or (number == 0 and "error" in option):
            least = "> 0" if "error" in option else ">= 0"
            raise UsageError(f"expected {option} PATTERN=VALUE with a finite number {least} "
                             f"(file units), got {item!r}", (option,))
        found.append((pattern, number))
    return tuple(found)


def per_node(rules, names, option: str) -> dict[str, float]:
    """The value of each node that a pattern of ``rules`` (:func:`node_values`) matches: shell-style globs
    (:func:`fnmatch.fnmatchcase`: case-sensitive), the first match wins.

    A pattern that matches no node of ``names`` is a usage error naming it and listing some nodes.

    >>> per_node((("*Foot*", 1e-5), ("*", 1e-4)), ["LeftFoot", "Hips"], "--error-for")
    {'LeftFoot': 1e-05, 'Hips': 0.0001}
    """
    from fnmatch import fnmatchcase

    names = list(names)
    found: dict[str, float] = {}
    for pattern, _ in rules:
        if not any(fnmatchcase(name, pattern) for name in names):
            shown = ", ".join(names[:LISTED_NAMES]) + (", ..." if len(names) > LISTED_NAMES else "")
            raise UsageError(f"{option} {pattern!r} matches no node; the nodes are {shown or '(none)'} "
                             "(patterns are case-sensitive globs: * ? [abc])", (option,))
    for name in names:
        for pattern, value in rules:
            if fnmatchcase(name, pattern):
                found[name] = value
                break
    return found


def node_bounds_need_distance(distance, error_for, shell_for) -> None:
    """``reduce``'s ``--error-for`` / ``--shell-for`` set the chain bounds of ``--distance``: they need it."""
    given = [name for name, value in (("--error-for", error_for), ("--shell-for", shell_for)) if value]
    if given and distance is None:
        raise UsageError(f"{' and '.join(given)} set per-node bounds of the chains that --distance measures; "
                         "expected --distance D too", tuple(given))




def shell_option(value, option: str = "--shell"):
    """``--shell``: a length > 0 (file units), or ``"skin"`` (each node's radius from the file's meshes); None
    passes (the default)."""
    if value is None:
        return None
    text = value
    if isinstance(value, str):
        if value.strip().lower() == SKIN_SHELL:
            return SKIN_SHELL
        try:
            value = float(value)
        except ValueError:
            value = math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise UsageError(f"expected a finite length > 0 (file units) or 'skin' for {option}, got {text!r}", (option,))
    return float(value)

