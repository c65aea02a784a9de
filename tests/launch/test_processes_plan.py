"""Where the lab puts a one-host team's daemons (lab.launch.processes.cpu_plan) and how it schedules them (batched),
and that it does; what it does with a daemon that will not stop."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lab.launch.processes import Processes, batched, cpu_plan, set_batch

pytestmark = pytest.mark.daemons

TEAM = ["fieldsim", "retrieverd", "robotd.1", "robotd.2"]


def test_cpu_plan() -> None:
    assert cpu_plan(TEAM, [0]) == {}  # one CPU: nobody pinned
    assert cpu_plan(TEAM, [1, 0]) == {"fieldsim": {0}, "retrieverd": {0}, "robotd.1": {1}, "robotd.2": {1}}
    assert cpu_plan([*TEAM, "robotd.3"], [0, 1, 2]) == {"fieldsim": {0}, "retrieverd": {0}, "robotd.1": {1},
                                                       "robotd.2": {2}, "robotd.3": {1}}
    assert cpu_plan(TEAM, range(8)) == {"fieldsim": {0}, "retrieverd": {1}, "robotd.1": {2}, "robotd.2": {3}}
    assert "intruder" not in cpu_plan([*TEAM, "intruder"], [0, 1])  # only the team's daemons
    seven = ["fieldsim", "retrieverd", *(f"robotd.{k}" for k in range(1, 8))]
    # three robots or more on one CPU left: each daemon to the CPU with the least work, fieldsim counting two
    assert cpu_plan(seven[:5], [0, 1]) == {"fieldsim": {0}, "retrieverd": {1}, "robotd.1": {1}, "robotd.2": {0},
                                           "robotd.3": {1}}
    assert cpu_plan(seven, [1, 0]) == {"fieldsim": {0}, "retrieverd": {1}, "robotd.1": {1}, "robotd.2": {0},
                                       "robotd.3": {1}, "robotd.4": {0}, "robotd.5": {1}, "robotd.6": {0},
                                       "robotd.7": {1}}
    assert cpu_plan(seven, [0, 1, 2, 3]) == {"fieldsim": {0}, "retrieverd": {1}, "robotd.1": {2}, "robotd.2": {3},
                                             "robotd.3": {1}, "robotd.4": {2}, "robotd.5": {3}, "robotd.6": {0},
                                             "robotd.7": {1}}
    spl = ["fieldsim", "retrieverd.1", "retrieverd.2", *seven[2:]]  # two coordinator candidates
    assert cpu_plan(spl, [0, 1]) == {"fieldsim": {0}, "retrieverd.1": {1}, "retrieverd.2": {1}, "robotd.1": {0},
                                     "robotd.2": {1}, "robotd.3": {0}, "robotd.4": {1}, "robotd.5": {0},
                                     "robotd.6": {1}, "robotd.7": {0}}
    assert cpu_plan(seven, range(5)) == {"fieldsim": {0}, "retrieverd": {0}, "robotd.1": {1}, "robotd.2": {2},
                                         "robotd.3": {3}, "robotd.4": {4}, "robotd.5": {1}, "robotd.6": {2},
                                         "robotd.7": {3}}


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs to pin to")
def test_the_children_run_where_the_plan_says(tmp_path: Path) -> None:
    procs = Processes(tmp_path, pin=True)
    sleeper = [sys.executable, "-c", "import time; time.sleep(30)"]
    procs.start({"fieldsim": sleeper, "robotd.1": sleeper})
    try:
        want = cpu_plan(["fieldsim", "robotd.1"], os.sched_getaffinity(0))
        assert {n: os.sched_getaffinity(p.pid) for n, p in procs.procs.items()} == want
        procs.kill("robotd.1")
        p = procs.restart("robotd.1")  # a restarted daemon goes back to its CPU
        assert os.sched_getaffinity(p.pid) == want["robotd.1"]
        time.sleep(0.1)
    finally:
        procs.stop()
    unpinned = Processes(tmp_path)
    unpinned.start({"fieldsim": sleeper})
    try:
        assert os.sched_getaffinity(unpinned.procs["fieldsim"].pid) == os.sched_getaffinity(0)
    finally:
        unpinned.stop()


def test_batched() -> None:
    assert [n for n in [*TEAM, "retrieverd.2", "router", "intruder"] if batched(n)] == \
        ["retrieverd", "robotd.1", "robotd.2", "retrieverd.2"]
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    assert set_batch(gone.pid) is False  # already gone: no error, the game goes on


def _policies(pid: int) -> set[int]:
    """The scheduling policy of every thread of ``pid``."""
    return {os.sched_getscheduler(int(t)) for t in os.listdir(f"/proc/{pid}/task")}


def test_the_robots_and_the_retriever_run_as_batch_and_their_threads_too(tmp_path: Path) -> None:
    """``[sim] batch``: the robots and retrieverd are SCHED_BATCH from their start, so the threads they start later
    (Zenoh's) are too; fieldsim keeps the normal policy, and so does everyone without ``batch``."""
    threads = [sys.executable, "-c", "import threading, time\nfor _ in range(3):\n"
               "    threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\nprint('up', flush=True)\n"
               "time.sleep(30)"]
    procs = Processes(tmp_path / "a", batch=True)
    procs.start({"fieldsim": threads, "retrieverd": threads, "robotd.1": threads})
    plain = Processes(tmp_path / "b")
    plain.start({"robotd.1": threads})
    try:
        end = time.monotonic() + 20
        while not all("up" in p.log_tail(n) for p in (procs, plain) for n in p.procs) and time.monotonic() < end:
            time.sleep(0.05)
        got = {n: _policies(p.pid) for n, p in procs.procs.items()}
        assert got == {"fieldsim": {os.SCHED_OTHER}, "retrieverd": {os.SCHED_BATCH}, "robotd.1": {os.SCHED_BATCH}}
        assert all(len(os.listdir(f"/proc/{p.pid}/task")) == 4 for p in procs.procs.values())  # main + 3
        assert _policies(plain.procs["robotd.1"].pid) == {os.SCHED_OTHER}
        procs.kill("robotd.1")
        assert os.sched_getscheduler(procs.restart("robotd.1").pid) == os.SCHED_BATCH  # a restart too
    finally:
        procs.stop()
        plain.stop()


def test_a_child_that_does_not_stop_leaves_its_stacks_in_its_log(tmp_path: Path) -> None:
    procs = Processes(tmp_path)
    stuck = [sys.executable, "-c", "import signal, time\nfrom casecoord.net.node import quit_on_signals\n"
             "quit_on_signals()\nsignal.signal(signal.SIGTERM, signal.SIG_IGN)\nprint('up', flush=True)\n"
             "def wedged():\n    time.sleep(60)\nwedged()"]
    procs.start({"robotd.1": stuck, "robotd.2": [sys.executable, "-c", "import time; time.sleep(60)"]})
    try:
        end = time.monotonic() + 20
        while "up" not in procs.log_tail("robotd.1") and time.monotonic() < end:
            time.sleep(0.05)
    finally:
        codes = procs.stop(grace=1.0)
    assert codes == {"robotd.1": -9, "robotd.2": -15} and procs.hung == {"robotd.1"}
    why = procs.explain(codes)
    assert "robotd.1 (hung, killed)" in why and "robotd.2 (exit -15)" in why
    assert "most recent call first" in why and "in wedged" in why  # where it hung


def test_a_daemon_whose_session_wedged_is_started_again_a_few_times(tmp_path: Path) -> None:
    """A child that exits EXIT_WEDGED (its watchdog found Zenoh's deadlock at its start) is started again, up to
    ``respawn`` times; any other failure, or one more wedge, is reported as it always was."""
    from casecoord.net.bus import EXIT_WEDGED

    marker = tmp_path / "starts"
    once = [sys.executable, "-c", f"import pathlib, sys, time\np = pathlib.Path({str(marker)!r})\n"
            f"n = int(p.read_text()) if p.exists() else 0\np.write_text(str(n + 1))\n"
            f"sys.exit({EXIT_WEDGED}) if n == 0 else time.sleep(30)"]
    always = [sys.executable, "-c", f"import sys; sys.exit({EXIT_WEDGED})"]
    other = [sys.executable, "-c", "import sys; sys.exit(3)"]
    procs = Processes(tmp_path / "logs", respawn=2)
    procs.start({"robotd.1": once, "robotd.2": always, "retrieverd": other})
    try:
        end = time.monotonic() + 30
        while time.monotonic() < end and not (procs.respawned["robotd.2"] == 2 and "robotd.2" in procs.failed()
                                              and marker.exists() and marker.read_text() == "2"):
            procs.respawn_wedged()
            time.sleep(0.05)
        assert marker.read_text() == "2" and procs.procs["robotd.1"].poll() is None  # wedged once, then up
        assert procs.respawned == {"robotd.1": 1, "robotd.2": 2}
        assert procs.failed() == {"robotd.2": EXIT_WEDGED, "retrieverd": 3}
    finally:
        procs.stop()
    assert Processes(tmp_path / "logs").respawn == 0  # only where asked for (the lab's games, casecoord up)
