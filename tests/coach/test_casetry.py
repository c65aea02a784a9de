"""`casecoord cases try ID`: one case played N times from its own problem situation, and why it fails."""

import json

import pytest

from lab.cli.main import main
from tests.support import CASES, ROOT

COACH = ROOT / "docs" / "coach"


def try_json(capsys, *argv):
    code = main([*argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out.strip().splitlines()[-1]), out


def test_a_well_made_case_succeeds_and_the_same_seed_gives_the_same_report(capsys):
    argv = ["--library", str(CASES), "cases", "try", "att-centre-square-pass", "--n", "10", "--seed", "3"]
    data, text = try_json(capsys, *argv)
    assert data["case"] == "att-centre-square-pass" and data["runs"] == 10 and data["seed"] == 3
    assert data["succeeded"] >= 8 and data["protocol"] == "reliable"
    assert sum(data["outcomes"].values()) == 10
    assert sum(len(f["runs"]) for f in data["failures"]) == 10 - data["succeeded"]
    assert "att-centre-square-pass: 10 runs from its problem situation (2 robots)" in text
    again, _ = try_json(capsys, *argv)
    assert again == data
    twin, _ = try_json(capsys, "--library", str(CASES), "cases", "try", "att-centre-square-pass~m", "--n", "3")
    assert twin["case"] == "att-centre-square-pass~m" and twin["runs"] == 3


def test_the_docs_bad_play_fails_on_its_receive_and_its_fix_does_not(capsys, tmp_path):
    """The worked example of docs/coach.md: a runner that waits before its run is too late for the pass."""
    replay = tmp_path / "try.html"
    bad, text = try_json(capsys, "--library", str(COACH / "first.yaml"), "cases", "try", "coach-mid-through-ball",
                         "--n", "8", "--replay", str(replay))
    assert bad["succeeded"] <= 3
    top = bad["failures"][0]
    assert top["outcome"] == "timeout" and top["reason"] == "tm2: action 3 (receive) took too long"
    assert len(top["runs"]) >= 5
    assert "why it failed" in text and "tm2: action 3 (receive) took too long" in text
    page = replay.read_text()
    assert f"replay: {replay} (8 runs one after the other)" in text
    assert page.count('"kind":"run"') == 8 and '"why":"run 0: ' in page and "took too long" in page
    fixed, _ = try_json(capsys, "--library", str(COACH / "fixed.yaml"), "cases", "try", "coach-mid-through-ball",
                        "--n", "8")
    assert fixed["succeeded"] >= 7


def test_unknown_case_and_bad_counts(capsys):
    code = main(["--library", str(CASES), "cases", "try", "att-centre-square-pas"])
    err = capsys.readouterr().err
    assert code == 1 and "unknown case id 'att-centre-square-pas'; did you mean att-centre-square-pass" in err
    with pytest.raises(SystemExit) as info:
        main(["--library", str(CASES), "cases", "try", "att-centre-square-pass", "--n", "0"])
    assert info.value.code == 2 and "argument --n: '0': must be a whole number (runs), >= 1" in capsys.readouterr().err


def test_a_case_with_an_opponent_is_tried_against_it(capsys):
    still, _ = try_json(capsys, "--library", str(CASES), "cases", "try", "opp-mid-defender-ahead-wing-pass",
                        "--n", "5", "--opponents", "still")
    assert still["opponents"] == "still" and still["succeeded"] >= 4
    scripted, _ = try_json(capsys, "--library", str(CASES), "cases", "try", "opp-mid-defender-ahead-wing-pass",
                           "--n", "5")
    assert scripted["opponents"] == "scripted" and scripted != still
