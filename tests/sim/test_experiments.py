"""The experiment commands: trials and game, their tables and JSON files."""

import json

import pytest

from casecoord.config.field import FieldConfig
from lab.cli.main import main
from lab.sim.game import play


def test_trials_cli_json_and_log(tmp_path, capsys):
    out_json, out_log = tmp_path / "t.json", tmp_path / "t.jsonl"
    code = main(["trials", "--n", "8", "--protocol", "reliable", "--loss", "0.1", "--seed", "2",
                 "--json", str(out_json), "--log", str(out_log)])
    text = capsys.readouterr().out
    assert code == 0 and "8 trials, protocol reliable, seed 2" in text and "success" in text
    data = json.loads(out_json.read_text())
    assert set(data) >= {"trials", "succeeded", "failed", "protocol", "channel", "seed"}
    assert data["trials"] == 8 and data["succeeded"] + sum(data["failed"].values()) == 8
    assert set(data["failed"]) == {"timeout", "network", "lost_case"} and data["channel"]["loss"] == 0.1
    rows = [json.loads(x) for x in out_log.read_text().splitlines()]
    kinds = {r["event"] for r in rows}
    assert {"sent", "received", "transition", "trial"} <= kinds
    assert sum(r["event"] == "trial" for r in rows) == 8


