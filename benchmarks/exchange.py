"""A matching round's exchange on Dask against MPI, the same bytes on the same machine.

A distributed run's round moves, from every partition to every other, the state words of
the cells whose buckets the other holds, and back the same count of new words
(docs/ensemble.md, "One ensemble over many workers"); between those, each partition
answers the driver with a few numbers. This times that pattern alone, with no cells
behind it, ``--parts`` processes each holding ``--cells`` / ``--parts`` cells of
``--bytes``-byte words:

- **Dask**: the run's own :class:`~cellsynth.sim.engine.cluster.ActorPool` on a local
  cluster of worker processes, its actors an :class:`Exchanger` that makes each round's
  pieces and takes the others' (the pieces go worker to worker, as in a run);
- **MPI**: the same pieces by ``MPI_Alltoallv`` there and back, and an ``allgather`` of
  each process's count for the driver's numbers, under ``mpiexec`` (mpi4py with the
  MPICH wheel: ``pip install mpi4py mpich``; left out, with a line, where absent).

Prints a Markdown table of seconds a round, and bytes a process sends a round::

    python benchmarks/exchange.py [--cells 4e8] [--parts 4] [--bytes 1 8] [--rounds 5]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np


class Exchanger:
    """An actor standing for partition ``index`` of ``parts``: ``cells`` // ``parts``
    words of ``size`` bytes, sent in equal pieces to every partition (made as
    :class:`~cellsynth.sim.engine.cluster.Partition` is, from the pool's arguments)."""

    def __init__(self, cells: int, size: int, _backend: Any, index: int, parts: int,
                 _threads: int = 1) -> None:
        self.words = np.full(cells // parts, index, dtype=f"u{size}")
        self.parts = parts

    def send(self) -> list[np.ndarray]:
        """This round's pieces, a fresh array each (as a bucket stage makes them)."""
        return [piece.copy() for piece in np.array_split(self.words, self.parts)]

    def take(self, pieces: list[np.ndarray]) -> int:
        """The pieces from every partition, joined as a holder joins them."""
        return len(np.concatenate(pieces))


def on_dask(cells: int, size: int, parts: int, rounds: int) -> float:
    """Seconds a round of the pattern through the run's own actor pool."""
    from dask.distributed import Client, LocalCluster

    from cellsynth.sim.engine.cluster import ActorPool

    with LocalCluster(n_workers=parts, threads_per_worker=1, processes=True, memory_limit=0,
                      dashboard_address=":0", silence_logs=40) as cluster, \
            Client(cluster) as client:
        pool = ActorPool(client, cells, size, None, parts, kind=Exchanger)  # type: ignore[arg-type]
        seconds = []
        for _ in range(rounds + 1):              # the first round warms the connections
            start = time.perf_counter()
            for _ in range(2):                   # there, then the answers back
                pieces = pool.spread("send", [()] * parts)
                pool.each("take", [([pieces[p][q] for p in range(parts)],)
                                   for q in range(parts)])
                del pieces
            seconds.append(time.perf_counter() - start)
    return float(np.median(seconds[1:]))


_MPI = """
import sys, time, numpy as np
from mpi4py import MPI
comm = MPI.COMM_WORLD
parts, rank = comm.Get_size(), comm.Get_rank()
cells, size, rounds = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
words = np.full(cells // parts, rank, dtype=f"u{size}")
sends = np.array([len(p) for p in np.array_split(words, parts)], dtype=np.int64)
gets = np.array([c[rank] for c in comm.allgather(sends)], dtype=np.int64)
seconds = []
for _ in range(rounds + 1):
    comm.Barrier()
    start = time.perf_counter()
    for _ in range(2):
        send, got = words.copy(), np.empty(int(gets.sum()), dtype=words.dtype)
        comm.Alltoallv([send, sends * size, MPI.BYTE], [got, gets * size, MPI.BYTE])
        comm.allgather(len(got))
    comm.Barrier()
    seconds.append(time.perf_counter() - start)
if rank == 0:
    print(float(np.median(seconds[1:])))
"""


def on_mpi(cells: int, size: int, parts: int, rounds: int) -> float | None:
    """Seconds a round of the pattern under ``mpiexec``; None where MPI is absent."""
    mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) \
        or shutil.which("mpiexec")
    try:
        import mpi4py  # noqa: F401
    except ImportError:
        mpiexec = None
    if mpiexec is None:
        print("MPI left out: pip install mpi4py mpich", file=sys.stderr)
        return None
    done = subprocess.run([mpiexec, "-n", str(parts), sys.executable, "-c", _MPI,
                           str(cells), str(size), str(rounds)],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"the MPI run failed:\n{done.stderr}")
    return float(done.stdout.split()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=float, default=4e8)
    parser.add_argument("--parts", type=int, default=4)
    parser.add_argument("--bytes", type=int, nargs="+", default=[1, 8], choices=[1, 2, 4, 8])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    cells = int(args.cells)
    print(f"{cells:.3g} cells over {args.parts} processes, median of {args.rounds} rounds "
          f"(pieces there and back)\n")
    print("| word | sent a process a round | Dask s | MPI s | Dask / MPI |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    for size in args.bytes:
        sent = 2 * (cells // args.parts) * size * (args.parts - 1) / args.parts
        dask = on_dask(cells, size, args.parts, args.rounds)
        mpi = on_mpi(cells, size, args.parts, args.rounds)
        ratio = "" if mpi is None else f"{dask / mpi:.2f}"
        print(f"| {size} B | {sent / 1e6:.0f} MB | {dask:.3f} | "
              f"{'' if mpi is None else f'{mpi:.3f}'} | {ratio} |", flush=True)


if __name__ == "__main__":
    main()
