"""Generated mazes (vascular trees, random networks, random mazes): valid, and through the
whole chain: budget, a proved cell, a short simulation with gate = model."""

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cellsynth.cli import main
from cellsynth.compiler import (
    budget_json,
    compile_maze,
    load_maze,
    random_maze,
    random_network,
    vascular_tree,
)
from cellsynth.hdl import build_cell
from cellsynth.sim import Params, ScenarioError, hardest_target, simulate, simulator

mazes = st.one_of(
    st.builds(lambda d, b: vascular_tree(d, b), st.integers(1, 3), st.integers(2, 3))
    .filter(lambda m: len(m.nodes) < 60),
    st.builds(lambda n, s, seed: random_network(n, s, seed=seed), st.integers(3, 9),
              st.integers(2, 3), st.integers(0, 1000)),
    st.builds(lambda n, k, seed, c: random_maze(n, min(k, n - 1), seed=seed, inner_cycles=c,
                                                max_branches=3),
              st.integers(3, 12), st.integers(1, 4), st.integers(0, 1000), st.integers(0, 1)),
)


@pytest.mark.slow
@settings(max_examples=20, deadline=None)
@given(maze=mazes)
def test_generated_mazes_go_through_the_chain(maze):
    cm = compile_maze(maze)            # every maze check of docs/mazes.md passed
    report = budget_json(cm)
    assert report["B"] == cm.B and report["loops"] >= 1
    if cm.B > 24:                      # simulation tabulates the policy space (for now)
        return
    synthesis = build_cell(cm)
    assert synthesis.equivalence == "proved"
    assert synthesis.netlist.statistics()["flip_flops"] == cm.B
    try:
        targets: tuple = (hardest_target(cm),)
    except ScenarioError:            # nothing lies past an intersection (a 3-node maze)
        targets = ()
    p = Params(cells=100, loops=3, p_flip=0.02, schedule=((1, targets),))
    # The gate backend on the netlist just proved (not synthesized and proved again).
    assert simulator("gate", netlist=synthesis.netlist)(cm, p).same(simulate(cm, p))


def test_vascular_tree_shape():
    maze = vascular_tree(2, (3, 2), p_lost=0.01, targets=["C21"])
    cm = compile_maze(maze)
    assert [i.node for i in cm.intersections] == ["A", "A0", "A1", "A2"]
    assert cm.counts.loops == 6 and cm.counts.trapped_policies == 0
    assert dict(zip(maze.nodes, maze.p_lost))["C21"] == 0.01
    assert cm.credit_map().fixed


def test_random_network_links_forward_or_to_start():
    maze = random_network(12, 3, seed=4)
    for u, succ in zip(maze.nodes, maze.branches):
        assert all(v == 0 or v > u for v in succ)
    assert compile_maze(maze).counts.trapped_policies == 0


def test_maze_command_writes_a_loadable_file(capsys, tmp_path):
    path = tmp_path / "tree.json"
    assert main(["maze", "vascular", "3", "--branching", "2,3,2", "--p-lost", "0.001",
                 "--targets", "C121", "--name", "my-tree", "-o", str(path)]) == 0
    out = capsys.readouterr().out
    assert out == (f"Wrote maze 'my-tree' to {path}: 43 nodes, 9 intersections, B = 20\n")
    maze = load_maze(path)
    assert maze.name == "my-tree" and maze.targets == ("C121",)
    assert main(["maze", "network", "10", "--seed", "1", "--targets", "7"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["targets"] == [7] and data["start"] == 0


def test_maze_command_refuses_bad_input_in_one_line(capsys):
    assert main(["maze", "vascular", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("cellsynth: error: A vascular tree needs depth >= 1")
    assert main(["maze", "network", "10", "--targets", "99"]) == 2
    assert capsys.readouterr().err == ("cellsynth: error: Target '99' is not a node of maze "
                                       "'authors-n10-0'\n")
    assert main(["maze", "network", "10", "--successors", "3"]) == 2
    assert "--family spine" in capsys.readouterr().err
    assert main(["maze", "network", "10", "--family", "spine", "--targets", "99"]) == 2
    assert "'network-n10-s2-0'" in capsys.readouterr().err


def test_bundled_vascular_maze():
    cm = compile_maze(load_maze("vascular"))
    assert (cm.I, cm.B, cm.counts.loops) == (29, 59, 32)
    assert cm.maze.targets == ("C2101",) and cm.credit_map().fixed


#: Networks the authors' own create_graph(n) returned after numpy.random.seed(seed)
#: (graph_generation.py of anapervan/temp-bayesian-particles, run under NumPy 2): their
#: links, as (from, to). authors_network must draw the very same.
AUTHORS = {
    (8, 1): [(0, 1), (1, 2), (1, 3), (1, 5), (2, 4), (2, 5), (3, 0), (3, 5), (4, 0), (4, 5),
             (4, 7), (5, 0), (5, 6), (6, 7), (7, 0)],
    (10, 2): [(0, 1), (0, 2), (0, 3), (1, 5), (1, 6), (1, 8), (2, 6), (3, 4), (3, 7), (3, 9),
              (4, 0), (4, 9), (5, 8), (5, 9), (6, 0), (6, 8), (7, 8), (8, 9), (9, 0)],
    (12, 4): [(0, 1), (0, 2), (0, 4), (0, 6), (1, 0), (1, 7), (1, 9), (1, 11), (2, 3), (2, 7),
              (3, 5), (4, 8), (5, 0), (5, 11), (6, 11), (7, 9), (8, 10), (9, 11), (10, 11),
              (11, 0)],
}


@pytest.mark.parametrize("n, seed", list(AUTHORS))
def test_the_authors_networks_are_drawn_as_their_code_draws_them(n, seed):
    from cellsynth.compiler import authors_network

    maze = authors_network(n, seed)
    links = sorted((u, v) for u, succ in zip(maze.nodes, maze.branches) for v in succ)
    assert links == AUTHORS[n, seed]
    # Their main draws the target next: node 5, 7 and 6 for these seeds.
    assert maze.targets == ({(8, 1): 5, (10, 2): 7, (12, 4): 6}[n, seed],)
    cm = compile_maze(maze)
    assert cm.counts.trapped_policies == 0 and maze.start == 0


def test_the_authors_population_and_bounds():
    from cellsynth.compiler import MazeError, authors_network, population

    assert population(0.1, 8) == 19           # 1/q + (log2 8)^2 = 10 + 9
    with pytest.raises(MazeError, match="3 to 40 nodes"):
        authors_network(41)
