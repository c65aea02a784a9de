"""bench/soak.py's pieces that decide what a day of play does and how it is judged."""

import random
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from bench import soak
from lab.launch.processes import Processes
from tests.support import ROOT


def test_the_fault_schedule_is_seeded_sorted_and_spread_over_every_hour():
    plan = soak.fault_schedule(3, 4, seed=7)
    assert plan == soak.fault_schedule(3, 4, seed=7) != soak.fault_schedule(3, 4, seed=8)
    assert [t for t, _ in plan] == sorted(t for t, _ in plan) and len(plan) == 12
    assert Counter(int(t // soak.HOUR) for t, _ in plan) == {0: 4, 1: 4, 2: 4}
    assert all(soak.FIRST_FAULT <= t <= 3 * soak.HOUR - soak.FIRST_FAULT for t, _ in plan)
    assert {k for _, k in soak.fault_schedule(24, 3, seed=1)} == set(soak.FAULT_KINDS)
    assert soak.fault_schedule(2, 0, seed=1) == []


def test_a_fault_hits_the_active_coordinator_or_a_robot_off_the_retriever(tmp_path: Path):
    procs = Processes(tmp_path)
    procs.procs["retrieverd"] = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        rng = random.Random(1)
        assert soak.fault_target("coordinator_restart", procs, ("1", "2"), rng) == "retrieverd"
        assert soak.fault_target("robot_restart", procs, ("1", "2", "3"), rng) in ("robotd.2", "robotd.3")
        assert soak.fault_target("robot_restart", procs, ("1",), rng) is None
        procs.procs["retrieverd.2"] = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
        assert soak.active_coordinator(procs) == "retrieverd"
        procs.kill("retrieverd")
        assert soak.active_coordinator(procs) == "retrieverd.2"  # the next candidate running
    finally:
        procs.kill("retrieverd")
        procs.kill("retrieverd.2")
    assert soak.active_coordinator(procs) is None  # none running: nobody to kill


def test_usage_reads_a_running_child_from_proc(tmp_path: Path):
    procs = Processes(tmp_path)
    procs.procs["sleeper"] = p = subprocess.Popen(
        [sys.executable, "-c", "import time; print('up', flush=True); time.sleep(30)"], stdout=subprocess.PIPE)
    try:
        assert p.stdout is not None and p.stdout.readline() == b"up\n"  # the interpreter is loaded, not just exec'd
        u = procs.usage()["sleeper"]
    finally:
        procs.kill("sleeper")
    assert u["rss_mb"] > 1 and u["threads"] >= 1 and u["fds"] >= 3 and u["sockets"] == 0
    assert procs.usage() == {}  # an exited child is not sampled


def test_growth_is_judged_after_the_first_hour():
    assert soak.slope([1.0, 2.0, 3.0]) == pytest.approx(1.0) and soak.slope([5.0]) == 0.0

    def hour(rss: float, fds: int = 30) -> dict:
        return {"d": {"rss_mb": rss, "fds": fds, "threads": 12, "sockets": 7}}

    warm = [hour(60.0), hour(75.0), hour(75.4), hour(75.8)]  # the first hour's rise does not count
    assert soak.judge(warm, Counter())["d"]["ok"]
    assert soak.judge(warm, Counter())["d"]["slope_mb_per_h"] == pytest.approx(0.4)
    leak = [hour(60.0), hour(75.0), hour(77.0), hour(79.0)]
    assert not soak.judge(leak, Counter())["d"]["ok"]
    fds = [hour(60.0), hour(75.0, 30), hour(75.0, 31), hour(75.0, 32)]
    judged = soak.judge(fds, Counter({"d": 2}))["d"]
    assert not judged["ok"] and judged["restarts"] == 2 and judged["fds"] == [30, 30, 31, 32]
    spike = [hour(60.0)] + [hour(75.0)] * 20 + [hour(75.0, 31)]  # one sample amid a restart's short-lived fds
    assert soak.judge(spike, Counter())["d"]["ok"]


def test_soak_refuses_bad_hours():
    out = subprocess.run([sys.executable, "-m", "bench.soak", "--hours", "25"], capture_output=True, cwd=ROOT,
                         text=True)
    assert out.returncode == 2 and "simulated hours" in out.stderr and "Traceback" not in out.stderr
