"""``cellsynth sweep``: a grid of parameters × seeds over any backend, resumable, in SQLite.

A sweep file (TOML)::

    maze = "four-path"          # a maze (name or path relative to this file) ...
    # scenario = "rho-sweep"    # ... or a scenario whose parameters are the base
    backend = "model"           # model, gate, rtl or count
    seeds = 5                   # seeds seed..seed+4, or a list [0, 7, 9]
    cells = 1000                # any other docs/ensemble.md parameter: fixed for every run
    loops = 15
    [grid]                      # every combination of these values is run
    rho = [0.1, 1.0, 10.0]
    p_fp = [0.1, 0.2]

Every run has an id: a digest of the maze, the backend and its parameters. A
finished run is written in one transaction, its row in ``runs`` (parameters
and summary: alive at the end, share on target policies at the end, the loop
from which every alive cell is on one) and its trajectory in
``trajectories`` (alive and on-target counts per loop). A sweep killed at any
point and started again with the same command skips the runs already written
and loses none: an interrupted transaction leaves nothing behind, and the id
is the primary key.

Runs go to a local process pool, or with ``dask`` to a dask.distributed
cluster (an address, or ``local`` for a LocalCluster of two workers): a run a worker, or
with ``spread`` one run at a time, each one ensemble over every worker of the cluster
(:func:`~cellsynth.sim.engine.cluster.simulate_distributed`; its history, and so its row,
is the same as in one process).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import itertools
import json
import math
import multiprocessing
import os
import signal
import sqlite3
import time
import tomllib
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from cellsynth.compiler import (
    SCHEMA_VERSION,
    CellsynthError,
    InputFileError,
    MazeError,
    check_format,
    compile_maze,
    did_you_mean,
    dump_maze_json,
    format_table,
    load_maze,
    parse_maze_json,
    read_input,
)
from cellsynth.sim.engine import (
    SIMULATORS,
    ClusterError,
    Params,
    ScenarioError,
    check_distributed,
    check_runs,
    load_scenario,
    simulate_distributed,
    simulator,
)

from ._figures import save_figure, subplots
from ._metrics import convergence_of, on_target
from ._sweep_store import claim, open_store, read_store, release, store_error, write_run

__all__ = ["Sweep", "load_sweep", "run_sweep", "sweep_report", "run_one", "MAX_RUNS"]

_PARAM_KEYS = [f.name for f in fields(Params) if f.name != "schedule"]
_KEYS = set(_PARAM_KEYS) | {"maze", "scenario", "backend", "seeds", "grid", "description"}

#: Most runs one sweep holds.
MAX_RUNS = 1_000_000

@dataclass(frozen=True)
class Sweep:
    """A parsed sweep: the maze (as JSON text, so workers need no files), the backend, the
    base parameters and the grid."""

    maze_json: str
    backend: str
    base: Params
    grid: dict[str, list[Any]]
    seeds: tuple[int, ...]

    def tasks(self) -> list[dict[str, Any]]:
        """One task per run, with its id; grid values or seeds that name the same run (a
        duplicate, or 1 beside 1.0) give one task."""
        return list({t["id"]: t for t in self._all_tasks()}.values())

    @property
    def duplicates(self) -> int:
        """Grid points or seeds that repeat another run (collapsed by :meth:`tasks`)."""
        return sum(1 for _ in self._all_tasks()) - len(self.tasks())

    def identity(self) -> str:
        """The sweep as its set of runs: the same sweep however its values are spelled."""
        ids = sorted(t["id"] for t in self.tasks())
        return hashlib.sha256("\n".join(ids).encode()).hexdigest()[:24]

    def _all_tasks(self) -> Iterator[dict[str, Any]]:
        keys = sorted(self.grid)
        for values in itertools.product(*(self.grid[k] for k in keys)):
            for seed in self.seeds:
                params = self.base.with_(**dict(zip(keys, values)), seed=seed)
                data = params.as_dict()
                text = json.dumps({"maze": self.maze_json, "backend": self.backend,
                                   "params": data}, sort_keys=True)
                yield {"id": hashlib.sha256(text.encode()).hexdigest()[:24],
                       "maze_json": self.maze_json, "backend": self.backend, "params": data}


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; errors are one line, prefixed with the file name."""
    path = Path(path)
    try:
        data = tomllib.loads(read_input(path, "sweep"))
        return _sweep(data, path.parent)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from None
    except InputFileError as error:
        raise ScenarioError(str(error)) from None
    except (ScenarioError, MazeError) as error:
        raise ScenarioError(f"{path}: {error}") from None


