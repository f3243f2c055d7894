"""Transit physics (docs/transit.md) against the plain reference harness, and its rules.

Every per-cell backend's history under transit must be the reference harness's
(tests/reference_harness.py, ``TransitReference``) record for record: the alive cells,
every state word's count, the step and the mean loops. The cases cover dwell (global, per
node and the authors'), edges longer than a step, loss at nodes and at start, decay and
flips on arrival, a target that moves, both credit rules, meeting everywhere or at
start, a matching or every pair, and p_meet below 1.
"""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from reference_harness import transit_history

from cellsynth.compiler import compile_maze, load_maze, parse_maze_json, random_maze
from cellsynth.sim import Params, simulator
from cellsynth.sim.engine import ScenarioError, key_value

#: Two paths of different lengths in steps, a node that dwells and one that loses cells.
UNEVEN = """{"name": "uneven", "start": "hub",
 "nodes": [{"id": "hub"}, {"id": "A", "p_dwell": 0.4}, {"id": "B", "p_lost": 0.05},
           {"id": "C"}],
 "edges": [["hub", "A"], {"from": "hub", "to": "B", "length": 3}, ["A", "C"],
           {"from": "B", "to": "hub", "length": 2}, ["C", "hub"]],
 "targets": ["B"]}"""

MAZES = {
    "uneven": lambda: parse_maze_json(UNEVEN),
    "circulatory": lambda: load_maze("circulatory"),
    "random-14-3": lambda: random_maze(14, 3, seed=1, inner_cycles=1, max_branches=3),
}

_COMPILED: dict = {}


def compiled(maze: str):
    if maze not in _COMPILED:
        _COMPILED[maze] = compile_maze(MAZES[maze]())
    return _COMPILED[maze]


def params(cm, cells: int, credit: str, meet: str, pairs: str) -> Params:
    """Dwell, loss, decay, flips, p_meet below 1 and a pair of targets that moves."""
    nodes = cm.maze.nodes
    return Params(cells=cells, loops=4, seed=7, physics="transit", p_dwell=0.2,
                  p_lost=0.02, p_decay=0.6, p_flip=0.02, p_fp=0.15, p_fn=0.2,
                  p_meet=0.8, credit=credit, meet=meet, pairs=pairs,
                  record_every=5, schedule=((1, (nodes[2], nodes[-1])), (3, (nodes[1],))))


def as_reference(history) -> list:
    return [(int(a), {key_value(k): int(n) for k, n in zip(t.keys, t.counts)}, int(s),
             float(m))
            for a, t, s, m in zip(history.alive, history.states, history.steps,
                                  history.mean_loops)]


def first_difference(expected, got) -> str | None:
    for t, (want, have) in enumerate(zip(expected, got)):
        if want[0] != have[0]:
            return f"record {t}: {have[0]} cells alive against {want[0]}"
        for word in sorted(set(want[1]) | set(have[1])):
            if want[1].get(word, 0) != have[1].get(word, 0):
                return (f"record {t}, state {word:b}: {have[1].get(word, 0)} cells against "
                        f"{want[1].get(word, 0)}")
        if want[2:] != have[2:]:
            return f"record {t}: step and mean loops {have[2:]} against {want[2:]}"
    return None if len(expected) == len(got) else "a different number of records"


GRID = list(itertools.product(MAZES, ("scope", "region"), ("everywhere", "start"),
                              ("matching", "all")))


def tiered(grid):
    """Under scope credit, meeting everywhere by matching and at start by every pair in the
    fast tier; the rest in the full one (each option is in the fast tier once)."""
    fast = {("scope", "everywhere", "matching"), ("scope", "start", "all")}
    return [case if case[1:] in fast else pytest.param(*case, marks=pytest.mark.slow)
            for case in grid]


@pytest.mark.parametrize("maze, credit, meet, pairs", tiered(GRID))
def test_every_backend_equals_the_reference_under_transit(maze, credit, meet, pairs):
    cm = compiled(maze)
    for backend, cells in (("model", 40), ("gate", 40), ("rtl", 8)):
        p = params(cm, cells, credit, meet, pairs)
        got = as_reference(simulator(backend)(cm, p))
        assert first_difference(transit_history(cm, p), got) is None, backend


@pytest.mark.parametrize("maze", list(MAZES))
def test_the_authors_dwell_equals_the_reference(maze):
    cm = compiled(maze)
    p = params(cm, 50, "scope", "everywhere", "matching").with_(dwell="authors")
    got = as_reference(simulator("gate")(cm, p))
    assert first_difference(transit_history(cm, p), got) is None


