"""Manufacturing defects at gate level, and how the ensemble degrades with them.

:func:`random_defects` makes a chosen fraction of the cells defective, each
with one stuck-at fault (0 or 1, equally likely) on a net drawn uniformly from
the cell's own logic: every gate output and every flip-flop. Defects are fixed
at manufacture, so they are drawn once per run from their own stream
(``SeedSequence([seed, 7])``), never from the run's streams.

:func:`defect_sweep` runs the gate-level ensemble for each fraction over
several seeds and reports the share of alive cells on a policy through a
target of that loop at the last loop, and the first loop at which that share
reaches 90 %.
The ensemble "stops finding the target" at the first fraction whose median
final share is below one half.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from cellsynth.compiler import CompiledMaze, check_format, format_table
from cellsynth.hdl import Netlist
from cellsynth.sim.engine import Params, StuckAt, check_runs, gate_backend, simulate
from cellsynth.sim.engine._internal import TABLE_POLICIES, walk_tables

from ._metrics import median_range, on_target

__all__ = ["random_defects", "defect_sweep", "DefectRow", "defect_report"]


def random_defects(netlist: Netlist, cells: int, fraction: float, rng: np.random.Generator,
                   net: int | None = None, value: int | None = None) -> list[StuckAt]:
    """One stuck-at fault in each of about ``fraction`` × ``cells`` cells: on ``net`` and at
    ``value`` when given, else on a random net of the cell's logic and a random value."""
    candidates = np.array([g.output for g in netlist.gates] + [f.q for f in netlist.flops])
    defective = np.flatnonzero(rng.random(cells) < fraction)
    nets = candidates[rng.integers(0, len(candidates), len(defective))]
    values = rng.integers(0, 2, len(defective))
    if net is not None:
        nets = np.full(len(defective), net)
    if value is not None:
        values = np.full(len(defective), value)
    faults = []
    for net, value in sorted(set(zip(nets.tolist(), values.tolist()))):
        mask = np.zeros(cells, dtype=bool)
        mask[defective[(nets == net) & (values == value)]] = True
        faults.append(StuckAt(net, value, mask))
    return faults


@dataclass(frozen=True)
class DefectRow:
    """One defective fraction: final on-target share and 90 % loop, median (range)."""

    fraction: float
    share: tuple[float, float, float]
    loop90: tuple[float, float, float]


def defect_sweep(compiled: CompiledMaze, params: Params, netlist: Netlist,
                 fractions: Sequence[float], seeds: int, net: int | None = None,
                 value: int | None = None,
                 progress: Callable[[int, int], None] | None = None) -> list[DefectRow]:
    """The gate-level ensemble with growing fractions of defective cells (``progress``:
    called with (runs done, runs in all))."""
    check_runs(compiled, params, "gate", seeds * len(fractions), "This fault study",
               "--seeds or fractions")
    small = compiled.counts.total_policies <= TABLE_POLICIES
    tables = walk_tables(compiled, params.credit) if small else None   # built once
    rows: list[DefectRow] = []
    for fraction in fractions:
        shares, loops = [], []
        for s in range(seeds):
            p = params.with_(seed=params.seed + s)
            rng = np.random.default_rng(np.random.SeedSequence([p.seed, 7]))
            faults = random_defects(netlist, p.cells, fraction, rng, net, value)
            history = simulate(compiled, p, gate_backend(netlist, faults=faults), tables=tables)
            alive = history.alive
            share = np.divide(on_target(history, tables if small else None), alive,
                              out=np.zeros(len(alive)), where=alive > 0)
            shares.append(float(share[-1]))
            if progress is not None:
                progress(len(rows) * seeds + s + 1, len(fractions) * seeds)
            reached = np.flatnonzero(share >= 0.9)
            loops.append(float(reached[0]) if len(reached) else float("inf"))
        rows.append(DefectRow(fraction, median_range(shares), median_range(loops)))
    return rows


def defect_report(compiled: CompiledMaze, rows: list[DefectRow], seeds: int,
                  fault: str = "one random stuck-at fault each", format: str = "text") -> str:
    """The sweep as a table, and where the ensemble stops finding the target."""
    markdown = check_format(format) == "markdown"
    head = (f"Defective cells in maze {compiled.maze.name!r} ({fault}; {seeds} "
            f"seed{'s' * (seeds != 1)})")
    table = [("fraction", "on target at last loop", "range", "loop reaching 90%")]
    for r in rows:
        loop = "never" if r.loop90[0] == float("inf") else f"{r.loop90[0]:g}"
        table.append((f"{r.fraction:.2f}", f"{r.share[0]:.3f}",
                      f"{r.share[1]:.3f}-{r.share[2]:.3f}", loop))
    body = format_table(table[0], table[1:], markdown)
    if markdown:
        head = f"# {head}"
    return f"{head}\n\n{body}\n\n{_summary(rows)}"


def _summary(rows: list[DefectRow]) -> str:
    """What the table says, in its own terms: the first fraction whose median run never
    puts 90 % of its cells on the target, and the first where fewer than half end there."""
    short = [r for r in rows if r.loop90[0] == float("inf")]
    lost = [r for r in rows if r.share[0] < 0.5]
    if not short:
        return "At every fraction tried the median run puts 90% of its alive cells on the target."
    text = (f"From a defective fraction of {short[0].fraction:g} the median run never puts "
            f"90% of its alive cells on the target (it ends at {short[0].share[0]:.3f})")
    if lost:
        text += (f"; from {lost[0].fraction:g} fewer than half of them end on it "
                 f"({lost[0].share[0]:.3f})")
    return text + "."
