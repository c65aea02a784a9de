"""``fieldsim --config config/team.toml [--lockstep | --realtime --speed X] [--minutes M]``: the simulated field
as a daemon, in the paper's experiment-2 setting (the team in its defence area, the ball at the centre).

Each frame it publishes every robot's perception on ``perception/<id>`` and takes their commands from
``command/<id>``.

* Lockstep (like rcssserver's synch mode): a frame advances only once every registered participant answered
  the previous one. The participants are the robots and the coordinators (every candidate, docs/failover.md)
  whose liveliness tokens are alive. A robot answers with its command, a coordinator on
  ``sync/retriever/<robot>``. A participant silent for ``answer_timeout``
  is skipped for that frame, and a robot without a command stands. So games run as fast as the processes allow:
  the answer that completes a frame steps the world and puts the next frame's perceptions at once, on Zenoh's
  callback thread (:meth:`casecoord.net.bus.Bus.handle`, under the bus's lock). The event loop takes over whenever
  the next frame cannot follow at once (a pause, a trial's end, the game's end, a reload, nobody up), and it
  watches the deadline and the participants' tokens.
* Real time: frames are paced by the wall clock times ``--speed``; the latest command of each robot applies,
  and a robot silent for half a second stands.

After ``--minutes`` of simulated time it stops, publishes its final report on ``report/fieldsim/<id>``, leaves
the bus and exits 0.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import sys
import time
from typing import Any

from casecoord.cases.trialset import TRIAL_LIMIT
from casecoord.config.args import MINUTES, SPEED
from casecoord.domain.gamecontroller import GameView, SharedStates
from casecoord.domain.percepts import Command, ContractError, decode_command, encode_perception
from casecoord.net.bus import Inbox
from casecoord.net.node import (
    Log,
    Node,
    Reload,
    Throttle,
    WakeLatency,
    base_parser,
    control_ops,
    load_or_exit,
    quit_on_signals,
    run,
    wake_on,
)
from casecoord.net.team import Team
from fieldsim.field import Simulation, paper_lineup
from fieldsim.referee import CLASSES
from fieldsim.world import OWN, RobotSpec

IDENT = "field"
CLOCK_EVERY = 15  # frames between clock messages
EVENTS_KEPT = 1000  # the referee's newest events kept (the game's counts are kept whole)
FIELD_EVERY = 6  # frames between the true states put for watchers (``field``: the live view, the lab's replays)
LINGER = 0.5  # s on the bus after the final report, before leaving (the session's close must not overtake it)


def lineup(team: Team) -> list[RobotSpec]:
    """The paper's lineup with the team's robot ids."""
    robots = team.file.team.robots
    specs = paper_lineup(len(robots), 0)
    return [RobotSpec(rid, s.team, s.x, s.y, s.theta) for rid, s in zip(robots, specs, strict=True)]


class FieldDaemon:
    def __init__(self, team: Team, log: Log, lockstep: bool, speed: float, minutes: float | None,
                 trials: bool = False) -> None:
        self.team, self.log = team, log
        self.trials = trials  # experiment 1: paused until the lab sets up and runs a trial
        self.paused = trials
        self.trial: str | None = None
        self.limit = TRIAL_LIMIT
        self.lockstep, self.speed, self.minutes = lockstep, speed, minutes
        self.robots = list(team.file.team.robots)
        self.sim = Simulation(team.field, lineup(team), seed=team.file.play.seed, keep_events=EVENTS_KEPT)
        self._field_events: list[dict[str, Any]] = []
        self.node = Node(team, "fieldsim", IDENT, log)
        self.reload = Reload(team, log)  # SIGHUP: fieldsim plays no case, it only announces the library it has
        self.keys = self.node.keys
        self.throttle = Throttle(log)
        self.alive: set[str] = set()  # robot ids, and "retriever/<id>" for each coordinator
        self.skipped = 0  # participant-frames that timed out
        self.stale = 0  # commands for another frame
        self.rejected = 0
        self.wall = 0.0
        self.finished = False
        self._last_cmd: dict[str, float] = {}
        self._due = 0.0  # real time: when the next frame is due (perf_counter)
        self.settle_until = 0.0  # lockstep: no frame before this (monotonic), after a coordinator left
        self._sync_prefix = self.keys.sync("retriever/")
        self.wake = WakeLatency(log)
        # lockstep: the frame whose perceptions are out (None: none is), who was up for it, who answered, and how
        self.open_frame: int | None = None
        self.expected: set[str] = set()
        self.answered: set[str] = set()
        self.cmds: dict[str, Command] = {}
        self.deadline = 0.0
        self.stopping = False
        self._latest: dict[str, Command] = {}  # real time: each robot's newest command since the last frame
        self._t0 = 0.0
        self._events: Inbox | None = None  # the loop's: control ops and tokens; woken when a frame cannot follow

    def report(self) -> dict:
        own = self.sim.referee.counts["own"]
        return {"role": "fieldsim", "id": IDENT, "t": round(self.sim.t, 4), "frames": self.sim.world.frame,
                "final": self.finished, "kicks": {k: own[k] for k in CLASSES},
                "wall_s": round(self.wall, 3), "lockstep": self.lockstep, "skipped": self.skipped,
                "stale": self.stale, "rejected": self.rejected, "low_latency": self.wake.taken,
                "control_rejected": dict(self.node.control_rejected)}

    def _liveliness(self, samples: list[tuple[str, bytes]]) -> None:
        for key, change in samples:
            parts = key.split("/")
            who = parts[-1] if parts[-2] == "robot" else f"retriever/{parts[-1]}"
            if parts[-2] == "robot" and who not in self.robots:
                self.throttle.warn("liveliness of a robot not in the team", robot=who)
                continue
            if parts[-2] != "robot" and parts[-1] not in self.team.file.team.candidates:
                self.throttle.warn("liveliness of a coordinator that is not a candidate", robot=parts[-1])
                continue
            if change == b"+":
                self.alive.add(who)
            else:
                if who in self.alive and who.startswith("retriever/") and self.lockstep:
                    self.settle_until = time.monotonic() + self.team.file.sim.leave_pause
                self.alive.discard(who)
            self.log.info("participant " + ("up" if change == b"+" else "gone"), who=who)

    def _control(self, samples: list[tuple[str, bytes]]) -> None:
        for op in control_ops(samples, self.throttle, self.trials, "fieldsim", self.node.control_auth,
                              self.node.control_rejected):
            kind = op["op"]
            if kind == "trial":
                try:
                    self._trial(op)
                except ValueError as exc:  # placements that are not this team's
                    self.throttle.warn("control message rejected", why=str(exc)[:120])
                    continue
                self.open_frame = None  # the last trial's late answers find no frame to join
                self._latest.clear()
            elif kind == "run" and self.trials:
                self.paused = False
            elif kind == "pause" and self.trials:
                self.paused = True
            if kind in ("report", "trial", "pause"):
                self.node.bus.put_json(self.keys.report("fieldsim", IDENT), {**self.report(), "request": op.get("id")})

    def _trial(self, op: dict) -> None:
        """Set up one trial of experiment 1 (paused until ``run``): the robots and the ball where the lab placed
        them, the trial's seed, and no resets (a kick to goal or out must not move the ball under their feet)."""
        specs = [RobotSpec(str(rid), OWN, float(x), float(y), float(th)) for rid, x, y, th in op["robots"]]
        if [s.id for s in specs] != self.robots:
            raise ValueError(f"trial robots {[s.id for s in specs]} are not the team {self.robots}")
        bx, by = map(float, op["ball"])
        trial, limit = str(op["id"]), float(op.get("limit", TRIAL_LIMIT))
        sim = Simulation(self.team.field, specs, seed=int(op["seed"]), reset_on_out=False, keep_events=EVENTS_KEPT)
        sim.referee.config = sim.referee.config.model_copy(update={"reset_on_penalty_area": False})
        sim.world.place_ball(bx, by)
        self.sim, self.trial, self.limit, self.paused = sim, trial, limit, True
        self._last_cmd.clear()

    def _commands(self, samples: list[tuple[str, bytes]], frame: int | None) -> tuple[dict[str, Command], set[str]]:
        """Decoded commands by robot (for ``frame``, or any in real time) and the participants that answered."""
        cmds: dict[str, Command] = {}
        answered: set[str] = set()
        for key, data in samples:
            if key.startswith(self._sync_prefix):
                who = key[len(self._sync_prefix) - len("retriever/"):]
                if frame is None or int.from_bytes(data[:8], "little") == frame:
                    answered.add(who)
                continue
            if "/sync/" in key:
                self.rejected += 1
                continue
            rid = self.keys.last(key)
            try:
                c = decode_command(data)
            except ContractError as exc:
                self.rejected += 1
                self.throttle.warn("command rejected", robot=rid, why=str(exc)[:120])
                continue
            if c.robot != rid or rid not in self.robots:
                self.rejected += 1
                self.throttle.warn("command under another robot's key", key=key, robot=c.robot)
                continue
            if frame is not None and c.frame != frame:
                self.stale += 1
                continue
            cmds[rid] = c
            answered.add(rid)
        return cmds, answered

    def _publish(self) -> int:
        sim, bus, keys = self.sim, self.node.bus, self.keys
        for rid in self.robots:
            bus.put(keys.perception(rid), encode_perception(sim.perceive(rid)))
        frame = sim.world.frame
        if frame % CLOCK_EVERY == 0:
            own = sim.referee.counts["own"]
            bus.put_json(keys.clock, {"t": round(sim.t, 3), "frame": frame, "kicks": {k: own[k] for k in CLASSES}})
        if frame % FIELD_EVERY == 0:
            self._put_field()
        return frame

    def _put_field(self) -> None:
        """The true state and the field's events since the last one, for watchers (never an input)."""
        sim = self.sim
        w = sim.world
        self.node.bus.put_json(self.keys.field, {
            "t": round(sim.t, 3), "frame": w.frame, "ball": [round(w.bx), round(w.by)],
            "robots": [[rid, round(w.x[i]), round(w.y[i]), round(w.th[i], 3), "own" if w.team[i] == OWN
                        else "opponent"] for i, rid in enumerate(w.ids)],
            "events": self._field_events[-64:]})
        self._field_events = []

    def _apply(self, cmds: dict[str, Command], now: float) -> None:
        for rid in self.robots:
            c = cmds.get(rid)
            if c is not None:
                self._last_cmd[rid] = now
                self.sim.apply(c)
            elif self.lockstep or now - self._last_cmd.get(rid, -1e9) > 0.5:
                self.sim.apply(Command(rid, self.sim.world.frame))  # no brain: stand
        events = self.sim.step()
        if events:
            self._field_events += [e.as_dict() for e in events if e.kind != "stop"]

    def _done(self) -> bool:
        return self.minutes is not None and self.sim.t >= self.minutes * 60 - 1e-9

    async def _wait_start(self, events: Inbox, stop: asyncio.Event) -> None:
        want = {*self.robots, *(f"retriever/{c}" for c in self.team.file.team.candidates)}
        end = time.monotonic() + self.team.file.sim.start_timeout
        while not stop.is_set() and not want <= self.alive and time.monotonic() < end:
            samples = await events.get(timeout=0.1)
            with self.node.bus.lock:
                self._take(samples)
        if not want <= self.alive:
            self.log.warning("starting without every participant", missing=",".join(sorted(want - self.alive)))

    # --- lockstep: the frames -----------------------------------------------------------------------------

    def _answer(self, key: str, data: bytes) -> None:
        """An answer (Zenoh's thread, under the bus's lock). In lockstep the one that completes the frame steps
        the world and opens the next; in real time each robot's newest command waits for the next frame."""
        if not self.lockstep:
            self._latest.update(self._commands([(key, data)], None)[0])
            return
        if self.open_frame is None:  # paused, or between trials: a late answer
            return
        got, who = self._commands([(key, data)], self.open_frame)
        self.cmds.update(got)
        self.answered |= who
        if self._complete():
            self._close_frame()

    def _complete(self) -> bool:
        return (self.expected & self.alive) <= self.answered

    def _open_frame(self) -> None:
        """Put this frame's perceptions; its answers are awaited from those up now (a newcomer joins the next)."""
        self.cmds, self.answered = {}, set()
        self.expected = set(self.alive)
        self.deadline = time.monotonic() + self.team.file.sim.answer_timeout
        self.open_frame = self._publish()

    def _close_frame(self) -> None:
        """Step the world with the answers; open the next frame at once when nothing stands in the way, else wake
        the loop."""
        self.open_frame = None
        self._apply(self.cmds, time.monotonic())
        self.wall = time.perf_counter() - self._t0
        if self._may_follow():
            self._open_frame()
        elif self._events is not None:
            self._events.wake()

    def _held(self) -> str | None:
        """Why the next frame cannot open now (None: it can); the loop deals with it."""
        if self.reload.pending is not None:
            return "reload"
        if self.paused or self.finished:
            return "paused"
        if self.trials and self.sim.t >= self.limit - 1e-9:
            return "limit"
        if self._done():
            return "done"
        if self.lockstep and not self.alive:
            return "nobody"
        if self.lockstep and time.monotonic() < self.settle_until:
            return "settle"  # a coordinator left: its standbys hear of it first
        return None

    def _may_follow(self) -> bool:
        return not self.stopping and self._held() is None

    def _overdue(self) -> None:
        """The loop's watch over the open frame: a participant whose token vanished is not waited for, and one
        silent past the deadline is skipped."""
        if self._complete():
            self._close_frame()
        elif time.monotonic() >= self.deadline:
            missing = (self.expected & self.alive) - self.answered
            self.skipped += len(missing)
            self.throttle.warn("participants did not answer the frame", missing=",".join(sorted(missing)),
                               frame=self.open_frame)
            self._close_frame()

    def _between_frames(self) -> bool:
        """What the loop does when no frame is open: the trial's and the game's end, a reload; True when the next
        frame may open."""
        keys, bus = self.keys, self.node.bus
        if self.reload.pending is not None:
            self.team = self.node.team = self.reload.done()
        why = self._held()
        if why == "limit":  # the trial ran out of time
            self.paused = True
            self._put_field()
            bus.put_json(keys.report("fieldsim", IDENT), {**self.report(), "request": f"{self.trial}:limit"})
        elif why == "done":
            self.finished, self.paused = True, True
            self._put_field()  # the last frames' events
            self.wake.release()
            bus.put_json(keys.report("fieldsim", IDENT), {**self.report(), "request": None})
            self.log.info("finished", t=round(self.sim.t, 1), wall_s=round(self.wall, 2),
                          realtime_factor=round(self.sim.t / max(self.wall, 1e-9), 1))
        elif why == "nobody":  # nobody to wait for: the world waits too
            self.throttle.warn("lockstep: no participant is up, the simulation waits")
        return why is None

    async def _realtime_frame(self) -> None:
        """Publish a frame, wait for its time (wall clock x speed), step with each robot's newest command."""
        lock = self.node.bus.lock
        with lock:
            self._publish()
        now = time.perf_counter()
        self._due = max(self._due, now - 0.25) + self.team.field.sim.dt / self.speed  # late: no catching up
        await asyncio.sleep(max(0.0, self._due - now))
        with lock:
            cmds, self._latest = self._latest, {}
            self._apply(cmds, time.monotonic())
            self.wall = time.perf_counter() - self._t0

    def _game(self, key: str, data: bytes) -> None:
        """A robot's GameController state (Zenoh's thread, under the bus's lock): penalised robots leave the
        field and come back when unpenalised (Simulation.follow_penalties)."""
        games = self.games
        if games.heard(key, data, time.monotonic(), time.time()):
            moved = self.sim.follow_penalties(set(games.view.current.penalties))
            if moved:
                self.log.info("penalties", benched=",".join(sorted(self.sim.benched)) or "-",
                              moved=",".join(moved))

    async def main(self, stop: asyncio.Event) -> None:
        node, keys, bus = self.node, self.keys, self.node.bus
        await node.join(stop)
        bus.on_handler_error = self._handler_error
        self.games = SharedStates(GameView("", self.team.file.gamecontroller.stale_after), node.control_auth,
                                  lambda why, key: self.throttle.warn("game state rejected", why=why, key=key))
        bus.handle(keys.game("*"), self._game)
        bus.handle(keys.command("*"), self._answer)
        bus.handle(keys.sync("**"), self._answer)
        events = self._events = bus.subscribe(keys.control)  # control ops and tokens, told apart by their keys
        bus.watch(keys.alive("robot", "*"), inbox=events)
        bus.watch(keys.alive("retriever", "*"), inbox=events)
        node.announce(keys.clock, keys.field, *(keys.perception(r) for r in self.robots))
        beat = asyncio.create_task(node.heartbeat())
        stopper = wake_on(stop, events)
        lock = bus.lock
        try:
            if not self.trials:
                await self._wait_start(events, stop)
            if self.lockstep and self.team.file.sim.low_latency:
                self.wake.hold()
            self._t0 = time.perf_counter()
            while not stop.is_set() and not self.finished:
                if not self.lockstep:
                    with lock:
                        self._take(events.drain())
                        go = self._between_frames()
                    if go:
                        await self._realtime_frame()
                    else:
                        samples = await events.get(timeout=0.2)
                        with lock:
                            self._take(samples)
                    continue
                with lock:
                    if self.open_frame is not None:
                        self._overdue()
                    elif self._between_frames():
                        self._open_frame()
                    now = time.monotonic()
                    left = self.deadline - now if self.open_frame is not None else \
                        self.settle_until - now if self.settle_until > now else 0.2
                samples = await events.get(timeout=min(max(left, 0.001), 0.2))
                with lock:
                    self._take(samples)
            if self.finished:
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(stop.wait(), LINGER)
        finally:
            with lock:
                self.stopping = True
                self.open_frame = None
            self.wake.release()
            beat.cancel()
            stopper.cancel()
            await node.leave()
            self.log.info("stopped", frames=self.sim.world.frame)

    def _take(self, samples: list[tuple[str, bytes]]) -> None:
        """The loop's samples: control ops and the participants' tokens (under the bus's lock)."""
        control = self.keys.control
        self._liveliness([s for s in samples if s[0] != control])
        self._control([s for s in samples if s[0] == control])

    def _handler_error(self, key: str, exc: BaseException) -> None:
        self.rejected += 1
        self.throttle.warn("answer handling failed", key=key, error=f"{type(exc).__name__}: {exc}"[:200])


