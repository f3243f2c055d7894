"""docs/ensemble.md rule by rule on small hand-checked cases, and the harness's invariants."""

import numba
import numpy as np
import pytest
from naive_cell import NaiveBackend

from cellsynth.compiler import compile_maze, load_maze, parse_maze_json
from cellsynth.sim import ModelBackend, Params, ScenarioError, StateLayout, gate_backend, simulate
from cellsynth.sim.engine import Execution, walks_for
from cellsynth.sim.engine._internal import pair_levels
from cellsynth.sim.engine._jit import SERIAL
from cellsynth.sim.engine.draws import loop_keys, uniform
from cellsynth.sim.engine.harness import Ensemble, walk_and_detect
from cellsynth.sim.engine.walks import Conditions, Walked, prepared, thresholds
from cellsynth.sim.engine.walks import _protocol as walks_protocol


@pytest.fixture(scope="module")
def two():
    return compile_maze(load_maze("two-path"))


@pytest.fixture(scope="module")
def four():
    return compile_maze(load_maze("four-path"))


class Recording(ModelBackend):
    """The model, noting every encounter batch the harness asks for."""

    def __init__(self, compiled, cells, *, execution=None):
        super().__init__(compiled, cells)
        self.batches = []

    def encounter(self, a, b, listen_a):
        self.batches.append((a.copy(), b.copy(), listen_a.copy()))
        super().encounter(a, b, listen_a)


def recorder():
    made = []

    def factory(compiled, cells, *, execution=None):
        made.append(Recording(compiled, cells))
        return made[-1]
    return factory, made


def test_initial_fields_uniform_over_valid_codes(circulatory):
    h = simulate(circulatory, Params(cells=70000, loops=1))
    fields = np.array([circulatory.fields(p) for p in range(32)])
    first = h.policy_counts()[0]
    per_code = np.bincount(fields[:, 0], weights=first, minlength=8)
    assert per_code[7] == 0 and per_code[:7].min() > 9000   # 10 000 expected each, P = 7
    zero = simulate(circulatory, Params(cells=100, loops=1, init_success="zero"))
    assert (zero.counts[0].reshape(-1, 4)[:, 1:] == 0).all()


def test_no_detection_no_change_without_communication(four):
    # p_fp = p_fn = 1: nothing is ever detected; rho = 0: no encounter. Policies stay.
    h = simulate(four, Params(cells=200, loops=3, p_fp=0.0, p_fn=1.0, rho=0.0))
    assert (h.counts[1:, 1::2] == 0).all()             # no success bit set after a loop
    assert (h.policy_counts()[1:, [0, 1, 3]] == h.policy_counts()[0, [0, 1, 3]]).all()


def test_detection_in_the_target_region_only(four):
    # p_fp = 0, p_fn = 0, p_decay = 0, no communication: exactly the cells on the target path
    # (policy 01) end with their success bit set.
    h = simulate(four, Params(cells=300, loops=1, p_fp=0.0, p_fn=0.0, rho=0.0, p_decay=1.0))
    states = h.counts[1]
    assert states[0b011] == h.policy_counts()[1][0b01]
    assert states[0b001] == states[0b101] == states[0b111] == 0


def test_decay_zero_keeps_success_and_one_clears_it(two):
    keep = simulate(two, Params(cells=100, loops=2, p_fp=0.0, p_fn=1.0, rho=0.0, p_decay=0.0))
    assert (keep.counts[2] == keep.counts[0]).all()
    clear = simulate(two, Params(cells=100, loops=2, p_fp=0.0, p_fn=1.0, rho=0.0, p_decay=1.0))
    assert clear.counts[1][1] == clear.counts[1][3] == 0


def test_flip_one_inverts_every_bit(two):
    h = simulate(two, Params(cells=50, loops=2, p_fp=0.0, p_fn=1.0, rho=0.0, p_decay=0.0,
                             p_flip=1.0))
    assert (h.counts[1] == h.counts[0][::-1]).all() and (h.counts[2] == h.counts[0]).all()


