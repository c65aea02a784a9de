"""The game's states around Figure 2b (robotd.gamestate), sans-IO and in the in-process engine: the outer machine
follows the GameController, a penalised robot leaves its case (``penalized``) and is never assigned, nobody plays
outside PLAYING, and during our set play only the cases tagged for it are retrieved."""

from __future__ import annotations

import dataclasses

import pytest

from casecoord.config.field import FieldConfig
from casecoord.domain.gamecontroller import GameState, GameView
from fieldsim.field import paper_lineup
from lab.sim.engine import Engine
from robotd import gamestate as g
from robotd.skills import Body


def state(name: str = "PLAYING", set_play: str = "NONE", kicking: str = "own",
          penalties: dict[str, tuple[str, int]] | None = None) -> GameState:
    return GameState(name, set_play, "NORMAL", True, 600, 0, kicking, (0, 0), 1200, penalties or {}, 1, "gc:3838")


def test_a_game_walks_the_machine_s_table():
    m = g.GameMachine("2", (-300.0, 0.0, 0.0), (-700.0, 0.0, 0.0), state=g.INITIAL)
    for name in ("READY", "SET", "PLAYING", "READY", "SET", "PLAYING", "FINISHED", "INITIAL"):
        m.update(0.0, state(name))
    assert [(tr.old, tr.new) for tr in m.transitions] == [
        ("INITIAL", "READY"), ("READY", "SET"), ("SET", "PLAYING"), ("PLAYING", "READY"), ("READY", "SET"),
        ("SET", "PLAYING"), ("PLAYING", "FINISHED"), ("FINISHED", "INITIAL")]
    assert all((tr.old, tr.new) in g.TRANSITIONS for tr in m.transitions) and not m.unexpected


def test_an_operator_s_correction_is_followed_and_counted():
    m = g.GameMachine("1", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), state=g.SET)
    m.update(0.0, state("FINISHED"))  # not an edge of the rules
    assert m.state == g.FINISHED and m.unexpected == {"SET -> FINISHED": 1}


@pytest.mark.parametrize("new, reason", [(state("READY"), "game_stopped"), (state("FINISHED"), "game_stopped"),
                                         (state(penalties={"1": ("PLAYER_PUSHING", 45)}), "penalized"),
                                         (state(set_play="KICK_IN", kicking="opponent"), "game_stopped"),
                                         (state(set_play="KICK_IN", kicking="own"), None),
                                         (state(penalties={"2": ("PLAYER_PUSHING", 45)}), None)])
