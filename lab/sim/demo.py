"""A scripted game on the simulated field: the fieldsim demonstration (`casecoord sim`)."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from casecoord.config.field import FieldConfig
from fieldsim.field import Simulation, paper_lineup
from fieldsim.referee import CLASS_NAMES, CLASSES, Referee
from fieldsim.scripted import ScriptedTeam
from lab.watch.scene import FieldFeed, SceneRecorder


@dataclass
class SimResult:
    minutes: float
    frames: int
    wall_s: float
    referee: Referee
    scene: SceneRecorder | None  # the run, for the HTML replay and the GIF (lab.watch)
    drift_episodes: dict[str, int] = field(default_factory=dict)

    @property
    def realtime_factor(self) -> float:
        return self.minutes * 60 / self.wall_s if self.wall_s else float("inf")

    def summary(self) -> dict[str, Any]:
        ref = self.referee
        teams = {}
        for team, c in ref.counts.items():
            if not sum(c.values()):
                continue
            teams[team] = {
                "classes": ref.class_table(team),
                "kicks": {k.removeprefix("kick_"): v for k, v in sorted(c.items()) if k.startswith("kick_")},
                "goals": c["goals"],
            }
        return {
            "minutes": self.minutes,
            "frames": self.frames,
            "wall_s": round(self.wall_s, 3),
            "realtime_factor": round(self.realtime_factor, 1),
            "teams": teams,
            "totals": dict(sorted(ref.totals.items())),
            "drift_episodes": self.drift_episodes,
        }


def run_scripted_game(config: FieldConfig, minutes: float = 60.0, robots: int = 2, opponents: int = 0,
                      seed: int = 0, reset_on_out: bool = True, record: bool = True) -> SimResult:
    """Scripted own robots (walk to the ball, kick; on the true state) against scripted opponents; ``record``: the
    run as a scene (the replay's)."""
    sim = Simulation(config, paper_lineup(robots, opponents), seed=seed, reset_on_out=reset_on_out)
    team = ScriptedTeam(sim.world)
    scene = SceneRecorder("sim", f"scripted: {robots} robots, {opponents} opponents", [], None, config) \
        if record else None
    feed = FieldFeed(sim, scene) if scene is not None else None
    frames = round(minutes * 60 / config.sim.dt)
    senses = sim.senses
    own = [i for i, t in enumerate(sim.world.team) if t == 0]
    t0 = time.perf_counter()
    for _ in range(frames):
        for i in own:  # beliefs keep evolving (drift episodes), as they would for a real team
            senses.perceive(i)
        team.act()
        events = sim.step()
        if feed is not None:
            feed.step(events)
    wall = time.perf_counter() - t0
    drift = {sim.world.ids[i]: senses.localisers[i].episodes for i in own}
    return SimResult(minutes, frames, wall, sim.referee, scene, drift)


def print_summary(result: SimResult) -> None:
    s = result.summary()
    print(f"{s['minutes']:g} simulated minutes, {s['frames']} frames in {s['wall_s']:.1f} s "
          f"({s['realtime_factor']:.0f}x real time)")
    for team, t in s["teams"].items():
        total = sum(v["count"] for v in t["classes"].values())
        if not total:
            continue
        print(f"\n{team} team: {total} classified kicks")
        for cls in CLASSES:
            v = t["classes"][cls]
            print(f"  {CLASS_NAMES[cls]:<13} {v['count']:>5}  {100 * v['share']:5.1f} %")
        print("  kicks by type: " + ", ".join(f"{k} {v}" for k, v in t["kicks"].items()))
    goals = ", ".join(f"{team} {t['goals']}" for team, t in s["teams"].items())
    print(f"\ngoals (the ball over the goal line, between the posts): {goals}")
    print("\n" + ", ".join(f"{k} {v}" for k, v in s["totals"].items()))
    print("localisation drift episodes: " + ", ".join(f"robot {k}: {v}" for k, v in s["drift_episodes"].items()))


def write_log(result: SimResult, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as fh:
        for e in result.referee.log:
            fh.write(json.dumps(e.as_dict()) + "\n")
    return path
