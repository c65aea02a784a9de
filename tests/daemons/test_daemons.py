"""The daemons as real processes over Zenoh (unix-socket endpoints): a lockstep game that executes cases, a
clean SIGTERM of everyone, and daemons that refuse a bad config (crashes and restarts: tests/daemons/test_crashes.py).

Every test has a timeout, and its children are stopped (SIGTERM, then SIGKILL) in a ``finally``."""

from __future__ import annotations

import asyncio
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from casecoord.cases.library import load_library
from casecoord.config.field import FieldConfig
from casecoord.config.network import protocol_settings
from casecoord.net.bus import Inbox, Keys
from casecoord.net.node import WakeLatency
from casecoord.net.team import load_team
from casecoord.protocol.messages import Abort, Message
from lab.launch.daemon_runs import play_zenoh
from lab.launch.processes import Processes, unix_endpoint
from lab.launch.router import Router
from lab.launch.teamfile import LabTeam, daemon_commands, write_team
from lab.sim.game import play
from lab.watch.logs import read_log
from tests.support import ROOT, a_team, next_message, short_dir

KEYS = Keys("blue")
pytestmark = pytest.mark.timeout(180)








async def alive_set(inbox: Inbox, want: set[str], timeout: float, present: set[str]) -> set[str]:
    """Follow liveliness changes until ``present`` equals ``want``."""
    end = time.monotonic() + timeout
    while present != want and time.monotonic() < end:
        for key, change in await inbox.get(timeout=0.2):
            who = "/".join(key.split("/")[-2:])
            (present.add if change == b"+" else present.discard)(who)
    assert present == want, f"alive: {sorted(present)}, wanted {sorted(want)}"
    return present


def test_lockstep_game_executes_cases_and_agrees_with_inproc(tmp_path: Path) -> None:
    minutes = 2.0
    messaging, coord = protocol_settings("reliable")
    z = play_zenoh(FieldConfig(), "cbr", minutes, 1, messaging, coord=coord, workdir=short_dir(tmp_path))
    assert z.engine["engine"] == "zenoh"
    assert z.cases["started"] >= 1 and z.cases["succeeded"] >= 1, z.cases
    assert z.cases["aborted"]["network"] == 0  # lossless: nothing may be lost between the processes
    # the per-case table from the daemons' reports adds up to the totals
    assert sum(e["retrieved"] for e in z.cases_by_id.values()) == z.cases["started"]
    assert sum(e["succeeded"] for e in z.cases_by_id.values()) == z.cases["succeeded"]
    for k, v in z.cases["aborted"].items():
        assert sum(e["aborted"].get(k, 0) for e in z.cases_by_id.values()) == v, (k, z.cases_by_id)
        assert sum(sum(e["reasons"].get(k, {}).values()) for e in z.cases_by_id.values()) == v, z.cases_by_id
    assert z.engine["skipped"] == 0  # every participant answered every frame
    # fieldsim held the PM QoS request exactly when it may write the kernel's file ([sim] low_latency is on)
    assert z.engine["low_latency"] == os.access(WakeLatency.PATH, os.W_OK)
    inproc, _ = play(load_library([ROOT / "cases"]), FieldConfig(), "cbr", minutes, 1, messaging, coord=coord)
    # the same settings on both engines: the same game up to message timing, so close figures
    for a, b in ((sum(z.kicks.values()), sum(inproc.kicks.values())), (z.cases["started"], inproc.cases["started"])):
        assert abs(a - b) <= max(4, 0.5 * b), (z.kicks, inproc.kicks, z.cases, inproc.cases)
    assert z.messages["sent"] == pytest.approx(inproc.messages["sent"], rel=0.1)


