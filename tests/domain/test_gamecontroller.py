"""The GameController's packets, built byte by byte from the layout of RoboCupGameControlData.h (struct version
18, return version 4), never with casecoord's own encoder: offsets as the C structs lay them out, little-endian,
no padding."""

from __future__ import annotations

import random
import struct
from collections import Counter

import pytest

from casecoord.domain import gamecontroller as gc
from tests.support.gcpacket import packet


def test_sizes_are_the_c_structs():
    assert gc.DATA_SIZE == 118 and gc.RETURN_SIZE == 32
    assert (gc.DATA_PORT, gc.RETURN_PORT, gc.VERSION, gc.RETURN_VERSION) == (3838, 3939, 18, 4)


def test_a_packet_built_from_the_layout_decodes_field_by_field():
    p = gc.decode(bytes(packet(penalties={2: (5, 27)})))
    assert (p.packet_number, p.players_per_team, p.competition_phase, p.state_name, p.set_play_name) == \
        (7, 7, 1, "PLAYING", "NONE")
    assert (p.first_half, p.kicking_team, p.secs_remaining, p.secondary_time) == (1, 1, 431, -3)
    ours = p.team(1)
    assert ours is not None and (ours.score, ours.message_budget, ours.goalkeeper) == (2, 1187, 1)
    assert ours.player(2) == gc.RobotInfo(5, 27) and ours.player(2).penalty_name == "ILLEGAL_POSITION"
    assert not ours.player(1).penalized and ours.player(2).penalized
    assert p.opponent(1) is not None and p.opponent(1).team_number == 42 and p.opponent(1).score == 1
    assert p.team(9) is None and p.opponent(9) is None
    assert gc.decode(p.encode()) == p and p.encode() == bytes(packet(penalties={2: (5, 27)}))


@pytest.mark.parametrize("state,name", list(enumerate(gc.STATES)))
def test_every_game_state(state, name):
    assert gc.decode(bytes(packet(state=state))).state_name == name


@pytest.mark.parametrize("set_play,name", list(enumerate(gc.SET_PLAYS)))
def test_every_set_play(set_play, name):
    assert gc.decode(bytes(packet(set_play=set_play))).set_play_name == name


@pytest.mark.parametrize("mangle,reason", [
    (lambda b: b[:117], "size"),
    (lambda b: b + b"\0", "size"),
    (lambda b: b"RGmf" + b[4:], "header"),
    (lambda b: b[:4] + bytes([15]) + b[5:], "version"),
    (lambda b: b[:10] + bytes([6]) + b[11:], "state"),
    (lambda b: b[:11] + bytes([9]) + b[12:], "set play"),
    (lambda b: b[:9] + bytes([4]) + b[10:], "game phase"),
    (lambda b: b"", "size"),
    (lambda b: b"RG", "size"),
])
def test_bad_packets_say_why(mangle, reason):
    with pytest.raises(gc.PacketError, match=rf"^{reason}$"):
        gc.decode(bytes(mangle(bytes(packet()))))


def test_any_bytes_decode_or_say_why():
    """Whatever the bytes, a packet or a PacketError: nothing else is raised."""
    rng = random.Random(5)
    good = bytes(packet())
    reasons: Counter[str] = Counter()
    for _ in range(5000):
        kind = rng.randrange(3)
        if kind == 0:
            data = rng.randbytes(rng.randrange(0, 200))
        elif kind == 1:
            b = bytearray(good)
            for _ in range(rng.randint(1, 6)):
                b[rng.randrange(len(b))] = rng.randrange(256)
            data = bytes(b)
        else:
            data = good[:rng.randrange(len(good) + 1)]
        try:
            gc.decode(data)
            reasons["decoded"] += 1
        except gc.PacketError as exc:
            reasons[str(exc)] += 1
    assert {"decoded", "size", "header", "version"} <= set(reasons), reasons


def test_a_return_packet_has_the_layout_of_the_c_struct():
    r = gc.ReturnData(player_num=2, team_num=1, fallen=True, pose=(-1500.0, 250.5, 1.25), ball_age=0.5,
                      ball=(320.0, -40.0))
    b = r.encode()
    assert len(b) == 32 and b[:4] == b"RGrt" and (b[4], b[5], b[6], b[7]) == (4, 2, 1, 1)
    assert struct.unpack_from("<3f", b, 8) == (-1500.0, 250.5, 1.25)
    assert struct.unpack_from("<f", b, 20) == (0.5,)
    assert struct.unpack_from("<2f", b, 24) == (320.0, -40.0)
    assert gc.decode_return(b) == r
    with pytest.raises(gc.PacketError, match=r"^version$"):
        gc.decode_return(b[:4] + bytes([3]) + b[5:])
    with pytest.raises(gc.PacketError, match=r"^not finite$"):
        gc.decode_return(b[:8] + struct.pack("<f", float("nan")) + b[12:])


