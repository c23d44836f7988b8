"""A Griffe extension for the manual's Python API page: Sphinx roles in docstrings read as code.

quatanim's numpydoc docstrings cross-reference with Sphinx roles (``:func:`load```,
``:class:`~quatanim.track.Asset```, ``:data:`UNIT_TOLERANCE```), which Markdown would show
verbatim. Before mkdocstrings renders a docstring, each role becomes inline code of its target
(``~`` keeps the last component only, as Sphinx shows it). mkdocs.yml loads it; the docstrings
themselves are unchanged.
"""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|data|attr|exc|obj|const):`(~?)([^`]+)`")


def plain(text: str) -> str:
    """``text`` with every Sphinx role replaced by inline code of its target."""
    return _ROLE.sub(lambda m: f"`{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}`", text)


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx roles of every docstring Griffe loads."""

    def on_object(self, *, obj, **kwargs) -> None:  # noqa: D102 (griffe's hook)
        if obj.docstring is not None:
            obj.docstring.value = plain(obj.docstring.value)
