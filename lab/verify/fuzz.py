"""Bad input for every decoder and each daemon's receive path: random bytes, truncated, corrupted and oversized
payloads, wrong field types, unknown case ids, a wrong library digest, stale and future execution ids, messages
from unknown robots or under another robot's key, forged and replayed ones, bad control ops.

:class:`Fuzzer` runs the real daemon objects (robotd, retrieverd, fieldsim) on a stand-in bus: their receive
paths are what the Zenoh callbacks feed, nothing is mocked below them. Each input goes through one target; an
exception escaping a target is a crash (recorded with its input). Everything is seeded. ``tests/verify/test_fuzz.py``
drives it with hypothesis and a short seeded run; ``bench/fuzz.py`` runs 100,000 inputs and prints the counts.
"""

from __future__ import annotations

import io
import json
import random
import re
import time
import traceback
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import msgpack

from casecoord.config.teamfile import COORDINATOR
from casecoord.domain.machines import RobotState
from casecoord.domain.percepts import (
    Command,
    Perception,
    decode_command,
    decode_perception,
    encode_command,
    encode_perception,
)
from casecoord.net.node import Log, control_op
from casecoord.net.team import Team
from casecoord.protocol.auth import ControlAuth, Signer, Verifier, epoch_at
from casecoord.protocol.messages import (
    MAX_BYTES,
    Abort,
    Assign,
    Done,
    Go,
    Lead,
    Ready,
    Rejected,
    Status,
    TeamState,
    decode,
    encode,
)
from fieldsim.daemon import FieldDaemon
from retrieverd.daemon import RetrieverDaemon
from robotd.daemon import RobotDaemon

TARGETS = ("decode", "decode_perception", "decode_command", "control_op", "verifier", "control_auth",
           "robotd", "retrieverd", "fieldsim", "control")


def _label(reason: str) -> str:
    """A reason without its details (values, sizes, parenthesised causes), for counting."""
    return reason.split(" (")[0].split(": ")[0].split(", got")[0][:48]


class StandInBus:
    """What the daemons put, counted (the fuzzer needs no network)."""

    def __init__(self) -> None:
        self.puts = 0

    def put(self, key: str, data: bytes) -> None:
        self.puts += 1

    def put_json(self, key: str, value: Any) -> None:
        self.puts += 1


class ListInbox:
    def __init__(self) -> None:
        self.items: list[tuple[str, bytes]] = []
        self.overflow = 0

    def drain(self) -> list[tuple[str, bytes]]:
        out, self.items = self.items, []
        return out


@dataclass
class Crash:
    target: str
    key: str
    payload: bytes
    error: str


