"""One partition of a distributed ensemble: a share of the cells, its stages, its buckets.

A run of M cells over N partitions gives partition p the cells [p·M/N, (p+1)·M/N) and
buckets [p·K/N, (p+1)·K/N) of the matching's K = 2^k (docs/ensemble.md, "One ensemble over
many workers"). Its cells stay in its backend; every draw is indexed by the run's index of
the cell it decides, so a partition draws exactly what a whole run draws for its cells:

- :meth:`Partition.start`, :meth:`Partition.execute`: the initial states, then a loop's
  physics, timers, fresh codes, walks, losses and detections, of its cells alone;
- :meth:`Partition.bucket`: a round's matching keys of its alive cells, their ids and
  states cut by the partition that holds each bucket;
- :meth:`Partition.shuffle`, :meth:`Partition.pair`: as the holder of some buckets, their
  cells from every partition, shuffled, then paired with their neighbours in the whole
  order (its segment's first and last partner from the segments beside it);
- :meth:`Partition.receive`: its cells' meetings, each with its partner's state;
- :meth:`Partition.record`: the counts of its alive cells' words;
- :meth:`Partition.save`, :meth:`Partition.restore`: its cells in a checkpoint folder.

Nothing here knows where a partition runs: :mod:`._run` calls the methods in turn, on
partitions in its own process or on a cluster's workers.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from cellsynth.compiler import CompiledMaze

from .._errors import ClusterError
from .._execution import Execution
from .._jit import jit
from ..config._params import Params
from ..draws._matching import bucket_bits, buckets_of, round_keys, shuffle_buckets
from ..draws._stream import coin, loop_keys, uniform
from ..harness._stages import Ensemble, home, initial_states, physics, tick, walk_and_detect
from ..state._history import DENSE_BITS
from ..state._layout import StateLayout
from ..state._record import count_words
from ..walks._choice import walks_for
from ..walks._protocol import Conditions

__all__ = ["Partition", "Piece", "Meetings", "shares_of", "CHUNK"]

#: Cells whose meetings one small backend applies at a time (a constant memory).
CHUNK = 1 << 20


def shares_of(total: int, parts: int) -> np.ndarray:
    """Where each of ``parts`` equal shares of ``total`` items starts, and the end:
    (parts + 1,) int64, share p ``[s[p], s[p + 1])``.

    >>> shares_of(10, 3).tolist()
    [0, 3, 6, 10]
    """
    return np.array([p * total // parts for p in range(parts + 1)], dtype=np.int64)


class Piece(NamedTuple):
    """Cells on their way to the partition holding their buckets: ``ids`` (n,), the run's
    indices, grouped by bucket and ascending in each; ``starts`` (b + 1,) int64, the
    holder's bucket j as ``ids[starts[j]:starts[j + 1]]``; ``words`` (n,), their state
    words."""

    ids: np.ndarray
    starts: np.ndarray
    words: np.ndarray


class Meetings(NamedTuple):
    """Meetings for one partition's cells: ``cells`` (n,), the run's indices; ``partners``
    (n,), each partner's state word; ``listen`` (n,) bool, whether the cell listens."""

    cells: np.ndarray
    partners: np.ndarray
    listen: np.ndarray


@jit()
def _merge(gathered, starts, each, firsts):  # pragma: no cover
    """The places in the pieces' concatenation (piece p's at ``firsts[p]``, its bucket j
    at ``each[p, j]``..``each[p, j + 1]``) bucket by bucket, each bucket's piece by piece;
    ``starts`` (buckets + 1,) each bucket's first place."""
    P, buckets = each.shape[0], each.shape[1] - 1
    for j in range(buckets):
        starts[j + 1] = starts[j]
        for p in range(P):
            starts[j + 1] += each[p, j + 1] - each[p, j]
    for j in range(buckets):
        at = starts[j]
        for p in range(P):
            for i in range(firsts[p] + each[p, j], firsts[p] + each[p, j + 1]):
                gathered[at] = i
                at += 1


class _Pairing(NamedTuple):
    """A holder's segment in the whole order: its first position, the order's length,
    each pair's chance to meet (a round's ρ/⌈ρ⌉) and the round's listen and meet keys."""

    offset: np.int64
    total: np.int64
    q: float
    listen_key: np.uint64
    meet_key: np.uint64


