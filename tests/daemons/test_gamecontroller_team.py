"""A running team follows the GameController (docs/gamecontroller.md): robotd, retrieverd and fieldsim as
processes in real time, GameController packets built field by field from RoboCupGameControlData.h's layout (not
with casecoord's encoder) sent over loopback to the robots' listen port. The team stands in INITIAL, plays in
PLAYING, a penalised robot leaves its case (``penalized``) and is never assigned, then plays again once
unpenalised; the robots' return packets decode with the header's layout; fuzzed datagrams change nothing."""

from __future__ import annotations

import asyncio
import json
import random
import socket
import struct
import time
from pathlib import Path

import pytest

from casecoord.net.bus import Keys
from casecoord.net.transport import decode_signed
from casecoord.protocol.messages import Assign
from lab.launch.router import Router
from lab.launch.teamfile import daemon_commands
from tests.support import a_team
from tests.support.gcpacket import packet

KEYS = Keys("blue")
ROBOTS = ("1", "2")
TEAM_NUMBER = 5
INITIAL, READY, SET, PLAYING = 0, 1, 2, 3
PLAYER_PUSHING = 2
SPEED = 3  # field seconds per wall second
pytestmark = pytest.mark.timeout(240)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Referee:
    """Sends the current packet ten times a second from one socket, and reads what comes back to its return
    port (the robots answer to the sender's address)."""

    def __init__(self, to: int, returns: socket.socket) -> None:
        self.to, self.returns = to, returns
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.state, self.penalties, self.number = INITIAL, {}, 0
        self.received: list[bytes] = []

    async def run(self) -> None:
        while True:
            self.number = (self.number + 1) % 256
            b = packet(state=self.state, number=self.number, ours=TEAM_NUMBER, kicking=TEAM_NUMBER,
                       penalties=self.penalties)
            self.sock.sendto(bytes(b), ("127.0.0.1", self.to))
            try:
                while True:
                    self.received.append(self.returns.recv(64))
            except BlockingIOError:
                pass
            await asyncio.sleep(0.1)

    async def fuzz(self, n: int, seed: int) -> None:
        """``n`` hostile datagrams, ten at a time (a burst larger than the socket's buffer would be dropped by the
        kernel, not by the robots): random bytes, a bit flipped, truncated, another team's."""
        rng = random.Random(seed)
        good = bytes(packet(state=self.state, ours=TEAM_NUMBER))
        for k in range(n):
            kind = k % 4
            if kind == 0:
                data = rng.randbytes(rng.randrange(0, 200))
            elif kind == 1:  # one byte of a good packet flipped
                b = bytearray(good)
                b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
                data = bytes(b)
            elif kind == 2:
                data = good[:rng.randrange(len(good))]
            else:  # another team's game
                data = bytes(packet(state=PLAYING, ours=77, theirs=78))
            self.sock.sendto(data, ("127.0.0.1", self.to))
            if k % 10 == 9:
                await asyncio.sleep(0.02)


def decode_return(data: bytes) -> dict:
    """RoboCupGameControlReturnData, by its layout: header[4], version, playerNum, teamNum, fallen (uint8), pose[3],
    ballAge, ball[2] (float)."""
    assert len(data) == 32
    fields = struct.unpack("<3f", data[8:20]), struct.unpack("<f", data[20:24])[0], struct.unpack("<2f", data[24:32])
    return {"header": data[0:4], "version": data[4], "player": data[5], "team": data[6], "fallen": data[7],
            "pose": fields[0], "ball_age": fields[1], "ball": fields[2]}


