"""The timeouts and tolerances of a case's execution, shared by the robots and the coordinator (not read from a
file: the protocol chooses them, docs/coordination.md)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from casecoord.config.loading import Strict


class CoordinationConfig(Strict):
    """Timeouts and tolerances of the case execution (robotd, retrieverd)."""

    speed_share: float = Field(0.6, gt=0, le=1)  # average walking speed, as a share of the maximum, for deadlines
    adapt_margin: float = Field(4.0, ge=0)  # s added to the estimated time to reach the initial position
    action_margin: float = Field(4.0, ge=0)  # s added to each action's estimated duration
    sync_wait: float = Field(20.0, gt=0)  # s a robot at its position waits for the go (the coordinator decides first)
    end_wait: float = Field(8.0, gt=0)  # s a robot that finished waits for the end of the execution
    coordinator_margin: float = Field(2.0, ge=0)  # the coordinator's deadlines are the robots' plus this
    # the coordinator retrieves no case while an opponent within contest_radius of the ball is no farther from it
    # than our nearest robot plus contest_margin (mm; 0: always retrieve, as the paper's laboratory had none)
    contest_radius: float = Field(900.0, ge=0)
    contest_margin: float = Field(200.0)
    # a case starts only when its robots reach their positions before the nearest opponent could reach the ball,
    # walking at opponent_speed (mm/s; 0: no race), plus race_margin seconds
    opponent_speed: float = Field(200.0, ge=0)
    race_margin: float = Field(1.0, ge=0)
    position_tolerance: float = Field(150.0, gt=0)  # mm: at the initial position
    heading_tolerance: float = Field(0.4, gt=0)  # rad
    scope_margin: float = Field(2.5, ge=1)  # the case is lost when the ball is this many scope radii away ...
    lost_after: float = Field(0.5, ge=0)  # ... (or moves faster than kicked_speed) for this long
    kicked_speed: float = Field(600.0, gt=0)  # mm/s
    retrieve_period: float = Field(0.5, gt=0)  # s between retrieval attempts
    ball_still: float = Field(300.0, gt=0)  # mm/s: a case starts only when the ball is slower
    teammate_timeout: float = Field(1.5, gt=0)  # s: older team states mean the teammate is not available
    # "fixed": a deadline is a deadline (the paper). "progress": past its deadline, a robot still getting closer
    # to its goal (it came stall_after-s closer by progress_step mm) carries on, up to max_extension s more
    deadlines: Literal["fixed", "progress"] = "fixed"
    stall_after: float = Field(2.5, gt=0)
    progress_step: float = Field(100.0, gt=0)
    max_extension: float = Field(8.0, ge=0)
    # failover (docs/failover.md), in the team's clock: the active coordinator's Lead every heartbeat s; a
    # standby claims the next term once no Lead came for lease s (at once when the leader's token vanished),
    # stagger s later for each live candidate ahead of it in the list; a new coordinator settles this long
    heartbeat: float = Field(0.1, gt=0, le=1.0)
    lease: float = Field(0.5, gt=0, le=10.0)
    stagger: float = Field(0.2, ge=0, le=5.0)
    # ... and, in a daemon, for lease_wall s of the host's clock too: in lockstep the team's clock runs 30-60x
    # faster, and a Lead a router held for 15 ms would look like a dead leader
    lease_wall: float = Field(0.3, ge=0, le=10.0)
    takeover_settle: float = Field(0.3, ge=0, le=5.0)
