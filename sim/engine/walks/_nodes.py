"""Walks without tables: every cell walks the maze node by node, in compiled code.

The maze is compiled once into dense integer tables of its *graph*
(:class:`MazeArrays`: successors by branch code, intersection numbers, the
survival factor 1 − p_lost of every node, the scopes each node closes), never
of its policy space, so a loop costs cells × (intersections + walk length) whatever B
is. A cell's branch at an intersection depends on its state and that intersection
alone, so each cell's logic is asked once per intersection k, every cell at once (the
``direction`` output with ``region`` = k; :meth:`CellBackend.direction`); then each
cell follows its edges, each code taken mod P at its node, a block of cells at a time, a
step of every walking cell of a block at a time.

Along the way each cell keeps what docs/mazes.md's credit rule needs: its
open scopes (I bits, a word per 64 intersections), the detection slot of its current segment and
whether a target of this loop lies in it. A segment starts at the first node,
where an intersection is left and where an open scope closes; under ``region``
its credit set is {k} for the intersection k last left and it is slot k − 1,
under ``scope`` the open scopes and the next slot in order. A walk that has not
returned after entering as many nodes as the maze has is trapped (it must have
reached some node twice) and survives with probability 0.

The result, :class:`~._protocol.WalkFacts`, is what the harness draws against: per cell
the survival probability, per slot the detection probability (1 − p_fn where a
target lies in the segment, else p_fp; 0 for no segment), or from
:func:`walk_thresholds` their integer thresholds as the draws take them, and the credit
set, as an index into its ``masks`` (the distinct sets, numbered in order of first sight
through a hash table as the walks are made). The tables of
:mod:`._tables` give the same facts for small mazes; the golden histories check that the
two agree to the bit. :class:`NodeWalks` is the way of walking that takes this for every
cell.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from cellsynth.compiler import CompiledMaze, NodeId, check_credit

from .._jit import jit
from ..draws._stream import GAMMA, mix
from ..state._lanes import pack, unpack, words_for
from ..state._layout import StateLayout, state_dtype
from ._protocol import Conditions, Direction, Walked, WalkFacts, prepared, thresholds

__all__ = ["MazeArrays", "maze_arrays", "clear_arrays", "NodeWalks", "walk_cells",
           "walk_thresholds", "distinct_sets",
           "direction_codes", "walk_edges", "passes_targets"]


@dataclass(frozen=True)
class MazeArrays:
    """The maze's graph as integer arrays over node indices (maze node order)."""

    credit: str
    start: int
    nodes: tuple[NodeId, ...]
    succ: np.ndarray       # (N, max branches) int64, successor by code (-1 past the last)
    degree: np.ndarray     # (N,) branches
    number: np.ndarray     # (N,) intersection number, 0 for none
    keep: np.ndarray       # (N,) float64, 1 − p_lost(node)
    closes: np.ndarray     # (N, I) bool, the scopes whose merge node this is
    slots: int             # detection slots per walk (CompiledMaze.detection_slots)

    def on(self, targets: Sequence[NodeId]) -> np.ndarray:
        """(N,) bool: which nodes are targets."""
        wanted = set(targets)
        return np.array([n in wanted for n in self.nodes], dtype=bool)


def maze_arrays(compiled: CompiledMaze, credit: str = "scope") -> MazeArrays:
    """``compiled``'s graph as :class:`MazeArrays` for rule ``credit``, made once per
    compiled maze and rule (the detection slots of a large maze take a search of its
    scopes, and a study runs many ensembles of one maze).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> a = maze_arrays(compile_maze(load_maze("four-path")))
    >>> a.succ.tolist(), a.number.tolist(), a.keep.tolist(), a.slots
    ([[1, 2, 3, 4], [0, -1, -1, -1], [0, -1, -1, -1], [0, -1, -1, -1], [0, -1, -1, -1]], \
[1, 0, 0, 0, 0], [1.0, 1.0, 1.0, 0.5, 1.0], 1)
    """
    check_credit(credit)
    built = _BUILT.setdefault(compiled, {})
    if credit not in built:
        built[credit] = _arrays(compiled, credit)
    return built[credit]


#: Arrays made so far, by compiled maze (held weakly) and rule.
_BUILT: weakref.WeakKeyDictionary[CompiledMaze, dict[str, MazeArrays]] = (
    weakref.WeakKeyDictionary())


def clear_arrays() -> None:
    """Forget the arrays made so far."""
    _BUILT.clear()


