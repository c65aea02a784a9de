"""``casecoord cases ...``: the case library's commands (validate, list, schema, show, render, coverage, stats, try).

Each handler imports what it runs when it runs (the command group the user asked for), so that building the
parser, for ``--help`` and every other command, loads argparse alone.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from casecoord.config import args as A
from lab.cli.common import (
    IMAGE,
    CliError,
    Parents,
    channel_args,
    get_case,
    load,
    protocol_args,
    setting,
    summary,
    written,
)


def cmd_validate(args: argparse.Namespace) -> int:
    lib = load(args, args.paths)
    print(f"OK: {summary(lib)}")
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    lib = load(args)
    geometry = lib.config.field
    if args.json:
        rows = [
            {
                "id": e.id,
                "roles": len(e.case.roles),
                "opponents": len(e.case.problem.opponents),
                "mirrored": e.mirrored,
                "file": e.file,
                "line": e.line,
                "region": geometry.region(e.case.problem.ball.x, e.case.problem.ball.y),
                "ball": [e.case.problem.ball.x, e.case.problem.ball.y],
                "tags": e.case.tags,
                "description": e.case.description,
            }
            for e in lib.entries
        ]
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(e.id) for e in lib.entries)
    print(f"{'id':<{width}}  roles  opp  {'ball region':<16}  description")
    for e in lib.entries:
        region = geometry.region(e.case.problem.ball.x, e.case.problem.ball.y)
        print(f"{e.id:<{width}}  {len(e.case.roles):>5}  {len(e.case.problem.opponents):>3}  {region:<16}  "
              f"{e.case.description}")
    print(summary(lib))
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    from casecoord.cases.schema import file_schema  # on demand: the command asked for

    print(json.dumps(file_schema(), indent=2))
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    from casecoord.cases.model import action_to_file, describe_action  # on demand: the command asked for

    lib = load(args)
    e = get_case(lib, args.id)
    c = e.case
    origin = f" (mirrored twin of {e.base_id})" if e.mirrored else ""
    print(f"{c.id}{origin}\n  {c.description}")
    print(f"  file: {e.file}:{e.line}    tags: {', '.join(c.tags) or '-'}")
    b, t = c.problem.ball, c.scope.ball
    print(f"  ball ({b.x:g}, {b.y:g}), scope tau ({t.tau_x:g}, {t.tau_y:g}), region "
          f"{lib.config.field.region(b.x, b.y)}")
    for role in c.roles:
        p = c.problem.teammates[role]
        print(f"  {role} starts at ({p.x:g}, {p.y:g}) facing {p.theta:g}°")
    for i, (o, ot) in enumerate(zip(c.problem.opponents, c.scope.opponents, strict=True)):
        print(f"  opponent {i} at ({o.x:g}, {o.y:g}), scope tau ({ot.tau_x:g}, {ot.tau_y:g})")
    print("  solution:")
    for role in c.roles:
        print(f"    {role}: " + "; ".join(describe_action(a) for a in c.solution[role]))
    print("  play (canonical order):")
    for n, s in enumerate(e.play.steps, 1):
        ball = f"  ball -> ({s.ball_to[0]:.0f}, {s.ball_to[1]:.0f})" if s.ball_to else ""
        print(f"    {n:>2}. {s.role} {describe_action(s.action):<34} at ({s.end[0]:.0f}, {s.end[1]:.0f}){ball}")
    if args.yaml:
        data = c.model_dump(mode="json", by_alias=True)
        data["solution"] = {r: [action_to_file(a) for a in acts] for r, acts in c.solution.items()}
        import yaml

        print(yaml.safe_dump(data, sort_keys=False))
    if args.png:
        from lab.watch.render import render_case

        print(f"  picture: {written('--png', args.png, lambda: render_case(e, lib.config.field, args.png))}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from lab.watch.render import render_case

    lib = load(args)
    entries = [get_case(lib, i) for i in args.ids] if args.ids else list(lib.entries)
    out = Path(args.out)
    for e in entries:
        png = out / f"{e.id}.png"
        print(written("--out", png, lambda e=e, png=png: render_case(e, lib.config.field, png)))
    print(f"{len(entries)} picture(s) in {out}/")
    return 0


def cmd_coverage(args: argparse.Namespace) -> int:
    from lab.coach.coverage import coverage, draw_coverage, print_coverage

    lib = load(args)
    try:
        cov = coverage(lib, args.step)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    print_coverage(cov)
    if args.png:
        print(f"\npicture: {written('--png', args.png, lambda: draw_coverage(cov, lib, args.png))}")
    if args.json:
        print(json.dumps(cov.as_json()))
    return 0


def cmd_stats(args: argparse.Namespace) -> int:
    from lab.sim.casetable import from_log, near_resets, print_table, totals
    from lab.watch.logs import read_log

    try:
        rows = read_log(args.log)
        tables = from_log(rows)
    except (OSError, ValueError) as exc:
        raise CliError(f"{args.log}: {exc}") from None
    resets = near_resets(rows)
    for n, (mode, table) in enumerate(tables.items()):
        if n:
            print()
        print_table(table, f"{args.log} ({mode})", resets.get(mode))
    if args.json:
        print(json.dumps({"log": str(args.log), "modes": {
            m: {"totals": totals(t), "cases_by_id": t, **({"near_reset": resets[m]} if m in resets else {})}
            for m, t in tables.items()}}))
    return 0


def cmd_try(args: argparse.Namespace) -> int:
    from casecoord.config.network import protocol_settings
    from lab.coach.tryplay import print_try, run_try

    lib, config, channel = setting(args)
    entry = get_case(lib, args.id)
    messaging, coord = protocol_settings(args.protocol, args.deadlines)
    try:
        report = run_try(lib, entry, config, args.n, messaging, channel, args.seed, coord, args.opponents,
                         record=bool(args.replay))
    except ValueError as exc:
        raise CliError(str(exc)) from None
    print_try(report)
    if args.replay:
        path = written("--replay", args.replay, lambda: report.write_replay(args.replay))
        print(f"replay: {path} ({args.n} runs one after the other)")
    if args.json:
        print(json.dumps(report.as_json()))
    return 0


def add_cases(sub: Any, parents: Parents) -> None:
    cases = sub.add_parser("cases", help="the case library")
    csub = cases.add_subparsers(dest="cases_command", required=True)
    p = csub.add_parser("validate", parents=[parents.library],
                        help="check case files; every error as file:line:column: field: message")
    p.add_argument("paths", nargs="*", metavar="PATH", type=A.input_path(),
                   help="case files or directories (default: the library)")
    p.set_defaults(func=cmd_validate)
    p = csub.add_parser("list", parents=[parents.library],
                        help="table of the cases")
    p.add_argument("--json", action="store_true", help="a JSON list of objects instead")
    p.set_defaults(func=cmd_list)
    p = csub.add_parser("schema", help="JSON Schema of the case file format (for editors)")
    p.set_defaults(func=cmd_schema)
    p = csub.add_parser("show", parents=[parents.library],
                        help="one case as text (and optionally its picture)")
    p.add_argument("id")
    p.add_argument("--png", metavar="FILE", type=A.output_file(*IMAGE), help="also draw it to this PNG")
    p.add_argument("--yaml", action="store_true", help="also print it in the file format (normalised)")
    p.set_defaults(func=cmd_show)
    p = csub.add_parser("render", parents=[parents.library],
                        help="one PNG per case")
    p.add_argument("ids", nargs="*", metavar="ID", help="case ids (default: all)")
    p.add_argument("--out", default="out/cases", metavar="DIR", type=A.output_dir(),
                   help="output directory (default: out/cases)")
    p.set_defaults(func=cmd_render)
    p = csub.add_parser("coverage", parents=[parents.library],
                        help="per team size, the share of ball positions some case without opponents "
                        "covers, and the gaps")
    p.add_argument("--step", type=A.number("mm", 10.0, 1000.0), default=50.0, metavar="MM",
                   help="grid spacing of the ball positions (default 50 mm)")
    p.add_argument("--png", metavar="FILE", type=A.output_file(*IMAGE),
                   help="draw the covered area and the gaps per team size")
    p.add_argument("--json", action="store_true", help="also print the result as one JSON line, last")
    p.set_defaults(func=cmd_coverage)
    p = csub.add_parser("stats", help="per-case table of a game or trials log (.mcap or .jsonl): which plays fail "
                        "and why, the worst first")
    p.add_argument("log", metavar="LOG", type=A.input_file())
    p.add_argument("--json", action="store_true", help="also print the tables as one JSON line, last")
    p.set_defaults(func=cmd_stats)
    p = csub.add_parser("try", parents=[parents.library],
                        help="play one case N times on the simulated field from its own problem situation "
                        "(experiment 1's noise): its success rate and why it fails")
    p.add_argument("id")
    p.add_argument("--n", type=A.integer("runs", 1, 10_000), default=50, help="number of runs (default 50)")
    p.add_argument("--seed", type=A.SEED, default=1)
    protocol_args(p, "reliable")
    channel_args(p)
    p.add_argument("--opponents", choices=["scripted", "still"], default="scripted",
                   help="the case's opponents defend (scripted, default) or stand where they are placed (still)")
    p.add_argument("--replay", metavar="FILE.html", type=A.output_file(".html", ".htm"),
                   help="write an HTML replay of the runs, one after the other")
    p.add_argument("--json", action="store_true", help="also print the report as one JSON line, last")
    p.set_defaults(func=cmd_try)


