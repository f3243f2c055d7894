"""The sweep store can be trusted: one run per parameter point whatever its spelling, a
damaged, truncated, foreign or non-database file refused, concurrent sweeps that never
compute a run twice, and Ctrl-C that stops within two seconds keeping finished runs."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from cellsynth.cli import main

SWEEP = """maze = "two-path"
seeds = {seeds}
cells = {cells}
loops = 6
[grid]
rho = {rho}
"""


def write(folder, seeds=2, cells=200, rho="[0.5, 1, 2]", name="s.toml"):
    path = folder / name
    path.write_text(SWEEP.format(seeds=seeds, cells=cells, rho=rho))
    return path


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.slow
def test_values_that_spell_one_run_are_one_run(capsys, tmp_path):
    path = write(tmp_path, rho="[1, 1.0, 2, 2]")
    code, out, _ = run(capsys, "sweep", str(path))
    assert code == 0 and "4 in all" in out and "(4 duplicate grid points or seeds collapsed)" in out
    with sqlite3.connect(tmp_path / "s.db") as c:
        assert c.execute("SELECT COUNT(*), COUNT(DISTINCT version) FROM runs").fetchone() == (4, 1)
        assert c.execute("PRAGMA user_version").fetchone()[0] == 2


def refused(capsys, path, db, message):
    code, out, err = run(capsys, "sweep", str(path), "--db", str(db))
    assert code == 2 and out == "" and err.count("\n") == 1 and message in err, err
    code, out, err = run(capsys, "sweep", "--report", str(db))
    if "another sweep" not in message:
        assert code == 2 and message in err


def test_damaged_truncated_foreign_and_non_databases_are_refused(capsys, tmp_path):
    path = write(tmp_path)
    db = tmp_path / "s.db"
    assert run(capsys, "sweep", str(path))[0] == 0
    data = db.read_bytes()
    damaged = tmp_path / "damaged.db"
    damaged.write_bytes(data[:4096] + bytes(range(256)) * 16 + data[8192:])
    refused(capsys, path, damaged, "is damaged")
    truncated = tmp_path / "truncated.db"
    truncated.write_bytes(data[:10])
    refused(capsys, path, truncated, "is not an SQLite database")
    text = tmp_path / "text.db"
    text.write_text("results: none\n")
    refused(capsys, path, text, "is not an SQLite database")
    other = write(tmp_path, rho="[5]", name="other.toml")
    refused(capsys, other, db, "holds another sweep; give this one its own --db")
    plain = tmp_path / "plain.db"
    with sqlite3.connect(plain) as c:
        c.execute("CREATE TABLE t (x)")
    refused(capsys, path, plain, "has schema 0, not this cellsynth's 2")


@pytest.mark.slow
def test_two_sweeps_into_one_database_compute_each_run_once(tmp_path):
    # 24 runs of a tenth of a second or so; two processes started together on one database.
    path = write(tmp_path, seeds=8, cells=20000)
    command = [sys.executable, "-m", "cellsynth", "sweep", str(path), "--workers", "1",
               "--format", "json"]
    procs = [subprocess.Popen(command, stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs)
    counts = [json.loads(o) for o in outs]
    assert sum(c["ran"] for c in counts) == 24       # each run computed by exactly one
    with sqlite3.connect(tmp_path / "s.db") as c:
        assert c.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 24
        assert c.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0


@pytest.mark.slow
def test_ctrl_c_stops_within_two_seconds_and_keeps_finished_runs(tmp_path):
    path = write(tmp_path, seeds=20, cells=100000)          # 60 runs, ~0.3 s each
    db = tmp_path / "s.db"
    command = [sys.executable, "-m", "cellsynth", "sweep", str(path), "--workers", "2"]
    # SIGINT back to its default in the child: a job started in the background by a shell
    # (`pytest &`) ignores it, and the sweep would inherit that and never be interrupted.
    proc = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    done = 0
    while time.time() < deadline and done < 4:
        time.sleep(0.2)
        try:
            with sqlite3.connect(db) as c:
                done = c.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        except sqlite3.OperationalError:
            pass
    assert done >= 4, "the sweep did not get going"
    start = time.time()
    os.killpg(proc.pid, signal.SIGINT)       # what Ctrl-C sends: the whole process group
    _, err = proc.communicate(timeout=30)
    assert time.time() - start < 2.0
    # (its progress lines first: the sweep has run past 2 s)
    assert proc.returncode == 130 and err.endswith("cellsynth: interrupted\n")
    assert all(line.startswith("cellsynth: sweep: ") for line in err.splitlines()[:-1])
    assert "done" not in err
    with sqlite3.connect(db) as c:
        kept = c.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        assert c.execute("SELECT COUNT(*) FROM trajectories").fetchone()[0] == kept * 7
        assert c.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0
    assert 4 <= kept < 60
    resumed = subprocess.run(command + ["--format", "json"], capture_output=True, text=True,
                             timeout=300)
    data = json.loads(resumed.stdout)
    assert (data["ran"], data["already"], data["total"]) == (60 - kept, kept, 60)


@pytest.mark.parametrize("seeds", [0, 10**20, -1])
def test_seed_counts_out_of_range(capsys, tmp_path, seeds):
    path = write(tmp_path, seeds=seeds)
    code, _, err = run(capsys, "sweep", str(path))
    assert code == 2 and "'seeds' must be a positive count (at most 1000000)" in err


def test_a_schema_without_its_tables_is_not_a_sweep_database(capsys, tmp_path):
    db = tmp_path / "bare.db"
    with sqlite3.connect(db) as c:
        c.execute("PRAGMA user_version = 2")
    code, out, err = run(capsys, "sweep", "--report", str(db))
    assert code == 2 and "is not a sweep database: it has no table 'sweep'" in err


def _full_disk_error(tmp_path):
    """The error SQLite raises on a full disk (a database capped at its one page)."""
    with sqlite3.connect(tmp_path / "full.db") as c:
        c.execute("CREATE TABLE t (x)")
        c.execute("PRAGMA max_page_count = 2")
        try:
            c.executemany("INSERT INTO t VALUES (?)", [(b"x" * 4096,)] * 8)
        except sqlite3.OperationalError as error:
            return error
    raise AssertionError("SQLite accepted pages past max_page_count")


def test_a_full_disk_says_so_and_that_the_sweep_resumes(capsys, tmp_path, monkeypatch):
    # The real error of a full disk, raised where the sweep writes a run: not "damaged",
    # which would tell the user to throw the finished runs away.
    from cellsynth.sim.analysis import _sweep

    error = _full_disk_error(tmp_path)

    def full(*args, **kwargs):
        raise error

    monkeypatch.setattr(_sweep, "write_run", full)
    code, out, err = run(capsys, "sweep", str(write(tmp_path, seeds=1, rho="[1]")),
                         "--workers", "1")
    assert code == 2 and err.count("\n") == 1
    assert "is full" in err and "run the same command again to resume the sweep" in err
    assert "damaged" not in err


def test_another_hosts_claims_lapse_after_their_lease(tmp_path):
    from cellsynth.sim.analysis._sweep_store import CLAIM_LEASE, DB_SCHEMA, SCHEMA, claim

    with sqlite3.connect(tmp_path / "c.db") as c:
        c.executescript(SCHEMA)
        c.execute(f"PRAGMA user_version = {DB_SCHEMA}")
        now = time.time()
        c.executemany("INSERT INTO claims VALUES (?, ?, ?, ?)",
                      [("fresh", "elsewhere", 1, now - CLAIM_LEASE / 2),
                       ("lapsed", "elsewhere", 1, now - 2 * CLAIM_LEASE)])
        c.commit()
        assert claim(c, ["fresh", "lapsed", "free"]) == ["lapsed", "free"]
