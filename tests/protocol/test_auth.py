"""Message authentication (casecoord.protocol.auth) and the transport's use of it: forgeries, replays, another team's
key, a message moved under another key, a restarted sender, and the 128-byte limit."""

from __future__ import annotations

from pathlib import Path

import pytest

from casecoord.config.network import ChannelConfig
from casecoord.net.bus import Keys
from casecoord.net.transport import Transport
from casecoord.protocol.auth import OVERHEAD, AuthKeyError, Signer, Verifier, epoch_at, load_key, parse_key
from casecoord.protocol.messages import MAX_BYTES, Abort, Ack, Assign, Go, Status, TeamState, encode
from casecoord.protocol.messenger import Outgoing

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))
KEYS = Keys("blue")


class FakeBus:
    def __init__(self) -> None:
        self.puts: list[tuple[str, bytes]] = []

    def put(self, key: str, data: bytes) -> None:
        self.puts.append((key, data))


def transport(me: str, key: bytes | None = KEY, clock: float = 2e9, reliable: bool = True) -> tuple[Transport,
                                                                                                      FakeBus]:
    bus = FakeBus()
    tr = Transport(bus, KEYS, me, ["1", "2", "c"], ChannelConfig(latency=0.0, jitter=0.0), 1, key=key,
                   reliable=reliable, clock=lambda: clock)
    return tr, bus


def test_the_largest_message_fits_128_bytes_signed() -> None:
    s = Status("abcdef", 2**32 - 1, 65535, "lost_case", "x" * 40, True, b"12345678", ("aaaaaa",) * 4,
               (-10000.0, -10000.0))
    a = Assign("abcdef", 2**32 - 1, 65535, "x" * 40, True, b"12345678", ("aaaaaa",) * 4, (-10000.0, -10000.0))
    for m in (s, a):
        signed = Signer(KEY, 2**32 - 1).sign(KEYS.coord("abcdef", "all"), encode(m))
        assert len(signed) == len(encode(m)) + OVERHEAD <= MAX_BYTES


def test_a_signed_message_verifies_and_every_changed_byte_is_refused() -> None:
    key_expr = KEYS.coord("c", "1")
    data = encode(Go("c", 7, 3))
    signed = Signer(KEY, 100).sign(key_expr, data)
    assert Verifier(KEY).open(key_expr, signed) == (data, 100)
    for i in range(len(signed)):
        bad = bytearray(signed)
        bad[i] ^= 0x01
        assert isinstance(Verifier(KEY).open(key_expr, bytes(bad)), str), i
    assert Verifier(OTHER).open(key_expr, signed).startswith("bad tag")  # another team's key
    assert Verifier(KEY).open(KEYS.coord("c", "2"), signed).startswith("bad tag")  # moved to another receiver
    assert Verifier(KEY).open(Keys("red").coord("c", "1"), signed).startswith("bad tag")  # another team's keys
    assert Verifier(KEY).open(key_expr, data) == "unsigned or truncated"  # shorter than a tag
    status = encode(Status("c", 1, 1, "assigned", "some-case", False, b"12345678", ("1", "2"), (0.0, 0.0)))
    assert Verifier(KEY).open(key_expr, status).startswith("bad tag")  # unsigned: its last bytes are no tag
    assert Verifier(KEY).open(key_expr, signed[:OVERHEAD]) == "unsigned or truncated"


def test_replay_window_epochs_and_duplicates() -> None:
    v = Verifier(KEY, window=8, retransmit=5.0)
    assert v.fresh("1", 10, 1, 0.0) == "new"
    assert v.fresh("1", 10, 1, 4.0) == "duplicate"  # could be a retransmission: the messenger re-acks it
    assert v.fresh("1", 10, 1, 5.5) == "replay: seen before"  # no sender retransmits that late
    assert v.fresh("1", 10, 30, 6.0) == "new"
    assert v.fresh("1", 10, 22, 6.0) == "replay: below the window"  # 30 - 8
    assert v.fresh("1", 10, 23, 6.0) == "new"  # late but inside the window
    assert v.fresh("1", 9, 100, 6.0) == "replay: an old epoch"
    assert v.fresh("1", 11, 1, 6.0) == "new"  # the sender restarted: a newer epoch, its sequence starts again
    assert v.fresh("1", 10, 31, 6.0) == "replay: an old epoch"
    assert v.fresh("2", 5, 1, 6.0) == "new"  # per sender
    for s in range(2, 200):  # the window's memory stays bounded
        v.fresh("2", 5, s, 6.0)
    assert len(v.senders["2"].seen) <= 2 * 8 + 1


