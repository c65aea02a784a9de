"""Daemons start in any order: started before their router (or rendezvous peer) they wait for it, join once it
is up, and the team plays; without it they give up after ``[bus] connect_timeout`` with exit 3 and one line.
A malformed endpoint is a config error (exit 2). ``casecoord up`` with a TLS team, with and without its own
router; ``fieldsim --minutes`` exits 0 at the game's end; ``casecoord up --no-fieldsim`` shows what perceptions
a real field sends.

Every test has a timeout, and its children are stopped (SIGTERM, then SIGKILL) in a ``finally``."""

from __future__ import annotations

import asyncio
import contextlib
import math
import os
import re
import signal
import socket
import subprocess
import sys
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import tomli_w
from pydantic import ValidationError

from casecoord.config.args import endpoint_problem
from casecoord.config.network import BusConfig
from casecoord.domain.percepts import Perception, encode_perception
from casecoord.net.bus import Bus, Keys
from casecoord.net.team import load_team
from lab.launch.processes import Processes, unix_endpoint
from lab.launch.router import Router
from lab.launch.teamfile import LabTeam, daemon_commands, write_team
from lab.ops.security import init
from tests.support import ROOT, free_port, listening, short_dir

KEYS = Keys("blue")
PY = sys.executable
EVERYONE = {"robot/1", "robot/2", "retriever/1", "fieldsim/field"}
PERCEIVED = re.compile(r"perceptions 1: [1-9][0-9]* ")  # the status line once robot 1's perceptions are counted
pytestmark = pytest.mark.timeout(180)


def lines_with(text: str, needle: str) -> list[str]:
    return [line for line in text.splitlines() if needle in line]


async def logged(procs: Processes, names: list[str], needle: str, timeout: float) -> None:
    """Until every named child's log has ``needle`` (failing early when one exited)."""

    def has(name: str) -> bool:
        log = procs.logs / f"{name}.log"
        return log.exists() and needle in log.read_text(errors="replace")

    end = time.monotonic() + timeout
    while not all(has(n) for n in names):
        assert not procs.failed(), procs.explain(procs.failed())
        assert time.monotonic() < end, {n: procs.log_tail(n, 5) for n in names}
        await asyncio.sleep(0.1)


@pytest.mark.parametrize("mode", ["client", "peer"])
def test_daemons_started_before_the_router_join_it_and_play(tmp_path: Path, mode: str) -> None:
    base = short_dir(tmp_path)
    endpoint = unix_endpoint(base)
    path = write_team(base / "team", LabTeam(endpoint, peer=mode == "peer", minutes=1.0, connect_timeout=60))
    key = load_team(path).key
    procs = Processes(base / "logs")
    procs.finite.add("fieldsim")  # it ends its game by itself
    names = ["fieldsim", "retrieverd", "robotd.1", "robotd.2"]
    waiting = "waiting for the router at" if mode == "client" else "waiting for a peer at"

    async def scenario() -> tuple[set[str], dict, dict]:
        procs.start(daemon_commands(path, ("1", "2")))
        await logged(procs, names, waiting, 60)  # every one of them is up before the router, and waits
        await asyncio.sleep(1.0)
        async with Router((endpoint,), "blue", mode="router" if mode == "client" else "peer", key=key) as router:
            info = router.bus.subscribe(KEYS.info("*", "*"))
            await router.wait_alive(EVERYONE, 60, procs)
            final = await router.wait_final(120, procs)  # the game was played to its end
            reports = await router.collect({"robot/1", "robot/2", "retriever/1"}, procs=procs)
            # each daemon republishes its info every second; a fast machine plays the minute in less
            seen = {"/".join(k.split("/")[-2:]) for k, _ in info.drain()}
            end = time.monotonic() + 5.0
            while not seen >= EVERYONE and time.monotonic() < end:
                seen |= {"/".join(k.split("/")[-2:]) for k, _ in await info.get(timeout=0.5)}
            return seen, final, reports

    try:
        seen, final, reports = asyncio.run(scenario())
    finally:
        codes = procs.stop()
    assert seen == EVERYONE  # their info records
    assert final["t"] == pytest.approx(60.0, abs=0.1) and final["skipped"] == 0, final
    assert len(reports["retriever/1"]["records"]) >= 1, reports["retriever/1"]  # cases started
    assert all(reports[f"robot/{r}"]["frames"] > 0 for r in ("1", "2"))
    assert all(c == 0 for c in codes.values()), procs.explain(codes)
    for n in names:
        log = (procs.logs / f"{n}.log").read_text()
        assert len(lines_with(log, " info: up role=")) == 1 and "Traceback" not in log, log


