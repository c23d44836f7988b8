"""Package attributes loaded on first use (PEP 562), so that importing a package imports little."""

from __future__ import annotations

import importlib


def lazy_getattr(package: str, exports: dict, namespace: dict):
    """A module ``__getattr__`` for ``package``: ``exports`` maps a public name to the submodule
    (relative to ``package``) that defines it; the value is imported on first access and cached in
    ``namespace`` (the package's globals)."""

    def __getattr__(name: str):
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{module}", package), name)
        namespace[name] = value
        return value

    return __getattr__
