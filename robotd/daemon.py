"""``robotd --config config/team.toml --robot ID``: one robot's brain as a daemon.

Each perception on ``perception/<id>`` (from fieldsim, or a real robot's perception layer) is one step of the
sans-IO :class:`~robotd.core.RobotBrain`: the messages to send go out on the bus, then the command on
``command/<id>`` (which also answers fieldsim's lockstep frame). Team and coordination messages are handled as
they arrive (an assignment is answered without waiting for the next frame). Both run on Zenoh's callback thread
(:meth:`casecoord.net.bus.Bus.handle`), under the bus's lock, which the event loop takes for control ops and the
coordinator's liveliness. The robot's clock is its perceptions' time.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import time
from typing import Any

from casecoord.cases.trialset import trial_library
from casecoord.config.args import HOST_PORT, output_file
from casecoord.config.teamfile import COORDINATOR
from casecoord.domain.gamecontroller import GameState, ReturnData
from casecoord.domain.machines import GamePhase
from casecoord.domain.percepts import ContractError, decode_perception, encode_command
from casecoord.net.eventlog import EventLog
from casecoord.net.node import (
    Log,
    Node,
    Reload,
    Throttle,
    base_parser,
    control_ops,
    load_or_exit,
    quit_on_signals,
    run,
    wake_on,
)
from casecoord.net.team import Team
from casecoord.net.transport import Transport
from casecoord.protocol.messenger import Messenger
from casecoord.protocol.presence import Presence
from robotd.core import RobotBrain, new_brain
from robotd.gclink import GameLink

OUTCOMES_KEPT = 1000  # the newest executions' outcomes (and transitions) kept and reported; outcomes_total counts all


class RobotDaemon:
    def __init__(self, team: Team, rid: str, log: Log, trials: bool = False, events: str | None = None) -> None:
        if rid not in team.file.team.robots:
            log.error("refusing to start: unknown robot", robot=rid, team=",".join(team.file.team.robots),
                      config=str(team.path))
            raise SystemExit(2)
        self.team, self.rid, self.log = team, rid, log
        self.trials = trials  # experiment 1: the lab may reset the brain for each trial
        self.node = Node(team, "robot", rid, log)
        self.keys = self.node.keys
        self.endpoints = [*team.file.team.robots, COORDINATOR]
        self.events = EventLog(events) if events else None
        self._restarted = False  # said at its first perception, in the team's clock
        self.gc: GameLink | None = None  # the GameController's packets ([gamecontroller] enabled)
        self.brain = self._brain()
        self.throttle = Throttle(log)
        self.frames = 0
        self.transport: Transport | None = None
        self._logged = 0
        self.rejected_perceptions = 0
        self.step_failures = 0
        self.last_t = 0.0  # the latest perception's time: the robot's clock
        self._perception_key = ""
        self._refused: dict[str, int] = {}
        self.presence = Presence()
        self.reload = Reload(team, log)  # SIGHUP
        self.in_trial = False  # the brain is a trial's (experiment 1), not a game's

    def _brain(self, trial: bool = False) -> RobotBrain:
        """A fresh brain: for play (implicit behaviours, the whole library), or for one trial of experiment 1
        (standing and watching outside the case, the trial library)."""
        t = self.team
        setup = t.setup(trial_library(t.library) if trial else None)
        brain = new_brain(setup, self.rid, Messenger(self.rid, self.endpoints, t.messaging), COORDINATOR,
                          behaviours=not trial, on_event=self.events.write if self.events else None, keep=OUTCOMES_KEPT)
        if self.gc is not None and self.gc.view.current is not None:  # a fresh brain in the game's state
            brain.game_update(0.0, self.gc.view.current)
        return brain

    def _log_outcomes(self) -> None:
        """One line per execution this robot ended (a refused assignment says why: digest, unknown case)."""
        outcomes, ended = self.brain.outcomes, self.brain.ended
        for o in outcomes[len(outcomes) - min(ended - self._logged, len(outcomes)):]:
            (self.log.warning if o.outcome == "refused" else self.log.info)(
                "execution ended", exec_id=o.exec_id, case=o.case_id, outcome=o.outcome, origin=o.origin,
                detail=o.detail)
        self._logged = ended
        rejected = self.brain.rejected
        if rejected != self._refused:
            for why, n in rejected.items():
                if n > self._refused.get(why, 0):
                    self.log.warning("assignment refused", why=why, count=n, our_digest=self.team.library.digest[:16],
                                     explain={"digest": "the coordinator's case library differs from ours",
                                              "unknown_case": "the case is not in our library",
                                              "not_playing": "the GameController's state is not PLAYING for us"
                                              }.get(why, why))
            self._refused = dict(rejected)

    def make_transport(self, bus: Any) -> Transport:
        """This robot's messages over ``bus`` (the Zenoh bus, or a stand-in for the fuzzer)."""
        candidates = self.team.file.team.candidates
        # the coordinator on this robot is a lossless local link; with several candidates, "c" is also remote
        local = COORDINATOR if candidates == (self.rid,) else None
        self._perception_key = self.keys.perception(self.rid)
        return self.node.transport(bus, self.rid, local, self.throttle)

    def report(self) -> dict:
        b = self.brain
        return {"role": "robot", "id": self.rid, "frames": self.frames, "state": b.state,
                "outcomes": [[o.exec_id, o.case_id, o.outcome, o.origin, round(o.t, 3), o.detail]
                             for o in b.outcomes],
                "outcomes_total": b.ended,
                "traffic": self.transport.report() if self.transport else {}, "rejected": dict(b.rejected),
                "ignored": dict(b.ignored), "term": b.term, "leader": b.leader,
                "older_terms": dict(b.refused_terms),
                "rejected_perceptions": self.rejected_perceptions, "step_failures": self.step_failures,
                "game_state": b.game.state, "penalized": b.game.state == GamePhase.PENALIZED,
                "execution": b.execution.case_id if b.execution else None,
                "game_unexpected": dict(b.game.unexpected),
                "gamecontroller": self.gc.report() if self.gc else None,
                **self.node.health([], self.reload),
                "ready_frames": list(b.ready_frames)}

    def _control(self, samples: list[tuple[str, bytes]]) -> bool:
        """Control messages; True when a trial reset the brain (what was received before belongs to the last)."""
        reset = False
        for op in control_ops(samples, self.throttle, self.trials, "robotd", self.node.control_auth,
                              self.node.control_rejected):
            if op["op"] == "trial":
                # a new trial: a fresh brain and channel, nothing left of the last one
                self.brain, self._logged, self._refused = self._brain(trial=True), 0, {}
                self.in_trial, self.last_t = True, 0.0
                self.transport.reset(op["seed"])
                reset = True
            if op["op"] in ("report", "trial"):
                self.node.bus.put_json(self.keys.report("robot", self.rid), {**self.report(), "request": op.get("id")})
        return reset

    def _coordinator_presence(self, samples: list[tuple[str, bytes]], connected: bool) -> None:
        """The coordinators' tokens (``alive/retriever/<id>``): when its leader's is gone for good, the case ends
        at once and the robot plays on with its implicit behaviours until a coordinator (that one back, or a
        standby with a higher term) assigns it again."""
        seen = ((self.keys.last(key), change == b"+") for key, change in samples)
        for rid, up in self.presence.feed(seen, time.monotonic(), connected):
            if rid != (self.brain.leader or self.team.file.team.retriever):
                continue
            if up:
                self.log.info("coordinator up", robot=rid)
                continue
            out = self.brain.coordinator_lost(self.last_t)
            self.log.warning("coordinator gone: back to the implicit behaviours", robot=rid, state=self.brain.state)
            if self.transport is not None:
                self.transport.send(self.last_t, out)
            self._log_outcomes()

    def _handle(self, samples: list[tuple[str, bytes]]) -> None:
        """Samples (one from the handler, a batch from the fuzzer): the newest perception is a step of the brain
        (with the messages); messages alone are answered at once."""
        tr, keys = self.transport, self.keys
        frames = [d for k, d in samples if k == self._perception_key]
        msgs = tr.receive([s for s in samples if s[0] != self._perception_key], self.last_t)
        p = None
        if frames:
            if len(frames) > 1:
                self.throttle.warn("perception frames skipped", skipped=len(frames) - 1)
            try:
                p = decode_perception(frames[-1])  # the newest frame (older ones are stale in real time)
            except ContractError as exc:
                self.rejected_perceptions += 1
                self.throttle.warn("perception rejected", why=str(exc)[:120])
            if p is not None and p.robot != self.rid:
                self.rejected_perceptions += 1
                self.throttle.warn("perception for another robot", robot=p.robot)
                p = None
        if p is None:  # messages between two frames: answered now, not at the next frame
            if msgs:
                tr.send(self.last_t, self.brain.receive(self.last_t, msgs))
                self._log_outcomes()
            return
        if p.t < self.last_t - 1.0:  # the field's clock went back: fieldsim restarted, a new game
            self.log.warning("the field's clock went back: a fresh brain", was=round(self.last_t, 2), now=round(p.t, 2))
            self.brain, self._logged, self._refused = self._brain(trial=self.in_trial), 0, {}
            tr.reset(self.team.file.play.seed)
            msgs = []
        self.last_t = p.t
        if self.events is not None and not self._restarted:
            self._restarted = True
            self.events.write(("restart", p.t, self.rid))  # a fresh process: what an old one played ended with it
        before = self.brain.state
        term = self.brain.term
        cmd, out = self.brain.step(p, msgs)
        self.frames += 1
        tr.send(p.t, out)
        self.node.bus.put(keys.command(self.rid), encode_command(cmd))
        if self.brain.state != before:
            self.log.debug("transition", t=round(p.t, 3), old=before, new=self.brain.state)
        if self.brain.term != term:
            self.log.info("follows a new term", term=self.brain.term, leader=self.brain.leader, t=round(p.t, 3))
        self._log_outcomes()
        if self.reload.pending is not None:
            self._take_reload()

    def _adopt_game(self, state: GameState) -> None:
        """The game state the robot follows changed (under the bus's lock)."""
        b = self.brain
        before = b.game.state
        out = b.game_update(self.last_t, state)
        if self.transport is not None:
            self.transport.send(self.last_t, out)
        if b.game.state != before:
            self.log.info("game state", state=b.game.state, was=before, set_play=state.set_play,
                          kicking=state.kicking, secs_remaining=state.secs_remaining, source=state.source)
        self._log_outcomes()

    def _return_packet(self) -> ReturnData | None:
        """This robot's return packet: its player number (the robot id), pose and ball (under the bus's lock)."""
        if not self.rid.isdigit() or self.gc is None:
            return None
        body = self.brain.body
        seen = body.ball is not None and body.ball_age < 1e4
        rel = body.rel(*body.ball) if seen else (0.0, 0.0)
        return ReturnData(int(self.rid), self.team.file.gamecontroller.team_number, False,
                          (body.x, body.y, body.theta), body.ball_age if seen else -1.0, rel)

    async def _open_gamecontroller(self) -> None:
        section = self.team.file.gamecontroller
        node = self.node
        self.gc = GameLink(section, self.team.file.team.robots, self.rid, self.keys.game(self.rid), node.bus.put,
                           self._adopt_game, node.bus.lock, node.control_auth, self.throttle.warn)
        try:
            await self.gc.open()
        except OSError as exc:
            self.log.error("cannot listen for the GameController", listen=section.listen, error=exc.strerror or
                           str(exc), fix="[gamecontroller] listen (or casecoord up --gamecontroller) names an "
                           "address of this host")
            raise SystemExit(3) from None
        self.log.info("listening for the GameController", listen=section.listen, team_number=section.team_number)

    def _sample(self, key: str, data: bytes) -> None:
        """A perception or a message (Zenoh's thread, under the bus's lock)."""
        self._handle([(key, data)])

    def _handler_error(self, key: str, exc: BaseException) -> None:
        """A fault of ours in a step must not take the robot down: counted and logged, and it goes on."""
        self.step_failures += 1
        self.throttle.warn("step failed", key=key, error=f"{type(exc).__name__}: {exc}"[:200])

    def _take_reload(self) -> None:
        """A reloaded library, once the robot plays no case (the one it plays stays the old library's)."""
        new = self.reload.pending
        if new is not None and self.brain.replace_library(trial_library(new.library) if self.in_trial else
                                                          new.library):
            self.team = self.node.team = self.reload.done()

    async def main(self, stop: asyncio.Event) -> None:
        node, keys, bus = self.node, self.keys, self.node.bus
        await node.join(stop)
        beat = watcher = stopper = returns = None
        try:
            with bus.lock:
                self.transport = tr = self.make_transport(bus)
            bus.on_handler_error = self._handler_error
            for k in (keys.perception(self.rid), *tr.subscriptions()):  # perceptions and messages, as they come
                bus.handle(k, self._sample)
            if self.team.file.gamecontroller.enabled:
                await self._open_gamecontroller()
                bus.handle(keys.game("*"), self.gc.peer)
                returns = asyncio.create_task(self.gc.send_returns(self._return_packet))
            control = bus.subscribe(keys.control)
            coordinator = bus.watch(keys.alive("retriever", "*"))
            node.announce(keys.command(self.rid), *tr.publications(),
                          *([keys.game(self.rid)] if self.gc else []))
            beat = asyncio.create_task(node.heartbeat())
            watcher = asyncio.create_task(node.follow(coordinator, self._coordinator_presence, self.throttle))
            stopper = wake_on(stop, control)
            while not stop.is_set():
                samples = await control.get(timeout=0.5)
                if samples:
                    with bus.lock:
                        self._control(samples)
        finally:
            for task in (beat, watcher, stopper, returns):
                if task is not None:
                    task.cancel()
            if self.gc is not None:
                self.gc.close()
            await node.leave()
            if self.events is not None:
                self.events.close()
            self.log.info("stopped", frames=self.frames)


def build_parser() -> argparse.ArgumentParser:
    parser = base_parser("robotd", "One robot's brain (state machine, skills, implicit behaviours) over Zenoh.")
    parser.add_argument("--robot", required=True, help="this robot's id (one of [team] robots)")
    parser.add_argument("--trials", action="store_true", help="experiment 1: accept the lab's trial resets")
    parser.add_argument("--events", metavar="FILE.mcap", type=output_file(".mcap"),
                        help="record its terms and executions, for the failover's invariant checker")
    parser.add_argument("--gamecontroller", metavar="HOST:PORT", type=HOST_PORT,
                        help="follow the GameController's packets on HOST:PORT ([gamecontroller] on, with this listen)")
    return parser


def main(argv: list[str] | None = None) -> int:
    quit_on_signals()
    args = build_parser().parse_args(argv)
    log = Log(f"robotd.{args.robot}", args.log_format, args.log_level)
    team = load_or_exit(args.config, log).with_gamecontroller(args.gamecontroller)
    daemon = RobotDaemon(team, args.robot, log, args.trials, args.events)
    return run(daemon.main, daemon.reload.request)


if __name__ == "__main__":
    sys.exit(main())