def build_parser() -> argparse.ArgumentParser:
    parser = base_parser("fieldsim", "The simulated field over Zenoh (experiment 2's setting).")
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument("--lockstep", action="store_true", help="advance once every participant answered (default "
                      "from [sim] lockstep)")
    pace.add_argument("--realtime", action="store_true", help="pace frames by the wall clock")
    parser.add_argument("--speed", type=SPEED, help="real-time mode: sim seconds per wall second")
    parser.add_argument("--minutes", type=MINUTES, help="play this many simulated minutes, then report and exit 0")
    parser.add_argument("--trials", action="store_true", help="experiment 1: wait for the lab's trials")
    return parser


def main(argv: list[str] | None = None) -> int:
    quit_on_signals()
    args = build_parser().parse_args(argv)
    log = Log("fieldsim", args.log_format, args.log_level)
    team = load_or_exit(args.config, log)
    sim = team.file.sim
    lockstep = True if args.lockstep else (False if args.realtime else sim.lockstep)
    speed = args.speed if args.speed is not None else sim.speed
    minutes = args.minutes if args.minutes is not None else sim.minutes
    daemon = FieldDaemon(team, log, lockstep, speed, minutes, args.trials)
    return run(daemon.main, daemon.reload.request)


if __name__ == "__main__":
    sys.exit(main())
