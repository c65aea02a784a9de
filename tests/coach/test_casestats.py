"""Per-case statistics: cases_by_id in `game --json` and `casecoord cases stats LOG`."""

import json

import pytest

from lab.cli.main import main
from lab.sim.casetable import cases_by_id, reason, totals


def last_json(capsys):
    out = capsys.readouterr().out
    return json.loads(out.strip().splitlines()[-1]), out


@pytest.mark.slow
def test_game_cases_by_id_adds_up_and_stats_on_its_log_gives_the_same_table(tmp_path, capsys):
    out, log = tmp_path / "g.json", tmp_path / "g.mcap"
    assert main(["game", "--minutes", "6", "--mode", "both", "--seed", "4", "--json", str(out),
                 "--log", str(log)]) == 0
    text = capsys.readouterr().out
    data = json.loads(out.read_text())["modes"]
    cbr, implicit = data["cbr"], data["implicit"]
    assert implicit["cases_by_id"] == {} and implicit["cases"]["started"] == 0
    table = cbr["cases_by_id"]
    assert cbr["cases"]["started"] > 5 and len(table) > 1
    assert sum(e["retrieved"] for e in table.values()) == cbr["cases"]["started"]
    assert sum(e["succeeded"] for e in table.values()) == cbr["cases"]["succeeded"]
    for k, v in cbr["cases"]["aborted"].items():
        assert sum(e["aborted"].get(k, 0) for e in table.values()) == v, k
    for cid, e in table.items():
        assert e["retrieved"] == e["succeeded"] + sum(e["aborted"].values()) + e["running"], cid
        for outcome, reasons in e["reasons"].items():
            assert sum(reasons.values()) == e["aborted"][outcome], (cid, outcome)
            assert all(why.split(":")[0] in ("tm1", "tm2", "coordinator") for why in reasons), reasons
    failures = [sum(e["aborted"].values()) for e in table.values()]
    assert failures == sorted(failures, reverse=True) and failures[0] > 0
    assert "plays that failed most" in text and next(iter(table)) in text

    assert main(["cases", "stats", str(log), "--json"]) == 0
    stats, printed = last_json(capsys)
    assert list(stats["modes"]) == ["cbr"]  # the implicit team runs no case
    assert stats["modes"]["cbr"]["cases_by_id"] == table
    t = stats["modes"]["cbr"]["totals"]
    assert {k: t[k] for k in ("started", "succeeded", "aborted")} == cbr["cases"]
    near = stats["modes"]["cbr"]["near_reset"]  # failures retrieved as the ball was put back at the centre
    assert all(0 < k <= sum(table[cid]["aborted"].values()) for cid, k in near.items())
    assert "failures retrieved within 1 s of the ball being put back at the centre: " in printed
    rows_printed = [line.split()[0] for line in printed.splitlines() if line.split() and line.split()[0] in table]
    assert rows_printed == list(table)  # worst first, as in the JSON

    from lab.watch.logs import read_log

    rows = read_log(log)
    kinds = {r["event"] for r in rows}
    assert {"sent", "received", "transition", "execution", "outcome", "field"} <= kinds
    assert {"kick", "classified", "reset"} <= {r["kind"] for r in rows if r["event"] == "field"}
    assert {r["robot"] for r in rows if r["event"] == "transition"} == {"1", "2", "c"}
    assert all(r["mode"] in ("cbr", "implicit") for r in rows)
    assert {r["case"] for r in rows if r["event"] == "execution"} == set(table)


def test_stats_of_a_trials_log_and_bad_logs(tmp_path, capsys):
    log = tmp_path / "t.jsonl"
    assert main(["trials", "--n", "12", "--loss", "0.2", "--seed", "3", "--log", str(log),
                 "--json", str(tmp_path / "t.json")]) == 0
    capsys.readouterr()
    assert main(["cases", "stats", str(log), "--json"]) == 0
    stats, _ = last_json(capsys)
    [(mode, section)] = stats["modes"].items()
    trials = json.loads((tmp_path / "t.json").read_text())
    assert mode == "trials" and section["totals"]["started"] == trials["trials"]  # one case per trial
    assert section["totals"]["succeeded"] == trials["succeeded"]

    with pytest.raises(SystemExit) as info:
        main(["cases", "stats", str(tmp_path / "missing.jsonl")])
    assert info.value.code == 2 and "missing.jsonl: no such file" in capsys.readouterr().err
    old = tmp_path / "old.jsonl"
    old.write_text(json.dumps({"t": 0, "event": "sent", "from": "1", "to": "2", "type": "TeamState"}) + "\n")
    assert main(["cases", "stats", str(old)]) == 1
    assert "no case executions in it" in capsys.readouterr().err
    for name, text, message in (
            ("junk.jsonl", "\n{not json\n", "junk.jsonl: line 2: not JSON"),
            ("list.jsonl", "[1, 2]\n", "list.jsonl: line 1: expected a JSON object, got list"),
            ("partial.jsonl", '{"event": "execution", "t": 1.0, "case": "x"}\n',
             "partial.jsonl: record 1: execution record without 'robots'"),
            ("junk.mcap", "not an mcap file\n", "junk.mcap: not a readable MCAP file")):
        (tmp_path / name).write_text(text)
        assert main(["cases", "stats", str(tmp_path / name)]) == 1
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err, err


def execution(outcome, detail, exec_id=1, case="c1", origin="1"):
    return {"event": "execution", "exec_id": exec_id, "case": case, "robots": ["2", "1"], "roles": ["tm1", "tm2"],
            "outcome": outcome, "origin": origin, "detail": detail}


def test_reasons_name_the_role_and_the_robots_own_detail():
    outs = [{"robot": "1", "exec_id": 1, "outcome": "timeout", "origin": "1", "detail": "action 2 (receive) took "
             "too long"}, {"robot": "2", "exec_id": 1, "outcome": "timeout", "origin": "1", "detail": "aborted by 1"}]
    assert reason(execution("timeout", "robot 1 aborted"), outs) == "tm2: action 2 (receive) took too long"
    assert reason(execution("lost_case", "the ball left the case's scope"), []) == \
        "coordinator: the ball left the case's scope"
    assert reason(execution("success", "every robot finished its actions"), []) is None
    assert reason(execution("refused", "robot 2 aborted", origin="2"), []).startswith("tm1: refused")
    table = cases_by_id([execution("timeout", "robot 1 aborted"), execution("success", "done", 2),
                         execution("", "", 3, case="c2")], outs)
    assert table["c1"] == {"retrieved": 2, "succeeded": 1, "aborted": {"timeout": 1, "network": 0, "lost_case": 0},
                           "running": 0, "reasons": {"timeout": {"tm2: action 2 (receive) took too long": 1}}}
    assert table["c2"]["running"] == 1 and list(table) == ["c1", "c2"]
    assert totals(table) == {"started": 3, "succeeded": 1, "aborted": {"timeout": 1, "network": 0, "lost_case": 0},
                             "running": 1}
