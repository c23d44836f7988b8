"""The Python API for files (issue 23): quatanim.load/save and one function per command.

Each function is run against the command on the same input: the bytes written and the report must be
the same. The CLI runs in this process (``quatanim.cli.main``) and, for outputs, also as a batch
(``--out-dir``, which runs the per-file tasks through :func:`quatanim.batch.tasks.run_one`, another
way in). Defaults and option names are compared between the click commands and the signatures.
Warnings are Python warnings: ``python -W error`` makes them exceptions.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import json
import math
import pkgutil
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import quatanim
from quatanim import api, choices
from quatanim.errors import InputError, OutputError, QuatanimWarning, UsageError

from conftest import run_cli_in_process

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"
BAD = ROOT / "tests" / "bad_inputs"


def cli(*argv, cwd=None):
    result = run_cli_in_process([str(a) for a in argv], cwd=cwd)
    assert result.exception is None, result.exception
    return result


# -- same bytes, same report ----------------------------------------------------------------------

RESAMPLE_CASES = [
    ("walk_cycle.csv", "out.csv", ["--fps", "30", "--method", "squad", "--loop"],
     dict(fps=30, method="squad", loop=True)),
    ("rig.glb", "out.glb", ["--fps", "60"], dict(fps=60)),
    ("rig.glb", "out.glb", ["--fps", "24", "--animation", "walk", "--start", "0.1", "--end", "0.9"],
     dict(fps=24, animations=["walk"], start=0.1, end=0.9)),
    ("walk.bvh", "out.csv", ["--fps", "30", "--method", "slerp"], dict(fps=30, method="slerp")),
    ("rig.csv", "out.npy", ["--fps", "30", "--matrices"], dict(fps=30, matrices=True)),
    ("interpolations.gltf", "out.gltf", ["--fps", "30"], dict(fps=30)),
    ("walk_cycle.csv", "out.glb", ["--fps", "60", "--method", "squad", "--to", "cubic", "--tolerance", "0.1deg"],
     dict(fps=60, method="squad", to="cubic", tolerance="0.1deg")),
    ("rig.glb", "out.glb", ["--fps", "30", "--compress", "meshopt"], dict(fps=30, compress="meshopt")),
]


def _record(report_path: Path) -> dict:
    record = json.loads(report_path.read_text())["files"][0]
    record.pop("seconds"), record.pop("output")
    return record


def _same_record(result, report_path: Path) -> None:
    """The --report record of the command is the function's result (but for the time and the output's name)."""
    record = result.as_dict()
    record.pop("seconds"), record.pop("output")
    assert json.loads(json.dumps(record)) == _record(report_path)


@pytest.mark.parametrize("name, output, argv, kwargs", RESAMPLE_CASES,
                         ids=[f"{c[0]} {' '.join(c[2])}" for c in RESAMPLE_CASES])
def test_resample_file_writes_what_the_command_writes(tmp_path, name, output, argv, kwargs):
    source = SAMPLES / name
    by_cli, by_api = tmp_path / "cli", tmp_path / "api"
    by_cli.mkdir(), by_api.mkdir()
    done = cli("resample", source, *argv, "-o", by_cli / output, "--report", by_cli / "report.json")
    assert done.status == 0, done.stderr
    result = quatanim.resample_file(str(source), str(by_api / output), **kwargs)
    assert (by_api / output).read_bytes() == (by_cli / output).read_bytes()
    _same_record(result, by_cli / "report.json")
    assert result.status == "written" and result.output == str(by_api / output)
    # and as a batch (the tasks in quatanim.batch.run_one): the same bytes again
    batch = tmp_path / "batch"
    suffix = Path(output).suffix[1:]
    done = cli("resample", source, *argv, "--out-dir", batch, "--format", suffix)
    assert done.status == 0, done.stderr
    assert (batch / (Path(name).stem + Path(output).suffix)).read_bytes() == (by_api / output).read_bytes()


REDUCE_CASES = [
    ("rig.glb", "out.glb", ["--tolerance", "0.1deg"], dict(tolerance="0.1deg")),
    ("rig.glb", "out.glb", ["--tolerance", "0.05deg", "--method", "cubic", "--quantize", "int16"],
     dict(tolerance=math.radians(0.05), method="cubic", quantize="int16")),
    ("walk.bvh", "out.csv", ["--tolerance", "0.5deg", "--method", "squad", "--distance", "0.1"],
     dict(tolerance="0.5deg", method="squad", distance=0.1)),
    ("rig.csv", "out.json", ["--tolerance", "1deg", "--position-tolerance", "0.001"],
     dict(tolerance="1deg", position_tolerance=0.001)),
]


@pytest.mark.parametrize("name, output, argv, kwargs", REDUCE_CASES, ids=[" ".join(c[2]) for c in REDUCE_CASES])
def test_reduce_file_writes_and_reports_what_the_command_does(tmp_path, name, output, argv, kwargs):
    source = SAMPLES / name
    by_cli, by_api = tmp_path / "cli", tmp_path / "api"
    by_cli.mkdir(), by_api.mkdir()
    done = cli("reduce", source, *argv, "-o", by_cli / output, "--report", by_cli / "report.json")
    assert done.status == 0, done.stderr
    report = quatanim.reduce_file(str(source), str(by_api / output), **kwargs)
    assert (by_api / output).read_bytes() == (by_cli / output).read_bytes()
    document = json.loads((by_cli / "report.json").read_text())
    assert (document.pop("input"), document.pop("output")) == (str(source), str(by_cli / output))
    mine = json.loads(json.dumps(report.to_dict()))
    assert mine.pop("seconds") > 0 and document.pop("seconds") > 0
    assert mine == document
    printed = report.summary().strip().splitlines()[:-1]  # the last line is the time taken
    assert done.stderr.strip().splitlines()[-len(printed) - 1:-1] == printed


CONVERT_CASES = [
    ("euler-to-quat", "quat-to-euler", dict(order="ZYX"), ["--order", "ZYX"]),
    ("quat-to-euler", None, dict(order="ZXY", continuous=False), ["--order", "ZXY", "--no-continuous"]),
    ("quat-to-euler", None, dict(order="xyz", degrees=False), ["--order", "xyz", "--radians"]),
    ("quat-to-matrix", None, {}, []),
    ("matrix-to-quat", "quat-to-matrix", {}, []),
]


@pytest.mark.parametrize("conversion, make_input, kwargs, argv", CONVERT_CASES,
                         ids=[f"{c[0]} {' '.join(c[3])}" for c in CONVERT_CASES])
def test_convert_file_writes_what_the_command_writes(tmp_path, conversion, make_input, kwargs, argv):
    source = SAMPLES / "rig.csv"
    if make_input:  # a table of the kind this conversion reads, made by the command's inverse
        made = tmp_path / "input.csv"
        extra = ["--order", "ZYX"] if make_input == "quat-to-euler" else []
        assert cli("convert", make_input, source, *extra, "-o", made).status == 0
        source = made
    done = cli("convert", conversion, source, *argv, "-o", tmp_path / "cli.csv", "--report", tmp_path / "report.json")
    assert done.status == 0, done.stderr
    result = quatanim.convert_file(str(source), str(tmp_path / "api.csv"), conversion, **kwargs)
    assert (tmp_path / "api.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    _same_record(result, tmp_path / "report.json")


CHECKED = [SAMPLES / "rig.glb", SAMPLES / "walk.bvh", SAMPLES / "walk_cycle.csv", SAMPLES / "interpolations.gltf",
           SAMPLES / "quantized.gltf", BAD / "csv_decreasing_time.csv", ROOT / "tests" / "corpus" / "rig_cc.glb"]


@pytest.mark.parametrize("path", CHECKED, ids=[p.name for p in CHECKED])
@pytest.mark.parametrize("max_step", ["180deg", "5deg"])
def test_check_file_finds_what_the_command_reports(path, max_step):
    done = cli("check", path, "--max-step", max_step, "--json")
    findings = quatanim.check_file(str(path), max_step=max_step)
    document = json.loads(done.stdout)
    assert [f.as_dict() for f in findings] == document["findings"]
    assert done.status == (1 if quatanim.check.failed(findings) else 0)


def test_check_finds_something_in_these_files():
    """The comparison above is not between two empty lists only."""
    assert quatanim.check_file(str(SAMPLES / "walk_cycle.csv"), max_step="5deg")
    assert quatanim.check_file(str(BAD / "csv_decreasing_time.csv"))


INSPECTED = [SAMPLES / "rig.glb", SAMPLES / "walk.bvh", SAMPLES / "rig.csv", SAMPLES / "sparse.glb",
             SAMPLES / "multi_animation.glb"]


@pytest.mark.parametrize("path", INSPECTED, ids=[p.name for p in INSPECTED])
def test_inspect_file_is_the_json_document(path):
    done = cli("inspect", path, "--json", "--unit-tolerance", "0.01")
    assert done.status == 0, done.stderr
    assert json.loads(done.stdout) == json.loads(json.dumps(quatanim.inspect_file(str(path), unit_tolerance=0.01)))


def test_diff_files_to_dict_is_the_json_document(tmp_path):
    reduced = tmp_path / "small.glb"
    quatanim.reduce_file(str(SAMPLES / "rig.glb"), str(reduced), tolerance="0.5deg")
    for argv, kwargs in (([], {}), (["--fps", "90"], dict(fps=90)), (["--distance", "0.2"], dict(distance=0.2))):
        done = cli("diff", SAMPLES / "rig.glb", reduced, "--json", *argv)
        assert done.status == 0, done.stderr
        report = quatanim.diff_files(str(SAMPLES / "rig.glb"), str(reduced), **kwargs)
        assert json.loads(done.stdout) == json.loads(json.dumps(report.to_dict()))
        assert report.channels and max(channel.max for channel in report.channels) > 0


def test_load_and_save_round_trip_as_the_command_writes(tmp_path):
    asset = quatanim.load(SAMPLES / "rig.glb")
    quatanim.save(asset, tmp_path / "copy.glb")
    again = quatanim.load(str(tmp_path / "copy.glb"))
    assert [t.times.tolist() for c in again.clips for t in c.tracks] == \
           [t.times.tolist() for c in asset.clips for t in c.tracks]
    # save of a loaded CSV writes what `resample --method step` at the keys would not change: the table
    asset = quatanim.load(str(SAMPLES / "rig.csv"), format="csv")
    quatanim.save(asset, str(tmp_path / "rig.txt"), format="csv")
    assert quatanim.load(str(tmp_path / "rig.txt"), format="csv").clips[0].tracks[0].times.tolist() == \
           asset.clips[0].tracks[0].times.tolist()


# -- errors are quatanim's ------------------------------------------------------------------------

USAGE = [
    ("resample", ["--fps", "30", "--matrices", "-o", "{out}.glb"], dict(fps=30, matrices=True), ".glb"),
    ("resample", ["--fps", "30", "--to", "cubic", "-o", "{out}.glb"], dict(fps=30, to="cubic"), ".glb"),
    ("resample", ["--fps", "30", "--to", "cubic", "--tolerance", "1deg", "-o", "{out}.csv"],
     dict(fps=30, to="cubic", tolerance="1deg"), ".csv"),
    ("resample", ["--fps", "30", "--compress", "meshopt", "-o", "{out}.csv"], dict(fps=30, compress="meshopt"), ".csv"),
    ("resample", ["--fps", "30", "--start", "2", "--end", "1", "-o", "{out}.csv"], dict(fps=30, start=2, end=1), ".csv"),
    ("reduce", ["--tolerance", "1deg", "--method", "cubic", "-o", "{out}.csv"], dict(tolerance="1deg", method="cubic"),
     ".csv"),
    ("reduce", ["--tolerance", "1deg", "--method", "squad", "-o", "{out}.glb"], dict(tolerance="1deg", method="squad"),
     ".glb"),
    ("reduce", ["--tolerance", "0.001deg", "--quantize", "int8", "-o", "{out}.glb"],
     dict(tolerance="0.001deg", quantize="int8"), ".glb"),
]


@pytest.mark.parametrize("command, argv, kwargs, suffix", USAGE, ids=[" ".join(c[1]) for c in USAGE])
def test_usage_errors_are_the_command_usage_errors(tmp_path, command, argv, kwargs, suffix):
    out = tmp_path / "out"
    done = cli(command, SAMPLES / "rig.glb", *[a.format(out=out) for a in argv])
    assert done.status == 2
    function = {"resample": quatanim.resample_file, "reduce": quatanim.reduce_file}[command]
    with pytest.raises(UsageError) as raised:
        function(str(SAMPLES / "rig.glb"), f"{out}{suffix}", **kwargs)
    assert isinstance(raised.value, ValueError) and isinstance(raised.value, quatanim.QuatanimError)
    assert str(raised.value) in " ".join(done.stderr.split())
    assert not list(tmp_path.iterdir())


def test_arguments_out_of_range_are_usage_errors(tmp_path):
    source, out = str(SAMPLES / "walk_cycle.csv"), str(tmp_path / "out.csv")
    for kwargs, message in ((dict(fps=0), "expected --fps to be a finite number > 0, got 0"),
                            (dict(fps=math.inf), "expected --fps to be a finite number > 0, got inf"),
                            (dict(fps=30, method="cubic"), "expected --method to be one of auto, slerp, squad, step"),
                            (dict(fps=30, format="txt"), "expected --format to be one of csv, npy, json, gltf, glb"),
                            (dict(fps=30, input_format="fbx"), "expected --input-format to be one of csv, motive, gltf")):
        with pytest.raises(UsageError, match=message.replace("+", r"\+")):
            quatanim.resample_file(source, out, **kwargs)
    with pytest.raises(UsageError, match="a number of radians or a string with its unit"):
        quatanim.reduce_file(source, out, tolerance="0.1")  # degrees on the command line; ambiguous here
    with pytest.raises(UsageError, match="expected --max-step to be a finite number > 0"):
        quatanim.check_file(source, max_step=-1.0)
    with pytest.raises(UsageError, match="quat-to-euler needs --order"):
        quatanim.convert_file(source, out, "quat-to-euler")
    with pytest.raises(UsageError, match="expected three of x, y, z"):
        quatanim.convert_file(source, out, "quat-to-euler", order="XXY")
    with pytest.raises(UsageError, match="expected conversion to be one of euler-to-quat"):
        quatanim.convert_file(source, out, "quat-to-axis")
    assert not list(tmp_path.iterdir())


def test_data_and_write_errors_are_input_and_output_errors(tmp_path):
    with pytest.raises(InputError, match="expected an existing, readable CSV file"):
        quatanim.load(str(tmp_path / "missing.csv"))
    with pytest.raises(InputError, match="csv_nan_in_w.csv"):
        quatanim.resample_file(str(BAD / "csv_nan_in_w.csv"), str(tmp_path / "out.csv"), fps=30)
    with pytest.raises(InputError, match="no animation 'run'"):
        quatanim.resample_file(str(SAMPLES / "rig.glb"), str(tmp_path / "out.glb"), fps=30, animations=["run"])
    with pytest.raises(OutputError):
        quatanim.resample_file(str(SAMPLES / "rig.csv"), str(tmp_path / "no" / "such" / "out.csv"), fps=30)
    copy = tmp_path / "rig.csv"
    shutil.copy(SAMPLES / "rig.csv", copy)
    with pytest.raises(OutputError):  # the output is the input: refused without overwrite, as -o does
        quatanim.resample_file(str(copy), str(copy), fps=30)
    assert copy.read_bytes() == (SAMPLES / "rig.csv").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rig.csv"]


# -- the same names and defaults as the CLI ---------------------------------------------------------

#: click parameter names that are not arguments of the functions: how results are shown, many files
SHOWN_OR_BATCH = {"as_json", "report", "plot_path", "jobs", "fail_fast", "scheduler", "out_dir", "force", "wait",
                  "force_unlock", "inputs", "input", "a", "b", "output"}
#: diff's gate: arguments of the report's ``failures`` (checked below)
GATE = {"tolerance", "tolerance_distance", "allow_missing"}


def _commands():
    from quatanim.cli import check, convert, diff, inspect as inspect_command, reduce, resample

    yield "resample", resample.resample, quatanim.resample_file
    yield "reduce", reduce.reduce, quatanim.reduce_file
    for name in ("euler-to-quat", "quat-to-euler", "matrix-to-quat", "quat-to-matrix"):
        yield "convert", convert.convert.commands[name], quatanim.convert_file
    yield "check", check.check, quatanim.check_file
    yield "inspect", inspect_command.inspect, quatanim.inspect_file
    yield "diff", diff.diff, quatanim.diff_files


@pytest.mark.parametrize("command, click_command, function", list(_commands()),
                         ids=[f"{c[0]} {c[1].name}" for c in _commands()])
def test_options_have_the_same_names_and_defaults(command, click_command, function):
    import click

    signature = inspect.signature(function).parameters
    table = choices.COMMAND_DEFAULTS[command]
    seen = set()
    for param in click_command.params:
        if not isinstance(param, (click.Option, click.Argument)) or not param.expose_value:
            continue
        name = {"fmt": "format"}.get(param.name, param.name)
        if name in SHOWN_OR_BATCH:
            continue
        if command == "diff" and name == "overwrite":  # of the --plot picture
            continue
        if command == "diff" and name in GATE:
            from quatanim.diff import DiffReport

            assert name in inspect.signature(DiffReport.failures).parameters
            continue
        assert name in signature, f"--{name.replace('_', '-')} of {click_command.name} is not an argument"
        seen.add(name)
        default = signature[name].default
        if default is inspect.Parameter.empty:  # required in both
            assert param.required, name
            continue
        ctx = click.Context(click_command)
        given = param.get_default(ctx)
        if type(given).__name__ == "Sentinel":  # click >= 8.3: no default given
            given = None
        if param.multiple:
            value = tuple(given or ())
        else:
            value = param.type_cast_value(ctx, given) if given is not None else None
        if param.callback is not None:  # what the command receives (--columns: a mapping, or None)
            value = param.callback(ctx, param, value)
        assert value == default == table[name], (name, value, default, table[name])
    assert set(table) == {name for name, p in signature.items() if p.default is not inspect.Parameter.empty}


def test_library_defaults_are_the_table_of_defaults():
    import quatanim.check
    import quatanim.diff
    import quatanim.inspect
    import quatanim.io
    import quatanim.reduce
    import quatanim.resample

    assert quatanim.check.DEFAULTS["max_step"] == choices.COMMAND_DEFAULTS["check"]["max_step"] == math.pi
    assert quatanim.inspect.UNIT_TOLERANCE == choices.COMMAND_DEFAULTS["inspect"]["unit_tolerance"]
    for name in ("fps", "distance", "shell"):
        assert quatanim.diff.DEFAULTS[name] == choices.COMMAND_DEFAULTS["diff"][name]
    assert quatanim.resample.DEFAULTS["method"] == choices.COMMAND_DEFAULTS["resample"]["method"]
    assert quatanim.reduce.DEFAULTS["method"] == choices.COMMAND_DEFAULTS["reduce"]["method"]
    assert quatanim.io.INPUT_FORMATS is choices.INPUT_FORMATS


# -- warnings are Python warnings -------------------------------------------------------------------


def test_warnings_reach_catch_warnings_and_the_record(tmp_path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = quatanim.resample_file(str(SAMPLES / "walk_cycle.csv"), str(tmp_path / "out.csv"), fps=30, start=-1)
    assert [type(w.message) for w in caught] == [quatanim.ClampWarning]
    assert result.warnings == [str(caught[0].message)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", QuatanimWarning)
        with pytest.raises(quatanim.ClampWarning, match=r"clip 'walk_cycle': the range \[-1, 1.1\] s"):
            quatanim.resample_file(str(SAMPLES / "walk_cycle.csv"), str(tmp_path / "strict.csv"), fps=30, start=-1)
    assert not (tmp_path / "strict.csv").exists()


@pytest.mark.parametrize("option", ["error", "error::UserWarning"])
def test_python_W_error_turns_a_quatanim_warning_into_an_exception(tmp_path, option):
    script = ("import quatanim\n"
              "quatanim.resample_file('walk_cycle.csv', 'out.csv', fps=30, start=-1)\n")
    shutil.copy(SAMPLES / "walk_cycle.csv", tmp_path)
    done = subprocess.run([sys.executable, "-W", option, "-c", script], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 1
    assert done.stderr.splitlines()[-1].startswith("quatanim.errors.ClampWarning: clip 'walk_cycle': the range")
    assert not (tmp_path / "out.csv").exists()  # raised before the write: nothing left
    # without -W the same call warns on stderr and writes
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "ClampWarning" in done.stderr and (tmp_path / "out.csv").exists()


def _quatanim_modules():
    for info in pkgutil.walk_packages(quatanim.__path__, "quatanim."):
        if info.name.endswith("__main__"):
            continue
        yield info.name


#: Calls that issue again a warning recorded from quatanim's own code (its category is a variable).
REISSUED = {("quatanim.io.csv.tables", "category")}


def test_every_warning_quatanim_defines_or_issues_is_a_quatanim_warning():
    """Classes: every Warning subclass defined in quatanim. Calls: every ``warnings.warn`` names one."""
    defined = []
    for name in _quatanim_modules():
        try:
            module = importlib.import_module(name)
        except ImportError:  # an optional extra (plot: matplotlib) that is not installed
            continue
        for value in vars(module).values():
            if isinstance(value, type) and issubclass(value, Warning) and value.__module__.startswith("quatanim"):
                defined.append(value)
        source = Path(module.__file__).read_text(encoding="utf-8")
        for node in ast.walk(ast.parse(source)):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "warn"):
                continue
            category = node.args[1] if len(node.args) > 1 else next(
                (k.value for k in node.keywords if k.arg == "category"), None)
            if category is None:  # warnings.warn(SomeWarning(...)): the instance names its class
                first = node.args[0]
                if isinstance(first, ast.Name):  # a variable holding an instance made just above
                    made = [n for n in ast.walk(ast.parse(source)) if isinstance(n, ast.Assign)
                            and any(isinstance(t, ast.Name) and t.id == first.id for t in n.targets)
                            and isinstance(n.value, ast.Call)]
                    assert made, f"{name}:{node.lineno}: warnings.warn without a category"
                    category = made[0].value.func
                else:
                    assert isinstance(first, ast.Call), f"{name}:{node.lineno}: warnings.warn without a category"
                    category = first.func
            assert isinstance(category, ast.Name), f"{name}:{node.lineno}: category is not a plain name"
            if (name, category.id) in REISSUED:
                continue
            value = getattr(module, category.id, None)
            assert isinstance(value, type) and issubclass(value, QuatanimWarning), \
                f"{name}:{node.lineno}: {category.id} is not a QuatanimWarning"
    assert len(set(defined)) >= 8 and all(issubclass(cls, QuatanimWarning) for cls in defined), defined


# -- import quatanim stays free of numpy ------------------------------------------------------------

NO_NUMPY = """
import sys
import quatanim, quatanim.api, quatanim.batch
names = [quatanim.load, quatanim.save, quatanim.resample_file, quatanim.reduce_file, quatanim.convert_file,
         quatanim.check_file, quatanim.inspect_file, quatanim.diff_files, quatanim.batch.run, quatanim.UsageError]
dir(quatanim)
before = "numpy" in sys.modules
quatanim.load(sys.argv[1])
print(before, "numpy" in sys.modules)
"""


def test_import_quatanim_and_its_file_functions_do_not_import_numpy():
    done = subprocess.run([sys.executable, "-c", NO_NUMPY, str(SAMPLES / "walk_cycle.csv")], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "True"]  # not until a function runs (and then it does)


def test_every_public_name_is_exported_and_listed():
    for name in api.__all__:
        assert getattr(quatanim, name) is getattr(api, name)
        assert name in quatanim.__all__ and name in dir(quatanim)
    for name in quatanim.__all__:
        getattr(quatanim, name)