def test_node_loss_and_global_loss(four):
    h = simulate(four, Params(cells=20000, loops=1, rho=0.0))
    lost_share = h.lost[1] / h.params.cells
    # Only policy 10 passes J (p_lost 0.5): a quarter of the cells walk it, half of them die.
    assert abs(lost_share - 0.125) < 4 * np.sqrt(0.125 * 0.875 / 20000)
    assert h.policy_counts()[1][0b10] < h.policy_counts()[0][0b10]
    gone = simulate(four, Params(cells=100, loops=2, p_lost=1.0))
    assert gone.alive.tolist() == [100, 0, 0]


def test_trapped_policies_are_lost():
    trap = compile_maze(parse_maze_json(
        '{"start": "s", "nodes": [{"id": "s"}, {"id": "a"}, {"id": "b"}], '
        '"edges": [["s", "a"], ["a", "b"], ["a", "s"], ["b", "a"], ["b", "s"]]}'))
    h = simulate(trap, Params(cells=400, loops=1, rho=0.0))
    assert h.policy_counts()[1][0b00] == 0 and h.policy_counts()[0][0b00] > 0


def test_successful_cell_tells_unsuccessful_one(two):
    # Two cells: 'L' (target) and 'R'. p_fn = 0, p_fp = 0: L succeeds, R does not; they meet
    # (matching, rho = 1: the only pair always meets) and R takes L.
    checked = 0
    for seed in range(10):
        h = simulate(two, Params(cells=2, loops=1, p_fp=0.0, p_fn=0.0, seed=seed))
        if h.policy_counts()[0].tolist() == [1, 1]:
            assert h.policy_counts()[1].tolist() == [2, 0]
            checked += 1
    assert checked >= 2     # the seeds do give mixed pairs


def test_matching_rounds_are_disjoint_pairs():
    cm = compile_maze(load_maze("circulatory"))
    factory, made = recorder()
    simulate(cm, Params(cells=101, loops=1, rho=2.5), factory)
    batches = made[0].batches
    assert len(batches) == 3                                  # R = ceil(2.5)
    for a, b, _ in batches:
        cells = np.concatenate([a, b])
        assert len(np.unique(cells)) == len(cells) <= 100     # one left out (odd)
    met = sum(len(a) for a, _, _ in batches)
    # Each of 3 x 50 pairs meets with probability 2.5/3; a 5-sigma band around 125.
    assert abs(met - 125) < 5 * np.sqrt(150 * (2.5 / 3) * (0.5 / 3))


def test_sequential_pair_count_and_order():
    cm = compile_maze(load_maze("four-path"))
    factory, made = recorder()
    h = simulate(cm, Params(cells=1000, loops=1, rho=1.5, scheduler="sequential"), factory)
    n = int(h.alive[1])
    batches = made[0].batches
    assert sum(len(a) for a, _, _ in batches) == int(np.floor(1.5 * n / 2 + 0.5))
    for a, b, _ in batches:
        assert (a != b).all() and len(np.unique(np.concatenate([a, b]))) == 2 * len(a)


def test_pair_levels_keep_each_cells_order():
    rng = np.random.default_rng(1)
    a, b = rng.integers(0, 30, 200), rng.integers(0, 30, 200)
    b = np.where(a == b, (b + 1) % 30, b)
    seen = {}
    for level, batch in enumerate(pair_levels(a, b)):
        for j in batch:
            for cell in (a[j], b[j]):
                assert seen.get(cell, (-1, -1))[1] < j    # later pairs of a cell come later
                seen[cell] = (level, j)


@pytest.mark.parametrize("maze", ["two-path", "four-path", "circulatory"])
def test_counts_conserved(maze):
    cm = compile_maze(load_maze(maze))
    h = simulate(cm, Params(cells=3000, loops=15, p_lost=0.05, p_flip=0.01, p_decay=0.5))
    assert ((h.alive + h.lost) == 3000).all()
    assert (np.diff(h.alive) <= 0).all()


