"""Walks without tables: every cell walks the maze node by node, vectorized over cells.

The maze is compiled once into dense integer tables of its *graph*
(:class:`MazeArrays`: successors by branch code, intersection numbers, the
survival factor 1 − p_lost of every node, the scopes each node closes), never
of its policy space, so a loop costs cells × walk length whatever B is. At
each step every walking cell on an intersection asks its own logic for the
branch (the ``direction`` output with ``region`` = that intersection, taken
mod P; :meth:`CellBackend.direction`), and every cell follows one edge.

Along the way each cell keeps what docs/mazes.md's credit rule needs: its
open scopes (a row of I bits), the detection slot of its current segment and
whether a target of this loop lies in it. A segment starts at the first node,
where an intersection is left and where an open scope closes; under ``region``
its credit set is {k} for the intersection k last left and it is slot k − 1,
under ``scope`` the open scopes and the next slot in order. A walk that has not
returned after entering as many nodes as the maze has is trapped (it must have
reached some node twice) and survives with probability 0.

The result, :class:`Execution`, is what the harness draws against: per cell
the survival probability, per slot the detection probability (1 − p_fn where a
target lies in the segment, else p_fp; 0 for no segment) and the credit set,
as an index into :attr:`Execution.masks`. The tables of
:mod:`._walk_tables` give the same :class:`Execution` for small mazes; the
golden histories check that the two agree to the bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from cellsynth.compiler import CompiledMaze, NodeId, check_credit

__all__ = ["MazeArrays", "maze_arrays", "Execution", "CreditSets", "walk_cells", "unique_rows",
           "walk_edges", "passes_targets"]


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
    """Compile ``compiled``'s graph into :class:`MazeArrays` for rule ``credit``.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> a = maze_arrays(compile_maze(load_maze("four-path")))
    >>> a.succ.tolist(), a.number.tolist(), a.keep.tolist(), a.slots
    ([[1, 2, 3, 4], [0, -1, -1, -1], [0, -1, -1, -1], [0, -1, -1, -1], [0, -1, -1, -1]], \
[1, 0, 0, 0, 0], [1.0, 1.0, 1.0, 0.5, 1.0], 1)
    """
    check_credit(credit)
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


@dataclass(frozen=True)
class Execution:
    """One loop's walks: ``survive`` (M,), ``detect`` (M, slots) probabilities and
    ``credit`` (M, slots) indices into ``masks`` (K, I) bool, row 0 the empty set."""

    survive: np.ndarray
    detect: np.ndarray
    credit: np.ndarray
    masks: np.ndarray

    def credit_mask(self, slot: int) -> np.ndarray:
        """(M, I) bool: every cell's credit set in ``slot``."""
        return np.take(self.masks, self.credit[:, slot], axis=0)


class CreditSets:
    """Distinct credit sets seen so far, numbered in order of first sight (0 = empty)."""

    def __init__(self, intersections: int) -> None:
        self.I = intersections
        self._ids: dict[bytes, int] = {}
        self._rows: list[np.ndarray] = []
        self.number(np.zeros((1, intersections), dtype=bool))

    def number(self, rows: np.ndarray) -> np.ndarray:
        """The id of every row of ``rows`` (n, I) bool, numbering new sets."""
        if len(rows) == 0:
            return np.zeros(0, dtype=np.int64)
        unique, inverse = unique_rows(np.packbits(rows, axis=1))
        ids = np.empty(len(unique), dtype=np.int64)
        for j, (key, row) in enumerate(zip(map(bytes, unique), np.unpackbits(
                unique, axis=1, count=self.I).astype(bool))):
            if key not in self._ids:
                self._ids[key] = len(self._rows)
                self._rows.append(row)
            ids[j] = self._ids[key]
        return ids[inverse.ravel()]

    def masks(self) -> np.ndarray:
        return np.array(self._rows, dtype=bool).reshape(len(self._rows), self.I)


