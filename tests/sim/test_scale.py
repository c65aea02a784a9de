"""Teams larger than the paper's pair (issue: SPL-size teams): the in-process game with up to 7 robots."""

import pytest

from casecoord.config.field import FieldConfig
from fieldsim.field import LINEUP, paper_lineup
from fieldsim.world import OWN
from tests.support import ROOT


def test_the_lineup_holds_up_to_seven_robots_on_our_half():
    geo = FieldConfig().field
    for n in range(1, 8):
        ours = [s for s in paper_lineup(n, 2) if s.team == OWN]
        assert [s.id for s in ours] == [str(k) for k in range(1, n + 1)]
        assert all(-geo.half_length < s.x < 0 and abs(s.y) < geo.half_width for s in ours)
        assert len({(s.x, s.y) for s in ours}) == n
    assert paper_lineup(2)[0].x == LINEUP[0][0] == -1900.0  # the paper's pair where it always stood
    with pytest.raises(ValueError, match="up to 7 of our robots"):
        paper_lineup(8)


def test_a_seven_robot_game_plays_cases_with_some_of_its_robots(shipped):
    from lab.sim.game import play

    r, eng = play(shipped, FieldConfig(), "cbr", 3, seed=2, robots=7)
    assert sorted(eng.team) == [str(k) for k in range(1, 8)]
    recs = eng.coordinator.records
    assert recs, "no case was started"
    assert all(len(rec.robots) < 7 for rec in recs)  # the cases have 1-4 roles: the rest play on implicitly
    assert len({rid for rec in recs for rid in rec.robots}) >= 3  # not always the same pair
    assert sum(r.kicks.values()) > 0


def test_a_team_has_at_most_seven_robots():
    from pydantic import ValidationError

    from casecoord.config.teamfile import TeamSection

    assert len(TeamSection(robots=tuple(str(k) for k in range(1, 8))).robots) == 7
    with pytest.raises(ValidationError, match="1 to 7 robots"):
        TeamSection(robots=tuple(str(k) for k in range(1, 9)))
    assert TeamSection(robots=("1", "2", "3"), goalkeeper="3").goalkeeper == "3"
    with pytest.raises(ValidationError, match="goalkeeper '4' is not one of the robots"):
        TeamSection(robots=("1", "2", "3"), goalkeeper="4")


def test_the_goalkeeper_keeps_goal_and_plays_no_case(shipped):
    from lab.sim.game import play

    _, eng = play(shipped, FieldConfig(), "cbr", 3, seed=1, robots=5, opponents=2, goalkeeper="5")
    recs = eng.coordinator.records
    assert recs and all("5" not in rec.robots for rec in recs)  # never assigned
    assert len({rid for rec in recs for rid in rec.robots}) >= 2
    w = eng.sim.world
    k = w.ids.index("5")
    geo = FieldConfig().field
    assert w.x[k] < -geo.half_length + geo.penalty_area_depth + 400  # at its goal after three minutes
    assert eng.brains["5"].implicit.role == "goalie"
    assert all(eng.brains[r].implicit.attacker != "5" for r in eng.team if r != "5")  # the others leave it out


def test_seven_opponents_line_up_and_the_extra_defenders_mark_our_robots():
    import math

    from fieldsim.field import Simulation
    from fieldsim.world import OPPONENT

    config = FieldConfig()
    geo = config.field
    specs = paper_lineup(3, 7)
    theirs = [s for s in specs if s.team == OPPONENT]
    assert len(theirs) == 7 and all(abs(s.x) < geo.half_length and abs(s.y) < geo.half_width for s in theirs)
    with pytest.raises(ValueError, match="up to 7 opponents"):
        paper_lineup(2, 8)
    sim = Simulation(config, paper_lineup(3, 4), seed=3)
    w = sim.world
    ours = {rid: w.ids.index(rid) for rid in ("1", "2", "3")}
    spot = (w.x[ours["1"]] + 250, w.y[ours["1"]])  # at our robot 1's feet, kept there: ours, not free for them
    for _ in range(round(5 / config.sim.dt)):
        w.place_ball(*spot)
        sim.step()
    targets = {w.ids[p.i]: p.marking()[:2] for p in sim.opponents[1:]}  # where each defender walks to
    near_ball = min(targets, key=lambda r: math.hypot(w.x[w.ids.index(r)] - w.bx, w.y[w.ids.index(r)] - w.by))
    assert math.hypot(targets[near_ball][0] - w.bx, targets[near_ball][1] - w.by) < 600  # one marks the ball (450 mm)
    marked = {}
    for rid, (tx, ty) in targets.items():
        if rid != near_ball:
            mine = min(("2", "3"), key=lambda r: math.hypot(tx - w.x[ours[r]], ty - w.y[ours[r]]))
            assert math.hypot(tx - w.x[ours[mine]], ty - w.y[ours[mine]]) < 400  # close, goal side
            assert tx > w.x[ours[mine]]
            marked[rid] = mine
    assert sorted(marked.values()) == ["2", "3"]  # the other two mark robots 2 and 3, one each


@pytest.mark.daemons
@pytest.mark.xdist_group("shipped-ports")  # config/spl.toml's router, 7447, as the docs' commands
def test_casecoord_up_runs_the_shipped_spl_team(tmp_path):
    """``casecoord up --config config/spl.toml``: ten daemons (seven robots, a coordinator candidate beside robots 1
    and 2, fieldsim) through `up`'s router, a lockstep game to its end, every daemon stopped cleanly."""
    import re
    import subprocess
    import sys

    root = ROOT
    p = subprocess.run([sys.executable, "-m", "lab.cli", "up", "--config", "config/spl.toml", "--lockstep",
                        "--minutes", "0.5", "--logs", str(tmp_path)], cwd=root, capture_output=True, text=True,
                       timeout=240)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert "finished: 30.0 s simulated" in p.stdout
    stopped = dict(re.findall(r"([a-z]+(?:\.\d)?) (-?\d+)", p.stdout.split("stopped: ", 1)[1].splitlines()[0]))
    assert stopped == {"fieldsim": "0", "retrieverd.1": "0", "retrieverd.2": "0",
                       **{f"robotd.{k}": "0" for k in range(1, 8)}}
    assert "starting without every participant" not in (tmp_path / "fieldsim.log").read_text()
