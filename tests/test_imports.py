"""No second spent on what a command does not use (issue 13).

Each case runs the CLI in a fresh interpreter (a subprocess: nothing imported by
pytest or by other tests is already loaded), then lists ``sys.modules``. A case
fails when a module is loaded that the command does not need:

- numpy for ``--help``, ``--version`` and usage errors (also a command's ``--help``);
- scipy, matplotlib or pygltflib for ``resample``, ``inspect`` and ``check`` of CSV,
  glTF/GLB and BVH files;
- trimesh anywhere (the axis gizmo of a new glTF is stored, not built: see
  :mod:`quatanim.io.gizmo`).

The runner also checks the command's exit status, so a case cannot pass by failing early.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"

#: Runs ``quatanim.cli.main(argv)`` and writes the exit status and ``sorted(sys.modules)`` as JSON
#: to the file named by the first argument.
RUNNER = """
import json, sys
report, argv = sys.argv[1], sys.argv[2:]
from quatanim.cli import main
try:
    main(argv)
    status = 0
except SystemExit as exit_:
    status = exit_.code
with open(report, "w") as out:
    json.dump({"status": status, "modules": sorted(sys.modules),
               "openblas": __import__("os").environ.get("OPENBLAS_NUM_THREADS")}, out)
"""

#: Top-level packages that no command here may load, and those that only some may.
NUMERICAL = ("numpy",)
UNUSED_LIBRARIES = ("scipy", "matplotlib", "pygltflib", "pxr")
NEVER = ("trimesh",)


def loaded(tmp_path: Path, *argv: str, status: int = 0) -> set:
    """Top-level package names loaded by ``quatanim *argv`` in a fresh interpreter."""
    report = tmp_path / "modules.json"
    environment = {key: value for key, value in os.environ.items() if not key.startswith("QUATANIM_")}
    done = subprocess.run([sys.executable, "-c", RUNNER, str(report), *argv], cwd=tmp_path, env=environment,
                          capture_output=True, text=True, timeout=120)
    assert report.exists(), done.stderr
    result = json.loads(report.read_text())
    assert result["status"] == status, (result["status"], done.stderr)
    return {name.split(".")[0] for name in result["modules"]}


def assert_not_loaded(modules: set, forbidden) -> None:
    found = sorted(set(forbidden) & modules)
    assert not found, f"loaded but not used by this command: {', '.join(found)}"


# -- no numpy: help, version, usage errors ---------------------------------------------------------

NO_NUMPY = [
    (["--help"], 0),
    (["-h"], 0),
    (["--version"], 0),
    ([], 2),  # the group without a command prints its help (click: status 2)
    (["resample", "--help"], 0),
    (["reduce", "--help"], 0),
    (["convert", "--help"], 0),
    (["inspect", "--help"], 0),
    (["check", "--help"], 0),
    (["plot", "--help"], 0),
    (["bogus"], 2),  # no such command
    (["resample"], 2),  # missing INPUT
    (["resample", "walk.csv"], 2),  # missing --fps
    (["resample", "walk.csv", "--fps", "-1"], 2),  # --fps not > 0
    (["resample", "walk.csv", "--fps", "30", "--start", "2", "--end", "1"], 2),
    (["resample", "walk.csv", "--fps", "30", "-o", "out.txt"], 2),  # unknown output suffix
    (["resample", "walk.csv", "--fps", "30", "--tolerance", "1deg"], 2),  # --tolerance without --to cubic
    (["reduce", "walk.csv"], 2),  # missing --tolerance
    (["check", "walk.csv", "--max-step", "abc"], 2),
    (["convert", "euler-to-quat", "angles.csv", "--order", "XXY"], 2),
]


@pytest.mark.parametrize("argv,status", NO_NUMPY, ids=[" ".join(a) or "(none)" for a, _ in NO_NUMPY])
def test_help_version_and_usage_errors_do_not_load_numpy(tmp_path, argv, status):
    modules = loaded(tmp_path, *argv, status=status)
    assert "quatanim" in modules
    assert_not_loaded(modules, NUMERICAL + UNUSED_LIBRARIES + NEVER)


# -- resample, inspect, check of each input format ------------------------------------------------

INPUTS = {
    "csv": SAMPLES / "rig.csv",
    "gltf": SAMPLES / "interpolations.gltf",
    "glb": SAMPLES / "multi_animation.glb",
    "bvh": SAMPLES / "walk.bvh",
}


def _commands():
    for fmt, path in INPUTS.items():
        yield f"resample {fmt} to csv", ["resample", str(path), "--fps", "30", "-o", "out.csv"], 0
        yield f"resample {fmt} to glb", ["resample", str(path), "--fps", "30", "-o", "out.glb"], 0
        yield f"inspect {fmt}", ["inspect", str(path)], 0
        yield f"inspect {fmt} --json", ["inspect", str(path), "--json"], 0
        yield f"check {fmt}", ["check", str(path)], None


COMMANDS = list(_commands())


@pytest.mark.parametrize("argv,status", [(a, s) for _, a, s in COMMANDS], ids=[name for name, _, _ in COMMANDS])
def test_commands_load_only_what_they_use(tmp_path, argv, status):
    if status is None:  # check exits 1 when a sample has findings on purpose; either is a finished run
        report = tmp_path / "modules.json"
        subprocess.run([sys.executable, "-c", RUNNER, str(report), *argv], cwd=tmp_path, capture_output=True,
                       timeout=120)
        result = json.loads(report.read_text())
        assert result["status"] in (0, 1)
        modules = {name.split(".")[0] for name in result["modules"]}
    else:
        modules = loaded(tmp_path, *argv, status=status)
    assert "numpy" in modules  # the command really ran
    assert_not_loaded(modules, UNUSED_LIBRARIES + NEVER)


def test_the_runner_sees_a_module_that_is_loaded(tmp_path):
    """The check can fail: plotting does load matplotlib."""
    pytest.importorskip("matplotlib")
    modules = loaded(tmp_path, "plot", str(SAMPLES / "walk_cycle.csv"), "-o", "curves.png")
    assert "matplotlib" in modules


def test_method_choices_and_defaults_are_the_library_own():
    """The CLI reads ``--method`` choices and defaults from quatanim.choices, the very objects the library uses."""
    import quatanim.reduce
    import quatanim.resample
    from quatanim.cli.options import library_constant

    for module in (quatanim.resample, quatanim.reduce):
        for name in ("METHODS", "DEFAULTS"):
            assert library_constant(module.__name__, name) is getattr(module, name), (module.__name__, name)
    assert library_constant("quatanim.resample", "GRID_TOLERANCE") == quatanim.resample.GRID_TOLERANCE


def test_blas_runs_one_thread_unless_the_user_says_otherwise(tmp_path):
    """The CLI sets OPENBLAS_NUM_THREADS=1 before numpy is imported (OpenBLAS's thread pool costs start-up
    and quatanim does not use it); a value the user set is kept."""
    argv = [str(SAMPLES / "walk_cycle.csv"), "--fps", "30", "-o", "out.csv"]
    for given, expected in ((None, "1"), ("3", "3")):
        environment = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
        if given is not None:
            environment["OPENBLAS_NUM_THREADS"] = given
        report = tmp_path / "modules.json"
        subprocess.run([sys.executable, "-c", RUNNER, str(report), "resample", *argv], cwd=tmp_path,
                       env=environment, capture_output=True, timeout=120, check=True)
        result = json.loads(report.read_text())
        assert result["status"] == 0 and result["openblas"] == expected


# -- the standard library too: what a GLB resample does not need ----------------------------------

#: Modules a resample of a small GLB (no data URIs, too little work for threads) does not need:
#: logging (quatanim logs through quatanim._log until something else loaded it), and URI handling.
GLB_UNUSED_STDLIB = ("logging", "urllib", "base64", "ipaddress", "concurrent")


def test_small_glb_resample_loads_no_logging_and_no_uri_handling(tmp_path):
    modules = loaded(tmp_path, "resample", str(SAMPLES / "multi_animation.glb"), "--fps", "30", "-o", "out.glb")
    assert "numpy" in modules and (tmp_path / "out.glb").exists()
    assert_not_loaded(modules, GLB_UNUSED_STDLIB)


def test_the_verbose_flag_still_logs(tmp_path):
    """-v loads logging and shows INFO lines; -vv also DEBUG (both go through quatanim._log)."""
    argv = [sys.executable, "-m", "quatanim"]
    sample = str(SAMPLES / "rig.csv")
    once = subprocess.run([*argv, "-v", "resample", sample, "--fps", "30", "-o", "out.csv"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    twice = subprocess.run([*argv, "-vv", "resample", sample, "--fps", "30", "-o", "out.csv"], cwd=tmp_path,
                           capture_output=True, text=True, timeout=120)
    assert once.returncode == twice.returncode == 0
    assert f"INFO: {sample}: 24 keys, 4 node(s)" in once.stderr.splitlines()
    assert "DEBUG:" not in once.stderr
    assert "DEBUG: sampling 4 slerp track(s) of width 4 at 61 times" in twice.stderr.splitlines()


def test_lazy_logger_records_name_the_caller(caplog):
    """Once logging is in use, a record names quatanim's module, function and line (not quatanim._log's)."""
    import logging

    from quatanim._log import get_logger

    logger = get_logger("quatanim.example")
    with caplog.at_level(logging.DEBUG, logger="quatanim.example"):
        logger.info("%d keys", 3); line = sys._getframe().f_lineno  # noqa: E702 - the line of the call
        logger.debug("detail")
    first, second = caplog.records
    assert (first.name, first.levelname, first.getMessage()) == ("quatanim.example", "INFO", "3 keys")
    assert (first.funcName, first.lineno, Path(first.pathname).name) == (
        "test_lazy_logger_records_name_the_caller", line, "test_imports.py")
    assert (second.levelname, second.getMessage()) == ("DEBUG", "detail")
