"""Experiment 1 (SPEC §5): single case executions by two robots, classified as the paper did.

Each trial places two robots and the ball at seeded random positions where a 2-robot case applies (the ball
inside the case's scope, each robot a few hundred millimetres from its adapted initial position, facing
anywhere), lets the coordinator retrieve and run exactly one case, and records the outcome: ``success``
(both robots completed their actions), ``timeout``, ``network`` (lost messages) or ``lost_case``.
"""

from __future__ import annotations

import math
import random
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from casecoord.cases.library import CaseEntry, Library
from casecoord.cases.model import GetBall, Shoot
from casecoord.channel import ChannelConfig
from casecoord.config import CoordinationConfig, FieldConfig
from casecoord.messaging import MessagingConfig
from casecoord.retrieval.common import adapted_positions
from fieldsim.world import RobotSpec
from lab.engine import Engine, long_run

OUTCOMES = ("success", "timeout", "network", "lost_case")
TRIAL_LIMIT = 90.0  # simulated seconds before a trial that never ends is stopped


def trial_cases(library: Library) -> list[CaseEntry]:
    """The 2-robot, no-opponent cases whose actions can all complete by design: rebound plays (a robot that
    goes for the ball after its teammate's shot) depend on where the shot ends and are left out."""
    out = []
    for e in library.entries:
        if len(e.case.roles) != 2 or e.case.problem.opponents:
            continue
        shot_by: set[str] = set()
        rebound = False
        for s in e.play.steps:
            if isinstance(s.action, Shoot):
                shot_by.add(s.role)
            elif isinstance(s.action, GetBall) and shot_by - {s.role}:
                rebound = True
        if not rebound:
            out.append(e)
    return out


@dataclass
class TrialResult:
    index: int
    case_id: str | None  # what the coordinator retrieved (None: nothing)
    placed: str  # the case the situation was drawn from
    outcome: str
    detail: str
    seconds: float
    robot_outcomes: dict[str, list[str]] = field(default_factory=dict)
    agreed: bool = True
    stuck: bool = False
    details: dict[str, list[str]] = field(default_factory=dict)


@dataclass
class TrialsReport:
    results: list[TrialResult]
    protocol: str
    channel: ChannelConfig
    seed: int
    traffic: Counter[str] = field(default_factory=Counter)

    def counts(self) -> Counter[str]:
        return Counter(r.outcome for r in self.results)

    def as_json(self) -> dict[str, Any]:
        c = self.counts()
        return {
            "trials": len(self.results),
            "succeeded": c["success"],
            "failed": {k: c[k] for k in OUTCOMES[1:]},
            "protocol": self.protocol,
            "channel": self.channel.describe(),
            "seed": self.seed,
            "agreement": sum(r.agreed for r in self.results),
            "stuck": sum(r.stuck for r in self.results),
            "messages": dict(self.traffic),
        }


def place(entry: CaseEntry, rng: random.Random, config: FieldConfig) -> tuple[tuple[float, float], list[RobotSpec]]:
    """A situation where ``entry`` applies: the ball well inside its scope, the robots near their positions."""
    c = entry.case
    geo = config.field
    for _ in range(100):
        a, r = rng.uniform(-math.pi, math.pi), math.sqrt(rng.random()) * 0.6
        bx = c.problem.ball.x + r * math.cos(a) * c.scope.ball.tau_x
        by = c.problem.ball.y + r * math.sin(a) * c.scope.ball.tau_y
        if geo.inside(bx, by):
            break
    pos = adapted_positions(entry, (bx, by), geo)
    specs = []
    for i, role in enumerate(c.roles):
        x, y, _ = pos[role]
        for _ in range(100):
            ang, d = rng.uniform(-math.pi, math.pi), rng.uniform(250.0, 800.0)
            rx, ry = x + d * math.cos(ang), y + d * math.sin(ang)
            inside = abs(rx) < geo.half_length - 150 and abs(ry) < geo.half_width - 150
            if inside and math.hypot(rx - bx, ry - by) > 350:
                break
        specs.append(RobotSpec(str(i + 1), 0, rx, ry, rng.uniform(-math.pi, math.pi)))
    return (bx, by), specs


