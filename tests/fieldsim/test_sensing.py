"""Beliefs and perception, the perception/command contract, the Simulation wrapper, replays and `casecoord sim`."""

import json
import math
import statistics

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from casecoord.config.field import FieldConfig
from casecoord.domain.percepts import (
    Command,
    ContractError,
    Perception,
    decode_command,
    decode_perception,
    encode_command,
    encode_perception,
)
from fieldsim.field import Simulation, paper_lineup
from fieldsim.sensing import Senses
from fieldsim.world import RobotSpec, World
from lab.cli.main import main
from lab.watch.replay import write_replay
from lab.watch.scene import FieldFeed, SceneRecorder, scene_json

CFG = FieldConfig()


def test_belief_noise_and_drift_episodes():
    cfg = CFG.model_copy(update={"localisation": CFG.localisation.model_copy(update={"drift_rate": 0.0})})
    w = World(cfg, [RobotSpec("a", 0, 100, 200, 0.5)])
    senses = Senses(w, seed=1)
    errs = []
    for _ in range(3000):
        p = senses.perceive(0)
        errs.append((p.x - 100, p.y - 200, p.theta - 0.5))
        w.step()
    assert statistics.stdev(e[0] for e in errs) == pytest.approx(cfg.localisation.noise_xy, rel=0.1)
    assert abs(statistics.mean(e[1] for e in errs)) < 5
    assert math.degrees(statistics.stdev(e[2] for e in errs)) == pytest.approx(cfg.localisation.noise_theta, rel=0.1)
    # with drift: episodes happen at about the configured rate and make errors much larger for a while
    w = World(CFG, [RobotSpec("a", 0, 0, 0, 0.0)])
    senses = Senses(w, seed=2)
    big = 0
    for _ in range(int(600 / CFG.sim.dt)):
        p = senses.perceive(0)
        big += math.hypot(p.x, p.y) > 250
        w.step()
    episodes = senses.localisers[0].episodes
    assert 4 <= episodes <= 18  # about 10 expected in 10 minutes
    assert big > 0.05 * 600 / CFG.sim.dt


def test_the_ball_is_seen_only_in_the_field_of_view_and_range():
    w = World(CFG, [RobotSpec("a", 0, 0, 0, 0.0)])
    senses = Senses(w, seed=0)
    w.place_ball(1000, 0)
    p = senses.perceive(0)
    assert p.ball_seen and p.ball_age == 0 and math.hypot(p.ball[0] - 1000, p.ball[1]) < 300
    w.place_ball(-1000, 0)  # behind
    w.step()
    w.step()
    p = senses.perceive(0)
    assert not p.ball_seen and p.ball_age == pytest.approx(2 * CFG.sim.dt)
    assert math.hypot(p.ball[0] - 1000, p.ball[1]) < 300  # the last estimate is kept
    w.place_ball(CFG.perception.max_range + 200, 0)  # too far
    assert not senses.perceive(0).ball_seen
    fresh = Senses(World(CFG, [RobotSpec("b", 0, 1000, 0, 0.0)]), seed=0)  # the ball at (0, 0) is behind it
    never = fresh.perceive(0)
    assert never.ball is None and never.ball_age == math.inf


def test_ball_noise_grows_with_distance_and_robots_are_seen():
    w = World(CFG, [RobotSpec("a", 0, -1500, 0, 0.0), RobotSpec("b", 0, 0, 300, 0.0), RobotSpec("x", 1, 500, 0, 0.0)])
    senses = Senses(w, seed=3)
    near, far = [], []
    for k in range(400):
        w.place_ball(-1200 if k % 2 == 0 else 1500, 0)
        p = senses.perceive(0)
        (near if k % 2 == 0 else far).append(p.ball[1])
    assert statistics.stdev(far) > 1.5 * statistics.stdev(near)
    p = senses.perceive(0)
    assert [m[0] for m in p.teammates] == ["b"] and len(p.opponents) == 1


