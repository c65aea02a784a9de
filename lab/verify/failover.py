"""Failover over the real daemons (docs/failover.md), for the tests and ``bench/failover.py``: a team with
several coordinator candidates in lockstep or real time, faults of the active coordinator at chosen moments
(``kill``: SIGKILL, restarted after a while; ``stop``: SIGSTOP, woken with SIGCONT; ``partition``: its robot's
network namespace cut off, then healed), and the figures, in the team's clock, from the daemons' event logs:
time to the new term's claim (takeover) and to its first case, cases lost, false takeovers, and the invariant
checker's verdict.

With ``netns`` every robot (its robotd and, for a candidate, its retrieverd) is a network namespace of its own,
fieldsim another, all joined by a router's bridge (lab.ops.netns): a partition is real. Without, the daemons are
clients of a router on a unix socket, and only ``kill`` and ``stop`` apply.
"""

from __future__ import annotations

import contextlib
import math
import random
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from casecoord.cases.trialset import TRIAL_LIMIT, trial_library
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.network import BusConfig, ChannelConfig, MessagingConfig
from casecoord.domain.machines import CoordinatorState, RobotState
from casecoord.domain.percepts import ContractError, decode_perception
from casecoord.net.bus import Bus, Keys
from casecoord.net.eventlog import read_events
from casecoord.net.team import load_team
from casecoord.net.transport import decode_signed
from casecoord.protocol.messages import Lead, Rejected, TeamState
from fieldsim.world import OWN, RobotSpec
from lab.launch.processes import Processes, unix_endpoint
from lab.launch.router import Router
from lab.launch.teamfile import LabTeam, daemon_commands, write_team
from lab.ops.netns import PORT, Fabric, wait_listening
from lab.sim.engine import Engine
from lab.sim.trials import trial_setup
from lab.verify.invariants import check_logs

KINDS = ("kill", "stop", "partition")
PHASES = ("search", "barriers", "execution")
KEYS = Keys("blue")


@dataclass
class Mark:
    kind: str
    t: float  # the team's clock at the fault
    host: str  # the robot of the coordinator that failed
    term: int  # its term
    phase: str  # what the team was doing: search, barriers (ADAPT, WAIT_AT_POS), execution


@dataclass
class Watch:
    """What the harness follows on the bus: the team's clock (a robot's perceptions), the leader (Leads), and
    the robots' states (team states)."""

    key: bytes | None
    clock_robot: str
    t: float = 0.0
    leader: str | None = None
    term: int = 0
    states: dict[str, str] = field(default_factory=dict)

    def take(self, samples: list[tuple[str, bytes]]) -> None:
        for k, d in samples:
            if "/perception/" in k:
                with contextlib.suppress(ContractError):
                    self.t = max(self.t, decode_perception(d).t)
                continue
            m = decode_signed(self.key, k, d)
            if isinstance(m, Rejected):
                continue
            if isinstance(m, Lead) and m.term >= self.term:
                self.term, self.leader = m.term, m.host
            elif isinstance(m, TeamState):
                self.states[m.sender] = m.state

    @property
    def phase(self) -> str:
        s = set(self.states.values())
        if s & {RobotState.EXECUTE, RobotState.WAIT_END}:
            return "execution"
        if s & {RobotState.ADAPT, RobotState.WAIT_AT_POS}:
            return "barriers"
        return "search"


