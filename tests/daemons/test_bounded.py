"""What a long game would grow without bound is bounded: the coordinator's records and transitions, a robot's
outcomes, transitions and ended executions, fieldsim's event log (bench/soak.py measures the daemons over a day)."""

from collections import Counter

import pytest

from casecoord.config.field import FieldConfig
from casecoord.domain.machines import Recent, keep_newest
from casecoord.net.node import Log
from casecoord.net.team import load_team
from fieldsim import daemon as fieldsim_daemon
from fieldsim.field import Simulation, paper_lineup
from lab.launch.teamfile import LabTeam, write_team
from lab.sim.engine import Engine
from robotd import core as robot
from robotd import daemon as robot_daemon

MINUTES = 5


def game(library, keep: int | None) -> Engine:
    eng = Engine(FieldConfig(), library, paper_lineup(2, 0), seed=3)
    eng.coordinator.keep = keep
    for b in eng.brains.values():
        b.keep = keep
    eng.run(MINUTES * 60)
    return eng


@pytest.fixture(scope="module")
def games(shipped):
    return game(shipped, None), game(shipped, 3)


def test_the_coordinator_keeps_the_newest_records_and_counts_them_all(games):
    full, kept = games
    assert len(full.coordinator.records) > 3
    assert kept.coordinator.records == full.coordinator.records[-3:]
    assert kept.coordinator.transitions == full.coordinator.transitions[-3:]
    assert kept.coordinator.started == len(full.coordinator.records)
    assert kept.coordinator.totals == dict(Counter(r.outcome for r in full.coordinator.records if r.outcome))


def test_a_robot_keeps_its_newest_outcomes_and_counts_them_all(games):
    full, kept = games
    for rid, b in kept.brains.items():
        whole = full.brains[rid]
        assert len(whole.outcomes) > 3
        assert b.outcomes == whole.outcomes[-3:] and b.ended == len(whole.outcomes)
        assert b.transitions == whole.transitions[-3:]


def test_a_robot_remembers_only_its_newest_ended_executions(shipped, monkeypatch):
    monkeypatch.setattr(robot, "FINISHED_KEPT", 2)
    eng = game(shipped, None)
    for b in eng.brains.values():
        assert b.ended > 2 and len(b.finished) == 2
        assert b.outcomes[-1].exec_id in b.finished and b.outcomes[0].exec_id not in b.finished


def test_recent_forgets_the_oldest_first():
    r = Recent(3)
    for i in (1, 2, 3, 1, 4):  # 1 again: it is the newest now
        r.add(i)
    assert len(r) == 3 and 2 not in r and all(i in r for i in (1, 3, 4))
    r.clear()
    assert len(r) == 0 and 1 not in r


def test_keep_newest_drops_the_oldest():
    items = list(range(10))
    keep_newest(items, 4)
    assert items == [6, 7, 8, 9]
    keep_newest(items, None)
    assert items == [6, 7, 8, 9]


def test_the_referee_keeps_the_newest_events_and_counts_the_whole_game():
    def run(keep: int | None) -> Simulation:
        sim = Simulation(FieldConfig(), paper_lineup(2, 2), seed=4, keep_events=keep)
        for _ in range(3000):
            sim.step()
        return sim

    full, kept = run(None), run(5)
    assert len(full.referee.log) > 5
    assert list(kept.referee.log) == list(full.referee.log)[-5:]
    assert kept.referee.counts == full.referee.counts and kept.referee.totals == full.referee.totals


def test_fieldsim_bounds_its_event_log(tmp_path):
    team = load_team(write_team(tmp_path, LabTeam("tcp/127.0.0.1:7447", sign=False)))
    field = fieldsim_daemon.FieldDaemon(team, Log("fieldsim"), True, 1.0, None)
    assert field.sim.referee.log.maxlen == fieldsim_daemon.EVENTS_KEPT


class Lines(Log):
    def __init__(self) -> None:
        super().__init__("robotd")
        self.lines: list[tuple[str, dict]] = []

    def _log(self, level: int, msg: str, fields: dict) -> None:
        self.lines.append((msg, fields))


def test_robotd_logs_every_outcome_once_though_it_keeps_only_the_newest(tmp_path):
    team = load_team(write_team(tmp_path, LabTeam("tcp/127.0.0.1:7447", sign=False)))
    log = Lines()
    robotd = robot_daemon.RobotDaemon(team, "2", log)
    brain = robotd.brain
    brain.keep = 2
    for k in range(1, 6):
        brain.execution = robot.Execution(k, "c", "tm1", None, (0.0, 0.0), (1.0, 1.0), 0.0)
        brain._end(float(k), "success", "c", "all robots finished")
        robotd._log_outcomes()
        robotd._log_outcomes()  # nothing new
    assert [f["exec_id"] for m, f in log.lines if m == "execution ended"] == [1, 2, 3, 4, 5]
    assert [o.exec_id for o in brain.outcomes] == [4, 5] and robotd.report()["outcomes_total"] == 5
