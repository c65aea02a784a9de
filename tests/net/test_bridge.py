"""The example bridge (docs/examples/bridge.py) against the real daemons: a team in real time, robotd 1 and 2 and
retrieverd as processes, the bridge standing for both robots, over a unix-socket router. robotd steps the
bridge's perceptions, the bridge takes robotd's answers, and its stand-in robots walk to the ball and grab it;
bad commands are counted, a robot whose robotd stopped stands, and SIGTERM ends the bridge with exit 0. Its exit
codes for a bad command line or config (2) and no network (3), and the bridge through a router over mutual TLS
with the team's access control.

Every test has a timeout, and its children are stopped (SIGTERM, then SIGKILL) in a ``finally``."""

from __future__ import annotations

import asyncio
import math
import re
import signal
import subprocess
import sys
import time
import tomllib
from itertools import pairwise
from pathlib import Path

import msgpack
import pytest
import tomli_w

from casecoord.config.network import BusConfig
from casecoord.domain.percepts import (
    Command,
    ContractError,
    Perception,
    decode_command,
    decode_perception,
    encode_command,
)
from casecoord.net.bus import Bus, Inbox, Keys
from lab.launch.processes import Processes, unix_endpoint
from lab.launch.router import Router
from lab.launch.teamfile import LabTeam, daemon_commands, write_team
from lab.ops.security import init
from tests.support import ROOT, a_team, free_port, listening, short_dir

BRIDGE = ROOT / "docs" / "examples" / "bridge.py"
KEYS = Keys("blue")
PY = sys.executable
pytestmark = pytest.mark.timeout(120)


def bridge(path: Path, *extra: str) -> list[str]:
    return [PY, str(BRIDGE), "--config", str(path), *extra]


class Watch:
    """What goes over the bus between the bridge and robotd, as a third session sees it."""

    def __init__(self, perceptions: Inbox, commands: Inbox) -> None:
        self.perceptions, self.commands = perceptions, commands
        self.seen: dict[str, list[Perception]] = {"1": [], "2": []}
        self.answered: dict[str, list[Command]] = {"1": [], "2": []}
        self.bad = 0

    def take(self) -> None:
        for key, data in self.perceptions.drain():
            p = decode_perception(data)
            assert p.robot == KEYS.last(key)
            self.seen[p.robot].append(p)
        for key, data in self.commands.drain():
            try:
                self.answered[KEYS.last(key)].append(decode_command(data))
            except ContractError:
                self.bad += 1  # the test's own junk

    async def until(self, done: object, timeout: float, procs: Processes) -> None:
        end = time.monotonic() + timeout
        while not done():  # type: ignore[operator]
            assert not procs.failed(), procs.explain(procs.failed())
            assert time.monotonic() < end, {r: s[-1] if s else None for r, s in self.seen.items()}
            await asyncio.sleep(0.05)
            self.take()


