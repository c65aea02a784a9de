"""Each state machine lists its transitions in one table; the brains refuse any other change of state, the
transitions a game takes are those of the table, and the docs' figure is drawn from it."""

import pytest

from casecoord.config.field import FieldConfig
from casecoord.domain.machines import ProtocolError
from lab.sim.game import play
from lab.watch.diagrams import draw_machines
from retrieverd import core as coordinator
from robotd import core as robot

from .conftest import ROOT


def test_a_game_takes_only_the_tables_transitions_and_most_of_them(shipped):
    _, eng = play(shipped, FieldConfig(), "cbr", 6, seed=2)
    seen = {(tr.robot == "c", tr.old, tr.new) for tr in eng.transitions()}
    robot_edges = {(o, n) for c, o, n in seen if not c}
    coord_edges = {(o, n) for c, o, n in seen if c}
    assert robot_edges <= set(robot.TRANSITIONS) and coord_edges <= set(coordinator.TRANSITIONS)
    for edge in ((robot.WAIT_INFO, robot.ADAPT), (robot.EXECUTE, robot.WAIT_END), (robot.WAIT_END, robot.WAIT_INFO),
                 (robot.ADAPT, robot.WAIT_INFO)):
        assert edge in robot_edges
    assert (coordinator.WAIT_SYNC, coordinator.EXECUTE) in coord_edges
    assert (coordinator.EXECUTE, coordinator.INIT) in coord_edges


def test_a_change_of_state_outside_the_table_is_refused(shipped):
    _, eng = play(shipped, FieldConfig(), "cbr", 0.1, seed=2)
    brain = next(iter(eng.brains.values()))
    brain.state = robot.WAIT_INFO
    with pytest.raises(ProtocolError, match="WAIT_INFO -> EXECUTE is not a transition of the robot's"):
        brain._goto(0.0, robot.EXECUTE, "a bug")
    assert brain.state == robot.WAIT_INFO and not any(tr.new == robot.EXECUTE for tr in brain.transitions)
    eng.coordinator.state = coordinator.INIT
    with pytest.raises(ProtocolError, match="INIT -> WAIT_SYNC is not a transition of the coordinator's"):
        eng.coordinator._goto(0.0, coordinator.WAIT_SYNC, "a bug")


def test_the_docs_figure_is_drawn_from_the_tables(tmp_path):
    """docs/images/state-machines.png is what `python -m lab.watch.diagrams` draws today (redraw it when a table
    changes)."""
    drawn = draw_machines(tmp_path / "m.png").read_bytes()
    assert drawn == (ROOT / "docs" / "images" / "state-machines.png").read_bytes()
