"""Walks without tables (docs/ensemble.md, "Walks"): the node-by-node walker against the
walk tables, and the runs it makes possible on mazes of hundreds of intersections."""

from __future__ import annotations

import itertools
import tracemalloc

import numpy as np
import pytest

from cellsynth.compiler import compile_maze, load_maze, random_maze, random_network, vascular_tree
from cellsynth.sim import (
    GateBackend,
    ModelBackend,
    Params,
    ScenarioError,
    StateLayout,
    States,
    bayes_limit,
    compare,
    comparison_report,
    on_target,
    simulate,
    target_policies,
)
from cellsynth.sim.engine._internal import (
    maze_arrays,
    passes_targets,
    unpack,
    walk_cells,
    walk_tables,
)
from cellsynth.sim.engine.state import _history as _history
from cellsynth.sim.engine.walks import _nodes as _walker
from cellsynth.sim.engine.walks import thresholds


def _every_code(cm) -> np.ndarray:
    """Every raw code combination (invalid codes included), (n, I)."""
    ranges = [range(1 << i.bits) for i in cm.intersections]
    return np.array(list(itertools.product(*ranges)), dtype=np.int64).reshape(-1, cm.I)


def _small_mazes():
    yield from (compile_maze(load_maze(n)) for n in ("two-path", "four-path", "circulatory"))
    for seed in range(40):
        maze = (random_maze(8, 3, seed=seed, inner_cycles=seed % 2) if seed % 2 else
                random_network(9, seed=seed))
        cm = compile_maze(maze)
        if cm.policy_bits <= 12:
            yield cm


@pytest.mark.parametrize("credit", ["scope", "region"])
def test_walker_equals_the_tables_on_every_policy(credit):
    # Survival, every slot's detection probability and credit set, for every raw code of
    # the bundled mazes and of random mazes with trapped policies and inner cycles.
    checked = 0
    for cm in _small_mazes():
        codes = _every_code(cm)
        targets = list(cm.maze.targets) or [cm.maze.nodes[-1]]
        tables = walk_tables(cm, credit)
        assert tables.slots == cm.detection_slots(credit)
        rows = np.arange(len(codes))
        walked = walk_cells(maze_arrays(cm, credit),
                            lambda region: np.where(region > 0, codes[rows, np.maximum(
                                region, 1) - 1], 0), len(codes), targets, 0.1, 0.25)
        tabled = tables.execution(tables.index(codes), targets, 0.1, 0.25)
        assert np.array_equal(walked.survive, tabled.survive), cm.maze.name
        # A trapped walk survives with probability 0, so its cell never detects: only the
        # walks that return have slots that matter (the walker does not stop at a revisit).
        back = tabled.survive > 0
        assert np.array_equal(walked.detect[back], tabled.detect[back]), cm.maze.name
        assert np.array_equal(walked.masks[walked.credit[back]],
                              tabled.masks[tabled.credit[back]]), cm.maze.name
        checked += 1
    assert checked >= 20


def test_target_policies_by_walking_equal_the_tables():
    for cm in _small_mazes():
        target = cm.maze.targets[:1] or (cm.maze.nodes[-1],)
        layout = StateLayout(cm)
        words = np.arange(1 << cm.policy_bits)
        fields = layout.from_words(words.astype(np.uint64) << np.uint64(cm.I)).fields
        walked = passes_targets(maze_arrays(cm), fields, target)
        assert np.array_equal(walked, target_policies(cm, target)), cm.maze.name


def _tree(depth, branching, target):
    return compile_maze(vascular_tree(depth, branching, targets=(target,)))


def test_a_maze_past_64_bits_runs_on_model_and_gate_alike():
    # 40 intersections, B = 93: no state word fits an integer, no policy space a table.
    cm = _tree(4, (3, 3, 3, 2), "C1201")
    assert cm.B == 93
    p = Params(cells=300, loops=4, seed=2, p_flip=0.01, p_decay=0.5, rho=1.5)
    model = simulate(cm, p, ModelBackend)
    gate = simulate(cm, p, GateBackend)
    assert model.same(gate) and int(model.alive[-1]) == 300
    assert model.fields.shape == (5, 40, 4, 2) and model.fields[0].sum() == 300 * 40
    with pytest.raises(ScenarioError, match=r"^A policy word of 53 bits has no dense table"):
        model.policy_counts()


