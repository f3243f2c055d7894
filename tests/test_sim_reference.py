"""The fast harness against the plain reference harness (tests/reference_harness.py).

History for history, every loop's alive count and state counts, over every per-cell
backend × encounter rule × credit rule × scheduler, with loss (global and per node),
decay, flips, several targets and a target that moves; and the three ways of walking.
The count backend samples the same process in count space with streams of its own, so it
is checked statistically elsewhere (tests/test_sim_count.py), not here.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from reference_harness import reference_history

from cellsynth.compiler import RULES, compile_maze, load_maze, random_maze, vascular_tree
from cellsynth.sim import Params, simulator
from cellsynth.sim.engine import key_value

MAZES = {
    "four-path": lambda: load_maze("four-path"),        # a node that loses half its cells
    "circulatory": lambda: load_maze("circulatory"),
    "random-14-3": lambda: random_maze(14, 3, seed=1, inner_cycles=1, max_branches=3),
}

_COMPILED: dict = {}


def compiled(maze: str, rule: str = "paper"):
    if (maze, rule) not in _COMPILED:
        _COMPILED[maze, rule] = compile_maze(MAZES[maze](), rule=rule)
    return _COMPILED[maze, rule]


def params(cm, cells: int, credit: str, scheduler: str) -> Params:
    """Loss, decay, flips and a moving pair of targets, ρ with a fractional last round."""
    nodes = cm.maze.nodes
    return Params(cells=cells, loops=5, seed=11, rho=1.5, p_lost=0.02, p_decay=0.5,
                  p_flip=0.03, p_fp=0.15, p_fn=0.2, credit=credit, scheduler=scheduler,
                  schedule=((1, (nodes[2], nodes[-1])), (3, (nodes[4],))))


def as_reference(history) -> list[tuple[int, dict[int, int]]]:
    return [(int(alive), {key_value(k): int(n) for k, n in zip(t.keys, t.counts)})
            for alive, t in zip(history.alive, history.states)]


def first_difference(expected, got) -> str | None:
    for t, ((alive, tally), (alive2, tally2)) in enumerate(zip(expected, got)):
        if alive != alive2:
            return f"loop {t}: {alive2} cells alive against {alive}"
        for word in sorted(set(tally) | set(tally2)):
            if tally.get(word, 0) != tally2.get(word, 0):
                return (f"loop {t}, state {word:b}: {tally2.get(word, 0)} cells against "
                        f"{tally.get(word, 0)}")
    return None if len(expected) == len(got) else "a different number of loops"


GRID = list(itertools.product(MAZES, RULES, ("scope", "region"), ("matching", "sequential")))


@pytest.mark.parametrize("maze, rule, credit, scheduler", GRID)
def test_every_backend_equals_the_reference(maze, rule, credit, scheduler):
    cm = compiled(maze, rule)
    for backend, cells in (("model", 90), ("gate", 90), ("rtl", 12)):
        p = params(cm, cells, credit, scheduler)
        got = as_reference(simulator(backend)(cm, p))
        assert first_difference(reference_history(cm, p), got) is None, backend


@pytest.mark.parametrize("walks", ["tables", "paths", "nodes"])
@pytest.mark.parametrize("maze", list(MAZES))
def test_every_way_of_walking_equals_the_reference(maze, walks):
    cm = compiled(maze)
    p = params(cm, 70, "scope", "matching")
    got = as_reference(simulator("gate", walks=walks)(cm, p))
    assert first_difference(reference_history(cm, p), got) is None


def test_a_maze_past_the_tables_and_past_64_bits_equals_the_reference():
    # 12 intersections of 3 branches: 3^12 policies, walked by path; B = 36. Then one of
    # 40 intersections (B = 93), whose words are limbs.
    for branching in ((3, 2, 2), (3, 3, 3, 2)):
        cm = compile_maze(vascular_tree(len(branching), branching=branching))
        p = params(cm, 60, "scope", "matching")
        for backend in ("model", "gate"):
            got = as_reference(simulator(backend)(cm, p))
            assert first_difference(reference_history(cm, p), got) is None, (branching, backend)


def test_a_matching_over_several_buckets_equals_the_reference():
    # 4 500 cells draw one of 4 buckets (docs/ensemble.md, "Randomness"), with loss, so
    # that the buckets' cells are not a block of ids; both per-cell backends.
    cm = compiled("circulatory")
    p = params(cm, 4500, "scope", "matching").with_(loops=3)
    expected = reference_history(cm, p)
    for backend in ("model", "gate"):
        assert first_difference(expected, as_reference(simulator(backend)(cm, p))) is None


def test_the_comparison_sees_a_changed_history():
    # The check is not vacuous: one seed apart, or one changed draw's probability apart,
    # the reference and the harness part at a loop it names.
    cm = compiled("circulatory")
    p = params(cm, 90, "scope", "matching")
    ours = as_reference(simulator("gate")(cm, p))
    assert first_difference(reference_history(cm, p.with_(seed=12)), ours).startswith("loop 0")
    moved = first_difference(reference_history(cm, p.with_(p_fn=0.6)), ours)
    assert moved is not None and not moved.startswith("loop 0")
    # Communication matters in these runs: without it the histories part too.
    assert first_difference(reference_history(cm, p.with_(rho=0.0)), ours) is not None


def test_a_history_in_which_cells_meet_and_learn():
    # The runs compared carry information: over the loops, cells that met took fields.
    cm = compiled("circulatory")
    p = params(cm, 90, "scope", "matching").with_(p_flip=0.0, p_lost=0.0)
    counts = [tally for _, tally in reference_history(cm, p)]
    policies = [{w >> cm.success_bits for w in tally} for tally in counts]
    assert len(policies[-1]) < len(policies[0])
    assert np.all([sum(t.values()) == 90 for t in counts])


@pytest.mark.parametrize("maze, rule", [
    (m, r) if (m, r) in (("circulatory", "paper"), ("circulatory", "whole"))
    else pytest.param(m, r, marks=pytest.mark.slow)
    for m, r in itertools.product(MAZES, RULES)])
def test_a_charged_cell_on_every_backend_equals_the_reference(maze, rule):
    # The charge: a listener that takes a field sets its success bit. The gate and rtl
    # backends program a charged cell's policy with an encounter that charges every bit,
    # cleared before the detect pulse sets the drawn ones.
    cm = compiled(maze, rule).with_charge()
    for backend, cells in (("model", 90), ("gate", 90), ("rtl", 12)):
        p = params(cm, cells, "scope", "matching")
        got = as_reference(simulator(backend)(cm, p))
        assert first_difference(reference_history(cm, p), got) is None, backend
    p = params(cm, 90, "scope", "matching")
    plain = as_reference(simulator("model")(compiled(maze, rule), p))
    assert first_difference(reference_history(cm, p), plain) is not None
