"""Retrieval speed: the vectorised retriever against the plain-Python reference and against cbrkit.

Prints a table of median and p99 time per query and, with ``--json``, one JSON object of the figures as the
last line. cbrkit (0.14.2) is not a project dependency: ``make bench`` runs this in ``.venv-bench``, which has
it; elsewhere its rows are skipped with a note.

Every implementation answers the same seeded queries (a ball anywhere on the field, the robots scattered
around it) and the top-1 answers are compared: the reference must agree on the whole ranking, cbrkit on the
first case.
"""

from __future__ import annotations

import argparse
import gc
import itertools
import json
import math
import random
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from casecoord.cases.library import Library, load_library
from casecoord.cases.synthetic import synthetic_library
from casecoord.retrieval.common import Query
from casecoord.retrieval.reference import retrieve as reference_retrieve
from casecoord.retrieval.vector import Retriever

ROOT = Path(__file__).resolve().parent.parent

try:
    import cbrkit  # type: ignore[import-not-found]
except ImportError:  # pragma: no cover - depends on the environment
    cbrkit = None


TEAM_SIZES = (2, 3, 4, 5, 7)


def queries(n: int, robots: int, seed: int) -> list[Query]:
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        bx, by = rng.uniform(-2600, 2600), rng.uniform(-1700, 1700)
        rs = [(f"r{i}", bx + rng.gauss(0, 900), by + rng.gauss(0, 900), rng.uniform(-180, 180))
              for i in range(robots)]
        out.append(Query.make((bx, by), rs))
    return out


def timed(fn: Callable[[Query], Any], qs: list[Query], repeat: int = 1) -> tuple[list[float], list[Any]]:
    """Time every query; with ``repeat`` > 1 each query's time is its fastest of that many passes (as
    ``timeit`` does), which keeps other tenants of a shared machine out of the figures."""
    times = [math.inf] * len(qs)
    answers: list[Any] = []
    gc.collect()
    gc.disable()  # as timeit does: no collector pauses inside the timed calls
    try:
        _passes(fn, qs, repeat, times, answers)
    finally:
        gc.enable()
    return times, answers


def _passes(fn: Callable[[Query], Any], qs: list[Query], repeat: int, times: list[float], answers: list) -> None:
    for r in range(repeat):
        for i, q in enumerate(qs):
            t0 = time.perf_counter()
            answer = fn(q)
            times[i] = min(times[i], time.perf_counter() - t0)
            if r == 0:
                answers.append(answer)


def stats(times: list[float]) -> dict[str, float]:
    ts = sorted(times)
    return {
        "median_us": statistics.median(ts) * 1e6,
        "p99_us": ts[min(len(ts) - 1, math.ceil(0.99 * len(ts)) - 1)] * 1e6,
        "queries": len(ts),
    }


# --- the same ranking with cbrkit -------------------------------------------------------------------------


def cbrkit_casebase(lib: Library) -> dict[str, dict[str, Any]]:
    return {
        e.id: {
            "ball": (e.case.problem.ball.x, e.case.problem.ball.y),
            "tau": (e.case.scope.ball.tau_x, e.case.scope.ball.tau_y),
            "roles": [(e.case.problem.teammates[r].x, e.case.problem.teammates[r].y) for r in e.case.roles],
            "opponents": len(e.case.problem.opponents),
        }
        for e in lib.entries
    }


