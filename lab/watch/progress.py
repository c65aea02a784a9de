"""Progress bars on stderr for the long commands (``game``, ``trials``), drawn by tqdm: shown when stderr is a
terminal (or when asked for), silent otherwise, so that logs and pipes get only the results."""

from __future__ import annotations

import sys
import time
from typing import Any

from tqdm import tqdm


def wanted(force: bool = False) -> bool:
    return force or sys.stderr.isatty()


class GameProgress:
    """One game mode: simulated minutes played, how many times real time, cases started so far."""

    def __init__(self, label: str, minutes: float, enabled: bool) -> None:
        self.minutes = minutes
        self.start: tuple[float, float] | None = None  # (wall, sim) of the first report: start-up is not play
        self.bar: Any = tqdm(total=minutes, desc=label, unit="sim min", file=sys.stderr, disable=not enabled,
                             bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:g} sim min "
                                        "[{elapsed}<{remaining}{postfix}]", mininterval=0.25, leave=True)

    @property
    def shown(self) -> bool:
        return not self.bar.disable

    def update(self, sim_seconds: float, cases: int | None = None, kicks: int | None = None) -> None:
        if self.bar.disable:
            return
        now = time.perf_counter()
        if self.start is None:
            self.start = (now, sim_seconds)
        wall, played = now - self.start[0], sim_seconds - self.start[1]
        shown = [f"{played / wall:.0f}x real time" if wall > 0.05 else ""]
        if cases is not None:
            shown.append(f"{cases} cases")
        if kicks is not None:
            shown.append(f"{kicks} kicks")
        self.bar.set_postfix_str(", ".join(s for s in shown if s), refresh=False)
        self.bar.update(min(self.minutes, sim_seconds / 60) - self.bar.n)

    def finish(self, result: Any) -> None:
        """The game's end, from its result (a :class:`lab.sim.game.ModeResult`)."""
        self.update(result.minutes * 60, result.cases["started"], sum(result.kicks.values()))

    def close(self) -> None:
        self.bar.close()


class TrialsProgress:
    """Experiment 1: trials done out of N, and how many succeeded so far."""

    def __init__(self, n: int, enabled: bool) -> None:
        self.succeeded = 0
        self.bar: Any = tqdm(total=n, desc="trials", unit="trial", file=sys.stderr, disable=not enabled,
                             mininterval=0.25, leave=True)

    def update(self, outcome: str) -> None:
        self.succeeded += outcome == "success"
        self.bar.set_postfix_str(f"{self.succeeded} succeeded", refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()
