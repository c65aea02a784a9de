"""Experiment 2 (docs/experiments.md): a game of two robots of one team, no opponents, with case-based coordination plus
the implicit behaviours (``cbr``) or the implicit behaviours alone (``implicit``).

The ball starts at the centre, the robots in their defence area. After a kick to goal (the ball entering the
opponent penalty area, the paper's "goal") or a ball out, the ball goes back to the centre and the robots stay
where they are. Every kick is classified by the referee as a pass, a kick to goal or a free ball.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from casecoord import accel
from casecoord.cases.library import Library
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.config.network import BudgetConfig, ChannelConfig, MessagingConfig, budget_settings
from casecoord.domain.gamecontroller import game_state, significant
from fieldsim.field import paper_lineup
from fieldsim.referee import CLASS_NAMES, CLASSES
from fieldsim.scripted import goalie_of
from fieldsim.world import OPPONENT, OWN
from lab.sim.casetable import cases_by_id, engine_rows, transition_rows, worst
from lab.sim.engine import Engine, long_run
from lab.sim.gcscript import RefereeGameController
from lab.watch.scene import EngineFeed, SceneRecorder

PAPER_PERCENT = {"cbr": {"pass": 43.0, "to_goal": 31.0, "free": 26.0},
                 "implicit": {"pass": 15.0, "to_goal": 37.0, "free": 48.0}}


@dataclass
class ModeResult:
    mode: str
    minutes: float
    kicks: dict[str, int]  # by the referee's classes: pass, to_goal, free
    cases: dict[str, Any]
    messages: dict[str, int]
    wall_s: float
    per_robot_minute: dict[str, float] = field(default_factory=dict)
    # in process: whether the hot modules ran compiled (casecoord.accel); over Zenoh: frames, CPU, memory (the
    # mode's JSON holds these keys)
    engine: dict[str, Any] = field(default_factory=lambda: {"engine": "inproc", "compiled": accel.active()})
    cases_by_id: dict[str, Any] = field(default_factory=dict)  # lab.sim.casetable.cases_by_id

    @property
    def kicks_to_goal(self) -> int:
        """Kicks to goal: the paper's "goals" (the ball entered the opponent penalty area)."""
        return self.kicks["to_goal"]

    @property
    def percent(self) -> dict[str, float]:
        total = sum(self.kicks.values())
        return {k: (100.0 * v / total if total else 0.0) for k, v in self.kicks.items()}

    def as_json(self) -> dict[str, Any]:
        return {"kicks": self.kicks, "percent": {k: round(v, 2) for k, v in self.percent.items()},
                "kicks_to_goal": self.kicks_to_goal,
                "kicks_to_goal_per_hour": round(self.kicks_to_goal * 60 / self.minutes, 2),
                "cases": self.cases, "cases_by_id": self.cases_by_id, "messages": self.messages,
                "per_robot_minute": self.per_robot_minute,
                "wall_s": round(self.wall_s, 3), "realtime_factor": round(self.minutes * 60 / self.wall_s, 1),
                **self.engine}


