"""The team as real processes: fieldsim, retrieverd and one robotd per robot, spawned as children (never forked
after Zenoh is open) around a Zenoh router that this process runs itself.

* :func:`router` — ``casecoord router --listen ENDPOINT``: a Zenoh router in Python.
* :class:`Processes` — start, watch and stop the daemons of a team config (``casecoord up``, the tests).
* :func:`play_zenoh` — experiment 2 over the daemons in lockstep (``casecoord game --engine zenoh``): the same
  results as :func:`lab.sim.game.play`, from the daemons' reports.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import os
import secrets
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from casecoord.cases.library import load_library
from casecoord.cases.trialset import TRIAL_LIMIT, trial_library
from casecoord.config.coordination import CoordinationConfig
from casecoord.config.field import FieldConfig
from casecoord.config.loading import one_line
from casecoord.config.network import BusConfig, BusConfigError, ChannelConfig, MessagingConfig
from casecoord.config.retrieval import RetrievalConfig
from casecoord.domain.machines import RobotState
from casecoord.domain.percepts import ContractError, decode_perception
from casecoord.net.bus import EXIT_WEDGED, Bus, Interrupted, Keys, Unreachable
from casecoord.net.node import Log, join_bus, join_failure, run, team_or_say
from casecoord.net.team import load_team
from casecoord.net.transport import decode_signed
from casecoord.protocol.auth import ControlAuth
from casecoord.protocol.messages import Rejected, Status, TeamState
from lab.sim.casetable import cases_by_id, execution_rows, outcome_rows
from lab.sim.game import ModeResult, case_counts, mode_summary
from lab.sim.trials import TrialsReport, judge, trial_setup
from lab.watch.logs import write_log
from lab.watch.replay import write_replay
from lab.watch.scene import (
    SceneRecorder,
    ZenohFeed,
    drain_scene,
    reconcile_scene,
    scene_json,
    scene_rows,
    size_text,
    watch_scene,
)

ROOT = Path(__file__).resolve().parents[2]


def toml_text(tables: dict[str, Any]) -> str:
    """Nested tables of scalars and lists of scalars as TOML (what our configs hold)."""
    lines: list[str] = []

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(f"cannot write {v!r} as TOML")

    def table(name: str, d: dict[str, Any]) -> None:
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict) and v is not None}
        if scalars or not any(isinstance(v, dict) for v in d.values()):
            lines.append(f"[{name}]")
            lines.extend(f"{k} = {value(v)}" for k, v in scalars.items())
            lines.append("")
        for k, v in d.items():
            if isinstance(v, dict):
                table(f"{name}.{k}", v)

    for name, d in tables.items():
        table(name, d)
    return "\n".join(lines)


def write_team(directory: Path, endpoint: str, *, mode: str = "cbr", messaging: MessagingConfig | None = None,
               coord: CoordinationConfig | None = None, seed: int = 1, channel: ChannelConfig | None = None,
               config: FieldConfig | None = None, robots: tuple[str, ...] = ("1", "2"), lockstep: bool = True,
               speed: float = 1.0, minutes: float | None = None, cases: tuple[str, ...] = (str(ROOT / "cases"),),
               name: str = "blue", peer: bool = False, retrieval: RetrievalConfig | None = None,
               sign: bool = True, budget: str = "off", tls: Path | None = None, low_latency: bool = True,
               batch: bool = True, connect_timeout: float | None = None, coordinators: tuple[str, ...] = (),
               gamecontroller: dict[str, Any] | None = None, goalkeeper: str | None = None) -> Path:
    """A team config for daemons that connect to ``endpoint``, with its field and retrieval configs next to it
    (the retrieval config: the lab library's, so that both engines retrieve alike). ``peer``: the
    daemons are Zenoh peers that find each other through ``endpoint`` and then talk directly (one hop less than
    through a router); else clients of the router at ``endpoint``. ``sign``: a fresh random team key in
    ``team.key`` (mode 0600) next to the config, and every message signed with it. ``connect_timeout``: ``[bus]
    connect_timeout`` (None: the default). ``coordinators``: ``[team] coordinators``, the failover's candidates.
    ``gamecontroller``: the ``[gamecontroller]`` table. ``goalkeeper``: ``[team] goalkeeper``."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "field.toml").write_text(toml_text((config or FieldConfig()).model_dump()))
    (directory / "retrieval.toml").write_text(toml_text({"retrieval": (retrieval or RetrievalConfig()).model_dump()}))
    messaging, coord = messaging or MessagingConfig(mode="reliable"), coord or CoordinationConfig()
    sim: dict[str, Any] = {"lockstep": lockstep, "speed": speed, "low_latency": low_latency, "batch": batch}
    if minutes is not None:
        sim["minutes"] = minutes
    tables: dict[str, Any] = {
        "team": {"name": name, "robots": list(robots), "retriever": (coordinators or robots)[0],
                 **({"coordinators": list(coordinators)} if coordinators else {}),
                 **({"goalkeeper": goalkeeper} if goalkeeper else {})},
        "bus": ({"mode": "peer", "connect": [endpoint], "listen": ["tcp/127.0.0.1:0"], "lease_ms": 2000} if peer
                else {"mode": "client", "connect": [endpoint], "lease_ms": 2000, "tls": str(tls) if tls else None}),
        "play": {"mode": mode, "protocol": messaging.mode, "deadlines": coord.deadlines, "seed": seed,
                 "budget": budget},
        "sim": sim,
        "paths": {"field": "field.toml", "retrieval": "retrieval.toml", "cases": list(cases)},
        "channel": (channel or ChannelConfig(latency=0.0, jitter=0.0)).model_dump(),
    }
    if connect_timeout is not None:
        tables["bus"]["connect_timeout"] = connect_timeout
    if gamecontroller is not None:
        tables["gamecontroller"] = gamecontroller
    if sign:
        key_file = directory / "team.key"
        key_file.touch(mode=0o600)
        key_file.write_text(secrets.token_hex(32) + "\n")
        tables["auth"] = {"required": True, "key_file": "team.key"}
    path = directory / "team.toml"
    path.write_text(toml_text(tables))
    return path


def daemon_commands(config: Path, robots: tuple[str, ...], fieldsim: bool = True,
                    fieldsim_args: tuple[str, ...] = (), trials: bool = False, coordinators: tuple[str, ...] = (),
                    events: Path | None = None, gamecontroller: str | None = None) -> dict[str, list[str]]:
    """The command line of every daemon of a team, by name (``trials``: experiment 1, all with ``--trials``).
    With several ``coordinators`` (the failover's candidates), one retrieverd per candidate, ``retrieverd.<id>``.
    ``events``: a folder where robotd and retrieverd record their events (casecoord.net.eventlog). ``gamecontroller``:
    HOST:PORT, the robots listen there for the GameController's packets."""
    py = sys.executable
    extra = ["--trials"] if trials else []
    gc = ["--gamecontroller", gamecontroller] if gamecontroller else []
    out: dict[str, list[str]] = {}

    def record(name: str) -> list[str]:
        return ["--events", str(events / f"{name}.mcap")] if events is not None else []

    if fieldsim:
        out["fieldsim"] = [py, "-m", "fieldsim", "--config", str(config), *fieldsim_args, *extra]
    if len(coordinators) > 1:
        for c in coordinators:
            out[f"retrieverd.{c}"] = [py, "-m", "retrieverd", "--config", str(config), "--robot", c,
                                      *record(f"retrieverd.{c}"), *extra, *gc]
    else:
        out["retrieverd"] = [py, "-m", "retrieverd", "--config", str(config), *record("retrieverd"), *extra, *gc]
    for rid in robots:
        out[f"robotd.{rid}"] = [py, "-m", "robotd", "--config", str(config), "--robot", rid,
                                *record(f"robotd.{rid}"), *extra, *gc]
    return out


def process_name(daemon: str, coordinators: tuple[str, ...] = ()) -> str:
    """The process of a daemon named as on the bus (``robot/1`` -> ``robotd.1``, ``retriever/1`` -> ``retrieverd``,
    or ``retrieverd.1`` with several coordinator candidates)."""
    role, _, ident = daemon.partition("/")
    retriever = f"retrieverd.{ident}" if len(coordinators) > 1 else "retrieverd"
    return {"robot": f"robotd.{ident}", "retriever": retriever}.get(role, role)


def _retriever(name: str) -> bool:
    """Whether a process name is a retrieverd's (``retrieverd``, or ``retrieverd.<id>`` with several candidates)."""
    return name == "retrieverd" or name.startswith("retrieverd.")


def cpu_plan(names: Iterable[str], cpus: Iterable[int]) -> dict[str, set[int]]:
    """The CPUs of a one-host team's daemons (by process name, as :func:`daemon_commands` names them). With a CPU
    for each, each has its own. With fewer, fieldsim and retrieverd share the first (in lockstep one works while
    the other waits for the frame) and the robots take the others in turn. With more robots than twice the CPUs
    left to them (3 or more robots on 2 CPUs), each daemon goes in turn to the CPU with the least work on it,
    counting fieldsim as two robots and a retriever as one (their CPU per frame in bench/scale.py): on 2 CPUs
    fieldsim and robots 2, 4 and 6 on one, retrieverd and robots 1, 3, 5 and 7 on the other. That beat leaving
    them to the kernel, which in turn beat the robots all on one CPU (docs/architecture.md, The lab). With one
    CPU nobody is pinned."""
    cpus = sorted(cpus)
    def coordinating(n: str) -> bool:
        return n == "fieldsim" or _retriever(n)

    daemons = [n for n in names if coordinating(n) or n.startswith("robotd.")]
    if len(cpus) < 2:
        return {}
    if len(cpus) >= len(daemons):
        return {n: {c} for n, c in zip(daemons, cpus, strict=False)}
    robots = [n for n in daemons if n.startswith("robotd.")]
    rest = cpus[1:]
    if len(robots) > 2 * len(rest):
        load = dict.fromkeys(cpus, 0)
        plan: dict[str, set[int]] = {}
        order = sorted(daemons, key=lambda n: (n != "fieldsim", n.startswith("robotd.")))  # stable: robots in turn
        for n in order:
            cpu = min(cpus, key=lambda c: (load[c], c))
            plan[n] = {cpu}
            load[cpu] += 2 if n == "fieldsim" else 1
        return plan
    plan = {n: {cpus[0]} for n in daemons if coordinating(n)}
    plan.update({n: {rest[i % len(rest)]} for i, n in enumerate(robots)})
    return plan


def batched(name: str) -> bool:
    """Whether a one-host team's daemon (by process name) runs as ``SCHED_BATCH`` in lockstep (``[sim] batch``):
    the robots and the retrievers. Woken by a frame's perception, such a daemon does not preempt the one running on
    its CPU; fieldsim, whose step and fan-out of perceptions are every frame's critical path, keeps preempting
    them when an answer wakes it."""
    return name.startswith("robotd.") or _retriever(name)


def set_batch(pid: int) -> bool:
    """Make a just-started process ``SCHED_BATCH`` (its threads, started later, inherit it); False when it could
    not be (already gone, a sandbox that refuses it, or a system without the policy). Needs no privilege."""
    policy = getattr(os, "SCHED_BATCH", None)
    if policy is None:
        return False
    try:
        os.sched_setscheduler(pid, policy, os.sched_param(0))
    except OSError:
        return False
    return True


def _proc_status(pid: int) -> dict[str, str]:
    """``/proc/<pid>/status`` as field -> value (``VmRSS`` -> ``"75716 kB"``); OSError once the process is gone."""
    return dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines() if ":" in line)


