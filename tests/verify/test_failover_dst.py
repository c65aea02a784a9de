"""Failover in the in-process engine: elections and takeovers of the real cores, the invariant checker, and
deterministic simulation testing under a seeded fault scheduler (lab.verify.dst; docs/failover.md)."""

import os

import pytest

from casecoord.config.field import FieldConfig
from casecoord.config.network import ChannelConfig, MessagingConfig
from lab.sim.engine import Engine
from lab.verify.dst import DST_COORD, describe, lineup, plan, run_seed, run_seeds
from lab.verify.invariants import Checker
from retrieverd.core import STANDBY

CONFIG = FieldConfig()
# wall time for the seed sweep beyond its 1000 seeds (0: exactly those; bench/failover.py and casecoord dst --budget
# run more)
DST_BUDGET_S = float(os.environ.get("CASECOORD_DST_SECONDS", "0"))


def team(shipped, candidates=("1", "2"), robots=3, seed=1, protocol="reliable", checker=None):
    return Engine(CONFIG, shipped, lineup(robots), DST_COORD, MessagingConfig(mode=protocol), ChannelConfig(),
                  seed=seed, candidates=candidates, on_event=checker.feed if checker else None)


def run_until(eng, seconds, until=None):
    end = eng.t + seconds
    while eng.t < end:
        eng.step()
        if until is not None and until(eng):
            return True
    return False


def test_one_candidate_is_elected_and_the_others_stand_by(shipped):
    eng = team(shipped, ("2", "1", "3"))
    run_until(eng, 3.0)
    states = {h: c.state for h, c in eng.coords.items()}
    assert states["1"] == states["3"] == STANDBY and states["2"] != STANDBY, states
    assert [term for _, term in eng.coords["2"].claims] == [3]  # candidate 0 of 3 claims terms 3, 6, ...
    assert {b.term for b in eng.brains.values()} == {3} and {b.leader for b in eng.brains.values()} == {"2"}


def test_a_killed_coordinator_is_replaced_within_a_second_and_play_goes_on(shipped):
    checker = Checker()
    eng = team(shipped, checker=checker)
    assert run_until(eng, 30.0, lambda e: any(r.outcome == "" for r in e.coords["1"].records))  # a case runs
    t0 = eng.t
    eng.crash("c@1")
    assert run_until(eng, 3.0, lambda e: e.coords["2"].leading)
    took = eng.t - t0
    assert took <= 1.0, took
    term = eng.coords["2"].term
    assert run_until(eng, 10.0, lambda e: any(r.term == term for r in e.coords["2"].records))
    ends = [o for b in eng.brains.values() for o in b.outcomes if "failover" in o.detail or "gone" in o.detail]
    assert ends and all(o.outcome == "network" for o in ends)
    eng.quiesce()
    run_until(eng, 30.0)
    assert not checker.finish(eng.t), checker.violations


def test_a_hung_coordinator_that_wakes_up_is_not_obeyed_and_steps_down(shipped):
    checker = Checker()
    eng = team(shipped, checker=checker)
    run_until(eng, 5.0)
    old = eng.coords["1"]
    assert old.leading
    t0 = eng.t
    eng.hang("c@1")
    assert run_until(eng, 3.0, lambda e: e.coords["2"].leading)
    assert eng.t - t0 <= 1.0
    run_until(eng, 3.0)
    refused_before = sum(sum(b.refused_terms.values()) for b in eng.brains.values())
    eng.resume("c@1")  # it wakes with its old term and its old inbox
    run_until(eng, 2.0)
    assert old.state == STANDBY and old.stepped_down and old.stepped_down[-1][2] == eng.coords["2"].term
    assert sum(sum(b.refused_terms.values()) for b in eng.brains.values()) >= refused_before
    assert all(b.term == eng.coords["2"].term for b in eng.brains.values())
    eng.quiesce()
    run_until(eng, 30.0)
    assert not checker.finish(eng.t), checker.violations


