"""Deterministic simulation testing of the failover (docs/failover.md), as FoundationDB and TigerBeetle test
their protocols: the real :class:`~retrieverd.core.Coordinator` and :class:`~robotd.core.RobotBrain` objects
(2 or 3 coordinator candidates, 2 to 4 robots) in the in-process engine, under a seeded scheduler that crashes,
hangs and restarts coordinators and robots, splits the team into partitions and heals them, and loses,
duplicates and reorders messages. :class:`lab.verify.invariants.Checker` checks the invariants after every frame.

Everything is drawn from the seed: the team, the protocol, the channel, the faults and their times. The same
seed replays exactly (``casecoord dst --seed N``), so a failing seed is a reproducible bug report.
"""

from __future__ import annotations

import multiprocessing
import random
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from casecoord.cases.library import Library
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.config.network import ChannelConfig, MessagingConfig
from fieldsim.world import OWN, RobotSpec
from lab.sim.engine import Engine
from lab.verify.invariants import Checker, Violation

# shorter deadlines than a game's: every execution ends within the quiet tail
DST_COORD = CoordinationConfig(adapt_margin=2.0, action_margin=2.0, sync_wait=5.0, end_wait=3.0)
QUIET = 90.0  # s at most without faults at the end, until every execution ended (the deadlines' bound)
KINDS = ("crash", "hang", "robot_crash", "partition", "duplicate", "reorder", "burst_loss")


@dataclass
class Fault:
    t: float
    kind: str
    target: Any
    duration: float

    def __str__(self) -> str:
        return f"{self.t:.2f}s {self.kind} {self.target} for {self.duration:.2f}s"


@dataclass
class SeedResult:
    seed: int
    robots: int
    candidates: tuple[str, ...]
    protocol: str
    faults: list[Fault]
    violations: list[Violation]
    executions: int
    ended: int
    terms: int
    sim_s: float
    takeovers: list[float] = field(default_factory=list)  # s from a leader's crash or hang to the next claim

    @property
    def ok(self) -> bool:
        return not self.violations


def plan(seed: int, seconds: float) -> tuple[int, tuple[str, ...], str, ChannelConfig, list[Fault]]:
    """The seed's team and faults: robots, candidates in order, protocol, channel, the fault schedule."""
    rng = random.Random(seed)
    robots = rng.randint(2, 4)
    ids = [str(k + 1) for k in range(robots)]
    candidates = tuple(rng.sample(ids, rng.randint(2, min(3, robots))))
    protocol = rng.choice(("simple", "reliable"))
    channel = ChannelConfig(loss=rng.choice((0.0, 0.0, 0.05, 0.2)), latency=rng.choice((0.0, 0.01, 0.05)),
                            jitter=rng.choice((0.0, 0.02)))
    faults = []
    for _ in range(rng.randint(1, 6)):
        kind = rng.choice(KINDS)
        t = rng.uniform(1.0, seconds)
        d = rng.uniform(0.2, 6.0)
        if kind in ("crash", "hang"):
            target: Any = rng.choice(candidates)
        elif kind == "robot_crash":
            target = rng.choice(ids)
        elif kind == "partition":
            hosts = ids[:]
            rng.shuffle(hosts)
            cut = rng.randint(1, len(hosts) - 1)
            target = (tuple(sorted(hosts[:cut])), tuple(sorted(hosts[cut:])))
        else:
            target = round(rng.uniform(0.1, 0.5), 2)  # duplication, reordering or loss rate
        faults.append(Fault(round(t, 3), kind, target, round(d, 3)))
    faults.sort(key=lambda f: f.t)
    return robots, candidates, protocol, channel, faults


