"""``retrieverd --config config/team.toml``: the retriever/coordinator as a daemon.

It runs on the retriever robot: it reads that robot's perceptions (``perception/<retriever>``), and each one is
a step of the sans-IO :class:`~retrieverd.core.Coordinator`. After the step it answers fieldsim's lockstep frame
on ``sync/retriever``. It watches the robots' liveliness tokens: a robot whose token vanishes while it plays a
case aborts that case at once.
"""

from __future__ import annotations

import asyncio
import sys

from casecoord.daemon import Log, Node, Throttle, base_parser, control_op, load_or_exit, run
from casecoord.messaging import Messenger
from casecoord.percepts import ContractError, decode_perception
from casecoord.team import COORDINATOR, Team
from casecoord.transport import Transport
from casecoord.trials import trial_library
from retrieverd.core import Coordinator

SYNC_ID = "retriever"


class RetrieverDaemon:
    def __init__(self, team: Team, log: Log) -> None:
        self.team, self.log = team, log
        tf = team.file
        self.me = tf.team.retriever
        self.node = Node(team, "retriever", self.me, log)
        self.keys = self.node.keys
        self.endpoints = [*tf.team.robots, COORDINATOR]
        self.coordinator = self._coordinator()
        self.trial: str | None = None  # the current trial's id, until its end was announced
        self.throttle = Throttle(log)
        self.frames = 0
        self.t = 0.0
        self.alive: set[str] = set()
        self.transport: Transport | None = None
        self.inboxes: list = []

    def _coordinator(self, trial: bool = False) -> Coordinator:
        """A fresh coordinator: for play, or for one trial of experiment 1 (the trial library, one execution)."""
        t, tf = self.team, self.team.file
        return Coordinator(self.me, list(tf.team.robots), trial_library(t.library) if trial else t.library, t.field,
                           t.coord, Messenger(COORDINATOR, self.endpoints, t.messaging),
                           active=tf.play.mode == "cbr", max_executions=1 if trial else None)

    def report(self) -> dict:
        c = self.coordinator
        return {"role": "retriever", "id": self.me, "frames": self.frames, "state": c.state,
                "records": [[r.exec_id, r.case_id, list(r.robots), round(r.started, 3), r.outcome, r.origin,
                             r.detail, round(r.ended, 3)] for r in c.records],
                "traffic": self.transport.report() if self.transport else {}, "alive": sorted(self.alive)}

    def _control(self, samples: list[tuple[str, bytes]]) -> None:
        for _, data in samples:
            try:
                op = control_op(data)
            except ValueError as exc:
                self.throttle.warn("control message rejected", why=str(exc))
                continue
            if op.get("op") == "trial":
                self.coordinator = self._coordinator(trial=True)
                self.transport.reset(int(op.get("seed", 0)))
                for inbox in self.inboxes:
                    inbox.drain()
                self.trial = str(op.get("id"))
            if op.get("op") in ("report", "trial"):
                self.node.bus.put_json(self.keys.report("retriever", self.me),
                                       {**self.report(), "request": op.get("id")})

    def _liveliness(self, samples: list[tuple[str, bytes]]) -> None:
        for key, change in samples:
            rid = self.keys.last(key)
            if change == b"+":
                self.alive.add(rid)
                self.log.info("robot up", robot=rid)
                continue
            self.alive.discard(rid)
            out = self.coordinator.robot_lost(self.t, rid)
            self.log.warning("robot gone", robot=rid, aborted=bool(out))
            if out and self.transport is not None:
                self.transport.send(self.t, out)

    async def main(self, stop: asyncio.Event) -> None:
        node, keys, bus = self.node, self.keys, self.node.bus
        await node.join()
        tf = self.team.file
        self.transport = tr = Transport(bus, keys, COORDINATOR, self.endpoints, tf.channel, tf.play.seed, self.me)
        perceptions = bus.subscribe(keys.perception(self.me), maxlen=8)
        inboxes = [bus.subscribe(k) for k in tr.subscriptions()]
        self.inboxes = [perceptions, *inboxes]
        control = bus.subscribe(keys.control)
        robots = bus.watch(keys.alive("robot", "*"))
        node.announce()
        beat = asyncio.create_task(node.heartbeat())

        async def watch() -> None:  # token losses act at once, not at the next frame
            while True:
                self._liveliness(await robots.get())

        watcher = asyncio.create_task(watch())
        try:
            while not stop.is_set():
                samples = await perceptions.get(timeout=0.1)
                self._control(control.drain())
                if not samples:
                    continue
                _, data = samples[-1]
                try:
                    p = decode_perception(data)
                except ContractError as exc:
                    self.throttle.warn("perception rejected", why=str(exc)[:120])
                    continue
                self.t = p.t
                msgs = tr.receive([s for inbox in inboxes for s in inbox.drain()])
                before = self.coordinator.state
                out = self.coordinator.step(p, msgs)
                self.frames += 1
                tr.send(p.t, out)
                recs = self.coordinator.records
                if self.trial is not None and recs and recs[0].outcome:  # tell the lab at once that it ended
                    bus.put_json(keys.report("retriever", self.me), {**self.report(), "request": f"{self.trial}:ended"})
                    self.trial = None
                bus.put(keys.sync(SYNC_ID), p.frame.to_bytes(8, "little"))
                if self.coordinator.state != before:
                    self.log.debug("transition", t=round(p.t, 3), old=before, new=self.coordinator.state)
        finally:
            beat.cancel()
            watcher.cancel()
            await node.leave()
            self.log.info("stopped", frames=self.frames, executions=len(self.coordinator.records))


def main(argv: list[str] | None = None) -> int:
    parser = base_parser("retrieverd", "The retriever/coordinator of a team over Zenoh.")
    args = parser.parse_args(argv)
    log = Log("retrieverd", args.log_format, args.log_level)
    team = load_or_exit(args.config, log)
    return run(RetrieverDaemon(team, log).main)


if __name__ == "__main__":
    sys.exit(main())
