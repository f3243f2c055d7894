"""How this machine's own cores scale with threads, for the bench to read the ensemble's by.

Three references, each timed on one thread and on several in the same run as the
ensemble:

- :func:`compute_rate`: the project's gate kernel with each thread evaluating its own
  block of 16 384 cells, which stays in its core's cache: work that shares nothing, so
  it scales with the threads as far as the cores are free (×2 on two free cores);
- :func:`stream_rate`: a copy of an array the size of a run's footprint, split across the
  threads: work bound by the memory the cores share, as a loop's streaming passes are;
- :func:`exchange_rate`: every cell's byte gathered from a random other cell's, the bytes
  written just before by the threads in shares (so that a thread reads, at random, lines
  the other cores hold): the access an encounter's exchange must make.

A run of the ensemble can scale no better than the first, in the phases that stream than
the second, and in its encounters than the third; the bench prints all three beside the
run's own ratio.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator

import numba
import numpy as np

from cellsynth.compiler import CompiledMaze
from cellsynth.hdl import synthesized_netlist
from cellsynth.sim.engine import Execution, GateBackend
from cellsynth.sim.engine._internal import jit

from ._timing import time_block_evaluations

__all__ = ["compute_rate", "stream_rate", "exchange_rate", "machine_scaling"]

#: Seconds of repeats, on one thread and on several in turn, that a rate is the best of.
SECONDS = 0.3


def compute_rate(compiled: CompiledMaze, threads: int) -> float:
    """Cell-cycles per second of the gate kernel with ``threads`` threads each evaluating a
    cache-resident block of its own at once (all of them together), the best of about
    :data:`SECONDS` of repeats.

    >>> from cellsynth.compiler import compile_maze, load_maze
    >>> compute_rate(compile_maze(load_maze("two-path")), 1) > 0
    True
    """
    return _best({threads: _compute(compiled, threads)})[threads]


def stream_rate(nbytes: int, threads: int) -> float:
    """Bytes per second of a copy of ``nbytes`` bytes split across ``threads`` threads
    (each byte read once and written once), the best of about :data:`SECONDS` of copies.

    >>> stream_rate(1 << 20, 1) > 0
    True
    """
    return _best({threads: _stream(nbytes, threads)})[threads]


def exchange_rate(cells: int, threads: int, seed: int = 0) -> float:
    """Cells per second of a random exchange of a byte a cell on ``threads`` threads (each
    gathers its share of the cells' bytes from a random permutation of them, the bytes
    written by the threads in shares just before), the best of about :data:`SECONDS`.

    >>> exchange_rate(1 << 16, 1) > 0
    True
    """
    return _best({threads: _exchange(cells, threads, seed)})[threads]


def machine_scaling(compiled: CompiledMaze, sizes: tuple[int, ...], bytes_per_cell: int = 16,
                    threads: int = 2) -> dict:
    """The references on one thread and on ``threads`` (where the machine has them), each
    timed in turn on both so that both see the machine alike: the compute rate, and for
    each size the stream rate over ``bytes_per_cell`` × cells (about a gate run's
    footprint) and the exchange rate over the cells."""
    threads = min(threads, numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    counts = (1, threads)
    compute = _best({n: _compute(compiled, n) for n in counts})
    streams, exchanges = [], []
    for cells in sizes:
        rates = _best({n: _stream(bytes_per_cell * cells, n) for n in counts})
        streams.append({"cells": cells, "bytes": bytes_per_cell * cells,
                        "rates": [rates[n] for n in counts]})
        rates = _best({n: _exchange(cells, n) for n in counts})
        exchanges.append({"cells": cells, "rates": [rates[n] for n in counts]})
    return {"threads": threads, "compute": [compute[n] for n in counts], "stream": streams,
            "exchange": exchanges}


def _best(timers: dict[int, Callable[[], float]]) -> dict[int, float]:
    # Each timer (threads -> a function giving one repeat's rate) in turn, each on its
    # number of threads, for about SECONDS each: the best rate of each.
    best = dict.fromkeys(timers, 0.0)
    spent, rounds = 0.0, 0
    while rounds < 3 or spent < SECONDS * len(timers):
        for n, timer in timers.items():
            start = time.perf_counter()
            with _on_threads(n):
                best[n] = max(best[n], timer())
            spent += time.perf_counter() - start
        rounds += 1
    return best


def _compute(compiled: CompiledMaze, threads: int) -> Callable[[], float]:
    cells = 64 * Execution().block_words
    gate = GateBackend(compiled, cells, netlist=synthesized_netlist(compiled), packed=False)
    repeats = max(3, 50_000_000 // cells)
    with _on_threads(threads):
        time_block_evaluations(gate, 1, threads)          # compiled, outside the timing
    return lambda: threads * cells * repeats / time_block_evaluations(gate, repeats, threads)


def _stream(nbytes: int, threads: int) -> Callable[[], float]:
    src = np.ones(max(8, nbytes) // 8, dtype=np.uint64)
    dst = np.empty_like(src)
    _copy(src, dst, threads)                             # compiled, pages touched

    def rate() -> float:
        start = time.perf_counter()
        _copy(src, dst, threads)
        return src.nbytes / (time.perf_counter() - start)
    return rate


def _exchange(cells: int, threads: int, seed: int = 0) -> Callable[[], float]:
    partner = np.random.default_rng(seed).permutation(max(1, cells)).astype(np.int32)
    tx, rx = np.zeros(len(partner), dtype=np.uint8), np.zeros(len(partner), dtype=np.uint8)
    _gather(tx, rx, partner, threads)                    # compiled, pages touched

    def rate() -> float:
        _write(tx, threads)
        start = time.perf_counter()
        _gather(tx, rx, partner, threads)
        return len(rx) / (time.perf_counter() - start)
    return rate


@contextlib.contextmanager
def _on_threads(n: int) -> Iterator[None]:
    """numba's threads set to ``n`` within the block; restored after."""
    before = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        yield
    finally:
        numba.set_num_threads(before)


@jit(parallel=True)
def _copy(src, dst, parts):  # pragma: no cover
    for f in numba.prange(parts):
        lo, hi = f * len(src) // parts, (f + 1) * len(src) // parts
        for i in range(lo, hi):          # (not a slice assignment: see the engine's _jit)
            dst[i] = src[i]


@jit(parallel=True)
def _write(out, parts):  # pragma: no cover
    # Each thread writes its share (as a static schedule splits the cells), so that its
    # lines are in its own core's cache when the gather starts.
    for f in numba.prange(parts):
        for c in range(f * len(out) // parts, (f + 1) * len(out) // parts):
            out[c] = c & 0x7F


@jit(parallel=True)
def _gather(tx, rx, partner, parts):  # pragma: no cover
    for f in numba.prange(parts):
        for c in range(f * len(rx) // parts, (f + 1) * len(rx) // parts):
            rx[c] = tx[partner[c]]
