"""The deploy files, run for real: ``make wheelhouse`` and ``make deploy-test`` (``python -m lab.ops.deploy``).

``wheelhouse`` writes ``deploy/wheelhouse``: every wheel of ``requirements.lock`` (hash-checked) and casecoord's
own, the offline install a team makes before it travels to a venue.

``test``, as root, with nothing but the package registries:

1. installs what is missing from Debian's packages (docker.io, docker-compose, debootstrap) and starts a docker
   daemon for the run if none answers, with no bridge and no iptables: every container uses the host's network;
2. builds a Debian base image with debootstrap (Python 3.11, its venv module, systemd), since no image registry
   is reachable; cached in docker by the package list;
3. writes the wheelhouse (cached by the lock's hash; casecoord's wheel always anew);
4. builds the image of ``deploy/compose/Dockerfile`` offline from the wheelhouse and runs the shipped
   ``deploy/compose/docker-compose.yml`` for a lockstep game, kills a robot's daemon in its container mid-game,
   and checks that the restart policy brings it back and that it plays cases again, then kills the active
   coordinator and checks that the standby candidate takes over and plays cases to success; then the same file
   with its 7-robot override ``deploy/compose/spl.yml`` (an SPL team: ten daemons) for a short game with cases
   played to success;
5. runs the shipped systemd units under a real systemd (a container whose PID 1 is systemd), installed by
   ``deploy/systemd/install.sh``: ``systemd-analyze verify``, start, cases played, a SIGKILLed robotd brought back
   by ``Restart=``, a SIGKILLed active coordinator replaced by the standby, and a clean ``systemctl stop``;
6. tears everything down, whatever happened, and prints a table and, last, one JSON line.

Every command's output is in ``out/deploy/``. Exit status: 0 every check passed, 1 one failed, 2 not root.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from casecoord.config.args import Parser
from casecoord.config.network import BusConfig
from casecoord.net.bus import Bus, Keys

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "out" / "deploy"
WHEELHOUSE = ROOT / "deploy" / "wheelhouse"
COMPOSE_FILE = ROOT / "deploy" / "compose" / "docker-compose.yml"
SPL_FILE = ROOT / "deploy" / "compose" / "spl.yml"  # the 7-robot override
CACHE = Path("/var/cache/casecoord-deploy")
SUITE, MIRROR = "bookworm", "http://deb.debian.org/debian"
PACKAGES = ("python3", "python3-venv", "systemd", "systemd-sysv", "dbus", "procps")
DEBIAN = {"dockerd": "docker.io", "docker": "docker.io", "docker-compose": "docker-compose",
          "debootstrap": "debootstrap"}
PROJECT = "casecoord-deploytest"
SYSTEMD_CONTAINER = "casecoord-deploytest-systemd"
ROUTER = ("127.0.0.1", 7447)
UNITS = ("casecoord-router", "fieldsim", "retrieverd@1", "retrieverd@2", "robotd@1", "robotd@2")
COMPOSE_MINUTES = 10  # simulated: the kill at 2 minutes, the failover after it, and 6 minutes of play to end on
SPL_MINUTES = 5  # simulated minutes of the 7-robot compose game


class Failed(Exception):
    """A check that did not hold; the message says which and why."""


def say(msg: str) -> None:
    print(f"[deploy {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def run(cmd: Sequence[str], log: str, check: bool = True, timeout: float = 900, env: dict[str, str] | None = None,
        input: bytes | None = None) -> subprocess.CompletedProcess[bytes]:
    """A command, its output appended to ``out/deploy/<log>.log``; :class:`Failed` when it fails and ``check``."""
    OUT.mkdir(parents=True, exist_ok=True)
    with (OUT / f"{log}.log").open("ab") as fh:
        fh.write(f"\n$ {' '.join(cmd)}\n".encode())
        fh.flush()
        p = subprocess.run(list(cmd), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=timeout,
                           env={**os.environ, **(env or {})}, input=input, cwd=ROOT)
        fh.write(p.stdout)
    if check and p.returncode != 0:
        tail = p.stdout.decode(errors="replace").strip().splitlines()[-8:]
        raise Failed(f"`{' '.join(cmd)[:160]}` exited {p.returncode} (out/deploy/{log}.log):\n  " + "\n  ".join(tail))
    return p


def wait(what: str, done: Any, timeout: float, every: float = 0.5) -> Any:
    """``done()`` until it is truthy; :class:`Failed` after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while True:
        got = done()
        if got:
            return got
        if time.monotonic() > end:
            raise Failed(f"{what}: not within {timeout:g} s")
        time.sleep(every)


