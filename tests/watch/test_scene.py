"""The scene of a run (lab/watch/scene.py): what the replay, the Foxglove scenes and the live view draw is what the
engine did, and the Zenoh feed never dies of what it reads."""

from __future__ import annotations

import itertools
import json
import math

import pytest

from casecoord.config.coordination import CoordinationConfig
from casecoord.domain.percepts import Perception, encode_perception
from casecoord.net.bus import Keys
from casecoord.protocol.messages import Abort, Assign, Done, Go, Ready, TeamState, encode
from casecoord.retrieval.plan import plan_case
from fieldsim.referee import CLASSES
from lab.sim.casetable import from_log, totals
from lab.sim.game import play
from lab.watch.scene import CLASS_NAMES, SceneRecorder, Timeline, ZenohFeed, scene_json, scene_rows

MINUTES = 3


@pytest.fixture(scope="module")
def recorded(shipped):
    rec = SceneRecorder("cbr", "cbr", [("1", "own"), ("2", "own")], shipped, shipped.config, CoordinationConfig())
    result, eng = play(shipped, shipped.config, "cbr", MINUTES, 2, scene=rec)
    return rec, result, eng


def test_recording_does_not_change_the_game(shipped, recorded) -> None:
    _, result, _ = recorded
    plain, _ = play(shipped, shipped.config, "cbr", MINUTES, 2)
    assert plain.kicks == result.kicks and plain.cases == result.cases


def test_executions_are_the_coordinators_with_the_robots_plans(shipped, recorded) -> None:
    rec, _, eng = recorded
    data = rec.data()
    records = eng.coordinator.records
    assert len(records) >= 5
    assert [(e["exec"], e["case"]) for e in data["executions"]] == [(r.exec_id, r.case_id) for r in records]
    for ex, r in zip(data["executions"], records, strict=True):
        assert ex["t"] == pytest.approx(r.started, abs=0.05)
        assert ex["outcome"] == r.outcome and ex["detail"] == r.detail
        if r.outcome:
            assert ex["ended"] == pytest.approx(r.ended, abs=0.05)
        entry = shipped.get(r.case_id)
        assert list(ex["roles"]) == list(entry.case.roles)
        assert tuple(ex["roles"].values()) == r.robots
        plans = plan_case(entry, tuple(ex["ball"]), shipped.config, CoordinationConfig())
        for role, rid in ex["roles"].items():
            x, y, th = plans[role].start
            assert ex["targets"][rid] == pytest.approx([x, y, th], abs=1.0)
        if r.outcome == "success":
            assert ex["go"] is not None and ex["ready"] is not None and ex["ready"] <= ex["go"] + 0.05
    # the pass and shot lanes of a case that has them
    assert any(lane["kind"] == "pass" for ex in data["executions"] for lane in ex["lanes"])


def test_states_kicks_and_frames_are_the_engines(recorded) -> None:
    rec, result, eng = recorded
    data = rec.data()
    assert [(s[1], s[2], s[3]) for s in data["states"]] == [(tr.robot, tr.old, tr.new) for tr in eng.transitions()]
    classes = [k["class"] for k in data["kicks"] if k["class"]]
    assert {c: classes.count(c) for c in CLASSES} == result.kicks
    times = [f[0] for f in data["frames"]]
    assert times == sorted(times) and len(times) == pytest.approx(MINUTES * 60 / rec.every, rel=0.02)
    gaps = [b - a for a, b in itertools.pairwise(times)]
    assert max(gaps) <= rec.every + 0.05
    assert all(len(f) == 3 + 3 * 2 for f in data["frames"])
    for a in data["aborts"]:
        assert a["reason"] in ("timeout", "network", "lost_case", "refused") and a["detail"]


def test_timeline_shows_the_case_roles_and_states_at_a_time(recorded) -> None:
    rec, _, eng = recorded
    data = rec.data()
    tl = Timeline(data)
    ex = next(e for e in data["executions"] if e["outcome"] == "success")
    mid = (ex["go"] + ex["ended"]) / 2
    snap = tl.at(mid)
    assert snap.execution is not None and snap.execution["case"] == ex["case"]
    roles = {r.id: r.role for r in snap.robots}
    assert roles == {rid: role for role, rid in ex["roles"].items()}
    for r in snap.robots:  # each robot's state then, from the engine's own transitions
        last = [tr for tr in eng.brains[r.id].transitions if tr.t <= mid]
        assert r.state == last[-1].new
    before = tl.at(ex["t"] - 0.01)
    assert before.counters.get("cases started", 0) == snap.counters["cases started"] - 1
    end = tl.at(tl.end)
    assert end.counters["cases started"] == len(data["executions"])
    assert sum(end.counters.get(CLASS_NAMES[c], 0) for c in CLASSES) == \
        sum(1 for k in data["kicks"] if k["class"] and k["until"] <= tl.end)
    assert snap.ball is not None and all(math.isfinite(v) for v in snap.ball)


