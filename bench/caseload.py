"""Case files that are too big: how fast and in how much memory `casecoord cases validate` refuses them.

Writes, in a temporary directory, case files of valid cases (the shipped library repeated under new ids) of
the sizes asked for, an alias bomb ("billion laughs", 1 KB that expands to 10^9 values) and the largest file of
valid cases that the default limits accept, then runs `casecoord cases validate FILE` on each in its own
process and prints the wall time, the peak RSS of that process and the first line of its report.

    .venv/bin/python bench/caseload.py                 # 5 MB and 50 MB files, the bomb, the largest accepted
    .venv/bin/python bench/caseload.py --sizes 5 --timeout 120 --json out/caseload.json
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from casecoord.config import LibraryLimits  # noqa: E402

CLI = [sys.executable, "-c", "import sys; from lab.cli import main; sys.exit(main())"]


def valid_cases(size: int) -> str:
    """At least ``size`` bytes of valid cases: the shipped library again and again, ids made unique."""
    texts = [p.read_text() for p in sorted((ROOT / "cases").glob("*.yaml"))]
    chunk = "\n".join(texts)
    parts: list[str] = []
    total, copy = 0, 0
    while total < size:
        part = re.sub(r"^- id: (\S+)", lambda m, k=copy: f"- id: k{k}-{m.group(1)[:32]}", chunk, flags=re.M)
        parts.append(part)
        total += len(part)
        copy += 1
    return "\n".join(parts)


def largest_accepted(limits: LibraryLimits) -> str:
    """Copies of the shipped library under the byte limit, as many as fit."""
    one = valid_cases(1)
    copies = max(1, limits.max_file_bytes // (len(one) + 1) - 1)
    return valid_cases(copies * (len(one) + 1) - len(one))


def alias_bomb() -> str:
    levels = "abcdefghi"
    text = "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
    for prev, cur in zip(levels, levels[1:], strict=False):
        text += f"{cur}: &{cur} [{', '.join(['*' + prev] * 10)}]\n"
    return text


def measure(path: Path, timeout: float) -> dict[str, Any]:
    """Run validate on ``path`` in a child process: exit code, wall seconds, peak RSS (MB), first report line."""
    start = time.perf_counter()
    with open(os.devnull, "wb") as devnull, tempfile.TemporaryFile() as err:
        proc = subprocess.Popen([*CLI, "cases", "validate", str(path)], cwd=ROOT, stdout=devnull, stderr=err)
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
        err.seek(0)
        lines = err.read().decode(errors="replace").splitlines()
    code = os.waitstatus_to_exitcode(status)
    return {
        "file": path.name,
        "bytes": path.stat().st_size,
        "exit": code,
        "seconds": round(seconds, 2),
        "peak_rss_mb": round(usage.ru_maxrss / 1024, 1),
        "timed_out": code < 0,
        "report": lines[1] if len(lines) > 1 else (lines[0] if lines else ""),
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
            path.write_text(valid_cases(int(mb * 1_000_000)))
            files.append(path)
        bomb = Path(tmp) / "alias-bomb.yaml"
        bomb.write_text(alias_bomb())
        files.append(bomb)
        largest = Path(tmp) / "largest-accepted.yaml"
        largest.write_text(largest_accepted(LibraryLimits()))
        files.append(largest)
        # the interpreter and imports alone, for comparison
        empty = Path(tmp) / "empty-run.yaml"
        empty.write_text(valid_cases(1).split("\n- id:")[0])
        files.append(empty)
        for path in files:
            row = measure(path, args.timeout)
            rows.append(row)
            print(f"{row['file']:<24} {row['bytes']:>11,} B  exit {row['exit']:>2}  {row['seconds']:>7.2f} s  "
                  f"{row['peak_rss_mb']:>7.1f} MB  {row['report'][:110]}", flush=True)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=2))
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