def test_epochs_always_advance() -> None:
    e = epoch_at(2e9)
    assert epoch_at(2e9, e) == e + 1  # a reset within the same tenth of a second still gets a newer epoch
    assert epoch_at(2e9 + 1, e) == e + 10


def test_keys_from_env_or_file(tmp_path: Path) -> None:
    f = tmp_path / "team.key"
    f.write_text("00112233445566778899aabbccddeeff\n")
    assert load_key(f, env={}) == bytes.fromhex("00112233445566778899aabbccddeeff")
    assert load_key(f, env={"CASECOORD_TEAM_KEY": "a passphrase of some length"}) == b"a passphrase of some length"
    assert load_key(None, env={}) is None
    with pytest.raises(AuthKeyError, match="at least 16"):
        parse_key("short", "$CASECOORD_TEAM_KEY")
    with pytest.raises(AuthKeyError, match="cannot read"):
        load_key(tmp_path / "missing.key", env={})


def test_transport_signs_and_drops_forgeries_and_replays() -> None:
    coordinator, cbus = transport("c")
    robot, _ = transport("1")
    coordinator.send(1.0, [Outgoing("1", Go("c", 5, 2)), Outgoing(None, Abort("c", 6, 2, "timeout", "c"))])
    real = list(cbus.puts)
    assert len(real[0][1]) == len(encode(Go("c", 5, 2))) + OVERHEAD
    assert [type(m).__name__ for m in robot.receive(real)] == ["Go", "Abort"]
    forged = [(KEYS.coord("c", "1"), encode(Abort("c", 99, 2, "network", "c"))),  # unsigned
              (KEYS.coord("c", "1"), Signer(OTHER, 1).sign(KEYS.coord("c", "1"), encode(Go("c", 98, 2))))]
    assert robot.receive(forged) == []
    # a replay of a real Abort soon after is a possible retransmission (the messenger re-acks and drops it),
    # later it is refused here; a replayed team state is refused at once
    assert [type(m).__name__ for m in robot.receive(real[1:], 2.0)] == ["Abort"]
    assert robot.receive(real[1:], 9.0) == []
    ts = TeamState("c", 7, 1.0, 0.0, 0.0, 0.0, None, 66.0, "WAIT_INFO", 0)
    coordinator.send(1.0, [Outgoing(None, ts)])
    assert len(robot.receive(cbus.puts[-1:])) == 1
    assert robot.receive(cbus.puts[-1:]) == []
    assert robot.rejected == {"unsigned or truncated": 1, "bad tag (forged, corrupted or another team's key)": 1,
                              "replay: seen before": 1, "replay: a duplicate": 1}


def test_simple_protocol_duplicates_are_replays() -> None:
    coordinator, cbus = transport("c", reliable=False)
    robot, _ = transport("1", reliable=False)
    coordinator.send(1.0, [Outgoing("1", Go("c", 5, 2))])
    assert len(robot.receive(cbus.puts)) == 1
    assert robot.receive(cbus.puts) == []  # without acks a duplicate is never needed
    assert robot.rejected["replay: a duplicate"] == 1


def test_a_reset_sender_is_heard_again_and_its_old_messages_are_not() -> None:
    coordinator, cbus = transport("c")
    robot, _ = transport("1")
    coordinator.send(1.0, [Outgoing("1", Ack("c", 1, "1", 3))])
    old = list(cbus.puts)
    assert robot.receive(old) == [Ack("c", 1, "1", 3)]
    coordinator.reset(2)  # a new trial: a new epoch, and the sequence starts again
    cbus.puts.clear()
    coordinator.send(1.0, [Outgoing("1", Ack("c", 1, "1", 4))])
    assert robot.receive(cbus.puts) == [Ack("c", 1, "1", 4)]
    assert robot.receive(old) == []
    assert robot.rejected["replay: an old epoch"] == 1


def test_unsigned_peers_and_signed_peers_do_not_mix() -> None:
    plain, pbus = transport("c", key=None)
    robot, _ = transport("1")
    plain.send(1.0, [Outgoing("1", Go("c", 5, 2))])
    assert robot.receive(pbus.puts) == []
    signed, sbus = transport("c")
    unsigned_robot, _ = transport("1", key=None)
    signed.send(1.0, [Outgoing("1", Go("c", 5, 2))])
    assert unsigned_robot.receive(sbus.puts) == []
    assert list(unsigned_robot.rejected) == ["not msgpack"]  # the tag trails the msgpack array
