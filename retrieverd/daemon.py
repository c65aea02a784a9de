"""``retrieverd --config config/team.toml``: the retriever/coordinator as a daemon.

It runs on the retriever robot: it reads that robot's perceptions (``perception/<retriever>``), and each one is
a step of the sans-IO :class:`~retrieverd.core.Coordinator` with the messages received since the last. After the
step it answers fieldsim's lockstep frame on ``sync/retriever/<robot>``. The step runs on Zenoh's callback thread
(:meth:`casecoord.net.bus.Bus.handle`), under the bus's lock, which the event loop takes for control ops and
liveliness. It watches the robots' liveliness tokens: a robot whose token vanishes while it plays a case aborts
that case at once.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import time
from typing import Any

from casecoord.cases.trialset import trial_library
from casecoord.config.args import HOST_PORT, ROBOT, output_file
from casecoord.config.teamfile import COORDINATOR
from casecoord.domain.gamecontroller import GameView, SharedStates
from casecoord.domain.percepts import ContractError, decode_perception
from casecoord.net.bus import Inbox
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
from retrieverd.core import Coordinator, new_coordinator

RECORDS_KEPT = 1000  # the newest executions' records (and transitions) kept and reported; totals count all


class RetrieverDaemon:
    def __init__(self, team: Team, log: Log, trials: bool = False, robot: str | None = None,
                 events: str | None = None) -> None:
        self.team, self.log = team, log
        self.trials = trials  # experiment 1: the lab may reset the coordinator for each trial
        self.rejected_perceptions = 0
        self.step_failures = 0
        tf = team.file
        self.me = robot or tf.team.retriever
        if self.me not in tf.team.candidates:
            log.error("refusing to start: this robot is not a coordinator candidate", robot=self.me,
                      coordinators=",".join(tf.team.candidates), config=str(team.path))
            raise SystemExit(2)
        self.events = EventLog(events) if events else None
        self.tokens_known = False  # until the candidates' liveliness query had a second to answer
        self.peer_tokens: Inbox | None = None
        self.node = Node(team, "retriever", self.me, log)
        self.keys = self.node.keys
        self.endpoints = [*tf.team.robots, COORDINATOR]
        # the GameController's state as the robots publish it (its own robot's first)
        self.games = SharedStates(GameView(self.me, tf.gamecontroller.stale_after), self.node.control_auth,
                                  lambda why, key: self.throttle.warn("game state rejected", why=why, key=key))
        self.coordinator = self._coordinator()
        self.trial: str | None = None  # the current trial's id, until its end was announced
        self.throttle = Throttle(log)
        self.frames = 0
        self.t = 0.0
        self.alive: set[str] = set()
        self.presence = Presence()
        self.candidate_presence = Presence()
        self._claims_logged = 0
        self.reload = Reload(team, log)  # SIGHUP
        self.in_trial = False  # the coordinator is a trial's (experiment 1), not a game's
        self.transport: Transport | None = None
        self.inboxes: list = []

    def _coordinator(self, trial: bool = False) -> Coordinator:
        """A fresh coordinator: for play, or for one trial of experiment 1 (the trial library, one execution)."""
        t, tf = self.team, self.team.file
        self._claims_logged = 0
        c = new_coordinator(t.setup(trial_library(t.library) if trial else None), self.me,
                            Messenger(COORDINATOR, self.endpoints, t.messaging), active=tf.play.mode == "cbr",
                            max_executions=1 if trial else None, on_event=self.events.write if self.events else None,
                            tokens_known=self.tokens_known, keep=RECORDS_KEPT)
        if self.games.view.current is not None:  # a fresh coordinator in the game's state
            c.game_update(0.0, self.games.view.current)
        return c

    def make_transport(self, bus: Any) -> Transport:
        """The coordinator's messages over ``bus`` (the Zenoh bus, or a stand-in for the fuzzer)."""
        return self.node.transport(bus, COORDINATOR, self.me, self.throttle)

    def report(self) -> dict:
        c = self.coordinator
        return {"role": "retriever", "id": self.me, "frames": self.frames, "state": c.state, "term": c.term,
                "leading": c.leading, "leader": c.leader, "claims": [[round(t, 3), n] for t, n in c.claims],
                "stepped_down": [[round(t, 3), a, b] for t, a, b in c.stepped_down],
                "records": [[r.exec_id, r.case_id, list(r.robots), round(r.started, 3), r.outcome, r.origin,
                             r.detail, round(r.ended, 3)] for r in c.records],
                "records_total": c.started, "totals": dict(c.totals),
                "traffic": self.transport.report() if self.transport else {}, "alive": sorted(self.alive),
                "ignored": dict(c.ignored), "rejected_perceptions": self.rejected_perceptions,
                "step_failures": self.step_failures,
                "game": self.games.view.current.to_dict() if self.games.view.current else None,
                "game_states_rejected": dict(self.games.rejected),
                **self.node.health(self.inboxes, self.reload)}

    def _control(self, samples: list[tuple[str, bytes]]) -> bool:
        """Control messages; True when a trial reset the coordinator (what was received before is the last's)."""
        reset = False
        for op in control_ops(samples, self.throttle, self.trials, "retrieverd", self.node.control_auth,
                              self.node.control_rejected):
            if op["op"] == "trial":
                self.coordinator = self._coordinator(trial=True)
                self.in_trial, self.t = True, 0.0
                self.transport.reset(op["seed"])
                for inbox in self.inboxes:
                    inbox.drain()
                self.trial = str(op["id"])
                reset = True
            if op["op"] in ("report", "trial"):
                self.node.bus.put_json(self.keys.report("retriever", self.me),
                                       {**self.report(), "request": op.get("id")})
        return reset

    def _liveliness(self, samples: list[tuple[str, bytes]], connected: bool = True) -> None:
        """Robots' tokens through :class:`~casecoord.protocol.presence.Presence`: a robot that died is lost at once, a
        router that restarted is not."""
        seen = []
        for key, change in samples:
            rid = self.keys.last(key)
            if rid not in self.team.file.team.robots:
                self.throttle.warn("liveliness of a robot not in the team", robot=rid)
                continue
            seen.append((rid, change == b"+"))
            if change == b"-" and not connected:
                self.log.warning("robot token gone with our link: held until the link is back", robot=rid)
        for rid, up in self.presence.feed(seen, time.monotonic(), connected):
            if up:
                self.alive.add(rid)
                self.log.info("robot up", robot=rid)
                continue
            self.alive.discard(rid)
            out = self.coordinator.robot_lost(self.t, rid)
            self.log.warning("robot gone", robot=rid, aborted=bool(out))
            if out and self.transport is not None:
                self.transport.send(self.t, out)

    def _candidates(self, samples: list[tuple[str, bytes]], connected: bool = True) -> None:
        """The other candidates' tokens: the leader's gone, a standby claims without waiting for its lease."""
        seen = []
        for key, change in samples:
            rid = self.keys.last(key)
            if rid == self.me:
                continue
            if rid not in self.team.file.team.candidates:
                self.throttle.warn("liveliness of a coordinator that is not a candidate", robot=rid)
                continue
            seen.append((rid, change == b"+"))
        for rid, up in self.candidate_presence.feed(seen, time.monotonic(), connected):
            self.coordinator.candidate_up(self.t, rid, up)
            self.log.info("coordinator candidate " + ("up" if up else "gone"), robot=rid,
                          leader=self.coordinator.leader)

    async def _idle_tokens(self, stop: asyncio.Event) -> None:
        while not stop.is_set():
            await asyncio.sleep(0.05)
            with self.node.bus.lock:
                if self.peer_tokens.items or self.candidate_presence.pending:
                    self._candidates(self.peer_tokens.drain(), self.node.bus.connected())

    def _tokens_known(self) -> None:
        with self.node.bus.lock:
            self.tokens_known = self.coordinator.tokens_known = True

    def _log_terms(self) -> None:
        """One line per term claimed and per step down."""
        c = self.coordinator
        for t, term in c.claims[self._claims_logged:]:
            self.log.info("coordinator active: claimed a term", term=term, t=round(t, 3), why=c.claim_why)
        self._claims_logged = len(c.claims)

    def _handle(self, data: bytes) -> None:
        """One perception of the retriever robot: a step of the coordinator, then the lockstep answer."""
        try:
            p = decode_perception(data)
        except ContractError as exc:
            self.rejected_perceptions += 1
            self.throttle.warn("perception rejected", why=str(exc)[:120])
            return
        if p.robot != self.me:
            self.rejected_perceptions += 1
            self.throttle.warn("perception of another robot", robot=p.robot)
            return
        tr, keys, bus = self.transport, self.keys, self.node.bus
        if self.peer_tokens is not None and (self.peer_tokens.items or self.candidate_presence.pending):
            self._candidates(self.peer_tokens.drain())
        if p.t < self.t - 1.0:  # the field's clock went back: fieldsim restarted, a new game
            self.log.warning("the field's clock went back: a fresh coordinator", was=round(self.t, 2),
                             now=round(p.t, 2))
            self.coordinator = self._coordinator(trial=self.in_trial)
            tr.reset(self.team.file.play.seed)
        self.t = p.t
        msgs = tr.receive([s for inbox in self.inboxes for s in inbox.drain()], p.t)
        before = self.coordinator.state
        out = self.coordinator.step(p, msgs, time.monotonic())
        self.frames += 1
        tr.send(p.t, out)
        recs = self.coordinator.records
        if self.trial is not None and recs and recs[0].outcome:  # tell the lab at once that it ended
            bus.put_json(keys.report("retriever", self.me), {**self.report(), "request": f"{self.trial}:ended"})
            self.trial = None
        bus.put(keys.sync(f"retriever/{self.me}"), p.frame.to_bytes(8, "little"))
        self._log_terms()
        new = self.reload.pending
        if new is not None and self.coordinator.replace_library(trial_library(new.library) if self.in_trial else
                                                                new.library):
            self.team = self.node.team = self.reload.done()
        if self.coordinator.state != before:
            self.log.debug("transition", t=round(p.t, 3), old=before, new=self.coordinator.state)

    def _perception(self, key: str, data: bytes) -> None:  # Zenoh's thread, under the bus's lock
        self._handle(data)

    def _game(self, key: str, data: bytes) -> None:  # a robot's game state: Zenoh's thread, under the bus's lock
        games = self.games
        if games.heard(key, data, time.monotonic(), time.time()):
            state = games.view.current
            out = self.coordinator.game_update(self.t, state)
            if self.transport is not None:
                self.transport.send(self.t, out)
            self.log.info("game state", state=state.state, set_play=state.set_play, kicking=state.kicking,
                          penalised=",".join(sorted(state.penalties)) or "-")

    def _handler_error(self, key: str, exc: BaseException) -> None:
        """A fault of ours must not take the coordinator down: counted and logged, and it goes on."""
        self.step_failures += 1
        self.throttle.warn("step failed", key=key, error=f"{type(exc).__name__}: {exc}"[:200])

    async def main(self, stop: asyncio.Event) -> None:
        node, keys, bus = self.node, self.keys, self.node.bus
        await node.join(stop)
        beat = watcher = stopper = peers = None
        try:
            with bus.lock:
                self.transport = tr = self.make_transport(bus)
                self.inboxes = [bus.subscribe(k, passive=True) for k in tr.subscriptions()]  # read at each step
            bus.on_handler_error = self._handler_error
            bus.handle(keys.perception(self.me), self._perception)
            bus.handle(keys.game("*"), self._game)
            control = bus.subscribe(keys.control)
            robots = bus.watch(keys.alive("robot", "*"))
            node.announce(keys.sync(f"retriever/{self.me}"), *tr.publications())
            # the other candidates' tokens, read at each frame on Zenoh's thread (in lockstep an event loop's
            # turn is many frames), and by the loop while no frame comes
            loop = asyncio.get_running_loop()
            self.peer_tokens = bus.watch(keys.alive("retriever", "*"),
                                         inbox=Inbox(self.team.file.bus.inbox, loop, passive=True))
            peers = asyncio.create_task(self._idle_tokens(stop))
            asyncio.get_running_loop().call_later(1.0, self._tokens_known)
            beat = asyncio.create_task(node.heartbeat())
            # token losses act at once, not at the next frame
            watcher = asyncio.create_task(node.follow(robots, self._liveliness, self.throttle))
            stopper = wake_on(stop, control)
            while not stop.is_set():
                samples = await control.get(timeout=0.5)
                if samples:
                    with bus.lock:
                        self._control(samples)
        finally:
            for task in (beat, watcher, stopper, peers):
                if task is not None:
                    task.cancel()
            await node.leave()
            if self.events is not None:
                self.events.close()
            self.log.info("stopped", frames=self.frames, executions=self.coordinator.started)


def build_parser() -> argparse.ArgumentParser:
    parser = base_parser("retrieverd", "The retriever/coordinator of a team over Zenoh.")
    parser.add_argument("--trials", action="store_true", help="experiment 1: accept the lab's trial resets")
    parser.add_argument("--robot", type=ROBOT, help="the robot it runs on, one of [team] coordinators (default: "
                        "[team] retriever)")
    parser.add_argument("--events", metavar="FILE.mcap", type=output_file(".mcap"),
                        help="record its claims of terms, for the failover's invariant checker")
    parser.add_argument("--gamecontroller", metavar="HOST:PORT", type=HOST_PORT,
                        help="follow the GameController's packets on HOST:PORT ([gamecontroller] on, with this listen)")
    return parser


def main(argv: list[str] | None = None) -> int:
    quit_on_signals()
    args = build_parser().parse_args(argv)
    log = Log("retrieverd" if args.robot is None else f"retrieverd.{args.robot}", args.log_format, args.log_level)
    team = load_or_exit(args.config, log).with_gamecontroller(args.gamecontroller)
    daemon = RetrieverDaemon(team, log, args.trials, args.robot, args.events)
    return run(daemon.main, daemon.reload.request)


if __name__ == "__main__":
    sys.exit(main())
