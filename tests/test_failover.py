"""Failover over real processes (docs/failover.md): a lockstep team of three robots with two coordinator
candidates (robots 1 and 2, a retrieverd beside each robotd). The active coordinator is killed (SIGKILL) or
hung (SIGSTOP, then woken): the standby claims the next term within 1 s of the team's clock, the team plays
cases under it, the woken one is not obeyed and steps down, and the independent checker finds every invariant
kept in the daemons' event logs."""

from __future__ import annotations

import asyncio
import signal
import time
from pathlib import Path

import pytest

from casecoord.bus import Keys
from casecoord.protocol import Assign, Lead, TeamState
from casecoord.transport import decode_signed
from lab.invariants import check_logs
from lab.processes import Router, daemon_commands
from tests.test_daemons import a_team, next_message

KEYS = Keys("blue")
CANDIDATES = ("1", "2")
pytestmark = pytest.mark.timeout(240)


@pytest.mark.parametrize("fault", ["kill", "stop"])
def test_the_standby_takes_over_within_a_second_and_the_old_one_is_not_obeyed(tmp_path: Path, fault: str) -> None:
    base, endpoint, path, key, procs = a_team(tmp_path, robots=("1", "2", "3"), coordinators=CANDIDATES)
    events = base / "events"

    async def scenario() -> dict:
        async with Router((endpoint,), "blue", key=key) as router:
            coord = router.bus.subscribe(KEYS.coord("c", "*"))
            team = router.bus.subscribe(KEYS.team_state("*"))
            procs.start(daemon_commands(path, ("1", "2", "3"), coordinators=CANDIDATES, events=events))
            first = await next_message(coord, lambda m: isinstance(m, Assign), 120, key)
            await asyncio.sleep(1.0)  # mid-case
            t_fault = 0.0
            for k, d in team.drain():  # the team's clock at the fault: the robots' latest team states
                m = decode_signed(key, k, d)
                if isinstance(m, TeamState):
                    t_fault = max(t_fault, m.t)
            coord.drain()
            if fault == "kill":
                procs.kill("retrieverd.1")
            else:
                procs.send("retrieverd.1", signal.SIGSTOP)
            lead = await next_message(coord, lambda m: isinstance(m, Lead) and m.term > first.term, 30, key)
            assert lead.host == "2" and lead.term % 2 == 1  # candidate 1 of 2 claims odd terms
            again = await next_message(coord, lambda m: isinstance(m, Assign) and m.term == lead.term, 60, key)
            if fault == "stop":
                procs.send("retrieverd.1", signal.SIGCONT)  # it wakes with its old term
                end = time.monotonic() + 20
                while time.monotonic() < end:
                    r = await router.collect({"retriever/1"}, 10.0)
                    if not r["retriever/1"]["leading"]:
                        break
                    await asyncio.sleep(0.3)
            await asyncio.sleep(2.0)
            want = {"retriever/2", "robot/1", "robot/2", "robot/3"} | ({"retriever/1"} if fault == "stop" else set())
            reports = await router.collect(want, 20.0)
            return {"t_fault": t_fault, "first": first, "lead": lead, "again": again, **reports}

    try:
        got = asyncio.run(scenario())
    finally:
        codes = procs.stop()
    new = got["retriever/2"]
    claims = [c for c in new["claims"] if c[1] == got["lead"].term]
    assert claims, new["claims"]
    took = claims[0][0] - got["t_fault"]
    assert took <= 1.0, f"the standby claimed {took:.2f} s (team clock) after the {fault}"
    for r in ("1", "2", "3"):
        assert got[f"robot/{r}"]["term"] == got["lead"].term and got[f"robot/{r}"]["leader"] == "2"
    if fault == "stop":
        old = got["retriever/1"]
        assert not old["leading"] and old["stepped_down"] and old["stepped_down"][-1][2] >= got["lead"].term
    checked = check_logs(events.glob("*.mcap"))
    assert checked.executions > 0 and not checked.violations, checked.violations
    assert {n: c for n, c in codes.items() if c != 0} == ({"retrieverd.1": -9} if fault == "kill" else {}), \
        procs.explain(codes)
