"""``casecoord accel``: the compiled hot modules, built or reported.

Each handler imports what it runs when it runs (the command group the user asked for), so that building the
parser, for ``--help`` and every other command, loads argparse alone.
"""

from __future__ import annotations

import argparse
from typing import Any

from lab.cli.common import (
    Parents,
)


def cmd_accel(args: argparse.Namespace) -> int:
    from casecoord import accel

    if args.action == "build":
        return accel.build(args.force)
    fresh, why = accel.status()
    print(why)
    return 0 if fresh else 1


def add_accel(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("accel", help="the lab's hot modules compiled with mypyc (build/accel): build them, or say "
                                     "whether they are in use")
    p.add_argument("action", choices=("build", "status"),
                   help="build: compile them unless build/accel matches their sources (exit 1 when it cannot, and "
                        "the pure Python modules run); status: whether they are in use and why (exit 1 when not)")
    p.add_argument("--force", action="store_true", help="build: compile even when the build is up to date")
    p.set_defaults(func=cmd_accel)


