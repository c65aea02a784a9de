"""Running a team: ``up``, ``router``, ``status``, ``view`` and the scripted GameController ``gc``.

Each handler imports what it runs when it runs (the command group the user asked for), so that building the
parser, for ``--help`` and every other command, loads argparse alone.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from casecoord.config import args as A
from casecoord.config.args import UsageError
from lab.cli.common import (
    Parents,
)


def cmd_router(args: argparse.Namespace) -> int:
    from lab.launch.router import router

    if args.tls:
        missing = [n for n in ("ca.pem", "router.pem", "router.key", "acl.json5") if not (args.tls / n).is_file()]
        if missing:
            raise UsageError(f"--tls {args.tls}: no {', '.join(missing)} there; write them with "
                             f"`casecoord security init {args.tls}`")

    return router(tuple(args.listen or ["tcp/0.0.0.0:7447"]), Path(args.tls).resolve() if args.tls else None)


def cmd_up(args: argparse.Namespace) -> int:
    from lab.launch.up import up

    return up(args)


def cmd_status(args: argparse.Namespace) -> int:
    from lab.watch.status import status

    return status(args)


def cmd_view(args: argparse.Namespace) -> int:
    from lab.watch.view import view

    return view(args)


def cmd_gc(args: argparse.Namespace) -> int:
    from lab.launch.scripted_gc import main as gc_main

    return gc_main(args)


def add_router(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("router", help="a Zenoh router for robots on several hosts")
    p.add_argument("--listen", action="append", metavar="ENDPOINT", type=A.LISTEN,
                   help="e.g. tcp/0.0.0.0:7447 (repeatable; default tcp/0.0.0.0:7447)")
    p.add_argument("--tls", metavar="DIR", type=A.input_dir(),
                   help="mutual TLS and access control from `casecoord security init DIR`")
    p.set_defaults(func=cmd_router)


def add_up(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("up", help="start fieldsim, retrieverd and the robots as processes, with a live status")
    p.add_argument("--config", default="config/team.toml", type=A.input_file(),
                   help="the team config (default config/team.toml)")
    pace = p.add_mutually_exclusive_group()
    pace.add_argument("--lockstep", action="store_true", help="as fast as the processes allow")
    pace.add_argument("--realtime", action="store_true", help="paced by the wall clock (default from the config)")
    p.add_argument("--speed", type=A.SPEED, help="real-time mode: sim seconds per wall second")
    p.add_argument("--minutes", type=A.MINUTES, help="stop after this many simulated minutes")
    p.add_argument("--no-router", action="store_true",
                   help="do not run a router here (the config connects to one elsewhere)")
    p.add_argument("--no-fieldsim", action="store_true", help="a real field: no simulator")
    p.add_argument("--logs", default="out/logs", type=A.output_dir(),
                   help="the daemons' log files (default out/logs)")
    p.add_argument("--gamecontroller", metavar="HOST:PORT", type=A.HOST_PORT,
                   help="the robots follow the SPL GameController's packets on HOST:PORT (e.g. 0.0.0.0:3838; with "
                        "`casecoord gc` on this host, 127.0.0.1:3838)")
    p.set_defaults(func=cmd_up)


def add_status(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("status", help="what a running team does: the GameController's state, each robot's state, "
                                      "penalty and case")
    p.add_argument("--config", default="config/team.toml", type=A.input_file(),
                   help="the team config (default config/team.toml)")
    p.add_argument("--wait", default=3.0, type=A.seconds(0.5, 60.0),
                   help="seconds to wait for the robots' answers (default 3)")
    p.add_argument("--json", action="store_true", help="also print the status as one JSON object, last")
    p.set_defaults(func=cmd_status)


def add_view(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("view", help="the team's game live in Foxglove (a Foxglove WebSocket server)")
    p.add_argument("--config", default="config/team.toml", type=A.input_file(),
                   help="the team config (default config/team.toml)")
    p.add_argument("--host", default="127.0.0.1", type=A.HOST, help="address to serve on (default 127.0.0.1)")
    p.add_argument("--port", default=8765, type=A.integer("a TCP port", 0, 65535), help="port (default 8765)")
    p.add_argument("--queue", default=256, type=A.integer("messages", 4, 100_000),
                   help="messages queued for each Foxglove client at most; a client that reads slower loses the "
                        "oldest (default 256)")
    p.set_defaults(func=cmd_view)


def add_gc(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("gc", help="a scripted SPL GameController: its packets to an address, following a timeline "
                                  "file, and the robots' return packets")
    p.add_argument("timeline", nargs="?", type=A.input_file(),
                   help="the timeline (TOML: teams, then events in time order)")
    p.add_argument("--referee", action="store_true",
                   help="instead of a timeline, follow fieldsim's referee over the team's keys: kick-offs after "
                        "goals, set plays after outs (docs/gamecontroller.md)")
    p.add_argument("--config", default="config/team.toml", type=A.input_file(),
                   help="with --referee: the team config (default config/team.toml)")
    p.add_argument("--to", type=A.HOST_PORT, default="127.0.0.1:3838",
                   help="where the packets go, HOST:PORT (default 127.0.0.1:3838; 255.255.255.255:3838 broadcasts)")
    p.add_argument("--returns", type=A.integer("a UDP port", 0, 65535), default=3939,
                   help="the UDP port the robots' return packets come to (default 3939; 0: do not listen)")
    p.add_argument("--bind", type=A.HOST, default="0.0.0.0", help="the address to listen on (default 0.0.0.0)")
    p.add_argument("--speed", type=A.SPEED, default=1.0, help="timeline seconds per wall second (default 1)")
    p.add_argument("--verbose", action="store_true", help="print every return packet, not only the first of each")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object, last")
    p.set_defaults(func=cmd_gc)


