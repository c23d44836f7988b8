"""Options shared by several commands, defined once (as in rasterio's ``rio/options.py``).

Defaults come from the library where the library has one, and are shown in
``--help``. Nothing here imports numpy.
"""

from __future__ import annotations

import math
import warnings

import click

from .. import choices


class _State:
    """Process-wide CLI settings set by the global options.

    A plain class rather than a dataclass: ``quatanim --help`` should not pay
    for importing :mod:`dataclasses` (start-up is a benchmark target).
    """

    def __init__(self) -> None:
        self.reset()

    def __repr__(self) -> str:
        return f"_State(quiet={self.quiet}, strict={self.strict}, debug={self.debug}, verbose={self.verbose})"

    def reset(self) -> None:
        """Back to the defaults (``main`` calls this at the start and end of each run)."""
        self.quiet = self.strict = self.debug = False
        self.verbose = 0


state = _State()


def _set_quiet(ctx, param, value):
    if value:
        state.quiet = True
    return value


def _set_strict(ctx, param, value):
    if value:
        from ..errors import QuatanimWarning

        state.strict = True
        warnings.simplefilter("error", QuatanimWarning)
    return value


def _set_debug(ctx, param, value):
    if value:
        state.debug = True
    return value


def _set_verbose(ctx, param, value):
    if value:
        import logging

        state.verbose = max(state.verbose, value)
        logging.basicConfig(level=logging.DEBUG if value > 1 else logging.INFO, format="%(levelname)s: %(message)s")
    return value


def global_options(function):
    """``-q``, ``-v``, ``--strict`` and ``--debug``, accepted on the group and on every command."""
    decorators = [
        click.option("-q", "--quiet", is_flag=True, expose_value=False, callback=_set_quiet, is_eager=True,
                     help="Hide warnings and progress bars."),
        click.option("-v", "--verbose", count=True, expose_value=False, callback=_set_verbose,
                     help="Log what is done on stderr (-vv for more)."),
        click.option("--strict", "global_strict", is_flag=True, expose_value=False, callback=_set_strict,
                     help="Treat warnings as errors (exit status 1), for CI gates."),
        click.option("--debug", is_flag=True, expose_value=False, callback=_set_debug,
                     help="Show the Python traceback of an error (also QUATANIM_DEBUG=1)."),
    ]
    for decorator in reversed(decorators):
        function = decorator(function)
    return function


def _finite_positive(ctx, param, value):
    if value is None:
        return value
    if not math.isfinite(value) or value <= 0:
        raise click.BadParameter(f"expected a finite number > 0, got {value}")
    return value


def _finite(ctx, param, value):
    if value is not None and not math.isfinite(value):
        raise click.BadParameter(f"expected a finite number, got {value}")
    return value


input_argument = click.argument("input", metavar="INPUT", type=click.Path(dir_okay=False, allow_dash=True))

output_option = click.option(
    "-o", "--output", default="-", show_default=True, type=click.Path(dir_okay=False, allow_dash=True),
    help="Output file; '-' writes to stdout (CSV unless --format says gltf, glb, ...). The format follows the "
         "suffix unless --format is given.",
)


def _columns(ctx, param, value):
    """``--columns w=QW,x=QX`` (repeatable) as ``{"w": "QW", "x": "QX"}``, by :func:`quatanim.usage.columns`."""
    from .. import usage as checks
    from ..errors import UsageError

    try:
        return checks.columns(value or None)
    except UsageError as error:
        raise click.BadParameter(str(error), ctx=ctx, param=param) from None


columns_option = click.option(
    "--columns", "columns", multiple=True, callback=_columns, metavar="ROLE=NAME,...",
    help="CSV: name the column of a role explicitly, by its header name (roles time, frame, node, w, x, y, z, "
         "tx, ty, tz, sx, sy, sz), e.g. --columns w=QW,x=QX,y=QY,z=QZ,time=T; other columns are found by name.",
)


