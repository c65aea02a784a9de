"""The README's figures, reproduced: each command that makes one, run with ``--json``, and a digest of its result
with the wall-clock fields left out. A change that must not move a figure (a refactor) records the digests before
and checks them after::

    python -m lab.verify.figures record before.json      # on the old commit
    python -m lab.verify.figures check before.json       # on the new one: "N of N the same", exit 0

``--quick`` runs fewer seeds and shorter games (30 s instead of about 2 minutes, compiled); ``--daemons`` adds
the hour over Zenoh of ``make run``, whose result depends on the processes' timing (docs/development.md), so it
is a check of a run, not of a digest.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

WALL = frozenset({"wall_s", "realtime_factor", "compiled", "elapsed_s", "seconds", "wall", "speed"})
README = Path(__file__).resolve().parents[2] / "README.md"
PLAY_FILE = "cat > my-plays/first.yaml <<'EOF'\n"  # where the README's tutorial writes its first play


def tutorial_play() -> str:
    """The README's tutorial play, as its first ``cat > my-plays/first.yaml`` writes it."""
    text = README.read_text()
    start = text.find(PLAY_FILE)
    end = text.find("\nEOF\n", start)
    if start < 0 or end < 0:
        raise SystemExit(f"lab.verify.figures: {README} has no `{PLAY_FILE.strip()}` block ending in EOF")
    return text[start + len(PLAY_FILE):end + 1]


def commands(quick: bool = False, daemons: bool = False) -> list[list[str]]:
    """The casecoord commands behind the README's figures (their seeds as the README lists them)."""
    seeds5, seeds3 = ((1, 2) if quick else (1, 2, 3, 4, 5)), ((1,) if quick else (1, 2, 3))
    minutes = "10" if quick else "60"
    out = []
    for s in seeds5:
        out.append(["trials", "--paper", "--protocol", "simple", "--seed", str(s)])
        out.append(["trials", "--paper", "--protocol", "reliable", "--seed", str(s)])
        out.append(["game", "--minutes", minutes, "--mode", "both", "--seed", str(s)])
    for s in seeds3:
        out.append(["scenarios", "--n", "5" if quick else "25", "--seed", str(s)])
        out.append(["game", "--minutes", minutes, "--opponents", "2", "--mode", "both", "--seed", str(s)])
    out.append(["--library", "{plays}", "cases", "try", "my-wing-cutback", "--n", "40"])
    out.append(["game", "--minutes", minutes, "--robots", "7", "--mode", "both", "--seed", "1"])
    out.append(["game", "--minutes", "20", "--gamecontroller", "--mode", "cbr", "--seed", "1"])
    if daemons:
        out.append(["game", "--minutes", minutes, "--mode", "both", "--engine", "zenoh", "--seed", "1"])
    return out


def scrub(x: object) -> object:
    """A result without its wall-clock fields (they differ from run to run and machine to machine)."""
    if isinstance(x, dict):
        return {k: scrub(v) for k, v in x.items() if k not in WALL}
    if isinstance(x, list):
        return [scrub(v) for v in x]
    return x


def digest(cmd: list[str], tmp: Path) -> dict[str, object]:
    """Run one command (``{plays}`` is ``tmp/plays``, the folder :func:`main` wrote the tutorial's play into)
    and digest its JSON result: ``{"digest", "wall"}``, or ``{"error", "wall"}`` when it failed."""
    plays = tmp / "plays"
    out = tmp / "out.json"
    out.unlink(missing_ok=True)
    argv = [a.replace("{plays}", str(plays)) for a in cmd]
    to_stdout = "try" in argv  # cases try --json prints its JSON as the last line
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "lab.cli", *argv, "--json", *([] if to_stdout else [str(out)])],
                       capture_output=True, text=True, env={**os.environ, "NO_COLOR": "1"})
    took = round(time.monotonic() - t0, 1)
    if p.returncode != 0 or not (to_stdout or out.exists()):
        return {"error": f"exit {p.returncode}: {p.stderr.strip()[-400:]}", "wall": took}
    raw = p.stdout.strip().splitlines()[-1] if to_stdout else out.read_text()
    data = scrub(json.loads(raw))
    return {"digest": hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16], "wall": took}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m lab.verify.figures",
                                 description="Record the digests of the README's figures, or check a record.")
    ap.add_argument("action", choices=("record", "check"))
    ap.add_argument("file", type=Path, help="the record (JSON): written by record, read by check")
    ap.add_argument("--quick", action="store_true", help="fewer seeds, 10-minute games (record only)")
    ap.add_argument("--daemons", action="store_true", help="add make run's hour over Zenoh (record only)")
    return ap


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    want: dict[str, dict[str, object]] = {}
    if a.action == "check":
        try:
            want = json.loads(a.file.read_text())["results"]
            cmds = [json.loads(k) for k in want]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(f"{a.file}: not a record of python -m lab.verify.figures record ({exc})", file=sys.stderr)
            return 1
    else:
        cmds = commands(a.quick, a.daemons)
    results, differ = {}, 0
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "plays").mkdir()
        (Path(d) / "plays" / "first.yaml").write_text(tutorial_play())
        for cmd in cmds:
            key = json.dumps(cmd)
            r = results[key] = digest(cmd, Path(d))
            same = ""
            if a.action == "check":
                ok = "digest" in r and want[key].get("digest") == r["digest"]
                same, differ = (" same", differ) if ok else (" DIFFERENT", differ + 1)
            print(f"{r.get('digest', r.get('error'))}  {r['wall']:6.1f} s{same}  casecoord {' '.join(cmd)}",
                  flush=True)
    if a.action == "record":
        a.file.parent.mkdir(parents=True, exist_ok=True)
        a.file.write_text(json.dumps({"results": results}, indent=1) + "\n")
        return 0
    print(f"{len(cmds) - differ} of {len(cmds)} the same")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
