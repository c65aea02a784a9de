"""``casecoord scenarios``: the 2-vs-2 scenarios of the paper's lineage (Ros et al., AIJ 2009): two attackers
against a defender and a goalie (fieldsim.scripted), from four starting situations, the case-based team against
the implicit one on the same seeds (docs/experiments.md).

Each trial starts from its scenario's positions, moved by up to ``JITTER`` mm (seeded), and ends with the first
of: ``goal`` (the ball in the goal), ``blocked`` (the goalie took hold of the ball or kicked it), ``lost`` (a
defender took hold of it), ``out`` (over a line), ``timeout`` (``LIMIT`` simulated seconds). A trial's seed is
derived from the base seed, the scenario and the trial's number, so both modes meet the same starts.
"""

from __future__ import annotations

import math
import random
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from casecoord.cases.library import Library
from casecoord.config.field import FieldConfig
from casecoord.config.network import protocol_settings
from fieldsim.referee import CLASSES
from fieldsim.world import OPPONENT, OWN, RobotSpec
from lab.sim.engine import Engine

OUTCOMES = ("goal", "blocked", "out", "lost", "timeout")
LIMIT = 45.0  # simulated seconds a trial may last
JITTER = 120.0  # mm every robot and the ball may be moved from the scenario's positions


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    ball: tuple[float, float]
    attackers: tuple[tuple[float, float, float], ...]  # x, y (mm), theta (degrees)
    defender: tuple[float, float]
    goalie: tuple[float, float] = (2520.0, 0.0)


SCENARIOS = (
    Scenario("centre-midfield", "the ball in the middle of midfield, the defender in front of it",
             (0.0, 0.0), ((-300.0, 0.0, 0.0), (-200.0, 900.0, 0.0)), (1100.0, 0.0)),
    Scenario("wing-midfield", "the ball on a side in midfield, the defender inside it",
             (0.0, 1100.0), ((-300.0, 1100.0, 0.0), (-200.0, -300.0, 0.0)), (1000.0, 700.0)),
    Scenario("centre-box", "the ball in the middle just outside the penalty area, the defender on it",
             (1450.0, 0.0), ((1150.0, 0.0, 0.0), (1000.0, 900.0, 0.0)), (1900.0, -150.0)),
    Scenario("wing-box", "the ball on a side beside the penalty area, the defender between it and the goal",
             (1450.0, 1100.0), ((1150.0, 1100.0, 0.0), (1100.0, -200.0, 0.0)), (1850.0, 800.0)),
)


def scenario_config(config: FieldConfig) -> FieldConfig:
    """The field as a scenario needs it: the referee reports, nothing resets (the first event ends the trial)."""
    ref = config.referee.model_copy(update={"reset_on_penalty_area": False, "restarts": "centre"})
    return config.model_copy(update={"referee": ref})


def trial_seed(seed: int, scenario: int, trial: int) -> int:
    return (seed * 1_000_003 + scenario * 10_007 + trial) % 2**31


def lineup(s: Scenario, rng: random.Random) -> tuple[list[RobotSpec], tuple[float, float]]:
    def j() -> float:
        return rng.uniform(-JITTER, JITTER)

    ours = [RobotSpec(str(k + 1), OWN, x + j(), y + j(), math.radians(th)) for k, (x, y, th) in enumerate(s.attackers)]
    theirs = [RobotSpec("g", OPPONENT, s.goalie[0], s.goalie[1] + j(), math.pi),
              RobotSpec("d", OPPONENT, s.defender[0] + j(), s.defender[1] + j(), math.pi)]
    return ours + theirs, (s.ball[0] + j(), s.ball[1] + j())


def outcome(events: list[Any]) -> str | None:
    for e in events:
        if e.kind == "goal":
            return "goal" if e.data["goal"] == "opponent" else "lost"  # an own goal: the ball lost, and worse
        if e.kind == "out":
            return "out"
        if e.kind in ("grab", "kick") and e.robots:
            if e.robots[0] == "g":
                return "blocked"
            if e.robots[0] == "d":
                return "lost"
    return None


def run_trial(library: Library, config: FieldConfig, s: Scenario, mode: str, seed: int,
              protocol: str = "reliable") -> dict[str, Any]:
    """One trial: its outcome, when, and the team's passes (the referee's kick classes)."""
    messaging, coord = protocol_settings(protocol)
    specs, ball = lineup(s, random.Random(seed))
    eng = Engine(config, library, specs, coord, messaging, seed=seed, cbr=mode == "cbr")
    eng.sim.world.place_ball(*ball)
    frames = round(LIMIT / config.sim.dt)
    got = None
    for _ in range(frames):
        got = outcome(eng.step())
        if got is not None:
            break
    own = eng.sim.referee.counts["own"]
    return {"outcome": got or "timeout", "t": round(eng.t, 2), "passes": own["pass"],
            "kicks": {k: own[k] for k in CLASSES}, "cases": len(eng.coordinator.records)}