def _arrays(compiled: CompiledMaze, credit: str) -> MazeArrays:
    maze, graph = compiled.maze, compiled.graph
    N, I = len(maze.nodes), compiled.I
    width = max(len(s) for s in graph.succ)
    succ = np.full((N, width), -1, dtype=np.int64)
    for u, branches in enumerate(graph.succ):
        succ[u, :len(branches)] = branches
    index = {n: i for i, n in enumerate(maze.nodes)}
    closes = np.zeros((N, I), dtype=bool)
    if credit == "scope":
        for k, m in enumerate(compiled.merge_nodes):
            closes[index[m], k] = True
    keep = np.array([1.0 - p for p in maze.p_lost], dtype=np.float64)
    return MazeArrays(credit, graph.start, tuple(maze.nodes), succ,
                      np.array([len(s) for s in graph.succ], dtype=np.int64),
                      np.array(graph.number, dtype=np.int64), keep, closes,
                      compiled.detection_slots(credit))


def walk_cells(arrays: MazeArrays, direction: Direction,
               cells: int, targets: Sequence[NodeId], p_fp: float, p_fn: float) -> WalkFacts:
    """Walk ``cells`` cells from start (see the module docstring).

    ``direction(k)`` answers, for intersection k (1 to I) asked of every cell at once,
    every cell's branch code ((M,) int): a cell's code at an intersection depends on its
    state and that intersection only, so the I answers are all its walk needs, whatever
    the walk's length. The walks are then made in compiled code (:func:`_walk`), block by
    block of cells, their credit sets numbered as they are met.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> a = maze_arrays(compile_maze(load_maze("four-path")))
    >>> ex = walk_cells(a, lambda region: np.arange(4, dtype=np.uint8), 4, ["T"], 0.1, 0.2)
    >>> ex.survive.tolist(), ex.detect[:, 0].tolist()
    ([1.0, 1.0, 0.5, 1.0], [0.1, 0.8, 0.1, 0.1])
    """
    return _walked(arrays, direction, cells, targets, 1.0 - p_fn, p_fp, None)


def walk_thresholds(arrays: MazeArrays, direction: Direction, cells: int,
                    targets: Sequence[NodeId], hit: int, miss: int,
                    scale: float) -> WalkFacts:
    """:func:`walk_cells` as the draws take it: ``survive`` and ``detect`` as uint64
    thresholds, ⌈p·``scale``·2^53⌉ for a walk that survives with probability p, and
    ``hit`` or ``miss`` (the thresholds of 1 − p_fn and p_fp) for a segment that holds a
    target or not (0: no segment). Made as the walks are, with no pass over them after.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> a = maze_arrays(compile_maze(load_maze("four-path")))
    >>> ex = walk_thresholds(a, lambda region: np.arange(4, dtype=np.uint8), 4, ["T"], 7, 3, 0.5)
    >>> ex.survive.tolist() == [1 << 52, 1 << 52, 1 << 51, 1 << 52], ex.detect[:, 0].tolist()
    (True, [3, 7, 3, 3])
    """
    return _walked(arrays, direction, cells, targets, float(hit), float(miss), scale)


class WalkPlan(NamedTuple):
    """The walker's view of a maze and a loop's targets (:func:`_walk`): ``succ`` (N, P)
    and ``degree`` (N,) the nodes' branches (a cell at node u with code x goes to
    ``succ[u, x mod degree[u]]``), ``number`` (N,) intersection numbers,
    ``keep`` (N,) 1 − p_lost, ``closes`` (N, W) the scopes (bit k − 1) each node closes
    as words, ``target`` (N,) bool, the start node, whether credit is ``scope``, the
    detection values of a segment that holds a target or not (probabilities or
    thresholds), and with ``integer`` each survival p written as ⌈p·scale·2^53⌉."""

    succ: np.ndarray
    degree: np.ndarray
    number: np.ndarray
    keep: np.ndarray
    closes: np.ndarray
    target: np.ndarray
    start: int
    scope: bool
    hit: float
    miss: float
    scale: float
    integer: bool


