"""Shared pytest configuration: the ``--slow`` option for long fuzz and scale runs."""

from __future__ import annotations

import pytest


def pytest_addoption(parser):
    parser.addoption("--slow", action="store_true", default=False,
                     help="run long cases (more fuzz examples, large files)")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--slow"):
        return
    skip_slow = pytest.mark.skip(reason="long case; run with --slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip_slow)


@pytest.fixture
def slow(request) -> bool:
    """True when the run was started with ``--slow``."""
    return bool(request.config.getoption("--slow"))
