"""The paper's authors' random "circulative networks", drawn as their code draws them.

Pervan and Murphey's public code (GitHub ``anapervan/temp-bayesian-particles``,
``graph_generation.py``, ``create_graph``) draws its test networks so: an N × N matrix of
links, each present with probability 2/N; only forward links (upper triangle) and links
back to the heart (node 0) kept, no self-links; a node with no out-link gets one to a
random node ahead (the last node: to the heart), a node with no in-link one from a random
node behind; a node with more than 5 out-links loses random ones until it has 5; the
whole drawn again until the longest cycle its depth-first search finds is under 3 ln N.
Their ``main`` then draws the target, a node of 1..N − 2, from the same generator: it is
the network's default target.

:func:`authors_network` makes exactly those calls, in that order, on
``numpy.random.RandomState(seed)``: so it returns the network their ``create_graph(N)``
returns after ``numpy.random.seed(seed)`` (their code draws from NumPy's global generator,
and seeds it nowhere; this is the convention that names their networks by a seed).
"""

from __future__ import annotations

import math

import numpy as np

from ._errors import MazeError
from ._maze import Maze, RawEdge, RawNode, build_maze, check_generated

__all__ = ["authors_network", "population", "MAX_AUTHORS_NODES"]

#: Most nodes :func:`authors_network` draws: its depth-first search, the authors', walks
#: every path of the network, so its time grows exponentially with the nodes.
MAX_AUTHORS_NODES = 40

_OUT_LINKS = 5        # their outgoing_threshold
_CYCLE = 3            # their c: the longest cycle is under c·ln N


def authors_network(n: int, seed: int = 0) -> Maze:
    """The authors' network of ``n`` nodes for ``seed`` (see the module docstring); node
    ``i`` is the integer i, start is node 0, each node's branches in ascending order.

    >>> maze = authors_network(10, seed=2)
    >>> maze.start, len(maze.nodes), all(len(b) <= 5 for b in maze.branches)
    (0, 10, True)
    """
    if not isinstance(n, int) or isinstance(n, bool) or not 3 <= n <= MAX_AUTHORS_NODES:
        raise MazeError(f"An authors' network needs 3 to {MAX_AUTHORS_NODES} nodes (their "
                        f"search of its cycles grows exponentially), not {n!r}")
    check_generated(n, f"An authors' network of n={n}")
    rng = np.random.RandomState(seed)
    while True:
        links = _draw(rng, n)
        graph = {str(i): [str(j) for j in range(n) if links[i, j] == 1] for i in range(n)}
        if _longest_cycle(graph) < _CYCLE * np.log(n):
            break
    edges = [(i, j) for i in range(n) for j in range(n) if links[i, j] == 1]
    # Their main draws the target next, from the same generator: a node of 1..n − 2.
    target = int(rng.choice(np.arange(1, n - 1)))
    name = f"authors-n{n}-{seed}"
    try:
        return build_maze(name, 0, [RawNode(i) for i in range(n)],
                          [RawEdge(k, u, v) for k, (u, v) in enumerate(edges)],
                          targets=(target,))
    except MazeError as error:
        raise MazeError(f"The authors' generator drew, for n={n} and seed {seed}, a network "
                        f"cellsynth cannot walk ({error}); try another seed") from None


def _draw(rng: np.random.RandomState, n: int) -> np.ndarray:
    """One draw of their links matrix, their calls in their order."""
    drawn = rng.choice([0, 1], p=[(1 - 2 / n), (2 / n)], size=(n, n))
    links = np.triu(drawn, 1)
    links[:, 0] = drawn[:, 0]
    for i in range(n):
        links[i, i] = 0
        if sum(links[i]) == 0:                      # no dead ends
            ahead = [0] if i == n - 1 else list(range(i + 1, n))
            links[i, rng.choice(ahead)] = 1
        if sum(links[:, i]) == 0:                   # no dead beginnings
            behind = list(range(n)) if i == 0 else list(range(i))
            links[rng.choice(behind), i] = 1
        out = np.where(links[i] == 1)
        while len(out[0]) > _OUT_LINKS:             # at most five out-links
            links[i][rng.choice(out[0])] = 0
            out = np.where(links[i] == 1)
    return links


def _longest_cycle(graph: dict[str, list[str]]) -> int:
    """Their ``dfs([], g, '0')``'s second result, computed as their recursion computes it
    (its bookkeeping is theirs, quirks included: it decides which draws are kept)."""
    longest = 0

    def search(visited: list[str], node: str) -> None:
        nonlocal longest
        if node not in visited:
            visited.append(node)
            for neighbour in graph[node]:
                search(visited, neighbour)
                longest = max(longest, len(visited))
                visited = ["0"]

    search([], "0")
    return longest


def population(q: float, n: int) -> int:
    """The authors' number of agents for a network of ``n`` nodes where a random policy
    passes the target with probability ``q``: ⌊1/q + (log₂ n)²⌋ (their
    ``calculate_parameters``, γ = 1).

    >>> population(0.25, 10)
    15
    """
    return math.floor(1.0 / q + math.log2(n) ** 2)