# --- the machine ----------------------------------------------------------------------------------------


def ensure_tools() -> list[str]:
    """Install the Debian packages whose tools are missing; the packages installed."""
    missing = sorted({pkg for tool, pkg in DEBIAN.items() if shutil.which(tool) is None})
    if missing:
        say(f"installing {', '.join(missing)} from Debian's packages")
        run(["apt-get", "update", "-qq"], "apt")
        run(["apt-get", "install", "-y", "-qq", *missing], "apt", env={"DEBIAN_FRONTEND": "noninteractive"})
    return missing


def docker_answers() -> bool:
    return subprocess.run(["docker", "info"], capture_output=True, timeout=30).returncode == 0


@contextlib.contextmanager
def dockerd() -> Iterator[None]:
    """A docker daemon for the run (no bridge, no iptables) unless one answers; stopped after, if ours."""
    if docker_answers():
        yield
        return
    say("starting dockerd --bridge=none --iptables=false")
    OUT.mkdir(parents=True, exist_ok=True)
    with (OUT / "dockerd.log").open("ab") as log:
        proc = subprocess.Popen(["dockerd", "--bridge=none", "--iptables=false"], stdout=log, stderr=log,
                                start_new_session=True)
    try:
        wait("dockerd answering", docker_answers, 60)
        yield
    finally:
        proc.terminate()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()


def port_free(addr: tuple[str, int]) -> bool:
    with socket.socket() as s:
        return s.connect_ex(addr) != 0


# --- what the builds take -------------------------------------------------------------------------------


def image_exists(tag: str) -> bool:
    return subprocess.run(["docker", "image", "inspect", tag], capture_output=True).returncode == 0


def base_image() -> tuple[str, float, bool]:
    """The debootstrapped Debian image (its tag, seconds taken, whether it was cached)."""
    key = hashlib.sha256(" ".join((SUITE, *PACKAGES)).encode()).hexdigest()[:10]
    tag = f"casecoord-base:{SUITE}-{key}"
    if image_exists(tag):
        return tag, 0.0, True
    t0 = time.monotonic()
    rootfs = CACHE / f"rootfs-{key}"
    shutil.rmtree(rootfs, ignore_errors=True)
    rootfs.parent.mkdir(parents=True, exist_ok=True)
    say(f"debootstrap {SUITE} ({', '.join(PACKAGES)}): about a minute")
    run(["debootstrap", "--variant=minbase", f"--include={','.join(PACKAGES)}", SUITE, str(rootfs), MIRROR],
        "debootstrap", timeout=1800)
    for junk in ("var/cache/apt/archives", "var/lib/apt/lists"):
        for p in (rootfs / junk).glob("*"):
            if p.is_file():
                p.unlink()
    tar = subprocess.Popen(["tar", "-C", str(rootfs), "-c", "."], stdout=subprocess.PIPE)
    run(["docker", "import", "-", tag], "debootstrap", input=tar.communicate()[0])
    shutil.rmtree(rootfs, ignore_errors=True)
    return tag, time.monotonic() - t0, False


