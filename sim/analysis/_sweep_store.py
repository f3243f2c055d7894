"""The SQLite store of a sweep: checked before it is resumed, claimed run by run.

A sweep's database holds its **identity** (a digest of the set of its run ids, so one
sweep however its values are spelled) and the cellsynth version that created it, in table
``sweep``; ``PRAGMA user_version`` holds :data:`DB_SCHEMA`. Before a sweep resumes, the
file must be an SQLite database (its header), pass ``PRAGMA quick_check``, carry this
schema and this sweep's identity: a damaged, truncated, foreign or non-database file is
refused with one line and never read as "complete".

A finished run is written in one transaction: its row in ``runs`` (parameters, summary,
the cellsynth version that computed it), its trajectory in ``trajectories``, and the
release of its claim. Before a process computes a run it **claims** it in ``claims``
(host and process id), so two processes sweeping into one database never compute the same
run; a claim whose process is gone (same host, pid not alive) is stale and taken over, and
so is a claim of another host that has not been renewed for :data:`CLAIM_LEASE` seconds
(a process renews its claims whenever it writes a run, so only a process that died or
lost the database lets them lapse; a run that outlasts the lease may be computed twice,
and the first result written is kept: both are the same history).

A full disk is not damage: SQLite rolls the transaction back, so the message says to free
space and run the same command again, which resumes the sweep.
"""

from __future__ import annotations

import json
import os
import socket
import sqlite3
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from cellsynth.sim.engine import ScenarioError

__all__ = ["DB_SCHEMA", "SCHEMA", "CLAIM_LEASE", "open_store", "read_store", "claim", "release",
           "write_run", "store_error"]

#: The layout of a sweep database, in ``PRAGMA user_version``.
DB_SCHEMA = 2

SCHEMA = """
CREATE TABLE IF NOT EXISTS sweep (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    id TEXT PRIMARY KEY, maze TEXT NOT NULL, backend TEXT NOT NULL, params TEXT NOT NULL,
    cells INTEGER, loops INTEGER, seed INTEGER, rho REAL, p_fp REAL, p_fn REAL,
    p_lost REAL, p_decay REAL, p_flip REAL, scheduler TEXT, init_success TEXT,
    final_alive INTEGER, final_on_target REAL, convergence_loop INTEGER, seconds REAL,
    version TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS trajectories (
    run_id TEXT NOT NULL REFERENCES runs(id), loop INTEGER NOT NULL,
    alive INTEGER NOT NULL, on_target INTEGER NOT NULL, PRIMARY KEY (run_id, loop)
);
CREATE TABLE IF NOT EXISTS claims (
    id TEXT PRIMARY KEY, host TEXT NOT NULL, pid INTEGER NOT NULL, since REAL NOT NULL
);
"""

#: Seconds after which another host's claim that has not been renewed is taken over.
CLAIM_LEASE = 3600.0

#: The tables every sweep database of this schema has.
_TABLES = ("sweep", "runs", "trajectories", "claims")

_HEADER = b"SQLite format 3\x00"


def store_error(db: Path, error: sqlite3.DatabaseError) -> ScenarioError:
    """The one-line message for an SQLite error on ``db``: a full disk says so (the sweep
    resumes once there is room), anything else is damage."""
    if (getattr(error, "sqlite_errorcode", None) == getattr(sqlite3, "SQLITE_FULL", 13)
            or "disk is full" in str(error)):
        return ScenarioError(f"The disk holding {str(db)!r} is full ({error}); nothing was "
                             f"lost: free some space and run the same command again to "
                             f"resume the sweep")
    return ScenarioError(f"The database {str(db)!r} is damaged ({error}); it is not "
                         f"resumed: move it away and run the sweep again")


def _header_ok(db: Path) -> None:
    if db.exists() and db.stat().st_size > 0:
        with open(db, "rb") as f:
            if f.read(len(_HEADER)) != _HEADER:
                raise ScenarioError(f"{str(db)!r} is not an SQLite database (truncated, or "
                                    f"another kind of file); refusing to use it")


def _check(connection: sqlite3.Connection, db: Path) -> None:
    """A healthy database of this schema, or a one-line refusal."""
    try:
        health = connection.execute("PRAGMA quick_check").fetchone()[0]
        version = connection.execute("PRAGMA user_version").fetchone()[0]
        tables = {r[0] for r in connection.execute(
            "SELECT name FROM sqlite_master WHERE type = 'table'")}
    except sqlite3.DatabaseError as error:
        raise store_error(db, error) from None
    if health != "ok":
        raise ScenarioError(f"The database {str(db)!r} is damaged ({health}); it is not "
                            f"resumed: move it away and run the sweep again")
    if version != DB_SCHEMA:
        raise ScenarioError(f"The database {str(db)!r} has schema {version}, not this "
                            f"cellsynth's {DB_SCHEMA} (not a sweep database of this version)")
    missing = [t for t in _TABLES if t not in tables]
    if missing:
        raise ScenarioError(f"The database {str(db)!r} is not a sweep database: it has no "
                            f"table {missing[0]!r}")


