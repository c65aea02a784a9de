"""Experiments 1 and 2 over the daemons: ``casecoord trials --engine zenoh`` and ``casecoord game --engine
zenoh``, a router in this process and the team as processes, in lockstep, judged as in process.
"""

from __future__ import annotations

import asyncio
import math
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from casecoord.cases.library import load_library
from casecoord.cases.trialset import TRIAL_LIMIT, trial_library
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.config.network import ChannelConfig, MessagingConfig
from casecoord.config.retrieval import RetrievalConfig
from casecoord.domain.machines import RobotState
from casecoord.net.bus import Bus, Keys
from casecoord.net.team import load_team
from lab.launch.processes import Processes, unix_endpoint
from lab.launch.router import Router
from lab.launch.teamfile import ROOT, LabTeam, daemon_commands, write_team
from lab.sim.casetable import cases_by_id, execution_rows, outcome_rows
from lab.sim.game import ModeResult, case_counts, mode_summary
from lab.sim.trials import TrialsReport, judge, trial_setup
from lab.watch.scene import (
    SceneRecorder,
    ZenohFeed,
    drain_scene,
    reconcile_scene,
    watch_scene,
)
from lab.watch.status import watch_status


def play_zenoh(config: FieldConfig, mode: str, minutes: float, seed: int, messaging: MessagingConfig | None = None,
               channel: ChannelConfig | None = None, coord: CoordinationConfig | None = None,
               cases: tuple[str, ...] = (str(ROOT / "cases"),), workdir: Path | None = None,
               timeout: float | None = None, retrieval: RetrievalConfig | None = None,
               extra: Callable[[Path], dict[str, list[str]]] | None = None, budget: str = "off",
               low_latency: bool = True, progress: Callable[[float, int, int], None] | None = None,
               scene: Any = None, robots: tuple[str, ...] = ("1", "2"), goalkeeper: str | None = None,
               batch: bool = True) -> ModeResult:
    """One game in one mode over the daemons in lockstep (``robots``: the team's ids, 1 to 7); a
    :class:`lab.sim.game.ModeResult` like the in-process engine's.

    ``extra``: more processes to run beside the daemons (their commands by name, given the team config; e.g.
    ``casecoord intrude``): they start first, and the daemons once each has declared its liveliness token
    ``alive/tool/<name>`` (ready to watch the game); they must end by themselves, before the game does.
    ``low_latency``: ``[sim] low_latency``; ``batch``: ``[sim] batch``. ``progress(sim seconds, cases started,
    kicks)``: called twice a second (wall) from fieldsim's clock and the coordinator's announcements. ``scene``: a
    :class:`lab.watch.scene.SceneRecorder` that records the game from what the daemons put on Zenoh (fieldsim's true
    states, team states, coordination messages)."""
    with tempfile.TemporaryDirectory(prefix="casecoord-") as tmp:
        base = Path(workdir or tmp)
        endpoint = unix_endpoint(Path(tmp))
        path = write_team(base / mode, LabTeam(
            endpoint, peer=True, mode=mode, messaging=messaging, coord=coord, seed=seed, channel=channel,
            config=config, minutes=minutes, cases=cases, retrieval=retrieval, budget=budget,
            low_latency=low_latency, batch=batch, robots=robots, goalkeeper=goalkeeper))
        team = load_team(path)
        robots = team.file.team.robots
        procs = Processes(base / mode / "logs", pin=team.file.sim.pin, batch=team.file.sim.batch, respawn=2)
        procs.finite.add("fieldsim")  # it exits 0 once its final report is out
        scene_feed = None
        if scene is not None:
            scene_feed = ZenohFeed(scene, Keys(team.name), team.key, team.file.team.retriever)

        async def run() -> tuple[dict[str, Any], dict[str, dict[str, Any]], float]:
            async with Router((endpoint,), team.name, mode="peer", key=team.key) as router:
                scenes = asyncio.create_task(watch_scene(router.bus, scene_feed)) if scene_feed else None
                await asyncio.sleep(0)  # subscribed before the first frame
                extras = extra(path) if extra else {}
                for name, cmd in extras.items():  # first: a lockstep game may be over in seconds
                    procs.finite.add(name)
                    procs.spawn(name, cmd)
                await router.wait_alive({f"tool/{name}" for name in extras}, 60.0, procs)
                t0 = time.perf_counter()
                procs.start(daemon_commands(path, robots))
                watch = asyncio.create_task(_report_progress(router.bus, Keys(team.name), team.key, progress)) \
                    if progress is not None else None
                started = asyncio.create_task(_cpu_once_alive(router, procs, everyone, cpu0))
                try:
                    final = await router.wait_final(timeout or 120 + minutes * 60, procs)
                finally:
                    for task in (watch, scenes, started):
                        if task is not None:
                            task.cancel()
                if scene_feed is not None:
                    drain_scene(scene_feed)
                total = time.perf_counter() - t0
                want = {f"robot/{r}" for r in robots} | {f"retriever/{team.file.team.retriever}"}
                reports = await router.collect(want, 30.0, procs)
                rss.update(procs.peak_rss_mb())
                cpu.update({n: round(c - cpu0.get(n, c), 3) for n, c in procs.cpu_s().items() if n in cpu0})
                return final, reports, total

        rss: dict[str, float] = {}
        cpu0: dict[str, float] = {}
        cpu: dict[str, float] = {}
        everyone = {f"robot/{r}" for r in robots} | {f"retriever/{c}" for c in team.file.team.candidates} | \
            {"fieldsim/field"}

        try:
            final, reports, total = asyncio.run(run())
        finally:
            codes = procs.stop()
        bad = {n: c for n, c in codes.items() if c != 0}
        if bad:
            raise RuntimeError(f"daemons did not exit cleanly: {bad}")
    ret = reports[f"retriever/{team.file.team.retriever}"]
    records = ret["records"]  # the newest RECORDS_KEPT; the counts are from the totals, which count them all
    library = load_library(cases, config, retrieval)  # the daemons' library, for the roles of the records
    cases = case_counts(ret["records_total"], Counter(ret["totals"]))
    executions = execution_rows(records, library)
    robot_outcomes = outcome_rows({r: reports[f"robot/{r}"].get("outcomes", []) for r in robots
                                   if f"robot/{r}" in reports})
    traffic = [r["traffic"] for r in reports.values()]
    sent = sum(t["sent"] for t in traffic)
    size = sum(t["bytes"] for t in traffic)
    per = {"messages": round(sent / len(robots) / minutes, 1), "bytes": round(size / len(robots) / minutes, 1)}
    packets = sum(t.get("packets", 0) for t in traffic)
    result = ModeResult(mode, minutes, final["kicks"], cases,
                        {"sent": sent, "bytes": size, "dropped": sum(t["dropped"] for t in traffic), "packets": packets,
                         "budget": 1200 * minutes / 20 if budget == "spl" else None},
                        final["wall_s"], per,
                        engine={"engine": "zenoh", "wall_total_s": round(total, 3), "skipped": final["skipped"],
                                "stale": final["stale"], "frames": final["frames"], "peak_rss_mb": rss,
                                "cpu_s": cpu,
                                "low_latency": final.get("low_latency", False),
                                "rejected": {n: r["traffic"].get("rejected", {}) for n, r in reports.items()},
                                "duplicates": {n: r["traffic"].get("duplicates", 0) for n, r in reports.items()},
                                "highest_seq": {n: r["traffic"].get("highest_seq", {}) for n, r in reports.items()},
                                "inbox_overflow": {n: r.get("inbox_overflow", 0) for n, r in reports.items()},
                                "control_rejected": {**{n: r.get("control_rejected", {}) for n, r in reports.items()},
                                                     "fieldsim/field": final.get("control_rejected", {})}},
                        cases_by_id=cases_by_id(executions, robot_outcomes))
    if scene is not None:
        reconcile_scene(scene, records, {r: reports[f"robot/{r}"].get("outcomes", []) for r in robots
                                         if f"robot/{r}" in reports})
        scene.summary = mode_summary(result)
    return result


