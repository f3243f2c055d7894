"""What counting the switching activity costs a gate-level run (docs/cell.md, "Activity
and power").

Run: ``python benchmarks/activity.py [--cells 1000000] [--threads 1]``. Prints a Markdown
table: on circulatory and the bundled vascular maze, cell-loops per second of the gate
backend as ``simulate`` runs it by default, walked by path (as a counted run walks), and
with its activity counted; and the counted run's slowdown against each, all measured in
one run. Each figure is the best of three runs of 10 loops (the default parameters
otherwise), after a warm run that compiles the kernels. Printed, never asserted.
"""

from __future__ import annotations

import argparse
import timeit
from collections.abc import Callable

import numba

from cellsynth.compiler import compile_maze, load_maze
from cellsynth.sim import Activity, Params, gate_backend, simulate

LOOPS, RUNS = 10, 3


def best_seconds(run: Callable[[], object]) -> float:
    """The best wall time of ``RUNS`` calls of ``run``, after one warm call."""
    run()
    return min(timeit.repeat(run, number=1, repeat=RUNS))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=10**6)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    numba.set_num_threads(args.threads)
    params = Params(cells=args.cells, loops=LOOPS)
    print(f"{args.cells:,} cells x {LOOPS} loops, {args.threads} thread(s)\n")
    print("| maze | B | default | by path | counted | counted / default | counted / by path |")
    print("| --- | --: | --: | --: | --: | --: | --: |")
    for name in ("circulatory", "vascular"):
        cm = compile_maze(load_maze(name))
        times = {
            "default": best_seconds(lambda: simulate(cm, params, gate_backend())),
            "paths": best_seconds(lambda: simulate(cm, params, gate_backend(), walks="paths")),
            "counted": best_seconds(lambda: simulate(cm, params, gate_backend(),
                                                     activity=Activity())),
        }
        rates = {k: args.cells * LOOPS / t for k, t in times.items()}
        print(f"| {name} | {cm.B} | {rates['default']:.3g} | {rates['paths']:.3g} | "
              f"{rates['counted']:.3g} | {times['counted'] / times['default']:.2f}x | "
              f"{times['counted'] / times['paths']:.2f}x |")


if __name__ == "__main__":
    main()