def test_scene_rows_make_a_log_that_cases_stats_reads(shipped, recorded) -> None:
    rec, result, _ = recorded
    data = scene_json("test", shipped.config.field, [rec.data()])
    t = totals(from_log(scene_rows(data))["game"])
    assert (t["started"], t["succeeded"]) == (result.cases["started"], result.cases["succeeded"])
    json.dumps(data)  # the replay embeds it


def _feed(shipped) -> tuple[SceneRecorder, ZenohFeed, Keys]:
    keys = Keys("blue")
    rec = SceneRecorder("blue", "blue", [("1", "own"), ("2", "own")], shipped, shipped.config)
    return rec, ZenohFeed(rec, keys, None, "1"), keys


def test_zenoh_feed_follows_an_execution_from_the_messages(shipped) -> None:
    rec, feed, keys = _feed(shipped)
    entry = next(e for e in shipped.entries if len(e.case.roles) == 2 and not e.mirrored)
    digest = bytes.fromhex(shipped.digest[:16])
    for rid, x in (("1", -1000.0), ("2", -500.0)):
        p = Perception(rid, 1.0, 30, x, 0.0, 0.0, (100.0, 50.0), True, 0.0, False)
        feed.take(keys.perception(rid), encode_perception(p))
    feed.take(keys.team_state("1"), encode(TeamState("1", 1, 1.0, -1000.0, 0.0, 0.0, (100.0, 50.0), 0.0,
                                                     "WAIT_INFO")))
    assign = encode(Assign("c", 1, 7, entry.id, False, digest, ("1", "2"), (100.0, 50.0)))
    feed.take(keys.coord("c", "all"), assign)
    feed.take(keys.coord("c", "all"), assign)  # a retransmission
    for rid in ("1", "2"):
        feed.take(keys.coord(rid, "c"), encode(Ready(rid, 2, 7)))
    feed.take(keys.coord("c", "all"), encode(Go("c", 3, 7)))
    data = rec.data()
    assert [e["case"] for e in data["executions"]] == [entry.id]
    ex = data["executions"][0]
    assert ex["roles"] == dict(zip(entry.case.roles, ("1", "2"), strict=True))
    assert ex["ready"] is not None and ex["go"] is not None
    assert [b[2] for b in data["barriers"]] == ["READY", "READY", "GO"]
    assert rec.now().execution["exec"] == 7
    assert {r.id: r.role for r in rec.now().robots} == {"1": entry.case.roles[0], "2": entry.case.roles[1]}
    feed.take(keys.coord("c", "all"), encode(Done("c", 4, 7, True)))
    assert rec.data()["executions"][0]["outcome"] == "success"
    assert rec.now().execution is None
    feed.take(keys.coord("c", "all"), encode(Assign("c", 5, 8, entry.id, False, digest, ("1", "2"), (0.0, 0.0))))
    feed.take(keys.coord("2", "c"), encode(Abort("2", 6, 8, "timeout", "2")))
    feed.take(keys.coord("c", "all"), encode(Abort("c", 7, 8, "timeout", "2")))
    ex = rec.data()["executions"][1]
    assert ex["outcome"] == "timeout" and [a["robot"] for a in rec.data()["aborts"]] == ["2", "c"]


def test_zenoh_feed_counts_what_it_cannot_read_and_never_raises(shipped) -> None:
    rec, feed, keys = _feed(shipped)
    hostile = [(keys.field, b"not json"), (keys.field, b'{"t": "soon"}'), (keys.field, b'{"t": 1, "robots": 3}'),
               (keys.clock, b"\xff"), (keys.perception("1"), b"\x00\x01"), (keys.team_state("1"), b"garbage"),
               (keys.coord("c", "all"), b""), ("casecoord/red/field", b"{}"), (keys.root + "/what/ever", b"x"),
               (keys.field, json.dumps({"t": float("nan"), "robots": []}).encode())]
    p = Perception("2", 1.0, 30, 0.0, 0.0, 0.0, None, False, math.inf, False)
    hostile.append((keys.perception("1"), encode_perception(p)))  # robot 2's perception under robot 1's key
    for key, payload in hostile:
        feed.take(key, payload)
    assert sum(feed.bad.values()) == len(hostile)
    assert rec.data()["frames"] == [] and rec.data()["executions"] == []


def test_zenoh_feed_keeps_time_growing_over_restarts(shipped) -> None:
    rec, feed, keys = _feed(shipped)

    def field(t: float) -> bytes:
        return json.dumps({"t": t, "frame": round(t * 30), "ball": [0, 0],
                           "robots": [["1", -100, 0, 0.0, "own"], ["2", 100, 0, 3.1, "own"]], "events": []}).encode()

    for t in (0.0, 0.2, 0.4, 10.0):
        feed.take(keys.field, field(t))
    for t in (0.0, 0.2, 0.4):  # fieldsim restarted
        feed.take(keys.field, field(t))
    times = [f[0] for f in rec.data()["frames"]]
    assert times == sorted(times) and len(times) == 7 and feed.restarts == 1
    assert [e["kind"] for e in rec.data()["events"]] == ["restart"]


