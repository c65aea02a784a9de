"""A daemon's process leaves OpenSSL out (casecoord.lean); every other program that imports casecoord keeps it."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from casecoord.lean import daemon_program

from .conftest import ROOT

# Run at the interpreter's start (PYTHONPATH): at exit, what the process had of OpenSSL
REPORT = """
import atexit, json, sys
def report():
    maps = open("/proc/self/maps").read()
    print(json.dumps({"ssl": sys.modules.get("ssl") is not None, "_hashlib": sys.modules.get("_hashlib") is not None,
                      "asyncio": "asyncio" in sys.modules, "libcrypto": "libcrypto" in maps,
                      "libssl": "libssl" in maps}), file=sys.stderr)
atexit.register(report)
"""


@pytest.mark.parametrize("argv, name", [
    (["/venv/bin/python", "/venv/bin/robotd", "--config", "t.toml", "--robot", "1"], "robotd"),
    (["python3", "/usr/local/bin/fieldsim", "--lockstep"], "fieldsim"),
    (["python", "-m", "retrieverd.daemon", "--robot", "2"], "retrieverd"),
    (["python", "-X", "importtime", "-u", "-m", "fieldsim.daemon"], "fieldsim"),
    (["python", "-m", "robotd"], None),                        # not the daemon's module
    (["python", "-m", "robotd.core"], None),
    (["python", "-m", "lab.cli", "up"], None),
    (["/venv/bin/python", "/venv/bin/casecoord", "up"], None),
    (["python", "-c", "import robotd.daemon", "robotd"], None),
    (["python", "bench/daemons.py"], None),
    (["python", "-X", "robotd"], None),                         # robotd is the option's value
    (["python"], None),
])
def test_the_daemon_a_command_line_runs(argv, name):
    assert daemon_program(argv) == name


def _run(args: list[str], tmp_path, **env: str) -> dict[str, bool]:
    (tmp_path / "sitecustomize.py").write_text(REPORT)
    e = {k: v for k, v in os.environ.items() if k != "CASECOORD_OPENSSL"}
    e.update(PYTHONPATH=f"{tmp_path}{os.pathsep}{ROOT}", **env)
    p = subprocess.run([sys.executable, *args, "--help"], cwd=ROOT, env=e, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stderr.strip().splitlines()[-1])


@pytest.mark.parametrize("daemon", ["fieldsim", "robotd", "retrieverd"])
def test_a_daemon_runs_without_openssl_and_the_lab_with_it(daemon, tmp_path):
    got = _run(["-m", f"{daemon}.daemon"], tmp_path)
    assert got == {"ssl": False, "_hashlib": False, "asyncio": True, "libcrypto": False, "libssl": False}
    kept = _run(["-m", f"{daemon}.daemon"], tmp_path, CASECOORD_OPENSSL="1")
    assert kept["ssl"] and kept["_hashlib"] and kept["libcrypto"]


def test_other_programs_that_import_casecoord_keep_openssl(tmp_path):
    got = _run(["-c", "import fieldsim.daemon, ssl, sys; sys.argv = ['x']; ssl.create_default_context()"], tmp_path)
    assert got["ssl"] and got["_hashlib"] and got["libcrypto"] and got["libssl"]
