"""``casecoord sweep``: experiment 1 (trials) or experiment 2 (games) over a grid of settings, run in parallel.

A grid is the product of the values given per setting (``--loss 0,0.1,0.3 --protocol simple,reliable`` is six
cells), or a TOML grid file with the same names as lists. Each cell's seed is derived from the base seed and the
cell's own settings (a hash of them), never from the order in which cells run, so a cell gives the same result
whatever the number of workers or the engine that runs it.

Cells run one after the other in this process (``--workers 1``), on a local Dask cluster of ``--workers N``
processes, or on a running Dask cluster (``--scheduler tcp://host:8786``; every worker needs casecoord and the
library's files at the same paths). Dask schedules; this module only describes the cells.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import time
import tomllib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from casecoord.cases.library import load_library
from casecoord.config.base import MAX_TEAM
from casecoord.config.field import load_field_config
from casecoord.config.network import ChannelConfig, protocol_settings
from casecoord.config.retrieval import load_retrieval_config
from lab.sim.game import play
from lab.sim.presets import paper_preset
from lab.sim.trials import run_trials

SETTINGS = ("loss", "burst", "latency", "jitter", "duplicate", "reorder", "protocol", "deadlines", "library", "paper",
            "robots")
NUMERIC = frozenset(("loss", "burst", "latency", "jitter", "duplicate", "reorder"))
CHANNEL = ("latency", "jitter", "duplicate", "reorder")  # passed to the channel as they are
EXPERIMENTS = ("trials", "game")


class GridError(ValueError):
    """A grid that cannot be run; the message names the setting or file."""


def parse_values(name: str, text: str) -> list[Any]:
    """One setting's values from the command line: ``0,0.1,0.3`` (numbers) or ``simple,reliable`` (words).
    ``burst`` is the mean length of a loss burst in frames, at the same mean ``loss`` (0: independent loss)."""
    items = [v.strip() for v in text.split(",")]
    if not items or any(not v for v in items):
        raise GridError(f"--{name} {text!r}: give comma-separated values, e.g. --{name} {_example(name)}")
    return [_value(name, v, f"--{name}") for v in items]


def _example(name: str) -> str:
    return {"protocol": "simple,reliable", "deadlines": "fixed,progress", "library": "cases",
            "paper": "false,true", "robots": "2,4,7"}.get(name, "0,0.1,0.3")


def _value(name: str, raw: Any, where: str) -> Any:
    if name in NUMERIC:
        try:
            v = float(raw)
        except (TypeError, ValueError):
            raise GridError(f"{where}: {raw!r} is not a number") from None
        hi = None if name in ("latency", "jitter", "burst") else 1.0
        if not (math.isfinite(v) and v >= 0 and (hi is None or v <= hi)):
            raise GridError(f"{where}: {raw!r} must be between 0 and {hi if hi is not None else 'any'}")
        return v
    if name == "robots":
        try:
            v = int(raw) if not isinstance(raw, bool) and float(raw) == int(float(raw)) else None
        except (TypeError, ValueError, OverflowError):
            v = None
        if v is None or not 1 <= v <= MAX_TEAM:
            raise GridError(f"{where}: {raw!r} is not a team size, a whole number from 1 to {MAX_TEAM}")
        return v
    if name == "paper":
        if isinstance(raw, bool):
            return raw
        if str(raw).lower() in ("true", "yes", "1"):
            return True
        if str(raw).lower() in ("false", "no", "0"):
            return False
        raise GridError(f"{where}: {raw!r} is not true or false")
    allowed = {"protocol": ("simple", "reliable"), "deadlines": ("fixed", "progress")}.get(name)
    if allowed and raw not in allowed:
        raise GridError(f"{where}: {raw!r} is not one of {', '.join(allowed)}")
    if not isinstance(raw, str) or not raw:
        raise GridError(f"{where}: {raw!r} must be a non-empty string")
    return raw


def grid_file(path: Path) -> dict[str, list[Any]]:
    """A TOML grid: each setting a list of values (``loss = [0, 0.1]``)."""
    try:
        raw = tomllib.loads(path.read_text())
    except OSError as exc:
        raise GridError(f"{path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise GridError(f"{path}: not a TOML grid (not UTF-8 text)") from None
    except tomllib.TOMLDecodeError as exc:
        raise GridError(f"{path}: not TOML: {exc}") from None
    raw = raw.get("grid", raw)
    out: dict[str, list[Any]] = {}
    for name, values in raw.items():
        if name not in SETTINGS:
            raise GridError(f"{path}: {name!r} is not a setting of a sweep (one of {', '.join(SETTINGS)})")
        values = values if isinstance(values, list) else [values]
        if not values:
            raise GridError(f"{path}: {name} has no values")
        out[name] = [_value(name, v, f"{path}: {name}") for v in values]
    return out


def check(experiment: str, grid: dict[str, list[Any]]) -> None:
    """What a grid asks that its experiment cannot do: experiment 1's cases have two roles."""
    if experiment == "trials" and any(r < 2 for r in grid.get("robots", ())):
        raise GridError("robots: experiment 1 needs at least 2 robots (its cases have two roles)")


