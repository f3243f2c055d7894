"""``cellsynth sweep``: grids into SQLite, resumable after SIGKILL, local pool and Dask."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cellsynth.cli import main

SWEEP = """
maze = "four-path"
backend = "{backend}"
seeds = {seeds}
cells = {cells}
loops = 12
[grid]
rho = [0.1, 1.0, 10.0]
p_fp = [0.1, 0.2]
"""


def write(tmp_path, backend="model", seeds=2, cells=400):
    path = tmp_path / "s.toml"
    path.write_text(SWEEP.format(backend=backend, seeds=seeds, cells=cells))
    return path


def rows(db):
    with sqlite3.connect(db) as c:
        runs = c.execute("SELECT id, rho, p_fp, seed FROM runs").fetchall()
        traj = c.execute("SELECT COUNT(*) FROM trajectories").fetchone()[0]
    return runs, traj


def finished(db):
    """Runs the sweep database at ``db`` holds (read only: never made here)."""
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as c:
            return c.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def test_sweep_runs_every_combination_once(capsys, tmp_path):
    path = write(tmp_path)
    assert main(["sweep", str(path)]) == 0
    runs, traj = rows(tmp_path / "s.db")
    assert len(runs) == 12 and traj == 12 * 13
    assert sorted((r[1], r[2], r[3]) for r in runs) == sorted(
        (rho, fp, s) for rho in (0.1, 1.0, 10.0) for fp in (0.1, 0.2) for s in (0, 1))
    capsys.readouterr()
    assert main(["sweep", str(path), "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["ran"] == 0


@pytest.mark.slow
def test_sweep_killed_midway_resumes_without_loss_or_duplicates(tmp_path):
    # 60 runs of a few tenths of a second each, two workers; SIGKILL the whole process group
    # once some runs are in, then run the same command again.
    path = write(tmp_path, seeds=10, cells=100000)
    db = tmp_path / "s.db"
    command = [sys.executable, "-m", "cellsynth", "sweep", str(path), "--workers", "2"]
    proc = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and finished(db) < 5:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = len(rows(db)[0])
    assert 5 <= partial < 60
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, timeout=300)
    runs, traj = rows(db)
    assert len(runs) == 60 and len({r[0] for r in runs}) == 60
    assert len({(r[1], r[2], r[3]) for r in runs}) == 60
    assert traj == 60 * 13                       # no run half-written


def _pool_workers(pid):
    """The sweep worker processes of process ``pid`` (not its resource tracker)."""
    children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    return [int(c) for c in children
            if b"spawn_main" in Path(f"/proc/{c}/cmdline").read_bytes()]


@pytest.mark.slow
@pytest.mark.skipif(not Path(f"/proc/{os.getpid()}/task/{os.getpid()}/children").exists(),
                    reason="needs /proc/PID/task/PID/children to find the sweep's workers")
def test_a_worker_killed_midway_fails_the_sweep_in_one_line(tmp_path):
    # A worker lost as the out-of-memory killer would take it: the sweep ends, keeps what
    # finished, gives back its claims, says so in one line; the same command then runs the
    # rest.
    path = write(tmp_path, seeds=10, cells=100000)
    db = tmp_path / "s.db"
    command = [sys.executable, "-m", "cellsynth", "sweep", str(path), "--workers", "2"]
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.time() + 120
    while time.time() < deadline and finished(db) < 3:
        time.sleep(0.2)
    os.kill(_pool_workers(proc.pid)[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert err.splitlines()[-1] == ("cellsynth: error: A sweep worker process died mid-run "
                                    "(killed, or out of memory?); the finished runs are "
                                    "kept: run the sweep again to go on")
    with sqlite3.connect(db) as c:
        assert c.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0
    assert 3 <= finished(db) < 60
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, timeout=300)
    assert finished(db) == 60


@pytest.mark.slow
def test_sweep_on_a_two_worker_local_dask_cluster(capsys, tmp_path):
    pytest.importorskip("dask.distributed")
    path = write(tmp_path, seeds=1)
    assert main(["sweep", str(path), "--dask", "local", "--db", str(tmp_path / "d.db")]) == 0
    assert len(rows(tmp_path / "d.db")[0]) == 6


def results(db):
    """Each run's id, summary and trajectory (not its time)."""
    with sqlite3.connect(db) as c:
        runs = c.execute("SELECT id, final_alive, final_on_target, convergence_loop FROM runs "
                         "ORDER BY id").fetchall()
        traj = c.execute("SELECT * FROM trajectories ORDER BY 1, 2").fetchall()
    return runs, traj


