"""`casecoord cases coverage`: the share of ball positions the cases cover per team size, and the gaps."""

import json

import pytest

from lab.cli.main import main
from tests.support import png_size

HOLED = """\
- id: wide-top
  description: A wide scope over all of the field but its bottom corners.
  mirror: false
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 900}
    teammates:
      tm1: {x: -300, y: 900, theta: 0}
      tm2: {x: -500, y: -300, theta: 0}
  scope:
    ball: {tau_x: 4000, tau_y: 2900}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}
    tm2:
      - go_to: {x: 800, y: 0}
- id: defence-right
  description: Covers the defensive right corner.
  mirror: false
  roles: [tm1, tm2]
  problem:
    ball: {x: -1350, y: -900}
    teammates:
      tm1: {x: -1650, y: -900, theta: 0}
      tm2: {x: -1800, y: 300, theta: 0}
  scope:
    ball: {tau_x: 2000, tau_y: 1500}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}
    tm2:
      - go_to: {x: -500, y: 0}
- id: against-a-defender
  description: Would cover the attacking right corner, but only with an opponent there.
  mirror: false
  roles: [tm1, tm2]
  problem:
    ball: {x: 2000, y: -1400}
    teammates:
      tm1: {x: 1700, y: -1400, theta: 0}
      tm2: {x: 1500, y: -300, theta: 0}
    opponents:
      - {x: 2300, y: -800}
  scope:
    ball: {tau_x: 1500, tau_y: 1500}
    opponents:
      - {tau_x: 400, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1600, y: -200, theta: -90}
      - receive: {from: tm1}
      - shoot: {target: center}
- id: solo-centre
  description: A one-robot case around the centre spot.
  mirror: false
  roles: [tm1]
  problem:
    ball: {x: 0, y: 0}
    teammates:
      tm1: {x: -300, y: 0, theta: 0}
  scope:
    ball: {tau_x: 500, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}
"""


def coverage_json(capsys, library, *options):
    """The last line of `cases coverage --json` as data, and the whole output."""
    code = main(["--library", str(library), "cases", "coverage", *options, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out.strip().splitlines()[-1]), out


def test_a_known_hole_is_found_where_it_is(capsys, write, tmp_path):
    lib = write(HOLED)
    data, text = coverage_json(capsys, lib)
    assert set(data["robots"]) == {"1", "2"} and data["step"] == 50.0 and data["grid"] == [109, 73]
    two = data["robots"]["2"]
    assert two["cases"] == 2  # the case with an opponent does not count
    [gap] = two["gaps"]
    # wide-top's q at the corner (2700, -1800): (2700/4000)^2 + (2700/2900)^2 = 1.32; at (1300, -1800) 0.97 and at
    # (2700, -1200) 0.98: the hole is the attacking right corner, inside those bounds
    assert gap["region"] == "attack/right"
    assert gap["x"][1] == 2700 and gap["y"][0] == -1800
    assert 1300 < gap["x"][0] < 2000 and -1800 < gap["y"][1] < -1200
    assert two["covered"] + gap["points"] == two["points"] == 109 * 73
    assert 95 < two["percent"] < 100
    assert "attack/right" in text and "gaps of the 2-robot cases" in text
    one = data["robots"]["1"]  # one small ellipse of 500 mm radius: about pi * 500^2 of the field
    assert one["cases"] == 1 and abs(one["percent"] - 100 * 3.1416 * 500**2 / (5400 * 3600)) < 0.5
    assert {g["region"] for g in one["gaps"]} == {f"{z}/{s}" for z in ("defence", "midfield", "attack")
                                                  for s in ("left", "centre", "right")}


def test_mirrored_twins_count(capsys, write):
    lib = write(HOLED.replace("- id: wide-top\n  description: A wide scope over all of the field but its bottom "
                              "corners.\n  mirror: false", "- id: wide-top\n  description: Its twin covers the "
                              "bottom.\n  mirror: true"))
    data, _ = coverage_json(capsys, lib)
    assert data["robots"]["2"]["cases"] == 3 and data["robots"]["2"]["percent"] == 100.0
    assert data["robots"]["2"]["gaps"] == []


def test_coarser_step_picture_and_bad_step(capsys, write, tmp_path):
    lib = write(HOLED)
    png = tmp_path / "cov.png"
    data, text = coverage_json(capsys, lib, "--step", "200", "--png", str(png))
    assert data["step"] == 200.0 and data["grid"] == [28, 19]
    assert f"picture: {png}" in text and png_size(png)[0] > 800
    with pytest.raises(SystemExit) as info:
        main(["--library", str(lib), "cases", "coverage", "--step", "0"])
    assert info.value.code == 2 and "argument --step: '0': must be a finite number (mm), >= 10 and <= 1000" in \
        capsys.readouterr().err
