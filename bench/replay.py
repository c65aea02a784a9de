"""The HTML replay of a game: the time to play and write it, its size, and how fast it opens in chromium.

Plays ``casecoord game --minutes 60 --mode both --seed 1 --replay FILE`` in process, then opens the page from
file:// in Debian's chromium (Playwright, no browser download) ``--loads`` times, each in a new tab: the open
time is from the navigation's start to the page's "replay-ready" mark (set after its first draw). Also the time
the page takes to seek to the game's last case and to list every state transition. Prints a table and, with
``--json``, one JSON object of the figures as the last line. Targets: <= 12 MB, opens in < 3 s.
With ``--png FILE``, also writes a 1200 x 700 screenshot at a moment with a case running (docs/images/replay.png).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from lab.cli.main import main as casecoord
from lab.watch.replay import write_replay

ROOT = Path(__file__).resolve().parent.parent

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync"]
MAX_MB, MAX_OPEN_S = 12.0, 3.0


def scene_of(path: Path) -> dict[str, Any]:
    m = re.search(r'<script type="application/json" id="scene">(.*?)</script>', path.read_text(), re.S)
    if not m:
        raise SystemExit(f"{path}: no scene in the page")
    return json.loads(m[1])


def shot_time(scene: dict[str, Any]) -> float:
    """A moment of the first team when the robots of a case with two roles and lanes walk to their positions:
    roles, lanes, targets and the dashed walks all show (the case with the longest walk)."""
    team, best = scene["teams"][0], (0.0, 0.0)
    for e in team["executions"]:
        if e["ready"] is None or len(e["roles"]) < 2 or len(e["lanes"]) < 2:
            continue
        first = min([b[0] for b in team["barriers"] if b[1] == e["exec"] and b[2] == "READY"] or [e["ready"]])
        best = max(best, (first - e["t"], round(e["t"] + 0.6 * (first - e["t"]), 1)))
    return best[1]


def browse(path: Path, loads: int, png: Path | None, scene: dict[str, Any]) -> dict[str, Any]:
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    opens, seeks, lists = [], [], []
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(tmp, executable_path=CHROMIUM, args=ARGS, offline=True,
                                                    viewport={"width": 1200, "height": 700})
        for _ in range(loads):
            page = ctx.new_page()
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(path.as_uri())
            page.wait_for_function("window.replayReady === true", timeout=60_000)
            opens.append(page.evaluate("performance.getEntriesByName('replay-ready')[0].startTime") / 1000)
            page.fill("#goto", "1e9")
            page.press("#goto", "Enter")
            seeks.append(page.evaluate("""() => { const t0 = performance.now();
                for (let i = 0; i < 200; i++) window.dispatchEvent(new KeyboardEvent('keydown', {key: 'N'}));
                return (performance.now() - t0) / 200; }""") / 1000)
            lists.append(page.evaluate("""() => { const t0 = performance.now();
                document.getElementById('show-state').click(); return performance.now() - t0; }""") / 1000)
            page.close()
        if png is not None:
            page = ctx.new_page()
            page.goto(path.as_uri())
            page.wait_for_function("window.replayReady === true", timeout=60_000)
            page.fill("#goto", str(shot_time(scene)))
            page.press("#goto", "Enter")
            page.screenshot(path=str(png))
            page.close()
        ctx.close()
    return {"open_s": opens, "seek_s": seeks, "transitions_list_s": lists, "errors": errors}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--loads", type=int, default=3, help="page loads (default 3)")
    parser.add_argument("--png", type=Path, help="also write a screenshot with a case running")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    os.environ.setdefault("PLAYWRIGHT_BROWSERS_PATH", tempfile.mkdtemp(prefix="no-browsers-"))
    if not Path(CHROMIUM).exists():
        raise SystemExit("install chromium: make chromium")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "game.html"
        t0, c0 = time.perf_counter(), time.process_time()
        with contextlib.redirect_stdout(io.StringIO()):
            rc = casecoord(["game", "--minutes", f"{args.minutes:g}", "--mode", "both", "--seed", str(args.seed),
                            "--replay", str(path)])
        play_s, play_cpu = time.perf_counter() - t0, time.process_time() - c0
        if rc:
            raise SystemExit(f"casecoord game exited {rc}")
        scene = scene_of(path)
        t0 = time.perf_counter()
        write_replay(scene, Path(tmp) / "again.html")
        write_s = time.perf_counter() - t0
        mb = path.stat().st_size / 1e6
        seen = browse(path, max(1, args.loads), args.png, scene)
    opens = seen["open_s"]
    figures = {
        "minutes": args.minutes, "seed": args.seed, "teams": [t["name"] for t in scene["teams"]],
        "frames": sum(len(t["frames"]) for t in scene["teams"]),
        "transitions": sum(len(t["states"]) for t in scene["teams"]),
        "play_and_write_s": round(play_s, 2), "play_and_write_cpu_s": round(play_cpu, 2),
        "write_s": round(write_s, 3), "size_mb": round(mb, 2),
        "open_s": [round(x, 3) for x in opens], "open_median_s": round(statistics.median(opens), 3),
        "open_max_s": round(max(opens), 3), "seek_case_ms": round(1000 * statistics.median(seen["seek_s"]), 3),
        "list_transitions_ms": round(1000 * statistics.median(seen["transitions_list_s"]), 1),
        "page_errors": len(seen["errors"]),
        "targets": {"size_mb": MAX_MB, "open_s": MAX_OPEN_S},
        "met": mb <= MAX_MB and max(opens) < MAX_OPEN_S and not seen["errors"],
    }
    rows = [
        ("game", f"{args.minutes:g} minutes, --mode both, seed {args.seed}, in process", ""),
        ("play + record + write", f"{play_s:.1f} s ({play_cpu:.1f} s of CPU)", "(both teams)"),
        ("write the page alone", f"{1000 * write_s:.0f} ms", ""),
        ("file size", f"{mb:.2f} MB", f"target <= {MAX_MB:g} MB"),
        ("open in chromium", f"median {figures['open_median_s']:.3f} s, max {figures['open_max_s']:.3f} s "
         f"({args.loads} loads)", f"target < {MAX_OPEN_S:g} s"),
        ("jump to the previous case", f"{figures['seek_case_ms']:.2f} ms", "(key N from the end, mean of 200)"),
        ("list every transition", f"{figures['list_transitions_ms']:.1f} ms", f"({figures['transitions']} of them)"),
        ("console or page errors", str(len(seen["errors"])), ""),
    ]
    for name, value, note in rows:
        print(f"{name:<28}{value:<52}{note}")
    print("targets met" if figures["met"] else "TARGETS MISSED")
    if seen["errors"]:
        print("\n".join(seen["errors"][:5]), file=sys.stderr)
    if args.png:
        print(f"screenshot: {args.png}")
    if args.json:
        print(json.dumps(figures))
    return 0 if figures["met"] else 1


if __name__ == "__main__":
    sys.exit(main())