def cbrkit_retriever(lib: Library) -> Callable[[dict, dict], Any]:
    """Ball similarity with the case scope, least-cost robot-to-role assignment and the cost threshold, as one
    cbrkit similarity; the score orders by team size, then cost, then similarity, like our ranking."""
    cfg = lib.retrieval
    hl, hw = lib.config.field.half_length, lib.config.field.half_width

    def similarity(case: dict, query: dict) -> float:
        robots = query["robots"]
        n = len(case["roles"])
        if n > len(robots) or case["opponents"]:
            return 0.0
        (bx, by), (cx, cy), (tx, ty) = query["ball"], case["ball"], case["tau"]
        u, v = (bx - cx) / tx, (by - cy) / ty
        q = u * u + v * v
        if not q < 1.0:
            return 0.0
        ox, oy = bx - cx, by - cy
        pts = [(min(max(x + ox, -hl), hl), min(max(y + oy, -hw), hw)) for x, y in case["roles"]]
        best = math.inf
        for perm in itertools.permutations(range(len(robots)), n):
            cost = 0.0
            for (px, py), j in zip(pts, perm, strict=True):
                rx, ry = robots[j]
                d = math.sqrt((px - rx) * (px - rx) + (py - ry) * (py - ry))
                cost = cost + d if cfg.cost == "total" else max(cost, d)
            best = min(best, cost)
        if not best <= cfg.max_cost:
            return 0.0
        return n * 1e5 + (1e4 - best) + 1e-3 * math.exp(-q)

    retriever = cbrkit.retrieval.build(similarity, limit=10, min_similarity=1e-9)
    casebase = cbrkit_casebase(lib)

    def run(query: Query) -> list[str]:
        q = {"ball": query.ball, "robots": [(r.x, r.y) for r in query.robots]}
        return cbrkit.retrieval.apply(casebase, q, retriever).ranking

    return run


# --- the benchmark ----------------------------------------------------------------------------------------


def bench_library(name: str, lib: Library, robots: int, n_queries: int, ref_queries: int, cbr_queries: int,
                  seed: int, repeat: int) -> dict[str, Any]:
    t0 = time.perf_counter()
    retriever = Retriever(lib)
    build_s = time.perf_counter() - t0
    qs = queries(n_queries, robots, seed)
    retriever.retrieve(qs[0], top=10)  # warm the permutation cache
    vec_t, vec_a = timed(lambda q: retriever.retrieve(q, top=10), qs, repeat)
    row: dict[str, Any] = {"library": name, "cases": len(lib), "robots": robots, "build_s": build_s,
                           "vector": stats(vec_t)}
    row["matched_share"] = sum(bool(a) for a in vec_a) / len(vec_a)

    ref_t, ref_a = timed(lambda q: reference_retrieve(lib, q, top=10), qs[:ref_queries], repeat)
    row["reference"] = stats(ref_t)
    row["reference"]["agree"] = sum(a == b for a, b in zip(vec_a, ref_a, strict=False))
    row["speedup_vs_reference"] = row["reference"]["median_us"] / row["vector"]["median_us"]

    if cbrkit is not None and cbr_queries:
        run = cbrkit_retriever(lib)
        cbr_t, cbr_a = timed(run, qs[:cbr_queries], repeat)
        row["cbrkit"] = stats(cbr_t)
        row["cbrkit"]["agree"] = sum(
            (a[0].case_id if a else None) == (b[0] if b else None) for a, b in zip(vec_a, cbr_a, strict=False)
        )
        row["speedup_vs_cbrkit"] = row["cbrkit"]["median_us"] / row["vector"]["median_us"]
    return row


def fmt_us(us: float) -> str:
    return f"{us:,.1f} µs" if us < 1000 else f"{us / 1000:,.2f} ms"


