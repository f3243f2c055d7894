"""``cellsynth paper``: the paper's six experiments, their figures and a claims table.

Each experiment runs a bundled scenario over several seeds, draws its figure
from the first seed, and measures the figure the paper states (median and
range over seeds). A claim that does not hold is reported with the reason we
believe explains it; nothing is tuned to make a claim pass.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cellsynth.compiler import SCHEMA_VERSION, check_format, format_table
from cellsynth.sim.engine import Scenario, load_scenario, simulate

from ._density import plot_density
from ._figures import plot_rho_comparison, plot_state_counts
from ._filter import bayes_limit, particle_filter
from ._metrics import convergence_loop, median_range, target_policies, tv_distance

__all__ = ["Claim", "run_paper", "claims_report"]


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
    return [Claim("two-path", "every cell has the target policy by the ninth iterate",
                  "first loop with every alive cell on policy 0 (target L)", med, lo, hi,
                  med <= 9, "" if med <= 9 else "slower than the paper's figure",
                  "two-path-states.png")]


def _four_path(out: Path, seeds: int) -> list[Claim]:
    sc = load_scenario("four-path")
    runs = _runs(sc, seeds)
    plot_state_counts(runs[0], out / "four-path-states.png")
    final = [int(h.policy_counts()[-1][0b01]) for h in runs]
    med, lo, hi = median_range(final)
    return [Claim("four-path", "around 800 converge to the correct policy",
                  "cells on policy 01 after 15 loops (of 1000)", med, lo, hi,
                  700 <= med <= 900, "the rest are lost at junction J (p_lost 0.5)",
                  "four-path-states.png")]


def _rho_sweep(out: Path, seeds: int) -> list[Claim]:
    sc = load_scenario("rho-sweep")
    cm, p = sc.compiled, sc.params
    pf = [particle_filter(cm, p.with_(seed=1000 + s)) for s in range(seeds)]
    floor = [tv_distance(pf[s].distribution, particle_filter(cm, p.with_(seed=2000 + s))
                         .distribution)[1:].mean() for s in range(seeds)]
    tv = {rho: [tv_distance(h.policy_distribution(), pf[s].distribution)[1:].mean()
                for s, h in enumerate(_runs(sc, seeds, rho=rho))] for rho in (0.1, 1.0, 10.0)}
    plot_rho_comparison(cm, {rho: simulate(cm, p.with_(rho=rho)) for rho in (0.1, 1.0, 10.0)},
                        pf[0], bayes_limit(cm, p), out / "rho-sweep.png")
    f = float(np.median(floor))
    med, lo, hi = median_range(tv[10.0])
    others = ", ".join(f"rho {r:g}: {np.median(v):.4f}" for r, v in tv.items() if r != 10.0)
    return [Claim("rho-sweep", "rho = 10 is nearly identical to the particle filter",
                  "mean TV distance to the particle filter over 15 loops", med, lo, hi,
                  med < 3 * f, f"two independent filters differ by {f:.4f} (sampling error); "
                  f"{others}", "rho-sweep.png")]


def _circulatory(out: Path, seeds: int) -> list[Claim]:
    sc = load_scenario("circulatory")
    runs = _runs(sc, seeds)
    plot_density(runs[0], [0, 3, 8, 26], out / "circulatory-density.png")
    good = target_policies(sc.compiled, [13])
    loops = [convergence_loop(h.policy_counts(), good) or 99 for h in runs]
    med, lo, hi = median_range(loops)
    note = ("faster than the paper: only field 2 (node 12) decides whether a walk passes node "
            "13, and every field 1 value is correct; the paper may count convergence of the "
            "whole 5-bit policy, which under the cell's rule field 1 never needs"
            ) if med < 20 else ""
    return [Claim("circulatory", "all cells not lost converge to the correct policy by about "
                  "the twenty-sixth iteration", "first loop with every alive cell on a policy "
                  "through node 13", med, lo, hi, med <= 26, note, "circulatory-density.png")]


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
                  "multiple-targets-density.png")]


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
                  "p_flip 0.005 explores, p_decay 0.5 forgets", "moving-target-density.png")]


EXPERIMENTS: dict[str, Callable[[Path, int], list[Claim]]] = {
    "two-path": _two_path, "four-path": _four_path, "rho-sweep": _rho_sweep,
    "circulatory": _circulatory, "multiple-targets": _multiple, "moving-target": _moving,
}


def run_paper(out: Path, seeds: int = 5, progress: Callable[[int], None] | None = None
              ) -> list[Claim]:
    """Run all six experiments into folder ``out``; writes claims.md and claims.json."""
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
             "yes" if c.holds else "no", c.note) for c in claims]
    table = format_table(("experiment", "claim", "measured", "median (range)", "holds", "note"),
                         rows, md, "lllrll")
    head = f"The paper's claims, measured by cellsynth ({seeds} seeds)"
    return f"{'# ' * md}{head}\n\n{table}\n"
