"""The ``quatanim`` click group: its commands by name, imported only when one runs.

``quatanim --help`` lists :data:`COMMANDS` without importing any command module
(nor numpy); :class:`LazyGroup` imports ``quatanim.cli.<module>`` when its command
is invoked.
"""

from __future__ import annotations

import importlib

import click

from .._version import __version__
from .options import global_options

#: command name -> (module under quatanim.cli, one-line help shown by ``quatanim --help``)
COMMANDS = {
    "convert": ("convert", "Convert between Euler angles, quaternions and matrices (CSV)."),
    "resample": ("resample", "Resample keyframes at a frame rate with slerp, squad or step."),
    "inspect": ("inspect", "Summarise the animations, channels and key statistics of a file."),
    "reduce": ("reduce", "Remove keys while staying within a rotation error bound."),
    "check": ("check", "Lint keyframes for problems; exit 1 when any are found."),
    "plot": ("plot", "Draw a track's quaternion, Euler and angular-speed curves."),
    "diff": ("diff", "Compare two files channel by channel as played; a gate with --tolerance."),
    "compress": ("compress", "Write the smallest glTF animation within a world-space error bound."),
}

EPILOG = """\b
Examples:
  quatanim convert euler-to-quat angles.csv --order ZYX -o quats.csv
  quatanim resample samples/walk_cycle.csv --fps 30 --method squad -o walk30.csv
  quatanim resample samples/rig.glb --fps 60 -o rig60.glb
  quatanim inspect samples/rig.glb --json
  quatanim reduce rig60.glb --tolerance 0.1deg -o rig_small.glb
  quatanim check rig.glb --max-step 180deg
  quatanim plot samples/walk_cycle.csv --method slerp,squad -o curves.png
  quatanim diff rig60.glb rig_small.glb --tolerance 0.1deg
  quatanim compress rig60.glb -o rig_web.glb --error 0.0001

Conventions: quaternions are (w, x, y, z), Hamilton product, column vectors;
Euler orders follow scipy (uppercase intrinsic, lowercase extrinsic).
Exit status: 0 success, 1 bad data or failed write, 2 usage error.
"""


class LazyGroup(click.Group):
    """A group that imports a command's module only when that command runs."""

    def list_commands(self, ctx):
        return list(COMMANDS)

    def get_command(self, ctx, name):
        if name not in COMMANDS:
            return None
        module_name, _ = COMMANDS[name]
        try:
            module = importlib.import_module(f".{module_name}", __package__)
        except ModuleNotFoundError as error:
            if error.name == f"{__package__}.{module_name}":
                return None
            raise
        return getattr(module, name)

    def format_commands(self, ctx, formatter):
        rows = [(name, help_text) for name, (_, help_text) in COMMANDS.items()]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "-V", "--version", prog_name="quatanim")
@global_options
def cli():
    """Resample, convert, inspect and reduce animation keyframe orientations.

    Reads quaternions, Euler angles or matrices from CSV, glTF/GLB, BVH or USD;
    builds slerp or squad quaternion curves (or glTF's STEP, LINEAR and
    CUBICSPLINE); writes glTF channels, USD stages, CSV, NumPy arrays or 4x4
    matrices.
    """
