"""The robot's default state machine (the paper's Figure 2b; docs/coordination.md), sans-IO.

``WAIT_INFO`` (implicit behaviours) -> an assignment arrives -> ``ADAPT`` (walk to the initial position) ->
ready -> ``WAIT_AT_POS`` -> go -> ``EXECUTE`` (the robot's own actions) -> done -> ``WAIT_END`` -> the end of
the execution -> ``WAIT_INFO``. The robot aborts on a timeout (per state, from distances and speeds plus a
margin), a lost message (no go, no end in time) or a lost case (the ball left the scope, possession lost, an
opponent in the lane); an abort from the coordinator ends the execution at once. The detail of an abort names
the action (numbered from 1 in the role's list, as in the case file) that timed out or lost the case.

The machine is data: :data:`RULES` maps each (state, event) to the one handler that runs it and the states it
may lead to (h11's protocol tables); an event a state does not list is a :class:`ProtocolError`, and the docs'
figure is drawn from the same table (:data:`TRANSITIONS`, lab.watch.diagrams). Getting ready has sub-states
(:class:`~casecoord.domain.machines.Approach`, :data:`APPROACH`): walking, or taking the ball first when an
opponent closes in, each with or without the go already given. The game's states around it are
:mod:`robotd.gamestate` (CABSL's nesting: the game outside, Figure 2b inside, the approach inside ADAPT).

A frame (:meth:`RobotBrain.step`) reads top to bottom as CABSL's states do: the messages' events, the
frame's events (deadlines, the ball, an opponent closing in), the command for the body (which changes no
state), then the events of the skill's progress (at its position, an action done or failed). It returns the
command for the body and the messages to send.

Terms (docs/failover.md): the robot obeys only the highest term it has heard from a coordinator. A message of
an older term is refused and counted (:attr:`RobotBrain.refused_terms`); a higher term ends the execution it
plays (``network``, the detail names the failover) and its messages carry the new term from then on.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from casecoord.cases.library import Library
from casecoord.cases.model import Dribble, GetBall, GoTo, Kick, Pass, Receive, Shoot, Wait
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.domain.gamecontroller import GameState
from casecoord.domain.machines import (
    Approach,
    GamePhase,
    ProtocolError,
    Recent,
    RobotState,
    Rule,
    Transition,
    check_transition,
    edges,
    keep_newest,
)
from casecoord.domain.percepts import Command, Perception
from casecoord.protocol.budget import Budget
from casecoord.protocol.messages import (
    ABORT_REASONS,
    ENDED_PHASES,
    Abort,
    Assign,
    Done,
    Go,
    Lead,
    Message,
    Ready,
    Status,
    TeamState,
)
from casecoord.protocol.messenger import Messenger, Outgoing
from casecoord.protocol.setup import TeamSetup
from casecoord.retrieval.plan import PlannedAction, RolePlan, plan_case, walk_time, within_scope
from robotd import skills
from robotd.gamestate import GameMachine
from robotd.implicit import Implicit

WAIT_INFO, ADAPT, WAIT_AT_POS, EXECUTE, WAIT_END = RobotState
STATES = tuple(RobotState)
WALK, WALK_GO, SECURE, SECURE_GO = Approach
READY_STATES = (ADAPT, WAIT_AT_POS)  # getting ready: the approach's states apply
IN_CASE = (ADAPT, WAIT_AT_POS, EXECUTE, WAIT_END)


class RobotEvent(StrEnum):
    """What happens to a robot: its messages (after the terms and the execution are checked), its frame's
    checks, its skill's progress, and what ends an execution from outside it."""

    ASSIGN = "ASSIGN"  # an assignment for this robot (an Assign, or the status of one it missed)
    GO = "GO"  # the coordinator's go (a Go, or the status of an executing case)
    ALL_DONE = "ALL_DONE"  # the coordinator's Done for all
    ENDED = "ENDED"  # the status of the execution says it ended (a robot that missed the end catches up)
    ABORTED = "ABORTED"  # an Abort from the coordinator
    LEFT = "LEFT"  # the execution ends from outside: a higher term, the coordinator gone
    STOPPED = "STOPPED"  # the GameController stopped the game or penalised the robot
    TIMEOUT = "TIMEOUT"  # past the state's deadline, and no progress
    MATES_EXECUTING = "MATES_EXECUTING"  # waiting for the go while the teammates of the case execute
    NO_END = "NO_END"  # finished, and no end of the execution in time
    BALL_GONE = "BALL_GONE"  # the ball left the case's scope (or was kicked away) while getting ready
    PRESSURE = "PRESSURE"  # an opponent closes in on the ball the robot is to take first
    BALL_LOST = "BALL_LOST"  # securing, it lost the ball it held
    AT_POSITION = "AT_POSITION"  # at its initial position (securing: holding the ball)
    SKILL_FAILED = "SKILL_FAILED"  # the action it executes failed (possession lost, an opponent in the lane)
    ACTIONS_DONE = "ACTIONS_DONE"  # its last action is done


