"""The team's defences, checked: ``security init`` (mutual TLS), ``intrude`` (the other team on our network) and
``dst`` (the failover's deterministic simulation).

Each handler imports what it runs when it runs (the command group the user asked for), so that building the
parser, for ``--help`` and every other command, loads argparse alone.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from casecoord.config import args as A
from casecoord.config.args import UsageError
from lab.cli.common import (
    CliError,
    Parents,
    field_config,
    load,
)


def cmd_security(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from casecoord.config.teamfile import TeamSection
    from lab.ops.security import Exists, init, written_by

    robots = list(args.robots)
    try:
        TeamSection(name=args.team, robots=tuple(robots), retriever=args.retriever or robots[0])
    except ValidationError as exc:
        raise UsageError("; ".join(e["msg"].removeprefix("Value error, ") for e in exc.errors())) from None
    try:
        certs = init(args.dir, args.team, robots, args.retriever, args.host, force=args.force)
    except Exists as exc:
        raise CliError(str(exc)) from None
    files = [p for p in written_by(args.dir, robots) if p.is_file()]
    names = [k for k in certs if k not in ("ca", "acl")]
    print(f"wrote {len(files)} files in {args.dir}/ for team {args.team}:")
    print("  ca.pem, ca.key         the team's certificate authority (keep ca.key off the robots)")
    print(f"  NAME.pem, NAME.key     a certificate and key for each of: {', '.join(names)}")
    print("  acl.json5              the router's access control: each daemon writes only under its own keys")
    print("use them in the team config (tls is relative to the config's folder, or absolute):")
    print(f'  [bus] tls = "{args.dir.resolve()}"')
    print('        connect = ["tls/<the router\'s host>:7447"]')
    print(f"and run the router with: casecoord router --listen tls/0.0.0.0:7447 --tls {args.dir}")
    return 0


def cmd_dst(args: argparse.Namespace) -> int:
    from lab.verify.dst import describe, run_seed, run_seeds

    lib, config = load(args), field_config(args)
    if args.seed is not None:
        r = run_seed(args.seed, lib, config, args.seconds)
        print(describe(r))
        print(f"{r.sim_s:.1f} s simulated, {r.ended} of {r.executions} executions ended, takeovers "
              + (", ".join(f"{x:.2f} s" for x in r.takeovers) or "none")
              + f": {'no invariant broken' if r.ok else f'{len(r.violations)} violations'}")
        return 0 if r.ok else 1
    t0 = time.perf_counter()
    results = run_seeds(lib, config, first=args.first, count=args.seeds, budget_s=args.budget, seconds=args.seconds,
                        workers=args.workers)
    bad = [r for r in results if not r.ok]
    for r in bad[:5]:
        print(describe(r))
    print(f"{len(results)} seeds ({results[0].seed}-{results[-1].seed}) in {time.perf_counter() - t0:.1f} s: "
          f"{sum(r.executions for r in results)} executions, {sum(r.terms for r in results)} terms, "
          f"{len(bad)} broken" + (f"; replay one with `casecoord dst --seed {bad[0].seed}`" if bad else ""))
    return 1 if bad else 0


def cmd_intrude(args: argparse.Namespace) -> int:
    from lab.verify.intruder import run  # on demand: the command asked for

    return run(args)


def add_security(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("security", help="certificates and access control for a team over mutual TLS")
    ssub = p.add_subparsers(dest="action", required=True)
    s = ssub.add_parser("init", help="write a CA, a certificate per daemon and the router's access control")
    s.add_argument("dir", type=A.output_dir())
    s.add_argument("--team", default="blue", type=A.TEAM, help="the team's name (default blue)")
    s.add_argument("--robots", default=("1", "2"), type=A.ROBOTS, help="comma-separated robot ids (default 1,2)")
    s.add_argument("--retriever", type=A.ROBOT, help="the robot that runs the coordinator (default: the first)")
    s.add_argument("--host", action="append", type=A.HOST,
                   help="a name or address the router is reached at (repeatable)")
    s.add_argument("--force", action="store_true", help="replace the certificates of a folder that has them")
    s.set_defaults(func=cmd_security)


def add_intrude(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("intrude", help="the other team on our network: forgeries and replays (testing defences)")
    day = A.MAX_MINUTES * 60
    p.add_argument("--config", required=True, type=A.input_file(),
                   help="the team config ([team] and [bus] are read, nothing else)")
    p.add_argument("--from", dest="start", type=A.seconds(0.0, day), default=5.0,
                   help="simulated s to start at (default 5)")
    p.add_argument("--until", type=A.seconds(0.0, day, lo_open=True), default=60.0,
                   help="simulated s to stop at (default 60)")
    p.add_argument("--replay-delay", type=A.seconds(0.0, 600.0), default=8.0,
                   help="simulated s between a message and its replay (default 8)")
    p.add_argument("--period", type=A.seconds(0.01, 600.0), default=0.5,
                   help="simulated s between two volleys of forgeries (default 0.5)")
    p.add_argument("--seed", type=A.SEED, default=7)
    p.add_argument("--idle", type=A.seconds(0.0, 3600.0, lo_open=True), default=30.0,
                   help="wall s without a clock tick before giving up (default 30)")
    p.add_argument("--json", metavar="FILE", type=A.output_file())
    p.add_argument("--identity", metavar="NAME", type=A.IDENTITY,
                   help="a TLS team: the certificate to join with (e.g. robot-2, to try what the router's access "
                        "control lets a stolen robot certificate do)")
    p.set_defaults(func=cmd_intrude)


def add_dst(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("dst", parents=[parents.library],
                       help="deterministic simulation of the failover: seeded faults, the invariants checked "
                            "after every frame (docs/failover.md)")
    p.add_argument("--seed", type=A.SEED, help="replay this one seed, with its faults")
    p.add_argument("--seeds", type=A.integer("seeds", 1, 10**7), default=200,
                   help="seeds to run from --first (default 200; with --budget, at least these)")
    p.add_argument("--first", type=A.SEED, default=0, help="the first seed (default 0)")
    p.add_argument("--budget", type=A.seconds(0.0, 86400.0, lo_open=True), metavar="SECONDS",
                   help="run seeds for this long (wall time), at least --seeds of them")
    p.add_argument("--seconds", type=A.seconds(1.0, 600.0), default=8.0,
                   help="simulated seconds of faults per seed, before the quiet tail (default 8; the tests use "
                        "8, the replay hint of a failing test says which)")
    p.add_argument("--workers", type=A.integer("processes", 1, 64), default=1, help="processes (default 1)")
    p.set_defaults(func=cmd_dst)