def test_transit_starts_from_the_loop_models_initial_states():
    cm = compiled("circulatory")
    loop = simulator("model")(cm, Params(cells=300, loops=1, seed=4))
    transit = simulator("model")(cm, Params(cells=300, loops=1, seed=4, physics="transit"))
    assert loop.states[0].same(transit.states[0])


def test_lengths_set_the_time_a_loop_takes():
    # A cell on the uneven maze completes a loop every 5 steps by B, or every 3 by A plus
    # A's own dwell (p_dwell 0.4, 2/3 of a step on average): after 30 steps the alive
    # cells have done 6 loops (by B) to at most 10 (by A).
    cm = compiled("uneven")
    h = simulator("model")(cm, Params(cells=200, loops=1, physics="transit",
                                      record_every=30, p_fp=0.0, p_fn=0.0, p_lost=0.0))
    assert h.steps.tolist() == [0, 30]
    assert 6.0 <= h.mean_loops[-1] <= 10.0


def test_record_every_defaults_to_the_shortest_loop():
    cm = compiled("uneven")
    h = simulator("model")(cm, Params(cells=20, loops=3, physics="transit"))
    assert cm.maze.shortest_loop() == 3
    assert h.steps.tolist() == [0, 3, 6, 9]


def test_meeting_at_the_hub_teaches_the_target_route():
    # Transit with the paper's sensing still learns: on circulatory the share of cells
    # whose policy leads to the target (field 2 = 0: node 12's first branch) grows from
    # 1/4 towards 1. With 2 000 cells the share's standard error is at most 0.011, so the
    # 0.9 threshold sits far below the ~1.0 such a run reaches by loop 10.
    cm = compiled("circulatory")
    h = simulator("gate")(cm, Params(cells=2000, loops=10, seed=1, physics="transit"))
    counts = h.policy_counts()
    on_route = counts[:, (np.arange(counts.shape[1]) & 3) == 0].sum(axis=1) / counts.sum(1)
    assert abs(on_route[0] - 0.25) < 0.05
    assert on_route[-1] > 0.9


def test_transit_json_carries_step_and_mean_loops():
    cm = compiled("uneven")
    data = simulator("model")(cm, Params(cells=10, loops=2, physics="transit")).as_json()
    assert [e["step"] for e in data["history"]] == [0, 3, 6]
    assert data["params"]["physics"] == "transit"
    loop = simulator("model")(cm, Params(cells=10, loops=2)).as_json()
    assert "step" not in loop["history"][0] and "physics" not in loop["params"]


@pytest.mark.parametrize("change, words", [
    ({"meet": "start"}, "applies under physics 'transit' only"),
    ({"record_every": 3}, "applies under physics 'transit' only"),
    ({"physics": "transit", "rho": 2.0}, "'rho' and 'scheduler' are the loop model's"),
    ({"physics": "transit", "p_dwell": 1.0}, "not a number in [0, 1)"),
    ({"physics": "transit", "record_every": 0}, "not a positive integer"),
    ({"physics": "transit", "pairs": "some"}, "not one of matching, all"),
])
def test_contradicting_parameters_are_refused(change, words):
    with pytest.raises(ScenarioError) as error:
        Params(**change)
    assert words in str(error.value)


def test_the_count_backend_refuses_transit():
    with pytest.raises(ScenarioError, match="count backend"):
        simulator("count")(compiled("circulatory"), Params(physics="transit"))


def test_pairs_all_past_its_bound_is_refused_before_the_run():
    with pytest.raises(ScenarioError, match="at most 4472 cells"):
        Params(cells=5000, physics="transit", pairs="all")


def test_a_transit_run_past_a_working_day_is_refused_in_steps():
    from cellsynth.sim.engine import check_resources

    p = Params(cells=10**8, loops=1000, physics="transit")
    with pytest.raises(ScenarioError, match="records of 9 steps"):
        check_resources(compiled("circulatory"), p, "gate", 1)


def test_a_transit_history_is_read_at_mean_loops():
    # Every circulatory loop is 9 steps: with no dwell, mean loop k is exactly step 9k.
    from cellsynth.sim import at_loops

    cm = compiled("circulatory")
    p = Params(cells=100, loops=3, physics="transit")
    run = at_loops(cm, p)
    assert run.record_every == 1 and run.loops == (3 + 1) * 9
    h = simulator("model")(cm, run).at_loops(3)
    assert h.steps.tolist() == [0, 9, 18, 27] and h.mean_loops.tolist() == [0, 1, 2, 3]
    # With dwell the slowest loop takes longer; each loop k is read where the alive
    # cells have done k loops on average.
    slow = at_loops(cm, p.with_(dwell="authors"))
    read = simulator("model")(cm, slow).at_loops(3)
    assert all(m >= k for k, m in enumerate(read.mean_loops))


