"""The ``casecoord`` command line."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from casecoord.cases.library import Library, LibraryError, load_library
from casecoord.cases.model import action_to_file, describe_action
from casecoord.cases.schema import file_schema
from casecoord.config import args as A
from casecoord.config.args import UsageError
from casecoord.config.field import load_field_config
from casecoord.config.loading import ConfigError, config_dir
from casecoord.config.retrieval import load_retrieval_config
from casecoord.config.teamfile import MAX_OPPONENTS, MAX_TEAM
from casecoord.retrieval.common import Query, Robot, adapted_actions, adapted_positions
from casecoord.retrieval.reference import evaluate
from casecoord.retrieval.vector import Retriever

DEFAULT_LIBRARY = "cases"
IMAGE = (".png", ".svg", ".pdf")
CARPET = 300.0  # mm of carpet beyond the field lines, where a robot may still stand


class CliError(Exception):
    """A problem to report to the user as one clear message (exit status 1)."""


def _config_file(args: argparse.Namespace, name: str) -> Path | None:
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


def _field_config(args: argparse.Namespace) -> Any:
    return load_field_config(_config_file(args, "field.toml"))


def _load(args: argparse.Namespace, paths: Sequence[str] | None = None) -> Library:
    retrieval = load_retrieval_config(_config_file(args, "retrieval.toml"))
    given = [*(args.library or []), *(getattr(args, "library_after", None) or [])]
    return load_library(paths or given or [DEFAULT_LIBRARY], _field_config(args), retrieval)


def _json_file(path: Path, data: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2))
    return path


def _written(option: str, path: Path, write: Callable[[], Path]) -> Path:
    """``write()``'s path; a failure to write (the disk full, the folder gone since the options were checked) is
    one clear line."""
    try:
        return write()
    except OSError as exc:
        raise CliError(f"{option} {path}: cannot write it ({exc.strerror or exc})") from None


def _write_outputs(args: argparse.Namespace, data: dict[str, Any], log_rows: list[dict[str, Any]],
                   scene: dict[str, Any] | None = None) -> None:
    """The --json results and the --log records of an experiment command (``scene``: drawn in an MCAP log)."""
    if args.json:
        print(f"results: {_written('--json', args.json, lambda: _json_file(args.json, data))}")
    if args.log:
        from lab.watch.logs import write_log

        mcap = Path(args.log).suffix == ".mcap"
        path = _written("--log", args.log, lambda: write_log(args.log, log_rows, scene if mcap else None))
        print(f"log: {path} ({len(log_rows)} records{', with the scene for Foxglove' if scene and mcap else ''})")


def _scene_wanted(args: argparse.Namespace) -> bool:
    """A scene is recorded for --replay and for an MCAP --log (Foxglove draws it); over the daemons also for any
    --log (its records are the scene's)."""
    return bool(args.replay or (args.log and (Path(args.log).suffix == ".mcap" or args.engine == "zenoh")))


def _distinct_outputs(args: argparse.Namespace, *options: str) -> None:
    """Two outputs of one run must not be one file (the second would overwrite the first, after the run)."""
    seen: dict[Path, str] = {}
    for name in options:
        value = getattr(args, name, None)
        if value:
            path = Path(value).resolve()
            if path in seen:
                raise UsageError(f"--{seen[path]} and --{name} name the same file, {value}: give each its own")
            seen[path] = name


def _summary(lib: Library) -> str:
    defined = sum(not e.mirrored for e in lib.entries)
    sizes = Counter(len(e.case.roles) for e in lib.entries)
    with_opp = sum(bool(e.case.problem.opponents) for e in lib.entries)
    by_size = ", ".join(f"{n} robot{'s' if n > 1 else ''}: {sizes[n]}" for n in sorted(sizes))
    return (
        f"{len(lib)} cases ({defined} defined, {len(lib) - defined} mirrored twins) in {len(lib.files)} files\n"
        f"  by team size: {by_size}; with opponents: {with_opp}\n"
        f"digest sha256:{lib.digest}"
    )


# --- cases ----------------------------------------------------------------------------------------------


def cmd_validate(args: argparse.Namespace) -> int:
    lib = _load(args, args.paths)
    print(f"OK: {_summary(lib)}")
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    lib = _load(args)
    geometry = lib.config.field
    if args.json:
        rows = [
            {
                "id": e.id,
                "roles": len(e.case.roles),
                "opponents": len(e.case.problem.opponents),
                "mirrored": e.mirrored,
                "file": e.file,
                "line": e.line,
                "region": geometry.region(e.case.problem.ball.x, e.case.problem.ball.y),
                "ball": [e.case.problem.ball.x, e.case.problem.ball.y],
                "tags": e.case.tags,
                "description": e.case.description,
            }
            for e in lib.entries
        ]
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(e.id) for e in lib.entries)
    print(f"{'id':<{width}}  roles  opp  {'ball region':<16}  description")
    for e in lib.entries:
        region = geometry.region(e.case.problem.ball.x, e.case.problem.ball.y)
        print(f"{e.id:<{width}}  {len(e.case.roles):>5}  {len(e.case.problem.opponents):>3}  {region:<16}  "
              f"{e.case.description}")
    print(_summary(lib))
    return 0


def cmd_schema(args: argparse.Namespace) -> int:
    print(json.dumps(file_schema(), indent=2))
    return 0


