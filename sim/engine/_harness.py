"""The shared harness: it alone draws the randomness of a run (docs/ensemble.md).

Every draw is counter-based (:mod:`._stream`): a function of a 64-bit key and an index.
Given a seed, :func:`simulate` spawns one :class:`numpy.random.SeedSequence` for the
initial states and one per loop, and each gives one key per purpose
(:data:`~._stream.PURPOSES`). A draw's index names the event it decides (cell c's loss is
draw c of the loop's ``loss`` key), never the backend or how the walks are computed, so
two backends that answer the protocol identically produce identical histories, on any
number of threads, and an event that cannot happen, or must, is not drawn at all.

One loop t:

1. physics: each success bit cleared with probability p_decay (draw c·S + j of
   ``decay``; none when p_decay is 0 or 1), each of the B bits flipped with probability
   p_flip (draw c·B + j of ``flip``; none when 0); written into the flip-flops;
2. execution: every cell's walk, from its ``direction`` outputs (each code
   taken mod P_k): node by node (:mod:`._walker`), for a small maze by walk index from
   tables (:mod:`._walk_tables`), or by path where the compiler listed every walk
   (:mod:`._walk_paths`), which give the same numbers;
   loss (global p_lost and every entered node's: draw c of ``loss``); one detection
   per slot of the walk (a segment with a non-empty credit set) with P = 1 − p_fn where
   a target of loop t lies in it, else p_fp (draw c·slots + s of ``detect``); each slot
   is one ``detect`` clock edge carrying every cell's credit set;
3. communication among the alive cells, ``matching`` (⌈ρ⌉ rounds of a uniformly random
   perfect matching, :func:`~._draws.match`, each pair meeting with probability ρ/⌈ρ⌉)
   or ``sequential`` (⌊ρn/2 + 0.5⌋ random pairs in turn; pairs that share no cell
   are applied on one clock edge, in an order that keeps every cell's
   encounters in sequence); a fair coin per meeting gives ``listen``;
4. record the alive cells' states (:class:`~._history.History`), counted from the
   backend's state words where B <= 20: beside the next loop's execution (or after the
   last loop), from words read now and the alive cells as they are now (counted before
   the execution where it can lose a cell).

What the draws derive from the walks' facts (:func:`~._draws.plan_execution`) is made
once while those facts hold (by table or by path, while the targets do): on a small
ensemble a loop is mostly the Python around its compiled calls.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator
from typing import Any, NamedTuple

import numba
import numpy as np

from cellsynth.compiler import CompiledMaze, NodeId

from ._draws import (
    ExecutionPlan,
    Matching,
    add_codes,
    alive_ids,
    bernoulli,
    execute_plan,
    initial_fields,
    initial_success,
    match,
    plan_execution,
)
from ._errors import ScenarioError
from ._histogram import Counting, count_into, counted, counting
from ._history import DENSE_BITS, History, HistoryBuilder
from ._jit import jit
from ._meetings import levels, meetings, random_pairs, round_keys
from ._model import ModelBackend
from ._params import Params, check_targets
from ._protocol import BackendFactory, CellBackend
from ._resources import check_resources
from ._state import WORD_BITS, StateLayout, States, state_dtype
from ._stream import loop_keys
from ._walk_paths import PATH_WALKS, WalkPaths, auto_walks, descend, paths_for
from ._walk_tables import WalkTables, tables_for
from ._walker import (
    Execution,
    MazeArrays,
    direction_codes,
    maze_arrays,
    walk_cells,
    walk_thresholds,
)

__all__ = ["simulate", "initial_states", "pair_levels", "Walks", "Walked", "walks_for",
           "check_walks", "WALKS", "threads_for", "threads_to_use", "CELLS_PER_THREAD"]

#: How a run computes its walks: ``auto`` (tables for small mazes, paths where the walks
#: are few), ``tables``, ``paths``, ``nodes``.
WALKS = ("auto", "tables", "paths", "nodes")


class Walked(NamedTuple):
    """One loop's walks as the draws take them, over a walk index: cell c took walk
    ``walk[c]``, which survives with threshold ``survive[j]`` and has in slot s the
    detection threshold ``detect[j, s]`` and the credit set ``masks[credit[j, s]]``
    ((K, I) bool, row 0 empty); each threshold ⌈p·2^53⌉ for a probability p
    (:func:`thresholds`), survival's with p_lost in it. Node by node, walk c is cell c's
    own."""

    walk: np.ndarray
    survive: np.ndarray
    detect: np.ndarray
    credit: np.ndarray
    masks: np.ndarray


class Walks:
    """How one run turns cells' ``direction`` outputs into their walks: by table look-up
    (``tables`` given), by path (``paths`` given: the walks' decision tree, each walk
    walked node by node once) or every cell node by node."""

    def __init__(self, compiled: CompiledMaze, tables: WalkTables | None,
                 arrays: MazeArrays | None, paths: WalkPaths | None = None) -> None:
        self.compiled, self.tables, self.arrays, self.paths = compiled, tables, arrays, paths
        self.slots = tables.slots if tables is not None else arrays.slots  # type: ignore
        self._facts: dict[tuple, Any] = {}
        self._shares_of: np.ndarray | None = None

    @property
    def kind(self) -> str:
        """``tables``, ``paths`` or ``nodes``: how the walks are made (:data:`WALKS`)."""
        return "tables" if self.tables is not None else (
            "paths" if self.paths is not None else "nodes")

    def walked(self, direction: Callable[[np.ndarray | int], np.ndarray], cells: int,
               targets: tuple[NodeId, ...], p_fp: float, p_fn: float,
               p_lost: float) -> Walked:
        """The walks of ``cells`` cells whose ``direction`` output is given."""
        if self.paths is not None:
            ex = self._path_facts(targets, p_fp, p_fn, 1.0 - p_lost)
            return Walked(self._path_index(direction, cells), ex.survive, ex.detect,
                          ex.credit, ex.masks)
        if self.tables is None:
            assert self.arrays is not None
            # The thresholds made as the walks are (a pass over every cell's slots fewer).
            hit, miss = thresholds(np.array([1.0 - p_fn, p_fp])).tolist()
            ex = walk_thresholds(self.arrays, direction, cells, targets, hit, miss,
                                 1.0 - p_lost)
            # (The walker's rows are slot-major: kept so, the draws read them unmoved.)
            return Walked(np.arange(cells), ex.survive, ex.detect, ex.credit, ex.masks)
        return Walked(self._walk_index(direction, cells),
                      *self._table_facts(targets, p_fp, p_fn, p_lost))

    def _table_facts(self, targets: tuple[NodeId, ...], p_fp: float, p_fn: float,
                     p_lost: float) -> tuple[np.ndarray, ...]:
        # The tables' thresholds and credit sets, kept while a run's targets hold: the
        # same arrays loop after loop, so that what the execution derives from them is
        # kept too (:func:`_prepared`).
        tables = self.tables
        assert tables is not None

        def made() -> tuple[np.ndarray, ...]:
            masks, credit = tables.credit_sets
            return (thresholds(tables.survive, 1.0 - p_lost),
                    thresholds(tables.detect_table(targets, p_fp, p_fn)), credit, masks)
        return self._kept((tuple(targets), p_fp, p_fn, p_lost), made)

    def _kept(self, key: tuple, made: Callable[[], Any]) -> Any:
        # A run's facts of its walks for ``key`` (its targets and probabilities), made
        # when they change: a run asks again every loop, and they hold while its targets do.
        if key not in self._facts:
            self._facts.clear()
            self._facts[key] = made()
        return self._facts[key]

    def _walk_index(self, direction: Callable[[np.ndarray | int], np.ndarray],
                    cells: int) -> np.ndarray:
        # The index j = Σ (code_k mod P_k) · W_k, every cell driven with region k at once.
        # In the narrowest type (a byte a cell for most mazes): the index is read and
        # written once per intersection.
        tables = self.tables
        assert tables is not None
        shares = self._shares()
        walk = (np.empty if self.compiled.I else np.zeros)(   # (no intersection: walk 0)
            cells, dtype=shares.dtype)
        for k in range(self.compiled.I):
            add_codes(walk, np.asarray(direction(k + 1)), shares[k], k == 0)
        return walk

    def _shares(self) -> np.ndarray:
        # (I, codes): what each value of the direction output adds to the walk index at
        # intersection k, in the index's type; the same every loop.
        if self._shares_of is None:
            tables = self.tables
            assert tables is not None
            codes = np.arange(1 << self.compiled.direction_bits)   # every value it takes
            self._shares_of = np.array(
                [(codes % tables.radix[k]) * tables.weights[k] for k in range(self.compiled.I)],
                dtype=state_dtype(max(1, (tables.walks - 1).bit_length()))).reshape(
                    self.compiled.I, len(codes))
        return self._shares_of

    def _path_index(self, direction: Callable[[np.ndarray | int], np.ndarray],
                    cells: int) -> np.ndarray:
        assert self.paths is not None
        return descend(self.paths, direction_codes(direction, self.compiled.I, cells))

    def _path_facts(self, targets: tuple[NodeId, ...], p_fp: float, p_fn: float,
                    scale: float | None) -> Execution:
        # Every walk's facts from one policy a walk, walked node by node: with ``scale``
        # (1 − p_lost) the draws' thresholds, else probabilities.
        paths, arrays = self.paths, self.arrays
        assert paths is not None and arrays is not None
        codes = paths.codes

        def direction(k: np.ndarray | int) -> np.ndarray:
            return codes[int(k) - 1]

        def made() -> Execution:
            if scale is None:
                return walk_cells(arrays, direction, paths.walks, targets, p_fp, p_fn)
            hit, miss = thresholds(np.array([1.0 - p_fn, p_fp])).tolist()
            return walk_thresholds(arrays, direction, paths.walks, targets, hit, miss, scale)
        return self._kept((tuple(targets), p_fp, p_fn, scale), made)

    def execute(self, direction: Callable[[np.ndarray | int], np.ndarray], cells: int,
                targets: tuple[NodeId, ...], p_fp: float, p_fn: float) -> Execution:
        """The same walks per cell, as an :class:`Execution` of probabilities (the particle
        filter's view)."""
        if self.tables is not None:
            return self.tables.execution(self._walk_index(direction, cells), targets, p_fp,
                                         p_fn)
        assert self.arrays is not None
        if self.paths is None:
            return walk_cells(self.arrays, direction, cells, targets, p_fp, p_fn)
        walk = self._path_index(direction, cells)
        ex = self._path_facts(targets, p_fp, p_fn, None)
        return Execution(ex.survive[walk], np.take(ex.detect, walk, axis=0),
                         np.take(ex.credit, walk, axis=0), ex.masks)


def walks_for(compiled: CompiledMaze, credit: str, walks: str = "auto",
              tables: WalkTables | None = None) -> Walks:
    """The :class:`Walks` of a run: ``tables`` when given, else per ``walks``, ``auto`` as
    :func:`~._walk_paths.auto_walks` decides (tables for small mazes, paths where the
    compiler listed every walk, at most :data:`PATH_WALKS`, else nodes)."""
    kind = auto_walks(compiled) if check_walks(walks) == "auto" else walks
    if tables is not None or kind == "tables":
        return Walks(compiled, tables_for(compiled, credit, tables), None)
    paths = paths_for(compiled) if kind == "paths" else None
    if kind == "paths" and paths is None:
        listed = len(compiled.loops) + len(compiled.trapped)
        why = (f"has {listed} walks; runs number at most {PATH_WALKS} by path"
               if compiled.listing_complete else
               f"has more walks than the {listed} its compilation listed")
        raise ScenarioError(f"Maze {compiled.maze.name!r} {why}. Use walks 'nodes'")
    return Walks(compiled, None, maze_arrays(compiled, credit), paths)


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
    The compiled kernels use numba's threads, one per :data:`CELLS_PER_THREAD` cells at
    most (:func:`threads_for`); the history does not depend on how many.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> h = simulate(compile_maze(load_maze("two-path")), Params(cells=100, loops=5))
    >>> h.counts.shape, int(h.alive[-1])
    ((6, 4), 100)
    """
    check_targets(compiled, params)
    how = walks_for(compiled, params.credit, walks, tables)
    check_resources(compiled, params, getattr(backend, "name", "model"), how.slots, how.kind)
    with threads_for(params.cells):
        return _simulate(compiled, params, backend, how, progress)


#: Cells a thread takes at least: below 2 · this, a run's kernels use one thread (their
#: start-up on several costs more than a block of cells' work; the history is the same).
CELLS_PER_THREAD = 1 << 17


def threads_to_use(cells: int, threads: int) -> int:
    """Threads a run of ``cells`` cells uses when ``threads`` are allowed: one per
    :data:`CELLS_PER_THREAD` cells, at least one."""
    return max(1, min(threads, cells // CELLS_PER_THREAD))


@contextlib.contextmanager
def threads_for(cells: int) -> Iterator[int]:
    """Within the block, numba's threads limited to :func:`threads_to_use` of those set;
    restored after. Yields the number."""
    before = numba.get_num_threads()
    use = threads_to_use(cells, before)
    numba.set_num_threads(use)
    try:
        yield use
    finally:
        numba.set_num_threads(before)


def _simulate(compiled, params, backend, how, progress) -> History:
    cells = backend(compiled, params.cells)
    streams = np.random.SeedSequence(params.seed).spawn(params.loops + 1)
    cells.initialize(initial_states(compiled, params, streams[0]))
    alive = np.ones(params.cells, dtype=bool)
    record = HistoryBuilder(compiled)
    try:
        _loops(compiled, params, cells, how, streams, alive, record, progress)
    finally:
        cells.close()
    return record.build(params, getattr(backend, "name", str(backend)))


def _loops(compiled, params, cells, how, streams, alive, record, progress) -> None:
    layout = StateLayout(compiled)
    alive_now = _AliveIds(params.cells)
    ahead = True                      # the last loop lost no cell (or this is the first)
    prepared: _Prepared | None = None
    # What the cells hold, not what was written: a stuck flip-flop shows from the start.
    pending = _record(cells, compiled, alive, record, everyone=True)
    for t in range(1, params.loops + 1):
        keys = loop_keys(streams[t])
        _physics(cells, layout, params, keys)
        targets = params.targets_at(t, compiled.maze.targets)
        walked = how.walked(cells.direction, params.cells, targets, params.p_fp, params.p_fn,
                            params.p_lost)
        matching = alive_now.matching(keys) if ahead and _matches(params, alive_now) else None
        prepared = _prepared(layout, walked, prepared)
        lossless = _execute(cells, prepared, walked.walk, alive, keys, matching, pending)
        _recorded(record, pending)
        del walked, pending               # their per-cell rows, before the encounters' own
        if how.kind == "nodes":           # node by node, the plan's rows are per cell too
            prepared = None
        ahead = lossless or alive_now.update(alive)
        _communicate(cells, params, alive_now,
                     matching.ids if ahead and matching is not None else None, keys)
        pending = _record(cells, compiled, alive, record,
                          everyone=alive_now.count == params.cells)
        if progress is not None:
            progress(t)
    if pending is not None:
        count_into(pending, alive)
    _recorded(record, pending)


class _AliveIds:
    """The alive cells' ids, ascending, kept from loop to loop: a loop that loses no cell
    keeps the last loop's (which :func:`~._draws.alive_ids` would give again), and all
    ``cells`` cells alive are held as a range, not an array.

    So a loop's matching can be made before its execution decides who is lost (beside its
    draws, :func:`~._draws.execution`), and kept when no cell was: the same matching,
    drawn from the same ids.

    >>> ids = _AliveIds(4)
    >>> ids.ids().tolist(), ids.update(np.array([True, False, True, True])), ids.ids().tolist()
    ([0, 1, 2, 3], False, [0, 2, 3])
    """

    def __init__(self, cells: int) -> None:
        self.count = cells
        self.dtype = np.int32 if cells < 1 << 31 else np.int64   # as alive_ids gives them
        self.base = np.empty(0, dtype=self.dtype)                # empty: 0, 1, …, cells − 1
        self._scratch = self.base, self.base     # the matching's ids and positions, kept

    def ids(self) -> np.ndarray:
        """A fresh array of the ids (one the caller may reorder)."""
        return self.base.copy() if len(self.base) else np.arange(self.count, dtype=self.dtype)

    def matching(self, keys: dict[str, np.uint64]) -> Matching:
        """:func:`~._draws.execution`'s matching for round 0 of ``keys``' loop, of these
        ids, into arrays kept from the last call (its matched ids are then overwritten)."""
        if len(self._scratch[0]) != self.count:
            self._scratch = (np.empty(self.count, dtype=self.dtype),
                             np.empty(self.count // 2, dtype=self.dtype))
        leftout, key, _, _ = round_keys(keys, 0)
        return Matching(*self._scratch, self.base, leftout, key)

    def update(self, alive: np.ndarray) -> bool:
        """Take ``alive`` (cells are lost, never found); whether the ids are unchanged."""
        count = int(np.count_nonzero(alive))
        if count == self.count:
            return True
        self.base = alive_ids(alive)
        self.count = len(self.base)
        return False


def _matches(params: Params, alive: _AliveIds) -> bool:
    """Whether the loop's encounters start with a matching of two cells or more."""
    return params.rho > 0.0 and params.scheduler == "matching" and alive.count >= 2


