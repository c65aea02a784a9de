"""Trying one play (`casecoord cases try ID`): the case played N times on the simulated field from its own
problem situation, with experiment 1's noise, and why it fails.

Each run places the ball and the robots as an experiment-1 trial does for this case (the ball within 0.6 of its
scope radii from the case's ball, each robot 250-800 mm from its adapted initial position, facing anywhere) and
the case's opponents near their adapted positions (within 0.4 of their scope radii), then lets the coordinator
retrieve the case (the only one in its library; the assignment cost limit is not applied, so the play is tried
whatever the robots' walk) and the robots execute it once. The robots localise with noise and drift and the
messages go through the channel model, as in the trials. Runs are seeded: the same seed gives the same report.
"""

from __future__ import annotations

import math
import random
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from casecoord.cases.library import CaseEntry, Library
from casecoord.cases.trialset import TRIAL_LIMIT
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig, FieldGeometry
from casecoord.config.network import ChannelConfig, MessagingConfig
from casecoord.retrieval.common import adapt_point
from fieldsim.scripted import Defender, Eyes, Goalie
from fieldsim.world import OPPONENT, RobotSpec
from lab.sim.casetable import ABORTS, engine_rows, reason
from lab.sim.engine import Engine, long_run
from lab.sim.trials import finished, place, trial_engine
from lab.watch.replay import write_replay
from lab.watch.scene import EngineFeed, SceneRecorder, scene_json

RETRIEVE_LIMIT = 10.0  # simulated seconds: a run whose case was not retrieved by then is stopped
OUTCOMES = ("success", *ABORTS, "refused", "not_retrieved", "unfinished")
OPPONENT_MODES = ("scripted", "still")


@dataclass
class Run:
    index: int
    outcome: str  # one of OUTCOMES
    reason: str | None  # why it failed (lab.sim.casetable.reason), None for a success
    seconds: float  # simulated
    ball: tuple[float, float]