def print_table(rows: list[dict[str, Any]]) -> None:
    head = (f"{'library':<20} {'cases':>7} {'robots':>6}  {'impl':<10} {'queries':>7} {'median':>11} {'p99':>11} "
            f"{'vs vector':>10}  {'agree':>9}")
    print(head)
    print("-" * len(head))
    for r in rows:
        for impl in ("vector", "reference", "cbrkit"):
            if impl not in r:
                continue
            s = r[impl]
            ratio = "" if impl == "vector" else f"{s['median_us'] / r['vector']['median_us']:,.0f}x slower"
            agree = "" if impl == "vector" else f"{s['agree']}/{s['queries']}"
            print(f"{r['library']:<20} {r['cases']:>7} {r['robots']:>6}  {impl:<10} {s['queries']:>7} "
                  f"{fmt_us(s['median_us']):>11} {fmt_us(s['p99_us']):>11} {ratio:>10}  {agree:>9}")
        print(f"{'':<20} {'':>7} {'':>6}  queries with a candidate: {r['matched_share']:.0%}, "
              f"arrays built in {r['build_s']:.2f} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object, last line")
    parser.add_argument("--quick", action="store_true", help="small sizes and few queries (a smoke run)")
    parser.add_argument("--queries", type=int, default=2000, help="queries per library (vectorised)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=3,
                        help="passes over the queries for every implementation; each query keeps its fastest")
    args = parser.parse_args(argv)

    sizes = [1000] if args.quick else [1000, 10_000, 100_000]
    n = 100 if args.quick else args.queries
    rows = []
    shipped = load_library([ROOT / "cases"])
    rows.append(bench_library("shipped", shipped, 2, n, n, n // 4, args.seed, args.repeat))
    for robots in TEAM_SIZES[1:]:  # the team-size curve: more robots than the cases have roles
        rows.append(bench_library("shipped", shipped, robots, n, max(10, n // robots), 0, args.seed, args.repeat))
        print(f"  measured the shipped library x {robots} robots", file=sys.stderr)
    for robots in (2, 4):
        for size in sizes:
            lib = synthetic_library(size, roles=robots, seed=size + robots)
            ref_q = max(10, min(n, 1_000_000 // (size * robots)))
            cbr_q = max(5, min(n // 4, 400_000 // (size * robots)))
            rows.append(bench_library(f"synthetic {robots}-robot", lib, robots, n, ref_q, cbr_q, args.seed,
                                      args.repeat))
            print(f"  measured {size} cases x {robots} robots", file=sys.stderr)
    ten_k_size = 1000 if args.quick else 10_000
    mixed = synthetic_library(ten_k_size, roles=(1, 2, 3, 4), seed=ten_k_size + 7)
    rows.append(bench_library("synthetic 1-4 roles", mixed, 7, n, max(5, n // 40), 0, args.seed, args.repeat))
    print(f"  measured {ten_k_size} cases of 1-4 roles x 7 robots", file=sys.stderr)

    print_table(rows)
    if cbrkit is None:
        print("\ncbrkit is not installed here: run `make bench` for the comparison (it installs cbrkit==0.14.2 in "
              ".venv-bench).")

    def find(lib: str, cases: int | None = None, robots: int = 2) -> dict[str, Any] | None:
        return next((r for r in rows if r["library"].startswith(lib) and r["robots"] == robots
                     and (cases is None or r["cases"] == cases)), None)

    targets: dict[str, Any] = {"shipped_median_le_50us": rows[0]["vector"]["median_us"] <= 50}
    seven = find("shipped", robots=7)
    targets["shipped_7robots_median_le_200us"] = seven is not None and seven["vector"]["median_us"] <= 200
    seven_10k = find("synthetic 1-4 roles", 10_000, robots=7)
    if seven_10k:
        targets["synthetic_10k_7robots_median_le_5ms"] = seven_10k["vector"]["median_us"] <= 5000
    curve = {str(r["robots"]): round(r["vector"]["median_us"], 1) for r in rows if r["library"] == "shipped"}
    print("\nteam size -> median per query, shipped library: " + ", ".join(
        f"{k} robots {fmt_us(v)}" for k, v in curve.items()))
    ten_k = find("synthetic", 10_000)
    if ten_k:
        targets["synthetic_10k_2robots_median_le_2ms"] = ten_k["vector"]["median_us"] <= 2000
        if "cbrkit" in ten_k:
            targets["cbrkit_10k_speedup_ge_50x"] = ten_k["speedup_vs_cbrkit"] >= 50
    top1 = all(r.get("cbrkit", {"agree": 0, "queries": 0})["agree"] == r.get("cbrkit", {"queries": 0})["queries"]
               for r in rows) and all(r["reference"]["agree"] == r["reference"]["queries"] for r in rows)
    targets["answers_agree"] = top1
    print("\ntargets: " + ", ".join(f"{k} {'PASS' if v else 'FAIL'}" for k, v in targets.items()))
    if args.json:
        print(json.dumps({"rows": rows, "targets": targets, "team_size_us": curve, "cbrkit": cbrkit is not None}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
