"""fieldsim physics: invariants, kicks against their configured statistics, holding, lines."""

import math
import statistics

import pytest

from casecoord.config.field import FieldConfig
from fieldsim.world import OPPONENT, RobotSpec, World

CFG = FieldConfig()


def world(*specs, seed=0):
    return World(CFG, [RobotSpec(*s) if isinstance(s, tuple) else s for s in specs], seed=seed)


def holding(w, i=0):
    """Put the ball in front of robot i and let it take hold."""
    off = w.half_l + 40
    w.place_ball(w.x[i] + off * math.cos(w.th[i]), w.y[i] + off * math.sin(w.th[i]))
    assert w.grab(i)
    return w


def run_until_still(w, limit=600):
    events = []
    for _ in range(limit):
        events += w.step()
        if w.holder < 0 and w.bvx == 0 and w.bvy == 0:
            break
    return events


def test_a_kicked_ball_rolls_its_distance_and_stops():
    w = world(("a", 0, -2000, 0, 0.0))
    holding(w)
    start = (w.bx, w.by)
    assert w.kick(0, "pass", (0.0, 0.0))
    planned = w.events[-1].data["distance"]
    w.walk(0, -150, 0, 0)  # back off so the robot does not follow the ball
    events = run_until_still(w)
    assert w.ball_speed() == 0.0
    assert [e.kind for e in events].count("stop") == 1
    assert math.hypot(w.bx - start[0], w.by - start[1]) == pytest.approx(planned, rel=0.02)


def test_the_ball_does_not_pass_through_a_robot():
    w = world(("a", 0, -1000, 0, 0.0), ("b", 0, 0, 0, math.pi / 2))
    holding(w)
    w.kick(0, "pass", (1500.0, 0.0))  # hard, straight at the side of b
    w.bvx, w.bvy = 2500.0, 0.0  # harder than any kick
    w.walk(0, -150, 0, 0)
    touched = False
    for _ in range(90):
        for e in w.step():
            touched |= e.kind == "touch" and e.robots == ("b",)
        # the ball's centre never gets closer to b's box than its radius
        c, s = math.cos(w.th[1]), math.sin(w.th[1])
        dx, dy = w.bx - w.x[1], w.by - w.y[1]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        ox = max(abs(lx) - w.half_l, 0.0)
        oy = max(abs(ly) - w.half_w, 0.0)
        assert math.hypot(ox, oy) >= w.ball_r - 1e-6
        assert w.bx < w.x[1]  # it stays on the near side
    assert touched and w.bvx <= 0.0


def test_walk_speeds_and_accelerations_are_limited():
    rc = CFG.robot
    w = world(("a", 0, 0, 0, 0.3))
    w.walk(0, 5000, 0, 0)
    assert (w.cmd_f[0], w.cmd_l[0], w.cmd_w[0]) == (rc.max_forward, 0, 0)
    w.walk(0, -5000, 0, 0)
    assert w.cmd_f[0] == -rc.max_backward
    w.walk(0, 5000, 5000, 50)
    f, sl, t = w.cmd_f[0] / rc.max_forward, w.cmd_l[0] / rc.max_sideways, w.cmd_w[0] / rc.max_turn
    assert f * f + sl * sl + t * t == pytest.approx(1.0)
    prev_v, prev_w = 0.0, 0.0
    for _ in range(120):
        w.step()
        speed = math.hypot(w.vx[0], w.vy[0])
        assert speed - prev_v <= rc.accel * CFG.sim.dt + 1e-6
        assert abs(w.w[0]) - prev_w <= rc.turn_accel * CFG.sim.dt + 1e-9
        prev_v, prev_w = speed, abs(w.w[0])
        assert speed <= rc.max_forward + 1e-6 and abs(w.w[0]) <= rc.max_turn + 1e-9
    w.walk(0, 0, 0, 9)
    for _ in range(30):
        w.step()
    assert w.w[0] == pytest.approx(rc.max_turn)


def test_robots_do_not_overlap():
    w = world(("a", 0, -500, 0, 0.0), ("b", 0, 500, 0, math.pi))
    w.walk(0, 250, 0, 0)
    w.walk(1, 250, 0, 0)
    for _ in range(150):
        w.step()
        assert math.hypot(w.x[1] - w.x[0], w.y[1] - w.y[0]) >= 2 * w.robot_r - 1.0


def test_grab_rules_and_holding_limit():
    w = world(("a", 0, 0, 0, 0.0))
    w.place_ball(w.half_l + 40, 0)
    w.bvx = 900.0  # too fast to trap
    assert not w.can_grab(0)
    w.place_ball(-w.half_l - 40, 0)  # behind the robot
    assert not w.can_grab(0)
    w.place_ball(w.half_l + 40, 200)  # beside the chest
    assert not w.can_grab(0)
    w.place_ball(w.half_l + 40, 0)
    assert w.grab(0) and w.holder == 0
    w.walk(0, 250, 0, 1.0)
    events = []
    for _ in range(int(CFG.grab.hold_limit / CFG.sim.dt) + 2):
        events += w.step()
        if w.holder == 0:  # a held ball moves with the robot, in front of its chest
            assert math.hypot(w.bx - w.x[0], w.by - w.y[0]) == pytest.approx(w.half_l + w.ball_r)
    assert w.holder == -1
    assert [e.data["why"] for e in events if e.kind == "release"] == ["hold_limit"]
    assert not w.kick(0, "forward")  # no longer holding


