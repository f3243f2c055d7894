"""The stages of a loop (docs/ensemble.md, "One loop"), each a function over plain state.

A run's cells live in a backend (:class:`~cellsynth.sim.engine.CellBackend`), which
answers only what the cell's circuit would; the stages here decide every physical event,
each draw a function of its key and index (:mod:`~cellsynth.sim.engine.draws`):

- :func:`start`: the initial states, drawn and brought into the cells;
- :func:`physics`: each success bit's decay and each bit's flip (§5.1);
- :func:`tick` and :func:`home`: a timer cell's countdown, and the fresh codes a cell that
  rerandomizes takes at the start where it is unsuccessful (docs/transit.md);
- :func:`walk_and_detect`: every cell's walk from its logic, its loss and its detections,
  each slot one ``detect`` clock edge (§5.2);
- :func:`communicate`: the matching's rounds or the sequential pairs, each batch of
  meetings one ``encounter`` clock edge (§5.3);
- :func:`record`: the alive cells' state words counted (§5.4).

What the stages share is an :class:`Ensemble`: which cells are alive, and their ids.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cellsynth.compiler import CompiledMaze

from ..backends._protocol import CellBackend
from ..config._params import Params
from ..draws._cells import bernoulli, execute, fields_of, initial_fields, initial_success
from ..draws._matching import (
    alive_ids,
    bucket_bits,
    match,
    meetings,
    pair_levels,
    random_pairs,
    round_keys,
)
from ..draws._stream import loop_keys
from ..state._layout import StateLayout, States
from ..state._record import HistoryBuilder
from ..walks._protocol import Conditions, Walks

__all__ = ["Ensemble", "initial_states", "start", "physics", "tick", "home",
           "walk_and_detect", "communicate", "record"]

Keys = dict[str, np.uint64]


@dataclass
class Ensemble:
    """The cells' state the stages share: ``alive`` (M,) bool, and the alive cells' ids,
    ascending (:meth:`ids`), worked out again only after a loop that lost a cell.

    ``first`` is the run's index of cell 0 here: 0 for a whole run, else where a share of
    its cells starts (a distributed run's partition, :mod:`~cellsynth.sim.engine.cluster`);
    every draw is indexed by the run's index of its cell."""

    alive: np.ndarray
    first: int = 0
    _ids: np.ndarray | None = field(default=None, repr=False)

    @property
    def cells(self) -> int:
        return len(self.alive)

    def ids(self) -> np.ndarray:
        """The alive cells' ids, ascending (int32; int64 past 2^31 cells): not to be
        reordered (copy it first)."""
        if self._ids is None:
            self._ids = alive_ids(self.alive)
        return self._ids

    def lost_some(self) -> None:
        """Cells may have been lost: the ids are worked out again when next asked."""
        self._ids = None


def initial_states(compiled: CompiledMaze, params: Params, sequence: np.random.SeedSequence,
                   share: tuple[int, int] | None = None) -> States:
    """Fields uniform over 0..P_i − 1; success fields fair coins or zero
    (``init_success``), drawn from the keys of ``sequence``: field k of cell c is draw
    c·I + k of key ``fields``, success field j draw c·F + j of key ``success`` (a timer
    set is loaded with its full count, as a detection leaves it). Of every cell, or of
    the cells ``share`` = (first, end) only.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> s = initial_states(compile_maze(load_maze("circulatory")), Params(cells=4),
    ...                    np.random.SeedSequence(0))
    >>> s.fields.shape, s.success.shape, int(s.fields[:, 0].max()) < 7
    ((4, 2), (4, 2), True)
    """
    layout = StateLayout(compiled)
    keys = loop_keys(sequence)
    first, end = share or (0, params.cells)
    states = layout.empty(end - first)
    initial_fields(states.fields, layout.radix, keys["fields"], first)
    if params.init_success == "random" and layout.S:
        drawn = states.success if layout.t == 1 else np.zeros((end - first, layout.F), bool)
        initial_success(drawn, keys["success"], first)
        states.success[...] = layout.loaded(drawn)
    return states


def start(cells: CellBackend, compiled: CompiledMaze, params: Params,
          sequence: np.random.SeedSequence) -> Ensemble:
    """The initial states drawn (:func:`initial_states`) and brought into the cells the
    way hardware starts them (:meth:`~cellsynth.sim.engine.CellBackend.initialize`);
    every cell alive."""
    cells.initialize(initial_states(compiled, params, sequence))
    return Ensemble(np.ones(params.cells, dtype=bool))


def physics(cells: CellBackend, layout: StateLayout, params: Params, keys: Keys,
            ensemble: Ensemble) -> None:
    """Each success field cleared with probability p_decay (draw c·F + j of ``decay``;
    every one at 1, none at 0, undrawn), then each of the B bits flipped with probability
    p_flip (draw c·B + j of ``flip``, bit 0 the state word's most significant)."""
    M = ensemble.cells
    if params.p_decay == 1.0:
        cells.decay(np.ones((1, layout.F), dtype=bool))
    elif params.p_decay > 0.0:
        clear = np.empty((M, layout.F), dtype=bool)
        bernoulli(clear, params.p_decay, keys["decay"], ensemble.first)
        cells.decay(clear)
    if params.p_flip > 0.0:
        flips = np.empty((M, layout.B), dtype=bool)
        bernoulli(flips, params.p_flip, keys["flip"], ensemble.first)
        cells.load(layout.from_bits(layout.bits(cells.read()) ^ flips))


def tick(cells: CellBackend, compiled: CompiledMaze) -> None:
    """One ``tick`` clock edge, on which every timer not at 0 counts down (a cell with a
    timer; else nothing)."""
    if compiled.timer:
        cells.tick()


def home(cells: CellBackend, compiled: CompiledMaze, layout: StateLayout, ids: np.ndarray,
         key: np.uint64, first: int = 0) -> None:
    """The cells ``ids`` at the start: a cell that rerandomizes takes, for every field it
    is unsuccessful on, the code its ``rand_policy`` input gives, field k of cell c draw
    c·I + k of ``key`` (uniform over 0..P_k − 1, ``layout.radix``; c = ``first`` + the
    id); one ``home`` clock edge (else nothing)."""
    if compiled.rerandomize and len(ids):
        cells.home(ids, fields_of(np.asarray(ids, dtype=np.int64) + first, layout.radix, key))


def walk_and_detect(cells: CellBackend, walks: Walks, ensemble: Ensemble, now: Conditions,
                    keys: Keys) -> None:
    """Every cell's walk (asked of its logic, :class:`~cellsynth.sim.engine.walks.Walks`),
    then its loss (draw c of ``loss``) and, alive, one detection a slot (draw c·S + s of
    ``detect``), each slot one ``detect`` clock edge carrying every cell's credit set."""
    walked = walks.walked(cells.direction, ensemble.cells, now)
    hits = execute(ensemble.alive, walked.walk, walked.plan, keys["loss"], keys["detect"],
                   ensemble.first)
    if not walked.plan.certain:
        ensemble.lost_some()
    for slot in walked.plan.live:               # (a slot no walk has cannot hit)
        cells.detect(hits[slot], walked.sets[slot])


def communicate(cells: CellBackend, ensemble: Ensemble, params: Params, keys: Keys) -> None:
    """The alive cells' encounters: ``matching``, ⌈ρ⌉ rounds of a uniformly random
    matching (each its own, :func:`~cellsynth.sim.engine.draws.match`), each pair meeting
    with probability ρ/⌈ρ⌉; ``sequential``, ⌊ρn/2 + 0.5⌋ random pairs in turn, pairs that
    share no cell on one clock edge, in an order that keeps every cell's encounters in
    sequence. A coin per meeting says which of the two listens."""
    ids = ensemble.ids()
    if params.rho == 0.0 or len(ids) < 2:
        return
    if params.scheduler == "sequential":
        pairs = math.floor(params.rho * len(ids) / 2 + 0.5)
        a, b, listen_a = random_pairs(ids, pairs, keys["first"], keys["second"],
                                      keys["listen"])
        for batch in pair_levels(a, b):
            cells.encounter(a[batch], b[batch], listen_a[batch])
        return
    bits = bucket_bits(ensemble.cells)
    for r in range(params.rounds):
        key, shuffle, listen, meet = round_keys(keys, r)
        order = match(ids, key, shuffle, bits)
        cells.encounter(*meetings(order, params.rho / params.rounds, listen, meet))


def record(history: HistoryBuilder, cells: CellBackend, ensemble: Ensemble) -> None:
    """The alive cells' state words, as the backend holds them, counted into the record."""
    history.add_cells(cells.words(), ensemble.alive)
