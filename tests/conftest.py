"""The tests' fixtures and tiers. Every test runs what make test built (the compiled modules, when their build
matches). The tiers are markers (pyproject.toml): ``daemons`` (real processes or Zenoh sessions: every test under
tests/net and tests/daemons, and those marked elsewhere), ``browser`` (Debian's chromium) and ``slow`` (a long run
in one process); ``make test-quick`` runs the rest, ``make test`` everything (docs/development.md)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from casecoord import accel

accel.enable()  # the tests run what make test built (make accel), before any test imports a hot module

from casecoord.cases.library import Library, load_library  # noqa: E402
from tests.support import CASES  # noqa: E402


@pytest.fixture(scope="session")
def shipped() -> Library:
    return load_library([CASES])


@pytest.fixture
def write(tmp_path: Path):
    """Write a case file (dedented) under tmp_path and return its path."""

    def _write(text: str, name: str = "cases.yaml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text))
        return path

    return _write


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The tests of the packages that run processes are the daemons tier, wherever a marker was not written; the
    long ones (slow, then daemons) go first, so that the workers of ``-n auto`` finish together."""
    for item in items:
        if Path(item.path).parent.name in ("net", "daemons"):
            item.add_marker(pytest.mark.daemons)
    items.sort(key=lambda item: 0 if item.get_closest_marker("slow") else 1 if item.get_closest_marker("daemons")
               else 2)
