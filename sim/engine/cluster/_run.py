"""A run over partitions: the loop of docs/ensemble.md with its cells split N ways.

:func:`run_partitioned` drives :class:`~._partition.Partition` objects through a
:class:`Pool`, which calls one method on every partition at once and answers their
results in partition order: :class:`LocalPool` holds them in this process (the reference
for the others, and what the tests run fastest), :class:`~._dask.ActorPool` on a Dask
cluster's workers. Whatever the pool and the number of partitions, the history is the
whole run's for its seed, since every draw is indexed by a cell, a bucket or a pair of
the whole run (docs/ensemble.md, "One ensemble over many workers")::

    start; record
    for t in 1..T:
        execute(t)                                  # physics, walks, losses, detections
        matching, per round r:
            bucket(r)   -> pieces (words only) to the buckets' holders
            shuffle(r)  -> each holder's segment of the order: count, first, last word
            pair(r)     -> the pairs meet at their holder; new words back to the pieces
            receive
        sequential: the pairs drawn here, their levels, partners' states, meet
        record      -> merged here
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

from cellsynth.compiler import CompiledMaze

from ..config._params import Params
from ..draws._matching import bucket_bits, pair_levels, random_pairs
from ..draws._stream import loop_keys
from ..state._history import DENSE_BITS, History
from ..state._layout import StateLayout
from ..state._record import HistoryBuilder
from ._checkpoint import Checkpoint
from ._partition import Meetings, Partition, shares_of

__all__ = ["Pool", "LocalPool", "run_partitioned"]


class Pool(Protocol):
    """Partitions somewhere. ``each(method, args)`` calls ``method`` on partition p with
    ``args[p]`` (a tuple), all at once, and returns their results here, in partition order;
    ``spread(method, args)`` does the same where each result is a list with an item for
    every partition, and leaves the items where they were made: item q of partition p's
    is ``spread(...)[p][q]``, a handle that ``each``'s arguments may hold (in lists too),
    and that reaches partition q's call as what it stands for."""

    size: int

    def each(self, method: str, args: Sequence[tuple[Any, ...]]) -> list[Any]: ...

    def spread(self, method: str, args: Sequence[tuple[Any, ...]]) -> list[list[Any]]: ...

    def close(self) -> None: ...


class LocalPool:
    """``parts`` partitions in this process, called in turn."""

    def __init__(self, compiled: CompiledMaze, params: Params, backend: Any,
                 parts: int) -> None:
        self.size = parts
        self.partitions = [Partition(compiled, params, backend, p, parts)
                           for p in range(parts)]

    def each(self, method: str, args: Sequence[tuple[Any, ...]]) -> list[Any]:
        return [getattr(part, method)(*a) for part, a in zip(self.partitions, args)]

    def spread(self, method: str, args: Sequence[tuple[Any, ...]]) -> list[list[Any]]:
        return self.each(method, args)

    def close(self) -> None:
        for part in self.partitions:
            part.close()


def run_partitioned(compiled: CompiledMaze, params: Params, pool: Pool, name: str,
                    progress: Callable[[int], None] | None = None,
                    checkpoint: Checkpoint | None = None) -> History:
    """The history of the run ``params`` whose cells are ``pool``'s partitions (backend
    ``name``, as the history says it); with a ``checkpoint``, each completed loop saved
    there, and a run it holds resumed after its last loop.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> from cellsynth.sim.engine import ModelBackend, simulate
    >>> cm, p = compile_maze(load_maze("two-path")), Params(cells=50, loops=3)
    >>> h = run_partitioned(cm, p, LocalPool(cm, p, ModelBackend, 3), "model")
    >>> bool((h.counts == simulate(cm, p).counts).all())
    True
    """
    N = pool.size
    cells, holders = shares_of(params.cells, N), shares_of(1 << bucket_bits(params.cells), N)
    streams = np.random.SeedSequence(params.seed).spawn(params.loops + 1)
    dense = StateLayout(compiled).B <= DENSE_BITS
    done = checkpoint.loop if checkpoint is not None and checkpoint.loop is not None else -1
    if done >= 0:
        assert checkpoint is not None
        records = checkpoint.records()
        pool.each("restore", [(checkpoint.files(done),)] * N)
    else:
        pool.each("start", [()] * N)
        records = [_merged(pool.each("record", [()] * N), dense)]
        _save(pool, checkpoint, 0, records)
    for t in range(done + 1 if done >= 0 else 1, params.loops + 1):
        alive = sum(pool.each("execute", [(t,)] * N))
        if params.rho > 0.0 and alive >= 2:
            if params.scheduler == "sequential":
                _sequential(pool, params, cells, loop_keys(streams[t]), alive)
            else:
                for r in range(params.rounds):
                    _round(pool, r, holders, alive)
        records.append(_merged(pool.each("record", [()] * N), dense))
        _save(pool, checkpoint, t, records)
        if progress is not None:
            progress(t)
    history = HistoryBuilder(compiled)
    for words, counts in records:
        history.add_words(words, counts)
    return history.build(params, name)


