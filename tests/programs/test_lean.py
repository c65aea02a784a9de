"""A daemon's program leaves OpenSSL out (casecoord.lean, called by robotd/__main__.py and its twins); every other
program that imports casecoord keeps it, and importing never changes it."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.support import ROOT

pytestmark = pytest.mark.daemons

# Run at the interpreter's start (PYTHONPATH): at exit, what the process had of OpenSSL
REPORT = """
import atexit, json, sys
def report():
    maps = open("/proc/self/maps").read()
    print(json.dumps({"ssl": sys.modules.get("ssl") is not None, "_hashlib": sys.modules.get("_hashlib") is not None,
                      "asyncio": "asyncio" in sys.modules, "libcrypto": "libcrypto" in maps,
                      "libssl": "libssl" in maps,
                      "marked_absent": "ssl" in sys.modules and sys.modules["ssl"] is None}), file=sys.stderr)
atexit.register(report)
"""


def _run(args: list[str], tmp_path, **env: str) -> dict[str, bool]:
    (tmp_path / "sitecustomize.py").write_text(REPORT)
    e = {k: v for k, v in os.environ.items() if k != "CASECOORD_OPENSSL"}
    e.update(PYTHONPATH=f"{tmp_path}{os.pathsep}{ROOT}", **env)
    p = subprocess.run([sys.executable, *args, "--help"], cwd=ROOT, env=e, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stderr.strip().splitlines()[-1])


@pytest.mark.parametrize("daemon", ["fieldsim", "robotd", "retrieverd"])
def test_a_daemon_runs_without_openssl_and_the_lab_with_it(daemon, tmp_path):
    got = _run(["-m", daemon], tmp_path)
    assert got == {"ssl": False, "_hashlib": False, "asyncio": True, "libcrypto": False, "libssl": False,
                   "marked_absent": True}
    kept = _run(["-m", daemon], tmp_path, CASECOORD_OPENSSL="1")
    assert kept["ssl"] and kept["_hashlib"] and kept["libcrypto"]
    console = _run([str(ROOT / ".venv" / "bin" / daemon)], tmp_path) if (ROOT / ".venv" / "bin" / daemon).exists() \
        else got  # the console script is the same program
    assert not console["ssl"] and not console["libcrypto"]


def test_other_programs_that_import_casecoord_keep_openssl(tmp_path):
    got = _run(["-c", "import fieldsim.daemon, robotd.daemon, ssl; ssl.create_default_context()"], tmp_path)
    assert got["ssl"] and got["_hashlib"] and got["libcrypto"] and not got["marked_absent"]
    assert not _run(["-m", "lab.cli", "up"], tmp_path)["marked_absent"]  # casecoord's own command line
