"""The CLI's error contract (quatanim/cli/__init__.py, the global options in cli/options.py).

- exit 0 success, 1 bad data or failed write, 2 usage error;
- exactly one stderr line per error, ``Error: <where>: <what was wrong>; <what was expected>``;
- never a Python traceback, unless ``--debug`` or ``QUATANIM_DEBUG=1`` asks for it;
- warnings as ``Warning: …``, hidden by ``-q``, errors (exit 1) under ``--strict``;
- every command accepts the global options.

Most cases run ``quatanim fake KIND`` (a test-only command from conftest) in this process; the
ones about tracebacks, stdout on a full device and the real commands run subprocesses.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys

import click
import pytest

import quatanim.cli
from quatanim.cli import COMMANDS, cli

pytestmark = pytest.mark.usefixtures("fake_command")

TRACEBACK = "Traceback (most recent call last)"


def only_line(result) -> str:
    assert result.exception is None, f"main let {result.exception!r} escape"
    assert TRACEBACK not in result.stderr
    lines = result.stderr_lines
    assert len(lines) == 1, f"expected exactly one stderr line, got {lines}"
    return lines[0]


def test_success_exit_0(run_cli, tmp_path):
    result = run_cli(["fake", "ok", "-o", tmp_path / "out.csv", "--size", "3"])
    assert (result.status, result.stderr) == (0, "")
    assert (tmp_path / "out.csv").read_text() == "0,1,0,0,0\n1,1,0,0,0\n2,1,0,0,0\n"


def test_input_error_exit_1(run_cli):
    result = run_cli(["fake", "input-error"])
    assert result.status == 1
    assert only_line(result) == "Error: walk.csv:17: column 'w' is not a number ('abc'); expected a decimal number"
    assert result.stdout == b""


def test_failure_mid_write_leaves_nothing(run_cli, tmp_path):
    out = tmp_path / "out.csv"
    out.write_text("previous\n")
    result = run_cli(["fake", "fail-mid-write", "-o", out])
    assert result.status == 1
    assert only_line(result) == "Error: walk.csv:101: row 101 is bad; expected a number"
    assert out.read_text() == "previous\n"
    assert sorted(os.listdir(tmp_path)) == ["out.csv"]


def test_multiline_message_printed_as_one_line(run_cli):
    result = run_cli(["fake", "multiline"])
    assert result.status == 1
    assert only_line(result) == "Error: walk.csv: first line second line; expected one line"


def test_missing_file_os_error(run_cli, tmp_path):
    result = run_cli(["fake", "missing-file"], cwd=tmp_path)
    assert result.status == 1
    assert only_line(result) == "Error: missing.csv: no such file or directory; expected an existing file"


def test_internal_error_is_one_line_without_traceback(run_cli):
    result = run_cli(["fake", "internal"])
    assert result.status == 1
    line = only_line(result)
    assert line.startswith("Error: internal error (ZeroDivisionError: division by zero)")
    assert "--debug" in line and "QUATANIM_DEBUG=1" in line


def test_memory_error(run_cli):
    result = run_cli(["fake", "memory"])
    assert result.status == 1
    assert only_line(result) == "Error: out of memory; expected an input small enough for this machine"


def test_ctx_exit_status_is_kept(run_cli):
    """A command exiting with its own status (``check`` finding problems exits 1) is not turned into 0."""
    assert run_cli(["fake", "exit3"]).status == 3


def test_output_error_exit_1(run_cli, tmp_path):
    result = run_cli(["fake", "ok", "-o", tmp_path / "nowhere" / "out.csv"])
    assert result.status == 1
    assert only_line(result) == (
        f"Error: {tmp_path / 'nowhere' / 'out.csv'}: cannot write: directory {str(tmp_path / 'nowhere')!r} "
        "does not exist; expected an existing directory"
    )


def test_output_is_input(run_cli, tmp_path):
    source = tmp_path / "walk.csv"
    source.write_text("keep me\n")
    result = run_cli(["fake", "ok", "--input", "walk.csv", "-o", "walk.csv"], cwd=tmp_path)
    assert result.status == 1
    assert only_line(result) == (
        "Error: walk.csv: output is the input file 'walk.csv'; expected a different output path, "
        "or --overwrite to replace the input"
    )
    assert source.read_text() == "keep me\n"
    result = run_cli(["fake", "ok", "--input", "walk.csv", "-o", "walk.csv", "--overwrite", "--size", "1"],
                     cwd=tmp_path)
    assert result.status == 0
    assert source.read_text() == "0,1,0,0,0\n"


# --- usage errors ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["fake", "usage"], "Error: Invalid value for '--fps': expected a finite number > 0, got -1.0; "
                            "see 'quatanim fake --help'"),
        (["fake", "ok", "--size", "many"], "Error: Invalid value for '--size': 'many' is not a valid integer; "
                                            "see 'quatanim fake --help'"),
        (["fake"], "Error: Missing argument 'KIND'; see 'quatanim fake --help'"),
        (["fake", "ok", "--no-such-option"], "Error: No such option '--no-such-option'; see 'quatanim fake --help'"),
        (["no-such-command"], "Error: No such command 'no-such-command'; see 'quatanim --help'"),
    ],
)
def test_usage_errors_exit_2_one_line(run_cli, argv, expected):
    result = run_cli(argv)
    assert result.status == 2
    assert only_line(result) == expected


def test_no_arguments_shows_help(run_cli):
    result = run_cli([])
    assert result.status in (0, 2)
    assert "Usage: quatanim" in result.stderr + result.stdout.decode()
    assert TRACEBACK not in result.stderr


@pytest.mark.parametrize("argv", [["--help"], ["-h"], ["--version"], ["-V"], ["fake", "--help"]])
def test_help_and_version_exit_0(run_cli, argv):
    result = run_cli(argv)
    assert result.status == 0 and result.stderr == ""
    assert result.stdout


# --- warnings, -q, --strict ----------------------------------------------------------------------


def test_warning_printed_and_run_succeeds(run_cli, tmp_path):
    result = run_cli(["fake", "warn", "-o", tmp_path / "o.csv"])
    assert result.status == 0
    assert result.stderr_lines == ["Warning: walk.csv:3: quaternion norm 0.98 renormalised; expected |q| = 1"]
    assert (tmp_path / "o.csv").exists()


@pytest.mark.parametrize("argv", [["-q", "fake", "warn"], ["fake", "warn", "-q"], ["--quiet", "fake", "warn"]])
def test_quiet_hides_warnings(run_cli, tmp_path, argv):
    result = run_cli([*argv, "-o", tmp_path / "o.csv"])
    assert (result.status, result.stderr) == (0, "")


@pytest.mark.parametrize("argv", [["--strict", "fake", "warn"], ["fake", "warn", "--strict"]])
def test_strict_turns_warnings_into_errors(run_cli, tmp_path, argv):
    out = tmp_path / "o.csv"
    result = run_cli([*argv, "-o", out])
    assert result.status == 1
    assert only_line(result) == "Error: walk.csv:3: quaternion norm 0.98 renormalised; expected |q| = 1"
    assert not out.exists()


def test_strict_and_quiet_still_fails(run_cli, tmp_path):
    result = run_cli(["-q", "--strict", "fake", "warn", "-o", tmp_path / "o.csv"])
    assert result.status == 1
    assert only_line(result).startswith("Error: walk.csv:3:")


def test_settings_do_not_leak_between_runs(run_cli, tmp_path):
    """In-process runs (the fuzz suite) each start from the defaults."""
    assert run_cli(["--strict", "fake", "warn", "-o", tmp_path / "a.csv"]).status == 1
    second = run_cli(["fake", "warn", "-o", tmp_path / "b.csv"])
    assert second.status == 0 and second.stderr_lines[0].startswith("Warning:")
    assert run_cli(["-q", "fake", "warn", "-o", tmp_path / "c.csv"]).stderr == ""
    third = run_cli(["fake", "warn", "-o", tmp_path / "d.csv"])
    assert third.stderr_lines[0].startswith("Warning:")
    assert not quatanim.cli.state.strict and not quatanim.cli.state.quiet


def test_foreign_warning_is_shown_as_internal(run_cli, tmp_path):
    """A warning that is not quatanim's (numpy's overflow, say) is a bug to report, not a message."""
    result = run_cli(["fake", "foreign-warn", "-o", tmp_path / "o.csv"])
    assert result.status == 0
    assert result.stderr_lines == [
        "Warning: internal warning (RuntimeWarning: overflow encountered in multiply); rerun with --debug or "
        "QUATANIM_DEBUG=1 and report it"
    ]
    assert run_cli(["fake", "foreign-warn", "-q", "-o", tmp_path / "p.csv"]).stderr == ""
    strict = run_cli(["fake", "foreign-warn", "--strict", "-o", tmp_path / "s.csv"])
    assert strict.status == 0, "--strict is about quatanim's warnings"


def test_same_warning_printed_again_on_the_next_run(run_cli, tmp_path):
    for name in "ab":
        result = run_cli(["fake", "warn", "-o", tmp_path / f"{name}.csv"])
        assert len(result.stderr_lines) == 1


# --- tracebacks only on request (subprocesses: main re-raises) -----------------------------------


def run_fake(fake_driver, *argv, env=None, **kwargs):
    environment = {**os.environ, **(env or {})}
    environment.pop("QUATANIM_DEBUG", None) if env is None or "QUATANIM_DEBUG" not in env else None
    return subprocess.run([*fake_driver, *argv], capture_output=True, text=True, timeout=60, env=environment,
                          **kwargs)


@pytest.mark.parametrize("kind", ["internal", "input-error"])
def test_no_traceback_by_default(fake_driver, kind):
    result = run_fake(fake_driver, "fake", kind)
    assert result.returncode == 1
    assert TRACEBACK not in result.stderr
    assert len(result.stderr.splitlines()) == 1


@pytest.mark.parametrize(
    "argv, env",
    [(["--debug", "fake", "internal"], None), (["fake", "internal", "--debug"], None),
     (["fake", "internal"], {"QUATANIM_DEBUG": "1"}), (["fake", "input-error", "--debug"], None)],
)
def test_debug_shows_traceback(fake_driver, argv, env):
    result = run_fake(fake_driver, *argv, env=env)
    assert result.returncode == 1
    assert TRACEBACK in result.stderr


@pytest.mark.parametrize("value", ["0", "", "no"])
def test_debug_variable_off_values(fake_driver, value):
    result = run_fake(fake_driver, "fake", "internal", env={"QUATANIM_DEBUG": value})
    assert TRACEBACK not in result.stderr


# --- standard output on a full device, or closed early ------------------------------------------


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("kind", ["ok", "echo"])
def test_stdout_on_full_device(fake_driver, kind):
    """``quatanim … > /dev/full``: through open_output ("ok") or click.echo of a report ("echo")."""
    with open("/dev/full", "wb") as full:
        result = subprocess.run([*fake_driver, "fake", kind, "--size", "100000"], stdout=full,
                                stderr=subprocess.PIPE, text=True, timeout=60)
    assert result.returncode == 1
    assert result.stderr.splitlines() == [
        "Error: <stdout>: cannot write: no space left on device; expected a device with enough free space"
        if kind == "ok" else
        "Error: <stdout>: no space left on device; expected a device with enough free space"
    ]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_output_option_on_full_device(fake_driver):
    result = run_fake(fake_driver, "fake", "ok", "-o", "/dev/full")
    assert result.returncode == 1
    assert result.stderr.splitlines() == [
        "Error: /dev/full: cannot write: no space left on device; expected a device with enough free space"
    ]


@pytest.mark.parametrize("kind", ["ok", "echo"])
def test_stdout_closed_by_reader_is_quiet(fake_driver, kind):
    """``quatanim … | head -1``: no message (the reader left on purpose), status 1 (output incomplete)."""
    process = subprocess.Popen([*fake_driver, "fake", kind, "--size", "200000"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE)
    process.stdout.readline()
    process.stdout.close()
    stderr = process.stderr.read().decode()
    process.wait(60)
    assert process.returncode == 1
    assert stderr == ""


# --- every real command takes the global options ----------------------------------------------------


GLOBAL_PARAMETERS = {"quiet", "verbose", "global_strict", "debug"}


def existing_commands():
    names = []
    for name, (module_name, _) in COMMANDS.items():
        if name == "fake":
            continue
        try:
            importlib.import_module(f"quatanim.cli.{module_name}")
        except ModuleNotFoundError as error:
            if error.name == f"quatanim.cli.{module_name}":
                continue
            raise
        names.append(name)
    return names


@pytest.mark.parametrize("name", [n for n in COMMANDS if n != "fake"])
def test_command_has_global_options(name):
    assert name in existing_commands(), f"quatanim/cli/{COMMANDS[name][0]}.py is missing"
    command = cli.get_command(click.Context(cli), name)
    commands = command.commands.values() if isinstance(command, click.Group) else [command]
    for sub in commands:
        present = {param.name for param in sub.params}
        assert GLOBAL_PARAMETERS <= present, (
            f"quatanim {name} {sub.name}: missing {sorted(GLOBAL_PARAMETERS - present)}; "
            "decorate it with @global_options"
        )


@pytest.mark.parametrize("name", [n for n in COMMANDS if n != "fake"])
def test_command_help_exit_0(name):
    assert name in existing_commands(), f"quatanim/cli/{COMMANDS[name][0]}.py is missing"
    result = subprocess.run([sys.executable, "-m", "quatanim", name, "--help"], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    assert "--strict" in result.stdout and "--quiet" in result.stdout


# --- the output contract through the real commands ----------------------------------------------

SAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "samples")


def real(name):
    assert name in existing_commands(), f"quatanim/cli/{COMMANDS[name][0]}.py is missing"


def copy_sample(tmp_path, name):
    target = tmp_path / name
    target.write_bytes(open(os.path.join(SAMPLES, name), "rb").read())
    return target


WRITING_COMMANDS = [
    ("resample", "walk_cycle.csv", ["resample", "{in}", "--fps", "30", "-o", "{out}"]),
    ("resample", "rig.glb", ["resample", "{in}", "--fps", "30", "-o", "{out}"]),
    ("convert", "walk_cycle.csv", ["convert", "quat-to-euler", "{in}", "--order", "ZYX", "-o", "{out}"]),
    ("convert", "walk_cycle.csv", ["convert", "quat-to-matrix", "{in}", "-o", "{out}"]),
    ("reduce", "rig.csv", ["reduce", "{in}", "--tolerance", "1deg", "-o", "{out}"]),
    ("reduce", "rig.glb", ["reduce", "{in}", "--tolerance", "1deg", "-o", "{out}"]),
]


def fill(argv, source, output):
    return [str(source) if a == "{in}" else str(output) if a == "{out}" else a for a in argv]


@pytest.mark.parametrize("command, sample, argv", WRITING_COMMANDS, ids=lambda v: v if isinstance(v, str) else None)
@pytest.mark.parametrize("how", ["same path", "hard link"])
def test_real_output_is_input_refused(run_cli, tmp_path, command, sample, argv, how):
    real(command)
    source = copy_sample(tmp_path, sample)
    before = source.read_bytes()
    output = source
    if how == "hard link":
        output = tmp_path / ("link" + source.suffix)
        os.link(source, output)
    result = run_cli(fill(argv, source.name, output.name), cwd=tmp_path)
    assert result.status == 1
    assert only_line(result) == (
        f"Error: {output.name}: output is the input file {source.name!r}; expected a different output path, "
        "or --overwrite to replace the input"
    )
    assert source.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == sorted({source.name, output.name})


@pytest.mark.parametrize("command, sample, argv", WRITING_COMMANDS, ids=lambda v: v if isinstance(v, str) else None)
def test_real_overwrite_replaces_the_input_atomically(run_cli, tmp_path, command, sample, argv):
    real(command)
    source = copy_sample(tmp_path, sample)
    before = source.read_bytes()
    link = tmp_path / "other_name"
    os.link(source, link)
    result = run_cli(fill(argv, source.name, source.name) + ["--overwrite"], cwd=tmp_path)
    assert result.status == 0, result.stderr
    assert source.read_bytes() != before
    assert link.read_bytes() == before, "--overwrite renames a new file over the input; other names keep the old"
    assert sorted(os.listdir(tmp_path)) == sorted([source.name, "other_name"])


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("argv", [
    ["resample", "walk_cycle.csv", "--fps", "30", "-o", "/dev/full", "--format", "csv"],
    ["resample", "walk_cycle.csv", "--fps", "30", "-o", "/dev/full", "--format", "npy"],
    ["convert", "quat-to-euler", "walk_cycle.csv", "--order", "ZYX", "-o", "/dev/full"],
])
def test_real_output_on_full_device(tmp_path, argv):
    real(argv[0])
    copy_sample(tmp_path, "walk_cycle.csv")
    result = subprocess.run([sys.executable, "-m", "quatanim", *argv], capture_output=True, text=True,
                            cwd=tmp_path, timeout=60)
    assert result.returncode == 1
    assert result.stderr.splitlines() == [
        "Error: /dev/full: cannot write: no space left on device; expected a device with enough free space"
    ]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
@pytest.mark.parametrize("argv", [
    ["resample", "walk_cycle.csv", "--fps", "30"],
    ["resample", "walk_cycle.csv", "--fps", "30", "-o", "-"],
    ["convert", "quat-to-euler", "walk_cycle.csv", "--order", "ZYX"],
    ["inspect", "walk_cycle.csv"],
    ["inspect", "walk_cycle.csv", "--json"],
])
def test_real_stdout_on_full_device(tmp_path, argv):
    real(argv[0])
    copy_sample(tmp_path, "walk_cycle.csv")
    with open("/dev/full", "wb") as full:
        result = subprocess.run([sys.executable, "-m", "quatanim", *argv], stdout=full, stderr=subprocess.PIPE,
                                text=True, cwd=tmp_path, timeout=60)
    assert result.returncode == 1
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and TRACEBACK not in result.stderr, result.stderr
    assert lines[0] in (
        "Error: <stdout>: cannot write: no space left on device; expected a device with enough free space",
        "Error: <stdout>: no space left on device; expected a device with enough free space",
    )


@pytest.mark.parametrize("output", ["no/such/dir/out.csv", "no/out.glb"])
def test_real_output_in_missing_directory(run_cli, tmp_path, output):
    real("resample")
    copy_sample(tmp_path, "walk_cycle.csv")
    result = run_cli(["resample", "walk_cycle.csv", "--fps", "30", "-o", output], cwd=tmp_path)
    assert result.status == 1
    assert only_line(result) == (
        f"Error: {output}: cannot write: directory {os.path.dirname(output)!r} does not exist; "
        "expected an existing directory"
    )
    assert sorted(os.listdir(tmp_path)) == ["walk_cycle.csv"]


@pytest.mark.parametrize("sample", ["walk_cycle.csv", "rig.glb", "walk.bvh"])
def test_real_missing_input(run_cli, tmp_path, sample):
    real("resample")
    missing = "missing" + os.path.splitext(sample)[1]
    result = run_cli(["resample", missing, "--fps", "30", "-o", "out.csv"], cwd=tmp_path)
    assert result.status == 1
    line = only_line(result)
    assert line.startswith(f"Error: {missing}: ") and "no such file" in line.lower() and "; " in line, line
    assert os.listdir(tmp_path) == []


READ_ONLY_RUNS = [
    ["resample", "{rig.csv}", "--fps", "30", "-o", "out.csv"],
    ["resample", "{rig.glb}", "--fps", "30", "-o", "out.glb"],
    ["resample", "{interpolations.gltf}", "--fps", "30", "-o", "out.gltf"],
    ["resample", "{walk.bvh}", "--fps", "30", "-o", "out.csv"],
    ["convert", "quat-to-matrix", "{walk_cycle.csv}", "-o", "out.csv"],
    ["inspect", "{rig.glb}"],
    ["check", "{rig.csv}"],
]


def test_inputs_are_opened_read_only(tmp_path):
    """Every input read-only (mode 0444, enforced even for root by dropping CAP_DAC_OVERRIDE):
    the commands still succeed, and no input changes, not even its modification time."""
    prefix = []
    if os.geteuid() == 0:
        import shutil

        if not shutil.which("setpriv"):
            pytest.skip("running as root without setpriv: permissions are not enforced")
        prefix = ["setpriv", "--bounding-set=-dac_override,-dac_read_search,-fowner"]
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    for name in ("rig.csv", "rig.glb", "interpolations.gltf", "interpolations.bin", "walk.bvh", "walk_cycle.csv"):
        copy_sample(inputs, name)
    stats = {}
    for path in inputs.iterdir():
        path.chmod(0o444)
        stats[path.name] = (path.read_bytes(), path.stat().st_mtime_ns)
    inputs.chmod(0o555)
    try:
        for index, template in enumerate(READ_ONLY_RUNS):
            real(template[0])
            run_dir = tmp_path / f"run{index}"
            run_dir.mkdir()
            argv = [str(inputs / a[1:-1]) if a.startswith("{") else a for a in template]
            result = subprocess.run([*prefix, sys.executable, "-m", "quatanim", *argv], capture_output=True,
                                    text=True, cwd=run_dir, timeout=120)
            assert result.returncode in (0, 1) and TRACEBACK not in result.stderr, (argv, result.stderr)
            if template[0] != "check":
                assert result.returncode == 0, (argv, result.stderr)
    finally:
        inputs.chmod(0o755)
    for path in inputs.iterdir():
        assert (path.read_bytes(), path.stat().st_mtime_ns) == stats[path.name], f"{path.name} was touched"


# --- each kind of warning: one line, -q hides it, --strict makes it an error -----------------------

WARNING_CASES = {
    "renormalised": ("time,w,x,y,z\n0,1,0,0,0\n1,0.99,0,0.1,0\n", ["resample", "k.csv", "--fps", "2", "-o", "o.csv"]),
    "ignored column": ("time,w,x,y,z,note\n0,1,0,0,0,a\n1,1,0,0,0,b\n",
                       ["resample", "k.csv", "--fps", "2", "-o", "o.csv"]),
    "clamped range": ("time,w,x,y,z\n0,1,0,0,0\n1,1,0,0,0\n",
                      ["resample", "k.csv", "--fps", "2", "--start", "-1", "-o", "o.csv"]),
    "gimbal lock": ("time,w,x,y,z\n0,0.7071067811865476,0,0.7071067811865476,0\n",
                    ["convert", "quat-to-euler", "k.csv", "--order", "ZYX", "-o", "o.csv"]),
    "keys 180 degrees apart": ("time,w,x,y,z\n0,1,0,0,0\n1,0,0,0,1\n",
                               ["resample", "k.csv", "--fps", "2", "-o", "o.csv"]),
}


@pytest.mark.parametrize("kind", sorted(WARNING_CASES))
def test_warning_kinds(run_cli, tmp_path, kind):
    data, argv = WARNING_CASES[kind]
    real(argv[0])
    (tmp_path / "k.csv").write_text(data)
    shown = run_cli(argv, cwd=tmp_path)
    assert shown.status == 0, shown.stderr
    assert len(shown.stderr_lines) == 1 and shown.stderr_lines[0].startswith("Warning: "), (
        f"expected one 'Warning: …' line for {kind}, got {shown.stderr_lines}"
    )
    assert "k.csv" in shown.stderr_lines[0] or "'k'" in shown.stderr_lines[0], "a warning should say where"
    assert (tmp_path / "o.csv").exists()
    (tmp_path / "o.csv").unlink()

    quiet = run_cli(["-q", *argv], cwd=tmp_path)
    assert (quiet.status, quiet.stderr) == (0, "")
    (tmp_path / "o.csv").unlink()

    strict = run_cli(["--strict", *argv], cwd=tmp_path)
    assert strict.status == 1
    assert only_line(strict) == "Error: " + shown.stderr_lines[0][len("Warning: "):]
    assert not (tmp_path / "o.csv").exists()


@pytest.mark.parametrize("suffix", [".csv", ".glb", ".npy"])
def test_real_write_failing_half_way(tmp_path, suffix):
    """The file system refuses more bytes mid-write (RLIMIT_FSIZE -> EFBIG, as a full disk would)."""
    import resource
    import signal as signals

    real("resample")
    copy_sample(tmp_path, "rig.csv")
    output = tmp_path / f"out{suffix}"
    output.write_bytes(b"previous output\n")

    def limit():
        signals.signal(signals.SIGXFSZ, signals.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (2048, 2048))

    result = subprocess.run([sys.executable, "-m", "quatanim", "resample", "rig.csv", "--fps", "120", "-o",
                             output.name], capture_output=True, text=True, cwd=tmp_path, timeout=60,
                            preexec_fn=limit, restore_signals=False)
    assert result.returncode == 1
    assert result.stderr.splitlines() == [
        f"Error: {output.name}: cannot write: file too large; expected room for the output within the file size limit"
    ]
    assert output.read_bytes() == b"previous output\n"
    assert sorted(os.listdir(tmp_path)) == sorted(["rig.csv", output.name])