def wheelhouse() -> tuple[float, bool]:
    """``deploy/wheelhouse``: the locked wheels (kept while the lock is unchanged) and casecoord's, anew."""
    t0 = time.monotonic()
    lock = (ROOT / "requirements.lock").read_bytes()
    stamp = WHEELHOUSE / ".lock-sha256"
    cached = stamp.exists() and stamp.read_text() == hashlib.sha256(lock).hexdigest()
    pip = [sys.executable, "-m", "pip"]
    if not cached:
        shutil.rmtree(WHEELHOUSE, ignore_errors=True)
        WHEELHOUSE.mkdir(parents=True)
        say("wheelhouse: downloading the wheels of requirements.lock")
        run([*pip, "download", "--quiet", "--only-binary=:all:", "--no-deps", "--require-hashes",
             "-r", "requirements.lock", "-d", str(WHEELHOUSE)], "wheelhouse")
        stamp.write_text(hashlib.sha256(lock).hexdigest())
    for old in WHEELHOUSE.glob("casecoord-*.whl"):
        old.unlink()
    run([*pip, "wheel", "--quiet", "--no-deps", "-w", str(WHEELHOUSE), "."], "wheelhouse")
    return time.monotonic() - t0, cached


# --- watching the team ----------------------------------------------------------------------------------


class Team:
    """A Zenoh client of the team's router at 127.0.0.1:7447: each daemon's info record as it comes every second
    (when it started: a restarted daemon has a new start, where its pid in a container may be the same), and
    reports on request."""

    def __init__(self, team: str = "blue") -> None:
        self.keys = Keys(team)
        self.loop = asyncio.new_event_loop()
        cfg = BusConfig(mode="client", connect=(f"tcp/{ROUTER[0]}:{ROUTER[1]}",), connect_timeout=60)
        self.bus = self.loop.run_until_complete(Bus(cfg).open())
        self.infos = self.bus.subscribe(self.keys.info("*", "*"))
        self.reports = self.bus.subscribe(self.keys.report("*", "*"))
        self.seen: dict[str, tuple[float, float]] = {}  # "robot/1" -> (when seen, when the daemon started)
        self.asked = 0

    def _drain(self) -> None:
        for _, data in self.infos.drain():
            with contextlib.suppress(ValueError, KeyError, TypeError):
                i = json.loads(data)
                self.seen[f"{i['role']}/{i['id']}"] = (time.monotonic(), float(i["started"]))

    def up(self, names: Sequence[str]) -> dict[str, float]:
        """When the named daemons started, if all sent their info record in the last 2.5 s; else {}."""
        self._drain()
        now = time.monotonic()
        fresh = {n: self.seen[n][1] for n in names if n in self.seen and now - self.seen[n][0] < 2.5}
        return fresh if len(fresh) == len(names) else {}

    def report(self, names: Sequence[str], timeout: float = 20) -> dict[str, dict[str, Any]]:
        """Each named daemon's report (a control op ``report``, asked again every second)."""
        self.asked += 1
        request = f"deploy-{self.asked}"
        got: dict[str, dict[str, Any]] = {}
        end, sent = time.monotonic() + timeout, 0.0
        while set(names) - set(got):
            if time.monotonic() > end:
                raise Failed(f"no report from {', '.join(sorted(set(names) - set(got)))} within {timeout:g} s")
            if time.monotonic() - sent > 1.0:
                self.bus.put_json(self.keys.control, {"op": "report", "id": request})
                sent = time.monotonic()
            time.sleep(0.1)
            for key, data in self.reports.drain():
                with contextlib.suppress(ValueError):
                    r = json.loads(data)
                    if r.get("request") == request:
                        got["/".join(key.split("/")[-2:])] = r
        return got

    def clock(self) -> Callable[[], float]:
        """The team's clock: the latest ``t`` of fieldsim's clock messages (simulated time in lockstep)."""
        sub = self.bus.subscribe(self.keys.clock)
        last = [0.0]

        def now() -> float:
            for _, data in sub.drain():
                with contextlib.suppress(ValueError, TypeError, AttributeError):
                    last[0] = max(last[0], float(json.loads(data).get("t", 0.0)))
            return last[0]

        return now

    def close(self) -> None:
        self.loop.run_until_complete(self.bus.close())
        self.loop.close()


