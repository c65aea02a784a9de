from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from casecoord import accel

accel.enable()  # the tests run what make test built (make accel), before any test imports a hot module

from casecoord.cases.library import Library, load_library  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "cases"
CONFIG = ROOT / "config"

GOOD_CASE = """\
- id: demo-pass
  description: Pass forward and shoot.
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 300}
    teammates:
      tm1: {x: -200, y: 300, theta: 0}
      tm2: {x: 900, y: 900, theta: 180}
  scope:
    ball: {tau_x: 500, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1000, y: 800, theta: -30}
      - receive: {from: tm1}
      - shoot: {target: left}
"""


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
