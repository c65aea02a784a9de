"""The documentation under docs/ stays true to the code: the option lists of docs/cli.md are the parsers' own
``--help``, every relative link and anchor resolves, nothing in the repository refers to a document outside
it, and the README counts the shipped plays right."""

from __future__ import annotations

import importlib
import importlib.util
import re
import unicodedata
from pathlib import Path

import pytest

from lab.cli.main import build_parser
from tests.support import ROOT

DOCS = ROOT / "docs"
HELP_BLOCK = re.compile(r"```\n\$ ((?:casecoord|robotd|retrieverd|fieldsim)(?: [a-z]+)*) --help\n(.*?)\n```", re.S)
LINK = re.compile(r"\]\(([^)\s]+)\)")
DAEMONS = {"robotd": "robotd.daemon", "retrieverd": "retrieverd.daemon", "fieldsim": "fieldsim.daemon"}


def help_text(command: str, capsys: pytest.CaptureFixture[str]) -> str:
    words = command.split()
    if words[0] in DAEMONS:
        parser = importlib.import_module(DAEMONS[words[0]]).build_parser()
        argv = ["--help"]
    else:
        parser, argv = build_parser(), [*words[1:], "--help"]
    with pytest.raises(SystemExit) as exit_:
        parser.parse_args(argv)
    assert exit_.value.code == 0
    return capsys.readouterr().out.rstrip()


