"""``casecoord up``: the team's daemons as children, a live status line, and a clean stop on Ctrl-C; the replay
and the log of what it saw, in its logs folder.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import signal
import sys
import time
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from casecoord.config.loading import one_line
from casecoord.net.bus import EXIT_WEDGED, Bus, Keys
from casecoord.net.node import join_bus, team_or_say
from lab.launch.processes import Processes
from lab.launch.router import AclError, Router
from lab.launch.teamfile import daemon_commands
from lab.watch.logs import write_log
from lab.watch.replay import write_replay
from lab.watch.scene import (
    SceneRecorder,
    ZenohFeed,
    drain_scene,
    scene_json,
    scene_rows,
    size_text,
    watch_scene,
)
from lab.watch.status import Arrivals, up_line, watch_status


def up(args: Any) -> int:
    """``casecoord up``: the team's daemons as children, a live status line, and a clean stop on Ctrl-C. It runs
    the team's router itself (over TLS too, as ``router`` with the team's access control), or with
    ``--no-router`` joins the one in ``[bus] connect`` as ``lab``, waiting for it like the daemons do. Exit 0
    when stopped or the game ended, 1 when a daemon failed, 2 for a config or usage that cannot work, 3 when
    the network cannot be joined."""
    who = "casecoord up"
    team = team_or_say(args.config, who)
    if team is None:
        return 2
    if args.no_fieldsim and args.minutes is not None:
        print(f"{who}: --minutes ends fieldsim's game; with --no-fieldsim nothing would end it (stop with Ctrl-C)",
              file=sys.stderr)
        return 2
    tf = team.file
    keys = Keys(team.name)
    lockstep = args.lockstep or (tf.sim.lockstep and not args.realtime)
    fs_args: list[str] = ["--lockstep"] if args.lockstep else (["--realtime"] if args.realtime else [])
    if args.speed is not None:
        fs_args += ["--speed", str(args.speed)]
    if args.minutes is not None:
        fs_args += ["--minutes", str(args.minutes)]
    commands = daemon_commands(Path(args.config).resolve(), tf.team.robots, fieldsim=not args.no_fieldsim,
                               fieldsim_args=tuple(fs_args), coordinators=tf.team.candidates,
                               gamecontroller=args.gamecontroller)
    one_host_lockstep = lockstep and not args.no_fieldsim  # what pin and batch are for
    procs = Processes(Path(args.logs), pin=tf.sim.pin and one_host_lockstep, batch=tf.sim.batch and one_host_lockstep,
                      respawn=2)
    procs.finite.add("fieldsim")  # it ends by itself, with exit 0, when its game is over
    tty = sys.stdout.isatty()
    arrivals = Arrivals(tf.team.robots) if args.no_fieldsim else None

    def say(line: str, err: bool = False) -> None:
        print(("\n" if tty else "") + line, file=sys.stderr if err else sys.stdout, flush=True)

    async def main() -> int:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, stop.set)
        if args.no_router:
            bus = Bus(tf.bus, identity="lab")
        else:
            try:  # where the daemons connect
                bus = Router(tf.bus.connect or ("tcp/127.0.0.1:7447",), team.name, key=team.key,
                             tls=Path(tf.bus.tls) if tf.bus.tls else None).bus
            except (AclError, ValidationError) as exc:
                print(f"{who}: refusing to start: {exc if isinstance(exc, AclError) else one_line(exc)}",
                      file=sys.stderr)
                return 2
        failed = await join_bus(bus, stop, who)
        if failed is not None:
            return failed
        reports = bus.subscribe(keys.report("*", "*"))
        state: dict[str, Any] = {}

        def first(rid: str) -> None:
            say(f"{who}: the first perception from robot {rid} came (field time {arrivals.t:.1f} s)")

        watcher = asyncio.create_task(watch_status(bus, keys, state, team.key, arrivals, first))

        scene = SceneRecorder(team.name, f"team {team.name} ({tf.play.mode})", [(r, "own") for r in tf.team.robots],
                              team.library, team.field, team.coord, limit=UP_SCENE_LIMIT)
        feed = ZenohFeed(scene, keys, team.key, tf.team.retriever)
        scenes = asyncio.create_task(watch_scene(bus, feed, perceptions=args.no_fieldsim))
        code, last = 0, 0.0
        try:
            procs.start(commands)
            print(f"{who}: {', '.join(commands)} (logs in {procs.logs})")
            if arrivals is not None:
                print(f"{who}: no fieldsim: waiting for perceptions from a real field on "
                      f"{keys.perception('<id>')} for robots {', '.join(tf.team.robots)}; the robots answer on "
                      f"{keys.command('<id>')}", flush=True)
            while not stop.is_set():
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(stop.wait(), 0.5)
                final = next((json.loads(d) for _, d in reports.drain() if b'"final":true' in d), None)
                if final is not None:
                    k = final["kicks"]
                    say(f"finished: {final['t']:.1f} s simulated in {final['wall_s']:.1f} s; kicks: "
                        f"{k.get('pass', 0)} to pass, {k.get('to_goal', 0)} to goal, {k.get('free', 0)} free balls")
                    break
                for name in procs.respawn_wedged():
                    say(f"{who}: {name}'s Zenoh session wedged at its start (exit {EXIT_WEDGED}): started again")
                dead = procs.failed()
                if dead:
                    name, rc = next(iter(dead.items()))
                    say(f"{who}: {name} exited with {rc}:\n{procs.log_tail(name)}", err=True)
                    code = rc if rc in (2, 3) else 1
                    break
                fs = procs.procs.get("fieldsim")
                if fs is not None and fs.poll() == 0:  # the game ended, and its final report was missed
                    say("finished: fieldsim ended its game")
                    break
                now = time.monotonic()
                if tty:
                    print("\r" + up_line(state, arrivals, now).ljust(100), end="", flush=True)
                elif now - last >= 5.0:
                    print(up_line(state, arrivals, now), flush=True)
                    last = now
        finally:
            watcher.cancel()
            scenes.cancel()
            codes = procs.stop()
            drain_scene(feed)
            await bus.close()  # one that times out leaves its thread: the command ends with leave_process
        print(("\n" if tty and code == 0 else "") + "stopped: " + ", ".join(f"{n} {c}" for n, c in codes.items())
              + (" (-15: ended by the stop while still starting)" if -signal.SIGTERM in codes.values() else ""))
        print(f"writing {procs.logs / 'replay.html'} and game.mcap ({len(scene.frames)} frames) ...", flush=True)
        for line in write_up_scene(scene, procs.logs, f"casecoord up: team {team.name}", team.field.field):
            print(line)
        for n in sorted(procs.hung):
            print(f"{n} did not stop within 5 s and was killed; its threads' stacks are in {procs.logs / n}.log")
        # a daemon that our SIGTERM found still starting (before its handler) ends by it: a clean stop too
        return code if code or all(c in (0, -signal.SIGTERM) for c in codes.values()) else 1

    return asyncio.run(main())


UP_SCENE_LIMIT = 500_000  # items kept per list of the scene (frames: 5 a second, so the last 27 hours)


def write_up_scene(scene: Any, logs: Path, title: str, geometry: Any) -> list[str]:
    """``casecoord up``'s record of what it ran, in its logs folder: ``replay.html`` and ``game.mcap``; the
    lines to print (a failure to write is one line, not a traceback)."""
    data = scene_json(title, geometry, [scene.data()])
    out = []
    for name, write in (("replay.html", lambda p: write_replay(data, p)),
                        ("game.mcap", lambda p: write_log(p, scene_rows(data), data))):
        path = logs / name
        try:
            write(path)
            out.append(f"{name}: {path} ({size_text(path.stat().st_size)})")
        except OSError as exc:
            out.append(f"{name}: could not write {path}: {exc.strerror or exc}")
    return out
