"""Symbolic execution of a case's solution: is the play consistent and executable, and what does it look like.

The ball is a token: ``get_ball`` takes a free ball, ``pass``/``kick``/``shoot``/``dribble`` need it held,
``pass to tmK`` puts it in flight to tmK, whose ``receive from`` takes it. A solution is consistent when some
interleaving of the robots' lists finishes every list. The first such interleaving (robots tried in role order)
is the canonical play: it gives every robot's path, every ball movement, and the pass and shot lanes that
retrieval checks for opponents.

Where the play plans the ball (and so where later lanes start): a ``kick`` sends it its nominal travel
(``[plays] kick_forward_distance`` / ``kick_side_distance`` of ``config/field.toml``) along the kicker's heading,
turned 90° for a side kick; a ``pass`` to the receiver's spot (where it stands at its ``receive``); a ``dribble``
to its target. After a ``shoot`` nobody can say where the ball goes (in, out, or a rebound), so a teammate's
``get_ball`` after it takes the ball where that teammate stands (its last ``go_to``): a follow-up shot's lane
starts there. Every other ``get_ball`` walks to the planned ball.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from casecoord.cases.model import (
    BALL_ACTIONS,
    Case,
    Dribble,
    GetBall,
    GoTo,
    Kick,
    Pass,
    Receive,
    Shoot,
    Wait,
    describe_action,
    wrap_degrees,
)
from casecoord.cases.parts import CaseParts
from casecoord.config.field import FieldGeometry, PlayLimits
from casecoord.config.retrieval import RetrievalConfig

XY = tuple[float, float]
Problem_ = tuple[tuple[Any, ...], str]  # (path into the case, message)

# ball token states
_REST = ("rest",)  # at its initial spot, not moving
_FREE = ("free",)  # kicked, rolling or lying somewhere


@dataclass(frozen=True, slots=True)
class Step:
    role: str
    index: int
    action: Any
    start: XY
    end: XY
    heading: float  # degrees, after the step
    ball_from: XY | None = None
    ball_to: XY | None = None


@dataclass(frozen=True, slots=True)
class Lane:
    """A pass or shot corridor; ``end_fixed`` lanes end at a goal point that is not moved by adaptation."""

    kind: str
    role: str
    index: int
    start: XY
    end: XY
    end_fixed: bool


@dataclass(frozen=True, slots=True)
class Play:
    steps: tuple[Step, ...]
    lanes: tuple[Lane, ...]

    def path_of(self, role: str) -> list[XY]:
        """The points a robot walks through, starting at its initial position."""
        pts: list[XY] = []
        for s in self.steps:
            if s.role == role:
                if not pts:
                    pts.append(s.start)
                if s.end != pts[-1]:
                    pts.append(s.end)
        return pts


def lane_clearance(start: XY, end: XY, point: XY, half_width: float, widening: float,
                   keeper: float = 0.0) -> float | None:
    """Distance by which ``point`` stays outside the corridor from ``start`` to ``end`` (negative = inside).

    The corridor's half-width is ``half_width + widening * d`` at distance d from the kicker; points behind
    the kicker, beyond the end, or within ``keeper`` mm of the end (along the lane: a shot's goalkeeper) are
    ignored (None).
    """
    ex = end[0] - start[0]
    ey = end[1] - start[1]
    length2 = ex * ex + ey * ey
    if length2 == 0.0:
        return None
    ox = point[0] - start[0]
    oy = point[1] - start[1]
    t = (ox * ex + oy * ey) / length2
    if t <= 0.0 or t > 1.0:
        return None
    px = ox - t * ex
    py = oy - t * ey
    along = t * math.sqrt(length2)
    if keeper and along > math.sqrt(length2) - keeper:
        return None
    return math.sqrt(px * px + py * py) - (half_width + widening * along)


def _dist(a: XY, b: XY) -> float:
    return math.hypot(b[0] - a[0], b[1] - a[1])


def _heading_to(a: XY, b: XY, default: float) -> float:
    if a == b:
        return default
    return math.degrees(math.atan2(b[1] - a[1], b[0] - a[0]))


def _enabled(role: str, action: Any, ball: tuple) -> bool:
    match action:
        case GoTo():
            return True
        case Wait(until=None):
            return True
        case Wait():
            return ball[0] in ("free", "flight")
        case GetBall():
            return ball[0] in ("rest", "free")
        case Receive(from_=src):
            return ball == ("flight", src, role)
        case _ if action.kind in BALL_ACTIONS:
            return ball == ("held", role)
    raise TypeError(action)


def _ball_after(role: str, action: Any, ball: tuple) -> tuple:
    match action:
        case GetBall() | Receive():
            return ("held", role)
        case Pass(to=to):
            return ("flight", role, to)
        case Kick() | Shoot():
            return _FREE
    return ball


def _find_order(
    roles: Sequence[str], solution: Mapping[str, Sequence[Any]]
) -> tuple[list[tuple[str, int]] | None, tuple[tuple[int, ...], tuple]]:
    """A completing interleaving as (role, index) pairs, or None and the state where role-order play sticks."""
    lists = [solution[r] for r in roles]
    dead: set[tuple[tuple[int, ...], tuple]] = set()

    def search(idx: tuple[int, ...], ball: tuple) -> list[tuple[str, int]] | None:
        if all(i == len(lst) for i, lst in zip(idx, lists, strict=True)):
            return []
        if (idx, ball) in dead:
            return None
        for k, role in enumerate(roles):
            i = idx[k]
            if i < len(lists[k]) and _enabled(role, lists[k][i], ball):
                nxt = (*idx[:k], i + 1, *idx[k + 1 :])
                rest = search(nxt, _ball_after(role, lists[k][i], ball))
                if rest is not None:
                    return [(role, i), *rest]
        dead.add((idx, ball))
        return None

    order = search(tuple(0 for _ in roles), _REST)
    # where greedy role-order play gets stuck, for the report
    idx, ball = [0] * len(roles), _REST
    while order is None:
        for k, role in enumerate(roles):
            i = idx[k]
            if i < len(lists[k]) and _enabled(role, lists[k][i], ball):
                ball = _ball_after(role, lists[k][i], ball)
                idx[k] += 1
                break
        else:
            break
    return order, (tuple(idx), ball)


def _ball_words(ball: tuple) -> str:
    match ball:
        case ("rest",):
            return "the ball lies free at its initial spot"
        case ("free",):
            return "the ball is free"
        case ("held", r):
            return f"{r} holds the ball"
        case ("flight", a, b):
            return f"the ball is on its way from {a} to {b}"
    return str(ball)


def _count(n: int, thing: str) -> str:
    return f"{n} {thing}{'' if n == 1 else 's'}"


def check_structure(parts: CaseParts, geometry: FieldGeometry) -> tuple[list[Problem_], bool]:
    """Roles, keys, references and positions, on the parts that are valid: the problems, and whether the joint
    actions can be checked (:func:`check_joint_actions`; the roles and every action valid and consistent)."""
    problems: list[Problem_] = []
    roles = parts.roles
    if roles is not None and parts.roles_given:
        expected = [f"tm{i}" for i in range(1, len(roles) + 1)]
        if list(roles) != expected:
            problems.append(
                (("roles",), f"roles must be {', '.join(expected)} in this order, got {', '.join(roles)}")
            )
        for key, mapping in (("problem", parts.teammates), ("solution", parts.solution)):
            if mapping is None:
                continue
            where = (key, "teammates") if key == "problem" else (key,)
            for role in mapping:
                if role not in roles:
                    problems.append(((*where, role), f"role {role} is not in this case's roles ({', '.join(roles)})"))
            for role in roles:
                if role not in mapping:
                    problems.append((where, f"missing role {role}"))
    # the problems so far keep the joint actions from being checked; those below do not
    solution = parts.solution
    plannable = (
        not problems
        and roles is not None
        and solution is not None
        and "solution" in parts.complete
        and set(solution) == set(roles)
        and not any(None in actions for actions in solution.values())
    )
    scopes, opponents = parts.scope_opponents, parts.opponents
    if scopes is not None and opponents is not None and len(scopes) != len(opponents):
        problems.append(
            (
                ("scope", "opponents"),
                f"{_count(len(scopes), 'opponent scope')} for {_count(len(opponents), 'opponent')} "
                "in problem.opponents (give one {tau_x, tau_y} per opponent, in the same order)",
            )
        )

    points: list[tuple[tuple[Any, ...], float, float, str]] = []

    def inside(path: tuple[Any, ...], x: float, y: float, what: str) -> None:
        points.append((path, x, y, what))

    if parts.ball is not None:
        inside(("problem", "ball"), parts.ball.x, parts.ball.y, "the ball")
    for role, pose in (parts.teammates or {}).items():
        if pose is not None:
            inside(("problem", "teammates", role), pose.x, pose.y, role)
    for i, opp in enumerate(parts.opponents or ()):
        if opp is not None:
            inside(("problem", "opponents", i), opp.x, opp.y, "opponent")
    for role, actions in (parts.solution or {}).items():
        for i, a in enumerate(actions):
            if a is None:
                continue
            path = ("solution", role, i, a.kind)
            match a:
                case GoTo(x=x, y=y):
                    inside(path, x, y, "go_to target")
                case Dribble(to=(x, y)):
                    inside((*path, "to"), x, y, "dribble target")
                case Pass(to=other) | Receive(from_=other):
                    field = "to" if isinstance(a, Pass) else "from"
                    wrong = None
                    if other == role:
                        wrong = f"{role} cannot {a.kind} to/from itself"
                    elif roles is not None and other not in roles:
                        wrong = f"role {other} does not exist in this case"
                    if wrong:
                        problems.append(((*path, field), wrong))
                        plannable = False
    for path, x, y, what in points:
        if not geometry.inside(x, y):
            problems.append(
                (
                    path,
                    f"{what} ({x:g}, {y:g}) is outside the field "
                    f"(|x| <= {geometry.half_length:g}, |y| <= {geometry.half_width:g})",
                )
            )
    return problems, plannable


def _check_pairs(solution: Mapping[str, Sequence[Any]]) -> list[Problem_]:
    """Every ``pass to tmK`` of tmJ needs a ``receive from tmJ`` of tmK, in the same order."""
    problems: list[Problem_] = []
    passes: dict[tuple[str, str], list[int]] = {}
    receives: dict[tuple[str, str], list[int]] = {}
    for role, actions in solution.items():
        for i, a in enumerate(actions):
            if isinstance(a, Pass):
                passes.setdefault((role, a.to), []).append(i)
            elif isinstance(a, Receive):
                receives.setdefault((a.from_, role), []).append(i)
    for pair in sorted(set(passes) | set(receives)):
        src, dst = pair
        p, r = passes.get(pair, []), receives.get(pair, [])
        for i in p[len(r) :]:
            problems.append(
                (("solution", src, i, "pass"), f"pass to {dst} has no matching 'receive: {{from: {src}}}' in "
                 f"{dst}'s actions")
            )
        for i in r[len(p) :]:
            problems.append(
                (("solution", dst, i, "receive"), f"receive from {src} has no matching 'pass: {{to: {dst}}}' in "
                 f"{src}'s actions")
            )
    return problems


def check_joint_actions(
    roles: Sequence[str], solution: Mapping[str, Sequence[Any]]
) -> tuple[list[tuple[str, int]] | None, list[Problem_]]:
    """Passes and receives in pairs, and an interleaving that finishes every list: (the order, problems)."""
    problems = _check_pairs(solution)
    if problems:
        return None, problems
    order, (stuck_idx, stuck_ball) = _find_order(roles, solution)
    if order is None:
        for k, role in enumerate(roles):
            i = stuck_idx[k]
            actions = solution[role]
            if i < len(actions):
                a = actions[i]
                problems.append(
                    (("solution", role, i, a.kind),
                     f"'{describe_action(a)}' can never happen: {_ball_words(stuck_ball)} and no other "
                     "robot can act (joint actions out of order)")
                )
    return order, problems


def plan(
    case: Case, geometry: FieldGeometry, limits: PlayLimits, lanes: RetrievalConfig
) -> tuple[Play | None, list[Problem_]]:
    """Check the joint actions and executability of a structurally valid case and build its canonical play."""
    order, problems = check_joint_actions(case.roles, case.solution)
    if order is None:
        return None, problems

    pos = {r: (p.x, p.y) for r, p in case.problem.teammates.items()}
    heading = {r: p.theta for r, p in case.problem.teammates.items()}
    ball_pos: XY = (case.problem.ball.x, case.problem.ball.y)
    ball: tuple = _REST
    after_shot = False  # the ball's place is unknown: a rebound is taken where the robot stands
    done = {r: 0 for r in case.roles}
    waited_holding = {r: 0.0 for r in case.roles}  # seconds of waiting since the robot took the ball
    steps: list[Step] = []
    lanes_out: list[Lane] = []
    hl = geometry.half_length

    def receive_spot(role: str) -> XY:
        p = pos[role]
        for a in case.solution[role][done[role] :]:
            if isinstance(a, Receive):
                break
            if isinstance(a, GoTo):
                p = (a.x, a.y)
        return p

    for role, i in order:
        a = case.solution[role][i]
        start = pos[role]
        path = ("solution", role, i, a.kind)
        ball_from: XY | None = None
        ball_to: XY | None = None
        holding = ball == ("held", role)
        match a:
            case GoTo(x=x, y=y, theta=theta):
                if holding:
                    problems.append((path, f"{role} walks while holding the ball: use dribble"))
                pos[role] = (x, y)
                heading[role] = theta if theta is not None else _heading_to(pos[role], ball_pos, heading[role])
            case GetBall():
                if after_shot:
                    ball_pos, after_shot = start, False
                pos[role] = ball_pos
                waited_holding[role] = 0.0
            case Wait(seconds=s) if holding and s is not None:
                waited_holding[role] += s
                if waited_holding[role] > limits.hold_wait_max:
                    before = waited_holding[role] - s
                    also = f" (after {before:g} s of waiting before it)" if before else ""
                    problems.append(
                        (path, f"{role} holds the ball through this wait of {s:g} s{also}; a robot holding the ball "
                         f"may wait at most {limits.hold_wait_max:g} s in all ([plays] hold_wait_max), so that it "
                         "plays the ball within the rules' holding limit ([grab] hold_limit)")
                    )
            case Kick(type=t):
                dist = limits.kick_forward_distance if t == "forward" else limits.kick_side_distance
                degrees = wrap_degrees(heading[role] + {"forward": 0.0, "left": 90.0, "right": -90.0}[t])
                if abs(degrees) > 100.0:
                    problems.append(
                        (path, f"kick {t} with {role} facing {heading[role]:.0f}° sends the ball towards our own "
                         f"goal ({degrees:.0f}°); give {role} the heading to kick along (theta of its last go_to "
                         "or of its start)")
                    )
                direction = math.radians(degrees)
                ball_from = ball_pos
                ball_to = (ball_pos[0] + dist * math.cos(direction), ball_pos[1] + dist * math.sin(direction))
            case Pass(to=to):
                target = receive_spot(to)
                length = _dist(start, target)
                if not limits.pass_min <= length <= limits.pass_max:
                    problems.append(
                        (path, f"pass to {to} is {length:.0f} mm long; an AIBO pass kick covers "
                         f"{limits.pass_min:g}..{limits.pass_max:g} mm ([plays] pass_min, pass_max)")
                    )
                heading[role] = _heading_to(start, target, heading[role])
                ball_from, ball_to = ball_pos, target
                lanes_out.append(Lane("pass", role, i, start, target, end_fixed=False))
            case Receive():
                waited_holding[role] = 0.0
            case Shoot(target=t):
                target = (hl, {"center": 0.0, "left": limits.shot_post_offset, "right": -limits.shot_post_offset}[t])
                length = _dist(start, target)
                if length > limits.shot_max:
                    problems.append(
                        (path, f"shot from ({start[0]:g}, {start[1]:g}) is {length:.0f} mm from the goal; "
                         f"the longest shot is {limits.shot_max:g} mm ([plays] shot_max)")
                    )
                heading[role] = _heading_to(start, target, heading[role])
                ball_from, ball_to = ball_pos, target
                lanes_out.append(Lane("shot", role, i, start, target, end_fixed=True))
                after_shot = True
            case Dribble(to=to):
                length = _dist(start, to)
                if length > limits.dribble_max:
                    problems.append(
                        (path, f"dribble of {length:.0f} mm; the longest dribble is {limits.dribble_max:g} mm "
                         "([plays] dribble_max)")
                    )
                heading[role] = _heading_to(start, to, heading[role])
                pos[role] = to
                ball_from, ball_to = ball_pos, to
        ball = _ball_after(role, a, ball)
        if ball_to is not None:
            ball_pos = ball_to
        if isinstance(a, Receive):
            ball_from, ball_to = ball_pos, pos[role]
            ball_pos = pos[role]
        done[role] = i + 1
        steps.append(Step(role, i, a, start, pos[role], heading[role], ball_from, ball_to))

    for lane in lanes_out:
        for k, opp in enumerate(case.problem.opponents):
            c = lane_clearance(lane.start, lane.end, (opp.x, opp.y), lanes.lane_half_width, lanes.lane_widening,
                               lanes.keeper(lane.kind))
            if c is not None and c < 0:
                problems.append(
                    (("solution", lane.role, lane.index, lane.kind),
                     f"the {lane.kind} lane is blocked by this case's own opponent {k} "
                     f"(clearance {c:.0f} mm): the case could never apply")
                )
    return Play(tuple(steps), tuple(lanes_out)), problems