@jit()
def _meets(plan, i):  # pragma: no cover
    """Whether the cell at place i of the segment meets: its partner is in the order, and
    its pair's draw is below q."""
    g = plan.offset + i
    return (g ^ 1) < plan.total and (plan.q >= 1.0 or uniform(plan.meet_key, g >> 1) < plan.q)


@jit()
def _count_meetings(owner, starts, ids, plan, cells):  # pragma: no cover
    # Each cell's partition by a binary search of the few boundaries, and each partition's
    # count of meeting cells.
    for i in range(len(ids)):
        lo, hi = 0, len(cells) - 2
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if cells[mid] <= ids[i]:
                lo = mid
            else:
                hi = mid - 1
        owner[i] = lo
        starts[lo + 1] += _meets(plan, i)
    for p in range(len(starts) - 1):
        starts[p + 1] += starts[p]


@jit()
def _fill_meetings(met, partner, listen, fill, owner, ids, words, outside,
                   plan):  # pragma: no cover
    # The partner is the neighbour in the order (place i ^ 1 of the whole), from the
    # segments beside at the two ends; a pair's first listens on its coin.
    n = len(ids)
    for i in range(n):
        if not _meets(plan, i):
            continue
        g = plan.offset + i
        j = (g ^ 1) - plan.offset
        at = fill[owner[i]]
        met[at] = ids[i]
        partner[at] = outside[0] if j < 0 else outside[1] if j >= n else words[j]
        listen[at] = coin(plan.listen_key, g >> 1) ^ ((g & 1) == 1)
        fill[owner[i]] += 1