def test_the_bridge_and_robotd_close_the_loop(tmp_path: Path) -> None:
    _, endpoint, path, key, procs = a_team(tmp_path, lockstep=False)
    ball = (0.0, 0.0)

    async def scenario() -> tuple[Watch, dict, dict, list[Perception], int]:
        async with Router((endpoint,), "blue", key=key) as router:
            watch = Watch(router.bus.subscribe(KEYS.perception("*")), router.bus.subscribe(KEYS.command("*")))
            procs.start(daemon_commands(path, ("1", "2"), fieldsim=False))
            procs.spawn("bridge", bridge(path, "--robot", "1,2", "--ball", *map(str, ball), "--pose", "1", "-900",
                                         "0", "0", "--pose", "2", "-1500", "-700", "20", "--status", "1"))
            await router.wait_alive({"robot/1", "robot/2", "retriever/1", "fieldsim/bridge"}, 60, procs)
            # not msgpack, another version, a command for robot 2 under robot 1's key: counted, never applied
            for junk in (b"\x00\xff", msgpack.packb([2, 1, "1", 0]), encode_command(Command("2", 0, 250.0))):
                router.bus.put(KEYS.command("1"), junk)

            def grabbed() -> bool:
                return any(p.holding for s in watch.seen.values() for p in s)

            await watch.until(grabbed, 40, procs)
            reports = await router.collect({"robot/1", "robot/2", "retriever/1", "fieldsim/bridge"}, procs=procs)
            # robotd 1 stops: within the bridge's command timeout (0.5 s) its stand-in stands
            procs.kill("robotd.1", signal.SIGTERM)
            await asyncio.sleep(1.0)
            watch.take()
            stood_from = len(watch.seen["1"])
            await asyncio.sleep(0.5)
            watch.take()
            after = watch.seen["1"][stood_from - 1:]
            b = procs.procs["bridge"]
            b.send_signal(signal.SIGTERM)
            rc = await asyncio.to_thread(b.wait, 15)
            await asyncio.sleep(0.2)
            watch.take()  # every perception and command up to the bridge's end
            return watch, reports, reports.pop("fieldsim/bridge"), after, rc

    try:
        watch, reports, mine, after, rc = asyncio.run(scenario())
    finally:
        codes = procs.stop()
    log = procs.log_tail("bridge", 200)
    assert rc == 0 and "Traceback" not in log, log
    assert "bridge info: stopped robot_1=" in log, log
    assert all(c == 0 for c in codes.values()), procs.explain(codes)
    # robotd (and the coordinator, for robot 1) stepped the bridge's perceptions, and refused none; the team
    # states they sent, stamped with the perceptions' (wall-clock) time, reached the others
    for r in reports.values():
        assert r["frames"] > 0 and r["rejected_perceptions"] == 0, r
        assert r["traffic"]["received"] > 0 and not r["traffic"]["rejected"], r["traffic"]
    # robotd answered the frames the bridge sent, and the bridge took every answer but the three bad ones
    for rid in ("1", "2"):
        sent = {p.frame for p in watch.seen[rid]}
        answers = [c for c in watch.answered[rid] if c.robot == rid]
        assert answers and {c.frame for c in answers} <= sent, rid
        got = mine["robots"][rid]
        assert 0 < got["commands"] <= len(answers) and got["latency_ms"] is not None, got
        frames, commands, rejected = map(int, re.findall(rf"robot_{rid}=(\d+) perceptions, (\d+) commands, "
                                                         rf"(\d+) rejected", log)[0])
        assert frames == len(sent) and len(answers) - 2 <= commands <= len(answers), (rid, commands, len(answers))
        assert rejected == (3 if rid == "1" else 0), log
    assert watch.bad == 2 and mine["robots"]["1"]["rejected"] == 3 and mine["robots"]["2"]["rejected"] == 0, mine
    # the stand-ins walked as commanded: one reached the ball and took hold of it (a grab needs it at the chest)
    holder = next(rid for rid, s in watch.seen.items() if any(p.holding for p in s))
    assert mine["robots"][holder]["actions"].get("grab", 0) >= 1, mine
    first = watch.seen[holder][0]
    took = next(p for p in watch.seen[holder] if p.holding)
    assert math.dist((first.x, first.y), ball) > 800 and math.dist((took.x, took.y), ball) < 300, (first, took)
    assert first.ball_seen and first.ball == ball and first.ball_age == 0.0 and took.ball_seen
    # the first frames: the start poses, odometry zero there, robot 2 sees robot 1 (robot 1 looks away from 2)
    one, two = watch.seen["1"][0], watch.seen["2"][0]
    assert one.frame == two.frame == 1 and (one.x, one.y, one.theta) == (-900.0, 0.0, 0.0), one
    assert one.odometry == (0.0, 0.0, 0.0) and two.odometry == (0.0, 0.0, 0.0)
    assert two.teammates == (("1", -900.0, 0.0),) and one.teammates == (), (one, two)
    assert all(b.t >= a.t and b.frame == a.frame + 1 for a, b in pairwise(watch.seen["1"]))
    # without robotd 1, its stand-in stood still
    assert len(after) >= 10 and len({(p.x, p.y, p.theta) for p in after}) == 1, after[:3]


