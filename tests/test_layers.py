"""One way down (issue 28): quatanim's import graph, read from the source with :mod:`ast`.

The graph
    A node is a module of ``quatanim/`` (a package is its ``__init__.py``). An edge is an
    ``import`` or ``from … import`` statement written anywhere in the module: at the top, inside
    a function or a class, under ``if``/``try`` (a function-level import still counts: it runs
    when that code runs). Relative imports are resolved as Python resolves them. ``from . import
    x`` and ``from pkg import x`` where ``x`` is a submodule are imports of that submodule; a
    name that is not a submodule is an import of the module that holds it. A package's lazy
    re-exports (``__getattr__ = lazy_getattr(__name__, TABLE, …)`` with ``TABLE`` a dict of
    public name -> submodule) and ``importlib.import_module("literal")`` count too. Imports by
    a name computed at run time (a command table, the format registry) cannot be read here.
    A package's own ``__init__.py``, which Python runs before any of its submodules, is not an
    edge of that submodule: that is why (c) keeps every ``__init__.py`` a front door.

The layers
    :data:`LAYERS` is the layout of ``STYLE.md`` ("A layout where data flows one way"), top
    row first, in the same order (a test compares them when ``shared/STYLE.md`` is beside
    the repository). A module may import from its own row and the rows above it, never from
    a row below; a package's row holds all its submodules. Modules STYLE.md does not name sit
    in the row that matches what they import and what imports them (:data:`PLACED`):

    - ``_lazy``, ``_log``, ``_version``, ``_feedback``: the first row. They import nothing of
      quatanim (the lazy loader, the logger that waits for :mod:`logging`, the version string,
      the CLI's progress and echo callbacks).
    - ``quantize``: the ``convert`` row: it converts rotations to normalized integers and back
      with numpy alone; ``io.gltf`` and ``reduce`` use it.
    - ``usage`` and ``examine``: the ``check``/``inspect`` row. ``usage`` checks the file
      commands' options (it imports ``reduce`` for its floors); ``examine`` holds
      ``check_file`` and ``inspect_file``, the per-file work of ``check`` and ``inspect`` that
      the batch engine runs and :mod:`quatanim.api` re-exports.
    - ``quatanim`` itself (``quatanim/__init__.py``): the ``api`` row. It is the front door of
      the whole package and lazily re-exports the facade (``load``, ``*_file``) and the rows
      above it; nothing in the library imports it (``__version__`` is read from ``_version``).
    - ``__main__``: the ``cli`` row.

The checks
    (a) no circle among quatanim's modules (the cycle is reported);
    (b) no import from a lower row (each arrow is reported with its line);
    (c) every package's ``__init__.py`` is a front door: a docstring, imports, ``__all__``,
        constants and thin entry points (functions of at most :data:`MAX_ENTRY_LINES` lines
        of code, their docstring not counted); no class, no other statement.
"""

from __future__ import annotations

import ast
import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "quatanim"

#: STYLE.md's layout, top row first. A name is a module or a package of quatanim (its submodules
#: included); "" is the top-level package, ``quatanim/__init__.py``.
LAYERS = (
    ("errors", "choices", "_lazy", "_log", "_version", "_feedback"),
    ("quat",),
    ("convert", "quantize"),
    ("track",),
    ("curves",),
    ("io",),
    ("skeleton", "skinning"),
    ("resample",),
    ("reduce",),
    ("compress",),
    ("check", "inspect", "diff", "plot", "usage", "examine"),
    ("batch",),
    ("api", ""),
    ("cli", "__main__"),
)

#: Names of :data:`LAYERS` that STYLE.md does not list (placed as the module docstring says).
PLACED = ("_lazy", "_log", "_version", "_feedback", "quantize", "skinning", "usage", "examine", "", "__main__")

#: "About 15 lines": the longest function a front door may define (code lines, without docstring).
MAX_ENTRY_LINES = 15


