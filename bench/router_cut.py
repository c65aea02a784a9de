"""A client cut off the router: do the others still get their samples, and does its token vanish?

``.venv/bin/python -m bench.router_cut [--json]``, as root (iproute2 network namespaces, lab.ops.netns). A
Zenoh router set up as ``casecoord router`` sets it up, in a namespace with a bridge; clients set up as the
daemons set them up (``[bus]`` defaults), each in a namespace of its own: ``pub`` streams 2,000 samples/s to
each of ``x/b`` and ``x/c``; ``b`` and ``b2`` (one namespace, as a robot's robotd and retrieverd) and ``c``
count theirs, and ``c`` prints the liveliness tokens as they come and go. After 3 s the bridge is cut from
``b``'s namespace for 8 s. Four setups of the router (:data:`SETUPS`): Zenoh's defaults (the kernel's bound on
unacknowledged data, about 15 minutes, and its autotuned send buffers), the lease's bound alone (``[bus]
unacked_ms``, casecoord.net.tcp), the bound and a 1 MiB send buffer (``[bus] send_buffer``) as ``casecoord router``
sets it up, and the same on the universal transport. docs/failover.md ("A robot off the network must not hold
up the router") says what it found.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from itertools import pairwise
from pathlib import Path

import zenoh

from casecoord.config.network import BusConfig
from casecoord.net.bus import Bus, zenoh_config
from lab.launch.processes import Processes
from lab.ops.netns import PORT, Fabric, Unavailable, wait_listening

ROOT = Path(__file__).resolve().parents[1]

CUT_AFTER, CUT_FOR = 3.0, 8.0


# the router's transport, unacked_ms (None: the lease) and send_buffer: Zenoh's defaults, the bound alone,
# casecoord's, and casecoord's on the universal transport
SETUPS = (("lowlatency", 0, 0), ("lowlatency", None, 0), ("lowlatency", None, 1 << 20), ("universal", None, 1 << 20))


def role(name: str, endpoint: str, transport: str, unacked_ms: int | None, send_buffer: int) -> None:
    """One process of the setup (run in its namespace by :func:`trial`): JSON lines on stdout."""
    router = name == "router"
    cfg = BusConfig(mode="router" if router else "client", listen=(endpoint,) if router else (),
                    connect=() if router else (endpoint,), transport=transport if router else "lowlatency",
                    unacked_ms=unacked_ms if router else None, send_buffer=send_buffer)

    def say(**kw: object) -> None:
        print(json.dumps({"t": time.monotonic(), **kw}), flush=True)

    if router:  # opened as casecoord router opens it: the bound and the send buffer on its links
        bus = asyncio.run(Bus(cfg).open())  # noqa: F841  (kept: the router lives with it)
        say(up=True)
        time.sleep(1e9)
    runtime = cfg.runtime()
    if runtime:
        os.environ.setdefault("ZENOH_RUNTIME", runtime)

    session = zenoh.open(zenoh_config(cfg))
    token = session.liveliness().declare_token(f"alive/{name}")  # noqa: F841  (kept: the token lives with it)
    if name == "pub":
        pb, pc = session.declare_publisher("x/b"), session.declare_publisher("x/c")
        while True:
            pb.put(b"p" * 200)
            pc.put(b"p" * 200)
            time.sleep(0.0005)
    count = [0]

    def on_token(sample: zenoh.Sample) -> None:  # every client watches the tokens, as the daemons do
        if name == "c":
            say(token=str(sample.key_expr), up=sample.kind == zenoh.SampleKind.PUT)

    keep = [session.declare_subscriber(f"x/{name.rstrip('2')}", lambda s: count.__setitem__(0, count[0] + 1)),
            session.liveliness().declare_subscriber("alive/*", on_token, history=True)]
    while keep:
        time.sleep(0.25)
        say(got=count[0])


def longest_silence(counts: list[tuple[float, int]], start: float) -> float:
    """The longest time, from ``start`` on, over which a count of samples received (``(t, count)`` reports)
    did not grow."""
    silent, since = 0.0, None
    for (t0, a), (t1, b) in pairwise(counts):
        if t1 < start:
            continue
        if b == a:
            since = t0 if since is None else since
            silent = max(silent, t1 - since)
        else:
            since = None
    return silent


def trial(transport: str, unacked_ms: int | None, send_buffer: int) -> dict[str, object]:
    """The cut with the router on ``transport``, ``unacked_ms`` and ``send_buffer``: c's samples/s before and
    during it, the longest time c got nothing, and when b's and b2's tokens vanished (s after the cut; None: not
    while it lasted)."""
    fabric = Fabric(("a", "b", "c"))
    infra = Processes(Path(tempfile.mkdtemp(prefix="router-cut-")))  # the router, its log kept there
    procs: dict[str, subprocess.Popen[str]] = {}
    try:
        fabric.up()
        ep = fabric.endpoint

        def command(ns: str, name: str) -> list[str]:
            return ["ip", "netns", "exec", ns, sys.executable, "-m", "bench.router_cut", "--role", name,
                    "--endpoint", ep, "--transport", transport,
                    "--unacked-ms", "lease" if unacked_ms is None else str(unacked_ms),
                    "--send-buffer", str(send_buffer)]

        router = infra.spawn("router", command(fabric.router_ns, "router"))
        wait_listening(fabric.addr(1), PORT, 20, router, infra)

        def start(ns: str, name: str) -> None:
            procs[name] = subprocess.Popen(command(ns, name), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                           text=True)

        for name, ns in (("b", "b"), ("b2", "b"), ("c", "c")):
            start(fabric.ns[ns], name)
        time.sleep(1.0)
        start(fabric.ns["a"], "pub")
        time.sleep(CUT_AFTER)
        cut = time.monotonic()
        fabric.cut(("b",))
        time.sleep(CUT_FOR)
        fabric.heal(("b",))
        time.sleep(1.0)
    finally:
        for p in procs.values():
            p.kill()
        infra.stop()
        fabric.down()
    out, _ = procs["c"].communicate(timeout=10)
    lines = [json.loads(x) for x in out.splitlines() if x.startswith("{")]
    counts = [(r["t"], r["got"]) for r in lines if "got" in r]
    rate = [(t1, (b - a) / (t1 - t0)) for (t0, a), (t1, b) in pairwise(counts)]
    before = [r for t, r in rate if cut - 2.0 <= t <= cut]
    during = [r for t, r in rate if cut + 0.5 <= t <= cut + CUT_FOR]
    silent = longest_silence(counts, cut)

    def gone(who: str) -> float | None:
        t = [r["t"] - cut for r in lines if r.get("token") == f"alive/{who}" and not r["up"] and r["t"] > cut]
        return round(t[0], 2) if t and t[0] <= CUT_FOR else None

    return {"router_transport": transport, "unacked_ms": "lease" if unacked_ms is None else unacked_ms,
            "send_buffer": send_buffer,
            "longest_silence_s": round(silent, 2),
            "before_per_s": round(statistics.median(before)) if before else None,
            "during_min_per_s": round(min(during)) if during else None,
            "during_median_per_s": round(statistics.median(during)) if during else None,
            "b_token_gone_s": gone("b"), "b2_token_gone_s": gone("b2")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object")
    parser.add_argument("--role", help=argparse.SUPPRESS)
    parser.add_argument("--endpoint", help=argparse.SUPPRESS)
    parser.add_argument("--transport", default="lowlatency", help=argparse.SUPPRESS)
    parser.add_argument("--unacked-ms", default="lease", help=argparse.SUPPRESS)
    parser.add_argument("--send-buffer", default="0", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role:  # one of the trial's own processes
        if args.role not in ("router", "pub", "b", "b2", "c") or not args.endpoint:
            parser.error("--role router|pub|b|b2|c needs --endpoint")
        try:
            unacked = None if args.unacked_ms == "lease" else int(args.unacked_ms)
            role(args.role, args.endpoint, args.transport, unacked, int(args.send_buffer))
        except ValueError as exc:  # a bad endpoint or transport (pydantic's ValidationError is one)
            parser.error(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
        return 0

    if os.geteuid() != 0:
        print("router_cut: network namespaces need root", file=sys.stderr)
        return 1
    rows = []
    try:
        for setup in SETUPS:
            rows.append(trial(*setup))
    except (Unavailable, AssertionError) as exc:  # no namespaces here; the router did not listen (its log)
        print(f"router_cut: {exc}", file=sys.stderr)
        return 1
    print(f"a stream of 2,000 samples/s to c, b's namespace (b, b2) cut off the bridge for {CUT_FOR:g} s:")
    print(f"  {'router transport':<17} {'unacked':>8} {'buffer':>7} {'c before':>10} {'c during: min':>14} "
          f"{'median':>8} {'c silent':>9} {'b token':>9} {'b2 token':>9}")

    def gone(v: object) -> str:
        return "never" if v is None else f"{v:.2f} s"

    for r in rows:
        bound = "kernel" if r["unacked_ms"] == 0 else str(r["unacked_ms"])
        buffer = f"{r['send_buffer'] >> 20} MiB" if r["send_buffer"] else "auto"
        print(f"  {r['router_transport']:<17} {bound:>8} {buffer:>7} {r['before_per_s']!s:>8}/s "
              f"{r['during_min_per_s']!s:>12}/s {r['during_median_per_s']!s:>6}/s {r['longest_silence_s']:>7.2f} s "
              f"{gone(r['b_token_gone_s']):>9} {gone(r['b2_token_gone_s']):>9}")
    if args.json:
        print(json.dumps({"rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
