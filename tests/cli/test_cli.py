"""The casecoord command line: outputs, JSON forms and exit codes."""

import json
import subprocess
import sys

import jsonschema
import pytest
import yaml

from lab.cli.main import main
from tests.support import CASES, GOOD_CASE, ROOT, png_size


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err




def test_validate_shipped(capsys, shipped):
    code, out, _ = run(capsys, "--library", str(CASES), "cases", "validate")
    assert code == 0
    assert out.startswith(f"OK: {len(shipped)} cases (")
    assert f"digest sha256:{shipped.digest}" in out


def test_validate_reports_every_error_and_exits_1(capsys, write):
    bad = write(GOOD_CASE.replace("tau_x: 500", "tau_x: 0").replace("pass: {to: tm2}", "pass: {to: tm7}"))
    code, out, err = run(capsys, "cases", "validate", str(bad))
    assert code == 1 and out == ""
    lines = err.splitlines()
    assert lines[0] == "invalid case library: 2 error(s) in 1 file(s)"
    assert lines[1] == f"{bad}:10:12: [0].scope.ball.tau_x: must be more than 0 mm, got 0"
    assert lines[2] == f"{bad}:14:16: [0].solution.tm1[1].pass.to: 'tm7' is not a role; roles are tm1, tm2, tm3, tm4"


def test_any_command_refuses_an_invalid_library(capsys, write):
    bad = write(GOOD_CASE.replace("tau_x: 500", "tau_x: 0"))
    for argv in (["cases", "list"], ["retrieve", "--ball", "0", "0", "--robot", "1", "0", "0", "0"]):
        code, out, err = run(capsys, "--library", str(bad), *argv)
        assert code == 1 and out == "" and "tau_x" in err


def test_list_table_and_json(capsys, shipped):
    code, out, _ = run(capsys, "cases", "list")
    assert code == 0
    assert out.splitlines()[0].split()[:5] == ["id", "roles", "opp", "ball", "region"]
    assert "mid-centre-give-and-go~m" in out and shipped.digest in out
    code, out, _ = run(capsys, "cases", "list", "--json")
    rows = json.loads(out)
    assert len(rows) == len(shipped)
    row = next(r for r in rows if r["id"] == "opp-edge-goalie-one-two~m")
    assert (row["roles"], row["opponents"], row["mirrored"], row["file"]) == (2, 2, True, "cases/opponents.yaml")


def test_schema_accepts_the_shipped_files_and_rejects_bad_ones(capsys):
    _, out, _ = run(capsys, "cases", "schema")
    validator = jsonschema.Draft202012Validator(json.loads(out))
    for path in sorted(CASES.glob("*.yaml")):
        assert list(validator.iter_errors(yaml.safe_load(path.read_text()))) == [], path
    good = yaml.safe_load(GOOD_CASE)
    assert validator.is_valid(good) and validator.is_valid(good[0])
    for old, new in [("get_ball", "grab_ball"), ("{to: tm2}", "{to: tm2, power: 3}"), ("tau_x: 500", "tau_x: 0"),
                     ("tm2:\n      - go_to", "tm5:\n      - go_to")]:
        assert not validator.is_valid(yaml.safe_load(GOOD_CASE.replace(old, new, 1))), old
    waits = [{"wait": {"seconds": 1}}, {"wait": {"until": "ball_moving"}},
             {"wait": {"seconds": 1, "until": "ball_moving"}}]
    assert [validator.is_valid([{**good[0], "solution": {**good[0]["solution"], "tm1": [w]}}]) for w in waits] == [
        True, True, False]


def test_show_with_picture(capsys, tmp_path):
    png = tmp_path / "p.png"
    code, out, _ = run(capsys, "cases", "show", "mid-centre-give-and-go~m", "--png", str(png), "--yaml")
    assert code == 0
    assert "mirrored twin of mid-centre-give-and-go" in out
    assert "tm1: get_ball; pass to tm2; go_to (1300, 0) 0°; receive from tm2; shoot center" in out
    assert " 6. tm2 pass to tm1" in out
    assert "  - pass:\n      to: tm2" in out  # the file form
    assert png_size(png) == (924, 660)