def test_sigterm_stops_every_daemon_cleanly(tmp_path: Path) -> None:
    _, endpoint, path, key, procs = a_team(tmp_path, lockstep=False, speed=4.0)
    want = {"robot/1", "robot/2", "retriever/1", "fieldsim/field"}

    async def scenario() -> dict[str, int]:
        async with Router((endpoint,), "blue", key=key) as router:
            alive = router.bus.watch(KEYS.alive("*", "*"))
            clock = router.bus.subscribe(KEYS.clock)
            procs.start(daemon_commands(path, ("1", "2"), fieldsim_args=("--realtime",)))
            present = await alive_set(alive, want, 60, set())
            assert await clock.get(timeout=10), "fieldsim publishes its clock"
            for junk in (b"\x00\xff", b"[1, 2]", b'{"op": "explode"}', b'{"op": "trial", "id": 1, "seed": "x"}',
                         b'{"op": "trial", "id": "t", "seed": 1, "robots": [["1", 0]], "ball": [0, 0]}',
                         b'{"op": "report", "id": [1]}'):
                router.bus.put(KEYS.control, junk)  # unsigned: refused
                router.bus.put(KEYS.control, router.auth.sign(KEYS.control, junk, time.time()))  # signed, still bad
            trial = b'{"op": "trial", "id": "t", "seed": 1, "robots": [["1", 0, 0, 0]], "ball": [0, 0]}'
            router.bus.put(KEYS.control, trial)  # a well-formed trial op, unsigned: a forgery
            reports = await router.collect(want, timeout=10)
            assert {r["role"] for r in reports.values()} == {"robot", "retriever", "fieldsim"}
            assert reports["fieldsim/field"]["t"] > 0 and not procs.failed()
            codes = procs.stop(grace=10)
            await alive_set(alive, set(), 5, present)  # every token is gone
            return codes

    try:
        codes = asyncio.run(scenario())
    finally:
        procs.stop()
    assert codes == {n: 0 for n in procs.procs}, codes
    for p in procs.procs.values():  # no leftover process
        assert p.poll() is not None
        with pytest.raises(ProcessLookupError):
            os.kill(p.pid, 0)


