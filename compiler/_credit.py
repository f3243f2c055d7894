"""Credit: which decisions a detection teaches (docs/mazes.md, "Credit").

Every intersection k has a **merge node** m(k): the nearest node through which
every path from k back to start passes, its immediate post-dominator towards
start (start itself when there is none nearer). On the reversed maze rooted at
start this is k's immediate dominator, which networkx computes.

On a walk, the **open scopes** at a node are the intersections the walk has
left in this loop and whose merge node it has not entered since. The walk is
cut into **segments** at every intersection it leaves and at every node where
an open scope closes; the nodes of a segment share one **credit set**:

- ``scope`` (the default): the open scopes, so a target deep in a tree credits
  every decision that led to it, and a target behind one branch of a
  reconverging fan credits only that fan's decision;
- ``region`` (the earlier rule): the most recent intersection left, so only the
  last decision before the target is taught.

A merge node of a scope that is not open cuts nothing: a cut there would split
a segment into two with the same credit set, and so double its false
positives. In a series-parallel maze (trees, the bundled mazes) the credit set
of a node is the same on every walk through it; :func:`credit_by_node` checks
that, exactly when the maze without start is acyclic.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from ._errors import MazeError
from ._maze import Maze, NodeId
from ._networkx import nx
from ._rules import CREDIT_RULES

__all__ = ["Segment", "merge_nodes", "segments", "credit_by_node",
           "credited_nodes", "CreditMap", "check_credit", "most_credited_segments"]

#: Most (node, open scopes) states :func:`credit_by_node` explores before giving up.
MAX_CREDIT_STATES = 200_000


@dataclass(frozen=True)
class Segment:
    """A run of a walk's nodes that share one credit set (intersection numbers, ascending)."""

    nodes: tuple[NodeId, ...]
    credit: tuple[int, ...]


@dataclass(frozen=True)
class CreditMap:
    """Per node, every credit set a walk through it can have (``scope`` rule).

    ``exact`` is false when the maze without start has cycles (states reached
    only along a path that revisits a node are included) or when the
    exploration stopped at :data:`MAX_CREDIT_STATES` (``complete`` false).
    """

    sets: dict[NodeId, frozenset[tuple[int, ...]]]
    exact: bool
    complete: bool

    @property
    def fixed(self) -> bool:
        """The credit set is a fixed function of the node."""
        return all(len(s) <= 1 for s in self.sets.values())

    def walk_dependent(self) -> tuple[NodeId, ...]:
        """Nodes whose credit set depends on the walk, in the maze's node order."""
        return tuple(n for n, s in self.sets.items() if len(s) > 1)


def check_credit(credit: str) -> str:
    """``credit`` itself when it is one of :data:`CREDIT_RULES`; raises otherwise."""
    if credit not in CREDIT_RULES:
        raise MazeError(f"Credit rule {credit!r} is not one of {', '.join(CREDIT_RULES)}")
    return credit


def merge_nodes(maze: Maze, intersections: Sequence[NodeId]) -> tuple[NodeId, ...]:
    """m(k) for each intersection node, in order.

    >>> from cellsynth.compiler import load_maze
    >>> merge_nodes(load_maze("circulatory"), [2, 12])
    (10, 1)
    """
    reverse = maze.graph().reverse(copy=False)
    dominator = nx.immediate_dominators(reverse, maze.start)
    # Start is the root: newer networkx leaves it out, older maps it to itself.
    return tuple(dominator.get(node, maze.start) for node in intersections)


def segments(maze: Maze, numbers: dict[NodeId, int], merge: dict[int, NodeId],
             nodes: Sequence[NodeId], credit: str = "scope") -> tuple[Segment, ...]:
    """Cut the walk entering ``nodes`` in turn (from start) into segments.

    ``numbers`` maps intersection nodes to their numbers, ``merge`` numbers to
    merge nodes.
    """
    check_credit(credit)
    result: list[Segment] = []
    run: list[NodeId] = []
    open_scopes: list[int] = []
    previous = maze.start
    for node in nodes:
        left = numbers.get(previous, 0)
        closing = [k for k in open_scopes if merge[k] == node] if credit == "scope" else []
        if (left or closing) and run:
            result.append(Segment(tuple(run), tuple(sorted(open_scopes))))
            run = []
        if left:
            open_scopes = [*open_scopes, left] if credit == "scope" else [left]
        open_scopes = [k for k in open_scopes if k not in closing]
        if credit == "scope" and left and merge[left] == node:
            open_scopes.remove(left)        # a branch straight into its own merge node
        run.append(node)
        previous = node
    if run:
        result.append(Segment(tuple(run), tuple(sorted(open_scopes))))
    return tuple(result)


