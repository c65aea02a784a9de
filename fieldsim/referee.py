"""The referee: classifies every kick as a pass, a kick to goal or a free ball (docs/domain.md), counts, and resets.

Operational definitions (ours, so that both teams of the paper's experiment 2 are scored alike):

* **to_goal**: the ball enters the opponent penalty area (or the goal) before any robot touches it again. A
  kick from inside that area counts when the ball leaves over the opponent end line (goal or wide) first.
* **pass**: the next robot to touch (or take hold of) the ball is a teammate of the kicker, while the ball
  still rolls or within ``pass_grace`` seconds after it stopped.
* **free**: anything else: the kicker touches it again, an opponent gets it, the ball goes out, or nobody of
  the team reaches it in time.

As in the paper's experiment 2, a kick to goal counts as the team scoring and, like a ball out, puts the ball
back at the centre with the robots where they are (``reset_on_penalty_area``). Real goals are detected too.

With ``[referee] restarts = "spl"`` the referee restarts as the SPL rules do: after a goal, a kick-off at the
centre for the team that conceded (event ``kick_off``); after a ball out, a set play for the team that did not
touch it last (event ``set_play``), the ball placed on its spot: a kick-in on the touchline where it crossed, a
corner kick at the corner on that side, a goal kick at the corner of the defending team's penalty area.
"""

from __future__ import annotations

from collections import Counter, deque

from casecoord.config.field import RefereeConfig
from fieldsim.world import OPPONENT, OWN, Event, World

CLASSES = ("pass", "to_goal", "free")
CLASS_NAMES = {"pass": "kick to pass", "to_goal": "kick to goal", "free": "free ball"}  # the paper's words
TEAM_NAMES = {OWN: "own", OPPONENT: "opponent"}


