"""``cellsynth paper``: the paper's six experiments, their figures and a claims table.

Each experiment runs a bundled scenario over several seeds, draws its figure
from the first seed, and measures the figure the paper states: its median and
range over seeds, and the share of seeds in which the claim holds. ``holds`` is
the verdict on the median (for ρ = 10 against the filter: the two-sample test of
:mod:`._twosample` on at least :data:`TEST_RUNS` runs a side). Where the project
differs from the paper the note gives the reason we believe explains it; nothing
is tuned to make a claim pass.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cellsynth.compiler import SCHEMA_VERSION, check_format, format_table
from cellsynth.sim.engine import Scenario, check_runs, estimate, load_scenario, simulate

from ._density import plot_density
from ._figures import plot_rho_comparison, plot_state_counts
from ._filter import bayes_limit, particle_filter
from ._metrics import convergence_loop, median_range, target_policies
from ._twosample import shares_of, two_sample

__all__ = ["Claim", "run_paper", "claims_report", "TEST_RUNS"]

#: The ρ = 10 claim is tested on at least this many runs a side (the two-sample test).
TEST_RUNS = 30


@dataclass(frozen=True)
class Claim:
    """One claim of the paper and what cellsynth measures of it."""

    experiment: str
    claim: str
    measure: str
    median: float
    low: float
    high: float
    holds: bool
    note: str
    figure: str
    #: Seeds measured, and the share of them in which the claim holds (None for a claim
    #: about the ensemble as a whole, decided by one test over all the runs).
    runs: int = 0
    share: float | None = None

    def as_json(self) -> dict[str, Any]:
        """The claim as a JSON-ready dict."""
        return asdict(self)


def _runs(scenario: Scenario, seeds: int, **changes):
    params = scenario.params.with_(**changes)
    return [simulate(scenario.compiled, params.with_(seed=params.seed + s)) for s in range(seeds)]


def _two_path(out: Path, seeds: int) -> list[Claim]:
    sc = load_scenario("two-path")
    runs = _runs(sc, seeds, loops=25)
    plot_state_counts(_runs(sc, 1)[0], out / "two-path-states.png")
    plot_density(runs[0], [0, 3, 6, 9], out / "two-path-density.png")
    good = target_policies(sc.compiled, ["L"])
    loops = [convergence_loop(h.policy_counts(), good) or 99 for h in runs]
    med, lo, hi = median_range(loops)
    share = _share(loop <= 9 for loop in loops)
    return [Claim("two-path", "every cell has the target policy by the ninth iterate",
                  "first loop with every alive cell on policy 0 (target L)", med, lo, hi,
                  med <= 9, "" if share == 1 else
                  f"the median run converges by loop {med:g}, but {1 - share:.0%} of runs "
                  f"take longer: the paper shows one run", "two-path-states.png",
                  len(loops), share)]


def _four_path(out: Path, seeds: int) -> list[Claim]:
    sc = load_scenario("four-path")
    runs = _runs(sc, seeds)
    plot_state_counts(runs[0], out / "four-path-states.png")
    final = [int(h.policy_counts()[-1][0b01]) for h in runs]
    med, lo, hi = median_range(final)
    good = target_policies(sc.compiled, ["T"])
    loops = [convergence_loop(h.policy_counts(), good) or 99 for h in runs]
    l_med, l_lo, l_hi = median_range(loops)
    early = _share(loop <= 12 for loop in loops)
    return [Claim("four-path", "around 800 converge to the correct policy",
                  "cells on policy 01 after 15 loops (of 1000)", med, lo, hi,
                  700 <= med <= 900, "the rest are lost at junction J (p_lost 0.5)",
                  "four-path-states.png", len(final), _share(700 <= n <= 900 for n in final)),
            Claim("four-path", "all but the lost cells converge after 12 iterations",
                  "first loop with every alive cell on a policy through T", l_med, l_lo, l_hi,
                  l_med <= 12, "" if early == 1 else
                  f"{1 - early:.0%} of runs take longer than 12 loops",
                  "four-path-states.png", len(loops), early)]


def _rho_sweep(out: Path, seeds: int) -> list[Claim]:
    sc = load_scenario("rho-sweep")
    cm, p = sc.compiled, sc.params
    R = max(seeds, TEST_RUNS)
    pf = [shares_of(particle_filter(cm, p.with_(seed=1000 + s)).fields) for s in range(R)]
    ens = [shares_of(h.field_distribution()) for h in _runs(sc, R, rho=10.0)]
    test = two_sample(ens, pf, p.seed)
    plot_rho_comparison(cm, {rho: simulate(cm, p.with_(rho=rho)) for rho in (0.1, 1.0, 10.0)},
                        particle_filter(cm, p.with_(seed=1000)), bayes_limit(cm, p),
                        out / "rho-sweep.png")
    loop, _, code = test.mean_where
    note = (f"two-sample test, {R} runs a side: means {'agree' if test.means_agree else 'differ'}"
            f" (p {test.mean_p:.3f}, largest z {test.mean_z:.1f} at loop {loop}, code "
            f"{code}); spreads {'agree' if test.spreads_agree else 'differ'} (p "
            f"{test.spread_p:.3f}, SD ratio {test.spread_ratio:.2f}): successful cells copy "
            f"each other pair by pair, a drift the filter does not have (see `cellsynth "
            f"rules`)")
    return [Claim("rho-sweep", "rho = 10 is nearly identical to the particle filter",
                  "p of the two-sample test on the means (spreads in the note)",
                  test.mean_p, test.mean_p, test.mean_p,
                  test.means_agree and test.spreads_agree, note, "rho-sweep.png", R)]


def _circulatory(out: Path, seeds: int) -> list[Claim]:
    sc = load_scenario("circulatory")
    runs = _runs(sc, seeds)
    plot_density(runs[0], [0, 3, 8, 26], out / "circulatory-density.png")
    good = target_policies(sc.compiled, [13])
    loops = [convergence_loop(h.policy_counts(), good) or 99 for h in runs]
    med, lo, hi = median_range(loops)
    note = ("holds, and earlier than the paper's 26: only field 2 (node 12) decides whether "
            "a walk passes node 13 and every field 1 value is correct, so field 1 never needs "
            "to converge (it drifts, neutral); the paper's 26 probably counts the whole 5-bit "
            "word") if med < 20 else ""
    return [Claim("circulatory", "all cells not lost converge to the correct policy by about "
                  "the twenty-sixth iteration", "first loop with every alive cell on a policy "
                  "through node 13", med, lo, hi, med <= 26, note, "circulatory-density.png",
                  len(loops), _share(loop <= 26 for loop in loops))]


def _multiple(out: Path, seeds: int) -> list[Claim]:
    sc = load_scenario("multiple-targets")
    cm = sc.compiled
    runs = _runs(sc, seeds)
    plot_density(runs[0], [0, 5, 10, 20], out / "multiple-targets-density.png")
    best = _most_targets(sc, (3, 13, 20))
    loops = [convergence_loop(h.policy_counts(), best) or 99 for h in runs]
    med, lo, hi = median_range(loops)
    return [Claim("multiple-targets", "within twenty cycles the cells learn policies that pass "
                  "as many targets as possible", "first loop with every alive cell on a policy "
                  "passing two of nodes 3, 13, 20", med, lo, hi, med <= 20,
                  f"{int(best.sum())} of {1 << cm.policy_bits} policy words pass two targets",
                  "multiple-targets-density.png", len(loops),
                  _share(loop <= 20 for loop in loops))]


def _most_targets(sc: Scenario, targets: tuple) -> np.ndarray:
    cm = sc.compiled
    passed = np.sum([target_policies(cm, [t]).astype(int) for t in targets], axis=0)
    return passed == passed.max()


def _moving(out: Path, seeds: int) -> list[Claim]:
    sc = load_scenario("moving-target")
    cm = sc.compiled
    runs = _runs(sc, seeds)
    plot_density(runs[0], [0, 10, 30, 40, 60, 70, 90], out / "moving-target-density.png")
    phases = [(30, 13), (60, 3), (90, 20)]
    shares = [min(h.policy_counts()[t][target_policies(cm, [n])].sum() / h.alive[t]
                  for t, n in phases) for h in runs]
    med, lo, hi = median_range(shares)
    return [Claim("moving-target", "the moving target (13, then 3, then 20) is followed",
                  "smallest share of alive cells on the current target's policies at the end "
                  "of each 30-loop phase", round(med, 3), round(lo, 3), round(hi, 3), med >= 0.5,
                  "p_flip 0.005 explores, p_decay 0.5 forgets", "moving-target-density.png",
                  len(shares), _share(x >= 0.5 for x in shares))]


def _share(holds: Iterable[object]) -> float:
    """The share of runs in which a claim holds (``holds``: one bool per run)."""
    flags = [bool(h) for h in holds]
    return round(sum(flags) / len(flags), 4) if flags else 0.0


EXPERIMENTS: dict[str, Callable[[Path, int], list[Claim]]] = {
    "two-path": _two_path, "four-path": _four_path, "rho-sweep": _rho_sweep,
    "circulatory": _circulatory, "multiple-targets": _multiple, "moving-target": _moving,
}


def run_paper(out: Path, seeds: int = 5, progress: Callable[[int], None] | None = None
              ) -> list[Claim]:
    """Run all six experiments into folder ``out``; writes claims.md and claims.json."""
    # Each experiment runs its bundled scenario of the same name: the costliest one's run,
    # counted for all the experiments' runs, bounds the whole before any of it runs.
    scenarios = [load_scenario(name) for name in EXPERIMENTS]
    costliest = max(scenarios, key=lambda s: estimate(
        s.compiled, s.params, "model", s.compiled.detection_slots(s.params.credit)).seconds)
    check_runs(costliest.compiled, costliest.params, "model", len(EXPERIMENTS) * (seeds + 1),
               "The paper's experiments", "--seeds")
    out.mkdir(parents=True, exist_ok=True)
    claims: list[Claim] = []
    for done, experiment in enumerate(EXPERIMENTS.values(), start=1):
        claims.extend(experiment(out, seeds))
        if progress is not None:
            progress(done)
    (out / "claims.md").write_text(claims_report(claims, seeds))
    (out / "claims.json").write_text(json.dumps([c.as_json() for c in claims], indent=2) + "\n")
    return claims


def claims_report(claims: list[Claim], seeds: int, format: str = "markdown") -> str:
    """The claims table for people (``claims.md`` is its Markdown form), or JSON."""
    if check_format(format) == "json":
        return json.dumps({"schema_version": SCHEMA_VERSION, "seeds": seeds,
                           "claims": [c.as_json() for c in claims]}, indent=2)
    md = format == "markdown"
    rows = [(c.experiment, c.claim, c.measure, f"{c.median:.4g} ({c.low:.4g}–{c.high:.4g})",
             "yes" if c.holds else "no",
             f"one test of {c.runs}" if c.share is None else f"{c.share:.0%} of {c.runs}",
             c.note) for c in claims]
    table = format_table(("experiment", "claim", "measured", "median (range)", "holds",
                          "runs where it holds", "note"), rows, md, "lllrlrl")
    head = f"The paper's claims, measured by cellsynth ({seeds} seeds)"
    return f"{'# ' * md}{head}\n\n{table}\n"
