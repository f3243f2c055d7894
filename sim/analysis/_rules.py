"""``cellsynth rules``: the encounter rules in hardware and along the ρ axis against the filter.

For every maze and credit rule, R runs of the particle filter at M particles are the
reference. For every encounter rule (:data:`~cellsynth.compiler.RULES`), scheduler and
ρ, R runs of the ensemble are tested against them with :func:`~._twosample.two_sample`
over the fields that carry information (neutral ones drift in every finite ensemble,
docs/ensemble.md). Each point reports:

- **means**: agree or differ (the max-statistic p, the largest |z| and where);
- **spreads**: the Brown–Forsythe verdict, and the loop-1 ratio of run-to-run standard
  deviations, ensemble over filter (the median over the (field, code) shares after the
  first communication, where the filter varies: later loops converge and carry little
  spread; above 1 the ensemble is noisier than the filter, below 1 quieter);
- **lock-in**: the share of runs that end with at least :data:`LOCK_SHARE` of their
  alive cells on one code of an informative field, a code other than the one most of
  the filter's particles hold at the end. The filter's own share is the baseline.

Every rule's cell is also generated in Amaranth, synthesized and proved
(:func:`~cellsynth.hdl.build_cell`): flip-flops, gates and transistors. The ensembles
run on any backend (model, gate and rtl give the same history for a seed, for every
rule; the tests check it), so the study's numbers are the gate-level ensemble's.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cellsynth.compiler import (
    SCHEMA_VERSION,
    STUDIED_RULES,
    CompiledMaze,
    check_format,
    compile_maze,
    format_table,
    load_maze,
    vascular_tree,
)
from cellsynth.hdl import build_cell
from cellsynth.sim.engine import Params, check_runs, simulator

from ._figures import save_figure, subplots
from ._filter import particle_filter
from ._metrics import neutral_fields
from ._twosample import TwoSample, finite, shares_of, two_sample

__all__ = ["AxisPoint", "RuleStudy", "RULE_MAZES", "LOCK_SHARE", "rule_hardware", "rho_axis",
           "rules_report", "plot_rho_axis"]

#: A run is locked in when this share of its alive cells holds one wrong code of a field.
LOCK_SHARE = 0.95

#: The mazes of the study by name: the paper's three and a binary vascular tree, each with
#: its targets.
RULE_MAZES: dict[str, Callable[[], CompiledMaze]] = {
    "two-path": lambda: compile_maze(load_maze("two-path")),
    "four-path": lambda: compile_maze(load_maze("four-path")),
    "circulatory": lambda: compile_maze(load_maze("circulatory")),
    "vascular-3": lambda: compile_maze(vascular_tree(3, targets=("C010",), name="vascular-3")),
}


@dataclass(frozen=True)
class AxisPoint:
    """One (rule, scheduler, ρ) of a study: the test against the filter and lock-in."""

    rule: str
    scheduler: str
    rho: float
    test: TwoSample
    sd_ratio: float
    lock_in: float

    def as_json(self) -> dict[str, Any]:
        return {"rule": self.rule, "scheduler": self.scheduler, "rho": self.rho,
                **self.test.as_json(), "loop1_sd_ratio": finite(self.sd_ratio),
                "lock_in": self.lock_in}


@dataclass(frozen=True)
class RuleStudy:
    """One maze under one credit rule: every point, the filter's calibration row and
    lock-in, and each rule's hardware."""

    maze: str
    credit: str
    params: Params
    runs: int
    neutral: tuple[int, ...]
    calibration: TwoSample
    filter_lock_in: float
    points: tuple[AxisPoint, ...]
    hardware: dict[str, dict[str, Any]]

    def as_json(self) -> dict[str, Any]:
        return {"maze": self.maze, "credit": self.credit, "runs": self.runs,
                "params": self.params.as_dict(), "neutral_fields": list(self.neutral),
                "calibration": self.calibration.as_json(),
                "filter_lock_in": self.filter_lock_in, "hardware": self.hardware,
                "points": [p.as_json() for p in self.points]}


