"""Positions for drawing a maze.

Two layouts, both left to right from start:

- ``layers`` (small mazes): x is the breadth-first distance from start, each
  layer spread in the maze's node order;
- ``tree`` (large vascular mazes, chosen by ``auto`` past :data:`TREE_NODES`
  nodes when the maze without start is acyclic): x is the longest path from
  start, so a vascular tree's arteries fan out from the heart, its capillary
  beds line up, and its veins merge back towards the right, mirroring the
  arteries; each layer is ordered by the mean height of the nodes flowing into
  it and spread evenly, so branches stay beside their parent and veins beside
  the beds they drain.
"""

from __future__ import annotations

from ._errors import MazeError
from ._maze import Maze, NodeId
from ._networkx import nx

__all__ = ["maze_layout", "LAYOUTS", "TREE_NODES"]

#: The layouts :func:`maze_layout` draws.
LAYOUTS = ("auto", "layers", "tree")
#: ``auto`` draws the ``tree`` layout for mazes with more nodes than this.
TREE_NODES = 40


def maze_layout(maze: Maze, style: str = "auto") -> dict[NodeId, tuple[float, float]]:
    """Node positions (see the module docstring).

    >>> from cellsynth.compiler import load_maze
    >>> maze_layout(load_maze("two-path"))
    {'hub': (0.0, 0.0), 'L': (1.0, 0.5), 'R': (1.0, -0.5)}
    >>> pos = maze_layout(load_maze("circulatory"), "tree")
    >>> pos[1], pos[2], pos[13], pos[15]
    ((0.0, 0.0), (1.0, 0.0), (6.0, 1.5), (8.0, 1.5))
    """
    if style not in LAYOUTS:
        raise MazeError(f"Layout {style!r} is not one of {', '.join(LAYOUTS)}")
    rest = maze.graph().subgraph([n for n in maze.nodes if n != maze.start])
    acyclic = nx.is_directed_acyclic_graph(rest)
    if style == "tree" and not acyclic:
        raise MazeError(f"Maze {maze.name!r} has cycles away from start; use the layers "
                        f"layout")
    if style == "tree" or (style == "auto" and acyclic and len(maze.nodes) > TREE_NODES):
        return _tree(maze, rest)
    return _layers(maze)


def _layers(maze: Maze) -> dict[NodeId, tuple[float, float]]:
    depth = nx.single_source_shortest_path_length(maze.graph(), maze.start)
    layers: dict[int, list[NodeId]] = {}
    for node in maze.nodes:
        layers.setdefault(depth[node], []).append(node)
    positions = {}
    for d, nodes in layers.items():
        for i, node in enumerate(nodes):
            positions[node] = (float(d), (len(nodes) - 1) / 2 - i)
    return {n: positions[n] for n in maze.nodes}


def _tree(maze: Maze, rest: nx.DiGraph) -> dict[NodeId, tuple[float, float]]:
    graph = maze.graph()
    x: dict[NodeId, int] = {maze.start: 0}
    for node in nx.topological_sort(rest):
        x[node] = max((x[u] + 1 for u in graph.predecessors(node) if u in x), default=1)
    layers: dict[int, list[NodeId]] = {}
    for node in maze.nodes:
        layers.setdefault(x[node], []).append(node)
    # Left to right, each layer ordered by the mean height of what flows into it (ties in
    # node order), then spread evenly: branches stay beside their parent, veins beside
    # the beds they drain.
    y: dict[NodeId, float] = {maze.start: 0.0}
    order = {n: i for i, n in enumerate(maze.nodes)}
    for d in sorted(layers)[1:]:
        def barycentre(node: NodeId) -> tuple[float, int]:
            ys = [y[u] for u in graph.predecessors(node) if u in y and u != maze.start]
            return (-sum(ys) / len(ys) if ys else 0.0, order[node])
        nodes = sorted(layers[d], key=barycentre)
        for i, node in enumerate(nodes):
            y[node] = (len(nodes) - 1) / 2 - i
    return {n: (float(x[n]), y[n]) for n in maze.nodes}
