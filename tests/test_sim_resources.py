"""Runs that would not fit this machine are refused before they start, from an estimate; only
the measurements allocate more than a few megabytes (55 MB at most, in a child process)."""

import json
import math

import pytest

from cellsynth.cli import main
from cellsynth.compiler import compile_maze, load_maze, parse_maze_json, vascular_tree
from cellsynth.hdl import ONE_HOT_LIMIT, compile_cell
from cellsynth.sim import (
    MAX_SECONDS,
    ModelBackend,
    Params,
    ScenarioError,
    estimate,
    particle_filter,
    simulate,
    simulate_counts,
)
from cellsynth.sim.engine._internal import available_memory, measured_peak

MEASURED = {
    "two-path": lambda: compile_maze(load_maze("two-path")),
    "circulatory": lambda: compile_maze(load_maze("circulatory")),
    "vascular": lambda: compile_maze(load_maze("vascular")),
    "vascular-unlisted": lambda: compile_maze(load_maze("vascular"), max_listed=10),
    "tree-93": lambda: compile_maze(vascular_tree(4, (3, 3, 3, 2))),
}


@pytest.mark.slow
@pytest.mark.parametrize("maze", list(MEASURED))
@pytest.mark.parametrize("backend", ["model", "gate"])
def test_estimates_bound_what_a_run_measures(maze, backend):
    # The estimate lies above the peak resident memory a run adds (numba's arrays too), and
    # within 1.5x of it: two-path and circulatory on the compiled path, vascular walking by
    # path, and node by node where its walks are not all listed, a tree of B = 93 (words
    # as limbs). Cells enough for some 16 MB, at least 2 x 10^5: the cells' bytes then
    # outweigh what the interpreter reuses of the warm-up's freed pages (a few hundred kB,
    # which on two-path's 3 MB at 2 x 10^5 cells hid a byte a cell).
    cm = MEASURED[maze]()
    per_cell = estimate(cm, Params(cells=1), backend, cm.detection_slots()).per_cell
    p = Params(cells=max(200_000, int(16e6 / per_cell)), loops=3)
    peak = measured_peak(cm, p, backend)
    if math.isnan(peak):
        pytest.skip("no /proc/self/clear_refs to reset the peak resident set")
    need = estimate(cm, p, backend, cm.detection_slots()).bytes
    assert peak <= need <= 1.5 * peak


def test_history_estimate_counts_tallies_not_every_word(circulatory):
    # Two tallies of at most 128 words (9-byte keys and counts), and 2 x 8 x 2 field counts
    # of 8 bytes, a loop.
    history = estimate(circulatory, Params(loops=10**9), "model", 2).history
    assert history == (10**9 + 1) * (2 * 128 * 9 + 16 * 2 * 8)


@pytest.mark.parametrize("changes, message", [
    # Sizes past any machine's memory or 8 hours, so that none runs where memory is ample.
    ({"cells": 10**11}, r"^This run needs about 2\.55 TB of memory \(100000000000 cells at "
                        r"26 bytes"),
    ({"loops": 10**9}, r"2\.56 TB of history over 1000000000 loops\); this machine has .* "
                       r"Use fewer loops$"),
    ({"rho": 1e9}, r"^This run would take about 24\.8 days on the model backend .* Use a "
                   r"smaller rho or fewer loops$"),
])
def test_refused_with_the_estimate_and_what_to_do(circulatory, changes, message):
    with pytest.raises(ScenarioError, match=message):
        simulate(circulatory, Params(**changes), ModelBackend)


def test_count_backend_and_filter_are_checked_too(circulatory):
    with pytest.raises(ScenarioError, match="on the count backend"):
        simulate_counts(circulatory, Params(rho=1e9))
    with pytest.raises(ScenarioError, match="of memory"):
        particle_filter(circulatory, Params(cells=10**10))
    with pytest.raises(ScenarioError, match=r"at most 4611686018427387904 \(2\^62\)"):
        Params(cells=10**20)


def test_limits_are_this_machines():
    assert available_memory() > 1e8 and MAX_SECONDS == 8 * 3600


@pytest.mark.parametrize("argv", [
    ["simulate", "circulatory", "--cells", "100000000000"],
    ["simulate", "circulatory", "--backend", "gate", "--cells", "100000000000"],
    ["simulate", "circulatory", "--backend", "count", "--cells", "100000000000000000000"],
    ["compare", "circulatory", "--cells", "10000000000", "--seeds", "1"],
])
def test_command_line_refusals_are_one_line(capsys, argv):
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1


def test_one_hot_of_a_huge_fan_is_skipped_not_synthesized():
    # A 2 048-way intersection: one-hot would need 2 048 flip-flops and their decoders; the
    # comparison says so and synthesizes the paper's 11-bit field alone.
    fan = parse_maze_json(json.dumps({"start": "s", "nodes": [{"id": "s"}, {"id": "x"}],
                                      "edges": [["s", "x"]] * 2048 + [["x", "s"]]}))
    _, report = compile_cell(compile_maze(fan), encodings=("fields", "one-hot"), prove=False)
    assert report["encodings"][1] == {
        "encoding": "one-hot", "skipped": f"the one-hot word would be 2048 bits, over "
                                          f"{ONE_HOT_LIMIT}"}
    assert report["flip_flops"] == 12
