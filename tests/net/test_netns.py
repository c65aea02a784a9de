"""The team spread over Linux network namespaces, as on several hosts: a Zenoh router (``casecoord router``) in
a namespace of its own with a bridge, robotd 1, robotd 2, retrieverd and fieldsim in one namespace each, every
namespace joined to the bridge by a veth pair, and a veth from the root namespace so that this test connects to
the router as a Zenoh client over TCP and watches the coordinator until a case is executed successfully.

Needs root and ``ip`` (iproute2) with bridge and veth support; skipped otherwise. Every namespace and link is
removed in a ``finally``, and the test checks that nothing is left behind."""

from __future__ import annotations

import asyncio
import os
import shutil
import sys
import time
from pathlib import Path

import pytest

from casecoord.config.network import BusConfig
from casecoord.net.bus import Bus, Inbox, Keys
from casecoord.net.team import load_team
from casecoord.net.transport import decode_signed
from casecoord.protocol.messages import ENDED_PHASES, Abort, Rejected, Status
from lab.launch.processes import Processes
from lab.launch.teamfile import LabTeam, daemon_commands, write_team
from lab.ops.netns import PORT, Fabric, Unavailable, netns_of, wait_listening

KEYS = Keys("blue")
pytestmark = pytest.mark.timeout(180)


async def case_executed(coord: Inbox, procs: Processes, timeout: float, key: bytes | None = None
                        ) -> tuple[set[int], dict[int, str], int]:
    """Follow the coordinator until an execution that was seen "executing" ends with a Status "ended"; the
    executions seen executing, the others' endings (abort reasons), and the successful one."""
    executing: set[int] = set()
    endings: dict[int, str] = {}
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for key_expr, data in await coord.get(timeout=0.2):
            m = decode_signed(key, key_expr, data)
            if isinstance(m, Rejected):
                continue
            if isinstance(m, Status) and m.phase == "executing":
                executing.add(m.exec_id)
            elif isinstance(m, Status) and m.phase == "ended" and m.exec_id in executing:
                return executing, endings, m.exec_id
            elif isinstance(m, Abort):
                endings[m.exec_id] = m.reason
            elif isinstance(m, Status) and m.phase in ENDED_PHASES and m.phase != "ended":
                endings.setdefault(m.exec_id, m.phase)
        if procs.failed():
            name, code = next(iter(procs.failed().items()))
            raise AssertionError(f"{name} exited with {code}:\n{procs.log_tail(name)}")
    raise AssertionError(f"no case executed successfully within {timeout} s: executing {sorted(executing)}, "
                         f"ended otherwise {endings}")


def test_a_team_over_network_namespaces_executes_a_case(tmp_path: Path) -> None:
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root")
    if shutil.which("ip") is None:
        pytest.skip("no 'ip' command (iproute2)")
    members = ("1", "2", "ret", "fs")  # robotd 1, robotd 2, retrieverd, fieldsim
    fabric = Fabric(members)
    infra, team = Processes(tmp_path / "logs"), Processes(tmp_path / "logs")
    try:
        try:
            fabric.up()
        except Unavailable as exc:
            pytest.skip(str(exc))
        path = write_team(tmp_path / "team", LabTeam(fabric.endpoint))
        router = infra.spawn("router", ["ip", "netns", "exec", fabric.router_ns, sys.executable, "-m", "lab.cli",
                                        "router", "--listen", fabric.endpoint])
        wait_listening(fabric.addr(1), PORT, 30, router, infra)
        commands = daemon_commands(path, ("1", "2"))
        where = {"robotd.1": "1", "robotd.2": "2", "retrieverd": "ret", "fieldsim": "fs"}

        async def scenario() -> tuple[set[int], dict[int, str], int]:
            bus = Bus(BusConfig(mode="client", connect=(fabric.endpoint,)))
            await bus.open()
            try:
                assert await bus.wait_connected(10), "the test's client did not reach the router"
                coord = bus.subscribe(KEYS.coord("c", "*"))
                for name, cmd in commands.items():
                    team.spawn(name, ["ip", "netns", "exec", fabric.ns[where[name]], *cmd])
                return await case_executed(coord, team, 90, load_team(path).key)
            finally:
                await bus.close()

        executing, endings, ok = asyncio.run(scenario())
        # `ip netns exec` execs: each child pid is the daemon itself, running in its own namespace
        for name, p in team.procs.items():
            assert netns_of(p.pid) == fabric.ns[where[name]], name
            assert Path(f"/proc/{p.pid}/cmdline").read_bytes().split(b"\0")[0] == sys.executable.encode(), name
        assert netns_of(router.pid) == fabric.router_ns
        codes = team.stop(grace=10)
        codes.update(infra.stop(grace=10))
    finally:
        team.stop()
        infra.stop()
        fabric.down()
    assert ok in executing, (executing, endings)
    assert codes == {n: 0 for n in (*commands, "router")}, codes
    assert not fabric.leftovers(), f"left behind: {fabric.leftovers()}"
