"""fieldsim's lockstep frames on a stand-in bus (no Zenoh): the answer that completes a frame steps the world and
puts the next frame's perceptions at once; what stops the next frame (a pause, the game's end) hands over to the
loop, and wakes it; a participant whose token vanished is not waited for, and one silent past the deadline is
skipped."""

from __future__ import annotations

import threading
import time
from pathlib import Path

from casecoord.domain.percepts import Command, encode_command
from casecoord.net.node import Log
from casecoord.net.team import load_team
from fieldsim.daemon import FieldDaemon
from lab.launch.teamfile import LabTeam, write_team


class Bus:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.puts: list[str] = []

    def put(self, key: str, data: bytes) -> None:
        self.puts.append(key)

    def put_json(self, key: str, value: object) -> None:
        self.puts.append(key)


class Events:
    woken = 0

    def wake(self) -> None:
        self.woken += 1


def field(tmp_path: Path, minutes: float | None = None) -> tuple[FieldDaemon, Bus, Events]:
    team = load_team(write_team(tmp_path / "team", LabTeam(f"unixsock-stream/{tmp_path / 'r.sock'}")))
    d = FieldDaemon(team, Log("test-fieldsim", "text", "error"), lockstep=True, speed=1.0, minutes=minutes)
    d.node.bus = bus = Bus()
    d._events = events = Events()
    d.alive = {"1", "2", "retriever/1"}
    return d, bus, events


def answer(d: FieldDaemon, who: str, frame: int) -> None:
    if who == "retriever":
        d._answer(d.keys.sync("retriever/1"), frame.to_bytes(8, "little"))
    else:
        d._answer(d.keys.command(who), encode_command(Command(who, frame, forward=100.0)))


def perceptions(bus: Bus) -> int:
    n = sum("/perception/" in k for k in bus.puts)
    bus.puts.clear()
    return n


def test_the_last_answer_steps_the_world_and_opens_the_next_frame(tmp_path: Path) -> None:
    d, bus, events = field(tmp_path)
    d._open_frame()
    assert d.open_frame == 0 and perceptions(bus) == 2
    answer(d, "1", 0)
    answer(d, "retriever", 0)
    assert d.open_frame == 0 and d.sim.world.frame == 0 and perceptions(bus) == 0  # robot 2 is awaited
    answer(d, "2", 7)  # another frame's command: stale, and still awaited
    assert d.stale == 1 and d.open_frame == 0
    answer(d, "2", 0)
    assert d.sim.world.frame == 1 and d.open_frame == 1 and perceptions(bus) == 2 and events.woken == 0
    for who in ("1", "2", "retriever"):
        answer(d, who, 1)
    assert d.sim.world.frame == 2 and d.open_frame == 2


def test_a_pause_or_the_games_end_hands_the_next_frame_to_the_loop(tmp_path: Path) -> None:
    d, _, events = field(tmp_path)
    d._open_frame()
    d.paused = True
    for who in ("1", "2", "retriever"):
        answer(d, who, 0)
    assert d.sim.world.frame == 1 and d.open_frame is None and events.woken == 1
    answer(d, "1", 1)  # nobody waits for it
    assert d.sim.world.frame == 1 and d.open_frame is None
    assert not d._between_frames()  # still paused
    d.paused = False
    assert d._between_frames()

    d, bus, events = field(tmp_path, minutes=2 / 30 / 60)  # a game of two frames
    d._open_frame()
    for frame in (0, 1):
        for who in ("1", "2", "retriever"):
            answer(d, who, frame)
    assert d.sim.world.frame == 2 and d.open_frame is None and events.woken == 1
    bus.puts.clear()
    assert not d._between_frames() and d.finished  # the loop reports the end
    assert any("/report/fieldsim/" in k for k in bus.puts)


def test_a_vanished_participant_is_not_waited_for_and_a_silent_one_is_skipped(tmp_path: Path) -> None:
    d, _, events = field(tmp_path)
    d._open_frame()
    answer(d, "1", 0)
    answer(d, "2", 0)
    d._overdue()
    assert d.open_frame == 0  # the retriever is up and within its deadline
    d.alive.discard("retriever/1")  # its token vanished
    d._overdue()
    assert d.sim.world.frame == 1 and d.open_frame == 1 and d.skipped == 0
    answer(d, "1", 1)
    d.deadline = time.monotonic() - 0.01  # robot 2 silent past answer_timeout
    d._overdue()
    assert d.sim.world.frame == 2 and d.skipped == 1 and events.woken == 0  # each next frame followed at once
