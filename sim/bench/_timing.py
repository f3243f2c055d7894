"""The bench's timings of the gate backend's own kernel, outside the product classes: a
backend's lanes driven directly, every gate evaluated as the simulators it is compared
with do. Each function takes a backend made with ``packed=False``: a row of lanes a net,
as every gate evaluated needs."""

from __future__ import annotations

import time

import numba
import numpy as np

from cellsynth.sim.engine import GateBackend
from cellsynth.sim.engine._internal import evaluate, jit

__all__ = ["step", "time_evaluations", "time_block_evaluations", "word_operations"]


def word_operations(gate: GateBackend) -> int:
    """Word operations of one evaluation of every gate (the bench's unit of work)."""
    return gate.wiring.word_operations


def step(gate: GateBackend, lanes: dict[str, np.ndarray]) -> None:
    """One clock edge with inputs given as ready lane words, (bits, W) per port: no packing,
    no tracing; every gate evaluated, outputs too."""
    for name, words in lanes.items():
        gate.nets[gate.wires[name]] = words
    evaluate(gate.nets, gate.wiring.plans["all"], gate.faults, gate.block)


def time_evaluations(gate: GateBackend, repeats: int) -> float:
    """Seconds for ``repeats`` evaluations of every gate over all the lanes, block by block
    as the backend evaluates, looped in compiled code on one thread (no ports, no clock,
    no faults): the bench's kernel figure."""
    plan = gate.wiring.plans["all"].without_clock()
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        _repeatedly(gate.nets, plan, gate.faults, gate.block, 1)
        start = time.perf_counter()
        _repeatedly(gate.nets, plan, gate.faults, gate.block, repeats)
        return time.perf_counter() - start
    finally:
        numba.set_num_threads(before)


def time_block_evaluations(gate: GateBackend, repeats: int, copies: int) -> float:
    """Seconds for ``repeats`` evaluations of every gate over each of ``copies`` copies of
    the first block of lanes, each copy on a thread of its own at once (numba's threads
    permitting): with the block in each core's cache, the bench's measure of how the cores
    scale."""
    plan = gate.wiring.plans["all"].without_clock()
    block = np.ascontiguousarray(gate.nets[:, :gate.block])
    nets = np.stack([block] * copies)
    faults = gate.faults._replace(clear=gate.faults.clear[:, :gate.block],
                                  set=gate.faults.set[:, :gate.block])
    _each(nets, plan, faults, gate.block, 1)
    start = time.perf_counter()
    _each(nets, plan, faults, gate.block, repeats)
    return time.perf_counter() - start


@jit()
def _repeatedly(nets, plan, faults, block, repeats):  # pragma: no cover
    for _ in range(repeats):
        evaluate(nets, plan, faults, block)


@jit(parallel=True)
def _each(nets, plan, faults, block, repeats):  # pragma: no cover
    for t in numba.prange(nets.shape[0]):
        for _ in range(repeats):
            evaluate(nets[t], plan, faults, block)