E = RobotEvent
ENDINGS = (E.ABORTED, E.ENDED, E.LEFT, E.STOPPED)
# The whole machine in one place: (state, event) -> the handler and the states it goes to from there, each with its
# label in the docs' figure (the paper's Figure 2b). ``Rule(None)``: the event changes nothing in that state.
RULES: dict[tuple[RobotState, RobotEvent], Rule] = {
    (WAIT_INFO, E.ASSIGN): Rule("_assigned", {ADAPT: "assignment"}),
    (WAIT_INFO, E.LEFT): Rule(None),
    (ADAPT, E.GO): Rule("_go_early"),
    (ADAPT, E.PRESSURE): Rule("_secure"),
    (ADAPT, E.BALL_LOST): Rule("_take_ball_again"),
    (ADAPT, E.AT_POSITION): Rule("_reached", {WAIT_AT_POS: "at position: Ready"}),  # then the go, if given
    (ADAPT, E.TIMEOUT): Rule("_adapt_timeout", {WAIT_INFO: "abort"}),
    (ADAPT, E.BALL_GONE): Rule("_ball_gone", {WAIT_INFO: "abort"}),
    (WAIT_AT_POS, E.GO): Rule("_start_execute", {EXECUTE: "Go"}),
    (WAIT_AT_POS, E.PRESSURE): Rule("_secure"),
    (WAIT_AT_POS, E.BALL_LOST): Rule("_take_ball_again"),
    (WAIT_AT_POS, E.MATES_EXECUTING): Rule("_catch_up", {EXECUTE: "Go", WAIT_INFO: "abort"}),
    (WAIT_AT_POS, E.TIMEOUT): Rule("_sync_timeout", {WAIT_INFO: "abort"}),
    (WAIT_AT_POS, E.BALL_GONE): Rule("_ball_gone", {WAIT_INFO: "abort"}),
    (EXECUTE, E.GO): Rule(None),
    (EXECUTE, E.SKILL_FAILED): Rule("_action_failed", {WAIT_INFO: "abort"}),
    (EXECUTE, E.ACTIONS_DONE): Rule("_finished", {WAIT_END: "actions done: Done"}),
    (EXECUTE, E.TIMEOUT): Rule("_action_timeout", {WAIT_INFO: "abort"}),
    (WAIT_END, E.GO): Rule(None),
    (WAIT_END, E.ALL_DONE): Rule("_success", {WAIT_INFO: "end (Done for all)"}),
    (WAIT_END, E.NO_END): Rule("_no_end", {WAIT_INFO: "end (Done for all)"}),
    **{(s, E.ALL_DONE): Rule("_ended_without_it", {WAIT_INFO: "abort"}) for s in (ADAPT, WAIT_AT_POS, EXECUTE)},
    **{(s, e): Rule("_ended", {WAIT_INFO: "abort"}) for s in IN_CASE for e in ENDINGS},
    # a newer assignment ends the one it plays (to WAIT_INFO), then starts as in WAIT_INFO
    **{(s, E.ASSIGN): Rule("_assigned", {WAIT_INFO: "abort"}) for s in IN_CASE},
}
# (from, to) -> when: the edges of RULES, for the figure and for the check of every change of state
TRANSITIONS: dict[tuple[str, str], str] = edges(RULES, STATES)
# The approach (the sub-states of ADAPT and WAIT_AT_POS): (sub-state, event) -> sub-state. Walking to its place,
# or, an opponent closing in on the ball it takes first, securing it; a go that comes first is remembered
# (executed once at the position). Events it does not list leave the sub-state as it is.
APPROACH: dict[tuple[Approach, RobotEvent], Approach] = {
    (WALK, E.GO): WALK_GO,
    (SECURE, E.GO): SECURE_GO,
    (WALK, E.PRESSURE): SECURE,
    (WALK_GO, E.PRESSURE): SECURE_GO,
}
APPROACH_TRANSITIONS: dict[tuple[str, str], str] = {  # the approach's edges, for the docs' figure
    (a, b): {E.GO: "Go (before it is there)", E.PRESSURE: "an opponent closes in"}[e] for (a, e), b in APPROACH.items()}
FINISHED_KEPT = 256  # ended executions remembered (their late messages are ignored; ids come in order)


@dataclass
class Execution:
    exec_id: int
    case_id: str
    role: str
    plan: RolePlan
    ball: tuple[float, float]
    tau: tuple[float, float]
    started: float
    ball_ref: tuple[float, float] = (0.0, 0.0)  # where this robot saw the ball when assigned (odometry frame)
    approach: Approach = WALK  # how it gets ready (ADAPT, WAIT_AT_POS): APPROACH
    robots: dict[str, str] = field(default_factory=dict)  # role -> robot id
    execute_eta: float = 0.0  # the longest role's estimated action time
    actions: int = 1  # the most actions of any role
    go_t: float = 0.0
    outside_since: float | None = None
    index: int = 0
    skill: skills.Skill | None = None
    deadline: float = 0.0
    # progress-aware deadlines: the skill's remaining distance, sampled, over the last stall_after seconds
    history: deque[tuple[float, float]] = field(default_factory=deque)
    progress_t: float = 0.0  # when it was last progress_step closer than earlier in that window
    adapt_frames: int = 0  # frames it was not yet at the initial position (0: ready when the assignment came)
    term: int = 0  # the coordinator's term that assigned it

    @property
    def go_given(self) -> bool:
        return self.approach in (WALK_GO, SECURE_GO)

    @property
    def securing(self) -> bool:
        return self.approach in (SECURE, SECURE_GO)


