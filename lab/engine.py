"""The in-process engine: the simulated field, every robot's brain and the coordinator in one process, on
simulated time, with their messages going through the channel model. Deterministic by seed; as fast as the CPU
allows.

Endpoints are the robots (by id) and the coordinator, ``c``, which runs on the retriever robot: messages
between the two on the same robot take a lossless local link (one frame).
"""

from __future__ import annotations

import gc
import heapq
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from casecoord.budget import Budget, BudgetConfig
from casecoord.cases.library import Library
from casecoord.channel import Channel, ChannelConfig
from casecoord.config import CoordinationConfig, FieldConfig
from casecoord.messaging import MessagingConfig, Messenger, Outgoing
from casecoord.protocol import Message, encode
from casecoord.team import COORDINATOR
from fieldsim.sim import Simulation
from fieldsim.world import OWN, Event, RobotSpec
from retrieverd.core import Coordinator
from robotd.core import RobotBrain


@contextmanager
def long_run() -> Iterator[None]:
    """A long simulation: the objects made before it (library, config, modules) leave the collector's scans,
    and the young generation is collected less often (a frame makes many short-lived tuples, few cycles)."""
    gc.collect()
    gc.freeze()
    thresholds = gc.get_threshold()
    gc.set_threshold(50_000, *thresholds[1:])
    try:
        yield
    finally:
        gc.set_threshold(*thresholds)
        gc.unfreeze()


@dataclass
class Traffic:
    """What went over the network, per sender."""

    sent: dict[str, int] = field(default_factory=dict)  # transmissions (a broadcast counts once per receiver)
    bytes: dict[str, int] = field(default_factory=dict)
    delivered: int = 0
    dropped: int = 0
    by_type: dict[str, int] = field(default_factory=dict)
    packets: int = 0  # messages on the air: a broadcast once, the robot <-> its own coordinator not at all (SPL)

    def add(self, sender: str, kind: str, size: int) -> None:
        self.sent[sender] = self.sent.get(sender, 0) + 1
        self.bytes[sender] = self.bytes.get(sender, 0) + size
        self.by_type[kind] = self.by_type.get(kind, 0) + 1