def run(cmd: list[str], timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def client_commands(path: Path) -> dict[str, list[str]]:
    """Everything that joins a team as a client: the daemons, the intruder, the launcher without its router."""
    return {**daemon_commands(path, ("1",)),
            "intrude": [PY, "-m", "lab.cli", "intrude", "--config", str(path)],
            "up --no-router": [PY, "-m", "lab.cli", "up", "--config", str(path), "--no-router",
                               "--logs", str(path.parent / "logs")]}


@pytest.mark.parametrize("who", ["fieldsim", "retrieverd", "robotd.1", "intrude", "up --no-router"])
def test_without_its_router_each_gives_up_after_connect_timeout_with_exit_3(tmp_path: Path, who: str) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"  # nobody listens there
    path = write_team(tmp_path / "team", LabTeam(endpoint, connect_timeout=1.5))
    r = run(client_commands(path)[who])
    assert r.returncode == 3, r.stdout + r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    assert lines_with(r.stderr, f"waiting for the router at {endpoint}: attempt 1,"), r.stderr
    reason = lines_with(r.stderr, "cannot join the Zenoh network")
    assert len(reason) == 1 and f"no answer from the router at {endpoint} within 1.5 s" in reason[0], r.stderr
    assert len(lines_with(r.stderr, "waiting for the router")) <= 2, r.stderr  # not a line per attempt


def test_a_peer_without_its_rendezvous_gives_up_with_exit_3(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    endpoint = unix_endpoint(base)
    path = write_team(base / "team", LabTeam(endpoint, peer=True, connect_timeout=1.5))
    r = run(daemon_commands(path, ("1",))["robotd.1"])
    assert r.returncode == 3 and "Traceback" not in r.stderr, r.stderr
    reason = lines_with(r.stderr, "cannot join the Zenoh network")
    assert len(reason) == 1 and f"no link to a peer at {endpoint} within 1.5 s" in reason[0], r.stderr


def test_sigterm_while_waiting_for_the_router_exits_0(tmp_path: Path) -> None:
    path = write_team(tmp_path / "team", LabTeam(f"tcp/127.0.0.1:{free_port()}", connect_timeout=60))
    p = subprocess.Popen(daemon_commands(path, ("1",))["robotd.1"], stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        lines = []
        for line in p.stderr:  # once it waits
            lines.append(line)
            if "waiting for the router" in line:
                break
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=30)
    finally:
        p.kill()
    assert p.returncode == 0, "".join(lines) + err
    assert "stopped while waiting for the router" in err and "Traceback" not in err, err


@pytest.mark.parametrize("endpoint, problem", [
    ("tcp/nohost", "tcp needs HOST:PORT"),
    ("tpc/127.0.0.1:7447", "unknown protocol 'tpc'"),
    ("tcp/127.0.0.1:0", "port 0 is not one to connect to"),
])
def test_a_malformed_endpoint_is_a_config_error(tmp_path: Path, endpoint: str, problem: str) -> None:
    path = write_team(tmp_path / "team", LabTeam("tcp/127.0.0.1:7447"))
    path.write_text(path.read_text().replace('"tcp/127.0.0.1:7447"', f'"{endpoint}"'))
    with ThreadPoolExecutor() as pool:  # each starts, reads its config and exits: all at once
        results = dict(zip(commands := client_commands(path), pool.map(run, commands.values()), strict=True))
    for who, r in results.items():
        assert r.returncode == 2, (who, r.stdout + r.stderr)
        assert "Traceback" not in r.stderr, (who, r.stderr)
        assert f"bus.connect: endpoint '{endpoint}': {problem}" in r.stderr, (who, r.stderr)


def test_the_router_refuses_a_bad_endpoint_and_exits_3_when_it_cannot_listen() -> None:
    r = run([PY, "-m", "lab.cli", "router", "--listen", "tcp/nohost"])
    assert r.returncode == 2 and "argument --listen: 'tcp/nohost': tcp needs HOST:PORT" in r.stderr \
        and "Traceback" not in r.stderr, r.stderr
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = run([PY, "-m", "lab.cli", "router", "--listen", f"tcp/127.0.0.1:{port}"])
    assert r.returncode == 3 and "Traceback" not in r.stderr, r.stderr
    reason = lines_with(r.stderr, "cannot join the Zenoh network")
    assert len(reason) == 1 and "Address already in use" in reason[0], r.stderr


def test_a_client_without_connect_endpoints_is_a_config_error(tmp_path: Path) -> None:
    path = write_team(tmp_path / "team", LabTeam("tcp/127.0.0.1:7447"))
    table = tomllib.loads(path.read_text())
    table["bus"]["connect"] = []
    path.write_text(tomli_w.dumps(table))
    r = run(daemon_commands(path, ("1",))["robotd.1"])
    assert r.returncode == 2 and "bus.connect: a client needs the router's endpoint" in r.stderr, r.stderr


def test_a_tls_client_without_its_certificate_is_a_config_error(tmp_path: Path) -> None:
    sec = tmp_path / "sec"
    init(sec)
    (sec / "robot-1.key").unlink()
    path = write_team(tmp_path / "team", LabTeam(f"tls/127.0.0.1:{free_port()}", tls=sec))
    r = run(daemon_commands(path, ("1",))["robotd.1"])
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert f"bus.tls: no {sec}/robot-1.key" in r.stderr, r.stderr
    r = run([PY, "-m", "lab.cli", "intrude", "--config", str(path)])
    assert r.returncode == 2 and "--identity NAME" in r.stderr, r.stderr


def up(path: Path, logs: Path, *extra: str) -> subprocess.CompletedProcess:
    return run([PY, "-m", "lab.cli", "up", "--config", str(path), "--lockstep", "--minutes", "0.25", "--logs",
                str(logs), *extra], timeout=120)


def test_up_with_a_tls_team_and_its_own_router(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    init(base / "sec")
    path = write_team(base / "team", LabTeam(f"tls/127.0.0.1:{free_port()}", tls=base / "sec"))
    r = up(path, base / "logs")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "finished: 15.0 s simulated" in r.stdout
    assert "stopped: fieldsim 0, retrieverd 0, robotd.1 0, robotd.2 0" in r.stdout, r.stdout


def test_up_with_a_tls_team_joins_a_tls_router_started_after_it(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    sec = base / "sec"
    init(sec)
    port = free_port()
    endpoint = f"tls/127.0.0.1:{port}"
    path = write_team(base / "team", LabTeam(endpoint, tls=sec, connect_timeout=60))
    infra = Processes(base / "infra")
    launcher = subprocess.Popen([PY, "-m", "lab.cli", "up", "--config", str(path), "--no-router", "--lockstep",
                                 "--minutes", "0.25", "--logs", str(base / "logs")],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        first = launcher.stderr.readline()  # the launcher waits for the router
        infra.spawn("router", [PY, "-m", "lab.cli", "router", "--listen", endpoint, "--tls", str(sec)])
        asyncio.run(listening(port, 30))
        out, err = launcher.communicate(timeout=120)
    finally:
        launcher.kill()
        codes = infra.stop()
    assert f"casecoord up: waiting for the router at {endpoint}" in first, first
    assert launcher.returncode == 0, out + err
    assert "finished: 15.0 s simulated" in out, out
    assert "stopped: fieldsim 0, retrieverd 0, robotd.1 0, robotd.2 0" in out, out
    assert codes == {"router": 0}, infra.explain(codes)


def test_fieldsim_exits_0_once_its_game_is_over(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    endpoint = unix_endpoint(base)
    path = write_team(base / "team", LabTeam(endpoint))
    key = load_team(path).key
    procs = Processes(base / "logs")
    procs.finite.add("fieldsim")

    async def scenario() -> tuple[dict, int, dict]:
        async with Router((endpoint,), "blue", key=key) as router:
            procs.start(daemon_commands(path, ("1", "2"), fieldsim_args=("--lockstep", "--minutes", "0.25")))
            final = await router.wait_final(120, procs)
            rc = await asyncio.to_thread(procs.procs["fieldsim"].wait, 30)
            # the team plays on without the field (nothing to perceive): still there, still answering
            reports = await router.collect({"robot/1", "robot/2", "retriever/1"}, procs=procs)
            return final, rc, reports

    try:
        final, rc, reports = asyncio.run(scenario())
    finally:
        codes = procs.stop()
    assert final["final"] and final["t"] == pytest.approx(15.0, abs=0.1), final
    assert rc == 0, procs.log_tail("fieldsim")
    log = procs.log_tail("fieldsim", 400)
    assert "info: finished" in log and "info: stopped" in log, log
    assert all(r["frames"] > 0 for r in reports.values())
    assert all(c == 0 for c in codes.values()), procs.explain(codes)


def test_up_no_fieldsim_says_it_waits_for_a_real_field_and_shows_what_arrives(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    endpoint = unix_endpoint(base)
    path = write_team(base / "team", LabTeam(endpoint))

    async def scenario() -> tuple[int, str, str, set[str]]:
        launcher = await asyncio.create_subprocess_exec(
            PY, "-m", "lab.cli", "up", "--config", str(path), "--no-fieldsim", "--logs", str(base / "logs"),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
        out: list[str] = []
        field = Bus(BusConfig(mode="client", connect=(endpoint,), connect_timeout=60))  # a stand-in real field
        alive: set[str] = set()
        answered: set[str] = set()
        try:
            await field.open()  # once the launcher's router is up
            tokens = field.watch(KEYS.alive("*", "*"))
            commands = field.subscribe(KEYS.command("*"))
            frame = 0
            end = time.monotonic() + 60
            while time.monotonic() < end:  # robot 1 perceives, robot 2 does not
                p = Perception("1", frame / 30, frame, -3000.0, 0.0, 0.0, None, False, math.inf, False)
                field.put(KEYS.perception("1"), encode_perception(p))
                frame += 1
                with contextlib.suppress(TimeoutError):
                    line = await asyncio.wait_for(launcher.stdout.readline(), 1 / 30)
                    if not line:  # the launcher ended
                        break
                    out.append(line.decode())
                for k, change in tokens.drain():
                    (alive.add if change == b"+" else alive.discard)("/".join(k.split("/")[-2:]))
                answered |= {k.rsplit("/", 1)[-1] for k, _ in commands.drain()}
                shown = any(PERCEIVED.search(line) for line in out)
                if shown and "1" in answered and {"robot/1", "robot/2", "retriever/1"} <= alive:
                    break
        finally:
            await field.close()
            with contextlib.suppress(ProcessLookupError):
                launcher.send_signal(signal.SIGINT)
            rest, err = await asyncio.wait_for(launcher.communicate(), 60)
        return launcher.returncode, "".join(out) + rest.decode(), err.decode(), answered

    code, out, err, answered = asyncio.run(scenario())
    assert code == 0, out + err
    assert answered == {"1"}  # robot 1 commands the real field, robot 2 has nothing to answer
    said = lines_with(out, "waiting for perceptions from a real field")
    assert len(said) == 1, out
    assert "casecoord/blue/perception/<id> for robots 1, 2" in said[0] and "casecoord/blue/command/<id>" in said[0]
    assert len(lines_with(out, "the first perception from robot 1 came")) == 1, out
    assert not lines_with(out, "the first perception from robot 2"), out
    status = [line for line in out.splitlines() if PERCEIVED.search(line)]
    assert status and "2: none yet" in status[-1], out  # robot 1's perceptions counted, robot 2 has none
    assert "stopped: retrieverd 0, robotd.1 0, robotd.2 0" in out, out


def test_up_no_fieldsim_refuses_minutes(tmp_path: Path) -> None:
    path = write_team(tmp_path / "team", LabTeam("tcp/127.0.0.1:7447"))
    r = run([PY, "-m", "lab.cli", "up", "--config", str(path), "--no-fieldsim", "--minutes", "1"])
    assert r.returncode == 2 and "--minutes" in r.stderr and "Traceback" not in r.stderr, r.stderr


@pytest.mark.parametrize("endpoint, listen, problem", [
    ("tcp/192.168.1.10:7447", False, None),
    ("tcp/router.local:7447?iface=eth0", False, None),
    ("tls/[::1]:7447", False, None),
    ("tcp/0.0.0.0:0", True, None),
    ("unixsock-stream//tmp/r.sock", False, None),
    ("tcp/nohost", False, "tcp needs HOST:PORT"),
    ("tcp/127.0.0.1:70000", False, "port 70000"),
    ("tcp/127.0.0.1:0", False, "port 0 is not one to connect to"),
    ("udp/:7447", False, "udp needs HOST:PORT"),
    ("tcp127.0.0.1:7447", False, "not PROTOCOL/ADDRESS"),
    ("unixsock-stream/", False, "not PROTOCOL/ADDRESS"),
    ("http/127.0.0.1:80", False, "unknown protocol 'http'"),
])
def test_endpoints_are_checked(endpoint: str, listen: bool, problem: str | None) -> None:
    got = endpoint_problem(endpoint, listen)
    assert (got is None) if problem is None else (got is not None and problem in got), got


@pytest.mark.parametrize("value", [0, -1, math.inf, math.nan, 3601])
def test_connect_timeout_is_finite_and_positive(value: float) -> None:
    with pytest.raises(ValidationError, match="connect_timeout"):
        BusConfig(connect_timeout=value)
    assert BusConfig().connect_timeout == 10.0 and BusConfig(connect_timeout=0.5).connect_timeout == 0.5
