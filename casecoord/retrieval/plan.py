"""A retrieved case made concrete for one situation: every role's initial pose, its actions with their
targets, and how long each should take. Robots and the coordinator compute the same plan from the case and the
ball position in the assignment, so they agree on the deadlines without exchanging them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from casecoord.cases.library import CaseEntry
from casecoord.cases.model import Dribble, GetBall, GoTo, Kick, Pass, Receive, Shoot, Wait
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.retrieval.common import adapt_point, adapted_actions, adapted_positions

XY = tuple[float, float]
STAND_OFF = 380.0  # mm: no initial position is closer to the ball than this (a robot is 300 mm long)


@dataclass(frozen=True, slots=True)
class PlannedAction:
    kind: str
    action: Any  # the adapted action model
    target: XY | None  # where the ball goes (pass, shoot, kick, dribble) or the robot (go_to)
    aim: XY | None  # get_ball / receive: the direction to take the ball in
    spot: XY | None  # receive: where to wait
    duration: float  # estimated seconds, before margins
    origin: XY | None = None  # receive: where the teammate passes from


@dataclass(frozen=True, slots=True)
class RolePlan:
    role: str
    start: tuple[float, float, float]  # x, y, theta (radians)
    actions: tuple[PlannedAction, ...]

    def eta(self, margin: float) -> float:
        """Estimated time of the whole action list, with ``margin`` per action."""
        return sum(a.duration + margin for a in self.actions)


def within_scope(dx: float, dy: float, tau: XY, margin: float) -> bool:
    """A ball displaced by (dx, dy) from a case's ball is within ``margin`` of its scope ellipse's radii."""
    u, v = dx / tau[0], dy / tau[1]
    return u * u + v * v <= margin * margin


def walk_time(distance: float, turn: float, config: FieldConfig, coord: CoordinationConfig) -> float:
    rc = config.robot
    return distance / (coord.speed_share * rc.max_forward) + abs(turn) / (coord.speed_share * rc.max_turn)


def plan_case(entry: CaseEntry, ball: XY, config: FieldConfig, coord: CoordinationConfig) -> dict[str, RolePlan]:
    """Every role's plan when ``entry`` is applied with the ball at ``ball``."""
    geo = config.field
    cb = (entry.case.problem.ball.x, entry.case.problem.ball.y)
    starts = adapted_positions(entry, ball, geo)
    actions = adapted_actions(entry, ball, geo)
    # where the canonical play sends the ball, per (role, action index), adapted like the rest
    ball_to: dict[tuple[str, int], XY] = {}
    where: dict[tuple[str, int], XY] = {}
    origin: dict[tuple[str, int], XY] = {}  # receive -> where its pass is kicked from
    passed_from: dict[tuple[str, str], XY] = {}
    for s in entry.play.steps:
        where[(s.role, s.index)] = adapt_point(*s.start, cb, ball, geo)
        if isinstance(s.action, Pass):
            passed_from[(s.role, s.action.to)] = where[(s.role, s.index)]
        elif isinstance(s.action, Receive) and (s.action.from_, s.role) in passed_from:
            origin[(s.role, s.index)] = passed_from[(s.action.from_, s.role)]
        if s.ball_to is not None:
            fixed = isinstance(s.action, Shoot)
            ball_to[(s.role, s.index)] = s.ball_to if fixed else adapt_point(*s.ball_to, cb, ball, geo)
    goal = (geo.half_length, 0.0)
    plans = {}
    for role in entry.case.roles:
        acts = actions[role]
        x, y, th = starts[role]
        d = math.hypot(x - ball[0], y - ball[1])
        if d < STAND_OFF:  # keep clear of the ball while positioning; get_ball closes in from there
            if d > 1e-6:
                x, y = ball[0] + (x - ball[0]) * STAND_OFF / d, ball[1] + (y - ball[1]) * STAND_OFF / d
            else:
                rad = math.radians(th)
                x, y = ball[0] - STAND_OFF * math.cos(rad), ball[1] - STAND_OFF * math.sin(rad)
        pos = (x, y)
        out = []
        for i, a in enumerate(acts):
            target = ball_to.get((role, i))
            aim = spot = None
            if isinstance(a, GetBall | Receive):
                nxt = next((j for j in range(i + 1, len(acts)) if (role, j) in ball_to), None)
                aim = ball_to[(role, nxt)] if nxt is not None else goal
                if isinstance(a, Receive):
                    spot = where.get((role, i), pos)
            if isinstance(a, GoTo):
                target = (a.x, a.y)
            elif isinstance(a, Dribble):
                target = a.to
            out.append(PlannedAction(a.kind, a, target, aim, spot, _duration(a, pos, target, ball, config, coord),
                                     origin.get((role, i))))
            if isinstance(a, GoTo | Dribble) and target is not None:
                pos = target
            elif isinstance(a, GetBall):
                pos = ball
        plans[role] = RolePlan(role, (x, y, math.radians(th)), tuple(out))
    return plans


def _duration(a: Any, pos: XY, target: XY | None, ball: XY, config: FieldConfig, coord: CoordinationConfig) -> float:
    match a:
        case GoTo():
            return walk_time(math.dist(pos, target), math.pi / 2, config, coord) if target else 1.0
        case GetBall():
            return walk_time(math.dist(pos, ball), math.pi, config, coord) + 2.0
        case Pass() | Shoot() | Kick():
            return 2.5
        case Receive():
            return 8.0  # the teammate taking the ball, the pass, its flight, and trapping it
        case Dribble():
            return math.dist(pos, target) / 120.0 + 3.0 if target else 3.0
        case Wait(seconds=s):
            return s if s is not None else 6.0
    return 3.0