# -- the graph --------------------------------------------------------------------------------------

def module_files(package: Path = PACKAGE) -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (file, is a package) for every ``.py`` file under ``package``."""
    found = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        found[".".join(parts)] = (path, is_package)
    return found


def _base(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    """The module a ``from … import`` statement imports from, relative levels resolved."""
    if not node.level:
        return node.module or ""
    parts = module.split(".") if is_package else module.split(".")[:-1]
    if node.level > 1:
        parts = parts[:len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def _owner(name: str, modules) -> str | None:
    """The module ``name`` is or lies in: ``quatanim.io.gltf.writer.encode`` -> ``quatanim.io.gltf.writer``."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _lazy_tables(tree: ast.Module) -> list[ast.Dict]:
    """The dicts given to ``lazy_getattr(__name__, TABLE, …)`` in a module."""
    tables = {target.id: node.value for node in tree.body if isinstance(node, ast.Assign)
              and isinstance(node.value, ast.Dict) for target in node.targets if isinstance(target, ast.Name)}
    used = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", None)) == "lazy_getattr"
                and len(node.args) >= 2 and isinstance(node.args[1], ast.Name) and node.args[1].id in tables):
            used.append(tables[node.args[1].id])
    return used


def imports_of(module: str, source: str, is_package: bool, modules) -> list[tuple[str, int]]:
    """``(imported quatanim module, line)`` for every import written in ``source``."""
    tree = ast.parse(source)
    found = []

    def add(name: str, line: int) -> None:
        owner = _owner(name, modules) if name.split(".")[0] == "quatanim" else None
        if owner is not None and owner != module:
            found.append((owner, line))

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno)
        elif isinstance(node, ast.ImportFrom):
            base = _base(module, is_package, node)
            for alias in node.names:
                add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base, node.lineno)
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", None) == "import_module" and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            name = node.args[0].value
            add(_base(module, is_package, ast.ImportFrom(module=name.lstrip("."), level=len(name) - len(name.lstrip("."))))
                if name.startswith(".") else name, node.lineno)
    for table in _lazy_tables(tree):
        for value in table.values:
            if isinstance(value, ast.Constant) and isinstance(value.value, str):
                add(f"{module}.{value.value}", value.lineno)
    return found


def import_graph(package: Path = PACKAGE) -> dict[str, list[tuple[str, int]]]:
    """Module -> its imports ``(module, line)``, for every module of ``package``."""
    modules = module_files(package)
    return {name: imports_of(name, path.read_text(encoding="utf-8"), is_package, modules)
            for name, (path, is_package) in modules.items()}


def cycles(graph: dict[str, list[tuple[str, int]]]) -> list[list[str]]:
    """Circles ``[a, b, …, a]``: in each strongly connected component (Tarjan), a shortest one through each member."""
    edges = {name: sorted({target for target, _ in targets}) for name, targets in graph.items()}
    index, low, stack, on_stack, components = {}, {}, [], set(), []

    def visit(start: str) -> None:
        work = [(start, iter(edges.get(start, ())))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    components.append(component)
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(edges.get(child, ()))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])

    for name in sorted(edges):
        if name not in index:
            visit(name)
    found = set()
    for component in components:
        for member in component if len(component) > 1 else ():  # a shortest circle through each module
            cycle = _cycle_through(member, set(component), edges)[:-1]
            first = cycle.index(min(cycle))
            found.add(tuple(cycle[first:] + cycle[:first + 1]))
    return sorted(list(cycle) for cycle in found)


def _cycle_through(start: str, inside: set, edges: dict) -> list[str]:
    """A shortest cycle ``[start, …, start]`` within the strongly connected ``inside`` (breadth first)."""
    previous = {start: None}
    queue = [start]
    while queue:
        node = queue.pop(0)
        for child in edges[node]:
            if child == start:
                path = [node]
                while previous[path[-1]] is not None:
                    path.append(previous[path[-1]])
                return [start, *reversed(path[:-1]), start] if len(path) > 1 else [start, node, start]
            if child in inside and child not in previous:
                previous[child] = node
                queue.append(child)
    raise AssertionError(f"no cycle through {start}")  # pragma: no cover - a component has one