def cells(grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """Every combination of the grid's values, in the grid's order (settings as given, values as given)."""
    names = list(grid)
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*(grid[n] for n in names))]


def cell_seed(seed: int, settings: dict[str, Any]) -> int:
    """The cell's own seed: from the base seed and its settings alone (sorted by name), not its place in a run."""
    text = json.dumps({"seed": seed, **settings}, sort_keys=True)
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little") % 2**31


def run_cell(experiment: str, settings: dict[str, Any], n: int, seed: int, minutes: float,
             config_dir: str | None) -> dict[str, Any]:
    """One cell, start to end (in whichever process runs it): its settings and figures as a JSON row."""
    t0 = time.perf_counter()
    base = Path(config_dir) if config_dir else Path(__file__).resolve().parents[2] / "config"
    config = load_field_config(base / "field.toml")
    channel = ChannelConfig.with_loss(settings.get("loss", 0.0), settings.get("burst", 0.0),
                                      **{k: settings[k] for k in CHANNEL if k in settings})
    if settings.get("paper"):
        config, channel = paper_preset(config, channel)
    library = load_library([settings.get("library", str(Path(__file__).resolve().parents[2] / "cases"))],
                           config, load_retrieval_config(base / "retrieval.toml"))
    messaging, coord = protocol_settings(settings.get("protocol", "reliable"), settings.get("deadlines", "fixed"))
    own = cell_seed(seed, settings)
    row: dict[str, Any] = {**settings, "seed": own}
    if experiment == "trials":
        report = run_trials(library, config, n, messaging, channel, own, coord,
                            robots=settings.get("robots", 2)).as_json()
        row |= {"trials": report["trials"], "succeeded": report["succeeded"], "failed": report["failed"],
                "agreement": report["agreement"], "stuck": report["stuck"], "timing": report["timing"],
                "messages": report["messages"]}
    else:
        result, _ = play(library, config, "cbr", minutes, own, messaging, channel, coord,
                         robots=settings.get("robots", 2))
        j = result.as_json()
        row |= {"minutes": minutes, "kicks": j["kicks"], "percent": j["percent"], "cases": j["cases"],
                "trials": j["cases"]["started"], "succeeded": j["cases"]["succeeded"],
                "failed": j["cases"]["aborted"]}
    row["cell_s"] = round(time.perf_counter() - t0, 3)
    return row


def run(experiment: str, grid: dict[str, list[Any]], n: int, seed: int, minutes: float = 10.0,
        workers: int = 1, scheduler: str | None = None, config_dir: str | None = None,
        on_row: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Every cell of ``grid``; ``on_row`` sees each row as its cell finishes. The rows come back in grid order."""
    check(experiment, grid)
    todo = cells(grid)
    t0 = time.perf_counter()
    rows: list[dict[str, Any] | None] = [None] * len(todo)
    for k, row in _execute(experiment, todo, n, seed, minutes, workers, scheduler, config_dir):
        rows[k] = row
        if on_row is not None:
            on_row(row)
    engine = "dask" if scheduler else ("dask-local" if workers > 1 else "process")
    return {"experiment": experiment, "grid": grid, "n": n, "seed": seed, "rows": rows, "workers": workers,
            "engine": engine, **({"scheduler": scheduler} if scheduler else {}),
            **({"minutes": minutes} if experiment == "game" else {}), "wall_s": round(time.perf_counter() - t0, 2)}


def _execute(experiment: str, todo: list[dict[str, Any]], n: int, seed: int, minutes: float, workers: int,
             scheduler: str | None, config_dir: str | None) -> Iterator[tuple[int, dict[str, Any]]]:
    if scheduler is None and workers <= 1:
        for k, settings in enumerate(todo):
            yield k, run_cell(experiment, settings, n, seed, minutes, config_dir)
        return

    # optional: Dask is casecoord[sweep]'s (and the dev lock's); one process needs none
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=40)
    try:
        with Client(cluster if cluster is not None else scheduler, timeout="20s") as client:
            futures = {client.submit(run_cell, experiment, settings, n, seed, minutes, config_dir, pure=False): k
                       for k, settings in enumerate(todo)}
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
    finally:
        if cluster is not None:
            cluster.close()


def table_header(grid: dict[str, list[Any]], experiment: str = "trials") -> str:
    """The table's columns: the settings, then the trials (a game's: its cases) and their outcomes."""
    names = list(grid)
    runs = "trials" if experiment == "trials" else "cases"
    return " ".join(f"{n:>10}" for n in names) + f" {runs:>7} {'success':>8} {'timeout':>8} {'network':>8} " \
        f"{'lost':>8} {'cell s':>7}"


def table_row(grid: dict[str, list[Any]], row: dict[str, Any]) -> str:
    cellv = " ".join(f"{Path(row[n]).name if n == 'library' else row[n]!s:>10}" for n in grid)
    t = row["trials"] or 1
    f = row["failed"]
    return (f"{cellv} {row['trials']:>7} {100 * row['succeeded'] / t:>7.1f}% {100 * f.get('timeout', 0) / t:>7.1f}% "
            f"{100 * f.get('network', 0) / t:>7.1f}% {100 * f.get('lost_case', 0) / t:>7.1f}% {row['cell_s']:>7.1f}")
