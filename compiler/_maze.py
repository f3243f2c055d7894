"""The maze as given: a validated directed multigraph with one start node.

A :class:`Maze` is what a maze file says, checked against every rule of
``docs/mazes.md`` and frozen. It knows nothing of policies or bits; :mod:`._compile` derives
those. Validation lives in :func:`build_maze`, which every loader calls, so a
JSON, GraphML or GML file is held to exactly the same rules.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TypeGuard

from ._errors import MazeError
from ._networkx import nx

__all__ = ["Maze", "NodeId", "RawNode", "RawEdge", "build_maze"]

#: A node id exactly as the maze file gives it.
NodeId = str | int


@dataclass(frozen=True)
class RawNode:
    """A node as read from a file, before validation."""

    id: object
    p_lost: object = 0.0
    label: str | None = None
    p_dwell: object = None


@dataclass(frozen=True)
class RawEdge:
    """An edge as read from a file, before validation; ``index`` is its file position."""

    index: int
    source: object
    target: object
    code: object = None
    length: object = 1


@dataclass(frozen=True)
class Maze:
    """A validated cyclic maze.

    Parameters
    ----------
    name : str
        The maze's name.
    start : NodeId
        Where every loop begins and ends.
    nodes : tuple of NodeId
        Node ids in file order (this order numbers the intersections).
    p_lost : tuple of float
        Per node, the probability that a cell entering it is lost for good.
    branches : tuple of tuple of NodeId
        Per node, its out-neighbours indexed by branch code.
    targets : tuple of NodeId
        Default target nodes (may be empty).
    labels : tuple of str or None
        Per node, an optional human-readable label.
    lengths : tuple of tuple of int
        Per node, the steps a cell takes on each branch's edge under transit physics
        (docs/transit.md), by branch code; every one 1 when not given.
    p_dwell : tuple of float or None
        Per node, its own chance that a cell there stays a step (transit physics), or
        None where the node gives none; all None when not given.

    Examples
    --------
    >>> from cellsynth.compiler import load_maze
    >>> maze = load_maze("two-path")
    >>> maze.start, maze.branches_of("hub")
    ('hub', ('L', 'R'))
    """

    name: str
    start: NodeId
    nodes: tuple[NodeId, ...]
    p_lost: tuple[float, ...]
    branches: tuple[tuple[NodeId, ...], ...]
    targets: tuple[NodeId, ...] = ()
    labels: tuple[str | None, ...] = ()
    lengths: tuple[tuple[int, ...], ...] = ()
    p_dwell: tuple[float | None, ...] = ()
    _index: dict = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        # A frozen dataclass cannot assign normally; the index is derived state, and a
        # maze that names no lengths or dwell chances is the maze whose are the defaults.
        object.__setattr__(self, "_index", {n: i for i, n in enumerate(self.nodes)})
        if not self.lengths:
            object.__setattr__(self, "lengths", tuple((1,) * len(b) for b in self.branches))
        if not self.p_dwell:
            object.__setattr__(self, "p_dwell", (None,) * len(self.nodes))

    def index(self, node: NodeId) -> int:
        """Position of ``node`` in :attr:`nodes`; raises :class:`MazeError` if unknown."""
        try:
            return self._index[node]
        except (KeyError, TypeError):
            raise MazeError(f"Node {node!r} is not a node of maze {self.name!r}") from None

    def __contains__(self, node: object) -> bool:
        try:
            return node in self._index
        except TypeError:
            return False

    def branches_of(self, node: NodeId) -> tuple[NodeId, ...]:
        """Out-neighbours of ``node`` by branch code."""
        return self.branches[self.index(node)]

    def with_targets(self, targets: Iterable[object]) -> Maze:
        """The same maze with other default targets: node ids, or their text as on a
        command line (``"5"`` names node 5).

        >>> from cellsynth.compiler import load_maze
        >>> load_maze("four-path").with_targets(["A"]).targets
        ('A',)
        """
        by_text = {str(n): n for n in self.nodes}
        found: list[NodeId] = []
        for target in targets:
            node = by_text.get(str(target))
            if _valid_id(target) and target in self:
                node = target
            if node is None:
                raise MazeError(f"Target {target!r} is not a node of maze {self.name!r}")
            if node not in found:
                found.append(node)
        return dataclasses.replace(self, targets=tuple(found))

    def with_name(self, name: str) -> Maze:
        """The same maze under another name (a non-empty string, as a maze file's)."""
        if not isinstance(name, str) or not name:
            raise MazeError(f"A maze's name must be a non-empty string, not {name!r}")
        return dataclasses.replace(self, name=name)

    def graph(self) -> nx.MultiDiGraph:
        """The maze as a networkx multigraph: one edge per branch, keyed by its code.

        >>> from cellsynth.compiler import load_maze
        >>> sorted(load_maze("two-path").graph().edges(keys=True))
        [('L', 'hub', 0), ('R', 'hub', 0), ('hub', 'L', 0), ('hub', 'R', 1)]
        """
        graph = nx.MultiDiGraph()
        graph.add_nodes_from(self.nodes)
        graph.add_edges_from((u, v, code) for u, succ in zip(self.nodes, self.branches)
                             for code, v in enumerate(succ))
        return graph

    @property
    def edge_count(self) -> int:
        """Number of edges (branches) in the maze."""
        return sum(len(b) for b in self.branches)

    def shortest_loop(self) -> int:
        """The length in steps of the maze's shortest loop (edges' ``length`` summed): the
        transit physics' default ``record_every`` (docs/transit.md).

        >>> from cellsynth.compiler import load_maze
        >>> load_maze("circulatory").shortest_loop(), load_maze("two-path").shortest_loop()
        (9, 2)
        """
        return self._shortest_loop

    # Kept once found (the instance is frozen): a run and its estimate each ask, and the
    # search builds a graph of every edge.
    @functools.cached_property
    def _shortest_loop(self) -> int:
        graph = nx.DiGraph()
        start = self.index(self.start)
        for u, (succ, lengths) in enumerate(zip(self.branches, self.lengths)):
            for v, steps in zip(succ, lengths):
                v = self.index(v)
                # Into start, a copy of it: the shortest loop is the shortest path there.
                v = -1 if v == start else v
                if not graph.has_edge(u, v) or graph[u][v]["steps"] > steps:
                    graph.add_edge(u, v, steps=steps)
        return int(nx.shortest_path_length(graph, start, -1, weight="steps"))


#: The most nodes a generator builds: past any maze whose cells could be simulated (B grows
#: with the intersections), checked before anything is built.
MAX_GENERATED_NODES = 10**6


def check_generated(nodes: int, what: str) -> None:
    """Refuse, before building it, a generated maze of more than
    :data:`MAX_GENERATED_NODES` nodes (``what`` describes it)."""
    if nodes > MAX_GENERATED_NODES:
        raise MazeError(f"{what} has {nodes:,} nodes; cellsynth generates mazes of at most "
                        f"{MAX_GENERATED_NODES:,} nodes")


def build_maze(name: object, start: object, nodes: Sequence[RawNode],
               edges: Sequence[RawEdge], targets: Iterable[object] = ()) -> Maze:
    """Validate a maze read from a file and freeze it.

    Raises
    ------
    MazeError
        Naming the node, edge or field at fault, for every rejection of docs/mazes.md.
    """
    if not isinstance(name, str) or not name:
        raise MazeError(f"Field 'name' must be a non-empty string, not {name!r}")
    ids = _check_nodes(nodes)
    index = {n: i for i, n in enumerate(ids)}
    start_id = _check_start(start, index)
    branches, lengths = _check_edges(ids, index, edges)
    p_lost = tuple(_check_p_lost(raw) for raw in nodes)
    p_dwell = tuple(_check_p_dwell(raw) for raw in nodes)
    target_ids = _check_targets(targets, index)
    _check_out_edges(ids, branches)
    _check_reachability(ids, index, start_id, branches)
    if not any(len(b) >= 2 for b in branches):
        raise MazeError(f"Maze {name!r} has no intersection (no node with two or more "
                        f"out-edges): there is nothing to learn")
    return Maze(name, start_id, ids, p_lost, branches, target_ids,
                tuple(raw.label for raw in nodes), lengths, p_dwell)


def _valid_id(node: object) -> TypeGuard[NodeId]:
    # bool is an int subclass, but `true` as a node id is a typo, not an id.
    return isinstance(node, (str, int)) and not isinstance(node, bool)


def _check_nodes(nodes: Sequence[RawNode]) -> tuple[NodeId, ...]:
    if not nodes:
        raise MazeError("Field 'nodes' is empty: a maze needs at least one node")
    seen: dict[NodeId, None] = {}
    # Reports, --targets and node names on a command line spell ids as text, so two ids
    # that read alike (1 and "1") would be one node to a reader and two to the maze.
    spelled: dict[str, NodeId] = {}
    for position, raw in enumerate(nodes):
        if not _valid_id(raw.id):
            raise MazeError(f"Node #{position} has id {raw.id!r}, which is neither a "
                            f"string nor an integer")
        if raw.id in seen:
            raise MazeError(f"Node {raw.id!r} is listed more than once")
        if str(raw.id) in spelled:
            raise MazeError(f"Nodes {spelled[str(raw.id)]!r} and {raw.id!r} read alike as "
                            f"text; give them distinct names")
        seen[raw.id] = None
        spelled[str(raw.id)] = raw.id
    return tuple(seen)


def _check_start(start: object, index: dict) -> NodeId:
    if start is None:
        raise MazeError("Field 'start' is missing: a maze needs a start node")
    if not _valid_id(start) or start not in index:
        raise MazeError(f"Start node {start!r} is not a node of the maze")
    return start


def _check_p_lost(raw: RawNode) -> float:
    p = raw.p_lost
    ok = (isinstance(p, (int, float)) and not isinstance(p, bool)
          and math.isfinite(p) and 0.0 <= p <= 1.0)
    if not ok:
        raise MazeError(f"Node {raw.id!r} has p_lost {p!r}, which is not a number in [0, 1]")
    return float(p)  # type: ignore[arg-type]  # checked to be a finite int or float above


def _check_p_dwell(raw: RawNode) -> float | None:
    p = raw.p_dwell
    if p is None:
        return None
    ok = (isinstance(p, (int, float)) and not isinstance(p, bool)
          and math.isfinite(p) and 0.0 <= p < 1.0)
    if not ok:
        raise MazeError(f"Node {raw.id!r} has p_dwell {p!r}, which is not a number in [0, 1) "
                        f"(at 1 a cell there would never move on)")
    return float(p)  # type: ignore[arg-type]  # checked to be a finite int or float above


#: The longest edge, in steps: past any vessel a run could cross (and within the 64-bit
#: counts a run keeps of a cell's steps).
MAX_LENGTH = 2**31 - 1


def _check_length(edge: RawEdge) -> int:
    steps = edge.length
    if not isinstance(steps, int) or isinstance(steps, bool) or not 1 <= steps <= MAX_LENGTH:
        raise MazeError(f"Edge #{edge.index} ({edge.source!r} -> {edge.target!r}) has length "
                        f"{steps!r}, which is not a whole number of steps from 1 to "
                        f"{MAX_LENGTH}")
    return steps


def _check_edges(ids: tuple[NodeId, ...], index: dict, edges: Sequence[RawEdge]
                 ) -> tuple[tuple[tuple[NodeId, ...], ...], tuple[tuple[int, ...], ...]]:
    out: list[list[RawEdge]] = [[] for _ in ids]
    for edge in edges:
        for end in (edge.source, edge.target):
            if not _valid_id(end) or end not in index:
                raise MazeError(f"Edge #{edge.index} ({edge.source!r} -> {edge.target!r}) "
                                f"names unknown node {end!r}")
        _check_length(edge)
        out[index[edge.source]].append(edge)
    ordered = [_order_branches(ids[i], out[i]) for i in range(len(ids))]
    branches = tuple(tuple(e.target for e in node) for node in ordered)
    lengths = tuple(tuple(_check_length(e) for e in node) for node in ordered)
    return branches, lengths  # type: ignore[return-value]  # ends checked to be ids above


def _order_branches(node: NodeId, edges: list[RawEdge]) -> list[RawEdge]:
    """A node's out-edges by branch code (file order where none gives a code)."""
    coded = [e for e in edges if e.code is not None]
    if not coded:
        return edges
    if len(coded) != len(edges):
        raise MazeError(f"Node {node!r} gives a code on some of its out-edges but not on "
                        f"all of them")
    codes = [e.code for e in edges]
    if not _is_permutation(codes):
        raise MazeError(f"Node {node!r} has branch codes {codes!r}; they must be exactly "
                        f"0..{len(edges) - 1}")
    by_code = dict(zip(codes, edges))
    return [by_code[k] for k in range(len(edges))]


def _is_permutation(codes: list[object]) -> bool:
    ints = all(isinstance(c, int) and not isinstance(c, bool) for c in codes)
    return ints and sorted(codes) == list(range(len(codes)))  # type: ignore[type-var]


def _check_targets(targets: Iterable[object], index: dict) -> tuple[NodeId, ...]:
    found: list[NodeId] = []
    for target in targets:
        if not _valid_id(target) or target not in index:
            raise MazeError(f"Target {target!r} is not a node of the maze")
        if target not in found:
            found.append(target)
    return tuple(found)


def _check_out_edges(ids: tuple[NodeId, ...], branches: tuple[tuple[NodeId, ...], ...]) -> None:
    for node, succ in zip(ids, branches):
        if not succ:
            raise MazeError(f"Node {node!r} has no out-edge: a cell there could never move on")


def _check_reachability(ids: tuple[NodeId, ...], index: dict, start: NodeId,
                        branches: tuple[tuple[NodeId, ...], ...]) -> None:
    graph = nx.DiGraph()
    graph.add_nodes_from(range(len(ids)))
    graph.add_edges_from((u, index[v]) for u, succ in enumerate(branches) for v in succ)
    s = index[start]
    reached, returns = nx.descendants(graph, s) | {s}, nx.ancestors(graph, s) | {s}
    for j, node in enumerate(ids):
        if j not in reached:
            raise MazeError(f"Node {node!r} cannot be reached from start node {start!r}")
    for j, node in enumerate(ids):
        if j not in returns:
            raise MazeError(f"Start node {start!r} cannot be reached from node {node!r}: "
                            f"a cell there could never come back")
