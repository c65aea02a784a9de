"""The lab's compiled hot modules: the simulation's and the robots' cores built with mypyc, used only while they
match their sources.

A game in process spends its time in a few modules: the robots' perception and the field's physics, the robots'
skills, implicit behaviours and state machine, the coordinator, and the engine's routing (:data:`MODULES`).
``casecoord accel build`` (``make accel``, which ``make test`` and ``make run`` call) compiles them, unchanged,
with mypyc into ``build/accel/`` of the repository, with a manifest of their sources' SHA-256.

Nothing happens on import. A program asks for them, first thing, with :func:`enable` (the ``casecoord`` command
line, the daemons' programs ``python -m robotd`` and the like, the benchmarks, the tests): it puts a finder for
the compiled modules first on ``sys.meta_path`` only when every listed source still hashes as it did when it was
compiled, for this Python; otherwise (a source edited since, another Python, no build, ``CASECOORD_PURE=1``) the
pure Python modules run. Both compute the same games bit for bit (tests/programs/test_accel.py plays them both ways).
``casecoord accel status`` says which modules run compiled and why the others do not. An installed casecoord (a
wheel, the deploy images) has no build and runs pure Python. Imports nothing of casecoord.
"""

from __future__ import annotations

import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import json
import os
import shutil
import sys
import sysconfig
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "build" / "accel"
MANIFEST = OUT / "manifest.json"
GROUP = "casecoord_accel"  # the shared library of the compiled modules, build/accel/lib/casecoord_accel__mypyc
PURE_ENV = "CASECOORD_PURE"
# The modules compiled, each unchanged: a game's hot loop (a profile of a game in process). The rest runs pure
# Python: a module with a pydantic model cannot be compiled (mypyc would make the model a native class), and the
# others (loading, the network, the lab's reports) spend their time in libraries or waiting
MODULES = (
    "casecoord.domain.motion", "casecoord.domain.ballmodel", "casecoord.protocol.channel",
    "casecoord.protocol.messenger", "fieldsim.sensing", "fieldsim.world", "fieldsim.field", "fieldsim.referee",
    "fieldsim.scripted", "robotd.skills", "robotd.implicit", "robotd.gamestate", "robotd.core",
    "retrieverd.core", "lab.sim.engine",
)
WHY_PURE = ("every other module runs pure Python: the list is a game's hot loop, and a module with a pydantic "
            "model cannot be compiled")

# mypy's checks for the build: the other modules are read for their types only, and an attribute of an Optional
# (``self.execution`` in a state that always has one) compiles to the same attribute access Python makes
BUILD_FLAGS = ("--ignore-missing-imports", "--follow-imports=silent", "--disable-error-code=union-attr")

_state: tuple[bool, str] | None = None


def source(module: str) -> Path:
    return ROOT / (module.replace(".", "/") + ".py")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _ext_suffix() -> str:
    return str(sysconfig.get_config_var("EXT_SUFFIX") or "")


def _check() -> tuple[bool, str]:
    if os.environ.get(PURE_ENV, "") not in ("", "0"):
        return False, f"{PURE_ENV} is set: pure Python"
    try:
        manifest = json.loads(MANIFEST.read_text())
        built, suffix = manifest["modules"], manifest["ext_suffix"]
        if not isinstance(built, dict) or not isinstance(suffix, str):
            raise TypeError("not a manifest")
    except FileNotFoundError:
        return False, "not built (make accel): pure Python"
    except (OSError, ValueError, KeyError, TypeError):
        return False, f"{MANIFEST} is unreadable (make accel builds it again): pure Python"
    if suffix != _ext_suffix():
        return False, f"built for another Python ({suffix}; this one is {_ext_suffix()}): make accel"
    if set(built) != set(MODULES):  # compiled together, they call each other's native code
        return False, "built from another list of modules (make accel): pure Python"
    for module in MODULES:
        path = source(module)
        try:
            now = _digest(path)
        except OSError:
            return False, f"{path.relative_to(ROOT)} is missing: pure Python"
        if built.get(module) != now:
            return False, f"{path.relative_to(ROOT)} changed since the build (make accel): pure Python"
        if not (OUT / "pkgs" / (module.replace(".", "/") + suffix)).is_file():
            return False, f"the build has no {module} (make accel): pure Python"
    return True, f"compiled ({len(MODULES)} modules, mypyc {manifest.get('mypy', '?')})"