def play(
    library: Library, config: FieldConfig, mode: str, minutes: float, seed: int,
    messaging: MessagingConfig | None = None, channel: ChannelConfig | None = None,
    coord: CoordinationConfig | None = None, log: Callable[[dict[str, Any]], None] | None = None,
    budget: BudgetConfig | None = None, progress: Callable[[float, int, int], None] | None = None,
    scene: SceneRecorder | None = None, gamecontroller: bool = False, opponents: int = 0, robots: int = 2,
    goalkeeper: str | None = None,
) -> tuple[ModeResult, Engine]:
    """One game in one mode (``budget``: under a message budget, with the protocol's settings for one;
    ``progress(sim seconds, cases started, kicks)``: called every simulated second). ``log`` takes every message
    as it goes, then every state machine transition, case execution, robot outcome and field event (kicks,
    classified kicks, outs, kicks to goal and the ball put back at the centre). ``scene``: records the game for
    watching (lab.watch.scene). ``gamecontroller``: the referee restarts as the SPL rules do and drives a GameController
    (lab.launch.scripted_gc.RefereeGameController) whose states the team follows: kick-offs after goals, set plays
    after outs. ``opponents``: that many scripted opponents (fieldsim.scripted: a goalie, then defenders); the
    referee then counts real goals (a kick into the penalty area does not reset the ball). ``robots``: our team's
    size (1 to 7; the paper's game has 2). ``goalkeeper``: the robot that keeps goal (robotd.implicit) and plays no
    case."""
    messaging, coord = messaging or MessagingConfig(), coord or CoordinationConfig()
    if gamecontroller:
        config = spl_rules(config)
    elif opponents:
        config = config.model_copy(update={"referee": config.referee.model_copy(
            update={"reset_on_penalty_area": False})})
    if budget is not None:
        messaging, coord = budget_settings(messaging, coord, budget)
    eng = Engine(config, library, paper_lineup(robots, opponents), coord, messaging, channel or ChannelConfig(),
                 seed=seed, cbr=mode == "cbr", behaviours=True, on_message=log, budget=budget,
                 gamecontroller=gamecontroller, goalkeeper=goalkeeper)
    frames = round(minutes * 60 / config.sim.dt)
    chunk = max(1, round(1.0 / config.sim.dt))
    step = eng.step
    if scene is not None:
        feed = EngineFeed(eng, scene)

        def step() -> None:
            eng.step()
            feed.step()
    referee = None
    if gamecontroller:
        referee = RefereeFeed(eng, round(minutes * 60))
        inner = step

        def step() -> None:
            inner()
            referee.step(eng.last_events)
    own = eng.sim.referee.counts["own"]
    with long_run():
        t0 = time.perf_counter()
        for start in range(0, frames, chunk):
            for _ in range(min(chunk, frames - start)):
                step()
            if progress is not None:
                progress(eng.t, len(eng.coordinator.records), sum(own[k] for k in CLASSES))
        wall = time.perf_counter() - t0
    records = eng.coordinator.records
    cases = case_counts(len(records), Counter(r.outcome or "running" for r in records))
    executions, robot_outcomes = engine_rows(eng)
    if log is not None:
        field_rows = [{**e.as_dict(), "event": "field"} for e in eng.events if e.kind != "stop"]
        for row in (*transition_rows(eng), *executions, *robot_outcomes, *field_rows):
            log(row)
    sent = sum(eng.traffic.sent.values())
    size = sum(eng.traffic.bytes.values())
    robots = len(eng.team)
    per = {"messages": round(sent / robots / minutes, 1), "bytes": round(size / robots / minutes, 1)}
    if referee is not None:
        cases["by_game_state"] = referee.figures()
    result = ModeResult(mode, minutes, {k: own[k] for k in CLASSES}, cases,
                        {"sent": sent, "bytes": size, "dropped": eng.traffic.dropped,
                         "packets": eng.traffic.packets, "budget": budget.messages * minutes / budget.minutes
                         if budget is not None else None}, wall, per,
                        cases_by_id=cases_by_id(executions, robot_outcomes))
    if opponents:  # experiment 2 has no real goals to count: its "goals" are kicks to goal
        result.engine = {**result.engine, "goals": {"for": own["goals"], "opponents": opponents,
                                                    "against": eng.sim.referee.counts["opponent"]["goals"],
                                                    **turnovers(eng)}}
    if scene is not None:
        scene.summary = mode_summary(result)
    return result, eng


def turnovers(eng: Engine) -> dict[str, int]:
    """How often the opponents won the ball from us, as the scenarios judge a trial's end: ``lost``, a defender
    took hold of it or kicked it; ``blocked``, the goalie did (fieldsim.scripted.goalie_of). A ball that merely
    bounces off an opponent is not won."""
    w = eng.sim.world
    team = dict(zip(w.ids, w.team, strict=True))
    g = goalie_of(w)
    goalie = None if g is None else w.ids[g]
    out = {"lost": 0, "blocked": 0}
    last = None
    for e in eng.events:
        if e.kind in ("touch", "grab", "kick") and e.robots:
            who = team[e.robots[0]]
            if who == OPPONENT and last == OWN and e.kind != "touch":
                out["blocked" if e.robots[0] == goalie else "lost"] += 1
            last = who
        elif e.kind in ("out", "goal"):
            last = None
    return out


