"""What the command groups share: loading the library and the configs, writing outputs, the options of the
experiments, and the errors that end a command with one clear line."""

from __future__ import annotations

import argparse
import json
import os
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from casecoord.config import args as A
from casecoord.config.args import UsageError
from casecoord.config.base import config_dir

if TYPE_CHECKING:
    from casecoord.cases.library import CaseEntry, Library
    from casecoord.config.field import FieldConfig

DEFAULT_LIBRARY = "cases"
IMAGE = (".png", ".svg", ".pdf")
CARPET = 300.0  # mm of carpet beyond the field lines, where a robot may still stand


@dataclass(frozen=True)
class Parents:
    """The options every command takes after its name too: ``--config`` (``config``) and, for the commands that
    read the library, ``--library`` (``library``, which includes ``config``)."""

    config: argparse.ArgumentParser
    library: argparse.ArgumentParser


class CliError(Exception):
    """A problem to report to the user as one clear message (exit status 1)."""


def config_file(args: argparse.Namespace, name: str) -> Path | None:
    """``name`` in the configuration directory, or None (the built-in defaults) when it is not there."""
    given = getattr(args, "config_after", None) or args.config
    if given:
        folder = Path(given)
    else:
        folder = config_dir()
        if "CASECOORD_CONFIG" in os.environ and not folder.is_dir():
            raise CliError(f"CASECOORD_CONFIG={os.environ['CASECOORD_CONFIG']}: no such folder")
    path = folder / name
    return path if path.exists() else None


def field_config(args: argparse.Namespace) -> FieldConfig:
    from casecoord.config.field import load_field_config  # on demand: the commands that need a field

    return load_field_config(config_file(args, "field.toml"))


def load(args: argparse.Namespace, paths: Sequence[str] | None = None) -> Library:
    """The case library of the command line (``--library`` before and after the command, else ``cases/``)."""
    from casecoord.cases.library import load_library  # on demand: the commands that read the library
    from casecoord.config.retrieval import load_retrieval_config

    retrieval = load_retrieval_config(config_file(args, "retrieval.toml"))
    given = [*(args.library or []), *(getattr(args, "library_after", None) or [])]
    return load_library(paths or given or [DEFAULT_LIBRARY], field_config(args), retrieval)


def json_file(path: Path, data: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2))
    return path


def written(option: str, path: Path, write: Callable[[], Path]) -> Path:
    """``write()``'s path; a failure to write (the disk full, the folder gone since the options were checked) is
    one clear line."""
    try:
        return write()
    except OSError as exc:
        raise CliError(f"{option} {path}: cannot write it ({exc.strerror or exc})") from None


def write_outputs(args: argparse.Namespace, data: dict[str, Any], log_rows: list[dict[str, Any]],
                   scene: dict[str, Any] | None = None) -> None:
    """The --json results and the --log records of an experiment command (``scene``: drawn in an MCAP log)."""
    if args.json:
        print(f"results: {written('--json', args.json, lambda: json_file(args.json, data))}")
    if args.log:
        from lab.watch.logs import write_log

        mcap = Path(args.log).suffix == ".mcap"
        path = written("--log", args.log, lambda: write_log(args.log, log_rows, scene if mcap else None))
        print(f"log: {path} ({len(log_rows)} records{', with the scene for Foxglove' if scene and mcap else ''})")


def scene_wanted(args: argparse.Namespace) -> bool:
    """A scene is recorded for --replay and for an MCAP --log (Foxglove draws it); over the daemons also for any
    --log (its records are the scene's)."""
    return bool(args.replay or (args.log and (Path(args.log).suffix == ".mcap" or args.engine == "zenoh")))


def distinct_outputs(args: argparse.Namespace, *options: str) -> None:
    """Two outputs of one run must not be one file (the second would overwrite the first, after the run)."""
    seen: dict[Path, str] = {}
    for name in options:
        value = getattr(args, name, None)
        if value:
            path = Path(value).resolve()
            if path in seen:
                raise UsageError(f"--{seen[path]} and --{name} name the same file, {value}: give each its own")
            seen[path] = name


def summary(lib: Library) -> str:
    defined = sum(not e.mirrored for e in lib.entries)
    sizes = Counter(len(e.case.roles) for e in lib.entries)
    with_opp = sum(bool(e.case.problem.opponents) for e in lib.entries)
    by_size = ", ".join(f"{n} robot{'s' if n > 1 else ''}: {sizes[n]}" for n in sorted(sizes))
    return (
        f"{len(lib)} cases ({defined} defined, {len(lib) - defined} mirrored twins) in {len(lib.files)} files\n"
        f"  by team size: {by_size}; with opponents: {with_opp}\n"
        f"digest sha256:{lib.digest}"
    )


def get_case(lib: Library, case_id: str) -> CaseEntry:
    try:
        return lib.get(case_id)
    except KeyError as exc:
        raise CliError(exc.args[0]) from None


def setting(args: argparse.Namespace) -> tuple[Library, Any, Any]:
    """The library, the field configuration and the channel of an experiment (with the --paper preset)."""
    from lab.sim.presets import channel_from_args, paper_preset

    config, channel = field_config(args), channel_from_args(args)
    if args.paper:
        config, channel = paper_preset(config, channel)
    return load(args), config, channel


def protocol_args(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--protocol", choices=["simple", "reliable"], default=default)
    p.add_argument("--deadlines", choices=["fixed", "progress"],
                   help="override the protocol's deadlines (simple: fixed, as the paper; reliable: progress, a "
                        "robot still getting closer to its goal carries on past its deadline, within a bound)")


def experiment_args(p: argparse.ArgumentParser, protocol: str) -> None:
    """What both experiments take: the protocol, the seed, the channel, the outputs and the engine."""
    protocol_args(p, protocol)
    p.add_argument("--seed", type=A.SEED, default=1)
    channel_args(p)
    p.add_argument("--json", metavar="FILE", type=A.output_file(), help="write the results as JSON")
    p.add_argument("--log", metavar="FILE", type=A.output_file(),
                   help="write every message, transition, case execution and robot outcome (.mcap, or JSON lines "
                        "for any other name)")
    p.add_argument("--engine", choices=["inproc", "zenoh"], default="inproc",
                   help="inproc: one process, simulated time; zenoh: fieldsim, retrieverd and robotd as processes "
                        "over Zenoh, in lockstep")


def channel_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--loss", type=A.PROBABILITY, default=0.0, metavar="P",
                   help="independent loss probability per frame, 0 to 1")
    p.add_argument("--burst", nargs=3, type=A.PROBABILITY, metavar=("ENTER", "LEAVE", "LOSS"),
                   help="bursty loss (Gilbert-Elliott): P(good->bad), P(bad->good), loss in the bad state")
    p.add_argument("--latency", type=A.seconds(0.0, 10.0), default=0.004, metavar="S",
                   help="one-way latency, seconds (default 0.004)")
    p.add_argument("--jitter", type=A.seconds(0.0, 10.0), default=0.002, metavar="S",
                   help="latency jitter, seconds (default 0.002)")
    p.add_argument("--duplicate", type=A.PROBABILITY, default=0.0, metavar="P", help="duplication probability")
    p.add_argument("--reorder", type=A.PROBABILITY, default=0.0, metavar="P", help="reordering probability")
    p.add_argument("--paper", action="store_true",
                   help="the channel and localisation calibrated so that 'simple' gives about the paper's figures")
