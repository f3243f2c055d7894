"""Walks numbered by path: the decision tree of a maze's walks, each cell's walk index from
its codes, and runs by path that equal runs node by node to the bit."""

import itertools
import json

import numba
import numpy as np
import pytest

from cellsynth.compiler import (
    compile_maze,
    load_maze,
    parse_maze_json,
    random_network,
    vascular_tree,
)
from cellsynth.sim import GateBackend, ModelBackend, Params, ScenarioError, simulate
from cellsynth.sim.analysis import particle_filter
from cellsynth.sim.engine import Execution, walks_for
from cellsynth.sim.engine.walks import _choice, walk_paths
from cellsynth.sim.engine.walks import _paths as _walk_paths
from cellsynth.sim.engine.walks import descend as descend_cells

TRAP = {"name": "trap", "start": "s", "nodes": [{"id": "s"}, {"id": "a"}, {"id": "b"}],
        "edges": [["s", "a"], ["a", "b"], ["a", "s"], ["b", "a"], ["b", "s"]]}


def _trap():
    return compile_maze(parse_maze_json(json.dumps(TRAP)))


def descend(paths, codes: np.ndarray) -> np.ndarray:
    """The walk indices of cells whose codes are ``codes`` (I, M), row k − 1 the code at
    intersection k: each cell's logic asked with its own region, as cells are."""
    cells = np.arange(codes.shape[1])

    def direction(region):
        return np.where(region > 0, codes[np.maximum(region, 1) - 1, cells], 0).astype(
            codes.dtype)
    return descend_cells(paths, direction, codes.shape[1])


def _walk_of(cm, codes: np.ndarray) -> int:
    """The listed walk (its index) that a policy with these codes, one per intersection,
    takes: by the compiler's own walk."""
    walk = cm.walk(cm.policy_word(tuple(int(c) % i.P for c, i in
                                        zip(codes, cm.intersections))))
    return (cm.loops + cm.trapped).index(walk)


@pytest.mark.parametrize("name", ["two-path", "four-path", "circulatory"])
def test_every_policy_descends_to_its_own_walk(name):
    # Every field value (unused codes too, taken mod P), against the compiler's walk.
    cm = compile_maze(load_maze(name))
    paths = walk_paths(cm)
    assert paths.walks == len(cm.loops) + len(cm.trapped)
    values = [range(1 << i.bits) for i in cm.intersections]
    codes = np.array(list(itertools.product(*values)), dtype=np.uint8).T
    expected = [_walk_of(cm, column) for column in codes.T]
    assert descend(paths, codes).tolist() == expected


def test_trapped_walks_are_leaves_too():
    cm = _trap()
    paths = walk_paths(cm)
    assert (paths.walks, len(cm.trapped)) == (3, 1)
    codes = np.array([[0, 0, 1, 1], [0, 1, 0, 1]], dtype=np.uint8)
    assert descend(paths, codes).tolist() == [_walk_of(cm, c) for c in codes.T]


def test_a_vascular_tree_has_few_walks_and_a_shallow_tree():
    # 2^30 policies, 32 walks: each walk asks at most 4 intersections, one a level.
    cm = compile_maze(load_maze("vascular"))
    paths = walk_paths(cm)
    assert (cm.counts.total_policies, paths.walks, paths.depth) == (2 ** 30, 32, 4)
    rng = np.random.default_rng(0)
    codes = rng.integers(0, 1 << cm.direction_bits, size=(cm.I, 500)).astype(np.uint8)
    assert descend(paths, codes).tolist() == [_walk_of(cm, c) for c in codes.T]


def test_representative_codes_take_their_walk():
    cm = compile_maze(vascular_tree(4, (3, 3, 3, 2), targets=("C1201",)))
    paths = walk_paths(cm)
    assert [_walk_of(cm, c) for c in paths.codes.T] == list(range(paths.walks))
    assert descend(paths, paths.codes).tolist() == list(range(paths.walks))


def test_no_tree_where_the_listing_is_incomplete_or_too_long():
    maze = load_maze("vascular")
    assert walk_paths(compile_maze(maze, max_listed=10)) is None
    assert walk_paths(compile_maze(maze), limit=31) is None
    assert walk_paths(compile_maze(maze), limit=32) is not None


