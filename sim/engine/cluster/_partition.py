"""One partition of a distributed ensemble: a share of the cells, its stages, its buckets.

A run of M cells over N partitions gives partition p the cells [p·M/N, (p+1)·M/N) and
buckets [p·K/N, (p+1)·K/N) of the matching's K = 2^k (docs/ensemble.md, "One ensemble over
many workers"). Its cells stay in its backend; every draw is indexed by the run's index of
the cell it decides, so a partition draws exactly what a whole run draws for its cells:

- :meth:`Partition.start`, :meth:`Partition.execute`: the initial states, then a loop's
  physics, timers, fresh codes, walks, losses and detections, of its cells alone;
- :meth:`Partition.bucket`: a round's matching keys of its alive cells, their state words
  cut by the partition that holds each bucket (which cells they are stays here);
- :meth:`Partition.shuffle`, :meth:`Partition.pair`: as the holder of some buckets, their
  cells' words from every partition, shuffled, then paired with their neighbours in the
  whole order (its segment's first and last partner from the segments beside it) and met
  there; each piece answered with its cells' new words;
- :meth:`Partition.receive`: its cells' new words, from every holder;
- :meth:`Partition.meet`: the sequential scheduler's meetings, each with its partner's
  state;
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
from ..draws._matching import (
    bucket_bits,
    buckets_of,
    pair_meets,
    round_keys,
    shuffle_buckets,
)
from ..draws._stream import coin, loop_keys
from ..harness._stages import Ensemble, home, initial_states, physics, tick, walk_and_detect
from ..state._history import DENSE_BITS
from ..state._layout import StateLayout
from ..state._record import count_words
from ..walks._choice import walks_for
from ..walks._protocol import Conditions

__all__ = ["Partition", "Piece", "Meetings", "shares_of", "CHUNK"]

#: Pairs (or, under the sequential scheduler, meeting cells) one small backend meets at a
#: time: a constant memory.
CHUNK = 1 << 20


def shares_of(total: int, parts: int) -> np.ndarray:
    """Where each of ``parts`` equal shares of ``total`` items starts, and the end:
    (parts + 1,) int64, share p ``[s[p], s[p + 1])``.

    >>> shares_of(10, 3).tolist()
    [0, 3, 6, 10]
    """
    return np.array([p * total // parts for p in range(parts + 1)], dtype=np.int64)


class Piece(NamedTuple):
    """Cells on their way to the partition holding their buckets: ``starts`` (b + 1,)
    int64, the holder's bucket j as ``words[starts[j]:starts[j + 1]]``; ``words`` (n,),
    the cells' state words, bucket by bucket and in each ascending by cell. Nothing names
    the cells: the holder answers a piece with its cells' new words in the same order."""

    starts: np.ndarray
    words: np.ndarray


class Meetings(NamedTuple):
    """Meetings for one partition's cells: ``cells`` (n,), the run's indices; ``partners``
    (n,), each partner's state word; ``listen`` (n,) bool, whether the cell listens."""

    cells: np.ndarray
    partners: np.ndarray
    listen: np.ndarray


@jit()
def _gather(out, words, places):  # pragma: no cover
    """``out[i] = words[places[i]]``: numpy's fancy indexing widens int32 places first."""
    for i in range(len(places)):
        out[i] = words[places[i]]


@jit()
def _scatter(out, places, words):  # pragma: no cover
    """``out[places[i]] = words[i]``."""
    for i in range(len(places)):
        out[places[i]] = words[i]


def _taken(words: np.ndarray, places: np.ndarray) -> np.ndarray:
    """``words[places]`` (n,), compiled."""
    out = np.empty(len(places), dtype=words.dtype)
    _gather(out, words, places)
    return out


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
    """A holder's segment in the whole order: its first position, its length, the order's
    length, each pair's chance to meet (a round's ρ/⌈ρ⌉), the round's listen and meet keys,
    and the words of the cells just outside the segment (0 where there are none)."""

    offset: np.int64
    n: np.int64
    total: np.int64
    q: float
    listen_key: np.uint64
    meet_key: np.uint64
    outside: np.ndarray


