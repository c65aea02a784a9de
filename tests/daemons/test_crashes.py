"""Crashes and restarts over real processes: a robot killed in ADAPT and in EXECUTE, the retriever killed (the
robots fall back to their implicit behaviours within 1 s and take cases again when it is back), fieldsim
restarted (a new game, fresh brains), the router restarted (its token losses are not the robots'). No daemon
hangs, and each execution a test breaks has a recorded outcome.

Every test has a timeout, and its children are stopped (SIGTERM, then SIGKILL) in a ``finally``."""

from __future__ import annotations

import asyncio
import sys
import time
from pathlib import Path

import pytest

from casecoord.config.network import BusConfig
from casecoord.net.bus import Bus, Inbox, Keys
from casecoord.net.team import load_team
from casecoord.net.transport import decode_signed
from casecoord.protocol.messages import Abort, Status, TeamState
from lab.launch.processes import Processes
from lab.launch.router import Router
from lab.launch.teamfile import LabTeam, daemon_commands, write_team
from tests.support import a_team, free_port, listening, next_message, short_dir

KEYS = Keys("blue")
pytestmark = pytest.mark.timeout(240)


def playing(phase: str, robot: str = "2"):
    return lambda m: isinstance(m, Status) and m.phase == phase and robot in m.robots


@pytest.mark.parametrize(("phase", "state"), [("assigned", "ADAPT"), ("executing", "EXECUTE")])
def test_a_robot_killed_mid_case_aborts_it_and_rejoins(tmp_path: Path, phase: str, state: str) -> None:
    _, endpoint, path, key, procs = a_team(tmp_path)

    async def scenario() -> tuple[float, int, dict]:
        async with Router((endpoint,), "blue", key=key) as router:
            coord = router.bus.subscribe(KEYS.coord("c", "*"))
            team = router.bus.subscribe(KEYS.team_state("2"))
            procs.start(daemon_commands(path, ("1", "2")))
            st = await next_message(coord, playing(phase), 120, key)
            await next_message(team, lambda m: isinstance(m, TeamState) and m.state == state, 30, key)
            killed = time.monotonic()
            procs.kill("robotd.2")
            abort = await next_message(coord, lambda m: isinstance(m, Abort) and m.exec_id == st.exec_id, 10, key)
            latency = time.monotonic() - killed
            assert abort.reason == "network"
            procs.restart("robotd.2")
            again = await next_message(coord, lambda m: playing("executing")(m) and m.exec_id != st.exec_id, 120,
                                       key)
            reports = await router.collect({"retriever/1", "robot/1", "robot/2"})
            return latency, st.exec_id, reports | {"again": again.exec_id}

    try:
        latency, exec_id, reports = asyncio.run(scenario())
    finally:
        codes = procs.stop()
    assert latency < 0.5, f"the abort came {latency * 1000:.0f} ms after the kill"
    records = {r[0]: r for r in reports["retriever/1"]["records"]}
    assert records[exec_id][4] == "network" and "robot 2 is gone" in records[exec_id][6]
    assert "robot/2" in reports and reports["again"] > exec_id  # the restarted robot plays cases again
    assert all(c == 0 for c in codes.values()), procs.explain(codes)


def test_the_retriever_killed_robots_fall_back_within_a_second_and_resume(tmp_path: Path) -> None:
    _, endpoint, path, key, procs = a_team(tmp_path, lockstep=False, speed=4.0)

    async def scenario() -> tuple[float, list, dict]:
        async with Router((endpoint,), "blue", key=key) as router:
            coord = router.bus.subscribe(KEYS.coord("c", "*"))
            team = router.bus.subscribe(KEYS.team_state("*"))
            procs.start(daemon_commands(path, ("1", "2"), fieldsim_args=("--realtime",)))
            st = await next_message(coord, playing("executing"), 120, key)
            t_kill = 0.0
            for k, d in team.drain():  # the robots' latest sim time
                m = decode_signed(key, k, d)
                if isinstance(m, TeamState):
                    t_kill = max(t_kill, m.t)
            procs.kill("retrieverd")
            robots = set(st.robots)
            back: set[str] = set()
            end = time.monotonic() + 10
            while back != robots and time.monotonic() < end:  # each robot of the case says WAIT_INFO again
                for k, d in await team.get(timeout=0.2):
                    m = decode_signed(key, k, d)
                    if isinstance(m, TeamState) and m.sender in robots and m.state == "WAIT_INFO" and m.t > t_kill:
                        back.add(m.sender)
            assert back == robots, f"still in a case: {robots - back}"
            reports = await router.collect({"robot/1", "robot/2"})
            procs.restart("retrieverd")
            again = await next_message(coord, lambda m: isinstance(m, Status) and m.phase == "executing", 120, key)
            return t_kill, list(robots), reports | {"again": again.exec_id}

    try:
        t_kill, robots, reports = asyncio.run(scenario())
    finally:
        codes = procs.stop()
    for r in robots:
        ends = [o for o in reports[f"robot/{r}"]["outcomes"] if "coordinator is gone" in o[5]]
        assert ends and ends[-1][2] == "network", reports[f"robot/{r}"]["outcomes"]
        assert ends[-1][4] - t_kill <= 1.0, f"robot {r} fell back {ends[-1][4] - t_kill:.2f} s (sim) after"
    assert reports["again"] >= 1  # a new coordinator, new cases
    assert all(c == 0 for c in codes.values()), procs.explain(codes)


