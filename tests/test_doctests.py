"""The API reference (issue 23): every public name is documented, and every example in it runs.

Public names are ``quatanim.__all__`` and ``quatanim.batch.__all__``. Each function's docstring has
numpydoc sections Parameters (when it takes any), Returns, Raises and Examples; each class Parameters
(when its constructor takes any) and Examples; each public method of those classes a docstring.

The examples of every module that ``make docs`` renders (``DOC_MODULES`` in the Makefile, one list)
run as doctests, in a scratch folder that holds ``samples/`` (the examples read the bundled samples
and write beside them), so what the reference shows is what the code does.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import os
import re
from pathlib import Path

import pytest

import quatanim
import quatanim.batch

ROOT = Path(__file__).resolve().parents[1]


def doc_modules() -> list[str]:
    """``DOC_MODULES`` of the Makefile: the modules the reference is built from."""
    text = (ROOT / "Makefile").read_text()
    match = re.search(r"^DOC_MODULES\s*:?=\s*((?:.*\\\n)*.*)$", text, re.M)
    assert match, "DOC_MODULES not found in the Makefile"
    return match.group(1).replace("\\\n", " ").split()


def public_names():
    for name in quatanim.__all__:
        if not name.startswith("__"):
            yield f"quatanim.{name}", getattr(quatanim, name)
    for name in quatanim.batch.__all__:
        yield f"quatanim.batch.{name}", getattr(quatanim.batch, name)


PUBLIC = [(name, value) for name, value in public_names() if callable(value)]


def sections(doc: str) -> set:
    return set(re.findall(r"^(\w[\w ]*)\n-{3,}$", doc, re.M))


def takes_arguments(value) -> bool:
    try:
        signature = inspect.signature(value)
    except (TypeError, ValueError):
        return False
    return any(name != "self" for name in signature.parameters)


@pytest.mark.parametrize("name, value", PUBLIC, ids=[name for name, _ in PUBLIC])
def test_every_public_name_has_a_numpydoc_docstring(name, value):
    doc = inspect.getdoc(value) or ""
    assert doc, f"{name} has no docstring"
    found = sections(doc)
    if inspect.isclass(value):
        needed = {"Examples"}
        init = value.__dict__.get("__init__") or getattr(value, "__dataclass_fields__", None)
        if init is not None and takes_arguments(value):
            needed.add("Parameters")
        for attribute, member in vars(value).items():
            if attribute.startswith("_") or not (inspect.isfunction(member) or isinstance(member, property)):
                continue
            assert inspect.getdoc(member), f"{name}.{attribute} has no docstring"
    else:
        needed = {"Returns", "Raises", "Examples"} | ({"Parameters"} if takes_arguments(value) else set())
    missing = needed - found
    assert not missing, f"{name}: no {', '.join(sorted(missing))} section"
    assert ">>>" in doc, f"{name}: the Examples section has no example"


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A folder with ``samples/`` in it, where the examples run (and write)."""
    folder = tmp_path_factory.mktemp("examples")
    (folder / "samples").symlink_to(ROOT / "samples")
    return folder


MODULES = doc_modules()


def re_exported(module) -> list:
    """``(name, object, home module)`` of each function or class in ``module.__all__`` that is defined in
    a quatanim module not listed itself (a package's front door re-exports what its modules define)."""
    found = []
    for name in getattr(module, "__all__", ()):
        value = getattr(module, name, None)
        home = getattr(value, "__module__", None) or ""
        if (inspect.isfunction(value) or inspect.isclass(value)) and home.startswith("quatanim.") and home not in MODULES:
            found.append((name, value, importlib.import_module(home)))
    return found


@pytest.mark.parametrize("module_name", MODULES)
def test_examples_run(module_name, scratch):
    module = importlib.import_module(module_name)
    finder = doctest.DocTestFinder(recurse=True, exclude_empty=True)
    tests = [test for test in finder.find(module, module_name, globs=vars(module).copy()) if test.examples]
    if module_name == "quatanim":  # the top-level names are defined elsewhere: their modules are listed too
        assert not tests or all(t.name == "quatanim" for t in tests)
    else:  # the names the module's page shows, defined in its submodules (or moved below it)
        for name, value, home in re_exported(module):
            tests += [test for test in finder.find(value, f"{module_name}.{name}", module=home,
                                                    globs=vars(home).copy()) if test.examples]
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    previous = os.getcwd()
    os.chdir(scratch)
    try:
        for test in tests:
            runner.run(test)
    finally:
        os.chdir(previous)
    failed, attempted = runner.summarize(verbose=False)
    assert failed == 0, f"{failed} of {attempted} examples of {module_name} failed (see the output above)"


def test_the_reference_covers_the_modules_of_every_public_name():
    modules = set(MODULES)
    for name, value in PUBLIC:
        module = value.__module__
        assert any(module == m or module.startswith(m + ".") for m in modules), (name, module)


def test_skipped_examples_are_few():
    """An example marked +SKIP does not run; the public names' examples all do."""
    for name, value in PUBLIC:
        assert "+SKIP" not in (inspect.getdoc(value) or ""), name


def readme_blocks(heading: str) -> list[str]:
    """The ``python`` code blocks of the README section that starts with ``heading``."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index(heading + "\n") + len(heading)
    following = re.search(r"^#{1,3} ", re.sub(r"```.*?```", lambda m: " " * len(m.group()), text[start:], flags=re.S),
                          re.M)
    section = text[start:start + following.start()] if following else text[start:]
    return re.findall(r"```python\n(.*?)```", section, re.S)


def test_the_readme_build_script_runs(scratch, capsys):
    """The build step of the README's "From Python" writes what it says, and its own gate passes."""
    blocks = readme_blocks("### From Python")
    assert len(blocks) == 2 and "quatanim.load(" in blocks[0] and "quatanim.save(" in blocks[0]
    previous = os.getcwd()
    os.chdir(scratch)
    try:
        for block in blocks:
            exec(compile(block, "README.md", "exec"), {"__name__": "readme"})
        assert all((scratch / "build" / name).is_file() for name in ("walk60.glb", "walk30.csv", "walk.glb"))
        reloaded = quatanim.load("build/walk.glb")
        assert reloaded.clips and all(track.times.size >= 1 for track in reloaded.clips[0].tracks)
    finally:
        os.chdir(previous)
    printed = capsys.readouterr().out
    assert "keys (" in printed and "fewer); method slerp, tolerance 0.1°" in printed