def case_counts(started: int, outcomes: Counter[str]) -> dict[str, Any]:
    """The executions of a game by outcome: started, succeeded, and aborted by the paper's reasons (and the
    others, refused, penalized, game_stopped, when they happen)."""
    aborted = {k: outcomes[k] for k in ("timeout", "network", "lost_case")}
    aborted.update({k: outcomes[k] for k in ("refused", "penalized", "game_stopped") if outcomes[k]})
    return {"started": started, "succeeded": outcomes["success"], "aborted": aborted}


def spl_rules(config: FieldConfig) -> FieldConfig:
    """The field's referee as in an SPL game: set plays after outs, kick-offs after real goals only."""
    ref = config.referee.model_copy(update={"restarts": "spl", "reset_on_penalty_area": False})
    return config.model_copy(update={"referee": ref})


class RefereeFeed:
    """The in-process team under a GameController that the field's referee drives: each frame's field events go
    to a :class:`lab.launch.scripted_gc.RefereeGameController`, and every change of its state to the whole team."""

    def __init__(self, eng: Engine, half_seconds: int) -> None:
        self.eng = eng
        self._state, self._significant = game_state, significant
        self.ctrl = RefereeGameController({r.id: "own" if r.team == OWN else "opponent" for r in eng.robots},
                                          half_seconds=half_seconds, players=max(1, len(eng.team)),
                                          start=eng.t)
        self.robots = tuple(eng.team)
        self.current: Any = None
        self.next = eng.t
        self.changes = 0

    def step(self, events: list[Any]) -> None:
        t = self.eng.t
        if not events and t < self.next:
            return
        self.next = t + 0.25
        self.ctrl.observe(t, events)
        state = self._state(self.ctrl.packet(t), self.ctrl.timeline.home, self.robots, "referee")
        if self._significant(state) != self._significant(self.current):
            self.current = state
            self.changes += 1
            self.eng.game_update(state)

    def figures(self) -> dict[str, Any]:
        """What the GameController saw: the score, kick-offs, set plays, and the cases of our set plays."""
        s = self.ctrl.script
        recs = self.eng.coordinator.records
        lib = self.eng.library
        ours = [r for r in recs if lib.get(r.case_id).case.set_play is not None]
        return {"score": {"own": s.score["home"], "opponent": s.score["away"]}, "kick_offs": self.ctrl.kickoffs,
                "set_plays": dict(self.ctrl.set_plays), "state_changes": self.changes,
                "set_play_cases": {"started": len(ours), "succeeded": sum(r.outcome == "success" for r in ours)},
                "game_stopped": sum(r.outcome == "game_stopped" for r in recs)}


MODE_LABELS = {"cbr": "case-based + implicit (cbr)", "implicit": "implicit only"}


def mode_summary(r: ModeResult) -> dict[str, Any]:
    """The counters of a mode, as a replay's side table shows them."""
    out: dict[str, Any] = {"minutes": r.minutes}
    out.update({CLASS_NAMES[k]: f"{r.kicks[k]} ({r.percent[k]:.1f} %)" for k in CLASSES})
    if r.mode != "implicit":
        c = r.cases
        out.update({"cases started": c["started"], "cases succeeded": c["succeeded"],
                    "cases aborted": sum(c["aborted"].values())})
    return out


def game_json(results: list[ModeResult], minutes: float, seed: int, setting: dict[str, Any] | None = None
              ) -> dict[str, Any]:
    """``setting``: what else says which game this was (the library digest, the engine, the protocol)."""
    return {"minutes": minutes, "seed": seed, **(setting or {}), "modes": {r.mode: r.as_json() for r in results}}


