"""Experiment 2 under the SPL message budget (docs/domain.md: 1200 messages per team per 20-minute game): the same
seeded cbr games with and without ``--budget spl``, in process. Per row: team messages on the air (a broadcast
once; the retriever robot and its coordinator talk without the air), cases started and succeeded, passes and the
pass share, kicks to goal. Prints a table and, with ``--json``, one JSON object of the figures as the last line.
Target: the budgeted games within 1200 messages per 20 minutes, and still executing cases."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from casecoord.cases.library import load_library
from casecoord.config.field import FieldConfig
from casecoord.config.network import SPL, protocol_settings
from lab.sim.game import play

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=20.0)
    parser.add_argument("--seeds", type=int, default=3, help="games per setting (seeds 1..N)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    lib = load_library([ROOT / "cases"])
    messaging, coord = protocol_settings("reliable")
    rows = []
    for budget in (None, SPL):
        for seed in range(1, args.seeds + 1):
            r, _ = play(lib, FieldConfig(), "cbr", args.minutes, seed, messaging, coord=coord, budget=budget)
            total = sum(r.kicks.values())
            rows.append({"budget": "spl" if budget else "off", "seed": seed, "minutes": args.minutes,
                         "messages": r.messages["packets"],
                         "messages_per_20_min": round(r.messages["packets"] * 20 / args.minutes),
                         "cases": r.cases["started"], "succeeded": r.cases["succeeded"], "passes": r.kicks["pass"],
                         "pass_share": round(100 * r.kicks["pass"] / total, 1) if total else 0.0,
                         "to_goal": r.kicks_to_goal, "kicks": total})
    print(f"{'budget':<7} {'seed':>4} {'msgs/20min':>10} {'cases':>6} {'ok':>4} {'passes':>7} {'pass %':>7} "
          f"{'to goal':>7}")
    for r in rows:
        print(f"{r['budget']:<7} {r['seed']:>4} {r['messages_per_20_min']:>10} {r['cases']:>6} {r['succeeded']:>4} "
              f"{r['passes']:>7} {r['pass_share']:>6.1f}% {r['to_goal']:>7}")
    summary = {}
    for b in ("off", "spl"):
        sel = [r for r in rows if r["budget"] == b]
        summary[b] = {k: round(sum(r[k] for r in sel) / len(sel), 1)
                      for k in ("messages_per_20_min", "cases", "succeeded", "passes", "pass_share", "to_goal")}
        s = summary[b]
        print(f"{b:<7} {'mean':>4} {s['messages_per_20_min']:>10.0f} {s['cases']:>6.1f} {s['succeeded']:>4.0f} "
              f"{s['passes']:>7.1f} {s['pass_share']:>6.1f}% {s['to_goal']:>7.1f}")
    within = all(r["messages_per_20_min"] <= SPL.messages for r in rows if r["budget"] == "spl")
    working = all(r["succeeded"] > 0 for r in rows if r["budget"] == "spl")
    print(f"\ntarget: within {SPL.messages} messages per 20 minutes under the budget: {'PASS' if within else 'FAIL'}")
    print(f"target: cases still executed under the budget: {'PASS' if working else 'FAIL'}")
    if args.json:
        print(json.dumps({"rows": rows, "summary": summary, "targets": {"within_budget": within,
                                                                       "cases_executed": working}}))
    return 0 if within and working else 1


if __name__ == "__main__":
    sys.exit(main())
