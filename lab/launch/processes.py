"""The team as real processes: fieldsim, retrieverd and one robotd per robot, spawned as children (never forked
from this process, whose Zenoh threads a fork would break), supervised, pinned to CPUs and scheduled as the
team config says, stopped cleanly.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from casecoord.net.bus import EXIT_WEDGED
from lab.launch.teamfile import ROOT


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


def unix_endpoint(directory: Path, name: str = "router") -> str:
    return f"unixsock-stream/{directory / (name + '.sock')}"
