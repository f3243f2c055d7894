"""The authors' cell features (docs/cell.md, "The authors' features"; docs/transit.md):
success timers, fresh codes at the start, the ``teach`` encounter and ``--authors``.

Every per-cell backend must give the plain reference harness's history
(tests/reference_harness.py) under the loop model and under transit, with each feature
alone and all at once; the hardware keeps its B flip-flops and its proof; the command
line and scenario files set the features and refuse what contradicts them in one line.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from reference_harness import reference_history, transit_history
from test_sim_reference import as_reference
from test_sim_reference import first_difference as loop_difference
from test_sim_transit import as_reference as as_transit
from test_sim_transit import first_difference as transit_difference

from cellsynth.compiler import (
    AUTHORS_CELL,
    MazeError,
    authors_network,
    compile_maze,
    load_maze,
    random_maze,
)
from cellsynth.hdl import build_cell, cell_ports
from cellsynth.sim import Params, ScenarioError, scenario_from_dict, simulator

#: The features alone and together: (rule, charge, timer, delta, rerandomize).
CELLS = {
    "timer": ("paper", False, 3, 0, False),
    "timer-charge": ("paper", True, 5, 2, False),
    "rerandomize": ("whole", False, 0, 0, True),
    "teach-timer": ("teach", True, 4, 0, False),
    "authors": tuple(AUTHORS_CELL[k] for k in ("rule", "charge", "timer", "delta",
                                                "rerandomize")),
}
MAZES = {"circulatory": lambda: load_maze("circulatory"),
         "random-14-3": lambda: random_maze(14, 3, seed=1, inner_cycles=1, max_branches=3)}


def cell(maze: str, name: str):
    rule, charge, timer, delta, fresh = CELLS[name]
    return compile_maze(MAZES[maze](), rule=rule, charge=charge, timer=timer, delta=delta,
                        rerandomize=fresh)


def loop_params(cells: int) -> Params:
    # Decay below 1 so that success lasts past a loop, and loss and flips as elsewhere.
    return Params(cells=cells, loops=4, seed=5, rho=1.5, p_lost=0.02, p_decay=0.3,
                  p_flip=0.02, p_fp=0.2, p_fn=0.2)


def transit_params(cells: int, pairs: str) -> Params:
    return Params(cells=cells, loops=3, seed=9, physics="transit", dwell="authors",
                  p_lost=0.01, p_decay=0.2, p_flip=0.01, p_fp=0.2, p_fn=0.1, p_meet=0.9,
                  pairs=pairs, record_every=6)


FAST = {("circulatory", "authors"), ("circulatory", "timer-charge"),
        ("random-14-3", "rerandomize"), ("random-14-3", "teach-timer")}
GRID = [case if case in FAST else pytest.param(*case, marks=pytest.mark.slow)
        for case in itertools.product(MAZES, CELLS)]


@pytest.mark.parametrize("maze, name", GRID)
def test_every_backend_equals_the_reference_under_the_loop_model(maze, name):
    cm = cell(maze, name)
    for backend, cells in (("model", 60), ("gate", 60), ("rtl", 10)):
        p = loop_params(cells)
        got = as_reference(simulator(backend)(cm, p))
        assert loop_difference(reference_history(cm, p), got) is None, backend


@pytest.mark.parametrize("maze, name", GRID)
def test_every_backend_equals_the_reference_under_transit(maze, name):
    cm = cell(maze, name)
    for backend, cells in (("model", 40), ("gate", 40), ("rtl", 8)):
        for pairs in ("matching", "all"):
            p = transit_params(cells, pairs)
            got = as_transit(simulator(backend)(cm, p))
            assert transit_difference(transit_history(cm, p), got) is None, (backend, pairs)


def test_each_feature_changes_the_history():
    # (Else the comparisons above could not fail on a feature the backends ignore.)
    base = compile_maze(load_maze("circulatory"), rule="whole", charge=True)
    p = loop_params(60)
    plain = as_reference(simulator("model")(base, p))
    for changed in (base.with_timer(4), base.with_timer(4).with_rule("teach"),
                    base.with_rerandomize()):
        assert loop_difference(reference_history(changed, p), plain) is not None


def test_a_timer_counts_down_to_zero_and_a_detection_reloads_it():
    cm = compile_maze(load_maze("two-path"), timer=3)
    from cellsynth.sim.engine import GateBackend, ModelBackend, StateLayout
    layout = StateLayout(cm)
    for backend in (ModelBackend(cm, 2), GateBackend(cm, 2)):
        backend.initialize(layout.empty(2))
        backend.detect(np.array([1, 0]), np.array([[False], [True]]))
        counts = []
        for _ in range(4):
            counts.append(layout.timers(backend.read().success)[:, 0].tolist())
            backend.tick()
        assert counts == [[3, 0], [2, 0], [1, 0], [0, 0]]


def test_the_hardware_has_the_authors_ports_bits_and_proof():
    cm = compile_maze(load_maze("circulatory"), **AUTHORS_CELL)
    assert (cm.timer_bits, cm.success_bits, cm.B) == (6, 6, 11)
    assert cell_ports(cm)[-3:] == ("tick", "home", "rand_policy")
    synthesis = build_cell(cm, cmos=False)
    report = synthesis.report()
    assert report["flip_flops"] == cm.B and report["equivalence"] == "proved"


def test_the_count_backend_refuses_a_timer_or_fresh_codes():
    for cm in (compile_maze(load_maze("two-path"), timer=2),
               compile_maze(load_maze("two-path"), rerandomize=True)):
        with pytest.raises(ScenarioError, match="a per-cell backend"):
            simulator("count")(cm, Params(cells=100, loops=2))


def test_bad_cell_options_are_refused():
    cm = compile_maze(load_maze("two-path"))
    for call, words in ((lambda: cm.with_timer(-1), "whole number"),
                        (lambda: cm.with_timer(0, 3), "needs a timer"),
                        (lambda: cm.with_timer(4, 5), "do not fit"),
                        (lambda: cm.with_rule("authors"), "renamed 'whole'")):
        with pytest.raises(MazeError, match=words):
            call()


@pytest.mark.parametrize("argv, words", [
    (["--rule", "authors"], "'authors' was renamed 'whole'"),
    (["--timer", "0"], "--timer: must be at least 1"),
    (["--timer", "1.5"], "--timer"),
    (["--delta", "3", "--timer", "5"], "--delta is what a charge loads"),
    (["--timer", "3", "--charge", "--delta", "4"], "do not fit"),
    (["--authors", "--physics", "loop"], "--physics loop contradicts it"),
    (["--authors", "--pairs", "matching"], "--pairs matching contradicts it"),
    (["--authors", "--p-dwell", "0.2"], "--p-dwell contradicts it"),
    (["--authors", "--rule", "paper"], "--rule paper contradicts it"),
    (["--authors", "--timer", "10"], "--timer 10 contradicts it"),
    (["--authors", "--backend", "count"], "count backend"),
])
def test_the_command_line_refuses_contradictions_in_one_line(capsys, argv, words):
    from cellsynth.cli import main

    assert main(["simulate", "circulatory", "--cells", "20", "--loops", "1", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "Traceback" not in err


def test_authors_sets_the_whole_of_their_dynamics(capsys):
    import json

    from cellsynth.cli import main

    assert main(["simulate", "circulatory", "--authors", "--cells", "30", "--loops", "2",
                 "--p-fn", "0.1", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    params = data["params"]
    assert (params["physics"], params["dwell"], params["meet"], params["pairs"]) == (
        "transit", "authors", "everywhere", "all")
    assert (params["p_meet"], params["p_fp"], params["p_fn"], params["p_decay"]) == (
        1.0, 0.0, 0.1, 0.0)                     # p_fn as given, the others the authors'
    assert main(["budget", "circulatory", "--authors", "--format", "json"]) == 0
    budget = json.loads(capsys.readouterr().out)
    assert (budget["rule"], budget["timer"], budget["charge_load"], budget["B"]) == (
        "teach", 36, 12, 11)


def test_a_scenario_sets_the_features_and_refuses_contradictions():
    s = scenario_from_dict({"maze": "circulatory", "authors": True, "cells": 10})
    assert (s.compiled.rule, s.compiled.timer, s.compiled.rerandomize) == ("teach", 36, True)
    assert (s.params.physics, s.params.pairs, s.params.p_decay) == ("transit", "all", 0.0)
    assert scenario_from_dict({"maze": "circulatory", "reset": "async"}
                              ).compiled.reset_style == "async"
    timed = scenario_from_dict({"maze": "circulatory", "timer": 4, "charge": True,
                                "delta": 2})
    assert (timed.compiled.timer, timed.compiled.charge_load, timed.params.p_decay) == (
        4, 2, 0.0)                              # the timer is the decay
    for bad, words in (({"authors": True, "pairs": "matching"}, "contradicts"),
                       ({"authors": True, "timer": 3}, "contradicts"),
                       ({"rule": "authors"}, "renamed 'whole'"),
                       ({"timer": -2}, "whole number"),
                       ({"rerandomize": "yes"}, "true or false"),
                       ({"reset": "later"}, "Key 'reset' must be one of"),
                       ({"authors": True, "reset": "none"}, "--reset none leaves")):
        with pytest.raises((ScenarioError, MazeError), match=words):
            scenario_from_dict({"maze": "circulatory", **bad})


def test_the_authors_dynamics_learn_a_network_route():
    # Their network n10-g3 with their population: most cells end on a route through the
    # target within three loops (their code: all of them). A deterministic run: the
    # threshold is loose, not tuned; docs/transit.md gives the measured curves.
    from cellsynth.sim import on_target_share
    cm = compile_maze(authors_network(10, seed=3), **AUTHORS_CELL)
    history = simulator("gate")(cm, Params(cells=200, loops=60, physics="transit",
                                           dwell="authors", pairs="all", p_fp=0.0,
                                           p_fn=0.0, p_decay=0.0, seed=1, record_every=1))
    assert on_target_share(history.at_loops(3))[3] > 0.5


def test_the_filter_of_a_large_maze_takes_a_run_of_every_pair():
    # Past the exact filter's policies the Bayes limit is a filter of 10^5 particles,
    # which meet no one: a transit run's pairs = "all" (refused at that many cells) is
    # not passed on to it.
    from cellsynth.sim import bayes_limit
    cm = compile_maze(load_maze("vascular"))
    p = Params(cells=50, loops=1, physics="transit", pairs="all", dwell="authors")
    assert len(bayes_limit(cm, p).on_target) == 2          # loops 0 and 1