def successes(report: dict[str, Any]) -> int:
    """Executions a report counts as succeeded: the coordinator's records, or a robot's outcomes."""
    rows = report.get("records") if report.get("role") == "retriever" else report.get("outcomes")
    k = 4 if report.get("role") == "retriever" else 2
    return sum(1 for r in rows or [] if r[k] == "success")


DAEMONS = ("fieldsim/field", "retriever/1", "retriever/2", "robot/1", "robot/2")
CANDIDATES = ("retriever/1", "retriever/2")  # the coordinator candidates of the shipped team configs


def leader(team: Team) -> str | None:
    """The candidate that leads now (its report says ``leading``), if one does."""
    reports = team.report(CANDIDATES)
    return next((n for n in CANDIDATES if reports[n].get("leading")), None)


def started_total(reports: dict[str, dict[str, Any]]) -> int:
    """Executions the candidates started, each in its current run (a restarted one counts from its restart)."""
    return sum(int(reports[n].get("records_total", len(reports[n].get("records", [])))) for n in CANDIDATES)


def failover(team: Team, killer: Callable[[str], Callable[[], None]], sim_t: Callable[[], float], what: str,
             out: dict[str, Any]) -> None:
    """SIGKILL the active coordinator (``killer(candidate)`` finds its process and returns what kills it), then
    check that the other candidate claims a term and plays a case to success in it; ``out`` gets who, the terms,
    and the takeover in the team's clock (from its last reading before the kill: an upper bound)."""
    old = wait(f"{what}: a coordinator leading", lambda: leader(team), 60, every=1.0)
    (new,) = [n for n in CANDIDATES if n != old]
    term = int(team.report([old])[old]["term"])
    kill = killer(old)
    at = sim_t()
    kill()
    say(f"{what}: SIGKILLed the active coordinator {old} (term {term}) at t={at:.1f} s")

    def took_over() -> dict[str, Any] | None:
        r = team.report([new])[new]
        return r if r.get("leading") and int(r["term"]) > term else None

    r = wait(f"{what}: {new} took over", took_over, 60, every=1.0)
    claim_t = float(r["claims"][-1][0])
    out.update(failover_from=old, failover_to=new, terms=[term, int(r["term"])], takeover_s=round(claim_t - at, 2))
    say(f"{what}: {new} leads term {r['term']}, claimed {claim_t - at:.2f} s (team clock) after the kill")
    wait(f"{what}: {new} played a case to success", lambda: successes(team.report([new])[new]), 240, every=2.0)
    out["failover_plays"] = True


# --- docker compose -------------------------------------------------------------------------------------


def compose_env(base: str, minutes: int) -> dict[str, str]:
    """The compose files' variables for an offline build from the wheelhouse and a game of ``minutes``."""
    return {"COMPOSE_PROJECT_NAME": PROJECT, "CASECOORD_BASE": base, "CASECOORD_WHEELHOUSE": "deploy/wheelhouse",
            "CASECOORD_MINUTES": str(minutes)}


def wait_fieldsim_done(dc: list[str], env: dict[str, str], what: str) -> None:
    """Until the fieldsim service's container has exited 0 (its game is over)."""
    cid = run([*dc, "ps", "-q", "fieldsim"], what, env=env).stdout.decode().strip()

    def done() -> bool:
        st = run(["docker", "inspect", "-f", "{{.State.Status}} {{.State.ExitCode}}", cid], what)
        return st.stdout.decode().split() == ["exited", "0"]

    wait(f"{what}: fieldsim's game over, exit 0", done, 600, every=1.0)


def compose_down(dc: list[str], env: dict[str, str], what: str) -> None:
    """Keep every container's log in ``out/deploy/<what>-logs.log``, then remove the containers."""
    run([*dc, "logs", "--no-color"], f"{what}-logs", check=False, env=env)
    run([*dc, "down", "--remove-orphans"], what, check=False, env=env, timeout=120)


