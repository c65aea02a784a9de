"""Case files that are too big: how fast and in how much memory `casecoord cases validate` refuses them.

Writes, in a temporary directory, case files of valid cases (the shipped library repeated under new ids) of
the sizes asked for, 800 KB of 266,666 values (under the byte limit, over the value limit), an alias bomb
("billion laughs": 400 bytes that stand for 10^9 values) and the largest file of valid cases that the default
limits accept, then loads each, as `casecoord cases validate FILE` does, in its own process and prints the
seconds of load_library (wall and CPU), the wall time and peak RSS of that process (and its RSS after the
imports, before loading) and the first error of the report.

    .venv/bin/python -m bench.caseload                 # 5 MB and 50 MB files, the bomb, the largest accepted,
                                                       # and cases/single.yaml for comparison
    .venv/bin/python -m bench.caseload --sizes 5 --timeout 120 --json out/caseload.json
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
# the children run the command line; this process stays small (no casecoord, files written piece by piece),
# since Linux counts the parent's resident set at the fork in a child's peak RSS
CHILD = """
import json, resource, sys, time
from casecoord.cases.errors import LibraryError
from casecoord.cases.library import load_library
from casecoord.config.field import load_field_config
config = load_field_config()
imported = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
start, cpu = time.perf_counter(), time.process_time()
try:
    report = repr(load_library(sys.argv[1:], config))
except LibraryError as exc:
    report = str(exc.errors[0])
seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
print(json.dumps({"load_seconds": seconds, "load_cpu_seconds": cpu, "imported_rss_kb": imported, "report": report}))
sys.exit(0 if report.startswith("Library(") else 1)
"""


def shipped_text() -> str:
    return "\n".join(p.read_text() for p in sorted((ROOT / "cases").glob("*.yaml")))


def write_valid_cases(path: Path, size: int, within: bool = False) -> None:
    """At least ``size`` bytes of valid cases (``within``: as many as fit in ``size``): the shipped library again
    and again, ids made unique."""
    chunk = shipped_text()
    total, copy = 0, 0
    with path.open("w") as fh:
        while total < size:
            part = re.sub(r"^- id: (\S+)", lambda m, k=copy: f"- id: k{k}-{m.group(1)[:32]}", chunk, flags=re.M)
            if within and total + len(part) + 1 > size:
                break
            total += fh.write(part + "\n")
            copy += 1


def max_file_bytes() -> int:
    """The shipped limit (config/field.toml equals the built-in defaults); 1 MiB for a tree from before it."""
    with (ROOT / "config" / "field.toml").open("rb") as fh:
        return tomllib.load(fh).get("library", {}).get("max_file_bytes", 1_048_576)


def alias_bomb() -> str:
    levels = "abcdefghi"
    text = "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
    for prev, cur in itertools.pairwise(levels):
        text += f"{cur}: &{cur} [{', '.join(['*' + prev] * 10)}]\n"
    return text


def measure(path: Path, timeout: float) -> dict[str, Any]:
    """Load ``path`` as `casecoord cases validate` does, in a child process: its exit, wall time and peak RSS,
    and the seconds of load_library alone (the child's imports take most of its time)."""
    start = time.perf_counter()
    with tempfile.TemporaryFile() as out:
        proc = subprocess.Popen([sys.executable, "-c", CHILD, str(path)], cwd=ROOT, stdout=out,
                                stderr=subprocess.DEVNULL)
        deadline = start + timeout
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() > deadline:
                proc.kill()
                pid, status, usage = os.wait4(proc.pid, 0)
                break
            time.sleep(0.01)
        seconds = time.perf_counter() - start
        out.seek(0)
        text = out.read().decode(errors="replace").strip()
    child = json.loads(text.splitlines()[-1]) if text else {}
    return {
        "file": path.name,
        "bytes": path.stat().st_size,
        "exit": os.waitstatus_to_exitcode(status),
        "process_seconds": round(seconds, 2),
        "load_seconds": round(child.get("load_seconds", float("nan")), 3),
        "load_cpu_seconds": round(child.get("load_cpu_seconds", float("nan")), 3),
        "peak_rss_mb": round(usage.ru_maxrss / 1024, 1),
        "rss_after_imports_mb": round(child.get("imported_rss_kb", 0) / 1024, 1),
        "report": child.get("report", "(killed at the timeout)"),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="*", default=[5, 50], metavar="MB",
                        help="sizes of the files of valid cases, in MB (default 5 50)")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds before a run is killed (default 60)")
    parser.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for mb in args.sizes:
            path = Path(tmp) / f"valid-{mb:g}MB.yaml"
            write_valid_cases(path, int(mb * 1_000_000))
            files.append(path)
        dense = Path(tmp) / "values-800KB.yaml"  # under the byte limit, twice the value limit
        dense.write_text("[" + ", ".join(["0"] * 266_666) + "]\n")
        files.append(dense)
        bomb = Path(tmp) / "alias-bomb.yaml"
        bomb.write_text(alias_bomb())
        files.append(bomb)
        largest = Path(tmp) / "largest-accepted.yaml"
        write_valid_cases(largest, max_file_bytes(), within=True)
        files.append(largest)
        # a small valid file, for comparison: the interpreter, the imports and 7 cases
        files.append(ROOT / "cases" / "single.yaml")
        for path in files:
            row = measure(path, args.timeout)
            rows.append(row)
            print(f"{row['file']:<22} {row['bytes']:>11,} B  load {row['load_seconds']:>6.3f} s (CPU "
                  f"{row['load_cpu_seconds']:.3f})  process "
                  f"{row['process_seconds']:>6.2f} s  peak RSS {row['peak_rss_mb']:>6.1f} MB (after imports "
                  f"{row['rss_after_imports_mb']:.1f})  {row['report'].split(': ', 1)[-1][:90]}", flush=True)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=2))
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