@dataclass
class Processes:
    """Children daemons, each with its log file; stopped with SIGTERM, then SIGKILL after ``grace``. ``pin``: the
    daemons run on the CPUs of :func:`cpu_plan` (``[sim] pin``, for lockstep games: in real time it would only
    add latency, the robots taking turns on one CPU). ``batch``: the daemons that :func:`batched` names run as
    ``SCHED_BATCH`` (``[sim] batch``, for lockstep games too: in real time a robot woken by its perception should
    run at once)."""

    logs: Path
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)
    commands: dict[str, list[str]] = field(default_factory=dict)
    finite: set[str] = field(default_factory=set)  # children that end by themselves (not daemons)
    pin: bool = False
    batch: bool = False
    # times a daemon whose Zenoh session wedged (exit EXIT_WEDGED) is started again, by :meth:`respawn_wedged`
    respawn: int = 0
    respawned: Counter[str] = field(default_factory=Counter)
    plan: dict[str, set[int]] = field(default_factory=dict)
    hung: set[str] = field(default_factory=set)  # still running after stop()'s grace: killed

    def spawn(self, name: str, cmd: list[str]) -> subprocess.Popen:
        self.logs.mkdir(parents=True, exist_ok=True)
        # this checkout's code, whatever the working directory (``python -m`` would put it first on the path)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
               "PYTHONSAFEPATH": "1"}
        with open(self.logs / f"{name}.log", "ab") as err:
            p = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=err, stderr=err, env=env,
                                 start_new_session=True)  # Ctrl-C reaches the launcher, which stops them
        self.procs[name], self.commands[name] = p, cmd
        if name in self.plan:  # before the child starts any thread (its threads inherit it)
            with contextlib.suppress(OSError):  # already gone, or a CPU taken away: it runs unpinned
                os.sched_setaffinity(p.pid, self.plan[name])
        if self.batch and batched(name):
            set_batch(p.pid)
        return p

    def start(self, commands: dict[str, list[str]]) -> None:
        if self.pin:
            self.plan = cpu_plan([*self.commands, *commands], os.sched_getaffinity(0))
        for name, cmd in commands.items():
            self.spawn(name, cmd)

    def restart(self, name: str) -> subprocess.Popen:
        return self.spawn(name, self.commands[name])

    def send(self, name: str, sig: int) -> None:
        """Send ``sig`` and return at once (SIGSTOP hangs a daemon, SIGCONT wakes it)."""
        with contextlib.suppress(ProcessLookupError):
            self.procs[name].send_signal(sig)

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        p = self.procs[name]
        with contextlib.suppress(ProcessLookupError):
            p.send_signal(sig)
        p.wait(5)

    def peak_rss_mb(self) -> dict[str, float]:
        """Each running child's peak resident memory (VmHWM), in MB."""
        out = {}
        for name, p in self.procs.items():
            with contextlib.suppress(OSError):
                status = _proc_status(p.pid)
                if "VmHWM" in status:
                    out[name] = round(int(status["VmHWM"].split()[0]) / 1024, 1)
        return out

    def cpu_s(self) -> dict[str, float]:
        """Each running child's CPU time so far (user + system, from ``/proc/<pid>/stat``), in seconds."""
        tick = os.sysconf("SC_CLK_TCK")
        out = {}
        for name, p in self.procs.items():
            with contextlib.suppress(OSError, ValueError, IndexError):
                fields = Path(f"/proc/{p.pid}/stat").read_text().rsplit(")", 1)[1].split()
                out[name] = (int(fields[11]) + int(fields[12])) / tick  # utime, stime: fields 14 and 15
        return out

    def usage(self) -> dict[str, dict[str, float]]:
        """Each running child's resident memory (VmRSS, MB), threads, open file descriptors and, of these, sockets
        (its Zenoh links and listeners: a daemon opens no other socket), from /proc."""
        out: dict[str, dict[str, float]] = {}
        for name, p in self.procs.items():
            if p.poll() is not None:
                continue
            with contextlib.suppress(OSError):
                status = _proc_status(p.pid)
                fds = []
                for fd in os.listdir(f"/proc/{p.pid}/fd"):
                    with contextlib.suppress(OSError):  # closed meanwhile
                        fds.append(os.readlink(f"/proc/{p.pid}/fd/{fd}"))
                out[name] = {"rss_mb": round(int(status["VmRSS"].split()[0]) / 1024, 2),
                             "threads": int(status["Threads"]), "fds": len(fds),
                             "sockets": sum(f.startswith("socket:") for f in fds)}
        return out

    def respawn_wedged(self) -> list[str]:
        """Start again the children that exited EXIT_WEDGED (Zenoh's deadlock at a team's start: the daemon's
        watchdog gave up), up to :attr:`respawn` times each; the names started again."""
        again = []
        for name, p in list(self.procs.items()):
            if p.poll() == EXIT_WEDGED and self.respawned[name] < self.respawn:
                self.respawned[name] += 1
                self.restart(name)
                again.append(name)
        return again

    def failed(self) -> dict[str, int]:
        """Children that exited on their own, with their exit codes (a ``finite`` one only when it failed)."""
        return {n: p.returncode for n, p in self.procs.items()
                if p.poll() is not None and not (n in self.finite and p.returncode == 0)}

    def stop(self, grace: float = 5.0) -> dict[str, int]:
        """SIGTERM everyone, wait up to ``grace``, SIGKILL the rest; the exit codes. A daemon still running
        after ``grace`` is first asked for its threads' stacks (SIGUSR1: ``faulthandler`` writes them to its
        log), so that its log says where it hung; such daemons are kept in :attr:`hung`."""
        for p in self.procs.values():
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    p.send_signal(signal.SIGTERM)
        end = time.monotonic() + grace
        codes = {}
        for name, p in self.procs.items():
            try:
                codes[name] = p.wait(max(0.0, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                self.hung.add(name)
                with contextlib.suppress(ProcessLookupError):
                    p.send_signal(signal.SIGUSR1)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(0.5)
                p.kill()
                codes[name] = p.wait()
        return codes

    def explain(self, codes: dict[str, int], lines: int = 40) -> str:
        """The exit codes, and the end of the log of each child that did not exit 0 (for a failed assertion)."""
        tails = [f"--- {n} ({'hung, killed' if n in self.hung else f'exit {c}'}):\n{self.log_tail(n, lines)}"
                 for n, c in codes.items() if c != 0]
        return "\n".join([str(codes), *tails])

    def log_tail(self, name: str, lines: int = 20) -> str:
        path = self.logs / f"{name}.log"
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:]) if path.exists() else ""


