"""One ensemble over many partitions (docs/ensemble.md, "One ensemble over many workers").

The history of a run split into 1, 2, 3 or 4 partitions is the whole run's for its seed,
on model and gate, with loss, decay, flips, several buckets of the matching, the
sequential scheduler and a timer cell; a run stopped after a loop resumes from its
checkpoint, split otherwise, to the same history; what cannot be run is refused before
any work. The partitions run in this process here; on a Dask cluster of worker processes
(a worker killed mid-run among them) in the slow tier.
"""

from __future__ import annotations

import os
import signal

import pytest

from cellsynth.cli import main
from cellsynth.compiler import compile_maze, load_maze, vascular_tree
from cellsynth.sim import ClusterError, Params, ScenarioError, simulator
from cellsynth.sim.engine import simulate_distributed

RUNS = {
    "physics": Params(cells=97, loops=4, seed=5, p_flip=0.05, p_decay=0.3, p_lost=0.1,
                      rho=2.5),
    "buckets": Params(cells=4500, loops=3, seed=2, p_lost=0.05, rho=1.5),
    "sequential": Params(cells=64, loops=4, seed=8, scheduler="sequential", rho=3.0,
                         init_success="zero", p_lost=0.05),
}

_COMPILED: dict = {}


def compiled(maze: str = "circulatory", **cell):
    key = (maze, tuple(sorted(cell.items())))
    if key not in _COMPILED:
        _COMPILED[key] = compile_maze(load_maze(maze)).with_cell(cell)
    return _COMPILED[key]


@pytest.mark.parametrize("run", RUNS)
@pytest.mark.parametrize("backend", ["model", "gate"])
def test_partitions_give_the_whole_runs_history(run, backend):
    cm, p = compiled(), RUNS[run]
    whole = simulator(backend)(cm, p)
    for parts in (1, 2, 3, 4):
        split = simulate_distributed(cm, p, backend, workers=parts, local=True)
        assert split.same(whole), parts


@pytest.mark.parametrize("run", ["buckets", "sequential"])
def test_pairs_met_a_few_at_a_time_give_the_same_history(run):
    # Chunks of 5 pairs: many chunks a segment, and segments that start at odd places.
    from cellsynth.sim.engine import GateBackend
    from cellsynth.sim.engine.cluster import LocalPool, run_partitioned
    cm, p = compiled(), RUNS[run]
    pool = LocalPool(cm, p, GateBackend, 3)
    for part in pool.partitions:
        part.chunk = 5
    assert run_partitioned(cm, p, pool, "gate").same(simulator("gate")(cm, p))


def test_a_timer_cell_split_gives_its_history():
    cm, p = compiled(timer=5), RUNS["physics"]
    whole = simulator("gate")(cm, p)
    assert simulate_distributed(cm, p, "gate", workers=3, local=True).same(whole)


def test_a_resumed_run_equals_an_uninterrupted_one(tmp_path):
    # Stopped after loop 2 (the progress callback raises there); resumed from the folder
    # with another split of the cells.
    cm, p = compiled(), RUNS["physics"].with_(loops=5)
    whole = simulator("gate")(cm, p)

    def stop(t):
        if t == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulate_distributed(cm, p, "gate", workers=2, local=True,
                             checkpoint=tmp_path / "ck", progress=stop)
    assert sorted(f.name for f in (tmp_path / "ck").iterdir()) == [
        "cells-2-0-48.npz", "cells-2-48-97.npz", "record-2.npz", "run.json"]
    resumed = simulate_distributed(cm, p, "gate", workers=3, local=True,
                                   checkpoint=tmp_path / "ck")
    assert resumed.same(whole)


