"""Exact-or-stated samplers for counts far beyond numpy's limits.

numpy's hypergeometric sampler refuses populations of 10^9 and more. For a
population N below that, :func:`hypergeometric` calls numpy (exact). At or
above it, the draw X ~ Hyp(good G, population N, sample n) is first reduced
by its symmetries (X(G, n) = n − X(N−G, n) = G − X(G, N−n), and G and n
trade places) to G, n ≤ N/2 with m = min(G, n) drawn; then

- if (m − 1)/(N − 1) ≤ 10⁻³, X ≈ Binomial(m, max(G, n)/N): by Ehm (1991)
  the total-variation error is at most (m − 1)/(N − 1) ≤ 10⁻³;
- otherwise m > 10⁶ and the variance exceeds 250 (σ > 15): X ≈ the normal
  with the exact mean and variance, rounded and clipped to the support; its
  error is of order 0.4/σ in the Kolmogorov distance (under 0.03, and below
  10⁻⁵ for the σ ~ 10⁵ of a matching among 10¹² cells).

:func:`multivariate_hypergeometric` draws category by category with it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["hypergeometric", "multivariate_hypergeometric", "pair_counts", "NUMPY_LIMIT",
           "BINOMIAL_TV"]

#: numpy's hypergeometric takes populations below this.
NUMPY_LIMIT = 10**9
#: Largest total-variation error accepted for the binomial approximation.
BINOMIAL_TV = 1e-3


def hypergeometric(rng: np.random.Generator, good: int, bad: int, sample: int) -> int:
    """Good items among ``sample`` drawn without replacement from ``good`` + ``bad``.

    >>> rng = np.random.default_rng(0)
    >>> abs(hypergeometric(rng, 10**11, 10**11, 10**11) - 5 * 10**10) < 10**6
    True
    """
    good, bad, sample = int(good), int(bad), int(sample)
    total = good + bad
    if sample <= 0 or good <= 0:
        return 0
    if bad <= 0:
        return sample
    if sample >= total:
        return good
    if total < NUMPY_LIMIT:
        return int(rng.hypergeometric(good, bad, sample))
    if good > total // 2:
        return sample - hypergeometric(rng, bad, good, sample)
    if sample > total // 2:
        return good - hypergeometric(rng, good, bad, total - sample)
    m, other = min(good, sample), max(good, sample)
    if (m - 1) / (total - 1) <= BINOMIAL_TV:
        return int(rng.binomial(m, other / total))
    p = other / total
    mean = m * p
    sd = math.sqrt(m * p * (1 - p) * (total - m) / (total - 1))
    return int(min(m, max(0, round(rng.normal(mean, sd)))))


def multivariate_hypergeometric(rng: np.random.Generator, colors: np.ndarray,
                                sample: int) -> np.ndarray:
    """Counts per color among ``sample`` drawn without replacement (one pass, K draws).

    >>> rng = np.random.default_rng(1)
    >>> draw = multivariate_hypergeometric(rng, np.array([5, 0, 7]), 6)
    >>> int(draw.sum()), int(draw[1])
    (6, 0)
    """
    colors = np.asarray(colors, dtype=np.int64)
    total = int(colors.sum())
    if total < NUMPY_LIMIT:   # exact, in one call
        return rng.multivariate_hypergeometric(colors, int(sample), method="marginals")
    out = np.zeros_like(colors)
    left, remaining = int(sample), total
    for k in np.flatnonzero(colors):
        if left == 0:
            break
        c = int(colors[k])
        remaining -= c
        out[k] = hypergeometric(rng, c, remaining, left)
        left -= int(out[k])
    return out


def pair_counts(first: np.ndarray, second: np.ndarray, encounter: np.ndarray,
                position: np.ndarray, size: int, rng: np.random.Generator,
                meet: float = 1.0) -> np.ndarray:
    """Counts over ``size`` states after pairing the cells counted in ``first`` with those
    in ``second`` (equal totals) uniformly at random: type by type, multivariate
    hypergeometric draws of partners; each pair meets with probability ``meet`` and its
    first member listens with probability 1/2. State i of the inputs is state
    ``position[i]`` of the output, and ``encounter[i, j, listen]`` the output state i
    becomes on meeting j (the count backends' dense and occupied-state spaces alike).

    >>> rng = np.random.default_rng(0)
    >>> swap = np.array([[[0, 0], [1, 1]], [[0, 0], [1, 1]]])   # everyone becomes the partner
    >>> pair_counts(np.array([3, 0]), np.array([0, 3]), swap, np.arange(2), 2, rng).tolist()
    [3, 3]
    """
    out = np.zeros(size, dtype=np.int64)
    second = second.copy()
    for i in np.flatnonzero(first):
        partners = multivariate_hypergeometric(rng, second, int(first[i]))
        second -= partners
        for j in np.flatnonzero(partners):
            pairs = int(partners[j])
            met = pairs if meet == 1.0 else int(rng.binomial(pairs, meet))
            out[position[i]] += pairs - met           # pairs that did not meet stay
            out[position[j]] += pairs - met
            if met == 0:
                continue
            listen = int(rng.binomial(met, 0.5))
            out[encounter[i, j, 1]] += listen
            out[encounter[i, j, 0]] += met - listen
            out[encounter[j, i, 0]] += listen
            out[encounter[j, i, 1]] += met - listen
    return out
