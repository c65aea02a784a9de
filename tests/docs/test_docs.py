"""The commands in README.md and docs/ work as written, and print what the docs say they print.

Every ```sh block runs as a bash script, and every ```console block (or plain ``` block whose first line
starts with ``$ ``) runs its ``$ `` lines in one shell, in a fresh copy of the repository (the files git tracks,
plus the venv), one copy per page so that a tutorial's steps build on each other. A console block's other lines
are what the command printed: they must appear in that order (other lines may come between them, as a shown
"..." says; a line ending in " ..." is the beginning of one; times and speeds may differ). A block under
``<!-- check: parse -->`` (a long game, a benchmark, a deployment) is only parsed: each casecoord, robotd,
retrieverd or fieldsim command must be accepted by the real argument parser, and each make target must exist.
Nothing else is left out.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.support import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
BIN = Path(sys.executable).parent
TIMES = re.compile(r"\d+(\.\d+)?\s*(s|ms|µs)\b|\d+(\.\d+)?x real time|\d+(:\d\d)+")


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
    """None when the expected lines appear in ``actual`` in their order (other lines may come between: a shown
    "..." says so to the reader), a line that ends in " ..." matching any line it begins; else the first expected
    line that does not appear."""
    got = [TIMES.sub("T", x.rstrip()) for x in actual.splitlines()]
    k = 0
    for want in expected:
        if want.strip() == "...":
            continue
        w = TIMES.sub("T", want.rstrip())
        prefix = w.endswith(" ...")
        w = w.removesuffix(" ...")
        while k < len(got) and not (got[k].startswith(w) if prefix else got[k] == w):
            k += 1
        if k == len(got):
            return want
        k += 1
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
    from lab.cli.main import build_parser as casecoord_parser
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
            err = io.StringIO()
            try:
                with contextlib.redirect_stderr(err):
                    parsers[name]().parse_args(words[1:])
            except SystemExit as exc:
                # a file the block's earlier (unrun) steps would have written is fine; anything else is not
                if exc.code and not re.search(r": (no such file|no such folder)\b", err.getvalue()):
                    problems.append(f"{line}: refused by the parser: {err.getvalue().strip().splitlines()[-1]}")
    return problems


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    return {page: workspace(tmp_path_factory.mktemp(page.stem)) for page in PAGES}


BLOCK_TIMEOUT = 180  # s: a block that takes longer belongs under <!-- check: parse -->


def shell(script: str, here: Path) -> tuple[int, str]:
    """Run a bash script in its own process group, stdout and stderr together; whatever it left running (a
    background job) is stopped after it."""
    proc = subprocess.Popen(["bash", "-c", "exec 2>&1\n" + script], cwd=here, env=env(), text=True,
                            stdout=subprocess.PIPE, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=BLOCK_TIMEOUT)
        code = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        code = -1
        out += f"\n(still running after {BLOCK_TIMEOUT} s: killed)"
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGTERM)
    stragglers(here)
    return code, out


def stragglers(here: Path) -> None:
    """Stop what a block left running outside its process group (``casecoord up`` starts its daemons in
    sessions of their own): every process whose command line names the page's copy of the repository."""
    mark = str(here).encode()
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            with contextlib.suppress(OSError):
                if mark in (d / "cmdline").read_bytes():
                    os.kill(int(d.name), signal.SIGKILL)


def run_block(block: Block, here: Path) -> list[tuple[str, list[str], int, str]]:
    """Each command of the block, run one after the other in one shell (``$?`` and ``cd`` carry over): (command,
    expected lines, exit status, output with stderr)."""
    cmds = commands_of(block)
    if block.lang == "sh":
        code, out = shell("set -euo pipefail\n" + block.text, here)
        return [(block.text, [], code, out)]
    parts = ["__rc=0"]
    for i, (command, _) in enumerate(cmds):  # $? after a marker is the previous command's, as the reader expects
        parts += [f"printf '\\n@@cmd {i}@@\\n'", "(exit $__rc)", command, "__rc=$?",
                  f"printf '\\n@@rc {i} %d@@\\n' $__rc"]
    _, output = shell("\n".join(parts), here)
    out = []
    for i, (command, expected) in enumerate(cmds):
        m = re.search(rf"\n@@cmd {i}@@\n(.*?)\n?@@rc {i} (\d+)@@", output, re.S)
        out.append((command, expected, int(m[2]), m[1]) if m else (command, expected, -1, output[-1500:]))
    return out


def uses_fixed_ports(page: Path) -> bool:
    """A page whose commands start a team, a router or a GameController on the shipped configs' fixed ports
    (7447, 3838): it runs on the one worker of the tests that do (xdist_group), never beside another."""
    return any(re.search(r"\bcasecoord (up|router|gc)\b|^\s*(robotd|retrieverd|fieldsim)\b", b.text, re.M)
               for b in blocks(page) if not b.parse_only)


@pytest.mark.parametrize("page", [pytest.param(p, marks=pytest.mark.xdist_group("shipped-ports"))
                                  if uses_fixed_ports(p) else p for p in PAGES],
                         ids=lambda p: str(p.relative_to(ROOT)))
@pytest.mark.slow
def test_every_command_of_the_page_works_as_written(page, pages):
    here = pages[page]
    bad = []
    for block in blocks(page):
        where = f"{page.relative_to(ROOT)}:{block.line}"
        if block.parse_only:
            for command, _ in commands_of(block):
                bad += [f"{where}: {p}" for p in parse_check(command)]
            continue
        for command, expected, code, output in run_block(block, here):
            shown = output[-1500:]
            if code != 0 and not (expected and matches(expected, output) is None):
                bad.append(f"{where}: `{command[:200]}` exited {code}:\n{shown}")
            elif "Traceback" in output:
                bad.append(f"{where}: `{command[:200]}` printed a traceback:\n{shown}")
            elif expected and (missing := matches(expected, output)) is not None:
                bad.append(f"{where}: `{command[:200]}` did not print {missing!r}; it printed:\n{shown}")
    assert not bad, "\n\n".join(bad)


def test_the_checker_finds_wrong_output_and_unknown_options():
    assert matches(["a", "...", "c"], "a\nb\nc\n") is None
    assert matches(["c", "a"], "a\nb\nc\n") == "a"
    assert matches(["a", "b and ..."], "a\nb and more\n") is None and matches(["b and ..."], "b\n") == "b and ..."
    assert matches(["done in 1.5 s (30x real time)"], "done in 2.25 s (41x real time)") is None
    assert parse_check("casecoord game --minutes 60 --mode both") == []
    assert parse_check("casecoord game --minuts 60") and parse_check("make no-such-target")