async def _cpu_once_alive(router: Router, procs: Processes, want: set[str], into: dict[str, float]) -> None:
    """Each daemon's CPU time once all have declared their tokens (imports and sessions done, the game about to
    start): the game's own CPU is what they spend after it."""
    while not want <= router.alive:
        await asyncio.sleep(0.005)
    into.update(procs.cpu_s())


async def _report_progress(bus: Bus, keys: Keys, key: bytes | None, progress: Callable[[float, int, int], None]
                           ) -> None:
    state: dict[str, Any] = {}
    watcher = asyncio.create_task(watch_status(bus, keys, state, key))
    try:
        while True:
            await asyncio.sleep(0.5)
            progress(state.get("t", 0.0), len(state.get("executions", ())), sum(state.get("kicks", {}).values()))
    finally:
        watcher.cancel()


def run_trials_zenoh(library: Any, config: FieldConfig, n: int, messaging: MessagingConfig, channel: ChannelConfig,
                     seed: int, coord: CoordinationConfig | None = None, progress: Any = None,
                     cases: tuple[str, ...] = (str(ROOT / "cases"),), workdir: Path | None = None,
                     scene: SceneRecorder | None = None, robots: int = 2) -> TrialsReport:
    """Experiment 1 over the daemons in lockstep: the same seeded trials as :func:`lab.sim.trials.run_trials` (a team
    of ``robots``), each set up in fieldsim and in fresh brains by a ``trial`` control message, run until the
    coordinator's execution ended and every robot is back in WAIT_INFO (or the trial limit), and judged the same
    way. ``scene``: a :class:`lab.watch.scene.SceneRecorder` that records them one after the other, from what the
    daemons put on Zenoh."""
    lib = trial_library(library)
    with tempfile.TemporaryDirectory(prefix="casecoord-") as tmp:
        base = Path(workdir or tmp)
        endpoint = unix_endpoint(Path(tmp))
        path = write_team(base / "trials", LabTeam(endpoint, peer=True, messaging=messaging, coord=coord, seed=seed,
                          channel=channel, config=config, cases=cases, retrieval=library.retrieval,
                          robots=tuple(str(k) for k in range(1, robots + 1))))
        team = load_team(path)
        ids, me = team.file.team.robots, team.file.team.retriever
        procs = Processes(base / "trials" / "logs", pin=team.file.sim.pin, batch=team.file.sim.batch, respawn=2)
        everyone = {f"robot/{r}" for r in ids} | {f"retriever/{me}", "fieldsim/field"}
        results, traffic = [], Counter()
        scene_feed = None
        if scene is not None:
            scene_feed = ZenohFeed(scene, Keys(team.name), team.key, me)

        async def one(router: Router, k: int) -> Any:
            entry, ball, specs, run_seed = trial_setup(lib, config, k, seed, robots)
            tid = f"t{k}"
            if scene_feed is not None:
                drain_scene(scene_feed)
                scene.close_open(scene.t, "the trial ended")
                start = scene.t + 2.0 if k else 0.0
                scene_feed.offset, scene_feed.last = start, start
                scene.note(start, "run", f"trial {k + 1}: the ball placed for {entry.id}")
                scene.next_sample = -math.inf
            await router.control({"op": "trial", "id": tid, "seed": run_seed, "ball": list(ball),
                                  "robots": [[s.id, s.x, s.y, s.theta] for s in specs], "limit": TRIAL_LIMIT},
                                 everyone, tid, procs=procs)
            for attempt in range(100_000):
                router.put_control({"op": "run"})
                if attempt:  # the execution ended, the robots were still finishing: a little more play
                    await asyncio.sleep(0.02)
                end = time.monotonic() + 60 + TRIAL_LIMIT
                while True:
                    try:
                        await router.wait_for({f"retriever/{me}", "fieldsim/field"},
                                              (f"{tid}:ended", f"{tid}:limit"), timeout=2.0, procs=procs)
                        break
                    except TimeoutError:
                        if time.monotonic() > end:
                            raise
                        router.put_control({"op": "run"})  # in case the run was lost
                pid = f"{tid}:pause{attempt}"
                got = await router.control({"op": "pause", "id": pid}, {"fieldsim/field"}, pid, procs=procs)
                got.update(await router.collect(everyone - {"fieldsim/field"}))  # after the last frame
                states = {r: got[f"robot/{r}"]["state"] for r in ids}
                ret, fs = got[f"retriever/{me}"], got["fieldsim/field"]
                ended = bool(ret["records"]) and bool(ret["records"][0][4])
                back = all(st == RobotState.WAIT_INFO for st in states.values())
                if fs["t"] >= TRIAL_LIMIT - 1e-6 or (ended and back):
                    break
            rec = ret["records"][0] if ret["records"] else None
            outcomes = {r: [(o[2], o[5]) for o in got[f"robot/{r}"]["outcomes"]] for r in ids}
            if scene_feed is not None:
                drain_scene(scene_feed)
                reconcile_scene(scene, ret["records"], {r: got[f"robot/{r}"]["outcomes"] for r in ids},
                                scene_feed.offset)
            for name in (f"robot/{r}" for r in ids):
                traffic["sent"] += got[name]["traffic"]["sent"]
                traffic["bytes"] += got[name]["traffic"]["bytes"]
                traffic["dropped"] += got[name]["traffic"]["dropped"]
            traffic["sent"] += ret["traffic"]["sent"]
            traffic["bytes"] += ret["traffic"]["bytes"]
            traffic["dropped"] += ret["traffic"]["dropped"]
            return judge(k, entry.id, (rec[1], rec[4], rec[6]) if rec else None, fs["t"], outcomes, states,
                         rec[7] if rec else None, tuple(rec[2]) if rec else None)

        async def run() -> None:
            async with Router((endpoint,), team.name, mode="peer", key=team.key) as router:
                procs.start(daemon_commands(path, ids, trials=True))
                await router.wait_alive(everyone, 60, procs)
                scenes = asyncio.create_task(watch_scene(router.bus, scene_feed)) if scene_feed else None
                try:
                    for k in range(n):
                        results.append(await one(router, k))
                        if progress:
                            progress(k, results[-1])
                finally:
                    if scenes is not None:
                        scenes.cancel()

        try:
            asyncio.run(run())
        finally:
            codes = procs.stop()
        bad = {name: c for name, c in codes.items() if c != 0}
        if bad:
            raise RuntimeError(f"daemons did not exit cleanly: {bad}")
    return TrialsReport(results, messaging.mode, channel, seed, traffic, robots)