def test_contract_round_trip_and_rejections():
    p = Perception("3", 1.5, 45, 100.0, -20.0, 0.3, (900.0, 100.0), True, 0.0, False, (("1", 0.0, 0.0),),
                   ((1200.0, 50.0),))
    assert decode_perception(encode_perception(p)) == p
    never = Perception("3", 0.0, 0, 0.0, 0.0, 0.0, None, False, math.inf, False)
    assert decode_perception(encode_perception(never)) == never
    c = Command("3", 45, 200.0, 0.0, 0.5, "kick", "pass", (1000.0, 200.0))
    assert decode_command(encode_command(c)) == c
    good = msgpack.unpackb(encode_command(c))
    bad_cases = {
        b"\xc1": "not msgpack",
        msgpack.packb([9, 1, *good[2:]]): "unsupported version 9",
        msgpack.packb([1, 0, *good[2:]]): "wrong message kind 0",
        msgpack.packb([1, 1, "3"]): "expected 8 fields, got 1",
        b"\x91" + b"\x00" * 5000: "too large",
        msgpack.packb([*good[:2], "3", 45, 1.0, 0.0, 0.0, "fly", None, None]): "action",
        msgpack.packb([*good[:2], "3", 45, float("nan"), 0.0, 0.0, "none", None, None]): "forward",
        msgpack.packb([*good[:2], "3", 45, 0.0, 0.0, 0.0, "kick", "shot", None]): "needs a target",
        msgpack.packb({"robot": "3"}): r"expected a \[version, kind, \.\.\.\] array",
    }
    for data, reason in bad_cases.items():
        with pytest.raises(ContractError, match=reason):
            decode_command(data)


def test_simulation_drives_robots_through_the_contract():
    sim = Simulation(CFG, [RobotSpec("1", 0, -500, 0, 0.0)], seed=0)
    p = sim.perceive("1")
    assert p.ball_seen and not p.holding
    for _ in range(200):
        p = sim.perceive("1")
        if p.holding:
            break
        grab = sim.world.can_grab(0)
        sim.apply(Command("1", p.frame, 0.0 if grab else 150.0, 0.0, 0.0, "grab" if grab else "none"))
        sim.step()
    assert sim.perceive("1").holding
    assert sim.apply(Command("1", 0, action="kick", kick="shot", target=(2000.0, 0.0)))  # 2 m ahead
    kick = sim.world.events[-1]
    w = sim.world
    expect = math.degrees(math.atan2(w.y[0] + 2000 * math.sin(w.th[0]) - kick.data["from"][1],
                                     w.x[0] + 2000 * math.cos(w.th[0]) - kick.data["from"][0]))
    assert kick.data["aim"] is not None and abs(kick.data["direction"] - expect) < 15
    kinds = [e.kind for _ in range(150) for e in sim.step()]
    assert "kick" in kinds or sim.referee.counts["own"]["kick_shot"] == 1
    with pytest.raises(KeyError, match="unknown robot 'nine'"):
        sim.perceive("nine")


def test_paper_lineup_and_scripted_opponents():
    specs = paper_lineup(2, 2)
    assert [(s.id, s.team) for s in specs] == [("1", 0), ("2", 0), ("g", 1), ("d1", 1)]
    assert all(s.x < -1500 for s in specs[:2])
    sim = Simulation(CFG, specs, seed=4)
    assert len(sim.opponents) == 2
    for _ in range(300):
        sim.step()
    g = sim.world.index("g")
    assert sim.world.x[g] > CFG.field.half_length - 400  # the goalie stays on its line


def test_a_field_alone_is_recorded_as_a_scene_and_replayed(tmp_path):
    """A field without brains (scripted robots) feeds the same scene as a game: its poses, ball and kicks."""
    from fieldsim.scripted import ScriptedTeam

    sim = Simulation(CFG, paper_lineup(2, 0), seed=1)
    scene = SceneRecorder("sim", "scripted", [], None, CFG)
    feed = FieldFeed(sim, scene)
    team = ScriptedTeam(sim.world)
    for _ in range(30 * 40):
        team.act()
        feed.step(sim.step())
    data = scene.data()
    assert [r["id"] for r in data["robots"]] == ["1", "2"] and len(data["frames"]) == 200
    assert len(data["frames"][0]) == 3 + 3 * 2  # t, the ball, each robot's pose
    assert any(k["class"] for k in data["kicks"])
    page = write_replay(scene_json("a <title>", CFG.field, [data]), tmp_path / "r.html").read_text()
    assert "a <title>" not in page and '"frames":[[' in page


