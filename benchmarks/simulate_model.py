"""Cell-loops per second of the ``model`` backend beside a naive per-cell Python loop.

Run: ``python benchmarks/simulate_model.py``. Both backends run under the same
harness on the circulatory maze (defaults of docs/ensemble.md); the naive backend at a
small M (it is slow), the model at 10^4 and 10^6 cells. Target: at least 10
million cell-loops per second for the model on one core. Printed, never
asserted. Thread pools are pinned to one thread so that "one core" holds.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from cellsynth.compiler import compile_maze, load_maze  # noqa: E402
from cellsynth.sim import ModelBackend, Params, simulate  # noqa: E402

# The naive per-cell backend is the tests' independent reference of the cell's rule.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from naive_cell import NaiveBackend  # noqa: E402


def rate(cm, backend, cells: int, loops: int) -> float:
    params = Params(cells=cells, loops=loops)
    simulate(cm, params.with_(cells=min(cells, 1000), loops=2), backend)   # warm caches
    t0 = time.perf_counter()
    simulate(cm, params, backend)
    return cells * loops / (time.perf_counter() - t0)


def main() -> None:
    cm = compile_maze(load_maze("circulatory"))
    naive = rate(cm, NaiveBackend, 2_000, 10)
    rows = [("naive per-cell Python", 2_000, 10, naive)]
    for cells in (10_000, 1_000_000):
        rows.append(("model (numpy)", cells, 30, rate(cm, ModelBackend, cells, 30)))
    print(f"{'backend':<24} {'cells':>10} {'loops':>6} {'cell-loops/s':>14} {'x naive':>9}")
    for name, cells, loops, r in rows:
        print(f"{name:<24} {cells:>10} {loops:>6} {r:>14,.0f} {r / naive:>9.0f}")
    print("target: model at least 10,000,000 cell-loops/s on one core (circulatory)")


if __name__ == "__main__":
    main()
