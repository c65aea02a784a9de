"""Linux network namespaces as separate hosts, for tests and benchmarks: a Zenoh router in a namespace of its
own with a bridge, member namespaces joined to it by veth pairs, and a veth from the root namespace. A member
can be cut off the bridge (a partition) and healed. Needs root and ``ip`` (iproute2) with bridge and veth
support: :class:`Unavailable` otherwise. Every namespace and link is removed by :meth:`Fabric.down`."""

from __future__ import annotations

import contextlib
import os
import secrets
import socket
import subprocess
import time
from typing import Any

PORT = 7447


class Unavailable(Exception):
    """This machine cannot make namespaces (not root, no iproute2, no bridge or veth)."""


def ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    r = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=15)
    if check and r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {(r.stderr or r.stdout).strip()} (exit {r.returncode})")
    return r


class Fabric:
    """A router namespace holding a bridge on 10.77.<subnet>.0/24, member namespaces on veth pairs into it (host
    numbers 2, 3, ...) and a veth from the root namespace (10.77.<subnet>.100)."""

    def __init__(self, members: tuple[str, ...]) -> None:
        tag = f"{os.getpid()}{secrets.token_hex(1)}"  # unique per run; interface names stay under 16 bytes
        self.router_ns = f"ccr-{tag}"
        self.ns = {m: f"cc{m}-{tag}" for m in members}
        assert self.router_ns not in self.ns.values() and len(set(self.ns.values())) == len(members)
        self.host_link = f"cch{tag}"
        self.subnet = self._free_subnet()
        self.created: list[str] = []

    @staticmethod
    def _free_subnet() -> int:
        used = ip("-4", "route", "show").stdout + ip("-4", "-o", "addr", "show").stdout
        start = os.getpid() % 200 + 20
        for k in range(200):
            x = (start + k) % 254 + 1
            if f"10.77.{x}." not in used:
                return x
        raise RuntimeError("no free 10.77.x.0/24 subnet")

    def addr(self, host: int) -> str:
        return f"10.77.{self.subnet}.{host}"

    @property
    def endpoint(self) -> str:
        return f"tcp/{self.addr(1)}:{PORT}"

    @staticmethod
    def _may(what: str, *args: str) -> None:
        """A first use of a kernel feature or a privilege: :class:`Unavailable`, with the error, when this machine
        lacks it (a container without CAP_SYS_ADMIN/CAP_NET_ADMIN, a kernel without bridge or veth)."""
        r = ip(*args, check=False)
        if r.returncode != 0:
            raise Unavailable(f"{what}: ip {' '.join(args)}: {(r.stderr or r.stdout).strip()}")

    def _add_ns(self, name: str, first: bool = False) -> None:
        if first:
            self._may("cannot create a network namespace", "netns", "add", name)
        else:
            ip("netns", "add", name)
        self.created.append(name)
        if first:
            self._may("cannot configure a network namespace", "-n", name, "link", "set", "lo", "up")
        else:
            ip("-n", name, "link", "set", "lo", "up")

    def _veth(self, ns: str | None, name: str, bridge_end: str, first: bool = False) -> None:
        """A veth pair ``name`` (in ``ns``, the root namespace if None) <-> ``bridge_end`` on the bridge."""
        args = (*(["-n", ns] if ns else []), "link", "add", name, "type", "veth", "peer", "name", bridge_end,
                "netns", self.router_ns)
        if first:
            self._may("no veth support", *args)
        else:
            ip(*args)
        ip("-n", self.router_ns, "link", "set", bridge_end, "master", "br0")
        ip("-n", self.router_ns, "link", "set", bridge_end, "up")

    def up(self) -> None:
        r = self.router_ns
        self._add_ns(r, first=True)
        self._may("no bridge support", "-n", r, "link", "add", "br0", "type", "bridge")
        ip("-n", r, "addr", "add", f"{self.addr(1)}/24", "dev", "br0")
        ip("-n", r, "link", "set", "br0", "up")
        for host, ns in enumerate(self.ns.values(), start=2):
            self._add_ns(ns)
            self._veth(ns, "eth0", f"v{host}", first=host == 2)
            ip("-n", ns, "addr", "add", f"{self.addr(host)}/24", "dev", "eth0")
            ip("-n", ns, "link", "set", "eth0", "up")
        self._veth(None, self.host_link, "v100")
        ip("addr", "add", f"{self.addr(100)}/24", "dev", self.host_link)
        ip("link", "set", self.host_link, "up")

    def cut(self, members: tuple[str, ...]) -> None:
        """A partition: ``members`` (their namespaces) lose the bridge, so they reach nobody and nobody them."""
        for m in members:
            ip("-n", self.router_ns, "link", "set", f"v{self.host(m)}", "down")

    def heal(self, members: tuple[str, ...]) -> None:
        for m in members:
            ip("-n", self.router_ns, "link", "set", f"v{self.host(m)}", "up")

    def host(self, member: str) -> int:
        return list(self.ns).index(member) + 2

    def down(self) -> None:
        """Delete the root end of the host veth (its peer goes with it) and every namespace (their veth ends go
        with them), then wait for the kernel to finish: namespace deletion is asynchronous."""
        ip("link", "del", self.host_link, check=False)
        for ns in reversed(self.created):
            ip("netns", "del", ns, check=False)
        end = time.monotonic() + 10
        while self.leftovers() and time.monotonic() < end:
            time.sleep(0.1)

    def leftovers(self) -> list[str]:
        names = set(ip("netns", "list", check=False).stdout.split())
        out = [ns for ns in (self.router_ns, *self.ns.values()) if ns in names]
        if ip("link", "show", "dev", self.host_link, check=False).returncode == 0:
            out.append(self.host_link)
        return out


def wait_listening(host: str, port: int, timeout: float, router: subprocess.Popen, procs: Any) -> None:
    """The router accepts TCP connections (from the root namespace, over the bridge)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if router.poll() is not None:
            raise AssertionError(f"the router exited with {router.returncode}:\n{procs.log_tail('router')}")
        with contextlib.suppress(OSError), socket.create_connection((host, port), timeout=0.5):
            return
        time.sleep(0.1)
    raise AssertionError(f"the router does not listen on {host}:{port} after {timeout} s:\n"
                         f"{procs.log_tail('router')}")


def netns_of(pid: int) -> str:
    return ip("netns", "identify", str(pid)).stdout.strip()