def _record(cells: CellBackend, compiled: CompiledMaze, alive: np.ndarray,
            record: HistoryBuilder, everyone: bool) -> Counting | None:
    """Record the alive cells' states, or, where they are counted in compiled code from
    the backend's words, return the count to make (beside the next execution; with
    ``everyone``, every cell is alive)."""
    if compiled.B <= DENSE_BITS:
        return counting(cells.words(), 1 << compiled.B, everyone)
    if compiled.B <= WORD_BITS:
        record.add_state_words(cells.words(), alive)
    else:
        record.add(cells.read(), alive)
    return None


def _recorded(record: HistoryBuilder, pending: Counting | None) -> None:
    if pending is not None:
        record.add_dense(counted(pending))


def initial_states(compiled: CompiledMaze, params: Params,
                   sequence: np.random.SeedSequence) -> States:
    """Fields uniform over 0..P_i − 1; success bits fair coins or zero (``init_success``),
    drawn from the keys of ``sequence`` (:func:`~._stream.loop_keys`): field k of cell c is
    draw c·I + k of key ``fields``, success column j draw c·S + j of key ``success``.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> s = initial_states(compile_maze(load_maze("circulatory")), Params(cells=4),
    ...                    np.random.SeedSequence(0))
    >>> s.fields.shape, s.success.shape, int(s.fields[:, 0].max()) < 7
    ((4, 2), (4, 2), True)
    """
    layout = StateLayout(compiled)
    keys = loop_keys(sequence)
    states = layout.empty(params.cells)
    initial_fields(states.fields, layout.radix, keys["fields"])
    if params.init_success == "random" and layout.S:
        initial_success(states.success, keys["success"])
    return states


