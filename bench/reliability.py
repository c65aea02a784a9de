"""Experiment 1 under message loss: the reliable protocol's trials at 0-50 % loss, independent and bursty, on
both engines (the same seeded trials as ``casecoord trials --protocol reliable --loss P`` / ``--burst ...``).

Bursty loss is a Gilbert-Elliott chain per link with the same average loss: the bad state loses every frame and
lasts ``--burst-length`` frames on average, so ``P(good->bad) = p * leave / (1 - p)`` with ``leave = 1 / length``.

Per row: success, failures by reason, robots agreeing on the outcome, trials that ended stuck, messages per
execution (transmissions, one per receiver), the trial length (simulated seconds until every robot is back in
WAIT_INFO) and the settle time (from the coordinator's outcome until every robot is back in WAIT_INFO).

Targets: at <= 30 % loss, network failures <= 1 %; at every rate every execution ends consistently: all robots
agree on the outcome, none is stuck, and all are back in WAIT_INFO within ``SETTLE_BOUND`` s of the outcome.
Prints a table and, with ``--json``, one JSON object of the figures as the last line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from casecoord.cases.library import load_library
from casecoord.config.field import FieldConfig
from casecoord.config.network import ChannelConfig, protocol_settings
from lab.launch.daemon_runs import run_trials_zenoh
from lab.sim import sweep as S
from lab.sim.trials import OUTCOMES

ROOT = Path(__file__).resolve().parent.parent

RATES = (0.0, 0.05, 0.10, 0.20, 0.30, 0.50)
# A robot that hears nothing more waits end_wait (8 s) after its last action; the coordinator re-announces the
# end every status_period, so in practice the robots are back within a few retransmissions.
SETTLE_BOUND = 10.0


def channel(kind: str, p: float, length: float) -> ChannelConfig:
    return ChannelConfig.with_loss(p, 0.0 if kind == "independent" else length)


def row(engine: str, kind: str, p: float, j: dict, wall: float) -> dict:
    n = j["trials"]
    share = {k: round(100 * (j["succeeded"] if k == "success" else j["failed"][k]) / n, 2) for k in OUTCOMES}
    tm = j["timing"]
    settle_max = tm.get("settle_max", float("inf"))
    return {"engine": engine, "kind": kind, "loss": p, "trials": n, **share,
            "agree": j["agreement"], "stuck": j["stuck"],
            "messages_per_execution": round(j["messages"].get("sent", 0) / n, 1),
            "dropped_per_execution": round(j["messages"].get("dropped", 0) / n, 1),
            "seconds_mean": tm.get("seconds_mean"), "seconds_p95": tm.get("seconds_p95"),
            "settle_p95": tm.get("settle_p95"), "settle_max": tm.get("settle_max"), "wall_s": round(wall, 1),
            **({"seed": j["seed"]} if "seed" in j else {}),
            "consistent": j["agreement"] == n and j["stuck"] == 0 and settle_max <= SETTLE_BOUND}


def inproc_rows(args: argparse.Namespace, rates: list[float], kinds: list[str], walls: dict[int, float]
                ) -> list[dict]:
    """The in-process rows as one casecoord sweep (lab.sim.sweep) on ``--workers`` processes, then again on one to
    state both wall times; the rows must be the same."""
    grids = [(kind, {"loss": [p for p in rates if kind == "independent" or p > 0],
                     "burst": [0.0 if kind == "independent" else args.burst_length], "protocol": ["reliable"]})
             for kind in kinds]
    got: dict[int, list[tuple[str, dict]]] = {}
    for workers in dict.fromkeys((args.workers, 1)):
        t0 = time.perf_counter()
        got[workers] = [(kind, r) for kind, grid in grids if grid["loss"]
                        for r in S.run("trials", grid, args.n, args.seed, workers=workers)["rows"]]
        walls[workers] = time.perf_counter() - t0
        print(f"  inproc: {len(got[workers])} rows on {workers} worker(s) in {walls[workers]:.1f} s", file=sys.stderr,
              flush=True)
    first, *others = got.values()

    def same(rows: list[tuple[str, dict]]) -> list:
        return [(k, {f: v for f, v in r.items() if f != "cell_s"}) for k, r in rows]

    if any(same(o) != same(first) for o in others):
        raise SystemExit("bench/reliability.py: the in-process rows differ between 1 and more workers")
    return [row("inproc", kind, r["loss"], r, r["cell_s"]) for kind, r in first]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=210, help="trials per row, in-process engine (default 210)")
    parser.add_argument("--zenoh-n", type=int, default=42, help="trials per row over the daemons (default 42)")
    parser.add_argument("--engines", default="inproc,zenoh", help="comma-separated: inproc, zenoh")
    parser.add_argument("--rates", default=",".join(f"{r:g}" for r in RATES), help="loss rates, comma-separated")
    parser.add_argument("--kinds", default="independent,bursty")
    parser.add_argument("--burst-length", type=float, default=4.0, help="mean frames per loss burst (default 4)")
    parser.add_argument("--seed", type=int, default=1, help="the base seed (each in-process row's: casecoord sweep's)")
    parser.add_argument("--workers", type=int, default=2,
                        help="processes for the in-process rows (casecoord sweep; default 2); they also run on one "
                             "worker, to state both wall times and check the rows agree")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    engines = [e for e in args.engines.split(",") if e]
    if unknown := set(engines) - {"inproc", "zenoh"}:
        parser.error(f"unknown engine(s): {', '.join(sorted(unknown))}")
    rates = [float(r) for r in args.rates.split(",") if r]
    kinds = [k for k in args.kinds.split(",") if k]
    if unknown := set(kinds) - {"independent", "bursty"}:
        parser.error(f"unknown kind(s): {', '.join(sorted(unknown))}")

    lib = load_library([ROOT / "cases"])
    config = FieldConfig()
    messaging, coord = protocol_settings("reliable")
    rows = []
    sweep_wall: dict[int, float] = {}
    for engine in engines:
        if engine == "inproc":
            rows += inproc_rows(args, rates, kinds, sweep_wall)
            continue
        for kind in kinds:
            for p in rates:
                if kind == "bursty" and p == 0:
                    continue  # the same as independent 0 %
                ch = channel(kind, p, args.burst_length)
                t0 = time.perf_counter()

                report = run_trials_zenoh(lib, config, args.zenoh_n, messaging, ch, args.seed, coord)
                rows.append(row(engine, kind, p, report.as_json(), time.perf_counter() - t0))
                print(f"  {engine} {kind} {p:.0%}: done in {rows[-1]['wall_s']} s", file=sys.stderr, flush=True)

    head = (f"{'engine':<7} {'loss':<12} {'n':>4} {'success':>8} {'timeout':>8} {'network':>8} {'lost':>6} "
            f"{'agree':>6} {'stuck':>5} {'msgs/ex':>8} {'len s':>6} {'p95 s':>6} {'settle max':>10}")
    print(head)
    print("-" * len(head))
    for r in rows:
        settle = "-" if r["settle_max"] is None else f"{r['settle_max']:.2f} s"
        print(f"{r['engine']:<7} {r['kind'][:5] + ' ' + format(r['loss'], '.0%'):<12} {r['trials']:>4} "
              f"{r['success']:>7.1f}% {r['timeout']:>7.1f}% {r['network']:>7.1f}% {r['lost_case']:>5.1f}% "
              f"{r['agree']:>6} {r['stuck']:>5} {r['messages_per_execution']:>8.1f} {r['seconds_mean'] or 0:>6.1f} "
              f"{r['seconds_p95'] or 0:>6.1f} {settle:>10}")
    if sweep_wall:
        walls = ", ".join(f"{w} worker{'s' if w > 1 else ''} {s:.1f} s" for w, s in sorted(sweep_wall.items()))
        print(f"\nin-process rows (casecoord sweep, the same rows whatever the workers): {walls}")
    low = [r for r in rows if r["loss"] <= 0.30 + 1e-9]
    network_ok = all(r["network"] <= 1.0 for r in low)
    consistent_ok = all(r["consistent"] for r in rows)
    print(f"\ntarget: network failures <= 1 % at <= 30 % loss: {'PASS' if network_ok else 'FAIL'}")
    print(f"target: every execution consistent at every rate (all agree, none stuck, back in WAIT_INFO within "
          f"{SETTLE_BOUND:g} s of the outcome): {'PASS' if consistent_ok else 'FAIL'}")
    if args.json:
        print(json.dumps({"rows": rows, "settle_bound_s": SETTLE_BOUND, "burst_length": args.burst_length,
                          "inproc_wall_s_by_workers": {str(w): round(s, 1) for w, s in sweep_wall.items()},
                          "targets": {"network_le_1pct_at_le_30pct": network_ok, "consistent": consistent_ok}}))
    return 0 if network_ok and consistent_ok else 1


if __name__ == "__main__":
    sys.exit(main())
