"""``casecoord gc``: a scripted GameController for tests and demos. It sends the SPL GameController's packets
(casecoord.domain.gamecontroller: ``RGme`` version 18) to an address, following a timeline file, and prints the return
packets (``RGrt`` version 4) the robots send back.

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

:class:`ScriptedGameController` is sans-IO (a time in, a packet out); :func:`run` puts it on UDP.
:class:`RefereeGameController` is the one the field's referee drives (kick-offs after goals, set plays after
outs): in process for ``casecoord game --gamecontroller``, and over the team's keys for ``casecoord gc
--referee`` (:func:`run_referee`).
"""

from __future__ import annotations

import asyncio
import json
import socket
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from casecoord.config.loading import load_model
from casecoord.domain import gamecontroller as gc

State = gc.State
SetPlay = gc.SetPlay
Side = Literal["home", "away"]
PenaltyName = Literal[tuple(n for n in gc.PENALTIES.values() if n != "NONE")]  # type: ignore[valid-type]
READY_SECONDS = 45  # the secondary time of READY (the SPL rules' 45 s to walk to the kick-off positions)
SET_PLAY_SECONDS = 30  # the secondary time of a set play


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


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
    penalize: list[Penalize] = []
    unpenalize: list[Unpenalize] = []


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


class _Returns(asyncio.DatagramProtocol):
    def __init__(self, on: Callable[[bytes, tuple[str, int]], None]) -> None:
        self.on = on

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.on(data, addr)


async def run(timeline: Timeline, to: tuple[str, int], returns: tuple[str, int] | None, speed: float = 1.0,
              linger: float = 1.0, say: Callable[[str], None] = print, verbose: bool = False) -> dict[str, Any]:
    """Send the timeline's packets to ``to`` (broadcast allowed) at its rate, ``speed`` times as fast as written;
    listen for return packets on ``returns``; the figures at the end."""
    loop = asyncio.get_running_loop()
    script = ScriptedGameController(timeline)
    got: dict[str, int] = {}
    bad: dict[str, int] = {}
    last: dict[str, gc.ReturnData] = {}
    t0 = time.monotonic()

    def on_return(data: bytes, addr: tuple[str, int]) -> None:
        try:
            r = gc.decode_return(data)
        except gc.PacketError as exc:
            bad[str(exc)] = bad.get(str(exc), 0) + 1
            return
        who = f"{r.team_num}/{r.player_num}"
        if who not in got or verbose:
            x, y, th = r.pose
            say(f"t={(time.monotonic() - t0) * speed:7.1f} s  return from team {r.team_num} player {r.player_num} "
                f"at {addr[0]}: pose ({x:.0f}, {y:.0f}, {th:.2f}), ball {r.ball_age:.1f} s old, "
                f"{'fallen' if r.fallen else 'up'}")
        got[who] = got.get(who, 0) + 1
        last[who] = r

    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
    sender.setblocking(False)
    listener = None
    if returns is not None:
        try:
            listener, _ = await loop.create_datagram_endpoint(lambda: _Returns(on_return), local_addr=returns,
                                                              reuse_port=True)
        except OSError as exc:
            sender.close()
            raise OSError(f"--bind {returns[0]} --returns {returns[1]}: cannot listen there "
                          f"({exc.strerror or exc})") from None
    sent = 0
    try:
        period = 1.0 / timeline.rate
        while True:
            t = (time.monotonic() - t0) * speed
            for e in script.advance(t):
                say(f"t={e.t:7.1f} s  {describe(e, timeline)}")
            try:
                sender.sendto(script.packet(t).encode(), to)
            except OSError as exc:
                raise OSError(f"--to {to[0]}:{to[1]}: cannot send there ({exc.strerror or exc})") from None
            sent += 1
            if t >= timeline.end + linger * speed:
                break
            await asyncio.sleep(period / speed)
    finally:
        sender.close()
        if listener is not None:
            listener.close()
    return {"packets_sent": sent, "returns": dict(sorted(got.items())), "bad_returns": bad,
            "last": {k: {"pose": list(r.pose), "ball_age": r.ball_age, "ball": list(r.ball), "fallen": r.fallen}
                     for k, r in sorted(last.items())},
            "score": dict(script.score), "state": script.state}


def main_referee(args: Any) -> int:
    """``casecoord gc --referee``: exit 0 when stopped or the field's game ended, 2 for a config that cannot work,
    3 without a network to join or an address to send to."""
    import signal

    from lab.launch.processes import team_or_say

    team = team_or_say(args.config, "casecoord gc")
    if team is None:
        return 2
    if team.field.referee.restarts != "spl":
        print("casecoord gc: the field's referee puts the ball back at the centre after outs ([referee] restarts = "
              "\"centre\"): there will be kick-offs but no set plays; set restarts = \"spl\" in the field config for "
              "them", file=sys.stderr)
    host, _, port = args.to.rpartition(":")
    print(f"casecoord gc: fieldsim's referee of team {team.name} drives the packets to {host}:{port}", flush=True)

    async def go() -> dict[str, Any]:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, stop.set)
        return await run_referee(team, (host, int(port)), lambda s: print(s, flush=True), stop)

    try:
        out = asyncio.run(go())
    except OSError as exc:
        print(f"casecoord gc: {exc}", file=sys.stderr)
        return 3
    if "exit" in out:
        return out["exit"]
    print(f"sent {out['packets_sent']} packets; score {out['score'].get('home', 0)}:{out['score'].get('away', 0)}, "
          f"{out['kick_offs']} kick-offs, set plays {out['set_plays'] or 'none'}")
    if args.json:
        print(json.dumps(out))
    return 0


