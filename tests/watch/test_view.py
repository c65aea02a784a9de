"""``casecoord view``: a lockstep team on a router, the view as a process, and Foxglove WebSocket clients
(the ``websockets`` library) that decode the scene with protobuf from the schema the server advertises. The
scene moves, resumes after fieldsim and the router restart, and a client that never reads slows nobody: the team's clock
advances and the view says that client's queue overflowed. Without fieldsim (a real field), the team states
alone make the scene."""

from __future__ import annotations

import asyncio
import base64
import json
import socket
import struct
import sys
import time
from pathlib import Path
from typing import Any

import foxglove.messages as fm
import pytest
import websockets
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from casecoord.config.field import FieldConfig
from casecoord.net.bus import Keys
from casecoord.protocol.messages import TeamState, encode
from lab.launch.processes import Processes
from lab.launch.teamfile import LabTeam, daemon_commands, write_team
from lab.watch import foxglove as fx
from lab.watch.scene import SceneRecorder, ZenohFeed
from tests.support import free_port, listening, short_dir

PY = sys.executable
SUBPROTOCOL = "foxglove.sdk.v1"
pytestmark = [pytest.mark.timeout(150), pytest.mark.daemons]


def decoder(channel: dict[str, Any]) -> Any:
    """The protobuf message class of an advertised channel (its schema: a base64 FileDescriptorSet)."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


class Client:
    """A Foxglove WebSocket client: the server's info, its channels, subscriptions, decoded messages."""

    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.info: dict[str, Any] = {}
        self.channels: dict[str, dict[str, Any]] = {}
        self.subs: dict[int, tuple[str, Any]] = {}

    @classmethod
    async def connect(cls, port: int, sock: socket.socket | None = None) -> Client:
        kw: dict[str, Any] = {"sock": sock} if sock is not None else {}
        ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], max_size=None,
                                      open_timeout=10, **kw)
        c = cls(ws)
        while "/status" not in c.channels or not c.info:
            c._control(json.loads(await asyncio.wait_for(ws.recv(), 10)))
        return c

    def _control(self, m: dict[str, Any]) -> None:
        if m["op"] == "serverInfo":
            self.info = m
        elif m["op"] == "advertise":
            self.channels.update({c["topic"]: c for c in m["channels"]})

    async def subscribe(self, *topics: str) -> None:
        subs = []
        for topic in topics:
            sid = len(self.subs) + 1
            ch = self.channels[topic]
            self.subs[sid] = (topic, decoder(ch) if ch["encoding"] == "protobuf" else None)
            subs.append({"id": sid, "channelId": ch["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    async def next(self, timeout: float = 10.0) -> tuple[str, int, Any]:
        """The next message frame (opcode 1: subscription id u32, time u64, payload), decoded."""
        while True:
            data = await asyncio.wait_for(self.ws.recv(), timeout)
            if isinstance(data, str):
                self._control(json.loads(data))
                continue
            assert data[0] == 0x01
            sid, ns = struct.unpack_from("<IQ", data, 1)
            topic, cls = self.subs[sid]
            payload = data[13:]
            return topic, ns, cls.FromString(payload) if cls is not None else json.loads(payload)

    async def scenes(self, n: int, after: float = -1.0, timeout: float = 30.0) -> list[Any]:
        """``n`` scene updates whose scene time is past ``after``."""
        out = []
        end = time.monotonic() + timeout
        while len(out) < n:
            assert time.monotonic() < end, f"only {len(out)} scenes after t={after}"
            topic, _, m = await self.next()
            if topic == "/scene" and scene_time(m) > after:
                out.append(m)
        return out

    async def status(self, timeout: float = 10.0) -> dict[str, Any]:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            topic, _, m = await self.next()
            if topic == "/status":
                return m
        raise AssertionError("no /status")


def scene_time(update: Any) -> float:
    ts = update.entities[0].timestamp
    return ts.seconds + ts.nanos / 1e9


def poses(update: Any) -> dict[str, tuple[float, float]]:
    """Robots and ball positions of a scene update, in metres."""
    out = {}
    for e in update.entities:
        if e.id.startswith("robot/"):
            p = e.cubes[0].pose.position
            out[e.id] = (round(p.x, 3), round(p.y, 3))
        elif e.id == "ball":
            p = e.spheres[0].pose.position
            out["ball"] = (round(p.x, 3), round(p.y, 3))
    return out


def moved(updates: list[Any]) -> set[str]:
    """What moved over these updates."""
    seen: dict[str, set[tuple[float, float]]] = {}
    for u in updates:
        for k, p in poses(u).items():
            seen.setdefault(k, set()).add(p)
    return {k for k, ps in seen.items() if len(ps) > 1}


def test_the_view_serves_a_lockstep_game_through_restarts_and_slow_clients(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    zport, wport = free_port(), free_port()
    endpoint = f"tcp/127.0.0.1:{zport}"
    path = write_team(base / "team", LabTeam(endpoint))
    procs = Processes(base / "logs")

    async def scenario() -> dict[str, Any]:
        procs.spawn("router", [PY, "-m", "lab.cli", "router", "--listen", endpoint])
        await listening(zport, 30)
        procs.start(daemon_commands(path, ("1", "2")))
        procs.spawn("view", [PY, "-m", "lab.cli", "view", "--config", str(path), "--port", str(wport),
                             "--queue", "8"])
        await listening(wport, 30)
        c = await Client.connect(wport)
        assert c.info["op"] == "serverInfo" and "team blue" in c.info["name"]
        scene = c.channels["/scene"]
        assert (scene["encoding"], scene["schemaEncoding"], scene["schemaName"]) == \
            ("protobuf", "protobuf", "foxglove.SceneUpdate")
        assert {"/scene/field", "/tf", "/log", "/executions", "/transitions"} <= set(c.channels)
        await c.subscribe("/scene", "/status", "/scene/field")
        playing = await c.scenes(30)
        assert {"robot/1", "robot/2", "ball"} <= moved(playing), [poses(u) for u in playing[-3:]]
        field = None
        while field is None:
            topic, _, m = await c.next()
            field = m if topic == "/scene/field" else None
        assert field.entities[0].id == "field" and len(field.entities[0].lines[0].points) > 100
        first = await c.status()
        assert first["source"] == "field" and first["seen"] == ["1", "2"] and first["dropped"] == 0

        before = scene_time(playing[-1])
        procs.kill("fieldsim", 15)  # SIGTERM: it stops cleanly; the team's clock starts again at 0
        procs.restart("fieldsim")
        resumed = await c.scenes(30, after=before + 0.5, timeout=60)
        assert {"robot/1", "robot/2"} <= moved(resumed) and all("ball" in poses(u) for u in resumed)
        s = await c.status()
        assert s["restarts"] >= 1 and s["t"] > before

        procs.kill("router", 15)  # every session loses its link; Zenoh clients reconnect by themselves
        procs.restart("router")
        await listening(zport, 30)
        again = await c.scenes(20, after=scene_time(resumed[-1]) + 0.5, timeout=60)
        assert {"robot/1", "robot/2"} <= moved(again)

        slow = socket.socket()
        slow.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)  # before connecting: a tiny window
        slow.connect(("127.0.0.1", wport))
        stalled = await Client.connect(wport, slow)
        await stalled.subscribe("/scene", "/scene/field", "/log", "/status")  # and never reads again
        start = (await c.status())["t"]
        seen, moved_at, cap = start, time.monotonic(), time.monotonic() + 240  # bounded by progress, not the wall
        while True:
            s = await c.status()
            if s["client_queue_overflows"] >= 1 and s["t"] >= start + 20:
                break
            if s["t"] > seen:
                seen, moved_at = s["t"], time.monotonic()
            assert time.monotonic() - moved_at < 30 and time.monotonic() < cap, (start, s, procs.log_tail("view", 10))
        fresh = await c.scenes(10, after=s["t"] - 1.0)  # the reading client is served on
        assert moved(fresh)
        await c.ws.close()
        stalled.ws.transport.abort()
        return s

    try:
        last = asyncio.run(scenario())
    finally:
        codes = procs.stop()
    assert last["clients"] >= 2 and last["bad"] == 0, last
    assert codes["view"] == 0, procs.explain(codes)
    log = (procs.logs / "view.log").read_text()
    assert f"view: ws://127.0.0.1:{wport} ({SUBPROTOCOL}), team blue" in log
    assert "view: stopped;" in log and "Traceback" not in log


def test_without_fieldsim_the_team_states_make_the_scene() -> None:
    config = FieldConfig()
    rec = SceneRecorder("blue", "team blue", [("1", "own"), ("2", "own")], None, config, limit=100)
    keys = Keys("blue")
    feed = ZenohFeed(rec, keys, None, "1")
    for k in range(10):
        t = 100.0 + k * 0.5
        feed.take(keys.team_state("1"), encode(TeamState("1", k, t, -1000.0 + 50 * k, 0.0, 0.5, (200.0 * k, 100.0),
                                                         0.0, "WAIT_INFO", 0)))
        feed.take(keys.team_state("2"), encode(TeamState("2", k, t, 800.0, -300.0 - 20 * k, -1.0, None, 0.0,
                                                         "ADAPT" if k > 4 else "WAIT_INFO", 0)))
    feed.take(keys.team_state("2"), b"\x00not a message")
    feed.take(keys.clock, b"{not json")
    assert feed.source == "team" and sum(feed.bad.values()) == 2
    schema = fm.SceneUpdate.get_schema()
    update = decoder({"schema": base64.b64encode(schema.data), "schemaName": schema.name}).FromString(
        fx.scene_update(rec.now(), config.field).encode())
    p = poses(update)
    assert p["robot/1"] == (-0.55, 0.0) and p["robot/2"] == (0.8, -0.48) and p["ball"] == (1.8, 0.1)
    labels = {e.id: e.texts[0].text for e in update.entities if e.id.startswith("robot/")}
    assert labels == {"robot/1": "1 · WAIT_INFO", "robot/2": "2 · ADAPT"}
    assert [s[1:4] for s in rec.states] == [["1", "", "WAIT_INFO"], ["2", "", "WAIT_INFO"],
                                            ["2", "WAIT_INFO", "ADAPT"]]


def test_a_bad_address_is_refused_before_joining_the_team() -> None:
    import subprocess

    cmd = [sys.executable, "-m", "lab.cli", "view"]
    r = subprocess.run([*cmd, "--host", "no-such-host.invalid"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "not an address or a name this host resolves" in r.stderr and len(r.stderr.splitlines()) == 1
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        r = subprocess.run([*cmd, "--port", str(port)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 3 and "cannot listen there (Address already in use)" in r.stderr
