"""A scripted GameController, sans-IO: the SPL GameController's packets (casecoord.domain.gamecontroller: ``RGme``
version 18) following a timeline file, and the controller the field's referee drives. ``casecoord gc``
(:mod:`lab.launch.scripted_gc`) puts them on UDP.

A timeline (TOML) names the two teams and lists what happens when, in seconds from the start::

    home = 1                 # team numbers
    away = 2
    half_seconds = 600       # the half's clock, counted down while PLAYING

    [[events]]
    t = 0
    state = "INITIAL"

    [[events]]
    t = 2
    state = "READY"
    kicking = "home"

    [[events]]
    t = 20
    penalize = [{team = "home", player = 2, penalty = "ILLEGAL_POSITION", secs = 30}]

:class:`ScriptedGameController` is a time in, a packet out. :class:`RefereeGameController` is the one the
field's referee drives (kick-offs after goals, set plays after outs): in process for ``casecoord game
--gamecontroller``, and over the team's keys for ``casecoord gc --referee``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, model_validator

from casecoord.config.loading import Strict, load_model
from casecoord.domain import gamecontroller as gc

State = gc.State
SetPlay = gc.SetPlay
Side = Literal["home", "away"]
PenaltyName = Literal[tuple(n for n in gc.PENALTIES.values() if n != "NONE")]  # type: ignore[valid-type]
READY_SECONDS = 45  # the secondary time of READY (the SPL rules' 45 s to walk to the kick-off positions)
SET_PLAY_SECONDS = 30  # the secondary time of a set play




class Penalize(Strict):
    team: Side
    player: int = Field(ge=1, le=gc.MAX_NUM_PLAYERS)
    penalty: PenaltyName = "REQUEST_FOR_PICKUP"
    secs: int = Field(45, ge=0, le=255)  # till unpenalised (counted down; the player stays penalised at 0)


class Unpenalize(Strict):
    team: Side
    player: int = Field(ge=1, le=gc.MAX_NUM_PLAYERS)


class Event(Strict):
    t: float = Field(ge=0)
    state: State | None = None
    set_play: SetPlay | None = None
    kicking: Literal["home", "away", "none"] | None = None
    goal: Side | None = None
    first_half: bool | None = None
    penalize: list[Penalize] = Field(default_factory=list)
    unpenalize: list[Unpenalize] = Field(default_factory=list)


class Timeline(Strict):
    home: int = Field(1, ge=0, le=254)
    away: int = Field(2, ge=0, le=254)
    players_per_team: int = Field(5, ge=1, le=gc.MAX_NUM_PLAYERS)
    half_seconds: int = Field(600, ge=1, le=32767)
    rate: float = Field(2.0, gt=0, le=100)  # packets per second
    message_budget: int = Field(1200, ge=0, le=65535)
    events: list[Event] = Field(min_length=1)

    @model_validator(mode="after")
    def _ordered(self) -> Timeline:
        if self.home == self.away:
            raise ValueError(f"home and away are both team {self.home}")
        ts = [e.t for e in self.events]
        for k in range(1, len(ts)):
            if ts[k] < ts[k - 1]:
                raise ValueError(f"events[{k}]: t {ts[k]:g} is before events[{k - 1}]'s {ts[k - 1]:g}: list them "
                                 "in time order")
        return self

    @property
    def end(self) -> float:
        return self.events[-1].t


def load_timeline(path: Path) -> Timeline:
    """A timeline file; every way it can be wrong is a :class:`ConfigError` naming the file and the field."""
    return load_model(Path(path), Timeline)  # type: ignore[return-value]


@dataclass
class ScriptedGameController:
    """The game as the timeline says, at any time ``t`` (never going back): :meth:`packet` is what a
    GameController would send at ``t``."""

    timeline: Timeline
    state: str = "INITIAL"
    set_play: str = "NONE"
    kicking: str = "none"
    first_half: bool = True
    score: dict[str, int] = field(default_factory=lambda: {"home": 0, "away": 0})
    penalties: dict[tuple[str, int], tuple[str, float]] = field(default_factory=dict)  # -> (penalty, until)
    secs_remaining: float = 0.0
    number: int = 0
    _next: int = 0
    _t: float = 0.0
    _since: float = 0.0  # when the state or the set play last changed
    _pushed: list[Event] | None = None  # the timeline's events and those pushed since

    def __post_init__(self) -> None:
        self.secs_remaining = float(self.timeline.half_seconds)

    def push(self, event: Event) -> None:
        """One more event, after the timeline's (a referee that drives the controller: RefereeGameController)."""
        if self._pushed is None:
            self._pushed = list(self.timeline.events)
        self._pushed.append(event)

    def advance(self, t: float) -> list[Event]:
        """Apply the events up to ``t``; the events applied."""
        done = []
        events = self.timeline.events if self._pushed is None else self._pushed
        while self._next < len(events) and events[self._next].t <= t:
            e = events[self._next]
            self._next += 1
            self._clock(e.t)
            done.append(e)
            if e.state is not None and e.state != self.state:
                self.state, self._since = e.state, e.t
                if e.state != "PLAYING":
                    self.set_play = "NONE"
            if e.set_play is not None and e.set_play != self.set_play:
                self.set_play, self._since = e.set_play, e.t
            if e.kicking is not None:
                self.kicking = e.kicking
            if e.goal is not None:
                self.score[e.goal] += 1
            if e.first_half is not None:
                self.first_half = e.first_half
            for p in e.penalize:
                self.penalties[(p.team, p.player)] = (p.penalty, e.t + p.secs)
            for u in e.unpenalize:
                self.penalties.pop((u.team, u.player), None)
        self._clock(t)
        return done

    def _clock(self, t: float) -> None:
        """The half's clock up to ``t``: it runs while the game is played (set plays included)."""
        if t > self._t:
            if self.state == "PLAYING":
                self.secs_remaining = max(0.0, self.secs_remaining - (t - self._t))
            self._t = t

    def packet(self, t: float) -> gc.GameControlData:
        self.advance(t)
        tl = self.timeline
        secondary = 0
        if self.state == "READY":
            secondary = max(0, round(READY_SECONDS - (t - self._since)))
        elif self.set_play != "NONE":
            secondary = max(0, round(SET_PLAY_SECONDS - (t - self._since)))
        kicking = {"home": tl.home, "away": tl.away}.get(self.kicking, gc.KICKING_TEAM_NONE)

        def team(side: str, number: int) -> gc.TeamInfo:
            players = []
            for k in range(1, gc.MAX_NUM_PLAYERS + 1):
                pen = self.penalties.get((side, k))
                if pen is None:
                    players.append(gc.RobotInfo())
                else:
                    players.append(gc.RobotInfo(gc.PENALTY_CODES[pen[0]], max(0, min(255, round(pen[1] - t)))))
            return gc.TeamInfo(number, 0 if side == "home" else 1, 4, 1, self.score[side], 0, 0,
                               tl.message_budget, tuple(players))

        p = gc.GameControlData((team("home", tl.home), team("away", tl.away)), self.number & 0xFF,
                               tl.players_per_team, 0, 0, 0, gc.STATES.index(self.state),
                               gc.SET_PLAYS.index(self.set_play), int(self.first_half), kicking,
                               round(self.secs_remaining), secondary)
        self.number += 1
        return p


