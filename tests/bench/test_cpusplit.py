"""bench/cpusplit.py's pieces: which process a sample belongs to, and which library it fell in."""

import subprocess
import sys
import time

import pytest

from bench import cpusplit


def test_a_samples_library_is_classed_by_its_path():
    assert cpusplit.kind("([kernel.kallsyms])") == "kernel"
    assert cpusplit.kind("(/v/lib/python3.11/site-packages/zenoh/zenoh.abi3.so)") == "zenoh"
    assert cpusplit.kind("(/usr/lib/libpython3.11.so.1.0)") == "python"
    assert cpusplit.kind("(/repo/build/accel/lib/casecoord_accel__mypyc.cpython-311-x86_64-linux-gnu.so)") == "python"
    assert cpusplit.kind("(/v/msgpack/_cmsgpack.cpython-311-x86_64-linux-gnu.so)") == "python"
    assert cpusplit.kind("(/usr/lib/x86_64-linux-gnu/libc.so.6)") == "other"


def test_the_daemons_and_the_floors_roles_are_named_from_their_command_lines():
    name = cpusplit._name
    assert name("/v/bin/python -m robotd --config /tmp/a/team.toml --robot 2") == "robotd.2"
    assert name("/v/bin/python -m retrieverd --config /tmp/a/team.toml") == "retrieverd"
    assert name("/v/bin/python -m retrieverd --config t.toml --robot c") == "retrieverd.c"
    assert name("/v/bin/python -m fieldsim --config /tmp/a/team.toml") == "fieldsim"
    assert name("/v/bin/python -m bench.floor --role robot1 --endpoint unix/x --frames 9") == "robot1"
    assert name("/v/bin/python -c import robotd.daemon") is None


def test_the_descendants_of_a_process_are_found_through_proc():
    code = "import subprocess, sys, time; subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(30)']); " \
           "time.sleep(30)"
    parent = subprocess.Popen([sys.executable, "-c", code])
    try:
        end = time.monotonic() + 10
        while len(found := cpusplit._children(parent.pid)) < 1 and time.monotonic() < end:
            time.sleep(0.05)
        assert len(found) == 1 and "time.sleep(30)" in next(iter(found.values()))
        assert cpusplit._children(next(iter(found))) == {}  # the child has none
    finally:
        for pid in cpusplit._children(parent.pid):
            subprocess.run(["kill", str(pid)], check=False)
        parent.kill()
        parent.wait()


def test_without_perf_it_says_so_and_exits_1(monkeypatch, capsys):
    monkeypatch.setattr(cpusplit.shutil, "which", lambda name: None)
    assert cpusplit.main([]) == 1
    assert "needs Linux perf" in capsys.readouterr().err


@pytest.mark.parametrize("args", [["--seconds", "0"], ["--repeat", "0"], ["--frames", "-5"], ["--minutes", "x"]])
def test_bad_arguments_are_usage_errors(args, capsys):
    with pytest.raises(SystemExit) as exit_:
        cpusplit.main(args)
    assert exit_.value.code == 2 and "Traceback" not in capsys.readouterr().err