def credited_nodes(maze: Maze, numbers: dict[NodeId, int], merge: dict[int, NodeId],
                   credit: str = "scope") -> frozenset[NodeId]:
    """The nodes where a detection credits something on at least one walk: the targets a
    cell can learn. Under ``region`` every node entered after leaving an intersection;
    under ``scope`` every node with a non-empty credit set (docs/mazes.md)."""
    check_credit(credit)
    if credit == "scope":
        cmap = credit_by_node(maze, numbers, merge)
        return frozenset(n for n, sets in cmap.sets.items() if any(sets))
    seen: set[NodeId] = set()
    queue = deque(v for node in numbers for v in maze.branches_of(node))
    while queue:
        node = queue.popleft()
        if node in seen:
            continue
        seen.add(node)
        if node != maze.start:
            queue.extend(maze.branches_of(node))
    return frozenset(seen)


def credit_by_node(maze: Maze, numbers: dict[NodeId, int],
                   merge: dict[int, NodeId]) -> CreditMap:
    """Every ``scope`` credit set each node can have, by exploring (node, open scopes)."""
    sets: dict[NodeId, set[tuple[int, ...]]] = {n: set() for n in maze.nodes}
    first = frozenset({numbers[maze.start]}) if maze.start in numbers else frozenset()
    queue = deque((v, first) for v in dict.fromkeys(maze.branches_of(maze.start)))
    seen = set(queue)
    while queue and len(seen) <= MAX_CREDIT_STATES:
        node, opened = queue.popleft()
        here = frozenset(k for k in opened if merge[k] != node)
        sets[node].add(tuple(sorted(here)))
        if node == maze.start:
            continue
        k = numbers.get(node, 0)
        after = here | {k} if k else here
        for v in dict.fromkeys(maze.branches_of(node)):
            state = (v, frozenset(after))
            if state not in seen:
                seen.add(state)
                queue.append(state)
    acyclic = nx.is_directed_acyclic_graph(maze.graph().subgraph(
        [n for n in maze.nodes if n != maze.start]))
    return CreditMap({n: frozenset(s) for n, s in sets.items()}, acyclic,
                     not queue)


def most_credited_segments(maze: Maze, numbers: dict[NodeId, int],
                           merge: dict[int, NodeId]) -> int | None:
    """The most segments with a non-empty ``scope`` credit set any walk has, by dynamic
    programming over (node, open scopes) when the maze without start is acyclic; None when
    it is not (or the states exceed :data:`MAX_CREDIT_STATES`), and callers fall back.

    f(v, O) is the most credited segments a walk adds after entering v with open scopes O:
    stepping to w opens v's scope, closes those merging at w, and starts a segment when v
    is an intersection or a scope closed; that segment counts when its set is non-empty.
    """
    rest = maze.graph().subgraph([n for n in maze.nodes if n != maze.start])
    if not nx.is_directed_acyclic_graph(rest):
        return None
    closes: dict[NodeId, frozenset[int]] = {}
    for k, m in merge.items():
        closes[m] = closes.get(m, frozenset()) | {k}

    def step(v: NodeId, opened: frozenset[int], w: NodeId) -> tuple[int, frozenset[int]]:
        k = numbers.get(v, 0)
        shut = closes.get(w, frozenset())
        after = (opened | {k} if k else opened) - shut
        return int(bool((k or opened & shut) and after)), after

    best: dict[tuple[NodeId, frozenset[int]], int] = {}
    # Iterative post-order: a state's value needs its successors' values first.
    stack: list[tuple[NodeId, frozenset[int]]] = []
    firsts = []
    for w in dict.fromkeys(maze.branches_of(maze.start)):
        k = numbers.get(maze.start, 0)
        after = (frozenset({k}) if k else frozenset()) - closes.get(w, frozenset())
        firsts.append((int(bool(after)), (w, after)))
        stack.append((w, after))
    while stack:
        state = stack[-1]
        if state in best:
            stack.pop()
            continue
        v, opened = state
        if v == maze.start:
            best[state] = 0
            stack.pop()
            continue
        moves = [step(v, opened, w) + (w,) for w in dict.fromkeys(maze.branches_of(v))]
        pending = [(w, after) for _, after, w in moves if (w, after) not in best]
        if pending:
            if len(best) + len(stack) > MAX_CREDIT_STATES:
                return None
            stack.extend(pending)
            continue
        best[state] = max(gain + best[(w, after)] for gain, after, w in moves)
        stack.pop()
    return max(gain + best[state] for gain, state in firsts)