@pytest.mark.parametrize(("args", "says"), [
    (("--robot", "9"), "robot 9 is not one of the team's robots 1, 2"),
    (("--rate", "0"), "argument --rate: '0': must be a finite number (Hz), >= 1 and <= 200"),
    (("--ball", "nan", "0"), "argument --ball: 'nan'"),
    (("--ball", "4000", "0"), "--ball (4000, 0) is off the carpet"),
    (("--pose", "2", "0", "0", "0", "--robot", "1"), "--pose 2: not one of --robot 1"),
    (("--pose", "1", "0", "0"), "argument --pose: expected 4 arguments"),
])
def test_a_bad_command_line_exits_2(tmp_path: Path, args: tuple[str, ...], says: str) -> None:
    path = write_team(tmp_path / "team", LabTeam("tcp/127.0.0.1:7447"))
    r = subprocess.run(bridge(path, *args), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_a_bad_config_exits_2_with_the_report(tmp_path: Path) -> None:
    path = write_team(tmp_path / "team", LabTeam("tcp/127.0.0.1:7447"))
    table = tomllib.loads(path.read_text())
    table["team"]["robots"] = ["1", "all"]
    path.write_text(tomli_w.dumps(table))
    r = subprocess.run(bridge(path), capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "refusing to start: invalid configuration" in r.stderr, r.stderr
    assert "robot id 'all'" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_without_the_network_it_exits_3(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    endpoint = unix_endpoint(base)  # nobody listens there
    path = write_team(base / "team", LabTeam(endpoint, connect_timeout=1.0))
    r = subprocess.run(bridge(path, "--robot", "1"), capture_output=True, text=True, timeout=60)
    assert r.returncode == 3, r.stderr
    assert f"cannot join the Zenoh network: no answer from the router at {endpoint}" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_over_mutual_tls_the_router_lets_the_bridge_put_perceptions(tmp_path: Path) -> None:
    """With ``[bus] tls`` the bridge is the field (the ``fieldsim`` certificate, which the access control lets
    put ``perception/*``): robotd 1 answers it through a TLS router that enforces the team's rules."""
    base = short_dir(tmp_path)
    sec = base / "sec"
    init(sec)
    port = free_port()
    endpoint = f"tls/127.0.0.1:{port}"
    path = write_team(base / "team", LabTeam(endpoint, tls=sec, lockstep=False))
    procs = Processes(base / "logs")

    async def scenario() -> Watch:
        procs.spawn("router", [PY, "-m", "lab.cli", "router", "--listen", endpoint, "--tls", str(sec)])
        await listening(port, 30)
        lab = Bus(BusConfig(mode="client", connect=(endpoint,), tls=str(sec)), identity="lab")
        await lab.open()
        try:
            watch = Watch(lab.subscribe(KEYS.perception("*")), lab.subscribe(KEYS.command("*")))
            procs.start({"robotd.1": daemon_commands(path, ("1",), fieldsim=False)["robotd.1"],
                         "bridge": bridge(path, "--robot", "1")})
            await watch.until(lambda: len(watch.answered["1"]) >= 30, 40, procs)
            procs.kill("bridge", signal.SIGTERM)
            return watch
        finally:
            await lab.close()

    try:
        watch = asyncio.run(scenario())
    finally:
        codes = procs.stop()
    log = procs.log_tail("bridge", 200)
    assert codes["bridge"] == 0 and "Traceback" not in log, log
    assert all(c == 0 for c in codes.values()), procs.explain(codes)
    assert watch.seen["1"] and not watch.seen["2"]
    assert {c.frame for c in watch.answered["1"]} <= {p.frame for p in watch.seen["1"]}
    commands = int(re.findall(r"robot_1=\d+ perceptions, (\d+) commands, 0 rejected", log)[0])
    assert commands >= 30, log