def trial_library(library: Library) -> Library:
    """The library the trials run with: the :func:`trial_cases` only, so that the case retrieved can finish."""
    return Library(tuple(trial_cases(library)), library.files, library.config, library.retrieval)


def build_trial(
    library: Library, config: FieldConfig, k: int, messaging: MessagingConfig, channel: ChannelConfig, seed: int,
    coord: CoordinationConfig | None = None, log: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[Engine, CaseEntry]:
    """The engine of trial ``k`` (each trial has its own seeded draw, so any one can be rerun alone).

    ``library`` must already be the :func:`trial_library`.
    """
    rng = random.Random(f"{seed}:trial:{k}")
    entry = rng.choice(library.entries)
    ball, specs = place(entry, rng, config)
    eng = Engine(config, library, specs, coord or CoordinationConfig(), messaging, channel,
                 seed=seed * 100_003 + k, behaviours=False, max_executions=1, on_message=log)
    # no resets in the trials: a kick to goal or out must not move the ball under the robots' feet
    eng.sim.referee.reset_on_out = False
    eng.sim.referee.config = eng.sim.referee.config.model_copy(update={"reset_on_penalty_area": False})
    eng.sim.world.place_ball(*ball)
    return eng, entry


def _finished(e: Engine) -> bool:
    recs = e.coordinator.records
    return bool(recs) and bool(recs[0].outcome) and all(b.state == "WAIT_INFO" for b in e.brains.values())


def run_trials(
    library: Library, config: FieldConfig, n: int, messaging: MessagingConfig, channel: ChannelConfig, seed: int,
    coord: CoordinationConfig | None = None, progress: Callable[[int, TrialResult], None] | None = None,
    log: Callable[[dict[str, Any]], None] | None = None,
) -> TrialsReport:
    """``n`` seeded trials; the same seed gives the same results."""
    lib = trial_library(library)
    results = []
    traffic: Counter[str] = Counter()
    with long_run():
        for k in range(n):
            hook = (lambda m, k=k: log({**m, "trial": k})) if log else None
            eng, entry = build_trial(lib, config, k, messaging, channel, seed, coord, hook)
            eng.run(TRIAL_LIMIT, _finished)
            recs = eng.coordinator.records
            robot_outcomes = {rid: [o.outcome for o in b.outcomes] for rid, b in eng.brains.items()}
            details = {rid: [o.detail for o in b.outcomes] for rid, b in eng.brains.items()}
            if not recs:
                result = TrialResult(k, None, entry.id, "timeout", "no case was retrieved", eng.t, robot_outcomes,
                                     details=details)
            else:
                rec = recs[0]
                outcome = "network" if rec.outcome == "refused" else (rec.outcome or "timeout")
                finals = {o[-1] if o else None for o in robot_outcomes.values()}
                stuck = not rec.outcome or any(b.state != "WAIT_INFO" for b in eng.brains.values())
                result = TrialResult(k, rec.case_id, entry.id, outcome, rec.detail or "did not end", eng.t,
                                     robot_outcomes, agreed=finals == {rec.outcome}, stuck=stuck, details=details)
            if log is not None:
                for tr in eng.transitions():
                    log({"t": tr.t, "event": "transition", "robot": tr.robot, "from": tr.old, "to": tr.new,
                         "why": tr.why, "trial": k})
                log({"t": eng.t, "event": "trial", "trial": k, "case": result.case_id, "outcome": result.outcome,
                     "detail": result.detail})
            for sender, count in eng.traffic.sent.items():
                traffic["sent"] += count
                traffic["bytes"] += eng.traffic.bytes[sender]
            traffic["dropped"] += eng.traffic.dropped
            results.append(result)
            if progress:
                progress(k, result)
    return TrialsReport(results, messaging.mode, channel, seed, traffic)
