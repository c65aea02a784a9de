"""The plain-Python reference retrieval: one case at a time, easy to read; the vectorised code must agree."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from casecoord.cases.library import CaseEntry, Library
from casecoord.cases.play import lane_clearance
from casecoord.config.retrieval import RetrievalConfig
from casecoord.retrieval.common import Candidate, Query, adapt_point, similarity


@dataclass(frozen=True, slots=True)
class Verdict:
    """The outcome of one case against a query: accepted, or the first filter that rejected it and by how much."""

    case_id: str
    stage: str  # "accepted", "team_size", "ball", "opponents", "cost", "lane"
    detail: str
    candidate: Candidate | None = None


def _ball_q(entry: CaseEntry, query: Query) -> float:
    b = entry.case.problem.ball
    t = entry.case.scope.ball
    u = (query.ball[0] - b.x) / t.tau_x
    v = (query.ball[1] - b.y) / t.tau_y
    return u * u + v * v


def evaluate(entry: CaseEntry, query: Query, library: Library, config: RetrievalConfig | None = None) -> Verdict:
    """Run every filter of the retrieval on one case."""
    config = config or library.retrieval
    geometry = library.config.field
    case = entry.case
    n = len(case.roles)
    if n > len(query.robots):
        return Verdict(case.id, "team_size", f"needs {n} robots, {len(query.robots)} available")

    qb = _ball_q(entry, query)
    if not qb < 1.0:
        return Verdict(
            case.id, "ball",
            f"ball is {math.sqrt(qb):.2f} scope radii from the case ball "
            f"({case.problem.ball.x:g}, {case.problem.ball.y:g}); inside the scope means < 1",
        )
    cb = (case.problem.ball.x, case.problem.ball.y)
    offset = (query.ball[0] - cb[0], query.ball[1] - cb[1])

    q_opp = 0.0
    match: tuple[int, ...] = ()
    k = len(case.problem.opponents)
    if k:
        if k > len(query.opponents):
            return Verdict(case.id, "opponents", f"case has {k} opponents, the problem {len(query.opponents)}")
        qo = []
        for opp, tau in zip(case.problem.opponents, case.scope.opponents, strict=True):
            cx, cy = adapt_point(opp.x, opp.y, cb, query.ball, geometry)
            row = []
            for ox, oy in query.opponents:
                u = (ox - cx) / tau.tau_x
                v = (oy - cy) / tau.tau_y
                row.append(u * u + v * v)
            qo.append(row)
        best = math.inf
        for perm in itertools.permutations(range(len(query.opponents)), k):
            total = 0.0
            for term in sorted(qo[j][p] if qo[j][p] < 1.0 else math.inf for j, p in enumerate(perm)):
                total = total + term
            if total < best:
                best, match = total, tuple(perm)
        if best == math.inf:
            nearest = [min(row) for row in qo]
            worst = max(range(k), key=lambda j: nearest[j])
            return Verdict(
                case.id, "opponents",
                f"case opponent {worst} has no problem opponent inside its scope "
                f"(nearest at {math.sqrt(nearest[worst]):.2f} scope radii)",
            )
        q_opp = best

    roles = [
        adapt_point(case.problem.teammates[r].x, case.problem.teammates[r].y, cb, query.ball, geometry)
        for r in case.roles
    ]
    dist = [
        [math.sqrt((rx - robot.x) * (rx - robot.x) + (ry - robot.y) * (ry - robot.y)) for robot in query.robots]
        for rx, ry in roles
    ]
    best_cost, best_perm = math.inf, None
    for perm in itertools.permutations(range(len(query.robots)), n):
        cost = 0.0
        for d in sorted(dist[j][p] for j, p in enumerate(perm)):  # ascending: equal terms give equal sums
            cost = cost + d if config.cost == "total" else max(cost, d)
        if cost < best_cost:
            best_cost, best_perm = cost, perm
    assert best_perm is not None
    q = qb + q_opp
    candidate = Candidate(
        case.id, n, best_cost, q, similarity(q),
        tuple((r, query.robots[p].id) for r, p in zip(case.roles, best_perm, strict=True)),
        offset, match,
    )
    if not best_cost <= config.max_cost:
        return Verdict(
            case.id, "cost",
            f"least {config.cost} walking distance is {best_cost:.0f} mm, above the threshold "
            f"{config.max_cost:g} mm (by {best_cost - config.max_cost:.0f} mm)",
            candidate,
        )

    if query.opponents:
        for lane in entry.play.lanes:
            start = adapt_point(*lane.start, cb, query.ball, geometry)
            end = lane.end if lane.end_fixed else adapt_point(*lane.end, cb, query.ball, geometry)
            for i, opp in enumerate(query.opponents):
                c = lane_clearance(start, end, opp, config.lane_half_width, config.lane_widening,
                                   config.keeper(lane.kind))
                if c is not None and c < 0.0:
                    return Verdict(
                        case.id, "lane",
                        f"the {lane.kind} lane of {lane.role} (step {lane.index}) is blocked by opponent {i} at "
                        f"({opp[0]:g}, {opp[1]:g}): {-c:.0f} mm inside the corridor",
                        candidate,
                    )
    return Verdict(case.id, "accepted", "passes every filter", candidate)


def retrieve(
    library: Library, query: Query, top: int | None = None, config: RetrievalConfig | None = None
) -> list[Candidate]:
    """The ranked candidates for ``query`` (all of them, or the first ``top``)."""
    found = []
    for entry in library.entries:
        verdict = evaluate(entry, query, library, config)
        if verdict.stage == "accepted":
            assert verdict.candidate is not None
            found.append(verdict.candidate)
    found.sort(key=Candidate.sort_key)
    return found if top is None else found[:top]
