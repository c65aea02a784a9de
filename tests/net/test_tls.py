"""``casecoord security init``: a CA, a certificate per daemon and the router's access control. A team over
mutual TLS plays cases; a robot's publication under another robot's key is dropped by the router; a node with
a certificate from another CA does not get in."""

from __future__ import annotations

import asyncio
import os
import stat
import sys
from pathlib import Path

import pytest
from cryptography import x509
from cryptography.hazmat.primitives.asymmetric import ec

from casecoord.config.network import BusConfig
from casecoord.net.bus import Bus, Keys, Unreachable
from casecoord.net.team import load_team
from casecoord.protocol.messages import Status
from lab.launch.processes import Processes
from lab.launch.teamfile import LabTeam, daemon_commands, write_team
from lab.ops.security import init
from tests.support import free_port, listening, next_message, short_dir

KEYS = Keys("blue")
pytestmark = pytest.mark.timeout(180)


def test_security_init_writes_a_ca_certificates_and_access_control(tmp_path: Path) -> None:
    written = init(tmp_path / "sec", robots=["1", "2", "7"])
    ca = x509.load_pem_x509_certificate(written["ca"].read_bytes())
    for name in ("robot-1", "robot-2", "robot-7", "retriever", "fieldsim", "router", "lab"):
        cert = x509.load_pem_x509_certificate(written[name].read_bytes())
        assert cert.subject.get_attributes_for_oid(x509.oid.NameOID.COMMON_NAME)[0].value == name
        ca.public_key().verify(cert.signature, cert.tbs_certificate_bytes, ec.ECDSA(cert.signature_hash_algorithm))
        key = tmp_path / "sec" / f"{name}.key"
        assert stat.S_IMODE(os.stat(key).st_mode) == 0o600
    acl = (tmp_path / "sec" / "acl.json5").read_text()
    assert '"default_permission": "deny"' in acl and "casecoord/blue/team/7" in acl


def test_a_team_over_mutual_tls_and_nobody_publishes_as_another(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    sec = base / "sec"
    init(sec)
    init(base / "other")  # another team's CA
    port = free_port()
    endpoint = f"tls/127.0.0.1:{port}"
    path = write_team(base / "team", LabTeam(endpoint, tls=sec))
    key = load_team(path).key
    infra, procs = Processes(base / "logs"), Processes(base / "logs")

    def client(identity: str, tls: Path = sec, connect_timeout: float = 10.0) -> Bus:
        return Bus(BusConfig(mode="client", connect=(endpoint,), tls=str(tls), connect_timeout=connect_timeout),
                   identity=identity)

    async def scenario() -> tuple[list, list]:
        infra.spawn("router", [sys.executable, "-m", "lab.cli", "router", "--listen", endpoint, "--tls", str(sec)])
        await listening(port, 30)
        lab, robot2 = client("lab"), client("robot-2")
        await lab.open()
        await robot2.open()
        try:
            assert await lab.wait_connected(10) and await robot2.wait_connected(10)
            coord = lab.subscribe(KEYS.coord("c", "*"))
            procs.start(daemon_commands(path, ("1", "2")))
            await next_message(coord, lambda m: isinstance(m, Status) and m.phase == "executing", 120, key)
            seen = lab.subscribe(KEYS.team_state("*"), maxlen=100_000)  # a busy team: room for everything
            for k in (KEYS.coord("1", "c"), KEYS.command("1"), KEYS.control):
                lab.subscribe(k, inbox=seen)
            tokens = lab.watch(KEYS.alive("robot", "*"))
            await asyncio.sleep(0.5)
            tokens.drain()
            robot2.token(KEYS.alive("robot", "9"))  # not its own: refused too
            for i in range(5):  # robot 2's certificate, robot 1's keys
                for k in (KEYS.team_state("1"), KEYS.coord("1", "c"), KEYS.command("1"), KEYS.control):
                    robot2.put(k, b"forged by robot-2 %d" % i)
                robot2.put(KEYS.team_state("2"), b"own by robot-2 %d" % i)
                await asyncio.sleep(0.05)
            await asyncio.sleep(1.0)
            got = [(k, d) for k, d in seen.drain() if d.startswith((b"forged", b"own"))]
            return got, tokens.drain()
        finally:
            await lab.close()
            await robot2.close()

    async def outsider() -> bool:
        bus = client("robot-1", base / "other", 3.0)  # a robot-1 certificate, but not from our CA
        try:
            await bus.open()
        except Unreachable:
            return False  # the router never let it in
        try:
            return await bus.wait_connected(3)
        finally:
            await bus.close()

    try:
        got, tokens = asyncio.run(scenario())
        let_in = asyncio.run(outsider())
        assert not procs.failed()
    finally:
        codes = procs.stop()
        infra.stop()
    assert {k for k, _ in got} == {KEYS.team_state("2")}, got  # its own key only
    assert len(got) >= 3  # its own get through (a busy router may drop one: best effort, like any put)
    assert tokens == [], tokens
    assert not let_in, "a certificate from another CA was let in"
    assert all(c == 0 for c in codes.values()), procs.explain(codes)
