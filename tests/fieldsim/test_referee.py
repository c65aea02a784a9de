"""The referee on constructed scenes, and determinism of a scripted game."""

import math

import pytest

from casecoord.config.field import FieldConfig
from fieldsim.referee import Referee
from fieldsim.scripted import ScriptedTeam, opponents_for
from fieldsim.world import OPPONENT, RobotSpec, World

CFG = FieldConfig()


def scene(*robots, seed=0):
    w = World(CFG, [RobotSpec(*r) for r in robots], seed=seed)
    return w, Referee(w)


def hold(w, i):
    off = w.half_l + 40
    w.place_ball(w.x[i] + off * math.cos(w.th[i]), w.y[i] + off * math.sin(w.th[i]))
    assert w.grab(i)


def play(w, ref, frames, grabbers=(), walkers=None):
    """Step the world; robots in ``grabbers`` take the ball when they can; ``walkers`` steer each frame."""
    shots = []
    for _ in range(frames):
        for i in grabbers:
            if w.holder < 0 and w.can_grab(i):
                w.grab(i)
        if walkers:
            walkers(w)
        shots += [e for e in ref.observe(w.step()) if e.kind == "classified"]
    return shots


def only_shot(shots):
    assert len(shots) == 1, [s.as_dict() for s in shots]
    return shots[0]


def test_a_pass():
    w, ref = scene(("a", 0, -1000, 0, 0.0), ("b", 0, 300, 0, math.pi))
    hold(w, 0)
    w.kick(0, "pass", (300 - w.half_l - 60, 0.0))
    shot = only_shot(play(w, ref, 150, grabbers=[1]))
    assert shot.data["class"] == "pass" and shot.robots == ("a", "b")
    assert ref.class_table()["pass"] == {"count": 1, "share": 1.0}


def test_a_shot_into_the_penalty_area_scores_and_resets():
    w, ref = scene(("a", 0, 1200, 300, 0.0))
    hold(w, 0)
    w.kick(0, "shot", (2700.0, 0.0))
    out = []
    for _ in range(120):
        out += ref.observe(w.step())
    kinds = [e.kind for e in out]
    assert kinds[:3] == ["classified", "score", "reset"]
    assert out[0].data["class"] == "to_goal" and out[0].data["why"] == "entered the penalty area"
    assert (w.bx, w.by) == (0.0, 0.0) and w.ball_speed() == 0.0
    assert ref.totals["scores"] == 1 and (w.x[0], w.y[0]) != (0.0, 0.0)  # the robot stays


def test_without_reset_a_goal_is_a_goal():
    cfg = CFG.model_copy(update={"referee": CFG.referee.model_copy(update={"reset_on_penalty_area": False})})
    w = World(cfg, [RobotSpec("a", 0, 1600, 0, 0.0)], seed=0)
    ref = Referee(w)
    hold(w, 0)
    w.kick(0, "shot", (2700.0, 0.0))
    out = []
    for _ in range(150):
        out += ref.observe(w.step())
    assert [e.kind for e in out if e.kind in ("goal_scored", "classified", "score", "reset")] == [
        "classified", "goal_scored", "reset"]  # to goal on entering the area, then a real goal, then the reset
    assert out[0].data["class"] == "to_goal"
    assert ref.counts["own"]["goals"] == 1 and ref.totals["scores"] == 0


@pytest.mark.parametrize(("target", "line"), [((500.0, 2800.0), "side_left"), ((500.0, -2800.0), "side_right"),
                                              ((3800.0, 1500.0), "end_opponent"), ((-3800.0, 1500.0), "end_own")])
def test_kicks_out_over_each_line_are_free_balls(target, line):
    w, ref = scene(("a", 0, 500, 0, math.atan2(target[1], target[0] - 500)))
    hold(w, 0)
    w.kick(0, "pass", target)
    speed = 2300.0
    d = math.hypot(target[0] - w.bx, target[1] - w.by)
    w.bvx, w.bvy = speed * (target[0] - w.bx) / d, speed * (target[1] - w.by) / d
    w.walk(0, -150, 0, 0)
    shot = only_shot(play(w, ref, 150))
    assert shot.data["class"] == "free" and shot.data["why"] == f"out over {line}"
    assert ref.totals[f"out_{line}"] == 1 and ref.totals["resets"] == 1 and (w.bx, w.by) == (0.0, 0.0)


def test_a_kick_from_inside_the_area_over_the_end_line_is_to_goal():
    w, ref = scene(("a", 0, 2200, 450, 0.0))
    hold(w, 0)
    w.kick(0, "shot", (2700.0, 600.0))  # wide of the post
    w.walk(0, -150, 0, 0)
    shot = only_shot(play(w, ref, 90))
    assert shot.data["class"] == "to_goal" and "end line" in shot.data["why"]