def run_scenarios(library: Library, config: FieldConfig, modes: list[str], n: int, seed: int,
                  progress: Any = None) -> dict[str, Any]:
    """Every scenario ``n`` times in every mode; the JSON the command writes."""
    config = scenario_config(config)
    out: dict[str, Any] = {"modes": {}, "n": n, "seed": seed, "limit_s": LIMIT,
                           "scenarios": {s.name: s.description for s in SCENARIOS}}
    t0 = time.perf_counter()
    for mode in modes:
        total: Counter[str] = Counter()
        by: dict[str, Any] = {}
        passes = trials = cases = 0
        for k, s in enumerate(SCENARIOS):
            got: Counter[str] = Counter()
            sp = 0
            for i in range(n):
                r = run_trial(library, config, s, mode, trial_seed(seed, k, i))
                got[r["outcome"]] += 1
                sp += r["passes"]
                cases += r["cases"]
                if progress is not None:
                    progress(mode, s.name, i + 1, n)
            by[s.name] = {"trials": n, "outcomes": {o: got[o] for o in OUTCOMES}, "passes": sp}
            total.update(got)
            passes += sp
            trials += n
        out["modes"][mode] = {"trials": trials, "outcomes": {o: total[o] for o in OUTCOMES}, "passes": passes,
                              "cases": cases if mode == "cbr" else 0, "by_scenario": by}
    out["wall_s"] = round(time.perf_counter() - t0, 2)
    return out


def table(result: dict[str, Any]) -> str:
    rows = [f"{'scenario':<16} {'mode':<9} {'trials':>6} " + " ".join(f"{o:>8}" for o in OUTCOMES) + f" {'passes':>7}"]
    for mode, m in result["modes"].items():
        for name, b in m["by_scenario"].items():
            rows.append(f"{name:<16} {mode:<9} {b['trials']:>6} " +
                        " ".join(f"{b['outcomes'][o]:>8}" for o in OUTCOMES) + f" {b['passes']:>7}")
    for mode, m in result["modes"].items():
        t = m["trials"]
        rows.append(f"{'all':<16} {mode:<9} {t:>6} " + " ".join(
            f"{m['outcomes'][o] / t * 100:>7.0f}%" if t else f"{0:>8}" for o in OUTCOMES) + f" {m['passes']:>7}")
    return "\n".join(rows)


def plot(result: dict[str, Any], path: str | Path) -> Path:
    """The share of each outcome per mode, all scenarios together, and per scenario the goal share."""
    fig = Figure(figsize=(10.0, 4.2))
    FigureCanvasAgg(fig)
    colours = {"cbr": "#1e88e5", "implicit": "#fb8c00"}
    modes = list(result["modes"])
    width = 0.8 / max(1, len(modes))
    ax = fig.add_subplot(1, 2, 1)
    for m, mode in enumerate(modes):
        r = result["modes"][mode]
        shares = [100.0 * r["outcomes"][o] / r["trials"] if r["trials"] else 0.0 for o in OUTCOMES]
        xs = [k + (m - (len(modes) - 1) / 2) * width for k in range(len(OUTCOMES))]
        ax.bar(xs, shares, width * 0.9, color=colours.get(mode, "grey"), edgecolor="black", linewidth=0.5,
               label=mode)
        for x, v in zip(xs, shares, strict=True):
            ax.text(x, v + 1, f"{v:.0f}", ha="center", va="bottom", fontsize=7)
    ax.set_xticks(range(len(OUTCOMES)), OUTCOMES)
    ax.set_ylabel("share of trials (%)")
    ax.set_title("outcomes, all scenarios", fontsize=9)
    ax.legend(fontsize=8, frameon=False)
    ax2 = fig.add_subplot(1, 2, 2)
    names = list(result["scenarios"])
    for m, mode in enumerate(modes):
        by = result["modes"][mode]["by_scenario"]
        shares = [100.0 * by[s]["outcomes"]["goal"] / by[s]["trials"] if by[s]["trials"] else 0.0 for s in names]
        xs = [k + (m - (len(modes) - 1) / 2) * width for k in range(len(names))]
        ax2.bar(xs, shares, width * 0.9, color=colours.get(mode, "grey"), edgecolor="black", linewidth=0.5)
    ax2.set_xticks(range(len(names)), names, fontsize=8)
    ax2.set_ylabel("goals (% of trials)")
    ax2.set_title("goals per scenario", fontsize=9)
    fig.suptitle(f"2 vs 2 (a defender and a goalie): {result['n']} trials per scenario, seed {result['seed']}",
                 fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path