def _physics(cells: CellBackend, layout: StateLayout, params: Params,
             keys: dict[str, np.uint64]) -> None:
    M = params.cells
    # Decay goes into the flip-flops as a mask (p_decay = 1: every bit, an AND per row in
    # lanes); flips, rarer, through read and load.
    if params.p_decay == 1.0:
        cells.decay(np.ones((1, layout.S), dtype=bool))
    elif params.p_decay > 0.0:
        clear = np.empty((M, layout.S), dtype=bool)
        bernoulli(clear, params.p_decay, keys["decay"])
        cells.decay(clear)
    if params.p_flip > 0.0:
        flips = np.empty((M, layout.B), dtype=bool)
        bernoulli(flips, params.p_flip, keys["flip"])
        states = cells.read()
        cells.load(layout.from_bits(layout.bits(states) ^ flips))


class _Prepared(NamedTuple):
    """What a loop's execution derives from its walks' facts: the credit sets as success
    columns and the draws' plan (its credit indices in their narrowest type); ``facts``
    the arrays it was made from, kept (so that they are the ones an identity test finds)."""

    facts: tuple[np.ndarray, ...]
    sets: np.ndarray
    plan: ExecutionPlan


def _prepared(layout: StateLayout, walked: Walked, last: _Prepared | None) -> _Prepared:
    """``last`` where ``walked`` has its facts (the same arrays: tables and paths keep them
    while the targets hold), else made anew."""
    facts = (walked.survive, walked.detect, walked.credit, walked.masks)
    if last is not None and all(a is b for a, b in zip(last.facts, facts)):
        return last
    sets = np.ascontiguousarray(layout.credit_columns(walked.masks))
    credit = walked.credit.astype(state_dtype(max(1, int(len(sets) - 1).bit_length())))
    return _Prepared(facts, sets, plan_execution(walked.survive, walked.detect, credit))