def main(args: Any) -> int:
    """``casecoord gc`` (lab.cli parses the options)."""
    if args.referee:
        if args.timeline is not None:
            print("casecoord gc: give a TIMELINE or --referee, not both", file=sys.stderr)
            return 2
        return main_referee(args)
    if args.timeline is None:
        print("casecoord gc: give a TIMELINE file, or --referee to follow fieldsim's referee", file=sys.stderr)
        return 2
    timeline = load_timeline(args.timeline)
    host, _, port = args.to.rpartition(":")
    returns = None if args.returns == 0 else (args.bind, args.returns)
    print(f"casecoord gc: {len(timeline.events)} events over {timeline.end:g} s to {host}:{port} at "
          f"{timeline.rate:g} packets/s" + (f", return packets on {args.bind}:{args.returns}" if returns else ""),
          flush=True)
    try:
        out = asyncio.run(run(timeline, (host, int(port)), returns, args.speed, say=lambda s: print(s, flush=True),
                              verbose=args.verbose))
    except BrokenPipeError:
        raise
    except OSError as exc:
        print(f"casecoord gc: {exc}", file=sys.stderr)
        return 3
    print(f"sent {out['packets_sent']} packets; return packets: "
          + (", ".join(f"team {k.split('/')[0]} player {k.split('/')[1]}: {n}" for k, n in out["returns"].items())
             or "none") + (f"; bad ones: {out['bad_returns']}" if out["bad_returns"] else ""))
    if args.json:
        print(json.dumps(out))
    return 0


class _FieldEvent:
    """A field event as fieldsim puts it on ``field`` (its ``as_dict``), with the attributes the controller reads."""

    __slots__ = ("data", "kind", "robots")

    def __init__(self, d: dict[str, Any]) -> None:
        self.kind = d.get("kind", "")
        self.robots = tuple(str(r) for r in d.get("robots", ()))
        self.data = d


async def run_referee(team: Any, to: tuple[str, int], say: Callable[[str], None] = print,
                      stop: asyncio.Event | None = None, half_seconds: int = 600) -> dict[str, Any]:
    """``casecoord gc --referee``: a GameController that fieldsim's referee drives over the team's keys. It reads
    fieldsim's true states and events (``field``: goals, kick-offs, set plays, kicks; in the field's clock), runs
    a :class:`RefereeGameController` on them, and sends its packets to ``to``: at once on every change, and twice
    a second of wall time. Ends when ``stop`` is set or the field's game is over."""
    from casecoord.net.bus import Bus, Keys
    from lab.launch.processes import join

    keys = Keys(team.name)
    bus = Bus(team.file.bus, identity="lab")
    failed = await join(bus, stop, "casecoord gc")
    if failed is not None:
        return {"exit": failed}
    inbox = bus.subscribe(keys.field)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
    sender.setblocking(False)
    ctrl: RefereeGameController | None = None
    sent, last_wall, shown = 0, 0.0, ""
    last_t = -1.0
    stop = stop or asyncio.Event()
    try:
        while not stop.is_set():
            changed = False
            for _, data in await inbox.get(timeout=0.25):
                try:
                    f = json.loads(data)
                    t = float(f["t"])
                except (ValueError, TypeError, KeyError):
                    continue
                if ctrl is None or t < last_t - 1.0:  # the first state, or a new game (the field's clock went back)
                    team_of = {str(r[0]): str(r[4]) for r in f.get("robots", []) if len(r) >= 5}
                    ctrl = RefereeGameController(team_of, home=team.file.gamecontroller.team_number,
                                                 away=(team.file.gamecontroller.team_number % 254) + 1,
                                                 half_seconds=half_seconds, players=len(team.file.team.robots),
                                                 start=t)
                    say(f"t={t:7.1f} s  following fieldsim's referee (robots {', '.join(sorted(team_of))})")
                last_t = t
                before = (ctrl.script.state, ctrl.script.set_play, ctrl.script.kicking, dict(ctrl.script.score))
                ctrl.observe(t, [_FieldEvent(e) for e in f.get("events", []) if isinstance(e, dict)])
                now = (ctrl.script.state, ctrl.script.set_play, ctrl.script.kicking, dict(ctrl.script.score))
                if now != before:
                    changed = True
                    state, set_play, kicking, score = now
                    line = (f"{state}" + (f", {set_play.lower().replace('_', ' ')}" if set_play != "NONE" else "")
                            + (f", kicking {kicking}" if kicking != "none" else "")
                            + f", score {score['home']}:{score['away']}")
                    if line != shown:
                        say(f"t={t:7.1f} s  {line}")
                        shown = line
                if f.get("final"):
                    stop.set()
            if ctrl is not None and (changed or time.monotonic() - last_wall >= 0.5):
                try:
                    sender.sendto(ctrl.packet(last_t).encode(), to)
                except OSError as exc:
                    raise OSError(f"--to {to[0]}:{to[1]}: cannot send there ({exc.strerror or exc})") from None
                sent += 1
                last_wall = time.monotonic()
    finally:
        sender.close()
        await bus.close()
    s = ctrl.script if ctrl is not None else None
    return {"packets_sent": sent, "score": dict(s.score) if s else {}, "state": s.state if s else None,
            "set_plays": dict(ctrl.set_plays) if ctrl else {}, "kick_offs": ctrl.kickoffs if ctrl else 0}