def input_format_option(function):
    """``--input-format``, and the CSV reading options ``--columns`` and ``--frame-rate``.

    The command receives ``input_format``, ``columns`` (a dict or None) and ``frame_rate``
    (see :func:`reading`).
    """
    decorators = [
        click.option(
            "--input-format", "input_format", type=click.Choice(choices.INPUT_FORMATS),
            default=choices.READ_DEFAULTS["input_format"],
            help="Read the input as this format instead of by its suffix ('-' is sniffed: GLB, glTF JSON, a "
                 "Motive export, else CSV; a .csv whose first line is 'Format Version,…' is read as motive).",
        ),
        columns_option,
        click.option(
            "--frame-rate", "frame_rate", type=float, callback=_finite_positive,
            default=choices.READ_DEFAULTS["frame_rate"], metavar="F",
            help="CSV with a frame column and no time column: frames per second (time = frame / F).",
        ),
    ]
    for decorator in reversed(decorators):
        function = decorator(function)
    return function


def reading(input_format=None, columns=None, frame_rate=None) -> dict:
    """The reader options of :func:`input_format_option`, as the batch tasks take them."""
    return {"input_format": input_format, "columns": columns, "frame_rate": frame_rate}


units_option = click.option(
    "--units", type=click.Choice(choices.LENGTH_UNITS), default=None,
    help="USD output: the input's length unit, written as the stage's metersPerUnit (required for BVH; "
         "glTF is metres, a USD input keeps its own).",
)

compress_option = click.option(
    "--compress", type=click.Choice(choices.COMPRESSIONS), default=None,
    help="glTF output: store the rewritten animation data EXT_meshopt_compression-compressed (rotations "
         "through the QUATERNION filter, 16 bits; the error it adds is measured and printed).",
)


def _node_values(ctx, param, value):
    """``--error-for`` / ``--shell-for`` PATTERN=VALUE items, by :func:`quatanim.usage.node_values`."""
    from .. import usage as checks
    from ..errors import UsageError

    try:
        return checks.node_values(value, f"--{param.name.replace('_', '-')}")
    except UsageError as error:
        raise click.BadParameter(str(error), ctx=ctx, param=param) from None


def node_bounds_options(function):
    """``--error-for PATTERN=E`` and ``--shell-for PATTERN=D`` (repeatable): per-node bounds (compress,
    reduce --distance). The command receives ``error_for`` and ``shell_for`` as ``((pattern, value), ...)``."""
    decorators = [
        click.option("--error-for", "error_for", multiple=True, callback=_node_values, metavar="PATTERN=E",
                     help="The bound for the nodes whose name matches PATTERN (a case-sensitive glob: * ? [..]), "
                          "file units, e.g. --error-for '*Foot*=0.00002' (repeatable; the first match wins)."),
        click.option("--shell-for", "shell_for", multiple=True, callback=_node_values, metavar="PATTERN=D",
                     help="The shell radius (reduce: the distance beyond the chain's end) for the nodes matching "
                          "PATTERN, file units (repeatable; the first match wins)."),
    ]
    for decorator in reversed(decorators):
        function = decorator(function)
    return function


def usage(ctx, check, *args, **kwargs):
    """Run a check of :mod:`quatanim.usage`; its :class:`~quatanim.errors.UsageError` becomes click's (exit 2)."""
    from ..errors import UsageError

    try:
        return check(*args, **kwargs)
    except UsageError as error:
        if error.options:
            hint = " / ".join(f"'{option}'" for option in error.options)
            raise click.BadParameter(str(error), ctx=ctx, param_hint=hint) from None
        raise click.UsageError(str(error), ctx=ctx) from None


def check_compress(ctx, chosen, compress, tolerance=None) -> None:
    """Usage errors of ``--compress`` (exit 2): glTF output only, and room for its error in a tolerance."""
    from .. import usage as checks

    usage(ctx, checks.compression, chosen, compress, tolerance)


overwrite_option = click.option(
    "--overwrite", is_flag=True, help="Allow the output to be the input file (still written atomically)."
)

fps_option = click.option("--fps", required=True, type=float, callback=_finite_positive,
                          help="Frames per second of the output (finite, > 0).")
