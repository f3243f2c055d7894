"""Random mazes for benchmarks, examples and stress tests.

:func:`random_maze` builds a maze of ``n`` nodes of which ``intersections``
branch. Node 0 is start; a spine 0 → 1 → … → n−1 → 0 keeps every node
reachable and able to return; extra branches jump a few nodes ahead (or back
to start near the end), so the maze without start is acyclic unless
``inner_cycles`` asks for short backward edges, each closing a small cycle.
"""

from __future__ import annotations

import numpy as np

from ._errors import MazeError
from ._maze import Maze, RawEdge, RawNode, build_maze, check_generated

__all__ = ["random_maze", "random_network"]


def random_maze(n: int, intersections: int, seed: int | np.random.Generator = 0, *,
                max_branches: int = 4, window: int = 8, inner_cycles: int = 0) -> Maze:
    """A random valid maze with ``n`` nodes and exactly ``intersections`` intersections.

    Parameters
    ----------
    n : int
        Number of nodes (node 0 is start).
    intersections : int
        Number of nodes with two or more branches (1 ≤ intersections < n).
    seed : int or numpy.random.Generator
        Source of randomness.
    max_branches : int
        Largest P_i drawn (P_i is uniform in 2..max_branches).
    window : int
        Forward branches land at most this many nodes ahead.
    inner_cycles : int
        Number of backward edges, each closing a short cycle that avoids start.

    Examples
    --------
    >>> from cellsynth.compiler import compile_maze
    >>> cm = compile_maze(random_maze(50, 10, seed=1))
    >>> cm.I, cm.counts.trapped_policies
    (10, 0)
    """
    if not 1 <= intersections < n:
        raise MazeError(f"A random maze needs 1 <= intersections < n, not "
                        f"intersections={intersections!r}, n={n!r}")
    if max_branches < 2 or window < 1 or inner_cycles < 0:
        raise MazeError("max_branches must be at least 2, window at least 1 and "
                        "inner_cycles non-negative")
    check_generated(n, f"A random maze of n={n}")
    rng = np.random.default_rng(seed)
    branching = set(int(i) for i in rng.choice(np.arange(1, n), intersections, replace=False))
    # Backward edges come from distinct branching nodes spread along the spine.
    candidates = sorted(b for b in branching if b >= 2)
    cyclic = set(int(c) for c in rng.choice(candidates, min(inner_cycles, len(candidates)),
                                            replace=False)) if inner_cycles else set()
    edges: list[tuple[int, int]] = []
    for u in range(n):
        spine = (u + 1) % n
        edges.append((u, spine))
        if u not in branching:
            continue
        extra = int(rng.integers(2, max_branches + 1)) - 1
        for j in range(extra):
            if u in cyclic and j == 0:
                edges.append((u, u - 1 - int(rng.integers(0, 2)) if u >= 3 else u - 1))
                continue
            ahead = u + 1 + int(rng.integers(0, window))
            edges.append((u, ahead if ahead < n else 0))
    nodes = [RawNode(i) for i in range(n)]
    raw_edges = [RawEdge(i, u, v) for i, (u, v) in enumerate(edges)]
    return build_maze(f"random-{n}-{intersections}", 0, nodes, raw_edges)


def random_network(n: int, successors: int = 2, seed: int | np.random.Generator = 0) -> Maze:
    """A random strongly connected network shaped like the paper's authors' own: node 0 is
    start; every other node links forward to the next node (a spine that keeps the maze
    connected) and to ``successors − 1`` more nodes drawn from the nodes further on and
    start; the last node links back to start. Links only go forward or back to start, so
    nothing is trapped.

    >>> from cellsynth.compiler import compile_maze
    >>> cm = compile_maze(random_network(10, 2, seed=1))
    >>> cm.I, cm.counts.trapped_policies
    (8, 0)
    """
    if n < 3 or successors < 2:
        raise MazeError(f"A random network needs n >= 3 and successors >= 2, not n={n!r}, "
                        f"successors={successors!r}")
    check_generated(n, f"A random network of n={n}")
    rng = np.random.default_rng(seed)
    edges: list[tuple[int, int]] = [(0, 1)]
    for u in range(1, n - 1):
        ahead = [0, *range(u + 2, n)]
        extra = rng.choice(ahead, min(successors - 1, len(ahead)), replace=False)
        edges += [(u, u + 1)] + [(u, int(v)) for v in extra]
    edges.append((n - 1, 0))
    nodes = [RawNode(i) for i in range(n)]
    raw_edges = [RawEdge(i, u, v) for i, (u, v) in enumerate(edges)]
    return build_maze(f"network-n{n}-s{successors}-{seed}", 0, nodes, raw_edges)