def compose_trial(base: str, out: dict[str, Any]) -> None:
    """The shipped compose file's trial; ``out`` gets the figures as they come (kept when a check fails)."""
    env = compose_env(base, COMPOSE_MINUTES)
    dc = ["docker-compose", "-f", str(COMPOSE_FILE)]
    out.update(cases_started=0, cases_succeeded=0, restarted_after_kill=False)
    say("compose: building the image offline from the wheelhouse")
    t0 = time.monotonic()
    run([*dc, "build"], "compose", env=env, timeout=1800)
    out["build_s"] = round(time.monotonic() - t0, 1)
    team = None
    t0 = time.monotonic()
    try:
        say(f"compose: up, a {COMPOSE_MINUTES}-minute lockstep game")
        run([*dc, "up", "-d"], "compose", env=env, timeout=300)
        team = Team()
        before = wait("compose: every daemon up", lambda: team.up(DAEMONS), 120)
        sim_t = team.clock()
        wait("compose: two simulated minutes played", lambda: sim_t() >= 120, 120)

        def daemon_pid(service: str) -> int:
            """The daemon's pid (on the host) in the service's container: the child of its init."""
            cid = run([*dc, "ps", "-q", service], "compose", env=env).stdout.decode().strip()
            init = int(run(["docker", "inspect", "-f", "{{.State.Pid}}", cid], "compose").stdout.decode())
            return int(run(["pgrep", "-P", str(init)], "compose").stdout.decode().split()[0])

        cid = run([*dc, "ps", "-q", "robot1"], "compose", env=env).stdout.decode().strip()
        child = daemon_pid("robot1")
        say(f"compose: SIGKILL to robot 1's daemon (pid {child} on the host) at t={sim_t():.0f} s")
        os.kill(child, signal.SIGKILL)
        back = wait("compose: robot 1 restarted by the restart policy",
                    lambda: (p := team.up(["robot/1"])) and p["robot/1"] != before["robot/1"] and p, 60)
        restarts = int(run(["docker", "inspect", "-f", "{{.RestartCount}}", cid], "compose").stdout.decode())
        say(f"compose: robot 1 is back, {back['robot/1'] - before['robot/1']:.1f} s after its first start "
            f"(restart count {restarts})")

        def killer(candidate: str) -> Callable[[], None]:
            pid = daemon_pid(f"retriever{candidate.split('/')[1]}")
            return lambda: os.kill(pid, signal.SIGKILL)

        failover(team, killer, sim_t, "compose", out)
        wait_fieldsim_done(dc, env, "compose")
        reports = team.report([*CANDIDATES, "robot/1", "robot/2"])
        out["cases_started"] = started_total(reports)
        out["cases_succeeded"] = sum(successes(reports[n]) for n in CANDIDATES)
        out["robot1_succeeded_after_restart"] = successes(reports["robot/1"])
        out["restarted_after_kill"] = restarts >= 1 and out["robot1_succeeded_after_restart"] >= 1
        out["run_s"] = round(time.monotonic() - t0, 1)
        if not out["cases_succeeded"]:
            raise Failed("compose: no case succeeded")
        if not out["restarted_after_kill"]:
            raise Failed(f"compose: robot 1 came back {restarts} time(s) but played no case to success after")
    finally:
        if team is not None:
            team.close()
        compose_down(dc, env, "compose")


