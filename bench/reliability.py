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

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from casecoord.cases import load_library  # noqa: E402
from casecoord.channel import ChannelConfig  # noqa: E402
from casecoord.config import FieldConfig  # noqa: E402
from casecoord.team import protocol_settings  # noqa: E402
from lab.trials import OUTCOMES, run_trials  # noqa: E402

RATES = (0.0, 0.05, 0.10, 0.20, 0.30, 0.50)
# A robot that hears nothing more waits end_wait (8 s) after its last action; the coordinator re-announces the
# end every status_period, so in practice the robots are back within a few retransmissions.
SETTLE_BOUND = 10.0


def channel(kind: str, p: float, length: float) -> ChannelConfig:
    if kind == "independent" or p == 0:
        return ChannelConfig(loss=p)
    leave = 1.0 / length
    return ChannelConfig(burst_enter=min(1.0, p * leave / (1.0 - p)), burst_leave=leave, burst_loss=1.0)


def row(engine: str, kind: str, p: float, report, wall: float) -> dict:
    j = report.as_json()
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
            "consistent": j["agreement"] == n and j["stuck"] == 0 and settle_max <= SETTLE_BOUND}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=210, help="trials per row, in-process engine (default 210)")
    parser.add_argument("--zenoh-n", type=int, default=42, help="trials per row over the daemons (default 42)")
    parser.add_argument("--engines", default="inproc,zenoh", help="comma-separated: inproc, zenoh")
    parser.add_argument("--rates", default=",".join(f"{r:g}" for r in RATES), help="loss rates, comma-separated")
    parser.add_argument("--kinds", default="independent,bursty")
    parser.add_argument("--burst-length", type=float, default=4.0, help="mean frames per loss burst (default 4)")
    parser.add_argument("--seed", type=int, default=1)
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
    for engine in engines:
        for kind in kinds:
            for p in rates:
                if kind == "bursty" and p == 0:
                    continue  # the same as independent 0 %
                ch = channel(kind, p, args.burst_length)
                t0 = time.perf_counter()
                if engine == "zenoh":
                    from lab.processes import run_trials_zenoh

                    report = run_trials_zenoh(lib, config, args.zenoh_n, messaging, ch, args.seed, coord)
                else:
                    report = run_trials(lib, config, args.n, messaging, ch, args.seed, coord)
                rows.append(row(engine, kind, p, report, time.perf_counter() - t0))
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
    low = [r for r in rows if r["loss"] <= 0.30 + 1e-9]
    network_ok = all(r["network"] <= 1.0 for r in low)
    consistent_ok = all(r["consistent"] for r in rows)
    print(f"\ntarget: network failures <= 1 % at <= 30 % loss: {'PASS' if network_ok else 'FAIL'}")
    print(f"target: every execution consistent at every rate (all agree, none stuck, back in WAIT_INFO within "
          f"{SETTLE_BOUND:g} s of the outcome): {'PASS' if consistent_ok else 'FAIL'}")
    if args.json:
        print(json.dumps({"rows": rows, "settle_bound_s": SETTLE_BOUND, "burst_length": args.burst_length,
                          "targets": {"network_le_1pct_at_le_30pct": network_ok, "consistent": consistent_ok}}))
    return 0 if network_ok and consistent_ok else 1


if __name__ == "__main__":
    sys.exit(main())
