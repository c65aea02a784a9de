"""casecoord.net.tcp: the bound on a link's unacknowledged data (TCP_USER_TIMEOUT) that keeps a router forwarding
when one of its clients stops reading; on plain sockets, on a router's Zenoh session, and with real processes."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from itertools import pairwise
from pathlib import Path

import pytest

from bench import router_cut
from casecoord.config.network import BusConfig
from casecoord.net import tcp
from casecoord.net.bus import Bus
from tests.support import ROOT

pytestmark = [pytest.mark.timeout(120),
              pytest.mark.skipif(not tcp.SUPPORTED, reason="TCP_USER_TIMEOUT and /proc/self/fd are Linux's")]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def user_timeout(s: socket.socket) -> int:
    return s.getsockopt(socket.IPPROTO_TCP, socket.TCP_USER_TIMEOUT)


def test_only_the_tcp_sockets_opened_since_are_bounded_and_accepted_links_inherit_it() -> None:
    old = socket.create_server(("127.0.0.1", 0))
    before = tcp.socket_inodes()
    new = socket.create_server(("127.0.0.1", 0))
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    unix = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        assert tcp.bound_unacked(before, 0) == 0  # 0: the kernel's own retries, nothing set
        assert user_timeout(new) == 0
        assert tcp.bound_unacked(before, 1500) == 1
        assert (user_timeout(old), user_timeout(new)) == (0, 1500)
        with socket.create_connection(new.getsockname()) as client:
            accepted, _ = new.accept()
            with accepted:
                assert user_timeout(accepted) == 1500  # the listener's option is the accepted link's
                assert user_timeout(client) == 0
                accepted.sendall(b"x")  # the descriptors stayed open and usable
                assert client.recv(1) == b"x"
    finally:
        for s in (old, new, udp, unix):
            s.close()


def wmem_max() -> int:
    return int(Path("/proc/sys/net/core/wmem_max").read_text())


@pytest.mark.parametrize(("unacked_ms", "send_buffer", "want"), [(None, 1 << 20, 2000), (750, 1 << 16, 750),
                                                                 (0, 0, 0)])
async def test_a_routers_listener_is_bounded_by_its_lease_and_has_its_send_buffer_unless_configured(
        unacked_ms: int | None, send_buffer: int, want: int) -> None:
    port = free_port()
    config = BusConfig(mode="router", listen=(f"tcp/127.0.0.1:{port}",), unacked_ms=unacked_ms,
                       send_buffer=send_buffer)
    bus = await Bus(config).open()
    try:
        listeners = []
        for fd in tcp.socket_inodes():
            try:
                s = socket.socket(fileno=fd)
            except OSError:
                continue
            try:
                if s.type == socket.SOCK_STREAM and s.family == socket.AF_INET and \
                        s.getsockname()[1] == port and s.getsockopt(socket.SOL_SOCKET, socket.SO_ACCEPTCONN):
                    listeners.append((user_timeout(s), s.getsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF)))
            finally:
                s.detach()
        assert [t for t, _ in listeners] == [want]
        if send_buffer:  # the kernel doubles what it is asked for (its bookkeeping), up to twice wmem_max
            assert listeners[0][1] == 2 * min(send_buffer, wmem_max())
        else:
            assert listeners[0][1] == int(Path("/proc/sys/net/ipv4/tcp_wmem").read_text().split()[1])  # its own
    finally:
        await bus.close()


CLIENT = """
import json, sys, time
from casecoord.config.network import BusConfig
from casecoord.net.bus import zenoh_config
import zenoh
name, endpoint = sys.argv[1:]
session = zenoh.open(zenoh_config(BusConfig(connect=(endpoint,))))
token = session.liveliness().declare_token(f"cut/alive/{name}")
if name == "pub":  # a heavy stream to b (who stops reading) and a light one to c
    to_b, to_c = session.declare_publisher("cut/x/b"), session.declare_publisher("cut/x/c")
    while True:
        to_b.put(b"p" * 20000)
        to_c.put(b"p" * 200)
        time.sleep(0.0005)
got = [0]
keep = [session.declare_subscriber(f"cut/x/{name}", lambda s: got.__setitem__(0, got[0] + 1))]
if name == "c":
    def token_change(s):
        print(json.dumps({"t": time.monotonic(), "token": str(s.key_expr), "up": s.kind == zenoh.SampleKind.PUT}),
              flush=True)
    keep.append(session.liveliness().declare_subscriber("cut/alive/*", token_change, history=True))
