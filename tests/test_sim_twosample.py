"""The two-sample test of ensembles against the particle filter, calibrated on the filter."""

from __future__ import annotations

import numpy as np
import pytest

from cellsynth.compiler import compile_maze, load_maze
from cellsynth.sim import Params, particle_filter, simulate
from cellsynth.sim.analysis._twosample import LEVEL, shares_of, two_sample


@pytest.fixture(scope="module")
def four():
    return compile_maze(load_maze("four-path"))


def _filters(cm, p: Params, first_seed: int, runs: int) -> list[np.ndarray]:
    return [shares_of(particle_filter(cm, p.with_(seed=first_seed + s)).fields)
            for s in range(runs)]


def _ensembles(cm, p: Params, runs: int) -> list[np.ndarray]:
    return [shares_of(simulate(cm, p.with_(seed=s)).field_distribution()) for s in range(runs)]


@pytest.mark.slow
def test_filter_against_filter_rejects_at_the_nominal_rate(four):
    # 40 independent comparisons of two filters (12 runs a side, 1000 particles). Under the
    # null the family-wise rate is LEVEL = 0.05: about 2 of 40, and 8 or more has binomial
    # probability 0.0008. p-values are then uniform: their mean, 0.5, has SD 0.046 here,
    # so it lies in 0.5 +- 0.15 (over 3 SDs) but for a broken test.
    p = Params(cells=1000, loops=6)
    results = [two_sample(_filters(four, p, 10_000 + 100 * j, 12),
                          _filters(four, p, 50_000 + 100 * j, 12), j) for j in range(40)]
    rejected = sum(not r.means_agree for r in results)
    assert rejected <= 7
    assert abs(np.mean([r.mean_p for r in results]) - 0.5) < 0.15
    assert sum(not r.spreads_agree for r in results) <= 7


def test_a_filter_with_wrong_error_rates_is_rejected(four):
    # p_fp = p_fn = 0.13 instead of 0.1 at M = 1000: the means differ at a few loops.
    p = Params(cells=1000, loops=8)
    wrong = _filters(four, p.with_(p_fp=0.13, p_fn=0.13), 7000, 30)
    result = two_sample(wrong, _filters(four, p, 1000, 30), 0)
    assert not result.means_agree and result.mean_p <= 2 / 1000


@pytest.mark.parametrize("maze", ["two-path", "four-path", "circulatory", "vascular"])
def test_rho_one_against_the_filter_is_rejected_on_every_bundled_maze(maze):
    cm = compile_maze(load_maze(maze))
    p = Params(cells=1000, loops=8)
    result = two_sample(_ensembles(cm, p.with_(rho=1.0), 10), _filters(cm, p, 1000, 10), 0)
    assert not result.means_agree


def test_rho_ten_on_four_path_differs_in_spreads(four):
    # Measured here: at 30 runs a side the run-to-run spread of the ensemble is 2.2 to 2.8
    # times the filter's (p 0.001 to 0.003 over the harness's two stream layouts). The
    # means differ by little: near the edge at 30 runs (p 0.6 with the harness's earlier
    # streams, 0.02 with these seeds now), resolved at 100 and 200 runs (z 3.1 to 4.3 at
    # loop 1); docs/studies.md states both, so only the spreads are asserted.
    p = Params(cells=1000, loops=10)
    result = two_sample(_ensembles(four, p.with_(rho=10.0), 30), _filters(four, p, 1000, 30),
                        0)
    assert not result.spreads_agree
    assert result.spread_ratio > 1.5 and result.spread_p < LEVEL


def test_power_statement_shrinks_with_more_runs(four):
    p = Params(cells=1000, loops=6)
    few = two_sample(_filters(four, p, 1, 8), _filters(four, p, 101, 8), 0)
    many = two_sample(_filters(four, p, 1, 32), _filters(four, p, 101, 32), 0)
    assert many.detectable < few.detectable


def test_samples_must_match():
    with pytest.raises(ValueError, match=r"^Two samples of at least 3 runs of one shape"):
        two_sample(np.zeros((2, 3, 1, 2)), np.zeros((2, 3, 1, 2)))


def test_energy_distance_over_whole_trajectories():
    # Same distribution: p a draw from its (calibrated) null. One coordinate of 30 shifted
    # by 4 SDs raises E|a - b| from sqrt(60) to sqrt(76), so E by about 2 (the estimator's
    # own bias, about sqrt(60) * 2 / R = 0.4, is common to both and to the null).
    rng = np.random.default_rng(4)
    same = two_sample(rng.normal(size=(40, 5, 2, 3)), rng.normal(size=(40, 5, 2, 3)), rng)
    assert same.energy_p > 0.05
    b = rng.normal(size=(40, 5, 2, 3))
    a = rng.normal(size=(40, 5, 2, 3))
    a[:, 2, 1, 0] += 4.0
    shifted = two_sample(a, b, rng)
    assert shifted.energy > same.energy + 1.0 and shifted.energy_p == 0.001
    assert shifted.as_json()["trajectories"] == {"energy_distance": shifted.energy,
                                                 "p": shifted.energy_p}
