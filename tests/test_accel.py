"""The compiled hot modules (casecoord.accel): used only while they match their sources, and the same games as the
pure Python ones."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from casecoord import accel

from .conftest import ROOT

GAMES = """
import hashlib, json, sys
from casecoord import accel
from casecoord.cases import load_library
from casecoord.config import FieldConfig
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


def test_compiled_modules_play_the_same_games_as_pure_python() -> None:
    fresh, why = accel._check()
    if not fresh:
        pytest.skip(f"no usable build: {why}")  # make test builds it (make accel) where a C compiler is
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
    accel.MANIFEST.write_text(json.dumps({**manifest, "modules": {**manifest["modules"], "fieldsim.scripted": "0"}}))
    assert accel._check() == (False, "built from another list of modules (make accel): pure Python")


def test_no_build_a_corrupt_manifest_or_the_environment_means_pure_python(fake_build, monkeypatch) -> None:
    for bad in ("{not json", "[]", '{"modules": [], "ext_suffix": ".so"}', '{"modules": {}}'):
        accel.MANIFEST.write_text(bad)
        assert accel._check() == (False, f"{accel.MANIFEST} is unreadable (make accel builds it again): pure Python")
    accel.MANIFEST.unlink()
    assert accel._check() == (False, "not built (make accel): pure Python")
    monkeypatch.setenv(accel.PURE_ENV, "1")
    assert accel._check() == (False, f"{accel.PURE_ENV} is set: pure Python")


def test_a_package_path_gets_the_compiled_modules_first_only_when_they_are_used(fake_build, monkeypatch) -> None:
    monkeypatch.setattr(accel, "_state", (True, "compiled"))
    monkeypatch.setattr(sys, "path", list(sys.path))
    assert accel.extend(["/src/robotd"], "robotd") == [str(accel.OUT / "pkgs" / "robotd"), "/src/robotd"]
    assert str(accel.OUT / "lib") in sys.path
    assert accel.extend(["/src/casecoord/cases"], "casecoord.cases") == ["/src/casecoord/cases"]  # none compiled
    monkeypatch.setattr(accel, "_state", (False, "not built"))
    assert accel.extend(["/src/robotd"], "robotd") == ["/src/robotd"]


def test_status_command_says_whether_and_why() -> None:
    env = {**os.environ, accel.PURE_ENV: "1"}
    run = subprocess.run([sys.executable, "-m", "lab.cli", "accel", "status"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 1 and run.stdout.strip() == f"{accel.PURE_ENV} is set: pure Python"
    bad = subprocess.run([sys.executable, "-m", "lab.cli", "accel", "make"], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and "invalid choice: 'make'" in bad.stderr