def _walked(arrays: MazeArrays, direction: Direction, cells: int,
            targets: Sequence[NodeId], hit: float, miss: float,
            scale: float | None) -> WalkFacts:
    # Probabilities, or with a scale integer thresholds (their floats are exact: < 2^53).
    I, S = arrays.closes.shape[1], arrays.slots
    codes = direction_codes(direction, I, cells)
    # Slot-major, (S, M), handed on as (M, S) views: the draws read a slot's row at a time.
    kind = np.float64 if scale is None else np.uint64
    survive = np.empty(cells, dtype=kind)
    detect = np.zeros((S, cells), dtype=kind)
    credit = np.zeros((S, cells), dtype=np.int64)
    _check_codes(codes)
    plan = WalkPlan(arrays.succ, arrays.degree, arrays.number, arrays.keep,
                    _as_words(arrays.closes),
                    arrays.on(targets), arrays.start, arrays.credit == "scope", hit, miss,
                    1.0 if scale is None else scale, scale is not None)
    distinct = _walk(codes, plan, survive, detect, credit)
    return WalkFacts(survive, detect.T, credit.T, unpack(distinct, I))


def direction_codes(direction: Direction, I: int, cells: int) -> np.ndarray:
    """(I, M): row k − 1 every cell's ``direction(k)``, in the type it came in (unsigned:
    a byte a cell and intersection for most cells), else int64."""
    codes = np.zeros((0, cells), dtype=np.uint8)
    for k in range(1, I + 1):
        out = np.asarray(direction(k))
        if k == 1:
            kind = out.dtype if out.dtype.kind == "u" else np.dtype(np.int64)
            codes = np.empty((I, cells), dtype=kind)
        codes[k - 1] = out
    return codes


def _check_codes(codes: np.ndarray) -> None:
    if codes.size and codes.dtype.kind != "u" and int(codes.min()) < 0:
        raise ValueError("A direction answered a negative branch code")


def _set_words(I: int) -> int:
    """64-bit words a set of intersections takes (one at least): intersection k at bit
    (k − 1) mod 64 of word (k − 1) // 64, the cells' lane layout
    (:mod:`~cellsynth.sim.engine.state._lanes`)."""
    return max(1, words_for(I))


def _as_words(rows: np.ndarray) -> np.ndarray:
    """(n, I) bool rows as (n, :func:`_set_words`) uint64 words."""
    if rows.shape[1] == 0:
        return np.zeros((len(rows), 1), dtype=np.uint64)
    return pack(rows, rows.shape[1])


#: Cells a block of :func:`_walk` walks a step at a time, at most (so that their chains of
#: look-ups overlap), and slot entries a block stages, at most (its (cells, S) rows stay
#: in cache, and a maze of thousands of slots takes fewer cells a block).
_CELLS, _ENTRIES = 1 << 10, 1 << 16