@dataclass
class Fuzzer:
    team: Team
    seed: int = 1
    crashes: list[Crash] = field(default_factory=list)
    inputs: Counter[str] = field(default_factory=Counter)
    outcomes: dict[str, Counter[str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.rng = random.Random(self.seed)
        self.log_stream = io.StringIO()
        t = self.team
        self.robot = RobotDaemon(t, t.file.team.robots[-1], self._log("robotd"))
        self.retriever = RetrieverDaemon(t, self._log("retrieverd"))
        self.field = FieldDaemon(t, self._log("fieldsim"), lockstep=True, speed=1.0, minutes=None)
        self.keys = self.robot.keys
        bus = StandInBus()
        for d in (self.robot, self.retriever, self.field):
            d.node.bus = bus
        self.robot.transport = self.robot.make_transport(bus)
        self.retriever.transport = self.retriever.make_transport(bus)
        self.retriever_inbox = ListInbox()
        self.retriever.inboxes = [self.retriever_inbox]
        self.me, self.ret = self.robot.rid, self.retriever.me
        self.digest = bytes.fromhex(t.library.digest[:16])
        self.cases = [e.id for e in t.library.entries]
        self.signer = {s: Signer(t.key, epoch_at(time.time()) + i) for i, s in
                       enumerate([*t.file.team.robots, COORDINATOR, "9"])} if t.key else {}  # 9: not in the team
        self.control_auth = ControlAuth(t.key) if t.key else None
        self.seq = 1
        self.term = 1  # the coordinators' term the fuzzer speaks
        self.t = 0.0
        self.frame = 0

    def _log(self, name: str) -> Log:
        log = Log(f"fuzz.{name}")
        log.logger.handlers[0].setStream(self.log_stream)
        return log

    # --- inputs -------------------------------------------------------------------------------------

    def _sign(self, key: str, sender: str, data: bytes) -> bytes:
        s = self.signer.get(sender)
        return s.sign(key, data) if s is not None else data

    def _message(self, sender: str, to_coordinator: bool = False) -> Any:
        """A well-formed message from ``sender``, often meaningless: unknown cases, wrong digests, stale or future
        executions, robots that are not in the team. To the coordinator, mostly of the term it leads (as a robot
        that follows it says), so that the fuzz reaches past its term filter."""
        r = self.rng
        self.seq += 1
        seq = self.seq
        ex = r.choice([0, 1, 2, r.randrange(65536)])
        robots = tuple(r.sample([*self.team.file.team.robots, "9", "zz"], 2))
        case = r.choice([*self.cases[:5], "no-such-case", "x" * 40])
        digest = r.choice([self.digest, bytes(8), r.randbytes(8)])
        ball = (float(r.randint(-10000, 10000)), float(r.randint(-10000, 10000)))
        self.term += r.random() < 0.01  # now and then a newer term; older ones keep coming
        if to_coordinator and r.random() < 0.7:
            self.term = max(self.term, self.retriever.coordinator.term)
        term = r.choice([self.term - 1, 0]) if r.random() < 0.2 else self.term
        return r.choice([
            Assign(sender, seq, ex, case, r.random() < 0.5, digest, robots, ball, term),
            Status(sender, seq, ex, r.choice(["assigned", "executing", "ended", "lost_case"]), case, False, digest,
                   robots, ball, term),
            Go(sender, seq, ex, term), Ready(sender, seq, ex, term), Done(sender, seq, ex, r.random() < 0.5, term),
            Abort(sender, seq, ex, r.choice(["timeout", "network", "lost_case", "refused"]), sender, term),
            TeamState(sender, seq, self.t, ball[0], ball[1], 0.0, ball, 0.1, RobotState.WAIT_INFO, ex, term),
            Lead(sender, seq, r.choice([sender, "1", "9"]), term),
        ])

    def _junk(self, valid: bytes) -> bytes:
        """Random bytes, or ``valid`` truncated, corrupted, extended or oversized, or msgpack of wrong types."""
        r = self.rng
        kind = r.randrange(7)
        if kind == 0:
            return r.randbytes(r.randrange(0, 200))
        if kind == 1:
            return valid[:r.randrange(len(valid))] if valid else b""
        if kind == 2:
            b = bytearray(valid)
            for _ in range(r.randint(1, 4)):
                if b:
                    b[r.randrange(len(b))] ^= 1 << r.randrange(8)
            return bytes(b)
        if kind == 3:
            return valid + r.randbytes(r.randint(1, 40))
        if kind == 4:
            return r.randbytes(MAX_BYTES + r.randint(1, 2000))
        if kind == 5:  # a message-shaped array of anything
            items = [1, r.randint(-2, 12), r.choice(["1", "c", 3, None, "x" * 9]), r.choice([1, -1, "s", 2**40])]
            items += [r.choice([None, True, 1.5, -3, "str", b"by", [1, 2], {"a": 1}, 2**70 - 1])
                      for _ in range(r.randint(0, 9))]
            try:
                return msgpack.packb(items, use_bin_type=True)
            except (OverflowError, TypeError):
                return b"\xc1"
        return msgpack.packb(r.choice([{"op": "x"}, [], "s", 1.5, None, [[[]]]]), use_bin_type=True)

    def _coord_input(self, me: str) -> tuple[str, bytes]:
        """A (key, payload) for endpoint ``me``'s subscriptions."""
        r = self.rng
        team = [*self.team.file.team.robots, COORDINATOR]
        sender = r.choice([*[s for s in team if s != me], "9"])
        msg = self._message(sender, to_coordinator=me == COORDINATOR)
        if isinstance(msg, TeamState):
            key = self.keys.team_state(sender)
        else:
            key = self.keys.coord(r.choice([sender, sender, r.choice(team)]), r.choice([me, "all"]))
        data = encode(msg)
        p = r.random()
        if p < 0.55:
            return key, self._sign(key, sender, data)  # well signed, maybe meaningless
        if p < 0.65:
            return key, data  # unsigned
        if p < 0.75:
            return key, Signer(b"not our team's key, not at all!", 1).sign(key, data)
        return key, self._sign(key, sender, self._junk(data)) if r.random() < 0.5 else self._junk(data)

    def _perception(self, robot: str) -> bytes:
        r = self.rng
        self.frame += 1
        self.t += 1 / 30
        seen = r.random() < 0.8
        p = Perception(robot if r.random() < 0.9 else "9", self.t, self.frame, r.uniform(-4500, 4500),
                       r.uniform(-3000, 3000), r.uniform(-3.1, 3.1),
                       (r.uniform(-4500, 4500), r.uniform(-3000, 3000)) if seen else None, seen,
                       0.0 if seen else float("inf"), r.random() < 0.1)
        data = encode_perception(p)
        return data if r.random() < 0.8 else self._junk(data)

    def _control(self) -> bytes:
        r = self.rng
        op = r.choice([{"op": "report", "id": r.randrange(100)}, {"op": "trial", "id": "t", "seed": "x"},
                       {"op": "pause"}, {"op": "explode"}, {"op": "trial", "id": 1, "seed": 1, "robots": [["1", 0]],
                                                            "ball": [0, 0]}, [], "x"])
        data = json.dumps(op).encode() if r.random() < 0.8 else self._junk(b"{}")
        if self.control_auth is not None and r.random() < 0.5:
            data = self.control_auth.sign(self.keys.control, data, time.time() + r.choice([0, 0, -120, 120]))
        return data

    # --- running ------------------------------------------------------------------------------------

    def _count(self, target: str, outcome: str) -> None:
        self.outcomes.setdefault(target, Counter())[outcome] += 1

    def one(self, target: str | None = None) -> None:
        """One input, through ``target`` (by default: one chosen at random)."""
        target = target or self.rng.choice(TARGETS)
        self.inputs[target] += 1
        key, payload = self.keys.root, b""
        try:
            key, payload = self._run(target)
        except Exception as exc:  # a crash: the thing this fuzzer looks for
            self.crashes.append(Crash(target, key, payload, "".join(traceback.format_exception_only(exc)).strip()))

    def _run(self, target: str) -> tuple[str, bytes]:
        r = self.rng
        if target == "decode":
            key, data = self.keys.coord(COORDINATOR, self.me), encode(self._message(COORDINATOR))
            if r.random() < 0.7:
                data = self._junk(data)
            m = decode(data)
            self._count(target, m.kind if isinstance(m, Rejected) else "accepted")
            return key, data
        if target in ("decode_perception", "decode_command"):
            data = self._perception(self.me) if target == "decode_perception" else \
                self._junk(encode_command(Command(self.me, self.frame, r.uniform(-500, 500))))
            try:
                (decode_perception if target == "decode_perception" else decode_command)(data)
                self._count(target, "accepted")
            except ValueError as exc:  # ContractError is a ValueError
                self._count(target, _label(re.sub(r"-?\d+", "N", str(exc).split(": ", 1)[-1])))
            return self.keys.perception(self.me), data
        if target == "control_op":
            data = self._junk(b'{"op": "report"}') if r.random() < 0.5 else self._control()
            try:
                control_op(data)
                self._count(target, "accepted")
            except ValueError as exc:
                self._count(target, str(exc).split(" (")[0].split(" '")[0][:48])
            return self.keys.control, data
        if target == "verifier":
            key, data = self._coord_input(self.me)
            out = Verifier(self.team.key or bytes(16)).open(key, data)
            self._count(target, _label(out) if isinstance(out, str) else "verified")
            return key, data
        if target == "control_auth":
            data = self._control()
            out = ControlAuth(self.team.key or bytes(16)).open(self.keys.control, data, time.time())
            self._count(target, _label(out) if isinstance(out, str) else "taken")
            return self.keys.control, data
        if target == "robotd":
            batch = [self._coord_input(self.me) for _ in range(r.randint(0, 4))]
            if r.random() < 0.6:
                batch.append((self.keys.perception(self.me), self._perception(self.me)))
            self.robot._handle(batch)
            return self.keys.perception(self.me), b"".join(d for _, d in batch)[:400]
        if target == "retrieverd":
            self.retriever_inbox.items = [self._coord_input(COORDINATOR) for _ in range(r.randint(0, 4))]
            data = self._perception(self.ret)
            self.retriever._handle(data)
            return self.keys.perception(self.ret), data
        if target == "fieldsim":
            samples = []
            for _ in range(r.randint(1, 4)):
                rid = r.choice([*self.team.file.team.robots, "9"])
                c = encode_command(Command(rid, self.frame, r.uniform(-500, 500)))
                samples.append((r.choice([self.keys.command(rid), self.keys.sync(f"retriever/{self.ret}"),
                                          self.keys.sync("x")]), c if r.random() < 0.5 else self._junk(c)))
            self.field._commands(samples, self.frame if r.random() < 0.5 else None)
            return samples[0]
        data = self._control()
        d = r.choice([self.robot, self.retriever])
        d._control([(self.keys.control, data)])
        return self.keys.control, data

    def run(self, n: int) -> None:
        for _ in range(n):
            self.one()

    def feed(self, batch: list[tuple[str, bytes]]) -> list[Crash]:
        """``batch``, samples (key, payload) of any content, through every daemon's receive path as its bus gives
        them: robotd's messages and perceptions, the coordinator's messages (with its next perception, the
        batch's first payload), fieldsim's commands, robotd's control ops. The crashes (none, when all is well)."""
        paths: tuple[tuple[str, Callable[[], Any]], ...] = (
            ("robotd", lambda: self.robot._handle(batch)),
            ("retrieverd", lambda: (setattr(self.retriever_inbox, "items", list(batch)),
                                    self.retriever._handle(batch[0][1] if batch else b""))),
            ("fieldsim", lambda: self.field._commands(batch, None)),
            ("control", lambda: self.robot._control(batch)),
        )
        crashes = []
        for target, deliver in paths:
            self.inputs[target] += 1
            try:
                deliver()
            except Exception as exc:  # a crash: the thing this fuzzer looks for
                crash = Crash(target, batch[0][0] if batch else "", batch[0][1] if batch else b"",
                              "".join(traceback.format_exception_only(exc)).strip())
                self.crashes.append(crash)
                crashes.append(crash)
        return crashes

    def report(self) -> dict[str, Any]:
        """Counts per target: inputs, crashes, and each daemon's rejections and ignored messages by reason."""
        rb, rt = self.robot, self.retriever
        return {
            "inputs": sum(self.inputs.values()),
            "crashes": len(self.crashes),
            "by_target": {t: {"inputs": self.inputs[t], **dict(self.outcomes.get(t, {}))} for t in TARGETS},
            "robotd": {"transport": dict(rb.transport.rejected), "refused": dict(rb.brain.rejected),
                       "ignored": dict(rb.brain.ignored), "older_terms": dict(rb.brain.refused_terms),
                       "perceptions": rb.rejected_perceptions,
                       "steps": rb.frames, "control": dict(rb.node.control_rejected)},
            "retrieverd": {"transport": dict(rt.transport.rejected), "ignored": dict(rt.coordinator.ignored),
                           "perceptions": rt.rejected_perceptions, "steps": rt.frames,
                           "control": dict(rt.node.control_rejected)},
            "fieldsim": {"rejected": self.field.rejected, "stale": self.field.stale},
            "log_lines": self.log_stream.getvalue().count("\n"),
        }
