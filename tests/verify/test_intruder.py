"""The other team on our Zenoh network (``casecoord intrude``, a process of its own) during a lockstep game over
the daemons: forged aborts, assignments, go messages, statuses, team states (unsigned and signed with another
key), replays of real messages and forged control ops. Every one of them is refused, and the game is played as
without them."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from casecoord.cases.library import load_library
from casecoord.config.field import FieldConfig
from casecoord.config.network import protocol_settings
from casecoord.config.teamfile import COORDINATOR
from casecoord.net.bus import Keys
from lab.launch.daemon_runs import play_zenoh
from lab.sim.game import play
from lab.verify.intruder import FORGED_SEQ
from tests.support import ROOT, short_dir

pytestmark = [pytest.mark.timeout(240), pytest.mark.daemons]
NAMES = {"1": "robot/1", "2": "robot/2", COORDINATOR: "retriever/1"}


def receivers(key: str) -> set[str]:
    """The endpoints whose subscriptions a message under ``key`` reaches."""
    parts = key.split("/")
    if parts[2] == "team":
        return set(NAMES)
    dst = parts[4]
    return set(NAMES) if dst == "all" else {dst} & set(NAMES)


def test_an_intruder_is_refused_every_time_and_changes_nothing(tmp_path: Path) -> None:
    minutes = 2.0
    out = tmp_path / "intruder.json"
    messaging, coord = protocol_settings("reliable")

    def intruder(config: Path) -> dict[str, list[str]]:
        return {"intruder": [sys.executable, "-m", "lab.cli", "intrude", "--config", str(config), "--from", "5",
                             "--until", "90", "--json", str(out)]}

    work = short_dir(tmp_path)
    z = play_zenoh(FieldConfig(), "cbr", minutes, 1, messaging, coord=coord, workdir=work, extra=intruder)
    attack = json.loads(out.read_text())
    kinds = attack["by_kind"]
    for kind in ("forged Abort (unsigned)", "forged Assign (another key)", "forged Go (unsigned)",
                 "forged Status (another key)", "forged TeamState (unsigned)", "replay", "control trial (forged)"):
        assert kinds.get(kind, 0) >= 50, kinds

    forged = {n: 0 for n in NAMES.values()}
    replayed = {n: 0 for n in NAMES.values()}
    control = 0
    team = Keys("blue")
    for key, counts in attack["by_key"].items():
        if key == team.control:
            control += counts.get("control", 0)
            continue
        sender = key.split("/")[3]
        for r in receivers(key):
            forged[NAMES[r]] += counts.get("forged", 0)
            if r != sender or sender == COORDINATOR:  # one's own, replayed, is skipped as one's own; but the
                # coordinator's endpoint is shared by its candidates, so each one reads the others' (and its own)
                replayed[NAMES[r]] += counts.get("replay", 0)
    rejected = z.engine["rejected"]
    # every forgery refused by its tag, every replay as a replay, to the message (the intruder's puts block
    # rather than drop, so each one reaches every daemon subscribed to its key; its replays come 8 s late, past
    # any retransmission, so none of them passes as a duplicate)
    refused = {}
    for name in NAMES.values():
        got = rejected[name]
        refused[name] = (sum(v for k, v in got.items() if k.startswith(("bad tag", "unsigned"))),
                         sum(v for k, v in got.items() if k.startswith("replay")))
    assert refused == {n: (forged[n], replayed[n]) for n in NAMES.values()}, (rejected, forged, replayed)
    # no forgery was ever verified: the highest sequence taken from anyone is a real one
    assert all(seq < FORGED_SEQ for seqs in z.engine["highest_seq"].values() for seq in seqs.values())
    assert all(sum(c.values()) == control for c in z.engine["control_rejected"].values()), \
        (z.engine["control_rejected"], control)
    assert set(z.engine["control_rejected"]) == {*NAMES.values(), "fieldsim/field"}

    # the game went on as without the intruder
    assert z.cases["aborted"]["network"] == 0 and z.engine["skipped"] == 0
    assert z.cases["succeeded"] >= 1
    inproc, _ = play(load_library([ROOT / "cases"]), FieldConfig(), "cbr", minutes, 1, messaging, coord=coord)
    for a, b in ((sum(z.kicks.values()), sum(inproc.kicks.values())), (z.cases["started"], inproc.cases["started"])):
        assert abs(a - b) <= max(4, 0.5 * b), (z.kicks, inproc.kicks, z.cases, inproc.cases)