while True:
    time.sleep(0.1)
    print(json.dumps({"t": time.monotonic(), "got": got[0]}), flush=True)
"""


def test_a_client_that_stops_reading_holds_up_the_routers_forwarding_for_at_most_about_a_lease(
        tmp_path: Path) -> None:
    """``casecoord router`` and three clients set up as the daemons' buses: ``pub`` streams to ``b`` and ``c``;
    ``b`` is stopped (SIGSTOP, a hung process: its socket fills) for 8 s. The router's link to b ends about a
    lease (2 s) after its data stopped being acknowledged, so c's samples stop for no longer than that, and b's
    token vanishes while it is still stopped. Without the bound (Zenoh's default) c got nothing for 6.7 s of
    8, and b's token stayed until b went on. Each step waits for what it needs (a token, samples), and b stays
    stopped until its token has vanished and c has received again, 8 s at most."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs: dict[str, subprocess.Popen[str]] = {}
    lines: list[dict] = []  # what c prints, as it prints it

    def start(name: str, *command: str, out: int | None = subprocess.DEVNULL) -> None:
        with (tmp_path / f"{name}.log").open("w") as err:
            procs[name] = subprocess.Popen(list(command), stdout=out, stderr=err, text=True, env=env, cwd=tmp_path)

    def read_c() -> None:
        for line in procs["c"].stdout:
            if line.startswith("{"):
                lines.append(json.loads(line))

    def wait_for(what: str, done: Callable[[], bool], cap: float) -> None:
        """Until ``done()``, polled; a generous wall-clock cap, for a machine under load."""
        end = time.monotonic() + cap
        while not done():
            assert time.monotonic() < end and all(p.poll() is None for p in procs.values()), f"no {what}"
            time.sleep(0.05)

    def received_since(t: float) -> bool:
        got = [r["got"] for r in lines if "got" in r and r["t"] >= t]
        return len(got) > 1 and got[-1] > got[0]

    def token_gone() -> float | None:
        return next((r["t"] for r in lines if r.get("token") == "cut/alive/b" and not r["up"]), None)

    try:
        start("router", sys.executable, "-m", "lab.cli", "router", "--listen", endpoint)
        wait_for("router listening", lambda: listening(port), 30)
        start("b", sys.executable, "-c", CLIENT, "b", endpoint)
        start("c", sys.executable, "-c", CLIENT, "c", endpoint, out=subprocess.PIPE)
        threading.Thread(target=read_c, daemon=True).start()
        wait_for("token of b at c", lambda: any(r.get("token") == "cut/alive/b" and r["up"] for r in lines), 30)
        start("pub", sys.executable, "-c", CLIENT, "pub", endpoint)
        wait_for("samples at c", lambda: any(r.get("got", 0) > 0 for r in lines), 30)
        stopped = time.monotonic()
        os.kill(procs["b"].pid, signal.SIGSTOP)
        # b stays stopped until its token has vanished at c and c has received again for 1.5 s since, at most 8 s
        # (the bound of the silence holds well before: a lease, 2 s)
        end = stopped + 8.0
        while time.monotonic() < end:
            gone = token_gone()
            if gone is not None and received_since(gone + 1.5):
                break
            time.sleep(0.05)
        held = time.monotonic() - stopped
        os.kill(procs["b"].pid, signal.SIGCONT)
        wait_for("a report of c after b went on",
                 lambda: any("got" in r and r["t"] > stopped + held for r in reversed(lines)), 10)
    finally:
        for p in procs.values():
            p.kill()
    procs["c"].wait(timeout=10)
    counts = [(r["t"], r["got"]) for r in lines if "got" in r]
    up = [line for line in (tmp_path / "router.log").read_text().splitlines() if "router up" in line]
    assert up and "unacked_ms=2000" in up[0] and "send_buffer=1048576" in up[0], up
    assert any(b > a for (t, a), (_, b) in pairwise(counts) if t < stopped), \
        "c received nothing before b stopped"
    silent = router_cut.longest_silence(counts, stopped)
    assert counts[-1][0] > stopped + held, "c stopped reporting"
    assert silent <= 4.5, f"c got nothing for {silent:.2f} s while b was stopped"
    gone = [r["t"] - stopped for r in lines if r.get("token") == "cut/alive/b" and not r["up"]]
    assert gone and gone[0] <= 6.0, f"b's token vanished {gone[0]:.2f} s after it stopped" if gone else \
        "b's token never vanished"
