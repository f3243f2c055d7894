"""The shared harness: it alone draws the randomness of a run (docs/ensemble.md).

Given a seed, :func:`simulate` derives independent sub-streams with
:class:`numpy.random.SeedSequence`: one for the initial states and, for every
loop, one each for physics, execution and communication. Every random draw
has a shape fixed by M and the maze, never by the backend, so two backends
that answer the protocol identically produce identical histories.

One loop t:

1. physics: each set success bit cleared with probability p_decay (no draw
   when p_decay is 0 or 1), each of the B bits flipped with probability p_flip
   (no draw when 0); written into the flip-flops;
2. execution: the walk index of every cell from its ``direction`` outputs
   (each code taken mod P_k);
   loss (global p_lost and every entered node's, one uniform per cell);
   one detection draw per slot of the walk (a segment with a non-empty credit
   set, :mod:`._walk_tables`) with P = 1 − p_fn where a target of loop t lies
   in it, else p_fp; each detection is one ``detect`` pulse with the slot's
   ``credit`` mask;
3. communication among the alive cells, ``matching`` (⌈ρ⌉ rounds of a random
   perfect matching, each pair meeting with probability ρ/⌈ρ⌉) or
   ``sequential`` (⌊ρn/2 + 0.5⌋ random pairs in turn; pairs that share no cell
   are applied on one clock edge, in an order that keeps every cell's
   encounters in sequence); a fair coin per meeting gives ``listen``;
4. record the count of every state word among the alive cells.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np

from cellsynth.compiler import CompiledMaze

from ._history import History
from ._model import ModelBackend
from ._params import Params, check_targets
from ._protocol import BackendFactory, CellBackend
from ._resources import check_resources
from ._state import StateLayout
from ._walk_tables import WalkTables, tables_for

__all__ = ["simulate", "initial_states", "pair_levels"]


def simulate(compiled: CompiledMaze, params: Params,
             backend: BackendFactory = ModelBackend, *, tables: WalkTables | None = None,
             progress: Callable[[int], None] | None = None) -> History:
    """Run an ensemble of ``params.cells`` cells for ``params.loops`` loops.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> h = simulate(compile_maze(load_maze("two-path")), Params(cells=100, loops=5))
    >>> h.counts.shape, int(h.alive[-1])
    ((6, 4), 100)
    """
    check_targets(compiled, params)
    tables = tables_for(compiled, params.credit, tables)
    check_resources(compiled, params, getattr(backend, "name", "model"), tables.slots)
    layout = StateLayout(compiled)
    cells = backend(compiled, params.cells)
    streams = np.random.SeedSequence(params.seed).spawn(params.loops + 1)
    states = initial_states(compiled, params, np.random.default_rng(streams[0]))
    cells.load(states)
    alive = np.ones(params.cells, dtype=bool)
    counts = np.zeros((params.loops + 1, 1 << compiled.B), dtype=np.int64)
    # What the cells hold, not what was written: a stuck flip-flop shows from the start.
    counts[0] = np.bincount(cells.read().astype(np.int64), minlength=1 << compiled.B)
    try:
        counts = _loops(compiled, params, cells, tables, layout, streams, alive, counts, progress)
    finally:
        cells.close()
    return History(compiled, params, getattr(backend, "name", str(backend)), counts)


def _loops(compiled, params, cells, tables, layout, streams, alive, counts, progress):
    detect_tables: dict[tuple, np.ndarray] = {}
    # float64 uniforms (multiples of 2^-53) against float64 probabilities: every
    # probability is honoured to 2^-53, as the count backend's float64 draws honour it.
    survive = tables.survive * (1.0 - params.p_lost)
    walk_of = tables.raw_index(layout)
    for t in range(1, params.loops + 1):
        physics, execution, communication = (np.random.default_rng(s)
                                             for s in streams[t].spawn(3))
        _physics(cells, layout, params, physics)
        targets = params.targets_at(t, compiled.maze.targets)
        if targets not in detect_tables:
            detect_tables[targets] = tables.detect_probability(targets, params.p_fp, params.p_fn)
        walk = walk_of[_raw_directions(cells.directions(), layout)]
        _execute(cells, walk, survive, detect_tables[targets], tables.slot_credit, alive,
                 execution)
        _communicate(cells, params, alive, communication)
        counts[t] = np.bincount(cells.read()[alive].astype(np.int64), minlength=1 << compiled.B)
        if progress is not None:
            progress(t)
    return counts


def initial_states(compiled: CompiledMaze, params: Params, rng: np.random.Generator) -> np.ndarray:
    """Fields uniform over 0..P_i − 1; success bits uniform or zero (``init_success``)."""
    layout = StateLayout(compiled)
    M = params.cells
    states = np.zeros(M, dtype=np.uint64)
    for inter, shift in zip(compiled.intersections, layout.shifts):
        states |= rng.integers(0, inter.P, M).astype(np.uint64) << np.uint64(shift)
    if params.init_success == "random":
        states |= rng.integers(0, 1 << compiled.I, M).astype(np.uint64)
    return states.astype(layout.dtype)


def _physics(cells: CellBackend, layout: StateLayout, params: Params,
             rng: np.random.Generator) -> None:
    if params.p_decay == 0.0 and params.p_flip == 0.0:
        return
    states = cells.read()
    M, smask = len(states), layout.success_mask
    if params.p_decay == 1.0:
        states &= layout.dtype.type(~smask & ((1 << layout.B) - 1))
    elif params.p_decay > 0.0:
        clear = _bits(rng.random((M, layout.I)) < params.p_decay, layout.dtype)
        states &= ~clear
    if params.p_flip > 0.0:
        states ^= _bits(rng.random((M, layout.B)) < params.p_flip, layout.dtype)
    cells.load(states)


def _bits(mask: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """Pack a boolean (M, n) array into words, column 0 the most significant of n bits."""
    n = mask.shape[1]
    weights = np.array([1 << (n - 1 - j) for j in range(n)], dtype=dtype)
    return (mask.astype(dtype) * weights).sum(axis=1, dtype=dtype)


def _raw_directions(directions: np.ndarray, layout: StateLayout) -> np.ndarray:
    """The ``direction`` codes of every region packed as a policy word (the key of the
    walk lookup, which takes each code mod P_k)."""
    raw = np.zeros(directions.shape[1], dtype=np.int64)
    for k, shift in enumerate(layout.shifts):
        raw |= directions[k].astype(np.int64) << (shift - layout.I)
    return raw


def _execute(cells: CellBackend, walk: np.ndarray, survive: np.ndarray, detect: np.ndarray,
             credit: np.ndarray, alive: np.ndarray, rng: np.random.Generator) -> None:
    lost = rng.random(len(walk)) >= survive[walk]
    alive &= ~lost
    p = detect[walk]
    hits = rng.random(p.shape) < p     # one draw per slot
    hits &= alive[:, None]
    cells.detect(np.where(hits, credit[walk], 0).T)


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
