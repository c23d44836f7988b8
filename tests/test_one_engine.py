"""One curve engine, and modules of a readable size: guards on the shape of the package.

* Only ``quatanim/curves/`` (and ``quatanim/quat.py`` for the algebra) may define how a
  slerp, squad, Hermite / CUBICSPLINE segment, its control points or tangents are built
  and evaluated. Every other module is scanned for the *formulas* (comments and strings
  removed): the Hermite basis ``2t³ - 3t² + 1`` and its coefficient form, slerp's
  ``sin((1 - t)θ)`` weights and the ``a cos φ + e sin φ`` arc, squad's ``2t(1 - t)``, control
  points built from ``exp`` of ``log`` terms, the ``atan2(|a - b|, |a + b|)`` arc angle, and
  for routines named after them. The detector is checked on the formulas that the old
  ``reduce.py`` and ``check.py`` carried, so the guard can fail.
* No module of the package is longer than about 800 lines (:data:`MAX_LINES`).
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "quatanim"

#: Where curve formulas belong.
ENGINE = ("curves/", "quat.py")

#: "About 800 lines": the hard limit of the size guard.
MAX_LINES = 850

#: Modules still over the limit, each with the issue that splits it. TEMPORARY: remove an entry
#: when its issue lands (the test fails if a listed module is short enough or gone). io/gltf.py
#: (issue 14) and io/csv.py (issue 13) were listed here until their splits landed.
TOO_LONG_UNTIL: dict[str, str] = {}

#: Functions outside the engine whose names sound like a curve routine but that only play
#: curves through it (each must call into ``quatanim.curves``).
DELEGATES = {("check.py", "hermite_norms")}

#: Curve formulas, matched against code with comments, strings and whitespace removed.
FORMULAS = {
    "Hermite basis 2t^3 - 3t^2 + 1": r"2(\.0*)?\*[\w.*]+-3(\.0*)?\*[\w.*]+\+1(?![\d.])",
    "Hermite basis -2t^3 + 3t^2": r"-2(\.0*)?\*[\w.*]+\+3(\.0*)?\*[\w.*]+(?![\w.*])",
    "Hermite basis t^3 - 2t^2 + t": r"(\w+)\*\*3-2(\.0*)?\*\1\*\*2\+\1\b|\bs3-2(\.0*)?\*s2\+s\b",
    "Hermite coefficient 3(v1 - v0) - 2hb - ha": r"3(\.0*)?\*\w+-2(\.0*)?\*\w+-\w+",
    "Hermite basis names h00/h01/h10/h11": r"\bh00\b|\bh01\b|\bh10\b|\bh11\b",
    "slerp weight sin((1 - t) θ)": r"sin\(\(1(\.0*)?-\w+\)\*|sin\(\w+\*\(1(\.0*)?-\w+\)\)",
    "slerp arc a cos(φ) + e sin(φ)": r"\*(np\.)?cos\([^()]*\)\+[\w\[\]:,.]+\*(np\.)?sin\(",
    "squad weight 2t(1 - t)": r"2(\.0*)?\*\w+\*\(1(\.0*)?-\w+\)|2(\.0*)?\*\(1(\.0*)?-\w+\)\*\w+",
    "arc angle atan2(|a - b|, |a + b|)": r"arctan2\(_?\w*norm\(\w+-\w+\),_?\w*norm\(\w+\+\w+\)\)",
}

#: Routine names that define a curve (outside the engine they must not exist).
ROUTINE_NAMES = re.compile(r"(^|_)(slerp|squad|hermite|nlerp|catmull_?rom|bezier|de_?casteljau)(_|$)"
                           r"|(cubic|squad|spline|catmull)_(tangents|controls)$|(^|_)control_points($|_)")


def code_only(source: str) -> str:
    """The source without comments, strings (docstrings included) and whitespace."""
    kept = []
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type in (tokenize.COMMENT, tokenize.STRING, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT,
                          tokenize.DEDENT, tokenize.ENCODING, tokenize.ENDMARKER):
            continue
        if token.type == getattr(tokenize, "FSTRING_START", -1):
            continue
        kept.append(token.string)
    return "".join(kept)


def _called(node: ast.AST) -> set[str]:
    names = set()
    for call in ast.walk(node):
        if isinstance(call, ast.Call):
            function = call.func
            if isinstance(function, ast.Name):
                names.add(function.id)
            elif isinstance(function, ast.Attribute) and isinstance(function.value, ast.Name) and \
                    function.value.id not in ("np", "numpy", "math"):
                names.add(function.attr)
    return names


def findings(source: str, where: str = "<snippet>") -> list[str]:
    """Curve formulas and curve routines defined in ``source``."""
    found = []
    code = code_only(source)
    for name, pattern in FORMULAS.items():
        for match in re.finditer(pattern, code):
            found.append(f"{where}: {name}: {match.group(0)[:60]}")
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            continue
        name = getattr(node, "name", "<lambda>")
        called = _called(node)
        # control points / body-frame tangents: exp of log terms (quat's exp and log, not NumPy's)
        if "exp" in called and "log" in called:
            found.append(f"{where}: {name}: builds control points from exp and log")
        if isinstance(node, ast.Lambda) or not ROUTINE_NAMES.search(name):
            continue
        delegates = (Path(where).name, name) in DELEGATES and any(
            isinstance(n, (ast.ImportFrom, ast.Name, ast.Attribute)) and "curves" in ast.dump(n)
            for n in ast.walk(node))
        if not delegates:
            found.append(f"{where}: defines a curve routine {name!r}")
    return found


def modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        yield path.relative_to(PACKAGE).as_posix(), path


def test_no_module_outside_the_engine_writes_a_curve_formula():
    problems = []
    for name, path in modules():
        if name.startswith(ENGINE):
            continue
        problems += findings(path.read_text(encoding="utf-8"), name)
    assert not problems, "curve formulas outside quatanim/curves (use the engine):\n" + "\n".join(problems)


#: Formulas as the previous reduce.py and check.py wrote them (the guard must catch each).
OLD_FORMULAS = [
    "h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2",
    "p = (2 * t**3 - 3 * t**2 + 1) * v0 + (t**3 - 2 * t**2 + t) * m0",
    "c = np.stack((a, hb, 3.0 * chord - 2.0 * hb - ha, hb + ha - 2.0 * chord))",
    "value = self.a[:, seg] * np.cos(phi) + self.e[:, seg] * np.sin(phi)",
    "w = 2.0 * u * (1.0 - u) * omega",
    "out = np.sin((1 - t) * angle) / np.sin(angle) * a + np.sin(t * angle) / np.sin(angle) * b",
    "angle = 2.0 * np.arctan2(_norm(a - b), _norm(a + b))",
    "def _squad_controls(times, quats, offsets):\n"
    "    relative = multiply(conjugate(quats), quats[1:])\n"
    "    return multiply(quats, exp(0.25 * log(relative)))",
    "def _cubic_tangents(times, values, offsets):\n    return values",
    "def slerp_segments(a, b, t):\n    return a",
]


@pytest.mark.parametrize("snippet", OLD_FORMULAS)
def test_the_guard_catches_the_formulas_that_were_written_twice(snippet):
    assert findings(snippet), snippet


def test_the_guard_leaves_ordinary_code_alone():
    ordinary = ("u = (t - t0) / (t1 - t0)\nerror = 4.0 * np.arcsin(np.minimum(0.5 * chord, 1.0))\n"
                "x = 2 * a - 3 * b\nlength = np.sqrt(np.sum(q * q, axis=1))\n"
                "def hermite_norms(times):\n    from .curves import build_batch\n    return build_batch\n")
    assert findings(ordinary, "check.py") == []


def test_no_module_is_longer_than_about_800_lines():
    too_long, fixed = [], []
    for name, path in modules():
        lines = len(path.read_text(encoding="utf-8").splitlines())
        if lines > MAX_LINES and name not in TOO_LONG_UNTIL:
            too_long.append(f"{name}: {lines} lines")
        if name in TOO_LONG_UNTIL and lines <= MAX_LINES:
            fixed.append(f"{name} ({lines} lines; {TOO_LONG_UNTIL[name]}): remove it from TOO_LONG_UNTIL")
    assert not too_long, f"modules over {MAX_LINES} lines (split them by concern):\n" + "\n".join(too_long)
    fixed += [f"{name} ({issue}) is gone: remove it from TOO_LONG_UNTIL" for name, issue in TOO_LONG_UNTIL.items()
              if not (PACKAGE / name).exists()]
    assert not fixed, "\n".join(fixed)
