"""Run the Khronos glTF validator (npm ``gltf-validator``, pinned in ``tests/validator``) from tests.

``make test`` installs it with ``npm ci`` into ``tests/validator/node_modules``. When it is
missing, :func:`require_validator` skips the calling test locally with a reason, and fails it
under CI (environment variable ``CI`` set to a true value): conformance tests never skip in CI.

Starting node and loading the validator costs most of a call, so :func:`validate` takes many
files at once.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from dataclasses import dataclass, field

import pytest

VALIDATOR_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "validator")
SCRIPT = os.path.join(VALIDATOR_DIR, "validate.js")
PACKAGE = os.path.join(VALIDATOR_DIR, "node_modules", "gltf-validator", "package.json")

#: Severity numbers in the validator's report.
ERROR, WARNING, INFO, HINT = 0, 1, 2, 3


@dataclass
class Report:
    """The issues the validator found in one file."""

    file: str
    num_errors: int
    num_warnings: int
    num_infos: int = 0
    messages: list[dict] = field(default_factory=list)

    def codes(self, severity: int | None = None) -> list[str]:
        """Issue codes (all, or of one severity) in report order."""
        return [m["code"] for m in self.messages if severity is None or m.get("severity") == severity]

    def summary(self) -> str:
        lines = [f"{self.file}: {self.num_errors} errors, {self.num_warnings} warnings"]
        lines += [f"  [{m.get('severity')}] {m.get('code')} {m.get('pointer', '')}: {m.get('message')}"
                  for m in self.messages if m.get("severity", 9) <= WARNING]
        return "\n".join(lines)


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def skip_or_fail(reason: str | None, what: str) -> None:
    """Nothing when ``reason`` is None; else skip the calling test locally, fail it in CI (``CI must run what``)."""
    if reason is None:
        return
    if in_ci():
        pytest.fail(f"CI must run {what}: {reason}")
    pytest.skip(reason)


def missing_reason() -> str | None:
    """Why the validator cannot run here, or None when it can."""
    if shutil.which("node") is None:
        return "node is not installed (needed for the Khronos glTF validator)"
    if not os.path.exists(PACKAGE):
        return "the glTF validator is not installed; run `make test` (npm ci in tests/validator)"
    return None


def require_validator() -> None:
    """Skip (locally) or fail (in CI) the calling test when the validator is unavailable."""
    skip_or_fail(missing_reason(), "the glTF validator")


def validate(*paths: str) -> list[Report]:
    """Validate each file (``.gltf`` with its resources, or ``.glb``) in one node process."""
    require_validator()
    if not paths:
        return []
    paths = [os.fspath(p) for p in paths]
    result = subprocess.run(["node", SCRIPT, *map(os.path.abspath, paths)], cwd=VALIDATOR_DIR, capture_output=True,
                            text=True, timeout=300)
    if result.returncode != 0:
        raise RuntimeError(f"the glTF validator failed (status {result.returncode}): {result.stderr}")
    return [Report(file=path, num_errors=item["numErrors"], num_warnings=item["numWarnings"],
                   num_infos=item.get("numInfos", 0), messages=item["messages"])
            for path, item in zip(paths, json.loads(result.stdout))]


def warning_codes(report: Report) -> set[str]:
    return set(report.codes(WARNING))


def assert_valid(*paths: str, baseline: dict[str, set[str]] | None = None) -> list[Report]:
    """Assert zero errors, and no warning codes beyond ``baseline[path]`` (the input's own warnings)."""
    reports = validate(*paths)
    problems = []
    for report in reports:
        allowed = (baseline or {}).get(report.file, set())
        extra = warning_codes(report) - allowed
        if report.num_errors or extra:
            problems.append(report.summary())
    assert not problems, "glTF validator:\n" + "\n".join(problems)
    return reports