def _sweep(data: dict[str, Any], folder: Path) -> Sweep:
    for key in data:
        if key not in _KEYS:
            raise ScenarioError(f"Unknown key {key!r}; expected some of {', '.join(sorted(_KEYS))}")
    if ("maze" in data) == ("scenario" in data):
        raise ScenarioError("Give exactly one of 'maze' and 'scenario'")
    if "scenario" in data:
        local = folder / str(data["scenario"])
        scenario = load_scenario(local if local.is_file() else str(data["scenario"]))
        compiled, base = scenario.compiled, scenario.params
    else:
        local = folder / str(data["maze"])
        compiled = compile_maze(load_maze(local if local.is_file() else str(data["maze"])))
        base = Params()
    base = base.with_(**{k: data[k] for k in _PARAM_KEYS if k in data})
    backend = str(data.get("backend", "model"))
    if backend not in SIMULATORS:
        raise ScenarioError(f"Unknown backend {backend!r}"
                            f"{did_you_mean(backend, SIMULATORS)}; expected one of "
                            f"{', '.join(SIMULATORS)}")
    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise ScenarioError("[grid] must be a table of parameter = [values]")
    for key, values in grid.items():
        if key not in _PARAM_KEYS or key == "seed":
            raise ScenarioError(f"Grid key {key!r} is not a parameter (seeds go in 'seeds')")
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"Grid key {key!r} needs a non-empty list of values")
        for value in values:
            base.with_(**{key: value})        # validates every value up front
    seeds = data.get("seeds", 1)
    if isinstance(seeds, int) and not isinstance(seeds, bool) and 1 <= seeds <= MAX_RUNS:
        seeds = list(range(base.seed, base.seed + seeds))
    if not isinstance(seeds, list) or not seeds or not all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds):
        raise ScenarioError(f"'seeds' must be a positive count (at most {MAX_RUNS}) or a list "
                            f"of seeds, not {seeds!r}")
    runs = len(seeds) * math.prod(len(v) for v in grid.values())
    if runs > MAX_RUNS:
        raise ScenarioError(f"The sweep has {runs} runs; at most {MAX_RUNS} are kept in one "
                            f"database (split it, or use fewer seeds or grid values)")
    return Sweep(dump_maze_json(compiled.maze), backend, base, grid, tuple(seeds))


@functools.lru_cache(maxsize=8)
def _compiled(maze_json: str):
    return compile_maze(parse_maze_json(maze_json))


def run_one(task: dict[str, Any], client: Any = None) -> dict[str, Any]:
    """Run one task (in a worker; or with a Dask ``client``, over every worker of its
    cluster): its summary and trajectory."""
    compiled = _compiled(task["maze_json"])
    params = Params.from_dict(task["params"])
    start = time.perf_counter()
    if client is None:
        history = simulator(task["backend"])(compiled, params)
    else:
        history = simulate_distributed(compiled, params, task["backend"], client=client)
    seconds = time.perf_counter() - start
    on = on_target(history)
    alive = history.alive
    final = float(on[-1] / alive[-1]) if alive[-1] else 0.0
    last = params.targets_at(params.loops, compiled.maze.targets)
    return {**task, "final_alive": int(alive[-1]), "final_on_target": final,
            "convergence_loop": convergence_of(history, last),
            "seconds": seconds,
            "trajectory": [(t, int(a), int(o)) for t, (a, o) in enumerate(zip(alive, on))]}