def test_the_kicker_touching_it_again_makes_a_free_ball():
    w, ref = scene(("a", 0, -1500, -1500, math.pi / 2))
    hold(w, 0)
    w.kick(0, "forward")
    frames = iter(range(10_000))

    def step_in_front(w):  # the kicker gets ahead of its rolling ball, which runs into it
        if next(frames) == 10:
            w.place_robot(0, w.bx, w.by + 500, -math.pi / 2)

    shot = only_shot(play(w, ref, 200, walkers=step_in_front))
    assert shot.data["class"] == "free" and shot.data["why"] == "the kicker touched it again"


def test_a_dribble_taken_up_again_by_the_dribbler_is_no_shot():
    w, ref = scene(("a", 0, 0, 0, 0.0))
    hold(w, 0)
    w.kick(0, "dribble")
    w.walk(0, 250, 0, 0)
    assert play(w, ref, 120, grabbers=[0]) == []
    assert ref.totals["dribbles"] == 1
    assert [ref.counts["own"][k] for k in ("pass", "to_goal", "free")] == [0, 0, 0]


def test_a_teammate_too_late_makes_a_free_ball_and_in_time_a_pass():
    # a soft pass that stops about 1 m short of b
    w, ref = scene(("a", 0, -1000, 0, 0.0), ("b", 0, 1000, 0, math.pi))
    hold(w, 0)
    w.kick(0, "pass", (0.0, 0.0))
    shot = only_shot(play(w, ref, 200))
    assert shot.data["class"] == "free" and shot.data["why"] == "nobody of the team reached the ball in time"
    # the same, but b starts walking to the ball as soon as it stops: it reaches it within the grace time
    w, ref = scene(("a", 0, -1000, 0, 0.0), ("b", 0, 350, 0, math.pi))
    hold(w, 0)
    w.kick(0, "pass", (0.0, 0.0))
    w.bvx *= 1.25  # it stops closer to b

    def approach(w):
        if w.ball_speed() == 0.0:
            w.walk(1, 250, 0, 0)

    shot = only_shot(play(w, ref, 200, grabbers=[1], walkers=approach))
    assert shot.data["class"] == "pass" and shot.robots == ("a", "b")


def test_an_opponent_getting_it_makes_a_free_ball():
    w, ref = scene(("a", 0, -1000, 0, 0.0), ("x", OPPONENT, 0, 0, math.pi), ("b", 0, 1000, 0, math.pi))
    hold(w, 0)
    w.kick(0, "pass", (1000.0 - w.half_l - 60, 0.0))
    shot = only_shot(play(w, ref, 150, grabbers=[1, 2]))
    assert shot.data["class"] == "free" and shot.robots == ("a", "x") and ref.counts["own"]["free"] == 1


def game_log(seed, minutes=2.0, opponents=False):
    specs = [RobotSpec("1", 0, -1800, -500, 0.0), RobotSpec("2", 0, -1800, 500, 0.0)]
    if opponents:
        specs += [RobotSpec("g", OPPONENT, 2500, 0, math.pi), RobotSpec("d", OPPONENT, 1200, 0, math.pi)]
    w = World(CFG, specs, seed=seed)
    w.place_ball(0.0, 0.0)
    (opps, eyes), ref, team = opponents_for(w, seed), Referee(w), ScriptedTeam(w)
    for _ in range(int(minutes * 60 / CFG.sim.dt)):
        team.act()
        if eyes is not None:
            eyes.update()
        for o in opps:
            o.act()
        ref.observe(w.step())
    return [e.as_dict() for e in ref.log], ref


@pytest.mark.parametrize("opponents", [False, True])
def test_same_seed_same_event_log(opponents):
    a, ref = game_log(11, opponents=opponents)
    b, _ = game_log(11, opponents=opponents)
    c, _ = game_log(12, opponents=opponents)
    assert a == b and a != c
    assert sum(ref.counts["own"][k] for k in ("pass", "to_goal", "free")) >= 5


@pytest.mark.slow
def test_a_scripted_hour_is_plausible(tmp_path):
    """The fieldsim 'done' run: 60 simulated minutes of two scripted robots, with counts and a replay."""
    from lab.sim.demo import run_scripted_game, write_log

    result = run_scripted_game(CFG, minutes=60, robots=2, seed=5)
    own = result.referee.counts["own"]
    classified = sum(own[k] for k in ("pass", "to_goal", "free"))
    kicks = sum(v for k, v in own.items() if k.startswith("kick_"))
    assert classified == kicks  # every kick got exactly one class
    assert 150 <= kicks <= 900  # a kick every 4 to 24 seconds
    assert own["to_goal"] > 0.2 * kicks and own["free"] > 0.1 * kicks and own["pass"] >= 1
    assert result.referee.totals["resets"] >= own["to_goal"]
    assert 30 <= sum(result.drift_episodes.values()) <= 200
    assert result.scene is not None and len(result.scene.frames) == 60 * 60 * 5  # 5 a second
    log = write_log(result, tmp_path / "log.jsonl").read_text().splitlines()
    assert len(log) == len(result.referee.log) > 1000