class Router:
    """A Zenoh router session in this process, plus a client view of the team: the daemons' reports (kept by
    ``(daemon, request)``), liveliness, control messages."""

    def __init__(self, listen: tuple[str, ...], team: str = "blue", mode: str = "router",
                 key: bytes | None = None, tls: Path | None = None) -> None:
        # over mutual TLS (a ``casecoord security init`` directory): the router's certificate, and the access
        # control of tls/acl.json5 enforced here (AclError when it cannot be read)
        acl = load_acl(tls) if tls is not None else None
        self.bus = Bus(BusConfig(mode=mode, listen=listen, tls=str(tls) if tls else None),
                       identity="router" if tls else None, acl=acl)
        self.keys = Keys(team)
        self.auth = ControlAuth(key) if key is not None else None  # the daemons take only signed control ops
        self._request = 0
        self._nonce = 0
        self.got: dict[tuple[str, Any], dict[str, Any]] = {}
        self.alive: set[str] = set()

    async def __aenter__(self) -> Router:
        await self.bus.open()  # listens only: it does not wait
        self.reports = self.bus.subscribe(self.keys.report("*", "*"))
        self._alive = self.bus.watch(self.keys.alive("*", "*"))
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.bus.close()

    def _take(self, samples: list[tuple[str, bytes]]) -> None:
        for key, data in samples:
            with contextlib.suppress(ValueError, TypeError, AttributeError):  # not a report of ours: ignored
                r = json.loads(data)
                self.got[("/".join(key.split("/")[-2:]), r.get("request"))] = r

    async def _poll(self, procs: Processes | None) -> None:
        self._take(await self.reports.get(timeout=0.05))
        for key, change in self._alive.drain():
            who = "/".join(key.split("/")[-2:])
            (self.alive.add if change == b"+" else self.alive.discard)(who)
        if procs is not None and procs.respawn:
            procs.respawn_wedged()
        if procs is not None and procs.failed():
            name, code = next(iter(procs.failed().items()))
            raise RuntimeError(f"{name} exited with {code}:\n{procs.log_tail(name)}")

    async def wait_alive(self, want: set[str], timeout: float, procs: Processes | None = None) -> None:
        """Until every daemon named (``robot/1``, ``fieldsim/field``, ...) has its liveliness token."""
        end = time.monotonic() + timeout
        while not want <= self.alive:
            if time.monotonic() > end:
                raise TimeoutError(f"not up within {timeout:.0f} s: {', '.join(sorted(want - self.alive))}")
            await self._poll(procs)

    async def wait_for(self, names: set[str], requests: tuple[Any, ...], timeout: float,
                       procs: Processes | None = None) -> dict[str, Any]:
        """The first report of one of ``names`` answering one of ``requests``."""
        end = time.monotonic() + timeout
        while True:
            for name in names:
                for req in requests:
                    if (name, req) in self.got:
                        return self.got[(name, req)]
            if time.monotonic() > end:
                raise TimeoutError(f"no report {requests} from {sorted(names)} within {timeout:.0f} s")
            await self._poll(procs)

    async def wait_final(self, timeout: float, procs: Processes | None = None) -> dict[str, Any]:
        """fieldsim's final report (the game is over), failing early when a daemon died."""
        end = time.monotonic() + timeout
        while True:
            r = await self.wait_for({"fieldsim/field"}, (None,), max(0.0, end - time.monotonic()), procs)
            if r.get("final"):
                return r
            self.got.pop(("fieldsim/field", None), None)  # a report someone else asked for, mid-game

    def put_control(self, op: dict[str, Any]) -> None:
        """A control op for every daemon, signed with the team key when there is one."""
        if self.auth is None:
            self.bus.put_json(self.keys.control, op)
            return
        self._nonce += 1  # the same op twice is two ops, not a replay
        data = json.dumps({**op, "nonce": self._nonce}, separators=(",", ":")).encode()
        self.bus.put(self.keys.control, self.auth.sign(self.keys.control, data, time.time()))

    async def control(self, op: dict[str, Any], want: set[str], request: Any, timeout: float = 10.0,
                      procs: Processes | None = None) -> dict[str, dict[str, Any]]:
        """Send a control message and gather the answer of every daemon in ``want`` (asked again every second:
        a control message can be lost like any other)."""
        end = time.monotonic() + timeout
        sent = -1e9
        while not all((name, request) in self.got for name in want):
            now = time.monotonic()
            if now > end:
                missing = sorted(n for n in want if (n, request) not in self.got)
                tails = "" if procs is None else "".join(
                    f"\n{n}'s log ends:\n{procs.log_tail(process_name(n))}" for n in missing)
                raise TimeoutError(f"no answer to {op.get('op')} from {', '.join(missing)}{tails}")
            if now - sent >= 1.0:
                self.put_control(op)
                sent = now
            await self._poll(procs)
        return {name: self.got.pop((name, request)) for name in want}

    async def collect(self, want: set[str], timeout: float = 10.0,
                      procs: Processes | None = None) -> dict[str, dict[str, Any]]:
        """Every daemon's report (``want``: ``robot/1``, ``retriever/1``, ...)."""
        self._request += 1
        return await self.control({"op": "report", "id": self._request}, want, self._request, timeout, procs)


