"""Cost against team size (2, 3, 4, 5 and 7 robots, an SPL team): retrieval, the in-process game, the daemons.

One run measures every size side by side, so the 2-robot figures (the paper's team) are the baseline of the
same machine at the same moment:

1. Retrieval: the shipped library, ``--queries`` random situations per size (bench/retrieval.py's queries and
   timing: each query keeps its fastest of ``--repeat`` passes), median and p99 per query.
2. The in-process game: a ``--minutes`` game of the case-based team (seed ``--seed``, no opponents unless
   ``--opponents``), wall time and real-time factor; ``--repeat`` games per size interleaved over the sizes (the
   same seeded game each time), the median by real-time factor. Whether the hot modules ran compiled
   (casecoord.accel) is in the output.
3. The daemons in lockstep: fieldsim, retrieverd and one robotd per robot as processes over Zenoh, a
   ``--daemon-minutes`` game, ``--repeat`` games per size interleaved over the sizes, the median game by frames
   per second. Each daemon's CPU per frame (user + system time spent in the game, from /proc, divided by the
   frames) and its peak RSS (VmHWM).

Prints the table and, with ``--json``, one JSON object of the figures as the last line. Targets (issue 19):
retrieval with 7 robots <= 200 us median; a 60-minute 7-robot game in process >= 200x real time (median of 3);
the 7-robot daemons >= 20x real time (median of 3); <= 80 MB RSS per daemon. The 10,000-case figure with 7 robots is
bench/retrieval.py's.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from bench.daemons import lockstep, median_run, middle
from bench.retrieval import queries, stats, timed
from casecoord import accel
from casecoord.cases.library import load_library
from casecoord.config.field import FieldConfig
from casecoord.retrieval.vector import Retriever
from fieldsim.field import LINEUP
from lab.sim.game import play

ROOT = Path(__file__).resolve().parent.parent

SIZES = (2, 3, 4, 5, 7)
TARGETS = {"retrieval_7_median_us": 200.0, "inproc_7_realtime": 200.0, "daemons_7_realtime": 20.0,
           "rss_mb": 80.0}


def sizes_arg(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(sorted({int(s) for s in text.split(",") if s.strip()}))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: team sizes separated by commas, e.g. 2,3,4,5,7") from None
    if not sizes or sizes[0] < 1 or sizes[-1] > len(LINEUP):
        raise argparse.ArgumentTypeError(f"{text!r}: team sizes from 1 to {len(LINEUP)}")
    return sizes


def retrieval_row(lib: Any, robots: int, n: int, seed: int, repeat: int) -> dict[str, Any]:
    retriever = Retriever(lib)
    qs = queries(n, robots, seed)
    retriever.retrieve(qs[0], top=10)  # warm the permutation cache
    times, _ = timed(lambda q: retriever.retrieve(q, top=10), qs, repeat)
    s = stats(times)
    return {"median_us": round(s["median_us"], 1), "p99_us": round(s["p99_us"], 1), "queries": len(qs)}


def inproc_row(lib: Any, robots: int, minutes: float, seed: int, opponents: int) -> dict[str, Any]:
    gc.collect()
    t0 = time.perf_counter()
    result, _ = play(lib, FieldConfig(), "cbr", minutes, seed, robots=robots, opponents=opponents)
    wall = time.perf_counter() - t0
    return {"minutes": minutes, "wall_s": round(wall, 2), "realtime_factor": round(minutes * 60 / wall, 1),
            "cases": result.cases["started"], "kicks": sum(result.kicks.values())}


def daemons_row(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """bench/daemons.py's median game, with every game's factor and the CPU per frame summed up."""
    mid = median_run(runs)
    robots = [v for n, v in mid["cpu_us_per_frame"].items() if n.startswith("robotd.")]
    return {**mid, "runs_realtime_factor": [r["realtime_factor"] for r in runs],
            "cpu_us_per_frame_total": sum(mid["cpu_us_per_frame"].values()),
            "cpu_us_per_frame_robotd_median": statistics.median(robots) if robots else None,
            "peak_rss_mb_max": max(mid["peak_rss_mb"].values())}


def print_table(sizes: tuple[int, ...], out: dict[str, Any]) -> None:
    ret, inp, dae = out["retrieval"], out["inproc"], out["daemons"]
    base = str(sizes[0])
    print(f"\n{'robots':>6}  {'retrieval median':>16} {'p99':>9} {'x':>5}   {'in process':>10} {'x real':>7} {'x':>5}"
          f"   {'daemons':>8} {'x real':>7} {'x':>5} {'CPU/frame':>10} {'fieldsim':>9} {'retriever':>9}"
          f" {'robotd':>7} {'RSS max':>8}")
    for n in sizes:
        k = str(n)
        r, i, d = ret.get(k), inp.get(k), dae.get(k)
        line = f"{n:>6}  "
        line += (f"{r['median_us']:>13.1f} µs {r['p99_us']:>6.1f} µs {r['median_us'] / ret[base]['median_us']:>5.2f}"
                 if r else f"{'-':>16} {'-':>9} {'-':>5}")
        line += (f"   {i['wall_s']:>9.1f}s {i['realtime_factor']:>6.0f}x "
                 f"{inp[base]['realtime_factor'] / i['realtime_factor']:>5.2f}"
                 if i else f"   {'-':>10} {'-':>7} {'-':>5}")
        if d:
            c = d["cpu_us_per_frame"]
            line += (f"   {d['frames_per_s']:>5.0f}/s {d['realtime_factor']:>6.1f}x "
                     f"{dae[base]['realtime_factor'] / d['realtime_factor']:>5.2f} "
                     f"{d['cpu_us_per_frame_total']:>7} µs {c.get('fieldsim', 0):>6} µs {c.get('retrieverd', 0):>6} µs"
                     f" {d['cpu_us_per_frame_robotd_median']:>4.0f} µs {d['peak_rss_mb_max']:>5.1f} MB")
        print(line)
    print(f"\nx: the cost against {base} robots (time per query, per simulated second). CPU/frame: all daemons "
          "together, then fieldsim, retrieverd and the median robotd, in the median game.")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=sizes_arg, default=SIZES, help="team sizes (default 2,3,4,5,7)")
    parser.add_argument("--minutes", type=float, default=60.0, help="the in-process game's minutes (default 60)")
    parser.add_argument("--daemon-minutes", type=float, default=2.0, help="the daemons' game (default 2)")
    parser.add_argument("--repeat", type=int, default=3, help="daemon games per size, and retrieval passes")
    parser.add_argument("--queries", type=int, default=2000, help="retrieval queries per size")
    parser.add_argument("--opponents", type=int, default=0, help="opponents in the in-process game (default 0)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--no-daemons", action="store_true", help="leave out the daemons (no processes)")
    parser.add_argument("--quick", action="store_true", help="5-minute and 0.5-minute games, 1 repeat, 200 queries")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object, last line")
    args = parser.parse_args(argv)
    if args.quick:
        args.minutes, args.daemon_minutes, args.repeat, args.queries = 5.0, 0.5, 1, 200
    for name in ("minutes", "daemon_minutes"):
        if not 0 < getattr(args, name) <= 600:
            parser.error(f"--{name.replace('_', '-')}: from more than 0 to 600 minutes")
    if args.repeat < 1 or args.queries < 1 or not 0 <= args.opponents <= 7:
        parser.error("--repeat and --queries: at least 1; --opponents: 0 to 7")
    sizes = args.sizes
    lib = load_library([ROOT / "cases"])
    compiled, why = accel.status()  # whether the hot modules run compiled, in process and in the daemons
    out: dict[str, Any] = {"sizes": list(sizes), "compiled": compiled, "accel": why, "retrieval": {}, "inproc": {},
                           "daemons": {}}
    for n in sizes:
        out["retrieval"][str(n)] = retrieval_row(lib, n, args.queries, args.seed, args.repeat)
        print(f"  retrieval, {n} robots: {out['retrieval'][str(n)]['median_us']} µs", file=sys.stderr)
    games: dict[int, list[dict[str, Any]]] = {n: [] for n in sizes}
    for rep in range(args.repeat):  # interleaved, as the daemons' games are
        for n in sizes:
            games[n].append(inproc_row(lib, n, args.minutes, args.seed, args.opponents))
            print(f"  in process, {n} robots, game {rep + 1}/{args.repeat}: {games[n][-1]['realtime_factor']}x",
                  file=sys.stderr)
    for n in sizes:
        out["inproc"][str(n)] = {**middle(games[n], "realtime_factor"),
                                 "runs_realtime_factor": [g["realtime_factor"] for g in games[n]]}
    if not args.no_daemons:
        runs: dict[int, list[dict[str, Any]]] = {n: [] for n in sizes}
        for rep in range(args.repeat):  # interleaved: the machine's drift falls on every size alike
            for n in sizes:
                runs[n].append(lockstep(args.daemon_minutes, robots=n, seed=args.seed))
                print(f"  daemons, {n} robots, game {rep + 1}/{args.repeat}: {runs[n][-1]['realtime_factor']}x",
                      file=sys.stderr)
        out["daemons"] = {str(n): daemons_row(runs[n]) for n in sizes}
    print(f"in process: {args.minutes:g}-minute games of the case-based team, seed {args.seed}, "
          f"{args.opponents} opponents, median of {args.repeat}; daemons: {args.daemon_minutes:g}-minute lockstep "
          f"games, median of {args.repeat}; retrieval: the shipped library, {args.queries} queries; hot modules: {why}")
    print_table(sizes, out)
    targets: dict[str, bool] = {}
    if "7" in out["retrieval"]:
        targets["retrieval_7_le_200us"] = out["retrieval"]["7"]["median_us"] <= TARGETS["retrieval_7_median_us"]
    if "7" in out["inproc"] and args.minutes >= 60:
        targets["inproc_7_60min_ge_200x"] = out["inproc"]["7"]["realtime_factor"] >= TARGETS["inproc_7_realtime"]
    if "7" in out["daemons"]:
        targets["daemons_7_ge_20x"] = out["daemons"]["7"]["realtime_factor"] >= TARGETS["daemons_7_realtime"]
    if out["daemons"]:
        targets["rss_le_80mb"] = all(d["peak_rss_mb_max"] <= TARGETS["rss_mb"] for d in out["daemons"].values())
    out["targets"] = targets
    print("\ntargets: " + (", ".join(f"{k} {'PASS' if v else 'FAIL'}" for k, v in targets.items())
                           or "none judged (a 7-robot team and a 60-minute in-process game judge them)"))
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