def test_casecoord_sim_cli(tmp_path, capsys):
    code = main(["sim", "--minutes", "3", "--seed", "1", "--log", str(tmp_path / "e.jsonl"),
                 "--json", str(tmp_path / "s.json"), "--replay", str(tmp_path / "r.html")])
    out = capsys.readouterr().out
    assert code == 0 and "3 simulated minutes, 5400 frames" in out and "own team:" in out
    summary = json.loads((tmp_path / "s.json").read_text())
    shots = summary["teams"]["own"]["classes"]
    assert sum(v["count"] for v in shots.values()) >= 5
    assert sum(v["share"] for v in shots.values()) == pytest.approx(1.0)
    log = [json.loads(line) for line in (tmp_path / "e.jsonl").read_text().splitlines()]
    assert {"kick", "classified"} <= {e["kind"] for e in log} and all("t" in e for e in log)
    assert (tmp_path / "r.html").stat().st_size > 10_000
    with pytest.raises(SystemExit) as info:
        main(["sim", "--minutes", "0"])
    assert info.value.code == 2


_wire_value = st.one_of(st.none(), st.booleans(), st.integers(-3, 2**63), st.floats(allow_nan=True),
                        st.sampled_from([1e6, -1e6, 1e6 + 1, 1e9, 1e11, 2**62, 2**62 + 1, float("inf")]),
                        st.text(max_size=40), st.lists(st.floats(-1e4, 1e4), max_size=4),
                        st.lists(st.lists(st.one_of(st.text(max_size=3), st.floats(-1e4, 1e4)), max_size=3),
                                 max_size=9))
_GOOD = {0: ["1", 1.5, 3, 10.0, -20.0, 0.5, [100.0, 200.0], True, 0.0, False, [["2", 1.0, 2.0]], [[3.0, 4.0]],
             [1.0, 2.0, 0.1]],
         1: ["1", 3, 100.0, 0.0, 0.5, "kick", "pass", [100.0, 20.0]]}


@settings(max_examples=600, deadline=None)
@given(st.sampled_from([0, 1]), st.lists(st.tuples(st.integers(0, 12), _wire_value), max_size=3),
       st.integers(-2, 1))
def test_fast_decoders_agree_with_the_models(kind, changes, extra):
    """The per-frame fast paths of the decoders accept exactly what the models accept, with the same result:
    well-formed messages with up to three fields replaced by anything, or fields cut or added."""
    from casecoord.domain import percepts

    values = list(_GOOD[kind])
    for i, v in changes:
        values[i % len(values)] = v
    values = values[:len(values) + extra] if extra < 0 else values + [0.0] * extra
    data = msgpack.packb([percepts.VERSION, kind, *values], use_bin_type=True)
    decode = percepts.decode_perception if kind == 0 else percepts.decode_command
    model, fields, newer = ((percepts._PerceptionWire, percepts._PFIELDS, 1) if kind == 0
                            else (percepts._CommandWire, percepts._CFIELDS, 0))
    try:
        fast = decode(data)
    except ContractError:
        fast = None
    try:
        m = percepts._validate(model, fields, values, "x", newer=newer)
        if kind == 1 and ((m.action == "kick" and m.kick is None) or (m.kick in ("pass", "shot") and m.target is None)):
            m = None
    except ContractError:
        m = None
    assert (fast is None) == (m is None), (values, fast, m)
    if fast is not None:
        for name in fields:
            want = getattr(m, name)
            if name == "ball_age" and want >= 1e9:
                want = math.inf
            if isinstance(want, list):
                want = tuple(tuple(x) for x in want)
            assert getattr(fast, name) == want, name
