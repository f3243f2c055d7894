"""The compiled maze: bundled figures, and properties over random mazes.

The brute force here is written independently of cellsynth's walker and
counting DP: it walks every one of the Π P_i policies by hand.
"""

import itertools
import math

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from cellsynth.compiler import (
    Maze,
    MazeError,
    RawEdge,
    RawNode,
    build_maze,
    compile_maze,
    load_maze,
    random_maze,
)


def test_circulatory_figures(circulatory):
    cm = circulatory
    assert cm.B == 7 and cm.policy_bits == 5 and cm.success_bits == 2
    assert [(i.node, i.P, i.bits, i.offset, i.lsb) for i in cm.intersections] == [
        (2, 7, 3, 0, 2), (12, 4, 2, 3, 0)]
    assert cm.counts.loops == 28 and cm.counts.trapped_policies == 0
    assert cm.counts.method == "dynamic programming" and cm.counts.complete
    assert len(cm.loops) == 28 and cm.listing_complete
    assert cm.region_bits == 2 and cm.direction_bits == 3


def test_small_bundled_figures():
    assert compile_maze(load_maze("two-path")).B == 2
    four = compile_maze(load_maze("four-path"))
    assert four.B == 3 and four.counts.loops == 4


def test_four_path_target_policy_is_01():
    four = compile_maze(load_maze("four-path"))
    [loop] = [w for w in four.loops if "T" in w.nodes]
    assert four.pattern(loop) == "01"


def test_regions_of_a_circulatory_walk(circulatory):
    # Field 1 = 6 (node 2 -> 9), field 2 = 3 (node 12 -> 22, the head).
    walk = circulatory.walk(circulatory.policy_word((6, 3)))
    assert walk.nodes == (2, 9, 10, 11, 12, 22, 23, 24, 1)
    assert walk.regions == (0, 1, 1, 1, 1, 2, 2, 2, 2)
    assert walk.visited_regions() == (1, 2)
    assert walk.nodes_in_region(1) == (9, 10, 11, 12)


def test_field_value_beyond_p_takes_c_mod_p(circulatory):
    # Field 1 = 7 is not a branch of node 2 (P = 7): it takes branch 7 mod 7 = 0.
    assert circulatory.walk(circulatory.policy_word((7, 0))).nodes[1] == 3


def test_policy_word_layout(circulatory):
    word = circulatory.policy_word((5, 2))
    assert circulatory.format_policy(word) == "10110"
    assert circulatory.fields(word) == (5, 2)
    assert circulatory.format_state((word << 2) | 0b01) == "1011001"


def test_policy_word_rejects_wide_fields(circulatory):
    with pytest.raises(MazeError, match=r"^Field 2 \(node 12\) is 2 bits wide; 4 does not fit$"):
        circulatory.policy_word((0, 4))


def test_intersection_at(circulatory):
    assert circulatory.intersection_at(12).number == 2
    with pytest.raises(MazeError, match=r"^Node 13 is not an intersection of maze "
                                        r"'circulatory'$"):
        circulatory.intersection_at(13)


def test_large_maze_is_counted_without_enumerating():
    cm = compile_maze(random_maze(2000, 300, seed=3))
    assert cm.I == 300 and cm.counts.complete and cm.counts.steps == 0
    assert cm.counts.loops > 2**300 and cm.counts.trapped_policies == 0
    assert not cm.listing_complete


def test_enumeration_budget_is_reported():
    maze = random_maze(60, 30, seed=5, inner_cycles=20, window=3)
    full = compile_maze(maze)
    cut = compile_maze(maze, max_steps=10)
    assert full.counts.complete and not cut.counts.complete
    assert cut.counts.loops <= full.counts.loops
    assert cut.counts.trapped_policies <= full.counts.trapped_policies


# ----------------------------------------------------------------- brute force

def brute_force(maze):
    """Walk every valid policy by hand: (distinct loops, trapped count, walk per policy)."""
    inter = [n for n, b in zip(maze.nodes, maze.branches) if len(b) >= 2]
    succ = dict(zip(maze.nodes, maze.branches))
    loops, trapped, walks = set(), 0, {}
    for policy in itertools.product(*(range(len(succ[n])) for n in inter)):
        choice = dict(zip(inter, policy))
        node, seen, path = maze.start, set(), []
        while True:
            code = choice.get(node, 0)
            path.append((node, code))
            node = succ[node][code]
            if node == maze.start:
                loops.add(tuple(path))
                break
            if node in seen:
                trapped += 1
                break
            seen.add(node)
        walks[policy] = (tuple(path), node != maze.start)
    return len(loops), trapped, walks


