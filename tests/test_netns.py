"""The team spread over Linux network namespaces, as on several hosts: a Zenoh router (``casecoord router``) in
a namespace of its own with a bridge, robotd 1, robotd 2, retrieverd and fieldsim in one namespace each, every
namespace joined to the bridge by a veth pair, and a veth from the root namespace so that this test connects to
the router as a Zenoh client over TCP and watches the coordinator until a case is executed successfully.

Needs root and ``ip`` (iproute2) with bridge and veth support; skipped otherwise. Every namespace and link is
removed in a ``finally``, and the test checks that nothing is left behind."""

from __future__ import annotations

import asyncio
import contextlib
import os
import secrets
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from casecoord.bus import Bus, BusConfig, Inbox, Keys
from casecoord.protocol import ENDED_PHASES, Abort, Rejected, Status
from casecoord.team import load_team
from casecoord.transport import decode_signed
from lab.processes import Processes, daemon_commands, write_team

KEYS = Keys("blue")
PORT = 7447
pytestmark = pytest.mark.timeout(180)


def ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    r = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=15)
    if check and r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {(r.stderr or r.stdout).strip()} (exit {r.returncode})")
    return r


class Fabric:
    """A router namespace holding a bridge on 10.77.<subnet>.0/24, member namespaces on veth pairs into it (host
    numbers 2, 3, ...) and a veth from the root namespace (10.77.<subnet>.100)."""

    def __init__(self, members: tuple[str, ...]) -> None:
        tag = f"{os.getpid()}{secrets.token_hex(1)}"  # unique per run; interface names stay under 16 bytes
        self.router_ns = f"ccr-{tag}"
        self.ns = {m: f"cc{m}-{tag}" for m in members}
        assert self.router_ns not in self.ns.values() and len(set(self.ns.values())) == len(members)
        self.host_link = f"cch{tag}"
        self.subnet = self._free_subnet()
        self.created: list[str] = []

    @staticmethod
    def _free_subnet() -> int:
        used = ip("-4", "route", "show").stdout + ip("-4", "-o", "addr", "show").stdout
        start = os.getpid() % 200 + 20
        for k in range(200):
            x = (start + k) % 254 + 1
            if f"10.77.{x}." not in used:
                return x
        raise RuntimeError("no free 10.77.x.0/24 subnet")

    def addr(self, host: int) -> str:
        return f"10.77.{self.subnet}.{host}"

    @property
    def endpoint(self) -> str:
        return f"tcp/{self.addr(1)}:{PORT}"

    @staticmethod
    def _may(what: str, *args: str) -> None:
        """A first use of a kernel feature or a privilege: skip, with the error, when this machine lacks it (a
        container without CAP_SYS_ADMIN/CAP_NET_ADMIN, a kernel without bridge or veth). Later failures fail."""
        r = ip(*args, check=False)
        if r.returncode != 0:
            pytest.skip(f"{what}: ip {' '.join(args)}: {(r.stderr or r.stdout).strip()}")

    def _add_ns(self, name: str, first: bool = False) -> None:
        if first:
            self._may("cannot create a network namespace", "netns", "add", name)
        else:
            ip("netns", "add", name)
        self.created.append(name)
        if first:
            self._may("cannot configure a network namespace", "-n", name, "link", "set", "lo", "up")
        else:
            ip("-n", name, "link", "set", "lo", "up")

    def _veth(self, ns: str | None, name: str, bridge_end: str, first: bool = False) -> None:
        """A veth pair ``name`` (in ``ns``, the root namespace if None) <-> ``bridge_end`` on the bridge."""
        args = (*(["-n", ns] if ns else []), "link", "add", name, "type", "veth", "peer", "name", bridge_end,
                "netns", self.router_ns)
        if first:
            self._may("no veth support", *args)
        else:
            ip(*args)
        ip("-n", self.router_ns, "link", "set", bridge_end, "master", "br0")
        ip("-n", self.router_ns, "link", "set", bridge_end, "up")

    def up(self) -> None:
        r = self.router_ns
        self._add_ns(r, first=True)
        self._may("no bridge support", "-n", r, "link", "add", "br0", "type", "bridge")
        ip("-n", r, "addr", "add", f"{self.addr(1)}/24", "dev", "br0")
        ip("-n", r, "link", "set", "br0", "up")
        for host, ns in enumerate(self.ns.values(), start=2):
            self._add_ns(ns)
            self._veth(ns, "eth0", f"v{host}", first=host == 2)
            ip("-n", ns, "addr", "add", f"{self.addr(host)}/24", "dev", "eth0")
            ip("-n", ns, "link", "set", "eth0", "up")
        self._veth(None, self.host_link, "v100")
        ip("addr", "add", f"{self.addr(100)}/24", "dev", self.host_link)
        ip("link", "set", self.host_link, "up")

    def down(self) -> None:
        """Delete the root end of the host veth (its peer goes with it) and every namespace (their veth ends go
        with them), then wait for the kernel to finish: namespace deletion is asynchronous."""
        ip("link", "del", self.host_link, check=False)
        for ns in reversed(self.created):
            ip("netns", "del", ns, check=False)
        end = time.monotonic() + 10
        while self.leftovers() and time.monotonic() < end:
            time.sleep(0.1)

    def leftovers(self) -> list[str]:
        names = set(ip("netns", "list", check=False).stdout.split())
        out = [ns for ns in (self.router_ns, *self.ns.values()) if ns in names]
        if ip("link", "show", "dev", self.host_link, check=False).returncode == 0:
            out.append(self.host_link)
        return out


def wait_listening(host: str, port: int, timeout: float, router: subprocess.Popen, procs: Processes) -> None:
    """The router accepts TCP connections (from the root namespace, over the bridge)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if router.poll() is not None:
            raise AssertionError(f"the router exited with {router.returncode}:\n{procs.log_tail('router')}")
        with contextlib.suppress(OSError), socket.create_connection((host, port), timeout=0.5):
            return
        time.sleep(0.1)
    raise AssertionError(f"the router does not listen on {host}:{port} after {timeout} s:\n"
                         f"{procs.log_tail('router')}")


def netns_of(pid: int) -> str:
    return ip("netns", "identify", str(pid)).stdout.strip()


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
        fabric.up()
        path = write_team(tmp_path / "team", fabric.endpoint)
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
