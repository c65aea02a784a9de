"""Retrieval rules on hand-built libraries, checked against numbers computed by hand."""

import math

import pytest

from casecoord.cases.library import library_from_cases
from casecoord.config.retrieval import RetrievalConfig
from casecoord.retrieval.common import Query, adapted_actions, adapted_positions
from casecoord.retrieval.reference import evaluate
from casecoord.retrieval.reference import retrieve as reference_retrieve
from casecoord.retrieval.vector import Retriever


def case(cid, ball, roles, solution, tau=(500, 400), opponents=(), opp_tau=(), mirror=False):
    return {
        "id": cid,
        "description": f"test case {cid}",
        "mirror": mirror,
        "roles": [f"tm{i}" for i in range(1, len(roles) + 1)],
        "problem": {
            "ball": {"x": ball[0], "y": ball[1]},
            "teammates": {f"tm{i}": {"x": x, "y": y, "theta": 0} for i, (x, y) in enumerate(roles, 1)},
            "opponents": [{"x": x, "y": y} for x, y in opponents],
        },
        "scope": {
            "ball": {"tau_x": tau[0], "tau_y": tau[1]},
            "opponents": [{"tau_x": a, "tau_y": b} for a, b in opp_tau],
        },
        "solution": solution,
    }


PASS = {"tm1": ["get_ball", {"pass": {"to": "tm2"}}], "tm2": [{"receive": {"from": "tm1"}}]}
SOLO = {"tm1": ["get_ball", {"kick": {"type": "forward"}}]}


def both(lib, query, config=None):
    """The vectorised answer, after checking that the reference gives exactly the same."""
    vec = Retriever(lib, config).retrieve(query)
    assert vec == reference_retrieve(lib, query, config=config)
    return vec


def test_ball_similarity_scope_and_explanation():
    lib = library_from_cases([case("pass", (0, 0), [(-200, 0), (800, 0)], PASS)])
    robots = [("a", -200, 0, 0), ("b", 800, 0, 0)]
    [c] = both(lib, Query.make((250, 0), robots))
    assert c.q == 0.25 and c.similarity == math.exp(-0.25)
    assert c.offset == (250.0, 0.0)
    assert c.cost == 250.0 + 250.0  # both roles moved 250 mm by the ball offset
    assert both(lib, Query.make((500, 0), robots)) == []  # on the ellipse: sim = e^-1 is not > e^-1
    [c] = both(lib, Query.make((0, 399), robots))
    assert c.q == pytest.approx((399 / 400) ** 2)
    v = evaluate(lib.get("pass"), Query.make((600, 300), robots), lib)
    assert v.stage == "ball" and "1.42 scope radii" in v.detail


def test_adaptation_moves_positions_and_targets_and_clamps_to_the_field():
    sol = {"tm1": ["get_ball", {"pass": {"to": "tm2"}}],
           "tm2": [{"go_to": {"x": 2600, "y": 1700}}, {"receive": {"from": "tm1"}}]}
    lib = library_from_cases([case("edge", (2000, 1200), [(1800, 1200), (2500, 1650)], sol)])
    [c] = both(lib, Query.make((2300, 1400), [("a", 1800, 1200, 0), ("b", 2500, 1650, 0)]))
    assert c.offset == (300.0, 200.0)
    pos = adapted_positions(lib.get("edge"), (2300, 1400), lib.config.field)
    assert pos["tm1"] == (2100.0, 1400.0, 0.0)
    assert pos["tm2"] == (2700.0, 1800.0, 0.0)  # (2800, 1850) clamped to the corner
    goto = adapted_actions(lib.get("edge"), (2300, 1400), lib.config.field)["tm2"][0]
    assert (goto.x, goto.y) == (2700.0, 1800.0)
    assert c.cost == pytest.approx(math.hypot(300, 200) + math.hypot(200, 150))


def test_assignment_total_versus_max_distance():
    # roles A=(0,0), B=(600,0); robot r at A, robot s 600 mm from A and 1000 mm from B.
    sx = -700 / 3
    sy = math.sqrt(600**2 - sx**2)
    lib = library_from_cases([case("ab", (0, 0), [(0, 0), (600, 0)], PASS)])
    query = Query.make((0, 0), [("r", 0, 0, 0), ("s", sx, sy, 0)])
    [total] = both(lib, query)
    assert dict(total.assignment) == {"tm1": "r", "tm2": "s"} and total.cost == pytest.approx(1000)
    cfg = RetrievalConfig(cost="max")
    [worst] = both(lib, query, cfg)
    assert dict(worst.assignment) == {"tm1": "s", "tm2": "r"} and worst.cost == pytest.approx(600)
    # robot order in the query does not matter
    [again] = both(lib, Query.make((0, 0), [("s", sx, sy, 0), ("r", 0, 0, 0)]))
    assert dict(again.assignment) == dict(total.assignment)


