"""What both retrieval implementations share: the query, the candidate, adaptation and the ranking rule.

Rules (docs/retrieval.md):

* ball: ``q = ((xb - xc) / tau_x)^2 + ((yb - yc) / tau_y)^2``; a case is a candidate iff ``q < 1``
  (``sim_B = exp(-q) > exp(-1)``).
* adaptation: every case position moves by the ball offset ``B_problem - B_case`` (computed as
  ``B_problem + (P_case - B_case)``; shot targets stay on the goal), clamped to the field.
* assignment: robots are matched one-to-one to the case roles by the least cost (sum or maximum of walking
  distances), first minimum in the order of ``itertools.permutations``; cases above ``max_cost`` drop out.
* opponents: each case opponent (adapted) must be matched to a distinct problem opponent inside its ellipse
  (least summed ``q``); every pass and shot lane must be clear of all problem opponents.
* order: more roles first (as many robots as available, then fewer), then cost, then ``q`` (ball plus
  matched opponents; that is, similarity ``exp(-q)`` descending), then case id. A cost (and an opponent match's
  ``q``) is summed over its terms in ascending order, so mathematically equal costs are bit-equal and the
  tie-break holds exactly (a case and its mirrored twin with y-symmetric roles, for example).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

from casecoord.cases.library import CaseEntry
from casecoord.cases.model import Dribble, GoTo
from casecoord.config.base import MAX_TEAM
from casecoord.config.field import FieldGeometry

XY = tuple[float, float]
MAX_ROBOTS = MAX_TEAM  # a query's robots: an SPL team
MAX_ROLES = 4  # a case's roles (casecoord.cases.model)


@dataclass(frozen=True, slots=True)
class Robot:
    id: str
    x: float
    y: float
    theta: float = 0.0  # degrees


@dataclass(frozen=True, slots=True)
class Query:
    """A problem as the retriever sees it: the ball, the available robots, the opponents it knows of."""

    ball: XY
    robots: tuple[Robot, ...]
    opponents: tuple[XY, ...] = ()

    @classmethod
    def make(
        cls,
        ball: Sequence[float],
        robots: Sequence[Robot | Sequence],
        opponents: Sequence[Sequence[float]] = (),
    ) -> Query:
        rs = tuple(r if isinstance(r, Robot) else Robot(str(r[0]), *map(float, r[1:])) for r in robots)
        if len({r.id for r in rs}) != len(rs):
            raise ValueError("robot ids must be unique")
        if not 1 <= len(rs) <= MAX_ROBOTS:
            raise ValueError(f"between 1 and {MAX_ROBOTS} robots are needed, got {len(rs)}")
        return cls(
            (float(ball[0]), float(ball[1])), rs, tuple((float(o[0]), float(o[1])) for o in opponents)
        )


class Candidate(NamedTuple):
    """One ranked case: its cost, similarity (``exp(-q)``) and the robot for each role, for this query."""

    case_id: str
    n_roles: int
    cost: float
    q: float
    similarity: float
    assignment: tuple[tuple[str, str], ...]  # (role, robot id), in role order
    offset: XY
    opponent_match: tuple[int, ...] = ()  # index of the problem opponent matched to each case opponent

    def sort_key(self) -> tuple[int, float, float, str]:
        return (-self.n_roles, self.cost, self.q, self.case_id)


def clamp(x: float, y: float, geometry: FieldGeometry) -> XY:
    hl, hw = geometry.half_length, geometry.half_width
    return (min(max(x, -hl), hl), min(max(y, -hw), hw))


def adapt_point(x: float, y: float, case_ball: XY, ball: XY, geometry: FieldGeometry) -> XY:
    """A case point placed relative to the problem's ball: ``ball + (point - case ball)``, clamped to the field."""
    return clamp(ball[0] + (x - case_ball[0]), ball[1] + (y - case_ball[1]), geometry)


def _case_ball(entry: CaseEntry) -> XY:
    return (entry.case.problem.ball.x, entry.case.problem.ball.y)


def adapted_positions(entry: CaseEntry, ball: XY, geometry: FieldGeometry) -> dict[str, tuple[float, ...]]:
    """Each role's initial pose (x, y, theta in degrees) when the case is applied with the ball at ``ball``."""
    cb = _case_ball(entry)
    return {
        role: (*adapt_point(pose.x, pose.y, cb, ball, geometry), pose.theta)
        for role, pose in entry.case.problem.teammates.items()
    }


def adapted_actions(entry: CaseEntry, ball: XY, geometry: FieldGeometry) -> dict[str, list]:
    """Each role's actions with go_to and dribble targets moved with the ball to ``ball``."""
    cb = _case_ball(entry)
    out: dict[str, list] = {}
    for role, actions in entry.case.solution.items():
        moved = []
        for a in actions:
            if isinstance(a, GoTo):
                x, y = adapt_point(a.x, a.y, cb, ball, geometry)
                a = a.model_copy(update={"x": x, "y": y})
            elif isinstance(a, Dribble):
                a = a.model_copy(update={"to": adapt_point(*a.to, cb, ball, geometry)})
            moved.append(a)
        out[role] = moved
    return out


def similarity(q: float) -> float:
    return math.exp(-q)
