"""Case execution end to end in the in-process engine: every transition, every abort path, and the protocol's
invariants under generated channels."""

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from casecoord.cases.trialset import TRIAL_LIMIT, trial_library
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.config.network import ChannelConfig, MessagingConfig
from casecoord.protocol.messages import Abort, Assign, Done, Go
from lab.sim.trials import build_trial, finished, run_trials

CFG = FieldConfig()


@pytest.fixture(scope="module")
def lib(shipped):
    return trial_library(shipped)


def trial(lib, k=0, mode="simple", channel=None, coord=None, fault=None, seed=1):
    eng, _ = build_trial(lib, CFG, k, MessagingConfig(mode=mode), channel or ChannelConfig(), seed, coord)
    eng.fault = fault
    eng.run(TRIAL_LIMIT, finished)
    return eng


def states(eng, robot):
    return [(tr.old, tr.new) for tr in eng.transitions() if tr.robot == robot]


def first_success(lib):
    for k in range(20):
        eng = trial(lib, k)
        if eng.coordinator.records[0].outcome == "success":
            return k, eng
    raise AssertionError("no successful trial")


def test_a_successful_execution_goes_through_every_state(lib):
    _, eng = first_success(lib)
    seen = states(eng, "c")
    assert seen[0] == ("STANDBY", "INIT")  # it listened for a lease, heard no term, and claimed one
    seen = seen[1:]
    if seen[0] == ("INIT", "SEARCH"):  # the retriever robot first turned to find the ball
        assert seen[1] == ("SEARCH", "RETRIEVE")
        seen = [("INIT", "RETRIEVE"), *seen[2:]]
    assert seen == [("INIT", "RETRIEVE"), ("RETRIEVE", "SEND_INFO"), ("SEND_INFO", "WAIT_SYNC"),
                    ("WAIT_SYNC", "EXECUTE"), ("EXECUTE", "INIT")]
    for rid in ("1", "2"):
        assert states(eng, rid) == [("WAIT_INFO", "ADAPT"), ("ADAPT", "WAIT_AT_POS"), ("WAIT_AT_POS", "EXECUTE"),
                                    ("EXECUTE", "WAIT_END"), ("WAIT_END", "WAIT_INFO")]
        assert [o.outcome for o in eng.brains[rid].outcomes] == ["success"]
    rec = eng.coordinator.records[0]
    assert rec.ready_at is not None and rec.ended > rec.ready_at


def test_search_when_the_retriever_does_not_see_the_ball(lib):
    k, _ = first_success(lib)
    eng, _ = build_trial(lib, CFG, k, MessagingConfig(), ChannelConfig(), 1)
    eng.sim.world.place_ball(2600, 1700)
    w = eng.sim.world
    for i in range(2):
        w.place_robot(i, -2000 + 300 * i, -1500, 3.14)  # both facing away from the ball
    eng.run(3.0)
    assert ("INIT", "SEARCH") in states(eng, "c")


def test_timeout_while_adapting(lib):
    k, _ = first_success(lib)
    coord = CoordinationConfig(adapt_margin=1.0, position_tolerance=1.0, heading_tolerance=0.001)  # never there
    eng = trial(lib, k, coord=coord)
    rec = eng.coordinator.records[0]
    assert rec.outcome == "timeout" and rec.origin in ("1", "2")
    assert any("too long to reach the initial position" in o.detail for b in eng.brains.values() for o in b.outcomes)
    assert all(b.state == "WAIT_INFO" for b in eng.brains.values())


def test_a_lost_assignment_is_a_network_failure(lib):
    k, _ = first_success(lib)
    eng = trial(lib, k, fault=lambda t, src, dst, m: isinstance(m, Assign))
    rec = eng.coordinator.records[0]
    assert rec.outcome == "network"
    assert eng.brains["2"].outcomes == [] and states(eng, "2") == []  # it never heard of the case
    assert [o.outcome for o in eng.brains["1"].outcomes] == ["network"]  # the retriever robot's is local
    assert all(b.state == "WAIT_INFO" for b in eng.brains.values())