def describe(e: Event, tl: Timeline) -> str:
    """One line for an event, as the GameController's operator would say it."""
    teams = {"home": f"home (team {tl.home})", "away": f"away (team {tl.away})", "none": "nobody"}
    words = []
    if e.state is not None:
        words.append(e.state)
    if e.set_play is not None:
        words.append(f"set play {e.set_play}")
    if e.kicking is not None:
        words.append(f"kicking {teams[e.kicking]}")
    if e.goal is not None:
        words.append(f"goal for {teams[e.goal]}")
    words += [f"penalise {p.team} {p.player} ({p.penalty}, {p.secs} s)" for p in e.penalize]
    words += [f"unpenalise {u.team} {u.player}" for u in e.unpenalize]
    return ", ".join(words) or "(nothing)"


KICKOFF_READY = 15.0  # s of READY before SET after a goal or at the start (the robots walk to their spots)
KICKOFF_SET = 3.0  # s of SET before PLAYING


_SIDE = {"own": "home", "opponent": "away"}  # the field's teams as the controller names them (our team is home)


class RefereeGameController:
    """A GameController that fieldsim's referee drives (``[referee] restarts = "spl"``): READY, SET and PLAYING for
    the kick-off at the start and after every goal (for the team that conceded), a kick-in, goal kick or corner
    kick after every ball out (for the team that did not touch it last; the set play ends when that team plays
    the ball or after 30 s), FINISHED when the half's clock runs out. Sans-IO: :meth:`observe` takes each frame's
    field events at time ``t``; :meth:`packet` is what it sends then. Our team is home."""

    def __init__(self, team_of: dict[str, str], home: int = 1, away: int = 2, half_seconds: int = 600,
                 players: int = 5, ready: float = KICKOFF_READY, set_: float = KICKOFF_SET, start: float = 0.0) -> None:
        self.team_of = team_of  # robot id -> "own" | "opponent"
        self.timeline = Timeline(home=home, away=away, half_seconds=max(1, min(32767, half_seconds)),
                                 players_per_team=players, events=[Event(t=start, state="INITIAL")])
        self.script = ScriptedGameController(self.timeline)
        self.ready, self.set_ = ready, set_
        self.set_plays: dict[str, int] = {}
        self.kickoffs = 0
        self._kick_off(start + 1.0, "home")

    def _kick_off(self, t: float, side: str) -> None:
        self.kickoffs += 1
        self.script.push(Event(t=t, state="READY", kicking=side))
        self.script.push(Event(t=t + self.ready, state="SET"))
        self.script.push(Event(t=t + self.ready + self.set_, state="PLAYING"))

    def observe(self, t: float, events: list[Any]) -> None:
        """A frame's field events (fieldsim.world.Event) at ``t``."""
        s = self.script
        s.advance(t)
        for e in events:
            kind = e.kind
            if kind == "goal_scored":
                s.push(Event(t=t, goal=_SIDE[e.data["team"]]))
            elif kind == "kick_off" and s.state != "FINISHED":
                self._kick_off(t, _SIDE[e.data["team"]])
            elif kind == "set_play" and s.state == "PLAYING":
                self.set_plays[e.data["set_play"]] = self.set_plays.get(e.data["set_play"], 0) + 1
                s.push(Event(t=t, set_play=e.data["set_play"], kicking=_SIDE[e.data["team"]]))
        s.advance(t)
        if s.set_play != "NONE":
            taker = next((team for team, side in _SIDE.items() if side == s.kicking), None)
            played = any(e.kind in ("kick", "grab") and e.robots and self.team_of.get(e.robots[0]) == taker
                         for e in events)
            if played or t - s._since >= SET_PLAY_SECONDS:
                s.push(Event(t=t, set_play="NONE"))
        if s.state == "PLAYING" and s.secs_remaining <= 0:
            s.push(Event(t=t, state="FINISHED", kicking="none"))
        s.advance(t)

    def packet(self, t: float) -> gc.GameControlData:
        return self.script.packet(t)