def test_daemons_refuse_a_bad_config_with_the_full_report(tmp_path: Path) -> None:
    cases = tmp_path / "cases"
    cases.mkdir()
    (cases / "bad.yaml").write_text("- id: broken\n  roles: [tm1]\n")
    path = write_team(tmp_path / "team", LabTeam("unixsock-stream//tmp/nowhere.sock", cases=(str(cases),)))
    for cmd in daemon_commands(path, ("1",)).values():
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert r.returncode == 2, (cmd, r.stderr)
        assert "bad.yaml" in r.stderr and "refusing to start" in r.stderr
    (tmp_path / "team" / "team.toml").write_text('[team]\nrobots = ["1", "2"]\nretriever = "3"\n')
    r = subprocess.run([sys.executable, "-m", "robotd", "--config", str(path), "--robot", "1"],
                       capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert r.returncode == 2 and "retriever '3' is not one of the robots" in r.stderr


def test_trials_over_the_daemons_agree_with_inproc(tmp_path: Path) -> None:
    """A couple of dozen trials of experiment 1 on the paper's lossy channel, on both engines: the same seeded
    situations, the same protocol, so close outcome counts."""
    from casecoord.config.network import ChannelConfig
    from lab.launch.daemon_runs import run_trials_zenoh
    from lab.sim.presets import PAPER_CHANNEL
    from lab.sim.trials import run_trials

    lib = load_library([ROOT / "cases"])
    messaging, coord = protocol_settings("simple")
    channel = ChannelConfig(**PAPER_CHANNEL)
    n = 20
    z = run_trials_zenoh(lib, FieldConfig(), n, messaging, channel, 1, coord, workdir=short_dir(tmp_path))
    i = run_trials(lib, FieldConfig(), n, messaging, channel, 1, coord)
    zc, ic = z.counts(), i.counts()
    assert sum(zc.values()) == n and [r.placed for r in z.results] == [r.placed for r in i.results]
    assert abs(zc["success"] - ic["success"]) <= 4, (zc, ic)
    assert not any(r.stuck for r in z.results)
    # messages per simulated second: a trial that ends differently runs longer, the rate stays the protocol's
    rate = [r.traffic["sent"] / sum(t.seconds for t in r.results) for r in (z, i)]
    assert rate[0] == pytest.approx(rate[1], rel=0.15), rate


def test_a_three_robot_teams_trials_over_the_daemons(tmp_path: Path) -> None:
    """Experiment 1 with a third robot standing elsewhere, over the daemons: the same seeded situations as in
    process, each case played by two of the three and judged on them, nobody left stuck."""
    from casecoord.config.network import ChannelConfig
    from lab.launch.daemon_runs import run_trials_zenoh
    from lab.sim.trials import run_trials

    lib = load_library([ROOT / "cases"])
    messaging, coord = protocol_settings("reliable")
    n = 8
    z = run_trials_zenoh(lib, FieldConfig(), n, messaging, ChannelConfig(), 4, coord, workdir=short_dir(tmp_path),
                         robots=3)
    i = run_trials(lib, FieldConfig(), n, messaging, ChannelConfig(), 4, coord, robots=3)
    assert z.robots == 3 and z.as_json()["robots"] == 3
    assert [r.placed for r in z.results] == [r.placed for r in i.results]
    assert all(len(r.players) == 2 and set(r.players) <= {"1", "2", "3"} for r in z.results)
    assert not any(r.stuck for r in z.results) and all(r.agreed for r in z.results)
    assert sum(set(a.players) == set(b.players) for a, b in zip(z.results, i.results, strict=True)) >= n - 2
    assert any("3" in r.players for r in z.results)  # seed 4: robot 3 is the cheaper one in two of the trials
    assert abs(z.counts()["success"] - i.counts()["success"]) <= 2, (z.counts(), i.counts())


def test_a_robot_refuses_a_coordinator_with_another_library(tmp_path: Path) -> None:
    """Robot 2 was given a library that lacks one play: its digest differs, so it refuses every assignment
    (an Abort with reason ``refused``) and its log says why."""
    import shutil

    base = short_dir(tmp_path)
    endpoint = unix_endpoint(base)
    other = base / "cases-2"
    shutil.copytree(ROOT / "cases", other)
    (other / "single.yaml").unlink()
    path = write_team(base / "team", LabTeam(endpoint))
    path2 = write_team(base / "team-2", LabTeam(endpoint, cases=(str(other),)))
    key = load_team(path).key
    (base / "team-2" / "team.key").write_bytes((base / "team" / "team.key").read_bytes())  # one team, one key
    procs = Processes(base / "logs")
    commands = daemon_commands(path, ("1", "2"))
    commands["robotd.2"] = daemon_commands(path2, ("2",))["robotd.2"]

    async def scenario() -> Message:
        async with Router((endpoint,), "blue", key=key) as router:
            coord = router.bus.subscribe(KEYS.coord("2", "*"))
            procs.start(commands)
            return await next_message(coord, lambda m: isinstance(m, Abort) and m.reason == "refused", 90, key)

    try:
        abort = asyncio.run(scenario())
    finally:
        codes = procs.stop()
    assert abort.origin == "2"
    log = procs.log_tail("robotd.2", 400)
    assert "assignment refused" in log and "why=digest" in log
    assert all(c == 0 for c in codes.values()), procs.explain(codes)


def test_casecoord_up_runs_the_team_and_stops_it(tmp_path: Path) -> None:
    base = short_dir(tmp_path)
    path = write_team(base / "team", LabTeam(unix_endpoint(base)))
    r = subprocess.run([sys.executable, "-m", "lab.cli", "up", "--config", str(path), "--lockstep", "--minutes", "0.5",
                        "--logs", str(base / "logs")], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "finished: 30.0 s simulated" in r.stdout
    assert "stopped: fieldsim 0, retrieverd 0, robotd.1 0, robotd.2 0" in r.stdout
    assert (base / "logs" / "robotd.1.log").read_text().count("up role=robot") == 1
    # what it ran, to watch: the replay page and the MCAP log in its logs folder
    assert f"replay.html: {base / 'logs' / 'replay.html'}" in r.stdout and "game.mcap: " in r.stdout
    page = (base / "logs" / "replay.html").read_text()
    scene = json.loads(re.search(r'<script type="application/json" id="scene">(.*?)</script>', page, re.S)[1])
    (team,) = scene["teams"]
    assert [r["id"] for r in team["robots"]] == ["1", "2"]
    assert team["frames"][-1][0] >= 29.0 and len(team["frames"]) >= 140
    assert {s[3] for s in team["states"]} >= {"ADAPT", "WAIT_AT_POS"} and team["executions"]
    rows = read_log(base / "logs" / "game.mcap")
    assert [x["case"] for x in rows if x.get("event") == "execution"] == [e["case"] for e in team["executions"]]
    from tests.support.foxglove import read_topics

    scenes = read_topics(base / "logs" / "game.mcap")["/scene"]  # Foxglove's scene, decoded with its schema
    assert len(scenes) >= 100 and {e.id for e in scenes[-1][1].entities} >= {"robot/1", "robot/2", "ball"}


def test_casecoord_up_stopped_while_starting_is_a_clean_stop(tmp_path: Path) -> None:
    import signal

    base = short_dir(tmp_path)
    path = write_team(base / "team", LabTeam(unix_endpoint(base)))
    p = subprocess.Popen([sys.executable, "-m", "lab.cli", "up", "--config", str(path), "--lockstep",
                          "--logs", str(base / "logs")], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         cwd=ROOT)
    first = p.stdout.readline()  # the daemons were just started
    assert first.startswith("casecoord up: fieldsim, retrieverd"), first
    p.send_signal(signal.SIGTERM)
    out = first + p.communicate(timeout=60)[0]
    assert p.returncode == 0, out
    assert "Traceback" not in out and "replay.html: " in out and "game.mcap: " in out