@pytest.mark.parametrize(
    ("target", "line", "goal"),
    [((3500.0, 0.0), "end_opponent", "opponent"), ((3500.0, 1500.0), "end_opponent", None),
     ((-3500.0, 0.0), "end_own", "own"), ((0.0, 2600.0), "side_left", None), ((0.0, -2600.0), "side_right", None)],
)
def test_lines_goals_and_penalty_areas(target, line, goal):
    start_x = 1500.0 if target[0] > 0 else (-1500.0 if target[0] < 0 else 0.0)
    heading = math.atan2(target[1], target[0] - start_x)
    w = world(("a", 0, start_x - 200 * math.cos(heading), -200 * math.sin(heading), heading))
    holding(w)
    w.kick(0, "pass", target)
    w.bvx, w.bvy = 2200 * math.cos(heading), 2200 * math.sin(heading)  # make sure it gets there
    w.walk(0, -150, 0, 0)
    events = run_until_still(w, 300)
    outs = [e.data["line"] for e in events if e.kind == "out"]
    assert outs == [line]
    assert [e.data["goal"] for e in events if e.kind == "goal"] == ([goal] if goal else [])
    areas = [e.data["area"] for e in events if e.kind == "penalty_area"]
    if line.startswith("end") and abs(target[1]) < 600:
        assert areas == ["opponent" if target[0] > 0 else "own"]


def kicks(kind, n=1500, target=None, seed=3):
    w = world(("a", 0, 0, 0, 0.0), seed=seed)
    out = []
    for _ in range(n):
        w.place_robot(0, 0, 0, 0.0)
        holding(w)
        w.kick(0, kind, target)
        e = w.events[-1]
        out.append((e.data["distance"], e.data["direction"]))
        w.events.clear()
    return out


def test_forward_kick_matches_the_measured_distribution():
    ks = kicks("forward")
    dist = [d for d, _ in ks]
    assert statistics.mean(dist) == pytest.approx(2150, abs=80)
    assert sum(d < 2000 for d in dist) / len(dist) == pytest.approx(1 / 3, abs=0.05)
    assert max(dist) <= CFG.kicks.forward_max and max(dist) > 3500
    lateral = [abs(2000 * math.sin(math.radians(a))) for _, a in ks]
    assert sum(e <= 550 for e in lateral) / len(lateral) > 0.85


def test_side_pass_and_shot_kicks():
    left = kicks("left")
    assert statistics.mean(a for _, a in left) == pytest.approx(90, abs=1.5)
    assert statistics.median(d for d, _ in left) == pytest.approx(CFG.kicks.side_median, rel=0.05)
    right = kicks("right")
    assert statistics.mean(a for _, a in right) == pytest.approx(-90, abs=1.5)
    passes = kicks("pass", target=(1500.0, 0.0))
    rel = [d / (1500 - (CFG.robot.length / 2 + 40)) for d, _ in passes]
    assert statistics.mean(rel) == pytest.approx(1.0, abs=0.01)
    assert statistics.stdev(rel) == pytest.approx(CFG.kicks.pass_distance_sd, rel=0.1)
    assert statistics.stdev(a for _, a in passes) == pytest.approx(CFG.kicks.pass_direction_sd, rel=0.1)
    shots = kicks("shot", target=(2700.0, 0.0), n=300)
    assert statistics.stdev(a for _, a in shots) == pytest.approx(CFG.kicks.shot_direction_sd, rel=0.2)
    with pytest.raises(ValueError, match="needs a target"):
        kicks("pass", n=1)
    with pytest.raises(ValueError, match="unknown kick"):
        kicks("volley", n=1)


def test_opponent_team_is_recorded():
    w = world(("a", 0, 0, 0, 0.0), RobotSpec("x", OPPONENT, 1000, 0, math.pi))
    assert w.team == [0, 1]
    assert w.snapshot()["robots"][1]["team"] == 1


def test_substeps_give_the_same_physics():
    def travel(substeps):
        cfg = CFG.model_copy(update={"sim": CFG.sim.model_copy(update={"substeps": substeps})})
        w = World(cfg, [RobotSpec("a", 0, -2000, 0, 0.0)], seed=0)
        holding(w)
        start = (w.bx, w.by)
        w.kick(0, "pass", (0.0, 0.0))
        w.walk(0, -150, 0, 0)
        frames = 0
        while w.ball_speed() > 0 or frames == 0:
            w.step()
            frames += 1
        return math.hypot(w.bx - start[0], w.by - start[1]), frames, w.t

    one, four = travel(1), travel(4)
    assert four[0] == pytest.approx(one[0], rel=0.01)
    assert four[2] == pytest.approx(four[1] * CFG.sim.dt) and abs(four[1] - one[1]) <= 1