def test_memory_grows_with_cells_and_loops_not_with_B():
    # docs/ensemble.md: a cell costs bytes per field and per bit, never per policy. Same
    # cells and loops, both walking node by node: B = 201 (94 fields) costs less than
    # 94/10 times B = 21 (10 fields), where 2^180 times would be per policy; twice the
    # cells, about twice the memory. (Caches and compiled kernels are warmed out of the
    # count by a run of as many cells: its arrays' types, and so the kernels compiled,
    # follow from the numbers of cells and credit sets.)
    def peak(cm, cells, loops):
        simulate(cm, Params(cells=cells, loops=1), walks="nodes")   # warm the caches
        tracemalloc.start()
        simulate(cm, Params(cells=cells, loops=loops), walks="nodes")
        used = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return used
    small, large = _tree(3, (3, 2, 2), "C000"), _tree(5, (3, 3, 3, 2, 2), "C00000")
    assert (small.B, large.B, small.I, large.I) == (21, 201, 10, 94)
    base, wide = peak(small, 4000, 6), peak(large, 4000, 6)
    assert wide < large.I / small.I * base
    assert 1.5 * wide < peak(large, 8000, 6) < 2.5 * wide
    assert peak(large, 4000, 12) > wide


def test_tallies_keep_the_most_common_words_past_the_bound(monkeypatch):
    monkeypatch.setattr(_history, "MAX_TALLY", 8)
    cm = compile_maze(load_maze("circulatory"))
    h = simulate(cm, Params(cells=200, loops=2))
    first = h.states[0]
    assert len(first.counts) == 8 and first.other == 200 - first.counts.sum()
    assert first.distinct > 8 and not first.exact
    entry = h.as_json()["history"][0]
    assert entry["states_other"] == first.other and entry["states_distinct"] == first.distinct
    with pytest.raises(ScenarioError, match=r"^A state word of 7 bits has no dense table"):
        _ = h.counts
    with pytest.raises(ScenarioError, match=r"most common policy words of some loop"):
        on_target(h)


def test_json_lists_field_counts_by_node():
    cm = compile_maze(load_maze("circulatory"))
    h = simulate(cm, Params(cells=100, loops=1))
    fields = h.as_json()["history"][0]["fields"]
    assert set(fields) == {"2", "12"}
    assert sum(sum(pair) for pair in fields["2"].values()) == 100


def test_bayes_limit_beyond_enumeration_is_a_stated_particle_filter(monkeypatch):
    from cellsynth.sim.analysis import _filter
    monkeypatch.setattr(_filter, "APPROXIMATE_PARTICLES", 2000)
    cm = _tree(4, (3, 3, 3, 2), "C1201")
    trace = bayes_limit(cm, Params(loops=3))
    assert trace.method.startswith("approximated by a particle filter of 2000 particles")
    assert trace.dense is None and trace.fields.shape == (4, 40, 4)
    assert np.allclose(trace.fields.sum(axis=2), 1.0)


def test_compare_on_a_large_maze_reports_fields(monkeypatch):
    from cellsynth.sim.analysis import _filter
    monkeypatch.setattr(_filter, "APPROXIMATE_PARTICLES", 1000)
    cm = _tree(4, (3, 3, 3, 2), "C1201")
    result = compare(cm, Params(cells=200, loops=3), "model", (1.0,), 2)
    text = comparison_report(result)
    assert "fields to filter (mean)" in text and "worst field" in text
    assert "too many for whole-word distances" in text
    assert result.as_json()["rho"][0]["to_filter"] is None


def test_success_bits_of_more_than_63_intersections_are_drawn_bit_by_bit():
    cm = _tree(6, 2, "C000000")
    assert cm.I == 63 and cm.B == 126
    h = simulate(cm, Params(cells=400, loops=1))
    share = h.fields[0, :, :, 1].sum() / (400 * 63)
    assert abs(share - 0.5) < 0.03     # 25 200 fair bits: SD 0.003, so 10 SDs


def test_sets_of_intersections_as_words_and_back():
    rows = np.random.default_rng(1).random((50, 130)) < 0.3
    words = _walker._as_words(rows)
    assert words.shape == (50, 3) and words.dtype == np.uint64
    assert bool(words[0, 1] >> np.uint64(2) & np.uint64(1)) == rows[0, 66]
    assert np.array_equal(unpack(words, 130), rows)
    assert _walker._as_words(np.zeros((4, 0), dtype=bool)).shape == (4, 1)   # I = 0