@pytest.mark.slow
def test_a_sweep_of_distributed_runs_writes_what_one_process_writes(tmp_path):
    # Each run one ensemble over both workers of the local cluster: the same histories, so
    # the same rows, as the runs in single processes.
    pytest.importorskip("dask.distributed")
    path = tmp_path / "s.toml"           # (small: every round is four calls to the cluster)
    path.write_text('maze = "four-path"\nbackend = "gate"\nseeds = [3]\ncells = 3000\n'
                    'loops = 5\np_lost = 0.1\n[grid]\nrho = [0.5, 2.0]\n')
    assert main(["sweep", str(path), "--workers", "2", "--db", str(tmp_path / "a.db")]) == 0
    assert main(["sweep", str(path), "--dask", "local", "--spread",
                 "--db", str(tmp_path / "b.db")]) == 0
    assert results(tmp_path / "a.db") == results(tmp_path / "b.db")


@pytest.mark.parametrize(("extra", "backend", "message"), [
    ([], "model", "--spread runs each run over a cluster's workers"),
    (["--dask", "127.0.0.1:1"], "rtl", "A distributed run takes backend model or gate"),
])
def test_a_sweep_that_cannot_spread_is_refused_before_any_run(capsys, tmp_path, extra, backend,
                                                             message):
    path = write(tmp_path, backend=backend, seeds=1)
    assert main(["sweep", str(path), "--spread", *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "s.db").exists()


@pytest.mark.slow
def test_sweep_with_the_count_backend(tmp_path):
    path = write(tmp_path, backend="count", seeds=1, cells=10**9)
    assert main(["sweep", str(path)]) == 0
    runs, _ = rows(tmp_path / "s.db")
    assert len(runs) == 6


@pytest.mark.slow
def test_report(capsys, tmp_path):
    path = write(tmp_path, seeds=2)
    main(["sweep", str(path)])
    capsys.readouterr()
    assert main(["sweep", "--report", str(tmp_path / "s.db"), "--plot",
                 str(tmp_path / "conv.png")]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"Sweep {tmp_path / 's.db'}: 12 runs")
    assert (tmp_path / "conv.png").stat().st_size > 5000


@pytest.mark.parametrize("text, message", [
    ('maze = "four-path"\n[grid]\nrho = []\n', "Grid key 'rho' needs a non-empty list"),
    ('maze = "four-path"\n[grid]\nseed = [1]\n', "Grid key 'seed' is not a parameter"),
    ('maze = "four-path"\n[grid]\np_fn = [2.0]\n', "Parameter 'p_fn' is 2.0"),
    ('maze = "four-path"\nseeds = 0\n', "'seeds' must be a positive count"),
    ('maze = "four-path"\nbackend = "fpga"\n', "Unknown backend 'fpga'"),
    ('cells = 3\n', "Give exactly one of 'maze' and 'scenario'"),
    ('maze = "four-path"\nrhoo = 1\n', "Unknown key 'rhoo'"),
])
def test_bad_sweep_files(capsys, tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["sweep", str(path)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err


@pytest.mark.slow
def test_credit_rule_as_a_grid_key(capsys, tmp_path):
    path = tmp_path / "credit.toml"
    path.write_text('maze = "four-path"\nseeds = 2\ncells = 200\nloops = 6\n'
                    '[grid]\ncredit = ["scope", "region"]\n')
    assert main(["sweep", str(path)]) == 0
    capsys.readouterr()
    assert main(["sweep", "--report", str(tmp_path / "credit.db"), "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert sorted((r["credit"], r["runs"]) for r in data["rows"]) == [("region", 2),
                                                                      ("scope", 2)]


@pytest.mark.slow
def test_a_transit_grid_is_reported_one_row_a_physics(capsys, tmp_path):
    path = tmp_path / "t.toml"
    path.write_text('maze = "two-path"\nseeds = 1\ncells = 40\nloops = 2\n'
                    'physics = "transit"\n[grid]\nmeet = ["start", "everywhere"]\n')
    assert main(["sweep", str(path), "--db", str(tmp_path / "t.db")]) == 0
    capsys.readouterr()
    assert main(["sweep", "--report", str(tmp_path / "t.db"), "--format", "json"]) == 0
    physics = sorted(r["physics"] for r in json.loads(capsys.readouterr().out)["rows"])
    assert physics == ["transit, meet everywhere, pairs matching, p_meet 1.0, dwell 0.0",
                       "transit, meet start, pairs matching, p_meet 1.0, dwell 0.0"]
