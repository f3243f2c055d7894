"""``cellsynth chain``: the whole mission on one maze, from graph to gate-level ensemble.

1. compile the cell: Amaranth → Yosys gates, proved equivalent (``cell/``);
2. read back the written ``netlist.json`` and run the gate-level ensemble;
   cross-check it bit for bit against the behavioural model;
3. compare the gate-level ensemble with the particle filter and the Bayes
   limit for ρ = 0.1, 1, 10 (under transit physics, for p_meet = 0.1, 0.5, 1, read at
   mean loops);
4. write figures and ``report.md`` saying what was measured.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cellsynth.compiler import SCHEMA_VERSION, CompiledMaze, budget_report, check_format
from cellsynth.hdl import compile_cell, write_artifacts
from cellsynth.sim.engine import Params, gate_backend, simulate

from ._compare import Comparison, compare, comparison_report, save_comparison_plot
from ._density import plot_density
from ._figures import plot_state_counts

__all__ = ["run_chain", "chain_report"]


def run_chain(compiled: CompiledMaze, out: Path, *, params: Params, seeds: int = 5,
              progress: Callable[[int], None] | None = None
              ) -> tuple[dict[str, str], dict[str, Any]]:
    """Run the chain into folder ``out``; returns the report as text and as Markdown (by
    format name), and its JSON."""
    step = progress or (lambda done: None)
    synthesis, cell_report = compile_cell(compiled)
    write_artifacts(compiled, synthesis, cell_report, out / "cell")
    step(1)
    gate = gate_backend(out / "cell" / "netlist.json")
    history = simulate(compiled, params, gate)
    agrees = history.same(simulate(compiled, params))
    plot_state_counts(history, out / "states.png")
    shown = sorted({t for t in (0, 2, 5, params.loops) if t <= params.loops})
    plot_density(history, shown, out / "density.png")
    step(2)
    comparison = compare(compiled, params, gate, AXIS[params.physics], seeds)
    save_comparison_plot(comparison, out / "rho.png")
    step(3)
    data = {"schema_version": SCHEMA_VERSION, "maze": compiled.maze.name, "B": compiled.B,
            "cell": {
                k: cell_report[k] for k in ("flip_flops", "gate_count", "logic_depth",
                                            "transistors", "equivalence")},
            "gate_equals_model": agrees, "comparison": comparison.as_json()}
    reports = {fmt: chain_report(compiled, cell_report, agrees, comparison, fmt)
               for fmt in ("text", "markdown")}
    (out / "report.md").write_text(reports["markdown"])
    (out / "report.json").write_text(json.dumps(data, indent=2) + "\n")
    step(4)
    return reports, data


#: The values the comparison runs at, by physics: ρ, or p_meet under transit.
AXIS = {"loop": (0.1, 1.0, 10.0), "transit": (0.1, 0.5, 1.0)}

#: What a transit comparison is expected to show, whatever the rule.
EXPECTED_TRANSIT = (
    "What to expect: the paper's claim is about its loop model, where cells meet only at "
    "start after a whole loop. Under transit physics they meet at every node they share, "
    "half way round, before the loop's detections are in, so nothing says the ensemble "
    "approaches the filter; the comparison, read at mean loops, measures how far it is "
    "(docs/transit.md).")

#: What the comparison is expected to show for each encounter rule (docs/studies.md,
#: "Encounter rules"), said before its verdicts so that a DIFFER reads as a finding.
EXPECTED = {
    "paper": "What to expect: under the paper's rule, which this cell has, successful cells "
             "copy each other pair by pair, a drift the filter does not have, so the "
             "ensemble's run-to-run spread grows with rho: the spreads are expected to "
             "differ from the filter's from rho = 10 on, and the means often do at rho = 0.1 "
             "and 1, where too few cells meet. That is a finding about the rule, not a "
             "fault of the cell; the keep rule (--rule keep) approaches the filter as rho "
             "grows (docs/studies.md, \"Encounter rules\").",
    "keep": "What to expect: under the keep rule successful cells never listen, so the "
            "ensemble approaches the filter as rho grows: from rho = 10 on its spreads are "
            "expected to agree with the filter's, and its means from rho = 100 on "
            "(docs/studies.md, \"Encounter rules\").",
    "whole": "What to expect: under the whole rule one success bit cannot tell which "
             "decision a detection was about, so on a maze of more than one intersection "
             "the means are expected to differ from the filter's at every rho "
             "(docs/studies.md, \"Encounter rules\").",
}
EXPECTED["teach"] = EXPECTED["whole"].replace("the whole rule", "the teach rule")


def chain_report(compiled: CompiledMaze, cell: dict[str, Any], agrees: bool,
                 comparison: Comparison, format: str = "markdown") -> str:
    """The chain's report (``report.md`` is its Markdown form)."""
    md = check_format(format) == "markdown"
    verdict = "identical" if agrees else "DIFFERENT (a bug: please report it)"
    h1, h2 = ("# ", "## ") if md else ("", "")
    strong = "**" if md else ""
    return "\n".join([
        f"{h1}cellsynth: the {compiled.maze.name} maze, from graph to gate-level ensemble", "",
        f"{h2}1. The bit budget", "", budget_report(compiled, format).split("\n", 2)[2], "",
        f"{h2}2. The cell in gates", "",
        f"{cell['flip_flops']} flip-flops (B = {compiled.B}), {cell['gate_count']} gates, "
        f"logic depth {cell['logic_depth']}, about {cell['transistors']} transistors. "
        f"Gate netlist equivalent to the Amaranth RTL: {strong}{cell['equivalence']}{strong}. "
        f"Files in `cell/`.", "",
        f"{h2}3. The gate-level ensemble", "",
        f"Histories of the gate-level ensemble and the behavioural model for the same seed: "
        f"{strong}{verdict}{strong}. Figures: `states.png` (cells per state), `density.png` "
        f"(where the cells walk).", "",
        f"{h2}4. Against the particle filter", "",
        EXPECTED_TRANSIT if comparison.params.transit else EXPECTED.get(compiled.rule, ""),
        "",
        comparison_report(comparison, format).split("\n", 2)[2], "",
        "Figure: `rho.png`, field by field (the fields that carry information): each code's "
        "share per loop, the ensemble's mean over seeds with ± one run-to-run SD beside the "
        "filter's (dashed, dotted ± SD), the two-sample verdict in each panel's title; a "
        "maze with a neutral field gets a last row with its drift (homozygosity).", ""])
