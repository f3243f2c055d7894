"""The shared harness: it alone draws the randomness of a run (docs/ensemble.md).

Given a seed, :func:`simulate` derives independent sub-streams with
:class:`numpy.random.SeedSequence`: one for the initial states and, for every
loop, one each for physics, execution and communication. Every random draw
has a shape fixed by M and the maze, never by the backend or by how the walks
are computed, so two backends that answer the protocol identically produce
identical histories.

One loop t:

1. physics: each set success bit cleared with probability p_decay (no draw
   when p_decay is 0 or 1), each of the B bits flipped with probability p_flip
   (no draw when 0); written into the flip-flops;
2. execution: every cell's walk, from its ``direction`` outputs (each code
   taken mod P_k): node by node (:mod:`._walker`), or for a small maze by walk
   index from tables (:mod:`._walk_tables`), which give the same numbers;
   loss (global p_lost and every entered node's, one uniform per cell);
   one detection draw per slot of the walk (a segment with a non-empty credit
   set) with P = 1 − p_fn where a target of loop t lies in it, else p_fp; each
   slot is one ``detect`` clock edge carrying every cell's credit set;
3. communication among the alive cells, ``matching`` (⌈ρ⌉ rounds of a random
   perfect matching, each pair meeting with probability ρ/⌈ρ⌉) or
   ``sequential`` (⌊ρn/2 + 0.5⌋ random pairs in turn; pairs that share no cell
   are applied on one clock edge, in an order that keeps every cell's
   encounters in sequence); a fair coin per meeting gives ``listen``;
4. record the alive cells' states (:class:`~._history.History`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np

from cellsynth.compiler import CompiledMaze, NodeId

from ._errors import ScenarioError
from ._history import History, HistoryBuilder
from ._kernels import credit_rows, execution_draws
from ._model import ModelBackend
from ._params import Params, check_targets
from ._protocol import BackendFactory, CellBackend
from ._resources import check_resources
from ._state import StateLayout, States
from ._walk_tables import TABLE_POLICIES, WalkTables, tables_for
from ._walker import Execution, MazeArrays, maze_arrays, walk_cells

__all__ = ["simulate", "initial_states", "pair_levels", "Walks", "walks_for", "check_walks",
           "WALKS"]

#: How a run computes its walks: ``auto`` (tables for small mazes), ``tables``, ``nodes``.
WALKS = ("auto", "tables", "nodes")


class Walks:
    """How one run turns cells' ``direction`` outputs into an :class:`Execution`: by
    table look-up (``tables`` given) or node by node."""

    def __init__(self, compiled: CompiledMaze, tables: WalkTables | None,
                 arrays: MazeArrays | None) -> None:
        self.compiled, self.tables, self.arrays = compiled, tables, arrays
        self.slots = tables.slots if tables is not None else arrays.slots  # type: ignore

    def execute(self, direction: Callable[[np.ndarray], np.ndarray], cells: int,
                targets: tuple[NodeId, ...], p_fp: float, p_fn: float) -> Execution:
        if self.tables is None:
            assert self.arrays is not None
            return walk_cells(self.arrays, direction, cells, targets, p_fp, p_fn)
        tables = self.tables
        walk = np.zeros(cells, dtype=np.int64)
        for k in range(self.compiled.I):     # j = sum of (code_k mod P_k) * W_k
            code = np.asarray(direction(np.full(cells, k + 1, dtype=np.int64)), dtype=np.int64)
            walk += (code % int(tables.radix[k])) * int(tables.weights[k])
        return tables.execution(walk, targets, p_fp, p_fn)


def walks_for(compiled: CompiledMaze, credit: str, walks: str = "auto",
              tables: WalkTables | None = None) -> Walks:
    """The :class:`Walks` of a run: ``tables`` when given, else per ``walks``."""
    check_walks(walks)
    if tables is not None or walks == "tables" or (
            walks == "auto" and compiled.counts.total_policies <= TABLE_POLICIES):
        return Walks(compiled, tables_for(compiled, credit, tables), None)
    return Walks(compiled, None, maze_arrays(compiled, credit))


def check_walks(walks: str) -> str:
    """``walks`` itself when it is one of :data:`WALKS`; raises otherwise."""
    if walks not in WALKS:
        raise ScenarioError(f"Walks {walks!r} is not one of {', '.join(WALKS)}")
    return walks


def simulate(compiled: CompiledMaze, params: Params,
             backend: BackendFactory = ModelBackend, *, tables: WalkTables | None = None,
             walks: str = "auto", progress: Callable[[int], None] | None = None) -> History:
    """Run an ensemble of ``params.cells`` cells for ``params.loops`` loops.

    ``walks`` chooses how walks are computed (:data:`WALKS`; the history is the same).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> h = simulate(compile_maze(load_maze("two-path")), Params(cells=100, loops=5))
    >>> h.counts.shape, int(h.alive[-1])
    ((6, 4), 100)
    """
    check_targets(compiled, params)
    how = walks_for(compiled, params.credit, walks, tables)
    check_resources(compiled, params, getattr(backend, "name", "model"), how.slots)
    cells = backend(compiled, params.cells)
    streams = np.random.SeedSequence(params.seed).spawn(params.loops + 1)
    cells.initialize(initial_states(compiled, params, np.random.default_rng(streams[0])))
    alive = np.ones(params.cells, dtype=bool)
    record = HistoryBuilder(compiled)
    # What the cells hold, not what was written: a stuck flip-flop shows from the start.
    record.add(cells.read(), alive)
    try:
        _loops(compiled, params, cells, how, streams, alive, record, progress)
    finally:
        cells.close()
    return record.build(params, getattr(backend, "name", str(backend)))


def _loops(compiled, params, cells, how, streams, alive, record, progress) -> None:
    # float64 uniforms (multiples of 2^-53) against float64 probabilities: every
    # probability is honoured to 2^-53, as the count backend's float64 draws honour it.
    layout = StateLayout(compiled)
    for t in range(1, params.loops + 1):
        physics, execution, communication = (np.random.default_rng(s)
                                             for s in streams[t].spawn(3))
        _physics(cells, layout, params, physics)
        targets = params.targets_at(t, compiled.maze.targets)
        walked = how.execute(cells.direction, params.cells, targets, params.p_fp, params.p_fn)
        _execute(cells, layout, walked, params.p_lost, alive, execution)
        _communicate(cells, params, alive, communication)
        record.add(cells.read(), alive)
        if progress is not None:
            progress(t)


def initial_states(compiled: CompiledMaze, params: Params, rng: np.random.Generator) -> States:
    """Fields uniform over 0..P_i − 1; success bits uniform or zero (``init_success``).

    The draws, in order: each field's M codes, then (``random``) M patterns of the S
    success bits (I, or one under ``authors``), intersection 1 the most significant,
    drawn as integers while S < 63 and bit by bit beyond.
    """
    layout = StateLayout(compiled)
    M, I = params.cells, compiled.success_bits
    states = layout.empty(M)
    for k, inter in enumerate(compiled.intersections):
        states.fields[:, k] = rng.integers(0, inter.P, M)
    if params.init_success == "random" and I:
        if I < 63:
            pattern = rng.integers(0, 1 << I, M).astype(np.int64)
            states.success[...] = (pattern[:, None] >> (I - 1 - np.arange(I))) & 1 == 1
        else:
            states.success[...] = rng.integers(0, 2, (M, I)) == 1
    return states


def _physics(cells: CellBackend, layout: StateLayout, params: Params,
             rng: np.random.Generator) -> None:
    M = params.cells
    # Decay goes into the flip-flops as a mask (p_decay = 1: every bit, an AND per row in
    # lanes); flips, rarer, through read and load.
    if params.p_decay == 1.0:
        cells.decay(np.ones((1, layout.S), dtype=bool))
    elif params.p_decay > 0.0:
        cells.decay(rng.random((M, layout.S)) < params.p_decay)
    if params.p_flip > 0.0:
        states = cells.read()
        flips = rng.random((M, layout.B)) < params.p_flip
        cells.load(layout.from_bits(layout.bits(states) ^ flips))


def _execute(cells: CellBackend, layout: StateLayout, walked: Execution, p_lost: float,
             alive: np.ndarray, rng: np.random.Generator) -> None:
    # One uniform per cell (loss), then one per cell and slot (detection), compiled: the
    # same numbers as rng.random(M) then rng.random((M, slots)) (tests pin the histories).
    hits = execution_draws(rng, np.ascontiguousarray(walked.survive, dtype=np.float64),
                           1.0 - p_lost, np.ascontiguousarray(walked.detect, dtype=np.float64),
                           alive)
    masks = layout.credit_columns(walked.masks)      # credit sets as the success bits
    credit = np.ascontiguousarray(walked.credit, dtype=np.int64)
    for s in range(walked.detect.shape[1]):
        cells.detect(credit_rows(masks, credit, hits, s))


def _communicate(cells: CellBackend, params: Params, alive: np.ndarray,
                 rng: np.random.Generator) -> None:
    ids = np.flatnonzero(alive)
    if params.rho == 0.0 or len(ids) < 2:
        return
    if params.scheduler == "matching":
        for _ in range(params.rounds):
            order = rng.permutation(ids)
            half = len(order) // 2
            a, b = order[:half], order[half:2 * half]
            listen = rng.integers(0, 2, half, dtype=np.bool_)
            if params.rho == params.rounds:   # every pair meets: nothing to draw
                cells.encounter(a, b, listen)
                continue
            meet = rng.random(half) < params.rho / params.rounds
            cells.encounter(a[meet], b[meet], listen[meet])
        return
    n = len(ids)
    pairs = math.floor(params.rho * n / 2 + 0.5)
    first = rng.integers(0, n, pairs)
    second = rng.integers(0, n - 1, pairs)
    second += second >= first              # a uniformly random partner other than first
    listen = rng.integers(0, 2, pairs, dtype=np.bool_)
    a, b = ids[first], ids[second]
    for batch in pair_levels(a, b):
        cells.encounter(a[batch], b[batch], listen[batch])


def pair_levels(a: np.ndarray, b: np.ndarray) -> Iterator[np.ndarray]:
    """Split a sequence of pairs into batches of disjoint pairs, keeping each cell's order.

    A pair's level is one more than the latest level of any earlier pair
    sharing a cell; pairs of one level are disjoint, and applying the levels in
    turn gives every cell its encounters in their original order.

    >>> [batch.tolist() for batch in pair_levels(np.array([0, 2, 1, 3]), np.array([1, 3, 2, 4]))]
    [[0, 1], [2, 3]]
    """
    last: dict[int, int] = {}
    levels = np.empty(len(a), dtype=np.int64)
    for j, (u, v) in enumerate(zip(a.tolist(), b.tolist())):
        level = max(last.get(u, 0), last.get(v, 0)) + 1
        levels[j] = last[u] = last[v] = level
    order = np.argsort(levels, kind="stable")
    bounds = np.flatnonzero(np.diff(levels[order])) + 1
    return iter(np.split(order, bounds))