def test_cost_threshold():
    lib = library_from_cases([case("pass", (0, 0), [(-200, 0), (800, 0)], PASS)])
    far = Query.make((0, 0), [("a", -200, 0, 0), ("b", 800, 1400, 0)])
    assert [c.cost for c in both(lib, far)] == [1400.0]
    assert both(lib, far, RetrievalConfig(max_cost=1399)) == []
    v = evaluate(lib.get("pass"), far, lib, RetrievalConfig(max_cost=1000))
    assert v.stage == "cost" and "1400 mm, above the threshold 1000 mm (by 400 mm)" in v.detail


def test_team_size_first_as_many_robots_as_available_then_fewer():
    lib = library_from_cases([
        case("duo", (0, 0), [(-200, 0), (800, 0)], PASS),
        case("solo", (0, 0), [(-200, 0)], SOLO),
    ])
    two = Query.make((0, 0), [("a", -200, 0, 0), ("b", 800, 500, 0)])
    ranked = both(lib, two)
    assert [c.case_id for c in ranked] == ["duo", "solo"]  # solo is cheaper (0 mm) but has fewer robots
    assert ranked[1].cost == 0.0 and dict(ranked[1].assignment) == {"tm1": "a"}
    one = Query.make((0, 0), [("b", -150, 0, 0)])
    assert [c.case_id for c in both(lib, one)] == ["solo"]
    assert evaluate(lib.get("duo"), one, lib).stage == "team_size"
    # the 2-robot case does not apply, so the 1-robot case is picked, with the nearer robot
    away = Query.make((0, 0), [("a", -2000, 1500, 0), ("b", -100, 100, 0)])
    assert both(lib, away)[0].case_id == "solo" and both(lib, away)[0].assignment == (("tm1", "b"),)


def test_order_by_cost_then_similarity_then_id():
    lib = library_from_cases([
        case("b-same", (0, 0), [(-300, 0), (700, 0)], PASS),
        case("a-same", (0, 0), [(-300, 0), (700, 0)], PASS),
        case("c-wider", (0, 0), [(-300, 0), (700, 0)], PASS, tau=(900, 800)),
        case("d-cheaper", (100, 0), [(-100, 0), (900, 0)], PASS, tau=(900, 800)),
    ])
    ranked = both(lib, Query.make((100, 0), [("a", -100, 0, 0), ("b", 900, 0, 0)]))
    assert [c.case_id for c in ranked] == ["d-cheaper", "c-wider", "a-same", "b-same"]
    assert ranked[0].cost == 0 and ranked[1].cost == ranked[2].cost == ranked[3].cost == 200
    assert ranked[1].similarity > ranked[2].similarity == ranked[3].similarity


def test_opponents_must_be_matched_inside_their_scopes():
    c = case("marked", (0, 0), [(-200, 0), (0, 1000)], PASS, opponents=[(800, 0), (800, -600)],
             opp_tau=[(300, 300), (300, 300)])
    lib = library_from_cases([c])
    robots = [("a", -200, 0, 0), ("b", 0, 1000, 0)]
    assert both(lib, Query.make((0, 0), robots)) == []
    assert both(lib, Query.make((0, 0), robots, [(850, 50)])) == []  # one opponent cannot be both
    [hit] = both(lib, Query.make((100, 0), robots, [(850, -500), (950, 50)]))
    assert hit.opponent_match == (1, 0)  # adapted case opponents at (900, 0) and (900, -600)
    q_opp = (50 / 300) ** 2 + (50 / 300) ** 2 + (50 / 300) ** 2 + (100 / 300) ** 2
    assert hit.q == pytest.approx((100 / 500) ** 2 + q_opp)
    v = evaluate(lib.get("marked"), Query.make((0, 0), robots, [(850, 50), (2000, 0)]), lib)
    assert v.stage == "opponents" and "case opponent 1" in v.detail