def test_the_listener_takes_our_team_s_packets_and_counts_the_rest():
    listen = gc.Listener(team_number=1, robots=("1", "2", "3"))
    s = listen.receive(5.0, bytes(packet(penalties={3: (4, 25)}, kicking=42)), "10.0.0.5:3838")
    assert s is not None and (s.state, s.set_play, s.kicking, s.score, s.message_budget) == \
        ("PLAYING", "NONE", "opponent", (2, 1), 1187)
    assert s.penalties == {"3": ("INACTIVE_PLAYER", 25)} and s.penalized("3") and not s.penalized("1")
    assert s.source == "10.0.0.5:3838" and listen.last_t == 5.0 and listen.packets == 1
    # our team second in the packet: the score is still (ours, theirs)
    s = listen.receive(5.5, bytes(packet(ours=42, theirs=1, score=(4, 0), kicking=1)), "10.0.0.5:3838")
    assert s is not None and s.score == (0, 4) and s.kicking == "own"
    assert listen.receive(6.0, bytes(packet(ours=7, theirs=8)), "10.0.0.9:3838") is None
    assert listen.receive(6.0, bytes(packet(kicking=255, state=5)), "h:1").kicking == "none"
    for bad in (b"RGme", b"xxxx" + bytes(114), bytes(packet())[:100]):
        assert listen.receive(7.0, bad, "h:1") is None
    assert listen.rejected == {"not our team": 1, "size": 2, "header": 1}
    assert listen.state is not None and listen.state.state == "STANDBY"
    assert listen.state.to_dict()["penalties"] == {}


# --- casecoord gc: the scripted GameController ------------------------------------------------------------

TIMELINE = """
home = 1
away = 42
half_seconds = 600
rate = 20

[[events]]
t = 0
state = "READY"
kicking = "home"

[[events]]
t = 1
state = "PLAYING"

[[events]]
t = 2
penalize = [{ team = "home", player = 2, penalty = "PLAYER_PUSHING", secs = 10 }]
set_play = "KICK_IN"
kicking = "away"

[[events]]
t = 4
unpenalize = [{ team = "home", player = 2 }]
goal = "away"
state = "FINISHED"
"""


def test_the_scripted_game_follows_its_timeline(tmp_path):
    from lab.sim.gcscript import ScriptedGameController, load_timeline

    path = tmp_path / "t.toml"
    path.write_text(TIMELINE)
    script = ScriptedGameController(load_timeline(path))
    p = script.packet(0.5)
    assert (p.state_name, p.secondary_time, p.secs_remaining, p.kicking_team) == ("READY", 44, 600, 1)
    p = script.packet(3.0)  # PLAYING since 1 s: the clock ran 2 s; the kick-in's 30 s started at 2
    assert (p.state_name, p.set_play_name, p.secs_remaining, p.secondary_time, p.kicking_team) == \
        ("PLAYING", "KICK_IN", 598, 29, 42)
    assert p.team(1).player(2) == gc.RobotInfo(2, 9) and not p.team(1).player(1).penalized
    p = script.packet(5.0)
    assert (p.state_name, p.set_play_name, p.team(42).score, p.team(1).player(2).penalized) == \
        ("FINISHED", "NONE", 1, False)
    assert [script.packet(6.0).packet_number for _ in range(3)] == [3, 4, 5]


@pytest.mark.parametrize("text,problem", [
    ("home = 1\naway = 1\n[[events]]\nt = 0\n", "home and away are both team 1"),
    ("[[events]]\nt = 5\n[[events]]\nt = 1\n", "events[1]: t 1 is before events[0]'s 5"),
    ("[[events]]\nt = 0\nstate = \"PLAYIN\"\n", "events.0.state"),
    ("[[events]]\nt = 0\npenalize = [{ team = \"home\", player = 21 }]\n", "events.0.penalize.0.player"),
    ("home = 1\n", "events"),
    ("[[events]\n", "not valid TOML"),
])
def test_a_bad_timeline_names_its_file_and_field(tmp_path, capsys, text, problem):
    from lab.cli.main import main

    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["gc", str(path), "--returns", "0"]) == 1
    err = capsys.readouterr().err
    assert str(path) in err and problem in err, err


@pytest.mark.daemons
def test_gc_sends_the_layout_over_udp_and_counts_return_packets(tmp_path):
    """The packets on the wire, read at the header's offsets; return packets, built at theirs, counted."""
    import asyncio
    import socket

    from lab.launch.scripted_gc import run
    from lab.sim.gcscript import load_timeline

    path = tmp_path / "t.toml"
    path.write_text(TIMELINE)
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.bind(("127.0.0.1", 0))
    robot.setblocking(False)
    returns = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    returns.bind(("127.0.0.1", 0))
    return_port = returns.getsockname()[1]
    returns.close()
    states: list[int] = []

    async def robot_side() -> None:
        loop = asyncio.get_running_loop()
        answer = bytearray(32)
        answer[0:4], answer[4], answer[5], answer[6], answer[7] = b"RGrt", 4, 3, 1, 0
        struct.pack_into("<6f", answer, 8, 100.0, -200.0, 0.5, 1.5, 300.0, 0.0)
        end = loop.time() + 8
        while loop.time() < end:
            try:
                data, _ = await asyncio.wait_for(loop.sock_recvfrom(robot, 2048), 0.5)
            except TimeoutError:
                continue
            assert len(data) == 118 and data[:4] == b"RGme" and data[4] == 18
            states.append(data[10])
            robot.sendto(bytes(answer), ("127.0.0.1", return_port))
            robot.sendto(b"RGrt\x03" + bytes(27), ("127.0.0.1", return_port))  # an old version: counted
            if data[10] == 4:
                return

    async def both() -> dict:
        task = asyncio.create_task(robot_side())
        out = await run(load_timeline(path), robot.getsockname(), ("127.0.0.1", return_port), speed=2.0,
                        linger=0.5, say=lambda s: None)
        await task
        return out

    out = asyncio.run(both())
    robot.close()
    assert states[0] == 1 and 3 in states and states[-1] == 4  # READY, PLAYING, FINISHED in order
    assert states == sorted(states)
    assert out["returns"]["1/3"] >= 5 and out["bad_returns"]["version"] >= 5
    assert out["last"]["1/3"]["pose"] == [100.0, -200.0, 0.5] and out["score"] == {"home": 0, "away": 1}
