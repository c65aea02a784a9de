"""Every option of every subcommand of every console script, given hostile values: NaN, infinities, negatives,
huge numbers, empty strings, words for numbers, missing, misplaced, unreadable and garbage files. Each must end in
exit 1 (bad input) or 2 (usage) with a message, never a traceback. The values are generated from the parsers
themselves, so a new option is covered without touching this file, and a numeric option that does not use the
validation layer (:mod:`casecoord.config.args`) fails here."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import io
import itertools
import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

import lab.cli.main as cli
from casecoord.config import args as A
from casecoord.net import node as casecoord_daemon
from fieldsim import daemon as fieldsim_daemon
from retrieverd import daemon as retrieverd_daemon
from robotd import daemon as robotd_daemon
from tests.support import CONFIG, ROOT

NUMBERS = ["nan", "NaN", "inf", "-inf", "-1", "-1e308", "1e308", "1e400", "0", "", "abc", "1.5", "1,5", "0x10"]
WORDS = ["", "\x00", "-1", "nan", "x" * 5000, "../../..", "é漢"]


class Started(Exception):
    """A command got past its checks and tried to start its daemons or network: the hostile value was taken."""


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("hostile")
    garbage = d / "garbage.bin"
    garbage.write_bytes(bytes(range(256)) * 4)
    empty = d / "empty.yaml"
    empty.write_text("")
    locked = d / "locked.toml"  # unreadable, but for root: then its content is garbage
    locked.write_bytes(b"\x00\xff[team\n")
    locked.chmod(0)
    a_file = d / "a-file"
    a_file.write_text("x")
    bad_config = d / "bad-config"
    bad_config.mkdir()
    (bad_config / "field.toml").write_bytes(b"\xff\xfe[field]\nlength = nan\n")
    inf_config = d / "inf-config"
    inf_config.mkdir()
    (inf_config / "field.toml").write_text("[field]\nlength = inf\n")
    fifo = d / "fifo"
    os.mkfifo(fifo)
    return {"dir": d, "garbage": garbage, "empty": empty, "locked": locked, "missing": d / "missing" / "x",
            "file": a_file, "under_file": a_file / "x.json", "bad_config": bad_config, "inf_config": inf_config,
            "fifo": fifo}


def path_values(kind: str, f: dict[str, Path]) -> list[str]:
    common = ["", str(f["missing"]) if kind.startswith("input") else str(f["under_file"])]
    if kind == "input_file":
        return [*common, str(f["dir"]), str(f["fifo"]), str(f["garbage"]), str(f["locked"])]
    if kind == "input_dir":
        return [*common, str(f["file"]), str(f["bad_config"]), str(f["inf_config"])]
    if kind == "input":
        return [*common, str(f["fifo"]), str(f["garbage"]), str(f["locked"])]
    if kind == "output_file":
        return [*common, str(f["dir"])]
    return [*common, str(f["file"])]  # output_dir


def hostile(kind: object, f: dict[str, Path]) -> list[str]:
    """Values an option of this type must refuse."""
    if isinstance(kind, A.Word):
        return [w for w in WORDS if not kind.admits(w)]
    if isinstance(kind, A.Words):
        return [*(w for w in WORDS if not kind.item.admits(w)), "1,1", ",", "1," * 40]
    if isinstance(kind, A.Number):
        out = []
        for v in NUMBERS:
            try:
                ok = kind.admits(float(v))
            except ValueError:
                ok = False
            if not ok or (kind.integer and not v.lstrip("-").isdigit()):
                out.append(v)
        return out
    if isinstance(kind, A.PathArg):
        return path_values(kind.kind, f)
    assert kind is None, f"a {kind} option outside the validation layer (casecoord.config.args)"
    return WORDS


def slots(action: argparse.Action) -> list[tuple[object, list[str]]]:
    """Each value the option takes: its type and its hostile values."""
    if action.choices is not None:
        return [(None, ["", "bogus", "-1", "nan"])]
    kinds = getattr(action, "slots", None) or [action.type] * (action.nargs if isinstance(action.nargs, int) else 1)
    return [(k, hostile(k, FILES)) for k in kinds]


# valid values for what a command requires, and for the other slots of a multi-value option, so that the hostile
# value is what gets judged
VALID = {"ball": ["0", "0"], "robot": ["1", "0", "0", "0"], "id": ["att-centre-shot-follow-up"],
         "config": [str(CONFIG / "team.toml")], "opponent": ["0", "0"], "burst": ["0.1", "0.1", "0.1"],
         "timeline": [str(CONFIG / "gamecontroller" / "kickoff.toml")]}
# what keeps a command that wrongly accepted a value short
SHORT = {("game",): ["--minutes", "0.02", "--mode", "cbr"], ("sim",): ["--minutes", "0.02"], ("trials",): ["--n", "1"],
         ("dst",): ["--seeds", "1", "--seconds", "1"], ("scenarios",): ["--n", "1", "--mode", "cbr"]}


def argv_for(path: tuple[str, ...], parser: argparse.ArgumentParser, tmp: Path) -> Iterator[tuple[list[str], str]]:
    """(argv, what) with one hostile value, the rest valid."""
    acts = [a for a in parser._actions if not isinstance(a, argparse._HelpAction | argparse._SubParsersAction)]

    def required(skip: argparse.Action | None) -> list[str]:
        out: list[str] = []
        for a in acts:
            if a is skip:
                continue
            if a.option_strings and a.required:
                out += [a.option_strings[0], *VALID[a.dest]]
            elif not a.option_strings and a.nargs in (None, "+", 1):
                fresh = tmp / f"sec{next(FRESH)}"  # a new folder each time: security init refuses to overwrite
                out += VALID.get(a.dest, [str(fresh)] if a.dest == "dir" else VALID[a.dest])
        return out

    for a in acts:
        if a.nargs == 0 or isinstance(a, argparse._StoreConstAction | argparse._StoreTrueAction):
            continue
        kinds = slots(a)
        for slot, (_, values) in enumerate(kinds):
            for v in values:
                vals = list(VALID.get(a.dest, ["1"] * len(kinds)))
                vals[slot] = v
                given = [a.option_strings[0], *vals] if a.option_strings else vals
                yield [*path, *SHORT.get(path, []), *required(a), *given], f"{a.dest}={vals}"


FILES: dict[str, Path] = {}
FRESH = itertools.count()


def run_main(main: Callable[[list[str]], int], argv: list[str]) -> tuple[int | str, str]:
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code: int | str = main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 2 if exc.code else 0
    except Started:
        code = "started"
    except Exception as exc:  # what a user would have seen as a traceback
        code = f"traceback {type(exc).__name__}: {exc}"[:300]
    return code, err.getvalue()


SCRIPTS = {
    "casecoord": (cli.build_parser, cli.main),
    "robotd": (robotd_daemon.build_parser, robotd_daemon.main),
    "retrieverd": (retrieverd_daemon.build_parser, retrieverd_daemon.main),
    "fieldsim": (fieldsim_daemon.build_parser, fieldsim_daemon.main),
}


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_hostile_arguments_end_in_exit_1_or_2_never_a_traceback(script, files, tmp_path, monkeypatch):
    FILES.update(files)
    monkeypatch.chdir(ROOT)
    monkeypatch.delenv("CASECOORD_CONFIG", raising=False)

    def started(*args, **kwargs):
        for a in args:
            if asyncio.iscoroutine(a):
                a.close()
        raise Started

    for module in (robotd_daemon, retrieverd_daemon, fieldsim_daemon, casecoord_daemon):
        monkeypatch.setattr(module, "run", started)
        monkeypatch.setattr(module, "quit_on_signals", lambda: None)  # signal handlers and stack dumps
    monkeypatch.setattr(asyncio, "run", started)
    build, main = SCRIPTS[script]
    bad, runs = [], 0
    for path, parser in cli.command_parsers(build()):
        for argv, what in argv_for(path, parser, tmp_path):
            code, err = run_main(main, argv)
            runs += 1
            if code not in (1, 2) or "Traceback" in err or not err.strip():
                shown = " ".join(repr(a if len(a) < 80 else a[:40] + "...") for a in argv)
                bad.append(f"{script} {shown} [{what[:120]}]: exit {code}; {err.strip()[-300:]!r}")
    assert runs > 10
    assert not bad, f"{len(bad)} of {runs} hostile runs were taken or crashed:\n" + "\n".join(bad[:40])


@pytest.mark.parametrize("argv", [
    ["casecoord", "game", "--minutes", "nan"],
    ["casecoord", "retrieve", "--ball", "-1e3", "0", "--robot", "1", "-inf", "0", "0"],
    ["robotd", "--config", "/no/such/team.toml", "--robot", "1"],
    ["retrieverd", "--config", str(CONFIG)],
    ["fieldsim", "--minutes", "-1"],
])
def test_the_console_scripts_themselves(argv):
    """The installed entry points, as a user types them: exit 2, one message, no traceback."""
    exe = Path(sys.executable).parent / argv[0]
    proc = subprocess.run([str(exe), *argv[1:]], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "error" in proc.stderr.lower()


def test_negative_numbers_in_exponent_form_are_values():
    code, err = run_main(cli.main, ["retrieve", "--ball", "-1e3", "0", "--robot", "1", "-1.2e3", "0", "0", "--top",
                                    "1", "--json"])
    assert code == 0, err
