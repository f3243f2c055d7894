"""One ensemble over many workers: the front door, which checks a distributed run before any
work, starts or joins the cluster and drives the partitions (docs/ensemble.md, "One
ensemble over many workers")."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from cellsynth.compiler import CompiledMaze

from .._errors import ClusterError, ScenarioError
from .._resources import available_memory, check_resources, estimate
from ..backends._model import ModelBackend
from ..backends.gate._backend import GateBackend
from ..config._params import Params, check_targets
from ..state._history import History
from ..state._layout import WORD_BITS, StateLayout
from ..walks._choice import walks_for
from ._checkpoint import Checkpoint, run_identity
from ._dask import ActorPool, dask_client
from ._run import LocalPool, run_partitioned

__all__ = ["simulate_distributed", "DISTRIBUTED_BACKENDS", "check_distributed"]

#: The backends a distributed run takes, by name.
DISTRIBUTED_BACKENDS: dict[str, Any] = {"model": ModelBackend, "gate": GateBackend}


def check_distributed(compiled: CompiledMaze, params: Params, backend: str,
                      workers: int | None) -> None:
    """Refuse, with one line, a distributed run that cannot be made."""
    if backend not in DISTRIBUTED_BACKENDS:
        raise ScenarioError(f"A distributed run takes backend model or gate, not {backend!r} "
                            f"(count space is one table; rtl runs a few cells in one process)")
    if params.transit:
        raise ScenarioError("A distributed run follows the loop model; transit physics runs in "
                            "one process")
    if StateLayout(compiled).B > WORD_BITS:
        raise ScenarioError(f"A distributed run takes cells of at most {WORD_BITS} bits; this "
                            f"maze's has {StateLayout(compiled).B}")
    if workers is not None and not 1 <= workers <= params.cells:
        raise ScenarioError(f"--workers {workers!r} must be between 1 and the "
                            f"{params.cells} cells")
    check_targets(compiled, params)


#: A distributed run's memory at its peak, as a multiple of a whole run's in one process:
#: during a round each partition also holds its cells' places and words on their way out,
#: and as a holder the words it was sent and the places that undo their shuffle
#: (docs/performance.md, "One ensemble over many workers").
IN_FLIGHT = 1.6
#: A worker process's own memory, cells aside (Python, numpy, numba, Dask).
WORKER_BYTES = 300 * 2**20


def _check_memory(compiled: CompiledMaze, params: Params, backend: str,
                  workers: int) -> None:
    """Refuse a run on ``workers`` of this machine's worker processes that would not fit
    its memory."""
    how = walks_for(compiled, params.credit, "auto", None)
    check_resources(compiled, params, backend, how.slots, how.kind)
    need = (IN_FLIGHT * estimate(compiled, params, backend, how.slots, how.kind).bytes
            + workers * WORKER_BYTES)
    if need > 0.8 * available_memory():
        raise ScenarioError(f"This run over local workers needs about {need / 2**30:.1f} GiB "
                            f"of memory at its peak ({params.cells} cells), more than this "
                            f"machine has free ({available_memory() / 2**30:.1f} GiB): run it "
                            f"on a cluster (--cluster), or with fewer cells")


def simulate_distributed(compiled: CompiledMaze, params: Params, backend: str = "gate", *,
                         workers: int | None = None, cluster: str | None = None,
                         checkpoint: str | Path | None = None, local: bool = False,
                         client: Any = None,
                         progress: Callable[[int], None] | None = None) -> History:
    """Run one ensemble of ``params.cells`` cells over ``workers`` partitions: on as many
    local worker processes (a Dask ``LocalCluster`` made for the run), on the existing Dask
    cluster at ``cluster`` or of the Dask ``client`` (one partition a worker unless
    ``workers`` says), or with ``local`` all in this process. The history is the one
    :func:`~cellsynth.sim.engine.simulate` gives for the seed, whatever the number of
    partitions. With ``checkpoint``, a folder that keeps the last completed loop: the run
    resumes from it.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from cellsynth.sim.engine import simulate
    >>> cm, p = compile_maze(load_maze("circulatory")), Params(cells=300, loops=3)
    >>> h = simulate_distributed(cm, p, "gate", workers=3, local=True)
    >>> h.same(simulate(cm, p, GateBackend))
    True
    """
    check_distributed(compiled, params, backend, workers)
    if cluster is None and client is None:
        _check_memory(compiled, params, backend, workers or 1)
    factory = DISTRIBUTED_BACKENDS[backend]
    saved = (Checkpoint(checkpoint, run_identity(compiled, params, backend))
             if checkpoint is not None else None)
    if local or (cluster is None and client is None and workers in (None, 1)):
        pool: Any = LocalPool(compiled, params, factory, workers or 1)
        try:
            return run_partitioned(compiled, params, pool, backend, progress, saved)
        finally:
            pool.close()
    if client is not None:
        return _on(client, compiled, params, backend, workers, progress, saved)
    with dask_client(workers, cluster) as made:
        return _on(made, compiled, params, backend, workers, progress, saved)


def _on(client: Any, compiled: CompiledMaze, params: Params, backend: str,
        workers: int | None, progress: Callable[[int], None] | None,
        saved: Checkpoint | None) -> History:
    """The run over ``workers`` partitions (or one a worker) of ``client``'s cluster."""
    parts = workers or len(client.scheduler_info()["workers"])
    if parts > params.cells:
        raise ClusterError(f"The cluster's {parts} workers are more than the "
                           f"{params.cells} cells")
    pool = ActorPool(client, compiled, params, DISTRIBUTED_BACKENDS[backend], parts)
    try:
        return run_partitioned(compiled, params, pool, backend, progress, saved)
    finally:
        pool.close()
