"""The gate backend's protocol steps, each one compiled call: a drive, the ports' packing,
the exchange and the evaluation in the order the backend would make them.

On a small ensemble a loop's cost is its calls, not its cells: each compiled call costs
a microsecond or two to dispatch and to start its threads, and a direction query, a
detection edge and an encounter took three to five each. Here each is one call of the
same kernels (:mod:`._kernels`, :mod:`._exchange`) in the same order, so the lanes are
the same bit for bit, with no threads started for an ensemble of one block of words.
Every function takes the evaluation's plan as :func:`~._kernels.evaluate` does
(``kind``, ``a``, ``b``, ``s``, ``y``, then the faulted nets and their masks) and starts
with a drive: rows ``clear`` zeroed (the input rows written since the last drive), then
rows ``ones`` set, on several threads (:func:`~._kernels.drive_rows`).
"""

from __future__ import annotations

import numpy as np

from ._exchange import scatter_into
from ._jit import jit
from ._kernels import drive_rows, evaluate_any, pack_from_any, pack_table_any, unpack_any

__all__ = ["query", "credit_edge", "exchange_edge"]


@jit()
def query(nets, clear, ones, kind, a, b, s, y, faulted, fault_of, fault_clear, fault_set,
          block, port, out):  # pragma: no cover
    """A drive, the plan's gates evaluated (no clock edge), and port ``port``'s rows into
    ``out``, one integer a cell: a direction query."""
    drive_rows(nets, clear, ones)
    none = np.empty(0, dtype=np.int64)
    evaluate_any(nets, kind, a, b, s, y, faulted, fault_of, fault_clear, fault_set, none, none,
             block)
    unpack_any(nets, port, out)


@jit()
def credit_edge(nets, clear, ports, table, index, kind, a, b, s, y, faulted, fault_of,
                fault_clear, fault_set, d, q, block):  # pragma: no cover
    """A drive, rows ``ports`` from ``table[index]`` (:func:`~._kernels.pack_lookup`'s
    comparisons), the gates evaluated with a clock edge (D nets ``d`` into Q nets
    ``q``): a detection edge."""
    drive_rows(nets, clear, clear[:0])
    pack_table_any(nets, ports, table, index)
    evaluate_any(nets, kind, a, b, s, y, faulted, fault_of, fault_clear, fault_set, d, q, block)


@jit()
def exchange_edge(nets, clear, tx, heard, valid_net, alone, words, src, dst, got, first,
                  pairs, listen_a, flag, hear, ahead, parts, paired, kind, a, b,
                  s, y, faulted, fault_of, fault_clear, fault_set, d, q,
                  block):  # pragma: no cover
    """A drive; rows ``tx`` into ``words``, one a cell; the exchange
    (:func:`~._exchange.scatter_into`) from ``src`` into ``dst``; the bits of ``got`` from
    bit ``first`` into rows ``heard`` (paired words, :func:`~._exchange.exchange_paired`:
    ``src`` and ``dst`` a view of their halves, ``got`` the words themselves and
    ``first`` a half's bits; separate, ``src`` the words, ``dst`` and ``got`` the rx
    words, zero, and ``first`` 0); with ``valid_net`` >= 0, that row set for every cell
    but ``alone`` (-1: none); then the gates with a clock edge: an encounter."""
    drive_rows(nets, clear, clear[:0])
    unpack_any(nets, tx, words)
    scatter_into(src, dst, pairs, listen_a, flag, hear, ahead, parts, paired)
    pack_from_any(nets, heard, got, first)
    if valid_net >= 0:
        row = nets[valid_net]
        drive_rows(nets, clear[:0], np.full(1, valid_net, dtype=np.int64))
        if len(got) % 64:
            row[len(row) - 1] = (np.uint64(1) << np.uint64(len(got) % 64)) - np.uint64(1)
        if alone >= 0:
            row[alone >> 6] &= ~(np.uint64(1) << np.uint64(alone & 63))
    evaluate_any(nets, kind, a, b, s, y, faulted, fault_of, fault_clear, fault_set, d, q, block)