def test_render(capsys, tmp_path):
    code, out, _ = run(capsys, "cases", "render", "--out", str(tmp_path), "quartet-box-attack",
                       "opp-def-pressed-wide-outlet")
    assert code == 0 and "2 picture(s)" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["opp-def-pressed-wide-outlet.png", "quartet-box-attack.png"]
    code, _, err = run(capsys, "cases", "render", "--out", str(tmp_path), "no-such-case")
    assert code == 1 and "unknown case id 'no-such-case'" in err


ROBOTS = ["--ball", "100", "50", "--robot", "1", "-150", "0", "0", "--robot", "2", "700", "800", "-90"]


def test_retrieve_explains(capsys):
    code, out, _ = run(capsys, "retrieve", *ROBOTS, "--top", "2", "--why-not", "att-box-shot-cover")
    assert code == 0
    assert "#1 mid-centre-give-and-go  (2 robots)  similarity 0.963  cost 121 mm" in out
    assert "tm1 <- robot 1: walk 71 mm to (-100, 50) facing 0°; then get_ball, pass to tm2, go_to (1400, 50)" in out
    assert "#3" not in out
    assert "why not att-box-shot-cover: rejected by the ball filter: ball is 3.67 scope radii" in out


def test_retrieve_json(capsys, shipped):
    code, out, _ = run(capsys, "retrieve", *ROBOTS, "--top", "3", "--json", "--why-not", "att-box-shot-cover")
    assert code == 0
    data = json.loads(out)
    assert data["digest"] == shipped.digest
    best = data["candidates"][0]
    assert best["id"] == "mid-centre-give-and-go" and best["assignment"] == {"tm1": "1", "tm2": "2"}
    assert set(best) >= {"id", "similarity", "cost", "assignment"}
    assert best["adapted"]["tm2"] == [700.0, 750.0, -90.0]
    assert best["actions"]["tm1"][2] == {"go_to": {"x": 1400.0, "y": 50.0, "theta": 0.0}}
    assert len(data["candidates"]) == 3 and data["matched"] >= 3
    assert data["why_not"]["stage"] == "ball" and data["why_not"]["rank"] is None
    _, out, _ = run(capsys, "retrieve", *ROBOTS, "--json", "--why-not", "mid-centre-give-and-go")
    assert json.loads(out)["why_not"] == {"id": "mid-centre-give-and-go", "stage": "accepted",
                                          "detail": "passes every filter", "rank": 1}
    _, out, _ = run(capsys, "retrieve", *ROBOTS, "--json", "--why-not", "mid-centre-give-and-go~m")
    why = json.loads(out)["why_not"]
    assert why["stage"] == "accepted" and why["rank"] > 3  # a candidate, just not shown in the top 3


def test_retrieve_options_and_bad_input(capsys):
    _, out, _ = run(capsys, "retrieve", *ROBOTS, "--max-cost", "100", "--json")
    assert all(c["cost"] <= 100 for c in json.loads(out)["candidates"])
    code, out, _ = run(capsys, "retrieve", *ROBOTS, "--opponent", "300", "200", "--cost", "max")
    assert code == 0 and "opponents (300, 200)" in out and "cost max" in out
    with pytest.raises(SystemExit) as info:
        main(["retrieve", "--ball", "0", "0", "--robot", "1", "x", "0", "0"])
    assert info.value.code == 2 and "argument --robot: '1' 'x' '0' '0': 'x' is not a number (mm)" in \
        capsys.readouterr().err
    code, _, err = run(capsys, "retrieve", "--ball", "0", "0")
    assert code == 2 and "give at least one --robot" in err
    code, _, err = run(capsys, "retrieve", "--ball", "0", "0", "--robot", "1", "0", "2500", "0")
    assert code == 2 and "(0, 2500) is off the field; it must be within 300 mm of the lines" in err
    code, _, err = run(capsys, "retrieve", "--ball", "2750", "0", "--robot", "1", "0", "0", "0")
    assert code == 2 and "the ball is out of play" in err
    code, _, err = run(capsys, "retrieve", *ROBOTS, "--why-not", "nope")
    assert code == 1 and "unknown case id 'nope'" in err
    with pytest.raises(SystemExit) as info:
        main(["retrieve", "--ball", "0"])
    assert info.value.code == 2