def run_sweep(sweep: Sweep, db: Path, *, dask: str | None = None, workers: int | None = None,
              spread: bool = False,
              progress: Callable[[int, int], None] | None = None) -> dict[str, int]:
    """Run every task of ``sweep`` that ``db`` does not hold yet and no other live process
    has claimed (docs/formats.md); with ``spread``, on the ``dask`` cluster one run at a
    time, each over all its workers. Returns how many ran now, were there before, are
    held by another process, and how many duplicate grid points were collapsed. An
    interrupt stops at once, keeping every finished run and giving back the other
    claims."""
    version = _version()
    if not dask:                            # (a cluster's size is its own to know)
        if spread:
            raise ScenarioError("--spread runs each run over a cluster's workers: it goes "
                                "with --dask ADDRESS")
        _check_time(sweep, workers or os.cpu_count() or 1)
    tasks = sweep.tasks()
    if spread:
        _check_spread(tasks)
    connection = open_store(db, sweep.identity(), version)
    done = {row[0] for row in connection.execute("SELECT id FROM runs")}
    mine = set(claim(connection, [t["id"] for t in tasks]))
    todo = [t for t in tasks if t["id"] in mine]
    total, already = len(tasks), sum(t["id"] in done for t in tasks)
    report = progress or (lambda finished, of: None)
    finished = already
    report(finished, total)
    written: set[str] = set()
    try:
        results = _dask_results(todo, dask, spread) if dask else _pool_results(todo, workers)
        for result in results:
            write_run(connection, result, version)
            written.add(result["id"])
            finished += 1
            report(finished, total)
    except (KeyboardInterrupt, CellsynthError):
        release(connection, mine - written)
        raise
    except sqlite3.DatabaseError as error:     # a full disk, or the file changed under us
        raise store_error(db, error) from None
    finally:
        connection.close()
    return {"ran": len(todo), "already": already, "held": total - already - len(todo),
            "total": total, "duplicates": sweep.duplicates}


def _check_time(sweep: Sweep, workers: int) -> None:
    """Refuse a sweep whose runs would keep each of ``workers`` processes past the limit
    of one run, counting every run as the grid's costliest (most cells, loops and rho),
    before a run id is made (a million of them take a minute)."""
    runs = len(sweep.seeds) * math.prod(len(values) for values in sweep.grid.values())
    worst = {key: max(sweep.grid.get(key, [getattr(sweep.base, key)]))
             for key in ("cells", "loops", "rho")}
    check_runs(_compiled(sweep.maze_json), sweep.base.with_(**worst), sweep.backend,
               -(-runs // workers), f"This sweep on {workers} worker(s)",
               "seeds or grid points, or more --workers")


def _check_spread(tasks: list[dict[str, Any]]) -> None:
    """Refuse, before any run, a sweep with a run that cannot be one distributed run."""
    for task in tasks:
        check_distributed(_compiled(task["maze_json"]), Params.from_dict(task["params"]),
                          task["backend"], None)


def _version() -> str:
    try:
        return importlib.metadata.version("cellsynth")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _quiet_worker() -> None:
    # Ctrl-C reaches every process of the terminal's group; the parent alone handles it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool_results(tasks: list[dict[str, Any]], workers: int | None) -> Iterator[dict[str, Any]]:
    """Each task's result as its run ends, from ``workers`` local processes. A process
    that dies mid-run (killed, or out of memory) fails the sweep with one line; a
    ``multiprocessing.Pool`` would wait for its run for ever."""
    if not tasks:
        return
    pool = ProcessPoolExecutor(workers or os.cpu_count() or 1, initializer=_quiet_worker,
                               mp_context=multiprocessing.get_context("spawn"))
    try:
        for future in as_completed([pool.submit(run_one, task) for task in tasks]):
            yield future.result()
    except BrokenProcessPool:
        raise ClusterError("A sweep worker process died mid-run (killed, or out of "
                           "memory?); the finished runs are kept: run the sweep again to "
                           "go on") from None
    except BaseException:
        # An interrupt, or the sweep given up: the runs under way stop now, not when they end.
        pool.shutdown(wait=False, cancel_futures=True)
        for child in multiprocessing.active_children():
            child.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _dask_results(tasks: list[dict[str, Any]], address: str,
                  spread: bool = False) -> Iterator[dict[str, Any]]:
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise CellsynthError("--dask needs dask.distributed: pip install 'dask[distributed]'") \
            from None
    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout=10)
        except (OSError, ValueError) as error:     # unreachable, or not an address at all
            raise CellsynthError(f"Cannot reach the Dask scheduler at {address!r}: {error}") \
                from None
    try:
        if spread:
            for task in tasks:
                yield run_one(task, client)
        elif tasks:
            for future in dask_completed(client.map(run_one, tasks, pure=False)):
                yield future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


#: A run's physics as the report groups it: ``loop``, or ``transit`` with its meeting and
#: dwell parameters (SQL over the stored parameters).
_TRANSIT = ("CASE WHEN json_extract(params, '$.physics') = 'transit' THEN "
            "'transit, meet ' || json_extract(params, '$.meet') || ', pairs ' || "
            "json_extract(params, '$.pairs') || ', p_meet ' || json_extract(params, '$.p_meet') "
            "|| ', dwell ' || CASE WHEN json_extract(params, '$.dwell') = 'authors' "
            "THEN 'authors' ELSE json_extract(params, '$.p_dwell') END "
            "ELSE 'loop' END")