def print_game(results: list[ModeResult]) -> None:
    for r in results:
        total = sum(r.kicks.values())
        print(f"\n{r.mode}: {r.minutes:g} minutes in {r.wall_s:.1f} s ({r.minutes * 60 / r.wall_s:.0f}x real time)")
        print(f"  {'kick class':<13} {'kicks':>6} {'share':>8}   paper")
        for k in CLASSES:
            print(f"  {CLASS_NAMES[k]:<13} {r.kicks[k]:>6} {r.percent[k]:>7.1f} %   {PAPER_PERCENT[r.mode][k]:.0f} %")
        print(f"  {'total':<13} {total:>6}")
        per_hour = r.kicks_to_goal * 60 / r.minutes
        print(f"  kicks to goal (the paper's goals): {r.kicks_to_goal}, {per_hour:.1f} per hour")
        goals = r.engine.get("goals")
        if goals and goals.get("opponents"):
            print(f"  real goals against {goals['opponents']} opponents: {goals['for']} for, {goals['against']} "
                  f"against; the ball won by their defenders {goals['lost']} times, by their goalie "
                  f"{goals['blocked']}")
        c = r.cases
        ab = ", ".join(f"{k} {v}" for k, v in c["aborted"].items())
        if r.mode == "implicit":
            print("  case executions: none (the implicit behaviours alone)")
        else:
            print(f"  case executions: {c['started']} started, {c['succeeded']} succeeded; aborted: {ab}")
        failing = worst(r.cases_by_id)
        if failing:
            print("  plays that failed most (all of them: --json's cases_by_id, or casecoord cases stats LOG):")
            for line in failing:
                print(f"    {line}")
        g = c.get("by_game_state")
        if g is not None:
            sp = ", ".join(f"{k.lower().replace('_', ' ')} {v}" for k, v in sorted(g["set_plays"].items())) or "none"
            print(f"  GameController: goals {g['score']['own']}:{g['score']['opponent']}, {g['kick_offs']} kick-offs, "
                  f"set plays: {sp}; set-play cases {g['set_play_cases']['started']} started, "
                  f"{g['set_play_cases']['succeeded']} succeeded; {g['game_stopped']} cases stopped by the game")
        print(f"  messages per robot per minute: {r.per_robot_minute['messages']:.0f} "
              f"({r.per_robot_minute['bytes']:.0f} bytes)")
        if "packets" in r.messages:
            per20 = r.messages["packets"] * 20 / r.minutes
            budget = r.messages.get("budget")
            within = f", budget {budget:.0f}: {'within' if r.messages['packets'] <= budget else 'OVER'}" \
                if budget else ""
            print(f"  team messages on the air: {r.messages['packets']} ({per20:.0f} per 20 minutes{within})")


def plot_game(results: list[ModeResult], path: str | Path, seed: int | None = None, engine: str = "inproc",
              digest: str | None = None) -> Path:
    """The comparison of the paper's Figure 3: the share of each kick class per approach, beside the paper's."""
    fig = Figure(figsize=(8.0, 4.8))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    colours = {"cbr": "#1e88e5", "implicit": "#fb8c00"}
    names = MODE_LABELS
    width = 0.38
    top = 0.0
    for m, r in enumerate(results):
        for c, cls in enumerate(CLASSES):
            x = c + (m - (len(results) - 1) / 2) * width
            share, paper = r.percent[cls], PAPER_PERCENT[r.mode][cls]
            ax.bar(x, share, width * 0.9, color=colours[r.mode], edgecolor="black", linewidth=0.6)
            ax.plot([x - width * 0.45, x + width * 0.45], [paper] * 2, color="black", linestyle="--", linewidth=1.3)
            label_y = max(share, paper) + 1.5  # above both the bar and the paper's line
            top = max(top, label_y)
            ax.text(x, label_y, f"{share:.0f} %\n{r.kicks[cls]} kicks", ha="center", va="bottom", fontsize=7.5)
    ax.set_xticks(range(len(CLASSES)), [CLASS_NAMES[c] for c in CLASSES])
    ax.set_ylabel("share of the team's kicks (%)")
    ax.set_ylim(0, max(100.0, top + 12))
    handles = [Patch(facecolor=colours[r.mode], edgecolor="black", label=f"ours: {names[r.mode]}") for r in results]
    handles.append(Line2D([], [], color="black", linestyle="--", label="the paper (Ros & Veloso), Figure 3"))
    ax.legend(handles=handles, loc="upper right", fontsize=8, frameon=False)
    minutes = results[0].minutes if results else 0
    where = f"seed {seed}, " if seed is not None else ""
    lib = f", library {digest[:12]}" if digest else ""
    ax.set_title(f"Kick classes in a {minutes:g}-minute game ({where}{engine} engine{lib})", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path
