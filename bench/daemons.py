"""The daemons' speed: fieldsim + retrieverd + 2 robotd as processes over Zenoh (Zenoh peers that find each other
through this process and then talk directly over loopback TCP).

1. Lockstep: games of ``--minutes`` simulated minutes, ``--repeat`` of each setting, interleaved; frames per
   second and real-time factor (30 frames/s) of the median game, and the best. As configured (``[sim]
   low_latency`` on: fieldsim holds the PM QoS request when it may; ``[sim] batch`` on: the robots and retrieverd
   run as ``SCHED_BATCH``), with the request off, and with ``batch`` off. Its peer in the same run: the messaging
   floor (``bench/floor.py``), the same exchange over the same bus with no work, with the request on and off.
   The target is judged on the median: this machine's speed drifts by half from one minute to the next, and one
   game does not tell the build from the moment.
2. Real time (``--speed 1``): assignment -> all READY latency, walking excluded. The robots are put exactly at
   the planned initial positions of a case the retriever then picks (one whose initial poses face the ball,
   which the waiting robots watch), and localisation has no drift episodes (a drifting robot believes itself
   elsewhere and walks), so a robot is ready when it gets the assignment.
   Measured in this process, from the ``Assign`` reaching it to the last ``Ready`` reaching it (p50/p99 wall
   time). Samples where a robot still walked a frame (the assignment's ball, seen by the retriever, moves the
   adapted positions a little) or where the retriever picked another case are left out and counted.
3. Peak RSS of every daemon (VmHWM), and its CPU per frame in the median game (user + system time from /proc,
   from the moment all the daemons are up to the game's end, divided by the frames).

Prints a table and, with ``--json``, one JSON object of the figures as the last line. Targets: >= 60x real time
(the median game), at least 75 % of the floor's frames/s in the same run, p99 <= 5 ms, <= 80 MB per daemon.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench.floor import floor
from casecoord.cases.library import load_library
from casecoord.cases.trialset import trial_library
from casecoord.config.args import MINUTES, SEED, integer
from casecoord.config.field import FieldConfig
from casecoord.config.network import protocol_settings
from casecoord.net.team import load_team
from casecoord.net.transport import decode_signed
from casecoord.protocol.messages import Assign, Ready, Rejected
from casecoord.retrieval.common import adapted_positions
from casecoord.retrieval.plan import plan_case
from lab.launch.daemon_runs import play_zenoh
from lab.launch.processes import Processes, unix_endpoint
from lab.launch.router import Router
from lab.launch.teamfile import LabTeam, daemon_commands, write_team

ROOT = Path(__file__).resolve().parent.parent


def lockstep(minutes: float, low_latency: bool = True, robots: int = 2, seed: int = 1, batch: bool = True) -> dict:
    """``low_latency``: ``[sim] low_latency`` (fieldsim's PM QoS request; whether it was granted is in the row);
    ``robots``: the team's size (bench/scale.py's curve); ``batch``: ``[sim] batch``."""
    messaging, coord = protocol_settings("reliable")
    r = play_zenoh(FieldConfig(), "cbr", minutes, seed, messaging, coord=coord, low_latency=low_latency,
                   robots=tuple(str(k) for k in range(1, robots + 1)), batch=batch)
    frames = r.engine["frames"]
    return {"minutes": minutes, "frames": frames, "wall_s": round(r.wall_s, 3),
            "frames_per_s": round(frames / r.wall_s, 1), "realtime_factor": round(minutes * 60 / r.wall_s, 1),
            "cases": r.cases["started"], "low_latency": r.engine["low_latency"],
            "peak_rss_mb": r.engine["peak_rss_mb"],
            "cpu_us_per_frame": {n: round(c / frames * 1e6) for n, c in sorted(r.engine["cpu_s"].items())}}


def middle(runs: list[dict], key: str) -> dict:
    """The median run by ``key`` (the lower middle one of an even count)."""
    return sorted(runs, key=lambda r: r[key])[(len(runs) - 1) // 2]


def median_run(runs: list[dict]) -> dict:
    """The median run by frames/s, with every run's figure and the best."""
    mid = middle(runs, "frames_per_s")
    return {**mid, "runs_frames_per_s": [r["frames_per_s"] for r in runs],
            "best_frames_per_s": max(r["frames_per_s"] for r in runs),
            "peak_rss_mb": {n: max(r["peak_rss_mb"].get(n, 0.0) for r in runs) for n in mid.get("peak_rss_mb", {})}}