def test_a_lost_go_is_a_network_failure_in_simple_mode_and_recovered_in_reliable_mode(lib):
    k, _ = first_success(lib)
    eng = trial(lib, k, fault=lambda t, src, dst, m: isinstance(m, Go))
    assert eng.coordinator.records[0].outcome == "network"
    once = {"dropped": False}

    def first_go_only(t, src, dst, m):
        if isinstance(m, Go) and not once["dropped"]:
            once["dropped"] = True
            return True
        return False

    eng = trial(lib, k, mode="reliable", fault=first_go_only)
    assert eng.coordinator.records[0].outcome == "success"
    assert sum(m.counts["retransmitted"] for m in [eng.coordinator.messenger]) >= 1
    # every go lost: robots catch up from the coordinator's status announcements (or the teammates' states)
    eng = trial(lib, k, mode="reliable", fault=lambda t, src, dst, m: isinstance(m, Go))
    assert eng.coordinator.records[0].outcome != "network"
    caught_up = [tr for tr in eng.transitions() if tr.new == "EXECUTE" and tr.robot != "c" and tr.why != "go"]
    assert caught_up and all("missed" in tr.why or "status" in tr.why for tr in caught_up)


def test_the_ball_leaving_the_scope_loses_the_case(lib):
    k, _ = first_success(lib)
    eng, _ = build_trial(lib, CFG, k, MessagingConfig(), ChannelConfig(), 1)
    eng.run(30.0, lambda e: any(b.state == "ADAPT" for b in e.brains.values()))
    eng.sim.world.place_ball(-eng.sim.world.bx, -eng.sim.world.by + 100)  # somebody else took it away
    eng.run(TRIAL_LIMIT, finished)
    rec = eng.coordinator.records[0]
    assert rec.outcome == "lost_case"
    assert all(b.state == "WAIT_INFO" for b in eng.brains.values())


def test_a_robot_with_another_library_refuses(lib):
    k, _ = first_success(lib)
    eng, _ = build_trial(lib, CFG, k, MessagingConfig(), ChannelConfig(), 1)
    eng.brains["2"].digest = b"\x00" * 8  # its library differs
    eng.run(TRIAL_LIMIT, finished)
    rec = eng.coordinator.records[0]
    if "2" in rec.robots:
        assert rec.outcome == "refused" and eng.brains["2"].rejected == {"digest": 1}