def test_reading_at_loops_keeps_the_schedules_steps():
    from cellsynth.sim import at_loops

    cm = compiled("circulatory")
    p = Params(cells=10, loops=5, physics="transit", schedule=((3, (16,)),))
    assert at_loops(cm, p).schedule == ((2 * 9 + 1, (16,)),)


def test_a_maze_with_a_cycle_that_avoids_start_has_no_mean_loop():
    from cellsynth.sim import at_loops

    with pytest.raises(ScenarioError, match="cycle that avoids start"):
        at_loops(compiled("random-14-3"), Params(physics="transit"))


def test_compare_runs_under_transit_along_p_meet():
    from cellsynth.sim import compare

    cm = compiled("circulatory")
    c = compare(cm, Params(cells=150, loops=4, physics="transit"), "model", (0.2, 1.0), 3)
    data = c.as_json()
    assert [e["p_meet"] for e in data["p_meet"]] == [0.2, 1.0] and "rho" not in data
    assert [e["p_meet"] for e in data["two_sample"]["p_meet"]] == [0.2, 1.0]
    assert c.first[1.0].loops == 4 and c.first[1.0].mean_loops.tolist() == [0, 1, 2, 3, 4]


def test_the_command_line_runs_transit_and_refuses_what_contradicts_it(capsys):
    from cellsynth.cli import main

    assert main(["simulate", "circulatory", "--physics", "transit", "--cells", "50",
                 "--loops", "2", "--dwell", "authors"]) == 0
    out = capsys.readouterr().out
    assert "transit (dwell authors" in out and "mean loops" in out
    assert main(["compare", "circulatory", "--physics", "transit", "--cells", "60",
                 "--loops", "2", "--seeds", "1", "--rho", "1"]) == 0
    assert "read at mean loops 1..2" in capsys.readouterr().out
    for bad in (["--physics", "transit", "--backend", "count"], ["--meet", "start"],
                ["--physics", "transit", "--rho", "2"], ["--physics", "transit",
                                                          "--p-dwell", "1"]):
        assert main(["simulate", "circulatory", *bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("maze", [m if m == "circulatory" else pytest.param(
    m, marks=pytest.mark.slow) for m in MAZES])
def test_a_charged_cell_under_transit_equals_the_reference(maze):
    cm = compiled(maze).with_charge()
    for backend, cells in (("model", 40), ("gate", 40), ("rtl", 8)):
        p = params(cm, cells, "scope", "everywhere", "all")
        got = as_reference(simulator(backend)(cm, p))
        assert first_difference(transit_history(cm, p), got) is None, backend


@pytest.mark.slow
def test_the_physics_study_reports_every_physics_against_the_filter(tmp_path):
    from cellsynth.cli import main
    from cellsynth.sim.analysis import VARIANTS

    assert main(["physics", "-o", str(tmp_path), "--seeds", "3", "--cells", "60",
                 "--loops", "3", "--mazes", "circulatory", "--format", "json"]) == 0
    data = json.loads((tmp_path / "physics.json").read_text())
    assert [r["physics"] for r in data["rows"]] == list(VARIANTS)
    assert all(0.0 <= r["last"] <= 1.0 and r["means"] in ("agree", "differ", "inconclusive")
               for r in data["rows"])
    assert (tmp_path / "physics.png").stat().st_size > 0
    assert main(["physics", "-o", str(tmp_path), "--mazes", "heart"]) == 2


def test_a_traced_gate_run_under_transit_is_the_untraced_one(tmp_path):
    # The traced gate backend drives every port through its own path (a waveform per
    # edge): under transit it must give the same history as the fast path.
    cm = compiled("circulatory")
    p = Params(cells=30, loops=2, physics="transit", pairs="all", dwell="authors")
    traced = simulator("gate", trace=(tmp_path / "t.vcd", [0, 5]))(cm, p)
    assert traced.same(simulator("gate")(cm, p)) and (tmp_path / "t.vcd").stat().st_size


@pytest.mark.parametrize("rule", [pytest.param("keep", marks=pytest.mark.slow), "whole", "teach"])
def test_every_rule_under_transit_equals_the_reference(rule):
    cm = compiled("random-14-3").with_rule(rule)
    for backend in ("model", "gate"):
        p = params(cm, 40, "scope", "everywhere", "matching")
        got = as_reference(simulator(backend)(cm, p))
        assert first_difference(transit_history(cm, p), got) is None, backend


def test_a_study_on_the_count_backend_under_transit_is_refused_before_any_run(capsys):
    from cellsynth.cli import main

    assert main(["compare", "circulatory", "--physics", "transit", "--backend", "count",
                 "--seeds", "2"]) == 2
    err = capsys.readouterr().err
    assert "count backend counts whole loops" in err and "compare:" not in err
