"""casecoord sweep: a grid of experiment-1 settings, the same rows on one process, on a local Dask cluster of two
workers and on a Dask cluster reached by its scheduler's address (on loopback)."""

import json
import subprocess
import sys

import pytest

from lab.sim import sweep as S
from tests.support import ROOT

GRID = {"loss": [0.0, 0.3], "protocol": ["simple", "reliable"]}


def strip(rows):
    return [{k: v for k, v in r.items() if k != "cell_s"} for r in rows]


def test_a_cell_s_seed_comes_from_its_settings_not_its_place():
    a = S.cell_seed(1, {"loss": 0.3, "protocol": "simple"})
    assert a == S.cell_seed(1, {"protocol": "simple", "loss": 0.3})  # the order of the settings does not matter
    assert a != S.cell_seed(2, {"loss": 0.3, "protocol": "simple"})
    assert a != S.cell_seed(1, {"loss": 0.3, "protocol": "reliable"})
    assert [c["protocol"] for c in S.cells(GRID)] == ["simple", "reliable", "simple", "reliable"]


@pytest.mark.slow
def test_one_process_two_workers_and_a_cluster_give_the_same_rows():
    from dask.distributed import LocalCluster

    one = S.run("trials", GRID, 4, seed=5)
    assert one["engine"] == "process" and len(one["rows"]) == 4
    assert {r["trials"] for r in one["rows"]} == {4}
    two = S.run("trials", GRID, 4, seed=5, workers=2)
    assert two["engine"] == "dask-local" and two["workers"] == 2
    assert strip(two["rows"]) == strip(one["rows"])
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        far = S.run("trials", GRID, 4, seed=5, scheduler=cluster.scheduler_address)
    assert far["engine"] == "dask" and strip(far["rows"]) == strip(one["rows"])
    seen = []
    again = S.run("trials", {"loss": [0.3, 0.0]}, 4, seed=5, on_row=seen.append)  # another grid, other order
    assert [r["loss"] for r in again["rows"]] == [0.3, 0.0] and len(seen) == 2
    same = [r for r in one["rows"] if r["protocol"] == "reliable"]
    assert {r["seed"] for r in again["rows"]} != {r["seed"] for r in same}  # a cell is its whole settings


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "lab.cli", "sweep", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


def test_the_command_prints_the_table_as_cells_finish_and_writes_the_json(tmp_path):
    out = tmp_path / "sweep.json"
    r = run_cli("--loss", "0,0.3", "--n", "3", "--seed", "2", "--json", str(out))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[1].split()[:2] == ["loss", "trials"] and len([ln for ln in lines if ln.strip().startswith("0.")]) == 2
    data = json.loads(out.read_text())
    assert set(data) >= {"rows", "workers", "wall_s"} and data["workers"] == 1
    row = data["rows"][0]
    assert set(row) >= {"loss", "trials", "succeeded", "failed", "seed"} and row["trials"] == 3
    assert sum(row["failed"].values()) + row["succeeded"] == 3


@pytest.mark.parametrize(("args", "says"), [
    (["--loss", "0,x"], "--loss: 'x' is not a number"),
    (["--loss", "0,2"], "must be between 0 and 1"),
    (["--protocol", "fast"], "'fast' is not one of simple, reliable"),
    (["--n", "3"], "give at least one setting to sweep"),
    (["--loss", "0", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers is for a local cluster"),
    (["--library", "/nonexistent/plays"], "no such file or folder"),
    (["--robots", "2,8"], "'8' is not a team size, a whole number from 1 to 7"),
    (["--robots", "2.5"], "'2.5' is not a team size"),
    (["--robots", "1,2"], "experiment 1 needs at least 2 robots"),
])
def test_bad_grids_are_usage_errors_that_say_what_is_wrong(args, says):
    r = run_cli(*args)
    assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_a_grid_file_names_its_problems(tmp_path):
    bad = tmp_path / "grid.toml"
    bad.write_text("loss = [0, 0.1]\nspeed = [1]\n")
    r = run_cli("--grid", str(bad))
    assert r.returncode == 2 and "'speed' is not a setting of a sweep" in r.stderr
    bad.write_text("loss = [0, \n")
    r = run_cli("--grid", str(bad))
    assert r.returncode == 2 and "not TOML" in r.stderr
    good = tmp_path / "ok.toml"
    good.write_text("[grid]\nloss = [0.0, 0.2]\n")
    assert S.grid_file(good) == {"loss": [0.0, 0.2]}


@pytest.mark.slow
def test_the_teams_size_is_a_setting_of_both_experiments(tmp_path):
    rows = S.run("trials", {"robots": [2, 4]}, 6, seed=3)["rows"]
    assert [r["robots"] for r in rows] == [2, 4] and all(r["trials"] == 6 for r in rows)
    assert strip(rows) == strip(S.run("trials", {"robots": [4, 2]}, 6, seed=3)["rows"])[::-1]
    game = S.run("game", {"robots": [1, 3]}, 1, seed=3, minutes=1.0)["rows"]
    assert [r["robots"] for r in game] == [1, 3] and all(r["minutes"] == 1.0 for r in game)
    (tmp_path / "grid.toml").write_text("robots = [3, 7]\n")
    assert S.grid_file(tmp_path / "grid.toml") == {"robots": [3, 7]}
    (tmp_path / "grid.toml").write_text("robots = [true]\n")
    with pytest.raises(S.GridError, match="not a team size"):
        S.grid_file(tmp_path / "grid.toml")
    with pytest.raises(S.GridError, match="at least 2 robots"):
        S.run("trials", {"robots": [1]}, 2, seed=1)
