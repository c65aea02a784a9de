"""``casecoord accel``: the compiled hot modules, built or reported."""

from __future__ import annotations

import argparse
from typing import Any

from casecoord import accel
from lab.cli.common import Parents


def cmd_accel(args: argparse.Namespace) -> int:
    if args.action == "build":
        return accel.build(args.force)
    fresh, why = accel.status()
    print(why)
    width = max(len(m) for m in accel.MODULES)
    for name, how in accel.modules():
        print(f"  {name:<{width}}  {how}")
    print(accel.WHY_PURE)
    return 0 if fresh else 1


def add_accel(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("accel", help="the lab's hot modules compiled with mypyc (build/accel): build them, or say "
                                     "which run compiled")
    p.add_argument("action", choices=("build", "status"),
                   help="build: compile them unless build/accel matches their sources (exit 1 when it cannot, and "
                        "the pure Python modules run); status: whether the build is in use and how each module "
                        "runs (exit 1 when it is not)")
    p.add_argument("--force", action="store_true", help="build: compile even when the build is up to date")
    p.set_defaults(func=cmd_accel)
