"""Mazes of any bit budget: thousands of bits go through budget, estimate and a run, and a
run that cannot fit is refused before it allocates, with the size it would need."""

import json
import math

import pytest

from cellsynth.compiler import compile_maze, parse_maze_json, vascular_tree
from cellsynth.sim import ModelBackend, Params, ScenarioError, estimate, simulate


def ring(n: int):
    """A ring of ``n`` intersections, each going on or back to the start."""
    nodes = [{"id": "s"}] + [{"id": f"r{i}"} for i in range(n)]
    edges = [["s", "r0"]]
    for i in range(n):
        edges += [[f"r{i}", f"r{i + 1}" if i + 1 < n else "s"], [f"r{i}", "s"]]
    return parse_maze_json(json.dumps({"name": f"ring-{n}", "start": "s", "nodes": nodes,
                                       "edges": edges, "targets": [f"r{n // 2}"]}))


@pytest.fixture(scope="module")
def ring_5000():
    return compile_maze(ring(5000))


@pytest.fixture(scope="module")
def tree_1024():
    return compile_maze(vascular_tree(6, (3, 4, 4, 5, 3, 2)))


def test_budgets_of_thousands_of_bits(ring_5000, tree_1024):
    assert (ring_5000.I, ring_5000.B) == (5000, 10000)
    assert tree_1024.I > 1000 and tree_1024.B == 2400


@pytest.mark.slow
@pytest.mark.parametrize("maze", ["ring_5000", "tree_1024"])
def test_estimates_are_finite(maze, request):
    compiled = request.getfixturevalue(maze)
    for backend in ("model", "gate"):
        e = estimate(compiled, Params(cells=1000, loops=2), backend,
                     compiled.detection_slots())
        assert all(math.isfinite(x) and x > 0 for x in (e.bytes, e.seconds, e.per_cell))
        # At least the state: B bits a cell.
        assert e.per_cell >= compiled.B / 8


def test_tree_of_2400_bits_runs(tree_1024):
    history = simulate(tree_1024, Params(cells=1000, loops=2), ModelBackend)
    assert history.alive.tolist() == [1000, 1000, 1000]
    # Every cell in one of the start's branches' fields.
    assert history.fields[-1].sum(axis=(1, 2)).tolist() == [1000] * tree_1024.I


@pytest.mark.slow
def test_ring_of_10000_bits_runs(ring_5000):
    history = simulate(ring_5000, Params(cells=1000, loops=2), ModelBackend)
    assert history.alive.tolist() == [1000, 1000, 1000]
    assert len(history.states[-1].counts) <= 1000


def test_too_large_is_refused_before_allocating(ring_5000):
    # 10^9 cells of 10 000 bits: terabytes, refused by the estimate with its size; nothing
    # of that size is ever asked of numpy (which would raise MemoryError instead).
    with pytest.raises(ScenarioError, match=r"^This run needs about [0-9.]+ TB of memory"):
        simulate(ring_5000, Params(cells=10**9, loops=2), ModelBackend)


@pytest.mark.slow
def test_gate_equals_model_past_1024_bits():
    # A ring of 520 intersections (B = 1 040) synthesizes in seconds; the 5 000-ring and
    # the tree take minutes, and exercise the same wide-word paths.
    from cellsynth.hdl import build_cell
    from cellsynth.sim import gate_backend

    compiled = compile_maze(ring(520))
    assert compiled.B == 1040
    netlist = build_cell(compiled, "fields", prove=False).netlist
    p = Params(cells=500, loops=2)
    assert simulate(compiled, p, gate_backend(netlist)).same(
        simulate(compiled, p, ModelBackend))
