"""The retriever/coordinator state machine (docs/coordination.md, the paper's Figure 2a), sans-IO.

``INIT`` (localise) -> ``SEARCH`` (while the ball is not seen) -> ``RETRIEVE`` (from its own perception and the
teammates' reported positions) -> ``SEND_INFO`` (the assignment to the robots) -> ``WAIT_SYNC`` (until every
robot of the case is ready at its initial position, itself included) -> ``EXECUTE`` (until every robot has
finished) -> ``INIT``. When a robot aborts, or a barrier is not reached in time, it tells every robot to abort;
the outcome of every execution is recorded. In reliable mode it re-announces the execution's state
periodically (``Status``) so that a robot that missed a message catches up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from casecoord.ballmodel import BallModel, rotate
from casecoord.budget import Budget
from casecoord.cases.library import Library
from casecoord.config import CoordinationConfig, FieldConfig
from casecoord.execution import Transition, plan_case, walk_time, within_scope
from casecoord.messaging import Messenger, Outgoing
from casecoord.percepts import Perception
from casecoord.protocol import ENDED_PHASES, Abort, Assign, Done, Go, Message, Ready, Status, TeamState
from casecoord.retrieval import Query, Retriever, Robot

INIT, SEARCH, RETRIEVE, SEND_INFO = "INIT", "SEARCH", "RETRIEVE", "SEND_INFO"
WAIT_SYNC, EXECUTE = "WAIT_SYNC", "EXECUTE"


@dataclass
class Record:
    """One case execution as the coordinator saw it."""

    exec_id: int
    case_id: str
    robots: tuple[str, ...]
    started: float
    outcome: str = ""  # success | timeout | network | lost_case | refused
    origin: str = ""
    detail: str = ""
    ended: float = 0.0
    ready_at: float | None = None


@dataclass
class Coordinator:
    me: str  # the retriever robot's id
    team: list[str]
    library: Library
    config: FieldConfig
    coord: CoordinationConfig
    messenger: Messenger
    state: str = INIT
    records: list[Record] = field(default_factory=list)
    ignored: dict[str, int] = field(default_factory=dict)  # messages that did not concern an execution, by reason
    transitions: list[Transition] = field(default_factory=list)
    active: bool = True  # False: never retrieves (the implicit-only team)
    max_executions: int | None = None  # stop retrieving after this many (the trials run exactly one)
    budget: Budget | None = None  # a message budget (casecoord.budget): a case starts only when it is affordable

    def __post_init__(self) -> None:
        self.retriever = Retriever(self.library)
        self.mates: dict[str, TeamState] = {}
        self.exec_id = 0
        self.record: Record | None = None
        self.ready: set[str] = set()
        self.done: set[str] = set()
        self.deadline = 0.0
        self.next_retrieve = 0.0
        self.settle_until = 1.0
        self.next_status = 0.0
        self.status_until = 0.0
        self.last_status: Status | None = None
        self.digest = bytes.fromhex(self.library.digest[:16])
        self._out: list[Outgoing] = []
        self._ball_model = BallModel(0.5)
        self.outside_since: float | None = None
        self.execute_eta = 0.0
        self.actions = 1
        self.case_ball_odo: tuple[float, float] | None = None

    def _send(self, now: float, kind: type, dst: str | None, **fields: object) -> None:
        self._out += self.messenger.send(now, kind, dst, **fields)

    # --- the frame ------------------------------------------------------------------------------------

    def step(self, p: Perception, inbox: list[Message]) -> list[Outgoing]:
        t = p.t
        self._out = []
        if self.active:
            self._ball_model.observe(p)  # the ball as the retriever robot sees it, in its odometry frame
        for m in inbox:
            msg, acks = self.messenger.receive(t, m)
            self._out += acks
            if msg is not None:
                self._on_message(t, msg)
        self._run(t, p)
        self._announce(t)
        self._out += self.messenger.tick(t)
        if self.budget is not None:
            self.budget.spend(t, self._out)
        return self._out


    def replace_library(self, library: Library) -> bool:
        """Take a new case library (a reload), between executions only; False while one is running."""
        if self.record is not None and not self.record.outcome:
            return False
        self.library, self.retriever = library, Retriever(library)
        self.digest = bytes.fromhex(library.digest[:16])
        return True

    def robot_lost(self, t: float, robot: str) -> list[Outgoing]:
        """A teammate is gone (its daemon's liveliness token vanished): forget its team state, and abort at once
        the execution it plays in. Returns the messages to send."""
        self._out = []
        self.mates.pop(robot, None)
        self.messenger.forget(robot)
        rec = self.record
        if rec is not None and not rec.outcome and robot in rec.robots and self.state in (WAIT_SYNC, EXECUTE):
            self._fail(t, "network", f"robot {robot} is gone (its liveliness token vanished)")
        if self.budget is not None:
            self.budget.spend(t, self._out)
        return self._out

    def _ball(self, t: float, p: Perception) -> tuple[float, float] | None:
        """Its own ball estimate while recent (one frame of reference, no jumps between robots' localisation
        errors), else the freshest of the teammates'."""
        best, age = (p.ball, p.ball_age) if p.ball is not None else (None, math.inf)
        if age < 0.5:
            return best
        for s in self.mates.values():
            if s.ball is not None and (t - s.t) + s.ball_age < age:
                best, age = s.ball, (t - s.t) + s.ball_age
        return best if age < 1.0 else None

    def _run(self, t: float, p: Perception) -> None:
        if self.state == INIT:
            if t >= self.settle_until and self.active and not self._exhausted():
                self._goto(t, SEARCH if self._ball(t, p) is None else RETRIEVE, "localised")
        elif self.state == SEARCH:
            if self._ball(t, p) is not None:
                self._goto(t, RETRIEVE, "ball seen")
        elif self.state == RETRIEVE:
            ball = self._ball(t, p)
            if ball is None:
                self._goto(t, SEARCH, "ball lost")
            elif t >= self.next_retrieve:
                self.next_retrieve = t + self.coord.retrieve_period
                self._retrieve(t, p, ball)
        elif self.state == WAIT_SYNC:
            if t > self.deadline and not self._working(t, "ADAPT", 1):
                self._fail(t, self._diagnose("ADAPT", "WAIT_AT_POS"), "the robots were not ready in time")
            else:
                if not self._outside_scope(p):
                    self.outside_since = None
                elif self.outside_since is None:
                    self.outside_since = t
                elif t - self.outside_since >= self.coord.lost_after:
                    self._fail(t, "lost_case", "the ball left the case's scope")
        elif self.state == EXECUTE and t > self.deadline and not self._working(t, "EXECUTE", self.actions):
            self._fail(t, self._diagnose("EXECUTE", "WAIT_END"), "the robots did not finish in time")

    def _working(self, t: float, state: str, extensions: int) -> bool:
        """With progress-aware deadlines, a barrier's deadline waits for the robots still working on it (their
        fresh team states say so): each robot decides its own timeout, up to its possible extensions."""
        c = self.coord
        if c.deadlines != "progress" or t > self.deadline + c.max_extension * extensions:
            return False
        rec = self.record
        have = self.ready if self.state == WAIT_SYNC else self.done
        missing = [r for r in rec.robots if r not in have]
        return bool(missing) and all(
            (s := self.mates.get(r)) is not None and s.exec_id == rec.exec_id and s.state == state and t - s.t < 1.0
            for r in missing)

    def _exhausted(self) -> bool:
        return self.max_executions is not None and len(self.records) >= self.max_executions

    def _available(self, t: float, p: Perception) -> list[Robot]:
        robots = [Robot(self.me, p.x, p.y, math.degrees(p.theta))]
        for rid, s in self.mates.items():
            if rid != self.me and t - s.t <= self.coord.teammate_timeout and s.state == "WAIT_INFO":
                robots.append(Robot(rid, s.x, s.y, math.degrees(s.theta)))
        return robots

    def _retrieve(self, t: float, p: Perception, ball: tuple[float, float]) -> None:
        if math.hypot(*self._ball_model.velocity()) > self.coord.ball_still:
            return
        if self.budget is not None and not self.budget.can_afford(t, self.budget.config.case_cost):
            return
        robots = self._available(t, p)
        query = Query(ball, tuple(sorted(robots, key=lambda r: r.id)), tuple(p.opponents))
        best = self.retriever.retrieve(query, top=1)
        if not best:
            return
        c = best[0]
        entry = self.library.get(c.case_id)
        self._goto(t, SEND_INFO, f"retrieved {c.case_id} (cost {c.cost:.0f} mm)")
        if self.budget is not None:
            self.budget.charge(t, self.budget.config.case_reserve)
        self.exec_id = self.exec_id % 65535 + 1
        robots_for = tuple(r for _, r in c.assignment)
        base = entry.base_id
        self.record = Record(self.exec_id, c.case_id, robots_for, t)
        self.records.append(self.record)
        self.ready, self.done = set(), set()
        self._send(t, Assign, None, exec_id=self.exec_id, case=base, mirror=entry.mirrored, digest=self.digest,
                   robots=robots_for, ball=ball)
        plans = plan_case(entry, ball, self.config, self.coord)
        poses = {r.id: r for r in robots}
        adapt = 0.0
        for role, rid in c.assignment:
            x, y, _ = plans[role].start
            pose = poses[rid]
            adapt = max(adapt, walk_time(math.hypot(x - pose.x, y - pose.y), math.pi, self.config, self.coord))
        self.execute_eta = max(pl.eta(self.coord.action_margin) for pl in plans.values())
        self.actions = max(len(pl.actions) for pl in plans.values())
        self.deadline = t + adapt + self.coord.adapt_margin + self.coord.coordinator_margin
        self.case_ball, self.case_tau = ball, (entry.case.scope.ball.tau_x, entry.case.scope.ball.tau_y)
        fresh = p.ball_age < 0.5 and self._ball_model.last is not None
        self.case_ball_odo = (self._ball_model.mean() or self._ball_model.last) if fresh else None
        self._status(t, "assigned")
        self._goto(t, WAIT_SYNC, "assignment sent")

    def _outside_scope(self, p: Perception) -> bool:
        """Its own robot sees the ball well away from where it was at the retrieval (judged in the odometry
        frame, which localisation errors do not move; without a recent sighting the robots judge alone)."""
        last, ref = self._ball_model.last, self.case_ball_odo
        if p.ball_age > 0.5 or last is None or ref is None:
            return False
        odo = p.odometry or (p.x, p.y, p.theta)
        moved = rotate(last[0] - ref[0], last[1] - ref[1], p.theta - odo[2])
        return not within_scope(*moved, self.case_tau, self.coord.scope_margin)

    # --- messages ---------------------------------------------------------------------------------------

    def _on_message(self, t: float, m: Message) -> None:
        if isinstance(m, TeamState):
            self.mates[m.sender] = m
            return
        rec = self.record
        if rec is None or rec.outcome or getattr(m, "exec_id", None) != rec.exec_id:
            if rec is None or getattr(m, "exec_id", None) != rec.exec_id:  # late ones of the last are expected
                self.ignored["another execution"] = self.ignored.get("another execution", 0) + 1
            return
        if m.sender not in rec.robots:
            self.ignored["not a robot of the execution"] = self.ignored.get("not a robot of the execution", 0) + 1
            return
        if isinstance(m, Abort):
            self._fail(t, m.reason, f"robot {m.origin} aborted", origin=m.origin)
        elif isinstance(m, Ready) and self.state == WAIT_SYNC and m.sender in rec.robots:
            self.ready.add(m.sender)
            if self.ready >= set(rec.robots):
                rec.ready_at = t
                self._send(t, Go, None, exec_id=rec.exec_id)
                self.deadline = t + self.execute_eta + self.coord.coordinator_margin
                self._status(t, "executing")
                self._goto(t, EXECUTE, "every robot is ready")
        elif isinstance(m, Done) and not m.all_done and m.sender in rec.robots and self.state == EXECUTE:
            self.done.add(m.sender)
            if self.done >= set(rec.robots):
                self._send(t, Done, None, exec_id=rec.exec_id, all_done=True)
                self._finish(t, "success", self.me, "every robot finished its actions")

    # --- endings --------------------------------------------------------------------------------------

    def _diagnose(self, slow: str, waiting: str) -> str:
        """Why a barrier was missed: robots still working on it (timeout), or messages lost (network)."""
        rec = self.record
        have = self.ready if self.state == WAIT_SYNC else self.done
        missing = [r for r in rec.robots if r not in have]
        reasons = set()
        for r in missing:
            s = self.mates.get(r)
            if r == self.me:
                reasons.add("timeout")  # its own robot: a local link never loses messages
            elif s is not None and s.exec_id == rec.exec_id and s.state == slow:
                reasons.add("timeout")
            else:
                reasons.add("network")  # it never got the assignment/go, or its ready/done was lost
        return "network" if "network" in reasons else "timeout"

    def _fail(self, t: float, reason: str, why: str, origin: str | None = None) -> None:
        rec = self.record
        self._send(t, Abort, None, exec_id=rec.exec_id, reason=reason, origin=origin or self.me)
        self._finish(t, reason, origin or self.me, why)

    def _finish(self, t: float, outcome: str, origin: str, why: str) -> None:
        rec = self.record
        rec.outcome, rec.origin, rec.detail, rec.ended = outcome, origin, why, t
        self._status(t, "ended" if outcome == "success" else outcome)  # the robots that missed it learn why
        self.status_until = t + 2.0
        self.settle_until = t + 1.0
        self._goto(t, INIT, f"{outcome}: {why}")

    # --- re-announcement (reliable mode) ----------------------------------------------------------------

    def _status(self, t: float, phase: str) -> None:
        rec = self.record
        entry = self.library.get(rec.case_id)
        self.last_status = Status(self.me, 0, rec.exec_id, phase, entry.base_id, entry.mirrored, self.digest,
                                  rec.robots, self.case_ball)
        self.next_status = t + self.messenger.config.status_period

    def _announce(self, t: float) -> None:
        if not self.messenger.reliable or self.last_status is None or t < self.next_status:
            return
        s = self.last_status
        if s.phase in ENDED_PHASES and t > self.status_until:
            return
        self.next_status = t + self.messenger.config.status_period
        self._send(t, Status, None, exec_id=s.exec_id, phase=s.phase, case=s.case, mirror=s.mirror,
                   digest=s.digest, robots=s.robots, ball=s.ball)

    def _goto(self, t: float, state: str, why: str) -> None:
        if state != self.state:
            self.transitions.append(Transition(t, self.messenger.me, self.state, state, why))
            self.state = state