def test_fieldsim_restarted_is_a_new_game_for_everyone(tmp_path: Path) -> None:
    _, endpoint, path, key, procs = a_team(tmp_path)

    async def scenario() -> None:
        async with Router((endpoint,), "blue", key=key) as router:
            coord = router.bus.subscribe(KEYS.coord("c", "*"))
            procs.start(daemon_commands(path, ("1", "2")))
            await next_message(coord, lambda m: isinstance(m, Status) and m.phase == "executing", 120, key)
            procs.kill("fieldsim")
            procs.restart("fieldsim")
            coord.drain()
            await next_message(coord, lambda m: isinstance(m, Status) and m.phase == "executing", 120, key)
            assert not procs.failed()

    try:
        asyncio.run(scenario())
    finally:
        codes = procs.stop()
    for name in ("robotd.1", "robotd.2", "retrieverd"):
        assert "clock went back" in procs.log_tail(name, 400), procs.log_tail(name)
    assert all(c == 0 for c in codes.values()), procs.explain(codes)






async def alive(inbox: Inbox, want: set[str], timeout: float) -> None:
    seen: set[str] = set()
    end = time.monotonic() + timeout
    while not want <= seen and time.monotonic() < end:
        for k, change in await inbox.get(timeout=0.2):
            (seen.add if change == b"+" else seen.discard)("/".join(k.split("/")[-2:]))
    assert want <= seen, f"up: {sorted(seen)}"


def test_a_router_restart_is_not_a_robot_loss(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    path = write_team(base / "team", LabTeam(endpoint))
    key = load_team(path).key
    infra, procs = Processes(base / "logs"), Processes(base / "logs")
    router_cmd = [sys.executable, "-m", "lab.cli", "router", "--listen", endpoint]

    async def scenario() -> tuple[int, list]:
        infra.spawn("router", router_cmd)
        await listening(port, 30)
        bus = Bus(BusConfig(mode="client", connect=(endpoint,)))
        await bus.open()
        try:
            assert await bus.wait_connected(20)
            coord = bus.subscribe(KEYS.coord("c", "*"))
            tokens = bus.watch(KEYS.alive("*", "*"))
            procs.start(daemon_commands(path, ("1", "2")))
            st = await next_message(coord, lambda m: isinstance(m, Status) and m.phase == "executing", 120, key)
            infra.kill("router")
            await asyncio.sleep(0.3)
            infra.restart("router")
            assert await bus.wait_connected(20)
            await alive(tokens, {"robot/1", "robot/2", "retriever/1", "fieldsim/field"}, 20)
            endings = []
            end = time.monotonic() + 60
            while not endings and time.monotonic() < end:  # the case goes on, and ends as it would have
                for k, d in await coord.get(timeout=0.2):
                    m = decode_signed(key, k, d)
                    if getattr(m, "exec_id", None) != st.exec_id:
                        continue
                    if isinstance(m, Abort) or (isinstance(m, Status) and m.phase not in ("assigned", "executing")):
                        endings.append(m)
            assert not procs.failed()
            return st.exec_id, endings
        finally:
            await bus.close()

    try:
        exec_id, endings = asyncio.run(scenario())
    finally:
        codes = procs.stop()
        infra.stop()
    assert endings, f"execution {exec_id} never ended"
    assert "robot gone" not in procs.log_tail("retrieverd", 400), procs.log_tail("retrieverd")
    for r in ("robotd.1", "robotd.2"):
        assert "coordinator gone" not in procs.log_tail(r, 400), procs.log_tail(r)
    assert all(c == 0 for c in codes.values()), procs.explain(codes)
