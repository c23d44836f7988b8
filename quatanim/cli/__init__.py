"""The ``quatanim`` command line: a click group whose commands live one per module.

Commands are imported only when invoked (``quatanim --help`` imports none of
them, nor numpy), and each command module imports the library inside its
function. Library errors (:class:`~quatanim.errors.QuatanimError`) become
``Error: …`` on stderr with exit status 1; usage errors exit with 2; warnings
print as ``Warning: …`` (``-q`` hides them, ``--strict`` makes them errors).
SIGINT and SIGTERM leave no partial output and exit with 130 and 143.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
import warnings

import click

from .. import __version__
from .options import global_options, state

#: command name -> (module under quatanim.cli, one-line help shown by ``quatanim --help``)
COMMANDS = {
    "convert": ("convert", "Convert between Euler angles, quaternions and matrices (CSV)."),
    "resample": ("resample", "Resample keyframes at a frame rate with slerp, squad or step."),
    "inspect": ("inspect", "Summarise the animations, channels and key statistics of a file."),
    "reduce": ("reduce", "Remove keys while staying within a rotation error bound."),
    "check": ("check", "Lint keyframes for problems; exit 1 when any are found."),
    "plot": ("plot", "Draw a track's quaternion, Euler and angular-speed curves."),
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
            module = importlib.import_module(f".{module_name}", __name__)
        except ModuleNotFoundError as error:
            if error.name == f"{__name__}.{module_name}":
                return None
            raise
        return getattr(module, name)

    def format_commands(self, ctx, formatter):
        rows = [(name, help_text) for name, (_, help_text) in COMMANDS.items()]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    if state.quiet:
        return
    click.echo(f"Warning: {message}", err=True)


class _Terminated(BaseException):
    """Raised from the SIGTERM handler so that outputs are cleaned up on the way out."""


def _on_sigterm(signum, frame):
    raise _Terminated()


@click.group(cls=LazyGroup, epilog=EPILOG, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "-V", "--version", prog_name="quatanim")
@global_options
def cli():
    """Resample, convert, inspect and reduce animation keyframe orientations.

    Reads quaternions, Euler angles or matrices from CSV, glTF/GLB or BVH;
    builds slerp or squad quaternion curves (or glTF's STEP, LINEAR and
    CUBICSPLINE); writes glTF channels, CSV, NumPy arrays or 4x4 matrices.
    """


def main(argv=None) -> None:
    """Entry point of the ``quatanim`` console script."""
    from ..errors import QuatanimError

    warnings.showwarning = _show_warning
    state.debug = bool(os.environ.get("QUATANIM_DEBUG"))
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        cli.main(args=argv, prog_name="quatanim", standalone_mode=False)
    except click.exceptions.Exit as exit_:
        sys.exit(exit_.exit_code)
    except click.ClickException as error:
        error.show()
        sys.exit(error.exit_code)
    except click.exceptions.Abort:
        click.echo("Aborted.", err=True)
        sys.exit(130)
    except KeyboardInterrupt:
        click.echo("Error: interrupted", err=True)
        sys.exit(130)
    except _Terminated:
        click.echo("Error: terminated", err=True)
        sys.exit(143)
    except (QuatanimError, Warning) as error:
        if state.debug:
            raise
        click.echo(f"Error: {error}", err=True)
        sys.exit(1)
    except BrokenPipeError:
        # The reader of our stdout went away (e.g. `| head`): not an error of ours.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        sys.exit(0)
    except MemoryError:
        click.echo("Error: out of memory; the input is too large for this machine", err=True)
        sys.exit(1)
    except Exception as error:  # pragma: no cover - a bug; keep the user's terminal clean
        if state.debug:
            raise
        click.echo(
            f"Error: internal error ({type(error).__name__}: {error}); rerun with --debug "
            "or QUATANIM_DEBUG=1 and report the traceback",
            err=True,
        )
        sys.exit(1)
    finally:
        signal.signal(signal.SIGTERM, previous)
    sys.exit(0)