def test_console_script_is_installed():
    exe = ROOT / ".venv" / "bin" / "casecoord"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "lab.cli"]
    done = subprocess.run([*cmd, "cases", "validate"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.startswith("OK: "), done.stderr


def test_security_init_reports_what_it_wrote_and_keeps_a_team_s_certificates(capsys, tmp_path):
    sec = tmp_path / "sec"
    assert main(["security", "init", str(sec), "--robots", "1,2,3", "--team", "red"]) == 0
    out = capsys.readouterr().out
    on_disk = sorted(p.name for p in sec.iterdir())
    assert f"wrote {len(on_disk)} files in {sec}/ for team red" in out and len(on_disk) == 2 + 2 * 7 + 1
    assert "robot-1, robot-2, robot-3, retriever, fieldsim, router, lab" in out
    assert f'tls = "{sec.resolve()}"' in out
    before = (sec / "ca.pem").read_bytes()
    assert main(["security", "init", str(sec)]) == 1
    assert "already holds a CA" in capsys.readouterr().err and (sec / "ca.pem").read_bytes() == before
    assert main(["security", "init", str(sec), "--force"]) == 0 and (sec / "ca.pem").read_bytes() != before


def test_library_and_config_may_follow_the_command(capsys, write, tmp_path):
    mine = write(GOOD_CASE, "mine.yaml")
    assert main(["cases", "list", "--library", str(mine)]) == 0
    out = capsys.readouterr().out
    assert "demo-pass" in out and "2 cases (1 defined" in out
    assert main(["--library", str(CASES), "cases", "list", "--library", str(mine), "--json"]) == 0
    ids = {r["id"] for r in json.loads(capsys.readouterr().out)}
    assert "demo-pass" in ids and "mid-centre-give-and-go" in ids  # added to those before the command
    (tmp_path / "conf").mkdir()
    (tmp_path / "conf" / "retrieval.toml").write_text("[retrieval]\nmax_cost = 100\n")
    assert main(["retrieve", *ROBOTS, "--config", str(tmp_path / "conf"), "--json"]) == 0
    assert all(c["cost"] <= 100 for c in json.loads(capsys.readouterr().out)["candidates"])


def test_an_output_that_cannot_be_written_is_one_clear_line(capsys):
    """/proc passes the up-front check (a folder root may write in) but refuses new files: the write itself
    fails, and the command says so and exits 1."""
    import os

    if os.geteuid() != 0:
        pytest.skip("needs root: for anyone else /proc is refused up front (exit 2)")
    for argv in (["cases", "coverage", "--png", "/proc/cov.png"], ["sim", "--minutes", "0.1", "--json", "/proc/s.json"],
                 ["cases", "show", "mid-centre-give-and-go", "--png", "/proc/c.png"]):
        assert main(argv) == 1, argv
        err = capsys.readouterr().err
        assert "cannot write it" in err and "/proc/" in err and "Traceback" not in err


def test_outputs_that_would_block_or_overwrite_are_refused_before_the_run(capsys, tmp_path):
    import os

    fifo = tmp_path / "replay.html"
    os.mkfifo(fifo)
    with pytest.raises(SystemExit) as exc:  # a usage error, from the parser
        main(["game", "--minutes", "60", "--replay", str(fifo)])
    out, err = capsys.readouterr()
    assert exc.value.code == 2 and "a FIFO or a socket, not a file" in err and "kick class" not in out
    same = str(tmp_path / "same.html")
    code, out, err = run(capsys, "game", "--minutes", "60", "--replay", same, "--log", same)
    assert code == 2 and "--log and --replay name the same file" in err and "kick class" not in out
    code, out, err = run(capsys, "game", "--minutes", "0.2", "--mode", "cbr", "--log", str(tmp_path / "g.jsonl"))
    assert code == 0 and "with the scene" not in out  # JSON lines hold no scene