channels = st.builds(
    ChannelConfig,
    loss=st.floats(0, 0.3),
    burst_enter=st.sampled_from([0.0, 0.02, 0.05]),
    burst_leave=st.floats(0.2, 1.0),
    burst_loss=st.floats(0.5, 1.0),
    latency=st.floats(0.0, 0.05),
    jitter=st.floats(0.0, 0.02),
    duplicate=st.floats(0, 0.1),
    reorder=st.floats(0, 0.2),
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(channel=channels, k=st.integers(0, 200), mode=st.sampled_from(["simple", "reliable"]))
def test_every_execution_ends_everywhere(lib, channel, k, mode):
    eng = trial(lib, k, mode=mode, channel=channel)
    assert eng.t < TRIAL_LIMIT - 1  # bounded: it did not run into the trial limit
    rec = eng.coordinator.records[0]
    assert rec.outcome and eng.coordinator.state == "INIT"
    assert all(b.state == "WAIT_INFO" and b.execution is None for b in eng.brains.values())
    if mode == "reliable":  # all agree on the outcome
        finals = {b.outcomes[-1].outcome for b in eng.brains.values() if b.outcomes}
        assert finals == {rec.outcome}, (rec.outcome, [b.outcomes for b in eng.brains.values()])


def test_same_seed_same_results(lib, shipped):
    a = run_trials(shipped, CFG, 6, MessagingConfig(), ChannelConfig(loss=0.1), seed=3).as_json()
    b = run_trials(shipped, CFG, 6, MessagingConfig(), ChannelConfig(loss=0.1), seed=3).as_json()
    c = run_trials(shipped, CFG, 6, MessagingConfig(), ChannelConfig(loss=0.1), seed=4).as_json()
    assert json.dumps(a) == json.dumps(b) and a != c
    assert a["trials"] == 6 and a["succeeded"] + sum(a["failed"].values()) == 6


def test_progress_aware_deadlines_let_a_slow_robot_finish_and_stay_bounded(lib):
    k, _ = first_success(lib)
    rc = CFG.robot
    slow = CFG.model_copy(update={"robot": rc.model_copy(update={  # a slippery carpet: half the planned speed
        "max_forward": rc.max_forward / 2, "max_sideways": rc.max_sideways / 2, "max_turn": rc.max_turn / 2})})

    def on_slippery_carpet(coord):
        eng, _ = build_trial(lib, CFG, k, MessagingConfig(), ChannelConfig(), 1, coord)
        eng.sim.world.config = slow
        eng.run(TRIAL_LIMIT, finished)
        return eng

    tight = {"adapt_margin": 0.5, "speed_share": 1.0}
    eng = on_slippery_carpet(CoordinationConfig(**tight))
    assert eng.coordinator.records[0].outcome == "timeout"
    assert any("too long to reach" in o.detail for b in eng.brains.values() for o in b.outcomes)
    eng = on_slippery_carpet(CoordinationConfig(**tight, deadlines="progress"))
    assert all(("ADAPT", "WAIT_AT_POS") in states(eng, r) for r in ("1", "2"))
    assert not any("too long to reach" in o.detail for b in eng.brains.values() for o in b.outcomes)
    # never there: progress stops, so the robot still times out, within its deadline plus the extension bound
    never = CoordinationConfig(deadlines="progress", position_tolerance=1.0, heading_tolerance=0.001)
    eng = trial(lib, k, coord=never)
    rec = eng.coordinator.records[0]
    assert rec.outcome == "timeout"
    assert rec.ended - rec.started < 60.0
    assert all(b.state == "WAIT_INFO" for b in eng.brains.values())


def test_a_robot_waiting_for_the_end_gives_up_when_it_never_comes(lib):
    k, _ = first_success(lib)
    ends = lambda t, src, dst, m: isinstance(m, Done) and m.all_done  # noqa: E731
    eng = trial(lib, k, fault=ends)
    assert eng.coordinator.records[0].outcome == "success"
    remote = [b for rid, b in eng.brains.items() if rid != eng.retriever]
    assert remote and all(o.outcome == "network" and "no end of the execution" in o.detail
                          for b in remote for o in b.outcomes)
    assert all(("EXECUTE", "WAIT_END") in states(eng, b.me) for b in remote)
    assert all(b.state == "WAIT_INFO" for b in eng.brains.values())


def test_reliable_robots_catch_up_on_the_end_from_the_status(lib):
    k, _ = first_success(lib)
    ends = lambda t, src, dst, m: isinstance(m, Done) and m.all_done  # noqa: E731
    eng = trial(lib, k, mode="reliable", fault=ends)
    assert eng.coordinator.records[0].outcome == "success"
    remote = [b for rid, b in eng.brains.items() if rid != eng.retriever]
    assert all([o.outcome for o in b.outcomes] == ["success"] for b in remote)
    assert all("caught up: the execution ended" in b.outcomes[0].detail for b in remote)


def test_reliable_robots_catch_up_on_an_abort_from_the_status(lib):
    k, _ = first_success(lib)
    aborts = lambda t, src, dst, m: isinstance(m, Abort) and src == "c"  # noqa: E731
    coord = CoordinationConfig(adapt_margin=1.0, position_tolerance=1.0, heading_tolerance=0.001)
    eng = trial(lib, k, mode="reliable", coord=coord, fault=aborts)
    rec = eng.coordinator.records[0]
    assert rec.outcome == "timeout"
    others = [b for rid, b in eng.brains.items() if rid != rec.origin and rid != eng.retriever]
    for b in others:  # the robot that did not abort learned it from the status ("aborted")
        assert b.outcomes and b.outcomes[0].detail in ("caught up: the execution aborted (timeout)",
                                                       "too long to reach the initial position")
        assert b.outcomes[0].outcome == "timeout"  # the status says why, so every robot agrees
    assert all(b.state == "WAIT_INFO" for b in eng.brains.values())
