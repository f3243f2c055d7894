"""The maze as transit physics moves cells through it (docs/transit.md), as integer arrays.

Under transit a cell is at a node or on an edge, and a step moves it at most one node
(:mod:`~cellsynth.sim.engine.harness._transit`). What a step needs of the maze is its graph
(:class:`TransitPlan`: successors by branch code, edge lengths, intersection numbers, the
scopes each node closes, the dwell and survival thresholds, where cells meet) and, for
the detections, one fact per node: how far along its **chain** it lies.

A segment of a walk (docs/mazes.md, "Credit") is cut wherever an intersection is left,
so every node of it but the last has a single branch: a segment is its first node's chain
(the nodes reached from it by single branches, up to and including the first
intersection or start) cut short where the cell left it. ``end[n]`` is the steps from n to
its chain's end; ``reach[n]`` (:func:`target_reach`, per set of targets) is ``end`` of the
first target on n's chain, −1 where there is none. A segment from node f to node u holds a
target exactly when ``reach[f] >= end[u]``: so a cell keeps only its segment's first node,
and its detection is drawn against the targets in force when it leaves the segment.
"""

from __future__ import annotations

from typing import NamedTuple

import networkx as nx
import numpy as np

from cellsynth.compiler import CompiledMaze

from ..config._params import Params
from ._nodes import _as_words, maze_arrays
from ._protocol import thresholds

__all__ = ["TransitPlan", "transit_plan", "target_reach", "record_every",
           "longest_loop_steps"]


class TransitPlan(NamedTuple):
    """A maze as a transit step reads it, over node indices (maze node order).

    ``succ`` (N, P) int64 successors by code (−1 past the last), ``degree`` (N,) branches,
    ``number`` (N,) intersection numbers (0: none), ``length`` (N, P) int64 steps on each
    branch's edge, ``dwell`` (N,) uint64 thresholds of each node's chance that a cell stays
    a step, ``keep`` (N,) uint64 thresholds of surviving the entry into a node (start's
    with the global p_lost), ``closes`` (N, W) uint64 the scopes (bit k − 1 of word
    (k − 1) // 64) each node closes, ``meets`` (N,) bool where cells meet, ``end`` (N,)
    int64 steps to the end of each node's chain, the start node, and whether credit is
    ``scope``."""

    succ: np.ndarray
    degree: np.ndarray
    number: np.ndarray
    length: np.ndarray
    dwell: np.ndarray
    keep: np.ndarray
    closes: np.ndarray
    meets: np.ndarray
    end: np.ndarray
    start: int
    scope: bool


def transit_plan(compiled: CompiledMaze, params: Params) -> TransitPlan:
    """``compiled``'s :class:`TransitPlan` under ``params`` (its credit rule, dwell, p_lost
    and where cells meet).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> plan = transit_plan(compile_maze(load_maze("two-path")),
    ...                     Params(physics="transit", dwell="authors"))
    >>> plan.end.tolist(), (plan.dwell / 2.0 ** 53).round(3).tolist()
    ([0, 1, 1], [0.333, 0.5, 0.5])
    """
    maze, arrays = compiled.maze, maze_arrays(compiled, params.credit)
    N = len(maze.nodes)
    length = np.zeros(arrays.succ.shape, dtype=np.int64)
    for u, steps in enumerate(maze.lengths):
        length[u, :len(steps)] = steps
    if params.dwell == "authors":
        p_dwell = 1.0 / (arrays.degree + 1.0)
    else:
        p_dwell = np.array([params.p_dwell if p is None else p for p in maze.p_dwell])
    keep = arrays.keep.copy()
    keep[arrays.start] *= 1.0 - params.p_lost
    meets = np.ones(N, dtype=bool) if params.meet == "everywhere" else (
        np.arange(N) == arrays.start)
    return TransitPlan(arrays.succ, arrays.degree, arrays.number, length,
                       thresholds(p_dwell), thresholds(keep), _as_words(arrays.closes),
                       meets, _chain_ends(arrays.succ, arrays.degree, arrays.start),
                       arrays.start, arrays.credit == "scope")


def _chain_ends(succ: np.ndarray, degree: np.ndarray, start: int) -> np.ndarray:
    """(N,) steps from each node to its chain's end (an intersection or start: 0)."""
    end = np.full(len(degree), -1, dtype=np.int64)
    for n in range(len(degree)):
        path = []
        while end[n] < 0 and degree[n] == 1 and n != start:
            path.append(n)
            n = int(succ[n, 0])
        if end[n] < 0:
            end[n] = 0
        for steps, m in enumerate(reversed(path), start=int(end[n]) + 1):
            end[m] = steps
    return end


def target_reach(plan: TransitPlan, target: np.ndarray) -> np.ndarray:
    """(N,) int64: for each node, ``end`` of the first target (``target`` (N,) bool) on its
    chain, −1 where none is (see the module docstring).

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> plan = transit_plan(compile_maze(load_maze("circulatory")), Params(physics="transit"))
    >>> on = np.zeros(24, dtype=bool); on[12] = True          # node 13, a leg's artery
    >>> target_reach(plan, on)[12:15].tolist(), plan.end[12:15].tolist()
    ([3, -1, -1], [3, 2, 1])
    """
    reach = np.full(len(target), -1, dtype=np.int64)
    ends = (plan.degree != 1) | (np.arange(len(target)) == plan.start)
    # Nodes nearest their chain's end first: a node's reach is its own or its successor's.
    for n in np.argsort(plan.end, kind="stable"):
        if target[n]:
            reach[n] = plan.end[n]
        elif not ends[n]:
            reach[n] = reach[plan.succ[n, 0]]
    return reach


def record_every(compiled: CompiledMaze, params: Params) -> int:
    """Steps between two records: ``params.record_every``, else the maze's shortest loop.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> record_every(compile_maze(load_maze("circulatory")), Params(physics="transit"))
    9
    """
    return params.record_every or compiled.maze.shortest_loop()


def longest_loop_steps(compiled: CompiledMaze, params: Params) -> float | None:
    """The expected steps of the maze's slowest loop under ``params``' dwell: each edge's
    ``length`` plus, at the node it leaves, d/(1 − d) steps of dwelling (d its dwell
    chance), summed along the longest path from start back to start; None where a cycle
    avoids start (a trapped cell never completes its loop). After (T + 1) times as many
    steps the alive cells have completed T loops on average at least.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> cm = compile_maze(load_maze("two-path"))
    >>> longest_loop_steps(cm, Params(physics="transit", p_dwell=0.5))
    4.0
    """
    plan, maze = transit_plan(compiled, params), compiled.maze
    dwell = plan.dwell.astype(np.float64) / 2.0 ** 53
    graph = nx.DiGraph()
    for u, succ in enumerate(maze.branches):
        wait = dwell[u] / (1.0 - dwell[u])
        for code, target in enumerate(succ):
            v = maze.index(target)
            v = -1 if v == plan.start else v        # into start: the path's end
            steps = wait + float(plan.length[u, code])
            if not graph.has_edge(u, v) or graph[u][v]["steps"] < steps:
                graph.add_edge(u, v, steps=steps)
    if not nx.is_directed_acyclic_graph(graph):
        return None
    return float(nx.dag_longest_path_length(graph, weight="steps"))
