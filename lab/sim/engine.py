"""The in-process engine: the simulated field, every robot's brain and the coordinator in one process, on
simulated time, with their messages going through the channel model. Deterministic by seed; as fast as the CPU
allows.

Endpoints are the robots (by id) and the coordinator, ``c``, which runs on the retriever robot: messages
between the two on the same robot take a lossless local link (one frame). With several coordinator candidates
(failover, docs/failover.md) each runs on its robot as node ``c@<robot>``; all speak as ``c`` on the wire, and a
message to ``c`` reaches every one of them. Faults for testing (lab.verify.dst): :meth:`Engine.crash`,
:meth:`Engine.restart`, :meth:`Engine.hang`, :meth:`Engine.resume`, :meth:`Engine.partition`, and ``perturb``
(every transmission's arrival times, to lose, duplicate or delay it). Liveliness tokens are simulated: a crash
takes a node's token at once; a hang or a partition after ``token_lease`` s, as Zenoh's lease does.
"""

from __future__ import annotations

import gc
import heapq
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from casecoord.cases.library import Library
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.config.network import BudgetConfig, ChannelConfig, MessagingConfig
from casecoord.config.teamfile import COORDINATOR, kickoff_poses
from casecoord.domain.gamecontroller import GameState
from casecoord.domain.percepts import Command
from casecoord.protocol.channel import Channel
from casecoord.protocol.messages import Message, encode
from casecoord.protocol.messenger import Messenger, Outgoing
from casecoord.protocol.setup import TeamSetup
from fieldsim.field import Simulation
from fieldsim.world import OWN, Event, RobotSpec
from retrieverd.core import Coordinator, new_coordinator
from robotd.core import RobotBrain, new_brain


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

    sent: Counter[str] = field(default_factory=Counter)  # transmissions (a broadcast counts once per receiver)
    bytes: Counter[str] = field(default_factory=Counter)
    delivered: int = 0
    dropped: int = 0
    by_type: Counter[str] = field(default_factory=Counter)
    packets: int = 0  # messages on the air: a broadcast once, the robot <-> its own coordinator not at all (SPL)

    def add(self, sender: str, kind: str, size: int) -> None:
        self.sent[sender] += 1
        self.bytes[sender] += size
        self.by_type[kind] += 1