def spl_trial(base: str, out: dict[str, Any]) -> None:
    """The compose file with its 7-robot override (spl.yml): all ten daemons up, a lockstep game of
    ``SPL_MINUTES`` with cases played to success, fieldsim's exit 0. Runs after :func:`compose_trial` (its image)."""
    env = compose_env(base, SPL_MINUTES)
    dc = ["docker-compose", "-f", str(COMPOSE_FILE), "-f", str(SPL_FILE)]
    robots = [f"robot/{k}" for k in range(1, 8)]
    out.update(daemons_up=0, cases_started=0, cases_succeeded=0)
    team = None
    t0 = time.monotonic()
    try:
        say(f"spl: up, seven robots, a {SPL_MINUTES}-minute lockstep game")
        run([*dc, "up", "-d"], "spl", env=env, timeout=300)
        team = Team()
        up = wait("spl: all ten daemons up", lambda: team.up(["fieldsim/field", *CANDIDATES, *robots]), 120)
        out["daemons_up"] = len(up)
        start = time.monotonic()
        wait_fieldsim_done(dc, env, "spl")
        out["realtime_factor"] = round(SPL_MINUTES * 60 / (time.monotonic() - start), 1)
        reports = team.report([*CANDIDATES, *robots])
        out["cases_started"] = started_total(reports)
        out["cases_succeeded"] = sum(successes(reports[n]) for n in CANDIDATES)
        out["robots_in_cases"] = sum(1 for n in robots if reports[n].get("outcomes"))
        out["run_s"] = round(time.monotonic() - t0, 1)
        if not out["cases_succeeded"]:
            raise Failed("spl: no case succeeded")
    finally:
        if team is not None:
            team.close()
        compose_down(dc, env, "spl")


# --- systemd --------------------------------------------------------------------------------------------


def systemd_trial(base: str, out: dict[str, Any]) -> None:
    """The shipped units under systemd; ``out`` gets the figures as they come (kept when a check fails)."""
    out.update(units_started=0, cases_succeeded=0, restarted_after_kill=False, clean_stop=False)
    c = SYSTEMD_CONTAINER

    def exec_(*cmd: str, check: bool = True, timeout: float = 300) -> str:
        return run(["docker", "exec", c, *cmd], "systemd", check=check, timeout=timeout).stdout.decode()

    def show(unit: str, *props: str) -> dict[str, str]:
        text = exec_("systemctl", "show", unit, *(f"-p{p}" for p in props))
        return dict(line.split("=", 1) for line in text.splitlines() if "=" in line)

    run(["docker", "rm", "-f", c], "systemd", check=False)
    team = None
    t0 = time.monotonic()
    try:
        say("systemd: a container whose PID 1 is systemd")
        run(["docker", "run", "-d", "--name", c, "--network", "host", "--cap-add", "SYS_ADMIN",
             "--security-opt", "seccomp=unconfined", "-v", "/sys/fs/cgroup:/sys/fs/cgroup:rw", "--cgroupns=host",
             "--tmpfs", "/run", "--tmpfs", "/run/lock", "-e", "container=docker", "-v", f"{ROOT}:/src:ro",
             base, "/sbin/init"], "systemd")
        wait("systemd: the system running",
             lambda: exec_("systemctl", "is-system-running", check=False).strip() in ("running", "degraded"), 90)
        say("systemd: deploy/systemd/install.sh --router 127.0.0.1 --wheelhouse (offline)")
        exec_("/src/deploy/systemd/install.sh", "--router", "127.0.0.1", "--wheelhouse", "/src/deploy/wheelhouse")
        files = dict.fromkeys(u.split("@")[0] + ("@1" if "@" in u else "") for u in UNITS)  # a template's @1 once
        verify = run(["docker", "exec", c, "systemd-analyze", "verify", "--man=no",
                      *(f"/etc/systemd/system/{u}.service" for u in files)], "systemd", check=False)
        out["verify_problems"] = [line for line in verify.stdout.decode().splitlines() if line.strip()]
        if verify.returncode != 0 or out["verify_problems"]:
            raise Failed("systemd: systemd-analyze verify: " + "; ".join(out["verify_problems"])[:400])
        exec_("systemctl", "start", *UNITS)
        states = {u: show(u, "ActiveState")["ActiveState"] for u in UNITS}
        out["units_started"] = sum(s == "active" for s in states.values())
        if out["units_started"] != len(UNITS):
            raise Failed(f"systemd: not every unit is active: {states}")
        team = Team()
        before = wait("systemd: every daemon up", lambda: team.up(DAEMONS), 90)
        sim_t = team.clock()
        wait("systemd: a case succeeded", lambda: sum(successes(r) for r in team.report(CANDIDATES).values()), 180,
             every=2.0)
        say("systemd: systemctl kill -s SIGKILL robotd@1")
        exec_("systemctl", "kill", "-s", "SIGKILL", "robotd@1")
        wait("systemd: robotd@1 restarted (NRestarts)", lambda: show("robotd@1", "NRestarts")["NRestarts"] == "1",
             30)
        wait("systemd: robot 1 back on the bus",
             lambda: (p := team.up(["robot/1"])) and p["robot/1"] != before["robot/1"], 60)
        wait("systemd: robot 1 played a case to success after its restart",
             lambda: successes(team.report(["robot/1"])["robot/1"]), 240, every=2.0)
        out["restarted_after_kill"] = True
        failover(team, lambda n: lambda: exec_("systemctl", "kill", "-s", "SIGKILL", f"retrieverd@{n.split('/')[1]}"),
                 sim_t, "systemd", out)
        wait("systemd: the killed coordinator restarted (NRestarts)",
             lambda: show(f"retrieverd@{out['failover_from'].split('/')[1]}", "NRestarts")["NRestarts"] == "1", 30)
        out["cases_succeeded"] = sum(successes(r) for r in team.report(CANDIDATES).values())
        say("systemd: systemctl stop")
        exec_("systemctl", "stop", *reversed(UNITS), timeout=120)
        ends = {u: show(u, "Result", "ExecMainStatus", "ActiveState") for u in UNITS}
        out["stop"] = {u: f"{e['ActiveState']} {e['Result']} status={e['ExecMainStatus']}" for u, e in ends.items()}
        journal = exec_("journalctl", "--no-pager", "-o", "cat", *(f"-u{u}" for u in UNITS))
        out["clean_stop"] = all(e["Result"] == "success" and e["ExecMainStatus"] == "0" and e["ActiveState"] ==
                                "inactive" for e in ends.values()) and "Deactivated successfully" in journal
        out["run_s"] = round(time.monotonic() - t0, 1)
        if not out["clean_stop"]:
            raise Failed(f"systemd: not every unit stopped cleanly: {out['stop']}")
    finally:
        if team is not None:
            team.close()
        run(["docker", "exec", c, "journalctl", "--no-pager", "-o", "short-precise"], "systemd-journal",
            check=False)
        run(["docker", "rm", "-f", c], "systemd", check=False)