def facing_cases(config: FieldConfig) -> list:
    """The trial cases whose every initial pose faces the ball (robots waiting for a case turn to watch the
    ball, so in the others they would have to turn back: walking)."""
    out = []
    for e in trial_library(load_library([ROOT / "cases"])).entries:
        b = e.case.problem.ball
        poses = adapted_positions(e, (b.x, b.y), config.field).values()
        if all(abs((math.degrees(math.atan2(b.y - y, b.x - x)) - th + 180) % 360 - 180) < 10 for x, y, th in poses):
            out.append(e)
    return out


def ready_latency(samples: int, seed: int) -> dict:
    config = FieldConfig()  # without drift episodes, in which a robot believes itself elsewhere and walks
    config = config.model_copy(update={"localisation": config.localisation.model_copy(update={"drift_rate": 0.0})})
    coordination = protocol_settings("reliable")[1]
    entries = facing_cases(config)
    rng = random.Random(seed)
    lat: list[float] = []
    other = 0
    with tempfile.TemporaryDirectory(prefix="cc-bench-") as tmp:
        endpoint = unix_endpoint(Path(tmp))
        team = LabTeam(endpoint, lockstep=False, speed=1.0, coord=coordination, peer=True, config=config)
        path = write_team(Path(tmp) / "team", team)
        team = load_team(path)
        procs = Processes(Path(tmp) / "logs")  # real time: not pinned (the robots would take turns on one CPU)
        everyone = {"robot/1", "robot/2", "retriever/1", "fieldsim/field"}
        rss: dict[str, float] = {}

        async def run() -> None:
            nonlocal other
            async with Router((endpoint,), team.name, mode="peer", key=team.key) as router:
                coord = router.bus.subscribe(router.keys.coord("*", "*"))
                procs.start(daemon_commands(path, ("1", "2"), fieldsim_args=("--realtime",), trials=True))
                await router.wait_alive(everyone, 60, procs)
                k = 0
                while len(lat) < samples and k < samples * 4:
                    k += 1
                    entry = rng.choice(entries)
                    ball = entry.case.problem.ball
                    plans = plan_case(entry, (ball.x, ball.y), config, coordination)
                    robots = [[str(i + 1), *plans[role].start] for i, role in enumerate(entry.case.roles)]
                    tid = f"b{k}"
                    await router.control({"op": "trial", "id": tid, "seed": k, "ball": [ball.x, ball.y],
                                          "robots": robots, "limit": 30.0}, everyone, tid, procs=procs)
                    coord.drain()
                    router.put_control({"op": "run"})
                    assigned, ready, case, exec_id, latency = None, set(), None, 0, 0.0
                    end = time.monotonic() + 20
                    while time.monotonic() < end:
                        for key_expr, data in await coord.get(timeout=0.1):
                            now = time.monotonic()
                            m = decode_signed(team.key, key_expr, data)  # what the robots sent, tag checked
                            if isinstance(m, Rejected):
                                continue
                            if isinstance(m, Assign) and assigned is None:
                                assigned, case, robots_for = now, m.case_id, set(m.robots)
                            elif isinstance(m, Ready) and assigned is not None:
                                ready.add(m.sender)
                                if ready >= robots_for:
                                    end = 0.0
                                    latency, exec_id = now - assigned, m.exec_id
                                    break
                    if end == 0.0:  # keep it when no robot had to walk (the robots say how many frames they did)
                        got = await router.collect({"robot/1", "robot/2"}, procs=procs)
                        walked = [f for r in got.values() for e, f in r["ready_frames"] if e == exec_id]
                        if case == entry.id and not any(walked):
                            lat.append(latency)
                        else:
                            other += 1
                    await router.control({"op": "pause", "id": f"{tid}:p"}, {"fieldsim/field"}, f"{tid}:p",
                                         procs=procs)
                rss.update(procs.peak_rss_mb())

        try:
            asyncio.run(run())
        finally:
            procs.stop()
    lat.sort()
    return {"samples": len(lat), "other_case": other,
            "p50_ms": round(1000 * statistics.median(lat), 2) if lat else None,
            "p99_ms": round(1000 * lat[math.ceil(0.99 * len(lat)) - 1], 2) if lat else None,  # nearest rank
            "max_ms": round(1000 * lat[-1], 2) if lat else None, "peak_rss_mb": rss}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=MINUTES, default=3.0, help="lockstep game length (simulated)")
    parser.add_argument("--samples", type=integer("assignments", 1, 100_000), default=100,
                        help="assignments measured in real time")
    parser.add_argument("--seed", type=SEED, default=1)
    parser.add_argument("--repeat", type=integer("runs per setting", 1, 100), default=3,
                        help="lockstep games (and floor runs) per setting")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    on, off, unbatched, floor_on, floor_off = [], [], [], [], []
    for _ in range(args.repeat):  # interleaved: a slow spell of the machine hits every setting
        on.append(lockstep(args.minutes))
        off.append(lockstep(args.minutes, low_latency=False))
        unbatched.append(lockstep(args.minutes, batch=False))
        floor_on.append(floor(round(args.minutes * 1800), True))
        floor_off.append(floor(round(args.minutes * 1800), False))
    ls, ls_off, ls_unbatched = median_run(on), median_run(off), median_run(unbatched)
    peers = [median_run(runs) for runs in (floor_on, floor_off)]
    rt = ready_latency(args.samples, args.seed)
    rss = {n: max(ls["peak_rss_mb"].get(n, 0.0), ls_off["peak_rss_mb"].get(n, 0.0), rt["peak_rss_mb"].get(n, 0.0))
           for n in sorted(set(ls["peak_rss_mb"]) | set(rt["peak_rss_mb"]))}
    print(f"lockstep, {ls['minutes']:g} simulated minutes ({ls['frames']} frames), the median of {len(on)} runs:")
    print(f"  {'run':<34} {'low latency':>11} {'frames/s':>9} {'x real time':>12} {'cases':>6} {'best':>6}  runs")
    for name, r in (("daemons, as configured", ls), ("daemons, [sim] low_latency = false", ls_off),
                    ("daemons, [sim] batch = false", ls_unbatched),
                    *(("floor: the exchange, no work", p) for p in peers)):
        print(f"  {name:<34} {'on' if r['low_latency'] else 'off':>11} {r['frames_per_s']:>9.0f} "
              f"{r['realtime_factor']:>11.1f}x {r.get('cases', '-'):>6} {r['best_frames_per_s']:>6.0f}  "
              + " ".join(f"{v:.0f}" for v in r["runs_frames_per_s"]))
    print(f"real time: assignment -> all READY over {rt['samples']} assignments ({rt['other_case']} left out): "
          f"p50 {rt['p50_ms']} ms, p99 {rt['p99_ms']} ms, max {rt['max_ms']} ms")
    share = ls["frames_per_s"] / peers[0]["frames_per_s"]
    print(f"the daemons ran at {share:.0%} of the floor (both with the low-latency request)")
    cpu = ls.get("cpu_us_per_frame", {})
    print(f"\n{'daemon':<12} {'peak RSS':>9} {'CPU per frame':>14}  (the median game as configured)")
    for n, v in rss.items():
        print(f"{n:<12} {v:>7.1f} MB {cpu.get(n, 0):>11} µs")
    print(f"{'all':<12} {'':>9} {sum(cpu.values()):>11} µs")
    targets = {"realtime_factor_ge_60": ls["realtime_factor"] >= 60,
               "floor_share_ge_75pct": share >= 0.75,
               "ready_p99_le_5ms": rt["p99_ms"] is not None and rt["p99_ms"] <= 5.0,
               "rss_le_80mb": bool(rss) and max(rss.values()) <= 80.0}
    print("\ntargets: " + ", ".join(f"{k} {'PASS' if v else 'FAIL'}" for k, v in targets.items()))
    if args.json:
        print(json.dumps({"lockstep": ls, "lockstep_low_latency_off": ls_off, "lockstep_batch_off": ls_unbatched,
                          "floor": peers, "ready": rt,
                          "floor_share": round(share, 3), "peak_rss_mb": rss, "targets": targets}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