def unix_endpoint(directory: Path, name: str = "router") -> str:
    return f"unixsock-stream/{directory / (name + '.sock')}"


def play_zenoh(config: FieldConfig, mode: str, minutes: float, seed: int, messaging: MessagingConfig | None = None,
               channel: ChannelConfig | None = None, coord: CoordinationConfig | None = None,
               cases: tuple[str, ...] = (str(ROOT / "cases"),), workdir: Path | None = None,
               timeout: float | None = None, retrieval: RetrievalConfig | None = None,
               extra: Callable[[Path], dict[str, list[str]]] | None = None, budget: str = "off",
               low_latency: bool = True, progress: Callable[[float, int, int], None] | None = None,
               scene: Any = None, robots: tuple[str, ...] = ("1", "2"), goalkeeper: str | None = None,
               batch: bool = True) -> Any:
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
        path = write_team(base / mode, endpoint, peer=True, mode=mode, messaging=messaging, coord=coord, seed=seed,
                          channel=channel, config=config, minutes=minutes, cases=cases, retrieval=retrieval,
                          budget=budget, low_latency=low_latency, batch=batch, robots=robots,
                          goalkeeper=goalkeeper)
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


@dataclass
class Arrivals:
    """What a real field sends (``casecoord up --no-fieldsim``): perceptions per robot, the newest one's field
    time, when it came, and how many could not be decoded."""

    robots: tuple[str, ...]
    count: Counter[str] = field(default_factory=Counter)
    came: dict[str, float] = field(default_factory=dict)  # monotonic
    t: float | None = None
    bad: int = 0

    def take(self, key: str, data: bytes, now: float) -> str | None:
        """One sample of ``perception/<id>``; the robot id when it is that robot's first perception."""
        rid = key.rsplit("/", 1)[-1]
        try:
            p = decode_perception(data)
        except ContractError:
            self.bad += 1
            return None
        if p.robot != rid or rid not in self.robots:
            self.bad += 1
            return None
        self.count[rid] += 1
        self.came[rid] = now
        self.t = p.t if self.t is None else max(self.t, p.t)
        return rid if self.count[rid] == 1 else None

    def line(self, now: float) -> str:
        parts = [f"{r}: {self.count[r]} ({now - self.came[r]:.1f} s ago)" if self.count[r] else f"{r}: none yet"
                 for r in self.robots]
        return "perceptions " + "  ".join(parts) + (f"  undecodable {self.bad}" if self.bad else "")


