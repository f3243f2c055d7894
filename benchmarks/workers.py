"""One gate-level ensemble over local Dask workers against one process, on one machine.

Runs the same run (circulatory by default, the paper's default physics) twice: in one
process (``simulate``, gate backend, in a fresh interpreter so that its peak memory is its
own), and over ``--workers`` local worker processes (a Dask ``LocalCluster``, each
partition an actor, driven as ``simulate --workers`` drives it). Checks the two histories
are the same, and prints a Markdown table: wall time each, the distributed run's time per
stage (each as the driving process waits for every partition: execution, the matching's
buckets, shuffles and pairs, the meetings, the records), peak resident memory per worker
and of the one process ::

    python benchmarks/workers.py [--cells 4e8] [--loops 10] [--workers 4]
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

_ONE = ("import resource, sys, time, numpy as np\n"
        "from cellsynth.compiler import compile_maze, load_maze\n"
        "from cellsynth.sim import Params, simulator\n"
        "cm = compile_maze(load_maze(sys.argv[1]))\n"
        "p = Params(cells=int(sys.argv[2]), loops=int(sys.argv[3]), seed=1)\n"
        "start = time.perf_counter()\n"
        "h = simulator('gate')(cm, p)\n"
        "seconds = time.perf_counter() - start\n"
        "np.save(sys.argv[4], h.counts)\n"
        "print(seconds, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n")


class TimedPool:
    """A pool whose calls are timed by method, as the driving process waits for them."""

    def __init__(self, pool: Any) -> None:
        self.pool, self.size = pool, pool.size
        self.seconds: dict[str, float] = defaultdict(float)

    def each(self, method: str, args: Any) -> list[Any]:
        start = time.perf_counter()
        try:
            return self.pool.each(method, args)
        finally:
            self.seconds[method] += time.perf_counter() - start

    def spread(self, method: str, args: Any) -> list[list[Any]]:
        start = time.perf_counter()
        try:
            return self.pool.spread(method, args)
        finally:
            self.seconds[method] += time.perf_counter() - start

    def close(self) -> None:
        self.pool.close()


def one_process(maze: str, cells: int, loops: int, out: Path) -> tuple[float, float]:
    """(seconds of the run, peak MiB of its process)."""
    done = subprocess.run([sys.executable, "-c", _ONE, maze, str(cells), str(loops),
                           str(out)], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"the one-process run failed:\n{done.stderr}")
    seconds, peak = done.stdout.split()
    return float(seconds), int(peak) / 1024


def distributed(maze: str, cells: int, loops: int, workers: int) -> dict[str, Any]:
    import numpy as np
    from dask.distributed import Client, LocalCluster

    from cellsynth.compiler import compile_maze, load_maze
    from cellsynth.sim import GateBackend, Params
    from cellsynth.sim.engine.cluster import ActorPool, run_partitioned

    cm = compile_maze(load_maze(maze))
    p = Params(cells=cells, loops=loops, seed=1)
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, memory_limit=0,
                      dashboard_address=":0", silence_logs=40) as cluster, \
            Client(cluster) as client:
        start = time.perf_counter()
        pool = TimedPool(ActorPool(client, cm, p, GateBackend, workers))
        made = time.perf_counter() - start
        history = run_partitioned(cm, p, pool, "gate")
        seconds = time.perf_counter() - start
        peaks = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
        pool.close()
    return {"seconds": seconds, "made": made, "stages": dict(pool.seconds),
            "peaks": sorted(v / 1024 for v in peaks.values()), "counts": np.asarray(history.counts)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maze", default="circulatory")
    parser.add_argument("--cells", type=float, default=4e8)
    parser.add_argument("--loops", type=int, default=10)
    parser.add_argument("--workers", type=int, default=4)
    parser.add_argument("--no-single", action="store_true", help="skip the one-process run")
    args = parser.parse_args()
    cells = int(args.cells)
    import numpy as np
    with tempfile.TemporaryDirectory() as tmp:
        single = None
        if not args.no_single:
            single = one_process(args.maze, cells, args.loops, Path(tmp) / "one.npy")
            counts = np.load(Path(tmp) / "one.npy")
        got = distributed(args.maze, cells, args.loops, args.workers)
    if single is not None and not np.array_equal(counts, got["counts"]):
        raise SystemExit("the distributed history differs from the one-process history")
    rate = cells * args.loops
    print(f"{args.maze}, {cells:.3g} gate-level cells x {args.loops} loops, seed 1\n")
    print("| run | wall s | cell-loops/s | peak memory |")
    print("| --- | ---: | ---: | --- |")
    if single is not None:
        print(f"| one process | {single[0]:.1f} | {rate / single[0]:.3g} | {single[1]:.0f} MiB |")
    peaks = ", ".join(f"{m:.0f}" for m in got["peaks"])
    print(f"| {args.workers} workers | {got['seconds']:.1f} | {rate / got['seconds']:.3g} | "
          f"{peaks} MiB a worker |")
    print(f"\nStages of the distributed run (s, the driver waiting on every partition; "
          f"{got['made']:.1f} s to place the partitions):\n")
    total = sum(got["stages"].values())
    for name, s in sorted(got["stages"].items(), key=lambda kv: -kv[1]):
        print(f"- {name}: {s:.1f} ({100 * s / total:.0f} %)")
    exchange = sum(got["stages"].get(k, 0.0) for k in ("bucket", "shuffle", "pair", "receive"))
    print(f"\nThe matching and its exchanges: {100 * exchange / total:.0f} % of the run's "
          f"stages" + ("" if single is None else "; histories identical"))


if __name__ == "__main__":
    main()
