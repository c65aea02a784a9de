"""Experiment 1 (docs/experiments.md): single case executions by two robots, classified as the paper did.

Each trial places two robots and the ball at seeded random positions where a 2-robot case applies (the ball
inside the case's scope, each robot a few hundred millimetres from its adapted initial position, facing
anywhere), lets the coordinator retrieve and run exactly one case, and records the outcome: ``success``
(both robots completed their actions), ``timeout``, ``network`` (lost messages) or ``lost_case``.

With a larger team (``robots`` 3 to 7), the others stand at seeded random places on the field, drawn from a
stream of their own (so robots 1 and 2 and the ball are where a 2-robot trial puts them). Retrieval then picks
which two robots play the case, and the trial is judged on those two.
"""

from __future__ import annotations

import math
import random
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from casecoord.cases.library import CaseEntry, Library
from casecoord.cases.trialset import TRIAL_LIMIT, trial_library
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.config.network import ChannelConfig, MessagingConfig
from casecoord.domain.machines import RobotState
from casecoord.retrieval.common import adapted_positions
from fieldsim.world import RobotSpec
from lab.sim.casetable import engine_rows, transition_rows
from lab.sim.engine import Engine, long_run
from lab.watch.scene import EngineFeed

OUTCOMES = ("success", "timeout", "network", "lost_case")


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
    ended: float | None = None  # when the coordinator recorded the outcome (sim s)
    players: tuple[str, ...] = ()  # the robots the case was assigned to

    @property
    def settle(self) -> float | None:
        """Seconds from the coordinator's outcome until every robot was back in WAIT_INFO (None: never)."""
        return None if self.ended is None or self.stuck else max(0.0, self.seconds - self.ended)


@dataclass
class TrialsReport:
    results: list[TrialResult]
    protocol: str
    channel: ChannelConfig
    seed: int
    traffic: Counter[str] = field(default_factory=Counter)
    robots: int = 2  # the team's size

    def counts(self) -> Counter[str]:
        return Counter(r.outcome for r in self.results)

    def timing(self) -> dict[str, float]:
        """Simulated seconds per trial (until every robot was back in WAIT_INFO) and the settle times."""
        secs = sorted(r.seconds for r in self.results)
        settle = sorted(s for r in self.results if (s := r.settle) is not None)
        if not secs:
            return {}
        out = {"seconds_mean": round(sum(secs) / len(secs), 3), "seconds_p95": round(_pct(secs, 0.95), 3),
               "seconds_max": round(secs[-1], 3)}
        if settle:
            out |= {"settle_p95": round(_pct(settle, 0.95), 3), "settle_max": round(settle[-1], 3)}
        return out

    def as_json(self) -> dict[str, Any]:
        c = self.counts()
        return {
            "trials": len(self.results),
            "succeeded": c["success"],
            "failed": {k: c[k] for k in OUTCOMES[1:]},
            "protocol": self.protocol,
            "channel": self.channel.describe(),
            "seed": self.seed,
            "robots": self.robots,
            "placed_robots_played": sum(set(r.players) == {"1", "2"} for r in self.results),
            "agreement": sum(r.agreed for r in self.results),
            "stuck": sum(r.stuck for r in self.results),
            "messages": dict(self.traffic),
            "timing": self.timing(),
        }


def _pct(values: list[float], q: float) -> float:
    """The ``q`` quantile of sorted ``values`` (nearest rank)."""
    return values[min(len(values) - 1, max(0, math.ceil(q * len(values)) - 1))]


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


OTHERS_CLEAR_BALL = 500.0  # mm: a robot outside the case stands at least this far from the ball
OTHERS_CLEAR_ROBOT = 400.0  # mm: and from every other robot


def place_others(specs: list[RobotSpec], ball: tuple[float, float], robots: int, rng: random.Random,
                 config: FieldConfig) -> list[RobotSpec]:
    """``specs`` and robots ``len(specs) + 1`` to ``robots`` at random places on the field, facing anywhere,
    clear of the ball and of each other."""
    geo = config.field
    out = list(specs)
    for rid in range(len(specs) + 1, robots + 1):
        for _ in range(200):
            x = rng.uniform(-geo.half_length + 300, geo.half_length - 300)
            y = rng.uniform(-geo.half_width + 300, geo.half_width - 300)
            if math.hypot(x - ball[0], y - ball[1]) > OTHERS_CLEAR_BALL and all(
                    math.hypot(x - s.x, y - s.y) > OTHERS_CLEAR_ROBOT for s in out):
                break
        out.append(RobotSpec(str(rid), 0, x, y, rng.uniform(-math.pi, math.pi)))
    return out


def trial_setup(library: Library, config: FieldConfig, k: int, seed: int, robots: int = 2
                ) -> tuple[CaseEntry, tuple[float, float], list[RobotSpec], int]:
    """Trial ``k``'s own seeded draw: the case it is placed for, the ball, the team's ``robots`` (two placed for
    the case, the others anywhere: :func:`place_others`), and the seed of its run."""
    rng = random.Random(f"{seed}:trial:{k}")
    entry = rng.choice(library.entries)
    ball, specs = place(entry, rng, config)
    if robots > len(specs):
        specs = place_others(specs, ball, robots, random.Random(f"{seed}:trial:{k}:others"), config)
    return entry, ball, specs, seed * 100_003 + k


