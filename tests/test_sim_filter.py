"""The references (docs/ensemble.md) and the paper's statistical claims about the ensemble.

Thresholds come from the sampling error, never from tuning; each test says how.
"""

import numpy as np
import pytest

from cellsynth.compiler import compile_maze, load_maze
from cellsynth.sim import (
    Params,
    bayes_limit,
    convergence_loop,
    mean_ci,
    particle_filter,
    simulate,
    target_policies,
    tv_distance,
)


@pytest.fixture(scope="module")
def four():
    return compile_maze(load_maze("four-path"))


def test_bayes_limit_by_hand_on_two_path():
    # One intersection, p_fp = p_fn = 0.2, no loss: q(L) = 0.5*0.8 / (0.5*0.8 + 0.5*0.2) = 0.8,
    # then 0.8*0.8 / (0.8*0.8 + 0.2*0.2) = 0.941...
    trace = bayes_limit(compile_maze(load_maze("two-path")), Params(loops=2, p_fp=0.2, p_fn=0.2))
    assert np.allclose(trace.distribution[1], [0.8, 0.2])
    assert np.allclose(trace.distribution[2], [0.64 / 0.68, 0.04 / 0.68])


def test_bayes_limit_accounts_for_loss(four):
    trace = bayes_limit(four, Params(loops=1))
    assert np.isclose(trace.alive[1], 0.875)       # a quarter walk J and half of those die
    assert np.isclose(trace.distribution[1].sum(), 1.0)


def test_bayes_keeps_fields_nobody_can_succeed_in(circulatory):
    # p_fp = 0 and the target in region 2: no cell ever succeeds in region 1, so field 1 is
    # kept (still uniform over node 2's seven branches) while field 2 moves onto the leg.
    trace = bayes_limit(circulatory, Params(loops=3, p_fp=0.0, p_fn=0.2))
    tensor = trace.distribution[3].reshape(8, 4)
    assert np.allclose(tensor.sum(axis=1)[:7], 1 / 7) and np.isclose(tensor[:, 0].sum(), 1.0)


def test_particle_filter_conserves_and_shrinks(four):
    trace = particle_filter(four, Params(cells=1000, loops=10))
    assert np.allclose(trace.distribution.sum(axis=1), 1.0)
    assert (np.diff(trace.alive) <= 0).all() and trace.alive[-1] < 1.0


def test_particle_filter_approaches_bayes_as_m_grows(four):
    # Sampling error of an M-particle distribution scales as 1/sqrt(M): a tenfold M should
    # shrink the mean TV distance to the limit by sqrt(10) = 3.2. A mean over 8 seeds has
    # about 15 % relative noise, so we ask for a factor of at least 2 per step.
    p = Params(loops=12, p_fp=0.1, p_fn=0.1)
    bayes = bayes_limit(four, p).distribution
    errors = [np.mean([tv_distance(particle_filter(four, p.with_(cells=m, seed=s)).distribution,
                                   bayes)[1:].mean() for s in range(8)])
              for m in (100, 1000, 10000)]
    assert errors[0] > 2 * errors[1] > 4 * errors[2]


def test_two_path_converges_by_the_ninth_loop():
    # The paper: 1000 cells, p_fp = p_fn = 0.2, rho = 1, every cell has the target policy by
    # the ninth iterate. Mean-field, the share off the target policy shrinks by 1 - 0.6x per
    # loop (x the share on it): from 500 cells to none takes 8-10 loops. Over seeds the
    # convergence loop has a spread of about 1.4 loops, so the median of 21 seeds has a
    # standard error near 0.4: the band 9 +- 2 is five of them wide on each side.
    cm = compile_maze(load_maze("two-path"))
    targets = target_policies(cm, ["L"])
    loops = [convergence_loop(simulate(cm, Params(cells=1000, loops=25, p_fp=0.2, p_fn=0.2,
                                                  seed=s)).policy_counts(), targets)
             for s in range(21)]
    assert None not in loops
    assert 7 <= np.median(loops) <= 11


def test_ensemble_approaches_the_filter_as_rho_grows(four):
    # The paper's Fig. diff_rho: 1000 cells, p_fp = p_fn = 0.1, the four-path maze with its
    # lossy branch. The floor is the TV distance between two independent particle filters of
    # the same size: pure sampling error at M = 1000 (its mean over 6 seeds, relative noise
    # ~15 %). At rho = 10 the ensemble must lie within 3 floors of the filter; rho = 0.1 must
    # be clearly worse (over 10 floors), and rho = 1 in between.
    p = Params(cells=1000, loops=10, p_fp=0.1, p_fn=0.1)
    seeds = range(6)
    floor = np.mean([tv_distance(particle_filter(four, p.with_(seed=s)).distribution,
                                 particle_filter(four, p.with_(seed=100 + s)).distribution)[1:]
                     .mean() for s in seeds])

    def tv(rho):
        return np.mean([tv_distance(simulate(four, p.with_(rho=rho, seed=s))
                                    .policy_distribution(),
                                    particle_filter(four, p.with_(seed=200 + s)).distribution)[1:]
                        .mean() for s in seeds])
    low, mid, high = tv(0.1), tv(1.0), tv(10.0)
    assert low > mid > high
    assert high < 3 * floor
    assert low > 10 * floor


def test_mean_ci():
    mean, lo, hi = mean_ci([2.0, 4.0, 6.0, 8.0])
    assert mean == 5.0 and lo < 5.0 < hi
    assert mean_ci([3.0]) == (3.0, 3.0, 3.0)
