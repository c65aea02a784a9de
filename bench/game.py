"""Experiment 2's speed: wall time and real-time factor of a 60-minute 2-robot game in each mode, in-process.

Each mode runs ``--repeat`` times (the same seeded game, so the same kicks); the table gives the median and the
best run, and the target is judged on the median, which a busy machine's slow outliers do not decide. Prints a
table and, with ``--json``, one JSON object of the figures as the last line. Target: >= 500x real time.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
from pathlib import Path

from casecoord import accel
from casecoord.cases.library import load_library
from casecoord.config.field import FieldConfig
from lab.sim.game import play

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=3, help="runs per mode (default 3)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    lib = load_library([ROOT / "cases"])
    rows = []
    for mode in ("cbr", "implicit"):
        walls, kicks = [], set()
        for _ in range(max(1, args.repeat)):
            gc.collect()
            result, _ = play(lib, FieldConfig(), mode, args.minutes, args.seed)
            walls.append(result.wall_s)
            kicks.add((sum(result.kicks.values()), result.cases["started"]))
        if len(kicks) != 1:
            raise SystemExit(f"{mode}: the same seed gave different games: {sorted(kicks)}")
        (n_kicks, n_cases), = kicks
        wall = statistics.median(walls)
        rows.append({"mode": mode, "minutes": args.minutes, "runs": len(walls), "wall_s": round(wall, 3),
                     "wall_s_runs": [round(w, 3) for w in walls],
                     "realtime_factor": round(args.minutes * 60 / wall, 1),
                     "realtime_factor_best": round(args.minutes * 60 / min(walls), 1),
                     "kicks": n_kicks, "cases": n_cases})
    print(f"{'mode':<10} {'minutes':>8} {'runs':>5} {'median wall':>12} {'x real time':>12} {'best':>7} "
          f"{'kicks':>6} {'cases':>6}")
    for r in rows:
        print(f"{r['mode']:<10} {r['minutes']:>8g} {r['runs']:>5} {r['wall_s']:>11.2f}s {r['realtime_factor']:>11.0f}x "
              f"{r['realtime_factor_best']:>6.0f}x {r['kicks']:>6} {r['cases']:>6}")
    ok = all(r["realtime_factor"] >= 500 for r in rows)
    compiled, why = accel.status()
    print(f"\nhot modules: {why}")
    print(f"target: >= 500x real time in each mode (median of the runs): {'PASS' if ok else 'FAIL'}")
    if args.json:
        print(json.dumps({"rows": rows, "compiled": compiled, "targets": {"realtime_factor_ge_500": ok}}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
