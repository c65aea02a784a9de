"""Experiment 2's speed: wall time and real-time factor of a 60-minute 2-robot game in each mode, in-process.

Prints a table and, with ``--json``, one JSON object of the figures as the last line. Target: >= 500x real time.
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from casecoord.cases import load_library  # noqa: E402
from casecoord.config import FieldConfig  # noqa: E402
from lab.game import play  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    lib = load_library([ROOT / "cases"])
    rows = []
    for mode in ("cbr", "implicit"):
        gc.collect()
        result, _ = play(lib, FieldConfig(), mode, args.minutes, args.seed)
        rows.append({"mode": mode, "minutes": args.minutes, "wall_s": result.wall_s,
                     "realtime_factor": args.minutes * 60 / result.wall_s, "kicks": sum(result.kicks.values()),
                     "cases": result.cases["started"]})
    print(f"{'mode':<10} {'minutes':>8} {'wall':>9} {'x real time':>12} {'kicks':>6} {'cases':>6}")
    for r in rows:
        print(f"{r['mode']:<10} {r['minutes']:>8g} {r['wall_s']:>8.2f}s {r['realtime_factor']:>11.0f}x "
              f"{r['kicks']:>6} {r['cases']:>6}")
    ok = all(r["realtime_factor"] >= 500 for r in rows)
    print(f"\ntarget: >= 500x real time in each mode: {'PASS' if ok else 'FAIL'}")
    if args.json:
        print(json.dumps({"rows": rows, "targets": {"realtime_factor_ge_500": ok}}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