def test_auto_takes_paths_between_tables_and_nodes():
    assert walks_for(compile_maze(load_maze("circulatory")), "scope").kind == "tables"
    assert walks_for(compile_maze(load_maze("vascular")), "scope").kind == "paths"
    assert walks_for(compile_maze(load_maze("vascular"), max_listed=10), "scope").kind == "nodes"
    assert walks_for(compile_maze(load_maze("circulatory")), "scope", "paths").kind == "paths"


def test_paths_refused_where_the_walks_are_not_listed(monkeypatch):
    cm = compile_maze(load_maze("vascular"), max_listed=10)
    with pytest.raises(ScenarioError, match=r"^Maze 'vascular' has more walks than the 10 its "
                       r"compilation listed\. Use walks 'nodes'$"):
        simulate(cm, Params(cells=10, loops=1), walks="paths")
    many = compile_maze(random_network(40, 2, 0), max_listed=1 << 17)
    monkeypatch.setattr(_walk_paths, "PATH_WALKS", 1000)
    monkeypatch.setattr(_choice, "PATH_WALKS", 1000)
    with pytest.raises(ScenarioError, match=r"^Maze 'network-n40-s2-0' has 1494 walks; runs "
                       r"number at most 1000 by path\. Use walks 'nodes'$"):
        walks_for(many, "scope", "paths")


def test_a_code_past_the_port_is_refused():
    paths = walk_paths(compile_maze(load_maze("four-path")))
    with pytest.raises(ValueError, match=r"^A direction answered a branch code past the "
                       r"port's 4 codes$"):
        descend(paths, np.array([[0, 4]], dtype=np.uint8))


def test_an_empty_ensemble_descends_to_no_walk():
    # (A maze always has an intersection: the compiler refuses one without.)
    paths = walk_paths(compile_maze(load_maze("two-path")))
    out = descend(paths, np.zeros((1, 0), dtype=np.uint8))
    assert out.tolist() == [] and out.dtype == np.uint8


MAZES = {
    "vascular": lambda: compile_maze(load_maze("vascular")),
    "network": lambda: compile_maze(random_network(20, 2, 1)),
    "trap": _trap,
}


@pytest.mark.parametrize("threads", [1, pytest.param(2, marks=pytest.mark.threads)])
@pytest.mark.parametrize("backend", [ModelBackend, GateBackend])
@pytest.mark.parametrize("credit", ["scope", "region"])
@pytest.mark.parametrize("maze", sorted(MAZES))
def test_runs_by_path_equal_runs_node_by_node(maze, credit, backend, threads):
    # Loss, flips, decay and a target that moves: every threshold the draws see must be
    # the node walker's. Split into blocks of a few cells, so that two threads share even
    # this small ensemble.
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip(f"the machine runs at most {numba.config.NUMBA_NUM_THREADS} threads")
    cm = MAZES[maze]()
    moved = (cm.maze.nodes[-1],)
    p = Params(cells=3000, loops=6, seed=11, credit=credit, p_lost=0.05, p_flip=0.01,
               p_decay=0.3, schedule=((1, cm.maze.targets or moved), (4, moved)))
    execution = Execution(threads=threads, cells_per_thread=1, block_words=4)
    by_path = simulate(cm, p, backend, walks="paths", execution=execution)
    by_node = simulate(cm, p, backend, walks="nodes", execution=execution)
    assert by_path.same(by_node)
    assert by_path.lost[-1] > 0          # the losses were drawn


def test_the_filter_by_path_equals_the_filter_node_by_node():
    cm = compile_maze(load_maze("vascular"))
    p = Params(cells=2000, loops=5, seed=2, p_lost=0.05)
    by_path = particle_filter(cm, p, walks="paths")
    by_node = particle_filter(cm, p, walks="nodes")
    assert np.array_equal(by_path.alive, by_node.alive)
    assert np.array_equal(by_path.fields, by_node.fields)
    assert np.array_equal(by_path.on_target, by_node.on_target)
    assert all(a.same(b) for a, b in zip(by_path.policies, by_node.policies))
