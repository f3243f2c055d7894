"""End-to-end ``simulate`` of this checkout against another, side by side in one run.

Each figure is cell-loops per second of ``simulate`` (default parameters but cells and
loops, model and gate backends), the best of several runs; the two checkouts' runs
alternate, each in a fresh interpreter of its own environment with one numba thread
(``NUMBA_NUM_THREADS=1``), so that both meet the machine alike. Prints a Markdown table
and each ratio::

    python benchmarks/versus.py --baseline ../old-checkout [--python ../old/.venv/bin/python]
        [--maze circulatory] [--cells 10000,1000000] [--loops 30] [--runs 5]

The other checkout must be installed in its environment (``--python``, by default
``BASELINE/.venv/bin/python``).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

# One run: warm the kernels and the netlist on a small ensemble, then time the run asked.
_RUN = """
import sys, time
from cellsynth.compiler import compile_maze, load_maze
from cellsynth.sim import GateBackend, ModelBackend, Params, simulate
maze, cells, loops, backend = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
factory = {"model": ModelBackend, "gate": GateBackend}[backend]
cm = compile_maze(load_maze(maze))
simulate(cm, Params(cells=min(cells, 20000), loops=2), factory)
start = time.perf_counter()
simulate(cm, Params(cells=cells, loops=loops), factory)
print(cells * loops / (time.perf_counter() - start))
"""


def rate(python: str, maze: str, cells: int, loops: int, backend: str) -> float:
    """Cell-loops per second of one run in a fresh interpreter (``python``), one thread."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    done = subprocess.run([python, "-c", _RUN, maze, str(cells), str(loops), backend],
                          capture_output=True, text=True, env=env, check=False)
    if done.returncode != 0:
        raise SystemExit(f"{python}: the run failed:\n{done.stderr}")
    return float(done.stdout.split()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True, help="the other checkout")
    parser.add_argument("--python", default=None, help="its interpreter")
    parser.add_argument("--maze", default="circulatory")
    parser.add_argument("--cells", default="10000,1000000")
    parser.add_argument("--loops", type=int, default=30)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    other = args.python or str(args.baseline / ".venv" / "bin" / "python")
    pythons = {"this": sys.executable, "baseline": other}
    print("| cells | backend | this | baseline | this/baseline |\n| --: | --- | --: | --: | --: |")
    for cells in (int(c) for c in args.cells.split(",")):
        for backend in ("model", "gate"):
            best = dict.fromkeys(pythons, 0.0)
            for _ in range(args.runs):
                for name, python in pythons.items():
                    best[name] = max(best[name], rate(python, args.maze, cells, args.loops,
                                                      backend))
            print(f"| {cells:,} | {backend} | {best['this']:.3e} | {best['baseline']:.3e} | "
                  f"{best['this'] / best['baseline']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