@st.composite
def mazes(draw, inner_cycles):
    """Random valid mazes of 2..7 nodes, start 0, with or without cycles avoiding start."""
    n = draw(st.integers(2, 7))
    edges = []
    for u in range(n):
        if inner_cycles:
            targets = st.integers(0, n - 1)
        else:  # forward edges or back to start only: the maze without start is acyclic
            targets = st.sampled_from([0] + list(range(u + 1, n)))
        extra = draw(st.lists(targets, max_size=3))
        # The first edge keeps every node reachable and able to return: a spine.
        edges.append((u, (u + 1) % n))
        edges.extend((u, v) for v in extra)
    draw(st.randoms()).shuffle(edges)
    nodes = [RawNode(i, 0.0) for i in range(n)]
    raw = [RawEdge(i, u, v) for i, (u, v) in enumerate(edges)]
    try:
        return build_maze("random", 0, nodes, raw)
    except MazeError:  # no intersection drawn
        from hypothesis import assume
        assume(False)


def check_against_brute_force(maze):
    ps = [len(b) for b in maze.branches if len(b) >= 2]
    # Every walk listed: a policy takes one walk, so there are at most prod(ps) (past the
    # default's 1024 a listing stops, and says so: a drawn maze can have more loops).
    cm = compile_maze(maze, max_listed=math.prod(ps))
    assert cm.B == sum(math.ceil(math.log2(p)) for p in ps) + len(ps)
    loops, trapped, walks = brute_force(maze)
    assert cm.counts.complete
    assert cm.counts.loops == loops
    assert cm.counts.trapped_policies == trapped
    assert cm.counts.total_policies == math.prod(ps) == len(walks)
    # Every policy returns or is trapped, and the listed walks account for all of them.
    assert sum(cm.policies_taking(w) for w in cm.loops) + trapped == len(walks)
    assert cm.listing_complete and len(cm.loops) == loops
    for policy, (path, is_trapped) in walks.items():
        walk = cm.walk(cm.policy_word(policy))
        assert walk.trapped == is_trapped
        assert walk.nodes == tuple(v for v, _ in path[1:]) + (walk.nodes[-1],)
    return cm


SETTINGS = settings(deadline=None,
                    suppress_health_check=[HealthCheck.filter_too_much])


#: A drawn maze with more loops (1026) than a listing holds by default (1024).
_MANY_LOOPS = Maze("random", 0, tuple(range(7)), (0.0,) * 7,
                   ((1, 1), (2, 2, 2), (3, 3, 3), (4, 4, 4), (5, 0, 5, 5), (6, 0, 0, 6), (0, 0)),
                   (), (None,) * 7)


def test_a_listing_past_its_bound_stops_and_says_so():
    cut, full = compile_maze(_MANY_LOOPS), compile_maze(_MANY_LOOPS, max_listed=2000)
    assert cut.counts.loops == full.counts.loops == 1026 and cut.counts.complete
    assert len(cut.loops) == 1024 and not cut.listing_complete
    assert len(full.loops) == 1026 and full.listing_complete


@SETTINGS
@given(mazes(inner_cycles=False))
@example(_MANY_LOOPS)
def test_acyclic_mazes_match_brute_force(maze):
    cm = check_against_brute_force(maze)
    assert cm.counts.trapped_policies == 0 and cm.counts.cyclic_components == 0


@SETTINGS
@given(mazes(inner_cycles=True))
def test_cyclic_mazes_match_brute_force(maze):
    check_against_brute_force(maze)


@SETTINGS
@given(mazes(inner_cycles=True))
def test_regions_follow_the_last_intersection_left(maze):
    cm = compile_maze(maze)
    number = {i.node: i.number for i in cm.intersections}
    for walk in cm.loops + cm.trapped:
        region, previous = 0, maze.start
        for node, r in zip(walk.nodes, walk.regions):
            region = number.get(previous, region)
            assert r == region
            previous = node