def test_a_live_recorder_is_bounded(shipped) -> None:
    rec = SceneRecorder("blue", "blue", [("1", "own")], shipped, shipped.config, limit=50)
    for k in range(1000):
        t = k * 0.2
        rec.pose(t, "1", float(k), 0.0, 0.0)
        rec.sample(t)
        rec.transition(t, "1", "WAIT_INFO", "ADAPT")
    data = rec.data()
    assert len(data["frames"]) == 50 and len(data["states"]) == 50 and data["frames"][-1][3] == 999


@pytest.mark.daemons
def test_a_game_over_the_daemons_is_recorded_from_zenoh(shipped) -> None:
    from lab.launch.daemon_runs import play_zenoh

    rec = SceneRecorder("cbr", "cbr", [("1", "own"), ("2", "own")], shipped, shipped.config)
    result = play_zenoh(shipped.config, "cbr", 1.5, 1, scene=rec)
    data = rec.data()
    assert len(data["executions"]) == result.cases["started"] >= 3
    assert sum(e["outcome"] == "success" for e in data["executions"]) == result.cases["succeeded"]
    assert all(e["roles"] and e["targets"] for e in data["executions"])
    classes = [k["class"] for k in data["kicks"] if k["class"]]
    assert {c: classes.count(c) for c in CLASSES} == result.kicks
    frames = data["frames"]
    assert len(frames) >= 0.9 * 90 / rec.every and all(v is not None for v in frames[-1])
    assert {s[1] for s in data["states"]} == {"1", "2", "c"}
    assert {"ADAPT", "WAIT_AT_POS", "EXECUTE"} <= {s[3] for s in data["states"] if s[1] != "c"}
    coordinator = [s[3] for s in data["states"] if s[1] == "c"]  # from its messages: it sends no team state
    assert coordinator[:3] == ["WAIT_SYNC", "EXECUTE", "INIT"] and coordinator.count("WAIT_SYNC") == len(
        data["executions"])


def test_a_missed_end_and_forged_reasons_stay_bounded(shipped) -> None:
    from lab.watch.scene import BAD_REASONS

    rec, feed, keys = _feed(shipped)
    entry = next(e for e in shipped.entries if len(e.case.roles) == 2 and not e.mirrored)
    digest = bytes.fromhex(shipped.digest[:16])
    for k in range(1, 301):  # the coordinator's ends are all lost
        feed.take(keys.coord("c", "all"), encode(Assign("c", k, k, entry.id, False, digest, ("1", "2"), (0.0, 0.0))))
        feed.take(keys.coord("1", "c"), encode(Ready("1", k, k)))
    assert len(rec._open) == 1 and len(rec._barriers) == 1
    assert len(rec.data()["executions"]) == 300 and rec.data()["executions"][0]["ended"] is not None
    for k in range(500):  # a forger's endless variety of unreadable messages
        feed.take(keys.coord("c", "all"), bytes([0x95, 3 + k % 100, 1, 0xA1, 0x63, 0, 0]))  # versions 3..102
        feed.take(keys.root + f"/junk{k}", b"x")
    assert len(feed.bad) == BAD_REASONS + 1 and feed.bad["other"] > 0 and sum(feed.bad.values()) == 1000


def test_late_messages_and_a_restarted_coordinator(shipped) -> None:
    rec, feed, keys = _feed(shipped)
    two = [e for e in shipped.entries if len(e.case.roles) == 2 and not e.mirrored][:2]
    digest = bytes.fromhex(shipped.digest[:16])
    for k in range(1, 2001):  # every end heard, then a robot's late abort and a repeated Ready
        feed.take(keys.coord("c", "all"), encode(Assign("c", k, k, two[0].id, False, digest, ("1", "2"), (0.0, 0.0))))
        feed.take(keys.coord("c", "all"), encode(Abort("c", k, k, "timeout", "2")))
        feed.take(keys.coord("1", "c"), encode(Abort("1", k, k, "timeout", "2")))
        feed.take(keys.coord("1", "c"), encode(Ready("1", k, k)))
    assert len(rec._aborted) <= 256 and not rec._barriers and not rec._open
    assert len([a for a in rec.aborts if a["robot"] == "1"]) == 2000  # each late abort is shown once
    # the coordinator restarts and numbers its cases from 1 again, with exec 1's end unheard
    feed.take(keys.coord("c", "all"), encode(Assign("c", 1, 1, two[0].id, False, digest, ("1", "2"), (0.0, 0.0))))
    feed.take(keys.coord("c", "all"), encode(Assign("c", 1, 1, two[1].id, False, digest, ("2", "1"), (0.0, 0.0))))
    feed.take(keys.coord("1", "c"), encode(Ready("1", 2, 1)))
    now = rec.now().execution
    assert now["case"] == two[1].id and now["roles"] == dict(zip(two[1].case.roles, ("2", "1"), strict=True))
    assert rec.barriers[-1][2:] == ["READY", "1"]
    # a case whose end is never heard stops showing after a while
    for k in range(1000):
        feed.take(keys.clock, json.dumps({"t": 300.0 + k}).encode())
    assert rec.now().execution is None