def sweep_report(db: Path, plot: Path | None = None,
                 format: str = "text") -> tuple[str, dict[str, Any]]:
    """Summaries per parameter combination (means over seeds) and, with ``plot``, the
    convergence loop against ρ; returns the report in ``format`` and its JSON."""
    check_format(format)
    connection = read_store(db)
    # Runs stored before the credit rule existed have no 'credit' parameter: they ran under
    # what is now called 'region'.
    # Loop runs store no transit parameters (docs/transit.md): their physics reads 'loop'.
    rows = connection.execute(
        "SELECT maze, backend, rho, p_fp, p_fn, p_lost, cells, COUNT(*), AVG(convergence_loop), "
        "SUM(convergence_loop IS NULL), AVG(final_on_target), AVG(final_alive), AVG(seconds), "
        "COALESCE(json_extract(params, '$.credit'), 'region') AS credit, "
        f"{_TRANSIT} AS physics "
        "FROM runs GROUP BY maze, backend, credit, physics, rho, p_fp, p_fn, p_lost, cells "
        "ORDER BY maze, backend, credit, physics, p_fp, p_fn, p_lost, cells, rho").fetchall()
    connection.close()
    names = ("maze", "backend", "rho", "p_fp", "p_fn", "p_lost", "cells", "runs",
             "mean convergence loop", "never converged", "mean on target", "mean alive",
             "mean seconds", "credit", "physics")
    data = {"schema_version": SCHEMA_VERSION, "db": str(db),
            "rows": [dict(zip(names, r)) for r in rows]}
    header = ("maze", "backend", "credit", "physics", "rho", "p_fp", "p_fn", "p_lost", "cells",
              "runs", "conv. loop", "never", "on target", "alive")
    cells = [(str(r[0]), str(r[1]), str(r[13]), str(r[14]), f"{r[2]:g}", f"{r[3]:g}",
              f"{r[4]:g}", f"{r[5]:g}", str(r[6]), str(r[7]),
              "-" if r[8] is None else f"{r[8]:.2f}", str(r[9]), f"{r[10]:.3f}",
              f"{r[11]:.1f}") for r in rows]
    text = format_table(header, cells, format == "markdown")
    if plot is not None and rows:
        _plot(rows, plot)
        text += f"\n\nFigure: {plot}"
    head = f"Sweep {db}: {sum(r[7] for r in rows)} runs"
    if format == "json":
        return json.dumps(data, indent=2), data
    return f"{'# ' * (format == 'markdown')}{head}\n\n{text}", data


def _plot(rows: list[tuple], path: Path) -> None:
    """Mean convergence loop against ρ, a line per configuration, over the runs that
    converged; a point where some runs never did says how many, and a ρ where none did is
    an x on the top edge, so that no run is dropped from the figure unsaid."""
    fig, ax = subplots(figsize=(6, 4))
    groups: dict[tuple, list[tuple[float, float | None, int, int]]] = {}
    for r in rows:
        groups.setdefault((r[0], r[1], r[13], r[3], r[4], r[6], r[14]), []).append(
            (r[2], r[8], r[9], r[7]))
    top = max([r[8] for r in rows if r[8] is not None] or [1.0]) * 1.15
    for (maze, backend, credit, p_fp, p_fn, cells, physics), points in groups.items():
        points.sort()
        done = [(x, y) for x, y, _, _ in points if y is not None]
        line, = ax.plot(*zip(*done) if done else ([], []), marker="o",
                        label=f"{maze} {backend} {credit} p_fp={p_fp:g} p_fn={p_fn:g} "
                              f"M={cells}" + ("" if physics == "loop" else f" ({physics})"))
        for x, y, never, runs in points:
            if y is None:
                ax.plot([x], [top], marker="x", color=line.get_color(), clip_on=False)
            if never:
                ax.annotate(f"{never}/{runs} never", (x, top if y is None else y),
                            textcoords="offset points", xytext=(4, -10), fontsize="x-small",
                            color=line.get_color())
    ax.set_ylim(0, top * 1.05)
    ax.set_xscale("log")
    ax.set_xlabel("ρ")
    ax.set_ylabel("mean convergence loop (runs that converged)")
    ax.set_title("x on the top edge: no run converged", fontsize="small")
    ax.legend(fontsize="small")
    save_figure(fig, path)
