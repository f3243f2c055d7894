"""A two-sample test of one ensemble against another: do their means and spreads agree?

Each of R runs of an ensemble (any backend, or the particle filter) is summarized as
the share of its alive cells holding code v in field k after loop t, s[r, t, k, v]
(loops 1..T; the cells of a loop as a whole, so neutral and informative fields alike
are looked at value by value). Two samples A and B of R runs each are compared
cell by cell (t, k, v):

- **means**: z = (mean_A − mean_B) / √(var_A/R + var_B/R);
- **spreads**: the Brown–Forsythe version of Levene's test, z computed as above on
  the absolute deviations |s − median| of each sample, and the ratio of the two
  run-to-run standard deviations.

- **trajectories**: the energy distance between the two samples, each run one point
  (its whole trajectory of shares), E = 2·mean‖a − b‖ − mean‖a − a′‖ − mean‖b − b′‖
  (Székely and Rizzo), a single summary that is zero only when the two distributions of
  trajectories are equal.

Each family is summarized by its largest |z| over all cells, and that statistic's
null distribution is drawn by permuting the run labels (Westfall and Young's
max-statistic method), which corrects for the many loops, fields and values tested
at once: the family-wise false-positive rate is the nominal level whatever the
correlation between cells. ``p`` is (1 + permutations at least as extreme) /
(1 + permutations). The **power statement** is the smallest mean difference the
test detects at this R and M: the null's 95 % quantile of max |z| times a cell's
standard error (the median over cells). Cells where both samples are constant carry
no information and are left out.

A permutation test of R runs a side has no exact p below :func:`smallest_p` (the observed
split and its mirror are two of the C(2R, R) splits; the p reported, estimated from random
permutations, may fall a little below it by chance), so with 3 runs a side (0.1) it
cannot reject at the 5 % level: such a test is **inconclusive**, neither "agree" nor
"differ" (:attr:`TwoSample.conclusive`; :func:`runs_needed` gives the R that can reject).
"Agree" on both means and spreads is two tests at the level each: at a configuration
where the two ensembles are the same process, one of them rejects in at most
:data:`COMBINED_FALSE_ALARM` of comparisons (Bonferroni's bound).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["TwoSample", "two_sample", "shares_of", "smallest_p", "runs_needed", "PERMUTATIONS",
           "LEVEL", "COMBINED_FALSE_ALARM"]

#: Permutations of the run labels drawn for each null distribution.
PERMUTATIONS = 999
#: Significance level of the verdicts.
LEVEL = 0.05
#: At most how often "means agree and spreads agree" fails between samples of one process.
COMBINED_FALSE_ALARM = 2 * LEVEL


def smallest_p(runs: int) -> float:
    """The smallest exact p the permutation test has with ``runs`` runs a side.

    >>> round(smallest_p(3), 3), round(smallest_p(4), 3)
    (0.1, 0.029)
    """
    return max(2 / math.comb(2 * runs, runs), 1 / (1 + PERMUTATIONS))


def runs_needed(level: float = LEVEL) -> int:
    """The fewest runs a side with which the test can reject at ``level``.

    >>> runs_needed()
    4
    """
    runs = 3
    while smallest_p(runs) >= level:
        runs += 1
    return runs


@dataclass(frozen=True)
class TwoSample:
    """The test's outcome (see the module docstring); ``where`` names the cell with the
    largest |z| as (loop, field index, code)."""

    runs: int
    mean_z: float
    mean_p: float
    mean_where: tuple[int, int, int]
    spread_z: float
    spread_p: float
    spread_ratio: float
    spread_where: tuple[int, int, int]
    detectable: float
    #: The energy distance between the samples' whole trajectories, and its p.
    energy: float = 0.0
    energy_p: float = 1.0

    @property
    def conclusive(self) -> bool:
        """Whether the test could reject at all with this many runs (:func:`smallest_p`)."""
        return smallest_p(self.runs) < LEVEL

    def verdict(self, which: str) -> str:
        """``means`` or ``spreads``: "agree", "differ", or "inconclusive" where the test
        cannot reject at this R."""
        if not self.conclusive:
            return "inconclusive"
        agree = self.means_agree if which == "means" else self.spreads_agree
        return "agree" if agree else "differ"

    @property
    def means_agree(self) -> bool:
        return self.mean_p >= LEVEL

    @property
    def spreads_agree(self) -> bool:
        return self.spread_p >= LEVEL

    def as_json(self) -> dict[str, Any]:
        return {"runs": self.runs, "conclusive": self.conclusive,
                "means": {"agree": self.means_agree, "p": self.mean_p,
                                             "largest_z": self.mean_z,
                                             "where": list(self.mean_where)},
                "spreads": {"agree": self.spreads_agree, "p": self.spread_p,
                            "largest_z": self.spread_z, "sd_ratio": finite(self.spread_ratio),
                            "where": list(self.spread_where)},
                "detectable_mean_difference": self.detectable,
                "trajectories": {"energy_distance": self.energy, "p": self.energy_p}}


def finite(value: float) -> float | None:
    """``value``, or None where it is not finite (an SD ratio over a filter whose runs do
    not vary): strict JSON has no Infinity or NaN.

    >>> finite(0.5), finite(float("inf"))
    (0.5, None)
    """
    return float(value) if np.isfinite(value) else None


def shares_of(fields: np.ndarray) -> np.ndarray:
    """Loops 1..T of per-field code shares (loops + 1, I, V), as one run's row (T, I, V)."""
    return np.asarray(fields, dtype=float)[1:]


