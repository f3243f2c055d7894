"""The bench's transit section: ``simulate`` under transit physics side by side with the
loop model on the same maze, one thread, in one run, so that a step's cost is read
against a loop's."""

from __future__ import annotations

import time
from typing import Any

from cellsynth.compiler import CompiledMaze
from cellsynth.sim.engine import Execution, GateBackend, Params, simulate
from cellsynth.sim.engine._internal import record_every

__all__ = ["transit_rates", "transit_lines", "TARGET_TRANSIT_RATE"]

#: What the section is read against (issue: transit; printed, not asserted): gate-level
#: cell-steps per second at a million cells on circulatory, one thread.
TARGET_TRANSIT_RATE = 1e7

#: Runs of each physics a figure is the best of, taken in turn.
RUNS = 3


def transit_rates(compiled: CompiledMaze, cells: int = 1_000_000,
                  records: int = 3) -> dict[str, Any]:
    """The gate backend's cell-steps per second under transit (``records`` records of
    the maze's shortest loop in steps) and its cell-loops per second under the loop model
    (as many loops), default parameters otherwise, one thread, the best of :data:`RUNS`
    runs taken in turn."""
    one = Execution(threads=1)
    loop = Params(cells=cells, loops=records)
    transit = loop.with_(physics="transit")
    steps = records * record_every(compiled, transit)
    for p in (loop, transit):                  # untimed: the netlist and the kernels
        simulate(compiled, p.with_(cells=min(cells, 1000), loops=1), GateBackend,
                 execution=one)
    best = {"loop": 0.0, "transit": 0.0}
    for _ in range(RUNS):
        for name, p, work in (("loop", loop, cells * records), ("transit", transit,
                                                                cells * steps)):
            start = time.perf_counter()
            simulate(compiled, p, GateBackend, execution=one)
            best[name] = max(best[name], work / (time.perf_counter() - start))
    return {"maze": compiled.maze.name, "cells": cells, "records": records,
            "steps_per_record": steps // records, "loop": best["loop"],
            "transit": best["transit"]}


def transit_lines(row: dict[str, Any] | None) -> list[str]:
    """The section's lines: both rates, what a record costs against a loop, the target."""
    if not row:
        return []
    per_record = row["loop"] / (row["transit"] / row["steps_per_record"])
    return ["", f"Transit on {row['maze']}, gate, {row['cells']:,} cells, one thread, "
            f"{row['records']} records of {row['steps_per_record']} steps (the best of "
            f"{RUNS} runs, the two physics in turn): {row['transit']:.3g} cell-steps/s; "
            f"the loop model in the same run {row['loop']:.3g} cell-loops/s, so a record "
            f"costs {per_record:.1f} loops. Target (issue: transit): >= "
            f"{TARGET_TRANSIT_RATE:.0e} cell-steps/s; measured "
            f"{row['transit'] / TARGET_TRANSIT_RATE:.0%} of it."]
