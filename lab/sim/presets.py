"""Shared pieces of the experiment commands: channel options, the paper preset, and the printed tables."""

from __future__ import annotations

import argparse
from typing import Any

from casecoord.config.field import FieldConfig
from casecoord.config.network import ChannelConfig

# Calibrated against the paper's experiment 1 (simple protocol: 61.9 % success, 10.5 % timeouts, 27.6 % lost
# messages, 210 trials); docs/experiments.md: 7.5 % of frames lost on every link, 20 ms latency, and robots whose
# localisation drifts more often and further than by default (an episode every 20 s, of 700 mm).
PAPER_CHANNEL = {"loss": 0.075, "latency": 0.02, "jitter": 0.01}
PAPER_LOCALISATION = {"drift_rate": 0.05, "drift_xy": 700.0}


def channel_from_args(args: argparse.Namespace) -> ChannelConfig:
    fields: dict[str, Any] = {"loss": args.loss, "latency": args.latency, "jitter": args.jitter,
                              "duplicate": args.duplicate, "reorder": args.reorder}
    if args.burst:
        fields.update(burst_enter=args.burst[0], burst_leave=args.burst[1], burst_loss=args.burst[2])
    return ChannelConfig(**fields)


def paper_preset(config: FieldConfig, channel: ChannelConfig) -> tuple[FieldConfig, ChannelConfig]:
    """The configuration and channel of ``--paper``: the preset's values over the given ones."""
    loc = config.localisation.model_copy(update=PAPER_LOCALISATION)
    return config.model_copy(update={"localisation": loc}), ChannelConfig(**{**channel.model_dump(), **PAPER_CHANNEL})


def print_trials(report: Any, outcomes: tuple[str, ...]) -> None:
    c = report.counts()
    n = len(report.results)
    team = f", {report.robots} robots" if report.robots != 2 else ""
    print(f"{n} trials, protocol {report.protocol}, seed {report.seed}{team}")
    print(f"{'outcome':<10} {'trials':>7} {'share':>8}")
    for k in outcomes:
        print(f"{k:<10} {c[k]:>7} {100 * c[k] / n if n else 0:>7.2f} %")
    failed = n - c["success"]
    print(f"{'failed':<10} {failed:>7} {100 * failed / n if n else 0:>7.2f} %")
    j = report.as_json()
    print(f"robots agreeing on the outcome: {j['agreement']}/{n}; stuck: {j['stuck']}; "
          f"messages sent {j['messages'].get('sent', 0)}, dropped {j['messages'].get('dropped', 0)}")
    if report.robots != 2:
        played = j["placed_robots_played"]
        print(f"played by robots 1 and 2 (the two placed for the case): {played}/{n}; by another pair: "
              f"{sum(bool(r.players) for r in report.results) - played}")
    tm = j["timing"]
    if tm:
        settle = f"; back in WAIT_INFO after the outcome: p95 {tm['settle_p95']:.2f} s, max {tm['settle_max']:.2f} s" \
            if "settle_max" in tm else ""
        print(f"trial length (simulated): mean {tm['seconds_mean']:.1f} s, p95 {tm['seconds_p95']:.1f} s{settle}")