def lineup(robots: int) -> list[RobotSpec]:
    return [RobotSpec(str(k + 1), OWN, -1900.0 + 300 * (k // 2), (-500.0, 500.0)[k % 2] * (1 + k // 2), 0.0)
            for k in range(robots)]


def run_seed(seed: int, library: Library, config: FieldConfig, seconds: float = 20.0, quiet: float = QUIET,
             each: Callable[[Engine], None] | None = None) -> SeedResult:
    """One seed: ``seconds`` of play under its faults, then healed and with no new case until every execution
    ended (at most ``quiet`` seconds), the invariants checked after every frame."""
    robots, candidates, protocol, channel, faults = plan(seed, seconds)
    checker = Checker()
    eng = Engine(config, library, lineup(robots), DST_COORD, MessagingConfig(mode=protocol), channel, seed=seed,
                 candidates=candidates, on_event=checker.feed)
    noise = random.Random(seed ^ 0x5EED)
    active: dict[str, float] = {}  # message perturbations in force: kind -> rate

    def perturb(t: float, src: str, dst: str, arrivals: list[float]) -> list[float]:
        if not arrivals:
            return arrivals
        if "burst_loss" in active and noise.random() < active["burst_loss"]:
            return []
        if "reorder" in active and noise.random() < active["reorder"]:
            arrivals = [a + noise.uniform(0.0, 0.3) for a in arrivals]
        if "duplicate" in active and noise.random() < active["duplicate"]:
            arrivals = [*arrivals, arrivals[0] + noise.uniform(0.0, 0.2)]
        return arrivals

    eng.perturb = perturb
    undo: list[tuple[float, Callable[[], None]]] = []
    leader_faults: list[float] = []  # when the host of the active coordinator failed
    claims_seen = 0
    takeovers: list[float] = []
    pending = list(faults)
    end = seconds + quiet  # at the latest: every execution must have ended by then
    while eng.t < end and (eng.t < seconds + 1.0 or checker.open):
        t = eng.t
        while pending and pending[0].t <= t:
            f = pending.pop(0)
            if f.kind in ("crash", "hang"):
                node = eng.coordinator_node(f.target)
                if eng.leader() == f.target:
                    leader_faults.append(t)
                if f.kind == "crash":
                    eng.crash(node)
                    undo.append((t + f.duration, lambda n=node: eng.restart(n)))
                else:
                    eng.hang(node)
                    undo.append((t + f.duration, lambda n=node: eng.resume(n)))
            elif f.kind == "robot_crash":
                eng.crash(f.target)
                undo.append((t + f.duration, lambda n=f.target: eng.restart(n)))
            elif f.kind == "partition":
                eng.partition([set(f.target[0]), set(f.target[1])])
                undo.append((t + f.duration, lambda: eng.partition(None)))
            else:
                active[f.kind] = f.target
                undo.append((t + f.duration, lambda k=f.kind: active.pop(k, None)))
        if t >= seconds:  # the quiet tail: everything healed, no new case, what runs may end
            if undo or active or eng.max_executions != 0:
                eng.quiesce()
            for _, fn in undo:
                fn()
            undo.clear()
            active.clear()
        else:
            due = [u for u in undo if u[0] <= t]
            for u in due:
                undo.remove(u)
                u[1]()
        eng.step()
        if each is not None:
            each(eng)
        claims = eng.claims()
        if len(claims) > claims_seen:
            for ct, _, _ in claims[claims_seen:]:
                while leader_faults and leader_faults[0] <= ct:
                    takeovers.append(ct - leader_faults.pop(0))
            claims_seen = len(claims)
    violations = checker.finish(eng.t)
    return SeedResult(seed, robots, candidates, protocol, faults, violations, checker.executions, checker.ended,
                      len(checker.claims), eng.t, takeovers)


_WORKER: tuple[Library, FieldConfig, float] | None = None


def _init(library: Library, config: FieldConfig, seconds: float) -> None:
    """A worker: the seeds' inputs, and the default signal dispositions (a handler the parent process installed,
    say a daemon's clean exit on SIGTERM, would let pool.terminate() wait for a worker that does not end)."""
    global _WORKER
    _WORKER = (library, config, seconds)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle


def _one(seed: int) -> SeedResult:
    library, config, seconds = _WORKER
    return run_seed(seed, library, config, seconds)


def run_seeds(library: Library, config: FieldConfig, first: int = 0, count: int | None = None,
              budget_s: float | None = None, seconds: float = 8.0, workers: int = 1,
              progress: Callable[[SeedResult], None] | None = None) -> list[SeedResult]:
    """Seeds ``first``, ``first + 1``, ...: ``count`` of them, or as many as fit in ``budget_s`` of wall time
    (at least ``count`` when both are given), on ``workers`` processes. Each seed's result depends on the seed
    alone, so the number of workers changes only how many fit."""
    t0 = time.perf_counter()
    out: list[SeedResult] = []

    def more() -> bool:
        if budget_s is None:
            return len(out) < (count or 1)
        return time.perf_counter() - t0 < budget_s or (count is not None and len(out) < count)

    if workers <= 1:
        seed = first
        while more():
            out.append(run_seed(seed, library, config, seconds))
            if progress is not None:
                progress(out[-1])
            seed += 1
        return out
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(workers, _init, (library, config, seconds)) as pool:
        limit = first + (count if budget_s is None else 10**7)
        for r in pool.imap(_one, range(first, limit), chunksize=4):
            out.append(r)
            if progress is not None:
                progress(r)
            if not more():
                pool.terminate()
                break
    return out


def describe(r: SeedResult) -> str:
    """A seed's set-up and faults, for a bug report."""
    lines = [f"seed {r.seed}: {r.robots} robots, candidates {list(r.candidates)}, {r.protocol} protocol, "
             f"{r.executions} executions, {r.terms} terms"]
    lines += [f"  fault {f}" for f in r.faults]
    lines += [f"  VIOLATION {v}" for v in r.violations]
    return "\n".join(lines)
