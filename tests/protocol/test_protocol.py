"""Coordination messages: wire form, the 128-byte limit, and rejections that never raise."""

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from casecoord.domain.percepts import MAX_TIME
from casecoord.protocol.messages import (
    MAX_BYTES,
    MAX_TERM,
    MAX_TIME_MS,
    Abort,
    Ack,
    Assign,
    Done,
    Go,
    Lead,
    Ready,
    Rejected,
    Status,
    TeamState,
    decode,
    encode,
)

T = MAX_TERM  # the largest term: every message carries one
WORST = [
    TeamState("robot6", 2**32 - 1, 86399.999, -2700.0, 1800.0, -3.141, (-2999.0, 2999.0), 65.535, "WAIT_AT_POS", 65535,
              T),
    TeamState("robot6", 2**32 - 1, 86399.999, -2700.0, 1800.0, -3.141, None, 65.535, "STANDBY", 65535, T),
    Assign("coord6", 2**32 - 1, 65535, "x" * 40, True, b"\xff" * 8, ("robot1", "robot2", "robot3", "robot4"),
           (-2700.0, 1800.0), T),
    Status("coord6", 2**32 - 1, 65535, "executing", "x" * 40, True, b"\xff" * 8,
           ("robot1", "robot2", "robot3", "robot4"), (-2700.0, 1800.0), T),
    Ready("robot6", 2**32 - 1, 65535, T),
    Go("coord6", 2**32 - 1, 65535, T),
    Done("robot6", 2**32 - 1, 65535, True, T),
    Abort("robot6", 2**32 - 1, 65535, "lost_case", "robot6", T),
    Ack("robot6", 2**32 - 1, "coord6", 2**32 - 1, T),
    Lead("coord6", 2**32 - 1, "robot6", T),
]


@pytest.mark.parametrize("msg", WORST, ids=lambda m: type(m).__name__)
def test_every_message_fits_128_bytes_and_round_trips(msg):
    data = encode(msg)
    assert len(data) <= MAX_BYTES
    assert decode(data) == msg


def test_a_four_robot_assignment_of_the_shipped_library_fits(shipped):
    for e in shipped.entries:
        if len(e.case.roles) == 4:
            m = Assign("c", 123456, 999, e.base_id, e.mirrored, bytes.fromhex(shipped.digest[:16]),
                       ("1", "2", "3", "4"), (e.case.problem.ball.x, e.case.problem.ball.y))
            assert len(encode(m)) <= MAX_BYTES and decode(encode(m)).case_id == e.id


def test_positions_are_rounded_to_millimetres():
    m = decode(encode(TeamState("1", 1, 1.2345, 10.4, -10.6, 0.12345, (1.5, 2.5), 0.25, "ADAPT", 3)))
    assert (m.x, m.y, m.theta, m.ball, m.t) == (10.0, -11.0, 0.123, (2.0, 2.0), 1.234)


def test_a_team_state_carries_the_perceptions_time_up_to_wall_clock_seconds():
    """A perception's time may be wall-clock seconds (casecoord.domain.percepts.MAX_TIME); the robot's team states carry
    it (a real robot's perception layer stamps its frames so)."""
    for t in (1_754_000_000.123, MAX_TIME):
        m = TeamState("robot6", 2**32 - 1, t, -2700.0, 1800.0, -3.141, (-2999.0, 2999.0), 65.535, "WAIT_AT_POS", 65535)
        assert len(encode(m)) <= MAX_BYTES and decode(encode(m)).t == pytest.approx(t, abs=1e-3)
    late = encode(TeamState("1", 1, MAX_TIME + 1.0, 0.0, 0.0, 0.0, None, 0.0, "WAIT_INFO"))
    assert decode(late) == Rejected(f"TeamState: time must be an integer in 0..{MAX_TIME_MS}")


