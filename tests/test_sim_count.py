"""The count backend: tables from the gate netlist, conservation at 10^12 cells, agreement in
distribution with the gate backend, the large-count sampler, and ppsim as a third party."""

import math

import numpy as np
import pytest

from cellsynth.compiler import compile_maze, load_maze

# Count space's private batching pieces, tested on purpose.
from cellsynth.sim import (
    GateBackend,
    ModelBackend,
    Params,
    ScenarioError,
    StateLayout,
    simulate,
    simulate_counts,
)
from cellsynth.sim.engine._internal import (
    NUMPY_LIMIT,
    hypergeometric,
    multivariate_hypergeometric,
    pair_rule,
    physics_matrix,
    transition_tables,
)
from cellsynth.sim.engine.count._dense import _collision_free_run, sequential_counts
from cellsynth.sim.engine.draws._stream import loop_keys

# The harness's own communication step, tested on purpose against count space.
from cellsynth.sim.engine.harness import Ensemble, communicate


@pytest.fixture(scope="module")
def circ():
    return compile_maze(load_maze("circulatory"))


@pytest.mark.parametrize("charge", [False, True])
def test_tables_match_the_model_on_every_pair(circ, charge):
    # The count backend's encounter table is the gate netlist's, so a charged cell's
    # (a listener's taken fields set their success bits) counts as the model runs it.
    circ = circ.with_charge(charge)
    tables = transition_tables(circ)
    S = 1 << circ.B
    own, other = np.meshgrid(np.arange(S), np.arange(S), indexing="ij")
    own, other = own.ravel(), other.ravel()
    for listen in (0, 1):
        layout = StateLayout(circ)
        model = ModelBackend(circ, 2 * len(own))
        model.load(layout.from_words(np.concatenate([own, other])))
        a, b = np.arange(len(own)), np.arange(len(own), 2 * len(own))
        model.encounter(a, b, np.full(len(own), bool(listen)))
        after = layout.words(model.read())[:len(own)]
        assert (after == tables.encounter[own, other, listen]).all()


def test_physics_matrix_rows_are_distributions(circ):
    m = physics_matrix(circ, 0.3, 0.01)
    assert np.allclose(m.sum(axis=1), 1.0) and (m >= 0).all()
    assert np.allclose(physics_matrix(circ, 1.0, 0.0)[0b1011011], np.eye(128)[0b1011000])


def test_trillion_cells_conserve_counts_every_loop(circ):
    h = simulate_counts(circ, Params(cells=10**12, loops=50, p_lost=0.01))
    assert ((h.alive + h.lost) == 10**12).all()
    assert (np.diff(h.alive) <= 0).all() and h.alive[-1] < 10**12


def test_sequential_is_refused_where_it_would_take_too_long(circ):
    with pytest.raises(ScenarioError, match=r"^The sequential scheduler in count space needs "
                                            r"about [\d,]+ batches a loop"):
        simulate_counts(circ, Params(cells=10**12, scheduler="sequential"))