@dataclass
class Engine:
    config: FieldConfig
    library: Library
    robots: Sequence[RobotSpec]
    coord: CoordinationConfig = field(default_factory=CoordinationConfig)
    messaging: MessagingConfig = field(default_factory=MessagingConfig)
    channel: ChannelConfig = field(default_factory=ChannelConfig)
    seed: int = 0
    retriever: str | None = None  # the robot that runs the coordinator (default: the first of the team)
    cbr: bool = True  # False: the implicit-only team (no retrieval)
    behaviours: bool = True  # implicit behaviours in WAIT_INFO (False in the trials: robots only watch the ball)
    max_executions: int | None = None
    on_message: Callable[[dict[str, Any]], None] | None = None  # log hook: every send, delivery and drop
    fault: Callable[[float, str, str, Message], bool] | None = None  # fault injection: True drops the frame
    budget: BudgetConfig | None = None  # a message budget for the team (casecoord.budget)
    watch: Callable[[float, str, Message], None] | None = None  # every message sent (t, sender, message): scenes

    def __post_init__(self) -> None:
        self.sim = Simulation(self.config, self.robots, seed=self.seed)
        self.team = [r.id for r in self.robots if r.team == OWN]
        self.retriever = self.retriever or self.team[0]
        endpoints = [*self.team, COORDINATOR]
        def budget(local: str | None, coordinator: bool = False) -> Budget | None:
            return Budget(self.budget, len(self.team), local, coordinator) if self.budget is not None else None

        self.brains = {
            rid: RobotBrain(rid, self.library, self.config, self.coord,
                            Messenger(rid, endpoints, self.messaging), COORDINATOR, behaviours=self.behaviours,
                            budget=budget(COORDINATOR if rid == self.retriever else None))
            for rid in self.team
        }
        self.coordinator = Coordinator(self.retriever, self.team, self.library, self.config, self.coord,
                                       Messenger(COORDINATOR, endpoints, self.messaging), active=self.cbr,
                                       max_executions=self.max_executions,
                                       budget=budget(self.retriever, coordinator=True))
        self.net = Channel(self.channel, self.seed)
        self.endpoints = endpoints
        self.inbox: dict[str, list[Message]] = {e: [] for e in endpoints}
        self._queue: list[tuple[float, int, str, str, Message]] = []
        self._order = 0
        self.traffic = Traffic()
        self.events: list[Event] = []

    @property
    def t(self) -> float:
        return self.sim.t

    def _local(self, a: str, b: str) -> bool:
        return {a, b} == {COORDINATOR, self.retriever}

    def _route(self, src: str, out: list[Outgoing]) -> None:
        t = self.sim.t
        frame = self.config.sim.dt
        watch = self.watch
        for o in out:
            msg = o.msg
            if watch is not None:
                watch(t, src, msg)
            size = len(encode(msg))  # also enforces the 128-byte limit
            kind = type(msg).__name__
            if o.dst is None or not self._local(src, o.dst):
                self.traffic.packets += 1
            for dst in ([o.dst] if o.dst is not None else [e for e in self.endpoints if e != src]):
                if self._local(src, dst):
                    arrivals = [t + frame * 0.5]
                else:
                    self.traffic.add(src, kind, size)
                    arrivals = self.net.transmit(t, src, dst)
                    if self.fault is not None and self.fault(t, src, dst, msg):
                        arrivals = []
                if self.on_message:
                    self.on_message({"t": t, "event": "sent", "from": src, "to": dst, "type": kind,
                                     "exec_id": getattr(msg, "exec_id", None), "bytes": size})
                if not arrivals:
                    self.traffic.dropped += 1
                    if self.on_message:
                        self.on_message({"t": t, "event": "dropped", "from": src, "to": dst, "type": kind,
                                         "exec_id": getattr(msg, "exec_id", None)})
                for at in arrivals:
                    self._order += 1
                    heapq.heappush(self._queue, (at, self._order, dst, src, msg))

    def _deliver(self) -> None:
        t = self.sim.t
        q = self._queue
        while q and q[0][0] <= t:
            _, _, dst, src, msg = heapq.heappop(q)
            self.inbox[dst].append(msg)
            self.traffic.delivered += 1
            if self.on_message:
                self.on_message({"t": t, "event": "received", "from": src, "to": dst, "type": type(msg).__name__,
                                 "exec_id": getattr(msg, "exec_id", None)})

    def step(self) -> list[Event]:
        """One frame: deliver due messages, every brain and the coordinator decide, the field advances."""
        self._deliver()
        sim = self.sim
        retriever_view = None
        for rid in self.team:
            p = sim.perceive(rid)
            if rid == self.retriever:
                retriever_view = p
            inbox, self.inbox[rid] = self.inbox[rid], []
            cmd, out = self.brains[rid].step(p, inbox)
            sim.apply(cmd)
            if out:
                self._route(rid, out)
        inbox, self.inbox[COORDINATOR] = self.inbox[COORDINATOR], []
        out = self.coordinator.step(retriever_view, inbox)
        if out:
            self._route(COORDINATOR, out)
        events = sim.step()
        if events:
            self.events += events
        return events

    def run(self, seconds: float, until: Callable[[Engine], bool] | None = None,
            each: Callable[[], None] | None = None) -> None:
        """``seconds`` of frames, or fewer once ``until`` says so; ``each`` runs after every frame (a scene)."""
        frames = round(seconds / self.config.sim.dt)
        for _ in range(frames):
            self.step()
            if each is not None:
                each()
            if until is not None and until(self):
                break

    def transitions(self) -> list[Any]:
        out = list(self.coordinator.transitions)
        for b in self.brains.values():
            out += b.transitions
        return sorted(out, key=lambda tr: tr.t)
