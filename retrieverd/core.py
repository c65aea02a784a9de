"""The retriever/coordinator state machine (the paper's Figure 2a; docs/coordination.md), sans-IO.

``INIT`` (localise) -> ``SEARCH`` (while the ball is not seen) -> ``RETRIEVE`` (from its own perception and the
teammates' reported positions) -> ``SEND_INFO`` (the assignment to the robots) -> ``WAIT_SYNC`` (until every
robot of the case is ready at its initial position, itself included) -> ``EXECUTE`` (until every robot has
finished) -> ``INIT``. The machine is one table, :data:`RULES`: (state, event) -> the handler and the states it
goes to. Every frame is a ``FRAME`` event for the state it is in (CABSL's "transitions, then action" of each
state); the robots' messages, a robot gone, the GameController and a higher term are events of their own.
``SEND_INFO`` acts in the frame it is entered (:data:`AT_ONCE`): the assignment leaves with its retrieval.

When a robot aborts, or a barrier is not reached in time, it tells every robot to abort; the outcome of every
execution is recorded. In reliable mode it re-announces the execution's state
periodically (``Status``) so that a robot that missed a message catches up.

Failover (docs/failover.md): every robot listed in ``[team] coordinators`` runs a coordinator; one is active per
term and the others wait in ``STANDBY``. Terms only grow, and candidate ``k`` of ``n`` only claims terms
``t`` with ``t % n == k``, so two candidates never claim the same term. The active one sends a ``Lead``
heartbeat (with more than one candidate); a standby that hears none for ``lease`` seconds (or sees the leader's
liveliness token vanish) claims the next term of its own, ``stagger`` seconds later for each live candidate
ahead of it. A coordinator that hears a higher term, from a coordinator or a robot, steps down at once and ends
its execution (``network``). The active coordinator stays active until it fails: a returning candidate that
ranks higher waits as a standby (no flapping).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from casecoord.cases.library import Library
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.domain.ballmodel import BallModel, rotate
from casecoord.domain.gamecontroller import GameState
from casecoord.domain.machines import (
    CoordinatorState,
    GamePhase,
    ProtocolError,
    RobotState,
    Rule,
    Transition,
    check_transition,
    edges,
    keep_newest,
)
from casecoord.domain.percepts import Perception
from casecoord.protocol.budget import Budget
from casecoord.protocol.messages import ENDED_PHASES, Abort, Assign, Done, Go, Lead, Message, Ready, Status, TeamState
from casecoord.protocol.messenger import Messenger, Outgoing
from casecoord.protocol.setup import TeamSetup
from casecoord.retrieval.common import Candidate, Query, Robot
from casecoord.retrieval.plan import plan_case, walk_time, within_scope
from casecoord.retrieval.vector import Retriever, shared_retriever

STANDBY, INIT, SEARCH, RETRIEVE, SEND_INFO, WAIT_SYNC, EXECUTE = CoordinatorState
STATES = tuple(CoordinatorState)
LEADING = (INIT, SEARCH, RETRIEVE)  # leading, no execution
RUNNING = (WAIT_SYNC, EXECUTE)  # an execution under way
RACE_CANDIDATES = 8  # with opponents near, the best cases tried in turn for one its robots can set up in time
END_ANNOUNCE_MAX = 10.0  # s after an end that it is announced on to a robot that still says it is in the execution
STEADY = 5  # Leads in a row (each within 3 heartbeats of the last) before their silence is trusted


class CoordinatorEvent(StrEnum):
    """What happens to the coordinator: each frame, the robots' messages of its execution, a robot gone, the
    GameController, a higher term."""

    FRAME = "FRAME"  # a frame: the state's own checks (the ball, deadlines, a case to start)
    READY = "READY"  # a robot of the execution is at its initial position
    DONE = "DONE"  # a robot of the execution finished its actions
    ABORTED = "ABORTED"  # a robot of the execution aborted it
    ROBOT_LOST = "ROBOT_LOST"  # a robot of the execution is gone (its liveliness token vanished)
    STOPPED = "STOPPED"  # the game left PLAYING, a robot of the case was penalised, or a set play began
    HIGHER_TERM = "HIGHER_TERM"  # another coordinator leads a higher term: it steps down


C = CoordinatorEvent
# The whole machine in one place: (state, event) -> the handler and the states it goes to from there, each with
# its label in the docs' figure (the paper's Figure 2a, and the failover's STANDBY).
RULES: dict[tuple[CoordinatorState, CoordinatorEvent], Rule] = {
    (STANDBY, C.FRAME): Rule("_elect", {INIT: "elected: claims a term"}),
    (INIT, C.FRAME): Rule("_localise", {SEARCH: "localised, no ball", RETRIEVE: "localised, ball seen"}),
    (SEARCH, C.FRAME): Rule("_search", {RETRIEVE: "ball seen"}),
    (RETRIEVE, C.FRAME): Rule("_look_up", {SEARCH: "ball lost", SEND_INFO: "a case retrieved"}),
    (SEND_INFO, C.FRAME): Rule("_send_info", {WAIT_SYNC: "Assign sent"}),
    (WAIT_SYNC, C.FRAME): Rule("_wait_sync", {INIT: "abort"}),
    (WAIT_SYNC, C.READY): Rule("_ready", {EXECUTE: "all Ready: Go"}),
    (WAIT_SYNC, C.DONE): Rule(None),
    (EXECUTE, C.FRAME): Rule("_wait_end", {INIT: "all Done, or abort"}),
    (EXECUTE, C.READY): Rule(None),
    (EXECUTE, C.DONE): Rule("_done", {INIT: "all Done, or abort"}),
    **{(s, C.ABORTED): Rule("_robot_aborted", {INIT: "abort"}) for s in RUNNING},
    **{(s, C.ROBOT_LOST): Rule("_robot_gone", {INIT: "abort"}) for s in RUNNING},
    **{(s, C.STOPPED): Rule("_game_stopped", {INIT: "abort"}) for s in RUNNING},
    # a higher term: it steps down (during an execution, it aborts it first: to INIT, then STANDBY)
    **{(s, C.HIGHER_TERM): Rule("_step_down", {STANDBY: "higher term"}) for s in LEADING},
    **{(s, C.HIGHER_TERM): Rule("_step_down", {INIT: "abort"}) for s in RUNNING},
}
# (from, to) -> when: the edges of RULES, for the figure and for the check of every change of state
TRANSITIONS: dict[tuple[str, str], str] = edges(RULES, STATES)
AT_ONCE = (SEND_INFO,)  # a state that acts in the frame it is entered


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
    term: int = 0


@dataclass
class Coordinator:
    me: str  # the retriever robot's id
    team: Sequence[str]  # the team's robot ids
    library: Library
    config: FieldConfig
    coord: CoordinationConfig
    messenger: Messenger
    active: bool = True  # False: never retrieves (the implicit-only team)
    max_executions: int | None = None  # stop retrieving after this many (the trials run exactly one)
    budget: Budget | None = None  # a message budget (casecoord.protocol.budget): a case starts only when affordable
    candidates: tuple[str, ...] = ()  # the robots that may coordinate, in order (default: only this one)
    on_event: Callable[[tuple[Any, ...]], None] | None = None  # its claims, for lab.verify.invariants
    # the candidates' tokens are all known (a daemon sets it once its liveliness query had time to answer)
    tokens_known: bool = True
    keep: int | None = None  # the newest records and transitions kept (None: all); started and totals count all
    gamecontroller: bool = False  # a GameController rules the game: no case before its first state
    goalkeeper: str | None = None  # the team's goalkeeper ([team] goalkeeper): never assigned to a case

    def __post_init__(self) -> None:
        # its state, not settings (set here, not as fields: mypyc's dataclasses have no init=False): where the
        # machine is, the executions it ran, what it ignored
        self.state: CoordinatorState = STANDBY
        self.records: list[Record] = []
        self.ignored: Counter[str] = Counter()  # not of an execution, by reason
        self.transitions: list[Transition] = []
        self.started = 0  # executions started
        self.totals: Counter[str] = Counter()  # executions ended, by outcome
        self.candidates = tuple(self.candidates) or (self.me,)
        if self.me not in self.candidates:
            raise ValueError(f"robot {self.me!r} is not one of the coordinator candidates {list(self.candidates)}")
        self.rank = self.candidates.index(self.me)
        self.term = 0  # the highest term heard, or its own while it leads
        self.leader: str | None = None  # the robot whose coordinator leads self.term
        self.claims: list[tuple[float, int]] = []  # (when, term) of every term it claimed
        self.stepped_down: list[tuple[float, int, int]] = []  # (when, its term, the higher term heard)
        self.down: set[str] = set()  # candidates whose liveliness token is gone
        self.up: set[str] = set()  # candidates whose liveliness token is there
        self.first_t: float | None = None  # the time of its first frame
        self.heard_team = False  # a robot's team state came (it says the term the robots follow)
        self.last_lead = 0.0  # when the leader of self.term was last heard (or, before any, when it started)
        self.leader_gone_at: float | None = None  # when the leader's token vanished
        self.next_lead = 0.0
        # Leads heard in a row from the leader of self.term (not only its term, from the robots): only once they
        # come steadily does their silence mean a fault; before, only its token's loss does (a standby that just
        # started hears the leader late and in bursts while its links form)
        self.beats = 0
        self._wall: float | None = None
        self.last_lead_wall: float | None = None
        self.claim_why = ""
        self.game: GameState | None = None  # the GameController's state (None: none, the game is always on)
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
        self.chosen: tuple[Candidate, tuple[float, float], dict[str, Robot]] | None = None  # SEND_INFO's case

    def _send(self, now: float, kind: type, dst: str | None, **fields: object) -> None:
        self._out += self.messenger.send(now, kind, dst, **fields)

    # --- the frame ------------------------------------------------------------------------------------

    @property
    def leading(self) -> bool:
        return self.state != STANDBY

    def step(self, p: Perception, inbox: list[Message], wall: float | None = None) -> list[Outgoing]:
        """One frame. ``wall``: the host's monotonic clock (a daemon's); a leader's silence must then also last
        ``lease_wall`` of it (in lockstep the team's clock runs tens of times faster than the wall's)."""
        t = p.t
        self._out = []
        self._wall = wall
        if self.first_t is None:
            self.first_t = self.last_lead = t
        if self.active:
            self._ball_model.observe(p)  # the ball as the retriever robot sees it, in its odometry frame
        for m in inbox:
            if not self._heard(t, m):
                continue
            msg, acks = self.messenger.receive(t, m)
            self._out += acks
            if msg is not None:
                self._on_message(t, msg)
        standby = self.state == STANDBY
        state = self.state
        self._fire(t, C.FRAME, p)
        if self.state != state and self.state in AT_ONCE:
            self._fire(t, C.FRAME, p)
        if not standby:
            self._lead(t)
        self._announce(t)
        self._out += self.messenger.tick(t)
        if self.budget is not None:
            self.budget.spend(t, self._out)
        return self._out

    def _fire(self, t: float, event: CoordinatorEvent, *args: Any) -> None:
        """Run the handler of (the current state, ``event``) in :data:`RULES`; an event the state does not list
        is a bug (:class:`ProtocolError`)."""
        rule = RULES.get((self.state, event))
        if rule is None:
            raise ProtocolError(f"{event} is not an event of the coordinator's state {self.state}")
        if rule.handler is not None:
            getattr(self, rule.handler)(t, *args)

    # --- terms ----------------------------------------------------------------------------------------

    def _count(self, why: str) -> None:
        self.ignored[why] += 1

    def _heard(self, t: float, m: Message) -> bool:
        """The term of a message: a higher one makes it step down; a coordinator's of the current term is a
        heartbeat. True when the message is for the state machine: team states always (positions), the rest
        only of its own term while it leads."""
        from_coordinator = m.sender == self.messenger.me
        if m.term > self.term:
            if self.leading:
                self._fire(t, C.HIGHER_TERM, m.term)
            self.term = m.term
            self.leader = m.host if isinstance(m, Lead) else self._host_of(m.term)
            self.leader_gone_at = None if self.leader not in self.down else t
            self.last_lead = t
            self.beats = int(from_coordinator)
        elif from_coordinator and m.term == self.term and not self.leading:
            self.beats = self.beats + 1 if t - self.last_lead <= 3 * self.coord.heartbeat else 1
            self.last_lead = t
            self.last_lead_wall = self._wall
            if isinstance(m, Lead) and m.host != self.leader:
                self._count("a Lead whose host does not own its term")
        if isinstance(m, TeamState):
            self.heard_team = True
            return True
        if from_coordinator:
            if m.term < self.term:
                self._count("an older term")
            return False  # another coordinator's: only its term matters here
        if not self.leading or m.term != self.term:
            self._count("an older term" if m.term < self.term else "not its term")
            return False
        return True

    def _host_of(self, term: int) -> str:
        return self.candidates[term % len(self.candidates)]

    def candidate_up(self, t: float, robot: str, up: bool) -> None:
        """A candidate's liveliness token came or went (the daemon watches them; the engine simulates them):
        the leader's gone means no waiting for its lease. A token that comes back after its loss was confirmed
        (the daemon's Presence ignores shorter flaps) does not bring its term back: the process that led it
        died or was cut off, and a restarted one, in its first lease, leads nothing. So the standby still claims
        at its next frame (in lockstep a restart can beat fieldsim's ``leave_pause``)."""
        if up:
            self.down.discard(robot)
            self.up.add(robot)
            return
        self.down.add(robot)
        self.up.discard(robot)
        if robot == self.leader and robot != self.me:
            self.leader_gone_at = t

    def _elect(self, t: float, p: Perception | None = None) -> None:
        """A standby: claim the next term of its own once the leader is silent for a lease (or gone), after
        the live candidates ahead of it had their turn."""
        c, first = self.coord, self.first_t
        if first is None or t - first < c.lease:  # first listen: a team that runs already says its term
            return
        if self.leader is None and first > c.lease and not self.heard_team:
            # it joined a game under way (a restart): before it claims a term no one holds, the robots say which
            # they follow. In lockstep the team's clock can run a lease before the links to them are up
            return
        ahead = sum(1 for r in self.candidates[:self.rank] if r not in self.down and r != self.leader)
        if self.leader_gone_at is not None:
            due = self.leader_gone_at + c.stagger * ahead
        elif self.leader == self.me:  # a term of its own that it does not lead: an earlier run's (or forged)
            due = self.last_lead + c.stagger * ahead
        elif self.leader is not None and self.beats < STEADY:
            # not heard steadily yet: its token is there (no link to it yet, or it is hung), or the tokens are not
            # all known yet: wait for the token's loss; a leader whose token is not there is gone
            if self.leader in self.up or not self.tokens_known:
                return
            due = self.last_lead + c.stagger * ahead
        else:
            due = self.last_lead + c.lease + c.stagger * ahead
            if self._wall is not None and self.last_lead_wall is not None and \
                    self._wall - self.last_lead_wall < c.lease_wall:
                return
        if t < due:
            return
        self.claim_why = ("its leader's token vanished" if self.leader_gone_at is not None else
                          "no leader yet" if self.leader is None else
                          f"term {self.term} is its own, from before it started" if self.leader == self.me else
                          f"no Lead from robot {self.leader} since {self.last_lead:.3f}" if self.beats >= STEADY else
                          f"robot {self.leader} was never heard, and its token is not there")
        n = len(self.candidates)
        term = self.term + 1
        term += (self.rank - term) % n
        old = self.term
        self.term, self.leader, self.leader_gone_at = term, self.me, None
        self.messenger.term = term
        self.messenger.cancel()
        self.claims.append((t, term))
        if self.on_event is not None:  # with the last time it heard the old leader: the fault came after it
            self.on_event(("claim", t, self.me, term, self.last_lead if self.beats else None))
        self.mates = {r: s for r, s in self.mates.items() if s.term <= term}
        self.settle_until = max(self.settle_until, t + c.takeover_settle)
        self.next_retrieve = 0.0
        self.next_lead = t
        self._goto(t, INIT, f"claims term {term} (after term {old})")
        self._lead(t)

    def _lead(self, t: float) -> None:
        """The heartbeat, when a standby could take over: a Lead at once on a claim, then every ``heartbeat`` s.
        (A lone candidate's term reaches the robots with its first assignment.)"""
        if t < self.next_lead or len(self.candidates) < 2:
            return
        self.next_lead = t + self.coord.heartbeat
        self._send(t, Lead, None, host=self.me)

    def _step_down(self, t: float, higher: int) -> None:
        """A higher term exists: end its execution (the robots that still follow it learn why) and stand by."""
        rec = self.record
        self.stepped_down.append((t, self.term, higher))
        if rec is not None and not rec.outcome:
            self._fail(t, "network", f"failover: term {higher} took over from term {self.term}")
        self.messenger.cancel()
        self.last_status = None
        self._goto(t, STANDBY, f"heard term {higher}, above its term {self.term}")

    def replace_library(self, library: Library) -> bool:
        """Take a new case library (a reload), between executions only; False while one is running."""
        if self.record is not None and not self.record.outcome:
            return False
        self.library = library
        self.digest = bytes.fromhex(library.digest[:16])
        return True

    # --- the GameController (docs/gamecontroller.md) ----------------------------------------------------------

    def game_update(self, t: float, game: GameState | None) -> list[Outgoing]:
        """A new state from the GameController. Cases are retrieved only while the game is PLAYING and the other
        team takes no set play; during our set play, only the cases tagged for it. An execution in progress ends
        when the game leaves PLAYING or a set play begins (``game_stopped``), or when one of its robots is
        penalised (``penalized``). Returns the messages to send."""
        self._out = []
        old, self.game = self.game, game
        if self.budget is not None:
            self.budget.follow_game(game)
        rec = self.record
        if self.leading and rec is not None and not rec.outcome and self.state in (WAIT_SYNC, EXECUTE) and \
                game is not None:
            penalised = [r for r in rec.robots if game.penalized(r)]
            began = game.set_play != "NONE" and (old is None or old.set_play == "NONE")
            if game.state != GamePhase.PLAYING:
                self._fire(t, C.STOPPED, "game_stopped", f"the game is {game.state}")
            elif penalised:
                self._fire(t, C.STOPPED, "penalized",
                           f"robot {penalised[0]} was penalised ({game.penalties[penalised[0]][0]})")
            elif began:
                self._fire(t, C.STOPPED, "game_stopped", f"a set play began: {game.set_play.lower()} for the "
                                                         f"{'other team' if game.kicking == 'opponent' else 'team'}")
        if self.budget is not None:
            self.budget.spend(t, self._out)
        return self._out

    def set_play(self) -> str | None:
        """Our team's set play being taken (a case's ``set_play`` name), else None."""
        g = self.game
        return g.set_play.lower() if g is not None and g.set_play != "NONE" and g.kicking == "own" else None

    def _may_play(self) -> bool:
        g = self.game
        if g is None:
            return not self.gamecontroller
        return g.state == GamePhase.PLAYING and (g.set_play == "NONE" or g.kicking == "own")

    def _retriever_for(self, set_play: str | None) -> Retriever | None:
        """The retriever over the cases for ``set_play`` (None: the open-play cases); None when there are none."""
        return shared_retriever(self.library, set_play)

    def robot_lost(self, t: float, robot: str) -> list[Outgoing]:
        """A teammate is gone (its daemon's liveliness token vanished): forget its team state, and abort at once
        the execution it plays in. Returns the messages to send."""
        self._out = []
        self.mates.pop(robot, None)
        self.messenger.forget(robot)
        if not self.leading:
            return self._out
        rec = self.record
        if rec is not None and not rec.outcome and robot in rec.robots and self.state in RUNNING:
            self._fire(t, C.ROBOT_LOST, robot)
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

    # --- each state's frame (RULES' FRAME handlers) -------------------------------------------------------

    def _localise(self, t: float, p: Perception) -> None:
        if t >= self.settle_until and self.active and not self._exhausted():
            self._goto(t, SEARCH if self._ball(t, p) is None else RETRIEVE, "localised")

    def _search(self, t: float, p: Perception) -> None:
        if self._ball(t, p) is not None:
            self._goto(t, RETRIEVE, "ball seen")

    def _look_up(self, t: float, p: Perception) -> None:
        ball = self._ball(t, p)
        if ball is None:
            self._goto(t, SEARCH, "ball lost")
        elif t >= self.next_retrieve and self._may_play():
            self.next_retrieve = t + self.coord.retrieve_period
            self._retrieve(t, p, ball)

    def _wait_sync(self, t: float, p: Perception) -> None:
        if t > self.deadline and not self._working(t, RobotState.ADAPT, 1):
            self._fail(t, self._diagnose(RobotState.ADAPT, RobotState.WAIT_AT_POS), "the robots were not ready in time")
        elif self.case_ball_odo is not None and self._contested(p, self._ball(t, p) or self.case_ball):
            self._fail(t, "lost_case", "an opponent reached the ball before the robots were ready")
        else:
            if not self._outside_scope(p):
                self.outside_since = None
            elif self.outside_since is None:
                self.outside_since = t
            elif t - self.outside_since >= self.coord.lost_after:
                self._fail(t, "lost_case", "the ball left the case's scope")

    def _wait_end(self, t: float, p: Perception) -> None:
        if t > self.deadline and not self._working(t, RobotState.EXECUTE, self.actions):
            self._fail(t, self._diagnose(RobotState.EXECUTE, RobotState.WAIT_END), "the robots did not finish in time")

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
        return self.max_executions is not None and self.started >= self.max_executions

    def _available(self, t: float, p: Perception) -> list[Robot]:
        """Its own robot and the teammates free to play a case (fresh team states in WAIT_INFO), none penalised,
        not the goalkeeper."""
        g = self.game
        keeper = self.goalkeeper
        robots = [Robot(self.me, p.x, p.y, math.degrees(p.theta))] \
            if (g is None or not g.penalized(self.me)) and self.me != keeper else []
        for rid, s in self.mates.items():
            if rid != self.me and t - s.t <= self.coord.teammate_timeout and s.state == RobotState.WAIT_INFO and \
                    s.term <= self.term and (g is None or not g.penalized(rid)) and rid != keeper:
                robots.append(Robot(rid, s.x, s.y, math.degrees(s.theta)))
        return robots

    def _retrieve(self, t: float, p: Perception, ball: tuple[float, float]) -> None:
        if self._exhausted():
            return
        if math.hypot(*self._ball_model.velocity()) > self.coord.ball_still:
            return
        if self.budget is not None and not self.budget.can_afford(t, self.budget.config.case_cost):
            return
        if self._contested(p, ball):
            return
        robots = self._available(t, p)
        retriever = self._retriever_for(self.set_play())
        if not robots or retriever is None:
            return
        query = Query(ball, tuple(sorted(robots, key=lambda r: r.id)), tuple(p.opponents))
        poses = {r.id: r for r in robots}
        race = self._opponent_time(p, ball)
        c = None
        for cand in retriever.retrieve(query, top=1 if race is None else RACE_CANDIDATES):
            e = self.library.get(cand.case_id)
            if race is None or self._adapt_time(e, cand.assignment, ball, poses) <= race:
                c = cand
                break
        if c is None:
            return
        self.chosen = (c, ball, poses)
        self._goto(t, SEND_INFO, f"retrieved {c.case_id} (cost {c.cost:.0f} mm)")

    def _send_info(self, t: float, p: Perception) -> None:
        """The case retrieved (:attr:`chosen`) to its robots: the execution's record, the Assign, the deadline of
        the first barrier from the walks, the case's scope; then it waits for the robots."""
        assert self.chosen is not None, "SEND_INFO is entered with a case retrieved"
        c, ball, poses = self.chosen
        self.chosen = None
        entry = self.library.get(c.case_id)
        if self.budget is not None:
            self.budget.charge(t, self.budget.config.case_reserve)
        self.exec_id = self.exec_id % 65535 + 1
        robots_for = tuple(r for _, r in c.assignment)
        base = entry.base_id
        self.record = Record(self.exec_id, c.case_id, robots_for, t, term=self.term)
        self.records.append(self.record)
        self.started += 1
        keep_newest(self.records, self.keep)
        self.ready, self.done = set(), set()
        self._send(t, Assign, None, exec_id=self.exec_id, case=base, mirror=entry.mirrored, digest=self.digest,
                   robots=robots_for, ball=ball)
        plans = plan_case(entry, ball, self.config, self.coord)
        adapt = self._adapt_time(entry, c.assignment, ball, poses, plans)
        self.execute_eta = max(pl.eta(self.coord.action_margin) for pl in plans.values())
        self.actions = max(len(pl.actions) for pl in plans.values())
        self.deadline = t + adapt + self.coord.adapt_margin + self.coord.coordinator_margin
        self.case_ball, self.case_tau = ball, (entry.case.scope.ball.tau_x, entry.case.scope.ball.tau_y)
        fresh = p.ball_age < 0.5 and self._ball_model.last is not None
        self.case_ball_odo = (self._ball_model.mean() or self._ball_model.last) if fresh else None
        self._status(t, "assigned")
        self._goto(t, WAIT_SYNC, "assignment sent")

    def _adapt_time(self, entry: Any, assignment: Any, ball: tuple[float, float], poses: dict[str, Robot],
                    plans: dict | None = None) -> float:
        """The longest of the case's walks to its initial positions, each with a half turn (the deadlines'
        estimate; in the race against an opponent the real turns started more cases and lost more balls)."""
        plans = plans or plan_case(entry, ball, self.config, self.coord)
        adapt = 0.0
        for role, rid in assignment:
            x, y, _ = plans[role].start
            pose = poses[rid]
            adapt = max(adapt, walk_time(math.hypot(x - pose.x, y - pose.y), math.pi, self.config, self.coord))
        return adapt

    def _opponent_time(self, p: Perception, ball: tuple[float, float]) -> float | None:
        """How long the nearest opponent it sees needs to reach the ball (walking at ``opponent_speed``), plus
        ``race_margin``; None without opponents or without the race (``opponent_speed`` 0). A case is started only
        when its robots can be at their positions by then: else the walk would hand the ball over."""
        c = self.coord
        if not p.opponents or not c.opponent_speed:
            return None
        d = min(math.hypot(ox - ball[0], oy - ball[1]) for ox, oy in p.opponents)
        return d / c.opponent_speed + c.race_margin

    def _contested(self, p: Perception, ball: tuple[float, float]) -> bool:
        """An opponent it sees is as close to the ball as our nearest robot, within ``contest_radius``: the
        ball is not ours to plan with (a case's walk to its positions would hand it over); the implicit behaviours
        fight for it."""
        r = self.coord.contest_radius
        if not r or not p.opponents:
            return False
        bx, by = ball
        theirs = min(math.hypot(ox - bx, oy - by) for ox, oy in p.opponents)
        if theirs > r:
            return False
        ours = [math.hypot(p.x - bx, p.y - by)]
        ours += [math.hypot(s.x - bx, s.y - by) for rid, s in self.mates.items()
                 if rid != self.me and p.t - s.t <= self.coord.teammate_timeout]
        return theirs <= min(ours) + self.coord.contest_margin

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
        """A robot's message, checked (its execution, one of its robots), as the event it is."""
        if isinstance(m, TeamState):
            self.mates[m.sender] = m
            return
        rec = self.record
        if rec is None or rec.outcome or getattr(m, "exec_id", None) != rec.exec_id:
            if rec is None or getattr(m, "exec_id", None) != rec.exec_id:  # late ones of the last are expected
                self.ignored["another execution"] += 1
            return
        if m.sender not in rec.robots:
            self.ignored["not a robot of the execution"] += 1
            return
        if isinstance(m, Abort):
            self._fire(t, C.ABORTED, m)
        elif isinstance(m, Ready):
            self._fire(t, C.READY, m.sender)
        elif isinstance(m, Done) and not m.all_done:
            self._fire(t, C.DONE, m.sender)

    # --- the handlers of the events ---------------------------------------------------------------------

    def _ready(self, t: float, robot: str) -> None:
        rec = self.record
        self.ready.add(robot)
        if self.ready >= set(rec.robots):
            rec.ready_at = t
            self._send(t, Go, None, exec_id=rec.exec_id)
            self.deadline = t + self.execute_eta + self.coord.coordinator_margin
            self._status(t, "executing")
            self._goto(t, EXECUTE, "every robot is ready")

    def _done(self, t: float, robot: str) -> None:
        rec = self.record
        self.done.add(robot)
        if self.done >= set(rec.robots):
            self._send(t, Done, None, exec_id=rec.exec_id, all_done=True)
            self._finish(t, "success", self.me, "every robot finished its actions")

    def _robot_aborted(self, t: float, m: Abort) -> None:
        self._fail(t, m.reason, f"robot {m.origin} aborted", origin=m.origin)

    def _robot_gone(self, t: float, robot: str) -> None:
        self._fail(t, "network", f"robot {robot} is gone (its liveliness token vanished)")

    def _game_stopped(self, t: float, reason: str, why: str) -> None:
        self._fail(t, reason, why)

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
        self.totals[outcome] += 1
        self._status(t, "ended" if outcome == "success" else outcome)  # the robots that missed it learn why
        self.status_until = t + 2.0
        self.settle_until = t + 1.0
        if self.leading:
            self._goto(t, INIT, f"{outcome}: {why}")

    # --- re-announcement (reliable mode) ----------------------------------------------------------------

    def _status(self, t: float, phase: str) -> None:
        rec = self.record
        entry = self.library.get(rec.case_id)
        self.last_status = Status(self.me, 0, rec.exec_id, phase, entry.base_id, entry.mirrored, self.digest,
                                  rec.robots, self.case_ball, rec.term)
        self.next_status = t + self.messenger.config.status_period

    def _announce(self, t: float) -> None:
        if not self.messenger.reliable or self.last_status is None or t < self.next_status or not self.leading:
            return
        s = self.last_status
        if s.phase in ENDED_PHASES and t > self.status_until and not self._lingering(t, s):
            return
        self.next_status = t + self.messenger.config.status_period
        self._send(t, Status, None, exec_id=s.exec_id, phase=s.phase, case=s.case, mirror=s.mirror,
                   digest=s.digest, robots=s.robots, ball=s.ball)

    def _lingering(self, t: float, s: Status) -> bool:
        """A robot of the ended execution still says it is in it (a fresh team state with its id, not back in
        WAIT_INFO): every end announcement to it was lost, so the end is announced on, for up to
        ``END_ANNOUNCE_MAX`` s after it."""
        rec = self.record
        if rec is None or rec.exec_id != s.exec_id or t > rec.ended + END_ANNOUNCE_MAX:
            return False
        return any((m := self.mates.get(r)) is not None and m.exec_id == s.exec_id and m.state != RobotState.WAIT_INFO
                   and t - m.t < 1.0 for r in s.robots if r != self.me)

    def _goto(self, t: float, state: CoordinatorState, why: str) -> None:
        if state != self.state:
            check_transition(TRANSITIONS, "coordinator", self.state, state)
            self.transitions.append(Transition(t, self.messenger.me, self.state, state, why))
            keep_newest(self.transitions, self.keep)
            self.state = state


def new_coordinator(setup: TeamSetup, me: str, messenger: Messenger, *, active: bool = True,
                    max_executions: int | None = None, on_event: Callable[[tuple[Any, ...]], None] | None = None,
                    tokens_known: bool = True, keep: int | None = None) -> Coordinator:
    """The coordinator on robot ``me`` in ``setup``'s team, the one way the engine and retrieverd build it:
    ``active`` False for the implicit-only team, ``max_executions`` 1 for a trial."""
    return Coordinator(me, list(setup.robots), setup.library, setup.config, setup.coord, messenger, active=active,
                       max_executions=max_executions, budget=setup.budget_for(me, coordinator=True),
                       candidates=setup.candidates, on_event=on_event, tokens_known=tokens_known, keep=keep,
                       gamecontroller=setup.gamecontroller, goalkeeper=setup.goalkeeper)