def status_line(state: dict[str, Any], arrivals: Arrivals | None = None, now: float | None = None) -> str:
    """The launcher's live line: the game's time, each robot's state, the case; the kicks (fieldsim's clock), or
    with a real field (``arrivals``) what perceptions came."""
    robots = " ".join(f"{rid}:{s}" for rid, s in sorted(state.get("robots", {}).items()))
    case = state.get("case") or "-"
    if arrivals is not None:
        t = "t=      -" if arrivals.t is None else f"t={arrivals.t:7.1f}s"
        return f"{t}  {robots}  case={case}  {arrivals.line(time.monotonic() if now is None else now)}"
    kicks = state.get("kicks", {})
    return (f"t={state.get('t', 0.0):7.1f}s  {robots}  case={case}  pass={kicks.get('pass', 0)} "
            f"to_goal={kicks.get('to_goal', 0)} free={kicks.get('free', 0)}")


async def watch_status(bus: Bus, keys: Keys, state: dict[str, Any], key: bytes | None = None,
                       arrivals: Arrivals | None = None, first: Callable[[str], None] | None = None) -> None:
    """Keep ``state`` current from the clock, the team states and the coordinator's status announcements
    (``key``: the team key, when messages are signed); with ``arrivals``, the perceptions too (``first(rid)``
    at each robot's first)."""
    clock = bus.subscribe(keys.clock)
    msgs = bus.subscribe(keys.team_state("*"))
    bus.subscribe(keys.coord("*", "*"), inbox=msgs)  # with a [channel], team states go per receiver here
    perceptions = bus.subscribe(keys.perception("*")) if arrivals is not None else None
    while True:
        for _, data in clock.drain():
            with contextlib.suppress(ValueError):
                c = json.loads(data)
                state.update(t=c.get("t", 0.0), kicks=c.get("kicks", {}))
        if perceptions is not None:
            now = time.monotonic()
            for key_expr, data in perceptions.drain():
                rid = arrivals.take(key_expr, data, now)
                if rid is not None and first is not None:
                    first(rid)
        for key_expr, data in await msgs.get(timeout=0.2):
            m = decode_signed(key, key_expr, data)
            if isinstance(m, Rejected):
                continue
            if isinstance(m, TeamState):
                state.setdefault("robots", {})[m.sender] = m.state
            elif isinstance(m, Status):
                state["case"] = m.case if m.phase in ("assigned", "executing") else None
                state.setdefault("executions", set()).add(m.exec_id)


