"""Transit physics (docs/transit.md): the stages of a step, over the same cells and record.

Under ``physics = "transit"`` time advances in steps, and a step is these stages in
turn, each a function over plain state, the cells asked through the same protocol
(:class:`~cellsynth.sim.engine.CellBackend`) as under the loop model::

    tick(cells, ...)            # a timer cell's countdown (one clock edge)
    step_moves(cells, ...)      # dwell or leave; the segment ended detected; edges; loss
    step_meetings(cells, ...)   # the cells sharing a node meet (a clock edge a batch)
    step_physics(cells, ...)    # decay and flips of the cells whose loop just ended
    home(cells, ...)            # their fresh codes, where they rerandomize

and every ``record_every`` steps :func:`~._stages.record`, with the step and the alive
cells' mean loops completed. The draws of step s come from the run's seed sequence's
child s (child 0 the initial states, as under the loop model): so a transit run starts
from the very states a loop run of the same seed starts from.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cellsynth.compiler import CompiledMaze

from ..backends._protocol import CellBackend
from ..config._params import Params
from ..draws._cells import bernoulli
from ..draws._matching import pair_levels
from ..draws._transit import (
    Moved,
    Positions,
    arrive,
    at_nodes,
    depart,
    leaving,
    node_matchings,
    node_pairs,
    positions_at_start,
)
from ..state._lanes import unpack
from ..state._layout import StateLayout, state_dtype
from ..state._record import HistoryBuilder
from ..walks._nodes import _set_words, distinct_sets, maze_arrays
from ..walks._protocol import thresholds
from ..walks._transit import TransitPlan, record_every, target_reach, transit_plan
from ._stages import Ensemble, home, record, start, tick

__all__ = ["Transit", "run_transit", "step_moves", "step_meetings", "step_physics",
           "STEP_PURPOSES"]

#: The keys of one step, in the order :func:`step_keys` gives them (docs/transit.md).
STEP_PURPOSES = ("dwell", "loss", "detect", "leftout", "match", "order", "listen", "meet",
                 "decay", "flip", "rand")


def step_keys(sequence: np.random.SeedSequence) -> dict[str, np.uint64]:
    """The keys of one step, by :data:`STEP_PURPOSES`."""
    return dict(zip(STEP_PURPOSES, sequence.generate_state(len(STEP_PURPOSES), np.uint64)))


class Transit:
    """What the stages of a transit run share: the plan, the cells' positions and alive
    flags, the targets' reach (made again when the targets change) and the step's
    scratch arrays."""

    def __init__(self, compiled: CompiledMaze, params: Params, ensemble: Ensemble) -> None:
        self.plan: TransitPlan = transit_plan(compiled, params)
        self.layout, self.params, self.ensemble = StateLayout(compiled), params, ensemble
        self.arrays = maze_arrays(compiled, params.credit)
        M, W = params.cells, _set_words(compiled.I)
        self.at: Positions = positions_at_start(M, self.plan.start, W)
        self.moved = Moved(np.zeros((M, W), dtype=np.uint64), np.zeros(M, dtype=bool))
        self.region = np.zeros(M, dtype=np.uint32)
        self.hit_miss = thresholds(np.array([1.0 - params.p_fn, params.p_fp]))
        self._targets: tuple | None = None
        self.reach = np.zeros(0, dtype=np.int64)

    def aim(self, targets: tuple) -> None:
        """The targets in force this step."""
        if targets != self._targets:
            self._targets = targets
            self.reach = target_reach(self.plan, self.arrays.on(targets))

    def mean_loops(self) -> float:
        """The mean number of loops the alive cells have completed (0 when none is)."""
        alive = self.ensemble.alive
        return float(self.at.loops[alive].mean()) if alive.any() else 0.0


def step_moves(cells: CellBackend, transit: Transit, keys: dict[str, np.uint64]) -> None:
    """Every alive cell at a node dwells or leaves by the branch its logic gives (one
    ``direction`` query, each cell at its node's region); each segment a move ends is
    detected, all of a step's detections one ``detect`` clock edge; cells on edges move
    on, and each arrival may be lost."""
    at, alive = transit.at, transit.ensemble.alive
    going = leaving(transit.plan, at, alive, keys["dwell"], transit.region)
    codes = np.asarray(cells.direction(transit.region))
    depart(transit.plan, at, alive, codes, going, transit.reach, transit.hit_miss,
           keys["detect"], transit.moved)
    lost = arrive(transit.plan, at, alive, transit.reach, transit.hit_miss,
                  np.array([keys["loss"], keys["detect"]], dtype=np.uint64), transit.moved)
    if lost:
        transit.ensemble.lost_some()
    _detect(cells, transit)


def _detect(cells: CellBackend, transit: Transit) -> None:
    """The step's detections as one ``detect`` edge: each detecting cell's credit set a
    row of a table of the distinct ones (row 0 the empty set)."""
    credited = transit.moved.credited
    hit = np.flatnonzero(credited.any(axis=1))
    if not len(hit):
        return
    distinct, inverse = distinct_sets(credited[hit])
    # A last row of every column, which no cell takes: the table then credits every
    # success bit whatever sets a step has, so a gate backend keeps one detect plan for
    # the run instead of making one for each step's mix of sets.
    sets = np.ones((len(distinct) + 2, transit.layout.F), dtype=bool)
    sets[0] = False
    sets[1:-1] = transit.layout.credit_columns(unpack(distinct, transit.layout.I))
    credit = np.zeros(len(credited), dtype=state_dtype(max(1, len(sets).bit_length())))
    credit[hit] = inverse.ravel() + 1
    cells.detect(credit, sets)


def step_meetings(cells: CellBackend, transit: Transit, keys: dict[str, np.uint64]) -> None:
    """The alive cells at each node where cells meet: a random matching of them
    (``pairs = "matching"``, one clock edge), or every pair in a random order (``all``,
    batches of disjoint pairs in turn, each a clock edge), each pair with p_meet."""
    ids, offsets = at_nodes(transit.plan, transit.at, transit.ensemble.alive)
    p = transit.params
    if p.pairs == "matching":
        a, b, listen = node_matchings(ids, offsets, np.array(
            [keys["leftout"], keys["match"], keys["listen"], keys["meet"]],
            dtype=np.uint64), p.p_meet)
        if len(a):
            cells.encounter(a, b, listen)
        return
    a, b, listen = node_pairs(ids, offsets, np.array(
        [keys["order"], keys["listen"], keys["meet"]], dtype=np.uint64), p.p_meet)
    for batch in pair_levels(a, b):
        cells.encounter(a[batch], b[batch], listen[batch])


def step_physics(cells: CellBackend, transit: Transit, keys: dict[str, np.uint64]) -> None:
    """§5.1 for the cells whose loop ended this step, after the meetings at start: each
    success field cleared with p_decay (draw c·F + j of ``decay``), then each bit
    flipped with p_flip (draw c·B + j of ``flip``)."""
    arrived, layout, p = transit.moved.arrived, transit.layout, transit.params
    if not arrived.any():
        return
    if p.p_decay > 0.0 and layout.S:
        clear = np.repeat(arrived[:, None], layout.F, axis=1)
        if p.p_decay < 1.0:
            drawn = np.empty(clear.shape, dtype=bool)
            bernoulli(drawn, p.p_decay, keys["decay"], 0)
            clear &= drawn
        cells.decay(clear)
    if p.p_flip > 0.0:
        flips = np.empty((len(arrived), layout.B), dtype=bool)
        bernoulli(flips, p.p_flip, keys["flip"], 0)
        flips &= arrived[:, None]
        cells.load(layout.from_bits(layout.bits(cells.read()) ^ flips))


def run_transit(cells: CellBackend, compiled: CompiledMaze, params: Params,
                progress: Callable[[int], None] | None) -> HistoryBuilder:
    """A transit run of ``params.loops`` records after the first, ``record_every`` steps
    apart; ``progress`` is called with each record's number."""
    every = record_every(compiled, params)
    seed = params.seed
    history = HistoryBuilder(compiled)
    ensemble = start(cells, compiled, params, np.random.SeedSequence(seed, spawn_key=(0,)))
    transit = Transit(compiled, params, ensemble)
    record(history, cells, ensemble)
    history.mark(0, 0.0)
    for s in range(1, params.loops * every + 1):
        keys = step_keys(np.random.SeedSequence(seed, spawn_key=(s,)))
        transit.aim(params.targets_at(-(-s // every), compiled.maze.targets))
        tick(cells, compiled)
        step_moves(cells, transit, keys)
        step_meetings(cells, transit, keys)
        step_physics(cells, transit, keys)
        if compiled.rerandomize:          # (else no cell's arrival is read)
            home(cells, compiled, transit.layout, np.flatnonzero(
                transit.moved.arrived & transit.ensemble.alive), keys["rand"])
        if s % every == 0:
            record(history, cells, ensemble)
            history.mark(s, transit.mean_loops())
            if progress is not None:
                progress(s // every)
    return history