def test_a_larger_teams_trials_keep_the_pairs_draw_and_retrieval_picks_who_plays(shipped, tmp_path, capsys):
    """Robots 1 and 2 and the ball stand where a 2-robot trial puts them, the others anywhere on the field, clear
    of the ball and of each other; retrieval then gives the case to the cheapest pair, often another one."""
    import math

    from casecoord.cases.trialset import trial_library
    from casecoord.config.network import ChannelConfig, protocol_settings
    from lab.sim.trials import OTHERS_CLEAR_BALL, OTHERS_CLEAR_ROBOT, run_trials, trial_setup

    lib, config = trial_library(shipped), FieldConfig()
    geo = config.field
    for k in range(30):
        pair, team = trial_setup(lib, config, k, 7), trial_setup(lib, config, k, 7, robots=6)
        assert pair[0] is team[0] and pair[1] == team[1] and pair[3] == team[3] and team[2][:2] == pair[2]
        others = team[2][2:]
        assert [s.id for s in others] == ["3", "4", "5", "6"]
        for i, s in enumerate(others):
            assert abs(s.x) < geo.half_length and abs(s.y) < geo.half_width
            assert math.hypot(s.x - team[1][0], s.y - team[1][1]) > OTHERS_CLEAR_BALL
            assert all(math.hypot(s.x - o.x, s.y - o.y) > OTHERS_CLEAR_ROBOT for o in team[2][:2 + i])
    messaging, coord = protocol_settings("reliable")
    a = run_trials(shipped, config, 16, messaging, ChannelConfig(), 4, coord, robots=5)
    b = run_trials(shipped, config, 16, messaging, ChannelConfig(), 4, coord, robots=5)
    assert a.as_json() == b.as_json() and [r.players for r in a.results] == [r.players for r in b.results]
    assert all(len(r.players) == 2 and set(r.players) <= {"1", "2", "3", "4", "5"} for r in a.results)
    assert any(set(r.players) != {"1", "2"} for r in a.results)  # another pair was cheaper
    j = a.as_json()
    assert j["robots"] == 5 and j["placed_robots_played"] == sum(set(r.players) == {"1", "2"} for r in a.results)
    assert j["agreement"] == 16 and j["stuck"] == 0  # judged on the pair that played: the others have no outcome
    out = tmp_path / "t.json"
    assert main(["trials", "--n", "4", "--robots", "3", "--seed", "2", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "4 trials, protocol simple, seed 2, 3 robots" in text and "played by robots 1 and 2" in text
    assert json.loads(out.read_text())["robots"] == 3


def test_game_modes_differ_and_the_json_has_the_promised_shape(shipped, tmp_path, capsys):
    cbr, eng = play(shipped, FieldConfig(), "cbr", 4, seed=3)
    implicit, _ = play(shipped, FieldConfig(), "implicit", 4, seed=3)
    assert cbr.cases["started"] > 0 and implicit.cases["started"] == 0
    assert sum(cbr.kicks.values()) > 5 and sum(implicit.kicks.values()) > 5
    assert cbr.messages["sent"] > 0 and eng.coordinator.records
    code = main(["game", "--minutes", "2", "--mode", "both", "--seed", "3", "--json", str(tmp_path / "g.json"),
                 "--plot", str(tmp_path / "g.png")])
    assert code == 0
    data = json.loads((tmp_path / "g.json").read_text())
    assert data["minutes"] == 2 and data["seed"] == 3 and set(data["modes"]) == {"cbr", "implicit"}
    assert data["library"]["digest"] == shipped.digest and data["engine"] == "inproc"
    assert data["protocol"] == "reliable" and data["deadlines"] == "progress"
    m = data["modes"]["cbr"]
    assert set(m) >= {"kicks", "percent", "kicks_to_goal", "kicks_to_goal_per_hour", "cases", "messages"}
    assert m["kicks_to_goal"] == m["kicks"]["to_goal"] and "goals" not in m
    assert set(m["kicks"]) == {"pass", "to_goal", "free"} and set(m["cases"]) >= {"started", "succeeded", "aborted"}
    assert set(m["cases"]["aborted"]) >= {"timeout", "network", "lost_case"}
    assert set(m["messages"]) >= {"sent", "bytes"}
    assert (tmp_path / "g.png").read_bytes()[:4] == b"\x89PNG"
    text = capsys.readouterr().out
    assert "cbr: 2 minutes" in text and "implicit: 2 minutes" in text and "per robot per minute" in text


def test_progress_goes_to_stderr_when_asked_and_never_to_stdout(capsys, tmp_path):
    assert main(["game", "--minutes", "2", "--mode", "cbr", "--progress"]) == 0
    out, err = capsys.readouterr()
    last = err.replace("\r", "\n").strip().splitlines()[-1]
    assert "cbr (inproc): 100%" in last and "2.0/2 sim min" in last and "x real time" in last and "cases" in last
    assert "sim min" not in out and "kick to pass" in out
    assert main(["game", "--minutes", "0.5", "--mode", "cbr"]) == 0  # stderr is not a terminal here: no bar
    assert "sim min" not in capsys.readouterr().err
    assert main(["trials", "--n", "3", "--progress"]) == 0
    last = capsys.readouterr().err.replace("\r", "\n").strip().splitlines()[-1]
    assert "trials: 100%" in last and "3/3" in last and "succeeded" in last


def test_same_seed_same_game(shipped):
    a, _ = play(shipped, FieldConfig(), "cbr", 1.5, seed=9)
    b, _ = play(shipped, FieldConfig(), "cbr", 1.5, seed=9)
    assert a.as_json() | {"wall_s": 0, "realtime_factor": 0} == b.as_json() | {"wall_s": 0, "realtime_factor": 0}


def test_analyze_recomputes_the_trials_table_from_an_mcap_log(tmp_path, capsys):
    log, out = tmp_path / "trials.mcap", tmp_path / "t.json"
    assert main(["trials", "--n", "10", "--loss", "0.15", "--seed", "5", "--log", str(log), "--json", str(out)]) == 0
    capsys.readouterr()
    assert log.read_bytes()[:8] == b"\x89MCAP0\r\n"
    assert main(["analyze", str(log), "--json"]) == 0
    analysed = json.loads(capsys.readouterr().out)  # nothing but the JSON
    expected = json.loads(out.read_text())
    assert analysed["trials"] == expected["trials"] == 10
    assert analysed["succeeded"] == expected["succeeded"] and analysed["failed"] == expected["failed"]
    from lab.watch.logs import read_log

    topics = {r["event"] for r in read_log(log)}
    assert {"sent", "received", "dropped", "transition", "trial"} <= topics
    with pytest.raises(SystemExit) as info:
        main(["analyze", str(tmp_path / "missing.mcap")])
    assert info.value.code == 2 and "missing.mcap: no such file" in capsys.readouterr().err
    game = tmp_path / "game.jsonl"
    assert main(["game", "--minutes", "0.5", "--mode", "cbr", "--log", str(game)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(game)]) == 1
    assert "a game log, with no trial records" in capsys.readouterr().err
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)))
    assert main(["analyze", str(garbage)]) == 1
    assert "not a log of casecoord's" in capsys.readouterr().err


def test_an_end_whose_announcements_were_all_lost_is_announced_again(shipped):
    """Bursty 50 % loss, seed 942072964 (bench/reliability.py's cell): in trial 23 every end announcement to
    robot 2 within 2 s of the end was lost, and it waited 41 s for an end it never heard, then recorded `network`.
    The coordinator now announces the end on while a robot's team state says it is still in the execution."""
    from casecoord.config.network import ChannelConfig, protocol_settings
    from lab.sim.trials import run_trials

    messaging, coord = protocol_settings("reliable")
    report = run_trials(shipped, FieldConfig(), 24, messaging, ChannelConfig.with_loss(0.5, 4.0), 942072964, coord)
    trial = report.results[23]
    assert trial.outcome == "success" and trial.agreed, trial
    assert trial.settle is not None and trial.settle <= 10.0, trial