@dataclass
class Engine:
    config: FieldConfig
    library: Library
    robots: Sequence[RobotSpec]
    coord: CoordinationConfig = field(default_factory=CoordinationConfig)  # type: ignore[arg-type]
    messaging: MessagingConfig = field(default_factory=MessagingConfig)  # type: ignore[arg-type]
    channel: ChannelConfig = field(default_factory=ChannelConfig)  # type: ignore[arg-type]
    seed: int = 0
    retriever: str | None = None  # the robot that runs the coordinator (default: the first of the team)
    cbr: bool = True  # False: the implicit-only team (no retrieval)
    behaviours: bool = True  # implicit behaviours in WAIT_INFO (False in the trials: robots only watch the ball)
    max_executions: int | None = None
    on_message: Callable[[dict[str, Any]], None] | None = None  # log hook: every send, delivery and drop
    fault: Callable[[float, str, str, Message], bool] | None = None  # fault injection: True drops the frame
    budget: BudgetConfig | None = None  # a message budget for the team (casecoord.protocol.budget)
    watch: Callable[[float, str, Message], None] | None = None  # every message sent (t, sender, message): scenes
    candidates: Sequence[str] = ()  # the coordinator candidates, in order (default: the retriever alone)
    on_event: Callable[[tuple[Any, ...]], None] | None = None  # claims, terms, starts, ends (lab.verify.invariants)
    perturb: Callable[[float, str, str, list[float]], list[float]] | None = None  # (t, src, dst, arrivals)
    token_lease: float = 2.0  # s until a hung or cut-off node's liveliness token vanishes (Zenoh's lease)
    gamecontroller: bool = False  # a GameController rules the game (game_update): INITIAL until its first state
    goalkeeper: str | None = None  # the robot that keeps goal and plays no case

    def __post_init__(self) -> None:
        self.sim = Simulation(self.config, self.robots, seed=self.seed)
        self.team = [r.id for r in self.robots if r.team == OWN]
        self.retriever = self.retriever or self.team[0]
        self.candidates = tuple(self.candidates) or (self.retriever,)
        self.multi = len(self.candidates) > 1
        self.wire = [*self.team, COORDINATOR]  # the endpoints as the messages name them
        self.cnodes = {h: f"{COORDINATOR}@{h}" if self.multi else COORDINATOR for h in self.candidates}
        self.host = {**{r: r for r in self.team}, **{n: h for h, n in self.cnodes.items()}}
        self.setup = TeamSetup(self.library, self.config, self.coord, tuple(self.team), tuple(self.candidates),
                               {rid: kickoff_poses(i, self.config.field) for i, rid in enumerate(self.team)},
                               self.budget, self.gamecontroller, self.goalkeeper)
        self.brains = {rid: self._brain(rid) for rid in self.team}
        self.coords = {h: self._coordinator(h) for h in self.candidates}
        self.coordinator = self.coords[self.candidates[0]]
        self.net = Channel(self.channel, self.seed)
        self.endpoints = [*self.team, *self.cnodes.values()]
        self.inbox: dict[str, list[Message]] = {e: [] for e in self.endpoints}
        self._queue: list[tuple[float, int, str, str, Message]] = []
        self._order = 0
        self.traffic = Traffic()
        self.events: list[Event] = []
        self.crashed: set[str] = set()
        self.hung: set[str] = set()
        self.groups: list[set[str]] | None = None  # partitions of hosts
        self._unseen: dict[tuple[str, str], float] = {}  # (observer node, observed node) -> since when unseen
        self._token: dict[tuple[str, str], bool] = {}  # what each observer believes of each token
        self._claims_seen: dict[str, int] = {}
        self._terms_seen: dict[str, int] = {}
        self._claims: list[tuple[float, str, int]] = []
        self.last_events: list[Event] = []  # the latest frame's

    def _brain(self, rid: str) -> RobotBrain:
        return new_brain(self.setup, rid, Messenger(rid, self.wire, self.messaging), COORDINATOR,
                         behaviours=self.behaviours, on_event=self.on_event)

    def _coordinator(self, host: str) -> Coordinator:
        return new_coordinator(self.setup, host, Messenger(COORDINATOR, self.wire, self.messaging), active=self.cbr,
                               max_executions=self.max_executions, on_event=self.on_event)

    @property
    def t(self) -> float:
        return self.sim.t

    def _local(self, a: str, b: str) -> bool:
        return a != b and self.host[a] == self.host[b]

    def _cut(self, a: str, b: str) -> bool:
        """Nodes on two sides of a partition."""
        if self.groups is None:
            return False
        ha, hb = self.host[a], self.host[b]
        return not any(ha in g and hb in g for g in self.groups)

    def _targets(self, src: str, dst: str | None) -> list[str]:
        if dst is None:
            return [e for e in self.endpoints if e != src]
        if dst == COORDINATOR:
            return [n for n in self.cnodes.values() if n != src]
        return [dst]

    # --- faults (lab.verify.dst) ---------------------------------------------------------------------------------

    def coordinator_node(self, host: str) -> str:
        return self.cnodes[host]

    def leader(self) -> str | None:
        """The host of the active coordinator of the highest term (None: none active)."""
        best = None
        for h, c in self.coords.items():
            if c.leading and self.cnodes[h] not in self.crashed and (best is None or c.term > best[0]):
                best = (c.term, h)
        return best[1] if best else None

    def claims(self) -> list[tuple[float, str, int]]:
        """Every claim so far: (when, host, term)."""
        for h, c in self.coords.items():
            seen = self._claims_seen.get(h, 0)
            for t, term in c.claims[seen:]:
                self._claims.append((t, h, term))
            self._claims_seen[h] = len(c.claims)
        return self._claims

    def quiesce(self) -> None:
        """No coordinator starts another case (now or after a restart): what runs may end."""
        self.max_executions = 0
        for c in self.coords.values():
            c.max_executions = c.started

    def crash(self, node: str) -> None:
        """The node's process dies: it stops, its messages in flight to it are lost, its token vanishes."""
        self.crashed.add(node)
        self.hung.discard(node)
        self.inbox[node] = []

    def restart(self, node: str) -> None:
        """A crashed node starts afresh (a new object: nothing of the old one is kept)."""
        if node not in self.crashed:
            return
        self.crashed.discard(node)
        for k in [k for k in self._token if k[0] == node]:  # a fresh process learns every token anew
            del self._token[k]
        host = self.host[node]
        if node in self.brains:
            self.brains[node] = self._brain(node)
            if self.on_event is not None:
                self.on_event(("restart", self.t, node))
        else:
            self.coords[host] = self._coordinator(host)
            self._claims_seen[host] = 0
            if host == self.candidates[0]:
                self.coordinator = self.coords[host]

    def hang(self, node: str) -> None:
        """The node stops (SIGSTOP): it keeps its state, messages queue for it, its token stays for a lease."""
        if node not in self.crashed:
            self.hung.add(node)

    def resume(self, node: str) -> None:
        self.hung.discard(node)

    def partition(self, groups: list[set[str]] | None) -> None:
        """Split the hosts (robot ids) into groups that cannot reach each other; None heals."""
        self.groups = [set(g) for g in groups] if groups else None

    def _tokens(self) -> None:
        """What every node believes of the others' liveliness tokens, and the changes handed to the cores."""
        t = self.t
        for obs in self.endpoints:
            if obs in self.crashed:
                continue
            for subj in self.endpoints:
                if subj == obs or (obs in self.brains and subj in self.brains):
                    continue
                if subj in self.crashed:
                    visible = False
                elif subj in self.hung or self._cut(obs, subj):
                    since = self._unseen.setdefault((obs, subj), t)
                    visible = t - since < self.token_lease
                else:
                    self._unseen.pop((obs, subj), None)
                    visible = True
                if self._token.get((obs, subj)) == visible:
                    continue
                self._token[(obs, subj)] = visible
                self._token_change(obs, subj, visible)

    def _token_change(self, obs: str, subj: str, up: bool) -> None:
        t = self.t
        if obs in self.brains:  # a robot watches the coordinators' tokens: its leader's loss ends its execution
            brain = self.brains[obs]
            if not up and self.host[subj] == (brain.leader or self.retriever):
                out = brain.coordinator_lost(t)
                if out:
                    self._route(obs, out)
            return
        c = self.coords[self.host[obs]]
        if subj in self.brains:
            if not up:
                out = c.robot_lost(t, subj)
                if out:
                    self._route(obs, out)
        else:
            c.candidate_up(t, self.host[subj], up)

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
            targets = self._targets(src, o.dst)
            if any(not self._local(src, d) for d in targets):
                self.traffic.packets += 1
            for dst in targets:
                if self._local(src, dst):
                    arrivals = [t + frame * 0.5]
                else:
                    self.traffic.add(src, kind, size)
                    arrivals = self.net.transmit(t, src, dst)
                    if self.fault is not None and self.fault(t, src, dst, msg):
                        arrivals = []
                    if self.perturb is not None:
                        arrivals = self.perturb(t, src, dst, arrivals)
                if dst in self.crashed or self._cut(src, dst):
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
            if dst in self.crashed:
                continue
            box = self.inbox[dst]
            if len(box) >= 4096:  # a hung node's socket buffer is full: the oldest go
                del box[0]
            box.append(msg)
            self.traffic.delivered += 1
            if self.on_message:
                self.on_message({"t": t, "event": "received", "from": src, "to": dst, "type": type(msg).__name__,
                                 "exec_id": getattr(msg, "exec_id", None)})

    def step(self) -> list[Event]:
        """One frame: deliver due messages, every brain and the coordinator decide, the field advances."""
        self._deliver()
        if self.multi or self.crashed or self.hung:
            self._tokens()
        sim = self.sim
        views = {}
        down = self.crashed | self.hung
        for rid in self.team:
            p = sim.perceive(rid)
            if rid in self.coords:
                views[rid] = p
            if rid in down:
                sim.apply(Command(rid, sim.world.frame))  # no brain: it stands
                continue
            inbox, self.inbox[rid] = self.inbox[rid], []
            cmd, out = self.brains[rid].step(p, inbox)
            sim.apply(cmd)
            if out:
                self._route(rid, out)
        for host, node in self.cnodes.items():
            if node in down:
                continue
            inbox, self.inbox[node] = self.inbox[node], []
            out = self.coords[host].step(views[host], inbox)
            if out:
                self._route(node, out)
        events = sim.step()
        self.last_events = events
        if events:
            self.events += events
        return events

    def game_update(self, state: GameState | None) -> None:
        """A GameController state for the whole team (every robot and coordinator hears it at once)."""
        t = self.sim.t
        self.sim.follow_penalties(set(state.penalties) if state is not None else set())
        down = self.crashed | self.hung
        for rid, brain in self.brains.items():
            if rid not in down:
                self._route(rid, brain.game_update(t, state))
        for host, node in self.cnodes.items():
            if node not in down:
                self._route(node, self.coords[host].game_update(t, state))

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
        out = [tr for c in self.coords.values() for tr in c.transitions]
        for b in self.brains.values():
            out += b.transitions
        return sorted(out, key=lambda tr: tr.t)