def test_collision_free_runs_follow_the_birthday_law():
    # P(L >= l) = prod_{i<l} (n-2i)(n-2i-1)/(n(n-1)); its mean for n = 1000, by summing
    # the survival function, against the mean of 20 000 draws (sd ~10: standard error 0.07).
    n = 1000
    survival, mean = 1.0, 0.0                  # E[L] = sum over l >= 1 of P(L >= l)
    for i in range(n // 2):
        survival *= (n - 2 * i) * (n - 2 * i - 1) / (n * (n - 1))   # now P(L >= i + 1)
        mean += survival
    rng = np.random.default_rng(4)
    draws = [_collision_free_run(n, rng) for _ in range(20000)]
    assert abs(np.mean(draws) - mean) < 5 * 0.075


@pytest.mark.slow
@pytest.mark.parametrize("scheduler", ["matching", "sequential"])
def test_count_and_gate_agree_in_distribution(circ, scheduler):
    # 40 seeds each; for every loop, the alive count and the count on each field-2 value
    # (the informative field) are compared by the difference of their means over its
    # standard error. With 5 statistics x 12 loops = 60 comparisons, |z| < 4 leaves a
    # family-wise false-alarm rate of about 0.4 %; a wrong rule moves these means by
    # tens of standard errors.
    p = Params(cells=1000, loops=12, p_lost=0.02, p_flip=0.01, p_decay=0.5, rho=1.5,
               scheduler=scheduler)
    seeds = range(40)

    def stats(h):
        field2 = h.policy_counts().reshape(13, 8, 4).sum(axis=1)
        return np.column_stack([h.alive, field2])
    count = np.array([stats(simulate_counts(circ, p.with_(seed=s))) for s in seeds], float)
    gate = np.array([stats(simulate(circ, p.with_(seed=s), GateBackend)) for s in seeds], float)
    diff = count.mean(axis=0) - gate.mean(axis=0)
    se = np.sqrt(count.var(axis=0, ddof=1) / 40 + gate.var(axis=0, ddof=1) / 40)
    z = np.divide(diff, se, out=np.zeros_like(diff), where=se > 0)
    assert (np.abs(z[1:]) < 4).all(), z
    assert (diff[se == 0] == 0).all()


# ----------------------------------------------------------------- the sampler

def test_hypergeometric_is_numpys_below_the_limit():
    a = [hypergeometric(np.random.default_rng(3), 40, 60, 30) for _ in range(1)]
    b = [int(np.random.default_rng(3).hypergeometric(40, 60, 30))]
    assert a == b


def test_hypergeometric_edges():
    rng = np.random.default_rng(0)
    big = 10**12
    assert hypergeometric(rng, 0, big, 10) == 0
    assert hypergeometric(rng, big, 0, 10) == 10
    assert hypergeometric(rng, big, big, 2 * big) == big
    assert hypergeometric(rng, 5, big, 0) == 0


def _exact_pmf(good, total, sample, xs):
    def logc(n, k):
        return math.lgamma(n + 1) - math.lgamma(k + 1) - math.lgamma(n - k + 1)
    return np.array([math.exp(logc(good, x) + logc(total - good, sample - x)
                              - logc(total, sample)) for x in xs])


@pytest.mark.parametrize("good, sample", [(40, 10**9), (3 * 10**8, 10**9)])
def test_hypergeometric_beyond_numpy_matches_the_exact_pmf(good, sample):
    # N = 2e9 is past numpy's limit. The first case takes the binomial route (stated TV
    # <= (m-1)/(N-1) = 2e-8), the second the normal one (sigma ~ 7e3, stated error ~6e-5).
    # 20 000 draws estimate the mean to a standard error of sigma/141: the mean must lie
    # within 5 of those, the variance within 5 % (its relative standard error is 1 %),
    # and the empirical distribution within the TV a sample of 20 000 shows by chance.
    total = 2 * 10**9
    rng = np.random.default_rng(11)
    draws = np.array([hypergeometric(rng, good, total - good, sample) for _ in range(20000)])
    mean = sample * good / total
    var = sample * (good / total) * (1 - good / total) * (total - sample) / (total - 1)
    assert abs(draws.mean() - mean) < 5 * math.sqrt(var / 20000)
    assert abs(draws.var() / var - 1) < 0.05
    if var < 100:   # small support: compare the whole distribution
        xs = np.arange(draws.min(), draws.max() + 1)
        pmf = _exact_pmf(good, total, sample, xs)
        emp = np.array([(draws == x).mean() for x in xs])
        assert 0.5 * np.abs(emp - pmf).sum() < 0.02


def test_multivariate_hypergeometric_conserves():
    rng = np.random.default_rng(2)
    colors = np.array([3 * 10**11, 0, 10**11, 7, 6 * 10**11])
    draw = multivariate_hypergeometric(rng, colors, 5 * 10**11)
    assert draw.sum() == 5 * 10**11 and (draw <= colors).all() and draw[1] == 0
    assert NUMPY_LIMIT == 10**9


# ----------------------------------------------------------- ppsim, a third party

@pytest.mark.slow
@pytest.mark.parametrize("ours", ["count", "model"])
def test_ppsim_agrees_with_our_sequential_scheduler(ours):
    # ppsim (a population-protocol simulator) runs floor(rho n/2 + 0.5) random interactions
    # with the cell's encounter rule as a table (the listen coin as two outcomes of
    # probability 1/2), from the same counts as our sequential scheduler: the count
    # backend's batched one, and the harness's over the model. 150 repetitions each; per
    # state the means must agree within 4 standard errors (8 states: family-wise
    # false-alarm rate well under 0.1 %).
    ppsim = pytest.importorskip("ppsim")
    cm = compile_maze(load_maze("four-path"))
    rule = pair_rule(transition_tables(cm))
    S = 1 << cm.B
    start = np.array([300, 40, 200, 10, 150, 50, 200, 50])
    n, rho = int(start.sum()), 1.0
    states = np.repeat(np.arange(S), start).astype(np.uint8)
    mine, theirs = [], []
    encounter = transition_tables(cm).encounter
    for rep in range(150):
        params, rng = Params(rho=rho, scheduler="sequential"), np.random.default_rng(rep)
        if ours == "count":
            mine.append(sequential_counts(start, encounter, params, rng))
        else:
            layout = StateLayout(cm)
            model = ModelBackend(cm, n)
            model.load(layout.from_words(states))
            keys = loop_keys(np.random.SeedSequence(rep))
            communicate(model, Ensemble(np.ones(n, dtype=bool)), params, keys)
            mine.append(np.bincount(layout.words(model.read()).astype(np.int64), minlength=S))
        sim = ppsim.Simulation({s: int(c) for s, c in enumerate(start)}, rule,
                               transition_order="asymmetric", seed=rep)
        sim.run(math.floor(rho * n / 2 + 0.5) / n, timer=False)
        theirs.append([sim.config_dict.get(s, 0) for s in range(S)])
    mine, theirs = np.array(mine, float), np.array(theirs, float)
    se = np.sqrt(mine.var(axis=0, ddof=1) / 150 + theirs.var(axis=0, ddof=1) / 150)
    z = np.divide(mine.mean(axis=0) - theirs.mean(axis=0), se, out=np.zeros(S), where=se > 0)
    assert (np.abs(z) < 4).all(), z
    assert not np.allclose(mine.mean(axis=0), start)   # the step did change the counts


@pytest.mark.slow
def test_past_ten_bits_the_count_backend_follows_the_occupied_states():
    # B = 14 (a depth-3 binary vascular tree): 10^9 cells over at most 896 occupied states.
    # Against the per-cell model at 20 000 cells: the share on target per loop agrees
    # within 6 binomial SDs of the model's share (SD <= 0.0035; the count backend's own
    # error is 1000x smaller), a bound that also covers the drift between runs.
    from cellsynth.compiler import vascular_tree
    from cellsynth.sim import on_target

    cm = compile_maze(vascular_tree(3, (2, 2, 2), targets=("C010",)))
    p = Params(cells=10**9, loops=6, init_success="zero")
    count = simulate_counts(cm, p)
    assert count.backend == "count" and (count.alive == 10**9).all()
    assert max(len(t.counts) for t in count.states) <= 896
    model = simulate(cm, p.with_(cells=20000))
    share_count = on_target(count) / count.alive
    share_model = on_target(model) / model.alive
    assert np.abs(share_count - share_model).max() < 6 * 0.0035


def test_the_occupied_count_backend_refuses_what_it_cannot_follow():
    from cellsynth.compiler import vascular_tree

    cm = compile_maze(vascular_tree(3, (2, 2, 2), targets=("C010",)))
    with pytest.raises(ScenarioError, match=r"^The count backend follows at most 2048 occupied "
                                            r"states; this ensemble occupies \d+ \(use a "
                                            r"per-cell backend\)$"):
        simulate_counts(cm, Params(cells=10**9, loops=2))         # random success bits
    with pytest.raises(ScenarioError, match=r"^Past B = 10 the count backend runs the "
                                            r"matching scheduler only"):
        simulate_counts(cm, Params(cells=10**6, scheduler="sequential"))
