"""How long a large maze takes to budget: 2 000 nodes, 300 intersections.

Run: ``python benchmarks/budget_large.py``. Prints the time to load (parse and
validate the JSON file), compile (intersections, counting DP, walk listing) and report, for
an acyclic maze (pure dynamic programming) and one with 20 inner cycles
(enumeration inside the cyclic components). Target: under 2 s each on the
project's 2-core machine. Printed, never asserted: timings belong here, not in
the test suite.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from cellsynth.compiler import budget_report, compile_maze, dump_maze_json, load_maze, random_maze


def best_of(repeats: int, action):
    best, result = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = action()
        best = min(best, time.perf_counter() - t0)
    return best, result


def main() -> None:
    print(f"{'maze':<34} {'load':>8} {'compile':>8} {'report':>8} {'total':>8}  loops")
    folder = Path(tempfile.mkdtemp())
    for cycles in (0, 20):
        path = folder / f"large-{cycles}.json"
        path.write_text(dump_maze_json(random_maze(2000, 300, seed=0, inner_cycles=cycles)))
        t_build, maze = best_of(3, lambda: load_maze(path))
        t_compile, cm = best_of(3, lambda: compile_maze(maze))
        t_report, _ = best_of(3, lambda: budget_report(cm, "json"))
        total = t_build + t_compile + t_report
        name = f"2000 nodes, 300 intersections, {cycles} cycles"
        print(f"{name:<34} {t_build:8.3f} {t_compile:8.3f} {t_report:8.3f} {total:8.3f}  "
              f"{float(cm.counts.loops):.3e} ({cm.counts.method})")
    print("target: total under 2 s")


if __name__ == "__main__":
    main()