def test_the_option_lists_of_cli_md_are_the_parsers_help(monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("COLUMNS", "80")  # argparse wraps to the terminal's width; the page holds 80 columns
    blocks = HELP_BLOCK.findall((DOCS / "cli.md").read_text())
    shown = {command for command, _ in blocks}
    for daemon in DAEMONS:
        assert daemon in shown, f"docs/cli.md has no `{daemon} --help`"
    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices  # every casecoord command is on the page
    for name, sub in commands.items():
        assert f"casecoord {name}" in shown, f"docs/cli.md has no `casecoord {name} --help`"
        if sub._subparsers is not None:
            for inner in sub._subparsers._group_actions[0].choices:
                assert f"casecoord {name} {inner}" in shown, f"docs/cli.md has no `casecoord {name} {inner} --help`"
    for command, text in blocks:
        assert text == help_text(command, capsys), f"docs/cli.md: `{command} --help` differs from the parser's"


def anchors(page: Path) -> set[str]:
    """GitHub's anchors of a Markdown page's headings."""
    seen: dict[str, int] = {}
    out = set()
    in_code = False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            in_code = not in_code
        m = re.match(r"#{1,6} (.*)", line)
        if in_code or not m:
            continue
        text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", m.group(1)).strip().lower()
        slug = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN").replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def test_every_relative_link_of_the_docs_resolves() -> None:
    pages = sorted(DOCS.rglob("*.md"))
    assert len(pages) >= 10
    for page in pages:
        for target in LINK.findall(page.read_text()):
            if re.match(r"[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            assert dest.exists(), f"{page.relative_to(ROOT)}: link to {target}: no such file"
            if anchor and dest.suffix == ".md":
                assert anchor in anchors(dest), f"{page.relative_to(ROOT)}: link to {target}: no such heading"


def test_the_docs_index_lists_every_page() -> None:
    index = (DOCS / "README.md").read_text()
    for page in sorted(DOCS.glob("*.md")):
        if page.name != "README.md":
            assert f"]({page.name})" in index, f"docs/README.md does not list {page.name}"


TEXT = {".py", ".md", ".toml", ".yaml", ".yml", ".service", ".json5", ".txt", ".lock", ".html", ".cfg", ".sh"}
OUTSIDE = ("SPEC " + "§", "SPEC" + ".md", "../" + "shared", "design " + "card", "/work/" + "shared")


def test_nothing_in_the_repository_refers_to_documents_outside_it() -> None:
    skip = {"out", "node_modules", "__pycache__"}
    found = []
    for path in ROOT.rglob("*"):
        parts = path.relative_to(ROOT).parts
        if any(p.startswith(".") or p in skip or p.endswith(".egg-info") for p in parts[:-1]):
            continue
        if not path.is_file() or (path.suffix not in TEXT and path.name not in ("Makefile", "Dockerfile", "LICENSE")):
            continue
        text = path.read_text(errors="replace")
        found += [f"{path.relative_to(ROOT)}: {word!r}" for word in OUTSIDE if word in text]
    assert not found, "references to documents outside the repository:\n" + "\n".join(found)


def rewrite_cli_md() -> None:
    """Put the parsers' current ``--help`` into docs/cli.md's help blocks (after an option changed)."""
    import contextlib
    import io
    import os

    os.environ["COLUMNS"] = "80"
    page = DOCS / "cli.md"

    def current(m: re.Match[str]) -> str:
        words = m.group(1).split()
        if words[0] in DAEMONS:
            parser, argv = importlib.import_module(DAEMONS[words[0]]).build_parser(), ["--help"]
        else:
            parser, argv = build_parser(), [*words[1:], "--help"]
        out = io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):
            parser.parse_args(argv)
        return f"```\n$ {m.group(1)} --help\n{out.getvalue().rstrip()}\n```"

    page.write_text(HELP_BLOCK.sub(current, page.read_text()))


def test_the_readme_counts_the_shipped_plays(shipped) -> None:
    """The README's caption says how many plays ship: the cases defined under cases/ (mirrored twins aside)."""
    said = re.search(r"One of the (\d+) shipped plays", (ROOT / "README.md").read_text(encoding="utf-8"))
    assert said, "the README's picture caption no longer counts the shipped plays"
    assert int(said.group(1)) == sum(not e.mirrored for e in shipped.entries)


def test_the_package_map_is_drawn_from_the_packages_imports(tmp_path) -> None:
    """docs/images/packages.png is what `python -m lab.watch.packagemap` draws from the imports today (redraw it
    when a package or an import between packages changes)."""
    from lab.watch.packagemap import draw, edges, layers

    rows = layers()
    assert rows[0] == ["casecoord.config"] and rows[-1] == ["lab.cli"] and ["robotd", "retrieverd", "fieldsim"] in rows
    found = edges({p for row in rows for p in row})
    assert ("lab.sim", "robotd") in found and ("casecoord.domain", "casecoord.net") not in found
    assert draw(tmp_path / "p.png").read_bytes() == (ROOT / "docs" / "images" / "packages.png").read_bytes()


if __name__ == "__main__":  # python -m tests.docs.test_docs_pages
    rewrite_cli_md()


PACKAGES = ("casecoord", "robotd", "retrieverd", "fieldsim", "lab", "bench")
CODE_NAME = re.compile(r"`((?:" + "|".join(PACKAGES) + r")(?:\.[A-Za-z_][A-Za-z0-9_]*)+)")


def resolves(dotted: str) -> bool:
    """A dotted name is a module, or an attribute chain starting at the longest module prefix."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            found: object = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attribute in parts[cut:]:
            if not hasattr(found, attribute):
                return False
            found = getattr(found, attribute)
        return True
    return False


RUN_MODULE = re.compile(r"python3? -m ([A-Za-z_][\w.]*)")
RUN_SCRIPT = re.compile(r"python3? ((?:bench|lab|tests)/\S+\.py)")


def test_every_module_and_name_the_docs_cite_exists() -> None:
    """Each `casecoord.x.y` the pages name is there, each `python -m x.y` they run is a module, and no page runs a
    file of a package as a script (its folder would shadow the packages: bench/fieldsim.py hides fieldsim)."""
    pages = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]
    wrong = []
    for page in pages:
        for number, line in enumerate(page.read_text().splitlines(), 1):
            for module in RUN_MODULE.findall(line):
                placeholder = module.rsplit(".", 1)[-1].isupper()  # bench.NAME
                if not placeholder and module not in ("pip", "venv", "pytest") and \
                        importlib.util.find_spec(module.rstrip(".")) is None:
                    wrong.append(f"{page.relative_to(ROOT)}:{number}: `python -m {module}`: no such module")
            for script in RUN_SCRIPT.findall(line):
                wrong.append(f"{page.relative_to(ROOT)}:{number}: `python {script}`: run it as `python -m`")
            for dotted in CODE_NAME.findall(line):
                if dotted.endswith((".md", ".py", ".toml", ".yaml", ".service", ".pem")) or "/" in dotted:
                    continue
                if not resolves(dotted.rstrip(".")):
                    wrong.append(f"{page.relative_to(ROOT)}:{number}: `{dotted}`")
    assert not wrong, "the docs cite names the code does not have:\n" + "\n".join(wrong)
