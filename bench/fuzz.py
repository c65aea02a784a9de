"""Bad input at scale (lab.verify.fuzz): ``--n`` seeded inputs through every decoder and each daemon's receive path
(robotd, retrieverd, fieldsim, control ops), with a team key. Prints the inputs per target, the crashes (the
target is 0), each daemon's rejections by reason and the log lines they cost; with ``--json``, one JSON object
of the figures as the last line."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from casecoord.net.team import load_team
from lab.launch.teamfile import LabTeam, write_team
from lab.verify.fuzz import TARGETS, Fuzzer

ROOT = Path(__file__).resolve().parent.parent


def table(title: str, counts: dict[str, int]) -> None:
    print(f"\n{title}")
    for reason, n in sorted(counts.items(), key=lambda kv: -kv[1]):
        print(f"  {n:>8}  {reason}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=100_000, help="inputs (default 100,000)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="cc-fuzz-") as tmp:
        team = load_team(write_team(Path(tmp) / "team", LabTeam(f"unixsock-stream/{tmp}/none.sock")))
        f = Fuzzer(team, seed=args.seed)
        t0 = time.perf_counter()
        f.run(args.n)
        wall = time.perf_counter() - t0
    r = f.report()
    print(f"{r['inputs']} inputs in {wall:.1f} s ({r['inputs'] / wall:,.0f}/s), crashes: {r['crashes']}")
    print(f"\n{'target':<18} {'inputs':>8}  outcomes")
    for t in TARGETS:
        got = {k: v for k, v in r["by_target"][t].items() if k != "inputs"}
        top = ", ".join(f"{k} {v}" for k, v in sorted(got.items(), key=lambda kv: -kv[1])[:4])
        print(f"{t:<18} {r['by_target'][t]['inputs']:>8}  {top}")
    for side in ("robotd", "retrieverd"):
        d = r[side]
        table(f"{side}: messages rejected by the transport", d["transport"])
        table(f"{side}: messages the state machine ignored", d["ignored"])
        if d.get("refused"):
            table(f"{side}: assignments refused", d["refused"])
        table(f"{side}: control ops rejected", d["control"])
        print(f"  perceptions rejected {d['perceptions']}, good ones stepped {d['steps']}")
    print(f"\nfieldsim: commands rejected {r['fieldsim']['rejected']}, stale {r['fieldsim']['stale']}")
    print(f"log lines written for all of it: {r['log_lines']} (a problem is logged once per burst)")
    for c in f.crashes[:5]:
        print(f"CRASH {c.target} {c.key}: {c.error} <- {c.payload[:60]!r}")
    ok = r["crashes"] == 0
    print(f"\ntarget: no crash in {r['inputs']} inputs: {'PASS' if ok else 'FAIL'}")
    if args.json:
        print(json.dumps({**r, "wall_s": round(wall, 2), "targets": {"no_crash": ok}}))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
