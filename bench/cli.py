"""How fast the command line starts: ``casecoord --help``, every command's ``--help``, and ``casecoord cases
validate`` on the shipped library, each run ``--runs`` times as its own process (the console script of this
checkout's environment), beside the interpreter's own start (``python -c pass``) as the baseline of the run.

Targets (issue 29): ``--help`` of casecoord and of every command at most 0.3 s, ``cases validate`` at most 0.6 s
(medians). Prints a table and, with ``--json``, one JSON object of the figures as the last line.

    python -m bench.cli [--runs 10] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

from casecoord.config.args import integer
from lab.cli.main import build_parser, command_parsers

ROOT = Path(__file__).resolve().parent.parent
HELP_TARGET, VALIDATE_TARGET = 0.3, 0.6


def timed(argv: list[str], runs: int) -> list[float]:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        p = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
        times.append(time.perf_counter() - t0)
        if p.returncode != 0:
            raise SystemExit(f"bench/cli.py: {' '.join(argv)} exited {p.returncode}: {p.stderr.strip()[-300:]}")
    return times


def main() -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.cli", description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=integer("runs", 1, 1000), default=10, help="runs of each command (default 10)")
    ap.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last")
    args = ap.parse_args()
    exe = Path(sys.executable).parent / "casecoord"
    casecoord = [str(exe)] if exe.exists() else [sys.executable, "-m", "lab.cli"]
    base = statistics.median(timed([sys.executable, "-c", "pass"], args.runs))
    rows: dict[str, list[float]] = {"casecoord --help": timed([*casecoord, "--help"], args.runs)}
    for words, _ in command_parsers(build_parser()):
        rows[f"casecoord {' '.join(words)} --help"] = timed([*casecoord, *words, "--help"], args.runs)
    rows["casecoord cases validate"] = timed([*casecoord, "cases", "validate"], args.runs)
    print(f"{'command':<42} {'median':>8} {'min':>7} {'max':>7}  x python -c pass ({base * 1000:.0f} ms)")
    for name, ts in rows.items():
        med = statistics.median(ts)
        print(f"{name:<42} {med:>7.3f}s {min(ts):>6.3f}s {max(ts):>6.3f}s  {med / base:5.1f}x")
    helps = {k: statistics.median(v) for k, v in rows.items() if k.endswith("--help")}
    validate = statistics.median(rows["casecoord cases validate"])
    slowest = max(helps, key=helps.get)
    targets = {f"every --help <= {HELP_TARGET} s": helps[slowest] <= HELP_TARGET,
               f"cases validate <= {VALIDATE_TARGET} s": validate <= VALIDATE_TARGET}
    print(f"\nslowest --help: {slowest} ({helps[slowest]:.3f} s); "
          + ", ".join(f"{k} {'PASS' if v else 'FAIL'}" for k, v in targets.items()))
    if args.json:
        print(json.dumps({"runs": args.runs, "python_s": round(base, 4), "help_s": round(helps["casecoord --help"], 4),
                          "slowest_help": slowest, "slowest_help_s": round(helps[slowest], 4),
                          "validate_s": round(validate, 4),
                          "help_x_python": round(helps["casecoord --help"] / base, 2),
                          "validate_x_python": round(validate / base, 2),
                          "targets": {k: bool(v) for k, v in targets.items()}}))
    return 0 if all(targets.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