def row_of(module: str) -> int | None:
    """The row of :data:`LAYERS` that holds ``module`` (its longest listed prefix), or None."""
    relative = module.partition(".")[2]
    best, row = -1, None
    for number, names in enumerate(LAYERS):
        for name in names:
            if relative == name or (name and relative.startswith(name + ".")) or (not name and not relative):
                if len(name) > best:
                    best, row = len(name), number
    return row


def upward(graph: dict[str, list[tuple[str, int]]]) -> list[str]:
    """Every import of a module from a lower row than its own: ``module:line -> imported (row a < row b)``."""
    found = []
    for module, targets in sorted(graph.items()):
        for target, line in sorted(targets, key=lambda item: item[1]):
            if row_of(target) > row_of(module):
                found.append(f"{module}:{line} imports {target} (row {row_of(module)} "
                             f"{_row_name(module)} imports row {row_of(target)} {_row_name(target)})")
    return found


def _row_name(module: str) -> str:
    return "/".join(name or "quatanim" for name in LAYERS[row_of(module)] if name not in PLACED or not name)


# -- front doors -----------------------------------------------------------------------------------

def _code_lines(function: ast.FunctionDef) -> int:
    """Lines of ``function`` from ``def`` to its end, its docstring and decorators not counted."""
    lines = function.end_lineno - function.lineno + 1
    first = function.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
        lines -= first.end_lineno - first.lineno + 1
    return lines


def _only_imports(statements) -> bool:
    return all(isinstance(node, (ast.Import, ast.ImportFrom)) for node in statements)


def front_door_problems(source: str) -> list[str]:
    """What in an ``__init__.py`` is more than a front door."""
    problems = []
    for number, node in enumerate(ast.parse(source).body):
        where = f"line {node.lineno}"
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            continue
        if isinstance(node, ast.Expr) and number == 0 and isinstance(node.value, ast.Constant):
            continue  # the docstring
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            if any(isinstance(part, ast.Lambda) for part in ast.walk(node)):
                problems.append(f"{where}: a lambda (an algorithm) in an assignment")
            continue
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            lines = _code_lines(node)
            if lines > MAX_ENTRY_LINES:
                problems.append(f"{where}: function {node.name!r} has {lines} lines of code "
                                f"(a front door's entry points have at most {MAX_ENTRY_LINES})")
            continue
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test) and _only_imports(node.body):
            continue
        if isinstance(node, ast.ClassDef):
            problems.append(f"{where}: class {node.name!r} (it belongs in a module named for what it does)")
            continue
        problems.append(f"{where}: a {type(node).__name__} statement")
    return problems


def packages() -> list[str]:
    return sorted(name for name, (_, is_package) in module_files().items() if is_package)


# -- the checks ------------------------------------------------------------------------------------

GRAPH = import_graph()


def test_every_module_has_a_row():
    unplaced = [name for name in GRAPH if row_of(name) is None]
    assert not unplaced, ("modules in no row of LAYERS (place each in the row that matches what it imports and "
                          "what imports it, and say why in the docstring):\n" + "\n".join(unplaced))


def test_no_import_circle():
    found = cycles(GRAPH)
    assert not found, ("import circles (two modules that need each other want a third below both):\n"
                       + "\n".join(" -> ".join(cycle) for cycle in found))


def test_no_import_goes_up_a_layer():
    found = upward(GRAPH)
    assert not found, "imports from a lower row of STYLE.md's layout:\n" + "\n".join(found)


