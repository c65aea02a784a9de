"""A bound on how long a TCP link may hold unacknowledged data (Linux's ``TCP_USER_TIMEOUT``).

A router's link to a client whose network went away (a robot out of WiFi range, a cable pulled) keeps taking
writes until its send buffer is full; then Zenoh's write to it waits, and with it the forwarding of everything
the same task carries, to every other client too. Zenoh's lease does not end that wait, and the kernel gives up
on the link only after ``tcp_retries2`` (about 15 minutes). With ``TCP_USER_TIMEOUT`` the kernel ends such a link
once its data has waited that long for an acknowledgement, the write fails, Zenoh closes the session, and the
router forwards again (docs/failover.md, "A robot off the network must not hold up the router").

Zenoh opens its sockets itself and has no setting for it, so :func:`bound_unacked` sets the option on the
process's TCP sockets that appeared since :func:`socket_inodes` was called: the listeners Zenoh opened (the
connections they accept inherit it) and any connection already accepted. Elsewhere than on Linux it does
nothing.
"""

from __future__ import annotations

import contextlib
import os
import socket

FD_DIR = "/proc/self/fd"
SUPPORTED = hasattr(socket, "TCP_USER_TIMEOUT") and os.path.isdir(FD_DIR)


def socket_inodes() -> dict[int, int]:
    """This process's open sockets: file descriptor -> socket inode."""
    if not SUPPORTED:
        return {}
    found = {}
    for name in os.listdir(FD_DIR):
        with contextlib.suppress(OSError, ValueError):
            target = os.readlink(f"{FD_DIR}/{name}")
            if target.startswith("socket:["):
                found[int(name)] = int(target[8:-1])
    return found


def bound_unacked(before: dict[int, int], ms: int) -> int:
    """Set ``TCP_USER_TIMEOUT`` to ``ms`` on the TCP sockets opened since ``before`` (:func:`socket_inodes`);
    the number set."""
    if not SUPPORTED or ms <= 0:
        return 0
    old = set(before.values())
    done = 0
    for fd, inode in socket_inodes().items():
        if inode in old:
            continue
        try:
            s = socket.socket(fileno=fd)
        except OSError:  # closed meanwhile, or not a socket Python can wrap
            continue
        try:
            if s.family in (socket.AF_INET, socket.AF_INET6) and s.type == socket.SOCK_STREAM:
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_USER_TIMEOUT, ms)
                done += 1
        except OSError:
            pass
        finally:
            s.detach()  # the descriptor stays Zenoh's
    return done

