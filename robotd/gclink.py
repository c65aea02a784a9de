"""robotd's link to the SPL GameController (docs/gamecontroller.md): the packets it hears on UDP (``[gamecontroller]
listen``), the game's state it publishes on ``game/<id>`` for the team, the teammates' states it follows when its
own listener goes quiet (:class:`casecoord.domain.gamecontroller.GameView`), and its return packets to the
GameController (``RGrt`` version 4, every ``return_period`` seconds, to the sender's address at ``return_port``).

Every robot binds the port with SO_REUSEADDR and SO_REUSEPORT, so several robotd on one host (a lockstep team, the
tests) share it: a broadcast reaches all of them, a unicast packet one of them, which the others then follow over
the team's keys. A bad or foreign datagram is counted by reason and ignored; a forged or malformed teammate's
state, likewise.
"""

from __future__ import annotations

import asyncio
import socket
import time
from collections.abc import Callable

from casecoord.config.teamfile import GameControllerSection
from casecoord.domain.gamecontroller import (
    GameState,
    GameView,
    Listener,
    ReturnData,
    SharedStates,
    encode_shared,
    significant,
)
from casecoord.protocol.auth import ControlAuth

PUBLISH_EVERY = 1.0  # s: a robot republishes the state it hears at least this often (and at once on a change)


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, link: GameLink) -> None:
        self.link = link

    def datagram_received(self, data: bytes, addr: tuple) -> None:
        self.link.datagram(data, addr)

    def error_received(self, exc: Exception) -> None:
        self.link.socket_errors += 1


def bind_shared(host: str, port: int) -> socket.socket:
    """A UDP socket on ``host:port`` that other robotd on the same host may bind too, receiving broadcasts."""
    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if hasattr(socket, "SO_REUSEPORT"):
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
    sock.setblocking(False)
    try:
        sock.bind((host.strip("[]"), port))
    except OSError:
        sock.close()
        raise
    return sock


class GameLink:
    """One robot's GameController link. ``adopt(state)`` runs (under the bus's lock) whenever the state the robot
    follows changes; ``publish(key, payload)`` puts on the bus; ``pose()`` gives the return packet's fields."""

    def __init__(self, section: GameControllerSection, robots: tuple[str, ...], me: str, game_key: str,
                 publish: Callable[[str, bytes], None], adopt: Callable[[GameState], None], lock: object,
                 auth: ControlAuth | None = None, warn: Callable[..., None] | None = None) -> None:
        self.section, self.me, self.game_key = section, me, game_key
        self.listener = Listener(section.team_number, robots)
        self.view = GameView(me, section.stale_after)
        self.publish, self.adopt, self.lock, self.auth = publish, adopt, lock, auth
        self.warn = warn or (lambda what, **kw: None)
        self.transport: asyncio.DatagramTransport | None = None
        self.source: str | None = None  # the GameController's host (its newest packet's)
        self.last_published = -1e9
        self.published: tuple = ()
        self.shared = SharedStates(self.view, auth, lambda why, key: self.warn(
            "teammate's game state rejected", why=why, key=key))
        self.returns_sent = 0
        self.socket_errors = 0

    async def open(self) -> None:
        """Bind the listen address (OSError when it cannot)."""
        host, _, port = self.section.listen.rpartition(":")
        sock = bind_shared(host, int(port))
        loop = asyncio.get_running_loop()
        self.transport, _ = await loop.create_datagram_endpoint(lambda: _Datagrams(self), sock=sock)

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()

    # --- in ---------------------------------------------------------------------------------------------

    def datagram(self, data: bytes, addr: tuple) -> None:
        """A datagram on the listen port (the event loop's thread)."""
        now = time.monotonic()
        with self.lock:
            before = dict(self.listener.rejected)
            state = self.listener.receive(now, data, f"{addr[0]}:{addr[1]}")
            if state is None:
                why = next((k for k, n in self.listener.rejected.items() if n != before.get(k)), "bad packet")
                self.warn("GameController packet ignored", why=why, sender=f"{addr[0]}:{addr[1]}")
                return
            self.source = addr[0]
            if self.view.offer(now, self.me, state):
                self.adopt(self.view.current)
            if significant(state) != self.published or now - self.last_published >= PUBLISH_EVERY:
                self._publish(now, state)

    def _publish(self, now: float, state: GameState) -> None:
        data = encode_shared(self.me, state, self.listener.packets, dict(self.listener.rejected))
        if self.auth is not None:
            data = self.auth.sign(self.game_key, data, time.time())
        self.publish(self.game_key, data)
        self.published, self.last_published = significant(state), now

    def peer(self, key: str, data: bytes) -> None:
        """A teammate's published state (Zenoh's thread, under the bus's lock)."""
        if key == self.game_key:
            return
        if self.shared.heard(key, data, time.monotonic(), time.time()):
            self.adopt(self.view.current)

    # --- out --------------------------------------------------------------------------------------------

    async def send_returns(self, fields: Callable[[], ReturnData | None]) -> None:
        """Return packets every ``return_period`` seconds to the GameController of the state it follows (its own
        listener's, or a teammate's when a unicast packet went to another robotd on its host), while it is heard."""
        port = self.section.return_port
        while True:
            await asyncio.sleep(self.section.return_period)
            with self.lock:
                state, heard = self.view.current, self.view.heard_at
                packet = fields() if state is not None else None
            if not port or packet is None or self.transport is None or time.monotonic() - (heard or -1e9) > 5.0:
                continue
            host = self.source or state.source.rpartition(":")[0].strip("[]")
            try:
                self.transport.sendto(packet.encode(), (host, port))
                self.returns_sent += 1
            except OSError as exc:
                self.socket_errors += 1
                self.warn("return packet not sent", error=str(exc)[:120])

    def report(self) -> dict:
        """The figures ``casecoord status`` and the reports show."""
        s = self.view.current
        return {"packets": self.listener.packets, "rejected": dict(self.listener.rejected),
                "peer_states": self.shared.states, "peer_rejected": dict(self.shared.rejected),
                "returns_sent": self.returns_sent, "source": self.source,
                "state": s.to_dict() if s is not None else None}