def _get(lib: Library, case_id: str) -> Any:
    try:
        return lib.get(case_id)
    except KeyError as exc:
        raise CliError(exc.args[0]) from None


def cmd_show(args: argparse.Namespace) -> int:
    lib = _load(args)
    e = _get(lib, args.id)
    c = e.case
    origin = f" (mirrored twin of {e.base_id})" if e.mirrored else ""
    print(f"{c.id}{origin}\n  {c.description}")
    print(f"  file: {e.file}:{e.line}    tags: {', '.join(c.tags) or '-'}")
    b, t = c.problem.ball, c.scope.ball
    print(f"  ball ({b.x:g}, {b.y:g}), scope tau ({t.tau_x:g}, {t.tau_y:g}), region "
          f"{lib.config.field.region(b.x, b.y)}")
    for role in c.roles:
        p = c.problem.teammates[role]
        print(f"  {role} starts at ({p.x:g}, {p.y:g}) facing {p.theta:g}°")
    for i, (o, ot) in enumerate(zip(c.problem.opponents, c.scope.opponents, strict=True)):
        print(f"  opponent {i} at ({o.x:g}, {o.y:g}), scope tau ({ot.tau_x:g}, {ot.tau_y:g})")
    print("  solution:")
    for role in c.roles:
        print(f"    {role}: " + "; ".join(describe_action(a) for a in c.solution[role]))
    print("  play (canonical order):")
    for n, s in enumerate(e.play.steps, 1):
        ball = f"  ball -> ({s.ball_to[0]:.0f}, {s.ball_to[1]:.0f})" if s.ball_to else ""
        print(f"    {n:>2}. {s.role} {describe_action(s.action):<34} at ({s.end[0]:.0f}, {s.end[1]:.0f}){ball}")
    if args.yaml:
        data = c.model_dump(mode="json", by_alias=True)
        data["solution"] = {r: [action_to_file(a) for a in acts] for r, acts in c.solution.items()}
        import yaml

        print(yaml.safe_dump(data, sort_keys=False))
    if args.png:
        from lab.watch.render import render_case

        print(f"  picture: {_written('--png', args.png, lambda: render_case(e, lib.config.field, args.png))}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from lab.watch.render import render_case

    lib = _load(args)
    entries = [_get(lib, i) for i in args.ids] if args.ids else list(lib.entries)
    out = Path(args.out)
    for e in entries:
        png = out / f"{e.id}.png"
        print(_written("--out", png, lambda e=e, png=png: render_case(e, lib.config.field, png)))
    print(f"{len(entries)} picture(s) in {out}/")
    return 0


def cmd_coverage(args: argparse.Namespace) -> int:
    from lab.coach.coverage import coverage, draw_coverage, print_coverage

    lib = _load(args)
    try:
        cov = coverage(lib, args.step)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    print_coverage(cov)
    if args.png:
        print(f"\npicture: {_written('--png', args.png, lambda: draw_coverage(cov, lib, args.png))}")
    if args.json:
        print(json.dumps(cov.as_json()))
    return 0


def cmd_stats(args: argparse.Namespace) -> int:
    from lab.coach.stats import from_log, near_resets, print_table, totals
    from lab.watch.logs import read_log

    try:
        rows = read_log(args.log)
        tables = from_log(rows)
    except (OSError, ValueError) as exc:
        raise CliError(f"{args.log}: {exc}") from None
    resets = near_resets(rows)
    for n, (mode, table) in enumerate(tables.items()):
        if n:
            print()
        print_table(table, f"{args.log} ({mode})", resets.get(mode))
    if args.json:
        print(json.dumps({"log": str(args.log), "modes": {
            m: {"totals": totals(t), "cases_by_id": t, **({"near_reset": resets[m]} if m in resets else {})}
            for m, t in tables.items()}}))
    return 0


def cmd_try(args: argparse.Namespace) -> int:
    from casecoord.config.network import protocol_settings
    from lab.coach.tryplay import print_try, run_try

    lib, config, channel = _setting(args)
    entry = _get(lib, args.id)
    messaging, coord = protocol_settings(args.protocol, args.deadlines)
    try:
        report = run_try(lib, entry, config, args.n, messaging, channel, args.seed, coord, args.opponents,
                         record=bool(args.replay))
    except ValueError as exc:
        raise CliError(str(exc)) from None
    print_try(report)
    if args.replay:
        path = _written("--replay", args.replay, lambda: report.write_replay(args.replay))
        print(f"replay: {path} ({args.n} runs one after the other)")
    if args.json:
        print(json.dumps(report.as_json()))
    return 0


# --- retrieve -------------------------------------------------------------------------------------------


def _query(args: argparse.Namespace, geometry: Any) -> Query:
    """The situation given on the command line; positions must be on the field (robots and opponents may stand
    on the carpet, up to CARPET mm beyond the lines)."""
    if not args.robot:
        raise UsageError(f"give at least one --robot ID X Y THETA (1 to {MAX_TEAM} robots)")
    hl, hw = geometry.half_length, geometry.half_width
    bx, by = args.ball
    if not geometry.inside(bx, by):
        raise UsageError(f"--ball {bx:g} {by:g}: the ball is out of play; the field lines are |x| <= {hl:g}, "
                         f"|y| <= {hw:g} mm")

    def on_carpet(what: str, x: float, y: float) -> None:
        if abs(x) > hl + CARPET or abs(y) > hw + CARPET:
            raise UsageError(f"{what}: ({x:g}, {y:g}) is off the field; it must be within {CARPET:g} mm of the "
                             f"lines (|x| <= {hl + CARPET:g}, |y| <= {hw + CARPET:g} mm)")

    robots = []
    for rid, x, y, theta in args.robot:
        on_carpet(f"--robot {rid} {x:g} {y:g} {theta:g}", x, y)
        robots.append(Robot(rid, x, y, theta))
    for ox, oy in args.opponent or []:
        on_carpet(f"--opponent {ox:g} {oy:g}", ox, oy)
    try:
        return Query.make(args.ball, robots, args.opponent or [])
    except ValueError as exc:
        raise UsageError(f"--robot: {exc}") from None


def cmd_retrieve(args: argparse.Namespace) -> int:
    lib = _load(args)
    updates = {k: v for k, v in (("cost", args.cost), ("max_cost", args.max_cost)) if v is not None}
    config = lib.retrieval.model_copy(update=updates)
    query = _query(args, lib.config.field)
    candidates = Retriever(lib, config).retrieve(query)
    shown = candidates[: args.top]
    geometry = lib.config.field
    why = None
    if args.why_not:
        entry = _get(lib, args.why_not)
        verdict = evaluate(entry, query, lib, config)
        rank = next((i for i, c in enumerate(candidates, 1) if c.case_id == entry.id), None)
        why = {"id": entry.id, "stage": verdict.stage, "detail": verdict.detail, "rank": rank}

    if args.json:
        out: dict[str, Any] = {
            "candidates": [
                {
                    "id": c.case_id,
                    "roles": c.n_roles,
                    "similarity": c.similarity,
                    "cost": c.cost,
                    "assignment": dict(c.assignment),
                    "offset": list(c.offset),
                    "adapted": {r: list(p) for r, p in adapted_positions(lib.get(c.case_id), query.ball,
                                                                          geometry).items()},
                    "actions": {r: [action_to_file(a) for a in acts] for r, acts in
                                adapted_actions(lib.get(c.case_id), query.ball, geometry).items()},
                }
                for c in shown
            ],
            "matched": len(candidates),
            "digest": lib.digest,
        }
        if why:
            out["why_not"] = why
        print(json.dumps(out, indent=2))
        return 0

    robots = ", ".join(f"{r.id} ({r.x:g}, {r.y:g}, {r.theta:g}°)" for r in query.robots)
    print(f"ball ({query.ball[0]:g}, {query.ball[1]:g}); robots {robots}")
    if query.opponents:
        print("opponents " + ", ".join(f"({x:g}, {y:g})" for x, y in query.opponents))
    print(f"library: {len(lib)} cases, digest {lib.digest[:16]}; cost {config.cost}, max {config.max_cost:g} mm")
    print(f"{len(candidates)} candidate(s)" + (f", showing {len(shown)}" if len(shown) < len(candidates) else ""))
    pos = {r.id: r for r in query.robots}
    for i, c in enumerate(shown, 1):
        e = lib.get(c.case_id)
        print(f"\n#{i} {c.case_id}  ({c.n_roles} robot{'s' if c.n_roles > 1 else ''})  "
              f"similarity {c.similarity:.3f}  cost {c.cost:.0f} mm")
        print(f"   {e.case.description}")
        print(f"   ball offset ({c.offset[0]:+.0f}, {c.offset[1]:+.0f}) from the case ball "
              f"({e.case.problem.ball.x:g}, {e.case.problem.ball.y:g})")
        adapted = adapted_positions(e, query.ball, geometry)
        actions = adapted_actions(e, query.ball, geometry)
        for role, rid in c.assignment:
            x, y, th = adapted[role]
            r = pos[rid]
            walk = ((x - r.x) ** 2 + (y - r.y) ** 2) ** 0.5
            print(f"   {role} <- robot {rid}: walk {walk:.0f} mm to ({x:.0f}, {y:.0f}) facing {th:g}°; then "
                  + ", ".join(describe_action(a) for a in actions[role]))
        if c.opponent_match:
            print("   opponents matched: " + ", ".join(
                f"case opponent {j} = opponent {p}" for j, p in enumerate(c.opponent_match)))
    if why:
        print(f"\nwhy not {why['id']}: " + (
            f"it is candidate #{why['rank']}" if why["rank"] else f"rejected by the {why['stage']} filter: "
            f"{why['detail']}"))
    return 0


# --- sim ------------------------------------------------------------------------------------------------


def cmd_sim(args: argparse.Namespace) -> int:
    from lab.sim.demo import print_summary, run_scripted_game, write_log

    config = _field_config(args)
    want_trace = bool(args.replay or args.gif)
    result = run_scripted_game(config, args.minutes, args.robots, args.opponents, args.seed,
                               reset_on_out=not args.no_reset, record_every=6 if want_trace else None)
    print_summary(result)
    if args.json:
        print(f"summary: {_written('--json', args.json, lambda: _json_file(args.json, result.summary()))}")
    if args.log:
        path = _written("--log", args.log, lambda: write_log(result, args.log))
        print(f"event log: {path} ({len(result.referee.log)} events)")
    if args.replay and result.recorder:
        title = f"scripted game: {args.robots} robots, {args.opponents} opponents, seed {args.seed}"
        path = _written("--replay", args.replay,
                        lambda: result.recorder.write_html(args.replay, title, result.summary()["totals"]))
        print(f"replay: {path}")
    if args.gif and result.recorder:
        path = _written("--gif", args.gif, lambda: result.recorder.write_gif(args.gif, args.gif_start,
                                                                               args.gif_seconds))
        print(f"gif: {path}")
    return 0


# --- experiments ----------------------------------------------------------------------------------------


def _setting(args: argparse.Namespace) -> tuple[Library, Any, Any]:
    """The library, the field configuration and the channel of an experiment (with the --paper preset)."""
    from lab.sim.presets import channel_from_args, paper_preset

    config, channel = _field_config(args), channel_from_args(args)
    if args.paper:
        config, channel = paper_preset(config, channel)
    return _load(args), config, channel


def cmd_trials(args: argparse.Namespace) -> int:
    from casecoord.config.network import protocol_settings
    from lab.sim.presets import print_trials
    from lab.sim.trials import OUTCOMES, run_trials
    from lab.watch.progress import TrialsProgress, wanted

    if args.engine == "zenoh" and args.log:
        raise UsageError("trials --log needs --engine inproc (its analysis reads the coordinator's transitions; "
                         "the daemons log to their own files)")
    _distinct_outputs(args, "json", "log", "replay")
    lib, config, channel = _setting(args)
    messaging, coord = protocol_settings(args.protocol, args.deadlines)
    log_rows: list[dict[str, Any]] = []
    scene = _recorder("trials", "experiment 1: trials one after the other", lib, config, coord, args.robots) \
        if _scene_wanted(args) else None
    bar = TrialsProgress(args.n, wanted(args.progress))
    try:
        if args.engine == "zenoh":
            from lab.launch.processes import run_trials_zenoh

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
    _write_outputs(args, report.as_json(), log_rows, _scene_data(title, config, [scene]) if scene else None)
    if args.replay:
        _write_replay(args.replay, title, config, [scene])
    return 0


def cmd_game(args: argparse.Namespace) -> int:
    from casecoord.config.network import SPL, protocol_settings
    from lab.sim.game import MODE_LABELS, game_json, play, plot_game, print_game
    from lab.watch.progress import GameProgress, wanted

    _distinct_outputs(args, "json", "log", "replay", "plot")
    if args.goalkeeper is not None and args.goalkeeper not in {str(k) for k in range(1, args.robots + 1)}:
        raise UsageError(f"--goalkeeper {args.goalkeeper}: not one of the team's robots, 1 to {args.robots} "
                         f"(--robots {args.robots})")
    if args.opponents and args.engine == "zenoh":
        print("casecoord game: --opponents runs in the in-process engine (fieldsim's daemon plays the team's own "
              "lineup)", file=sys.stderr)
        return 2
    if args.gamecontroller and args.engine == "zenoh":
        print("casecoord game: --gamecontroller runs in the in-process engine; over the daemons, run `casecoord up "
              "--gamecontroller 127.0.0.1:3838` with `casecoord gc TIMELINE` (docs/gamecontroller.md)",
              file=sys.stderr)
        return 2
    lib, config, channel = _setting(args)
    modes = ["cbr", "implicit"] if args.mode == "both" else [args.mode]
    log_rows: list[dict[str, Any]] = []
    results = []
    messaging, coord = protocol_settings(args.protocol, args.deadlines)
    scenes = []
    for mode in modes:
        scene = _recorder(mode, MODE_LABELS[mode], lib, config, coord, args.robots) if _scene_wanted(args) else None
        if scene is not None:
            scenes.append(scene)
        bar = GameProgress(f"{mode} ({args.engine})", args.minutes, wanted(args.progress))
        try:
            if args.engine == "zenoh":
                from lab.launch.processes import play_zenoh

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
    setting = {"engine": args.engine, "protocol": args.protocol, "deadlines": coord.deadlines,
               "budget": args.budget, "paper_preset": args.paper, "gamecontroller": args.gamecontroller,
               "opponents": args.opponents, "robots": args.robots, "goalkeeper": args.goalkeeper,
               "library": {"digest": lib.digest, "cases": len(lib), "files": [str(f) for f in lib.files]}}
    title = f"game: {args.minutes:g} minutes, seed {args.seed} ({args.engine} engine)"
    data = _scene_data(title, config, scenes) if scenes else None
    if args.log and args.engine == "zenoh":  # what the lab saw on Zenoh (each daemon's messages are in its log)
        from lab.watch.scene import scene_rows

        log_rows = scene_rows(data, tag=True)
    _write_outputs(args, game_json(results, args.minutes, args.seed, setting), log_rows, data)
    if args.replay:
        _write_replay(args.replay, title, config, scenes)
    if args.plot:
        path = _written("--plot", args.plot, lambda: plot_game(results, args.plot, args.seed, args.engine, lib.digest))
        print(f"plot: {path}")
    return 0


def _recorder(name: str, label: str, lib: Library, config: Any, coord: Any, robots: int) -> Any:
    from lab.watch.scene import SceneRecorder

    return SceneRecorder(name, label, [(str(i), "own") for i in range(1, robots + 1)], lib, config, coord)


def _scene_data(title: str, config: Any, scenes: list[Any]) -> dict[str, Any]:
    from lab.watch.scene import scene_json

    return scene_json(title, config.field, [s.data() for s in scenes])


def _write_replay(path: Path, title: str, config: Any, scenes: list[Any]) -> None:
    from lab.watch.replay import write_replay

    data = _scene_data(title, config, scenes)
    written = _written("--replay", path, lambda: write_replay(data, path))
    from lab.watch.scene import size_text

    print(f"replay: {written} ({size_text(written.stat().st_size)}; open it in a browser)")


def cmd_scenarios(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from lab.sim.scenarios import SCENARIOS, plot, run_scenarios, table
    from lab.watch.progress import wanted

    _distinct_outputs(args, "json", "plot")
    lib, config = _load(args), _field_config(args)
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
        print(f"results: {_written('--json', args.json, lambda: _json_file(args.json, result))}")
    if args.plot:
        path = _written("--plot", args.plot, lambda: plot(result, args.plot))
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
        print(f"results: {_written('--json', args.json, lambda: _json_file(args.json, result))}")
    return 0


def cmd_router(args: argparse.Namespace) -> int:
    from lab.launch.processes import router

    if args.tls:
        missing = [n for n in ("ca.pem", "router.pem", "router.key", "acl.json5") if not (args.tls / n).is_file()]
        if missing:
            raise UsageError(f"--tls {args.tls}: no {', '.join(missing)} there; write them with "
                             f"`casecoord security init {args.tls}`")

    return router(tuple(args.listen or ["tcp/0.0.0.0:7447"]), Path(args.tls).resolve() if args.tls else None)


def cmd_security(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from casecoord.config.teamfile import TeamSection
    from lab.ops.security import Exists, init, written_by

    robots = list(args.robots)
    try:
        TeamSection(name=args.team, robots=tuple(robots), retriever=args.retriever or robots[0])
    except ValidationError as exc:
        raise UsageError("; ".join(e["msg"].removeprefix("Value error, ") for e in exc.errors())) from None
    try:
        certs = init(args.dir, args.team, robots, args.retriever, args.host, force=args.force)
    except Exists as exc:
        raise CliError(str(exc)) from None
    files = [p for p in written_by(args.dir, robots) if p.is_file()]
    names = [k for k in certs if k not in ("ca", "acl")]
    print(f"wrote {len(files)} files in {args.dir}/ for team {args.team}:")
    print("  ca.pem, ca.key         the team's certificate authority (keep ca.key off the robots)")
    print(f"  NAME.pem, NAME.key     a certificate and key for each of: {', '.join(names)}")
    print("  acl.json5              the router's access control: each daemon writes only under its own keys")
    print("use them in the team config (tls is relative to the config's folder, or absolute):")
    print(f'  [bus] tls = "{args.dir.resolve()}"')
    print('        connect = ["tls/<the router\'s host>:7447"]')
    print(f"and run the router with: casecoord router --listen tls/0.0.0.0:7447 --tls {args.dir}")
    return 0


def cmd_up(args: argparse.Namespace) -> int:
    from lab.launch.processes import up

    return up(args)


def cmd_status(args: argparse.Namespace) -> int:
    from lab.watch.status import status

    return status(args)


def cmd_view(args: argparse.Namespace) -> int:
    from lab.watch.view import view

    return view(args)


def cmd_dst(args: argparse.Namespace) -> int:
    from lab.verify.dst import describe, run_seed, run_seeds

    lib, config = _load(args), _field_config(args)
    if args.seed is not None:
        r = run_seed(args.seed, lib, config, args.seconds)
        print(describe(r))
        print(f"{r.sim_s:.1f} s simulated, {r.ended} of {r.executions} executions ended, takeovers "
              + (", ".join(f"{x:.2f} s" for x in r.takeovers) or "none")
              + f": {'no invariant broken' if r.ok else f'{len(r.violations)} violations'}")
        return 0 if r.ok else 1
    t0 = time.perf_counter()
    results = run_seeds(lib, config, first=args.first, count=args.seeds, budget_s=args.budget, seconds=args.seconds,
                        workers=args.workers)
    bad = [r for r in results if not r.ok]
    for r in bad[:5]:
        print(describe(r))
    print(f"{len(results)} seeds ({results[0].seed}-{results[-1].seed}) in {time.perf_counter() - t0:.1f} s: "
          f"{sum(r.executions for r in results)} executions, {sum(r.terms for r in results)} terms, "
          f"{len(bad)} broken" + (f"; replay one with `casecoord dst --seed {bad[0].seed}`" if bad else ""))
    return 1 if bad else 0


def cmd_gc(args: argparse.Namespace) -> int:
    from lab.launch.scripted_gc import main as gc_main

    return gc_main(args)


def cmd_accel(args: argparse.Namespace) -> int:
    from casecoord import accel

    if args.action == "build":
        return accel.build(args.force)
    fresh, why = accel.status()
    print(why)
    return 0 if fresh else 1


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


def _protocol_args(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument("--protocol", choices=["simple", "reliable"], default=default)
    p.add_argument("--deadlines", choices=["fixed", "progress"],
                   help="override the protocol's deadlines (simple: fixed, as the paper; reliable: progress, a "
                        "robot still getting closer to its goal carries on past its deadline, within a bound)")


def _experiment_args(p: argparse.ArgumentParser, protocol: str) -> None:
    """What both experiments take: the protocol, the seed, the channel, the outputs and the engine."""
    _protocol_args(p, protocol)
    p.add_argument("--seed", type=A.SEED, default=1)
    _channel_args(p)
    p.add_argument("--json", metavar="FILE", type=A.output_file(), help="write the results as JSON")
    p.add_argument("--log", metavar="FILE", type=A.output_file(),
                   help="write every message, transition, case execution and robot outcome (.mcap, or JSON lines "
                        "for any other name)")
    p.add_argument("--engine", choices=["inproc", "zenoh"], default="inproc",
                   help="inproc: one process, simulated time; zenoh: fieldsim, retrieverd and robotd as processes "
                        "over Zenoh, in lockstep")


def _channel_args(p: argparse.ArgumentParser) -> None:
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


# --- parser ---------------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = A.Parser(
        prog="casecoord", description="Case-based multi-robot coordination for robot soccer.",
        epilog="--config and --library may also follow the command. Exit status: 0 success, 1 bad input (a file, "
               "the library, the config, an unknown case id), 2 usage (an option or a value out of range, a missing "
               "file), 3 the Zenoh network could not be reached (up, router, intrude)",
    )
    parser.add_argument("--config", metavar="DIR", type=A.input_dir(),
                        help="configuration directory (default: $CASECOORD_CONFIG or ./config)")
    parser.add_argument("--library", metavar="PATH", action="append", type=A.input_path(),
                        help=f"case file or directory; repeatable (default: {DEFAULT_LIBRARY}/)")
    sub = parser.add_subparsers(dest="command", required=True)
    # the same two options after the command too (`casecoord game --library my-plays`), added to those before it
    config = A.Parser(add_help=False)
    config.add_argument("--config", metavar="DIR", type=A.input_dir(), dest="config_after",
                        help="configuration directory (also before the command)")
    library = A.Parser(add_help=False, parents=[config])
    library.add_argument("--library", metavar="PATH", action="append", type=A.input_path(), dest="library_after",
                         help=f"case file or directory; repeatable (also before the command; default: "
                              f"{DEFAULT_LIBRARY}/)")

    cases = sub.add_parser("cases", help="the case library")
    csub = cases.add_subparsers(dest="cases_command", required=True)
    p = csub.add_parser("validate", parents=[library],
                        help="check case files; every error as file:line:column: field: message")
    p.add_argument("paths", nargs="*", metavar="PATH", type=A.input_path(),
                   help="case files or directories (default: the library)")
    p.set_defaults(func=cmd_validate)
    p = csub.add_parser("list", parents=[library],
                        help="table of the cases")
    p.add_argument("--json", action="store_true", help="a JSON list of objects instead")
    p.set_defaults(func=cmd_list)
    p = csub.add_parser("schema", help="JSON Schema of the case file format (for editors)")
    p.set_defaults(func=cmd_schema)
    p = csub.add_parser("show", parents=[library],
                        help="one case as text (and optionally its picture)")
    p.add_argument("id")
    p.add_argument("--png", metavar="FILE", type=A.output_file(*IMAGE), help="also draw it to this PNG")
    p.add_argument("--yaml", action="store_true", help="also print it in the file format (normalised)")
    p.set_defaults(func=cmd_show)
    p = csub.add_parser("render", parents=[library],
                        help="one PNG per case")
    p.add_argument("ids", nargs="*", metavar="ID", help="case ids (default: all)")
    p.add_argument("--out", default="out/cases", metavar="DIR", type=A.output_dir(),
                   help="output directory (default: out/cases)")
    p.set_defaults(func=cmd_render)
    p = csub.add_parser("coverage", parents=[library],
                        help="per team size, the share of ball positions some case without opponents "
                        "covers, and the gaps")
    p.add_argument("--step", type=A.number("mm", 10.0, 1000.0), default=50.0, metavar="MM",
                   help="grid spacing of the ball positions (default 50 mm)")
    p.add_argument("--png", metavar="FILE", type=A.output_file(*IMAGE),
                   help="draw the covered area and the gaps per team size")
    p.add_argument("--json", action="store_true", help="also print the result as one JSON line, last")
    p.set_defaults(func=cmd_coverage)
    p = csub.add_parser("stats", help="per-case table of a game or trials log (.mcap or .jsonl): which plays fail "
                        "and why, the worst first")
    p.add_argument("log", metavar="LOG", type=A.input_file())
    p.add_argument("--json", action="store_true", help="also print the tables as one JSON line, last")
    p.set_defaults(func=cmd_stats)
    p = csub.add_parser("try", parents=[library],
                        help="play one case N times on the simulated field from its own problem situation "
                        "(experiment 1's noise): its success rate and why it fails")
    p.add_argument("id")
    p.add_argument("--n", type=A.integer("runs", 1, 10_000), default=50, help="number of runs (default 50)")
    p.add_argument("--seed", type=A.SEED, default=1)
    _protocol_args(p, "reliable")
    _channel_args(p)
    p.add_argument("--opponents", choices=["scripted", "still"], default="scripted",
                   help="the case's opponents defend (scripted, default) or stand where they are placed (still)")
    p.add_argument("--replay", metavar="FILE.html", type=A.output_file(".html", ".htm"),
                   help="write an HTML replay of the runs, one after the other")
    p.add_argument("--json", action="store_true", help="also print the report as one JSON line, last")
    p.set_defaults(func=cmd_try)

    p = sub.add_parser("retrieve", parents=[library],
                        help="rank the cases for a situation, with explanations")
    p.add_argument("--ball", nargs=2, type=A.COORDINATE, required=True, metavar=("X", "Y"),
                   help="the ball (mm, inside the field lines)")
    p.add_argument("--robot", action=A.Fields, slots=(A.ROBOT, A.COORDINATE, A.COORDINATE, A.DEGREES),
                   metavar=("ID", "X", "Y", "THETA"),
                   help="an available robot (mm, THETA in degrees); repeat for each, 1 to 7")
    p.add_argument("--opponent", nargs=2, type=A.COORDINATE, action="append", metavar=("X", "Y"),
                   help="an opponent (mm); repeatable")
    p.add_argument("--top", type=A.integer("candidates", 1, 10_000), default=5, metavar="K",
                   help="show the first K candidates (default 5)")
    p.add_argument("--why-not", metavar="ID", help="explain which filter rejected this case and by how much")
    p.add_argument("--cost", choices=["total", "max"], help="assignment cost (default from retrieval.toml)")
    p.add_argument("--max-cost", type=A.number("mm", 0.0, 1e6, lo_open=True), metavar="MM",
                   help="cost threshold (default from retrieval.toml)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_retrieve)

    p = sub.add_parser("sim", parents=[config],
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

    p = sub.add_parser("trials", parents=[library],
                        help="experiment 1: single case executions by two robots, classified")
    p.add_argument("--n", type=A.integer("trials", 1, 100_000), default=210,
                   help="number of trials (default 210, as the paper)")
    p.add_argument("--robots", type=A.integer("robots", 2, MAX_TEAM), default=2,
                   help=f"the team's size, 2 to {MAX_TEAM} (default 2, the paper's): two robots are placed for the "
                        "case, the others anywhere on the field, and retrieval picks the two that play it")
    _experiment_args(p, "simple")
    p.add_argument("--progress", action="store_true", help="show the progress bar even when not on a terminal")
    p.add_argument("--replay", metavar="FILE.html", type=A.output_file(".html", ".htm"),
                   help="write a self-contained HTML replay of the trials, one after the other")
    p.set_defaults(func=cmd_trials)

    p = sub.add_parser("game", parents=[library],
                        help="experiment 2: a game with cases and implicit behaviours, or implicit only")
    p.add_argument("--minutes", type=A.MINUTES, default=60.0, help="simulated minutes per mode (default 60)")
    p.add_argument("--mode", choices=["cbr", "implicit", "both"], default="both")
    _experiment_args(p, "reliable")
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

    p = sub.add_parser("scenarios", parents=[library],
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

    p = sub.add_parser("sweep", parents=[config],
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

    p = sub.add_parser("router", help="a Zenoh router for robots on several hosts")
    p.add_argument("--listen", action="append", metavar="ENDPOINT", type=A.LISTEN,
                   help="e.g. tcp/0.0.0.0:7447 (repeatable; default tcp/0.0.0.0:7447)")
    p.add_argument("--tls", metavar="DIR", type=A.input_dir(),
                   help="mutual TLS and access control from `casecoord security init DIR`")
    p.set_defaults(func=cmd_router)

    p = sub.add_parser("security", help="certificates and access control for a team over mutual TLS")
    ssub = p.add_subparsers(dest="action", required=True)
    s = ssub.add_parser("init", help="write a CA, a certificate per daemon and the router's access control")
    s.add_argument("dir", type=A.output_dir())
    s.add_argument("--team", default="blue", type=A.TEAM, help="the team's name (default blue)")
    s.add_argument("--robots", default=("1", "2"), type=A.ROBOTS, help="comma-separated robot ids (default 1,2)")
    s.add_argument("--retriever", type=A.ROBOT, help="the robot that runs the coordinator (default: the first)")
    s.add_argument("--host", action="append", type=A.HOST,
                   help="a name or address the router is reached at (repeatable)")
    s.add_argument("--force", action="store_true", help="replace the certificates of a folder that has them")
    s.set_defaults(func=cmd_security)

    p = sub.add_parser("intrude", help="the other team on our network: forgeries and replays (testing defences)")
    from lab.verify.intruder import add_arguments, run

    add_arguments(p)
    p.set_defaults(func=run)

    p = sub.add_parser("up", help="start fieldsim, retrieverd and the robots as processes, with a live status")
    p.add_argument("--config", default="config/team.toml", type=A.input_file(),
                   help="the team config (default config/team.toml)")
    pace = p.add_mutually_exclusive_group()
    pace.add_argument("--lockstep", action="store_true", help="as fast as the processes allow")
    pace.add_argument("--realtime", action="store_true", help="paced by the wall clock (default from the config)")
    p.add_argument("--speed", type=A.SPEED, help="real-time mode: sim seconds per wall second")
    p.add_argument("--minutes", type=A.MINUTES, help="stop after this many simulated minutes")
    p.add_argument("--no-router", action="store_true",
                   help="do not run a router here (the config connects to one elsewhere)")
    p.add_argument("--no-fieldsim", action="store_true", help="a real field: no simulator")
    p.add_argument("--logs", default="out/logs", type=A.output_dir(),
                   help="the daemons' log files (default out/logs)")
    p.add_argument("--gamecontroller", metavar="HOST:PORT", type=A.HOST_PORT,
                   help="the robots follow the SPL GameController's packets on HOST:PORT (e.g. 0.0.0.0:3838; with "
                        "`casecoord gc` on this host, 127.0.0.1:3838)")
    p.set_defaults(func=cmd_up)

    p = sub.add_parser("status", help="what a running team does: the GameController's state, each robot's state, "
                                      "penalty and case")
    p.add_argument("--config", default="config/team.toml", type=A.input_file(),
                   help="the team config (default config/team.toml)")
    p.add_argument("--wait", default=3.0, type=A.seconds(0.5, 60.0),
                   help="seconds to wait for the robots' answers (default 3)")
    p.add_argument("--json", action="store_true", help="also print the status as one JSON object, last")
    p.set_defaults(func=cmd_status)

    p = sub.add_parser("view", help="the team's game live in Foxglove (a Foxglove WebSocket server)")
    p.add_argument("--config", default="config/team.toml", type=A.input_file(),
                   help="the team config (default config/team.toml)")
    p.add_argument("--host", default="127.0.0.1", type=A.HOST, help="address to serve on (default 127.0.0.1)")
    p.add_argument("--port", default=8765, type=A.integer("a TCP port", 0, 65535), help="port (default 8765)")
    p.add_argument("--queue", default=256, type=A.integer("messages", 4, 100_000),
                   help="messages queued for each Foxglove client at most; a client that reads slower loses the "
                        "oldest (default 256)")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("dst", parents=[library],
                       help="deterministic simulation of the failover: seeded faults, the invariants checked "
                            "after every frame (docs/failover.md)")
    p.add_argument("--seed", type=A.SEED, help="replay this one seed, with its faults")
    p.add_argument("--seeds", type=A.integer("seeds", 1, 10**7), default=200,
                   help="seeds to run from --first (default 200; with --budget, at least these)")
    p.add_argument("--first", type=A.SEED, default=0, help="the first seed (default 0)")
    p.add_argument("--budget", type=A.seconds(0.0, 86400.0, lo_open=True), metavar="SECONDS",
                   help="run seeds for this long (wall time), at least --seeds of them")
    p.add_argument("--seconds", type=A.seconds(1.0, 600.0), default=8.0,
                   help="simulated seconds of faults per seed, before the quiet tail (default 8; the tests use "
                        "8, the replay hint of a failing test says which)")
    p.add_argument("--workers", type=A.integer("processes", 1, 64), default=1, help="processes (default 1)")
    p.set_defaults(func=cmd_dst)

    p = sub.add_parser("gc", help="a scripted SPL GameController: its packets to an address, following a timeline "
                                  "file, and the robots' return packets")
    p.add_argument("timeline", nargs="?", type=A.input_file(),
                   help="the timeline (TOML: teams, then events in time order)")
    p.add_argument("--referee", action="store_true",
                   help="instead of a timeline, follow fieldsim's referee over the team's keys: kick-offs after "
                        "goals, set plays after outs (docs/gamecontroller.md)")
    p.add_argument("--config", default="config/team.toml", type=A.input_file(),
                   help="with --referee: the team config (default config/team.toml)")
    p.add_argument("--to", type=A.HOST_PORT, default="127.0.0.1:3838",
                   help="where the packets go, HOST:PORT (default 127.0.0.1:3838; 255.255.255.255:3838 broadcasts)")
    p.add_argument("--returns", type=A.integer("a UDP port", 0, 65535), default=3939,
                   help="the UDP port the robots' return packets come to (default 3939; 0: do not listen)")
    p.add_argument("--bind", type=A.HOST, default="0.0.0.0", help="the address to listen on (default 0.0.0.0)")
    p.add_argument("--speed", type=A.SPEED, default=1.0, help="timeline seconds per wall second (default 1)")
    p.add_argument("--verbose", action="store_true", help="print every return packet, not only the first of each")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object, last")
    p.set_defaults(func=cmd_gc)

    p = sub.add_parser("accel", help="the lab's hot modules compiled with mypyc (build/accel): build them, or say "
                                     "whether they are in use")
    p.add_argument("action", choices=("build", "status"),
                   help="build: compile them unless build/accel matches their sources (exit 1 when it cannot, and "
                        "the pure Python modules run); status: whether they are in use and why (exit 1 when not)")
    p.add_argument("--force", action="store_true", help="build: compile even when the build is up to date")
    p.set_defaults(func=cmd_accel)

    p = sub.add_parser("analyze", help="recompute experiment 1's table from a trials log (.mcap or .jsonl)")
    p.add_argument("file", type=A.input_file())
    p.add_argument("--json", action="store_true", help="print the result as one JSON object instead")
    p.set_defaults(func=cmd_analyze)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """The command line. Run as the program (no ``argv``), a command that held a Zenoh session ends the process
    itself (:func:`casecoord.net.bus.leave_process`): Python's finalization can abort it then."""
    code = _run(argv)
    if argv is None and "casecoord.net.bus" in sys.modules:
        from casecoord.net.bus import exit_code

        return exit_code(code)
    return code


def _run(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except LibraryError as exc:
        print(exc.report(), file=sys.stderr)
        return 1
    except (CliError, ConfigError) as exc:
        print(f"casecoord: {exc}", file=sys.stderr)
        return 1
    except UsageError as exc:
        print(f"casecoord {args.command}: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