start_option = click.option("--start", type=float, callback=_finite, default=None,
                            help="First frame time in seconds [default: first key].")
end_option = click.option("--end", type=float, callback=_finite, default=None,
                          help="Last frame time in seconds [default: last key].")
loop_option = click.option("--loop", is_flag=True,
                           help="Treat the keys as a cycle (squad takes the end keys' neighbours from the other end).")

order_option = click.option(
    "--order", required=True, metavar="SEQ",
    help="Euler sequence, three of x/y/z: uppercase intrinsic (ZYX = yaw, pitch, roll), lowercase extrinsic.",
)
degrees_option = click.option("--degrees/--radians", default=True, show_default=True,
                              help="Angle unit of Euler columns.")


def check_order(order: str) -> str:
    """Validate an Euler order string as a usage error (exit 2)."""
    from .. import usage as checks

    return usage(None, checks.euler_order, order)


def parse_angle(text) -> float:
    """An angle in radians from ``"180deg"``, ``"180°"``, ``"3.14rad"`` or a plain number (degrees)."""
    from ..usage import parse_angle as parse

    return parse(text)


class AngleType(click.ParamType):
    """A click parameter type for angles: ``180deg``, ``3.14rad``, ``90`` (degrees) -> radians (float).

    ``positive=True`` also requires the angle to be > 0 (tolerances, step limits).
    A float value (a library default, already in radians) passes through unchanged.
    """

    name = "angle"

    def __init__(self, positive: bool = False):
        self.positive = positive

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        try:
            radians = parse_angle(value)
        except ValueError as error:
            self.fail(str(error), param, ctx)
        if self.positive and radians <= 0:
            self.fail(f"expected an angle > 0, got {value!r}", param, ctx)
        return radians


#: Use as ``type=ANGLE``; the value reaching the command is in radians.
ANGLE = AngleType()
#: Like :data:`ANGLE`, but the angle must be > 0.
POSITIVE_ANGLE = AngleType(positive=True)


def chosen_output_format(ctx, output: str, fmt: str | None) -> str:
    """The output's format (``--format``, else the suffix of ``-o``); a bad one is a usage error on ``-o``."""
    from ..errors import InputError
    from ..io import output_format

    try:
        return output_format(output, fmt)
    except InputError as error:
        raise click.BadParameter(str(error), ctx=ctx, param_hint="'-o' / '--output'") from None


def library_constant(module: str, name: str):
    """``<module>.<name>`` (``quatanim.resample``, ``METHODS``), read without importing numpy.

    Method names and defaults live in :mod:`quatanim.choices` (``RESAMPLE_METHODS``), which the
    library modules re-export; anything else is imported from the library module itself.
    """
    import importlib

    from .. import choices

    shared = f"{module.rsplit('.', 1)[-1].upper()}_{name}"
    if hasattr(choices, shared):
        return getattr(choices, shared)
    return getattr(importlib.import_module(module), name)


class LibraryChoice(click.Choice):
    """``click.Choice`` over a library constant (``quatanim.resample.METHODS``), imported only when needed.

    Keeps numpy out of the import of a command module: the choices are read
    when click validates a value or renders ``--help``.
    """

    def __init__(self, module: str, name: str = "METHODS"):
        self._source = (module, name)
        super().__init__(())

    @property
    def choices(self):
        return tuple(library_constant(*self._source))

    @choices.setter
    def choices(self, value):  # click.Choice.__init__ assigns it; the library owns the list
        pass


class LibraryDefault(click.Option):
    """An option whose default is ``<module>.DEFAULTS[<option name>]``, looked up when needed.

    Use as ``click.option("--method", cls=LibraryDefault, library="quatanim.reduce", ...)``:
    defaults live once, in the library.
    """

    def __init__(self, *args, library: str, **kwargs):
        self._library = library
        super().__init__(*args, **kwargs)

    def get_default(self, ctx, call=True):
        return library_constant(self._library, "DEFAULTS")[self.name]