def build_trial(
    library: Library, config: FieldConfig, k: int, messaging: MessagingConfig, channel: ChannelConfig, seed: int,
    coord: CoordinationConfig | None = None, log: Callable[[dict[str, Any]], None] | None = None, robots: int = 2,
) -> tuple[Engine, CaseEntry]:
    """The engine of trial ``k`` (each trial has its own seeded draw, so any one can be rerun alone).

    ``library`` must already be the :func:`trial_library`.
    """
    entry, ball, specs, engine_seed = trial_setup(library, config, k, seed, robots)
    return trial_engine(library, config, specs, ball, engine_seed, messaging, channel, coord, log), entry


def trial_engine(
    library: Library, config: FieldConfig, robots: list[RobotSpec], ball: tuple[float, float], seed: int,
    messaging: MessagingConfig, channel: ChannelConfig, coord: CoordinationConfig | None = None,
    log: Callable[[dict[str, Any]], None] | None = None,
) -> Engine:
    """An engine set up as a trial's: robots that only watch the ball until a case, exactly one execution, the
    ball placed, and no resets (a kick to goal or out must not move the ball under the robots' feet)."""
    eng = Engine(config, library, robots, coord or CoordinationConfig(), messaging, channel,
                 seed=seed, behaviours=False, max_executions=1, on_message=log)
    eng.sim.referee.reset_on_out = False
    eng.sim.referee.config = eng.sim.referee.config.model_copy(update={"reset_on_penalty_area": False})
    eng.sim.world.place_ball(*ball)
    return eng


def finished(e: Engine) -> bool:
    """The trial's one execution has an outcome and every robot is back in WAIT_INFO."""
    recs = e.coordinator.records
    return bool(recs) and bool(recs[0].outcome) and all(b.state == RobotState.WAIT_INFO for b in e.brains.values())


def judge(k: int, placed: str, record: tuple[str, str, str] | None, t: float,
          outcomes: dict[str, list[tuple[str, str]]], states: dict[str, str], ended: float | None = None,
          players: tuple[str, ...] | None = None) -> TrialResult:
    """A trial's result from the coordinator's first record (case id, outcome, detail) and each robot's outcomes
    ``(outcome, detail)`` and final state (the same judgement for both engines). ``players``: the robots the
    record's case was assigned to (the robots agree when each of them ended it as the coordinator did); None:
    every robot."""
    robot_outcomes = {rid: [o for o, _ in os_] for rid, os_ in outcomes.items()}
    details = {rid: [d for _, d in os_] for rid, os_ in outcomes.items()}
    if record is None:
        return TrialResult(k, None, placed, "timeout", "no case was retrieved", t, robot_outcomes, details=details)
    case_id, rec_outcome, detail = record
    outcome = "network" if rec_outcome == "refused" else (rec_outcome or "timeout")
    finals = {o[-1] if o else None for rid, o in robot_outcomes.items() if players is None or rid in players}
    stuck = not rec_outcome or any(s != RobotState.WAIT_INFO for s in states.values())
    return TrialResult(k, case_id, placed, outcome, detail or "did not end", t, robot_outcomes,
                       agreed=finals == {rec_outcome}, stuck=stuck, details=details,
                       ended=ended if rec_outcome else None, players=tuple(players or ()))


def run_trials(
    library: Library, config: FieldConfig, n: int, messaging: MessagingConfig, channel: ChannelConfig, seed: int,
    coord: CoordinationConfig | None = None, progress: Callable[[int, TrialResult], None] | None = None,
    log: Callable[[dict[str, Any]], None] | None = None, scene: Any = None, robots: int = 2,
) -> TrialsReport:
    """``n`` seeded trials of a team of ``robots``; the same seed gives the same results. ``scene``: a
    :class:`lab.watch.scene.SceneRecorder` that records them one after the other (each starts 2 s after the last one's
    end, with a ``run`` event)."""
    offset = 0.0
    lib = trial_library(library)
    results = []
    traffic: Counter[str] = Counter()
    with long_run():
        for k in range(n):
            hook = (lambda m, k=k: log({**m, "trial": k})) if log else None
            eng, entry = build_trial(lib, config, k, messaging, channel, seed, coord, hook, robots)
            if scene is None:
                eng.run(TRIAL_LIMIT, finished)
            else:
                scene.note(offset, "run", f"trial {k + 1}: the ball placed for {entry.id}")
                feed = EngineFeed(eng, scene, offset)
                eng.run(TRIAL_LIMIT, finished, feed.step)
                scene.next_sample = -math.inf
                feed.step()
                offset += eng.t + 2.0
            recs = eng.coordinator.records
            record = (recs[0].case_id, recs[0].outcome, recs[0].detail) if recs else None
            result = judge(k, entry.id, record, eng.t,
                           {rid: [(o.outcome, o.detail) for o in b.outcomes] for rid, b in eng.brains.items()},
                           {rid: b.state for rid, b in eng.brains.items()}, recs[0].ended if recs else None,
                           recs[0].robots if recs else None)
            if log is not None:
                executions, robot_outcomes = engine_rows(eng)
                for row in (*transition_rows(eng), *executions, *robot_outcomes):
                    log({**row, "trial": k})
                log({"t": eng.t, "event": "trial", "trial": k, "case": result.case_id, "outcome": result.outcome,
                     "detail": result.detail})
            for sender, count in eng.traffic.sent.items():
                traffic["sent"] += count
                traffic["bytes"] += eng.traffic.bytes[sender]
            traffic["dropped"] += eng.traffic.dropped
            results.append(result)
            if progress:
                progress(k, result)
    return TrialsReport(results, messaging.mode, channel, seed, traffic, robots)