@dataclass
class Outcome:
    exec_id: int
    case_id: str
    outcome: str  # success | timeout | network | lost_case | refused
    origin: str  # who decided it
    t: float
    detail: str = ""
    term: int = 0


@dataclass
class RobotBrain:
    me: str
    library: Library
    config: FieldConfig
    coord: CoordinationConfig
    messenger: Messenger
    coordinator: str
    behaviours: bool = True  # run the implicit behaviours in WAIT_INFO (False: stand still, as in the trials)
    budget: Budget | None = None  # a message budget (casecoord.protocol.budget): team states only on significant change
    candidates: tuple[str, ...] = ()  # the robots that may coordinate, in order (the term's owner: term % n)
    on_event: Callable[[tuple[Any, ...]], None] | None = None  # terms, starts and ends, for lab.verify.invariants
    keep: int | None = None  # the newest outcomes and transitions kept (None: all); ended counts all
    # its kick-off poses (own kick-off, the other team's): x, y mm, theta rad; the GameController's READY
    kickoff: tuple[tuple[float, float, float], tuple[float, float, float]] = ((-600.0, 0.0, 0.0), (-900.0, 0.0, 0.0))
    gamecontroller: bool = False  # a GameController rules the game: INITIAL until it says otherwise
    goalkeeper: str | None = None  # the team's goalkeeper ([team] goalkeeper): it keeps goal, never in a case

    def __post_init__(self) -> None:
        # its state, not settings (set here, not as fields: mypyc's dataclasses have no init=False): where the
        # machine is, what it played, what it refused
        self.state: RobotState = WAIT_INFO
        self.execution: Execution | None = None
        self.outcomes: list[Outcome] = []
        self.transitions: list[Transition] = []
        self.rejected: Counter[str] = Counter()  # refused assignments, by reason
        self.ignored: Counter[str] = Counter()  # messages that did not concern us, by reason
        self.refused_terms: Counter[str] = Counter()  # an older term's messages, by type
        self.ended = 0  # executions this robot ended (outcomes ever recorded)
        # the outer machine (robotd.gamestate): always PLAYING without a GameController
        self.game = GameMachine(self.me, *self.kickoff, state=GamePhase.INITIAL if self.gamecontroller else
                                GamePhase.PLAYING)
        self.term = 0  # the highest term heard from a coordinator
        self.leader: str | None = None  # the robot whose coordinator leads it
        self.terms: deque[tuple[float, int, str | None]] = deque(maxlen=256)  # (when, term, leader) adopted
        self.ready_frames: deque[tuple[int, int]] = deque(maxlen=32)  # (execution, frames walked before ready)
        self.body = skills.Body(self.config)
        self.implicit = Implicit(self.me, self.config, self.goalkeeper)
        self.mates: dict[str, TeamState] = {}
        self.next_team_state = 0.0
        self.digest = bytes.fromhex(self.library.digest[:16])
        self.finished = Recent(FINISHED_KEPT)  # executions this robot already ended (late messages are ignored)
        self._out: list[Outgoing] = []

    def _send(self, now: float, kind: type, dst: str | None, **fields: object) -> None:
        self._out += self.messenger.send(now, kind, dst, **fields)

    # --- the frame ------------------------------------------------------------------------------------

    def step(self, p: Perception, inbox: list[Message]) -> tuple[Command, list[Outgoing]]:
        t = p.t
        self.body.update(p)
        self._out = []
        self._take(t, inbox)
        if self.game.playing:
            self._check(t)
            holding = self.body.holding  # before the command: a securing robot stands once it holds the ball
            act = self._command(t)
            if self._follow(t, holding):
                act = skills.IDLE  # the frame it gets to its position, it stands
        else:
            act = self.game.act(self.body)
        if t >= self.next_team_state:
            self.next_team_state = t + self.messenger.config.team_state_period
            ex = self.execution
            # the heading wrapped to [-pi, pi]: a perception layer may count turns, a team state carries one
            fields = dict(t=t, x=p.x, y=p.y, theta=math.remainder(p.theta, math.tau), ball=p.ball,
                          ball_age=p.ball_age, state=self.label,
                          exec_id=ex.exec_id if ex else 0)
            if self.budget is None or self.budget.team_state_due(t, TeamState(self.me, 0, **fields)):  # type: ignore[arg-type]
                self._send(t, TeamState, None, **fields)
        self._out += self.messenger.tick(t)
        if self.budget is not None:
            self.budget.spend(t, self._out)
        return act.command(self.me, p.frame), self._out

    def _fire(self, t: float, event: RobotEvent, *args: Any) -> None:
        """Run the handler of (the current state, ``event``) in :data:`RULES`; an event the state does not list
        is a bug (:class:`ProtocolError`)."""
        rule = RULES.get((self.state, event))
        if rule is None:
            raise ProtocolError(f"{event} is not an event of the robot's state {self.state}")
        if rule.handler is not None:
            getattr(self, rule.handler)(t, *args)

    def _take(self, t: float, inbox: list[Message]) -> None:
        """Received messages through the messenger (acks out, duplicates dropped) into the state machine."""
        for m in inbox:
            msg, acks = self.messenger.receive(t, m)
            self._out += acks
            if msg is not None:
                self._on_message(t, msg)

    def receive(self, t: float, inbox: list[Message]) -> list[Outgoing]:
        """Messages that arrive between two perceptions, handled at once (a daemon need not wait for the next
        frame); ``t`` is the time of the latest perception. An assignment to a robot that already stands at its
        initial position is answered with ``Ready`` right away. Returns the messages to send."""
        self._out = []
        self._take(t, inbox)
        ex = self.execution
        if self.state == ADAPT and ex is not None and isinstance(ex.skill, skills.GoTo) and not ex.adapt_frames:
            x, y, th = ex.plan.start
            if self.body.at(x, y, th, self.coord.position_tolerance, self.coord.heading_tolerance):
                self._fire(t, E.AT_POSITION)
            else:
                ex.adapt_frames = 1  # not ready on arrival: it waits for the next frame at least
        if self.budget is not None:
            self.budget.spend(t, self._out)
        return self._out

    @property
    def label(self) -> str:
        """The state it says in its team states: Figure 2b's while the game is PLAYING, else the game's."""
        return self.state if self.game.playing else self.game.state

    def game_update(self, t: float, game: GameState | None) -> list[Outgoing]:
        """A new state from the GameController (``t``: the latest perception's time). Leaving PLAYING, being
        penalised or the other team's set play ends the execution it plays (``penalized``, ``game_stopped``).
        Returns the messages to send."""
        self._out = []
        if self.budget is not None:
            self.budget.follow_game(game)
        reason = self.game.update(t, game)
        if reason is not None and self.execution is not None:
            why = (f"penalised by the GameController ({game.penalties[self.me][0]})" if reason == "penalized" else
                   f"the other team's {game.set_play.lower()}" if self.game.playing else
                   f"the game is {self.game.state}")
            self._fire(t, E.STOPPED, reason, self.me, why, True)
        if self.budget is not None:
            self.budget.spend(t, self._out)
        return self._out

    def replace_library(self, library: Library) -> bool:
        """Take a new case library (a reload), outside an execution only; False while it plays one."""
        if self.execution is not None:
            return False
        self.library = library
        self.digest = bytes.fromhex(library.digest[:16])
        return True

    def coordinator_lost(self, t: float) -> list[Outgoing]:
        """The coordinator is gone (its daemon's liveliness token vanished): the execution this robot plays in
        ends at once (``network``) and the robot is back to its implicit behaviours in WAIT_INFO. A coordinator
        that comes back starts afresh (its sequence and execution ids from 1): nothing of the old one is kept."""
        self._out = []
        self._fire(t, E.LEFT, "network", self.coordinator, "the coordinator is gone (its liveliness token vanished)")
        self.messenger.forget(self.coordinator)
        self.messenger.cancel()
        self.finished.clear()
        return self._out

    # --- messages ---------------------------------------------------------------------------------------

    def _ignore(self, why: str) -> None:
        self.ignored[why] += 1

    def _adopt(self, t: float, m: Message) -> None:
        """A higher term: its coordinator leads from now on; the execution of the older term ends."""
        old = self.term
        self.term = self.messenger.term = m.term
        self.leader = m.host if isinstance(m, Lead) else (
            self.candidates[m.term % len(self.candidates)] if self.candidates else None)
        self.terms.append((t, m.term, self.leader))
        if self.on_event is not None:
            self.on_event(("term", t, self.me, m.term))
        on = f" (the coordinator on robot {self.leader})" if self.leader else ""
        self._fire(t, E.LEFT, "network", self.coordinator, f"failover: term {m.term}{on} took over from term {old}")
        self.messenger.forget(self.coordinator)  # the new coordinator numbers its messages anew
        self.messenger.cancel()
        self.finished.clear()
        if old:
            self.next_team_state = t  # the new coordinator learns at once that this robot follows it

    def _on_message(self, t: float, m: Message) -> None:
        """A message, checked (the sender, the term, the execution it concerns), as the event it is."""
        if isinstance(m, TeamState):
            self.mates[m.sender] = m
            return
        ex = self.execution
        if isinstance(m, Assign | Go | Status | Lead) and m.sender != self.coordinator:
            self._ignore(f"{type(m).__name__} not from the coordinator")
            return
        if m.sender == self.coordinator:
            if m.term < self.term:
                kind = type(m).__name__
                self.refused_terms[kind] += 1
                return
            if m.term > self.term:
                self._adopt(t, m)
                ex = self.execution
            if isinstance(m, Lead):
                if self.candidates and m.host != self.candidates[m.term % len(self.candidates)]:
                    self._ignore("a Lead whose host does not own its term")
                else:
                    self.leader = m.host
                return
        if isinstance(m, Assign):
            if self._for_me(m):
                self._fire(t, E.ASSIGN, m, False)
            return
        if isinstance(m, Status):
            if m.exec_id in self.finished:
                return
            if ex is None or ex.exec_id != m.exec_id:
                if m.phase in ("assigned", "executing") and self.state == WAIT_INFO and self._for_me(m.assignment()):
                    self._fire(t, E.ASSIGN, m.assignment(), m.phase == "executing")
                return
            if m.phase == "executing" and self.state in (ADAPT, WAIT_AT_POS):
                self._fire(t, E.GO, "go (from the status)")
            elif m.phase in ENDED_PHASES:
                outcome = "success" if m.phase == "ended" else m.phase if m.phase in ABORT_REASONS else "network"
                self._fire(t, E.ENDED, outcome, self.coordinator,
                           "caught up: the execution ended" if outcome == "success" else
                           f"caught up: the execution aborted ({outcome})")
            return
        if ex is None or getattr(m, "exec_id", None) != ex.exec_id:
            if getattr(m, "exec_id", None) not in self.finished:  # a late message of an ended one is expected
                self._ignore("another execution")
            return
        if isinstance(m, Go):
            self._fire(t, E.GO, "go")
        elif isinstance(m, Done) and m.all_done:
            self._fire(t, E.ALL_DONE, m.sender)
        elif isinstance(m, Abort):
            self._fire(t, E.ABORTED, m.reason, m.origin, f"aborted by {m.origin}")

    def _for_me(self, m: Assign) -> bool:
        """An assignment this robot takes up: one of its robots, of an execution it has not ended already (one
        it plays already is no news)."""
        if self.me not in m.robots:
            return False  # a case for the others
        if m.exec_id in self.finished:
            self._ignore("an assignment of an ended execution")
            return False
        return self.execution is None or self.execution.exec_id != m.exec_id

    def _refuse(self, t: float, m: Assign, why: str) -> None:
        self.rejected[why] += 1
        self.finished.add(m.exec_id)
        self._send(t, Abort, self.coordinator, exec_id=m.exec_id, reason="refused", origin=self.me)

    def _assigned(self, t: float, m: Assign, executing: bool) -> None:
        if self.execution is not None:
            self._end(t, "network", self.me, "superseded by a newer assignment")
        if m.digest != self.digest:
            self._refuse(t, m, "digest")
            return
        if not self.game.playing or self.game.their_set_play:
            self._refuse(t, m, "not_playing")
            return
        try:
            entry = self.library.get(m.case_id)
        except KeyError:
            self._refuse(t, m, "unknown_case")
            return
        role = entry.case.roles[m.robots.index(self.me)]
        plans = plan_case(entry, m.ball, self.config, self.coord)
        plan = plans[role]
        tau = (entry.case.scope.ball.tau_x, entry.case.scope.ball.tau_y)
        b = self.body
        # the scope check follows the ball in this robot's odometry frame, where localisation cannot move it:
        # from its own recent sighting, unless that disagrees with the assignment's (stale: the ball was reset)
        ref = b.odo_point(*m.ball)
        if b.ball is not None and b.ball_age < 1.0 and b.ball_odo is not None:
            own = b.ball_mean_odo or b.ball_odo
            fx, fy = b.field_point(*own)
            if within_scope(fx - m.ball[0], fy - m.ball[1], tau, self.coord.scope_margin):
                ref = own
        ex = Execution(m.exec_id, m.case_id, role, plan, m.ball, tau, t, ref, WALK_GO if executing else WALK,
                       term=m.term, execute_eta=max(pl.eta(self.coord.action_margin) for pl in plans.values()),
                       actions=max(len(pl.actions) for pl in plans.values()),
                       robots=dict(zip(entry.case.roles, m.robots, strict=False)))
        x, y, th = plan.start
        d = self.body.distance(x, y)
        ex.deadline = t + walk_time(d, math.pi, self.config, self.coord) + self.coord.adapt_margin
        self.execution = ex
        if self.on_event is not None:
            self.on_event(("start", t, self.me, ex.term, ex.exec_id))
        self._set_skill(t, skills.GoTo(x, y, th, self.coord.position_tolerance, self.coord.heading_tolerance))
        self._goto(t, ADAPT, f"assigned {m.case_id} as {role}")

    # --- checks and progress ------------------------------------------------------------------------------

    def _progressing(self, t: float) -> bool:
        """Past its deadline, a robot that still gets closer to its goal carries on (``deadlines = progress``)."""
        ex, c = self.execution, self.coord
        if c.deadlines != "progress" or self.state not in (ADAPT, EXECUTE) or ex.skill is None:
            return False
        return t - ex.progress_t < c.stall_after and t < ex.deadline + c.max_extension

    def _others_working(self, t: float) -> bool:
        """Waiting for the end with progress-aware deadlines: a teammate of the case still executes (its team
        state says so), up to its possible extensions."""
        ex, c = self.execution, self.coord
        if c.deadlines != "progress" or t > ex.deadline + c.max_extension * ex.actions:
            return False
        return any(s.exec_id == ex.exec_id and s.state == EXECUTE and t - s.t < 1.0 for s in self.mates.values())

    def _track_progress(self, t: float) -> None:
        ex, c = self.execution, self.coord
        if ex.skill is None or c.deadlines != "progress":
            return
        h = ex.history
        if h and t - h[-1][0] < 0.25:
            return
        left = ex.skill.remaining(self.body)
        if left is None:
            return
        while h and h[0][0] < t - c.stall_after:
            h.popleft()
        if h and max(r for _, r in h) - left >= c.progress_step:
            ex.progress_t = t
        h.append((t, left))

    def _set_skill(self, t: float, skill: skills.Skill | None) -> None:
        ex = self.execution
        ex.skill, ex.progress_t = skill, t
        ex.history.clear()

    def _check(self, t: float) -> None:
        """The frame's events, before the command: a deadline passed, the teammates executing, the ball gone;
        then, still getting ready, an opponent closing in or the ball it secured lost."""
        ex = self.execution
        if ex is None:
            return
        if self.state in (ADAPT, EXECUTE):
            self._track_progress(t)
        if self.state in (ADAPT, WAIT_AT_POS, EXECUTE) and t > ex.deadline and not self._progressing(t):
            self._fire(t, E.TIMEOUT)
        elif self.state == WAIT_AT_POS and any(
            s.exec_id == ex.exec_id and s.state in (EXECUTE, WAIT_END) and t - s.t < 1.0 for s in self.mates.values()
        ):
            self._fire(t, E.MATES_EXECUTING)
        elif self.state == WAIT_END and t > ex.deadline and not self._others_working(t):
            self._fire(t, E.NO_END)
        elif self.state in READY_STATES and self.body.ball_odo is not None and self.body.ball_age < 1.0:
            # the ball is gone when it was kicked away or when it is well outside the scope for a while (both
            # judged in the odometry frame, which localisation errors do not disturb)
            b = self.body
            odo = b.ball_odo  # not None: checked above
            moved = b.field_vector(odo[0] - ex.ball_ref[0], odo[1] - ex.ball_ref[1])  # type: ignore[index]
            kicked = b.ball_speed > self.coord.kicked_speed
            if not kicked and within_scope(*moved, ex.tau, self.coord.scope_margin):
                ex.outside_since = None
            elif ex.outside_since is None:
                ex.outside_since = t
            elif t - ex.outside_since >= self.coord.lost_after:  # not one noisy estimate: it stays out
                self._fire(t, E.BALL_GONE, "the ball moves fast (kicked away)" if kicked else
                           "the ball left the case's scope")
        ex = self.execution
        if ex is None or self.state not in READY_STATES or not self._takes_ball_first(ex):
            return
        if not ex.securing:
            if self._pressed():
                self._fire(t, E.PRESSURE)
        elif not self.body.holding and not isinstance(ex.skill, skills.GetBall):
            self._fire(t, E.BALL_LOST)

    def _command(self, t: float) -> skills.Act:
        """What the body does this frame, in the state it is in: the implicit behaviours, the skill of its
        approach or its action, or standing; it changes no state (a skill steps its own controller)."""
        ex = self.execution
        if self.state == WAIT_INFO or ex is None:
            if not self.behaviours:  # stand and watch the ball
                b = self.body
                if b.ball is None or b.ball_age > 2.0:
                    return skills.Act(0.0, 0.0, 1.0)
                return b.face(*b.ball, 0.2, limit=1.0)
            if self.game.their_set_play and self.body.ball is not None:
                return self.game.keep_clear(self.body)
            mates = {rid: (s.x, s.y, s.theta) for rid, s in self.mates.items()
                     if t - s.t <= self.coord.teammate_timeout and s.state == WAIT_INFO}
            return self.implicit.act(self.body, mates)
        if self.state in READY_STATES:
            if ex.securing and self.body.holding:
                return skills.IDLE
            return ex.skill.step(self.body)
        if self.state == EXECUTE:
            pa = ex.plan.actions[ex.index] if ex.index < len(ex.plan.actions) else None
            if pa is not None and pa.kind == "pass" and isinstance(ex.skill, skills.KickBall):
                ex.skill.target = self._lead(t, pa)
            return ex.skill.step(self.body)
        return skills.IDLE  # WAIT_END

    def _follow(self, t: float, holding: bool) -> bool:
        """The events of the skill's progress, after the command: at its position (securing: holding the ball),
        an action done or failed, the last one done. True when it got to its position this frame."""
        ex = self.execution
        reached = False
        if self.state == ADAPT:
            if ex.securing:
                reached = holding
            elif ex.skill.status == "done":
                reached = True
            else:
                ex.adapt_frames += 1
            if reached:
                self._fire(t, E.AT_POSITION)
        elif self.state == EXECUTE and ex.skill is not None and ex.skill.status == "failed":
            self._fire(t, E.SKILL_FAILED)
            return reached
        if self.state == EXECUTE:
            ex = self.execution
            while ex.skill is not None and ex.skill.status == "done":
                self._next_action(t)
            if ex.skill is None:
                self._fire(t, E.ACTIONS_DONE)
        return reached

    def _get_ball(self, pa: PlannedAction) -> skills.GetBall:
        """The skill of a ``get_ball``: take the ball facing where the next action plays it (else the goal)."""
        return skills.GetBall(pa.aim or (self.config.field.half_length, 0.0))

    def _takes_ball_first(self, ex: Execution) -> bool:
        acts = ex.plan.actions
        return bool(acts) and acts[0].kind == "get_ball"

    def _pressed(self) -> bool:
        """An opponent closes in on the ball (the robot sees both, and does not hold it yet)."""
        b = self.body
        return not (b.holding or b.ball is None or b.ball_age > 0.5 or not any(
            math.hypot(ox - b.ball[0], oy - b.ball[1]) < skills.PRESSURE for ox, oy in b.opponents))

    def _action_name(self, index: int) -> str:
        """An action of this robot's role as a coach counts them in the case file: ``action 2 (pass)``."""
        actions = self.execution.plan.actions
        if not actions:
            return "its actions"
        i = max(0, min(index, len(actions) - 1))
        return f"action {i + 1} ({actions[i].kind})"

    def _lead(self, t: float, pa: PlannedAction) -> tuple[float, float] | None:
        """Where to pass: the planned spot, or, while the receiver is still on its way there (its team state
        says where it is), a lead pass just ahead of it on its way, so that it meets the ball in time."""
        spot = pa.target
        mate = self.mates.get(self.execution.robots.get(pa.action.to, ""))
        if spot is None or mate is None or t - mate.t > 0.6 or mate.sender == self.me:
            return spot
        dx, dy = spot[0] - mate.x, spot[1] - mate.y
        d = math.hypot(dx, dy)
        if d < 700:
            return spot
        lead = (mate.x + dx * 450 / d, mate.y + dy * 450 / d)
        if math.hypot(lead[0] - self.body.x, lead[1] - self.body.y) < self.config.plays.pass_min:
            return spot
        return lead

    # --- the handlers of RULES ----------------------------------------------------------------------------

    def _approach(self, event: RobotEvent) -> None:
        ex = self.execution
        ex.approach = APPROACH.get((ex.approach, event), ex.approach)

    def _go_early(self, t: float, why: str) -> None:
        """The go before the robot is at its position: it executes once there."""
        self._approach(E.GO)

    def _secure(self, t: float) -> None:
        """The robot whose first action takes the ball, an opponent closing in on it while the team gets into
        position: it takes the ball now (and turns with it at the go) rather than leave it to the opponent."""
        ex = self.execution
        ex.skill = self._get_ball(ex.plan.actions[0])
        self._approach(E.PRESSURE)

    def _take_ball_again(self, t: float) -> None:
        """Securing, it lost the ball it held: it takes it again."""
        ex = self.execution
        ex.skill = self._get_ball(ex.plan.actions[0])

    def _reached(self, t: float) -> None:
        ex = self.execution
        self.ready_frames.append((ex.exec_id, ex.adapt_frames))
        x, y, th = ex.plan.start
        ex.skill = skills.Hold(x, y, th)
        self._send(t, Ready, self.coordinator, exec_id=ex.exec_id)
        ex.deadline = t + self.coord.sync_wait
        self._goto(t, WAIT_AT_POS, "at the initial position")
        if ex.go_given:
            self._start_execute(t, "go already given")

    def _catch_up(self, t: float) -> None:
        if self.messenger.reliable:  # catch up: the go was missed, the others started
            self._start_execute(t, "teammates are executing (the go was missed)")
        else:
            self._abort(t, "network", "teammates are executing: the go was lost")

    def _adapt_timeout(self, t: float) -> None:
        self._abort(t, "timeout", "too long to reach the initial position")

    def _sync_timeout(self, t: float) -> None:
        self._abort(t, "network", "no go from the coordinator")

    def _action_timeout(self, t: float) -> None:
        self._abort(t, "timeout", f"{self._action_name(self.execution.index)} took too long")

    def _ball_gone(self, t: float, how: str) -> None:
        when = "walking to its initial position" if self.state == ADAPT else "waiting for the go"
        self._abort(t, "lost_case", f"{how} while {when}")

    def _action_failed(self, t: float) -> None:
        ex = self.execution
        self._abort(t, "lost_case", f"{self._action_name(ex.index)}: {ex.skill.reason}")

    def _finished(self, t: float) -> None:
        ex = self.execution
        self._send(t, Done, self.coordinator, exec_id=ex.exec_id, all_done=False)
        # wait for the others: up to the longest role's estimate, then a margin
        ex.deadline = max(t, ex.go_t + ex.execute_eta) + self.coord.end_wait
        self._goto(t, WAIT_END, "finished its actions")

    def _success(self, t: float, sender: str) -> None:
        self._end(t, "success", sender, "all robots finished")

    def _ended_without_it(self, t: float, sender: str) -> None:
        self._end(t, "network", sender, "the execution ended without this robot")

    def _no_end(self, t: float) -> None:
        self._end(t, "network", self.me, "no end of the execution from the coordinator")

    def _ended(self, t: float, outcome: str, origin: str, why: str, tell: bool = False) -> None:
        """The execution ends from elsewhere (the coordinator, a higher term, the GameController); ``tell``: the
        robot tells the coordinator (an abort of its own)."""
        if tell:
            self._abort(t, outcome, why)
        else:
            self._end(t, outcome, origin, why)

    def _start_execute(self, t: float, why: str) -> None:
        ex = self.execution
        ex.index = -1
        ex.go_t = t
        self._goto(t, EXECUTE, why)
        self._next_action(t)

    def _next_action(self, t: float) -> None:
        ex = self.execution
        ex.index += 1
        if ex.index >= len(ex.plan.actions):
            self._set_skill(t, None)
            return
        pa = ex.plan.actions[ex.index]
        self._set_skill(t, self._skill(pa, t))
        ex.deadline = t + pa.duration + self.coord.action_margin

    def _skill(self, pa: PlannedAction, t: float) -> skills.Skill:
        a = pa.action
        b = self.body
        match a:
            case GoTo():
                th = math.radians(a.theta) if a.theta is not None else None
                nxt = self.execution.plan.actions[self.execution.index + 1:self.execution.index + 2]
                if nxt and nxt[0].kind == "receive":  # getting into position for a pass: face the ball
                    return skills.GoTo(a.x, a.y, None, 1.5 * self.coord.position_tolerance, 0.6,
                                       watch=nxt[0].spot or (a.x, a.y))
                return skills.GoTo(a.x, a.y, th, self.coord.position_tolerance, self.coord.heading_tolerance)
            case GetBall():
                return self._get_ball(pa)
            case Pass():
                return skills.KickBall("pass", pa.target, lane_check=self.library.retrieval)
            case Shoot():
                return skills.KickBall("shot", pa.target, lane_check=self.library.retrieval)
            case Kick(type=k):
                heading = None
                if pa.target is not None:
                    off = {"forward": 0.0, "left": math.pi / 2, "right": -math.pi / 2}[k]
                    heading = math.atan2(pa.target[1] - b.y, pa.target[0] - b.x) - off
                return skills.KickBall(k, heading=heading)
            case Receive():
                before = self.execution.skill  # the go_to into position may have seen the pass leave
                seen = isinstance(before, skills.GoTo) and before.pass_seen
                return skills.Receive(pa.spot or (b.x, b.y), pa.aim or (self.config.field.half_length, 0.0), seen,
                                      pa.origin)
            case Dribble():
                return skills.Dribble(pa.target)  # type: ignore[arg-type]  # a planned dribble has its target
            case Wait(seconds=s, until=u):
                return skills.Wait(s, u == "ball_moving", t, b.ball)
        raise TypeError(a)

    # --- endings --------------------------------------------------------------------------------------

    def _abort(self, t: float, reason: str, why: str) -> None:
        ex = self.execution
        self._send(t, Abort, self.coordinator, exec_id=ex.exec_id, reason=reason, origin=self.me)
        self._end(t, reason, self.me, why)

    def _end(self, t: float, outcome: str, origin: str, why: str) -> None:
        ex = self.execution
        if ex is None:
            return
        self.outcomes.append(Outcome(ex.exec_id, ex.case_id, outcome, origin, t, why, ex.term))
        self.ended += 1
        keep_newest(self.outcomes, self.keep)
        if self.on_event is not None:
            self.on_event(("end", t, self.me, ex.term, ex.exec_id, outcome))
        self.finished.add(ex.exec_id)
        self.execution = None
        self._goto(t, WAIT_INFO, f"{outcome}: {why}")

    def _goto(self, t: float, state: RobotState, why: str) -> None:
        if state != self.state:
            check_transition(TRANSITIONS, "robot", self.state, state)
            self.transitions.append(Transition(t, self.me, self.state, state, why))
            keep_newest(self.transitions, self.keep)
            self.state = state


def new_brain(setup: TeamSetup, me: str, messenger: Messenger, coordinator: str, *, behaviours: bool = True,
              on_event: Callable[[tuple[Any, ...]], None] | None = None, keep: int | None = None) -> RobotBrain:
    """Robot ``me``'s brain in ``setup``'s team, the one way the engine and robotd build it: ``coordinator`` is
    the coordinator's endpoint, ``behaviours`` False for the trials (it stands and watches outside its case)."""
    multi = len(setup.candidates) > 1
    return RobotBrain(me, setup.library, setup.config, setup.coord, messenger, coordinator, behaviours=behaviours,
                      budget=setup.budget_for(coordinator if me in setup.candidates else None),
                      candidates=setup.candidates if multi else (), on_event=on_event, keep=keep,
                      kickoff=setup.kickoffs[me], gamecontroller=setup.gamecontroller, goalkeeper=setup.goalkeeper)
