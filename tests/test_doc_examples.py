"""The manual's examples are tests (tests/doc_examples.py): a changed output fails, as written.

The pages themselves run in ``make test`` (the root ``conftest.py``); these tests run the same
Sybil on small pages written here, whose right and wrong outputs are known by construction.
"""

from __future__ import annotations

import shutil
import textwrap
from pathlib import Path

import pytest
from sybil.example import SybilFailure

from doc_examples import ROOT, manual, output_matches, parse_session

#: two keys 106° apart; ``--method step`` holds each, so the frames are the keys themselves
CSV = "time,w,x,y,z\n0,1,0,0,0\n1,0.6,0.8,0,0\n"


def run_page(tmp_path: Path, text: str) -> list:
    """Evaluate every example of a page as the suite does; the failures (``None`` for a pass)."""
    page = tmp_path / "page.md"
    page.write_text(textwrap.dedent(text), encoding="utf-8")
    sybil = manual(str(tmp_path), patterns=["page.md"])
    document = sybil.parse(page)
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    (scratch / "samples").symlink_to(ROOT / "samples", target_is_directory=True)
    (scratch / "keys.csv").write_text(CSV)
    document.namespace["scratch"] = scratch
    results = []
    for example in document:
        try:
            example.evaluate()
        except (SybilFailure, AssertionError, Exception) as failure:  # doctest failures are SybilFailures too
            results.append(failure)
        else:
            results.append(None)
    return results


def test_a_session_is_commands_and_their_lines():
    steps = parse_session("$ echo a\na\n$ printf 'b\\nc\\n'\nb\nc\n$ true\n")
    assert steps == [("echo a", ["a"]), ("printf 'b\\nc\\n'", ["b", "c"]), ("true", [])]


def test_a_backslash_continues_the_command():
    [(command, expected)] = parse_session("$ echo a \\\n  b\na b\n")
    assert command == "echo a \\\n  b" and expected == ["a b"]


def test_a_here_document_is_part_of_its_command(tmp_path):
    """Its lines, a ``$`` line among them, belong to the command up to the delimiter."""
    text = "$ cat > a.csv <<'EOF'\ntime,w\n$ 1\nEOF\n$ cat a.csv\ntime,w\n$ 1\n"
    steps = parse_session(text)
    assert steps == [("cat > a.csv <<'EOF'\ntime,w\n$ 1\nEOF", []), ("cat a.csv", ["time,w"]), ("1", [])]
    assert run_page(tmp_path, "```console\n$ cat > a.csv <<'EOF'\ntime,w\n0,1\nEOF\n$ cat a.csv\ntime,w\n0,1\n```\n") \
        == [None]


@pytest.mark.parametrize("text", ["no prompt\n", "", "$ \n", "$ cat > a <<EOF\nline\n"])
def test_a_block_that_is_not_a_session_is_refused(text):
    with pytest.raises(ValueError):
        parse_session(text)


@pytest.mark.parametrize("expected, actual, matches", [
    (["a", "b"], "a\nb\n", True),
    (["a", "b"], "a  \nb\n\n", True),            # trailing spaces and empty lines aside
    (["a", "b"], "a\nc\n", False),
    (["a"], "a\nb\n", False),                     # an extra line is a change
    (["a", "b"], "a\n", False),                   # so is a missing one
    (["a", "...", "d"], "a\nb\nc\nd\n", True),
    (["a", "...", "d"], "a\nd\n", True),          # ... alone: zero lines or more
    (["a", "...", "d"], "a\nb\nc\n", False),
    (["took ... s"], "took 0.31 s\n", True),
    (["took ... s"], "took 0.31 ms\n", False),
    (["took ... s"], "took 1\n2 s\n", False),     # an ellipsis in a line stays in that line
    (["1.5 (2.0)"], "1.5 (2.0)\n", True),         # regular-expression characters are plain text
    (["1.5 (2.0)"], "105 (2x0)\n", False),
])
def test_output_matching(expected, actual, matches):
    assert output_matches(expected, actual) is matches


#: a page whose one example holds each key of keys.csv for half a second; ``{middle}`` is its second frame
STEP_PAGE = """\
```console
$ quatanim resample keys.csv --fps 2 --method step
time,w,x,y,z
0.0,1.0,0.0,0.0,0.0
{middle}
1.0,0.6,0.8,0.0,0.0
```
"""


def test_a_right_session_passes(tmp_path):
    assert run_page(tmp_path, STEP_PAGE.format(middle="0.5,1.0,0.0,0.0,0.0")) == [None]


def test_a_changed_output_fails(tmp_path):
    """One digit of the expected output changed: the example fails and says where."""
    [failure] = run_page(tmp_path, STEP_PAGE.format(middle="0.5,1.0,0.0,0.0,0.1"))
    assert isinstance(failure, SybilFailure)
    assert "-0.5,1.0,0.0,0.0,0.1" in str(failure) and "+0.5,1.0,0.0,0.0,0.0" in str(failure)


def test_a_failing_command_fails_unless_the_example_shows_its_status(tmp_path):
    results = run_page(tmp_path, """\
        ```console
        $ quatanim resample missing.csv --fps 2
        Error: ...
        ```

        ```console
        $ quatanim resample missing.csv --fps 2 || echo "exit status $?"
        Error: ...missing.csv...
        exit status 1
        ```
        """)
    assert isinstance(results[0], SybilFailure) and "exited with status 1" in str(results[0])
    assert results[1] is None


def test_a_page_is_one_session_in_a_scratch_folder(tmp_path):
    """A later block reads what an earlier one wrote; nothing is written into the repository."""
    results = run_page(tmp_path, """\
        ```console
        $ quatanim resample keys.csv --fps 4 -o out.csv
        ```

        ```console
        $ wc -l < out.csv
        6
        ```
        """)
    assert results == [None, None]
    assert (tmp_path / "scratch" / "out.csv").is_file() and not (ROOT / "out.csv").exists()


def test_python_examples_are_doctests_and_a_changed_output_fails(tmp_path):
    results = run_page(tmp_path, """\
        ```python
        >>> import quatanim
        >>> round(float(quatanim.angle([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])), 6)
        3.141593
        ```

        ```python
        >>> round(float(quatanim.angle([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])), 6)
        3.0
        ```
        """)
    assert results[:2] == [None, None]  # one example per >>> line
    assert isinstance(results[2], SybilFailure) and "Expected:\n    3.0\nGot:\n    3.141593" in str(results[2])


def test_the_manual_pages_are_collected():
    """Every page of mkdocs.yml's nav is a file Sybil reads (docs/**/*.md)."""
    import re

    nav = re.findall(r":\s*(\S+\.md)\s*$", (ROOT / "mkdocs.yml").read_text(), re.M)
    assert len(nav) >= 20
    sybil = manual()
    for page in nav:
        path = ROOT / "docs" / page
        assert path.is_file(), page
        assert list(sybil.parse(path)) is not None
    assert shutil.which("bash"), "console examples run with bash"