def test_same_seed_same_history_other_seed_other(four):
    p = Params(cells=500, loops=6)
    assert simulate(four, p).same(simulate(four, p))
    assert not simulate(four, p).same(simulate(four, p.with_(seed=1)))


@pytest.mark.parametrize("maze", ["two-path", "four-path", "circulatory"])
@pytest.mark.parametrize("params", [
    Params(cells=60, loops=6),
    Params(cells=61, loops=5, p_flip=0.05, p_decay=0.3, p_lost=0.1, rho=2.5),
    Params(cells=40, loops=5, scheduler="sequential", rho=3.0, init_success="zero"),
])
def test_model_equals_naive_per_cell_rule(maze, params):
    cm = compile_maze(load_maze(maze))
    assert simulate(cm, params, ModelBackend).same(simulate(cm, params, NaiveBackend))


def test_moving_targets_follow_the_schedule(circulatory):
    # Bit flips keep every policy in play; without them a fixed population never explores.
    p = Params(cells=2000, loops=20, p_fp=0.05, p_fn=0.05, rho=2.0, p_flip=0.02,
               schedule=((1, (13,)), (11, (22,))))
    h = simulate(circulatory, p)
    field2 = h.policy_counts().reshape(21, 8, 4).sum(axis=1)   # cells per field-2 value
    assert field2[10].argmax() == 0 and field2[20].argmax() == 3   # leg, then head


def test_schedule_validation():
    with pytest.raises(ScenarioError, match=r"^Target schedule is out of order: loop 3 comes "
                                            r"after loop 5$"):
        Params(schedule=((5, (1,)), (3, (2,))))


def test_probabilities_far_below_float32_resolution_are_honoured(two):
    # float32 uniforms are multiples of 2^-24 (6e-8): a p of 1e-9 or 1e-12 would fire 60 or
    # 60 000 times too often. The harness compares float64 uniforms (2^-53 apart) with
    # float64 probabilities: put each threshold 1e-12 to either side of the uniform the
    # stream gives the event (cell 0's loss is draw 0 of the loss key, its detection in
    # slot 0 of 1 draw 0 of the detect key), and the verdict must follow.
    layout = StateLayout(two)
    keys = loop_keys(np.random.SeedSequence(11))
    u_loss, u_hit = uniform(keys["loss"], 0), uniform(keys["detect"], 0)
    assert 0.0 < u_loss < 1.0 and 0.0 < u_hit < 1.0 and u_loss != u_hit
    for loss_gap, hit_gap, lost, hit in ((+1e-12, +1e-12, True, False),
                                         (-1e-12, +1e-12, False, True),
                                         (-1e-12, -1e-12, False, False)):
        # lost when u >= survive; hit when u < detect
        walked = Walked(np.array([0], dtype=np.uint8), *prepared(
            layout, thresholds(np.array([u_loss - loss_gap])),
            thresholds(np.array([[u_hit + hit_gap]])), np.array([[1]]),
            np.array([[False], [True]])))

        class One:
            kind, slots = "tables", 1

            def walked(self, direction, cells, now):
                return walked
        model = ModelBackend(two, 1)
        model.load(layout.from_words(np.array([0])))
        ensemble = Ensemble(np.ones(1, dtype=bool))
        walk_and_detect(model, One(), ensemble, Conditions(("L",), 0.1, 0.1, 0.0), keys)
        assert (not ensemble.alive[0], bool(model.read().success[0, 0])) == (
            lost, hit and not lost)


@pytest.mark.parametrize("walks", ["tables", "paths"])
def test_a_run_derives_its_walks_facts_once_while_the_targets_hold(circulatory, walks):
    # Tables and paths keep the execution's plan while a run's conditions hold; a target
    # that moves gives a new one.
    how = walks_for(circulatory, "scope", walks)

    def walked(targets):
        return how.walked(lambda k: np.zeros(8, dtype=np.uint8), 8,
                          Conditions(targets, 0.1, 0.1, 0.0))
    first = walked((13,))
    assert walked((13,)).plan is first.plan
    moved = walked((3,))
    assert moved.plan is not first.plan
    assert not np.array_equal(moved.plan.detect, first.plan.detect)
    assert walked((3,)).plan is moved.plan


