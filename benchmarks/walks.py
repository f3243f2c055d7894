"""Cell-loops per second of ``simulate`` on mazes whose cells walk node by node.

Run: ``python benchmarks/walks.py [--cells 1000000]``. Prints a Markdown table:

- the bundled ``vascular`` maze (29 intersections, B = 59) and docs/performance.md's two generated
  trees (40 intersections, B = 93; 304, B = 720), the model and the gate backend, one
  thread and two, at 10^4 cells and at ``--cells``;
- side by side on circulatory, whose walks are small enough to tabulate, the same run
  walked node by node against the tables, and on the two smaller trees, whose walks the
  compiler lists, node by node against by path (``walks``: the history is the same), so
  each ratio is measured in one run.

Each figure is the best of three runs of 10 loops (the default parameters otherwise), after
a warm run that compiles the kernels. Printed, never asserted.
"""

from __future__ import annotations

import argparse
import time

import numba

from cellsynth.compiler import compile_maze, load_maze, vascular_tree
from cellsynth.sim import GateBackend, ModelBackend, Params, simulate

LOOPS, RUNS = 10, 3


def rate(cm, backend, cells: int, threads: int, walks: str = "auto") -> float:
    """Best cell-loops per second of ``RUNS`` runs."""
    numba.set_num_threads(threads)
    params = Params(cells=cells, loops=LOOPS)
    simulate(cm, params.with_(loops=1), backend, walks=walks)            # warm
    best = float("inf")
    for _ in range(RUNS):
        t0 = time.perf_counter()
        simulate(cm, params, backend, walks=walks)
        best = min(best, time.perf_counter() - t0)
    return cells * LOOPS / best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=10**6)
    args = parser.parse_args()
    mazes = {
        "vascular": compile_maze(load_maze("vascular")),
        "vascular-40": compile_maze(vascular_tree(4, (3, 3, 3, 2), targets=("C1201",))),
        "vascular-300": compile_maze(vascular_tree(5, (3, 4, 4, 5, 2), targets=("C21341",))),
    }
    top = numba.get_num_threads()
    print("| maze | I | B | cells | threads | model | gate |")
    print("| --- | --: | --: | --: | --: | --: | --: |")
    for name, cm in mazes.items():
        for cells in (10**4, args.cells):
            # The largest tree at the full size: its B = 720 bits a cell take minutes.
            if name == "vascular-300" and cells > 10**5:
                continue
            for threads in sorted({1, min(2, top)}):
                model, gate = (rate(cm, b, cells, threads) for b in (ModelBackend, GateBackend))
                print(f"| {name} | {cm.I} | {cm.B} | {cells:,} | {threads} | {model:.3g} | "
                      f"{gate:.3g} |")
    numba.set_num_threads(1)
    print()
    cm = compile_maze(load_maze("circulatory"))
    for backend in (ModelBackend, GateBackend):
        nodes, tables = (rate(cm, backend, args.cells, 1, walks) for walks in ("nodes", "tables"))
        print(f"circulatory, {args.cells:,} cells, one thread, {backend.name}: walked node by "
              f"node {nodes:.3g} cell-loops/s, by tables {tables:.3g} (x{tables / nodes:.2f})")
    for name in ("vascular", "vascular-40"):
        cm = mazes[name]
        for backend in (ModelBackend, GateBackend):
            nodes, paths = (rate(cm, backend, args.cells, 1, walks) for walks in ("nodes", "paths"))
            print(f"{name}, {args.cells:,} cells, one thread, {backend.name}: walked node by "
                  f"node {nodes:.3g} cell-loops/s, by path {paths:.3g} (x{paths / nodes:.2f})")
    numba.set_num_threads(top)


if __name__ == "__main__":
    main()
