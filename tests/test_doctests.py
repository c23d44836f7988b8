"""The API reference (issues 23, 28): every public name is documented, and every example in it runs.

Public names are ``quatanim.__all__`` and ``quatanim.batch.__all__``. Each function's docstring has
numpydoc sections Parameters (when it takes any), Returns, Raises and Examples; each class Parameters
(when its constructor takes any) and Examples; each public method of those classes a docstring.

The docstring examples of every module of ``MODULES`` (the modules that define the public names, and
those the manual's Python API page renders, docs/python-api.md) run as doctests, in a scratch folder
that holds ``samples/`` (the examples read the bundled samples and write beside them), so what the
reference shows is what the code does. The manual's own examples run through Sybil
(tests/doc_examples.py).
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


#: the modules whose docstring examples run (each public name's module is one of them or below one)
MODULES = ["quatanim", "quatanim.api", "quatanim.batch", "quatanim.batch.lock", "quatanim.errors", "quatanim.choices",
           "quatanim.track", "quatanim.quat", "quatanim.convert", "quatanim.curves", "quatanim.resample",
           "quatanim.reduce", "quatanim.check", "quatanim.inspect", "quatanim.diff", "quatanim.skeleton",
           "quatanim.compress"]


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
