"""Where a lockstep frame's CPU goes, by library: the 2-robot daemons against their floor, sampled with perf.

Runs a lockstep game of the 2-robot daemons (``bench/daemons.py``'s ``lockstep``) and the floor
(``bench/floor.py``, the same exchange with no work), ``--repeat`` times each in turn. In the middle of each run,
``perf record -a`` samples the whole machine for ``--seconds``. Each sample of a daemon's process (or a floor
role's) is counted under the library it fell in:

- Python: the interpreter, the compiled hot modules, msgpack and the other extension modules;
- Zenoh: Zenoh's library, on its own threads or in a put;
- kernel: system calls, wake-ups and the network stack;
- other: libc, libm and the rest.

perf samples each CPU at a fixed rate of its busy time, so samples x their period is CPU time. Divided by the
frames of the window (the run's mean rate x the window), that is the CPU per frame by library. Needs Linux
``perf`` on the PATH, allowed to sample every CPU (root, or ``kernel.perf_event_paranoid`` at most 0).

Prints a table and, with ``--json``, one JSON object of the figures as the last line.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from casecoord.config.args import integer, number

ROOT = Path(__file__).resolve().parent.parent

HZ = 4000  # perf's samples per second of a busy CPU
KINDS = ("python", "zenoh", "kernel", "other")
DAEMON = re.compile(r"-m (fieldsim|retrieverd|robotd) ")
ROBOT = re.compile(r"--robot (\S+)")
ROLE = re.compile(r"bench\.floor --role (\S+)")


class SplitError(RuntimeError):
    """perf is missing or refused, or a run ended before its window did."""


def kind(dso: str) -> str:
    """The library class of a sample's DSO (perf script's path in brackets)."""
    if "kernel" in dso:
        return "kernel"
    if "zenoh" in dso:
        return "zenoh"
    if "libpython" in dso or "mypyc" in dso or ".cpython-" in dso:
        return "python"
    return "other"


def _children(root: int) -> dict[int, str]:
    """The descendants of ``root``, by pid, with their command lines."""
    parents: dict[int, int] = {}
    lines: dict[int, str] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            cmd = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        parents[int(entry)] = int(stat.rsplit(")", 1)[1].split()[1])
        lines[int(entry)] = cmd.strip()
    out, todo = {}, [root]
    while todo:
        p = todo.pop()
        for child, parent in parents.items():
            if parent == p and child not in out:
                out[child] = lines[child]
                todo.append(child)
    return out


def _name(cmd: str) -> str | None:
    m = DAEMON.search(cmd + " ")
    if m:
        robot = ROBOT.search(cmd)
        return f"{m.group(1)}.{robot.group(1)}" if robot else m.group(1)
    m = ROLE.search(cmd)
    return m.group(1) if m else None


def _perf(seconds: float, out: Path) -> None:
    r = subprocess.run(["perf", "record", "-a", "-F", str(HZ), "-o", str(out), "--", "sleep", str(seconds)],
                       capture_output=True, text=True)
    if r.returncode != 0 or not out.exists():
        why = (r.stderr.strip().splitlines() or ["no output"])[-1]
        raise SplitError(f"perf record failed ({why}): it needs root or kernel.perf_event_paranoid <= 0")


def _samples(data: Path, names: dict[int, str]) -> dict[str, Counter]:
    r = subprocess.run(["perf", "script", "-i", str(data), "-F", "pid,ip,dso"], capture_output=True, text=True)
    counts: dict[str, Counter] = {n: Counter() for n in names.values()}
    for line in r.stdout.splitlines():
        parts = line.split()
        if len(parts) < 2 or not parts[0].isdigit() or int(parts[0]) not in names:
            continue
        counts[names[int(parts[0])]][kind(parts[-1])] += 1
    return counts


def measure(run: str, seconds: float, minutes: float, frames: int, tmp: Path) -> dict:
    """One run (``daemons`` or ``floor``) sampled for ``seconds`` once all its processes are up."""
    want = 4
    code = ("import json; "
            + (f"from bench.daemons import lockstep; r = lockstep({minutes})" if run == "daemons" else
               f"from bench.floor import floor; r = floor({frames})")
            + "; print(json.dumps(r))")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            text=True, cwd=ROOT)
    try:
        end = time.monotonic() + 60
        names: dict[int, str] = {}
        while len(names) < want:
            if proc.poll() is not None or time.monotonic() > end:
                raise SplitError(f"{run}: its processes did not come up")
            names = {p: n for p, c in _children(proc.pid).items() if (n := _name(c)) is not None}
            time.sleep(0.1)
        time.sleep(1.0)  # past the start and the warm-up frames
        data = tmp / f"{run}.data"
        _perf(seconds, data)
        if proc.poll() is not None:
            raise SplitError(f"{run}: the run ended within the {seconds:g} s window (longer --minutes or --frames)")
        try:
            out, _ = proc.communicate(timeout=600)
        except subprocess.TimeoutExpired:
            raise SplitError(f"{run}: the run did not end within 10 minutes of the window") from None
    finally:
        if proc.poll() is None:
            proc.kill()
    lines = out.strip().splitlines()
    if proc.returncode != 0 or not lines:
        raise SplitError(f"{run}: the run failed (exit {proc.returncode})")
    result = json.loads(lines[-1])
    per_frame = 1e6 / HZ / (result["frames_per_s"] * seconds)
    by = {n: {k: round(c[k] * per_frame) for k in KINDS} for n, c in sorted(_samples(data, names).items())}
    for row in by.values():
        row["all"] = sum(row[k] for k in KINDS)
    total = {k: sum(row[k] for row in by.values()) for k in (*KINDS, "all")}
    return {"run": run, "frames_per_s": result["frames_per_s"], "us_per_frame": by, "all": total}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=number("seconds", 1.0, 60.0), default=6.0, help="perf's window per run")
    parser.add_argument("--minutes", type=number("minutes", 5.0, 600.0), default=40.0,
                        help="the daemons' lockstep game (simulated)")
    parser.add_argument("--frames", type=integer("frames", 10_000, 10_000_000), default=200_000,
                        help="the floor's frames")
    parser.add_argument("--repeat", type=integer("runs", 1, 20), default=2, help="runs of each, in turn")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if shutil.which("perf") is None:
        print("cpusplit: needs Linux perf on the PATH (Debian: apt install linux-perf)", file=sys.stderr)
        return 1
    rows = []
    try:
        with tempfile.TemporaryDirectory(prefix="cc-cpusplit-") as tmp:
            for i in range(args.repeat):
                for run in (("daemons", "floor") if i % 2 == 0 else ("floor", "daemons")):
                    rows.append(measure(run, args.seconds, args.minutes, args.frames, Path(tmp)))
    except SplitError as exc:
        print(f"cpusplit: {exc}", file=sys.stderr)
        return 1
    print(f"CPU per frame by library, µs (perf, {args.seconds:g} s of each run; 2 robots, lockstep)")
    print(f"  {'run':<8} {'process':<11} {'frames/s':>9} " + " ".join(f"{k:>7}" for k in (*KINDS, "all")))
    for r in rows:
        for name, row in [*r["us_per_frame"].items(), ("all", r["all"])]:
            print(f"  {r['run']:<8} {name:<11} {r['frames_per_s']:>9.0f} " +
                  " ".join(f"{row[k]:>7}" for k in (*KINDS, "all")))
    daemons = [r for r in rows if r["run"] == "daemons"]
    floors = [r for r in rows if r["run"] == "floor"]
    shares = [round(100 * d["frames_per_s"] / f["frames_per_s"]) for d, f in zip(daemons, floors, strict=True)]
    bound = [round(100 * f["all"]["all"] / (d["all"]["all"] - d["all"]["python"]))
             for d, f in zip(daemons, floors, strict=True)]
    print(f"the daemons ran at {', '.join(f'{s} %' for s in shares)} of the floor; with no Python at all, their "
          f"other CPU per frame would allow {', '.join(f'{b} %' for b in bound)}")
    if args.json:
        print(json.dumps({"runs": rows, "share_pct": shares, "no_python_bound_pct": bound}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