def test_count_backend_honours_a_one_in_a_billion_loss():
    # 10^12 cells, p_lost 1e-9 a loop: about 1000 +- 32 lost a loop (binomial); each loop's
    # count within 5 SDs (a false alarm once in 1.7 million loops).
    from cellsynth.sim import simulate_counts

    cm = compile_maze(load_maze("two-path"))
    h = simulate_counts(cm, Params(cells=10**12, loops=8, p_lost=1e-9))
    per_loop = np.diff(h.lost)
    assert (np.abs(per_loop - 1000) < 5 * np.sqrt(1000)).all()


def test_a_small_run_uses_one_thread_and_the_setting_comes_back():
    # Threads pay only past cells_per_thread cells each; the caller's setting is restored.
    before, execution = numba.get_num_threads(), Execution()
    with execution.running(1000) as used:
        assert used == 1 and numba.get_num_threads() == 1
    assert numba.get_num_threads() == before
    with execution.running(before * execution.cells_per_thread) as used:
        assert used == before == numba.get_num_threads()
    assert numba.get_num_threads() == before
    with Execution(threads=1).running(before * execution.cells_per_thread) as used:
        assert used == 1
    with pytest.raises(ScenarioError, match="block_words is 0"):
        Execution(block_words=0)


@pytest.mark.parametrize("params", [
    Params(cells=300_001, loops=4, p_lost=0.05, p_decay=0.5, rho=2.5, seed=3),
    Params(cells=300_000, loops=4, seed=4)])
def test_an_ensemble_of_many_blocks_is_the_same_on_every_backend_and_thread_count(params):
    # Past one block everywhere: the record's count over several blocks, the gate's drives
    # and exchange in shares, the model's prefetched encounter; an odd count, losses and
    # rounds, or none of them.
    compiled = compile_maze(load_maze("circulatory"))
    histories = []
    # (Kernels compiled without threads run on one: SERIAL, the fast tier.)
    for threads in sorted({1, 1 if SERIAL else min(2, numba.config.NUMBA_NUM_THREADS)}):
        execution = Execution(threads=threads, cells_per_thread=1)
        histories += [simulate(compiled, params, backend, execution=execution)
                      for backend in (ModelBackend, gate_backend())]
    first = histories[0]
    for h in histories[1:]:
        assert np.array_equal(h.alive, first.alive) and np.array_equal(h.fields, first.fields)
        assert all(a.same(b) for a, b in zip(h.states, first.states))
        assert all(a.same(b) for a, b in zip(h.policies, first.policies))


@pytest.mark.parametrize("order", ["C", "F"])
@pytest.mark.parametrize("compiled_from", [0, 1 << 62])
def test_thresholds_are_numpys_to_the_bit_in_either_memory_order(order, compiled_from,
                                                                 monkeypatch):
    # The execution's integer thresholds, ⌈p·scale·2^53⌉, in one compiled pass (or by
    # numpy for a small table): the same numbers as numpy's three, in the memory order
    # given (an execution's (M, S) views of slot-major rows are F).
    monkeypatch.setattr(walks_protocol, "COMPILED_THRESHOLDS", compiled_from)
    rng = np.random.default_rng(0)
    p = np.asarray(rng.random((500, 7)), order=order)
    p[::17], p[::23], p[1::29] = 0.0, 1.0, 2.0 ** -60
    for scale in (1.0, 0.9, 1.0 - 1e-9):
        got = thresholds(p, scale)
        assert np.array_equal(got, np.ceil(p * scale * 2.0 ** 53).astype(np.uint64))
        assert got.dtype == np.uint64 and got.flags.c_contiguous == (order == "C")
