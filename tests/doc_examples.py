"""The manual's examples as tests: Sybil finds them, this module says how a console session runs.

Sybil (``sybil.parsers.markdown``) finds the fenced blocks of ``docs/**/*.md`` and ``README.md``:

- ```` ```python ```` blocks run as doctests (``>>>`` lines and their expected output; a block
  without ``>>>`` is run as code);
- ```` ```console ```` blocks are shell sessions: a line ``$ COMMAND`` runs ``COMMAND`` with
  bash, and the lines up to the next ``$`` line are its exact expected output, standard output
  and standard error together as a terminal shows them (trailing spaces and trailing empty lines
  aside). In an expected line, ``...`` stands for any text within that line; a line that is
  ``...`` alone stands for any number of lines (zero or more). A command that ends with ``\\``
  goes on on the next line, and so does a here-document (``cat > keys.csv <<'EOF'``, its lines, then
  ``EOF``), which writes a small input in the example itself. A command that exits with a status other than 0 fails the example,
  unless the example shows it (``quatanim check bad.csv || echo "exit status $?"``).

The examples of one page run in order, in one scratch folder that holds ``samples/`` (a link to
the repository's), so a page reads as one session typed at the repository root: ``quatanim
inspect samples/rig.glb`` works as written, and ``-o rig60.glb`` writes into the scratch folder,
not into the repository. ``quatanim`` and ``python`` are the ones of the interpreter running the
tests (its ``bin`` folder comes first on ``PATH``). Python examples run with that folder as the
working directory too.
"""

from __future__ import annotations

import difflib
import doctest
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from sybil import Sybil
from sybil.parsers.markdown import CodeBlockParser, PythonCodeBlockParser

ROOT = Path(__file__).resolve().parents[1]
PROMPT = "$ "
#: how long one command may take (a generous bound: the whole manual runs in well under a minute)
COMMAND_TIMEOUT = 300
#: ``<<'EOF'`` or ``<<EOF`` in a command: the lines up to ``EOF`` are part of it (a file written in the example)
_HERE_DOCUMENT = re.compile(r"<<-?\s*'?([A-Za-z_]\w*)'?\s*$")
#: environment variables that would change what a command prints
_UNSET = ("QUATANIM_DEBUG", "QUATANIM_SCHEDULER", "QUATANIM_THREADS", "PYTHONWARNINGS")


def parse_session(text: str) -> list[tuple[str, list[str]]]:
    """The steps of a console block: ``(command, expected output lines)``, in order.

    Raises
    ------
    ValueError
        When the block does not start with a ``$`` line, or a command is empty.
    """
    steps: list[tuple[str, list[str]]] = []
    continued = False
    here_document = None  # the delimiter of a here-document being read (``cat > f.csv <<'EOF'``)
    for line in text.splitlines():
        if continued or here_document:
            command, expected = steps[-1]
            steps[-1] = (command + "\n" + line, expected)
            if here_document and line == here_document:
                here_document = None
        elif line.startswith(PROMPT) or line == PROMPT.strip():
            steps.append((line[len(PROMPT):], []))
            found = _HERE_DOCUMENT.search(line)
            here_document = found.group(1) if found else None
        elif not steps:
            raise ValueError(f"a console example must start with a '{PROMPT}' line, got {line!r}")
        else:
            steps[-1][1].append(line)
        continued = bool(steps) and not steps[-1][1] and steps[-1][0].endswith("\\")
    if here_document:
        raise ValueError(f"a here-document that never ends (no line {here_document!r})")
    if not steps:
        raise ValueError("a console example with no command")
    for command, _ in steps:
        if not command.strip():
            raise ValueError("an empty command after a '$' prompt")
    return steps


def _normalised(lines: list[str]) -> list[str]:
    lines = [line.rstrip() for line in lines]
    while lines and not lines[-1]:
        lines.pop()
    return lines


def output_matches(expected: list[str], actual: str) -> bool:
    """Whether ``actual`` is the expected output, ``...`` standing for what may vary."""
    pattern = []
    for line in _normalised(expected):
        if line.strip() == "...":
            pattern.append(r"(?:[^\n]*\n)*?")
        else:
            pattern.append(".*?".join(re.escape(part) for part in line.split("...")) + r"\n")
    text = "".join(line + "\n" for line in _normalised(actual.splitlines()))
    return re.fullmatch("".join(pattern), text) is not None