# --- the command ----------------------------------------------------------------------------------------


def takeover(figures: dict[str, Any]) -> str:
    """The failover's line of the table: who took over, how fast in the team's clock, and whether it played."""
    if "failover_to" not in figures:
        return "False"
    took = f"{figures['failover_from']} -> {figures['failover_to']}, terms {figures['terms'][0]}->{figures['terms'][1]}"
    if "takeover_s" in figures:
        took += f", {figures['takeover_s']:g} s"
    return f"{took}, plays {figures.get('failover_plays', False)}"


def test() -> int:
    if os.geteuid() != 0:
        print("make deploy-test: run it as root (it installs packages and runs docker)", file=sys.stderr)
        return 2
    shutil.rmtree(OUT, ignore_errors=True)
    result: dict[str, Any] = {"compose": {}, "spl": {}, "systemd": {}}
    problems: list[str] = []
    t0 = time.monotonic()
    try:
        result["installed"] = ensure_tools()
        if not port_free(ROUTER):
            raise Failed(f"port {ROUTER[1]} on {ROUTER[0]} is taken: the trials' router needs it")
        with dockerd():
            base, base_s, base_cached = base_image()
            wh_s, wh_cached = wheelhouse()
            result["base_image"] = {"tag": base, "s": round(base_s, 1), "cached": base_cached}
            result["wheelhouse"] = {"s": round(wh_s, 1), "cached": wh_cached,
                                    "wheels": len(list(WHEELHOUSE.glob("*.whl")))}
            for name, trial in (("compose", compose_trial), ("spl", spl_trial), ("systemd", systemd_trial)):
                try:
                    trial(base, result[name])
                except (Failed, subprocess.TimeoutExpired) as exc:
                    problems.append(str(exc))
                    say(f"FAILED: {exc}")
    except (Failed, subprocess.TimeoutExpired) as exc:
        problems.append(str(exc))
    result["total_s"] = round(time.monotonic() - t0, 1)
    c, spl, s = result["compose"], result["spl"], result["systemd"]
    print(f"\n{'check':<44} {'result'}")
    for label, value in (
        ("base image (debootstrap)", f"{result.get('base_image', {}).get('tag')} "
         f"{'cached' if result.get('base_image', {}).get('cached') else 'built'} "
         f"{result.get('base_image', {}).get('s', 0):g} s"),
        ("wheelhouse", f"{result.get('wheelhouse', {}).get('wheels', 0)} wheels, "
         f"{'cached' if result.get('wheelhouse', {}).get('cached') else 'downloaded'}"),
        ("compose: image build (offline)", f"{c.get('build_s', '-')} s"),
        ("compose: cases started / succeeded", f"{c.get('cases_started', 0)} / {c.get('cases_succeeded', 0)}"),
        ("compose: robot killed, restarted, plays", c.get("restarted_after_kill", False)),
        ("compose: coordinator killed, standby plays", takeover(c)),
        ("spl (7 robots): daemons up, x real time", f"{spl.get('daemons_up', 0)} of 10, "
         f"{spl.get('realtime_factor', '-')}x"),
        ("spl: cases started / succeeded, robots used", f"{spl.get('cases_started', 0)} / "
         f"{spl.get('cases_succeeded', 0)}, {spl.get('robots_in_cases', 0)} of 7"),
        ("systemd: units started", f"{s.get('units_started', 0)} of {len(UNITS)}"),
        ("systemd: cases succeeded", s.get("cases_succeeded", 0)),
        ("systemd: robotd@1 SIGKILLed, restarted, plays", s.get("restarted_after_kill", False)),
        ("systemd: coordinator killed, standby plays", takeover(s)),
        ("systemd: systemctl stop, exit 0", s.get("clean_stop", False)),
        ("total", f"{result['total_s']:g} s"),
    ):
        print(f"{label:<44} {value}")
    for p in problems:
        print(f"FAILED: {p}")
    keep = ("cases_started", "cases_succeeded", "restarted_after_kill", "failover_plays", "takeover_s",
            "build_s", "run_s")
    print(json.dumps({"compose": {k: c.get(k) for k in keep},
                      "spl": {k: spl.get(k) for k in ("daemons_up", "cases_started", "cases_succeeded",
                                                      "robots_in_cases", "realtime_factor", "run_s")},
                      "systemd": {k: s.get(k) for k in ("units_started", "cases_succeeded", "restarted_after_kill",
                                                        "failover_plays", "takeover_s", "clean_stop")},
                      "base_image": result.get("base_image"), "wheelhouse": result.get("wheelhouse"),
                      "total_s": result["total_s"], "passed": not problems}))
    return 1 if problems else 0


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog="python -m lab.ops.deploy", description=__doc__.split("\n")[0])
    p.add_argument("what", choices=["wheelhouse", "test"], help="the offline wheelhouse, or the whole deploy test")
    args = p.parse_args(argv)
    if args.what == "wheelhouse":
        try:
            s, cached = wheelhouse()
        except Failed as exc:
            print(f"make wheelhouse: {exc}", file=sys.stderr)
            return 1
        n = len(list(WHEELHOUSE.glob("*.whl")))
        print(f"{WHEELHOUSE.relative_to(ROOT)}: {n} wheels ({'the locked ones kept' if cached else 'downloaded'}, "
              f"casecoord's built) in {s:.1f} s")
        return 0
    return test()


if __name__ == "__main__":
    sys.exit(main())