def rule_hardware(compiled: CompiledMaze, rules: Sequence[str] = STUDIED_RULES
                  ) -> dict[str, dict[str, Any]]:
    """Each rule's cell synthesized and proved: B, flip-flops, gates, transistors.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> hw = rule_hardware(compile_maze(load_maze("circulatory")), ("paper", "whole"))
    >>> hw["paper"]["flip_flops"], hw["whole"]["flip_flops"], hw["whole"]["equivalence"]
    (7, 6, 'proved')
    """
    out = {}
    for rule in rules:
        cell = compiled.with_rule(rule)
        stats = build_cell(cell, cmos=False).report()
        out[rule] = {"B": cell.B, **{k: stats[k] for k in ("flip_flops", "gate_count",
                                                             "transistors", "equivalence")}}
    return out


def _informative(compiled: CompiledMaze, neutral: tuple[int, ...]) -> list[int]:
    return [k for k in range(compiled.I) if k not in neutral]


def _locked(last: np.ndarray, majority: np.ndarray) -> float:
    """Share of runs (rows of ``last``: (R, fields, V) shares at the end) with one field
    held by at least LOCK_SHARE of the cells on a code other than the filter's."""
    top, code = last.max(axis=2), last.argmax(axis=2)
    return float(((top >= LOCK_SHARE) & (code != majority[None, :])).any(axis=1).mean())


def _loop1_ratio(a: np.ndarray, b: np.ndarray) -> float:
    """Median over loop-1 cells where ``b`` varies of sd(a) / sd(b) (runs along axis 0,
    shares (R, T, fields, V))."""
    sa, sb = a[:, 0].std(axis=0, ddof=1), b[:, 0].std(axis=0, ddof=1)
    varies = sb > 0
    return float(np.median(sa[varies] / sb[varies])) if varies.any() else float("nan")


def rho_axis(compiled: CompiledMaze, params: Params, rhos: Sequence[float], runs: int, *,
             rules: Sequence[str] = STUDIED_RULES, schedulers: Sequence[str] = ("matching",),
             backend: str = "model", hardware: bool = True,
             progress: Callable[[int], None] | None = None) -> RuleStudy:
    """The study for one maze under ``params.credit`` (see the module docstring); ensemble
    seeds are params.seed + 0..runs−1, the filter's + 1000.., the calibration's + 2000..."""
    check_runs(compiled, params.with_(rho=max(rhos, default=params.rho)), backend,
               runs * (len(rules) * len(schedulers) * len(rhos) + 2), "This rule study",
               "--runs, rho values, rules or schedulers")
    neutral = neutral_fields(compiled, params)
    keep = _informative(compiled, neutral)
    filters = [particle_filter(compiled, params.with_(seed=params.seed + 1000 + s)).fields
               for s in range(runs)]
    others = [particle_filter(compiled, params.with_(seed=params.seed + 2000 + s)).fields
              for s in range(runs)]
    reference = np.stack([shares_of(f)[:, keep] for f in filters])
    majority = np.stack([f[-1] for f in filters])[:, keep].mean(axis=0).argmax(axis=1)
    calibration = two_sample(np.stack([shares_of(f)[:, keep] for f in others]), reference,
                             params.seed)
    points, done = [], 0
    for rule in rules:
        cell = compiled.with_rule(rule)
        for scheduler in schedulers:
            for rho in rhos:
                run = params.with_(rho=float(rho), scheduler=scheduler)
                histories = [simulator(backend)(cell, run.with_(seed=params.seed + s))
                             for s in range(runs)]
                shares = np.stack([shares_of(h.field_distribution())[:, keep]
                                   for h in histories])
                points.append(AxisPoint(rule, scheduler, float(rho),
                                        two_sample(shares, reference, params.seed),
                                        _loop1_ratio(shares, reference),
                                        _locked(shares[:, -1], majority)))
                done += 1
                if progress is not None:
                    progress(done)
    return RuleStudy(compiled.maze.name, params.credit, params, runs, neutral, calibration,
                     _locked(reference[:, -1], majority), tuple(points),
                     rule_hardware(compiled, rules) if hardware else {})


