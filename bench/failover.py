"""Failover of the coordinator (docs/failover.md), measured over the real daemons and in process.

1. Over the daemons in lockstep (separate processes on Zenoh, a router on a unix socket; with root, every robot
   in a network namespace of its own so that partitions are real): a team of three robots with two coordinator
   candidates. ``n`` faults of each kind, ``kill`` (SIGKILL, restarted after 3 s), ``stop`` (SIGSTOP, woken
   after 3 s) and ``partition`` (its robot's namespace cut off the bridge for 3 s), done to the active
   coordinator at random moments (search, barriers, execution). For each, in the team's clock: the time from
   the fault to the new term's claim (takeover) and to its first case; the cases lost; over the run, false
   takeovers (a claim with no fault to explain it) and conflicts (the invariant checker over every daemon's
   event log).
2. The same in real time with the other CPU busy (a spinning process): false takeovers and takeovers in wall
   time.
3. Deterministic simulation testing: as many seeded fault schedules as fit in the time given (lab.verify.dst).
4. Experiment 1 with the coordinator killed mid-trial, in process: one candidate (today) against 2 and 3, the
   same seeded trials.

Targets: conflicts 0; takeover p99 <= 1.0 s; next case p50 <= 2.5 s; false takeovers 0 in lockstep and in real
time with the other core busy. ``--quick``: 5 faults of each kind (a few minutes); the default 30. Prints a
table and, with ``--json``, one JSON object of the figures as the last line.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from casecoord.cases.library import load_library
from casecoord.config.field import FieldConfig
from lab.verify.dst import run_seeds
from lab.verify.failover import KINDS, measure, trials_with_kill

ROOT = Path(__file__).resolve().parent.parent

TAKEOVER_P99, NEXT_CASE_P50 = 1.0, 2.5


def netns_ok() -> bool:
    return os.geteuid() == 0 and shutil.which("ip") is not None


def spin(stop: Any) -> None:
    while not stop.is_set():
        pass


def daemons(kinds: tuple[str, ...], n: int, seed: int, realtime: bool, netns: bool, busy: bool) -> dict[str, Any]:
    stop = multiprocessing.Event()
    hog = None
    if busy:
        hog = multiprocessing.Process(target=spin, args=(stop,), daemon=True)
        hog.start()
    try:
        with tempfile.TemporaryDirectory(prefix="cc-fo-") as d:
            def say(k: int, total: int, mark: Any) -> None:
                print(f"  fault {k}/{total}: {mark.kind} of the coordinator on robot {mark.host} "
                      f"(term {mark.term}, {mark.phase}) at t={mark.t:.2f} s", file=sys.stderr, flush=True)

            return asyncio.run(measure(Path(d), kinds, n, seed, realtime=realtime, netns=netns, progress=say))
    finally:
        stop.set()
        if hog is not None:
            hog.join(5)


def fmt(v: Any) -> str:
    return "-" if v is None else f"{v:.2f}" if isinstance(v, float) else str(v)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="5 faults of each kind (default 30)")
    p.add_argument("--n", type=int, help="faults of each kind")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--sim-seconds", type=float, help="wall seconds of deterministic simulation (default 300, "
                   "--quick 60)")
    p.add_argument("--trials", type=int, help="experiment-1 trials per setting (default 100, --quick 30)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object, last")
    a = p.parse_args()
    n = a.n or (5 if a.quick else 30)
    t0 = time.perf_counter()
    netns = netns_ok()
    kinds = KINDS if netns else ("kill", "stop")
    print(f"failover over the daemons, lockstep: {n} faults of each of {', '.join(kinds)}"
          f"{'' if netns else ' (partitions need root and ip: skipped)'}", file=sys.stderr)
    lock = daemons(kinds, n, a.seed, False, netns, False)
    n_rt = max(3, n // 3)
    print(f"failover over the daemons, real time, the other CPU busy: {n_rt} kills and stops", file=sys.stderr)
    rt = daemons(("kill", "stop"), n_rt, a.seed + 1, True, netns, True)
    config = FieldConfig()
    library = load_library((str(ROOT / "cases"),), config)
    budget = a.sim_seconds or (60.0 if a.quick else 300.0)
    print(f"deterministic simulation: {budget:.0f} s of seeds on 2 processes", file=sys.stderr)
    sims = run_seeds(library, config, first=a.seed * 1_000_000, budget_s=budget, workers=2)
    bad = [r for r in sims if not r.ok]
    trials = a.trials or (30 if a.quick else 100)
    print(f"experiment 1, the coordinator killed mid-trial: {trials} trials each", file=sys.stderr)
    exp1 = {str(c): trials_with_kill(library, config, trials, a.seed, c) for c in (1, 2, 3)}

    print(f"\n{'fault':<12}{'n':>4}{'takeover p50':>14}{'p99':>8}{'max':>8}{'next case p50':>15}{'p99':>8}"
          f"{'cases lost':>12}")
    for label, figs in (("lockstep", lock), ("real time", rt)):
        print(f"{label} (team clock: {'simulated' if label == 'lockstep' else 'wall'} s)")
        for kind, f in figs["faults"].items():
            if f["n"]:
                print(f"  {kind:<10}{f['n']:>4}{fmt(f['takeover_p50_s']):>14}{fmt(f['takeover_p99_s']):>8}"
                      f"{fmt(f['takeover_max_s']):>8}{fmt(f['next_case_p50_s']):>15}{fmt(f['next_case_p99_s']):>8}"
                      f"{f['cases_lost']:>12}")
        print(f"  false takeovers {figs['false_takeovers']}, conflicts {figs['conflicts']}, terms {figs['terms']}, "
              f"executions {figs['executions']}")
    print(f"deterministic simulation: {len(sims)} seeds, {sum(r.executions for r in sims)} executions, "
          f"{sum(r.terms for r in sims)} terms, {len(bad)} broke an invariant"
          + (f" (first: seed {bad[0].seed})" if bad else ""))
    print("experiment 1, coordinator killed mid-trial: candidates -> trials with a successful case after the kill")
    for c, e in exp1.items():
        print(f"  {c}: {e['succeeded_after']}/{e['killed']} ({100 * (e['success_after_kill'] or 0):.0f} %), "
              f"recovery p50 {fmt(e['recovery_p50_s'])} s, p90 {fmt(e['recovery_p90_s'])} s")
    faults = {k: {x: v for x, v in lock["faults"][k].items() if x != "phases"} for k in KINDS}
    p99 = [f["takeover_p99_s"] for f in faults.values() if f["n"] and f["takeover_p99_s"] is not None]
    p50 = [f["next_case_p50_s"] for f in faults.values() if f["n"] and f["next_case_p50_s"] is not None]
    out = {"faults": faults, "conflicts": lock["conflicts"] + rt["conflicts"] + len(bad),
           "false_takeovers": lock["false_takeovers"], "false_takeovers_realtime_busy": rt["false_takeovers"],
           "terms": lock["terms"], "sim_seeds": len(sims), "sim_failures": [r.seed for r in bad[:10]],
           "realtime": {k: {x: v for x, v in rt["faults"][k].items() if x != "phases"} for k in ("kill", "stop")},
           "experiment1_killed": exp1, "partitions": netns, "wall_s": round(time.perf_counter() - t0, 1)}
    out["ok"] = (out["conflicts"] == 0 and all(v <= TAKEOVER_P99 for v in p99) and
                 all(v <= NEXT_CASE_P50 for v in p50) and out["false_takeovers"] == 0 and
                 out["false_takeovers_realtime_busy"] == 0 and len(p99) == len(kinds))
    print(f"targets: conflicts 0, takeover p99 <= {TAKEOVER_P99} s, next case p50 <= {NEXT_CASE_P50} s, "
          f"no false takeover: {'met' if out['ok'] else 'NOT met'}")
    if a.json:
        print(json.dumps(out))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
