"""How long ``cellsynth compile`` takes: the circulatory cell and a 100-intersection maze.

Run: ``python benchmarks/compile_cells.py``. Yosys' first run in a fresh
environment compiles its WebAssembly (tens of seconds); that warm-up is done
and timed first, then each maze is compiled, synthesized and proved. Targets:
the circulatory maze in under 10 s warm; the 100-intersection maze compiles.
Printed, never asserted.
"""

from __future__ import annotations

import time

from cellsynth.compiler import compile_maze, load_maze, random_maze
from cellsynth.hdl import compile_cell, yosys_version


def timed(action):
    t0 = time.perf_counter()
    result = action()
    return time.perf_counter() - t0, result


def main() -> None:
    warm, version = timed(yosys_version)
    print(f"Yosys {version[0]}.{version[1]} found and warmed in {warm:.2f} s")
    cases = [("circulatory (B = 7), paper's encoding", load_maze("circulatory"), ("fields",)),
             ("circulatory, all three encodings", load_maze("circulatory"),
              ("fields", "packed", "one-hot")),
             ("random, 400 nodes, 100 intersections", random_maze(400, 100, seed=0),
              ("fields", "one-hot"))]
    print(f"{'maze':<40} {'seconds':>8} {'B':>5} {'flops':>6} {'gates':>6} {'depth':>6}  proof")
    for name, maze, encodings in cases:
        seconds, (synthesis, report) = timed(
            lambda: compile_cell(compile_maze(maze), encodings=encodings))
        print(f"{name:<40} {seconds:8.2f} {report['B']:5d} {report['flip_flops']:6d} "
              f"{report['gate_count']:6d} {report['logic_depth']:6d}  {report['equivalence']}")
    print("target: circulatory under 10 s warm; the 100-intersection maze compiles")


if __name__ == "__main__":
    main()
