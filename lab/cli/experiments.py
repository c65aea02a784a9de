"""The experiments: ``trials`` (experiment 1), ``game`` (experiment 2), ``scenarios``, ``sweep``, ``analyze`` and the
scripted ``sim``.

Each handler imports what it runs when it runs (the command group the user asked for), so that building the
parser, for ``--help`` and every other command, loads argparse alone.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from casecoord.config import args as A
from casecoord.config.args import UsageError
from casecoord.config.base import MAX_OPPONENTS, MAX_TEAM

if TYPE_CHECKING:
    from casecoord.cases.library import Library
    from casecoord.config.coordination import CoordinationConfig
    from casecoord.config.field import FieldConfig
    from lab.watch.scene import SceneRecorder
from lab.cli.common import (
    IMAGE,
    CliError,
    Parents,
    distinct_outputs,
    experiment_args,
    field_config,
    json_file,
    load,
    scene_wanted,
    setting,
    write_outputs,
    written,
)


def cmd_sim(args: argparse.Namespace) -> int:
    from lab.sim.demo import print_summary, run_scripted_game, write_log

    config = field_config(args)
    result = run_scripted_game(config, args.minutes, args.robots, args.opponents, args.seed,
                               reset_on_out=not args.no_reset, record=bool(args.replay or args.gif))
    print_summary(result)
    if args.json:
        print(f"summary: {written('--json', args.json, lambda: json_file(args.json, result.summary()))}")
    if args.log:
        path = written("--log", args.log, lambda: write_log(result, args.log))
        print(f"event log: {path} ({len(result.referee.log)} events)")
    if args.replay and result.scene:
        result.scene.summary = result.summary()["totals"]
        title = f"scripted game: {args.robots} robots, {args.opponents} opponents, seed {args.seed}"
        _write_replay(args.replay, title, config, [result.scene])
    if args.gif and result.scene:
        from lab.watch.render import render_gif  # on demand: the option asked for

        path = written("--gif", args.gif, lambda: render_gif(result.scene.data(), config.field, args.gif,
                                                             args.gif_start, args.gif_seconds))
        print(f"gif: {path}")
    return 0


def cmd_trials(args: argparse.Namespace) -> int:
    from casecoord.config.network import protocol_settings
    from lab.sim.presets import print_trials
    from lab.sim.trials import OUTCOMES, run_trials
    from lab.watch.progress import TrialsProgress, wanted

    if args.engine == "zenoh" and args.log:
        raise UsageError("trials --log needs --engine inproc (its analysis reads the coordinator's transitions; "
                         "the daemons log to their own files)")
    distinct_outputs(args, "json", "log", "replay")
    lib, config, channel = setting(args)
    messaging, coord = protocol_settings(args.protocol, args.deadlines)
    log_rows: list[dict[str, Any]] = []
    scene = _recorder("trials", "experiment 1: trials one after the other", lib, config, coord, args.robots) \
        if scene_wanted(args) else None
    bar = TrialsProgress(args.n, wanted(args.progress))
    try:
        if args.engine == "zenoh":
            from lab.launch.daemon_runs import run_trials_zenoh

            cases = tuple(str(Path(f).resolve()) for f in lib.files)
            report = run_trials_zenoh(lib, config, args.n, messaging, channel, args.seed, coord,
                                      lambda k, r: bar.update(r.outcome), cases, scene=scene, robots=args.robots)
        else:
            report = run_trials(lib, config, args.n, messaging, channel, args.seed, coord,
                                progress=lambda k, r: bar.update(r.outcome),
                                log=log_rows.append if args.log else None, scene=scene, robots=args.robots)
    finally:
        bar.close()
    print_trials(report, OUTCOMES)
    title = f"trials: {args.n}, seed {args.seed}, {args.robots} robots ({args.engine} engine)"
    if scene is not None:
        results = report.as_json()
        scene.summary = {"trials": args.n, "succeeded": results["succeeded"],
                         **{f"failed: {k}": v for k, v in results["failed"].items()}}
    write_outputs(args, report.as_json(), log_rows, _scene_data(title, config, [scene]) if scene else None)
    if args.replay:
        _write_replay(args.replay, title, config, [scene])
    return 0


def cmd_game(args: argparse.Namespace) -> int:
    from casecoord.config.network import SPL, protocol_settings
    from lab.sim.game import MODE_LABELS, game_json, play, plot_game, print_game
    from lab.watch.progress import GameProgress, wanted

    distinct_outputs(args, "json", "log", "replay", "plot")
    if args.goalkeeper is not None and args.goalkeeper not in {str(k) for k in range(1, args.robots + 1)}:
        raise UsageError(f"--goalkeeper {args.goalkeeper}: not one of the team's robots, 1 to {args.robots} "
                         f"(--robots {args.robots})")
    if args.opponents and args.engine == "zenoh":
        raise UsageError("--opponents runs in the in-process engine (fieldsim's daemon plays the team's own lineup)")
    if args.gamecontroller and args.engine == "zenoh":
        raise UsageError("--gamecontroller runs in the in-process engine; over the daemons, run `casecoord up "
                         "--gamecontroller 127.0.0.1:3838` with `casecoord gc TIMELINE` (docs/gamecontroller.md)")
    lib, config, channel = setting(args)
    modes = ["cbr", "implicit"] if args.mode == "both" else [args.mode]
    log_rows: list[dict[str, Any]] = []
    results = []
    messaging, coord = protocol_settings(args.protocol, args.deadlines)
    scenes = []
    for mode in modes:
        scene = _recorder(mode, MODE_LABELS[mode], lib, config, coord, args.robots) if scene_wanted(args) else None
        if scene is not None:
            scenes.append(scene)
        bar = GameProgress(f"{mode} ({args.engine})", args.minutes, wanted(args.progress))
        try:
            if args.engine == "zenoh":
                from lab.launch.daemon_runs import play_zenoh

                cases = tuple(str(Path(f).resolve()) for f in lib.files)
                result = play_zenoh(config, mode, args.minutes, args.seed, messaging, channel, coord, cases,
                                    retrieval=lib.retrieval, budget=args.budget,
                                    progress=bar.update if bar.shown else None,  # no watching when unseen
                                    scene=scene, robots=tuple(str(k) for k in range(1, args.robots + 1)),
                                    goalkeeper=args.goalkeeper)
            else:
                hook = (lambda m, mode=mode: log_rows.append({**m, "mode": mode})) if args.log else None
                result, _ = play(lib, config, mode, args.minutes, args.seed, messaging, channel, coord, log=hook,
                                 budget=SPL if args.budget == "spl" else None, progress=bar.update,
                                 scene=scene, gamecontroller=args.gamecontroller, opponents=args.opponents,
                                 robots=args.robots, goalkeeper=args.goalkeeper)
            bar.finish(result)
            results.append(result)
        finally:
            bar.close()
    print_game(results)
    print()
    settings = {"engine": args.engine, "protocol": args.protocol, "deadlines": coord.deadlines,
               "budget": args.budget, "paper_preset": args.paper, "gamecontroller": args.gamecontroller,
               "opponents": args.opponents, "robots": args.robots, "goalkeeper": args.goalkeeper,
               "library": {"digest": lib.digest, "cases": len(lib), "files": [str(f) for f in lib.files]}}
    title = f"game: {args.minutes:g} minutes, seed {args.seed} ({args.engine} engine)"
    data = _scene_data(title, config, scenes) if scenes else None
    if args.log and args.engine == "zenoh":  # what the lab saw on Zenoh (each daemon's messages are in its log)
        from lab.watch.scene import scene_rows

        log_rows = scene_rows(data, tag=True)
    write_outputs(args, game_json(results, args.minutes, args.seed, settings), log_rows, data)
    if args.replay:
        _write_replay(args.replay, title, config, scenes)
    if args.plot:
        path = written("--plot", args.plot, lambda: plot_game(results, args.plot, args.seed, args.engine, lib.digest))
        print(f"plot: {path}")
    return 0


def _recorder(name: str, label: str, lib: Library, config: FieldConfig, coord: CoordinationConfig,
              robots: int) -> SceneRecorder:
    from lab.watch.scene import SceneRecorder

    return SceneRecorder(name, label, [(str(i), "own") for i in range(1, robots + 1)], lib, config, coord)


def _scene_data(title: str, config: Any, scenes: list[Any]) -> dict[str, Any]:
    from lab.watch.scene import scene_json

    return scene_json(title, config.field, [s.data() for s in scenes])


def _write_replay(path: Path, title: str, config: Any, scenes: list[Any]) -> None:
    from lab.watch.replay import write_replay

    data = _scene_data(title, config, scenes)
    out = written("--replay", path, lambda: write_replay(data, path))
    from lab.watch.scene import size_text

    print(f"replay: {out} ({size_text(out.stat().st_size)}; open it in a browser)")


def cmd_scenarios(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from lab.sim.scenarios import SCENARIOS, plot, run_scenarios, table
    from lab.watch.progress import wanted

    distinct_outputs(args, "json", "plot")
    lib, config = load(args), field_config(args)
    modes = ["cbr", "implicit"] if args.mode == "both" else [args.mode]
    bar = tqdm(total=args.n * len(SCENARIOS) * len(modes), desc="scenarios", unit="trial", file=sys.stderr,
               disable=not wanted(args.progress), mininterval=0.25)

    def progress(mode: str, scenario: str, i: int, n: int) -> None:
        bar.set_postfix_str(f"{mode} {scenario}", refresh=False)
        bar.update(1)

    try:
        result = run_scenarios(lib, config, modes, args.n, args.seed, progress=progress)
    finally:
        bar.close()
    print(table(result))
    print(f"\n{args.n} trials per scenario and mode, seed {args.seed}, in {result['wall_s']:.1f} s; "
          "goal: in the goal, blocked: the goalie got the ball, lost: a defender did, out: over a line, timeout: "
          f"{result['limit_s']:g} s")
    result["library"] = {"digest": lib.digest, "cases": len(lib)}
    if args.json:
        print(f"results: {written('--json', args.json, lambda: json_file(args.json, result))}")
    if args.plot:
        path = written("--plot", args.plot, lambda: plot(result, args.plot))
        print(f"plot: {path}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from lab.sim import sweep as S
    from lab.watch.progress import wanted

    try:
        grid = S.grid_file(args.grid) if args.grid else {}
        for name in S.SETTINGS:
            text = getattr(args, f"grid_{name}", None)
            if text is not None:
                grid[name] = S.parse_values(name, text)
        S.check(args.experiment, grid)
    except S.GridError as exc:
        raise UsageError(str(exc)) from None
    given = [*(args.library or []), *(getattr(args, "library_after", None) or [])]
    if "library" not in grid and given:
        if len(given) > 1:
            raise UsageError("casecoord sweep: one library per cell; give several as --library A,B (a grid axis)")
        grid["library"] = [str(Path(given[0]).resolve())]
    if "library" in grid:
        paths = []
        for v in grid["library"]:
            try:
                path = Path(v).resolve()
                found = path.exists()
            except (OSError, ValueError) as exc:
                raise UsageError(f"--library {v[:60]!r}: not a usable path ({exc})") from None
            if not found:
                raise UsageError(f"--library {v}: no such file or folder")
            paths.append(str(path))
        grid["library"] = paths
    if not grid:
        raise UsageError("casecoord sweep: give at least one setting to sweep (e.g. --loss 0,0.1,0.3) or --grid FILE")
    if args.scheduler and args.workers != 1:
        raise UsageError("--workers is for a local cluster; with --scheduler the cluster's workers run the cells")
    folder = getattr(args, "config_after", None) or args.config
    total = len(S.cells(grid))
    each = f"{args.n} trials" if args.experiment == "trials" else f"a game of {args.minutes:g} minutes"
    print(f"sweep: experiment {args.experiment}, {total} cell{'s' if total != 1 else ''} x {each}, seed {args.seed}, "
          + (f"scheduler {args.scheduler}" if args.scheduler else f"{args.workers} worker(s)"))
    print(S.table_header(grid, args.experiment))
    bar = tqdm(total=total, desc="sweep", unit="cell", file=sys.stderr, disable=not wanted(args.progress))

    def on_row(row: dict[str, Any]) -> None:
        bar.write(S.table_row(grid, row), file=sys.stdout)
        bar.update(1)

    try:
        result = S.run(args.experiment, grid, args.n, args.seed, args.minutes, args.workers, args.scheduler,
                       str(Path(folder).resolve()) if folder else None, on_row)
    except OSError as exc:
        raise CliError(f"sweep: the Dask cluster at {args.scheduler} did not answer: {exc}") from None
    finally:
        bar.close()
    print(f"\n{total} cells in {result['wall_s']:.1f} s ({result['engine']}); each cell's seed comes from "
          f"--seed and its settings, so any number of workers gives these rows")
    if args.json:
        print(f"results: {written('--json', args.json, lambda: json_file(args.json, result))}")
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    from lab.watch.logs import analyze, read_log

    try:
        rows = read_log(args.file)
    except Exception as exc:  # whatever the file holds: JSON, MCAP or garbage, its reader's complaint is the answer
        raise CliError(f"{args.file}: not a log of casecoord's (.mcap, or JSON lines): {type(exc).__name__}: "
                       f"{str(exc)[:200]}") from None
    if not any(isinstance(r, dict) and "trial" in r for r in rows):
        kind = "a game log" if any(isinstance(r, dict) and "mode" in r for r in rows) else "not a trials log"
        raise CliError(f"{args.file}: {kind}, with no trial records; analyze reads what "
                       "`casecoord trials --log FILE` writes")
    result = analyze(rows)
    if args.json:
        print(json.dumps(result))
        return 0
    n = result["trials"]
    print(f"{args.file}: {len(rows)} records, {n} trials")
    print(f"{'outcome':<10} {'trials':>7} {'share':>8}")
    rows_out = [("success", result["succeeded"]), *result["failed"].items()]
    for k, v in rows_out:
        print(f"{k:<10} {v:>7} {100 * v / n if n else 0:>7.2f} %")
    print(f"messages sent {result['messages'].get('sent', 0)}, dropped {result['messages'].get('dropped', 0)}")
    return 0


def add_sim(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("sim", parents=[parents.config],
                        help="a scripted game on the simulated field (fieldsim), with a replay")
    p.add_argument("--minutes", type=A.MINUTES, default=60.0, help="simulated minutes (default 60)")
    p.add_argument("--robots", type=A.integer("robots", 1, MAX_TEAM), default=2, help=f"1 to {MAX_TEAM} (default 2)")
    p.add_argument("--opponents", type=A.integer("opponents", 0, MAX_OPPONENTS), default=0,
                   help="0 to 7: a scripted goalie, then defenders (default 0)")
    p.add_argument("--seed", type=A.SEED, default=0)
    p.add_argument("--no-reset", action="store_true", help="no reset after a ball out")
    p.add_argument("--json", metavar="FILE", type=A.output_file(), help="write the summary as JSON")
    p.add_argument("--log", metavar="FILE", type=A.output_file(), help="write the event log as JSON lines")
    p.add_argument("--replay", metavar="FILE.html", type=A.output_file(".html", ".htm"),
                   help="write a self-contained HTML replay")
    p.add_argument("--gif", metavar="FILE.gif", type=A.output_file(".gif"),
                   help="write an animated GIF of a window of the run")
    p.add_argument("--gif-start", type=A.seconds(0.0, A.MAX_MINUTES * 60), default=0.0, metavar="S",
                   help="simulated second the GIF starts at (default 0)")
    p.add_argument("--gif-seconds", type=A.seconds(0.0, 600.0, lo_open=True), default=30.0, metavar="S",
                   help="seconds of play in the GIF (default 30)")
    p.set_defaults(func=cmd_sim)


def add_trials(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("trials", parents=[parents.library],
                        help="experiment 1: single case executions by two robots, classified")
    p.add_argument("--n", type=A.integer("trials", 1, 100_000), default=210,
                   help="number of trials (default 210, as the paper)")
    p.add_argument("--robots", type=A.integer("robots", 2, MAX_TEAM), default=2,
                   help=f"the team's size, 2 to {MAX_TEAM} (default 2, the paper's): two robots are placed for the "
                        "case, the others anywhere on the field, and retrieval picks the two that play it")
    experiment_args(p, "simple")
    p.add_argument("--progress", action="store_true", help="show the progress bar even when not on a terminal")
    p.add_argument("--replay", metavar="FILE.html", type=A.output_file(".html", ".htm"),
                   help="write a self-contained HTML replay of the trials, one after the other")
    p.set_defaults(func=cmd_trials)


def add_game(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("game", parents=[parents.library],
                        help="experiment 2: a game with cases and implicit behaviours, or implicit only")
    p.add_argument("--minutes", type=A.MINUTES, default=60.0, help="simulated minutes per mode (default 60)")
    p.add_argument("--mode", choices=["cbr", "implicit", "both"], default="both")
    experiment_args(p, "reliable")
    p.add_argument("--plot", metavar="FILE.png", type=A.output_file(*IMAGE),
                   help="draw the comparison of the paper's Figure 3 (.png, .svg or .pdf)")
    p.add_argument("--budget", choices=["off", "spl"], default="off",
                   help="spl: keep the team within 1200 messages per 20-minute game (team states on change only)")
    p.add_argument("--progress", action="store_true", help="show the progress bar even when not on a terminal")
    p.add_argument("--replay", metavar="FILE.html", type=A.output_file(".html", ".htm"),
                   help="write a self-contained HTML replay of the game (with --mode both, both teams)")
    p.add_argument("--gamecontroller", action="store_true",
                   help="play by the SPL rules under a GameController the referee drives: kick-offs (READY, SET, "
                        "PLAYING) after real goals, kick-ins, goal kicks and corner kicks after outs "
                        "(docs/gamecontroller.md; in-process engine)")
    p.add_argument("--opponents", type=A.integer("opponents", 0, MAX_OPPONENTS), default=0,
                   help="scripted opponents that defend: a goalie, then defenders (0 to 7, default 0; real goals "
                        "for and against are counted; in-process engine)")
    p.add_argument("--robots", type=A.integer("robots", 1, MAX_TEAM), default=2,
                   help="our team's size, 1 to 7 (default 2, the paper's)")
    p.add_argument("--goalkeeper", type=A.ROBOT, metavar="ID",
                   help="the robot that keeps our goal and plays no case (one of 1..N; default none)")
    p.set_defaults(func=cmd_game)


def add_scenarios(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("scenarios", parents=[parents.library],
                       help="2 vs 2: two attackers against a defender and a goalie from four starts, case-based "
                            "against implicit")
    p.add_argument("--n", type=A.integer("trials", 1, 100_000), default=25,
                   help="trials per scenario and mode (default 25)")
    p.add_argument("--mode", choices=["cbr", "implicit", "both"], default="both")
    p.add_argument("--seed", type=A.SEED, default=1)
    p.add_argument("--json", metavar="FILE", type=A.output_file(), help="write the results as JSON")
    p.add_argument("--plot", metavar="FILE.png", type=A.output_file(*IMAGE),
                   help="draw the outcomes per mode and the goals per scenario (.png, .svg or .pdf)")
    p.add_argument("--progress", action="store_true", help="show the progress bar even when not on a terminal")
    p.set_defaults(func=cmd_scenarios)


def add_sweep(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("sweep", parents=[parents.config],
                       help="experiment 1 or 2 over a grid of settings, on several processes or a Dask cluster")
    p.add_argument("--experiment", choices=["trials", "game"], default="trials",
                   help="trials: experiment 1 (default); game: experiment 2's case-based team")
    for name, what in (("loss", "mean loss probability"), ("burst", "mean frames per loss burst; 0: independent"),
                       ("latency", "seconds"), ("jitter", "seconds"),
                       ("duplicate", "probability"), ("reorder", "probability"), ("protocol", "simple, reliable"),
                       ("deadlines", "fixed, progress"), ("library", "case files or folders"),
                       ("paper", "false, true: the --paper preset"),
                       ("robots", f"the team's size, 1 to {MAX_TEAM}; experiment 1: 2 to {MAX_TEAM}")):
        p.add_argument(f"--{name}", dest=f"grid_{name}", metavar="A,B,...", help=f"values to sweep ({what})")
    p.add_argument("--grid", metavar="FILE.toml", type=A.input_file(),
                   help="the grid as TOML lists (loss = [0, 0.1]); options given too replace its settings")
    p.add_argument("--n", type=A.integer("trials", 1, 100_000), default=40,
                   help="trials per cell (experiment 1; default 40; a game cell plays one game)")
    p.add_argument("--minutes", type=A.MINUTES, default=10.0, help="minutes of each cell's game (--experiment game)")
    p.add_argument("--seed", type=A.SEED, default=1, help="the base seed; each cell's comes from it and the cell")
    p.add_argument("--workers", type=A.integer("workers", 1, 256), default=1,
                   help="processes on this machine (a local Dask cluster when more than 1; default 1)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="a running Dask scheduler to send the cells to")
    p.add_argument("--json", metavar="FILE", type=A.output_file(), help="write the rows and the wall time as JSON")
    p.add_argument("--progress", action="store_true", help="show the progress bar even when not on a terminal")
    p.set_defaults(func=cmd_sweep)


def add_analyze(sub: Any, parents: Parents) -> None:
    p = sub.add_parser("analyze", help="recompute experiment 1's table from a trials log (.mcap or .jsonl)")
    p.add_argument("file", type=A.input_file())
    p.add_argument("--json", action="store_true", help="print the result as one JSON object instead")
    p.set_defaults(func=cmd_analyze)