@jit()
def _walk(codes, plan, survive, detect, credit):  # pragma: no cover
    """Every cell's walk (codes (I, M), a :class:`WalkPlan`) into ``survive`` (M,), the
    slot-major ``detect`` (S, M) and ``credit`` (S, M): each slot's credit set numbered
    as first seen (0 the empty set), block of cells after block, cell by cell; returns the
    distinct sets (K, W) uint64 in id order, as words of bits (bit k − 1: intersection k).

    On one thread: the sets are numbered as the walks are made, through one table, so
    that each (slot, cell) holds an id, never its set (a maze of thousands of
    intersections and slots would need gigabytes for the sets of every cell)."""
    M, (S, _) = len(survive), detect.shape
    W = plan.closes.shape[1]
    n = max(1, min(_CELLS, _ENTRIES // max(S, 1)))
    sets = np.zeros((64, W), dtype=np.uint64)         # row 0: the empty set
    table = np.full(128, -1, dtype=np.int64)
    table[_probe(sets, table, sets[0])] = 0
    found = np.int64(1)
    for lo in range(0, M, n):
        hi = min(M, lo + n)
        # A block's slots cell-major first, then out a row at a time: the S rows of a
        # slot-major array may lie a multiple of 4 kB apart, and written cell by cell
        # every row's line would contend for the same few ways of the L1 cache.
        block_detect = np.zeros((hi - lo, S))
        block_credit = np.zeros((hi - lo, S), dtype=np.int64)
        sets, table, found = _walk_block(lo, codes, plan, survive[lo:hi], block_detect,
                                         block_credit, sets, table, found)
        for s in range(S):
            for j in range(hi - lo):
                detect[s, lo + j] = block_detect[j, s]
                credit[s, lo + j] = block_credit[j, s]
    return sets[:found].copy()


@jit()
def _probe(sets, table, key):  # pragma: no cover
    """Where set ``key`` (W words) is in ``table`` (ids into ``sets``, -1 free), or the free
    entry where it goes."""
    h = GAMMA
    for w in range(len(key)):
        h = mix(h ^ key[w])
    mask = np.uint64(len(table) - 1)
    i = h & mask
    while table[i] >= 0:
        j = table[i]
        same = True
        for w in range(len(key)):
            same &= sets[j, w] == key[w]
        if same:
            break
        i = (i + np.uint64(1)) & mask
    return i


@jit()
def _intern(sets, table, found, key):  # pragma: no cover
    """The id of set ``key``, numbered now if first seen; returns (id, sets, table, found),
    the arrays grown (twice as large) when full."""
    i = _probe(sets, table, key)
    if table[i] >= 0:
        return table[i], sets, table, found
    if found == len(sets):
        grown = np.zeros((2 * len(sets), sets.shape[1]), dtype=np.uint64)
        _copy_rows(sets, grown, found)
        sets, table = grown, np.full(2 * len(grown), -1, dtype=np.int64)
        for j in range(found):
            table[_probe(sets, table, sets[j])] = j
        i = _probe(sets, table, key)
    for w in range(len(key)):
        sets[found, w] = key[w]
    table[i] = found
    return found, sets, table, found + 1


@jit(inline=True)
def _copy_rows(src, dst, n):  # pragma: no cover
    # Word by word, not a slice assignment (see the engine's _jit).
    for j in range(n):
        for w in range(src.shape[1]):
            dst[j, w] = src[j, w]


def distinct_sets(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``rows`` (n, W) uint64 (sets of intersections as words), in
    order of first sight, and each row's index among them: (distinct (K, W), index (n,)
    int64), through the walker's hash table (linear, where a sort of rows of words is
    not).

    >>> d, i = distinct_sets(np.array([[4], [1], [4]], dtype=np.uint64))
    >>> d.ravel().tolist(), i.tolist()
    ([4, 1], [0, 1, 0])
    """
    index = np.empty(len(rows), dtype=np.int64)
    distinct = _distinct(np.ascontiguousarray(rows, dtype=np.uint64), index)
    return distinct, index


@jit()
def _distinct(rows, index):  # pragma: no cover
    # The walker's table, without the empty set it starts with there: ids from 0 in order
    # of first sight.
    W = rows.shape[1]
    sets = np.zeros((64, W), dtype=np.uint64)
    table = np.full(128, -1, dtype=np.int64)
    found = np.int64(0)
    for j in range(len(rows)):
        index[j], sets, table, found = _intern(sets, table, found, rows[j])
    return sets[:found].copy()


@jit()
def _walk_block(lo, codes, plan, survive, detect, credit, sets, table,
                found):  # pragma: no cover
    # The block's cells (lo + j) step by step as the module docstring says, a step of
    # every walking cell at a time (so that the cells' chains of look-ups overlap): a
    # segment is cut where an intersection is left, where an open scope closes and at the
    # first node; a new one takes a slot where a scope is open (``region``: the
    # intersection just left's), its credit set numbered (:func:`_intern`). Cell j's slots
    # go to row j of ``detect`` and ``credit`` (n, S). Word loops, not array operations:
    # on arrays of a word or two those cost more than the step.
    n, S = credit.shape
    W = plan.closes.shape[1]
    succ, degree, number, keep = plan.succ, plan.degree, plan.number, plan.keep
    closes, target = plan.closes, plan.target
    start, scope, p_hit, p_miss = plan.start, plan.scope, plan.hit, plan.miss
    node = np.full(n, start, dtype=np.int64)
    slot = np.full(n, -1, dtype=np.int64)
    count = np.zeros(n, dtype=np.int64)
    hit = np.zeros(n, dtype=np.bool_)
    p = np.ones(n)
    opened = np.zeros((n, W), dtype=np.uint64)
    walking = np.arange(n)
    left = n
    for step in range(len(number)):
        kept = 0
        for i in range(left):
            j = walking[i]
            u = node[j]
            k = number[u]
            v = succ[u, np.uint64(codes[k - 1, lo + j]) % np.uint64(degree[u])] if k > 0 \
                else succ[u, 0]
            p[j] *= keep[v]                     # in the order the nodes are entered
            cut = k > 0 or step == 0
            if scope:
                for w in range(W):
                    cut |= (opened[j, w] & closes[v, w]) != 0
            elif k > 0:
                for w in range(W):
                    opened[j, w] = 0
            if k > 0:
                opened[j, (k - 1) >> 6] |= np.uint64(1) << np.uint64((k - 1) & 63)
            if scope:
                for w in range(W):
                    opened[j, w] &= ~closes[v, w]
            if cut:
                if slot[j] >= 0:
                    detect[j, slot[j]] = p_hit if hit[j] else p_miss
                slot[j], hit[j] = -1, False
                any_open = False
                for w in range(W):
                    any_open |= opened[j, w] != 0
                if any_open:
                    s = count[j] if scope else k - 1
                    count[j] += 1
                    if s < S:                   # a trapped walk may wander past S
                        slot[j] = s
                        credit[j, s], sets, table, found = _intern(sets, table, found,
                                                                   opened[j])
            hit[j] |= target[v]
            if v == start:
                if slot[j] >= 0:
                    detect[j, slot[j]] = p_hit if hit[j] else p_miss
                # (p·scale)·2^53 left to right, as numpy and the harness evaluate it.
                survive[j] = (np.ceil(p[j] * plan.scale * 9007199254740992.0)
                              if plan.integer else p[j])
            else:
                node[j] = v
                walking[kept] = j
                kept += 1
        left = kept
        if left == 0:
            return sets, table, found
    for i in range(left):
        survive[walking[i]] = 0.0               # trapped: never back at start
    return sets, table, found


def walk_edges(arrays: MazeArrays, codes: np.ndarray) -> list[tuple[np.ndarray, np.ndarray,
                                                                    np.ndarray]]:
    """The edges the walks of policies ``codes`` (n, I) take, step by step: a list of
    (policy rows, from nodes, to nodes) index arrays, one entry per step. Trapped walks
    stop at the step count of the maze's nodes.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> a = maze_arrays(compile_maze(load_maze("two-path")))
    >>> [(r.tolist(), u.tolist(), v.tolist()) for r, u, v in walk_edges(a, np.array([[1]]))]
    [([0], [0], [2]), ([0], [2], [0])]
    """
    codes = np.asarray(codes, dtype=np.int64)
    idx = np.arange(len(codes))
    node = np.full(len(codes), arrays.start, dtype=np.int64)
    steps = []
    for _ in range(len(arrays.nodes)):
        if not len(idx):
            break
        k = arrays.number[node]
        code = np.where(k > 0, codes[idx, np.maximum(k, 1) - 1] if codes.shape[1] else 0, 0)
        v = arrays.succ[node, code % arrays.degree[node]]
        steps.append((idx, node, v))
        stay = v != arrays.start
        idx, node = idx[stay], v[stay]
    return steps


def passes_targets(arrays: MazeArrays, codes: np.ndarray,
                   targets: Sequence[NodeId]) -> np.ndarray:
    """(n,) bool: does the walk of each policy in ``codes`` (n, I) enter a target after
    leaving an intersection (a target policy)?

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> a = maze_arrays(compile_maze(load_maze("four-path")))
    >>> passes_targets(a, np.arange(4)[:, None], ["T"]).tolist()
    [False, True, False, False]
    """
    target = arrays.on(targets)
    passed = np.zeros(len(codes), dtype=bool)
    left = np.zeros(len(codes), dtype=bool)
    for rows, u, v in walk_edges(arrays, codes):
        left[rows] |= arrays.number[u] > 0
        passed[rows] |= left[rows] & target[v]
    return passed


class NodeWalks:
    """Every cell walked node by node (see the module docstring): its walk index is its
    own, and its facts are made anew each loop.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> walks = NodeWalks(compile_maze(load_maze("four-path")))
    >>> w = walks.walked(lambda k: np.arange(4, dtype=np.uint8), 4,
    ...                  Conditions(("T",), 0.0, 0.0, 0.0))
    >>> w.walk.tolist(), w.plan.detect.tolist() == [[0, 1 << 53, 0, 0]]
    ([0, 1, 2, 3], True)
    """

    kind = "nodes"

    def __init__(self, compiled: CompiledMaze, credit: str = "scope") -> None:
        self.compiled, self.arrays = compiled, maze_arrays(compiled, credit)
        self.slots = self.arrays.slots
        self._layout = StateLayout(compiled)

    def walked(self, direction: Direction, cells: int, now: Conditions) -> Walked:
        hit, miss = thresholds(np.array([1.0 - now.p_fn, now.p_fp])).tolist()
        ex = walk_thresholds(self.arrays, direction, cells, now.targets, hit, miss,
                             1.0 - now.p_lost)
        walk = np.arange(cells, dtype=state_dtype(max(1, (cells - 1).bit_length())))
        return Walked(walk, *prepared(self._layout, ex.survive, ex.detect, ex.credit,
                                      ex.masks))

    def facts(self, direction: Direction, cells: int, targets: Sequence[NodeId],
              p_fp: float, p_fn: float) -> WalkFacts:
        return walk_cells(self.arrays, direction, cells, targets, p_fp, p_fn)
