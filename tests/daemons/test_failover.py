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

from casecoord.net.bus import Keys
from casecoord.net.transport import decode_signed
from casecoord.protocol.messages import Assign, Lead, TeamState
from lab.launch.router import Router
from lab.launch.teamfile import daemon_commands
from lab.verify.invariants import check_logs
from tests.support import a_team, next_message, short_dir

KEYS = Keys("blue")
CANDIDATES = ("1", "2")
REPORTERS = {"robot/1", "robot/2", "robot/3", "retriever/1", "retriever/2"}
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


def netns_available() -> bool:
    import os
    import shutil

    return os.geteuid() == 0 and shutil.which("ip") is not None


@pytest.mark.skipif(not netns_available(), reason="network namespaces need root and ip (iproute2)")
def test_a_partition_elects_on_the_far_side_and_one_term_wins_on_heal(tmp_path: Path) -> None:
    """Each robot in a network namespace of its own; the active coordinator's robot is cut off the bridge for
    6 s (three of Zenoh's 2 s leases): the other side elects the standby, and when the cut heals the whole team
    follows its term."""
    from lab.ops.netns import Unavailable
    from lab.verify.failover import Run

    async def scenario(base: Path) -> tuple[dict, dict, float]:
        try:
            run = Run(base, netns=True)
            async with run:
                assert await run.until(lambda: run.watch.leader is not None, 90)
                mark = await run.fault("partition", hold=6.0, phase="execution")
                # the router's link to the cut robot ends once its data has waited a lease for an
                # acknowledgement (casecoord.net.tcp): it neither outlives the lease nor holds up the others' frames
                cut = await run.until(lambda: mark.host not in run.robots_alive, 6)
                assert cut, f"the cut robot's token outlived three leases{events(base)}"
                # healed after 6 s; then the links of its two daemons to the router come back, each on its own
                # retry schedule (Zenoh reconnects, up to 1 s apart): the settling counts from the later one
                assert await run.until(lambda: not run.down and mark.host in run.robots_alive
                                       and mark.host in run.alive, 30)
                back = time.monotonic()
                reports: dict = {}
                while time.monotonic() - back < 10:
                    reports = await collect(run)
                    if not set(reports) >= REPORTERS:  # fieldsim answers too; a cut robot may answer late
                        continue
                    terms = {reports[f"robot/{r}"]["term"] for r in ("1", "2", "3")}
                    leaders = [c for c in CANDIDATES if reports[f"retriever/{c}"]["leading"]]
                    if len(terms) == 1 and len(leaders) == 1:
                        break
                settled = time.monotonic() - back
                await run.follow(3.0)
            return run.figures(), {"mark": mark, **reports}, settled
        except Unavailable as exc:
            pytest.skip(str(exc))

    base = short_dir(tmp_path)
    figures, got, settled = asyncio.run(scenario(base))
    assert set(got) >= REPORTERS, f"no report from {sorted(REPORTERS - set(got))} within 10 s of the heal"
    part = figures["faults"]["partition"]
    why = f"{part}, faults at {figures['faults_at']}{events(base)}"
    assert part["n"] == 1 and part["takeovers"] == 1 and part["takeover_max_s"] <= 1.0, why
    assert figures["conflicts"] == 0 and figures["false_takeovers"] == 0, figures
    new_term = max(got[f"retriever/{c}"]["term"] for c in CANDIDATES)
    assert new_term > got["mark"].term and {got[f"robot/{r}"]["term"] for r in ("1", "2", "3")} == {new_term}
    assert settled <= 1.0, f"one term won {settled:.2f} s after the cut robot was back"  # reports included


def events(base: Path) -> str:
    """The coordinators' and fieldsim's log lines on terms, tokens and participants: why a failover went as it
    did, in a failure's message."""
    lines = []
    for path in sorted((base / "logs").glob("*.log")):
        if path.stem.startswith(("retrieverd", "fieldsim")):
            lines += [f"  {path.stem}: {line.strip()}" for line in path.read_text(errors="replace").splitlines()
                      if any(w in line for w in ("claimed", "candidate", "step", "participant", "link", "gone"))]
    return "\n" + "\n".join(lines[-60:]) if lines else ""


async def collect(run) -> dict:
    """Every daemon's report, through the harness's bus (a client of the team's router)."""
    import json

    from casecoord.protocol.auth import ControlAuth

    inbox = run.bus.subscribe(KEYS.report("*", "*"))
    want = REPORTERS
    got: dict = {}
    end = time.monotonic() + 10
    request = f"t{time.monotonic_ns()}"
    op = json.dumps({"op": "report", "id": request}).encode()
    data = ControlAuth(run.key).sign(KEYS.control, op, time.time()) if run.key else op
    sent = 0.0
    while not want <= set(got) and time.monotonic() < end:
        if time.monotonic() - sent > 1.0:
            run.bus.put(KEYS.control, data)
            sent = time.monotonic()
        for key, payload in await inbox.get(timeout=0.1):
            r = json.loads(payload)
            if r.get("request") == request:
                got["/".join(key.split("/")[-2:])] = r
    return got


def test_a_flapping_candidate_never_takes_the_lead_back(tmp_path: Path) -> None:
    """The first candidate killed: the second leads. The first then restarts and dies five times in a row:
    the second keeps its term, and no term is claimed meanwhile."""
    from lab.verify.failover import Run

    async def scenario() -> tuple[Run, int]:
        run = Run(short_dir(tmp_path))
        async with run:
            assert await run.until(lambda: run.watch.leader == "1", 90)
            await run.fault("kill", hold=1.0)
            assert await run.until(lambda: run.watch.leader == "2" and not run.down, 30)
            await run.follow(2.0)
            term = run.watch.term
            name = "retrieverd.1"
            run.expected.add(name)
            run.procs.kill(name)
            await run.follow(0.5)
            for _ in range(5):  # up for a moment, killed again
                run.procs.spawn(name, run.commands[name])
                await run.follow(2.5)
                run.procs.kill(name)
                await run.follow(0.5)
            run.procs.spawn(name, run.commands[name])
            await run.follow(3.0)
            assert run.watch.leader == "2" and run.watch.term == term
        return run, term

    run, _ = asyncio.run(scenario())
    figures = run.figures()
    assert figures["terms"] == 2 and figures["false_takeovers"] == 0 and figures["conflicts"] == 0, figures