def test_an_opponent_in_the_pass_lane_rejects_the_case():
    lib = library_from_cases([case("pass", (0, 0), [(-200, 0), (1200, 0)], PASS)])
    robots = [("a", -200, 0, 0), ("b", 1200, 0, 0)]
    assert len(both(lib, Query.make((0, 0), robots, [(600, 400)]))) == 1  # clear of the corridor
    assert both(lib, Query.make((0, 0), robots, [(600, 150)])) == []  # 150 < 120 + 0.12 * 600
    assert len(both(lib, Query.make((0, 0), robots, [(-600, 0)]))) == 1  # behind the passer
    v = evaluate(lib.get("pass"), Query.make((0, 0), robots, [(600, 150)]), lib)
    assert v.stage == "lane" and "pass lane of tm1" in v.detail and "42 mm inside" in v.detail


def test_shot_lanes_end_on_the_goal_and_are_not_moved():
    sol = {"tm1": ["get_ball", {"shoot": {"target": "center"}}]}
    lib = library_from_cases([case("shot", (1500, 0), [(1300, 0)], sol, mirror=False)])
    robots = [("a", 1300, 300, 0)]
    # ball moved up 300: the lane runs from (1500, 300) to the goal centre (2700, 0), not to (2700, 300)
    assert both(lib, Query.make((1500, 300), robots, [(2100, 100)])) == []  # 200 mm off a lane moved up
    assert len(both(lib, Query.make((1500, 300), robots, [(2400, 420)]))) == 1


def test_a_goalkeeper_does_not_block_a_shot_but_an_opponent_before_it_does():
    sol = {"tm1": ["get_ball", {"shoot": {"target": "center"}}]}
    lib = library_from_cases([case("shot", (1500, 0), [(1300, 0)], sol, mirror=False)])
    robots = [("a", 1300, 0, 0)]
    keeper = Query.make((1500, 0), robots, [(2520, 30)])  # on its line, 180 mm before the goal
    assert len(both(lib, keeper)) == 1
    assert both(lib, Query.make((1500, 0), robots, [(2200, 30)])) == []  # 500 mm out: in the way
    assert both(lib, keeper, RetrievalConfig(keeper_depth=0.0)) == []  # every opponent blocks


def test_mathematically_equal_costs_compare_equal_and_fall_to_the_id():
    """A 3-robot case whose two receivers stand symmetric in y has the same cost as its mirrored twin for any
    query (the roles are swapped); summed in role order the two costs differed in the last bit, and the twin
    came first. Both implementations sum the terms in ascending order, so the tie goes to the id."""
    sol = {"tm1": ["get_ball", {"kick": {"type": "forward"}}], "tm2": [{"go_to": {"x": -300, "y": 300}}],
           "tm3": [{"go_to": {"x": 0, "y": -700}}]}
    lib = library_from_cases([case("trio", (-2300, 0), [(-2500, 0), (-1000, 800), (-1000, -800)], sol,
                                   tau=(600, 500), mirror=True)])
    queries = [
        Query.make((-1820.0213586703067, -121.76181953507125),
                   [("1", -1949.8471632032629, -695.9931326484354), ("2", 284.73445196092007, -1377.6093768706678),
                    ("3", -1762.1884462700389, 1377.1659516201594), ("4", -374.00022334256346, 1065.523311976906)]),
        Query.make((-2449.2948074219357, -236.6484101649213),
                   [("1", 1254.0955558436845, -1052.5350213535312), ("2", -1059.559433253478, -1177.4803010119738),
                    ("3", -1791.197878676252, -61.28210038965449), ("4", -1570.7553016896713, 1118.8821942724744)]),
    ]
    for query in queries:
        for cost in ("total", "max"):
            found = both(lib, query, RetrievalConfig(cost=cost))
            assert [c.case_id for c in found] == ["trio", "trio~m"]
            assert found[0].cost == found[1].cost and found[0].q == found[1].q


def test_the_robot_shoots_past_a_goalkeeper_and_holds_fire_at_an_opponent_in_the_way():
    from casecoord.config.field import FieldConfig
    from robotd.skills import Body, KickBall

    def shot(opponent):
        body = Body(FieldConfig())
        body.x, body.y, body.theta, body.holding, body.hold_since = 1500.0, 0.0, 0.0, True, 0.0
        body.opponents = (opponent,)
        kick = KickBall("shot", (2700.0, 0.0), lane_check=RetrievalConfig())
        act = kick.step(body)
        return act.action, kick.status

    assert shot((2520.0, 30.0)) == ("kick", "running")  # the goalkeeper: beaten, not avoided
    assert shot((2200.0, 30.0))[1] == "failed"  # in the way, 500 mm before the goal