def test_what_cannot_be_distributed_is_refused_before_any_work(tmp_path):
    cm, p = compiled(), RUNS["physics"]
    for backend in ("count", "rtl"):
        with pytest.raises(ScenarioError, match="backend model or gate"):
            simulate_distributed(cm, p, backend, workers=2, local=True)
    with pytest.raises(ScenarioError, match="between 1 and the 97 cells"):
        simulate_distributed(cm, p, "gate", workers=98, local=True)
    with pytest.raises(ScenarioError, match="transit physics"):
        simulate_distributed(cm, Params(cells=50, loops=2, physics="transit"), "gate",
                             workers=2, local=True)
    wide = compile_maze(vascular_tree(4, branching=(3, 3, 3, 2)))        # B = 93
    with pytest.raises(ScenarioError, match="at most 64 bits"):
        simulate_distributed(wide, Params(cells=10, loops=1), "gate", workers=2, local=True)
    with pytest.raises(ScenarioError, match="no netlist, trace, faults"):
        simulator("gate", walks="nodes", workers=2)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(ClusterError, match="is not a checkpoint"):
        simulate_distributed(cm, p, "gate", workers=2, local=True, checkpoint=tmp_path / "other")
    simulate_distributed(cm, p, "gate", workers=2, local=True, checkpoint=tmp_path / "ck")
    with pytest.raises(ClusterError, match="holds another run"):
        simulate_distributed(cm, p.with_(seed=6), "gate", workers=2, local=True,
                             checkpoint=tmp_path / "ck")


def test_the_command_line_runs_and_refuses_distributed_runs(capsys, tmp_path):
    # --workers 1 with a checkpoint runs in this process: the same JSON as without.
    argv = ["simulate", "circulatory", "--backend", "gate", "--cells", "300", "--loops", "3",
            "--format", "json"]
    assert main(argv) == 0
    alone = capsys.readouterr().out
    assert main([*argv, "--workers", "1", "--checkpoint", str(tmp_path / "ck")]) == 0
    assert capsys.readouterr().out == alone
    for extra, says in ((["--checkpoint", str(tmp_path / "x")], "goes with --workers"),
                        (["--workers", "2", "--threads", "2"], "--threads sets one"),
                        (["--workers", "301"], "between 1 and the 300 cells"),
                        (["--workers", "2", "--vcd", str(tmp_path / "w.vcd")], "no netlist")):
        assert main([*argv, *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and says in err[0], (extra, err)


# -- on a Dask cluster of worker processes ------------------------------------------------

def _local_cluster():
    distributed = pytest.importorskip("dask.distributed", reason="needs dask.distributed "
                                      "(pip install 'cellsynth[dask]')")
    return distributed, distributed.LocalCluster(n_workers=2, threads_per_worker=1,
                                                 processes=True, memory_limit=0,
                                                 dashboard_address=":0", silence_logs=40)


@pytest.fixture
def cluster():
    distributed, made = _local_cluster()
    with made, distributed.Client(made) as client:
        yield made, client


@pytest.mark.slow
def test_worker_processes_give_the_whole_runs_history(cluster):
    # Two partitions a worker of the cluster, then three on its two workers; and a
    # cluster made for the run (--workers), under the sequential scheduler.
    made, _ = cluster
    cm, p = compiled(), RUNS["physics"].with_(cells=3000)
    whole = simulator("gate")(cm, p)
    for parts in (None, 3):
        got = simulate_distributed(cm, p, "gate", workers=parts, cluster=made.scheduler_address)
        assert got.same(whole), parts
    assert simulator("model", workers=2)(cm, RUNS["sequential"]).same(
        simulator("model")(cm, RUNS["sequential"]))


@pytest.mark.slow
def test_a_killed_worker_fails_the_run_in_one_line_and_it_resumes(cluster, tmp_path):
    made, client = cluster
    cm, p = compiled(), RUNS["physics"].with_(cells=3000, loops=5)
    whole = simulator("gate")(cm, p)
    pids = client.run(os.getpid)

    def kill(t):
        if t == 2:
            os.kill(next(iter(pids.values())), signal.SIGKILL)

    with pytest.raises(ClusterError, match=r"Worker tcp://\S+ \(partition \d\) was lost"):
        simulate_distributed(cm, p, "gate", cluster=made.scheduler_address,
                             checkpoint=tmp_path / "ck", progress=kill)
    # Its two partitions resume on the workers there are now: when (or whether, under load)
    # the nanny brings the killed one back is Dask's business, not the resume's.
    resumed = simulate_distributed(cm, p, "gate", workers=2, cluster=made.scheduler_address,
                                   checkpoint=tmp_path / "ck")
    assert resumed.same(whole)


@pytest.mark.slow
def test_an_address_with_no_cluster_is_one_line():
    pytest.importorskip("dask.distributed", reason="needs dask.distributed")
    with pytest.raises(ClusterError, match="No Dask scheduler answers at 'tcp://127.0.0.1:9'"):
        simulate_distributed(compiled(), RUNS["physics"], "gate", cluster="tcp://127.0.0.1:9")