def _verdict(point: AxisPoint) -> str:
    t = point.test
    means = "=" if t.means_agree else "≠"
    spreads = "=" if t.spreads_agree else "≠"
    return (f"means {means} (p {t.mean_p:.3f}), spreads {spreads} ×{point.sd_ratio:.2f}, "
            f"lock {point.lock_in:.0%}")


def rules_report(studies: Sequence[RuleStudy], format: str = "text") -> str:
    """The rule comparison table (``rules.md`` is its Markdown form), or JSON."""
    if check_format(format) == "json":
        return json.dumps({"schema_version": SCHEMA_VERSION, "lock_share": LOCK_SHARE,
                           "studies": [s.as_json() for s in studies]}, indent=2)
    md = format == "markdown"
    rhos = sorted({p.rho for s in studies for p in s.points})
    head = ("maze", "credit", "rule", "scheduler", "B", "gates", "transistors",
            *(f"ρ = {r:g}" for r in rhos))
    rows = []
    for s, credit in _merged(studies):
        rows.append((s.maze, credit, "filter (calibration)", "", "", "", "",
                     *([f"means {'=' if s.calibration.means_agree else '≠'} "
                        f"(p {s.calibration.mean_p:.3f}), spreads "
                        f"{'=' if s.calibration.spreads_agree else '≠'}, "
                        f"lock {s.filter_lock_in:.0%}"] + [""] * (len(rhos) - 1))))
        for rule, scheduler in dict.fromkeys((p.rule, p.scheduler) for p in s.points):
            hw = s.hardware.get(rule, {})
            by_rho = {p.rho: p for p in s.points if (p.rule, p.scheduler) == (rule, scheduler)}
            rows.append((s.maze, credit, rule, scheduler, str(hw.get("B", "")),
                         str(hw.get("gate_count", "")), str(hw.get("transistors", "")),
                         *(_verdict(by_rho[r]) if r in by_rho else "" for r in rhos)))
    first = studies[0] if studies else None
    runs = f"{first.runs} runs a side, M = {first.params.cells}, {first.params.loops} loops" \
        if first else "no runs"
    table = format_table(head, rows, md, "lllllrr" + "l" * len(rhos))
    note = (f"Means and spreads: the two-sample test against the particle filter (level 0.05, "
            f"corrected over loops, fields and codes); ×: the run-to-run SD ratio after loop 1, "
            f"ensemble over filter; lock: runs ending with ≥ {LOCK_SHARE:.0%} of cells on one "
            f"wrong code.")
    buys = "\n".join(f"- {line}" for line in _what_it_buys(studies))
    return (f"{'# ' * md}Encounter rules against the particle filter ({runs})\n\n{table}\n\n"
            f"{note}\n\nWhat a designer buys with each rule (these studies, at the largest "
            f"ρ):\n\n{buys}\n")