@pytest.mark.parametrize("package", packages())
def test_a_package_init_is_a_front_door(package):
    path, _ = module_files()[package]
    problems = front_door_problems(path.read_text(encoding="utf-8"))
    assert not problems, f"{path.relative_to(ROOT)} is more than a front door:\n" + "\n".join(problems)


def style_layout() -> list[tuple[str, ...]] | None:
    """STYLE.md's layout rows (module and package names), or None when no ``shared/STYLE.md`` is beside us."""
    candidates = [Path(os.environ["QUATANIM_STYLE"])] if os.environ.get("QUATANIM_STYLE") else []
    candidates += [parent / "shared" / "STYLE.md" for parent in ROOT.parents]
    for path in candidates:
        if path.is_file():
            text = path.read_text(encoding="utf-8")
            block = re.search(r"A layout where data flows one way\s*```\s*\nquatanim/\n(.*?)```", text, re.S)
            assert block, f"{path}: no layout block under 'A layout where data flows one way'"
            rows = []
            for line in block.group(1).splitlines():
                names = re.match(r"\s+((?:[\w]+(?:\.py|/)(?:,\s*)?)+)", line)
                if names:
                    rows.append(tuple(re.sub(r"\.py$|/$", "", name.strip()) for name in names.group(1).split(",")))
            return rows
    return None


def test_the_layers_are_style_md_order():
    rows = style_layout()
    if rows is None:
        pytest.skip("no shared/STYLE.md beside the repository (set QUATANIM_STYLE to its path)")
    ours = [tuple(name for name in names if name not in PLACED) for names in LAYERS]
    assert ours == rows


# -- the checks can fail ---------------------------------------------------------------------------

def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for relative, text in files.items():
        path = tmp_path / "quatanim" / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return tmp_path / "quatanim"


def test_a_function_level_import_and_a_relative_submodule_import_are_edges(tmp_path):
    package = _tree(tmp_path, {
        "__init__.py": "",
        "quat.py": "def f():\n    from .io import gltf\n",
        "io/__init__.py": "",
        "io/gltf/__init__.py": "from .. import bvh\nfrom ... import quat as q\n",
        "io/bvh.py": "import quatanim.io.gltf.writer\n",
        "io/gltf/writer.py": "from ...errors import InputError\n",
        "errors.py": "",
        "api.py": "import importlib\nimportlib.import_module('quatanim.quat')\n",
    })
    graph = import_graph(package)
    assert graph["quatanim.quat"] == [("quatanim.io.gltf", 2)]
    assert sorted(graph["quatanim.io.gltf"]) == [("quatanim.io.bvh", 1), ("quatanim.quat", 2)]
    assert graph["quatanim.io.bvh"] == [("quatanim.io.gltf.writer", 1)]
    assert graph["quatanim.io.gltf.writer"] == [("quatanim.errors", 1)]
    assert graph["quatanim.api"] == [("quatanim.quat", 2)]
    assert cycles(graph) == [["quatanim.io.gltf", "quatanim.quat", "quatanim.io.gltf"]]
    assert upward(graph) == ["quatanim.quat:2 imports quatanim.io.gltf (row 1 quat imports row 5 io)"]


def test_lazy_re_exports_are_edges(tmp_path):
    package = _tree(tmp_path, {
        "__init__.py": "from ._lazy import lazy_getattr\n_EXPORTS = {'run': 'batch', 'load': 'api'}\n"
                       "__getattr__ = lazy_getattr(__name__, _EXPORTS, globals())\n",
        "_lazy.py": "", "batch.py": "from . import api\n", "api.py": "import quatanim\n",
    })
    graph = import_graph(package)
    assert sorted(graph["quatanim"]) == [("quatanim._lazy", 1), ("quatanim.api", 2), ("quatanim.batch", 2)]
    assert cycles(graph) == [["quatanim", "quatanim.api", "quatanim"],
                             ["quatanim", "quatanim.batch", "quatanim.api", "quatanim"]]
    assert upward(graph) == ["quatanim.batch:1 imports quatanim.api (row 11 batch imports row 12 api/quatanim)"]


