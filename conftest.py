"""pytest from the repository root also runs the manual's examples (docs/**/*.md, README.md).

Sybil collects them (``tests/doc_examples.py`` says how a console session runs); ``testpaths``
in pyproject.toml names ``docs`` and ``README.md`` beside ``tests``.
"""

from tests.doc_examples import manual

pytest_collect_file = manual().pytest()