def scratch_folder() -> Path:
    """A new folder that holds ``samples/`` (a link), where a page's examples run."""
    folder = Path(tempfile.mkdtemp(prefix="quatanim-docs-"))
    (folder / "samples").symlink_to(ROOT / "samples", target_is_directory=True)
    return folder


def environment() -> dict:
    env = {name: value for name, value in os.environ.items() if name not in _UNSET}
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    return env


def run_step(command: str, folder: Path) -> tuple[int, str]:
    """Run one command with bash in ``folder``: its status and its output (stdout and stderr)."""
    done = subprocess.run(["bash", "-c", command], cwd=folder, env=environment(), stdin=subprocess.DEVNULL,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=COMMAND_TIMEOUT)
    return done.returncode, done.stdout.decode("utf-8", "replace")


def check_session(text: str, folder: Path) -> str | None:
    """Run every step of a console block; ``None`` when all print what is written, else why not."""
    for command, expected in parse_session(text):
        status, output = run_step(command, folder)
        if status != 0:
            return f"$ {command}\nexited with status {status}; it printed:\n{output}"
        if not output_matches(expected, output):
            diff = "\n".join(difflib.unified_diff(_normalised(expected), _normalised(output.splitlines()),
                                                  "expected (the manual)", "printed", lineterm=""))
            return f"$ {command}\nprinted something else than the manual shows:\n{diff}"
    return None


def evaluate_console(example) -> str | None:
    """Sybil's evaluator for a console block (a failure message, or ``None``)."""
    return check_session(example.parsed, example.namespace["scratch"])


def _setup(namespace: dict) -> None:
    folder = scratch_folder()
    namespace["scratch"] = folder
    namespace["_previous_directory"] = os.getcwd()
    os.chdir(folder)


def _teardown(namespace: dict) -> None:
    os.chdir(namespace.pop("_previous_directory"))
    shutil.rmtree(namespace.pop("scratch"), ignore_errors=True)


def manual(path: str = str(ROOT), patterns=("docs/*.md", "docs/**/*.md", "README.md")) -> Sybil:
    """The Sybil that collects the manual's examples (the root ``conftest.py`` hooks it into pytest)."""
    return Sybil(
        parsers=[
            CodeBlockParser(language="console", evaluator=evaluate_console),
            PythonCodeBlockParser(doctest_optionflags=doctest.ELLIPSIS),
        ],
        path=path,
        patterns=list(patterns),
        setup=_setup,
        teardown=_teardown,
    )


# --- updating a page's outputs (``python tests/doc_examples.py --update PAGE.md ...``) ----------

_CONSOLE_BLOCK = re.compile(r"^(?P<indent>[ \t]*)```console[ \t]*\n(?P<body>.*?)^(?P=indent)```[ \t]*$", re.M | re.S)


def updated_page(text: str) -> tuple[str, int]:
    """The page with each console step's expected output replaced by what it prints now.

    Steps whose output still matches (``...`` included) are left as they are, so the ellipses a
    writer chose stay. Returns the new text and how many steps changed. The lines written are
    what the commands print: read them before committing (they become what the tests expect).
    """
    folder = scratch_folder()
    changed = 0

    def rewrite(match) -> str:
        nonlocal changed
        indent = match.group("indent")
        body = "".join(line[len(indent):] + "\n" for line in match.group("body").splitlines())
        lines = []
        for command, expected in parse_session(body):
            status, output = run_step(command, folder)
            if status != 0:
                raise SystemExit(f"$ {command}\nexited with status {status}:\n{output}")
            if not output_matches(expected, output):
                expected, changed = _normalised(output.splitlines()), changed + 1
            lines += [PROMPT + command.replace("\n", "\n" + indent)] + expected
        return "".join(f"{indent}{line}".rstrip() + "\n" for line in ["```console", *lines]) + f"{indent}```"

    try:
        return _CONSOLE_BLOCK.sub(rewrite, text), changed
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description="Rewrite the expected output of the console examples "
                                     "of PAGEs that no longer match what the commands print.")
    parser.add_argument("--update", nargs="+", metavar="PAGE", required=True)
    for page in parser.parse_args().update:
        path = Path(page)
        text, changed = updated_page(path.read_text(encoding="utf-8"))
        path.write_text(text, encoding="utf-8")
        print(f"{page}: {changed} step(s) updated")