@jit()
def _fill_pairs(both, half, slots, listen, words, plan, pairs):  # pragma: no cover
    """The pairs ``pairs`` = (first, end) of the whole order (pair Q: positions 2Q and
    2Q + 1) in a backend's words: pair first + k's cells at k and half + k, from the
    segment ``words`` or the cells outside it. The meeting ones' k in ``slots``, whether
    each one's first listens in ``listen``; returns their count."""
    m = 0
    for Q in range(pairs[0], pairs[1]):
        k = Q - pairs[0]
        a = 2 * Q - plan.offset
        both[k] = plan.outside[0] if a < 0 else words[a]
        both[half + k] = plan.outside[1] if a + 1 >= plan.n else words[a + 1]
        if 2 * Q + 1 < plan.total and pair_meets(plan.q, plan.meet_key, Q):
            slots[m] = k
            listen[m] = coin(plan.listen_key, Q)
            m += 1
    return m


@jit()
def _take_pairs(new, met, half, plan, pairs):  # pragma: no cover
    """The segment's cells of pairs ``pairs`` = (first, end) take their words after the
    edge, ``met`` (the backend's words, laid out as :func:`_fill_pairs` put them)."""
    for Q in range(pairs[0], pairs[1]):
        k = Q - pairs[0]
        a = 2 * Q - plan.offset
        if a >= 0:
            new[a] = met[k]
        if a + 1 < plan.n:
            new[a + 1] = met[half + k]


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
        self.segment: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.sent: np.ndarray | None = None
        self.started = False
        self._scratch: tuple[Any, int] | None = None
        #: Pairs met at a time in the kept small backend (:data:`CHUNK`).
        self.chunk = CHUNK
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
        """Its alive cells' indices in the run, ascending, (n,) of :attr:`id_type`."""
        ids: np.ndarray = self.ensemble.ids().astype(self.id_type)
        ids += self.first
        return ids

    def words_of(self, ids: np.ndarray) -> np.ndarray:
        """The state words of its cells ``ids`` (n,), the run's indices."""
        ids = np.asarray(ids)
        return _taken(self.cells.words(), ids - ids.dtype.type(self.first))

    def bucket(self, r: int, holders: np.ndarray) -> list[Piece]:
        """Round ``r``'s buckets of its alive cells, cut into one :class:`Piece` for each
        partition, by where ``holders`` ((parts + 1,) int64, as :func:`shares_of`) puts
        each partition's first bucket. Which cells they are is kept here, for
        :meth:`receive`."""
        key = round_keys(self.keys, r)[0]
        order, starts = buckets_of(self.alive_ids(), key, self.bits)
        order -= order.dtype.type(self.first)            # (in place: the cells' places here)
        self.sent = order
        words = _taken(self.cells.words(), order)
        pieces = []
        for q in range(len(holders) - 1):
            lo, hi = int(starts[holders[q]]), int(starts[holders[q + 1]])
            pieces.append(Piece(starts[holders[q]:holders[q + 1] + 1] - lo, words[lo:hi]))
        return pieces

    def shuffle(self, r: int, pieces: list[Piece]) -> tuple[int, Any, Any]:
        """As the holder of its buckets: their cells from every partition's ``pieces`` (in
        partition order, so a bucket's cells are ascending), each bucket shuffled. Returns
        the count of its segment of the matching's order, and the words of its first and
        last cells (None where empty), for the segments beside it."""
        buckets = self.buckets[1] - self.buckets[0]
        words = np.concatenate([p.words for p in pieces])
        each = np.array([p.starts for p in pieces], dtype=np.int64).reshape(len(pieces), -1)
        firsts = np.concatenate([[0], np.cumsum([len(p.words) for p in pieces])])
        n = len(words)
        gathered: np.ndarray = np.empty(n, dtype=np.int32 if n < 1 << 31 else np.int64)
        starts = np.zeros(buckets + 1, dtype=np.int64)
        _merge(gathered, starts, each, firsts.astype(np.int64))
        shuffle_buckets(gathered, starts, round_keys(self.keys, r)[1], self.buckets[0])
        self.segment = (gathered, _taken(words, gathered), firsts)
        if not n:
            return 0, None, None
        ordered = self.segment[1]
        return n, ordered[0], ordered[-1]

    def pair(self, r: int, offset: int, total: int, before: Any,
             after: Any) -> list[np.ndarray]:
        """As the holder of its segment, at positions ``offset``.. of the whole order of
        ``total`` cells: pair Q is positions (2Q, 2Q + 1), its meeting and who listens
        drawn for Q as :func:`~cellsynth.sim.engine.draws.meetings` draws pair Q;
        ``before`` and ``after`` are the words of the cells just outside the segment. The
        pairs meet here, on one encounter clock edge (:data:`CHUNK` pairs at a time, in a
        backend of their own; a pair across two segments meets in both, each keeping its
        own cell). Returns, for each partition's piece, its cells' words after the edge,
        in the piece's order."""
        if self.segment is None:
            raise ClusterError("A pairing asked of a partition that holds no segment")
        gathered, words, firsts = self.segment
        self.segment = None
        n = len(words)
        if n:
            _, listen_key, meet_key = round_keys(self.keys, r)[1:]
            outside = np.array([0 if before is None else before,
                                0 if after is None else after], dtype=words.dtype)
            plan = _Pairing(np.int64(offset), np.int64(n), np.int64(total),
                            self.params.rho / self.params.rounds, listen_key, meet_key,
                            outside)
            self._meet_pairs(words, plan)
            answer = np.empty_like(words)
            _scatter(answer, gathered, words)
            words = answer
        return [words[a:b] for a, b in zip(firsts[:-1], firsts[1:])]

    def _meet_pairs(self, words: np.ndarray, plan: _Pairing) -> None:
        """The segment's pairs of ``plan`` met: ``words`` (n,) replaced, in place, by each
        cell's word after the encounter edge."""
        first, end = int(plan.offset) // 2, (int(plan.offset + plan.n) - 1) // 2 + 1
        for lo in range(first, end, self.chunk):
            pairs = np.array([lo, min(lo + self.chunk, end)], dtype=np.int64)
            backend, half = self._pairs(int(pairs[1] - pairs[0]))
            both = np.zeros(2 * half, dtype=words.dtype)
            slots, listen = np.empty(half, dtype=np.int64), np.empty(half, dtype=bool)
            m = _fill_pairs(both, half, slots, listen, words, plan, pairs)
            backend.load(self.layout.from_words(both))
            backend.encounter(slots[:m], slots[:m] + half, listen[:m])
            _take_pairs(words, backend.words(), half, plan, pairs)

    def receive(self, answers: list[np.ndarray]) -> None:
        """Its cells sent in this round's pieces take the words each holder answers
        (``answers``: holder q's answer to the piece sent to q)."""
        new = np.concatenate(answers)
        order, self.sent = self.sent, None
        if order is None or len(new) != len(order):
            raise ClusterError("A partition got answers for cells it did not send")
        if len(new):
            words = self.cells.words().copy()
            _scatter(words, order, new)
            self.cells.load(self.layout.from_words(words))

    def meet(self, meetings: list[Meetings]) -> None:
        """One encounter clock edge on which its cells in ``meetings`` meet their partners'
        states (the sequential scheduler's): each cell and a copy of its partner meet in a
        backend of their own (:data:`CHUNK` cells at a time), and the cell takes its new
        state."""
        cells = np.concatenate([m.cells for m in meetings])
        if not len(cells):
            return
        cells -= cells.dtype.type(self.first)              # (in place: the run's type)
        partners = np.concatenate([m.partners for m in meetings])
        listen = np.concatenate([m.listen for m in meetings])
        words = self.cells.words().copy()
        for lo in range(0, len(cells), self.chunk):
            mine = cells[lo:lo + self.chunk]
            k = len(mine)
            pairs, half = self._pairs(k)
            both = np.zeros(2 * half, dtype=words.dtype)
            both[:k], both[half:half + k] = words[mine], partners[lo:lo + k]
            pairs.load(self.layout.from_words(both))
            pairs.encounter(np.arange(k), np.arange(half, half + k), listen[lo:lo + k])
            words[mine] = pairs.words()[:k]
        self.cells.load(self.layout.from_words(words))

    def _pairs(self, k: int) -> tuple[Any, int]:
        """A backend of 2·h cells for k <= h pairs (h a power of two, at most
        :attr:`chunk`), kept from round to round: pair i's cells at i and h + i."""
        half = min(self.chunk, 1 << max(0, k - 1).bit_length())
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
