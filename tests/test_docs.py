"""The commands in README.md and docs/ work as written, and print what the docs say they print.

Every ```sh block runs as a bash script, and every ```console block (or plain ``` block whose first line
starts with ``$ ``) runs its ``$ `` lines, in a fresh copy of
the repository (the files git tracks, plus the venv), one copy per page so that a tutorial's steps build on each
other. A console block's other lines are what the command printed: they must appear in that order ("..." skips
any lines; times and speeds may differ). A block under ``<!-- check: parse -->`` (a long game, a benchmark, a
deployment) is only parsed: each casecoord, robotd, retrieverd or fieldsim command must be accepted by the real
argument parser, and each make target must exist. Nothing else is left out.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from .conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
BIN = Path(sys.executable).parent
TIMES = re.compile(r"\d+(\.\d+)?\s*(s|ms|µs)\b|\d+(\.\d+)?x real time|\d+:\d\d(<\d+:\d\d)?")


@dataclass
class Block:
    page: Path
    line: int
    lang: str
    text: str
    parse_only: bool


def blocks(page: Path) -> list[Block]:
    out, lines = [], page.read_text().splitlines()
    i = 0
    while i < len(lines):
        m = re.match(r"^\s*```(\w*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        start = i
        i += 1
        body = []
        while i < len(lines) and not re.match(r"^\s*```\s*$", lines[i]):
            body.append(lines[i])
            i += 1
        i += 1
        indent = len(lines[start]) - len(lines[start].lstrip())
        text = "\n".join(b[indent:] for b in body)
        lang = m[1] or ("console" if text.lstrip().startswith("$ ") else "")
        if lang not in ("sh", "console"):
            continue
        before = [x.strip() for x in lines[max(0, start - 3):start] if x.strip()]
        out.append(Block(page, start + 1, lang, text, bool(before) and before[-1] == "<!-- check: parse -->"))
    return out


def workspace(tmp: Path) -> Path:
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for rel in filter(None, files.decode().split("\0")):
        src = ROOT / rel
        if src.is_file():
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, tmp / rel)
    (tmp / ".venv").symlink_to(ROOT / ".venv") if (ROOT / ".venv").exists() else None
    return tmp


def env() -> dict[str, str]:
    e = {k: v for k, v in os.environ.items() if k != "CASECOORD_CONFIG"}
    e["PATH"] = f"{BIN}{os.pathsep}{e.get('PATH', '')}"
    return e


def matches(expected: list[str], actual: str) -> str | None:
    """None when the expected lines appear in order in ``actual``; else the first one that does not."""
    got = [TIMES.sub("T", x.rstrip()) for x in actual.splitlines()]
    k, skip = 0, False
    for want in expected:
        if want.strip() == "...":
            skip = True
            continue
        w = TIMES.sub("T", want.rstrip())
        while k < len(got) and got[k] != w:
            if not skip:
                return want
            k += 1
        if k == len(got):
            return want
        k += 1
        skip = False
    return None


def commands_of(block: Block) -> list[tuple[str, list[str]]]:
    """(command, expected output lines) of a block."""
    if block.lang == "sh":
        return [(block.text, [])]
    out: list[tuple[str, list[str]]] = []
    for line in block.text.splitlines():
        if line.startswith("$ "):
            out.append((line[2:], []))
        elif out:
            out[-1][1].append(line)
    return out


def parse_check(command: str) -> list[str]:
    """Problems of a parse-only command: unknown options or values the real parsers refuse."""
    from fieldsim.daemon import build_parser as fieldsim_parser
    from lab.cli import build_parser as casecoord_parser
    from retrieverd.daemon import build_parser as retrieverd_parser
    from robotd.daemon import build_parser as robotd_parser

    parsers = {"casecoord": casecoord_parser, "robotd": robotd_parser, "retrieverd": retrieverd_parser,
               "fieldsim": fieldsim_parser}
    targets = set(re.findall(r"^([a-z][\w-]*):", (ROOT / "Makefile").read_text(), re.M))
    problems = []
    for raw in command.replace("\\\n", " ").splitlines():
        line = raw.split(" #")[0].strip()
        if not line or line.startswith("#"):
            continue
        words = shlex.split(line)
        name = Path(words[0]).name
        if name == "make":
            problems += [f"make {t}: no such target" for t in words[1:] if "=" not in t and t not in targets]
        elif name in parsers:
            try:
                parsers[name]().parse_args(words[1:])
            except SystemExit as exc:
                if exc.code:
                    problems.append(f"{line}: refused by the parser")
    return problems


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    return {page: workspace(tmp_path_factory.mktemp(page.stem)) for page in PAGES}


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_command_of_the_page_works_as_written(page, pages, capsys):
    here = pages[page]
    bad = []
    for block in blocks(page):
        where = f"{page.relative_to(ROOT)}:{block.line}"
        for command, expected in commands_of(block):
            if block.parse_only:
                bad += [f"{where}: {p}" for p in parse_check(command)]
                continue
            with capsys.disabled():
                proc = subprocess.run(["bash", "-euo", "pipefail", "-c", command], cwd=here, env=env(),
                                      capture_output=True, text=True, timeout=300)
            shown = (proc.stdout + proc.stderr)[-1500:]
            if proc.returncode != 0 and not (expected and matches(expected, proc.stdout + proc.stderr) is None):
                bad.append(f"{where}: `{command[:200]}` exited {proc.returncode}:\n{shown}")
            elif "Traceback" in proc.stderr:
                bad.append(f"{where}: `{command[:200]}` printed a traceback:\n{shown}")
            elif expected and (missing := matches(expected, proc.stdout + proc.stderr)) is not None:
                bad.append(f"{where}: `{command[:200]}` did not print {missing!r}; it printed:\n{shown}")
    assert not bad, "\n\n".join(bad)


def test_the_checker_finds_wrong_output_and_unknown_options():
    assert matches(["a", "...", "c"], "a\nb\nc\n") is None
    assert matches(["a", "c"], "a\nb\nc\n") == "c"
    assert matches(["done in 1.5 s (30x real time)"], "done in 2.25 s (41x real time)") is None
    assert parse_check("casecoord game --minutes 60 --mode both") == []
    assert parse_check("casecoord game --minuts 60") and parse_check("make no-such-target")