def test_walks_as_thresholds_are_the_harness_thresholds_of_the_walks():
    # The walker makes the draws' thresholds as it walks: the same integers, to the bit,
    # as the harness's thresholds of its probabilities (survival with p_lost in it).
    cm = compile_maze(load_maze("vascular"))
    rng = np.random.default_rng(8)
    codes = [rng.integers(0, 1 << i.bits, 3000).astype(np.uint8) for i in cm.intersections]
    arrays = maze_arrays(cm)
    probabilities = walk_cells(arrays, lambda k: codes[k - 1], 3000, cm.maze.targets, 0.1, 0.3)
    hit, miss = thresholds(np.array([0.7, 0.1])).tolist()
    ints = _walker.walk_thresholds(arrays, lambda k: codes[k - 1], 3000, cm.maze.targets, hit,
                                   miss, 1.0 - 0.013)
    assert ints.survive.dtype == ints.detect.dtype == np.uint64
    assert np.array_equal(ints.survive, thresholds(probabilities.survive, 1.0 - 0.013))
    assert np.array_equal(ints.detect, thresholds(probabilities.detect))
    assert 0 < np.count_nonzero(ints.survive < thresholds(np.ones(1), 1.0 - 0.013)[0])
    assert np.array_equal(ints.credit, probabilities.credit)
    assert np.array_equal(ints.masks, probabilities.masks)


def test_the_walker_asks_each_intersection_once_of_every_cell():
    cm = compile_maze(load_maze("circulatory"))
    asked = []

    def direction(region):
        asked.append(region)
        return np.full(6, 3, dtype=np.uint8)

    ex = walk_cells(maze_arrays(cm), direction, 6, cm.maze.targets, 0.1, 0.2)
    assert asked == [1, 2] and ex.survive.shape == (6,)
    assert np.array_equal(ex.masks[0], np.zeros(cm.I, dtype=bool))


def test_a_walk_past_64_intersections_keeps_every_credit_set():
    # 94 intersections: a credit set takes two words. Cell by cell against the compiler's
    # own walk and its segments (docs/mazes.md): survival, and per credited segment, in
    # walk order, its slot's set and detection probability.
    cm = _tree(5, (3, 3, 3, 2, 2), "C00000")
    rng = np.random.default_rng(3)
    fields = np.array([[rng.integers(i.P) for i in cm.intersections] for _ in range(200)])
    arrays = maze_arrays(cm)
    ex = walk_cells(arrays, lambda k: fields[:, k - 1], 200, cm.maze.targets, 0.1, 0.2)
    keep = dict(zip(cm.maze.nodes, arrays.keep.tolist()))
    deep = 0
    for c, row in enumerate(fields):
        walk = cm.walk(cm.policy_word(row.tolist()))
        assert ex.survive[c] == np.prod([keep[n] for n in walk.nodes])
        credited = [seg for seg in cm.segments(walk) if seg.credit]
        for slot, seg in enumerate(credited):
            assert set(np.flatnonzero(ex.masks[ex.credit[c, slot]]) + 1) == set(seg.credit)
            on = any(n in cm.maze.targets for n in seg.nodes)
            assert ex.detect[c, slot] == (0.8 if on else 0.1)
        assert not ex.credit[c, len(credited):].any()
        deep += max((max(seg.credit) for seg in credited), default=0) > 64
    assert deep                               # some sets use the second word


@pytest.mark.slow
def test_a_gate_past_a_word_a_register_reads_its_states_field_by_field():
    # 63 intersections: the success register's 63 flip-flops fit no int64 word (nor the
    # B = 126 state): states are read a field at a time and the success rows as bits.
    cm = _tree(6, 2, "C000000")
    gate = GateBackend(cm, 300)
    states = States(np.random.default_rng(4).integers(0, 2, (300, 63)).astype(
        np.uint8), np.random.default_rng(5).random((300, 63)) < 0.5)
    gate.load(states)
    back = gate.read()
    assert np.array_equal(back.fields, states.fields)
    assert np.array_equal(back.success, states.success)
    p = Params(cells=300, loops=3, seed=2, p_flip=0.01, rho=1.5)
    assert simulate(cm, p, ModelBackend).same(simulate(cm, p, GateBackend))


def test_a_negative_branch_code_is_refused_before_the_walk_indexes_by_it():
    a = maze_arrays(compile_maze(load_maze("four-path")))
    with pytest.raises(ValueError, match=r"^A direction answered a negative branch code$"):
        walk_cells(a, lambda k: np.array([0, -1]), 2, ["T"], 0.1, 0.2)