def test_a_partition_elects_one_coordinator_per_side_and_one_term_wins_on_heal(shipped):
    checker = Checker()
    eng = team(shipped, ("1", "2"), robots=3, checker=checker)
    run_until(eng, 5.0)
    eng.partition([{"1"}, {"2", "3"}])
    assert run_until(eng, 3.0, lambda e: e.coords["2"].leading and e.coords["1"].leading
                     and e.brains["3"].term == e.coords["2"].term)
    assert eng.brains["1"].term == eng.coords["1"].term < eng.brains["3"].term == eng.coords["2"].term
    run_until(eng, 5.0)
    eng.partition(None)
    t0 = eng.t
    assert run_until(eng, 2.0, lambda e: len({b.term for b in e.brains.values()}) == 1
                     and sum(c.leading for c in e.coords.values()) == 1)
    assert eng.t - t0 <= 1.0
    eng.quiesce()
    run_until(eng, 30.0)
    assert not checker.finish(eng.t), checker.violations


def test_the_coordinator_stays_where_it_is_when_a_higher_candidate_returns(shipped):
    eng = team(shipped)
    run_until(eng, 3.0)
    eng.crash("c@1")
    run_until(eng, 3.0)
    term = eng.coords["2"].term
    eng.restart("c@1")  # the first candidate is back: it listens, hears term `term`, and stands by
    run_until(eng, 5.0)
    assert eng.coords["2"].leading and eng.coords["2"].term == term and eng.coords["1"].state == STANDBY
    for _ in range(5):  # a flapping candidate never takes the lead back
        eng.crash("c@1")
        run_until(eng, 0.4)
        eng.restart("c@1")
        run_until(eng, 0.6)
    assert eng.coords["2"].leading and eng.coords["2"].term == term


def test_no_false_takeover_without_faults_under_loss(shipped):
    eng = Engine(CONFIG, shipped, lineup(3), DST_COORD, MessagingConfig(mode="reliable"), ChannelConfig(loss=0.1),
                 seed=4, candidates=("1", "2", "3"))
    run_until(eng, 60.0)
    assert len(eng.claims()) == 1, eng.claims()


def test_the_checker_finds_what_it_is_for():
    c = Checker()
    c.feed_all([("claim", 0.5, "1", 2), ("claim", 0.6, "2", 2), ("term", 1.0, "3", 2), ("term", 1.1, "3", 2),
                ("start", 2.0, "3", 1, 1), ("start", 3.0, "3", 2, 2), ("end", 4.0, "3", 2, 1, "success"),
                ("term", 5.0, "4", 4), ("start", 6.0, "4", 4, 1)])
    rules = [v.rule for v in c.finish(10.0)]
    assert rules == ["one coordinator per term", "terms only grow", "obeys the highest term it heard",
                     "one execution at a time", "one execution at a time", "every execution ends"]


def test_a_seed_replays_exactly(shipped):
    a, b = run_seed(11, shipped, CONFIG, 10.0), run_seed(11, shipped, CONFIG, 10.0)
    assert (a.executions, a.ended, a.terms, a.takeovers, describe(a)) == \
        (b.executions, b.ended, b.terms, b.takeovers, describe(b))
    assert plan(11, 10.0) == plan(11, 10.0) and plan(11, 10.0) != plan(12, 10.0)


@pytest.mark.slow
def test_seeded_faults_never_break_the_invariants(shipped):
    """1000 seeds on two processes (more, as many as fit in CASECOORD_DST_SECONDS of wall time when it is set;
    bench/failover.py runs more). A failing seed is printed with its faults, and replays exactly."""
    results = run_seeds(shipped, CONFIG, first=1000, count=1000, budget_s=DST_BUDGET_S, workers=2)
    bad = [r for r in results if not r.ok]
    if bad:
        pytest.fail(f"invariants broken; replay with `casecoord dst --seed {bad[0].seed}`:\n{describe(bad[0])}")
    assert [r.seed for r in results] == list(range(1000, 1000 + len(results)))
    kinds = {f.kind for r in results for f in r.faults}
    assert kinds == {"crash", "hang", "robot_crash", "partition", "duplicate", "reorder", "burst_loss"}
    assert sum(r.executions for r in results) > len(results)  # they played, not only failed over
    assert sum(len(r.takeovers) for r in results) > 0
    print(f"{len(results)} seeds, {sum(r.executions for r in results)} executions, "
          f"{sum(r.terms for r in results)} terms")


