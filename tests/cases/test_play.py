"""Canonical plays: token semantics for the ball, receive spots, lanes."""

import yaml

from casecoord.cases.model import Case
from casecoord.cases.play import lane_clearance, plan
from casecoord.config.field import FieldConfig
from casecoord.config.retrieval import RetrievalConfig
from tests.support import GOOD_CASE

CFG = FieldConfig()


def make(**changes):
    data = yaml.safe_load(GOOD_CASE)[0]
    data.update(changes)
    return Case.model_validate(data)


def test_pass_goes_to_where_the_receiver_will_be(shipped):
    play = shipped.get("mid-centre-give-and-go").play
    passes = [(s.role, s.ball_from, s.ball_to) for s in play.steps if s.action.kind == "pass"]
    assert passes == [("tm1", (0.0, 0.0), (600.0, 700.0)), ("tm2", (600.0, 700.0), (1300.0, 0.0))]
    lanes = [(ln.kind, ln.role, ln.start, ln.end, ln.end_fixed) for ln in play.lanes]
    assert lanes == [
        ("pass", "tm1", (0.0, 0.0), (600.0, 700.0), False),
        ("pass", "tm2", (600.0, 700.0), (1300.0, 0.0), False),
        ("shot", "tm1", (1300.0, 0.0), (2700.0, 0.0), True),
    ]
    assert play.path_of("tm1") == [(-200.0, 0.0), (0.0, 0.0), (1300.0, 0.0)]


def test_kick_travels_along_the_heading(shipped):
    play = shipped.get("def-centre-clear-to-runner").play
    kick = next(s for s in play.steps if s.action.kind == "kick")
    assert kick.ball_from == (-2300.0, 0.0)
    assert kick.ball_to[0] == -2300.0 + CFG.plays.kick_forward_distance and abs(kick.ball_to[1]) < 1e-9
    get = [s for s in play.steps if s.action.kind == "get_ball"]
    assert get[1].role == "tm2" and get[1].end == kick.ball_to  # the runner collects where it lands


def test_a_follow_up_shot_starts_where_the_shooter_stands(shipped):
    """After a shot nobody knows where the ball goes: the rebound is taken where the teammate waits, and its shot
    lane starts there (not on the goal line, where the first shot was aimed)."""
    play = shipped.get("att-centre-shot-follow-up").play
    lanes = [(ln.kind, ln.role, ln.start, ln.end) for ln in play.lanes]
    assert lanes == [("shot", "tm1", (1550.0, 0.0), (2700.0, -250.0)), ("shot", "tm2", (2200.0, 700.0), (2700.0, 0.0))]
    rebound = [s for s in play.steps if s.action.kind == "get_ball"][1]
    assert rebound.role == "tm2" and rebound.end == (2200.0, 700.0)


def test_a_receiver_may_act_before_or_after_the_pass():
    case = make(solution={
        "tm1": ["get_ball", {"pass": {"to": "tm2"}}],
        "tm2": [{"wait": {"until": "ball_moving"}}, {"go_to": {"x": 1100, "y": 700}}, {"receive": {"from": "tm1"}}],
    })
    play, problems = plan(case, CFG.field, CFG.plays, RetrievalConfig())
    assert problems == []
    order = [(s.role, s.action.kind) for s in play.steps]
    assert order.index(("tm1", "pass")) < order.index(("tm2", "wait"))
    assert play.steps[-1].ball_to == (1100.0, 700.0)


def test_circular_waiting_is_a_deadlock():
    case = make(solution={
        "tm1": [{"receive": {"from": "tm2"}}, {"pass": {"to": "tm2"}}],
        "tm2": [{"receive": {"from": "tm1"}}, {"pass": {"to": "tm1"}}],
    })
    play, problems = plan(case, CFG.field, CFG.plays, RetrievalConfig())
    assert play is None
    assert [p[0] for p in problems] == [("solution", "tm1", 0, "receive"), ("solution", "tm2", 0, "receive")]


def test_lane_clearance_geometry():
    # corridor from (0,0) to (1000,0): half-width 100 + 0.1 * distance
    assert lane_clearance((0, 0), (1000, 0), (500, 120), 100, 0.1) == 120 - 150
    assert lane_clearance((0, 0), (1000, 0), (500, 300), 100, 0.1) == 300 - 150
    assert lane_clearance((0, 0), (1000, 0), (-10, 0), 100, 0.1) is None  # behind the kicker
    assert lane_clearance((0, 0), (1000, 0), (1001, 0), 100, 0.1) is None  # beyond the target
