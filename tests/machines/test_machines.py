"""Each state machine lists its transitions in one table; the brains refuse any other change of state, the
transitions a game takes are those of the table, and the docs' figure is drawn from it."""

import pytest

from casecoord.config.field import FieldConfig
from casecoord.domain.machines import ProtocolError
from lab.sim.game import play
from lab.watch.diagrams import draw_machines
from retrieverd import core as coordinator
from robotd import core as robot
from tests.support import ROOT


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


@pytest.mark.parametrize("machine", [robot, coordinator])
def test_every_rule_names_a_handler_and_leads_only_along_the_tables_edges(machine):
    cls = robot.RobotBrain if machine is robot else coordinator.Coordinator
    for (state, event), rule in machine.RULES.items():
        assert state in machine.STATES and event in type(event)
        assert rule.handler is None or callable(getattr(cls, rule.handler)), (state, event, rule.handler)
        for to in rule.to:
            assert to == state or (state, to) in machine.TRANSITIONS
    assert set(machine.TRANSITIONS) == {(s, to) for (s, _), r in machine.RULES.items() for to in r.to if to != s}


def test_an_event_a_state_does_not_list_is_refused(shipped):
    _, eng = play(shipped, FieldConfig(), "cbr", 0.1, seed=2)
    brain = next(iter(eng.brains.values()))
    brain.state, brain.execution = robot.WAIT_INFO, None
    assert (robot.WAIT_INFO, robot.RobotEvent.GO) not in robot.RULES
    with pytest.raises(ProtocolError, match="GO is not an event of the robot's state WAIT_INFO"):
        brain._fire(0.0, robot.RobotEvent.GO, "go")
    c = eng.coordinator
    c.state = coordinator.INIT
    with pytest.raises(ProtocolError, match="READY is not an event of the coordinator's state INIT"):
        c._fire(0.0, coordinator.CoordinatorEvent.READY, "1")


def test_the_approach_secures_the_ball_under_pressure_and_keeps_an_early_go(shipped):
    """Against opponents, the robot that takes the ball first secures it when one closes in (SECURE); the approach
    keeps a go that came first (the sub-machine's table) and the robot executes on arrival."""
    from casecoord.config.coordination import CoordinationConfig
    from casecoord.config.network import ChannelConfig, MessagingConfig
    from fieldsim.field import paper_lineup
    from lab.sim.engine import Engine

    eng = Engine(FieldConfig(), shipped, paper_lineup(2, 2), CoordinationConfig(deadlines="progress"),
                 MessagingConfig(mode="reliable"), ChannelConfig(), seed=4, cbr=True, behaviours=True)
    seen: set[tuple[str, str]] = set()

    def watch(e: Engine) -> bool:
        for b in e.brains.values():
            if b.execution is not None and b.state in (robot.ADAPT, robot.WAIT_AT_POS):
                seen.add((b.state, b.execution.approach))
        return False

    eng.run(240.0, until=watch)
    assert (robot.ADAPT, robot.WALK) in seen and (robot.ADAPT, robot.SECURE) in seen
    assert all(a in (robot.WALK, robot.SECURE) for s, a in seen if s == robot.WAIT_AT_POS)  # a go executes at once
    assert robot.APPROACH[(robot.WALK, robot.RobotEvent.GO)] == robot.WALK_GO
    ex = robot.Execution(1, "x", "tm1", None, (0.0, 0.0), (1.0, 1.0), 0.0, approach=robot.WALK_GO)  # type: ignore
    assert ex.go_given and not ex.securing
