"""fieldsim speed: frames per second of the bare world step, and of a whole scripted game, over 60 simulated
minutes, for 2 robots and for 4 robots against 2 scripted opponents.

Prints a table and, with ``--json``, one JSON object of the figures as the last line. "world step" times only
``World.step`` (physics, collisions, holding, lines); "game loop" adds the scripted players and the referee.
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
import time
from pathlib import Path
from typing import Any

from casecoord.config.field import FieldConfig
from fieldsim.field import paper_lineup
from fieldsim.referee import Referee
from fieldsim.scripted import ScriptedTeam, opponents_for
from fieldsim.world import World

ROOT = Path(__file__).resolve().parent.parent


def run(robots: int, opponents: int, minutes: float, seed: int) -> dict[str, Any]:
    config = FieldConfig()
    world = World(config, paper_lineup(robots, opponents), seed=seed)
    world.place_ball(0.0, 0.0)
    referee = Referee(world)
    team = ScriptedTeam(world)
    opps, eyes = opponents_for(world, seed)
    frames = round(minutes * 60 / config.sim.dt)
    step = world.step
    observe = referee.observe
    clock = time.perf_counter
    in_step = 0.0
    gc.collect()
    gc.disable()
    try:
        t0 = clock()
        for _ in range(frames):
            team.act()
            if eyes is not None:
                eyes.update()
            for o in opps:
                o.act()
            s0 = clock()
            events = step()
            in_step += clock() - s0
            observe(events)
        total = clock() - t0
    finally:
        gc.enable()
    sim_s = frames * config.sim.dt
    kicks = sum(v for c in referee.counts.values() for k, v in c.items() if k.startswith("kick_"))
    return {
        "robots": robots, "opponents": opponents, "frames": frames, "sim_minutes": minutes,
        "world_step_fps": frames / in_step, "world_step_us": in_step / frames * 1e6,
        "world_realtime_factor": sim_s / in_step,
        "loop_fps": frames / total, "loop_realtime_factor": sim_s / total, "wall_s": total,
        "kicks": kicks, "events": len(referee.log),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--minutes", type=float, default=60.0, help="simulated minutes per setting (default 60)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object, last line")
    args = parser.parse_args(argv)

    rows = [run(2, 0, args.minutes, args.seed), run(4, 2, args.minutes, args.seed)]
    head = (f"{'setting':<22} {'frames':>8} {'world step':>12} {'µs/frame':>9} {'x real time':>12} "
            f"{'game loop':>11} {'x real time':>12} {'kicks':>6}")
    print(head)
    print("-" * len(head))
    for r in rows:
        name = f"{r['robots']} robots" + (f" + {r['opponents']} opponents" if r["opponents"] else "")
        print(f"{name:<22} {r['frames']:>8} {r['world_step_fps']:>10,.0f}/s {r['world_step_us']:>9.1f} "
              f"{r['world_realtime_factor']:>11,.0f}x {r['loop_fps']:>9,.0f}/s {r['loop_realtime_factor']:>11,.0f}x "
              f"{r['kicks']:>6}")
    target = rows[0]["world_step_fps"] >= 50_000
    print(f"\ntarget: world step >= 50,000 frames/s with 2 robots: {'PASS' if target else 'FAIL'}")
    if args.json:
        print(json.dumps({"rows": rows, "targets": {"world_step_2_robots_ge_50k_fps": target}}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