@dataclass
class TryReport:
    case_id: str
    roles: int
    seed: int
    protocol: str
    channel: ChannelConfig
    opponents: str
    runs: list[Run]
    digest: str
    replay: SceneRecorder | None = field(default=None, repr=False)  # the runs one after the other
    geometry: FieldGeometry | None = field(default=None, repr=False)

    def counts(self) -> Counter[str]:
        return Counter(r.outcome for r in self.runs)

    @property
    def succeeded(self) -> int:
        return self.counts()["success"]

    def failures(self) -> list[tuple[str, str, list[int]]]:
        """(outcome, reason, the runs) of every way it failed, the most frequent first."""
        groups: dict[tuple[str, str], list[int]] = {}
        for r in self.runs:
            if r.outcome != "success":
                groups.setdefault((r.outcome, r.reason or "-"), []).append(r.index)
        return [(o, why, runs) for (o, why), runs in sorted(groups.items(), key=lambda kv: (-len(kv[1]), kv[0]))]

    def as_json(self) -> dict[str, Any]:
        c = self.counts()
        lo, hi = wilson(self.succeeded, len(self.runs))
        secs = [r.seconds for r in self.runs]
        return {"case": self.case_id, "runs": len(self.runs), "succeeded": self.succeeded,
                "percent": round(100 * self.succeeded / len(self.runs), 1) if self.runs else 0.0,
                "interval95": [round(100 * lo, 1), round(100 * hi, 1)],
                "outcomes": {k: c[k] for k in OUTCOMES if c[k] or k in ("success", *ABORTS)},
                "failures": [{"outcome": o, "reason": why, "runs": runs} for o, why, runs in self.failures()],
                "seconds_mean": round(sum(secs) / len(secs), 2) if secs else 0.0,
                "seed": self.seed, "protocol": self.protocol, "channel": self.channel.describe(),
                "opponents": self.opponents, "digest": self.digest}

    def write_replay(self, path: str | Path) -> Path:
        if self.replay is None:
            raise ValueError("the runs were not recorded")
        j = self.as_json()
        title = (f"casecoord cases try {self.case_id}: {j['succeeded']}/{j['runs']} succeeded "
                 f"(seed {self.seed}, protocol {self.protocol})")
        self.replay.summary = {"case": self.case_id, "runs": j["runs"], "succeeded": j["succeeded"],
                               **{f"failed: {k}": v for k, v in j["outcomes"].items() if k != "success"}}
        return write_replay(scene_json(title, self.geometry, [self.replay.data()]), path)


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success share ``k / n`` (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def one_case_library(library: Library, entry: CaseEntry) -> Library:
    """A library holding only ``entry``, with no assignment cost limit (the run tests the play, not retrieval)."""
    retrieval = library.retrieval.model_copy(update={"max_cost": 1e9})
    return Library((entry,), library.files, library.config, retrieval)


def place_opponents(entry: CaseEntry, ball: tuple[float, float], rng: random.Random,
                    geometry: FieldGeometry) -> list[RobotSpec]:
    """The case's opponents near their positions adapted to ``ball``, facing our goal."""
    case_ball = (entry.case.problem.ball.x, entry.case.problem.ball.y)
    out = []
    for j, (o, tau) in enumerate(zip(entry.case.problem.opponents, entry.case.scope.opponents, strict=True)):
        x, y = adapt_point(o.x, o.y, case_ball, ball, geometry)
        a, r = rng.uniform(-math.pi, math.pi), math.sqrt(rng.random()) * 0.4
        x = min(max(x + r * math.cos(a) * tau.tau_x, -geometry.half_length + 150), geometry.half_length - 150)
        y = min(max(y + r * math.sin(a) * tau.tau_y, -geometry.half_width + 150), geometry.half_width - 150)
        out.append(RobotSpec(f"o{j + 1}", OPPONENT, x, y, math.pi))
    return out


def _script_opponents(eng: Engine, mode: str) -> None:
    """``scripted``: an opponent in front of the goal it defends keeps goal, the others defend; ``still``: none
    moves."""
    w, geo = eng.sim.world, eng.config.field
    players = []
    eyes = Eyes(w, eng.seed)
    if mode == "scripted":
        for i, team in enumerate(w.team):
            if team != OPPONENT:
                continue
            in_box = (w.x[i] > geo.half_length - geo.penalty_area_depth - 200
                      and abs(w.y[i]) < geo.penalty_area_width / 2)
            players.append(Goalie(w, i, eyes) if in_box and not any(isinstance(p, Goalie) for p in players)
                           else Defender(w, i, eyes))
    eng.sim.opponents, eng.sim.eyes = players, eyes


def _done(eng: Engine) -> bool:
    return finished(eng) or (not eng.coordinator.records and eng.t >= RETRIEVE_LIMIT)


def run_try(
    library: Library, entry: CaseEntry, config: FieldConfig, n: int, messaging: MessagingConfig,
    channel: ChannelConfig, seed: int, coord: CoordinationConfig | None = None, opponents: str = "scripted",
    record: bool = False,
) -> TryReport:
    """``n`` seeded runs of ``entry`` from its own problem situation; ``record``: keep an HTML replay of them."""
    if n < 1:
        raise ValueError(f"--n must be at least 1, got {n}")
    if opponents not in OPPONENT_MODES:
        raise ValueError(f"opponents must be one of {', '.join(OPPONENT_MODES)}, got {opponents!r}")
    lib = one_case_library(library, entry)
    if opponents == "still":  # statues contest no ball and win no race (docs/experiments.md): the play itself
        coord = (coord or CoordinationConfig()).model_copy(update={"contest_radius": 0.0, "opponent_speed": 0.0})
    runs: list[Run] = []
    scene = SceneRecorder("try", f"cases try {entry.id}", [], lib, config, coord) if record else None
    offset = 0.0
    frames = round(TRIAL_LIMIT / config.sim.dt)
    with long_run():
        for k in range(n):
            rng = random.Random(f"{seed}:try:{entry.id}:{k}")
            ball, specs = place(entry, rng, config)
            specs += place_opponents(entry, ball, rng, config.field)
            eng = trial_engine(lib, config, specs, ball, seed * 100_003 + k, messaging, channel, coord)
            _script_opponents(eng, opponents)
            feed = None
            if scene is not None:
                scene.note(offset, "run", f"run {k}")
                label = scene.events[-1]  # its outcome is known at the end of the run
                feed = EngineFeed(eng, scene, offset)
            for _ in range(frames):
                eng.step()
                if feed is not None:
                    feed.step()
                if _done(eng):
                    break
            run = _judge(eng, k, ball)
            runs.append(run)
            if scene is not None:
                label["why"] = f"run {k}: {run.outcome}" + (f" ({run.reason})" if run.reason else "")
                scene.next_sample = -math.inf
                feed.step()
                offset += eng.t + 2.0
    return TryReport(entry.id, len(entry.case.roles), seed, messaging.mode, channel, opponents, runs,
                     library.digest, scene, config.field)


def _judge(eng: Engine, k: int, ball: tuple[float, float]) -> Run:
    executions, outcomes = engine_rows(eng)
    if not executions:
        why = f"the coordinator did not retrieve it within {RETRIEVE_LIMIT:g} s"
        if eng.library.entries[0].case.problem.opponents:
            why += (" (an opponent outside its scope, in a pass or shot lane, contesting the ball, or nearer it than "
                    "the robots can set up in time)")
        return Run(k, "not_retrieved", why, eng.t, ball)
    ex = executions[0]
    if not ex["outcome"]:
        return Run(k, "unfinished", f"no outcome within {TRIAL_LIMIT:g} s", eng.t, ball)
    return Run(k, ex["outcome"], reason(ex, outcomes), eng.t, ball)


def print_try(report: TryReport) -> None:
    j = report.as_json()
    n = j["runs"]
    opp = f", opponents {report.opponents}" if report.opponents == "still" else ""
    print(f"{report.case_id}: {n} run{'s' if n != 1 else ''} from its problem situation ({report.roles} "
          f"robot{'s' if report.roles > 1 else ''}), protocol {report.protocol}, seed {report.seed}{opp}")
    lo, hi = j["interval95"]
    print(f"succeeded {j['succeeded']} of {n} = {j['percent']:.0f} % (95 % interval {lo:.0f}-{hi:.0f} %)")
    print(f"\n{'outcome':<14} {'runs':>5} {'share':>8}")
    for k, v in j["outcomes"].items():
        print(f"{k:<14} {v:>5} {100 * v / n:>6.1f} %")
    if j["failures"]:
        print("\nwhy it failed (most often first; runs numbered from 0):")
        for f in j["failures"]:
            runs = f["runs"]
            which = ", ".join(map(str, runs[:12])) + (", ..." if len(runs) > 12 else "")
            print(f"  {len(runs):>3} x {f['outcome']:<13} {f['reason']}")
            print(f"        runs {which}")
    print(f"\nrun length (simulated): mean {j['seconds_mean']:.1f} s")