def test_the_starting_tree_circles_are_found(tmp_path):
    """The two circles of issue 28 as they were written: api <-> batch.tasks, writer <-> rewriter."""
    package = _tree(tmp_path, {
        "__init__.py": "", "io/__init__.py": "", "io/gltf/__init__.py": "", "batch/__init__.py": "",
        "api.py": "def _load(path):\n    from .batch.tasks import load_input\n",
        "batch/tasks.py": "def check_file(input):\n    from ..api import check_file as check\n",
        "io/gltf/writer.py": "def encode():\n    from .rewriter import rewrite\n",
        "io/gltf/rewriter.py": "from .writer import AnimationData\n",
    })
    graph = import_graph(package)
    assert cycles(graph) == [["quatanim.api", "quatanim.batch.tasks", "quatanim.api"],
                             ["quatanim.io.gltf.rewriter", "quatanim.io.gltf.writer", "quatanim.io.gltf.rewriter"]]
    assert upward(graph) == ["quatanim.batch.tasks:2 imports quatanim.api (row 11 batch imports row 12 api/quatanim)"]


FRONT_DOOR = '''"""A package."""
from .engine import run
__all__ = ["run"]
LIMIT = 3
def entry(x):
    """Docstring lines are not counted.

    Even many of them.
    """
    return run(x)
'''


def test_the_front_door_check_accepts_a_front_door_and_refuses_an_engine_room():
    assert front_door_problems(FRONT_DOOR) == []
    long_body = "\n".join(f"    y{i} = {i}" for i in range(MAX_ENTRY_LINES))
    engine_room = FRONT_DOOR + f"def search(x):\n{long_body}\nclass Plan:\n    pass\nfor i in range(3):\n    pass\n" \
                               "KEY = lambda t: t\n"
    problems = front_door_problems(engine_room)
    assert len(problems) == 4, problems
    assert "function 'search' has 16 lines of code" in problems[0]
    assert "class 'Plan'" in problems[1] and "For statement" in problems[2] and "lambda" in problems[3]


def test_row_of_takes_the_longest_name_and_the_top_level_package():
    assert row_of("quatanim") == row_of("quatanim.api") == len(LAYERS) - 2
    assert row_of("quatanim.io.gltf.writer") == row_of("quatanim.io")
    assert row_of("quatanim.batch.tasks") == row_of("quatanim.batch") > row_of("quatanim.check")
    assert row_of("quatanim.elsewhere") is None


#: "About 80 lines": the longest function in quatanim.compress (issue 28: its rooms say what they do,
#: no function holds the engine room), docstring included.
MAX_COMPRESS_FUNCTION_LINES = 80


def long_functions(source: str, limit: int) -> list[str]:
    """``name (lines)`` of every function or method in ``source`` longer than ``limit`` lines."""
    return [f"{node.name} ({node.end_lineno - node.lineno + 1} lines, line {node.lineno})"
            for node in ast.walk(ast.parse(source))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > limit]


def test_long_functions_are_found():
    body = "\n".join(f"    x{i} = {i}" for i in range(90))
    assert long_functions(f"def engine_room():\n{body}\n", MAX_COMPRESS_FUNCTION_LINES) == [
        "engine_room (91 lines, line 1)"]
    assert long_functions("def door():\n    return 1\n", MAX_COMPRESS_FUNCTION_LINES) == []


def test_no_compress_function_is_longer_than_about_80_lines():
    found = []
    for path in sorted((ROOT / "quatanim" / "compress").glob("*.py")):
        found += [f"{path.name}: {entry}" for entry in long_functions(path.read_text(encoding="utf-8"),
                                                                        MAX_COMPRESS_FUNCTION_LINES)]
    assert not found, "functions of quatanim.compress over ~80 lines:\n" + "\n".join(found)
