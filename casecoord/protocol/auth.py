"""Message authentication for team and coordination messages: a truncated HMAC-SHA256 and a replay window.

Wire form of a signed message: ``data || epoch (4 bytes, big-endian) || tag (8 bytes)``, where ``data`` is the
protocol's msgpack array (it holds the sender and its sequence number), ``epoch`` is the sender's start time in
tenths of a second since 2026-01-01 (a restarted sender starts a newer epoch, so its sequence may start again)
and ``tag = HMAC-SHA256(team key, key expression || data || epoch)[:8]``. Covering the key expression binds a
message to its sender, its receiver and its team: a copy put under another key does not verify. The largest
message (a Status with a 40-character case id) stays within 128 bytes signed.

:class:`Verifier` keeps, per sender, the newest epoch and the sequence numbers seen in a window below the
highest: a forged or corrupted message fails the tag, an old epoch or a sequence below the window is a replay.
A sequence seen before is a duplicate while it could still be a retransmission (within ``retransmit`` seconds
of its first copy: the reliable protocol re-acks a retransmission whose first ack was lost, so the caller
decides whether such a duplicate may pass), and a replay after that. A replay inside that time is
byte-for-byte a retransmission: it can only make the receiver ack again. Sans-IO: nothing here reads a clock.

Limits (docs/hardening.md, "Authentication"): a receiver that restarts has no window yet, so until the sender's next
message it cannot tell a replay from the current epoch's unseen messages; keep team keys per event.
"""

from __future__ import annotations

import hashlib
import hmac
import os
from dataclasses import dataclass, field
from pathlib import Path

TAG_BYTES = 8
EPOCH_BYTES = 4
OVERHEAD = TAG_BYTES + EPOCH_BYTES
WINDOW = 1024  # sequence numbers older than the highest by more than this are replays
EPOCH_ORIGIN = 1_767_225_600.0  # 2026-01-01T00:00:00Z
KEY_ENV = "CASECOORD_TEAM_KEY"
MIN_KEY_BYTES = 16


class AuthKeyError(ValueError):
    """A team key that cannot be used (too short, unreadable file)."""


def epoch_at(wall: float, last: int = -1) -> int:
    """The epoch for a sender starting at wall time ``wall`` (seconds); always after ``last``."""
    return max(last + 1, int((wall - EPOCH_ORIGIN) * 10)) % 2**32


def parse_key(text: str | bytes, where: str) -> bytes:
    """A team key from its text: hex (``openssl rand -hex 32``) or any string of at least 16 bytes."""
    raw = text.strip() if isinstance(text, bytes) else text.strip().encode()
    try:
        key = bytes.fromhex(raw.decode("ascii"))
    except (UnicodeDecodeError, ValueError):
        key = raw
    if len(key) < MIN_KEY_BYTES:
        raise AuthKeyError(f"{where}: the team key has {len(key)} bytes, at least {MIN_KEY_BYTES} are needed "
                        "(make one with: openssl rand -hex 32)")
    return key


def load_key(key_file: Path | None, env: dict[str, str] | None = None) -> bytes | None:
    """The team key: ``$CASECOORD_TEAM_KEY`` if set, else ``key_file`` if given; None when neither is."""
    env = os.environ if env is None else env
    if env.get(KEY_ENV):
        return parse_key(env[KEY_ENV], f"${KEY_ENV}")
    if key_file is None:
        return None
    try:
        return parse_key(key_file.read_bytes(), str(key_file))
    except OSError as exc:
        raise AuthKeyError(f"{key_file}: cannot read the team key ({exc.strerror})") from exc


class Signer:
    def __init__(self, key: bytes, epoch: int) -> None:
        self.key = key
        self.epoch = epoch
        self._epoch_bytes = epoch.to_bytes(EPOCH_BYTES, "big")

    def sign(self, key_expr: str, data: bytes) -> bytes:
        e = self._epoch_bytes
        tag = hmac.new(self.key, key_expr.encode() + data + e, hashlib.sha256).digest()[:TAG_BYTES]
        return data + e + tag


@dataclass
class _Window:
    epoch: int
    highest: int = -1
    seen: dict[int, float] = field(default_factory=dict)  # seq -> when its first copy came


class Verifier:
    """Checks tags, and per sender the epoch and sequence (see the module's docstring)."""

    def __init__(self, key: bytes, window: int = WINDOW, retransmit: float = 5.0) -> None:
        self.key = key
        self.window = window
        self.retransmit = retransmit  # s: the sender's messenger gives up on a message after less than this
        self.senders: dict[str, _Window] = {}

    def open(self, key_expr: str, payload: bytes) -> tuple[bytes, int] | str:
        """``(data, epoch)`` of a payload whose tag verifies, else the reason it was refused."""
        if len(payload) <= OVERHEAD:
            return "unsigned or truncated"
        data, e, tag = payload[:-OVERHEAD], payload[-OVERHEAD:-TAG_BYTES], payload[-TAG_BYTES:]
        good = hmac.new(self.key, key_expr.encode() + data + e, hashlib.sha256).digest()[:TAG_BYTES]
        if not hmac.compare_digest(tag, good):
            return "bad tag (forged, corrupted or another team's key)"
        return data, int.from_bytes(e, "big")

    def fresh(self, sender: str, epoch: int, seq: int, now: float) -> str:
        """``"new"``, ``"duplicate"`` (seen in this epoch, maybe a retransmission) or why it is a replay;
        records what is new. ``now``: the receiver's clock, in seconds."""
        w = self.senders.get(sender)
        if w is None or epoch > w.epoch:  # first contact, or the sender restarted
            w = self.senders[sender] = _Window(epoch)
        elif epoch < w.epoch:
            return "replay: an old epoch"
        first = w.seen.get(seq)
        if first is not None:
            return "duplicate" if now - first <= self.retransmit else "replay: seen before"
        if seq <= w.highest - self.window:
            return "replay: below the window"
        w.seen[seq] = now
        if seq > w.highest:
            w.highest = seq
            if len(w.seen) > 2 * self.window:
                floor = seq - self.window
                w.seen = {s: at for s, at in w.seen.items() if s > floor}
        return "new"


class ControlAuth:
    """Signed control ops (the lab and the launcher -> the daemons): the tag covers the key expression and the
    JSON, the epoch is the op's wall time. An op is taken within ``max_age`` s of that time (the hosts' clocks
    must agree that well: NTP), and each one only once."""

    def __init__(self, key: bytes, max_age: float = 30.0) -> None:
        self.key, self.max_age = key, max_age
        self._seen: dict[bytes, float] = {}  # tag -> when it may be forgotten (after it is too old anyway)

    def sign(self, key_expr: str, data: bytes, now: float) -> bytes:
        return Signer(self.key, epoch_at(now)).sign(key_expr, data)

    def open(self, key_expr: str, payload: bytes, now: float) -> bytes | str:
        """The JSON of a signed op that is fresh and new, else why it was refused."""
        opened = Verifier(self.key).open(key_expr, payload)
        if isinstance(opened, str):
            return opened
        data, epoch = opened
        age = (epoch_at(now) - epoch) / 10
        if not -self.max_age <= age <= self.max_age:
            return f"replay or clock skew: the op is {age:.1f} s old (at most {self.max_age:g})"
        tag = payload[-TAG_BYTES:]
        if tag in self._seen:
            return "replay: this op was taken already"
        if len(self._seen) > 4096:
            self._seen = {t: until for t, until in self._seen.items() if until > now}
        self._seen[tag] = now + 2 * self.max_age
        return data