def _checked(db: Path) -> sqlite3.Connection:
    """Open an existing database after checking it is a healthy one of this schema."""
    _header_ok(db)
    connection = sqlite3.connect(db, timeout=30)
    try:
        _check(connection, db)
    except ScenarioError:
        connection.close()
        raise
    return connection


def open_store(db: Path, identity: str, version: str) -> sqlite3.Connection:
    """The database of the sweep with ``identity``, created if missing, else checked.

    Creation happens under SQLite's write lock, so two processes starting one sweep at the
    same moment find one database: the second waits, then checks what the first made."""
    _header_ok(db)
    db.parent.mkdir(parents=True, exist_ok=True)
    connection = sqlite3.connect(db, timeout=30)
    try:
        with connection:
            connection.execute("BEGIN IMMEDIATE")
            empty = (connection.execute("PRAGMA user_version").fetchone()[0] == 0 and
                     connection.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()[0] == 0)
            if empty:
                for statement in SCHEMA.split(";"):
                    if statement.strip():
                        connection.execute(statement)
                connection.execute(f"PRAGMA user_version = {DB_SCHEMA}")
                connection.executemany("INSERT OR REPLACE INTO sweep VALUES (?, ?)",
                                       [("identity", identity), ("created_by", version)])
        _check(connection, db)
        row = connection.execute("SELECT value FROM sweep WHERE key = 'identity'").fetchone()
    except sqlite3.DatabaseError as error:
        connection.close()
        raise store_error(db, error) from None
    except ScenarioError:
        connection.close()
        raise
    if row is None or row[0] != identity:
        connection.close()
        raise ScenarioError(f"The database {str(db)!r} holds another sweep; give this one "
                            f"its own --db")
    return connection


def read_store(db: Path) -> sqlite3.Connection:
    """An existing sweep database, checked, for reading its results."""
    if not db.exists():
        raise ScenarioError(f"No sweep database at {str(db)!r}")
    return _checked(db)


def _alive(host: str, pid: int, since: float) -> bool:
    """Whether a claim still holds: on this host while its process lives, on another while
    its lease runs."""
    if host != socket.gethostname():
        return time.time() - since < CLAIM_LEASE
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def claim(connection: sqlite3.Connection, ids: Iterable[str]) -> list[str]:
    """Claim the runs of ``ids`` nobody has finished or holds; returns those now ours."""
    host, pid = socket.gethostname(), os.getpid()
    mine = []
    with connection:   # one transaction: no other process interleaves its claims
        connection.execute("BEGIN IMMEDIATE")
        done = {r[0] for r in connection.execute("SELECT id FROM runs")}
        held = {r[0]: (r[1], r[2], r[3]) for r in connection.execute(
            "SELECT id, host, pid, since FROM claims")}
        for run in ids:
            if run in done:
                continue
            if run in held and _alive(*held[run]):
                continue
            connection.execute("INSERT OR REPLACE INTO claims VALUES (?, ?, ?, ?)",
                               (run, host, pid, time.time()))
            mine.append(run)
    return mine


def release(connection: sqlite3.Connection, ids: Iterable[str]) -> None:
    """Give back claims on runs this process will not finish (an interrupted sweep)."""
    with connection:
        connection.executemany("DELETE FROM claims WHERE id = ? AND pid = ?",
                               [(run, os.getpid()) for run in ids])


def write_run(connection: sqlite3.Connection, result: dict[str, Any], version: str) -> None:
    """Store one finished run: its row, its trajectory and the release of its claim, in one
    transaction."""
    p = result["params"]
    name = json.loads(result["maze_json"])["name"]
    with connection:
        inserted = connection.execute(
            "INSERT OR IGNORE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, "
            "?, ?, ?, ?)",
            (result["id"], name, result["backend"], json.dumps(p, sort_keys=True),
             p["cells"], p["loops"], p["seed"], p["rho"], p["p_fp"], p["p_fn"], p["p_lost"],
             p["p_decay"], p["p_flip"], p["scheduler"], p["init_success"],
             result["final_alive"], result["final_on_target"], result["convergence_loop"],
             result["seconds"], version)).rowcount
        if inserted:
            connection.executemany("INSERT INTO trajectories VALUES (?, ?, ?, ?)",
                                   [(result["id"], *row) for row in result["trajectory"]])
        connection.execute("DELETE FROM claims WHERE id = ?", (result["id"],))
        # The rest of this process's claims renewed: they hold while it writes runs.
        connection.execute("UPDATE claims SET since = ? WHERE host = ? AND pid = ?",
                           (time.time(), socket.gethostname(), os.getpid()))
