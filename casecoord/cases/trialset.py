"""Experiment 1's case selection, shared by the in-process engine (``lab.sim.trials``) and the daemons, which
rebuild their brains with the trial library when the lab starts a trial over Zenoh."""

from __future__ import annotations

from casecoord.cases.library import CaseEntry, Library
from casecoord.cases.model import GetBall, Shoot

TRIAL_LIMIT = 90.0  # simulated seconds before a trial that never ends is stopped


def trial_cases(library: Library) -> list[CaseEntry]:
    """The 2-robot, no-opponent, open-play cases whose actions can all complete by design: rebound plays (a robot
    that goes for the ball after its teammate's shot) depend on where the shot ends and are left out, and so are
    set plays (retrieved only during the GameController's set play)."""
    out = []
    for e in library.entries:
        if len(e.case.roles) != 2 or e.case.problem.opponents or e.case.set_play is not None:
            continue
        shot_by: set[str] = set()
        rebound = False
        for s in e.play.steps:
            if isinstance(s.action, Shoot):
                shot_by.add(s.role)
            elif isinstance(s.action, GetBall) and shot_by - {s.role}:
                rebound = True
        if not rebound:
            out.append(e)
    return out


def trial_library(library: Library) -> Library:
    """The library the trials run with: the :func:`trial_cases` only, so that the case retrieved can finish."""
    return Library(tuple(trial_cases(library)), library.files, library.config, library.retrieval)