class AclError(ValueError):
    """An access-control file that cannot be used; one line."""


def load_acl(tls: Path) -> dict[str, Any]:
    """The router's access control, ``acl.json5`` of a ``casecoord security init`` directory."""
    path = tls / "acl.json5"
    try:
        acl = json.loads(path.read_text())
    except OSError as exc:
        raise AclError(f"{path}: {exc.strerror} (casecoord security init {tls} writes it)") from None
    except ValueError as exc:
        raise AclError(f"{path}: not JSON ({exc})") from None
    if not isinstance(acl, dict) or not isinstance(acl.get("rules"), list):
        raise AclError(f"{path}: not an access_control block (no list of rules)")
    return acl


def router(listen: tuple[str, ...], tls: Path | None = None) -> int:
    """Run a Zenoh router until SIGTERM/SIGINT; with ``tls`` (a ``casecoord security init`` directory) over
    mutual TLS, enforcing the access control of ``tls/acl.json5``. Exit 2 for a bad endpoint, certificate or
    access control, 3 when it cannot listen (the address is taken or not this host's)."""
    log = Log("router")
    try:
        acl = load_acl(tls) if tls is not None else None
        config = BusConfig(mode="router", listen=listen, tls=str(tls) if tls else None)
    except AclError as exc:
        log.error(f"refusing to start: {exc}", exit=2)
        return 2
    except ValidationError as exc:
        log.error(f"refusing to start: {one_line(exc)}", exit=2)
        return 2

    async def main(stop: asyncio.Event) -> int | None:
        bus = Bus(config, identity="router", acl=acl)
        try:
            await bus.open(stop)
        except (BusConfigError, Unreachable, Interrupted) as exc:
            return join_failure(exc, log)
        log.info("router up", listen=",".join(listen), zid=str(bus.session.info.zid()), tls=tls is not None,
                 acl_rules=len(acl["rules"]) if acl else 0, unacked_ms=config.unacked_bound() if bus.bounded else 0,
                 send_buffer=config.send_buffer)
        try:
            await stop.wait()
        finally:
            await bus.close()
            log.info("router stopped")

    return run(main)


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
                    print("\r" + status_line(state, arrivals, now).ljust(100), end="", flush=True)
                elif now - last >= 5.0:
                    print(status_line(state, arrivals, now), flush=True)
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