def test_the_team_follows_the_gamecontroller_and_a_penalised_robot_leaves_and_rejoins(tmp_path: Path) -> None:
    port = free_udp_port()
    returns = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    returns.bind(("127.0.0.1", 0))
    returns.setblocking(False)
    gc = {"enabled": True, "listen": f"127.0.0.1:{port}", "team_number": TEAM_NUMBER,
          "return_port": returns.getsockname()[1]}
    _, endpoint, path, key, procs = a_team(tmp_path, robots=ROBOTS, lockstep=False, gamecontroller=gc)
    referee = Referee(port, returns)

    async def reports(router: Router) -> dict:
        return await router.collect({"robot/1", "robot/2", "retriever/1"}, 20.0)

    async def until(router: Router, check, timeout: float) -> dict:
        end = time.monotonic() + timeout
        got: dict = {}
        while time.monotonic() < end:
            got = await reports(router)
            if check(got):
                return got
            await asyncio.sleep(0.3)
        raise AssertionError(f"not within {timeout} s: {got}")

    async def scenario() -> dict:
        out: dict = {}
        async with Router((endpoint,), "blue", key=key) as router:
            coord = router.bus.subscribe(KEYS.coord("c", "*"))
            field = router.bus.subscribe(KEYS.field)
            # the field three times faster than the wall's clock: the GameController's packets keep wall time
            procs.start(daemon_commands(path, ROBOTS, fieldsim_args=("--realtime", "--speed", str(SPEED))))
            sender = asyncio.create_task(referee.run())
            try:
                got = await until(router, lambda r: all(r[f"robot/{i}"]["game_state"] == "INITIAL" for i in ROBOTS)
                                  and r["retriever/1"]["game"] is not None, 60)
                out["initial"] = got
                await asyncio.sleep(3.0 / SPEED)  # 3 s of play
                out["assigned_in_initial"] = [m for k, d in coord.drain()
                                              if isinstance(m := decode_signed(key, k, d), Assign)]
                referee.state = PLAYING
                deadline = time.monotonic() + 90
                first = None
                while first is None and time.monotonic() < deadline:  # a case for robot 2
                    for k, d in await coord.get(timeout=0.2):
                        m = decode_signed(key, k, d)
                        if isinstance(m, Assign) and "2" in m.robots:
                            first = m
                assert first is not None, "no case for robot 2 within 90 s of PLAYING"
                await asyncio.sleep(0.3)
                referee.penalties = {2: (PLAYER_PUSHING, 45)}
                out["penalised"] = await until(router, lambda r: r["robot/2"]["penalized"]
                                               and r["robot/2"]["execution"] is None, 20)
                coord.drain()
                field.drain()
                await asyncio.sleep(6.0 / SPEED)  # 6 s of play: the team plays on without it
                out["field_while_penalised"] = [json.loads(d) for _, d in field.drain()]
                out["assigned_while_penalised"] = [m for k, d in coord.drain()
                                                   if isinstance(m := decode_signed(key, k, d), Assign)]
                await referee.fuzz(400, seed=3)
                await asyncio.sleep(1.0)
                out["fuzzed"] = await reports(router)
                referee.penalties = {}
                out["unpenalised"] = await until(router, lambda r: not r["robot/2"]["penalized"]
                                                 and r["robot/2"]["game_state"] == "PLAYING", 20)
                again = None
                deadline = time.monotonic() + 90
                while again is None and time.monotonic() < deadline:
                    for k, d in await coord.get(timeout=0.2):
                        m = decode_signed(key, k, d)
                        if isinstance(m, Assign) and "2" in m.robots:
                            again = m
                out["again"], out["first"] = again, first
                out["end"] = await reports(router)
            finally:
                sender.cancel()
        return out

    try:
        got = asyncio.run(scenario())
    finally:
        codes = procs.stop()
        returns.close()
    assert all(c == 0 for c in codes.values()), procs.explain(codes)
    # INITIAL: everyone stands, nobody is assigned; both robots follow (one hears the unicast, the other its team)
    initial = got["initial"]
    assert initial["retriever/1"]["game"]["state"] == "INITIAL"
    assert not got["assigned_in_initial"]
    heard = [initial[f"robot/{r}"]["gamecontroller"]["packets"] for r in ROBOTS]
    assert sum(heard) > 0
    # the penalised robot left its case with the reason penalized, and nobody assigned it meanwhile
    r2 = got["penalised"]["robot/2"]
    assert r2["game_state"] == "PENALIZED"
    ended = [o for o in r2["outcomes"] if o[0] == got["first"].exec_id]
    assert ended and ended[0][2] in ("penalized", "success"), r2["outcomes"]
    assert not any("2" in m.robots for m in got["assigned_while_penalised"])
    # fieldsim took it off the field: beside the touchline, every true state of those 6 s
    ys = [r[2] for f in got["field_while_penalised"] for r in f["robots"] if r[0] == "2"]
    assert ys and all(abs(y) > 1800 for y in ys), ys[:5]
    # fuzzed packets were counted and ignored: nothing changed, nobody crashed
    fuzzed = got["fuzzed"]
    rejected = sum(sum(fuzzed[f"robot/{r}"]["gamecontroller"]["rejected"].values()) for r in ROBOTS)
    assert rejected >= 290, [fuzzed[f"robot/{r}"]["gamecontroller"]["rejected"] for r in ROBOTS]
    assert fuzzed["robot/2"]["penalized"] and fuzzed["robot/1"]["game_state"] == "PLAYING"
    assert all(fuzzed[f"robot/{r}"]["step_failures"] == 0 for r in ROBOTS)
    # unpenalised, it plays cases again
    assert got["again"] is not None, "robot 2 was not assigned again within 90 s of its return"
    # return packets: each robot's, with its player and team number, decoded by the header's layout
    decoded = [decode_return(d) for d in referee.received]
    assert {d["player"] for d in decoded} == {1, 2}
    for d in decoded:
        assert d["header"] == b"RGrt" and d["version"] == 4 and d["team"] == TEAM_NUMBER and d["fallen"] == 0
        assert abs(d["pose"][0]) < 4000 and abs(d["pose"][1]) < 3000
    assert any(d["ball_age"] >= 0 for d in decoded)