def status() -> tuple[bool, str]:
    """Whether the build matches the sources (so :func:`enable` would use it), and why or why not; worked out once
    per process."""
    global _state
    if _state is None:
        _state = _check()
    return _state


class _Finder(importlib.abc.MetaPathFinder):
    """Finds the compiled module of each name in :data:`MODULES`; every other import goes on as usual."""

    def find_spec(self, name: str, path: object = None, target: object = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if name not in MODULES:
            return None
        return importlib.util.spec_from_file_location(name, OUT / "pkgs" / (name.replace(".", "/") + _ext_suffix()))


_finder: _Finder | None = None


def enable() -> bool:
    """The compiled modules for the imports to come, when the build matches their sources; True when they are in
    use. A program calls it before it imports anything of :data:`MODULES` (a module imported already stays as it
    is: :func:`modules` says so)."""
    global _finder
    if _finder is None and status()[0]:
        lib = str(OUT / "lib")
        if lib not in sys.path:
            sys.path.append(lib)  # a directory that holds the shared library alone (no package can be found there)
        _finder = _Finder()
        sys.meta_path.insert(0, _finder)
    return _finder is not None


def active() -> bool:
    """The compiled modules are in use in this process (:func:`enable` found a build that matches)."""
    return _finder is not None


def modules() -> list[tuple[str, str]]:
    """Each module of :data:`MODULES` with how it runs in this process: compiled, pure Python (and why), or not
    imported yet (and how it will be)."""
    fresh = status()[0]
    out = []
    for name in MODULES:
        m = sys.modules.get(name)
        if m is not None:
            compiled = str(getattr(m, "__file__", "")).endswith(_ext_suffix())
            out.append((name, "compiled" if compiled else
                        "pure Python: imported before casecoord.accel.enable()" if active() else "pure Python"))
        else:
            out.append((name, "compiled when imported" if active() else
                        "compiled once a program enables it" if fresh else "pure Python"))
    return out


def build(force: bool = False) -> int:
    """Compile :data:`MODULES` into ``build/accel`` unless the build there matches their sources; 0 when the
    compiled modules are in use afterwards, 1 when they could not be built (the pure ones run)."""
    global _state
    fresh, why = _check()
    if fresh and not force:
        print(f"accel: up to date, {why}")
        return 0
    try:
        import mypy.version
        from mypyc.build import mypycify
        from setuptools import Distribution
    except ImportError as exc:
        print(f"accel: cannot build: {exc.name} is not installed (the dev lock has mypy): pure Python",
              file=sys.stderr)
        return 1
    cwd = os.getcwd()
    stage: Path | None = None
    try:
        digests = {m: _digest(source(m)) for m in MODULES}
        OUT.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix="accel-", dir=OUT.parent))
        os.chdir(ROOT)  # mypyc names each module by its path from here
        exts = mypycify([*BUILD_FLAGS, *(str(source(m).relative_to(ROOT)) for m in MODULES)],
                        opt_level="3", group_name=GROUP, target_dir=str(stage / "c"))
        dist = Distribution({"name": "casecoord-accel", "ext_modules": exts})
        dist.verbose = 0  # the compiler's errors only, not every command line
        cmd = dist.get_command_obj("build_ext")
        cmd.build_lib, cmd.build_temp = str(stage / "out"), str(stage / "obj")
        dist.run_command("build_ext")
        out = stage / "out"
        pkgs, lib = stage / "accel" / "pkgs", stage / "accel" / "lib"
        lib.mkdir(parents=True)
        for so in out.glob(f"{GROUP}__mypyc*"):
            so.rename(lib / so.name)
        out.rename(pkgs)
        (stage / "accel" / "manifest.json").write_text(json.dumps(
            {"ext_suffix": _ext_suffix(), "python": sys.version.split()[0], "mypy": mypy.version.__version__,
             "modules": digests}, indent=1) + "\n")
        if OUT.exists():
            shutil.rmtree(OUT)
        (stage / "accel").rename(OUT)
    except (Exception, SystemExit) as exc:  # a compiler error, no compiler: the pure modules stay in use
        print(f"accel: the build failed ({type(exc).__name__}: {str(exc)[:300]}): pure Python", file=sys.stderr)
        return 1
    finally:
        os.chdir(cwd)
        if stage is not None:
            shutil.rmtree(stage, ignore_errors=True)
    _state = None
    fresh, why = status()
    print(f"accel: built {OUT.relative_to(ROOT)}: {why}")
    return 0 if fresh else 1