def test_casecoord_dst_replays_a_seed_as_the_sweep_ran_it(shipped, capsys):
    from lab.cli.main import main

    assert main(["dst", "--seed", "11", "--seconds", "10"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(describe(run_seed(11, shipped, CONFIG, 10.0)) + "\n")
    assert "no invariant broken" in out
    assert main(["dst", "--seeds", "4", "--first", "1000"]) == 0
    assert "4 seeds (1000-1003)" in capsys.readouterr().out


def frames(c, t0: float, seconds: float, inbox=()) -> None:
    """``seconds`` of 30 Hz frames of the coordinator ``c`` from ``t0``, its robot standing still; ``inbox`` comes
    with the first."""
    from casecoord.domain.percepts import Perception

    for k in range(round(seconds * 30)):
        t = t0 + k / 30
        c.step(Perception(c.me, t, k, -1900.0, -500.0, 0.0, (0.0, 0.0), True, 0.0, False, (), (), (0, 0, 0)),
               list(inbox) if k == 0 else [])


def test_a_candidate_that_joins_a_game_under_way_waits_to_hear_the_team(shipped):
    """A candidate restarted mid-game that has heard nobody yet (in lockstep the team's clock can run a lease
    before its links are up) claims no term; once a robot's team state says term 3 (candidate 2's), it stands by for
    that term's leader. At a game's start (its first frame at t=0) the first candidate still claims after a lease."""
    from casecoord.config.coordination import CoordinationConfig
    from casecoord.config.teamfile import COORDINATOR
    from casecoord.protocol.messages import TeamState
    from casecoord.protocol.messenger import Messenger
    from retrieverd.core import Coordinator

    def candidate() -> Coordinator:
        c = Coordinator("1", ("1", "2", "3"), shipped, CONFIG, CoordinationConfig(),
                        Messenger(COORDINATOR, ["1", "2", "3", COORDINATOR], MessagingConfig()),
                        candidates=("1", "2"))
        c.candidate_up(0.0, "2", True)
        return c

    late = candidate()
    frames(late, 60.0, 2.0)
    assert late.state == STANDBY and not late.claims
    state = TeamState("2", 1, 62.0, -1750.0, 1000.0, 0.0, None, 9.0, "WAIT_INFO", term=3)
    frames(late, 62.0, 2.0, [state])
    assert late.state == STANDBY and not late.claims and late.term == 3 and late.leader == "2"
    fresh = candidate()
    frames(fresh, 0.0, 1.0)
    assert [term for _, term in fresh.claims] == [2]  # candidate k of n claims the terms k (mod n)


def test_a_leader_restarted_before_the_standbys_next_frame_is_still_replaced(shipped):
    """The leader's token vanished (a SIGKILL) and came back (its process restarted: docker's restart policy
    takes under half a second, less than fieldsim's lockstep ``leave_pause``) before the standby's next frame.
    The new process leads nothing, so the standby claims at that frame, as it would had the token stayed gone;
    a standby that only saw the token there (no loss) keeps waiting for the leader's Leads."""
    from casecoord.config.coordination import CoordinationConfig
    from casecoord.config.teamfile import COORDINATOR
    from casecoord.protocol.messages import TeamState
    from casecoord.protocol.messenger import Messenger
    from retrieverd.core import Coordinator

    def standby() -> Coordinator:
        c = Coordinator("2", ("1", "2"), shipped, CONFIG, CoordinationConfig(),
                        Messenger(COORDINATOR, ["1", "2", COORDINATOR], MessagingConfig()), candidates=("1", "2"))
        c.candidate_up(0.0, "1", True)
        c.tokens_known = True
        state = TeamState("1", 1, 0.0, -1750.0, 1000.0, 0.0, None, 9.0, "WAIT_INFO", term=2)
        frames(c, 0.0, 1.0, [state])
        assert c.state == STANDBY and not c.claims and c.term == 2 and c.leader == "1"
        return c

    restarted = standby()
    restarted.candidate_up(1.0, "1", False)
    restarted.candidate_up(1.0, "1", True)
    frames(restarted, 1.0, 1 / 30)
    assert [term for _, term in restarted.claims] == [3] and restarted.leading
    assert restarted.claim_why == "its leader's token vanished"
    steady = standby()
    steady.candidate_up(1.0, "1", True)
    frames(steady, 1.0, 0.2)
    assert steady.state == STANDBY and not steady.claims
