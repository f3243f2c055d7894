"""The gate backend's protocol steps, each one compiled call: the ports' moves and the
step's plan evaluated, in the order the hardware would see them.

On a small ensemble a loop's cost is its calls, not its cells: each compiled call costs
a microsecond or two to dispatch. So a direction query, a detection edge and an encounter
are each one call of :mod:`._kernels`' and :mod:`._exchange`'s functions, with no threads
started for an ensemble of one block of words. Each takes the step's
:class:`~._plans.GatePlan` (the netlist partially evaluated with the inputs the step does
not drive at 0) and the backend's :class:`~._plans.Faults`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..._jit import jit
from ._exchange import scatter_into
from ._kernels import drive_rows, evaluate, pack_table, pack_values, unpack_values

__all__ = ["Encounter", "query", "query_cells", "credit_edge", "exchange_edge"]


class Encounter(NamedTuple):
    """What an encounter edge moves besides its words: the tx rows ``tx`` (into a word a
    cell), the rows ``heard`` that the rx words go into (rx ports, then ``rx_valid`` where
    the words carry it, then ``listen``), and, where every cell but ``alone`` (-1: none)
    meets, ``valid`` the ``rx_valid`` row set for them (-1: the words carry it)."""

    tx: np.ndarray
    heard: np.ndarray
    valid: int
    alone: int


@jit()
def query(nets, plan, faults, block, port, out):  # pragma: no cover
    """A direction query with the region fixed in ``plan``: its gates (often none: the
    field's flip-flops are the output), then rows ``port`` into ``out`` (M,), one integer
    a cell."""
    if len(plan.kind):
        evaluate(nets, plan, faults, block)
    unpack_values(nets, port, out)


@jit()
def query_cells(nets, region, values, plan, faults, block, port, out):  # pragma: no cover
    """A direction query with every cell's own region: ``values`` (M,) into the region
    rows ``region``, the plan's gates, then rows ``port`` into ``out`` (M,)."""
    pack_values(nets, region, values, np.int64(0))
    evaluate(nets, plan, faults, block)
    unpack_values(nets, port, out)


@jit()
def credit_edge(nets, ports, table, index, plan, faults, block):  # pragma: no cover
    """A detection edge: rows ``ports`` (credit, then detect) from ``table[index]`` (each
    credit set with ``detect`` above it), then the plan's gates and clock edge."""
    pack_table(nets, ports, table, index)
    evaluate(nets, plan, faults, block)


@jit()
def exchange_edge(nets, step, words, exchange, plan, faults, block):  # pragma: no cover
    """An encounter edge: rows ``step.tx`` into ``words.words``, one a cell; the exchange
    (:func:`~._exchange.scatter_into`) from ``words.src`` into ``words.dst``; the bits of
    ``words.got`` from bit ``words.first`` into rows ``step.heard``; the ``rx_valid`` row
    where ``step.valid`` >= 0 (every cell but ``step.alone``); then the plan's gates and
    clock edge."""
    unpack_values(nets, step.tx, words.words)
    scatter_into(words.src, words.dst, exchange)
    pack_values(nets, step.heard, words.got, words.first)
    if step.valid >= 0:
        row = nets[step.valid]
        drive_rows(nets, step.heard[:0], np.full(1, step.valid, dtype=np.int64))
        cells = len(words.got)
        if cells % 64:
            row[len(row) - 1] = (np.uint64(1) << np.uint64(cells % 64)) - np.uint64(1)
        if step.alone >= 0:
            row[step.alone >> 6] &= ~(np.uint64(1) << np.uint64(step.alone & 63))
    evaluate(nets, plan, faults, block)
