"""The messaging floor of a lockstep frame: the daemons' exchange with no work in it.

Four processes over :mod:`casecoord.net.bus`, configured as the daemons are (Zenoh peers over loopback TCP that find
each other through this process, the same handlers on Zenoh's callback threads, the same Zenoh threads, the
answering roles ``SCHED_BATCH`` as ``[sim] batch`` makes the robots and retrieverd): a field
that puts two perceptions per frame (one read by robot 1 and the retriever, one by robot 2) and, on the third
answer, puts the next frame's; two robots that answer with a command, and a retriever that answers on
``sync``. Payloads have the sizes of the real ones. No physics, no brains, no signing: what is left is what
Zenoh and the handlers cost on this machine, the ceiling of any daemon over this bus. ``bench/daemons.py`` runs
it as its peer.

Prints a table and, with ``--json``, one JSON object of the figures as the last line.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from casecoord.config.args import integer
from casecoord.config.network import BusConfig
from casecoord.net.bus import Bus, Keys, leave_process
from casecoord.net.node import Log, WakeLatency
from lab.launch.processes import batched, set_batch, unix_endpoint

ROOT = Path(__file__).resolve().parent.parent

PERCEPTION_BYTES = 120
COMMAND_BYTES = 40
END = (2**63 - 1).to_bytes(8, "little")
KEYS = Keys("floor")


def _config(endpoint: str) -> BusConfig:
    return BusConfig(mode="peer", connect=(endpoint,), listen=("tcp/127.0.0.1:0",))


async def _field(bus: Bus, frames: int, warmup: int, low_latency: bool) -> dict:
    wake = WakeLatency(Log("floor", "text", "warning"))
    pad = bytes(PERCEPTION_BYTES - 8)
    loop = asyncio.get_running_loop()
    done = asyncio.Event()
    state = {"frame": 0, "got": set(), "t0": 0.0, "wall": 0.0}

    def publish() -> None:
        tag = state["frame"].to_bytes(8, "little")
        bus.put(KEYS.perception("1"), tag + pad)
        bus.put(KEYS.perception("2"), tag + pad)

    def answer(key: str, data: bytes) -> None:  # Zenoh's thread, under the bus's lock
        if int.from_bytes(data[:8], "little") != state["frame"] or state["wall"]:
            return
        state["got"].add(key)
        if len(state["got"]) < 3:
            return
        state["got"] = set()
        state["frame"] += 1
        if state["frame"] == warmup:
            state["t0"] = time.perf_counter()
        if state["frame"] == warmup + frames:
            state["wall"] = time.perf_counter() - state["t0"]
            loop.call_soon_threadsafe(done.set)
            return
        publish()

    bus.handle(KEYS.command("*"), answer)
    bus.handle(KEYS.sync("*"), answer)
    if low_latency:
        wake.hold()
    try:
        end = time.monotonic() + 30.0
        while not done.is_set():  # the first frame again until every peer is there and answers
            with bus.lock:
                before = state["frame"]
                if before == 0:
                    state["got"] = set()
                    publish()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(done.wait(), 0.2 if before == 0 else 5.0)
            stalled = before > 0 and state["frame"] == before and not done.is_set()  # no frame in 5 s
            if stalled or (before == 0 and time.monotonic() > end):
                raise RuntimeError(f"frame {state['frame']}: the peers did not answer")
    finally:
        wake.release()
        for rid in ("1", "2"):
            bus.put(KEYS.perception(rid), END)
    wall = state["wall"]
    return {"frames": frames, "wall_s": round(wall, 3), "frames_per_s": round(frames / wall, 1),
            "realtime_factor": round(frames / wall / 30, 1), "low_latency": wake.taken}


async def _participant(bus: Bus, role: str) -> None:
    reads = KEYS.perception("2" if role == "robot2" else "1")
    answer = {"robot1": KEYS.command("1"), "robot2": KEYS.command("2"), "retriever": KEYS.sync("retriever")}[role]
    pad = bytes(COMMAND_BYTES - 8) if role != "retriever" else b""
    loop = asyncio.get_running_loop()
    ended = asyncio.Event()

    def perceive(key: str, data: bytes) -> None:  # Zenoh's thread, under the bus's lock
        if data[:8] == END:
            loop.call_soon_threadsafe(ended.set)
            return
        bus.put(answer, data[:8] + pad)

    bus.handle(reads, perceive)
    with contextlib.suppress(TimeoutError):
        await asyncio.wait_for(ended.wait(), 600)


async def _role(role: str, endpoint: str, frames: int, warmup: int, low_latency: bool) -> None:
    bus = await Bus(_config(endpoint)).open()
    try:
        if role == "field":
            print(json.dumps(await _field(bus, frames, warmup, low_latency)), flush=True)
        else:
            await _participant(bus, role)
    finally:
        await bus.close()


PROCESS = {"robot1": "robotd.1", "robot2": "robotd.2", "retriever": "retrieverd", "field": "fieldsim"}


def floor(frames: int = 6000, low_latency: bool = True, warmup: int = 300, batch: bool = True) -> dict:
    """One run of the four processes; the field's figures. ``batch``: the roles whose daemons ``[sim] batch``
    runs as ``SCHED_BATCH`` (:func:`lab.launch.processes.batched`) run so too."""

    async def run(tmp: Path) -> dict:
        endpoint = unix_endpoint(tmp)
        rendezvous = await Bus(BusConfig(mode="peer", listen=(endpoint,))).open()
        procs = []
        for role, name in PROCESS.items():
            procs.append(subprocess.Popen([sys.executable, "-m", "bench.floor", "--role", role, "--endpoint", endpoint,
                                           "--frames", str(frames), "--warmup", str(warmup),
                                           *(["--low-latency"] if low_latency else [])],
                                          stdout=subprocess.PIPE if role == "field" else subprocess.DEVNULL,
                                          text=True, cwd=ROOT))
            if batch and batched(name):  # before the child starts a thread, as lab.launch.processes does
                set_batch(procs[-1].pid)
        try:
            out, _ = await asyncio.to_thread(procs[-1].communicate, timeout=300)
            for p in procs[:-1]:
                await asyncio.to_thread(p.wait, 30)
        finally:
            for p in procs:
                if p.poll() is None:
                    p.kill()
            await rendezvous.close()
        if procs[-1].returncode != 0:
            raise RuntimeError(f"the floor's field process failed ({procs[-1].returncode})")
        return json.loads(out.strip().splitlines()[-1])

    with tempfile.TemporaryDirectory(prefix="cc-floor-") as tmp:
        return asyncio.run(run(Path(tmp)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=integer("frames", 1, 10_000_000), default=6000)
    parser.add_argument("--warmup", type=integer("frames", 1, 100_000), default=300,
                        help="frames before the timing starts")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--role", choices=("field", "robot1", "robot2", "retriever"), help=argparse.SUPPRESS)
    parser.add_argument("--endpoint", help=argparse.SUPPRESS)
    parser.add_argument("--low-latency", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role:
        asyncio.run(_role(args.role, args.endpoint, args.frames, args.warmup, args.low_latency))
        leave_process(0)  # as a daemon leaves: Zenoh's threads must not meet the interpreter's finalization
    rows = [floor(args.frames, ll, args.warmup) for ll in (True, False)]
    print(f"{'low latency':<12} {'frames':>7} {'frames/s':>9} {'x real time':>12}")
    for r in rows:
        print(f"{'on' if r['low_latency'] else 'off':<12} {r['frames']:>7} {r['frames_per_s']:>9.0f} "
              f"{r['realtime_factor']:>11.1f}x")
    if args.json:
        print(json.dumps({"floor": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
