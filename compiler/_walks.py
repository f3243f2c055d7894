"""Walks, loops and trapped policies (docs/mazes.md).

A policy fixes a branch at every intersection, so from start a cell's walk is
determined. All functions here work on a :class:`Graph`: the maze as integer
adjacency (node ``u`` has successors ``succ[u]``; ``number[u]`` is its
intersection number, 0 for a plain node).

Counting. Let ``loops(v)`` be the number of distinct ways a walk that has just
entered ``v`` can continue back to start, and ``trap(v)`` the probability that
it is trapped instead when every field is drawn uniformly (the fraction of
policies that are trapped). A walk is trapped at its first revisit, before it
chooses again, so each intersection decides at most once and these
probabilities are products of ``1 / P_i``. Nodes of the maze without start form
strongly connected components; a walk leaves a component for good, so both
quantities are a dynamic programme over the condensation in reverse
topological order. Only inside a cyclic component does the history matter, and
there the simple paths are enumerated, within a step budget. When the maze
without start is acyclic (docs/mazes.md's easy case) no enumeration happens at all.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction

from ._networkx import nx

__all__ = ["Graph", "WalkTrace", "trace_walk", "iter_walks", "count_walks", "WalkCounts"]


@dataclass(frozen=True)
class Graph:
    """Integer form of a maze.

    ``succ[u]`` lists u's successors by branch code; ``number[u]`` is u's
    intersection number, 0 for a plain node (which has exactly one successor).
    """

    start: int
    succ: tuple[tuple[int, ...], ...]
    number: tuple[int, ...]


@dataclass(frozen=True)
class WalkTrace:
    """One walk in integer form: the nodes entered and the (intersection, code) choices."""

    nodes: tuple[int, ...]
    regions: tuple[int, ...]
    choices: tuple[tuple[int, int], ...]
    trapped: bool


@dataclass(frozen=True)
class WalkCounts:
    """Exact (or, when ``complete`` is false, lower-bound) loop and trap figures."""

    loops: int
    trapped_fraction: Fraction
    complete: bool
    steps: int
    cyclic_components: int


def trace_walk(graph: Graph, fields: tuple[int, ...]) -> WalkTrace:
    """Walk the policy ``fields`` (one code per intersection; codes taken mod P_i)."""
    nodes: list[int] = []
    regions: list[int] = []
    choices: list[tuple[int, int]] = []
    seen: set[int] = set()
    u, region = graph.start, 0
    while True:
        succ, k = graph.succ[u], graph.number[u]
        if k:
            code = fields[k - 1] % len(succ)
            choices.append((k, code))
            region, u = k, succ[code]
        else:
            u = succ[0]
        nodes.append(u)
        regions.append(region)
        if u == graph.start:
            return WalkTrace(tuple(nodes), tuple(regions), tuple(choices), False)
        if u in seen:
            return WalkTrace(tuple(nodes), tuple(regions), tuple(choices), True)
        seen.add(u)


def iter_walks(graph: Graph, max_steps: int) -> Iterator[WalkTrace]:
    """Every distinct walk from start, loops and trapped ones, codes in ascending order.

    Stops silently after ``max_steps`` branch decisions; callers compare what
    they got against :func:`count_walks` to know whether a listing is complete.
    """
    nodes: list[int] = []
    regions: list[int] = []
    choices: list[tuple[int, int]] = []
    seen: set[int] = set()
    # A frame: [node, region on leaving it, next code to try, len(choices) on entry].
    stack: list[list[int]] = [[graph.start, 0, 0, 0]]
    steps = 0
    while stack and steps < max_steps:
        frame = stack[-1]
        u, region, code, depth = frame
        if code >= len(graph.succ[u]):
            stack.pop()
            del choices[depth:]
            if len(stack) > 0:
                seen.discard(nodes.pop())
                regions.pop()
            continue
        frame[2] += 1
        steps += 1
        k = graph.number[u]
        del choices[depth:]
        if k:
            choices.append((k, code))
            region = k
        v = graph.succ[u][code]
        if v == graph.start or v in seen:
            yield WalkTrace(tuple(nodes) + (v,), tuple(regions) + (region,), tuple(choices),
                            v != graph.start)
            continue
        nodes.append(v)
        regions.append(region)
        seen.add(v)
        stack.append([v, region, 0, len(choices)])


def count_walks(graph: Graph, max_steps: int) -> WalkCounts:
    """Count loops and the trapped fraction of policies by the condensation DP."""
    components = _components(graph)
    entries = _entries(graph, components)
    loops = [0] * len(graph.succ)
    trap = [Fraction(0)] * len(graph.succ)
    budget = _Budget(max_steps)
    cyclic = 0
    for members in components:
        if len(members) == 1 and members[0] not in graph.succ[members[0]]:
            loops[members[0]], trap[members[0]] = _step(graph, members[0], loops, trap)
            continue
        cyclic += 1
        member_set = set(members)
        for entry in (m for m in members if m in entries):
            loops[entry], trap[entry] = _enumerate_component(
                graph, entry, member_set, loops, trap, budget)
    total_loops, total_trap = _step(graph, graph.start, loops, trap)
    return WalkCounts(total_loops, total_trap, not budget.exhausted, budget.used, cyclic)


def _step(graph: Graph, u: int, loops: list[int], trap: list[Fraction]) -> tuple[int, Fraction]:
    # Leaving u: its successors are taken with equal probability 1/P (P = 1 for a plain node).
    succ = graph.succ[u]
    n = sum(1 if v == graph.start else loops[v] for v in succ)
    t = sum((trap[v] for v in succ if v != graph.start), Fraction(0))
    return n, t / len(succ)


class _Budget:
    def __init__(self, limit: int) -> None:
        self.limit, self.used, self.exhausted = limit, 0, False

    def spend(self) -> bool:
        self.used += 1
        if self.used > self.limit:
            self.exhausted = True
        return not self.exhausted


def _enumerate_component(graph: Graph, entry: int, members: set[int], loops: list[int],
                         trap: list[Fraction], budget: _Budget) -> tuple[int, Fraction]:
    """Simple paths inside one cyclic component from ``entry``, combined with the DP outside."""
    n, t = 0, Fraction(0)
    path = {entry}
    stack = [(entry, iter(graph.succ[entry]), Fraction(1))]
    while stack:
        u, branches, weight = stack[-1]
        v = next(branches, None)
        if v is None:
            stack.pop()
            path.discard(u)
            continue
        if not budget.spend():
            break
        share = weight / len(graph.succ[u])
        if v == graph.start:
            n += 1
        elif v in path:
            t += share
        elif v not in members:
            n += loops[v]
            t += share * trap[v]
        else:
            path.add(v)
            stack.append((v, iter(graph.succ[v]), share))
    return n, t


def _entries(graph: Graph, components: list[list[int]]) -> set[int]:
    """Nodes a walk can enter a component by: from start or from another component."""
    component = [-1] * len(graph.succ)
    for c, members in enumerate(components):
        for m in members:
            component[m] = c
    return {v for u, succ in enumerate(graph.succ) for v in succ
            if v != graph.start and (u == graph.start or component[u] != component[v])}


def _components(graph: Graph) -> list[list[int]]:
    """Strongly connected components of the maze without start, sinks first (as the DP
    needs: a component's successors are counted before it)."""
    rest = nx.DiGraph()
    rest.add_nodes_from(u for u in range(len(graph.succ)) if u != graph.start)
    rest.add_edges_from((u, v) for u, succ in enumerate(graph.succ) for v in succ
                        if graph.start not in (u, v))
    dag = nx.condensation(rest)
    return [sorted(dag.nodes[c]["members"]) for c in reversed(list(nx.topological_sort(dag)))]
