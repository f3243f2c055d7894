"""The bench's large mazes: ``simulate`` on vascular trees of growing size side by side with
circulatory, one thread, in one run, so that their rates are read against each other."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from cellsynth.compiler import CompiledMaze, compile_maze, format_table, load_maze, vascular_tree
from cellsynth.sim.engine import Execution, GateBackend, ModelBackend, Params, simulate
from cellsynth.sim.engine._internal import measured_peak

__all__ = ["LARGE_MAZES", "large_mazes", "large_lines", "TARGET_LARGE_RATE",
           "TARGET_LARGE_SHARE"]

#: The mazes measured, by name: the bundled ones and two generated vascular trees (40 and
#: 304 intersections, ``cellsynth maze vascular 4 --branching 3,3,3,2 --targets C1201`` and
#: ``… 5 --branching 3,4,4,5,2 --targets C21341``).
LARGE_MAZES = {
    "circulatory": lambda: load_maze("circulatory"),
    "vascular": lambda: load_maze("vascular"),
    "vascular-40": lambda: vascular_tree(4, (3, 3, 3, 2), targets=("C1201",)),
    "vascular-300": lambda: vascular_tree(5, (3, 4, 4, 5, 2), targets=("C21341",)),
}

#: What the section is read against (issue: the engine; printed, not asserted): the
#: 300-intersection tree's gate rate, and its share of circulatory's.
TARGET_LARGE_RATE = 4e6
TARGET_LARGE_SHARE = 1 / 20

#: Runs of each (maze, backend) a figure is the best of, taken in turn.
RUNS = 3


def large_mazes(cells: int = 100_000, loops: int = 10, runs: int = RUNS,
                mazes: Sequence[str] = tuple(LARGE_MAZES)) -> list[dict[str, Any]]:
    """Per maze of :data:`LARGE_MAZES` named in ``mazes``: B, intersections, the cell-loops
    per second of ``simulate`` (default parameters but cells and loops, one thread) with
    the model and the gate backend, the best of ``runs`` runs taken maze by maze and
    backend by backend in turn, and the peak memory a run adds per cell (a fresh
    interpreter, two loops)."""
    compiled = {name: compile_maze(LARGE_MAZES[name]()) for name in mazes}
    params = Params(cells=cells, loops=loops)
    one = Execution(threads=1)
    for cm in compiled.values():          # untimed: the netlist, the kernels, the caches
        for backend in (ModelBackend, GateBackend):
            simulate(cm, params.with_(cells=min(cells, 1000), loops=1), backend,
                     execution=one)
    best = {(name, b): 0.0 for name in compiled for b in ("model", "gate")}
    for _ in range(runs):
        for name, cm in compiled.items():
            for label, backend in (("model", ModelBackend), ("gate", GateBackend)):
                start = time.perf_counter()
                simulate(cm, params, backend, execution=one)
                rate = cells * loops / (time.perf_counter() - start)
                best[name, label] = max(best[name, label], rate)
    return [_row(name, cm, params, best) for name, cm in compiled.items()]


def _row(name: str, cm: CompiledMaze, params: Params,
         best: dict[tuple[str, str], float]) -> dict[str, Any]:
    peak = {label: measured_peak(cm, params.with_(loops=2), label) / params.cells
            for label in ("model", "gate")}
    return {"maze": name, "B": cm.B, "intersections": cm.I, "cells": params.cells,
            "loops": params.loops, "model": best[name, "model"], "gate": best[name, "gate"],
            "model_bytes_per_cell": peak["model"], "gate_bytes_per_cell": peak["gate"]}


def large_lines(rows: list[dict[str, Any]], md: bool) -> list[str]:
    """The section's table and its reading against the targets."""
    if not rows:
        return []
    base = next((r for r in rows if r["maze"] == "circulatory"), rows[0])
    table = format_table(
        ("maze", "B", "intersections", "model", "gate", "gate/model", "of circulatory",
         "model B/cell", "gate B/cell"),
        [(r["maze"], str(r["B"]), str(r["intersections"]), f"{r['model']:,.0f}",
          f"{r['gate']:,.0f}", f"{r['gate'] / r['model']:.2f}",
          f"1/{base['gate'] / r['gate']:,.0f}" if r["gate"] < base["gate"] else "1",
          f"{r['model_bytes_per_cell']:,.0f}", f"{r['gate_bytes_per_cell']:,.0f}")
         for r in rows], md)
    large = max(rows, key=lambda r: r["B"])
    share = large["gate"] / base["gate"]
    return ["", f"Large mazes: cell-loops per second of `simulate` at {base['cells']:,} cells "
            f"x {base['loops']} loops, one thread (default parameters; the best of {RUNS} "
            f"runs, the mazes and backends in turn), peak memory a run adds per cell:",
            "",
            table, "",
            f"Targets (issue: the engine): {large['maze']} (B = {large['B']}) at >= "
            f"{TARGET_LARGE_RATE:.0e} gate cell-loops/s and >= 1/"
            f"{1 / TARGET_LARGE_SHARE:.0f} of circulatory's rate in the same run, gate >= "
            f"model on every maze. Measured: {large['gate']:.2e} "
            f"({large['gate'] / TARGET_LARGE_RATE:.0%} of the target), 1/{1 / share:.0f} of "
            f"circulatory's; gate >= model on {sum(r['gate'] >= r['model'] for r in rows)} "
            f"of {len(rows)} mazes."]
