"""Loggers that do not import :mod:`logging` until someone else has.

``import logging`` costs a few milliseconds at every start (it imports
``string``, ``traceback``, ``weakref``...), and quatanim only logs at INFO and
DEBUG. Until :mod:`logging` is imported, nobody can have configured a handler
or lowered a level (the CLI's ``-v`` imports it to do so), and the default root
level, WARNING, drops INFO and DEBUG records: they are dropped here without
making them. Once :mod:`logging` is loaded, every call goes to the real logger.
"""

from __future__ import annotations

import sys


class LazyLogger:
    """``info`` and ``debug`` of ``logging.getLogger(name)``, once :mod:`logging` is in use."""

    __slots__ = ("name",)

    def __init__(self, name: str):
        self.name = name

    def _log(self, method: str, message: str, args: tuple) -> None:
        logging = sys.modules.get("logging")
        if logging is not None:
            getattr(logging.getLogger(self.name), method)(message, *args, stacklevel=3)

    def info(self, message: str, *args) -> None:
        self._log("info", message, args)

    def debug(self, message: str, *args) -> None:
        self._log("debug", message, args)


def get_logger(name: str) -> LazyLogger:
    return LazyLogger(name)