def _execute(cells: CellBackend, prepared: _Prepared, walk: np.ndarray, alive: np.ndarray,
             keys: dict[str, np.uint64], matching: Matching | None = None,
             count: Counting | None = None) -> bool:
    # Whether no cell could be lost (so none was). ``count``: the last loop's record.
    plan = prepared.plan
    hits = np.empty((plan.detect.shape[0], len(alive)), dtype=plan.credit.dtype)
    lossless = execute_plan(hits, alive, walk, plan, keys["loss"], keys["detect"], matching,
                            count)
    for slot in range(len(hits)):
        cells.detect(hits[slot], prepared.sets)
    return lossless


#: Probabilities from which :func:`thresholds` makes them in compiled code.
COMPILED_THRESHOLDS = 1 << 14


def thresholds(p: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Each probability p·scale as the integer threshold ⌈p·scale·2^53⌉ (uint64, in the
    memory order of ``p``): a uniform k·2^-53 is below p·scale exactly when k is below
    it. One compiled pass from :data:`COMPILED_THRESHOLDS` values on (a walk table of
    many walks and slots; on a small table numpy's start is the cheaper). Walking node by
    node, the walker writes its own, the same to the bit (:func:`~._walker.walk_thresholds`).

    >>> thresholds(np.array([0.0, 0.5, 1.0])).tolist() == [0, 1 << 52, 1 << 53]
    True
    """
    if p.size < COMPILED_THRESHOLDS:
        return np.ceil(p * scale * 2.0 ** 53).astype(np.uint64)
    fortran = not p.flags.c_contiguous       # (M, S) views of slot-major rows are F
    p = np.asfortranarray(p, dtype=np.float64) if fortran else np.ascontiguousarray(
        p, dtype=np.float64)
    out = np.empty(p.shape, dtype=np.uint64, order="F" if fortran else "C")
    # Flat in memory order, views both (order "A" reads an F-ordered array as laid out).
    _ceil_scaled(p.reshape(-1, order="A"), float(scale), out.reshape(-1, order="A"))
    return out


@jit(parallel=True)
def _ceil_scaled(p, scale, out):  # pragma: no cover
    # (p·scale)·2^53 as numpy evaluates it left to right: the same threshold to the bit.
    for i in numba.prange(len(p)):
        out[i] = np.uint64(np.ceil(p[i] * scale * 9007199254740992.0))


def _communicate(cells: CellBackend, params: Params, alive: _AliveIds,
                 matched: np.ndarray | None, keys: dict[str, np.uint64]) -> None:
    # ``matched``: round 0's matching, made beside the execution, when it still holds.
    if params.rho == 0.0 or alive.count < 2:
        return
    if params.scheduler == "matching":
        ids = matched
        for r in range(params.rounds):
            leftout, key, listen, meet = round_keys(keys, r)
            if ids is None:
                ids = alive.ids()
                match(ids, leftout, key)
            elif r:
                match(ids, leftout, key)      # in place: round r starts from round r − 1's order
            cells.encounter(*meetings(ids, params.rho / params.rounds, listen, meet))
        return
    ids = alive.base if len(alive.base) else alive.ids()   # read, not reordered
    pairs = math.floor(params.rho * len(ids) / 2 + 0.5)
    a, b, listen_a = random_pairs(ids, pairs, keys["first"], keys["second"], keys["listen"])
    for batch in pair_levels(a, b):
        cells.encounter(a[batch], b[batch], listen_a[batch])


def pair_levels(a: np.ndarray, b: np.ndarray) -> Iterator[np.ndarray]:
    """Split a sequence of pairs into batches of disjoint pairs, keeping each cell's order.

    A pair's level is one more than the latest level of any earlier pair
    sharing a cell; pairs of one level are disjoint, and applying the levels in
    turn gives every cell its encounters in their original order.

    >>> [batch.tolist() for batch in pair_levels(np.array([0, 2, 1, 3]), np.array([1, 3, 2, 4]))]
    [[0, 1], [2, 3]]
    """
    a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    if len(a) == 0:
        return iter(())
    level = levels(a, b, int(max(a.max(), b.max())) + 1)
    order = np.argsort(level, kind="stable")
    bounds = np.flatnonzero(np.diff(level[order])) + 1
    return iter(np.split(order, bounds))
