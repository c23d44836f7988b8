"""quatanim's version, in a module of its own so that any row of the library can read it without
importing the package's front door (``quatanim/__init__.py`` re-exports it)."""

__version__ = "0.1.0"