class Partition:
    """Partition ``index`` of ``parts`` of a run of ``params.cells`` cells on backend
    ``backend`` (a factory, :data:`~cellsynth.sim.engine.BACKENDS`), with ``threads``
    threads for its kernels."""

    def __init__(self, compiled: CompiledMaze, params: Params, backend: Any, index: int,
                 parts: int, threads: int = 1) -> None:
        self.compiled, self.params, self.factory = compiled, params, backend
        self.layout = StateLayout(compiled)
        cells = shares_of(params.cells, parts)
        self.first, self.end = int(cells[index]), int(cells[index + 1])
        self.bits = bucket_bits(params.cells)
        buckets = shares_of(1 << self.bits, parts)
        self.buckets = (int(buckets[index]), int(buckets[index + 1]))
        self.execution = Execution(threads=threads)
        self.cells = backend(compiled, self.end - self.first, execution=self.execution)
        self.walks = walks_for(compiled, params.credit, "auto", None)
        self.streams = np.random.SeedSequence(params.seed).spawn(params.loops + 1)
        self.ensemble = Ensemble(np.ones(self.end - self.first, dtype=bool), self.first)
        self.keys = loop_keys(self.streams[0])
        self.segment: tuple[np.ndarray, np.ndarray] | None = None
        self.started = False
        self._scratch: tuple[Any, int] | None = None
        #: The type of the run's cell indices: int32 up to 2^31 cells.
        self.id_type = np.int32 if params.cells < 1 << 31 else np.int64

    def start(self) -> None:
        """The initial states of its cells, brought in as hardware starts them."""
        with self.execution.running(self.end - self.first):
            self.cells.initialize(initial_states(self.compiled, self.params, self.streams[0],
                                                 (self.first, self.end)))
        self.started = True

    def execute(self, t: int) -> int:
        """Loop ``t``'s physics, timers, fresh codes, walks, losses and detections of its
        cells (docs/ensemble.md, "One loop"). Returns its alive cells' count."""
        if not self.started:          # a cluster made it again, from nothing, on a new worker
            raise ClusterError(f"Partition of cells {self.first}..{self.end - 1} lost its "
                               f"cells with its worker")
        p, lay, ens = self.params, self.layout, self.ensemble
        self.keys = keys = loop_keys(self.streams[t])
        now = Conditions(p.targets_at(t, self.compiled.maze.targets), p.p_fp, p.p_fn,
                         p.p_lost)
        with self.execution.running(self.end - self.first):
            physics(self.cells, lay, p, keys, ens)
            tick(self.cells, self.compiled)
            home(self.cells, self.compiled, lay, ens.ids(), keys["rand"], self.first)
            walk_and_detect(self.cells, self.walks, ens, now, keys)
        return len(ens.ids())

    def alive_ids(self) -> np.ndarray:
        """Its alive cells' indices in the run, ascending, (n,) of :attr:`ids`' type."""
        ids: np.ndarray = self.ensemble.ids().astype(self.id_type)
        ids += self.first
        return ids

    def words_of(self, ids: np.ndarray) -> np.ndarray:
        """The state words of its cells ``ids`` (n,), the run's indices."""
        return self.cells.words()[np.asarray(ids, dtype=np.int64) - self.first]

    def bucket(self, r: int, holders: np.ndarray) -> list[Piece]:
        """Round ``r``'s buckets of its alive cells, cut into one :class:`Piece` for each
        partition, by where ``holders`` ((parts + 1,) int64, as :func:`shares_of`) puts
        each partition's first bucket."""
        key = round_keys(self.keys, r)[0]
        order, starts = buckets_of(self.alive_ids(), key, self.bits)
        words = self.words_of(order)
        pieces = []
        for q in range(len(holders) - 1):
            lo, hi = int(starts[holders[q]]), int(starts[holders[q + 1]])
            pieces.append(Piece(order[lo:hi], starts[holders[q]:holders[q + 1] + 1] - lo,
                                words[lo:hi]))
        return pieces

    def shuffle(self, r: int, pieces: list[Piece]) -> tuple[int, Any, Any]:
        """As the holder of its buckets: their cells from every partition's ``pieces`` (in
        partition order, so a bucket's cells are ascending), each bucket shuffled. Returns
        the count of its segment of the matching's order, and its first and last cells as
        (id, word) (None where empty), for the segments beside it."""
        buckets = self.buckets[1] - self.buckets[0]
        ids = np.concatenate([p.ids for p in pieces])
        words = np.concatenate([p.words for p in pieces])
        each = np.array([p.starts for p in pieces], dtype=np.int64).reshape(len(pieces), -1)
        firsts = np.concatenate([[0], np.cumsum([len(p.ids) for p in pieces])])
        gathered: np.ndarray = np.empty(len(ids), dtype=np.int32 if len(ids) < 1 << 31
                                        else np.int64)
        starts = np.zeros(buckets + 1, dtype=np.int64)
        _merge(gathered, starts, each, firsts.astype(np.int64))
        shuffle_buckets(gathered, starts, round_keys(self.keys, r)[1], self.buckets[0])
        words = words[gathered]
        ids = ids[gathered]
        del gathered
        self.segment = (ids, words)
        n = len(ids)
        if not n:
            return 0, None, None
        ids = self.segment[0]
        return n, (int(ids[0]), words[0]), (int(ids[-1]), words[-1])

    def pair(self, r: int, offset: int, total: int, before: Any, after: Any,
             cells: np.ndarray) -> list[Meetings]:
        """As the holder of its segment, at positions ``offset``.. of the whole order of
        ``total`` cells: pair q is positions (2q, 2q + 1), its meeting and who listens
        drawn for q as :func:`~cellsynth.sim.engine.draws.meetings` draws pair q; ``before`` and
        ``after`` are the cells (id, word) just outside the segment. Returns each
        partition's :class:`Meetings` (``cells`` (parts + 1,), as :func:`shares_of`)."""
        if self.segment is None:
            raise ClusterError("A pairing asked of a partition that holds no segment")
        ids, words = self.segment
        self.segment = None
        n = len(ids)
        if not n:
            return [Meetings(ids, words, np.zeros(0, bool)) for _ in range(len(cells) - 1)]
        _, listen_key, meet_key = round_keys(self.keys, r)[1:]
        outside = np.array([before[1] if before is not None else 0,
                            after[1] if after is not None else 0], dtype=words.dtype)
        owner = np.empty(n, dtype=np.int32)
        starts = np.zeros(len(cells), dtype=np.int64)
        plan = _Pairing(np.int64(offset), np.int64(total),
                        self.params.rho / self.params.rounds, listen_key, meet_key)
        _count_meetings(owner, starts, ids, plan, cells)
        met = np.empty(int(starts[-1]), dtype=ids.dtype)
        partner, listen = np.empty(len(met), dtype=words.dtype), np.empty(len(met), bool)
        _fill_meetings(met, partner, listen, starts.copy(), owner, ids, words, outside, plan)
        return [Meetings(met[a:b], partner[a:b], listen[a:b])
                for a, b in zip(starts[:-1], starts[1:])]

    def receive(self, meetings: list[Meetings]) -> None:
        """One encounter clock edge on which its cells in ``meetings`` meet their partners'
        states: each cell and a copy of its partner meet in a backend of their own (so each
        answers as its circuit would to that partner; :data:`CHUNK` cells at a time), and
        the cell takes its new state."""
        cells = np.concatenate([m.cells for m in meetings])
        if not len(cells):
            return
        cells -= cells.dtype.type(self.first)              # (in place: the run's type)
        partners = np.concatenate([m.partners for m in meetings])
        listen = np.concatenate([m.listen for m in meetings])
        words = self.cells.words().copy()
        for lo in range(0, len(cells), CHUNK):
            mine, k = cells[lo:lo + CHUNK], len(cells[lo:lo + CHUNK])
            pairs, half = self._pairs(k)
            both = np.zeros(2 * half, dtype=words.dtype)
            both[:k], both[half:half + k] = words[mine], partners[lo:lo + k]
            pairs.load(self.layout.from_words(both))
            pairs.encounter(np.arange(k), np.arange(half, half + k), listen[lo:lo + k])
            words[mine] = pairs.words()[:k]
        self.cells.load(self.layout.from_words(words))

    def _pairs(self, k: int) -> tuple[Any, int]:
        """A backend of 2·h cells for k <= h meetings (h a power of two, at most
        :data:`CHUNK`), kept from round to round: the cells at 0.. and their partners at
        h.., the rest word 0 and meeting no one."""
        half = min(CHUNK, 1 << max(0, k - 1).bit_length())
        if self._scratch is None or self._scratch[1] < half:
            self._scratch = (self.factory(self.compiled, 2 * half, execution=self.execution),
                             half)
        return self._scratch

    def record(self) -> tuple[int, np.ndarray, np.ndarray]:
        """Its alive cells: their count, and their distinct state words (ascending, uint64)
        with the cells of each; up to :data:`~cellsynth.sim.engine.state.DENSE_BITS` bits,
        every word's count instead (and no words)."""
        words, alive = self.cells.words(), self.ensemble.alive
        if self.layout.B <= DENSE_BITS:
            return int(alive.sum()), np.empty(0, np.uint64), count_words(
                words, alive, 1 << self.layout.B)
        distinct, counts = np.unique(words[alive].astype(np.uint64), return_counts=True)
        return int(alive.sum()), distinct, counts.astype(np.int64)

    def save(self, folder: str, t: int) -> None:
        """Its cells' states and which are alive after loop ``t``, as
        ``cells-<t>-<first>-<end>.npz`` in ``folder`` (written whole, then renamed)."""
        states = self.cells.read()
        path = Path(folder) / f"cells-{t}-{self.first}-{self.end}.npz"
        with open(path.with_suffix(".tmp"), "wb") as out:
            np.savez(out, fields=states.fields, success=states.success,
                     alive=self.ensemble.alive)
        os.replace(path.with_suffix(".tmp"), path)

    def restore(self, files: list[tuple[str, int, int]]) -> None:
        """Its cells as saved after a loop, from the files ``files`` ((path, first, end),
        saved by partitions of any split of the run) that overlap its share."""
        states, alive = self.layout.empty(self.end - self.first), self.ensemble.alive
        for path, first, end in files:
            lo, hi = max(first, self.first), min(end, self.end)
            if lo < hi:
                with np.load(path) as saved:
                    states.fields[lo - self.first:hi - self.first] = saved["fields"][
                        lo - first:hi - first]
                    states.success[lo - self.first:hi - self.first] = saved["success"][
                        lo - first:hi - first]
                    alive[lo - self.first:hi - self.first] = saved["alive"][lo - first:hi - first]
        self.cells.load(states)
        self.ensemble.lost_some()
        self.started = True

    def close(self) -> None:
        self.cells.close()
