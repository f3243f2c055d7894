"""Positions for drawing a maze: layers by distance from start, left to right."""

from __future__ import annotations

import networkx as nx

from ._maze import Maze, NodeId

__all__ = ["maze_layout"]


def maze_layout(maze: Maze) -> dict[NodeId, tuple[float, float]]:
    """Node positions: x is the breadth-first distance from start, y spreads each layer.

    >>> from cellsynth.compiler import load_maze
    >>> maze_layout(load_maze("two-path"))
    {'hub': (0.0, 0.0), 'L': (1.0, 0.5), 'R': (1.0, -0.5)}
    """
    depth = nx.single_source_shortest_path_length(maze.graph(), maze.start)
    layers: dict[int, list[NodeId]] = {}
    for node in maze.nodes:
        layers.setdefault(depth[node], []).append(node)
    positions = {}
    for d, nodes in layers.items():
        for i, node in enumerate(nodes):
            positions[node] = (float(d), (len(nodes) - 1) / 2 - i)
    return {n: positions[n] for n in maze.nodes}
