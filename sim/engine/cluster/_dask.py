"""Partitions on a Dask cluster's workers: each a Dask actor, pinned to one worker.

:class:`ActorPool` places partition p on worker p mod W (an actor keeps its state where it
was made: the cells never move), and calls each method on every actor at once, as a task
on the actor's worker. Small results (counts, a segment's ends) come back to the process
that drives the run; the pieces one partition sends another stay on the worker that made
them until the receiving task fetches them from there (docs/ensemble.md, "One ensemble
over many workers", says what crosses the network). A worker lost mid-run fails the run
with one line naming it (:class:`~cellsynth.sim.engine.ClusterError`); a run with a
checkpoint folder resumes from its last completed loop.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from cellsynth.compiler import CompiledMaze

from .._errors import ClusterError
from ..config._params import Params
from ._partition import Partition

__all__ = ["ActorPool", "dask_client"]

#: Seconds a cluster's address has to answer before the run is refused.
CONNECT_TIMEOUT = 10
#: Half-seconds a failed call waits for the scheduler to name a lost worker.
LOST_POLLS = 10
#: Seconds between a worker's checks that the actor a call waits on still lives.
ACTOR_POLL = 5.0


@contextlib.contextmanager
def dask_client(workers: int | None, address: str | None) -> Iterator[Any]:
    """A Dask client: of a cluster of ``workers`` local worker processes made for the run
    (one thread each for the scheduler's tasks; the kernels share the CPUs), or of the
    existing cluster at ``address``. Closed (and a local cluster stopped) after."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ClusterError("A distributed run needs dask.distributed: pip install "
                           "'cellsynth[dask]'") from None
    cluster = None
    try:
        if address is None:
            # No memory limit: Dask would pause, then kill, a worker whose actor's cells
            # pass a share of the machine, which is what a large run is.
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   memory_limit=0, dashboard_address=":0", silence_logs=40)
            client = Client(cluster)
        else:
            try:
                client = Client(address, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as error:
                raise ClusterError(f"No Dask scheduler answers at {address!r} within "
                                   f"{CONNECT_TIMEOUT} s ({type(error).__name__})") from None
        try:
            yield client
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _call(actor: Any, method: str, *args: Any) -> Any:
    """A task on the actor's own worker: its method called there, so that the result stays
    in that worker's memory until a task elsewhere asks for it. Fails if the actor is let go
    meanwhile (its run given up, or the process driving it gone)."""
    from dask.distributed import get_worker

    # Dask never answers a call that reaches an actor already let go, and this task holds
    # one of the worker's threads while it waits: without the check the worker would run
    # nothing again.
    answer, worker = getattr(actor, method)(*args), get_worker()
    while True:
        try:
            return answer.result(timeout=ACTOR_POLL)
        except TimeoutError:
            if actor.key not in worker.state.actors:
                raise ClusterError(f"Partition actor {actor.key!r} was let go during "
                                   f"{method!r}") from None


def _threads(client: Any, where: list[str]) -> list[int]:
    """Threads for each partition's kernels: its machine's CPUs shared among the
    partitions placed on that machine (workers on one host share its cores)."""
    cpus = client.run(os.cpu_count)
    host = {w: w.rpartition(":")[0] for w in cpus}
    sharing = Counter(host[w] for w in where)
    return [max(1, (cpus[w] or 1) // sharing[host[w]]) for w in where]


class ActorPool:
    """``parts`` partitions of a run as actors on ``client``'s workers. Each call is a task
    on the partition's worker that calls its actor; what :meth:`spread` leaves are the
    items of those tasks' results, so that the pieces a partition sends another go from
    worker to worker, never through this process. ``kind`` makes each actor, called as
    :class:`~._partition.Partition` is (the exchange benchmark gives its own)."""

    def __init__(self, client: Any, compiled: CompiledMaze, params: Params, backend: Any,
                 parts: int, kind: Callable[..., Any] = Partition) -> None:
        workers = sorted(client.scheduler_info()["workers"])
        if not workers:
            raise ClusterError("The Dask cluster has no workers")
        self.size, self.client = parts, client
        self.where = [workers[p % len(workers)] for p in range(parts)]
        threads = _threads(client, self.where)
        # The futures are kept: an actor lives only as long as its future is held.
        self._made = [client.submit(kind, compiled, params, backend, p, parts,
                                    threads[p], actor=True, workers=[w], pure=False)
                      for p, w in enumerate(self.where)]
        self.actors = self._results(self._made, "start")

    def _tasks(self, method: str, args: Sequence[tuple[Any, ...]]) -> list[Any]:
        return [self.client.submit(_call, actor, method, *a, workers=[w], pure=False,
                                   allow_other_workers=False)
                for actor, w, a in zip(self.actors, self.where, args)]

    def each(self, method: str, args: Sequence[tuple[Any, ...]]) -> list[Any]:
        return self._results(self._tasks(method, args), method)

    def spread(self, method: str, args: Sequence[tuple[Any, ...]]) -> list[list[Any]]:
        from operator import getitem
        made = self._tasks(method, args)
        self._results([self.client.submit(len, f, pure=False) for f in made], method)
        return [[self.client.submit(getitem, f, q, workers=[w], pure=False)
                 for q in range(self.size)] for f, w in zip(made, self.where)]

    def _results(self, futures: list[Any], method: str) -> list[Any]:
        from dask.distributed import wait

        # Every call ends before any is let go: a call dropped while it runs (its sibling on
        # a lost worker failed first) holds its worker's thread waiting on an actor that is
        # then released, and the next run on that worker never starts.
        wait(futures)
        try:
            return [future.result() for future in futures]
        except Exception as error:
            lost = self._lost()
            if not lost:
                raise
            parts = [p for p, w in enumerate(self.where) if w == lost[0]]
            raise ClusterError(f"Worker {lost[0]} (partition {', '.join(map(str, parts))}) "
                               f"was lost during {method!r}: {type(error).__name__}") from None

    def _lost(self) -> list[str]:
        """The run's workers the scheduler no longer has, waiting a little for it to see a
        failed call's cause (a worker's death reaches it by its closed connection)."""
        for _ in range(LOST_POLLS):
            try:
                known = self.client.scheduler_info()["workers"]
            except Exception:
                known = {}
            lost = sorted({w for w in self.where if w not in known})
            if lost:
                return lost
            time.sleep(0.5)
        return []

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.each("close", [()] * self.size)