class Referee:
    """Watches a :class:`World` frame by frame: call :meth:`observe` with each step's events."""

    def __init__(self, world: World, config: RefereeConfig | None = None, reset_on_out: bool = True,
                 keep: int | None = None) -> None:
        self.world = world
        self.config = config or world.config.referee
        self.reset_on_out = reset_on_out
        self.log: deque[Event] = deque(maxlen=keep)  # the newest ``keep`` events (None: the whole game's)
        self.counts: dict[str, Counter[str]] = {"own": Counter(), "opponent": Counter()}
        self.totals: Counter[str] = Counter()  # outs, scores, goals, resets of the game
        self._team_of = {rid: world.team[i] for i, rid in enumerate(world.ids)}
        self._pending: tuple[str, float, str, bool] | None = None  # kicker, time, type, kicked from inside area
        self._stopped_at: float | None = None
        self._team_of_last = OWN
        self.last_touch: str | None = None  # the team that touched the ball last (touch, grab or kick)

    def observe(self, events: list[Event]) -> list[Event]:
        """Take one frame's world events; returns the referee's own events of this frame (all go to ``log``)."""
        out: list[Event] = []
        if self._pending and self._stopped_at is not None and self.world.t - self._stopped_at > self.config.pass_grace:
            self._classify(out, "free", (), "nobody of the team reached the ball in time")
        if not events:
            if out:
                self.log.extend(out)
            return out
        reset = False
        scored_by: str | None = None  # the team that scored a goal this frame
        for e in events:
            self.log.append(e)
            kind = e.kind
            if kind in ("touch", "grab", "kick"):
                self.last_touch = TEAM_NAMES[self._team_of[e.robots[0]]]
            if kind in ("touch", "grab"):
                self._touched(out, e.robots[0])
            elif kind == "kick":
                if self._pending:
                    self._touched(out, e.robots[0])
                team = self._team_of[e.robots[0]]
                x = e.data["from"][0]
                inside = (x >= self.world.pen_x) if team == OWN else (x <= -self.world.pen_x)
                inside = inside and abs(e.data["from"][1]) <= self.world.pen_hw
                self._pending = (e.robots[0], e.t, e.data["type"], inside)
                self._stopped_at = None
                self.counts[TEAM_NAMES[team]][f"kick_{e.data['type']}"] += 1
            elif kind == "stop":
                if self._pending:
                    self._stopped_at = e.t
            elif kind == "penalty_area":
                if self._pending and not self._pending[3] and self._attacked(e.data["area"]):
                    self._classify(out, "to_goal", (), "entered the penalty area")
                    if self.config.reset_on_penalty_area:
                        self.totals["scores"] += 1
                        out.append(Event(e.t, "score", (), {"team": TEAM_NAMES[self._team_of_last]}))
                        reset = True
            elif kind == "goal":
                scorer = OWN if e.data["goal"] == "opponent" else OPPONENT
                self.counts[TEAM_NAMES[scorer]]["goals"] += 1
                self.totals["goals"] += 1
                out.append(Event(e.t, "goal_scored", (), {"team": TEAM_NAMES[scorer]}))
                if self._pending and self._team_of[self._pending[0]] == scorer:
                    self._classify(out, "to_goal", (), "into the goal")
                reset, scored_by = True, TEAM_NAMES[scorer]
            elif kind == "out":
                if self._pending:
                    attacked_end = "end_opponent" if self._team_of[self._pending[0]] == OWN else "end_own"
                    if self._pending[3] and e.data["line"] == attacked_end:
                        self._classify(out, "to_goal", (), "over the end line from inside the penalty area")
                    else:
                        self._classify(out, "free", (), f"out over {e.data['line']}")
                self.totals[f"out_{e.data['line']}"] += 1
                if self.config.restarts == "spl":
                    if scored_by is None:
                        self._set_play(out, e.data["line"], e.data["at"])
                else:
                    reset = reset or self.reset_on_out
        if reset:
            self._reset(out)
            if self.config.restarts == "spl" and scored_by is not None:  # the team that conceded kicks off
                out.append(Event(self.world.t, "kick_off", (), {"team": "opponent" if scored_by == "own" else "own"}))
        self.log.extend(out)
        return out

    def _set_play(self, out: list[Event], line: str, at: list[float]) -> None:
        """The SPL restart after the ball crossed ``line`` at ``at``: the set play, its team, the ball on its spot."""
        w = self.world
        kicking = "opponent" if self.last_touch == "own" else "own"
        inset = 2 * w.config.field.ball_radius
        x, y = at
        if line.startswith("side"):
            kind, spot = "KICK_IN", (max(-w.hl + inset, min(w.hl - inset, x)), (w.hw - inset) * (1 if y > 0 else -1))
        else:
            end = 1 if line == "end_opponent" else -1  # +1: the end we attack
            defending = "opponent" if end > 0 else "own"
            side = 1 if y > 0 else -1
            if kicking == defending:
                kind, spot = "GOAL_KICK", (end * w.pen_x, side * w.pen_hw)
            else:
                kind, spot = "CORNER_KICK", (end * (w.hl - inset), side * (w.hw - inset))
        self._pending = None
        self._stopped_at = None
        w.place_ball(*spot)
        self.totals[f"set_play_{kind.lower()}"] += 1
        out.append(Event(w.t, "set_play", (), {"set_play": kind, "team": kicking,
                                                 "ball": [round(spot[0], 1), round(spot[1], 1)]}))

    def _attacked(self, area: str) -> bool:
        team = self._team_of[self._pending[0]] if self._pending else OWN
        return area == ("opponent" if team == OWN else "own")

    def _touched(self, out: list[Event], robot: str) -> None:
        if not self._pending:
            return
        kicker, _, kick_type, _ = self._pending
        if robot == kicker and kick_type == "dribble":  # carrying the ball, not a shot: no class
            self._pending = None
            self._stopped_at = None
            self.totals["dribbles"] += 1
        elif robot == kicker:
            self._classify(out, "free", (robot,), "the kicker touched it again")
        elif self._team_of[robot] != self._team_of[kicker]:
            self._classify(out, "free", (robot,), "an opponent got it")
        elif self._stopped_at is None or self.world.t - self._stopped_at <= self.config.pass_grace:
            self._classify(out, "pass", (robot,), "a teammate got it")
        else:
            self._classify(out, "free", (robot,), "a teammate got it too late")

    def _classify(self, out: list[Event], cls: str, others: tuple[str, ...], why: str) -> None:
        assert self._pending is not None
        kicker, t_kick, kick_type, _ = self._pending
        self._team_of_last = self._team_of[kicker]
        self._pending = None
        self._stopped_at = None
        self.counts[TEAM_NAMES[self._team_of_last]][cls] += 1
        out.append(Event(self.world.t, "classified", (kicker, *others), {
            "class": cls, "kick": kick_type, "kicked_at": round(t_kick, 4), "why": why,
            "ball": [round(self.world.bx, 1), round(self.world.by, 1)]}))

    def _reset(self, out: list[Event]) -> None:
        self._pending = None
        self._stopped_at = None
        self.world.place_ball(0.0, 0.0)
        self.totals["resets"] += 1
        out.append(Event(self.world.t, "reset", (), {"ball": [0.0, 0.0]}))

    def class_table(self, team: str = "own") -> dict[str, dict[str, float]]:
        """Counts and shares of the three kick classes for a team."""
        c = self.counts[team]
        total = sum(c[k] for k in CLASSES)
        return {k: {"count": c[k], "share": (c[k] / total if total else 0.0)} for k in CLASSES}
