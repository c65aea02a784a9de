"""The 2-vs-2 scenarios (lab.sim.scenarios) and play against scripted opponents (fieldsim.scripted): the opponents
react late and see the ball off, every trial ends with one outcome from the field's events, both modes meet the
same starts, and a seed repeats."""

from __future__ import annotations

import json
import math
import random

import pytest

from casecoord.config.field import FieldConfig
from fieldsim.field import Simulation, paper_lineup
from fieldsim.world import Event
from lab.sim import scenarios as S


def opponents(config: FieldConfig, **kw: float) -> FieldConfig:
    return config.model_copy(update={"opponents": config.opponents.model_copy(update=kw)})


def rolling(config: FieldConfig, frames: int) -> tuple[Simulation, list[float]]:
    sim = Simulation(config, paper_lineup(0, 2), seed=4)
    w = sim.world
    w.place_ball(-500.0, 0.0)
    w.bvx = -1500.0  # rolling towards our goal, away from the opponents
    xs = []
    for _ in range(frames):
        xs.append(w.bx)
        sim.step()
    return sim, xs


def test_the_opponents_see_the_ball_late_and_off():
    config = FieldConfig()
    late, xs = rolling(opponents(config, ball_noise=0.0), 40)
    lag = late.eyes.lag
    assert lag == round(config.opponents.reaction / config.sim.dt) > 0
    assert late.eyes.bx == xs[-1 - lag] > late.world.bx  # where the ball was `reaction` seconds ago
    noisy, _ = rolling(config, 40)
    assert noisy.eyes.bx != late.eyes.bx and abs(noisy.eyes.bx - late.eyes.bx) < 4 * config.opponents.ball_noise
    now, xs = rolling(opponents(config, ball_noise=0.0, reaction=0.0), 40)
    assert now.eyes.bx == xs[-1]


@pytest.mark.parametrize("events, want", [
    ([Event(1.0, "goal", (), {"goal": "opponent"})], "goal"),
    ([Event(1.0, "out", (), {"line": "side_left", "at": [0, 1900]})], "out"),
    ([Event(1.0, "grab", ("g",))], "blocked"),
    ([Event(1.0, "kick", ("g",), {"type": "forward"})], "blocked"),
    ([Event(1.0, "grab", ("d",))], "lost"),
    ([Event(1.0, "grab", ("1",)), Event(1.0, "touch", ("d",))], None),
])
def test_an_outcome_is_the_first_deciding_event(events, want):
    assert S.outcome(events) == want


def test_both_modes_meet_the_same_starts_and_a_seed_repeats(shipped):
    s = S.SCENARIOS[1]
    a = S.lineup(s, random.Random(S.trial_seed(1, 1, 0)))
    assert a == S.lineup(s, random.Random(S.trial_seed(1, 1, 0)))
    assert a != S.lineup(s, random.Random(S.trial_seed(1, 1, 1)))
    config = S.scenario_config(FieldConfig())
    one = S.run_trial(shipped, config, s, "cbr", 77)
    assert one == S.run_trial(shipped, config, s, "cbr", 77)


def test_every_scenario_and_mode_gives_outcomes_that_add_up(shipped):
    r = S.run_scenarios(shipped, FieldConfig(), ["cbr", "implicit"], 3, seed=5)
    json.dumps(r)
    assert set(r["modes"]) == {"cbr", "implicit"} and len(S.SCENARIOS) >= 4
    for m in r["modes"].values():
        assert m["trials"] == 3 * len(S.SCENARIOS) and set(m["outcomes"]) == set(S.OUTCOMES)
        assert sum(m["outcomes"].values()) == m["trials"]
        assert set(m["by_scenario"]) == {s.name for s in S.SCENARIOS}
        for o in S.OUTCOMES:
            assert sum(b["outcomes"][o] for b in m["by_scenario"].values()) == m["outcomes"][o]
    assert r["modes"]["implicit"]["passes"] <= r["modes"]["cbr"]["passes"] + 3
    assert r["modes"]["implicit"]["cases"] == 0
    text = S.table(r)
    assert "centre-midfield" in text and "all" in text


def test_the_scenarios_are_where_the_lineage_put_them():
    geo = FieldConfig().field
    middle = [s for s in S.SCENARIOS if abs(s.ball[1]) < 200]
    side = [s for s in S.SCENARIOS if abs(s.ball[1]) >= 800]
    assert middle and side
    near_area = [s for s in S.SCENARIOS if s.ball[0] > geo.half_length - geo.penalty_area_depth - 800]
    midfield = [s for s in S.SCENARIOS if abs(s.ball[0]) < geo.length / 6]
    assert near_area and midfield
    for s in S.SCENARIOS:
        assert math.hypot(s.defender[0] - s.ball[0], s.defender[1] - s.ball[1]) < 1500  # a defender on the ball


def test_a_game_against_opponents_counts_real_goals_both_ways(shipped):
    from lab.sim.game import play

    r, eng = play(shipped, FieldConfig(), "implicit", 8, seed=3, opponents=2)
    goals = r.engine["goals"]
    assert goals["opponents"] == 2 and goals["for"] + goals["against"] >= 1
    assert goals["for"] == eng.sim.referee.counts["own"]["goals"]
    assert eng.sim.referee.totals["scores"] == 0  # a kick into the penalty area no longer resets
    grabs = {e.robots[0] for e in eng.events if e.kind == "grab"}
    assert grabs & {"g", "d1"}, "the opponents never took the ball"
    won = {rid: sum(e.kind in ("grab", "kick") and e.robots[0] == rid for e in eng.events) for rid in ("g", "d1")}
    assert goals["lost"] + goals["blocked"] >= 1
    assert goals["blocked"] <= won["g"] and goals["lost"] <= won["d1"]  # only when it was ours before
