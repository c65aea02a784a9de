"""lab.verify.figures: the digests of the README's figures, recorded and checked, blind to wall-clock fields."""

from __future__ import annotations

import json

from lab.verify import figures

TRIALS = ["trials", "--n", "2", "--seed", "1"]


def test_a_digest_ignores_the_wall_clock_and_nothing_else() -> None:
    run = {"wall_s": 1.5, "rows": [{"goals": 3, "realtime_factor": 40.0}], "compiled": True}
    assert figures.scrub(run) == {"rows": [{"goals": 3}]}
    assert figures.scrub({"rows": [{"goals": 4}]}) != figures.scrub(run)


def test_a_record_is_checked_command_by_command(tmp_path, capsys) -> None:
    first, again = figures.digest(TRIALS, tmp_path), figures.digest(TRIALS, tmp_path)
    assert "digest" in first and first["digest"] == again["digest"]  # the same seed, the same figures
    other = figures.digest([*TRIALS[:-1], "2"], tmp_path)
    assert other["digest"] != first["digest"]
    record = tmp_path / "record.json"
    record.write_text(json.dumps({"results": {json.dumps(TRIALS): first}}))
    assert figures.main(["check", str(record)]) == 0
    assert "1 of 1 the same" in capsys.readouterr().out
    record.write_text(json.dumps({"results": {json.dumps(TRIALS): other}}))
    assert figures.main(["check", str(record)]) == 1
    out = capsys.readouterr().out
    assert " DIFFERENT  casecoord trials --n 2 --seed 1" in out and "0 of 1 the same" in out


def test_a_failing_command_and_a_bad_record_are_reported(tmp_path, capsys) -> None:
    failed = figures.digest(["trials", "--n", "-3"], tmp_path)
    assert "error" in failed and "exit 2" in failed["error"]
    (tmp_path / "bad.json").write_text("{not json")
    assert figures.main(["check", str(tmp_path / "bad.json")]) == 1
    assert "not a record of python -m lab.verify.figures record" in capsys.readouterr().err


def test_the_record_holds_the_readme_s_figures_and_make_run_on_demand() -> None:
    commands = [" ".join(c) for c in figures.commands()]
    assert "trials --paper --protocol reliable --seed 5" in commands
    assert "game --minutes 60 --opponents 2 --mode both --seed 1" in commands
    assert not any("zenoh" in c for c in commands)
    assert any("zenoh" in " ".join(c) for c in figures.commands(daemons=True))


def test_the_tutorial_play_is_the_readme_s() -> None:
    play = figures.tutorial_play()
    assert play.startswith("- id: my-wing-cutback\n") and "      - dribble: {to: [2200, -1000]}\n" in play
    assert play.endswith("      - shoot: {target: left}\n") and "EOF" not in play