def test_oversized_messages_are_refused_on_both_sides():
    with pytest.raises(ValueError, match="128-byte limit"):
        encode(Assign("c", 1, 1, "x" * 200, False, b"\x00" * 8, ("1",), (0.0, 0.0)))
    assert decode(b"\x00" * 200) == Rejected("200 bytes, over the 128-byte limit")


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (b"\xc1", "not msgpack"),
        (msgpack.packb({"a": 1}), "not a [version, type, sender, seq, term, ...] array"),
        (msgpack.packb([1, 3, "1", 1, 0, 5]), "unsupported version 1"),
        (msgpack.packb([2, 99, "1", 1, 0]), "unknown message type 99"),
        (msgpack.packb([2, {"a": 1}, "1", 1, 0]), "unknown message type {'a': 1}"),  # unhashable: no TypeError
        (msgpack.packb([2, True, "1", 1, 0, 5]), "unknown message type True"),
        (msgpack.packb([2, 3, "1", 1, 0]), "Ready: expected 1 fields, got 0"),
        (msgpack.packb([2, 3, "", 1, 0, 5]), "Ready: a robot id is a string"),
        (msgpack.packb([2, 3, "1", -1, 0, 5]), "Ready: seq must be an integer"),
        (msgpack.packb([2, 3, "1", 1, -1, 5]), "Ready: term must be an integer in 0..4294967295"),
        (msgpack.packb([2, 3, "1", 1, 2**32, 5]), "Ready: term must be an integer"),
        (msgpack.packb([2, 3, "1", 1, 0, True]), "Ready: exec id must be an integer"),
        (msgpack.packb([2, 6, "1", 1, 0, 5, 9, "1"]), "Abort: reason must be an integer in 0..5"),
        (msgpack.packb([2, 2, "c", 1, 0, 5, "case", False, b"short", ["1"], 0, 0]), "Assign: the digest is 8 bytes"),
        (msgpack.packb([2, 2, "c", 1, 0, 5, "case", False, b"12345678", [], 0, 0]), "names 1..4 robots"),
        (msgpack.packb([2, 1, "1", 1, 0, 0, 0, 0, 0, [1], 0, 0, 0]), "ball must be [x, y] or nil"),
        (msgpack.packb([2, 1, "1", 1, 0, 0, 0, 0, 0, None, 0, 7, 0]), "unknown state"),
        (msgpack.packb([2, 1, "1", 1, 0, 0, 0, 0, 0, None, 0, 20, 0]), "unknown state"),
        (msgpack.packb([2, 1, "1", 1, 0, 0, 0, 0, 0, None, 0, 36, 0]), "state must be an integer in 0..35"),
        (msgpack.packb([2, 9, "c", 1, 3, ""]), "Lead: a robot id is a string"),
        ("not bytes", "not bytes"),
    ],
)
def test_malformed_payloads_are_rejected_with_a_reason(data, reason):
    result = decode(data)
    assert isinstance(result, Rejected) and reason in result.reason


@settings(max_examples=500, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_never_raise(data):
    result = decode(data)
    assert isinstance(result, Rejected) or encode(result) == data or len(encode(result)) <= MAX_BYTES


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(WORST), st.data())
def test_truncated_and_corrupted_messages_never_raise(msg, data):
    raw = bytearray(encode(msg))
    cut = data.draw(st.integers(0, len(raw)))
    assert isinstance(decode(bytes(raw[:cut])), Rejected) or cut == len(raw)
    i = data.draw(st.integers(0, len(raw) - 1))
    raw[i] = data.draw(st.integers(0, 255))
    decode(bytes(raw))  # any outcome but an exception


def test_a_robot_wraps_its_heading_for_the_team_state(shipped):
    """A perception layer may count turns (theta 3 pi + 0.1); the team state carries it wrapped to [-pi, pi], so
    the teammates do not reject it."""
    import math

    from casecoord.config.coordination import CoordinationConfig
    from casecoord.config.field import FieldConfig
    from casecoord.config.network import MessagingConfig
    from casecoord.domain.percepts import Perception
    from casecoord.protocol.messages import TeamState, decode, encode
    from casecoord.protocol.messenger import Messenger
    from robotd.core import RobotBrain

    brain = RobotBrain("1", shipped, FieldConfig(), CoordinationConfig(),
                       Messenger("1", ["1", "2", "c"], MessagingConfig()), "c")
    p = Perception("1", 1.0, 30, -1500.0, 200.0, 3 * math.pi + 0.1, (0.0, 0.0), True, 0.0, False)
    _, out = brain.step(p, [])
    states = [o.msg for o in out if isinstance(o.msg, TeamState)]
    assert states and math.isclose(states[0].theta, -math.pi + 0.1, abs_tol=1e-9)
    back = decode(encode(states[0]))
    assert isinstance(back, TeamState) and abs(back.theta - (-math.pi + 0.1)) < 1e-3