def _what_it_buys(studies: Sequence[RuleStudy]) -> list[str]:
    """One line per rule: its cost against ``paper`` and how it fares at the largest ρ."""
    lines = []
    rules = list(dict.fromkeys(p.rule for s in studies for p in s.points))
    for rule in rules:
        cost = []
        for s in {s.maze: s for s in studies}.values():        # one cell per maze
            hw, base = s.hardware.get(rule), s.hardware.get("paper")
            if hw and base and rule != "paper":
                cost.append(f"{s.maze} {hw['transistors'] - base['transistors']:+d} "
                            f"({hw['flip_flops'] - base['flip_flops']:+d} flip-flops)")
        top = [max((p for p in s.points if p.rule == rule), key=lambda p: p.rho)
               for s, _ in _merged(studies) if any(p.rule == rule for p in s.points)]
        if not top:
            continue
        means = sum(p.test.means_agree for p in top)
        spreads = sum(p.test.spreads_agree for p in top)
        ratios = [p.sd_ratio for p in top]
        head = f"`{rule}`" + (" (the default)" if rule == "paper" else "")
        price = f"transistors against paper: {', '.join(cost)}; " if cost else ""
        lines.append(f"{head}: {price}at ρ = {top[0].rho:g} means agree in {means} of "
                     f"{len(top)}, spreads in {spreads} of {len(top)}, loop-1 SD ratio "
                     f"{min(ratios):.2f}–{max(ratios):.2f}, lock-in up to "
                     f"{max(p.lock_in for p in top):.0%}.")
    return lines


def _merged(studies: Sequence[RuleStudy]) -> list[tuple[RuleStudy, str]]:
    """The studies to show, each with its credit label: where both credit rules gave the
    same results on a maze (they credit the same decisions there), one row set for both."""
    def outcome(s: RuleStudy) -> Any:
        return ([p.as_json() for p in s.points], s.calibration.as_json(), s.filter_lock_in)
    shown: list[tuple[RuleStudy, str]] = []
    for s in studies:
        twin = next((j for j, (t, _) in enumerate(shown)
                     if t.maze == s.maze and outcome(t) == outcome(s)), None)
        if twin is None:
            shown.append((s, s.credit))
        else:
            shown[twin] = (shown[twin][0], f"{shown[twin][1]} = {s.credit}")
    return shown


def plot_rho_axis(studies: Sequence[RuleStudy], path: Path) -> Path:
    """One row per study: largest mean |z|, loop-1 SD ratio and lock-in against ρ, a line
    per (rule, scheduler); the dotted line is the filter's calibration value."""
    fig, axes = subplots(len(studies), 3, figsize=(12, 2.9 * len(studies)), squeeze=False)
    for row, s in zip(axes, studies):
        for rule, scheduler in dict.fromkeys((p.rule, p.scheduler) for p in s.points):
            pts = sorted((p for p in s.points if (p.rule, p.scheduler) == (rule, scheduler)),
                         key=lambda p: p.rho)
            x = [p.rho for p in pts]
            style = "-" if scheduler == "matching" else "--"
            label = f"{rule}, {scheduler}"
            row[0].plot(x, [p.test.mean_z for p in pts], style, marker="o", label=label)
            row[1].plot(x, [p.sd_ratio for p in pts], style, marker="o", label=label)
            row[2].plot(x, [p.lock_in for p in pts], style, marker="o", label=label)
        row[0].axhline(s.calibration.mean_z, color="grey", linestyle=":")
        row[1].axhline(1.0, color="grey", linestyle=":")
        row[2].axhline(s.filter_lock_in, color="grey", linestyle=":")
        # Log axes where every value can be drawn on one (ρ = 0, or an SD ratio of 0 or
        # undefined with a single cell, stays on a linear axis).
        log_x = all(p.rho > 0 for p in s.points)
        values = ([p.test.mean_z for p in s.points], [p.sd_ratio for p in s.points],
                  [p.lock_in for p in s.points])
        for ax, label, ys in zip(row, ("largest |z| of a mean", "SD ratio after loop 1",
                                       "runs locked in"), values):
            if log_x and np.isfinite(ys).any():
                ax.set_xscale("log")
            ax.set_xlabel("ρ")
            ax.set_ylabel(label)
        if all(np.isfinite(p.sd_ratio) and p.sd_ratio > 0 for p in s.points):
            row[1].set_yscale("log")
        row[2].set_ylim(-0.02, 1.02)
        row[0].set_title(f"{s.maze}, credit {s.credit}", fontsize="medium", loc="left")
    axes[0, 0].legend(fontsize="small")
    return save_figure(fig, path)