def _z(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Welch z per cell for samples of runs along axis 0 (0 where both are constant)."""
    R = len(a)
    se = np.sqrt(a.var(axis=0, ddof=1) / R + b.var(axis=0, ddof=1) / R)
    return np.divide(a.mean(axis=0) - b.mean(axis=0), se, out=np.zeros_like(se),
                     where=se > 0)


def _deviations(x: np.ndarray) -> np.ndarray:
    return np.abs(x - np.median(x, axis=0))


def two_sample(a: Sequence[np.ndarray] | np.ndarray, b: Sequence[np.ndarray] | np.ndarray,
               rng: np.random.Generator | int = 0) -> TwoSample:
    """Test runs ``a`` against runs ``b`` (each a (T, I, V) array of shares, equally many).

    >>> rng = np.random.default_rng(1)
    >>> same = two_sample(rng.random((40, 3, 1, 2)), rng.random((40, 3, 1, 2)), rng)
    >>> same.means_agree, same.spreads_agree
    (True, True)
    >>> shifted = two_sample(rng.random((40, 3, 1, 2)) + 0.3, rng.random((40, 3, 1, 2)), rng)
    >>> shifted.means_agree
    False
    """
    rng = np.random.default_rng(rng)
    A, B = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if A.shape != B.shape or len(A) < 3:
        raise ValueError(f"Two samples of at least 3 runs of one shape are needed, not "
                         f"{A.shape} and {B.shape}")
    R = len(A)
    pooled = np.concatenate([A, B])
    deviations = np.concatenate([_deviations(A), _deviations(B)])
    z_mean, z_spread = _z(A, B), _z(deviations[:R], deviations[R:])
    flat = pooled.reshape(2 * R, -1)
    distances = np.sqrt(np.maximum(0.0, (flat ** 2).sum(axis=1)[:, None]
                                   + (flat ** 2).sum(axis=1)[None, :] - 2 * flat @ flat.T))
    energy = _energy(distances, np.arange(2 * R) < R)
    null_mean, null_spread = np.empty(PERMUTATIONS), np.empty(PERMUTATIONS)
    null_energy = np.empty(PERMUTATIONS)
    for j in range(PERMUTATIONS):
        order = rng.permutation(2 * R)
        x, y = pooled[order[:R]], pooled[order[R:]]
        null_mean[j] = np.abs(_z(x, y)).max()
        null_spread[j] = np.abs(_z(_deviations(x), _deviations(y))).max()
        null_energy[j] = _energy(distances, np.isin(np.arange(2 * R), order[:R]))
    m_obs, s_obs = float(np.abs(z_mean).max()), float(np.abs(z_spread).max())
    sd_a, sd_b = A.std(axis=0, ddof=1), B.std(axis=0, ddof=1)
    where_s = np.unravel_index(int(np.abs(z_spread).argmax()), z_spread.shape)
    ratio = float(sd_a[where_s] / sd_b[where_s]) if sd_b[where_s] > 0 else float("inf")
    spread_where = _where(z_spread)
    se = np.sqrt(A.var(axis=0, ddof=1) / R + B.var(axis=0, ddof=1) / R)
    informative = se[se > 0]
    critical = float(np.quantile(null_mean, 1 - LEVEL))
    return TwoSample(
        R, m_obs, float((1 + (null_mean >= m_obs).sum()) / (1 + PERMUTATIONS)),
        _where(z_mean), s_obs, float((1 + (null_spread >= s_obs).sum()) / (1 + PERMUTATIONS)),
        ratio, spread_where, critical * float(np.median(informative)) if len(informative) else 0.0,
        energy, float((1 + (null_energy >= energy).sum()) / (1 + PERMUTATIONS)))


def _energy(distances: np.ndarray, first: np.ndarray) -> float:
    """The energy distance between the runs marked ``first`` and the others, from the
    pooled runs' distance matrix."""
    a, b = distances[first][:, first], distances[~first][:, ~first]
    return float(2 * distances[first][:, ~first].mean() - a.mean() - b.mean())


def _where(z: np.ndarray) -> tuple[int, int, int]:
    """The cell of the largest |z| as (loop, field index, code), loops counted from 1."""
    t, k, v = np.unravel_index(int(np.abs(z).argmax()), z.shape)
    return int(t) + 1, int(k), int(v)
