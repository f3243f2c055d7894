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
from ..config._params import Params
from ..draws._matching import bucket_bits, buckets_of, pair_draws, round_keys, shuffle_buckets
from ..draws._stream import loop_keys
from ..harness._stages import Ensemble, home, initial_states, physics, tick, walk_and_detect
from ..state._history import DENSE_BITS
from ..state._layout import StateLayout, States
from ..state._record import count_words
from ..walks._choice import walks_for
from ..walks._protocol import Conditions

__all__ = ["Partition", "Piece", "Meetings", "shares_of"]


def shares_of(total: int, parts: int) -> np.ndarray:
    """Where each of ``parts`` equal shares of ``total`` items starts, and the end:
    (parts + 1,) int64, share p ``[s[p], s[p + 1])``.

    >>> shares_of(10, 3).tolist()
    [0, 3, 6, 10]
    """
    return np.array([p * total // parts for p in range(parts + 1)], dtype=np.int64)


class Piece(NamedTuple):
    """Cells on their way to the partition holding their buckets: ``ids`` (n,) int64, the
    run's indices, grouped by bucket and ascending in each; ``starts`` (b + 1,) int64, the
    holder's bucket j as ``ids[starts[j]:starts[j + 1]]``; their states, n rows."""

    ids: np.ndarray
    starts: np.ndarray
    states: States


class Meetings(NamedTuple):
    """Meetings for one partition's cells: ``cells`` (n,) int64, the run's indices; each
    partner's state, n rows; whether the cell listens, (n,) bool."""

    cells: np.ndarray
    partners: States
    listen: np.ndarray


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
        self.segment: tuple[np.ndarray, States] | None = None
        self.started = False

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
        """Its alive cells' indices in the run, ascending, (n,) int64."""
        return self.ensemble.ids().astype(np.int64) + self.first

    def states_of(self, ids: np.ndarray) -> States:
        """The states of its cells ``ids`` (n,), the run's indices."""
        states = self.cells.read()
        local = np.asarray(ids, dtype=np.int64) - self.first
        return States(states.fields[local], states.success[local])

    def bucket(self, r: int, holders: np.ndarray) -> list[Piece]:
        """Round ``r``'s buckets of its alive cells, cut into one :class:`Piece` for each
        partition, by where ``holders`` ((parts + 1,) int64, as :func:`shares_of`) puts
        each partition's first bucket."""
        key = round_keys(self.keys, r)[0]
        order, starts = buckets_of(self.alive_ids(), key, self.bits)
        states = self.states_of(order)
        pieces = []
        for q in range(len(holders) - 1):
            lo, hi = int(starts[holders[q]]), int(starts[holders[q + 1]])
            pieces.append(Piece(order[lo:hi], starts[holders[q]:holders[q + 1] + 1] - lo,
                                States(states.fields[lo:hi], states.success[lo:hi])))
        return pieces

    def shuffle(self, r: int, pieces: list[Piece]) -> tuple[int, Any, Any]:
        """As the holder of its buckets: their cells from every partition's ``pieces`` (in
        partition order, so a bucket's cells are ascending), each bucket shuffled. Returns
        the count of its segment of the matching's order, and its first and last cells as
        (id, state) (None where empty), for the segments beside it."""
        buckets = self.buckets[1] - self.buckets[0]
        ids = np.concatenate([p.ids for p in pieces])
        bucket = np.concatenate([np.repeat(np.arange(buckets), np.diff(p.starts))
                                 for p in pieces])
        gathered = np.argsort(bucket, kind="stable")
        starts = np.searchsorted(bucket[gathered], np.arange(buckets + 1))
        shuffle_buckets(gathered, starts, round_keys(self.keys, r)[1], self.buckets[0])
        fields = np.concatenate([p.states.fields for p in pieces])[gathered]
        success = np.concatenate([p.states.success for p in pieces])[gathered]
        self.segment = (ids[gathered], States(fields, success))
        n = len(gathered)
        ends = [(int(self.segment[0][i]), States(fields[i:i + 1], success[i:i + 1]))
                for i in ((0, n - 1) if n else ())]
        return n, (ends[0] if n else None), (ends[-1] if n else None)

    def pair(self, r: int, offset: int, total: int, before: Any, after: Any,
             cells: np.ndarray) -> list[Meetings]:
        """As the holder of its segment, at positions ``offset``.. of the whole order of
        ``total`` cells: pair q is positions (2q, 2q + 1), its meeting and who listens
        drawn for q (:func:`~cellsynth.sim.engine.draws.pair_draws`); ``before`` and
        ``after`` are the cells (id, state) just outside the segment. Returns each
        partition's :class:`Meetings` (``cells`` (parts + 1,), as :func:`shares_of`)."""
        if self.segment is None:
            raise ClusterError("A pairing asked of a partition that holds no segment")
        ids, states = self.segment
        n = len(ids)
        positions = offset + np.arange(n, dtype=np.int64)
        partner = positions ^ 1
        local = partner - offset
        meets = partner < total
        at = np.clip(local, 0, max(n - 1, 0))
        fields, success = states.fields[at], states.success[at]
        for outside, where in ((before, local < 0), (after, local >= n)):
            if outside is not None and where.any():
                fields[where], success[where] = outside[1].fields[0], outside[1].success[0]
        _, listen_key, meet_key = round_keys(self.keys, r)[1:]
        meet, first_listens = pair_draws(positions >> 1, self.params.rho / self.params.rounds,
                                         listen_key, meet_key)
        meets &= meet
        listen = first_listens ^ (positions & 1 == 1)
        owner = np.searchsorted(cells, ids, side="right") - 1
        out = []
        for q in range(len(cells) - 1):
            mine = meets & (owner == q)
            out.append(Meetings(ids[mine], States(fields[mine], success[mine]), listen[mine]))
        return out

    def receive(self, meetings: list[Meetings]) -> None:
        """One encounter clock edge on which its cells in ``meetings`` meet their partners'
        states: each cell and a copy of its partner meet in a backend of their own (so each
        answers as its circuit would to that partner), and the cell takes its new state."""
        cells = np.concatenate([m.cells for m in meetings]) - self.first
        k = len(cells)
        if not k:
            return
        partners = States(np.concatenate([m.partners.fields for m in meetings]),
                          np.concatenate([m.partners.success for m in meetings]))
        listen = np.concatenate([m.listen for m in meetings])
        states = self.cells.read()
        pairs = self.factory(self.compiled, 2 * k, execution=self.execution)
        pairs.load(States(np.concatenate([states.fields[cells], partners.fields]),
                          np.concatenate([states.success[cells], partners.success])))
        pairs.encounter(np.arange(k), np.arange(k, 2 * k), listen)
        met = pairs.read()
        states.fields[cells], states.success[cells] = met.fields[:k], met.success[:k]
        self.cells.load(states)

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