@dataclass
class Run:
    """A team with coordinator candidates over the daemons, and the faults done to it."""

    base: Path
    robots: tuple[str, ...] = ("1", "2", "3")
    candidates: tuple[str, ...] = ("1", "2")
    realtime: bool = False
    netns: bool = False
    seed: int = 1
    marks: list[Mark] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.events = self.base / "events"
        self.procs = Processes(self.base / "logs")
        self.infra = Processes(self.base / "logs")
        self.fabric: Any = None
        self.rng = random.Random(self.seed)
        self.down: dict[str, float] = {}  # host -> until when (wall) its fault lasts
        self.alive: set[str] = set()  # candidates whose retrieverd token is there
        self.robots_alive: set[str] = set()  # robots whose robotd token is there
        self.back = 0.0  # when (wall) the last faulted one was back
        self.expected: set[str] = set()  # processes a caller kills itself: their exits are no fault

    def _where(self, name: str) -> str:
        return "fs" if name == "fieldsim" else name.split(".", 1)[1]

    async def __aenter__(self) -> Run:
        if self.netns:
            self.fabric = Fabric((*self.robots, "fs"))
            self.fabric.up()
            endpoint = self.fabric.endpoint
            router = self.infra.spawn("router", ["ip", "netns", "exec", self.fabric.router_ns, sys.executable, "-m",
                                                 "lab.cli", "router", "--listen", endpoint])
            wait_listening(self.fabric.addr(1), PORT, 30, router, self.infra)
            peer = False
        else:  # clients of a router, as deploy/ runs a team (a restarted peer may wait seconds for its links)
            endpoint = unix_endpoint(self.base)
            peer = False
        path = write_team(self.base / "team", LabTeam(endpoint, robots=self.robots, coordinators=self.candidates,
                          lockstep=not self.realtime, peer=peer, seed=self.seed))
        self.key = load_team(path).key
        fs_args = ("--realtime",) if self.realtime else ()
        self.commands = daemon_commands(path, self.robots, fieldsim_args=fs_args, coordinators=self.candidates,
                                        events=self.events)
        if self.netns:
            self.bus = Bus(BusConfig(mode="client", connect=(endpoint,)))
            await self.bus.open()
            self._router = None
        else:
            self._router = Router((endpoint,), "blue", key=self.key)
            await self._router.__aenter__()
            self.bus = self._router.bus
        clock_robot = next((r for r in self.robots if r not in self.candidates), self.robots[-1])
        self.watch = Watch(self.key, clock_robot)
        self.tokens = self.bus.watch(KEYS.alive("retriever", "*"))
        self.bus.watch(KEYS.alive("robot", "*"), inbox=self.tokens)
        self.inbox = self.bus.subscribe(KEYS.coord("c", "all"))
        self.bus.subscribe(KEYS.team_state("*"), inbox=self.inbox)
        self.bus.subscribe(KEYS.perception(clock_robot), inbox=self.inbox)
        for name, cmd in self.commands.items():
            self.procs.spawn(name, self._in_ns(name, cmd))
        return self

    def _in_ns(self, name: str, cmd: list[str]) -> list[str]:
        if self.fabric is None:
            return cmd
        return ["ip", "netns", "exec", self.fabric.ns[self._where(name)], *cmd]

    async def __aexit__(self, *exc: object) -> None:
        try:
            for host in list(self.down):
                self._undo(host)
            if self._router is not None:
                await self._router.__aexit__(None, None, None)
            else:
                await self.bus.close()
        finally:
            self.codes = self.procs.stop()
            self.infra.stop()
            if self.fabric is not None:
                self.fabric.down()

    async def follow(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.watch.take(await self.inbox.get(timeout=0.05))
            for key, change in self.tokens.drain():
                who = Keys.last(KEYS, key)
                seen = self.alive if "/alive/retriever/" in key else self.robots_alive
                (seen.add if change == b"+" else seen.discard)(who)
            for host, until in list(self.down.items()):
                if time.monotonic() >= until:
                    self._undo(host)
            failed = {n: c for n, c in self.procs.failed().items()
                      if n != f"retrieverd.{self._killed()}" and n not in self.expected}
            if failed:
                name, code = next(iter(failed.items()))
                raise RuntimeError(f"{name} exited with {code}:\n{self.procs.log_tail(name)}")

    def _killed(self) -> str | None:
        for m in reversed(self.marks):
            if m.kind == "kill" and m.host in self.down:
                return m.host
        return None

    async def until(self, cond: Any, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            await self.follow(0.05)
            if cond():
                return True
        return False

    async def fault(self, kind: str, hold: float = 3.0, phase: str | None = None, timeout: float = 40.0) -> Mark:
        """Wait for a leader (and, when given, the team in ``phase``), then fault its coordinator; it comes
        back after ``hold`` seconds (wall)."""
        w = self.watch
        # every candidate up again (a standby to take over), for a while (its links made), then the moment
        await self.until(lambda: not self.down and self.alive >= set(self.candidates), 60)
        await self.follow(max(0.0, self.back + 2.0 - time.monotonic()))
        await self.until(lambda: w.leader is not None and (phase is None or w.phase == phase), timeout)
        host = w.leader
        if host is None:
            raise RuntimeError("no coordinator leads")
        w.take(self.inbox.drain())  # the team's clock now: in lockstep 50 ms of wall time are seconds of it
        mark = Mark(kind, w.t, host, w.term, w.phase)
        name = f"retrieverd.{host}"
        if kind == "kill":
            self.procs.kill(name)
        elif kind == "stop":
            self.procs.send(name, signal.SIGSTOP)
        elif kind == "partition":
            if self.fabric is None:
                raise RuntimeError("a partition needs network namespaces (netns=True)")
            self.fabric.cut((host,))
        else:
            raise ValueError(kind)
        self.marks.append(mark)
        self.down[host] = time.monotonic() + hold
        return mark

    def _undo(self, host: str) -> None:
        mark = next(m for m in reversed(self.marks) if m.host == host)
        name = f"retrieverd.{host}"
        if mark.kind == "kill":
            self.procs.spawn(name, self._in_ns(name, self.commands[name]))
        elif mark.kind == "stop":
            self.procs.send(name, signal.SIGCONT)
        else:
            self.fabric.heal((host,))
        del self.down[host]
        self.back = time.monotonic()

    def figures(self, grace: float = 60.0) -> dict[str, Any]:
        """Per fault kind: takeover and next-case times (team clock), cases lost; false takeovers, terms, and
        the invariant checker's verdict over every daemon's event log."""
        files = sorted(self.events.glob("*.mcap"))
        events = [e for p in files for e in read_events(p)]
        claims = sorted((e[1], e[2], e[3]) for e in events if e[0] == "claim")
        heard = {(e[1], e[2], e[3]): e[4] if len(e) > 4 else None for e in events if e[0] == "claim"}
        starts = sorted((e[1], e[3]) for e in events if e[0] == "start")
        ends = {(e[2], e[3], e[4]): (e[1], e[5]) for e in events if e[0] == "end"}
        opened = {(e[2], e[3], e[4]): e[1] for e in events if e[0] == "start"}
        out: dict[str, Any] = {}
        explained = set()
        for kind in KINDS:
            marks = [m for m in self.marks if m.kind == kind]
            take, nxt, lost = [], [], 0
            for m in marks:
                claim = next((c for c in claims if c[0] > m.t - 1e-6 and c[1] != m.host and c[2] > m.term), None)
                if claim is None:
                    continue
                explained.add(claim)
                # the harness reads the team's clock late (in lockstep, milliseconds of wall time are seconds of
                # it): the fault came no earlier than the last Lead the new coordinator heard from the old one
                t_fault = max(m.t, heard.get(claim) or m.t)
                take.append(claim[0] - t_fault)
                first = next((s[0] for s in starts if s[1] == claim[2] and s[0] >= claim[0]), None)
                if first is not None:
                    nxt.append(first - t_fault)
                inflight = {(term, ex) for (rob, term, ex), t0 in opened.items()
                            if term == m.term and t0 <= m.t and ends.get((rob, term, ex), (math.inf, ""))[0] > m.t}
                lost += sum(1 for term, ex in inflight if not any(
                    ends.get((r, term, ex), (0, ""))[1] == "success" for r in self.robots))
            out[kind] = {"n": len(marks), "takeovers": len(take), "takeover_p50_s": pct(take, 50),
                         "takeover_p99_s": pct(take, 99), "takeover_max_s": round(max(take), 3) if take else None,
                         "next_case_p50_s": pct(nxt, 50), "next_case_p99_s": pct(nxt, 99), "cases_lost": lost,
                         "phases": {p: sum(1 for m in marks if m.phase == p) for p in PHASES}}
        first = claims[:1]
        false = [c for c in claims if c not in explained and c not in first]
        checked = check_logs(files, grace)
        return {"faults": out, "conflicts": len(checked.violations), "violations": [str(v) for v in
                checked.violations[:5]], "false_takeovers": len(false),
                "false_claims": [[round(t, 3), h, term] for t, h, term in false[:10]],
                "faults_at": [[m.kind, round(m.t, 3), m.host, m.term] for m in self.marks][:10],
                "terms": len({c[2] for c in claims}),
                "executions": checked.executions, "team_clock_s": round(self.watch.t, 1)}


def pct(values: list[float], q: float) -> float | None:
    if not values:
        return None
    v = sorted(values)
    return round(v[min(len(v) - 1, max(0, math.ceil(q / 100 * len(v)) - 1))], 3)


async def measure(base: Path, kinds: tuple[str, ...], n: int, seed: int = 1, realtime: bool = False,
                  netns: bool = False, candidates: tuple[str, ...] = ("1", "2"), hold: float = 3.0,
                  progress: Any = None) -> dict[str, Any]:
    """``n`` faults of each kind, at random moments (search, barriers, execution), one after the other on one
    team; the figures."""
    async with Run(base, candidates=candidates, realtime=realtime, netns=netns, seed=seed) as run:
        await run.until(lambda: run.watch.leader is not None, 90)
        rng = random.Random(seed)
        order = [k for k in kinds for _ in range(n)]
        rng.shuffle(order)
        for k, kind in enumerate(order):
            mark = await run.fault(kind, hold, rng.choice(PHASES))
            await run.follow(hold + 3.0)  # the takeover, the next case, and the faulted one back as a standby
            if progress is not None:
                progress(k + 1, len(order), mark)
        await run.follow(5.0)
    figures = run.figures()
    figures["codes"] = {name: code for name, code in run.codes.items() if code != 0}
    return figures


def trials_with_kill(library: Any, config: Any, n: int, seed: int, candidates: int,
                     messaging: Any = None) -> dict[str, Any]:
    """Experiment 1 with the active coordinator killed mid-trial (once its case runs: barriers or execution),
    in the in-process engine: ``candidates`` coordinator candidates (1: today's single coordinator), the same
    seeded trials whatever their number. A trial succeeds when a case of it ends in success within the trial's
    limit after the kill. A single coordinator never comes back here: the robots play on without cases."""
    lib = trial_library(library)
    out = {"trials": 0, "killed": 0, "succeeded_after": 0, "lost": 0, "recovery_s": []}
    for k in range(n):
        _, ball, specs, engine_seed = trial_setup(lib, config, k, seed)
        specs = list(specs)
        while len(specs) < candidates:  # a robot outside the case, at the side line, that can coordinate
            specs.append(RobotSpec(str(len(specs) + 1), OWN, -1000.0 * len(specs), -config.field.half_width + 300,
                                   1.57))
        ids = [s.id for s in specs]
        eng = Engine(config, lib, specs, CoordinationConfig(), messaging or MessagingConfig(mode="reliable"),
                     ChannelConfig(), seed=engine_seed, behaviours=False, max_executions=1,
                     candidates=tuple(ids[:candidates]))
        eng.sim.referee.reset_on_out = False
        eng.sim.referee.config = eng.sim.referee.config.model_copy(update={"reset_on_penalty_area": False})
        eng.sim.world.place_ball(*ball)
        out["trials"] += 1
        killed_at = None
        while eng.t < TRIAL_LIMIT:
            eng.step()
            host = eng.leader()
            running = (CoordinatorState.WAIT_SYNC, CoordinatorState.EXECUTE)
            if killed_at is None and host is not None and eng.coords[host].state in running:
                eng.crash(eng.coordinator_node(host))
                killed_at = eng.t
                out["killed"] += 1
            if killed_at is not None:
                won = [r for h, c in eng.coords.items() if eng.coordinator_node(h) not in eng.crashed
                       for r in c.records if r.outcome == "success" and r.started > killed_at]
                if won:
                    out["succeeded_after"] += 1
                    out["recovery_s"].append(round(min(r.ended for r in won) - killed_at, 3))
                    break
        else:
            if killed_at is not None:
                out["lost"] += 1
    rec = sorted(out.pop("recovery_s"))
    out["recovery_p50_s"] = pct(rec, 50)
    out["recovery_p90_s"] = pct(rec, 90)
    out["success_after_kill"] = round(out["succeeded_after"] / out["killed"], 3) if out["killed"] else None
    return out