def _save(pool: Pool, checkpoint: Checkpoint | None, t: int,
          records: list[tuple[np.ndarray, np.ndarray]]) -> None:
    if checkpoint is not None:
        pool.each("save", [(str(checkpoint.folder), t)] * pool.size)
        checkpoint.save(t, records)


def _round(pool: Pool, r: int, holders: np.ndarray, alive: int) -> None:
    """One matching round: buckets to their holders, the segments' places in the order,
    the pairs met where they are held and their cells' new words back home."""
    N = pool.size
    pieces = pool.spread("bucket", [(r, holders)] * N)
    segments = pool.each("shuffle", [(r, [pieces[p][q] for p in range(N)]) for q in range(N)])
    del pieces                                # (so that their workers may free them)
    counts = [s[0] for s in segments]
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    before, after = [None] * N, [None] * N
    last = None
    for q in range(N):                      # the nearest cells of the segments beside
        before[q] = last
        last = segments[q][2] if counts[q] else last
    first = None
    for q in reversed(range(N)):
        after[q] = first
        first = segments[q][1] if counts[q] else first
    answers = pool.spread("pair", [(r, int(offsets[q]), alive, before[q], after[q])
                                   for q in range(N)])
    pool.each("receive", [([answers[q][p] for q in range(N)],) for p in range(N)])


def _sequential(pool: Pool, params: Params, cells: np.ndarray, keys: dict[str, np.uint64],
                alive: int) -> None:
    """The sequential scheduler's pairs, drawn here over every alive cell (they need the
    whole sequence to be cut into levels), each level's partners' states fetched and
    its meetings sent to the cells' partitions."""
    N = pool.size
    ids = np.concatenate(pool.each("alive_ids", [()] * N))
    pairs = math.floor(params.rho * alive / 2 + 0.5)
    a, b, listen_a = random_pairs(ids, pairs, keys["first"], keys["second"], keys["listen"])
    for batch in pair_levels(a, b):
        met = np.concatenate([a[batch], b[batch]])
        partner = np.concatenate([b[batch], a[batch]])
        listen = np.concatenate([listen_a[batch], ~listen_a[batch]])
        owner = np.searchsorted(cells, partner, side="right") - 1
        asked = [np.flatnonzero(owner == p) for p in range(N)]
        got = pool.each("words_of", [(partner[i],) for i in asked])
        words = np.empty(len(met), dtype=got[0].dtype)
        for i, w in zip(asked, got):
            words[i] = w
        home = np.searchsorted(cells, met, side="right") - 1
        pool.each("meet", [([Meetings(met[mine], words[mine], listen[mine])],)
                              for mine in (home == p for p in range(N))])


def _merged(records: list[tuple[int, np.ndarray, np.ndarray]],
            dense: bool) -> tuple[np.ndarray, np.ndarray]:
    """The partitions' counts as one loop's distinct words (ascending) and their counts
    (``dense``: each partition's counts of every word)."""
    if dense:
        counts = np.sum([c for _, _, c in records], axis=0)
        occupied = np.flatnonzero(counts)
        return occupied.astype(np.uint64), counts[occupied]
    distinct, where = np.unique(np.concatenate([w for _, w, _ in records]),
                                return_inverse=True)
    counts = np.zeros(len(distinct), dtype=np.int64)
    np.add.at(counts, where, np.concatenate([c for _, _, c in records]))
    return distinct, counts