def unique_rows(rows: np.ndarray, counts: bool = False):
    """np.unique over the rows of a uint8 array (n, bytes), through a void view (many times
    faster than ``axis=0``): the sorted distinct rows, then the inverse or the counts."""
    rows = np.ascontiguousarray(rows, dtype=np.uint8)
    flat = rows.view(np.dtype((np.void, rows.shape[1]))).ravel()
    if counts:
        unique, extra = np.unique(flat, return_counts=True)
    else:
        unique, extra = np.unique(flat, return_inverse=True)
    return unique.view(np.uint8).reshape(-1, rows.shape[1]), extra.ravel()


def walk_cells(arrays: MazeArrays, direction: Callable[[np.ndarray], np.ndarray],
               cells: int, targets: Sequence[NodeId], p_fp: float, p_fn: float) -> Execution:
    """Walk ``cells`` cells from start (see the module docstring).

    ``direction(region)`` answers, for a region per cell ((M,) int, 0 for cells
    not on an intersection), every cell's branch code ((M,) int).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> a = maze_arrays(compile_maze(load_maze("four-path")))
    >>> ex = walk_cells(a, lambda region: np.arange(4), 4, ["T"], 0.1, 0.2)
    >>> ex.survive.tolist(), ex.detect[:, 0].tolist()
    ([1.0, 1.0, 0.5, 1.0], [0.1, 0.8, 0.1, 0.1])
    """
    S, start = arrays.slots, arrays.start
    scope = arrays.credit == "scope"
    target = arrays.on(targets)
    survive = np.ones(cells)
    detect = np.zeros((cells, S))
    credit = np.zeros((cells, S), dtype=np.int64)
    sets = CreditSets(arrays.closes.shape[1])
    # Per walking cell (compacted as cells finish): index, node, open scopes, slot, count, hit.
    idx = np.arange(cells)
    node = np.full(cells, start, dtype=np.int64)
    opened = np.zeros((cells, arrays.closes.shape[1]), dtype=bool)
    slot = np.full(cells, -1, dtype=np.int64)
    count = np.zeros(cells, dtype=np.int64)
    hit = np.zeros(cells, dtype=bool)
    p_hit, p_miss = 1.0 - p_fn, p_fp
    for step in range(len(arrays.nodes)):
        if not len(idx):
            break
        k = arrays.number[node]
        at = np.flatnonzero(k)
        code = np.zeros(len(idx), dtype=np.int64)
        if len(at):
            region = np.zeros(cells, dtype=np.int64)
            region[idx[at]] = k[at]
            code[at] = np.asarray(direction(region), dtype=np.int64)[idx[at]] % arrays.degree[
                node[at]]
        v = arrays.succ[node, code]
        survive[idx] *= arrays.keep[v]
        cut = k > 0
        if scope:
            shut = np.take(arrays.closes, v, axis=0)
            cut |= (opened & shut).any(axis=1)
            opened[at, k[at] - 1] = True
            opened &= ~shut
        else:
            opened[at] = False
            opened[at, k[at] - 1] = True
        if step == 0:
            cut[:] = True
        _close(detect, idx, slot, hit, cut, p_hit, p_miss)
        new = np.flatnonzero(cut & opened.any(axis=1))
        slot[cut] = -1
        hit[cut] = False
        if len(new):
            slot[new] = count[new] if scope else k[new] - 1
            count[new] += 1
            inside = new[slot[new] < S]           # a trapped walk may wander past S
            slot[new[slot[new] >= S]] = -1
            credit[idx[inside], slot[inside]] = sets.number(opened[inside])
        hit |= target[v]
        done = v == start
        _close(detect, idx, slot, hit, done, p_hit, p_miss)
        stay = ~done
        idx, node, opened, slot, count, hit = (idx[stay], v[stay], opened[stay], slot[stay],
                                               count[stay], hit[stay])
    survive[idx] = 0.0          # trapped: never back at start
    return Execution(survive, detect, credit, sets.masks())


def _close(detect: np.ndarray, idx: np.ndarray, slot: np.ndarray, hit: np.ndarray,
           ending: np.ndarray, p_hit: float, p_miss: float) -> None:
    """Record the detection probability of the segments that end here."""
    rows = np.flatnonzero(ending & (slot >= 0))
    detect[idx[rows], slot[rows]] = np.where(hit[rows], p_hit, p_miss)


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