def test_what_ends_a_case_in_progress(new, reason):
    m = g.GameMachine("1", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    m.update(0.0, state())
    assert m.update(1.0, new) == reason


def test_ready_walks_to_the_kick_off_spot_of_the_kicking_team_and_the_others_stand():
    config = FieldConfig()
    body = Body(config)
    m = g.GameMachine("1", (-300.0, 0.0, 0.0), (-900.0, 500.0, 0.0), state=g.INITIAL)
    assert m.act(body).forward == 0 and m.act(body).turn == 0  # INITIAL: stand
    m.update(0.0, state("READY", kicking="opponent"))
    assert m.kickoff_pose() == (-900.0, 500.0, 0.0)
    act = m.act(body)
    assert abs(act.forward) + abs(act.left) > 0  # it walks
    m.update(0.0, state("SET"))
    assert m.act(body).forward == 0


def test_the_view_follows_its_own_listener_then_a_teammate_s():
    v = GameView("1", stale_after=2.0)
    assert v.offer(0.0, "1", state("READY"))
    assert not v.offer(0.5, "2", state("SET")) and v.current.state == "READY"  # its own is fresh
    assert v.offer(3.0, "2", state("SET")) and v.current.state == "SET"  # its own is 3 s old


def engine(**kw) -> Engine:
    from casecoord.cases.library import load_library
    from tests.support import CASES

    return Engine(FieldConfig(), load_library([CASES]), paper_lineup(2, 0), seed=3, **kw)


def test_nobody_plays_before_playing_and_the_team_plays_once_it_is():
    eng = engine()
    eng.game_update(state("INITIAL"))
    eng.run(20.0)
    assert not eng.coordinator.records
    assert {b.label for b in eng.brains.values()} == {"INITIAL"}
    eng.game_update(state("PLAYING"))
    eng.run(40.0)
    assert eng.coordinator.records


def test_a_penalised_robot_leaves_its_case_and_is_never_assigned_until_unpenalised():
    eng = engine()
    eng.game_update(state())
    eng.run(120.0, until=lambda e: any(b.execution and b.state == "EXECUTE" for rid, b in e.brains.items()
                                       if rid == "2"))
    ex = eng.brains["2"].execution
    assert ex is not None
    eng.game_update(state(penalties={"2": ("PLAYER_PUSHING", 45)}))
    w, i = eng.sim.world, eng.sim.world.ids.index("2")
    assert abs(w.y[i]) > w.hw and w.holder != i  # taken off the field, beside the touchline
    out = [o for o in eng.brains["2"].outcomes if o.exec_id == ex.exec_id]
    assert out and out[0].outcome == "penalized" and "PLAYER_PUSHING" in out[0].detail
    eng.run(2.0)
    rec = next(r for r in eng.coordinator.records if r.exec_id == ex.exec_id)
    assert rec.outcome == "penalized"
    before = len(eng.coordinator.records)
    eng.run(60.0)
    assert all("2" not in r.robots for r in eng.coordinator.records[before:])
    assert eng.brains["2"].label == "PENALIZED"
    eng.game_update(state())
    assert abs(w.y[i]) < w.hw and w.x[i] < 0  # back onto the touchline in our half
    before = len(eng.coordinator.records)
    eng.run(120.0, until=lambda e: any("2" in r.robots for r in e.coordinator.records[before:]))
    assert any("2" in r.robots for r in eng.coordinator.records[before:])


def test_our_set_play_retrieves_only_its_cases_and_open_play_never_them():
    eng = engine()
    eng.game_update(state())
    eng.run(90.0)
    open_play = eng.coordinator.records
    assert open_play and all(eng.library.get(r.case_id).case.set_play is None for r in open_play)
    # a corner kick for us: the ball at the corner, the robots near it
    eng = engine()
    w = eng.sim.world
    w.place_ball(2650.0, 1750.0)
    (w.x[0], w.y[0]), (w.x[1], w.y[1]) = (2200.0, 1500.0), (1400.0, 500.0)
    eng.game_update(state(set_play="CORNER_KICK", kicking="own"))
    eng.run(30.0, until=lambda e: bool(e.coordinator.records))
    recs = eng.coordinator.records
    assert recs and all(eng.library.get(r.case_id).case.set_play == "corner_kick" for r in recs), \
        [r.case_id for r in recs]


def test_the_other_team_s_set_play_keeps_the_robots_clear_of_the_ball():
    eng = engine()
    eng.sim.world.place_ball(0.0, 0.0)
    eng.game_update(state(set_play="PUSHING_FREE_KICK", kicking="opponent"))
    eng.run(25.0)
    w = eng.sim.world
    assert not eng.coordinator.records
    for i in range(len(w.ids)):
        d = ((w.x[i] - w.bx) ** 2 + (w.y[i] - w.by) ** 2) ** 0.5
        assert d >= g.SET_PLAY_DISTANCE - 150.0, (w.ids[i], d)


def test_a_fresh_state_with_equal_play_is_not_a_change():
    a = state()
    b = dataclasses.replace(a, secs_remaining=10, packet_number=99)
    v = GameView("1")
    assert v.offer(0.0, "1", a) and not v.offer(0.1, "1", b)


def test_the_gamecontroller_s_message_count_sets_the_budget_s_rate():
    from casecoord.config.network import SPL
    from casecoord.protocol.budget import Budget

    b = Budget(SPL, 2)
    full = b.rate
    b.follow(600, 1200.0)  # half the messages left for the whole game: half the rate
    assert b.rate == pytest.approx(full / 2)
    b.follow(0, 300.0)
    assert b.rate == 0.0
    eng = engine(budget=SPL)
    eng.game_update(dataclasses.replace(state(), message_budget=300, secs_remaining=600, first_half=False))
    assert eng.brains["1"].budget.rate == pytest.approx(Budget(SPL, 2).rate * 300 / 1200 * 2)


# --- the SPL restarts and the GameController the referee drives --------------------------------------------


def spl_field():
    from fieldsim.field import Simulation
    from fieldsim.world import OPPONENT, OWN, RobotSpec
    from lab.sim.game import spl_rules

    return Simulation(spl_rules(FieldConfig()), [RobotSpec("1", OWN, 0, 0), RobotSpec("g", OPPONENT, 2500, 0)])


@pytest.mark.parametrize("toucher, line, at, kind, team, spot", [
    ("1", "side_left", [1000.0, 1850.0], "KICK_IN", "opponent", (1000.0, 1716.0)),
    ("g", "side_right", [-3000.0, -1850.0], "KICK_IN", "own", (-2616.0, -1716.0)),
    ("1", "end_opponent", [2750.0, 900.0], "GOAL_KICK", "opponent", (2050.0, 650.0)),
    ("g", "end_opponent", [2750.0, -900.0], "CORNER_KICK", "own", (2616.0, -1716.0)),
    ("1", "end_own", [-2750.0, 900.0], "CORNER_KICK", "opponent", (-2616.0, 1716.0)),
    ("g", "end_own", [-2750.0, -900.0], "GOAL_KICK", "own", (-2050.0, -650.0)),
])
def test_after_an_out_the_team_that_did_not_touch_it_last_takes_its_set_play_on_its_spot(toucher, line, at, kind,
                                                                                          team, spot):
    from fieldsim.world import Event

    sim = spl_field()
    ref = sim.referee
    ref.observe([Event(1.0, "touch", (toucher,))])
    out = ref.observe([Event(2.0, "out", (), {"line": line, "at": at})])
    sp = [e for e in out if e.kind == "set_play"]
    assert len(sp) == 1 and sp[0].data["set_play"] == kind and sp[0].data["team"] == team
    assert (sim.world.bx, sim.world.by) == pytest.approx(spot)


def test_a_goal_gives_the_other_team_the_kick_off():
    from fieldsim.world import Event

    sim = spl_field()
    out = sim.referee.observe([Event(5.0, "goal", (), {"goal": "opponent"}),
                               Event(5.0, "out", (), {"line": "end_opponent", "at": [2750.0, 0.0]})])
    kinds = [e.kind for e in out]
    assert "goal_scored" in kinds and "set_play" not in kinds
    assert [e.data["team"] for e in out if e.kind == "kick_off"] == ["opponent"]
    assert (sim.world.bx, sim.world.by) == (0.0, 0.0)


def test_the_referee_s_gamecontroller_runs_kick_offs_set_plays_and_the_clock():
    from fieldsim.world import Event
    from lab.sim.gcscript import RefereeGameController

    ctrl = RefereeGameController({"1": "own", "g": "opponent"}, half_seconds=60)
    states = []

    def at(t: float, *events: Event) -> tuple[str, str, str]:
        ctrl.observe(t, list(events))
        p = ctrl.packet(t)
        states.append((t, p.state_name, p.set_play_name))
        return p.state_name, p.set_play_name, {1: "own", 2: "away", 255: "none"}[p.kicking_team]

    assert at(0.5)[0] == "INITIAL"
    assert at(2.0) == ("READY", "NONE", "own")
    assert at(17.0)[0] == "SET" and at(20.0)[0] == "PLAYING"
    assert at(25.0, Event(25.0, "set_play", (), {"set_play": "KICK_IN", "team": "opponent"})) == \
        ("PLAYING", "KICK_IN", "away")
    assert at(30.0, Event(30.0, "grab", ("1",)))[1] == "KICK_IN"  # our touch does not end their set play
    assert at(56.0)[1] == "NONE"  # 30 s went by
    assert at(57.0, Event(57.0, "set_play", (), {"set_play": "CORNER_KICK", "team": "own"}))[1] == "CORNER_KICK"
    assert at(58.0, Event(58.0, "kick", ("1",)))[1] == "NONE"  # we took it
    assert at(59.0, Event(59.0, "goal_scored", (), {"team": "own"}),
              Event(59.0, "kick_off", (), {"team": "opponent"})) == ("READY", "NONE", "away")
    assert ctrl.packet(59.0).teams[0].score == 1
    assert at(80.0)[0] == "PLAYING" and at(90.0)[0] == "PLAYING"  # 39 s played before the goal, 13 s since
    assert at(100.0)[0] == "FINISHED"  # 60 s of PLAYING on the half's clock


def test_a_game_by_the_spl_rules_follows_the_referee_s_gamecontroller(shipped):
    from lab.sim.game import play

    result, eng = play(shipped, FieldConfig(), "cbr", 6, seed=2, gamecontroller=True)
    figures = result.cases["by_game_state"]
    goals = figures["score"]["own"] + figures["score"]["opponent"]
    assert goals >= 1 and figures["kick_offs"] == goals + 1  # the first kick-off, then one per goal
    assert eng.sim.referee.totals["goals"] == goals and eng.sim.referee.totals["scores"] == 0  # real goals only
    for brain in eng.brains.values():
        edges = {(tr.old, tr.new) for tr in brain.game.transitions}
        assert {("INITIAL", "READY"), ("READY", "SET"), ("SET", "PLAYING"), ("PLAYING", "READY")} <= edges
        assert edges <= set(g.TRANSITIONS) and not brain.game.unexpected
    # every execution started while the game was PLAYING
    trs = eng.brains["1"].game.transitions
    playing = [(a.t, b.t if b is not None else 1e9) for a, b in zip(trs, [*trs[1:], None], strict=True)
               if a.new == "PLAYING"]
    assert eng.coordinator.records
    for r in eng.coordinator.records:
        assert any(lo <= r.started <= hi for lo, hi in playing), (r.case_id, r.started)
