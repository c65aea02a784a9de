"""``casecoord retrieve``: rank the cases for a situation, with explanations.

Each handler imports what it runs when it runs (the command group the user asked for), so that building the
parser, for ``--help`` and every other command, loads argparse alone.
"""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING, Any

from casecoord.config import args as A
from casecoord.config.args import UsageError
from casecoord.config.base import MAX_TEAM
from lab.cli.common import (
    CARPET,
    Parents,
    get_case,
    load,
)

if TYPE_CHECKING:
    from casecoord.retrieval.common import Query


def _query(args: argparse.Namespace, geometry: Any) -> Query:
    """The situation given on the command line; positions must be on the field (robots and opponents may stand
    on the carpet, up to CARPET mm beyond the lines)."""
    from casecoord.retrieval.common import Query, Robot  # on demand: the command asked for

    if not args.robot:
        raise UsageError(f"give at least one --robot ID X Y THETA (1 to {MAX_TEAM} robots)")
    hl, hw = geometry.half_length, geometry.half_width
    bx, by = args.ball
    if not geometry.inside(bx, by):
        raise UsageError(f"--ball {bx:g} {by:g}: the ball is out of play; the field lines are |x| <= {hl:g}, "
                         f"|y| <= {hw:g} mm")

    def on_carpet(what: str, x: float, y: float) -> None:
        if abs(x) > hl + CARPET or abs(y) > hw + CARPET:
            raise UsageError(f"{what}: ({x:g}, {y:g}) is off the field; it must be within {CARPET:g} mm of the "
                             f"lines (|x| <= {hl + CARPET:g}, |y| <= {hw + CARPET:g} mm)")

    robots = []
    for rid, x, y, theta in args.robot:
        on_carpet(f"--robot {rid} {x:g} {y:g} {theta:g}", x, y)
        robots.append(Robot(rid, x, y, theta))
    for ox, oy in args.opponent or []:
        on_carpet(f"--opponent {ox:g} {oy:g}", ox, oy)
    try:
        return Query.make(args.ball, robots, args.opponent or [])
    except ValueError as exc:
        raise UsageError(f"--robot: {exc}") from None


def cmd_retrieve(args: argparse.Namespace) -> int:
    from casecoord.cases.model import action_to_file, describe_action  # on demand: the command asked for
    from casecoord.retrieval.common import adapted_actions, adapted_positions
    from casecoord.retrieval.reference import evaluate
    from casecoord.retrieval.vector import Retriever

    lib = load(args)
    updates = {k: v for k, v in (("cost", args.cost), ("max_cost", args.max_cost)) if v is not None}
    config = lib.retrieval.model_copy(update=updates)
    query = _query(args, lib.config.field)
    candidates = Retriever(lib, config).retrieve(query)
    shown = candidates[: args.top]
    geometry = lib.config.field
    why = None
    if args.why_not:
        entry = get_case(lib, args.why_not)
        verdict = evaluate(entry, query, lib, config)
        rank = next((i for i, c in enumerate(candidates, 1) if c.case_id == entry.id), None)
        why = {"id": entry.id, "stage": verdict.stage, "detail": verdict.detail, "rank": rank}

    if args.json:
        out: dict[str, Any] = {
            "candidates": [
                {
                    "id": c.case_id,
                    "roles": c.n_roles,
                    "similarity": c.similarity,
                    "cost": c.cost,
                    "assignment": dict(c.assignment),
                    "offset": list(c.offset),
                    "adapted": {r: list(p) for r, p in adapted_positions(lib.get(c.case_id), query.ball,
                                                                          geometry).items()},
                    "actions": {r: [action_to_file(a) for a in acts] for r, acts in
                                adapted_actions(lib.get(c.case_id), query.ball, geometry).items()},
                }
                for c in shown
            ],
            "matched": len(candidates),
            "digest": lib.digest,
        }
        if why:
            out["why_not"] = why
        print(json.dumps(out, indent=2))
        return 0

    robots = ", ".join(f"{r.id} ({r.x:g}, {r.y:g}, {r.theta:g}°)" for r in query.robots)
    print(f"ball ({query.ball[0]:g}, {query.ball[1]:g}); robots {robots}")
    if query.opponents:
        print("opponents " + ", ".join(f"({x:g}, {y:g})" for x, y in query.opponents))
    print(f"library: {len(lib)} cases, digest {lib.digest[:16]}; cost {config.cost}, max {config.max_cost:g} mm")
    print(f"{len(candidates)} candidate(s)" + (f", showing {len(shown)}" if len(shown) < len(candidates) else ""))
    pos = {r.id: r for r in query.robots}
    for i, c in enumerate(shown, 1):
        e = lib.get(c.case_id)
        print(f"\n#{i} {c.case_id}  ({c.n_roles} robot{'s' if c.n_roles > 1 else ''})  "
              f"similarity {c.similarity:.3f}  cost {c.cost:.0f} mm")
        print(f"   {e.case.description}")
        print(f"   ball offset ({c.offset[0]:+.0f}, {c.offset[1]:+.0f}) from the case ball "
              f"({e.case.problem.ball.x:g}, {e.case.problem.ball.y:g})")
        adapted = adapted_positions(e, query.ball, geometry)
        actions = adapted_actions(e, query.ball, geometry)
        for role, rid in c.assignment:
            x, y, th = adapted[role]
            r = pos[rid]
            walk = ((x - r.x) ** 2 + (y - r.y) ** 2) ** 0.5
            print(f"   {role} <- robot {rid}: walk {walk:.0f} mm to ({x:.0f}, {y:.0f}) facing {th:g}°; then "
                  + ", ".join(describe_action(a) for a in actions[role]))
        if c.opponent_match:
            print("   opponents matched: " + ", ".join(
                f"case opponent {j} = opponent {p}" for j, p in enumerate(c.opponent_match)))
    if why:
        print(f"\nwhy not {why['id']}: " + (
            f"it is candidate #{why['rank']}" if why["rank"] else f"rejected by the {why['stage']} filter: "
            f"{why['detail']}"))
    return 0


def add_retrieve(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("retrieve", parents=[parents.library],
                        help="rank the cases for a situation, with explanations")
    p.add_argument("--ball", nargs=2, type=A.COORDINATE, required=True, metavar=("X", "Y"),
                   help="the ball (mm, inside the field lines)")
    p.add_argument("--robot", action=A.Fields, slots=(A.ROBOT, A.COORDINATE, A.COORDINATE, A.DEGREES),
                   metavar=("ID", "X", "Y", "THETA"),
                   help="an available robot (mm, THETA in degrees); repeat for each, 1 to 7")
    p.add_argument("--opponent", nargs=2, type=A.COORDINATE, action="append", metavar=("X", "Y"),
                   help="an opponent (mm); repeatable")
    p.add_argument("--top", type=A.integer("candidates", 1, 10_000), default=5, metavar="K",
                   help="show the first K candidates (default 5)")
    p.add_argument("--why-not", metavar="ID", help="explain which filter rejected this case and by how much")
    p.add_argument("--cost", choices=["total", "max"], help="assignment cost (default from retrieval.toml)")
    p.add_argument("--max-cost", type=A.number("mm", 0.0, 1e6, lo_open=True), metavar="MM",
                   help="cost threshold (default from retrieval.toml)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_retrieve)


