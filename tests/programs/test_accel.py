"""The compiled hot modules (casecoord.accel): used only while they match their sources, and the same games as the
pure Python ones."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig

import pytest

from casecoord import accel
from tests.support import ROOT

GAMES = """
import hashlib, json, sys
from casecoord import accel
accel.enable()
from casecoord.cases.library import load_library
from casecoord.config.field import FieldConfig
from lab.sim.game import play
import robotd.core
lib = load_library("cases")
out = {"active": accel.active(), "core": robotd.core.__file__}
for name, kw in (("7 robots, a goalkeeper", dict(robots=7, goalkeeper="5")),
                 ("4 robots, 3 opponents, a GameController", dict(robots=4, opponents=3, gamecontroller=True)),
                 ("2 robots, implicit", dict(mode="implicit"))):
    r, eng = play(lib, FieldConfig(), kw.pop("mode", "cbr"), 1.5, 3, **kw)
    h = hashlib.sha256()
    for e in eng.events:
        h.update(repr(e).encode())
    for tr in eng.transitions():
        h.update(repr(tr).encode())
    w = eng.sim.world
    h.update(repr((eng.traffic, w.x, w.y, w.th, w.bx, w.by)).encode())
    out[name] = [h.hexdigest(), len(eng.events), r.cases["started"]]
