"""Shared pytest configuration: the ``--slow`` option for long fuzz and scale runs."""

from __future__ import annotations

import pytest


def pytest_addoption(parser):
    parser.addoption("--slow", action="store_true", default=False,
                     help="run long cases (more fuzz examples, large files)")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--slow"):
        return
    skip_slow = pytest.mark.skip(reason="long case; run with --slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip_slow)


@pytest.fixture
def slow(request) -> bool:
    """True when the run was started with ``--slow``."""
    return bool(request.config.getoption("--slow"))


# --- running the CLI in-process (hardening suites) ----------------------------------------------
#
# The fuzz and corpus suites run thousands of cases, too many for one subprocess each. They call
# ``quatanim.cli.main(argv)`` in this process, catching SystemExit, with stdin/stdout/stderr
# replaced by in-memory streams. ``main`` resets its global settings and warning filters on each
# call, so runs do not leak into each other.

import contextlib as _contextlib
import io as _io
import os as _os
import sys as _sys
from dataclasses import dataclass as _dataclass


class _KeptBytesIO(_io.BytesIO):
    """A BytesIO that keeps its contents when the TextIOWrapper around it is closed or collected."""

    def close(self):
        pass


@_dataclass
class CliResult:
    """What one in-process run of the CLI produced."""

    status: int | None
    stdout: bytes
    stderr: str
    exception: BaseException | None = None

    @property
    def stderr_lines(self) -> list[str]:
        return [line for line in self.stderr.splitlines() if line.strip()]


def run_cli_in_process(argv, stdin: bytes = b"", cwd=None) -> CliResult:
    """Run ``quatanim <argv>`` in this process; never raises for what ``main`` lets escape."""
    from quatanim.cli import main

    out_bytes, err_bytes = _KeptBytesIO(), _KeptBytesIO()
    saved = _sys.stdin, _sys.stdout, _sys.stderr
    _sys.stdin = _io.TextIOWrapper(_io.BytesIO(stdin), encoding="utf-8")
    _sys.stdout = _io.TextIOWrapper(out_bytes, encoding="utf-8", write_through=True)
    _sys.stderr = _io.TextIOWrapper(err_bytes, encoding="utf-8", errors="backslashreplace", write_through=True)
    status, exception = None, None
    previous_cwd = _os.getcwd()
    try:
        if cwd is not None:
            _os.chdir(cwd)
        main([str(a) for a in argv])
    except SystemExit as exit_:
        status = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
    except BaseException as error:  # noqa: BLE001 - recorded; the test decides
        exception = error
    finally:
        with _contextlib.suppress(Exception):
            _sys.stdout.flush()
            _sys.stderr.flush()
        _sys.stdin, _sys.stdout, _sys.stderr = saved
        _os.chdir(previous_cwd)
    return CliResult(status, out_bytes.getvalue(), err_bytes.getvalue().decode("utf-8", "replace"), exception)


@pytest.fixture(scope="session")
def run_cli():
    """``run_cli(argv, stdin=b"", cwd=None) -> CliResult``: the CLI in this process."""
    return run_cli_in_process


#: A test-only command, ``quatanim fake KIND``, that fails in every way a real command can. It is
#: installed as the module ``quatanim.cli._fake`` so the real group and ``main`` run it.
FAKE_COMMAND_SOURCE = r'''
import sys
import warnings

import click

from quatanim.cli.options import global_options, overwrite_option


@click.command()
@click.argument("kind")
@click.option("-o", "--output", default="-")
@click.option("--input", "input_path", default=None)
@click.option("--size", type=int, default=1000)
@overwrite_option
@global_options
@click.pass_context
def fake(ctx, kind, output, input_path, size, overwrite):
    from quatanim.errors import InputError, OutputError, RenormalizedWarning
    from quatanim.io.atomic import open_output

    def write(lines=size):
        with open_output(output, "w", inputs=[input_path] if input_path else [], overwrite=overwrite) as stream:
            for i in range(lines):
                stream.write(f"{i},1,0,0,0\n")

    if kind == "ok":
        write()
    elif kind == "input-error":
        raise InputError("column 'w' is not a number ('abc'); expected a decimal number", "walk.csv:17")
    elif kind == "warn":
        warnings.warn("walk.csv:3: quaternion norm 0.98 renormalised; expected |q| = 1", RenormalizedWarning)
        write()
    elif kind == "foreign-warn":
        warnings.warn("overflow encountered in multiply", RuntimeWarning)
        write()
    elif kind == "missing-file":
        open("missing.csv", "rb")
    elif kind == "internal":
        1 / 0
    elif kind == "multiline":
        raise InputError("first line\nsecond line; expected one line", "walk.csv")
    elif kind == "exit3":
        ctx.exit(3)
    elif kind == "memory":
        raise MemoryError()
    elif kind == "usage":
        raise click.BadParameter("expected a finite number > 0, got -1.0", param_hint="'--fps'")
    elif kind == "echo":
        for i in range(size):
            click.echo(f"line {i} of a report")
    elif kind == "fail-mid-write":
        with open_output(output, "w") as stream:
            stream.write("0,1,0,0,0\n" * 100)
            raise InputError("row 101 is bad; expected a number", "walk.csv:101")
    elif kind == "read-stdin":
        data = sys.stdin.buffer.read()
        with open_output(output, "wb") as stream:
            stream.write(data)
    else:
        raise click.BadParameter(f"unknown kind {kind!r}")
'''


def install_fake_command() -> None:
    """Register ``quatanim fake`` (idempotent)."""
    import types

    import quatanim.cli

    if "quatanim.cli._fake" not in _sys.modules:
        module = types.ModuleType("quatanim.cli._fake")
        exec(compile(FAKE_COMMAND_SOURCE, "<quatanim fake command>", "exec"), module.__dict__)
        _sys.modules["quatanim.cli._fake"] = module
    quatanim.cli.COMMANDS.setdefault("fake", ("_fake", "Test-only command."))


#: ``python -c`` program running ``quatanim`` with the fake command installed.
FAKE_DRIVER = (
    "import sys\n"
    f"sys.path.insert(0, {_os.path.dirname(_os.path.abspath(__file__))!r})\n"
    "from conftest import install_fake_command\n"
    "install_fake_command()\n"
    "from quatanim.cli import main\n"
    "main(sys.argv[1:])\n"
)


@pytest.fixture
def fake_command():
    """Install ``quatanim fake`` for in-process runs; removed from the command list afterwards."""
    import quatanim.cli

    install_fake_command()
    yield
    quatanim.cli.COMMANDS.pop("fake", None)


@pytest.fixture(scope="session")
def fake_driver():
    """Argument list prefix to run ``quatanim`` with ``fake`` in a subprocess: ``[python, -c, code]``."""
    return [_sys.executable, "-c", FAKE_DRIVER]


def pytest_terminal_summary(terminalreporter):
    """Say how many fuzz cases really ran (tests/test_fuzz.py counts them)."""
    fuzz = _sys.modules.get("test_fuzz")
    counts = getattr(fuzz, "COUNTS", None)
    if counts:
        total = sum(counts.values())
        parts = ", ".join(f"{suite} exit {status}: {n}" for (suite, status), n in sorted(counts.items(), key=str))
        terminalreporter.write_line(f"hardening fuzz: {total} generated cases run ({parts})")
