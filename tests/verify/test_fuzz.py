"""Bad input never crashes a decoder or a daemon's receive path, and every rejection is counted by reason and
logged once per burst (lab.verify.fuzz runs the real daemon objects on a stand-in bus; bench/fuzz.py runs more)."""

from __future__ import annotations

import contextlib
import functools
import tempfile
import time
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from casecoord.domain.percepts import ContractError, decode_command, decode_perception
from casecoord.net.bus import Keys
from casecoord.net.node import control_op
from casecoord.net.team import load_team
from casecoord.protocol.auth import ControlAuth, Verifier
from casecoord.protocol.messages import Message, Rejected, decode
from lab.launch.teamfile import LabTeam, write_team
from lab.verify.fuzz import TARGETS, Fuzzer

KEYS = Keys("blue")
ANY_KEY = st.sampled_from([KEYS.coord("c", "2"), KEYS.coord("c", "all"), KEYS.coord("1", "2"), KEYS.coord("9", "2"),
                           KEYS.team_state("1"), KEYS.team_state("2"), KEYS.perception("2"), KEYS.root + "/x"])


@functools.cache
def fuzzer() -> Fuzzer:
    """One fuzzer per test process (each xdist worker its own team folder)."""
    tmp = Path(tempfile.mkdtemp(prefix="casecoord-fuzz-"))
    return Fuzzer(load_team(write_team(tmp, LabTeam(f"unixsock-stream/{tmp}/none.sock"))))


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=400))
def test_the_decoders_take_any_bytes(data: bytes) -> None:
    assert isinstance(decode(data), Message | Rejected)
    for dec in (decode_perception, decode_command):
        with contextlib.suppress(ContractError):
            dec(data)
    with contextlib.suppress(ValueError):
        control_op(data)
    key = bytes(range(32))
    assert isinstance(Verifier(key).open(KEYS.coord("c", "1"), data), str | tuple)
    assert isinstance(ControlAuth(key).open(KEYS.control, data, time.time()), str | bytes)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(ANY_KEY, st.binary(max_size=200)), max_size=6))
def test_every_daemons_receive_path_takes_any_batch(batch: list[tuple[str, bytes]]) -> None:
    f = fuzzer()
    before = f.report()["robotd"]
    assert f.feed(batch) == []  # no crash in any receive path
    after = f.report()["robotd"]
    # every sample of robotd's was taken or refused with its reason: what it refused grew by those it did not take
    refused = sum(after["transport"].values()) - sum(before["transport"].values()) + \
        after["perceptions"] - before["perceptions"]
    assert 0 <= refused <= len(batch)


def test_a_seeded_fuzz_run_crashes_nothing_and_counts_every_reason(tmp_path: Path) -> None:
    f = Fuzzer(load_team(write_team(tmp_path / "team", LabTeam("unixsock-stream//tmp/casecoord-fuzz.sock"))), seed=3)
    f.run(4000)
    r = f.report()
    assert r["crashes"] == 0, f.crashes[:3]
    assert all(r["by_target"][t]["inputs"] > 200 for t in TARGETS)
    robot, retriever = r["robotd"], r["retrieverd"]
    for side in (robot, retriever):
        assert {"bad tag (forged, corrupted or another team's key)", "unsigned or truncated", "unknown sender",
                "sender differs from its key", "oversized", "not msgpack", "not a message array"} <= \
            set(side["transport"])
        assert side["perceptions"] > 0 and side["steps"] > 0  # bad perceptions refused, good ones stepped
        assert {"bad tag (forged, corrupted or another team's key)", "replay or clock skew", "not JSON"} <= \
            set(side["control"])
    assert {"digest", "unknown_case"} <= set(robot["refused"])  # wrong library, unknown case: refused, said why
    assert {"Assign", "Go", "Lead"} <= set(robot["older_terms"])  # a coordinator's older term: refused, counted
    assert "an older term" in retriever["ignored"]
    assert "another execution" in robot["ignored"] and "Go not from the coordinator" in robot["ignored"]
    assert "another execution" in retriever["ignored"]
    assert r["fieldsim"]["rejected"] > 0
    # logged once per burst: a few lines per reason, not one per rejection
    rejections = sum(sum(side["transport"].values()) + sum(side["control"].values()) for side in (robot, retriever))
    assert rejections > 1000 and r["log_lines"] < 150, (rejections, r["log_lines"])
