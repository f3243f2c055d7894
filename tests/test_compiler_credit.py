"""Merge nodes, segments and credit sets (docs/mazes.md, "Credit"), hand-checked and against
a brute-force reading of the rule."""

import json

import networkx as nx
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cellsynth.compiler import (
    CREDIT_RULES,
    MazeError,
    budget_json,
    budget_report,
    check_credit,
    compile_maze,
    load_maze,
    parse_maze_json,
    random_maze,
    vascular_tree,
)


def credit_at(cm, walk, credit="scope"):
    """Per node entered, the credit set of its segment."""
    return [(n, s.credit) for s in cm.segments(walk, credit) for n in s.nodes]


def test_circulatory_merge_nodes_and_credit_sets(circulatory):
    assert circulatory.merge_nodes == (10, 1)      # node 2 merges at 10, node 12 at start
    cmap = circulatory.credit_map()
    assert cmap.fixed and cmap.exact and cmap.complete
    assert cmap.sets[3] == {(1,)} and cmap.sets[13] == {(2,)}
    assert cmap.sets[10] == {()} and cmap.sets[11] == {()}
    walk = circulatory.walk(circulatory.policy_word((0, 0)))     # through 3 and 13
    assert credit_at(circulatory, walk) == [
        (2, ()), (3, (1,)), (10, ()), (11, ()), (12, ()), (13, (2,)), (14, (2,)), (15, (2,)),
        (1, ())]
    # The earlier rule credits the region: node 10 still credits node 2's decision.
    assert dict(credit_at(circulatory, walk, "region"))[10] == (1,)


def test_three_level_binary_tree():
    cm = compile_maze(vascular_tree(3, targets=["C010"]))
    nodes = [i.node for i in cm.intersections]
    assert nodes == ["A", "A0", "A1", "A00", "A01", "A10", "A11"]
    assert cm.merge_nodes == ("V", "V0", "V1", "V00", "V01", "V10", "V11")
    walk = cm.walk(cm.policy_word((0, 1, 0, 0, 0, 0, 0)))
    credit = dict(credit_at(cm, walk))
    # The bed three decisions deep credits all three: A (1), A0 (2), A01 (5).
    assert credit["C010"] == credit["V010"] == (1, 2, 5)
    assert (credit["V01"], credit["V0"], credit["V"], credit["H"]) == ((1, 2), (1,), (), ())
    assert dict(credit_at(cm, walk, "region"))["C010"] == (5,)
    assert cm.credit_map().fixed
    assert "a fixed function of the node" in budget_report(cm)


CROSS = {"name": "cross-link", "start": "s",
         "nodes": [{"id": n} for n in ("s", "X", "a", "b", "Y", "c", "d", "m")],
         "edges": [["s", "X"], ["X", "a"], ["X", "b"], ["a", "Y"], ["b", "c"], ["Y", "c"],
                   ["Y", "d"], ["c", "m"], ["d", "m"], ["m", "s"]],
         "targets": ["c"]}


def test_cross_link_makes_the_credit_set_depend_on_the_walk():
    cm = compile_maze(parse_maze_json(json.dumps(CROSS)))
    assert cm.merge_nodes == ("m", "m")
    via_y = credit_at(cm, cm.walk(cm.policy_word((0, 0))))   # X -> a -> Y -> c
    via_b = credit_at(cm, cm.walk(cm.policy_word((1, 0))))   # X -> b -> c
    assert dict(via_y)["c"] == (1, 2) and dict(via_b)["c"] == (1,)
    cmap = cm.credit_map()
    assert not cmap.fixed and cmap.walk_dependent() == ("c",)
    assert "depend on the walk at 1 node: 'c'" in budget_report(cm)
    report = budget_json(cm)
    assert report["credit"] == {"rule": "scope", "fixed": False, "walk_dependent": ["c"],
                                "exact": True, "complete": True}
    assert [i["merge_node"] for i in report["intersections"]] == ["m", "m"]


def test_start_as_intersection_merges_at_itself():
    cm = compile_maze(load_maze("two-path"))
    assert cm.merge_nodes == ("hub",)
    assert credit_at(cm, cm.walk(0)) == [("L", (1,)), ("hub", ())]


def test_credit_rule_names():
    assert CREDIT_RULES == ("scope", "region") and check_credit("region") == "region"
    with pytest.raises(MazeError, match=r"^Credit rule 'last' is not one of scope, region$"):
        check_credit("last")


# --- the rule read literally, by brute force -------------------------------------------

def brute_merge(maze, node):
    """The nearest node every path from ``node`` back to start passes: a node d ≠ node
    whose removal cuts ``node`` off from start, first met on a shortest path."""
    graph = nx.DiGraph(maze.graph())
    if node == maze.start:
        return maze.start
    path = nx.shortest_path(graph, node, maze.start)
    for d in path[1:]:
        if d == maze.start:
            return d
        cut = graph.copy()
        cut.remove_node(d)
        if not nx.has_path(cut, node, maze.start):
            return d
    raise AssertionError("unreachable")


def literal_credit(cm, walk):
    """Open scopes at every node entered: the intersections left in this loop whose merge
    node has not been entered since (computed node by node, no segments)."""
    merge = {i.number: brute_merge(cm.maze, i.node) for i in cm.intersections}
    number = {i.node: i.number for i in cm.intersections}
    left: list[tuple[int, int]] = []                      # (intersection, position left)
    out = []
    previous = cm.maze.start
    for position, node in enumerate(walk.nodes):
        if previous in number:
            left.append((number[previous], position))
        entered = walk.nodes[: position + 1]
        open_ = sorted(k for k, at in left if merge[k] not in entered[at:])
        out.append((node, tuple(open_)))
        previous = node
    return out


@settings(deadline=None)
@given(n=st.integers(4, 14), inter=st.integers(1, 4), seed=st.integers(0, 10_000),
       cycles=st.integers(0, 1))
def test_compiled_credit_sets_agree_with_the_literal_rule(n, inter, seed, cycles):
    cm = compile_maze(random_maze(n, min(inter, n - 1), seed=seed, max_branches=3,
                                  inner_cycles=cycles))
    assert cm.merge_nodes == tuple(brute_merge(cm.maze, i.node) for i in cm.intersections)
    for walk in cm.loops + cm.trapped:
        segs = cm.segments(walk)
        assert [x for s in segs for x in s.nodes] == list(walk.nodes)
        assert credit_at(cm, walk) == literal_credit(cm, walk)
        # Cuts fall exactly where an intersection is left or an open scope closes.
        starts = {sum(len(s.nodes) for s in segs[:j]) for j in range(1, len(segs))}
        literal = literal_credit(cm, walk)
        number = {i.node for i in cm.intersections}
        prev = [cm.maze.start, *walk.nodes[:-1]]
        expected = {p for p in range(1, len(walk.nodes))
                    if prev[p] in number or set(literal[p - 1][1]) - set(literal[p][1])}
        assert starts == expected