def run_trials_zenoh(library: Any, config: FieldConfig, n: int, messaging: MessagingConfig, channel: ChannelConfig,
                     seed: int, coord: CoordinationConfig | None = None, progress: Any = None,
                     cases: tuple[str, ...] = (str(ROOT / "cases"),), workdir: Path | None = None,
                     scene: Any = None, robots: int = 2) -> Any:
    """Experiment 1 over the daemons in lockstep: the same seeded trials as :func:`lab.sim.trials.run_trials` (a team
    of ``robots``), each set up in fieldsim and in fresh brains by a ``trial`` control message, run until the
    coordinator's execution ended and every robot is back in WAIT_INFO (or the trial limit), and judged the same
    way. ``scene``: a :class:`lab.watch.scene.SceneRecorder` that records them one after the other, from what the
    daemons put on Zenoh."""
    lib = trial_library(library)
    with tempfile.TemporaryDirectory(prefix="casecoord-") as tmp:
        base = Path(workdir or tmp)
        endpoint = unix_endpoint(Path(tmp))
        path = write_team(base / "trials", endpoint, peer=True, messaging=messaging, coord=coord, seed=seed,
                          channel=channel, config=config, cases=cases, retrieval=library.retrieval,
                          robots=tuple(str(k) for k in range(1, robots + 1)))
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