print(json.dumps(out))
"""


def _games(pure: bool) -> dict:
    env = {**os.environ, accel.PURE_ENV: "1" if pure else ""}
    run = subprocess.run([sys.executable, "-c", GAMES], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_compiled_modules_play_the_same_games_as_pure_python() -> None:
    fresh, why = accel._check()
    compiler = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if not fresh and shutil.which(compiler) is None:
        pytest.skip(f"no C compiler ({compiler}): the pure modules run")
    assert fresh, f"make accel did not build the hot modules, though {compiler} is here: {why}"
    compiled, pure = _games(pure=False), _games(pure=True)
    assert compiled.pop("active") is True and compiled.pop("core").endswith(".so")
    assert pure.pop("active") is False and pure.pop("core").endswith("core.py")
    assert compiled == pure
    assert all(n_events >= 30 for _, n_events, _ in compiled.values())  # kicks, outs, grabs: games, not standing
    assert compiled["7 robots, a goalkeeper"][2] > 0 and compiled["4 robots, 3 opponents, a GameController"][2] > 0


@pytest.fixture
def fake_build(tmp_path, monkeypatch):
    """A repository of stand-in sources with a build of them that matches."""
    suffix = accel._ext_suffix()
    out = tmp_path / "build" / "accel"
    digests = {}
    for module in accel.MODULES:
        rel = module.replace(".", "/")
        src = tmp_path / f"{rel}.py"
        src.parent.mkdir(parents=True, exist_ok=True)
        src.write_text(f"# {module}\n")
        digests[module] = accel._digest(src)
        so = out / "pkgs" / f"{rel}{suffix}"
        so.parent.mkdir(parents=True, exist_ok=True)
        so.write_bytes(b"")
    (out / "manifest.json").write_text(json.dumps({"ext_suffix": suffix, "mypy": "x", "modules": digests}))
    monkeypatch.setattr(accel, "ROOT", tmp_path)
    monkeypatch.setattr(accel, "OUT", out)
    monkeypatch.setattr(accel, "MANIFEST", out / "manifest.json")
    monkeypatch.delenv(accel.PURE_ENV, raising=False)
    return tmp_path


def test_a_matching_build_is_used(fake_build) -> None:
    fresh, why = accel._check()
    assert fresh and why.startswith(f"compiled ({len(accel.MODULES)} modules")


def test_an_edited_source_makes_every_module_pure_python(fake_build) -> None:
    (fake_build / "robotd" / "core.py").write_text("# edited\n")
    fresh, why = accel._check()
    assert not fresh and "robotd/core.py changed since the build" in why


def test_a_build_for_another_python_or_a_missing_module_is_not_used(fake_build) -> None:
    manifest = json.loads(accel.MANIFEST.read_text())
    accel.MANIFEST.write_text(json.dumps({**manifest, "ext_suffix": ".cpython-39-x86_64-linux-gnu.so"}))
    fresh, why = accel._check()
    assert not fresh and "built for another Python" in why
    accel.MANIFEST.write_text(json.dumps(manifest))
    (accel.OUT / "pkgs" / f"lab/sim/engine{accel._ext_suffix()}").unlink()
    fresh, why = accel._check()
    assert not fresh and "the build has no lab.sim.engine" in why


def test_a_build_of_other_modules_is_not_used(fake_build) -> None:
    """Modules compiled together call each other natively: a build with one more (or one fewer) is stale."""
    manifest = json.loads(accel.MANIFEST.read_text())
    accel.MANIFEST.write_text(json.dumps({**manifest, "modules": {**manifest["modules"], "fieldsim.daemon": "0"}}))
    assert accel._check() == (False, "built from another list of modules (make accel): pure Python")


def test_no_build_a_corrupt_manifest_or_the_environment_means_pure_python(fake_build, monkeypatch) -> None:
    for bad in ("{not json", "[]", '{"modules": [], "ext_suffix": ".so"}', '{"modules": {}}'):
        accel.MANIFEST.write_text(bad)
        assert accel._check() == (False, f"{accel.MANIFEST} is unreadable (make accel builds it again): pure Python")
    accel.MANIFEST.unlink()
    assert accel._check() == (False, "not built (make accel): pure Python")
    monkeypatch.setenv(accel.PURE_ENV, "1")
    assert accel._check() == (False, f"{accel.PURE_ENV} is set: pure Python")


def test_enable_finds_the_compiled_modules_only_when_they_are_used(fake_build, monkeypatch) -> None:
    monkeypatch.setattr(sys, "path", list(sys.path))
    monkeypatch.setattr(sys, "meta_path", [f for f in sys.meta_path if not isinstance(f, accel._Finder)])
    monkeypatch.setattr(accel, "_finder", None)
    monkeypatch.setattr(accel, "_state", (False, "not built"))
    assert accel.enable() is False and not accel.active()
    assert not any(isinstance(f, accel._Finder) for f in sys.meta_path)
    monkeypatch.setattr(accel, "_state", (True, "compiled"))
    assert accel.enable() is True and accel.active() and isinstance(sys.meta_path[0], accel._Finder)
    assert accel.enable() is True and sum(isinstance(f, accel._Finder) for f in sys.meta_path) == 1  # once
    assert str(accel.OUT / "lib") in sys.path
    spec = sys.meta_path[0].find_spec("robotd.core")
    assert spec is not None and spec.origin == str(accel.OUT / "pkgs" / f"robotd/core{accel._ext_suffix()}")
    assert sys.meta_path[0].find_spec("casecoord.cases.model") is None  # not compiled: the usual finders


def test_importing_every_module_changes_nothing_but_names() -> None:
    """``import casecoord`` and any of its modules (and the daemons' and the lab's) define names: no finder, no
    module marked absent, no path added. Only a program's own first lines do that (robotd/__main__.py)."""
    script = """
import importlib, json, pkgutil, sys
before = (list(sys.meta_path), list(sys.path), {m for m, v in sys.modules.items() if v is None})
for pkg in ("casecoord", "robotd", "retrieverd", "fieldsim", "lab"):
    for info in pkgutil.walk_packages(importlib.import_module(pkg).__path__, pkg + "."):
        if not info.name.endswith("__main__"):
            importlib.import_module(info.name)
after = (list(sys.meta_path), list(sys.path), {m for m, v in sys.modules.items() if v is None})
print(json.dumps({"meta_path": before[0] == after[0], "path": before[1] == after[1],
                  "absent": sorted(after[2] - before[2]), "ssl": sys.modules.get("ssl") is not None}))
"""
    run = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    got = json.loads(run.stdout.strip().splitlines()[-1])
    assert got == {"meta_path": True, "path": True, "absent": [], "ssl": True}


def test_status_command_says_whether_and_why() -> None:
    env = {**os.environ, accel.PURE_ENV: "1"}
    run = subprocess.run([sys.executable, "-m", "lab.cli", "accel", "status"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=60)
    lines = run.stdout.strip().splitlines()
    assert run.returncode == 1 and lines[0] == f"{accel.PURE_ENV} is set: pure Python"
    assert [ln.split()[0] for ln in lines[1:-1]] == list(accel.MODULES)
    assert all(ln.endswith("pure Python") for ln in lines[1:-1]) and lines[-1] == accel.WHY_PURE
    bad = subprocess.run([sys.executable, "-m", "lab.cli", "accel", "make"], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and "invalid choice: 'make'" in bad.stderr
