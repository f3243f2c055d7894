"""The first run on a machine: a line saying what is being prepared, and ``cellsynth warm``,
which prepares it ahead (Yosys' WebAssembly compiled for the machine, the engine's kernels
compiled and cached), one line per stage."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from cellsynth import compiler, hdl, sim

__all__ = ["add_warm", "notice_first_run"]

#: Commands that run the engine's kernels, and those that run Yosys whatever the backend.
_KERNELS = frozenset({"simulate", "compare", "chain", "faults", "sweep", "paper", "routes",
                      "rules", "bench"})
_YOSYS = frozenset({"compile", "chain", "rules", "faults", "bench", "compare"})


def _needs(args: argparse.Namespace) -> list[str]:
    """What the command would prepare on its first run here, in words."""
    command = getattr(args, "command", None)
    needs = []
    if command in _KERNELS and not sim.kernels_compiled():
        needs.append("compiling the simulation kernels (about a minute)")
    gate = getattr(args, "backend", None) in ("gate", "rtl")
    if (command in _YOSYS or command in _KERNELS and gate) and not hdl.yosys_prepared():
        needs.append("compiling Yosys for this machine (under a minute)")
    return needs


def notice_first_run(args: argparse.Namespace) -> None:
    """On a terminal, one line on standard error before a first run prepares anything."""
    if not sys.stderr.isatty():          # (asked first: what _needs asks loads the engine)
        return
    needs = _needs(args)
    if needs:
        print(f"cellsynth: first run here: {' and '.join(needs)}, once; `cellsynth warm` "
              f"prepares everything ahead", file=sys.stderr)


def add_warm(warm: argparse.ArgumentParser) -> None:
    warm.set_defaults(handler=run_warm, format="text", json=None)


# Small runs that take every kernel the bundled mazes and wide mazes use: words of up to 64
# bits and bit planes past them (a tree of B = 93), each per-cell backend, the count backend.
_RUNS = (("two-path", "model"), ("two-path", "gate"), ("two-path", "count"),
         ("circulatory", "model"), ("circulatory", "gate"), ("vascular", "model"),
         ("vascular", "gate"), ("tree-93", "model"), ("tree-93", "gate"))


def _maze(name: str):
    if name == "tree-93":
        return compiler.vascular_tree(4, (3, 3, 3, 2))
    return compiler.load_maze(name)


def run_warm(args: argparse.Namespace) -> tuple[str, dict[str, Any]]:
    """``cellsynth warm``: each stage timed, a line each on standard error as it ends."""
    stages: list[dict[str, Any]] = []

    def stage(name: str, work: Any) -> None:
        start = time.perf_counter()
        work()
        stages.append({"stage": name, "seconds": round(time.perf_counter() - start, 1)})
        print(f"cellsynth warm: {name}: {stages[-1]['seconds']} s", file=sys.stderr)

    stage("Yosys (the circulatory cell synthesized and proved)",
          lambda: hdl.compile_cell(compiler.compile_maze(compiler.load_maze("circulatory"))))
    for maze, backend in _RUNS:
        cells = 10**6 if backend == "count" else 300
        stage(f"kernels: {maze}, {backend}",
              lambda m=maze, b=backend, c=cells: sim.simulator(b)(
                  compiler.compile_maze(_maze(m)), sim.Params(cells=c, loops=2)))
    stage("kernels: circulatory, gate, activity counted",
          lambda: sim.simulate(compiler.compile_maze(compiler.load_maze("circulatory")),
                               sim.Params(cells=300, loops=2), sim.gate_backend(),
                               activity=sim.Activity()))
    total = sum(s["seconds"] for s in stages)
    return (f"Prepared in {total:.0f} s: Yosys and the simulation kernels are compiled for "
            f"this machine; later commands start at once.", {"stages": stages})
